#!/bin/sh
# The main job: render the Cornell box with the paper's solver, then print
# low-discrepancy points, the discrepancy of the generators and the
# sequence throughput table. usage: demo.sh BUILD_DIR
set -eu
b=${1:-build/release}
seq_bin="$b/examples/qmcgi-seq"
render_bin="$b/examples/qmcgi-render"

if [ -x "$render_bin" ]; then
    echo "== The Cornell box (examples/scenes/cbox.mgf), 512 x 512"
    "$render_bin" examples/scenes/cbox.mgf -o "$b/cbox.png" -x 512 -y 512 \
        -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 39.3 \
        --report "$b/cbox.json"
    echo "written: $b/cbox.png (tone mapped) and $b/cbox.json (the report)"
    echo
fi

echo "== The first points of the 2-D Sobol' sequence (Joe and Kuo)"
"$seq_bin" --kind sobol --dims 2 --count 8
echo
echo "== The first points of the 3-D Halton sequence"
"$seq_bin" --kind halton --dims 3 --count 8
echo
echo "== L2-star discrepancy of the first N points in 4 dimensions"
printf '%-12s %8s %24s\n' generator N discrepancy
for n in 256 4096; do
    for k in drand48 eicg halton faure sobol; do
        printf '%-12s %8s %24s\n' "$k" "$n" \
            "$("$seq_bin" --kind "$k" --dims 4 --count "$n" --discrepancy l2star)"
    done
    printf '%-12s %8s %24s\n' "sobol+owen" "$n" \
        "$("$seq_bin" --kind sobol --dims 4 --count "$n" --scramble owen --seed 1 --discrepancy l2star)"
done
echo
if [ -x "$b/tests/bench/bench_seq" ]; then
    echo "== Throughput against GSL's gsl_qrng (one thread)"
    "$b/tests/bench/bench_seq" --repeat 5
else
    echo "(bench_seq was not built: GSL not found; sh scripts/install-deps.sh bench installs the benchmarks' peers)"
fi
