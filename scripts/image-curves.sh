#!/bin/sh
# Time-to-error curves of images (docs/accuracy.md, section "Images"):
# every method on every scene of scripts/image-views.sh, RUNS runs of
# SECONDS each (seeds 1..RUNS), one after the other on 2 threads, each
# compared pass by pass with the path-traced reference of
# scripts/make-references.sh (bench_image_error). Then the medians over
# the runs at fixed budgets, a table and a log-log plot per scene.
#
# Usage: scripts/image-curves.sh BUILD_DIR SCENES_DIR [SECONDS] [RUNS] [WHICH]
#   WHICH: cbox, office, cube, soda or all (default all)
#   METHODS (environment): the methods to run, in order, each NAME or
#   NAME:SECONDS to give it a budget of its own (default "solver
#   solver-own element-free path")
# Writes docs/accuracy/images-<scene>.csv (every pass of every run),
# images-<scene>-summary.md and images-<scene>.png.
set -eu
build=$1
scenes=$2
seconds=${3:-100}
runs=${4:-3}
which=${5:-all}
here=$(cd "$(dirname "$0")/.." && pwd)
bench="$build/tests/bench/bench_image_error"
out="$here/docs/accuracy"
. "$here/scripts/image-views.sh"
py=${PYTHON:-python3}

# The methods: name and options. "solver": elements of at most 1/64 of
# the scene's diagonal, as qmcgi-render meshes by default; "solver-own":
# the elements as the scene has them (qmc_gi_options' default, mesh NULL);
# "element-free": the indirect light from the photons; "path": the path
# tracer. Otherwise the library's default options.
methods() { # scene diagonal
    fine=$(awk -v d="$1" 'BEGIN { printf "%.4g", d / 64 }')
    echo "solver|--method solver --elements $fine"
    echo "solver-own|--method solver"
    echo "element-free|--method solver --indirect photons"
    echo "path|--method path"
}

chosen=${METHODS:-solver solver-own element-free path}
for s in cbox office cube soda; do
    [ "$which" = all ] || [ "$which" = "$s" ] || continue
    eval "scene=\$${s}_scene view=\$${s}_view size=\$${s}_size diag=\$${s}_diag"
    ref="$out/ref/$s-$size.hdr"
    ref_error=$($py -c "import json,sys; print(json.load(open(sys.argv[1]))['estimated_rmse'])" \
        "$out/ref/$s-$size.json")
    csv="$out/images-$s.csv"
    echo "# $s, ${size}x$size, $runs runs of $seconds s ($chosen), reference error $ref_error" > "$csv"
    echo "label,seed,pass,seconds,estimated,measured,corrected,noise,bias,surface,surface_face,paths" >> "$csv"
    methods "$diag" | while IFS='|' read -r name opts; do
        secs=
        for m in $chosen; do
            case $m in
            "$name") secs=$seconds ;;
            "$name":*) secs=${m#*:} ;;
            esac
        done
        [ -n "$secs" ] || continue
        run=1
        while [ "$run" -le "$runs" ]; do
            echo "== $s $name run $run" >&2
            # shellcheck disable=SC2086
            "$bench" "$scene" "$ref" "$ref_error" -x "$size" -y "$size" $view \
                $opts --time "$secs" --seed "$run" --threads 2 \
                --label "$name" > "$out/images-$s-$name-$run.tmp"
            grep -v '^#' "$out/images-$s-$name-$run.tmp" >> "$csv"
            { echo "# $name run $run surfaces:"; grep '^#' "$out/images-$s-$name-$run.tmp"; } \
                >> "$out/images-$s-surfaces.txt.tmp"
            rm -f "$out/images-$s-$name-$run.tmp"
            run=$((run + 1))
        done
    done
    mv "$out/images-$s-surfaces.txt.tmp" "$out/images-$s-surfaces.txt"
    $py "$here/scripts/image_curves.py" "$csv" "$out/images-$s-summary.md" \
        "$out/images-$s-medians.csv"
    ${GNUPLOT:-gnuplot} <<GP
set terminal pngcairo size 900,600 font ",11"
set datafile separator ","
set logscale xy
set grid
set key outside right
set xlabel "seconds (wall clock, 2 threads)"
set ylabel "relative RMSE of the luminance"
set title "$s (${size}x$size): error against time, medians of $runs runs"
set output "$out/images-$s.png"
plot for [m in "solver solver-own element-free path"] "$out/images-$s-medians.csv" \
     using (strcol(1) eq m ? \$2 : NaN):3 with linespoints title m, \
     for [m in "solver solver-own element-free path"] "$out/images-$s-medians.csv" \
     using (strcol(1) eq m ? \$2 : NaN):4 with lines dt 2 title m." (estimated)"
GP
done
