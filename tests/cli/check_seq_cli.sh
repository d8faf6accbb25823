#!/bin/sh
# The command-line contract of qmcgi-seq (DESIGN.md section 5): values,
# formats, exit codes. Usage: check_seq_cli.sh path/to/qmcgi-seq
set -u
seq_bin=$1
failures=0

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

# expect_output "description" "expected text" args...
expect_output() {
    what=$1 expected=$2
    shift 2
    got=$("$seq_bin" "$@" 2>/dev/null)
    status=$?
    [ "$status" -eq 0 ] || fail "$what: exit status $status"
    [ "$got" = "$expected" ] || fail "$what: got '$got', expected '$expected'"
}

# expect_status "description" status args...
expect_status() {
    what=$1 want=$2
    shift 2
    "$seq_bin" "$@" >/dev/null 2>&1
    status=$?
    [ "$status" -eq "$want" ] || fail "$what: exit status $status, expected $want"
}

# expect_number "description" value tolerance args...
expect_number() {
    what=$1 want=$2 tol=$3
    shift 3
    got=$("$seq_bin" "$@" 2>/dev/null) || fail "$what: non-zero exit"
    awk -v g="$got" -v w="$want" -v t="$tol" \
        'BEGIN { d = g - w; if (d < 0) d = -d; exit !(g != "" && d <= t) }' ||
        fail "$what: got '$got', expected $want"
}

nl='
'
# Sobol' point 0 is the origin; then Joe and Kuo's first points.
expect_output "sobol 2-D" "0,0${nl}0.5,0.5${nl}0.75,0.25${nl}0.25,0.75" \
    --kind sobol --dims 2 --count 4
# Halton in bases 2 and 3 by hand (1/3, 2/3, 1/9 as %.17g prints them).
expect_output "halton 2-D" \
    "0,0${nl}0.5,0.33333333333333331${nl}0.25,0.66666666666666663${nl}0.75,0.1111111111111111" \
    --kind halton --dims 2 --count 4
# Hammersley: first coordinate i/N, N = start + count by default.
expect_output "hammersley 2-D" "0,0${nl}0.25,0.5${nl}0.5,0.25${nl}0.75,0.75" \
    --kind hammersley --dims 2 --count 4
expect_output "hammersley --points" "0.125,0.5${nl}0.25,0.25" \
    --kind hammersley --dims 2 --count 2 --start 1 --points 8
expect_output "halton --start" "0.375,0.22222222222222221" \
    --kind halton --dims 2 --count 1 --start 6
# {0, 1/4, 1/2, 3/4}: star discrepancy 1/4; L2-star 1/(sqrt(3) n).
expect_number "star discrepancy" 0.25 1e-15 \
    --kind hammersley --dims 1 --count 4 --discrepancy star
expect_number "l2-star discrepancy" 0.14433756729740643 1e-15 \
    --kind hammersley --dims 1 --count 4 --discrepancy l2star
# Scrambled output depends on the seed, and is reproducible.
a=$("$seq_bin" --kind sobol --dims 3 --count 8 --scramble owen --seed 1)
b=$("$seq_bin" --kind sobol --dims 3 --count 8 --scramble owen --seed 1)
c=$("$seq_bin" --kind sobol --dims 3 --count 8 --scramble owen --seed 2)
[ "$a" = "$b" ] || fail "owen: same seed, different points"
[ "$a" != "$c" ] || fail "owen: different seeds, same points"
lines=$("$seq_bin" --kind eicg --dims 5 --count 10 | wc -l)
[ "$lines" -eq 10 ] || fail "eicg: $lines lines, expected 10"
# Usage errors exit 2, library errors 1.
expect_status "no arguments" 2
expect_status "unknown kind" 2 --kind nope --dims 2 --count 1
expect_status "dims 0" 2 --kind sobol --dims 0 --count 1
expect_status "dims above the maximum" 2 --kind sobol --dims 100000 --count 1
expect_status "negative count" 2 --kind sobol --dims 2 --count -1
expect_status "unknown option" 2 --kind sobol --dims 2 --count 1 --bogus
expect_status "bad scramble" 2 --kind sobol --dims 2 --count 1 --scramble x
expect_status "no scrambling for drand48" 1 --kind drand48 --dims 2 --count 1 --scramble owen
expect_status "past the last Hammersley point" 1 --kind hammersley --dims 2 --count 2 --start 3 --points 4
expect_status "help" 0 --help

if [ "$failures" -ne 0 ]; then
    echo "$failures check(s) failed" >&2
    exit 1
fi
echo "qmcgi-seq: all checks passed"
