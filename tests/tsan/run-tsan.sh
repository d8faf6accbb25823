#!/bin/sh
# ThreadSanitizer: the threaded code (the solver's thread pool, the BSP
# builds and queries) in a build tree of its own, since TSan cannot be
# combined with ASan: test_gi, test_bsp and a 4-thread render of the
# Cornell box by passes. Any report fails (halt_on_error), so a clean run is one
# with no report.
# usage: tests/tsan/run-tsan.sh   (JOBS sets the build's parallelism, 2)
set -eu
cd "$(dirname "$0")/../.."
cmake -S . -B build/tsan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_FLAGS="-O1 -g" \
  -DQMCGI_SANITIZE=thread -DQMCGI_WERROR=ON -DQMCGI_BUILD_BENCHMARKS=OFF \
  -DQMCGI_BUILD_SHARED=OFF >/dev/null
cmake --build build/tsan --target test_gi test_bsp qmcgi-render \
  -j "${JOBS:-2}" >/dev/null
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1"
cd build/tsan
ctest -R '^test_(gi|bsp)$' --output-on-failure
./examples/qmcgi-render ../../examples/scenes/cbox.mgf -o tsan-cbox.hdr \
  -x 48 -y 48 --spp 2 --threads 4 --passes 4 --target-error 0
echo "tsan: test_gi, test_bsp and a 4-thread render, no report"
