#!/bin/sh
# A bounded libFuzzer session on the MGF loader, from the corpus.
# usage: tests/fuzz/run-fuzz.sh [SECONDS [RUNS SEED]]   (default 60 s)
# With RUNS and SEED the session is reproducible: the same seed and number
# of inputs give the same inputs (CI uses this, so that it cannot turn red
# by chance; SECONDS then only bounds a slow machine).
# Builds build/fuzz with clang, the library instrumented for coverage and
# ASan/UBSan; new inputs go to build/fuzz/corpus (the checked-in corpus is
# only read). Any crash leaves a crash-* file in build/fuzz and fails.
set -eu
cd "$(dirname "$0")/../.."
secs=${1:-60}
runs=${2:-}
seed=${3:-}
extra=
[ -n "$runs" ] && extra="-runs=$runs"
[ -n "$seed" ] && extra="$extra -seed=$seed"
cmake -S . -B build/fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_FLAGS="-O1 -g -fsanitize=fuzzer-no-link" \
  -DQMCGI_SANITIZE=ON -DQMCGI_MODULES=scene -DQMCGI_BUILD_FUZZERS=ON \
  -DQMCGI_BUILD_EXAMPLES=OFF -DQMCGI_BUILD_BENCHMARKS=OFF \
  -DQMCGI_BUILD_SHARED=OFF >/dev/null
cmake --build build/fuzz --target fuzz_mgf -j 2 >/dev/null
# A seeded session starts from the checked-in corpus alone, so that it is
# the same session everywhere.
corpus=corpus
if [ -n "$seed" ]; then
  corpus=corpus-seed-$seed
  rm -rf "build/fuzz/$corpus"
fi
mkdir -p "build/fuzz/$corpus"
cd build/fuzz
# shellcheck disable=SC2086
./tests/fuzz/fuzz_mgf -max_total_time="$secs" $extra -max_len=8192 -timeout=20 \
  -rss_limit_mb=2048 -print_final_stats=1 \
  "$corpus" ../../tests/fuzz/corpus ../../examples/scenes
