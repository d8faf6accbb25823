#!/bin/sh
# The Cornell box at qmcgi-render's defaults (elements of 1/64 of the
# diagonal, a target and no time limit), 256 x 256 from its published
# camera, against the path-traced reference (docs/accuracy.md, "The
# defaults"): scripts/targets.sh for the Cornell box, six seeds.
#
# Usage: scripts/defaults-cbox.sh BUILD_DIR [TARGETS] [SEEDS]
#   TARGETS default "0.02 0.015 0.01", SEEDS default "1 2 3 4 5 6"
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
exec sh "$here/scripts/targets.sh" "$1" "$here/examples/scenes" cbox \
    "${2:-0.02 0.015 0.01}" "${3:-1 2 3 4 5 6}"
