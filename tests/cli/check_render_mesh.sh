#!/bin/sh
# qmcgi-render on mesh formats: the shared Cornell box in OBJ+MTL renders
# with its light (the brightest pixel is the light's Ke 17 12 4, whose
# Rec. 709 luminance is 12.485, to the RGBE rounding), a PLY loads, and
# errors name file:line:column.
# Usage: check_render_mesh.sh qmcgi-render qmcgi-hdr-diff SHARED_DIR
set -u
render=$1
diff=$2
shared=$3
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

# a black 32 x 32 picture (flat scanlines) to measure against
printf '#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 32\n' >"$tmp/black.hdr"
head -c 4096 /dev/zero >>"$tmp/black.hdr"

# (the shared scenes are not part of the project: without them, skipped)
if [ -f "$shared/scenes/meshes/CornellBox-Original.obj" ]; then
"$render" "$shared/scenes/meshes/CornellBox-Original.obj" -o "$tmp/cb.hdr" \
    -x 32 -y 32 -vp 0 1 3.4 -vd 0 0 -1 -vu 0 1 0 -vh 45 --paths 5000 \
    --elements 0.2 --passes 1 --threads 2 2>"$tmp/err" ||
    fail "Cornell box OBJ: $(cat "$tmp/err")"
out=$("$diff" "$tmp/cb.hdr" "$tmp/black.hdr")
max=$(echo "$out" | awk '{ print $6 }')
mean=$(echo "$out" | awk '{ print $8 }')
awk -v m="$max" 'BEGIN { exit !(m > 12.485 * 0.98 && m < 12.485 * 1.02) }' ||
    fail "Cornell box OBJ: brightest pixel $max, the light is 12.485"
awk -v m="$mean" 'BEGIN { exit !(m > 0.05 && m < 1) }' ||
    fail "Cornell box OBJ: mean luminance $mean (walls unlit?)"
else
    echo "not present: $shared/scenes/meshes/CornellBox-Original.obj"
fi

# a PLY square loads (PLY has no materials, so no light: the solver then
# refuses the scene, which it can only say once the file has loaded)
cat >"$tmp/sq.ply" <<'PLY'
ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 1
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
4 0 1 2 3
PLY
"$render" "$tmp/sq.ply" -o "$tmp/sq.hdr" -x 8 -y 8 -vp 0.5 0.5 2 \
    -vd 0 0 -1 -vu 0 1 0 --passes 1 --paths 100 2>"$tmp/err"
grep -q "sq.ply: the scene has no light source" "$tmp/err" ||
    fail "PLY square: $(cat "$tmp/err")"

# errors: file:line:column, and the formats named for an unknown one
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n' >"$tmp/bad.obj"
"$render" "$tmp/bad.obj" -o "$tmp/x.hdr" 2>"$tmp/err" && fail "bad OBJ loaded"
grep -q "bad.obj:4:7: vertex index 4 out of range" "$tmp/err" ||
    fail "bad OBJ message: $(cat "$tmp/err")"
cp "$tmp/sq.ply" "$tmp/sq.stl"
"$render" "$tmp/sq.stl" -o "$tmp/x.hdr" 2>"$tmp/err" && fail ".stl loaded"
grep -q "must end in .mgf, .obj or .ply" "$tmp/err" ||
    fail "unknown format message: $(cat "$tmp/err")"

if [ "$failures" -ne 0 ]; then
    echo "$failures check(s) failed" >&2
    exit 1
fi
echo "qmcgi-render mesh formats: all checks passed"
