#!/bin/sh
# qmcgi-render's .exr, .pfm and .hdr output as outside tools see it:
# OpenEXR's exrheader reads the .exr header (R, G, B float channels, the
# data window of the -x/-y size) and exrcheck reads all of it; the .hdr
# has rpict's VIEW= line and a SOFTWARE= line; a failed write leaves a
# symlinked -o path and its target alone.
# Usage: check_exr.sh qmcgi-render SOURCE_DIR
# Exit 77 (skipped) when exrheader is not installed or the build has no
# OpenEXR.
set -u
render=$1
src=$2
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
furnace="$src/examples/scenes/furnace.mgf"
view="-x 24 -y 16 -vp 0.5 0.05 0.5 -vd 0 1 0 -vu 0 0 1 -vh 100 --passes 1 --paths 2000"

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

command -v exrheader >/dev/null 2>&1 || { echo "no exrheader: skipped"; exit 77; }
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/a.exr" $view 2>"$tmp/err"
if grep -q "no OpenEXR support" "$tmp/err"; then
    echo "built without OpenEXR: skipped"
    exit 77
fi
[ -s "$tmp/a.exr" ] || fail "no .exr written: $(cat "$tmp/err")"
exrheader "$tmp/a.exr" >"$tmp/h" 2>&1 || fail "exrheader: $(cat "$tmp/h")"
for c in R G B; do
    grep -q "^ *$c, 32-bit floating-point, sampling 1 1" "$tmp/h" ||
        fail "exrheader shows no float channel $c: $(cat "$tmp/h")"
done
grep -q "dataWindow (type box2i): (0 0) - (23 15)" "$tmp/h" ||
    fail "data window: $(grep dataWindow "$tmp/h")"
if command -v exrcheck >/dev/null 2>&1; then
    exrcheck "$tmp/a.exr" >"$tmp/c" 2>&1 || fail "exrcheck: $(cat "$tmp/c")"
fi

# .hdr: the view as rpict writes it (vv derived for square pixels)
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/a.hdr" $view 2>/dev/null || fail ".hdr render"
grep -a -q "^VIEW= -vtv -vp 0.5 0.05 0.5 -vd 0 1 0 -vu 0 0 1 -vh 100 -vv [0-9.]* -vo 0 -va 0 -vs 0 -vl 0$" "$tmp/a.hdr" ||
    fail "VIEW= line: $(grep -a '^VIEW=' "$tmp/a.hdr")"
grep -a -q "^SOFTWARE= libqmcgi [0-9]*\.[0-9]*\.[0-9]*$" "$tmp/a.hdr" ||
    fail "SOFTWARE= line: $(grep -a '^SOFTWARE=' "$tmp/a.hdr")"

# a .pfm starts with its magic and size
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/a.pfm" $view 2>/dev/null || fail ".pfm render"
[ "$(head -c 10 "$tmp/a.pfm" | tr '\n' ' ')" = "PF 24 16 -" ] ||
    fail ".pfm header: $(head -c 12 "$tmp/a.pfm" | od -c | head -1)"

# a symlinked -o in a folder the render cannot write: the failure leaves
# the link and its target
mkdir "$tmp/ro"
echo keep >"$tmp/ro/target.hdr"
ln -s target.hdr "$tmp/ro/out.hdr"
if [ "$(id -u)" -ne 0 ]; then
    chmod 555 "$tmp/ro"
    # shellcheck disable=SC2086
    "$render" "$furnace" -o "$tmp/ro/out.hdr" $view 2>/dev/null &&
        fail "write into a read-only folder succeeded"
    chmod 755 "$tmp/ro"
    [ -L "$tmp/ro/out.hdr" ] || fail "the -o symlink is gone"
    [ "$(cat "$tmp/ro/target.hdr")" = keep ] || fail "the link's target changed"
fi
# written through the link: the link stays, the target is the picture
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/ro/out.hdr" $view 2>/dev/null || fail "render through a link"
[ -L "$tmp/ro/out.hdr" ] || fail "the -o symlink was replaced"
head -c 10 "$tmp/ro/target.hdr" | grep -q "#?RADIANCE" || fail "target not written"
[ "$(ls "$tmp/ro" | wc -l)" -eq 2 ] || fail "stray files: $(ls "$tmp/ro")"

if [ "$failures" -ne 0 ]; then
    echo "$failures check(s) failed" >&2
    exit 1
fi
echo "picture output: all checks passed"
