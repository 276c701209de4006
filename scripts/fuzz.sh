#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang-14 with ASan + UBSan) and runs them.
#   scripts/fuzz.sh [--time SECONDS] [--parallel N] [--keep-going] [--build-only] [--no-build] [TARGET...]
# See fuzz/README.md. Prints one summary line per target; exits 1 when a target found something.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

all_targets=(fuzz_eaf_read fuzz_eaf_merge fuzz_eaf_check fuzz_capi_image fuzz_video_read)

usage() {
  cat <<USAGE
usage: scripts/fuzz.sh [options] [TARGET...]
Builds the fuzz targets in \$BUILD_DIR (default build-fuzz: clang-14, the library instrumented
with -fsanitize=fuzzer-no-link,address,undefined) and runs each TARGET (default: all of
${all_targets[*]}) for the given time.
  --time SECONDS   run time per target (default 60)
  --parallel N     run up to N targets at once (default 1; each takes one core)
  --keep-going     run in libFuzzer's fork mode and go on after a crash, a timeout or an
                   out-of-memory until the time is up (for long campaigns while a known bug is
                   unfixed); every finding is still saved and counted
  --build-only     build, do not run
  --no-build       run what is built
  -h, --help       this text
Working corpora: .cache/fuzz/<target>/ (or \$SLFACE_FUZZ_WORK/<target>/; seeded from fuzz/corpus/ and, when present, ELAN's
sample from \$SLFACE_SHARED_DIR, default ../shared). Findings: .cache/fuzz/artifacts/.
Logs: .cache/fuzz/logs/<target>.log. Exit status: 0 when no target found anything, 1 when one
did, 2 for a usage or build error.
USAGE
}

time_s=60 parallel=1 keep_going=0 build=1 run=1 targets=()
while (($#)); do
  case "$1" in
    --time) time_s="${2:?--time needs SECONDS}"; shift 2 ;;
    --time=*) time_s="${1#--time=}"; shift ;;
    --parallel|-j) parallel="${2:?--parallel needs N}"; shift 2 ;;
    --parallel=*) parallel="${1#--parallel=}"; shift ;;
    --keep-going) keep_going=1; shift ;;
    --build-only) run=0; shift ;;
    --no-build) build=0; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[[ "$time_s" =~ ^[0-9]+$ && "$time_s" -gt 0 ]] || { echo "fuzz.sh: --time must be a positive number of seconds, not '$time_s'" >&2; exit 2; }
[[ "$parallel" =~ ^[0-9]+$ && "$parallel" -gt 0 ]] || { echo "fuzz.sh: --parallel must be a positive number, not '$parallel'" >&2; exit 2; }
((${#targets[@]})) || targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
  [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz.sh: unknown target '$t' (targets: ${all_targets[*]})" >&2; exit 2; }
done

build_dir="${BUILD_DIR:-build-fuzz}"
work="${SLFACE_FUZZ_WORK:-$here/.cache/fuzz}"  # working corpora, findings, logs
mkdir -p "$work/artifacts" "$work/logs"

# ------------------------------------------------------------------------------------ build
if ((build)); then
  missing=()
  for p in clang-14 libclang-rt-14-dev; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "fuzz.sh: installing ${missing[*]}"
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
  launcher=()
  command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  if [ ! -f "$build_dir/CMakeCache.txt" ]; then
    CC=clang-14 CXX=clang++-14 cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
      -DSLFACE_BUILD_FUZZERS=ON -DSLFACE_BUILD_TESTS=OFF -DSLFACE_BUILD_TOOLS=OFF \
      -DSLFACE_BUILD_EXAMPLES=OFF -DSLFACE_INSTALL=OFF "${launcher[@]}" >/dev/null \
      || { echo "fuzz.sh: cmake configure of $build_dir failed" >&2; exit 2; }
  fi
  cmake --build "$build_dir" -j"${SLFACE_JOBS:-2}" --target "${targets[@]}" \
    || { echo "fuzz.sh: build failed" >&2; exit 2; }
fi
((run)) || exit 0

# -------------------------------------------------------------------------------------- run
shared="${SLFACE_SHARED_DIR:-$here/../shared}"
export SLFACE_MODELS_DIR="${SLFACE_MODELS_DIR:-$here/models}"
# Leaks are findings too; third-party leaks we cannot fix are listed in fuzz/lsan.supp.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1:handle_abort=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$here/fuzz/lsan.supp:print_suppressions=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# Per target: seed folder, -max_len, -timeout (s), -rss_limit_mb, extra flags.
settings() {
  case "$1" in
    fuzz_eaf_read|fuzz_eaf_check) echo "eaf 65536 10 2048 -dict=$here/fuzz/eaf.dict" ;;
    fuzz_eaf_merge)               echo "eaf 65536 15 2048 -dict=$here/fuzz/eaf.dict" ;;
    fuzz_capi_image)              echo "fuzz_capi_image 70000 10 3072" ;;
    fuzz_video_read)              echo "fuzz_video_read 131072 20 3072" ;;
  esac
}

