#!/usr/bin/env bash
# The Debian packages, built and used as a user gets them (issue 13):
#  1. scripts/deb.sh builds libslface0, libslface-dev and slface with dpkg-buildpackage
#     (--incremental: a rerun compiles only what changed since the last run of this test);
#  2. dpkg -x unpacks the three into a scratch root under /tmp (outside the source and build
#     trees), and the files are where the README says: the libraries in /usr/lib/<triplet>, the
#     models in /usr/share/slface/models, the man page, the bash completion, the ELAN folder,
#     the headers, the CMake package and slface.pc; nothing carries an RPATH;
#  3. with the source tree and the build tree hidden (a private mount namespace puts an empty
#     tmpfs over each) and a clean environment (no SLFACE_MODELS_DIR), the scratch root's
#     `slface pose` (LD_LIBRARY_PATH = its lib folder) finds the face of audrey.jpg with the
#     same pose as the build tree's slface, every libslface library it loads is the scratch
#     root's, and with the scratch root's models moved away it fails naming
#     <root>/usr/share/slface/models: the models are found relative to the library there; the
#     installed ELAN extension's script, run in its folder as ELAN runs it, finds the root's
#     slface and answers RESULT: DONE. with a Blink tier for cap13_edit2.mp4;
#  4. the man page renders (man -l) with a section for every command `slface help` lists;
#  5. the completion parses (bash -n) and completes commands, options and option values.
#   deb_test.sh SOURCE_DIR BUILD_BIN_DIR WORK_DIR MEDIA_DIR
set -euo pipefail
source_dir="$(cd "$1" && pwd)"
bin_dir="$(cd "$2" && pwd)"
work="$3"
media="$4"
build_dir="$(dirname "$bin_dir")"
fail() { echo "deb_test: FAIL: $*" >&2; exit 1; }
mkdir -p "$work"
work="$(cd "$work" && pwd)"
image="$media/audrey.jpg"
[ -f "$image" ] || fail "missing $image (scripts/fetch-media.sh)"

# ---------------------------------------------------------------- 1. build
start=$(date +%s)
"$source_dir/scripts/deb.sh" --out "$work/deb" --jobs "${SLFACE_JOBS:-2}" --incremental >"$work/deb.log" 2>&1 ||
  { tail -n 40 "$work/deb.log" >&2; fail "scripts/deb.sh failed (log: $work/deb.log)"; }
echo "deb_test: packages built in $(( $(date +%s) - start )) s"
version="$(dpkg-parsechangelog -l "$source_dir/debian/changelog" -S Version)"
arch="$(dpkg --print-architecture)"
triplet="$(dpkg-architecture -qDEB_HOST_MULTIARCH)"

# ---------------------------------------------------------------- 2. unpack, where things are
root="$(mktemp -d /tmp/slface-deb-root.XXXXXX)"
trap 'rm -rf "$root"' EXIT
for p in libslface0 libslface-dev slface; do
  deb="$work/deb/${p}_${version}_${arch}.deb"
  [ -f "$deb" ] || fail "no $deb"
  dpkg -x "$deb" "$root"
done
lib="$root/usr/lib/$triplet"
for f in "$lib/libslface_core.so.0" "$lib/libslface_c.so.0" "$lib/libslface_io.so.0" \
         "$root/usr/share/slface/models/svr_pose.txt" "$root/usr/share/slface/models/states.txt" \
         "$root/usr/share/slface/models/profile_yaw.txt" \
         "$root/usr/bin/slface" "$root/usr/share/man/man1/slface.1.gz" \
         "$root/usr/share/bash-completion/completions/slface" \
         "$root/usr/include/slface/slface.h" "$root/usr/include/slface/slface.hpp" "$lib/libslface_c.so" \
         "$lib/cmake/slface/slfaceConfig.cmake" "$lib/pkgconfig/slface.pc"; do
  [ -e "$f" ] || fail "the packages have no ${f#"$root"}"
