#!/usr/bin/env bash
# A real single-node Slurm cluster (Debian 12's slurmctld, slurmd and munge) that lives in one
# folder, on its own ports, for the integration tests. Nothing system-wide is used or touched:
# the munge key, munged's socket, slurm.conf, the controller's state, the node's spool, the
# PID files and every log are under DIR; the daemons are stopped by the PIDs recorded at start.
#
#   cluster.sh install              installs slurmctld slurmd slurm-client munge when missing
#   cluster.sh start DIR            install, configure under DIR, start munged, slurmctld and
#                                   slurmd, wait until the node is idle; writes DIR/env.sh
#                                   (`export SLURM_CONF=DIR/etc/slurm.conf`) for the clients
#   cluster.sh wait DIR JOBID [S]   wait (at most S seconds, default 120) until JOBID (a job
#                                   or a whole array) has left the queue; exit 0 only when
#                                   every task ended COMPLETED with exit code 0:0
#   cluster.sh stop DIR             cancel what is left, stop slurmd, slurmctld, munged by PID
#                                   (TERM, then KILL after 10 s); safe to call twice
#   cluster.sh logs DIR             print the end of every daemon log
#   cluster.sh env DIR              print the line that points the clients at this cluster
#
# Sourced (`. cluster.sh`), it only defines the functions slurm_install, slurm_start,
# slurm_wait, slurm_stop, slurm_logs.
# The cluster is stopped as well when its owner process ends (a watchdog polls it every
# second): SLURM_TEST_OWNER_PID, default the process that ran `start`; 0 turns this off.
# Exit status: 0 done; 1 failure (with the reason on stderr and the daemons' logs); 2 usage.
# See tests/slurm/README.md for why each setting is what it is.

slurm_sourced=1
[ "${BASH_SOURCE[0]}" = "$0" ] && slurm_sourced=0
slurm_packages=(slurmctld slurmd slurm-client munge)
slurm_commands=(slurmctld slurmd sbatch squeue scontrol scancel sacct munged mungekey munge)

slurm_die() {
  echo "slurm cluster: ERROR: $*" >&2
  return 1
}

slurm_missing_commands() {
  local c
  for c in "${slurm_commands[@]}"; do
    command -v "$c" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin:/sbin" command -v "$c" >/dev/null 2>&1 ||
      echo "$c"
  done
}

