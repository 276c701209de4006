#!/usr/bin/env bash
# The whole test suite: set-up (Debian packages, sample media, build), then every test.
#   scripts/test.sh [--sanitize] [--no-shared] [CTEST OPTIONS...]
#
#   (no option)   build/ (Release) and every test: the README's command.
#   --sanitize    build-asan/ (RelWithDebInfo, -DSLFACE_SANITIZE=ON: AddressSanitizer and
#                 UndefinedBehaviorSanitizer, no recovery) and the suite under them. A finding
#                 (memory error, undefined behaviour, leak) fails its test; the run also fails
#                 when any sanitizer report was written, so that a finding in a child process
#                 (the `slface` a CLI test runs and expects to fail) is not lost. Reports:
#                 build-asan/sanitizer-logs/ (ASan, LSan), and any output file under
#                 build-asan/tests/ holding a UBSan report (gcc's UBSan ignores log_path).
#                 Leaks of third-party code are suppressed by cmake/lsan.supp (each entry
#                 says why). capi_python runs the interpreter with
#                 the ASan runtime preloaded and leak checking off (tests/CMakeLists.txt).
#   --no-shared   SLFACE_SHARED_DIR points at a folder that does not exist, as on a user's clone
#                 with no ../shared beside it (the tests read it at run time: no rebuild).
#   anything else goes to ctest, e.g. `-R 'cli|capi'` for a subset, `-E synth` to leave some out.
#
# Environment: BUILD_DIR (default build, or build-asan with --sanitize), SLFACE_JOBS (build and
# ctest parallelism, default: the number of cores), SLFACE_TARGETS (build only these targets;
# default all, see scripts/setup.sh).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

sanitize=0
no_shared=0
ctest_args=()
while (($#)); do
  case "$1" in
    --sanitize) sanitize=1 ;;
    --no-shared) no_shared=1 ;;
    -h | --help)
      sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'
      exit 0
      ;;
    *) ctest_args+=("$1") ;;
  esac
  shift
done

if ((sanitize)); then
  export BUILD_DIR="${BUILD_DIR:-build-asan}"
  export SLFACE_CMAKE_ARGS="-DSLFACE_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo ${SLFACE_CMAKE_ARGS:-}"
fi
"$here/scripts/setup.sh"
cd "$here"
cd "${BUILD_DIR:-build}"
build="$(pwd)"

if ((no_shared)); then
  export SLFACE_SHARED_DIR="$build/no-shared-dir-does-not-exist"
  [ ! -e "$SLFACE_SHARED_DIR" ] || { echo "test.sh: $SLFACE_SHARED_DIR exists" >&2; exit 1; }
  echo "test.sh: SLFACE_SHARED_DIR=$SLFACE_SHARED_DIR (nothing beside the clone)"
fi

logs=""
if ((sanitize)); then
  grep -q '^SLFACE_SANITIZE:BOOL=ON' CMakeCache.txt || { echo "test.sh: $build is not a sanitizer build" >&2; exit 1; }
  logs="$build/sanitizer-logs"
  rm -rf "$logs"
  mkdir -p "$logs"
  # halt_on_error: the first finding ends the process with a failure; log_path: one report
  # file per process (checked below); detect_leaks: LeakSanitizer at exit.
  export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:check_initialization_order=1:strict_init_order=1:log_path=$logs/asan:strip_path_prefix=$here/"
  export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$logs/ubsan:strip_path_prefix=$here/"
  export LSAN_OPTIONS="suppressions=$here/cmake/lsan.supp:print_suppressions=0"
  # Sanitized programs run several times slower: a generous default per-test timeout.
  ctest_args=(--timeout 3600 "${ctest_args[@]}")
fi

status=0
ctest --output-on-failure -j"${SLFACE_JOBS:-$(nproc)}" "${ctest_args[@]}" || status=$?

if [ -n "$logs" ]; then
  shopt -s nullglob
  reports=("$logs"/*)
  # gcc's UBSan inside ASan ignores log_path and prints to stderr: a child process's report
  # ends up in the output files its test keeps (tests/scratch/...), so look there too.
  while IFS= read -r f; do reports+=("$f"); done < <(grep -rlIs -e 'runtime error: ' -e 'Sanitizer:' "$build/tests" || true)
  if ((${#reports[@]})); then
    echo "test.sh: ${#reports[@]} sanitizer report(s) in $logs:" >&2
    for r in "${reports[@]}"; do
      echo "==== $r" >&2
      head -n 60 "$r" >&2
    done
    status=1
  else
    echo "test.sh: no sanitizer report"
  fi
fi
exit "$status"
