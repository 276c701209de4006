#!/usr/bin/env bash
# Self-test of tests/slurm/cluster.sh on a real one-node Slurm cluster (installed from Debian's
# packages when missing): start it in a fresh temporary folder, submit a 4-task array whose
# tasks each write one file, wait for it, check the 4 files, the 4 task logs and the 4
# completion records, check that a failing task is reported as a failure, stop the daemons by
# their PIDs and check that none is left. Exit 0 only when all of that held; 1 otherwise,
# including when Slurm cannot be installed (that is a failure, never a skip).
#   bash tests/slurm/selftest.sh        (as root; about 20 s after the install)
# Environment: SLURM_SELFTEST_KEEP=1 keeps the folder (logs, conf) even on success.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cluster="$here/cluster.sh"
t0=$SECONDS
checks=0
dir=""

fail() {
  echo "slurm selftest: FAILED: $*" >&2
  exit 1
}
pass() {
  checks=$((checks + 1))
  echo "slurm selftest: ok $checks: $*"
}

cleanup() {
  local rc=$?
  trap - EXIT
  if [ -n "$dir" ] && [ -d "$dir/run" ]; then
    bash "$cluster" stop "$dir" || rc=1
  fi
  if [ "$rc" -eq 0 ] && [ -z "${SLURM_SELFTEST_KEEP:-}" ]; then
    rm -rf "$dir"
  elif [ -n "$dir" ]; then
    echo "slurm selftest: folder kept: $dir (conf in etc/, daemon logs in log/, task logs in out/)" >&2
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

[ "$(id -u)" -eq 0 ] || fail "must run as root (the cluster's daemons and jobs run as root)"
install_start=$SECONDS
bash "$cluster" install || fail "Slurm is not installed and could not be installed: the Slurm test did NOT run"
echo "slurm selftest: packages ready in $((SECONDS - install_start)) s"

dir=$(mktemp -d /tmp/slurm-selftest.XXXXXX) || fail "mktemp"
run_start=$SECONDS
bash "$cluster" start "$dir" || fail "the cluster did not start"
# shellcheck source=/dev/null
. "$dir/env.sh"
pass "cluster up: $(scontrol ping | head -n 1)"

# A 4-task array shaped like `slface batch --slurm-script`'s: time, memory, CPUs and one log
# per task. Each task writes its file under a temporary name and renames it.
mkdir -p "$dir/out"
cat >"$dir/array.sbatch" <<EOF
#!/bin/bash
#SBATCH --job-name=selftest
#SBATCH --array=0-3
#SBATCH --time=2
#SBATCH --mem=64
#SBATCH --cpus-per-task=1
#SBATCH --output=$dir/out/logs/task-%A_%a.log
set -eu
k=\$SLURM_ARRAY_TASK_ID
echo "task \$k of \$SLURM_ARRAY_JOB_ID on \$SLURMD_NODENAME"
echo "task \$k of \$SLURM_ARRAY_JOB_ID" >"$dir/out/shard-\$k.txt.tmp"
mv "$dir/out/shard-\$k.txt.tmp" "$dir/out/shard-\$k.txt"
EOF
mkdir -p "$dir/out/logs"
job=$(sbatch --parsable "$dir/array.sbatch") || fail "sbatch refused the array script"
job=${job%%;*}
pass "submitted array job $job"
bash "$cluster" wait "$dir" "$job" 120 || fail "array job $job did not complete"
pass "array job $job: every task COMPLETED with exit code 0:0"

for k in 0 1 2 3; do
  f="$dir/out/shard-$k.txt"
  [ "$(cat "$f" 2>/dev/null)" = "task $k of $job" ] || fail "$f missing or wrong: '$(cat "$f" 2>&1)'"
  log="$dir/out/logs/task-${job}_$k.log"
  grep -q "^task $k of $job on " "$log" 2>/dev/null || fail "task log $log missing or wrong"
done
pass "4 task files and 4 task logs with the right contents"
[ -z "$(ls "$dir"/out/*.tmp 2>/dev/null)" ] || fail "temporary files left in $dir/out"

n=$(grep -cE "ArrayJobId=$job .*JobState=COMPLETED|JobState=COMPLETED .*ArrayJobId=$job " "$dir/log/jobcomp.txt")
[ "$n" -eq 4 ] || fail "$n COMPLETED records of job $job in the job completion file, expected 4"
[ -z "$(squeue -h)" ] || fail "queue not empty: $(squeue -h)"
pass "4 COMPLETED records in the job completion file, queue empty"

# The wait must not pass a task that failed: task 1 of this array exits with 3.
cat >"$dir/failing.sbatch" <<EOF
#!/bin/bash
#SBATCH --array=0-1
#SBATCH --time=1
#SBATCH --mem=64
#SBATCH --output=$dir/out/logs/failing-%A_%a.log
echo "failing task \$SLURM_ARRAY_TASK_ID"
exit \$((SLURM_ARRAY_TASK_ID * 3))
EOF
bad=$(sbatch --parsable "$dir/failing.sbatch") || fail "sbatch refused the failing script"
bad=${bad%%;*}
if out=$(bash "$cluster" wait "$dir" "$bad" 60 2>&1); then
  echo "$out" >&2
  fail "wait passed job $bad whose task 1 exited with 3"
fi
grep -q 'ArrayTaskId=1 JobState=FAILED ExitCode=3:0' <<<"$out" || { echo "$out" >&2; fail "wait did not report task 1 FAILED with 3:0"; }
grep -q 'ArrayTaskId=0 JobState=COMPLETED ExitCode=0:0' <<<"$out" || { echo "$out" >&2; fail "wait did not report task 0 COMPLETED"; }
pass "a task exiting with 3 fails the wait, and is named"

pids=$(cat "$dir"/run/*.bgpid)
bash "$cluster" stop "$dir" || fail "stop failed"
for p in $pids; do
  # One read of the process state: ended (no /proc entry) or a zombie not yet reaped by init.
  state=$(awk '{print $3}' "/proc/$p/stat" 2>/dev/null)
  [ -z "$state" ] || [ "$state" = Z ] || fail "pid $p still running after stop (state $state)"
done
pass "daemons stopped by PID ($(wc -w <<<"$pids") processes: munged slurmctld slurmd watchdog)"
[ ! -S "$dir/munge/munged.socket" ] || fail "munged's socket still there after stop"

echo "slurm selftest: all $checks checks passed; cluster run $((SECONDS - run_start)) s, whole test $((SECONDS - t0)) s"
