#!/bin/sh
# The installed Python package: cmake --install into a temporary prefix,
# then import qmcgi from there (PYTHONPATH = the prefix's package folder
# only) and check that it loads the installed libqmcgi.so, not the build
# tree's, and works.
# Usage: check_install.sh BUILD_DIR PYTHON PYTHON_INSTALL_DIR
set -eu
build=$1
python=$2
pydir=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cd "$tmp"
PYTHONPATH="$tmp/prefix/$pydir" "$python" - "$tmp/prefix" <<'PY'
import os, sys
import qmcgi
prefix = os.path.realpath(sys.argv[1])
lib = os.path.realpath(qmcgi._lib.lib._name)
pkg = os.path.realpath(qmcgi.__file__)
assert pkg.startswith(prefix + os.sep), pkg
assert lib.startswith(prefix + os.sep), f"{lib} is not under {prefix}"
x = qmcgi.Sobol(2).random(4)
assert x.tolist() == [[0, 0], [0.5, 0.5], [0.75, 0.25], [0.25, 0.75]], x
print("qmcgi", qmcgi.__version__, "from", pkg, "with", lib)
PY
