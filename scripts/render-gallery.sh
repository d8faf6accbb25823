#!/bin/sh
# Render every example scene and, when ../shared/scenes is present, the
# shared ones, at 512 x 512 into docs/renders/, with a table of the times
# (docs/renders/times.md): one pass each (--single-pass) with the scene's
# own elements (--elements none), the solver as qmc_gi_render runs it.
# usage: render-gallery.sh BUILD_DIR [SHARED_DIR]
set -eu
b=${1:-build/release}
shared=${2:-../shared/scenes}
render="$b/examples/qmcgi-render"
out=docs/renders
mkdir -p "$out"
table="$out/times.md"
{
    echo "| scene | view | paths | particle pass s | render s | rays (M) | effects |"
    echo "|---|---|---|---|---|---|---|"
} > "$table.tmp"

one() { # name file view...
    name=$1 file=$2
    shift 2
    [ -f "$file" ] || { echo "skip $name: $file not found"; return 0; }
    echo "== $name"
    "$render" "$file" -o "$out/$name.png" -x 512 -y 512 --threads 2 \
        --single-pass --elements none \
        --report "$out/$name.json" "$@"
    python3 - "$out/$name.json" "$name" "$*" >> "$table.tmp" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
e = ", ".join(k for k, v in r["effects"].items() if v)
s = r["seconds_by_phase"]
print("| %s | `%s` | %d | %.2f | %.1f | %.2f | %s |" % (
    sys.argv[2], sys.argv[3], r["paths"], s["paths"] + s["reduce"] + s["balance"],
    s["render"], r["render_rays"] / 1e6, e))
PY
}

one cbox examples/scenes/cbox.mgf -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 39.3
one furnace examples/scenes/furnace.mgf -vd 0 1 0 -vu 0 0 1 -vh 90
one gallery examples/scenes/gallery.mgf -vp 2 1.5 3.9 -vd 0 -0.1 -1 -vu 0 1 0 -vh 60
one examp1 examples/scenes/examp1.mgf -vp 0 -1.2 -0.5 -vd 0 1.2 0.5 -vu 0 0 1 -vh 60
one cube "$shared/renderpark/cube.mgf" -vd 1 0.3 -0.1 -vu 0 0 1 -vh 80
one corridor "$shared/renderpark/corridor.mgf" -vd 1 0 0 -vu 0 0 1 -vh 70
one office "$shared/renderpark/office3/office.mgf" -vd 1 0 0 -vu 0 1 0 -vh 70
one soda "$shared/renderpark/soda.mgf" -vd 0 0 -1 -vu 0 1 0 -vh 70
one hospital "$shared/renderpark/hospital/main.mgf" -vd 1 0.2 0 -vu 0 0 1 -vh 70
mv "$table.tmp" "$table"
rm -f "$out"/*.json
echo "written: $out/*.png and $table"
