#!/bin/sh
# Is a dependency set of scripts/install-deps.sh enough? Runs a command on
# this Debian machine as if only the base system and the set were
# installed, without uninstalling anything:
#
# - kept: the packages a minimal Debian has (Essential: yes, Priority:
#   required, and apt), the set's packages, and everything they depend on
#   (Depends and Pre-Depends, recursively; not Recommends, which
#   install-deps.sh does not install);
# - hidden: every file under /usr of every other installed package
#   (overlay whiteouts in a private mount namespace), and all of
#   /usr/local and /opt;
# - the command runs in a copy of git HEAD (git archive) with a clean
#   environment (PATH=/usr/bin:/bin:/usr/sbin:/sbin), so that nothing of
#   this checkout or the caller's shell leaks in.
#
# usage: sh scripts/deps-check.sh SET [COMMAND]
#   SET      demo, test, bench or all (scripts/install-deps.sh)
#   COMMAND  run in the copy (default: make demo, which first runs
#            install-deps.sh demo: it must find the set installed)
# Needs root (unshare -m, mount), overlayfs and python3 (to write the
# whiteouts). Prints the counts, the command's output, and its exit
# status, which is the script's.
set -eu
[ $# -ge 1 ] || { echo "usage: $0 SET [COMMAND]" >&2; exit 2; }
set_name=$1
cmd=${2:-make demo}
src=$(git rev-parse --show-toplevel)
pkgs=$(sh "$src/scripts/install-deps.sh" --list "$set_name")
missing=
for p in $pkgs; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' ||
        missing="$missing $p"
done
[ -z "$missing" ] || { echo "deps-check: not installed here:$missing" >&2; exit 2; }

tmp=$(mktemp -d /tmp/qmcgi-deps.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
dpkg-query -W -f='${db:Status-Abbrev} ${Package} ${Priority} ${Essential}\n' |
    awk '$1 == "ii" { print $2 > "'"$tmp/installed"'" }
         $1 == "ii" && ($3 == "required" || $4 == "yes") { print $2 }' \
    >"$tmp/base"
echo apt >>"$tmp/base"
# shellcheck disable=SC2046
apt-cache depends --recurse --installed --no-recommends --no-suggests \
    --no-conflicts --no-breaks --no-replaces --no-enhances \
    $(cat "$tmp/base") $pkgs 2>/dev/null |
    awk '/^[^ <]/ { print $1 }' | sort -u >"$tmp/keep"
sort -u "$tmp/installed" | comm -23 - "$tmp/keep" >"$tmp/hidden"
# the files of the hidden packages that no kept package also owns, under
# /usr (merged /usr: /bin, /lib, ... are /usr/bin, /usr/lib, ...)
xargs dpkg -L <"$tmp/hidden" 2>/dev/null | sort -u >"$tmp/hidden-files"
xargs dpkg -L <"$tmp/keep" 2>/dev/null | sort -u >"$tmp/keep-files"
comm -23 "$tmp/hidden-files" "$tmp/keep-files" |
    sed -E 's#^/(bin|sbin|lib|lib32|lib64|libx32)/#/usr/\1/#' |
    grep '^/usr/' | sort -u >"$tmp/whiteouts"
echo "deps-check: set $set_name: $(wc -l <"$tmp/keep") packages kept" \
     "($(wc -l <"$tmp/base") base), $(wc -l <"$tmp/hidden") hidden" \
     "($(wc -l <"$tmp/whiteouts") files)"

mkdir "$tmp/src" "$tmp/ovl"
git -C "$src" archive HEAD | tar -x -C "$tmp/src"
py=/usr/bin/python3
[ -x "$py" ] || py=$(command -v python3)
export tmp cmd py
unshare -m --propagation private sh -c '
set -eu
mount -t tmpfs tmpfs "$tmp/ovl"
mkdir "$tmp/ovl/upper" "$tmp/ovl/work" "$tmp/ovl/upper/local"
"$py" - "$tmp/whiteouts" "$tmp/ovl/upper" <<"PY"
import os, stat, sys
upper = sys.argv[2]
def whiteout(rel):
    # through the real directories: an upper directory where the lower
    # one is a symlink would hide the target of the symlink
    real = os.path.realpath(os.path.join("/usr", os.path.dirname(rel)))
    if real != "/usr" and not real.startswith("/usr/"):
        return
    p = os.path.join(upper, os.path.relpath(real, "/usr"),
                     os.path.basename(rel))
    try:
        os.makedirs(os.path.dirname(p), exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        return  # below a whiteout already: hidden with it
    if not os.path.lexists(p):
        os.mknod(p, stat.S_IFCHR | 0o000, os.makedev(0, 0))
for line in open(sys.argv[1]):
    path = line.rstrip("\n")
    # directories stay (they may hold files of kept packages)
    if os.path.isdir(path) and not os.path.islink(path):
        continue
    whiteout(path[len("/usr/"):])
for name in os.listdir("/usr/local"):
    whiteout(os.path.join("local", name))
PY
mount -t overlay overlay \
    -o "lowerdir=/usr,upperdir=$tmp/ovl/upper,workdir=$tmp/ovl/work" /usr
mount -t tmpfs tmpfs /opt
cd "$tmp/src"
exec env -i PATH=/usr/bin:/bin:/usr/sbin:/sbin HOME="$tmp" LANG=C.UTF-8 \
    sh -c "$cmd"
'
