#!/bin/sh
# A partial build (QMCGI_MODULES=seq;photonmap) installs the headers of
# its modules and no others, an umbrella qmcgi.h of those alone, and says
# which modules it holds: pkg-config's `modules` variable and the CMake
# package's components. A program that uses a module left out fails to
# compile (its header is missing), not to link.
# usage: check_partial_install.sh SOURCE_DIR CC
set -eu
src=$1 cc=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake -S "$src" -B "$tmp/build" -DCMAKE_C_COMPILER="$cc" \
  -DCMAKE_BUILD_TYPE=Release -DQMCGI_MODULES="seq;photonmap" \
  -DQMCGI_BUILD_TESTS=OFF -DQMCGI_BUILD_EXAMPLES=OFF \
  -DQMCGI_BUILD_BENCHMARKS=OFF -DQMCGI_BUILD_PYTHON=OFF \
  -DQMCGI_BUILD_STATIC=OFF >/dev/null
cmake --build "$tmp/build" -j 1 >/dev/null
cmake --install "$tmp/build" --prefix "$tmp/prefix" >/dev/null
got=$(cd "$tmp/prefix/include/qmcgi" && ls | tr '\n' ' ')
[ "$got" = "common.h photonmap.h qmcgi.h seq.h " ] ||
  { echo "installed headers: $got"; exit 1; }
grep -q '^#include "qmcgi/seq.h"$' "$tmp/prefix/include/qmcgi/qmcgi.h" &&
  grep -q '^#include "qmcgi/photonmap.h"$' "$tmp/prefix/include/qmcgi/qmcgi.h" &&
  ! grep -q '"qmcgi/gi.h"\|"qmcgi/scene.h"' "$tmp/prefix/include/qmcgi/qmcgi.h" ||
  { echo "umbrella:"; cat "$tmp/prefix/include/qmcgi/qmcgi.h"; exit 1; }
pc=$(find "$tmp/prefix" -name qmcgi.pc | head -n 1)
export PKG_CONFIG_PATH="$(dirname "$pc")"
[ "$(pkg-config --variable=modules qmcgi)" = "common photonmap seq" ] ||
  { echo "pkg-config modules: $(pkg-config --variable=modules qmcgi)"; exit 1; }
libdir=$(dirname "$(dirname "$pc")")
# a program of the built modules compiles, links and runs
# shellcheck disable=SC2046
"$cc" -o "$tmp/minimal" "$src/examples/minimal.c" \
  $(pkg-config --cflags --libs qmcgi) -Wl,-rpath,"$libdir"
"$tmp/minimal" > /dev/null
# one that needs the solver fails at compile time, on the missing header
printf '#include <qmcgi/gi.h>\nint main(void) { return 0; }\n' > "$tmp/gi.c"
# shellcheck disable=SC2046
if "$cc" -c -o "$tmp/gi.o" "$tmp/gi.c" $(pkg-config --cflags qmcgi) 2> "$tmp/err"; then
  echo "a program that includes qmcgi/gi.h compiled"; exit 1
fi
grep -q "gi.h" "$tmp/err" || { cat "$tmp/err"; exit 1; }
# components: seq is there, gi is not
cmake -S "$src/tests/install/components" -B "$tmp/c1" -DCMAKE_C_COMPILER="$cc" \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" -DQMC_COMPONENTS="seq;photonmap" >/dev/null
if cmake -S "$src/tests/install/components" -B "$tmp/c2" -DCMAKE_C_COMPILER="$cc" \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" -DQMC_COMPONENTS=gi >/dev/null 2>&1; then
  echo "find_package(qmcgi COMPONENTS gi) succeeded on a build without gi"; exit 1
fi
echo "partial install: the headers, the umbrella, pkg-config and the components of seq;photonmap only"