# Installs the Debian packages when a command is missing. apt-get update runs only when apt
# does not know the packages yet. A policy-rc.d that forbids starting services is put in
# place for the install when the machine has none, so that the packages' scripts never start
# a system-wide munged or slurmd.
slurm_install() {
  export PATH="$PATH:/usr/sbin:/sbin"
  [ -z "$(slurm_missing_commands)" ] && return 0
  [ "$(id -u)" -eq 0 ] || { slurm_die "not root: cannot apt-get install ${slurm_packages[*]}"; return 1; }
  command -v apt-get >/dev/null || { slurm_die "no apt-get: cannot install ${slurm_packages[*]}"; return 1; }
  local policy=/usr/sbin/policy-rc.d made_policy=0 rc=0 log start=$SECONDS
  log=$(mktemp /tmp/slurm-install.XXXXXX.log)
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\n# put here by tests/slurm/cluster.sh during its apt-get install\nexit 101\n' >"$policy"
    chmod 755 "$policy"
    made_policy=1
  fi
  if ! apt-cache show "${slurm_packages[@]}" >/dev/null 2>&1; then
    apt-get update -qq >>"$log" 2>&1 || rc=$?
  fi
  if [ "$rc" -eq 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      -o DPkg::Lock::Timeout=300 "${slurm_packages[@]}" >>"$log" 2>&1 || rc=$?
  fi
  [ "$made_policy" -eq 1 ] && rm -f "$policy"
  if [ "$rc" -ne 0 ] || [ -n "$(slurm_missing_commands)" ]; then
    tail -n 20 "$log" >&2
    slurm_die "cannot install Slurm (apt-get install ${slurm_packages[*]} failed, status $rc; log $log):" \
      "the Slurm test did NOT run"
    return 1
  fi
  echo "slurm cluster: installed ${slurm_packages[*]} in $((SECONDS - start)) s"
  rm -f "$log"
}

# A TCP port nobody listens on or uses, away from Slurm's defaults (6817, 6818).
slurm_free_port() {
  local port used taken
  used=$(ss -Htan 2>/dev/null | awk '{n = split($4, a, ":"); print a[n]}')
  for _ in $(seq 1 200); do
    port=$((20000 + (RANDOM * 32768 + RANDOM) % 40000))
    grep -qx "$port" <<<"$used" && continue
    for taken in "$@"; do [ "$port" = "$taken" ] && continue 2; done
    (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null && continue
    echo "$port"
    return 0
  done
  slurm_die "no free TCP port found"
}

# The node line as slurmd measures this machine (CPUs, sockets, cores, threads, memory).
slurm_node_line() {
  slurmd -C 2>/dev/null | grep '^NodeName=' | head -n 1
}

slurm_write_conf() {
  local dir="$1" node_line node ctld_port slurmd_port
  node_line=$(slurm_node_line)
  [ -n "$node_line" ] || { slurm_die "slurmd -C printed no NodeName line"; return 1; }
  node=${node_line%% *}
  node=${node#NodeName=}
  ctld_port=$(slurm_free_port) || return 1
  slurmd_port=$(slurm_free_port "$ctld_port") || return 1
  cat >"$dir/etc/slurm.conf" <<EOF
# Written by tests/slurm/cluster.sh: a one-node test cluster, everything under $dir.
ClusterName=slfacetest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munged.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/log/jobcomp.txt
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=256
ReturnToService=2
MinJobAge=600
KillWait=5
InactiveLimit=0
MailProg=/bin/true
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
  sed -i 's/ UpTime=[^ ]*//' "$dir/etc/slurm.conf"
  echo "$node" >"$dir/run/node"
}

# Starts one daemon in the background, its output to LOG, and records its PID in NAME.pid.
slurm_spawn() {
  local dir="$1" name="$2" log="$3"
  shift 3
  "$@" </dev/null >"$log" 2>&1 &
  echo $! >"$dir/run/$name.bgpid"
}

# True while PID runs: a zombie (ended, not yet reaped by init) counts as ended.
slurm_pid_running() {
  local state
  state=$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null) || return 1
  [ -n "$state" ] && [ "$state" != Z ]
}

# True while the PID recorded for NAME runs and is still our daemon (its command line names
# this cluster's folder), so that a recycled PID is never signalled.
slurm_alive() {
  local dir="$1" name="$2" pid
  pid=$(cat "$dir/run/$name.bgpid" 2>/dev/null) || return 1
  [ -n "$pid" ] && slurm_pid_running "$pid" || return 1
  tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null | grep -qF "$dir/"
}

# Polls COMMAND... every quarter second until it succeeds or SECONDS pass.
slurm_poll() {
  local seconds="$1" deadline
  shift
  deadline=$((SECONDS + seconds))
  until "$@" >/dev/null 2>&1; do
    ((SECONDS < deadline)) || return 1
    sleep 0.25
  done
}

# 0 when the node is IDLE, 1 while it is not yet, 3 when it is INVAL or DRAIN (it registered
# with less than slurm.conf says, or was drained): waiting longer would not help.
slurm_node_idle() {
  local dir="$1" line
  line=$(scontrol -o show node "$(cat "$dir/run/node")" 2>/dev/null) || return 1
  grep -Eq 'State=IDLE( |$)' <<<"$line" && return 0
  grep -Eq 'State=[^ ]*(INVAL|DRAIN)' <<<"$line" && return 3
  return 1
}

slurm_start_munge() {
  local dir="$1"
  mungekey --create --keyfile "$dir/munge-key/munge.key" 2>"$dir/log/mungekey.log" ||
    { slurm_die "mungekey failed: $(cat "$dir/log/mungekey.log")"; return 1; }
  slurm_spawn "$dir" munged "$dir/log/munged.log" munged --foreground \
    --socket "$dir/munge/munged.socket" --key-file "$dir/munge-key/munge.key" \
    --pid-file "$dir/run/munged.pid" --seed-file "$dir/munge-key/munged.seed" \
    --log-file "$dir/log/munged.log" --num-threads 2
  slurm_poll 20 munge -S "$dir/munge/munged.socket" -n ||
    { slurm_die "munged did not answer on $dir/munge/munged.socket within 20 s"; return 1; }
}

slurm_ctld_up() { scontrol ping 2>/dev/null | grep -q 'is UP'; }

slurm_start() {
  local dir="${1:-}" start=$SECONDS
  [ -n "$dir" ] || { echo "usage: cluster.sh start DIR" >&2; return 2; }
  slurm_install || return 1
  mkdir -p "$dir" && dir=$(cd "$dir" && pwd) || return 1
  # Unix sockets (munged's, slurmstepd's in the spool) are limited to 107 bytes of path.
  ((${#dir} <= 60)) || { slurm_die "DIR is ${#dir} characters long; use a short one (at most 60, e.g. mktemp -d /tmp/slurm.XXXXXX)"; return 1; }
  [ -e "$dir/run/munged.bgpid" ] && { slurm_die "$dir already holds a cluster; stop it first"; return 1; }
  mkdir -p "$dir"/{etc,state,spool,run,log,munge,munge-key}
  # munged refuses a socket directory that not everyone can traverse, and a key that others
  # can read.
  chmod 755 "$dir" "$dir/munge"
  chmod 700 "$dir/munge-key"
  slurm_write_conf "$dir" || return 1
  echo "export SLURM_CONF=$dir/etc/slurm.conf" >"$dir/env.sh"
  export SLURM_CONF="$dir/etc/slurm.conf"
  if ! slurm_boot "$dir"; then
    slurm_logs "$dir"
    slurm_stop "$dir"
    return 1
  fi
  slurm_start_watchdog "$dir"
  echo "slurm cluster: up in $((SECONDS - start)) s at $dir ($(grep -E '^Slurm(ctld|d)Port' "$SLURM_CONF" | tr '\n' ' '))"
}

# munged, then slurmctld once munge answers, then slurmd once the controller answers; done
# when the node is IDLE.
slurm_boot() {
  local dir="$1"
  slurm_start_munge "$dir" || return 1
  slurm_spawn "$dir" slurmctld "$dir/log/slurmctld.out" slurmctld -D -f "$SLURM_CONF"
  slurm_poll 30 slurm_ctld_up || { slurm_die "slurmctld did not answer within 30 s"; return 1; }
  slurm_spawn "$dir" slurmd "$dir/log/slurmd.out" slurmd -D -f "$SLURM_CONF"
  local deadline=$((SECONDS + 60)) rc
  while :; do
    slurm_node_idle "$dir"
    rc=$?
    [ "$rc" -eq 0 ] && return 0
    if [ "$rc" -eq 3 ] || ((SECONDS >= deadline)); then
      scontrol show node >&2
      slurm_die "node $(cat "$dir/run/node") is not IDLE (state and reason above; waited $((60 - deadline + SECONDS)) s)"
      return 1
    fi
    sleep 0.25
  done
}

# Stops the cluster when the owner process has gone (a killed test never runs its trap).
slurm_start_watchdog() {
  local dir="$1" owner self
  # The process that ran `cluster.sh start`, or the shell that sourced this file.
  if [ "$slurm_sourced" = 1 ]; then owner="${SLURM_TEST_OWNER_PID-$$}"; else owner="${SLURM_TEST_OWNER_PID-$PPID}"; fi
  [ "$owner" = 0 ] && return 0
  self="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")"
  slurm_spawn "$dir" watchdog "$dir/log/watchdog.log" bash "$self" _watch "$dir/" "$owner"
}

slurm_watch() {
  local dir="$1" owner="$2"
  while slurm_pid_running "$owner" && [ ! -e "$dir/run/stopping" ]; do sleep 1; done
  [ -e "$dir/run/stopping" ] && return 0
  echo "owner $owner gone: stopping the cluster"
  SLURM_WATCHDOG=1 slurm_stop "$dir"
}

# Every task of JOBID, one line of key=value fields each: from the controller while it
# remembers the job (MinJobAge), else from the job completion file (written as each task ends).
slurm_job_records() {
  local dir="$1" job="$2" out
  out=$(scontrol -o show job "$job" 2>/dev/null)
  if [ -z "$out" ] && [ -f "$dir/log/jobcomp.txt" ]; then
    out=$(grep -E "(^JobId=$job | ArrayJobId=$job )" "$dir/log/jobcomp.txt")
  fi
  echo "$out"
}

# FIELD=value of each record, for the keys given (in that order).
slurm_fields() {
  awk -v keys="$*" 'BEGIN { n = split(keys, k, " ") }
    { line = ""
      for (i = 1; i <= n; i++)
        for (j = 1; j <= NF; j++)
          if (index($j, k[i] "=") == 1) { line = line (line == "" ? "" : " ") $j; break }
      print line }'
}

slurm_wait() {
  local dir="${1:-}" job="${2:-}" timeout="${3:-120}" deadline start=$SECONDS left
  if [ -z "$dir" ] || [ -z "$job" ]; then echo "usage: cluster.sh wait DIR JOBID [SECONDS]" >&2; return 2; fi
  dir=$(cd "$dir" && pwd) || return 1
  export SLURM_CONF="$dir/etc/slurm.conf"
  deadline=$((SECONDS + timeout))
  while :; do
    for d in munged slurmctld slurmd; do
      slurm_alive "$dir" "$d" || { slurm_logs "$dir"; slurm_die "$d died while job $job ran"; return 1; }
    done
    left=$(squeue -h -j "$job" -o '%i %T %r' 2>&1) || { grep -q 'Invalid job id' <<<"$left" && left=""; }
    [ -z "$left" ] && break
    # Reasons that never clear on this one-node cluster (e.g. more CPUs or memory per task
    # than the node has: PartitionConfig, BadConstraints): fail now, not at the timeout.
    if grep -Eq ' PENDING (PartitionConfig|BadConstraints|PartitionNodeLimit|PartitionTimeLimit|DependencyNeverSatisfied|JobHeld(Admin|User))$' <<<"$left"; then
      echo "$left" >&2
      scontrol show node >&2 || true
      slurm_die "job $job can never start here (reason above; the node: $(slurm_node_line | sed 's/ UpTime=.*//'))"
      return 1
    fi
    if ((SECONDS >= deadline)); then
      echo "$left" >&2
      scontrol show node >&2 || true
      slurm_logs "$dir"
      slurm_die "job $job still queued or running after $timeout s (above: its tasks, state, reason)"
      return 1
    fi
    sleep 1
  done
  echo "slurm cluster: job $job left the queue after $((SECONDS - start)) s"
  slurm_report "$dir" "$job"
}

# Prints one line per task of JOBID; fails unless every one is COMPLETED with exit code 0:0,
# and then shows the end of each failed task's output.
slurm_report() {
  local dir="$1" job="$2" records summary bad out line
  records=$(slurm_job_records "$dir" "$job")
  [ -n "$records" ] || { slurm_die "job $job: no record of it (unknown job, or purged)"; return 1; }
  summary=$(slurm_fields JobId ArrayJobId ArrayTaskId JobState ExitCode <<<"$records")
  while IFS= read -r line; do echo "  $line"; done <<<"$summary"
  bad=$(paste -d'\t' <(echo "$summary") <(slurm_fields StdOut <<<"$records") |
    grep -vE '(^| )JobState=COMPLETED ExitCode=0:0($|[[:space:]])' || true)
  [ -z "$bad" ] && return 0
  while IFS=$'\t' read -r _ out; do
    out=${out#StdOut=}
    [ -f "$out" ] && { echo "----- $out (last 20 lines)" >&2; tail -n 20 "$out" >&2; }
  done <<<"$bad"
  slurm_die "job $job: $(wc -l <<<"$bad") of $(wc -l <<<"$summary") task(s) did not complete with exit code 0:0"
}

slurm_ended() { ! slurm_pid_running "$1"; }

# Signals the recorded PID of NAME with TERM, then KILL after 10 s; waits for it to end.
slurm_stop_one() {
  local dir="$1" name="$2" pid
  slurm_alive "$dir" "$name" || return 0
  pid=$(cat "$dir/run/$name.bgpid")
  kill -TERM "$pid" 2>/dev/null
  slurm_poll 10 slurm_ended "$pid" && return 0
  echo "slurm cluster: $name (pid $pid) ignored TERM for 10 s: KILL" >&2
  kill -KILL "$pid" 2>/dev/null
  slurm_poll 5 slurm_ended "$pid"
}

slurm_queue_empty() { [ -z "$(squeue -h -o %A 2>/dev/null)" ]; }

slurm_stop() {
  local dir="${1:-}" jobs
  [ -n "$dir" ] || { echo "usage: cluster.sh stop DIR" >&2; return 2; }
  [ -d "$dir/run" ] || return 0
  dir=$(cd "$dir" && pwd)
  touch "$dir/run/stopping"
  [ -z "${SLURM_WATCHDOG:-}" ] && slurm_stop_one "$dir" watchdog
  export SLURM_CONF="$dir/etc/slurm.conf"
  if slurm_alive "$dir" slurmctld; then
    jobs=$(squeue -h -o '%A' 2>/dev/null | sort -u | paste -sd' ')
    if [ -n "$jobs" ]; then
      echo "slurm cluster: cancelling jobs left: $jobs" >&2
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null
      slurm_poll 20 slurm_queue_empty ||
        echo "slurm cluster: WARNING: jobs still listed after scancel: $(squeue -h 2>&1)" >&2
    fi
  fi
  slurm_stop_one "$dir" slurmd
  slurm_stop_one "$dir" slurmctld
  slurm_stop_one "$dir" munged
  local left=""
  for d in slurmd slurmctld munged; do slurm_alive "$dir" "$d" && left+=" $d"; done
  [ -z "$left" ] || { slurm_die "still running after KILL:$left"; return 1; }
}

slurm_logs() {
  local dir="${1:?usage: cluster.sh logs DIR}" f
  # The .out files are the daemons' own output (-D copies their log there), including what
  # they print before they open their log files (a slurm.conf they cannot parse).
  for f in "$dir"/log/munged.log "$dir"/log/slurmctld.out "$dir"/log/slurmd.out; do
    [ -s "$f" ] || continue
    echo "----- $f (last 40 lines)" >&2
    tail -n 40 "$f" >&2
  done
}

slurm_main() {
  local cmd="${1:-}"
  shift || true
  case "$cmd" in
    install) slurm_install ;;
    start) slurm_start "$@" ;;
    wait) slurm_wait "$@" ;;
    stop) slurm_stop "$@" ;;
    logs) slurm_logs "$@" ;;
    env) [ -n "${1:-}" ] && echo "export SLURM_CONF=$(cd "$1" && pwd)/etc/slurm.conf" ;;
    _watch) slurm_watch "$@" ;;
    *)
      sed -n '2,25p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
      return 2
      ;;
  esac
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  set -uo pipefail
  slurm_main "$@"
fi
