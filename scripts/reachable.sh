#!/bin/sh
# L_Ak over the part of an element that light reaches, against the mean
# over the whole element (qmc_gi_options.reachable_area on and off;
# docs/gi.md, "Light leaks"): the Cornell box at 256 x 256 (40 passes) and
# the RenderPark office at 128 x 128 (24 passes), elements of 1/64 of the
# diagonal, seed 1, against the path-traced references of docs/accuracy.
# Fixed pass counts, so that the figures do not depend on the machine's
# load: per run, the last pass's CSV row of bench_image_error (label,
# seed, pass, seconds, estimated, measured, corrected, noise, bias) and
# its per-face means ('#' lines: face, pixels, image, reference,
# deviation). The seconds of the first pass, which include
# qmc_gi_create, show what the cells cost.
#
# Usage: scripts/reachable.sh BUILD_DIR SCENES_DIR
set -eu
build=$1
scenes=$2
here=$(cd "$(dirname "$0")/.." && pwd)
. "$here/scripts/image-views.sh"
bench="$build/tests/bench/bench_image_error"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run() { # scene size passes diag view...
    name=$1 size=$2 passes=$3 diag=$4
    shift 4
    eval "scene=\$${name}_scene"
    edge=$(awk -v d="$diag" 'BEGIN { printf "%.4g", d / 64 }')
    ref="$here/docs/accuracy/ref/$name-$size"
    ref_error=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['estimated_rmse'])" \
        "$ref.json")
    for r in on off; do
        # shellcheck disable=SC2086,SC2154
        "$bench" "$scene" "$ref.hdr" "$ref_error" \
            -x "$size" -y "$size" "$@" --elements "$edge" --threads 2 \
            --target-error 0 --time 0 --passes "$passes" --seed 1 \
            --reachable "$r" --label "$name-$r" > "$tmp/out.csv"
        echo "== $name, reachable $r"
        grep -v '^#' "$tmp/out.csv" | sed -n '1p;$p'
        grep '^#' "$tmp/out.csv"
    done
}
# shellcheck disable=SC2086,SC2154
run cbox "$cbox_size" 40 "$cbox_diag" $cbox_view
# shellcheck disable=SC2086,SC2154
run office "$office_size" 24 "$office_diag" $office_view
