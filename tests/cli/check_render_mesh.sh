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
cp "$(dirname "$0")/square.ply" "$tmp/sq.ply"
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

# --unit / --scale: the square as 1000 mm is the 1 m square, so the view
# chosen from it is the same, to the digit; the report records the
# scale; bad values and a unit for an MGF scene are usage errors that
# name the option, before anything is read.
sed 's/^1 /1000 /; s/ 1 0$/ 1000 0/' "$tmp/sq.ply" >"$tmp/mm.ply"
"$render" "$tmp/sq.ply" -o "$tmp/sq.hdr" --dry-run 2>"$tmp/m.err" ||
    fail "dry run in m: $(cat "$tmp/m.err")"
"$render" "$tmp/mm.ply" -o "$tmp/sq.hdr" --dry-run --unit mm 2>"$tmp/mm.err" ||
    fail "dry run in mm: $(cat "$tmp/mm.err")"
"$render" "$tmp/mm.ply" -o "$tmp/sq.hdr" --dry-run --scale 0.001 \
    2>"$tmp/s.err" || fail "dry run with --scale: $(cat "$tmp/s.err")"
"$render" "$tmp/mm.ply" -o "$tmp/sq.hdr" --dry-run 2>"$tmp/big.err" ||
    fail "dry run in m of the big square: $(cat "$tmp/big.err")"
view_m=$(grep ': view -vp' "$tmp/m.err")
[ -n "$view_m" ] || fail "no view printed: $(cat "$tmp/m.err")"
[ "$(grep ': view -vp' "$tmp/mm.err")" = "$view_m" ] ||
    fail "--unit mm: $(grep ': view -vp' "$tmp/mm.err"), in m: $view_m"
[ "$(grep ': view -vp' "$tmp/s.err")" = "$view_m" ] ||
    fail "--scale 0.001: $(grep ': view -vp' "$tmp/s.err"), in m: $view_m"
[ "$(grep ': view -vp' "$tmp/big.err")" != "$view_m" ] ||
    fail "the 1000 m square is seen as the 1 m one"
# a lit OBJ in centimetres: its report names the scale
printf 'newmtl glow\nKd 0.5\nKe 1 1 1\n' >"$tmp/lamp.mtl"
printf 'mtllib lamp.mtl\nv 0 0 0\nv 100 0 0\nv 100 100 0\nv 0 100 0\nusemtl glow\nf 1 2 3 4\n' \
    >"$tmp/lamp.obj"
"$render" "$tmp/lamp.obj" --unit cm -o "$tmp/lamp.hdr" -x 8 -y 8 \
    --single-pass --paths 200 --report "$tmp/lamp.json" 2>"$tmp/err" ||
    fail "lamp OBJ in cm: $(cat "$tmp/err")"
grep -q '"scene_scale": 0.01,' "$tmp/lamp.json" ||
    fail "report: $(grep scene_scale "$tmp/lamp.json")"
for bad in "--scale 0|--scale 0: must be metres per unit of the file" \
           "--scale -2|--scale -2: must be" "--scale inf|--scale inf: must be" \
           "--unit km|--unit km: must be m, cm, mm, in or ft"; do
    args=${bad%%|*} text=${bad#*|}
    # shellcheck disable=SC2086
    "$render" "$tmp/sq.ply" -o "$tmp/x.hdr" $args 2>"$tmp/err"
    status=$?
    [ "$status" -eq 2 ] && grep -qF -- "$text" "$tmp/err" ||
        fail "$args: exit status $status, '$(cat "$tmp/err")'"
done
"$render" "$tmp/sq.ply" -o "$tmp/x.hdr" --unit cm --scale 0.01 2>"$tmp/err"
[ $? -eq 2 ] && grep -qF -- "--scale 0.01: cannot be given with --unit" "$tmp/err" ||
    fail "--unit with --scale: '$(cat "$tmp/err")'"
"$render" "$tmp/none.mgf" -o "$tmp/x.hdr" --unit cm 2>"$tmp/err"
[ $? -eq 2 ] && grep -qF -- "--unit cm: only an OBJ or PLY scene has a unit to set" \
    "$tmp/err" || fail "--unit on MGF: '$(cat "$tmp/err")'"

# --help (and so the man page, made from it) names both options
"$render" --help >"$tmp/help" 2>&1
grep -qF -- "--unit m|cm|mm|in|ft" "$tmp/help" && grep -qF -- "--scale S" "$tmp/help" ||
    fail "--help does not list --unit and --scale"

if [ "$failures" -ne 0 ]; then
    echo "$failures check(s) failed" >&2
    exit 1
fi
echo "qmcgi-render mesh formats: all checks passed"
