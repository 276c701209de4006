#!/usr/bin/env bash
# slface batch on a real one-node Slurm cluster (cluster.sh: Debian's slurmctld, slurmd and munge,
# installed when missing, all state in a temporary folder, stopped by PID): four real clips,
# `slface batch --slurm-script` writes the job array (4 shards), `sbatch` runs it, and when every
# task has COMPLETED, every output is checked (slface check-eaf) and `slface batch --summary`
# gathers the 4 shards' summaries (4 videos done). Then the same script submitted again skips
# all four (the records hold). Exit 0 only when all of that held; 1 otherwise, including when
# Slurm cannot be installed (a failure, never a skip).
#   bash tests/slurm/batch_test.sh BIN_DIR MEDIA_DIR      (as root; ctest: slurm_batch)
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cluster="$here/cluster.sh"
bin="${1:?usage: batch_test.sh BIN_DIR MEDIA_DIR}"
media="${2:?usage: batch_test.sh BIN_DIR MEDIA_DIR}"
slface="$bin/slface"
dir=""
checks=0

fail() {
  echo "slurm batch test: FAILED: $*" >&2
  exit 1
}
pass() {
  checks=$((checks + 1))
  echo "slurm batch test: ok $checks: $*"
}
cleanup() {
  local rc=$?
  trap - EXIT
  if [ -n "$dir" ] && [ -d "$dir/cluster/run" ]; then
    bash "$cluster" stop "$dir/cluster" || rc=1
  fi
  if [ "$rc" -eq 0 ]; then
    rm -rf "$dir"
  elif [ -n "$dir" ]; then
    echo "slurm batch test: folder kept: $dir" >&2
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

[ "$(id -u)" -eq 0 ] || fail "must run as root (the cluster's daemons and jobs run as root)"
[ -x "$slface" ] || fail "$slface: not built"
bash "$cluster" install || fail "Slurm is not installed and could not be installed: the Slurm test did NOT run"

dir=$(mktemp -d /tmp/slurm-batch.XXXXXX) || fail "mktemp"
chmod 0755 "$dir"
mkdir -p "$dir/corpus/session1" "$dir/corpus/session2"
"$bin/slface_to_ppm" --clip "$media/franck.mp4" "$dir/corpus/session1/cam_a.mp4" 50 0 &&
  "$bin/slface_to_ppm" --clip "$media/franck.mp4" "$dir/corpus/session1/cam_b.mp4" 40 2000 &&
  "$bin/slface_to_ppm" --clip "$media/cap13_edit2.mp4" "$dir/corpus/session2/cam_a.mp4" 45 0 &&
  "$bin/slface_to_ppm" --clip "$media/cap13_edit2.mp4" "$dir/corpus/session2/cam_b.mp4" 35 400 ||
  fail "cannot make the clips"
pass "4 clips in $dir/corpus"

bash "$cluster" start "$dir/cluster" || fail "the cluster did not start"
# shellcheck source=/dev/null
. "$dir/cluster/env.sh"
pass "cluster up: $(scontrol ping | head -n 1)"

# The three commands of the README: write the script, submit it, gather the summaries.
"$slface" batch --slurm-script "$dir/slface.sbatch" --shards 4 --cpus-per-task 1 "$dir/corpus" --out-dir "$dir/out" ||
  fail "slface batch --slurm-script failed"
grep -q '^#SBATCH --array=0-3$' "$dir/slface.sbatch" || fail "no 4-task array in the script"
grep -q '^#SBATCH --time=[0-9]' "$dir/slface.sbatch" || fail "no time per task in the script"
grep -q '^#SBATCH --mem=[0-9]*M$' "$dir/slface.sbatch" || fail "no memory per task in the script"
pass "script: $(grep -c '^#SBATCH' "$dir/slface.sbatch") #SBATCH lines, $(grep '^#SBATCH --time' "$dir/slface.sbatch"), $(grep '^#SBATCH --mem' "$dir/slface.sbatch")"

submit_and_wait() {
  local job
  job=$(sbatch --parsable "$dir/slface.sbatch") || fail "sbatch refused the script"
  job="${job%%;*}"
  bash "$cluster" wait "$dir/cluster" "$job" 600 >&2 || fail "job $job did not complete"
  echo "$job"
}
job=$(submit_and_wait) || exit 1
pass "job array $job: 4 tasks COMPLETED"

for f in session1/cam_a session1/cam_b session2/cam_a session2/cam_b; do
  [ -f "$dir/out/$f.eaf" ] || fail "$dir/out/$f.eaf: missing"
  [ -f "$dir/out/${f}_timeseries.csv" ] || fail "$dir/out/${f}_timeseries.csv: missing"
  "$slface" check-eaf "$dir/out/$f.eaf" >/dev/null || fail "$dir/out/$f.eaf: check-eaf failed"
done
logs=$(find "$dir/out/.slface-batch/logs" -name "slurm-${job}_*.log" | wc -l)
[ "$logs" -eq 4 ] || fail "expected 4 task logs, found $logs"
pass "4 outputs pass check-eaf; 4 task logs"

"$slface" batch --summary "$dir/out" >"$dir/summary.txt" || fail "batch --summary: exit $? ($(cat "$dir/summary.txt"))"
rows=$(tail -n +2 "$dir/out/.slface-batch/summary.csv" | grep -c ',done,')
[ "$rows" -eq 4 ] || fail "the gathered summary has $rows done rows, not 4: $(cat "$dir/out/.slface-batch/summary.csv")"
pass "gathered: $(head -n 1 "$dir/summary.txt")"

# Submitted again (a rerun after pre-emption does the same): nothing is redone.
job=$(submit_and_wait) || exit 1
"$slface" batch --summary "$dir/out" >"$dir/summary.txt" || fail "batch --summary after the rerun: exit $?"
skipped=$(tail -n +2 "$dir/out/.slface-batch/summary.csv" | grep -c ',skipped,')
[ "$skipped" -eq 4 ] || fail "the rerun redid videos: $(cat "$dir/out/.slface-batch/summary.csv")"
pass "rerun (job $job): all 4 skipped"
echo "slurm batch test: all $checks checks passed"
