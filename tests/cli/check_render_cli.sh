#!/bin/sh
# The command-line contract of qmcgi-render (DESIGN.md section 5) and of
# qmcgi-hdr-diff: exit codes, checks before the scene loads and their
# messages, --help and --version, loader warnings, the report's inputs and
# fields, scrambled samplers and seeds, the exposure of PNGs, the element
# options, and the furnace, whose image is 1 everywhere (L0 = rho_d = 1/2).
# Usage: check_render_cli.sh qmcgi-render qmcgi-hdr-diff SOURCE_DIR
set -u
render=$1
diff=$2
src=$3
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
furnace="$src/examples/scenes/furnace.mgf"
view="-x 24 -y 24 -vp 0.5 0.05 0.5 -vd 0 1 0 -vu 0 0 1 -vh 100 --threads 2"

fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}

expect_status() {
    what=$1 want=$2
    shift 2
    "$render" "$@" >/dev/null 2>&1
    status=$?
    [ "$status" -eq "$want" ] || fail "$what: exit status $status, expected $want"
}

# usage errors: 2
expect_status "no output" 2 "$furnace"
expect_status "bad output type" 2 "$furnace" -o "$tmp/x.jpg"
expect_status "unknown option" 2 "$furnace" -o "$tmp/x.hdr" --bogus
expect_status "negative element edge" 2 "$furnace" -o "$tmp/x.hdr" --elements -1
expect_status "edge and count together" 2 "$furnace" -o "$tmp/x.hdr" \
    --elements 0.5 --element-count 100
expect_status "bad indirect mode" 2 "$furnace" -o "$tmp/x.hdr" --indirect nope
expect_status "gather 0" 2 "$furnace" -o "$tmp/x.hdr" --gather 0
expect_status "bad method" 2 "$furnace" -o "$tmp/x.hdr" --method nope
expect_status "zero time budget" 2 "$furnace" -o "$tmp/x.hdr" --time 0
expect_status "negative target" 2 "$furnace" -o "$tmp/x.hdr" --target-error -1
expect_status "error image not .hdr" 2 "$furnace" -o "$tmp/x.hdr" \
    --error-image "$tmp/e.png"
expect_status "zero passes" 2 "$furnace" -o "$tmp/x.hdr" --passes 0
expect_status "hammersley sampler" 2 "$furnace" -o "$tmp/x.hdr" --sampler hammersley
expect_status "drand48 has no scramble" 2 "$furnace" -o "$tmp/x.hdr" --sampler drand48:owen
expect_status "unknown scramble" 2 "$furnace" -o "$tmp/x.hdr" --sampler sobol:shuffle
expect_status "seed not a number" 2 "$furnace" -o "$tmp/x.hdr" --seed 12abc
expect_status "two scenes" 2 "$furnace" "$furnace" -o "$tmp/x.hdr"
# failures: 1
expect_status "missing scene" 1 "$tmp/none.mgf" -o "$tmp/x.hdr"

# Checked before the scene loads: with a scene that does not exist, each
# of these is a usage error (2) whose message names the option and what
# it accepts, not a load failure (1).
# expect_message "description" "text the message must hold" args...
expect_message() {
    what=$1 want=$2
    shift 2
    "$render" "$tmp/none.mgf" "$@" >/dev/null 2> "$tmp/msg"
    status=$?
    [ "$status" -eq 2 ] || fail "$what: exit status $status, expected 2"
    grep -qF -- "$want" "$tmp/msg" ||
        fail "$what: message '$(cat "$tmp/msg")' lacks '$want'"
}
expect_message "-vh 0" "-vh 0: must be an angle in degrees, in (0, 180)" \
    -o "$tmp/x.hdr" -vh 0
expect_message "-vh 180" "-vh 180: must be an angle" -o "$tmp/x.hdr" -vh 180
expect_message "-vv -1" "-vv -1: must be an angle" -o "$tmp/x.hdr" -vv -1
expect_message "-vd 0 0 0" "-vd 0 0 0: must not be the zero vector" \
    -o "$tmp/x.hdr" -vd 0 0 0
expect_message "-vu parallel to -vd" "-vu 0 0 2 is parallel to -vd 0 0 -1" \
    -o "$tmp/x.hdr" -vd 0 0 -1 -vu 0 0 2
expect_message "-vp not numbers" "-vp 1 x 2: must be three finite numbers" \
    -o "$tmp/x.hdr" -vp 1 x 2
expect_message "-vp missing values" "option -vp needs the values X Y Z" \
    -o "$tmp/x.hdr" -vp 1 2
expect_message "-x 16384 -y 16384" "-x 16384 -y 16384: 268435456 pixels, at most 134217728" \
    -o "$tmp/x.hdr" -x 16384 -y 16384
