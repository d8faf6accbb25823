#!/bin/sh
# Renders to an error target against the path-traced reference of
# docs/accuracy (docs/accuracy.md, "The defaults" and "Is the estimate
# calibrated"): per target and seed, the pass the target stopped at, the
# estimated and the measured RMSE (corrected for the reference's own
# error), their ratio, and the face farthest from the reference. The
# scene's view and size are those of scripts/image-views.sh, with
# elements of 1/64 of its diagonal, qmcgi-render's default. The stop
# depends on the passes' estimates alone, so the figures do not depend
# on the machine's load.
#
# Usage: scripts/targets.sh BUILD_DIR SCENES_DIR SCENE [TARGETS] [SEEDS]
#   SCENE cbox, office, cube or soda; TARGETS default "0.015 0.01" (0
#   with EXTRA="--passes N" for N passes), SEEDS default "1 2 3"
#   EXTRA (environment): more options of bench_image_error, after the
#   others (for example "--eps 0.0005"); FACES: faces whose deviations
#   are added to each line
set -eu
build=$1
scenes=$2
name=$3
targets=${4:-0.015 0.01}
seeds=${5:-1 2 3}
here=$(cd "$(dirname "$0")/.." && pwd)
. "$here/scripts/image-views.sh"
bench="$build/tests/bench/bench_image_error"
eval "scene=\$${name}_scene size=\$${name}_size view=\$${name}_view diag=\$${name}_diag"
ref="$here/docs/accuracy/ref/$name-$size"
ref_error=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['estimated_rmse'])" \
    "$ref.json")
edge=$(awk -v d="$diag" 'BEGIN { printf "%.4g", d / 64 }')
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
faces=${FACES:-}
echo "scene,target,seed,passes,estimated,measured,estimated/measured,worst_face,deviation${faces:+,faces $faces}"
for t in $targets; do
    for s in $seeds; do
        # shellcheck disable=SC2086,SC2154
        "$bench" "$scene" "$ref.hdr" "$ref_error" -x "$size" -y "$size" \
            $view --elements "$edge" --target-error "$t" --time 0 \
            --seed "$s" --threads 2 --label "t$t" ${EXTRA:-} > "$tmp/out.csv"
        last=$(grep -v '^#' "$tmp/out.csv" | tail -1)
        worst=$(grep '^# [0-9]' "$tmp/out.csv" | awk -F, '
            { d = $5 + 0; a = d < 0 ? -d : d
              if (a >= m) { m = a; f = substr($1, 3); w = $5 } }
            END { print f "," w }')
        for f in $faces; do
            worst="$worst,$(grep "^# $f," "$tmp/out.csv" | cut -d, -f5)"
        done
        echo "$last" | awk -F, -v n="$name" -v t="$t" -v s="$s" -v w="$worst" \
            '{ printf "%s,%s,%s,%s,%.4f,%.4f,%.3f,%s\n", n, t, s, $3, $5, $7, $5 / $7, w }'
    done
done
