#!/bin/sh
# What every tool shares (examples/cli_parse.h): --help prints a usage line
# and every option with its meaning, --version names the program and the
# library's version, an unknown option is a usage error that says so.
# Usage: check_common_options.sh SOURCE_DIR PROGRAM...
set -u
src=$1
shift
failures=0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() {
    echo "FAIL: $*" >&2
    failures=$((failures + 1))
}
major=$(sed -n 's/^#define QMC_VERSION_MAJOR \([0-9]*\)$/\1/p' "$src/include/qmcgi/common.h")
minor=$(sed -n 's/^#define QMC_VERSION_MINOR \([0-9]*\)$/\1/p' "$src/include/qmcgi/common.h")
patch=$(sed -n 's/^#define QMC_VERSION_PATCH \([0-9]*\)$/\1/p' "$src/include/qmcgi/common.h")
version="$major.$minor.$patch"
for p in "$@"; do
    name=$(basename "$p")
    "$p" --help > "$tmp/help" 2>&1 || fail "$name --help: exit status $?"
    grep -q "^Usage: $name " "$tmp/help" || fail "$name --help: no usage line"
    grep -q "^  -h, --help  *print this help and exit$" "$tmp/help" ||
        fail "$name --help does not list --help"
    # every option line has its meaning on the same line or the next
    awk '/^  -/ { if (opt && !text) bad = bad " " opt; opt = $1; text = (NF > 2) }
         /^                          [^ ]/ { text = 1 }
         END { if (opt && !text) bad = bad " " opt; if (bad) { print bad; exit 1 } }' \
        "$tmp/help" > "$tmp/bad" || fail "$name --help: options without a meaning:$(cat "$tmp/bad")"
    "$p" -h > "$tmp/h" 2>&1 && cmp -s "$tmp/h" "$tmp/help" || fail "$name -h differs from --help"
    "$p" --version > "$tmp/version" 2>&1 || fail "$name --version: exit status $?"
    grep -q "^$name (libqmcgi) $version$" "$tmp/version" ||
        fail "$name --version: $(head -n 1 "$tmp/version")"
    grep -q "^library $version, headers $version$" "$tmp/version" ||
        fail "$name --version: library line"
    "$p" --bogus 1 >/dev/null 2> "$tmp/err"
    status=$?
    [ "$status" -eq 2 ] || fail "$name --bogus: exit status $status"
    grep -q "^$name: unknown option '--bogus' ($name --help lists them)$" "$tmp/err" ||
        fail "$name --bogus: $(cat "$tmp/err")"
    echo "$name: --help, --version, unknown option: ok"
done
[ "$failures" -eq 0 ] || { echo "$failures failure(s)" >&2; exit 1; }
echo "common options: all checks passed"
