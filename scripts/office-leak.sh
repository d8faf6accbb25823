#!/bin/sh
# Where the solver's bias on the RenderPark office comes from
# (docs/accuracy.md, "Images"): the office made diffuse (every rs and ts
# set to 0), with its two-sided fluorescent lamps as they are and made
# one-sided (sides 1: they emit downwards only, as their normals face), and
# the solver (elements of 1/64 of the diagonal, and of 1/32 and 1/128 on
# the two-sided one) against the path tracer, face by face. The faces'
# means are the '#' lines of bench_image_error; the reference it is given
# is the office's own (the columns against it are not used here).
#
# Usage: scripts/office-leak.sh BUILD_DIR SCENES_DIR [PASSES] [PATH_PASSES]
#   passes of the solver (default 40) and of the path tracer (default 200);
#   fixed counts, so that the figures do not depend on the machine's load
set -eu
build=$1
scenes=$2
passes=${3:-40}
path_passes=${4:-200}
here=$(cd "$(dirname "$0")/.." && pwd)
. "$here/scripts/image-views.sh"
bench="$build/tests/bench/bench_image_error"
ref="$here/docs/accuracy/ref/office-128.hdr"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -E 's/^(\s*)rs .*/\1rs 0 0/; s/^(\s*)ts .*/\1ts 0 0/' "$office_scene" \
    > "$tmp/two-sided.mgf"
awk '/^m fluorescent =/ { print; print "\tsides 1"; next } { print }' \
    "$tmp/two-sided.mgf" > "$tmp/one-sided.mgf"
run() { # label scene options...
    label=$1
    scene=$2
    shift 2
    # shellcheck disable=SC2086
    "$bench" "$scene" "$ref" -x 128 -y 128 $office_view --threads 2 --seed 1 \
        --label "$label" "$@" > "$tmp/out.csv"
    echo "== $label: $*"
    grep '^#' "$tmp/out.csv"
}
edge=$(awk -v d="$office_diag" 'BEGIN { printf "%.4g", d / 64 }')
coarse=$(awk -v d="$office_diag" 'BEGIN { printf "%.4g", d / 32 }')
fine=$(awk -v d="$office_diag" 'BEGIN { printf "%.4g", d / 128 }')
for sides in two-sided one-sided; do
    run "$sides solver" "$tmp/$sides.mgf" --elements "$edge" --time 0 \
        --passes "$passes"
    run "$sides path" "$tmp/$sides.mgf" --method path --time 0 \
        --passes "$path_passes"
done
run "two-sided solver 2h" "$tmp/two-sided.mgf" --elements "$coarse" \
    --time 0 --passes "$passes"
run "two-sided solver h/2" "$tmp/two-sided.mgf" --elements "$fine" \
    --time 0 --passes "$passes"
