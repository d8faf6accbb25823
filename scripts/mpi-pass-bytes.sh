#!/bin/sh
# Bytes per rank of qmcgi-render-mpi's render by passes: the Cornell box
# at W x W pixels (W = 64, 128), 4 passes of 20 000 paths, on P = 2 and 4
# ranks (one thread each), from the report's mpi object: the most any
# rank received in the renders of all passes, that per pass, and per
# pass the allgather of the whole pass alone would give at 24 bytes a
# pixel (the image and the three floats of per-pixel data the next passes
# read), (P - 1) / P of it.
# usage: mpi-pass-bytes.sh BUILD_DIR
set -eu
b=${1:-build/release}
exe="$b/examples/qmcgi-render-mpi"
[ "$(id -u)" -ne 0 ] || export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passes=4
echo "pixels ranks passes render_received render_received_per_pass pass_allgather_per_pass"
for w in 64 128; do
    for np in 2 4; do
        mpirun --oversubscribe --mca btl_vader_single_copy_mechanism none \
            -np $np "$exe" examples/scenes/cbox.mgf -o "$tmp/x.hdr" -x $w -y $w \
            -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 39.3 --threads 1 \
            --eps 0 --paths 20000 --passes $passes --target-error 0 \
            --report "$tmp/r.json" 2>/dev/null
        recv=$(sed -n 's/.*"render": {"bytes_sent_max": [0-9]*, "bytes_received_max": \([0-9]*\).*/\1/p' "$tmp/r.json")
        echo "$w $np $passes $recv" | awk '{
            printf "%dx%d %d %d %.0f %.0f %.0f\n", $1, $1, $2, $3, $4, $4 / $3,
                   24 * $1 * $1 * ($2 - 1) / $2 }'
    done
done
