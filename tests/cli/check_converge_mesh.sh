#!/bin/sh
# qmcgi-converge on OBJ and PLY scenes, read as qmcgi-render reads them
# (qmc_scene_load, by the extension) with --unit / --scale.
#
# The OBJ is the paper's furnace written by hand: the six inward faces of
# a cube of 100 units, given as centimetres (--unit cm: the unit cube),
# one one-sided material of rho_d = 1/2 and emission L0 = 1/2, so that the
# exact radiance is L0 / (1 - rho_d) = 1 on every element. The reference
# file is that analytic solution (every element 1, 1, 1), not a run.
# Usage: check_converge_mesh.sh path/to/qmcgi-converge
set -u
bin=$1
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

# expect_fail "description" status "text on stderr" args...
expect_fail() {
    what=$1 want=$2 text=$3
    shift 3
    "$bin" "$@" >/dev/null 2>"$tmp/err"
    status=$?
    [ "$status" -eq "$want" ] ||
        fail "$what: exit status $status, expected $want ($(cat "$tmp/err"))"
    grep -qF -- "$text" "$tmp/err" || fail "$what: stderr is '$(cat "$tmp/err")'"
}

cat >"$tmp/furnace.mtl" <<'MTL'
newmtl glow
Kd 0.5 0.5 0.5
Ke 0.5 0.5 0.5
MTL
# counter-clockwise seen from inside: the emitting side faces in
cat >"$tmp/furnace.obj" <<'OBJ'
mtllib furnace.mtl
v 0 0 0
v 100 0 0
v 100 100 0
v 0 100 0
v 0 0 100
v 100 0 100
v 100 100 100
v 0 100 100
usemtl glow
f 1 2 3 4
f 5 8 7 6
f 1 5 6 2
f 4 3 7 8
f 1 4 8 5
f 2 6 7 3
OBJ
printf '# the exact solution: L = 1 everywhere\nk,r,g,b\n' >"$tmp/exact.csv"
for k in 0 1 2 3 4 5; do echo "$k,1,1,1" >>"$tmp/exact.csv"; done

# Delta_w against the analytic solution after 20000 paths under Russian
# roulette (unbiased): about 0.004-0.009 for these samplers; a lost light,
# a wrong rho_d or a wrongly wound face would give tens of percent.
"$bin" --scene "$tmp/furnace.obj" --unit cm --reference "$tmp/exact.csv" \
    --samplers sobol:owen,halton,drand48 --M rr --eps 0 --max-paths 20000 \
    --format csv >"$tmp/obj.csv" 2>"$tmp/err" ||
    fail "OBJ furnace: exit status $? ($(cat "$tmp/err"))"
awk -F, 'NR > 1 { n++; if (!($6 >= 0 && $6 < 0.03) || $3 != 20000) bad = 1 }
         END { exit bad || n != 3 }' "$tmp/obj.csv" ||
    fail "OBJ furnace against L = 1: $(cat "$tmp/obj.csv")"

# The unit is applied: meshed into elements of at most 0.5 m, the cube
# read as centimetres (1 m) has 2 x 2 elements per face (as 1 m, 100 m
# would give 200 x 200 elements per face); --scale 0.01 is the same.
for u in "--unit cm" "--scale 0.01" "--scale=0.01"; do
    # shellcheck disable=SC2086
    "$bin" --scene "$tmp/furnace.obj" $u --element-size 0.5 \
        --make-reference "$tmp/m.csv" --paths 1000 >/dev/null 2>"$tmp/err" ||
        fail "$u meshed: $(cat "$tmp/err")"
    n=$(grep -c '^[0-9]' "$tmp/m.csv")
    [ "$n" -eq 24 ] || fail "$u --element-size 0.5: $n elements, expected 24"
done
# the unit cube given in metres meshes the same
sed 's/100/1/g' "$tmp/furnace.obj" >"$tmp/m1.obj"
cp "$tmp/furnace.mtl" "$tmp/m1.mtl"
sed -i 's/furnace.mtl/m1.mtl/' "$tmp/m1.obj"
"$bin" --scene "$tmp/m1.obj" --element-size 0.5 --make-reference \
    "$tmp/m1.csv" --paths 1000 >/dev/null 2>"$tmp/err" ||
    fail "OBJ in metres: $(cat "$tmp/err")"
[ "$(grep -c '^[0-9]' "$tmp/m1.csv")" -eq 24 ] || fail "OBJ in metres: elements"

# A PLY loads (it has no materials, hence no light: said after loading),
# and a broken one is reported at its line and column.
# (the unit square, as millimetres)
sed 's/^1 /1000 /; s/ 1 0$/ 1000 0/' "$(dirname "$0")/square.ply" >"$tmp/sq.ply"
expect_fail "PLY" 1 "sq.ply: the scene has no light source" \
    --scene "$tmp/sq.ply" --unit mm
sed 's/^4 0 1 2 3$/4 0 1 2 9/' "$tmp/sq.ply" >"$tmp/bad.ply"
expect_fail "broken PLY" 1 "bad.ply:15:9: element 'face' 0: a vertex index past the last vertex" \
    --scene "$tmp/bad.ply"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n' >"$tmp/bad.obj"
expect_fail "broken OBJ" 1 "bad.obj:4:7: vertex index 4 out of range" \
    --scene "$tmp/bad.obj"
cp "$tmp/sq.ply" "$tmp/sq.stl"
expect_fail "unknown format" 1 "must end in .mgf, .obj or .ply" \
    --scene "$tmp/sq.stl"

# The unit's errors name the option, before anything is read.
expect_fail "scale 0" 2 "--scale 0: must be metres per unit of the file" \
    --scene "$tmp/furnace.obj" --scale 0
expect_fail "scale -1" 2 "--scale -1: must be" --scene "$tmp/furnace.obj" \
    --scale -1
expect_fail "scale nan" 2 "--scale nan: must be" --scene "$tmp/furnace.obj" \
    --scale nan
expect_fail "unit yd" 2 "--unit yd: must be m, cm, mm, in or ft" \
    --scene "$tmp/furnace.obj" --unit yd
expect_fail "unit and scale" 2 "--scale 2: cannot be given with --unit" \
    --scene "$tmp/furnace.obj" --unit cm --scale 2
expect_fail "unit on the furnace" 2 "--unit mm: only an OBJ or PLY scene" \
    --scene furnace --unit mm
expect_fail "unit on MGF" 2 "--unit in: only an OBJ or PLY scene" \
    --scene "$tmp/none.mgf" --unit in

# --help (and so the man page, made from it) names both options
"$bin" --help >"$tmp/help" 2>&1
grep -qF -- "--unit m|cm|mm|in|ft" "$tmp/help" && grep -qF -- "--scale S" "$tmp/help" ||
    fail "--help does not list --unit and --scale"

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "qmcgi-converge on OBJ and PLY: all checks passed"
