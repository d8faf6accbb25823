#!/bin/sh
# Render every example scene and, when ../shared/scenes is present, every
# shared MGF scene with no view flags at all, into docs/renders/default/,
# with a table (docs/renders/default/views.md) of the view qmcgi-render
# chose, printed as flags, and the share of the pixels that see geometry
# (the report's "coverage"). One pass each (--single-pass) with the
# scene's own elements (--elements none). A scene without light sources
# cannot be rendered; its view is checked with --dry-run instead.
# usage: default-views.sh BUILD_DIR [SHARED_DIR]
set -eu
b=${1:-build/release}
shared=${2:-../shared/scenes}
render="$b/examples/qmcgi-render"
out=docs/renders/default
size=256
mkdir -p "$out"
table="$out/views.md"
{
    echo "Rendered by \`scripts/default-views.sh\` at commit $(git rev-parse --short HEAD)" \
        "($(git log -1 --format=%cs)), $size x $size, no view flags."
    echo
    echo "| scene | the view qmcgi-render chose | pixels that see geometry | loader warnings |"
    echo "|---|---|---|---|"
} > "$table.tmp"

one() { # name file
    name=$1 file=$2
    [ -f "$file" ] || { echo "skip $name: $file not found"; return 0; }
    echo "== $name"
    if ! "$render" "$file" -o "$out/$name.png" -x $size -y $size --threads 1 \
        --single-pass --elements none --quiet \
        --report "$out/$name.json" 2> "$out/$name.log"; then
        cat "$out/$name.log"
        # no light source: the view alone
        "$render" "$file" -o "$out/$name.png" -x $size -y $size --quiet \
            --dry-run 2> "$out/$name.log"
        rm -f "$out/$name.png"
    fi
    python3 - "$out/$name.json" "$name" "$out/$name.log" >> "$table.tmp" <<'PY'
import json, os, sys
log = open(sys.argv[3]).read().splitlines()
flags = [l.split(" view ", 1)[1] for l in log if " view -vp " in l][0]
if os.path.exists(sys.argv[1]):
    r = json.load(open(sys.argv[1]))
    print("| %s | `%s` | %.1f %% | %d |" % (
        sys.argv[2], flags, 100 * r["coverage"], r["warnings"]))
else:
    how = [l for l in log if "% of the rays" in l][0]
    pct = how.split(" % of the rays")[0].rsplit(" ", 1)[1]
    warn = [l for l in log if " warnings (not shown" in l]
    n = warn[0].split(": ")[2].split(" ")[0] if warn else "0"
    print("| %s | `%s` | %s %% (48 x 48 rays; no light source, not rendered) | %s |"
          % (sys.argv[2], flags, pct, n))
PY
    rm -f "$out/$name.json" "$out/$name.log"
}

one cbox examples/scenes/cbox.mgf
one furnace examples/scenes/furnace.mgf
one gallery examples/scenes/gallery.mgf
one examp1 examples/scenes/examp1.mgf
one blinds20c examples/scenes/blinds20c.mgf
one shared-cbox "$shared/cornell/cbox.mgf"
one cube "$shared/renderpark/cube.mgf"
one corridor "$shared/renderpark/corridor.mgf"
one office "$shared/renderpark/office3/office.mgf"
one soda "$shared/renderpark/soda.mgf"
one hospital "$shared/renderpark/hospital/main.mgf"
mv "$table.tmp" "$table"
echo "written: $out/*.png and $table"
