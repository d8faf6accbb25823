#!/bin/sh
# Draw the error curves of docs/accuracy.md with gnuplot (pngcairo) from a
# CSV written by `qmcgi-converge --curves FILE`.
# Usage: scripts/plot-accuracy.sh CURVES.csv OUT_PREFIX "TITLE" ["YLABEL"]
# (also for the --image-curves CSV, whose columns 2-5 are the same:
# N, seconds, error, its standard deviation)
# Writes OUT_PREFIX-paths.png (Delta_w over N) and OUT_PREFIX-seconds.png
# (Delta_w over seconds), log-log, one line per sampler, error bars of one
# standard deviation over the seeds for the randomised samplers.
set -eu
csv=$1
prefix=$2
title=$3
ylabel=${4:-Delta_w (area-weighted RMS deviation, relative)}
samplers=$(awk -F, '!/^#/ && $1 != "sampler" && !seen[$1]++ { print $1 }' "$csv")
plot_cmd() { # column of x
    xcol=$1
    sep=
    for s in $samplers; do
        printf '%s"%s" using %s:(strcol(1) eq "%s" ? $4 : NaN):5 with yerrorlines title "%s"' \
            "$sep" "$csv" "$xcol" "$s" "$s"
        sep=', '
    done
}
${GNUPLOT:-gnuplot} <<GP
set terminal pngcairo size 900,600 font ",11"
set datafile separator ","
set logscale xy
set format y "10^{%L}"
set grid
set key outside right
set ylabel "$ylabel"
set output "$prefix-paths.png"
set title "$title: error against paths"
set xlabel "paths N"

plot $(plot_cmd 2), \
     1.0 / sqrt(x) with lines dt 2 lc "gray" title "N^{-1/2}", \
     30.0 / x with lines dt 3 lc "gray" title "N^{-1}"
set output "$prefix-seconds.png"
set title "$title: error against time (one core)"
set xlabel "seconds"
plot $(plot_cmd 3)
GP
