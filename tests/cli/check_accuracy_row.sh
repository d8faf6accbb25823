#!/bin/sh
# Rerun two rows of Table 1 of docs/accuracy.md (the furnace at the
# paper's settings: eps 1e-4, dn 1000, T 2, M = 7) and check the
# documented figures, read from docs/accuracy/table1-fixed-summary.csv
# (written by scripts/accuracy-tables.sh), against the rerun:
#  - halton (unscrambled, deterministic): the documented N must equal the
#    rerun's N, and the documented Delta_w the rerun's to the 6 digits
#    the summary keeps (its interval has width 0);
#  - sobol:owen over the documented seeds 1..K: the documented mean N and
#    mean Delta_w must lie inside the 95 % interval of the rerun's mean,
#    mean -/+ 1.96 s/sqrt(K) (scripts/seed-intervals.awk);
#  - docs/accuracy.md's fixed-depth table (the first one of "Table 1"
#    with these rows) must quote the N of the summary file.
# Usage: check_accuracy_row.sh path/to/qmcgi-converge SOURCE_DIR
set -u
bin=$1
src=$2
doc=$src/docs/accuracy/table1-fixed-summary.csv
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

# field FILE SAMPLER COLUMN: the value of COLUMN in the row of SAMPLER
field() {
    awk -F, -v s="$2" -v c="$3" '
        /^#/ { next }
        !h { for (i = 1; i <= NF; i++) col[$i] = i; h = 1; next }
        $1 == s && (c in col) { print $(col[c]); found = 1; exit }
        END { exit !found }' "$1"
}

# inside X LO HI: LO <= X <= HI
inside() {
    awk -v x="$1" -v lo="$2" -v hi="$3" 'BEGIN { exit !(x + 0 >= lo + 0 && x + 0 <= hi + 0) }'
}

[ -r "$doc" ] || { echo "FAIL: no $doc" >&2; exit 1; }

# halton: deterministic
doc_n=$(field "$doc" halton N_mean) || fail "halton: no N_mean in $doc"
doc_w=$(field "$doc" halton delta_w_mean) || fail "halton: no delta_w_mean in $doc"
"$bin" --scene furnace --samplers halton --format csv >"$tmp/halton.csv" ||
    fail "halton: exit status $?"
awk -F, -v keys=sampler -v values=N,delta_w -f "$src/scripts/seed-intervals.awk" \
    "$tmp/halton.csv" >"$tmp/halton-sum.csv" || fail "halton: no summary"
n=$(field "$tmp/halton-sum.csv" halton N_mean)
w=$(field "$tmp/halton-sum.csv" halton delta_w_mean)
echo "halton: documented N $doc_n, Delta_w $doc_w; rerun N $n, Delta_w $w"
[ "$doc_n" = "$n" ] || fail "halton: documented N $doc_n, rerun $n"
awk -v a="$doc_w" -v b="$w" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= 1e-5 * b) }' ||
    fail "halton: documented Delta_w $doc_w, rerun $w"

# sobol:owen: the documented mean inside the rerun's 95 % interval
k=$(field "$doc" sobol:owen seeds) || fail "sobol:owen: no seeds in $doc"
doc_n=$(field "$doc" sobol:owen N_mean) || fail "sobol:owen: no N_mean in $doc"
doc_w=$(field "$doc" sobol:owen delta_w_mean) || fail "sobol:owen: no delta_w_mean in $doc"
if [ "${k:-0}" -ge 2 ] 2>/dev/null; then
    "$bin" --scene furnace --samplers sobol:owen --seeds "$k" --format csv \
        >"$tmp/sobol.csv" || fail "sobol:owen: exit status $?"
    awk -F, -v keys=sampler -v values=N,delta_w -f "$src/scripts/seed-intervals.awk" \
        "$tmp/sobol.csv" >"$tmp/sobol-sum.csv" || fail "sobol:owen: no summary"
    for v in N delta_w; do
        if [ $v = N ]; then d=$doc_n; else d=$doc_w; fi
        lo=$(field "$tmp/sobol-sum.csv" sobol:owen ${v}_lo95)
        hi=$(field "$tmp/sobol-sum.csv" sobol:owen ${v}_hi95)
        echo "sobol:owen, $k seeds: documented mean $v $d; rerun 95 % interval [$lo, $hi]"
        inside "$d" "$lo" "$hi" ||
            fail "sobol:owen: documented mean $v $d outside the rerun's 95 % interval [$lo, $hi]"
    done
else
    fail "sobol:owen: documented seeds '$k', need at least 2"
fi

# the table in docs/accuracy.md quotes the summary's N (digits grouped by
# spaces, the interval in brackets after it)
for s in halton sobol:owen; do
    want=$(field "$doc" "$s" N_mean)
    got=$(awk -F'|' -v s="$s" '
        /^## Table 1/ { t = 1; next }
        /^## / { t = 0 }
        t && $2 == " " s " " { n = $3; sub(/\[.*/, "", n); gsub(/ /, "", n); print n; exit }
        ' "$src/docs/accuracy.md")
    [ "$got" = "$want" ] ||
        fail "docs/accuracy.md, Table 1: $s N '$got', $(basename "$doc") $want"
done

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "Table 1 rows (halton, sobol:owen): the documented figures hold"
