#!/bin/sh
# libFuzzer sessions of every harness (fuzz_mgf, fuzz_obj, fuzz_ply,
# fuzz_hdr, fuzz_pfm, fuzz_photonmap),
# each from its checked-in corpus.
# usage: tests/fuzz/run-fuzz.sh [SECONDS [RUNS SEED]]
#        tests/fuzz/run-fuzz.sh --campaign [RUNS]
# The first form gives each harness at most SECONDS (default 60). With RUNS
# and SEED the sessions are reproducible: the same seed and number of
# inputs give the same inputs (CI uses this, so that it cannot turn red by
# chance; SECONDS then only bounds a slow machine).
# --campaign: RUNS executions per harness (default 1000000) with no time
# bound, growing build/fuzz/corpus-NAME across campaigns.
# FUZZERS="mgf hdr" picks harnesses; JOBS sets the build's parallelism
# (default 2); TIMEOUT the seconds after which one input counts as a hang
# (default 20; a campaign that shares the cores with other work needs
# more, or a slow input that merely waited for a core is reported).
# Builds build/fuzz with clang, the library instrumented for coverage and
# ASan/UBSan; new inputs go to build/fuzz (the checked-in corpora are only
# read). Any crash leaves a crash-* file in build/fuzz and fails. Each
# session ends with a line "fuzz_NAME: N executions, cov C, ft F, corpus
# K, crashes 0", the figures of docs/scene.md's fuzzing section.
set -eu
cd "$(dirname "$0")/../.."
campaign=
if [ "${1:-}" = "--campaign" ]; then
  campaign=1
  secs=0
  runs=${2:-1000000}
  seed=
else
  secs=${1:-60}
  runs=${2:-}
  seed=${3:-}
fi
fuzzers=${FUZZERS:-mgf obj ply hdr pfm photonmap}
cmake -S . -B build/fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_FLAGS="-O1 -g -fsanitize=fuzzer-no-link" \
  -DQMCGI_SANITIZE=ON "-DQMCGI_MODULES=scene;image;photonmap" \
  -DQMCGI_BUILD_FUZZERS=ON -DQMCGI_BUILD_TESTS=ON \
  -DQMCGI_BUILD_EXAMPLES=OFF -DQMCGI_BUILD_BENCHMARKS=OFF \
  -DQMCGI_BUILD_SHARED=OFF >/dev/null
targets=
for f in $fuzzers; do targets="$targets fuzz_$f"; done
# shellcheck disable=SC2086
cmake --build build/fuzz --target $targets -j "${JOBS:-2}" >/dev/null
cd build/fuzz
status=0
for f in $fuzzers; do
  case $f in
  mgf) seeds="../../tests/fuzz/corpus ../../examples/scenes" ;;
  obj) seeds=../../tests/fuzz/corpus_obj ;;
  ply) seeds=../../tests/fuzz/corpus_ply ;;
  hdr) seeds=../../tests/fuzz/corpus_hdr ;;
  pfm) seeds=../../tests/fuzz/corpus_pfm ;;
  photonmap) seeds=../../tests/fuzz/corpus_photonmap ;;
  *) echo "run-fuzz.sh: no harness fuzz_$f" >&2; exit 2 ;;
  esac
  # A seeded session starts from the checked-in corpus alone, so that it
  # is the same session everywhere.
  corpus=corpus-$f
  [ -n "$seed" ] && corpus=corpus-$f-seed-$seed && rm -rf "$corpus"
  mkdir -p "$corpus"
  extra=
  [ -n "$runs" ] && extra="-runs=$runs"
  [ -n "$seed" ] && extra="$extra -seed=$seed"
  [ -z "$campaign" ] && extra="$extra -max_total_time=$secs"
  log=fuzz_$f.log
  before=$(ls | grep -cE '^(crash|leak|timeout|oom)-' || true)
  # shellcheck disable=SC2086
  if ./tests/fuzz/fuzz_$f $extra -max_len=8192 -timeout="${TIMEOUT:-20}" \
    -rss_limit_mb=2048 -print_final_stats=1 "$corpus" $seeds >"$log" 2>&1
  then :; else status=1; tail -40 "$log"; fi
  # what libFuzzer kept as a finding (an interrupted run keeps none)
  crashes=$(($(ls | grep -cE '^(crash|leak|timeout|oom)-' || true) - before))
  done_line=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$log" | tail -1)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  # an interrupted run has no DONE line: its last status line then
  [ -n "$done_line" ] ||
    done_line=$(grep -E '^#[0-9]+[[:space:]]+(NEW|REDUCE|pulse)' "$log" | tail -1)
  cov=$(echo "$done_line" | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
  ft=$(echo "$done_line" | sed -n 's/.*ft: \([0-9]*\).*/\1/p')
  corp=$(echo "$done_line" | sed -n 's/.*corp: \([0-9]*\).*/\1/p')
  echo "fuzz_$f: ${execs:-?} executions, cov ${cov:-?}, ft ${ft:-?}," \
    "corpus ${corp:-?}, crashes $crashes"
done
exit $status
