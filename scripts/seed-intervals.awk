# 95 % intervals over the seeds of a `qmcgi-converge --format csv` table
# (docs/accuracy.md). Groups the rows by the columns named in `keys` and,
# for every column named in `values`, prints the mean over the seeds, the
# sample standard deviation s, the normal-approximation 95 % interval of
# the mean, mean -/+ 1.96 s / sqrt(k) over k seeds, and the smallest and
# largest value and the median. Rows with seed 0 are the unscrambled (deterministic)
# sequences: one run, s = 0, the interval is the value itself. A group of
# one randomised run (seed >= 1) has no interval (nan).
# Usage: awk -F, -v keys=sampler -v values=N,delta_w -f seed-intervals.awk T.csv
# Input lines starting with '#' and rows whose seed is not a number (the
# tool's mean rows) are skipped; a nan value makes the column's entries nan.
BEGIN {
    OFS = ","
    nk = split(keys, kname, ",")
    nv = split(values, vname, ",")
    ng = 0
}
/^#/ { next }
!header {
    for (i = 1; i <= NF; i++) col[$i] = i
    for (i = 1; i <= nk; i++)
        if (!(kname[i] in col)) { print "no column " kname[i] > "/dev/stderr"; exit 2 }
    for (i = 1; i <= nv; i++)
        if (!(vname[i] in col)) { print "no column " vname[i] > "/dev/stderr"; exit 2 }
    if (!("seed" in col)) { print "no column seed" > "/dev/stderr"; exit 2 }
    header = 1
    next
}
$(col["seed"]) !~ /^[0-9]+$/ { next }   # the tool's own mean rows
{
    g = $(col[kname[1]])
    for (i = 2; i <= nk; i++) g = g OFS $(col[kname[i]])
    if (!(g in k)) { order[++ng] = g; k[g] = 0 }
    n = ++k[g]
    seed0[g] = ($(col["seed"]) == 0)
    for (i = 1; i <= nv; i++) x[g, i, n] = $(col[vname[i]])
}
function num(v) { return sprintf("%.6g", v) }
END {
    if (!header) exit 2
    line = kname[1]
    for (i = 2; i <= nk; i++) line = line OFS kname[i]
    line = line OFS "seeds"
    for (i = 1; i <= nv; i++) {
        v = vname[i]
        line = line OFS v "_mean" OFS v "_sd" OFS v "_lo95" OFS v "_hi95" \
            OFS v "_min" OFS v "_max" OFS v "_median"
    }
    print line
    for (j = 1; j <= ng; j++) {
        g = order[j]
        n = k[g]
        line = g OFS n
        for (i = 1; i <= nv; i++) {
            nanv = 0; s = 0; lo = ""; hi = ""
            for (r = 1; r <= n; r++) {
                v = x[g, i, r]
                if (v == "nan" || v == "-nan") { nanv = 1; continue }
                s += v
                if (lo == "" || v + 0 < lo + 0) lo = v
                if (hi == "" || v + 0 > hi + 0) hi = v
            }
            if (nanv) {
                line = line OFS "nan,nan,nan,nan,nan,nan,nan"
                continue
            }
            m = s / n
            ss = 0
            for (r = 1; r <= n; r++) ss += (x[g, i, r] - m) ^ 2
            if (n > 1) {
                sd = sqrt(ss / (n - 1))
                h = 1.96 * sd / sqrt(n)
                line = line OFS num(m) OFS num(sd) OFS num(m - h) OFS num(m + h)
            } else if (seed0[g]) {
                line = line OFS num(m) OFS 0 OFS num(m) OFS num(m)
            } else {
                line = line OFS num(m) OFS "nan,nan,nan"
            }
            for (r = 1; r <= n; r++) y[r] = x[g, i, r] + 0
            for (r = 2; r <= n; r++) {   # insertion sort, n is small
                t = y[r]
                for (q = r - 1; q >= 1 && y[q] > t; q--) y[q + 1] = y[q]
                y[q + 1] = t
            }
            med = (n % 2) ? y[(n + 1) / 2] : (y[n / 2] + y[n / 2 + 1]) / 2
            line = line OFS num(lo) OFS num(hi) OFS num(med)
        }
        print line
    }
}
