#!/bin/sh
# Install what a part of the work needs on Debian 12, when it is missing.
# Runs apt-get only if a package of the set is absent.
#
# usage: install-deps.sh [SET]       install SET (default: all)
#        install-deps.sh --list SET  print SET's packages, one a line
#
#   demo   build the library and the tools in Release and run the demo
#          (make demo): a C compiler, CMake, libpng for the .png pictures
#   test   demo, and what make test and .ci/run need: cmocka, the MPI
#          test (Open MPI), OpenEXR's library and tools, the Python
#          package and its tests (NumPy, pytest), the man pages
#          (help2man), nm, clang's libFuzzer and sanitizers, libabigail
#   bench  demo, and the peers the benchmarks are measured against (GSL,
#          Embree, nanoflann with a C++ compiler, stb, SciPy) and
#          gnuplot for the plots of the scripts
#   all    test and bench together: what CI installs (the default)
#
# Everything outside demo is optional at build time: CMake skips a
# benchmark whose peer is missing, qmcgi-render-mpi without MPI, .exr
# output without OpenEXR, the man pages without help2man and the Python
# package without NumPy, each with a line in its output.
set -eu

demo="cmake make gcc libc6-dev libpng-dev"
test="pkg-config binutils libcmocka-dev openmpi-bin libopenmpi-dev
libopenexr-dev openexr python3 python3-numpy python3-pytest help2man clang
libclang-rt-dev abigail-tools"
bench="pkg-config g++ libgsl-dev libembree-dev libnanoflann-dev libstb-dev
python3 python3-numpy python3-scipy gnuplot-nox"

# The packages of set $1, each once, demo's first.
set_packages() {
  case $1 in
    demo) list=$demo ;;
    test) list="$demo $test" ;;
    bench) list="$demo $bench" ;;
    all) list="$demo $test $bench" ;;
    *) return 1 ;;
  esac
  printf '%s\n' $list | awk '!seen[$0]++'
}

usage() {
  echo "usage: $0 [demo|test|bench|all] | --list demo|test|bench|all" >&2
  exit 2
}

if [ "${1:-}" = "--list" ]; then
  [ $# -eq 2 ] || usage
  set_packages "$2" || usage
  exit 0
fi
[ $# -le 1 ] || usage
packages=$(set_packages "${1:-all}") || usage

missing=
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' ||
    missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "installing:$missing"
if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing
