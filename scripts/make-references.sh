#!/bin/sh
# Converged references of the image-accuracy study (docs/accuracy.md,
# section "Images"): path-traced images (qmcgi-render --method path, the
# reference integrator) rendered for a fixed wall-clock time, with their
# own estimated error in the report next to them. Seed 1000: independent
# of the runs they are compared with (seeds 1, 2, 3).
#
# Usage: scripts/make-references.sh BUILD_DIR SCENES_DIR [SECONDS] [WHICH]
#   BUILD_DIR   a Release build (build/release)
#   SCENES_DIR  the shared scenes (cornell/, renderpark/)
#   SECONDS     time per reference (default 1200)
#   WHICH       cbox, office, cube, soda or all (default all)
# Writes docs/accuracy/ref/<scene>-<W>.hdr and .json (small: committed).
set -eu
build=$1
scenes=$2
seconds=${3:-1200}
which=${4:-all}
here=$(cd "$(dirname "$0")/.." && pwd)
render="$build/examples/qmcgi-render"
out="$here/docs/accuracy/ref"
. "$here/scripts/image-views.sh"
mkdir -p "$out"
for s in cbox office cube soda; do
    [ "$which" = all ] || [ "$which" = "$s" ] || continue
    eval "scene=\$${s}_scene view=\$${s}_view size=\$${s}_size"
    # shellcheck disable=SC2086
    "$render" "$scene" -o "$out/$s-$size.hdr" -x "$size" -y "$size" $view \
        --method path --time "$seconds" --target-error 0 --passes 65536 \
        --seed 1000 --threads 2 --report "$out/$s-$size.json"
done
