#!/bin/sh
# qmcgi-render-mpi on 1, 2, 3 and 4 ranks gives bit for bit the image and
# the solution (L_Ak, by the report's hash) of qmcgi-render, on the
# furnace, the Cornell box (with and without photons), the gallery with
# the default view and, when the shared scenes are there, the office with
# its photons and caustics; its report has the mpi object. By passes
# (--passes, --target-error), the image, the error image and the
# estimate equal qmcgi-render's too, and a target is reached. Runs on
# loopback with oversubscription.
# Usage: check_render_mpi.sh MPIEXEC qmcgi-render qmcgi-render-mpi SOURCE_DIR [SHARED_DIR]
set -u
mpiexec=$1
render=$2
render_mpi=$3
src=$4
shared=${5:-$src/../shared}
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ "$(id -u)" -eq 0 ]; then # OpenMPI refuses root without these
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# OpenMPI leaves allocations of its plugins, unloaded at MPI_Finalize, to
# the end of the process, where LeakSanitizer can no longer name them: no
# leak check here. The library's calls this example makes (the pass in
# steps, the replay, rows) are leak-checked in test_gi.
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

hash_of() {
    sed -n 's/^  "solution_hash": "\(.*\)",$/\1/p' "$1"
}

run() { # name scene options...
    name=$1 scene=$2
    shift 2
    case $scene in /*) ;; *) scene=$src/examples/scenes/$scene ;; esac
    "$render" "$scene" -o "$tmp/$name.hdr" --threads 1 --single-pass \
        --report "$tmp/$name.json" "$@" 2>/dev/null || {
        fail "$name: qmcgi-render failed"
        return
    }
    # no single-copy (CMA) transfers: containers often forbid the ptrace
    # they need; the copies then go through shared memory
    for np in 1 2 3 4; do
        "$mpiexec" --oversubscribe --mca btl_vader_single_copy_mechanism none \
            -np $np "$render_mpi" \
            "$scene" -o "$tmp/$name-$np.hdr" --threads 1 \
            --report "$tmp/$name-$np.json" "$@" 2>"$tmp/err" || {
            fail "$name: $np ranks failed: $(cat "$tmp/err")"
            continue
        }
        cmp -s "$tmp/$name.hdr" "$tmp/$name-$np.hdr" ||
            fail "$name: the image on $np ranks differs"
        [ "$(hash_of "$tmp/$name.json")" = "$(hash_of "$tmp/$name-$np.json")" ] ||
            fail "$name: L_Ak on $np ranks differ"
        grep -q "\"ranks\": $np," "$tmp/$name-$np.json" ||
            fail "$name: report does not say $np ranks"
        grep -q "\"mpi\": {\"ranks\": $np, \"steps\": [0-9]*, \"step_bytes_received_max\": [0-9]*, \"particle_pass\": {\"bytes_sent_max\"" \
            "$tmp/$name-$np.json" || fail "$name: no mpi object in the report"
    done
    [ -n "$(hash_of "$tmp/$name.json")" ] || fail "$name: no solution hash"
}

# what the reports say of the passes: their number, why they stopped,
# the estimate and its parts, the mean, the paths, the solution
estimate_of() {
    grep -E '^  "(passes|stop|estimated_rmse|estimated_noise|estimated_bias|estimated_surface_error|surface_face|mean_luminance|paths_all_passes|solution_hash)":' "$1"
}

run_passes() { # name scene options... (by passes, with an error image)
    name=$1 scene=$2
    shift 2
    case $scene in /*) ;; *) scene=$src/examples/scenes/$scene ;; esac
    "$render" "$scene" -o "$tmp/$name.hdr" --threads 1 \
        --error-image "$tmp/$name-err.hdr" --report "$tmp/$name.json" "$@" \
        2>/dev/null || {
        fail "$name: qmcgi-render failed"
        return
    }
    estimate_of "$tmp/$name.json" >"$tmp/$name.est"
    grep -q '"estimated_rmse": [0-9]' "$tmp/$name.est" ||
        fail "$name: qmcgi-render reports no estimate"
    for np in 1 2 3 4; do
        "$mpiexec" --oversubscribe --mca btl_vader_single_copy_mechanism none \
            -np $np "$render_mpi" "$scene" -o "$tmp/$name-$np.hdr" \
            --threads 1 --error-image "$tmp/$name-err-$np.hdr" \
            --report "$tmp/$name-$np.json" "$@" 2>"$tmp/err" || {
            fail "$name: $np ranks failed: $(cat "$tmp/err")"
            continue
        }
        cmp -s "$tmp/$name.hdr" "$tmp/$name-$np.hdr" ||
            fail "$name: the image on $np ranks differs"
        cmp -s "$tmp/$name-err.hdr" "$tmp/$name-err-$np.hdr" ||
            fail "$name: the error image on $np ranks differs"
        estimate_of "$tmp/$name-$np.json" >"$tmp/$name-$np.est"
        cmp -s "$tmp/$name.est" "$tmp/$name-$np.est" ||
            fail "$name: the passes' report on $np ranks differs: $(diff "$tmp/$name.est" "$tmp/$name-$np.est" | tr '\n' ' ')"
        grep -q "\"mpi\": {\"ranks\": $np," "$tmp/$name-$np.json" ||
            fail "$name: no mpi object for $np ranks in the report"
    done
}

# a field of a report, as a number
field() { sed -n "s/^  \"$2\": \([^,]*\),\$/\1/p" "$1"; }

run furnace furnace.mgf -x 32 -y 32 -vp 0.5 0.05 0.5 -vd 0 1 0 -vu 0 0 1 \
    -vh 100 --elements 0.25 --eps 0.004
# the faces as elements: each sees the five other lamps, so the shadow
# rays are guided by lamp sets that must be added up over the ranks
run furnace-lamps furnace.mgf -x 32 -y 32 -vp 0.5 0.05 0.5 -vd 0 1 0 \
    -vu 0 0 1 -vh 100 --elements none --eps 0 --paths 20000
run cbox cbox.mgf -x 48 -y 48 -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 \
    -vh 39.3 --eps 0.0002 --paths 200000
run cbox-photons cbox.mgf -x 24 -y 24 -vp 0.278 0.273 -0.8 -vd 0 0 1 \
    -vu 0 1 0 -vh 39.3 --indirect photons --eps 0 --paths 30000
# no view flags: both choose the same view (render_cli.h), so the images
# are still equal
run gallery-default gallery.mgf -x 24 -y 24 --eps 0 --paths 20000 --quiet

# photons (every hit), caustics, transmission, many lamps: the photon map
# assembled from the ranks' photons, the lamp sets added up
office=$shared/scenes/renderpark/office3/office.mgf
if [ -f "$office" ]; then
    run office "$office" -x 24 -y 24 -vd 1 0 0 -vu 0 1 0 -vh 70 --eps 0 \
        --paths 20000
    # by passes: a photon map assembled in every pass
    run_passes office-passes "$office" -x 16 -y 16 -vd 1 0 0 -vu 0 1 0 \
        -vh 70 --eps 0 --paths 10000 --passes 3 --target-error 0
else
    echo "office skipped: $office not found"
fi

# By passes: the solver with its bias probe and growing SCR rays (from
# the third pass), the path tracer; image, error image and estimate
# those of qmcgi-render with the same passes.
run_passes cbox-passes cbox.mgf -x 24 -y 20 -vp 0.278 0.273 -0.8 -vd 0 0 1 \
    -vu 0 1 0 -vh 39.3 --eps 0 --paths 20000 --passes 3 --target-error 0
run_passes cbox-passes-path cbox.mgf -x 16 -y 16 -vp 0.278 0.273 -0.8 \
    -vd 0 0 1 -vu 0 1 0 -vh 39.3 --method path --passes 3 --target-error 0
# an error target: the passes stop where the estimate reaches it, on
# every rank count after the same pass as the single process (the image's
# estimate alone: at 16 x 16 the surfaces' test would want hundreds of
# passes)
target=0.08
run_passes cbox-target cbox.mgf -x 16 -y 16 -vp 0.278 0.273 -0.8 -vd 0 0 1 \
    -vu 0 1 0 -vh 39.3 --eps 0 --paths 10000 --target-error $target \
    --surface 0 --passes 64
for np in 1 2 3 4; do
    f=$tmp/cbox-target-$np.json
    [ -f "$f" ] || continue
    grep -q '"stop": "target"' "$f" ||
        fail "cbox-target: $np ranks did not stop at the target"
    awk -v e="$(field "$f" estimated_rmse)" -v t=$target \
        'BEGIN { exit !(e != "" && e + 0 <= t + 0) }' ||
        fail "cbox-target: $np ranks report $(field "$f" estimated_rmse) > $target"
done

# the surfaces' test: at 128 x 128 the target holds the short block's
# faces, and the passes grow their particle paths; every rank count
# decides alike and ends after the same pass with the same paths
run_passes cbox-surfaces cbox.mgf -x 128 -y 128 -vp 0.278 0.273 -0.8 \
    -vd 0 0 1 -vu 0 1 0 -vh 39.3 --elements 0.03 --seed 4 \
    --target-error 0.03 --passes 64
paths=$(field "$tmp/cbox-surfaces.json" paths_all_passes)
passes=$(field "$tmp/cbox-surfaces.json" passes)
awk -v n="$paths" -v p="$passes" 'BEGIN { exit !(n > 60000 * p) }' ||
    fail "cbox-surfaces: $paths paths in $passes passes: the paths did not grow"

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "qmcgi-render-mpi: 1, 2, 3 and 4 ranks equal qmcgi-render, in one pass and by passes"
