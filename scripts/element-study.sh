#!/bin/sh
# Surface elements against paths, seconds and image error, and the
# element-free mode, on the Cornell box and the furnace: writes
# docs/elements/*.png and docs/elements/table.md.
# usage: element-study.sh BUILD_DIR
set -eu
b=${1:-build/release}
render="$b/examples/qmcgi-render"
diff="$b/examples/qmcgi-hdr-diff"
out=docs/elements
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
cbox=examples/scenes/cbox.mgf
furnace=examples/scenes/furnace.mgf
view="-vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 39.3"
size="-x 384 -y 384"

field() { # JSON file, python expression on r
    python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print($2)" "$1"
}

# 1. Paths to the same eps against the element count (particle pass only).
{
    echo "| scene | eps | elements | paths | particle pass s |"
    echo "|---|---|---|---|---|"
    for n in 0 100 300 1000 3000 10000; do
        m=""; [ "$n" = 0 ] || m="--element-count $n"
        # shellcheck disable=SC2086
        "$render" $cbox -o "$tmp/x.hdr" --single-pass -x 8 -y 8 $m --eps 0.0001 \
            --paths 8000000 --threads 2 --report "$tmp/p.json" 2>/dev/null
        echo "| cbox | 1e-4 | $(field "$tmp/p.json" 'r["elements"]') |" \
             "$(field "$tmp/p.json" 'r["paths"]') |" \
             "$(field "$tmp/p.json" '"%.2f" % (r["seconds_by_phase"]["paths"] + r["seconds_by_phase"]["reduce"])') |"
    done
    for e in 1 0.5 0.25 0.125 0.0625; do
        "$render" $furnace -o "$tmp/x.hdr" --single-pass -x 8 -y 8 --elements $e --eps 0.004 \
            --paths 8000000 --threads 2 --report "$tmp/p.json" 2>/dev/null
        echo "| furnace | 4e-3 | $(field "$tmp/p.json" 'r["elements"]') |" \
             "$(field "$tmp/p.json" 'r["paths"]') |" \
             "$(field "$tmp/p.json" '"%.2f" % (r["seconds_by_phase"]["paths"] + r["seconds_by_phase"]["reduce"])') |"
    done
} > "$tmp/paths.md"

# 2. Images: coarse, medium, fine elements and the element-free mode, all
# from the same 10^6 paths, against a long reference run (the finest
# elements, 8 million paths). Every image takes the same pixel samples and
# 16 shadow rays a sample, so that what differs is the indirect term (the
# meshing of the lamp changes which points the shadow rays go to; the 16
# rays keep that noise below the differences measured).
one() { # name, options...
    name=$1
    shift
    # shellcheck disable=SC2086
    "$render" $cbox -o "$tmp/$name.hdr" --single-pass $size $view --direct 16 "$@" \
        --threads 2 --report "$tmp/$name.json" 2>/dev/null
    "$render" $cbox -o "$out/$name.png" --single-pass $size $view --direct 16 "$@" \
        --threads 2 --exposure 0.00002 2>/dev/null
}
one reference --element-count 12000 --eps 0 --paths 8000000
one coarse --eps 0 --paths 1000000
one medium --element-count 300 --eps 0 --paths 1000000
one fine --element-count 3000 --eps 0 --paths 1000000
one photons --indirect photons --eps 0 --paths 1000000
{
    echo "| image | elements | paths | particle pass s | render s | luminance RMSE to the reference | to coarse | to fine |"
    echo "|---|---|---|---|---|---|---|---|"
    for name in coarse medium fine photons reference; do
        j="$tmp/$name.json"
        echo "| $name | $(field "$j" 'r["elements"] if r["indirect"] == "elements" else "none (photons)"') |" \
             "$(field "$j" 'r["paths"]') |" \
             "$(field "$j" '"%.2f" % (r["seconds_by_phase"]["paths"] + r["seconds_by_phase"]["reduce"] + r["seconds_by_phase"]["balance"])') |" \
             "$(field "$j" '"%.2f" % r["seconds_by_phase"]["render"]') |" \
             "$("$diff" "$tmp/$name.hdr" "$tmp/reference.hdr" | awk '{print $2}') |" \
             "$("$diff" "$tmp/$name.hdr" "$tmp/coarse.hdr" | awk '{print $2}') |" \
             "$("$diff" "$tmp/$name.hdr" "$tmp/fine.hdr" | awk '{print $2}') |"
    done
} > "$tmp/images.md"
cat "$tmp/paths.md" > "$out/table.md"
echo >> "$out/table.md"
cat "$tmp/images.md" >> "$out/table.md"
cat "$out/table.md"
