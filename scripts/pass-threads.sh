#!/bin/sh
# Seconds of the particle pass (tracing and summing; the photon map's
# balance apart) of qmcgi-render from two builds, A and B, on 1 and 2
# threads: medians of R runs, interleaved A B A B so that both see the
# same load. For comparing two versions of the pass (docs/distributed.md).
# usage: pass-threads.sh BUILD_A BUILD_B [SHARED_DIR] [R]
set -eu
a=$1
b=$2
shared=${3:-../shared/scenes}
runs=${4:-5}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }

# paths + reduce seconds of a report
pass_s() {
    sed -n 's/.*"seconds_by_phase": {"paths": \([^,]*\), "reduce": \([^,]*\),.*/\1 \2/p' "$1" |
        awk '{ printf "%.4f\n", $1 + $2 }'
}

one() { # name scene options...
    name=$1 scene=$2
    shift 2
    [ -f "$scene" ] || { echo "skip $name: $scene not found"; return 0; }
    for t in 1 2; do
        : > "$tmp/a"; : > "$tmp/b"
        i=0
        while [ $i -lt "$runs" ]; do
            for v in a b; do
                eval "exe=\$$v/examples/qmcgi-render"
                "$exe" "$scene" -o "$tmp/x.hdr" -x 16 -y 16 --single-pass \
                    --threads $t --report "$tmp/r.json" "$@" 2>/dev/null
                pass_s "$tmp/r.json" >> "$tmp/$v"
            done
            i=$((i + 1))
        done
        ma=$(median < "$tmp/a") mb=$(median < "$tmp/b")
        echo "$name $t $ma $mb $(echo "$ma $mb" | awk '{ printf "%.3f", $1 / $2 }')"
    done
}

echo "scene threads pass_s_A pass_s_B A/B"
one cbox examples/scenes/cbox.mgf -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 \
    -vh 39.3 --eps 0 --paths 1000000
one office "$shared/renderpark/office3/office.mgf" -vd 1 0 0 -vu 0 1 0 \
    -vh 70 --eps 0 --paths 400000
