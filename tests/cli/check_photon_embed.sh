#!/bin/sh
# photon-embed, the photon map code sample: strict numbers, a bounded
# photon count, --help, and no file left anywhere unless one is named.
# Usage: check_photon_embed.sh path/to/photon-embed
set -u
bin=$1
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
    (cd "$tmp/cwd" && "$bin" "$@" >/dev/null 2>"$tmp/msg")
    status=$?
    [ "$status" -eq "$want" ] || fail "$what: exit status $status, expected $want"
}
mkdir "$tmp/cwd" "$tmp/t"
export TMPDIR="$tmp/t"
# numbers: the whole argument or nothing, 1..100000000 (no huge allocation)
expect_status "1e9" 2 1e9
grep -q "PHOTONS '1e9' must be a whole number, 1..100000000" "$tmp/msg" ||
    fail "1e9 message: $(cat "$tmp/msg")"
expect_status "12abc" 2 12abc
expect_status "0" 2 0
expect_status "-5" 2 -5
expect_status "20 digits" 2 99999999999999999999
expect_status "above the bound" 2 100000001
expect_status "unknown option" 2 --bogus
expect_status "three arguments" 2 10 a b
expect_status "help" 0 --help
(cd "$tmp/cwd" && "$bin" --help) | grep -q "^Usage: photon-embed \[PHOTONS\] \[FILE\]" ||
    fail "--help usage line"
expect_status "version" 0 --version
# a run: the estimates, and no file in the working directory or $TMPDIR
(cd "$tmp/cwd" && "$bin" 20000 > "$tmp/out") || fail "photon-embed 20000"
grep -q "^saved the map and loaded [0-9]* photons back (balanced: 1)$" "$tmp/out" ||
    fail "round trip: $(cat "$tmp/out")"
[ -z "$(ls -A "$tmp/cwd")" ] || fail "files left in the working directory: $(ls -A "$tmp/cwd")"
[ -z "$(ls -A "$tmp/t")" ] || fail "temporary files left: $(ls -A "$tmp/t")"
# a named file is kept
(cd "$tmp/cwd" && "$bin" 20000 "$tmp/map.qpm" > "$tmp/out") || fail "with FILE"
[ -s "$tmp/map.qpm" ] || fail "FILE not written"
[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "photon-embed: all checks passed"
