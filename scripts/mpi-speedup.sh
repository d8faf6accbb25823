#!/bin/sh
# Paths per second of the particle pass and render seconds of
# qmcgi-render-mpi on 1 and 2 ranks (one thread each), medians of R runs,
# for a diffuse scene (no photons) and one with photons.
# usage: mpi-speedup.sh BUILD_DIR [SHARED_DIR] [R]
set -eu
b=${1:-build/release}
shared=${2:-../shared/scenes}
runs=${3:-3}
exe="$b/examples/qmcgi-render-mpi"
[ "$(id -u)" -ne 0 ] || export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }

one() { # name scene view...
    name=$1 scene=$2
    shift 2
    [ -f "$scene" ] || { echo "skip $name: $scene not found"; return 0; }
    for np in 1 2; do
        : > "$tmp/rate" ; : > "$tmp/render"
        i=0
        while [ $i -lt "$runs" ]; do
            mpirun --oversubscribe --mca mpi_yield_when_idle 1 \
                --mca btl_vader_single_copy_mechanism none -np $np \
                "$exe" "$scene" -o "$tmp/x.hdr" --threads 1 "$@" 2> "$tmp/err"
            sed -n 's/.*particles (\([0-9.]*\) paths\/s), \([0-9.]*\) s render.*/\1 \2/p' \
                "$tmp/err" > "$tmp/line"
            cut -d' ' -f1 "$tmp/line" >> "$tmp/rate"
            cut -d' ' -f2 "$tmp/line" >> "$tmp/render"
            i=$((i + 1))
        done
        echo "$name $np $(median < "$tmp/rate") $(median < "$tmp/render")"
    done
}

echo "scene ranks paths/s render_s"
one cbox examples/scenes/cbox.mgf -x 128 -y 128 -vp 0.278 0.273 -0.8 \
    -vd 0 0 1 -vu 0 1 0 -vh 39.3 --eps 0 --paths 1000000
one office "$shared/renderpark/office3/office.mgf" -x 128 -y 128 \
    -vd 1 0 0 -vu 0 1 0 -vh 70 --eps 0 --paths 400000
