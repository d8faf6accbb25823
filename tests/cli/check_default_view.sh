#!/bin/sh
# The default view of qmcgi-render: every example scene, and every shared
# MGF scene that is present, with no view flags. The view qmcgi-render
# prints (as -vp/-vd/-vu/-vh/-vv flags) is given to view_coverage, which
# casts the renderer's own camera rays (qmc_gi_pick) through every pixel
# centre: at least 80 % of the pixels must see geometry. Then one render
# without view flags: its report holds the same view and a coverage that
# agrees with view_coverage's.
# Usage: check_default_view.sh qmcgi-render view_coverage SOURCE_DIR SHARED_DIR
set -u
render=$1
cover=$2
src=$3
shared=$4
failures=0
checked=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

# the flags of the "view -vp ..." line on stderr
view_of() {
    sed -n 's/^qmcgi-render: view \(-vp .*\)$/\1/p' "$1"
}

check_scene() {
    scene=$1
    if ! "$render" "$scene" -o "$tmp/v.png" -x 64 -y 64 --quiet --dry-run \
        2> "$tmp/err"; then
        fail "$scene: --dry-run failed: $(cat "$tmp/err")"
        return
    fi
    flags=$(view_of "$tmp/err")
    [ -n "$flags" ] || { fail "$scene: no view printed"; return; }
    # shellcheck disable=SC2086
    share=$("$cover" "$scene" 64 64 $flags) || { fail "$scene: view_coverage"; return; }
    awk -v s="$share" 'BEGIN { exit !(s >= 0.80) }' ||
        fail "$scene: $share of the pixels see geometry with $flags"
    echo "$scene: $share ($flags)"
    checked=$((checked + 1))
}

for s in cbox furnace gallery examp1 blinds20c; do
    check_scene "$src/examples/scenes/$s.mgf"
done
for s in cornell/cbox radiance/examp1 radiance/blinds20c renderpark/cube \
    renderpark/corridor renderpark/soda renderpark/office3/office \
    renderpark/hospital/main; do
    if [ -f "$shared/scenes/$s.mgf" ]; then
        check_scene "$shared/scenes/$s.mgf"
    else
        echo "not present: $shared/scenes/$s.mgf"
    fi
done
[ "$checked" -ge 5 ] || fail "only $checked scenes checked"

# a render with no view flags: the report's camera is the printed view,
# and its coverage is view_coverage's
cbox="$src/examples/scenes/cbox.mgf"
"$render" "$cbox" -o "$tmp/c.hdr" -x 32 -y 32 --single-pass --paths 2000 \
    --spp 1 --threads 2 --report "$tmp/c.json" 2> "$tmp/err" ||
    fail "cbox render: $(cat "$tmp/err")"
flags=$(view_of "$tmp/err")
# shellcheck disable=SC2086
share=$("$cover" "$cbox" 32 32 $flags)
cov=$(sed -n 's/^  "coverage": \(.*\),$/\1/p' "$tmp/c.json")
awk -v a="$share" -v b="$cov" 'BEGIN { d = a - b; exit !(d < 0.01 && d > -0.01) }' ||
    fail "report coverage $cov, view_coverage $share"
vp=$(echo "$flags" | awk '{ print $2 + 0, $3 + 0, $4 + 0 }')
rvp=$(sed -n 's/^  "camera": {"vp": \[\([^]]*\)\].*/\1/p' "$tmp/c.json" |
    awk -F', ' '{ printf "%.9g %.9g %.9g\n", $1, $2, $3 }' |
    awk '{ print $1 + 0, $2 + 0, $3 + 0 }')
[ "$vp" = "$rvp" ] || fail "report vp '$rvp', printed '$vp'"
grep -q '"view": "chosen: ' "$tmp/c.json" || fail "report does not say the view was chosen"

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "default view: $checked scenes, all see geometry on >= 80 % of the pixels"
