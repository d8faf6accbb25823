#!/bin/sh
# The command-line contract of qmcgi-converge (DESIGN.md section 5): the
# Table 1 columns, the furnace's known values, the reference round trip,
# the curves file, exit codes.
# Usage: check_converge_cli.sh path/to/qmcgi-converge SOURCE_DIR
set -u
bin=$1
src=$2
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

expect_status() {
    what=$1 want=$2
    shift 2
    "$bin" "$@" >/dev/null 2>&1
    status=$?
    [ "$status" -eq "$want" ] || fail "$what: exit status $status, expected $want"
}

# check "description" awk-condition file
check() {
    awk -F, "$2" "$3" || fail "$1"
}

# usage errors: 2
expect_status "unknown option" 2 --bogus 1
expect_status "bad sampler" 2 --samplers sobol,nope
expect_status "hammersley needs a fixed N" 2 --samplers hammersley
expect_status "bad scramble" 2 --samplers sobol:shuffle
expect_status "negative eps" 2 --eps -1
expect_status "dn 0" 2 --dn 0
expect_status "M 0" 2 --M 0
expect_status "M 65" 2 --M 65
expect_status "missing value" 2 --eps
expect_status "reference without paths" 2 --make-reference "$tmp/r.csv"
expect_status "curves without budget" 2 --curves "$tmp/c.csv"
expect_status "bad format" 2 --format xml
expect_status "image curves without curves" 2 --image-curves "$tmp/i.csv"
# failures: 1
expect_status "missing scene" 1 --scene "$tmp/none.mgf"
expect_status "help" 0 --help
# an unknown option says so (it used to say "needs a value")
"$bin" --bogus > /dev/null 2> "$tmp/err"
grep -q "unknown option '--bogus'" "$tmp/err" || fail "--bogus: $(cat "$tmp/err")"
"$bin" --eps > /dev/null 2> "$tmp/err"
grep -q "option --eps needs a value E" "$tmp/err" || fail "--eps: $(cat "$tmp/err")"
# an MGF scene without --reference: the nan columns are explained, on
# stderr and in the table's header
"$bin" --scene "$src/examples/scenes/cbox.mgf" --samplers sobol --eps 0 \
    --max-paths 2000 > "$tmp/nan.txt" 2> "$tmp/err" || fail "cbox without a reference"
grep -q "no --reference, so the Delta columns are nan; make one with --make-reference" \
    "$tmp/err" || fail "nan not explained on stderr: $(cat "$tmp/err")"
grep -q "^# no --reference: Delta_u and Delta_w are nan" "$tmp/nan.txt" ||
    fail "nan not explained in the table"
grep -q "^sobol .* nan .* nan " "$tmp/nan.txt" || fail "the columns: $(cat "$tmp/nan.txt")"
grep -q "^# M = 7 hits per path (5 + 3M = 26 coordinates of the sequence per path)$" \
    "$tmp/nan.txt" || fail "dimensions per path: $(grep '^# M' "$tmp/nan.txt")"

# Fixed depth M = 1: every element's expectation is 1 - 1/4, so the
# deviation from L = 1 is the truncation bias 0.25 and the deviation from
# the truncated expectation is the (small) sampling error.
"$bin" --scene furnace --samplers sobol,drand48 --eps 0.01 --dn 500 --T 2 \
    --M 1 --format csv >"$tmp/m1.csv" 2>"$tmp/err" ||
    fail "furnace M=1: exit status $? ($(cat "$tmp/err"))"
check "M=1 header" 'NR == 1 { ok = $0 == "sampler,seed,N,converged,delta_u,delta_w,delta_w_trunc,seconds,rays,rays_per_path,us_per_path" } END { exit !ok }' "$tmp/m1.csv"
check "M=1 two rows" 'END { exit NR != 3 }' "$tmp/m1.csv"
check "M=1 N a multiple of dn, converged" 'NR > 1 && ($3 % 500 != 0 || $4 != 1) { bad = 1 } END { exit bad }' "$tmp/m1.csv"
check "M=1 bias 0.25" 'NR > 1 { d = $6 - 0.25; if (d < 0) d = -d; if (d > 0.02 || $5 != $6) bad = 1 } END { exit bad }' "$tmp/m1.csv"
check "M=1 sampling error" 'NR > 1 && !($7 < 0.05 && $7 > 0) { bad = 1 } END { exit bad }' "$tmp/m1.csv"
check "M=1 one ray per path" 'NR > 1 && $10 != 1 { bad = 1 } END { exit bad }' "$tmp/m1.csv"