expect_message "-x 0" "-x 0: must be a whole number of pixels, 1..16384" \
    -o "$tmp/x.hdr" -x 0
expect_message "-o in a missing directory" \
    "-o /nonexistent/x.png: directory /nonexistent does not exist" \
    -o /nonexistent/x.png
mkdir "$tmp/d.png"
expect_message "-o a directory" "-o $tmp/d.png: is a directory" -o "$tmp/d.png"
expect_message "--report in a missing directory" \
    "--report $tmp/no/r.json: directory $tmp/no does not exist" \
    -o "$tmp/x.hdr" --report "$tmp/no/r.json"
expect_message "--single-pass with --passes" \
    "--single-pass renders one pass: --target-error, --surface, --time, --passes and --error-image go with the passes" \
    -o "$tmp/x.hdr" --single-pass --passes 4
expect_message "--spp 0" "--spp 0: must be a whole number, 1..4096" \
    -o "$tmp/x.hdr" --spp 0
expect_message "--eps=-1" "--eps -1: must be a number >= 0" -o "$tmp/x.hdr" --eps=-1
expect_message "unknown option" "unknown option '--bogus'" -o "$tmp/x.hdr" --bogus
expect_message "sampler" "--sampler drand48:owen: must be halton, sobol" \
    -o "$tmp/x.hdr" --sampler drand48:owen
# -o checked before the scene loads: the soda (77 251 polygons) would take
# seconds to load; a usage error comes back at once
if [ -f "$src/../shared/scenes/renderpark/soda.mgf" ]; then
    t0=$(date +%s)
    "$render" "$src/../shared/scenes/renderpark/soda.mgf" -o /nonexistent/x.png \
        >/dev/null 2>&1
    status=$?
    t1=$(date +%s)
    [ "$status" -eq 2 ] && [ $((t1 - t0)) -le 1 ] ||
        fail "soda -o /nonexistent: status $status after $((t1 - t0)) s"
fi

# --help lists every option with its meaning; --version names the library
"$render" --help > "$tmp/help" 2>&1 || fail "--help exit status"
for o in -o -x -y -vp -vd -vu -vh -vv --method --sampler --seed --eps \
    --paths --spp --direct --indirect-rays --indirect --gather \
    --photon-nearest --lamps --elements --element-count --target-error \
    --time --passes --single-pass --adaptive --reachable --error-image --exposure \
    --threads --report --quiet --dry-run --help --version; do
    grep -qE -- "^  (-[a-z], )?$o(,| |\$)" "$tmp/help" || fail "--help lacks $o"
done
[ "$(grep -c '(default' "$tmp/help")" -ge 20 ] || fail "--help gives few defaults"
grep -q "^VIEW: " "$tmp/help" || fail "--help does not explain the default view"
major=$(sed -n 's/^#define QMC_VERSION_MAJOR \([0-9]*\)$/\1/p' "$src/include/qmcgi/common.h")
minor=$(sed -n 's/^#define QMC_VERSION_MINOR \([0-9]*\)$/\1/p' "$src/include/qmcgi/common.h")
patch=$(sed -n 's/^#define QMC_VERSION_PATCH \([0-9]*\)$/\1/p' "$src/include/qmcgi/common.h")
version="$major.$minor.$patch"
"$render" --version > "$tmp/version" || fail "--version exit status"
grep -q "^qmcgi-render (libqmcgi) $version$" "$tmp/version" ||
    fail "--version: $(cat "$tmp/version")"

# loader warnings: file:line:col: warning: ..., none with --quiet, counted
(cat "$furnace"; echo "frobnicate 1 2"; echo "ies lamp.ies") > "$tmp/w.mgf"
"$render" "$tmp/w.mgf" -o "$tmp/w.hdr" --dry-run 2> "$tmp/msg" ||
    fail "warnings: dry run"
grep -qx "$tmp/w.mgf:42:1: warning: unknown entity 'frobnicate' ignored" "$tmp/msg" ||
    fail "warning 1: $(cat "$tmp/msg")"
grep -qx "$tmp/w.mgf:43:1: warning: ies luminaire 'lamp.ies' not supported; ignored" \
    "$tmp/msg" || fail "warning 2: $(cat "$tmp/msg")"
"$render" "$tmp/w.mgf" -o "$tmp/w.hdr" --dry-run --quiet 2> "$tmp/msg" ||
    fail "warnings: --quiet"
! grep -q "warning:" "$tmp/msg" || fail "--quiet still prints: $(cat "$tmp/msg")"
grep -q "2 warnings (not shown: --quiet)" "$tmp/msg" || fail "--quiet count"
[ ! -e "$tmp/w.hdr" ] || fail "--dry-run wrote an image"

