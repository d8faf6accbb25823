#!/bin/sh
# The main job, for now: print low-discrepancy points, compare the
# discrepancy of the generators, and print the sequence throughput table.
# usage: demo.sh BUILD_DIR
set -eu
b=${1:-build/release}
seq_bin="$b/examples/qmcgi-seq"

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
    echo "(bench_seq was not built: GSL not found)"
fi
