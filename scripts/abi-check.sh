#!/bin/sh
# The ABI of libqmcgi.so against the baseline in abi/libqmcgi.abi
# (libabigail: abidw, abidiff; Debian abigail-tools).
# usage: scripts/abi-check.sh            check (CI runs this)
#        scripts/abi-check.sh --update   refresh the baseline
# Builds build/abi (the shared library only, -Og -g for the DWARF
# libabigail reads), writes build/abi/current.abi, and compares it with
# the baseline under abi/qmcgi.suppr (the experimental gi.h, and structs
# grown at the end, are not held to it). Added functions are compatible.
# Exit 0: compatible, or the SOVERSION was bumped (the baseline then wants
# --update); 1: an incompatible change without a SOVERSION bump (the
# report is printed); 2: the tools failed.
set -eu
cd "$(dirname "$0")/.."
update=
[ "${1:-}" = "--update" ] && update=1
# the source folder is mapped away so that the baseline names no machine
# path
cmake -S . -B build/abi -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_FLAGS="-Og -g -ffile-prefix-map=$(pwd)/=" \
  -DQMCGI_BUILD_STATIC=OFF -DQMCGI_BUILD_TESTS=OFF -DQMCGI_BUILD_EXAMPLES=OFF \
  -DQMCGI_BUILD_BENCHMARKS=OFF -DQMCGI_BUILD_PYTHON=OFF -DQMCGI_MODULES=all \
  >/dev/null
cmake --build build/abi --target qmcgi_shared -j "${JOBS:-2}" >/dev/null
so=$(find build/abi/lib -name 'libqmcgi.so.*.*.*' -type f | head -1)
[ -n "$so" ] || { echo "abi-check: no libqmcgi.so built" >&2; exit 2; }
abidw --headers-dir include/qmcgi --drop-private-types --drop-undefined-syms \
  --no-elf-needed --no-show-locs --no-comp-dir-path --no-corpus-path \
  --out-file build/abi/current.abi "$so" || exit 2
if [ -n "$update" ]; then
  cp build/abi/current.abi abi/libqmcgi.abi
  echo "abi-check: baseline abi/libqmcgi.abi refreshed from $so"
  exit 0
fi
soname() { sed -n "s/.*soname='\([^']*\)'.*/\1/p" "$1" | head -1; }
old=$(soname abi/libqmcgi.abi)
new=$(soname build/abi/current.abi)
if [ "$old" != "$new" ]; then
  echo "abi-check: SOVERSION bumped ($old -> $new): refresh the baseline" \
    "with scripts/abi-check.sh --update"
  exit 0
fi
set +e
abidiff --no-added-syms --suppressions abi/qmcgi.suppr \
  abi/libqmcgi.abi build/abi/current.abi >build/abi/abidiff.txt 2>&1
rc=$?
abidiff --suppressions abi/qmcgi.suppr abi/libqmcgi.abi build/abi/current.abi \
  >build/abi/abidiff-all.txt 2>&1
set -e
if [ $((rc & 3)) -ne 0 ]; then
  cat build/abi/abidiff.txt >&2
  echo "abi-check: abidiff failed (exit $rc)" >&2
  exit 2
fi
if [ $((rc & 12)) -ne 0 ]; then
  cat build/abi/abidiff.txt
  echo "abi-check: FAIL: the ABI of $new changed incompatibly (abidiff exit" \
    "$rc) without a SOVERSION bump (QMCGI_SOVERSION in CMakeLists.txt)"
  exit 1
fi
added=$(sed -n 's/.*Functions changes summary:.* \([0-9]*\) Added.*/\1/p' \
  build/abi/abidiff-all.txt | head -1)
echo "abi-check: $new is compatible with the baseline (${added:-0} functions added)"