# value of a report field: report FIELD
field() {
    sed -n "s/^  \"$2\": \\(.*\\),\$/\\1/p" "$1"
}

# by passes (the default) to a target: the report says how it stopped and
# what it estimates, and the error image is written; the path tracer too
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/t.hdr" $view --elements 0.5 --eps 0 \
    --paths 5000 --target-error 0.2 --error-image "$tmp/t-err.hdr" \
    --report "$tmp/t.json" 2>/dev/null || fail "render to a target"
[ "$(field "$tmp/t.json" stop)" = '"target"' ] ||
    fail "stop: $(field "$tmp/t.json" stop)"
awk -v e="$(field "$tmp/t.json" estimated_rmse)" 'BEGIN { exit !(e > 0 && e <= 0.2) }' ||
    fail "estimated_rmse $(field "$tmp/t.json" estimated_rmse) above the target"
[ -s "$tmp/t-err.hdr" ] || fail "no error image"
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/pt.hdr" $view --method path --passes 3 \
    --target-error 0 --report "$tmp/pt.json" 2>/dev/null ||
    fail "path tracer render"
[ "$(field "$tmp/pt.json" method)" = '"path"' ] && [ "$(field "$tmp/pt.json" passes)" = 3 ] &&
    [ "$(field "$tmp/pt.json" stop)" = '"passes"' ] || fail "path tracer report"
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/e.hdr" $view --elements 0.5 --eps 0 --single-pass \
    --paths 40000 --report "$tmp/e.json" 2>/dev/null ||
    fail "furnace render with elements"
[ "$(field "$tmp/e.json" elements)" = 24 ] ||
    fail "--elements 0.5 gives 24 elements, report says $(field "$tmp/e.json" elements)"
[ "$(field "$tmp/e.json" element_max_edge)" = 0.5 ] ||
    fail "element_max_edge $(field "$tmp/e.json" element_max_edge)"
[ "$(field "$tmp/e.json" indirect)" = '"elements"' ] || fail "indirect mode"
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/p.hdr" $view --indirect photons --gather 32 --single-pass \
    --elements 0.5 \
    --eps 0 --paths 40000 --report "$tmp/p.json" 2>/dev/null ||
    fail "furnace render without elements"
[ "$(field "$tmp/p.json" indirect)" = '"photons"' ] || fail "photons mode"

# the furnace's mean pixel is 1 in both modes (the mean of each image is
# read from hdr-diff's output), and the two agree pixel by pixel
out=$("$diff" "$tmp/e.hdr" "$tmp/p.hdr") || fail "diff e p"
echo "$out" | awk '{ if ($8 < 0.97 || $8 > 1.03 || $10 < 0.97 || $10 > 1.03) exit 1 }' ||
    fail "furnace means: $out"
echo "$out" | awk '{ if ($4 > 0.05) exit 1 }' || fail "modes differ: $out"
# the report names every input
# shellcheck disable=SC2086
"$render" "$tmp/w.mgf" -o "$tmp/i.hdr" $view --elements 0.5 --single-pass \
    --paths 3000 --eps 0 --spp 2 --direct 3 --sampler sobol:owen --seed 7 \
    --quiet --report "$tmp/i.json" 2>/dev/null || fail "render for the inputs"
expect_field() { # report field value
    got=$(field "$1" "$2")
    [ "$got" = "$3" ] || fail "report $2: '$got', expected '$3'"
}
expect_field "$tmp/i.json" scene "\"$tmp/w.mgf\""
expect_field "$tmp/i.json" output "\"$tmp/i.hdr\""
expect_field "$tmp/i.json" library_version "\"$version\""
expect_field "$tmp/i.json" width 24
expect_field "$tmp/i.json" height 24
expect_field "$tmp/i.json" camera '{"vp": [0.5, 0.050000000000000003, 0.5], "vd": [0, 1, 0], "vu": [0, 0, 1], "vh": 100, "vv": 100}'
expect_field "$tmp/i.json" view '"as given"'
expect_field "$tmp/i.json" sampler '"sobol:owen"'
expect_field "$tmp/i.json" scramble '"owen"'
expect_field "$tmp/i.json" seed 7
expect_field "$tmp/i.json" eps 0
expect_field "$tmp/i.json" max_paths 3000
expect_field "$tmp/i.json" spp 2
expect_field "$tmp/i.json" direct_samples 3
expect_field "$tmp/i.json" indirect_rays 81
expect_field "$tmp/i.json" mesh '{"max_edge": 0.5}'
expect_field "$tmp/i.json" termination '"russian-roulette"'
expect_field "$tmp/i.json" max_depth 32
expect_field "$tmp/i.json" buffer_size 3
expect_field "$tmp/i.json" threads 2
expect_field "$tmp/i.json" threads_used 2
expect_field "$tmp/i.json" scene_triangles 12
expect_field "$tmp/i.json" scene_elements 6
expect_field "$tmp/i.json" warnings 2
expect_field "$tmp/i.json" coverage 1
# the seed changes a scrambled solution, and the same seed repeats it
# shellcheck disable=SC2086
"$render" "$tmp/w.mgf" -o "$tmp/i2.hdr" $view --elements 0.5 --single-pass \
    --paths 3000 --eps 0 --spp 2 --direct 3 --sampler sobol:owen --seed 8 \
    --quiet --report "$tmp/i2.json" 2>/dev/null || fail "render seed 8"
