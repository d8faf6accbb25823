#!/bin/sh
# Load time of an MGF `xf -a N` array as a function of N: the table of
# docs/scene.md. Two bodies: one triangle (N triangles in the scene) and
# an empty body (the replay alone: N times back to the xf line).
# usage: scripts/mgf-array-timing.sh [REPEAT [BUILD_DIR [MAX_N]]]
#   REPEAT: loads per file, the median is given (default 5)
#   BUILD_DIR: a release build with bench_scene (default build/rel, made
#   here when missing, as in docs/scene.md's load-time section); a build
#   of an older commit measures that commit's loader
#   MAX_N: skip larger arrays (default 10000000; a quadratic replay needs
#   a small one)
set -eu
cd "$(dirname "$0")/.."
repeat=${1:-5}
build=${2:-build/rel}
maxn=${3:-10000000}
bench=$build/tests/bench/bench_scene
if [ ! -x "$bench" ]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DQMCGI_MODULES=scene \
    -DQMCGI_BUILD_BENCHMARKS=ON -DQMCGI_BUILD_EXAMPLES=OFF \
    -DQMCGI_BUILD_TESTS=OFF >/dev/null
  cmake --build "$build" --target bench_scene -j 1 >/dev/null
fi
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
echo "| N | body | triangles | load (ms, median of $repeat) | µs per instance |"
echo "|---|---|---|---|---|"
row() { # N body file
  [ "$1" -le "$maxn" ] || return 0
  "$bench" --repeat "$repeat" --no-remesh --markdown "$3" |
    awk -F'|' -v n="$1" -v body="$2" '$2 ~ /mgf/ {
      gsub(/ /, "", $3); gsub(/ /, "", $11);
      printf "| %s | %s | %s | %.1f | %.3f |\n", n, body, $3, $11,
             1000 * $11 / n }'
}
for n in 1000 10000 30000 100000 1000000; do
  printf 'v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 0 1 0\n' >"$dir/t.mgf"
  printf 'xf -a %s -t 0 0 1\nf a b c\nxf\n' "$n" >>"$dir/t.mgf"
  row "$n" "one triangle" "$dir/t.mgf"
done
for n in 10000 30000 100000 1000000 10000000; do
  printf 'xf -a %s -t 0 0 1\nxf\n' "$n" >"$dir/e.mgf"
  row "$n" "empty" "$dir/e.mgf"
done
