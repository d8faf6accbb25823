#!/bin/sh
# Install what the build, the tests and the benchmarks need on Debian 12,
# when it is missing. Runs apt-get only if a package is absent.
set -eu
packages="cmake make gcc g++ pkg-config binutils libcmocka-dev libgsl-dev
libembree-dev libnanoflann-dev clang libclang-rt-dev libpng-dev libstb-dev gnuplot-nox
libopenexr-dev openexr abigail-tools
openmpi-bin libopenmpi-dev python3 python3-numpy python3-pytest python3-scipy
help2man"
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