# shellcheck disable=SC2086
"$render" "$tmp/w.mgf" -o "$tmp/i3.hdr" $view --elements 0.5 --single-pass \
    --paths 3000 --eps 0 --spp 2 --direct 3 --sampler sobol:owen --seed 7 \
    --quiet --report "$tmp/i3.json" 2>/dev/null || fail "render seed 7 again"
h7=$(field "$tmp/i.json" solution_hash)
[ "$h7" != "$(field "$tmp/i2.json" solution_hash)" ] || fail "seeds 7 and 8 give one solution"
[ "$h7" = "$(field "$tmp/i3.json" solution_hash)" ] || fail "seed 7 twice: two solutions"
# halton:owen is accepted too (the sequence module scrambles Halton)
# shellcheck disable=SC2086
"$render" "$furnace" -o "$tmp/h.hdr" $view --single-pass --paths 2000 \
    --sampler halton:owen --report "$tmp/h.json" 2>/dev/null || fail "halton:owen"
expect_field "$tmp/h.json" scramble '"owen"'

# PNG exposure from the pixels that see geometry: the Cornell box from
# outside with -vh 80 (much black around it). The report's exposure is
# 0.18 over the log-average luminance of the non-black pixels of the same
# render as .hdr, not of all pixels (which would wash it out).
cbox="$src/examples/scenes/cbox.mgf"
wide="-x 40 -y 40 -vp 0.278 0.273 -0.8 -vd 0 0 1 -vu 0 1 0 -vh 80 --single-pass --paths 4000 --spp 1 --threads 2"
# shellcheck disable=SC2086
"$render" "$cbox" -o "$tmp/wide.hdr" $wide 2>/dev/null || fail "wide .hdr"
# shellcheck disable=SC2086
"$render" "$cbox" -o "$tmp/wide.png" $wide --report "$tmp/wide.json" 2>/dev/null ||
    fail "wide .png"
# an interpreter with NumPy (one of a version manager on PATH may lack it)
py=
for c in python3 /usr/bin/python3; do
    if "$c" -c "import numpy" 2>/dev/null; then py=$c; break; fi
done
[ -n "$py" ] || fail "no python3 with NumPy (scripts/install-deps.sh)"
# the reports are JSON
for j in "$tmp/i.json" "$tmp/t.json" "$tmp/wide.json"; do
    "${py:-python3}" -c 'import json, sys; json.load(open(sys.argv[1]))' "$j" ||
        fail "$j is not JSON"
done
PYTHONPATH="$src/scripts" "${py:-python3}" - "$tmp/wide.hdr" "$(field "$tmp/wide.json" png_exposure)" \
    "$(field "$tmp/wide.json" coverage)" <<'PY' || fail "wide view exposure"
import sys
import numpy as np
from hdr import read_hdr
img = read_hdr(sys.argv[1]).astype(np.float64)
L = 0.2126 * img[..., 0] + 0.7152 * img[..., 1] + 0.0722 * img[..., 2]
seen = L > 0
masked = 0.18 / np.exp(np.mean(np.log(1e-6 + L[seen])))
every = 0.18 / np.exp(np.mean(np.log(1e-6 + L)))
got, cov = float(sys.argv[2]), float(sys.argv[3])
print("exposure %.4g, from the geometry %.4g, from all pixels %.4g; "
      "coverage %.3f, non-black %.3f" % (got, masked, every, cov, seen.mean()))
ok = abs(got / masked - 1) < 0.05 and every / masked > 3 and abs(cov - seen.mean()) < 0.03
sys.exit(0 if ok else 1)
PY

# qmcgi-hdr-diff: usage and unreadable files
"$diff" "$tmp/e.hdr" >/dev/null 2>&1
[ $? -eq 2 ] || fail "hdr-diff usage"
"$diff" "$tmp/e.hdr" "$tmp/none.hdr" >/dev/null 2>&1
[ $? -eq 1 ] || fail "hdr-diff missing file"

[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "qmcgi-render command line: all checks passed"
