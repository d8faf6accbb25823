#!/bin/sh
# Two builds of bench_bsp on the three meshes of docs/bsp.md, turn about:
# for each mesh build A, then build B, one thread on one core, each the
# medians of 5 repetitions (the comparisons in docs/bsp.md).
#
#   tests/bench/bench_bsp_ab.sh MESHDIR BUILD_A BUILD_B [bench_bsp options]
#
# MESHDIR holds stanford-bunny.obj, sponza.obj and conference.ply;
# BUILD_A and BUILD_B are build trees with tests/bench/bench_bsp. The
# core is QMC_CORE (default 1); QMC_WRAP, when set, is put in front of
# every run (for example "flock LOCKFILE", so that timing runs of others
# do not overlap).
#
# SPDX-License-Identifier: MIT
set -e
[ $# -ge 3 ] || { echo "usage: $0 MESHDIR BUILD_A BUILD_B [options]" >&2; exit 2; }
meshes=$1 a=$2 b=$3
shift 3
for m in stanford-bunny.obj sponza.obj conference.ply; do
    for d in "$a" "$b"; do
        echo "== $d $m"
        $QMC_WRAP taskset -c "${QMC_CORE:-1}" "$d/tests/bench/bench_bsp" \
            "$meshes/$m" --size 1024 --repeat 5 --threads 1 "$@"
    done
done
