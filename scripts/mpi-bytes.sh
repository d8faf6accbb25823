#!/bin/sh
# Bytes per rank of qmcgi-render-mpi's particle pass at N and 4N paths on
# P = 2 and 4 ranks (one thread each), from the report's mpi object: the
# most any rank received per step in the steps' reductions, and in the
# whole pass (lamps and photons included), and that per step; next to it what
# the hit exchange it replaced (every rank receiving every other rank's
# hits, 56 bytes each, 48 a buffer) would have received, computed from
# the same run's hit and photon counts.
# usage: mpi-bytes.sh BUILD_DIR [SHARED_DIR]
set -eu
b=${1:-build/release}
shared=${2:-../shared/scenes}
exe="$b/examples/qmcgi-render-mpi"
[ "$(id -u)" -ne 0 ] || export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

field() { sed -n "s/.*\"$1\": \\([0-9][0-9.e+-]*\\).*/\\1/p" "$2" | head -1; }
pass_received() {
    sed -n 's/.*"particle_pass": {"bytes_sent_max": [0-9]*, "bytes_received_max": \([0-9]*\).*/\1/p' "$1"
}

one() { # name N scene options...
    name=$1 n=$2 scene=$3
    shift 3
    [ -f "$scene" ] || { echo "skip $name: $scene not found"; return 0; }
    for np in 2 4; do
        for paths in $n $((4 * n)); do
            mpirun --oversubscribe --mca btl_vader_single_copy_mechanism none \
                -np $np "$exe" "$scene" -o "$tmp/x.hdr" -x 8 -y 8 --threads 1 \
                --eps 0 --paths $paths --report "$tmp/r.json" "$@" 2>/dev/null
            steps=$(sed -n 's/.*"steps": \([0-9]*\).*/\1/p' "$tmp/r.json")
            recv=$(pass_received "$tmp/r.json")
            step=$(sed -n 's/.*"step_bytes_received_max": \([0-9]*\).*/\1/p' "$tmp/r.json")
            photons=$(field photons "$tmp/r.json")
            hits=$(field hits "$tmp/r.json")
            echo "$name $np $paths $steps $recv $photons $hits $step" | awk '{
                rec = $6 > 0 ? $6 : $7     # records: every hit a photon, or the diffuse hits
                replay = rec * 56 * ($2 - 1) / $2 + 48 * ($2 - 1) * $4
                printf "%s %d %d %d %.0f %.0f %.0f %.0f\n", $1, $2, $3, $4, $8, $5, $5 / $4, replay / $4 }'
        done
    done
}

echo "scene ranks paths steps step_received pass_received pass_received_per_step replay_per_step"
one cbox 200000 examples/scenes/cbox.mgf -vp 0.278 0.273 -0.8 -vd 0 0 1 \
    -vu 0 1 0 -vh 39.3
one office 100000 "$shared/renderpark/office3/office.mgf" -vd 1 0 0 \
    -vu 0 1 0 -vh 70
