#!/bin/sh
# Regenerate the data of every table and figure of docs/accuracy.md, in
# docs/accuracy/, at the current commit: Table 1 (the furnace, fixed depth
# and Russian roulette, the element-count runs), the timing table, the
# reference solutions, Table 2 (the realistic scenes), the error curves of
# the furnace and the Cornell box, and the rendered image's curves.
#
# For the randomised samplers (drand48, eicg and the :owen sequences,
# seeds 1..K) the *-summary.csv files give the mean over the K seeds and
# the 95 % interval of the mean, mean -/+ 1.96 s / sqrt(K) (normal
# approximation, s the sample standard deviation over the seeds; see
# scripts/seed-intervals.awk), and the smallest and largest value. The
# unscrambled sequences are deterministic (seed 0): one run, no interval.
# provenance.txt records, per step, the commit, the date, the seeds, the
# CPU and the core count the step ran on.
#
# Usage: scripts/accuracy-tables.sh BUILD_DIR SCENES_DIR
#   BUILD_DIR: a Release build (examples/qmcgi-converge);
#   SCENES_DIR: the shared test scenes (cornell/, renderpark/).
# Environment:
#   STEPS    the steps to run, default all, in this order:
#            "table1 timing refs table2 scenes curves image"
#            (scenes: the element and emitter counts of Table 2's scenes)
#   SEEDS1   seeds of Table 1 (default 10)
#   SEEDS2   seeds of Table 2's inversion rows (default 5)
#   SEEDS_CURVES, SEEDS_IMAGE  seeds of the furnace and Cornell box curves
#            (default 6 and 4)
#   GNUPLOT  gnuplot to draw the curves with (scripts/plot-accuracy.sh)
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "$1" && pwd)
scenes=$(cd "$2" && pwd)
B=$build/examples/qmcgi-converge
steps=${STEPS:-table1 timing refs table2 scenes curves image}
seeds1=${SEEDS1:-10}
seeds2=${SEEDS2:-5}
seeds_curves=${SEEDS_CURVES:-6}
seeds_image=${SEEDS_IMAGE:-4}
intervals=$here/scripts/seed-intervals.awk
[ -x "$B" ] || { echo "no $B" >&2; exit 1; }
cd "$here/docs/accuracy"

commit=$(git -C "$here" rev-parse --short=12 HEAD)
# the code measured: everything but docs/ must be as committed
if ! git -C "$here" diff --quiet HEAD -- . ':(exclude)docs'; then
    commit="$commit+modified"
fi
cpu=$(awk -F': *' '/^model name/ { print $2; exit }' /proc/cpuinfo 2>/dev/null || echo unknown)
cores=$(nproc 2>/dev/null || echo unknown)

# provenance STEP "what": replace the step's line in provenance.txt
provenance() {
    step=$1
    shift
    load=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)
    line="$step: commit $commit, $(date -u +%Y-%m-%d), $*; CPU $cpu, $cores cores, load average $load at the start"
    touch provenance.txt
    grep -v "^$step: " provenance.txt >provenance.tmp || true
    echo "$line" >>provenance.tmp
    sort provenance.tmp >provenance.txt
    rm -f provenance.tmp
}

# summary OUT KEYS VALUES FILE...: 95 % intervals over the seeds
summary() {
    out=$1 keys=$2 values=$3
    shift 3
    {
        echo "# commit $commit: mean over the seeds and its 95 % interval, mean -/+ 1.96 s/sqrt(seeds)"
        echo "# (normal approximation); seeds 1 and s 0 = an unscrambled sequence (deterministic)"
        first=1
        for f in "$@"; do
            if [ $first = 1 ]; then
                awk -F, -v keys="$keys" -v values="$values" -f "$intervals" "$f"
                first=0
            else
                awk -F, -v keys="$keys" -v values="$values" -f "$intervals" "$f" | sed 1d
            fi
        done
    } >"$out"
}

# final OUT CURVES.csv: the last point of every sampler's curve with the
# 95 % interval of its mean over the seeds (columns 4, 5: mean, sd)
final() {
    {
        echo "# commit $commit: the last point of every curve of $2; 95 % interval of the mean, mean -/+ 1.96 sd/sqrt(seeds)"
        awk -F, '/^#/ || $1 == "sampler" { next }
            { last[$1] = $0; if (!seen[$1]++) order[++n] = $1 }
            END {
                print "sampler,N,seeds,error_mean,error_sd,error_lo95,error_hi95"
                for (i = 1; i <= n; i++) {
                    split(last[order[i]], f, ",")
                    k = f[NF]; h = (k > 1) ? 1.96 * f[5] / sqrt(k) : 0
                    printf "%s,%s,%d,%.6g,%.6g,%.6g,%.6g\n", f[1], f[2], k, f[4], f[5], f[4] - h, f[4] + h
                }
            }' "$2"
    } >"$1"
}