done
if [ -d "$source_dir/tools/elan-recognizer" ]; then
  for f in "$source_dir"/tools/elan-recognizer/*; do
    installed="$root/usr/share/slface/elan-recognizer/$(basename "$f")"
    [ -e "$installed" ] || fail "the slface package has no ${installed#"$root"}"
    [ ! -x "$f" ] || [ -x "$installed" ] || fail "${installed#"$root"} is not executable"
  done
fi
dpkg-deb -f "$work/deb/libslface0_${version}_${arch}.deb" Depends | grep -q 'libdlib-data' ||
  fail "libslface0 does not depend on libdlib-data"
if command -v readelf >/dev/null; then
  for f in "$root/usr/bin/slface" "$lib"/libslface_*.so.0; do
    ! readelf -d "$f" | grep -qE 'RPATH|RUNPATH' || fail "${f#"$root"} has an RPATH"
  done
fi
pc_include="$(realpath -m "$(PKG_CONFIG_PATH="$lib/pkgconfig" pkg-config --cflags-only-I slface | sed 's/^-I//; s/ *$//')")"
pc_lib="$(realpath -m "$(PKG_CONFIG_PATH="$lib/pkgconfig" pkg-config --libs-only-L slface | sed 's/^-L//; s/ *$//')")"
[ "$pc_include" = "$root/usr/include" ] && [ "$pc_lib" = "$lib" ] || fail "slface.pc gives $pc_include and $pc_lib"

# ---------------------------------------------------------------- 3. run with no tree in reach
cp "$image" "$root/audrey.jpg"
cp "$media/cap13_edit2.mp4" "$root/clip.mp4"
expected="$("$bin_dir/slface" pose "$root/audrey.jpg")"
hidden=("$source_dir")
case "$build_dir/" in "$source_dir/"*) ;; *) hidden+=("$build_dir") ;; esac
cat >"$root/run.sh" <<'EOF'
# In a private mount namespace: the trees hidden, a clean environment, the scratch root's slface.
set -eu
root="$1"; lib="$2"; shift 2
for d in "$@"; do mount -t tmpfs -o size=1m slface-hidden "$d"; done
for d in "$@"; do [ -z "$(ls -A "$d")" ] || { echo "not hidden: $d"; exit 1; }; done
run() { env -i PATH=/usr/bin:/bin LD_LIBRARY_PATH="$lib" "$root/usr/bin/slface" "$@"; }
echo "== pose"
run pose "$root/audrey.jpg"
echo "== libraries"
env -i PATH=/usr/bin:/bin LD_LIBRARY_PATH="$lib" LD_TRACE_LOADED_OBJECTS=1 "$root/usr/bin/slface" | grep libslface
echo "== no models"
mv "$root/usr/share/slface/models" "$root/models.away"
status=0
run pose "$root/audrey.jpg" 2>&1 || status=$?
mv "$root/models.away" "$root/usr/share/slface/models"
echo "== status $status"
echo "== help"
run help
echo "== recognizer"
# ELAN's Recognizer mode: the installed extension's script, run in its folder as ELAN runs it,
# must find the root's own slface (PREFIX/share/slface/elan-recognizer -> PREFIX/bin/slface).
cd "$root/usr/share/slface/elan-recognizer"
: >"$root/blink.xml"
printf '%s\n' '<?xml version="1.0" encoding="UTF-8"?>' '<PARAM>' \
  "<param name=\"source\">$root/clip.mp4</param>" "<param name=\"blink\">$root/blink.xml</param>" '</PARAM>' |
  env -i PATH=/usr/bin:/bin LD_LIBRARY_PATH="$lib" ./slface-recognizer 2>&1 | tail -n 2
head -c 300 "$root/blink.xml"; echo
EOF
out="$(unshare --mount --propagation private sh "$root/run.sh" "$root" "$lib" "${hidden[@]}" 2>&1)" ||
  fail "the run from the scratch root failed: $out"
section() { printf '%s\n' "$out" | sed -n "/^== $1\$/,/^== /p" | sed '1d;$d'; }
echo "$out" | sed 's/^/  | /'
pose="$(section pose)"
[ "$pose" = "$expected" ] || fail "pose from the package: '$pose', from the build tree: '$expected'"
[[ $pose == *"face 0: box"* ]] || fail "no face found in audrey.jpg: '$pose'"
loaded="$(section libraries)"
[ "$(printf '%s\n' "$loaded" | grep -c "=> $lib/libslface_")" -ge 4 ] || fail "libslface not loaded from $lib: $loaded"
! printf '%s\n' "$loaded" | grep -v "=> $lib/" | grep -q . || fail "a libslface library from elsewhere: $loaded"
no_models="$(section 'no models')"
[[ $out == *"== status 1"* ]] || fail "slface pose without its models did not fail with status 1"
[[ $no_models == *"looked in $root/usr/share/slface/models"* ]] ||
  fail "without the models the error does not name $root/usr/share/slface/models: $no_models"

recognizer="$(section recognizer)"
[[ $recognizer == *"RESULT: DONE."* ]] || fail "the installed ELAN recognizer did not finish: $recognizer"
[[ $recognizer == *'<TIER '*'columns="Blink"'* ]] || fail "the installed ELAN recognizer wrote no Blink tier: $recognizer"

# ---------------------------------------------------------------- 4. the man page
commands="$(section help | sed -n '/^commands:$/,/^$/p' | sed -n 's/^  \([a-z][a-z-]*\).*/\1/p')"
[ "$(echo "$commands" | wc -w)" -ge 15 ] || fail "slface help lists only: $commands"
if command -v man >/dev/null; then
  page="$(MANWIDTH=100 man -l "$root/usr/share/man/man1/slface.1.gz" 2>"$work/man.err")" || fail "man -l failed: $(cat "$work/man.err")"
  [[ $page == *"slface - head pose and facial states"* ]] || fail "the man page has no NAME line"
  for c in $commands; do
    printf '%s\n' "$page" | grep -qx "   $c" || fail "the man page has no section for $c"
  done
  echo "deb_test: man page: $(printf '%s\n' "$page" | wc -l) lines, sections for: $(echo $commands)"
else
  zcat "$root/usr/share/man/man1/slface.1.gz" | groff -man -Tutf8 -z || fail "groff cannot render the man page"
fi

# ---------------------------------------------------------------- 5. the bash completion
completion="$root/usr/share/bash-completion/completions/slface"
bash -n "$completion" || fail "bash -n $completion"
complete_words() {  # complete_words WORD... : the candidates for the last word
  bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _slface; printf "%s\n" "${COMPREPLY[@]}"' \
    _ "$completion" "$@"
}
got="$(complete_words slface '')"
for c in $commands; do printf '%s\n' "$got" | grep -qx "$c" || fail "no completion of the command $c"; done
[ "$(complete_words slface pose --c)" = "--csv" ] || fail "slface pose --c does not complete to --csv"
[ "$(complete_words slface help rec)" = "recognize" ] || fail "slface help rec does not complete to recognize"
[ "$(complete_words slface landmarks --method '' | tr '\n' ' ')" = "lem dlib ensemble " ] ||
  fail "slface landmarks --method completes to '$(complete_words slface landmarks --method '')'"
complete_words slface annotate --yaw | grep -qx -- --yaw-threshold || fail "annotate --yaw-threshold is not completed"
echo "deb_test: ok (packages $version for $arch, run from $root with $(echo "${hidden[@]}") hidden)"
