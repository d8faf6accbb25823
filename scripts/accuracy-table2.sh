#!/bin/sh
# Table 2 of docs/accuracy.md: the realistic scenes, N at Keller's
# termination (eps 1e-4, dn 1000, T 2) per sampler, with the full Ward
# BRDF sampled by inversion ("inv.") and with only the cosine term, and
# the deviation from a cached reference solution where there is one.
# A run that has not converged after 500 000 paths stops there (converged 0).
# Usage: scripts/accuracy-table2.sh BUILD_DIR SCENE_DIR OUT_DIR
#   SCENE_DIR holds cornell/ and renderpark/ (the shared test scenes);
#   the Cornell box is taken from examples/scenes.
set -eu
bin=$1/examples/qmcgi-converge
scenes=$2
out=$3
here=$(cd "$(dirname "$0")/.." && pwd)
samplers=drand48,eicg,halton,faure,sobol,sobol:owen
# seeds of the randomised samplers (drand48, eicg, sobol:owen) with
# inversion; the cosine rows run one seed
seeds=${SEEDS:-5}
run() { # name file element_size reference
    name=$1 file=$2 es=$3 ref=$4
    for scatter in brdf cosine; do
        if [ -n "$ref" ]; then set -- --reference "$ref"; else set --; fi
        k=1
        [ "$scatter" = brdf ] && k=$seeds
        "$bin" --scene "$file" --element-size "$es" --samplers "$samplers" \
            --seeds "$k" \
            --M rr --scatter "$scatter" --max-paths 500000 --format csv "$@" |
            sed "1!s/^/$name,$scatter,/; 1s/^/scene,scatter,/" \
            >"$out/table2-$name-$scatter.csv"
    done
}
run cbox "$here/examples/scenes/cbox.mgf" 0.1 "$out/ref/cbox-0.1.csv"
run cube "$scenes/renderpark/cube.mgf" 0 "$out/ref/cube.csv"
run corridor "$scenes/renderpark/corridor.mgf" 0 ""
run hospital "$scenes/renderpark/hospital/main.mgf" 0 ""
run office "$scenes/renderpark/office3/office.mgf" 0 ""
run soda "$scenes/renderpark/soda.mgf" 0 ""