# Russian roulette: unbiased, no truncation column; the mean row of seeds.
"$bin" --scene furnace --samplers drand48 --seeds 2 --eps 0.01 --dn 500 \
    --M rr --format csv >"$tmp/rr.csv" 2>"$tmp/err" ||
    fail "furnace rr: exit status $? ($(cat "$tmp/err"))"
check "rr header" 'NR == 1 { ok = $0 == "sampler,seed,N,converged,delta_u,delta_w,seconds,rays,rays_per_path,us_per_path" } END { exit !ok }' "$tmp/rr.csv"
check "rr seeds 1, 2 and mean" 'NR > 1 { s = s $2 " " } END { exit s != "1 2 mean " }' "$tmp/rr.csv"
check "rr error" 'NR > 1 && !($6 < 0.1) { bad = 1 } END { exit bad }' "$tmp/rr.csv"

# The text table names the columns of the paper's Table 1.
"$bin" --scene furnace --samplers halton --eps 0.01 --dn 500 >"$tmp/t.txt" ||
    fail "text table: exit status $?"
grep -q "Delta_u(N)" "$tmp/t.txt" && grep -q "Delta_w(N)" "$tmp/t.txt" &&
    grep -q "seconds" "$tmp/t.txt" && grep -q "^halton " "$tmp/t.txt" ||
    fail "text table columns"

# Reference round trip: the reference run itself, read back, deviates by
# the rounding of the file only.
scene=$src/examples/scenes/cbox.mgf
"$bin" --scene "$scene" --make-reference "$tmp/ref.csv" --paths 3000 \
    >/dev/null 2>"$tmp/err" || fail "make reference: $(cat "$tmp/err")"
check "reference lines" '!/^#/ { n++ } END { exit n != 18 }' "$tmp/ref.csv"
grep -q "^# made by: qmcgi-converge .*--paths 3000" "$tmp/ref.csv" ||
    fail "reference names its command"
"$bin" --scene "$scene" --reference "$tmp/ref.csv" --samplers sobol:owen \
    --M rr --eps 0 --max-paths 3000 --format csv >"$tmp/self.csv" ||
    fail "run against reference: exit status $?"
check "self deviation ~ 0" 'NR == 2 { ok = $6 < 1e-7 && $6 >= 0 } END { exit !ok }' "$tmp/self.csv"
"$bin" --scene "$scene" --reference "$tmp/ref.csv" --samplers halton \
    --M rr --eps 0 --max-paths 3000 --format csv >"$tmp/other.csv" ||
    fail "halton against reference: exit status $?"
check "other sampler deviates" 'NR == 2 { ok = $6 > 1e-4 && $6 < 1 } END { exit !ok }' "$tmp/other.csv"
head -5 "$tmp/ref.csv" >"$tmp/short.csv"
expect_status "truncated reference" 1 --scene "$scene" --reference "$tmp/short.csv"

# Curves: one line per step and sampler, N = dn, 2 dn, ...
"$bin" --scene furnace --samplers sobol,drand48 --M rr --dn 1000 \
    --budget 4000 --curves "$tmp/c.csv" >"$tmp/sum.txt" ||
    fail "curves: exit status $?"
check "curves header" 'NR == 1 { ok = $0 == "sampler,N,seconds,delta_w,delta_w_sd,delta_u,delta_u_sd,seeds" } END { exit !ok }' "$tmp/c.csv"
check "curves steps" 'NR > 1 { n[$1]++; if ($2 != 1000 * n[$1]) bad = 1 } END { exit bad || n["sobol"] != 4 || n["drand48"] != 4 }' "$tmp/c.csv"
grep -q "slope_N" "$tmp/sum.txt" && grep -q "^sobol " "$tmp/sum.txt" ||
    fail "curves summary"

# Image error: N = dn, 2 dn, 4 dn against a reference render of the same
# pixel samples; inside the furnace every pixel is near 1.
"$bin" --scene furnace --samplers sobol,drand48 --M rr --dn 500 \
    --budget 2000 --curves "$tmp/c2.csv" --image-curves "$tmp/i.csv" \
    --image-ref-paths 8000 -x 8 -y 6 >/dev/null ||
    fail "image curves: exit status $?"
check "image header" '!/^#/ { ok = $0 == "sampler,N,seconds,image_error,image_error_sd,seeds"; exit } END { exit !ok }' "$tmp/i.csv"
check "image steps" '!/^#/ && $1 != "sampler" { n[$1]++; if ($2 != 500 * 2 ^ (n[$1] - 1) || !($4 > 0 && $4 < 0.5)) bad = 1 } END { exit bad || n["sobol"] != 3 || n["drand48"] != 3 }' "$tmp/i.csv"

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "qmcgi-converge CLI: all checks passed"
