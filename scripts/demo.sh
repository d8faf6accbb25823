#!/bin/sh
# The main job, for now: print low-discrepancy points and the sequence
# throughput table. usage: demo.sh BUILD_DIR
set -eu
b=${1:-build/release}
"$b/examples/qmcgi-minimal"
