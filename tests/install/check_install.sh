#!/bin/sh
# Install the build tree to a temporary prefix, then compile and run an
# example against it twice: once with pkg-config, once with find_package.
# usage: check_install.sh BUILD_DIR SOURCE_DIR CC "CFLAGS" "SANITIZER_FLAGS"
set -eu
build=$1 src=$2 cc=$3 cflags=$4 san=$(echo "${5:-}" | tr ';' ' ')
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
pc=$(find "$tmp/prefix" -name qmcgi.pc | head -n 1)
test -n "$pc" || { echo "qmcgi.pc not installed"; exit 1; }
libdir=$(dirname "$(dirname "$pc")")
export PKG_CONFIG_PATH="$(dirname "$pc")"
for h in "$src"/include/qmcgi/*.h; do
  test -f "$tmp/prefix/include/qmcgi/$(basename "$h")" ||
    { echo "header $(basename "$h") not installed"; exit 1; }
done

# 1. pkg-config, shared library
# shellcheck disable=SC2086
"$cc" $cflags $san -o "$tmp/minimal" "$src/examples/minimal.c" \
  $(pkg-config --cflags --libs qmcgi) -Wl,-rpath,"$libdir"
"$tmp/minimal" > "$tmp/out1.txt"

# 2. find_package(qmcgi) -> qmcgi::qmcgi
cmake -S "$src/tests/install/consumer" -B "$tmp/consumer" \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_C_COMPILER="$cc" \
  -DCMAKE_C_FLAGS="$cflags $san" -DCMAKE_EXE_LINKER_FLAGS="$san" \
  -DQMC_EXAMPLE="$src/examples/minimal.c" >/dev/null
cmake --build "$tmp/consumer" >/dev/null
"$tmp/consumer/minimal" > "$tmp/out2.txt"

cmp "$tmp/out1.txt" "$tmp/out2.txt"
test -s "$tmp/out1.txt"
echo "install_and_link: ok ($(wc -l < "$tmp/out1.txt") lines from the installed library)"
