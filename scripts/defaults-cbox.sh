#!/bin/sh
# The Cornell box at qmcgi-render's defaults (elements of 1/64 of the
# diagonal, a target and no time limit), 256 x 256 from its published
# camera, against the path-traced reference (docs/accuracy.md, "The
# defaults"): per target and seed, the pass the target stopped at, the
# estimated and the measured RMSE, and the face farthest from the
# reference. The stop depends on the passes' estimates alone, so the
# figures do not depend on the machine's load.
#
# Usage: scripts/defaults-cbox.sh BUILD_DIR [TARGETS] [SEEDS]
#   TARGETS default "0.02 0.015 0.01", SEEDS default "1 2 3 4 5 6"
set -eu
build=$1
targets=${2:-0.02 0.015 0.01}
seeds=${3:-1 2 3 4 5 6}
here=$(cd "$(dirname "$0")/.." && pwd)
. "$here/scripts/image-views.sh"
bench="$build/tests/bench/bench_image_error"
ref="$here/docs/accuracy/ref/cbox-256"
ref_error=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['estimated_rmse'])" \
    "$ref.json")
edge=$(awk -v d="$cbox_diag" 'BEGIN { printf "%.4g", d / 64 }')
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "target,seed,passes,estimated,measured,worst_face,deviation"
for t in $targets; do
    for s in $seeds; do
        # shellcheck disable=SC2086,SC2154
        "$bench" "$cbox_scene" "$ref.hdr" "$ref_error" -x 256 -y 256 \
            $cbox_view --elements "$edge" --target-error "$t" --time 0 \
            --seed "$s" --threads 2 --label "t$t" > "$tmp/out.csv"
        last=$(grep -v '^#' "$tmp/out.csv" | tail -1)
        worst=$(grep '^# [0-9]' "$tmp/out.csv" | awk -F, '
            { d = $5 + 0; a = d < 0 ? -d : d
              if (a >= m) { m = a; f = substr($1, 3); w = $5 } }
            END { print f "," w }')
        echo "$last" | awk -F, -v t="$t" -v s="$s" -v w="$worst" \
            '{ printf "%s,%s,%s,%.4f,%.4f,%s\n", t, s, $3, $5, $7, w }'
    done
done