for step in $steps; do
    echo "== $step" >&2
    case $step in
    table1)
        # the default run (eight samplers, the paper's parameters, seed 1)
        "$B" --scene furnace >table1-default.txt
        "$B" --scene furnace --seeds "$seeds1" --format csv >table1-fixed.csv
        "$B" --scene furnace --seeds "$seeds1" --M rr --format csv >table1-rr.csv
        "$B" --scene furnace --n 2 >table1-n2.txt
        "$B" --scene furnace --n 4 >table1-n4.txt
        summary table1-fixed-summary.csv sampler N,delta_w,delta_w_trunc,seconds table1-fixed.csv
        summary table1-rr-summary.csv sampler N,delta_w,seconds table1-rr.csv
        provenance table1 "seeds 1-$seeds1, one thread"
        ;;
    timing)
        sh "$here/scripts/accuracy-timing.sh" "$build" >timing.csv
        provenance timing "median of 5 runs of 100 000 paths, one thread"
        ;;
    refs)
        "$B" --scene ../../examples/scenes/cbox.mgf --element-size 0.1 \
            --make-reference ref/cbox-0.1.csv --paths 26214400 --threads 2
        "$B" --scene "$scenes/renderpark/cube.mgf" \
            --make-reference ref/cube.csv --paths 600000 --threads 2
        # the reference files name the command that made them: no machine paths
        sed -i "s|$scenes|\$SCENES|g" ref/cube.csv
        provenance refs "sobol:owen seed 1, two threads"
        ;;
    table2)
        SEEDS=$seeds2 sh "$here/scripts/accuracy-table2.sh" "$build" "$scenes" .
        summary table2-summary.csv scene,scatter,sampler N,delta_w \
            table2-cbox-brdf.csv table2-cbox-cosine.csv \
            table2-cube-brdf.csv table2-cube-cosine.csv \
            table2-corridor-brdf.csv table2-corridor-cosine.csv \
            table2-hospital-brdf.csv table2-hospital-cosine.csv \
            table2-office-brdf.csv table2-office-cosine.csv \
            table2-soda-brdf.csv table2-soda-cosine.csv
        provenance table2 "inversion rows seeds 1-$seeds2, cosine rows seed 1, one thread"
        ;;
    scenes)
        {
            echo "# commit $commit: the scenes of Table 2 as qmcgi-converge meshes them"
            for f in ../../examples/scenes/cbox.mgf "$scenes/renderpark/cube.mgf" \
                "$scenes/renderpark/corridor.mgf" "$scenes/renderpark/hospital/main.mgf" \
                "$scenes/renderpark/office3/office.mgf" "$scenes/renderpark/soda.mgf"; do
                es=0
                case $f in *cbox.mgf) es=0.1 ;; esac
                "$B" --scene "$f" --element-size $es --samplers sobol --M rr \
                    --eps 0 --max-paths 1000 | head -1
            done
        } | sed "s|$scenes|\$SCENES|" >table2-scenes.txt
        provenance scenes "counts only"
        ;;
    curves)
        "$B" --scene furnace --M rr --dn 8192 --budget 524288 --seeds "$seeds_curves" \
            --curves furnace-curves.csv >furnace-curves-summary.txt
        "$B" --scene furnace --M 7 --dn 8192 --budget 524288 --seeds "$seeds_curves" \
            --samplers drand48,halton,sobol,sobol:owen \
            --curves furnace-m7-curves.csv >furnace-m7-curves-summary.txt
        final furnace-curves-final.csv furnace-curves.csv
        final furnace-m7-curves-final.csv furnace-m7-curves.csv
        sh "$here/scripts/plot-accuracy.sh" furnace-curves.csv furnace \
            "Furnace (6 elements, Russian roulette)"
        sh "$here/scripts/plot-accuracy.sh" furnace-m7-curves.csv furnace-m7 \
            "Furnace (6 elements, fixed M = 7)"
        provenance curves "seeds 1-$seeds_curves, one thread"
        ;;
    image)
        "$B" --scene ../../examples/scenes/cbox.mgf --element-size 0.1 \
            --reference ref/cbox-0.1.csv --M rr --dn 8192 --budget 262144 \
            --seeds "$seeds_image" --curves cbox-curves.csv \
            --image-curves cbox-image-curves.csv -x 48 -y 48 \
            -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 39.3 \
            >cbox-curves-summary.txt
        final cbox-curves-final.csv cbox-curves.csv
        final cbox-image-curves-final.csv cbox-image-curves.csv
        elements=$(awk '/^# scene/ { print $4; exit }' cbox-curves-summary.txt)
        sh "$here/scripts/plot-accuracy.sh" cbox-curves.csv cbox \
            "Cornell box ($elements elements, Russian roulette)"
        sh "$here/scripts/plot-accuracy.sh" cbox-image-curves.csv cbox-image \
            "Cornell box render (48 x 48)" "image error (relative RMS)"
        provenance image "seeds 1-$seeds_image, one thread"
        ;;
    *)
        echo "unknown step $step" >&2
        exit 2
        ;;
    esac
done