run_target() {
  local t="$1" seeds max_len timeout rss extra
  read -r seeds max_len timeout rss extra <<<"$(settings "$t")"
  local bin="$build_dir/bin/$t" corpus="$work/$t" log="$work/logs/$t.log"
  mkdir -p "$corpus"
  cp -n "$here/fuzz/corpus/$seeds/"* "$corpus/" 2>/dev/null || true
  if [ "$seeds" = eaf ]; then
    # The repository's hand-made files of the data set, when small enough, and ELAN's sample
    # (not in the repository): the whole file is run once below, a shrunk copy is a seed.
    for f in "$here"/data/annotations/*.eaf; do
      [ "$(stat -c %s "$f")" -le "$max_len" ] && cp -n "$f" "$corpus/"
    done
    if [ -f "$shared/elan/elan-sample-3.0.eaf" ]; then
      python3 "$here/fuzz/shrink_eaf.py" "$shared/elan/elan-sample-3.0.eaf" "$corpus/elan-sample-shrunk.eaf" ||
        echo "fuzz.sh: cannot shrink ELAN's sample; fuzzing without it" >&2
    fi
  fi
  local start=$SECONDS status=0 stamp="$work/logs/$t.start"
  touch "$stamp"
  {
    echo "== $t: $(date -u +%FT%TZ), ${time_s} s, max_len $max_len, timeout $timeout s, rss $rss MB, SLFACE_FUZZ_IGNORE=${SLFACE_FUZZ_IGNORE:-}"
    # Full-size files, once each (libFuzzer runs the files it is given and exits).
    local whole=()
    [ "$seeds" = eaf ] && [ -f "$shared/elan/elan-sample-3.0.eaf" ] && whole+=("$shared/elan/elan-sample-3.0.eaf")
    [ "$seeds" = eaf ] && whole+=("$here"/data/annotations/*.eaf)
    if ((${#whole[@]})); then
      "$bin" -timeout=60 -rss_limit_mb="$rss" -artifact_prefix="$work/artifacts/$t-" "${whole[@]}" || status=1
    fi
    local mode=()
    ((keep_going)) && mode=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
    # shellcheck disable=SC2086
    "$bin" "$corpus" "${mode[@]}" -max_total_time="$time_s" -max_len="$max_len" -timeout="$timeout" \
      -rss_limit_mb="$rss" -malloc_limit_mb="$rss" -artifact_prefix="$work/artifacts/$t-" \
      -print_final_stats=1 -use_value_profile=1 $extra || status=1
    echo "== exit $status"
  } >"$log" 2>&1 || true
  summarise "$t" "$log" $((SECONDS - start)) "$stamp"
}

# One line per target, from its log.
summarise() {
  local t="$1" log="$2" secs="$3" stamp="$4"
  local execs cov ft corp found
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
  if [ -z "$execs" ]; then  # fork mode: "#N: cov: ..." lines
    execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#' || true)
  fi
  local last
  last=$(grep -E '^#[0-9]+:?[[:space:]].*cov: ' "$log" | tail -1 || true)
  cov=$(sed -nE 's/.*cov: ([0-9]+).*/\1/p' <<<"$last")
  ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$last")
  corp=$(sed -nE 's/.*corp: ([0-9]+).*/\1/p' <<<"$last")
  # Findings: the artifacts this run wrote (in fork mode, --keep-going, the jobs write them and
  # the log only has their ERROR lines).
  local artifacts
  artifacts=$(find "$work/artifacts" -maxdepth 1 -type f -name "$t-*" -newer "$stamp" | sort || true)
  local n=0
  [ -n "$artifacts" ] && n=$(wc -l <<<"$artifacts")
  if ((n)); then
    found="FOUND $n: $(basename -a $artifacts | tr '\n' ' ')"
    local kinds
    kinds=$(sed -nE 's/.*oom\/timeout\/crash: ([0-9]+\/[0-9]+\/[0-9]+).*/\1/p' <<<"$last")
    [ -n "$kinds" ] && found="$found(oom/timeout/crash $kinds)"
  elif grep -q '^== exit 0' "$log"; then
    found="no findings"
  else
    found="FAILED (see $log)"
  fi
  printf '%-16s %5ss  execs %-10s (%s/s)  cov %-6s ft %-7s corpus %-5s  %s\n' "$t" "$secs" "${execs:-?}" \
    "$([ -n "$execs" ] && echo $((execs / (secs > 0 ? secs : 1))) || echo '?')" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$found" \
    | tee "$work/logs/$t.summary"
}

echo "fuzz.sh: ${targets[*]}: ${time_s} s each, $parallel at a time; logs in $work/logs"
[ -n "${SLFACE_FUZZ_IGNORE:-}" ] && echo "fuzz.sh: SLFACE_FUZZ_IGNORE=$SLFACE_FUZZ_IGNORE: these known oracle findings are not reported"
running=0
for t in "${targets[@]}"; do
  if ((running >= parallel)); then wait -n || true; running=$((running - 1)); fi
  run_target "$t" &
  running=$((running + 1))
done
wait || true

failed=0
for t in "${targets[@]}"; do
  grep -q 'no findings' "$work/logs/$t.summary" 2>/dev/null || failed=1
done
exit "$failed"
