#!/bin/sh
# Time per path of every sampler in the furnace at the paper's settings
# (M = 7, fixed depth, one core): R repeats of a fixed number of paths,
# the median of the microseconds per path. The machine may be shared, so
# only the median is quoted.
# Usage: scripts/accuracy-timing.sh BUILD_DIR [PATHS [REPEATS]]
set -eu
bin=$1/examples/qmcgi-converge
paths=${2:-100000}
repeats=${3:-5}
samplers="drand48 eicg halton faure sobol halton:owen faure:owen sobol:owen"
echo "sampler,median_us_per_path,min_us_per_path,max_us_per_path,rays_per_path,repeats"
for s in $samplers; do
    r=0
    while [ "$r" -lt "$repeats" ]; do
        "$bin" --scene furnace --samplers "$s" --M 7 --eps 0 \
            --max-paths "$paths" --dn 10000 --threads 1 --format csv |
            awk -F, 'NR == 2 { print $11, $10 }'
        r=$((r + 1))
    done | sort -g | awk -v s="$s" -v n="$repeats" '
        { v[NR] = $1; rays = $2 }
        END { m = (n % 2) ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
              printf "%s,%.3f,%.3f,%.3f,%.3f,%d\n", s, m, v[1], v[n], rays, n }'
done
