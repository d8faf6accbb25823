#!/bin/sh
# Install the build tree to a temporary prefix, then compile and run an
# example against it twice: once with pkg-config, once with find_package;
# and run the installed programs from the prefix without LD_LIBRARY_PATH:
# every one is called qmcgi-*, finds the prefix's library by its RPATH
# ($ORIGIN/../lib), answers --help and --version, and works.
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

# 3. the installed programs, from the prefix alone
bin="$tmp/prefix/bin"
libname=$(basename "$libdir")
unset LD_LIBRARY_PATH
programs=0
if [ -d "$bin" ]; then
  for p in "$bin"/*; do
    name=$(basename "$p")
    case "$name" in
      qmcgi-*) ;;
      *) echo "installed program $name is not called qmcgi-*"; exit 1 ;;
    esac
    case "$name" in
      qmcgi-minimal|qmcgi-photon-embed)
        echo "code sample $name installed"; exit 1 ;;
    esac
    # the RPATH (RUNPATH) names the prefix's lib relative to the program
    if command -v readelf >/dev/null 2>&1; then
      readelf -d "$p" | grep -q 'R.*PATH.*\[\$ORIGIN/\.\./'"$libname"'\]' ||
        { echo "$name: no \$ORIGIN/../$libname RPATH"; readelf -d "$p" | grep PATH; exit 1; }
    fi
    # its man page, made from the same --help
    if [ "${QMCGI_EXPECT_MAN:-0}" = 1 ]; then
      page="$tmp/prefix/share/man/man1/$name.1"
      test -s "$page" || { echo "no man page $name.1"; exit 1; }
      grep -q "^\.TH $(echo "$name" | tr a-z A-Z) " "$page" ||
        { echo "$name.1: no .TH line"; exit 1; }
      grep -qF -- '\-\-help' "$page" || { echo "$name.1: no --help entry"; exit 1; }
    fi
    # it starts, and loads the library of the prefix
    if [ "$name" = qmcgi-render-mpi ]; then
      continue # needs an MPI launcher; checked by tests/mpi
    fi
    "$p" --version > "$tmp/version.txt" 2>&1 ||
      { echo "$name --version failed:"; cat "$tmp/version.txt"; exit 1; }
    grep -q "^$name (libqmcgi) " "$tmp/version.txt" ||
      { echo "$name --version: $(cat "$tmp/version.txt")"; exit 1; }
    "$p" --help > "$tmp/help.txt" 2>&1 || { echo "$name --help failed"; exit 1; }
    grep -q "^Usage: $name " "$tmp/help.txt" ||
      { echo "$name --help: no usage line"; exit 1; }
    if command -v ldd >/dev/null 2>&1; then
      ldd "$p" | grep "libqmcgi" | grep -q "$tmp/prefix/" ||
        { echo "$name does not load the prefix's library:"; ldd "$p" | grep qmcgi; exit 1; }
    fi
    programs=$((programs + 1))
  done
fi
if [ -x "$bin/qmcgi-seq" ]; then
  "$bin/qmcgi-seq" --kind sobol --dims 2 --count 4 > "$tmp/seq.txt"
  printf '0,0\n0.5,0.5\n0.75,0.25\n0.25,0.75\n' | cmp - "$tmp/seq.txt"
fi
if [ -x "$bin/qmcgi-render" ]; then
  "$bin/qmcgi-render" "$src/examples/scenes/furnace.mgf" -o "$tmp/f.hdr" \
    -x 8 -y 8 --single-pass --paths 2000 --threads 1 2>/dev/null
  test -s "$tmp/f.hdr"
fi
echo "install_and_link: ok ($(wc -l < "$tmp/out1.txt") lines from the installed library, $programs installed programs run)"
