#!/usr/bin/env bash
# Builds the Debian packages libslface0, libslface-dev and slface (debian/) with
#   dpkg-buildpackage -us -uc -b
# in a copy of the source tree, so that the checkout gets no obj-*/ or debian/tmp and the .deb
# files land in one folder. The missing build dependencies (debian/control's Build-Depends, as
# dpkg-checkbuilddeps reports them, and debhelper itself) are installed with apt-get first.
#   scripts/deb.sh [--out DIR] [--jobs N] [--incremental]
#
#   --out DIR       where the .deb files go (default build/deb); the copy of the source is
#                   DIR/src/libslface-VERSION, the build folder inside it
#   --jobs N        parallel compile jobs (default: the number of cores)
#   --incremental   keep the previous run's build folder (dpkg-buildpackage -nc): only what
#                   changed is compiled again (the test package_deb uses it)
# Uses ccache when it is installed and no compiler launcher is set.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

out="$here/build/deb"
jobs="$(nproc)"
incremental=0
while (($#)); do
  case "$1" in
    --out) out="$2"; shift ;;
    --jobs) jobs="$2"; shift ;;
    --incremental) incremental=1 ;;
    -h | --help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "deb.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$out"
out="$(cd "$out" && pwd)"

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
apt_install() {
  echo "deb.sh: installing $*"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}
tools=()
for p in debhelper dpkg-dev fakeroot; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || tools+=("$p")
done
((${#tools[@]} == 0)) || apt_install "${tools[@]}"
# "dpkg-checkbuilddeps: error: Unmet build dependencies: cmake (>= 3.16) python3:any ..."
unmet="$(cd "$here" && dpkg-checkbuilddeps 2>&1 | sed -n 's/.*Unmet build dependencies: //p' || true)"
if [ -n "$unmet" ]; then
  read -r -a missing <<<"$(echo "$unmet" | sed -E 's/\([^)]*\)//g; s/:any//g; s/\|[^ ]*//g')"
  apt_install "${missing[@]}"
fi

version="$(dpkg-parsechangelog -l "$here/debian/changelog" -S Version)"
src="$out/src/libslface-$version"
if ((incremental)) && [ -d "$src" ]; then
  # Refresh the copy in place: changed files get new times, the build folder stays.
  find "$src" -mindepth 1 -maxdepth 1 ! -name 'obj-*' ! -name debian -exec rm -rf {} +
  rm -rf "$src/debian"
else
  rm -rf "$out/src"
fi
mkdir -p "$src"
cd "$here"
if git rev-parse --git-dir >/dev/null 2>&1; then
  # Tracked files and new ones not ignored: the working tree as it is, without build*/ .cache/.
  git ls-files -z -c -o --exclude-standard | while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done |
    tar --null -T - -cf - | tar -xf - -C "$src"
else
  tar --exclude='./build*' --exclude=./.cache --exclude=./.git -cf - . | tar -xf - -C "$src"
fi

if [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ] && command -v ccache >/dev/null 2>&1; then
  export CMAKE_C_COMPILER_LAUNCHER=ccache CMAKE_CXX_COMPILER_LAUNCHER=ccache
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$src}"
fi
flags=(-us -uc -b "-j$jobs")
((incremental)) && flags+=(-nc)
rm -f "$out"/src/*.deb "$out"/src/*.ddeb "$out"/src/*.changes "$out"/src/*.buildinfo
start=$(date +%s)
(cd "$src" && dpkg-buildpackage "${flags[@]}")
rm -f "$out"/*.deb "$out"/*.ddeb
mv "$out"/src/*.deb "$out"/
find "$out/src" -maxdepth 1 -name '*.ddeb' -exec mv {} "$out"/ \;
echo "deb.sh: $(( $(date +%s) - start )) s; in $out:"
ls -1 "$out"/*.deb
