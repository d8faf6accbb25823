#!/bin/sh
# The command-line contract of qmcgi-render (DESIGN.md section 5) and of
# qmcgi-hdr-diff: exit codes, the report's fields, the element options,
# and the furnace, whose image is 1 everywhere (L0 = rho_d = 1/2).
# Usage: check_render_cli.sh qmcgi-render qmcgi-hdr-diff SOURCE_DIR
set -u
render=$1
diff=$2
src=$3
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
furnace="$src/examples/scenes/furnace.mgf"
view="-x 24 -y 24 -vp 0.5 0.05 0.5 -vd 0 1 0 -vu 0 0 1 -vh 100 --threads 2"

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

expect_status() {
    what=$1 want=$2
    shift 2
    "$render" "$@" >/dev/null 2>&1
    status=$?
    [ "$status" -eq "$want" ] || fail "$what: exit status $status, expected $want"
}

# usage errors: 2
expect_status "no output" 2 "$furnace"
expect_status "bad output type" 2 "$furnace" -o "$tmp/x.jpg"
expect_status "unknown option" 2 "$furnace" -o "$tmp/x.hdr" --bogus
expect_status "negative element edge" 2 "$furnace" -o "$tmp/x.hdr" --elements -1
expect_status "edge and count together" 2 "$furnace" -o "$tmp/x.hdr" \
    --elements 0.5 --element-count 100
expect_status "bad indirect mode" 2 "$furnace" -o "$tmp/x.hdr" --indirect nope
expect_status "gather 0" 2 "$furnace" -o "$tmp/x.hdr" --gather 0
expect_status "bad method" 2 "$furnace" -o "$tmp/x.hdr" --method nope
expect_status "zero time budget" 2 "$furnace" -o "$tmp/x.hdr" --time 0
expect_status "negative target" 2 "$furnace" -o "$tmp/x.hdr" --target-error -1
expect_status "error image not .hdr" 2 "$furnace" -o "$tmp/x.hdr" \
    --error-image "$tmp/e.png"
expect_status "zero passes" 2 "$furnace" -o "$tmp/x.hdr" --passes 0
# failures: 1
expect_status "missing scene" 1 "$tmp/none.mgf" -o "$tmp/x.hdr"

# value of a report field: report FIELD
field() {
    sed -n "s/^  \"$2\": \\(.*\\),\$/\\1/p" "$1"
}

# by passes (the default) to a target: the report says how it stopped and
# what it estimates, and the error image is written; the path tracer too
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/t.hdr" $view --elements 0.5 --eps 0 \
    --paths 5000 --target-error 0.2 --error-image "$tmp/t-err.hdr" \
    --report "$tmp/t.json" 2>/dev/null || fail "render to a target"
[ "$(field "$tmp/t.json" stop)" = '"target"' ] ||
    fail "stop: $(field "$tmp/t.json" stop)"
awk -v e="$(field "$tmp/t.json" estimated_rmse)" 'BEGIN { exit !(e > 0 && e <= 0.2) }' ||
    fail "estimated_rmse $(field "$tmp/t.json" estimated_rmse) above the target"
[ -s "$tmp/t-err.hdr" ] || fail "no error image"
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/pt.hdr" $view --method path --passes 3 \
    --target-error 0 --report "$tmp/pt.json" 2>/dev/null ||
    fail "path tracer render"
[ "$(field "$tmp/pt.json" method)" = '"path"' ] && [ "$(field "$tmp/pt.json" passes)" = 3 ] &&
    [ "$(field "$tmp/pt.json" stop)" = '"passes"' ] || fail "path tracer report"
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/e.hdr" $view --elements 0.5 --eps 0 --single-pass \
    --paths 40000 --report "$tmp/e.json" 2>/dev/null ||
    fail "furnace render with elements"
[ "$(field "$tmp/e.json" elements)" = 24 ] ||
    fail "--elements 0.5 gives 24 elements, report says $(field "$tmp/e.json" elements)"
[ "$(field "$tmp/e.json" element_max_edge)" = 0.5 ] ||
    fail "element_max_edge $(field "$tmp/e.json" element_max_edge)"
[ "$(field "$tmp/e.json" indirect)" = '"elements"' ] || fail "indirect mode"
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/p.hdr" $view --indirect photons --gather 32 --single-pass \
    --elements 0.5 \
    --eps 0 --paths 40000 --report "$tmp/p.json" 2>/dev/null ||
    fail "furnace render without elements"
[ "$(field "$tmp/p.json" indirect)" = '"photons"' ] || fail "photons mode"

# the furnace's mean pixel is 1 in both modes (the mean of each image is
# read from hdr-diff's output), and the two agree pixel by pixel
out=$("$diff" "$tmp/e.hdr" "$tmp/p.hdr") || fail "diff e p"
echo "$out" | awk '{ if ($8 < 0.97 || $8 > 1.03 || $10 < 0.97 || $10 > 1.03) exit 1 }' ||
    fail "furnace means: $out"
echo "$out" | awk '{ if ($4 > 0.05) exit 1 }' || fail "modes differ: $out"
# qmcgi-hdr-diff: usage and unreadable files
"$diff" "$tmp/e.hdr" >/dev/null 2>&1
[ $? -eq 2 ] || fail "hdr-diff usage"
"$diff" "$tmp/e.hdr" "$tmp/none.hdr" >/dev/null 2>&1
[ $? -eq 1 ] || fail "hdr-diff missing file"

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "qmcgi-render command line: all checks passed"
