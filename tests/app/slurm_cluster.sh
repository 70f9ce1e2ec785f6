#!/usr/bin/env bash
# A throwaway one-node Slurm cluster on this machine (munged, slurmctld, slurmd, run as root),
# every file of it in one folder, for the scale-out test (tests/app/test_scaleout.cpp).
#
#   slurm_cluster.sh start DIR [OWNER_PID]   writes DIR/slurm.conf (use it as SLURM_CONF), starts
#                                            the daemons, waits until the node is idle
#   slurm_cluster.sh stop DIR                cancels every job, stops the daemons and whatever
#                                            they started, removes DIR
#
# With OWNER_PID, a watchdog runs `stop DIR` as soon as that process ends, however it ends (a
# test killed by its timeout included). Every process the daemons start carries
# VIFAULT_TEST_CLUSTER=DIR in its environment, which is how `stop` finds the job steps; a job
# submitted with that variable in its environment (sbatch exports it) is found the same way.
set -euo pipefail

usage() {
  echo "usage: $0 start DIR [OWNER_PID] | stop DIR" >&2
  exit 2
}
[ $# -ge 2 ] || usage
cmd=$1
dir=$2

# Processes (other than this script and its parent) whose environment names this cluster.
cluster_pids() {
  local f p
  for f in $(grep -lzxF "VIFAULT_TEST_CLUSTER=$dir" /proc/[0-9]*/environ 2>/dev/null); do
    p=${f#/proc/}
    p=${p%/environ}
    [ "$p" = "$$" ] || [ "$p" = "$PPID" ] || [ "$p" = "$BASHPID" ] || echo "$p"
  done
}

# A process that exists and is not a zombie (nothing may reap an orphan in a container).
alive() {
  local st
  st=$(sed 's/.*) //' "/proc/$1/stat" 2>/dev/null | cut -d' ' -f1) || return 1
  [ -n "$st" ] && [ "$st" != Z ]
}

# Sends TERM, waits up to 10 s, then KILL.
stop_pids() {
  [ $# -gt 0 ] || return 0
  kill -TERM "$@" 2>/dev/null || true
  local i p left
  for i in $(seq 1 50); do
    left=()
    for p in "$@"; do alive "$p" && left+=("$p"); done
    [ ${#left[@]} -eq 0 ] && return 0
    sleep 0.2
  done
  kill -KILL "${left[@]}" 2>/dev/null || true
}

pid_of() { [ -s "$dir/$1.pid" ] && cat "$dir/$1.pid" || true; }

stop() {
  [ -d "$dir" ] || return 0
  if [ -f "$dir/slurm.conf" ] && [ -n "$(pid_of slurmctld)" ]; then
    export SLURM_CONF=$dir/slurm.conf
    local jobs
    jobs=$(timeout 10 squeue -h -o %A 2>/dev/null || true)
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086
      timeout 10 scancel $jobs 2>/dev/null || true
      for _ in $(seq 1 20); do
        [ -z "$(timeout 5 squeue -h -o %A 2>/dev/null || true)" ] && break
        sleep 0.5
      done
    fi
  fi
  local d pids=()
  for d in slurmd slurmctld; do
    [ -n "$(pid_of $d)" ] && pids+=("$(pid_of $d)")
  done
  stop_pids "${pids[@]}"
  # Job steps and tasks the daemons left (none after a clean run), then munged, which the
  # daemons needed until the end.
  mapfile -t pids < <(cluster_pids)
  stop_pids "${pids[@]}"
  [ -n "$(pid_of munged)" ] && stop_pids "$(pid_of munged)"
  local w
  w=$(pid_of watchdog)
  rm -rf "$dir"
  if [ -n "$w" ] && [ "$w" != "$$" ] && [ "$w" != "$PPID" ]; then kill "$w" 2>/dev/null || true; fi
}

free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

start() {
  local owner=${1:-}
  for t in munged slurmctld slurmd sinfo squeue sbatch scancel; do
    command -v "$t" >/dev/null || PATH=$PATH:/usr/sbin
    command -v "$t" >/dev/null || { echo "slurm_cluster: $t not found" >&2; exit 3; }
  done
  mkdir -p "$dir"
  chmod 755 "$dir"
  mkdir -p "$dir/state" "$dir/spool"
  if command -v mungekey >/dev/null; then
    mungekey --create --keyfile="$dir/munge.key" --bits=1024
  else
    head -c 1024 /dev/urandom >"$dir/munge.key"
  fi
  chmod 600 "$dir/munge.key"
  # The node as slurmd sees this machine (CPUs, memory), so that a job's --mem fits.
  local node host ctld_port slurmd_port
  node=$(slurmd -C | head -1)
  host=$(hostname -s)
  ctld_port=$(free_port)
  slurmd_port=$(free_port)
  while [ "$slurmd_port" = "$ctld_port" ]; do slurmd_port=$(free_port); done
  # sbatch --wait sleeps 2 s between polls and multiplies the sleep by 4 (8, 32 s) while it is
  # under MinJobAge/2 (integer division). A job record lives at least MinJobAge after the job
  # ends: with MinJobAge 6 s the second poll came 8 s after the first and could find the record
  # of a task that ended just after the first poll already purged ("no longer found"), and then
  # sbatch returns 0 whatever the tasks returned. With MinJobAge 4 s the sleep stays 2 s, under
  # the 4 s a finished task's record is kept, so every exit code is seen.
  local min_job_age=4
  cat >"$dir/slurm.conf" <<EOF
ClusterName=vifaulttest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge.sock
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
KillWait=2
MinJobAge=$min_job_age
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=vifault Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  if [ -n "$owner" ]; then
    setsid bash "$0" watch "$dir" "$owner" </dev/null >/dev/null 2>&1 &
  fi
  export VIFAULT_TEST_CLUSTER=$dir
  munged --force --key-file="$dir/munge.key" --socket="$dir/munge.sock" \
    --pid-file="$dir/munged.pid" --log-file="$dir/munged.log" --seed-file="$dir/munged.seed" \
    </dev/null >>"$dir/munged.out" 2>&1
  slurmctld -f "$dir/slurm.conf" </dev/null >>"$dir/slurmctld.out" 2>&1
  slurmd -f "$dir/slurm.conf" -N "$(echo "$node" | sed 's/^NodeName=\([^ ]*\).*/\1/')" \
    </dev/null >>"$dir/slurmd.out" 2>&1
  export SLURM_CONF=$dir/slurm.conf
  local state=""
  for _ in $(seq 1 120); do
    state=$(sinfo -h -o %t 2>/dev/null || true)
    [ "$state" = "idle" ] && return 0
    sleep 0.5
  done
  echo "slurm_cluster: the node did not become idle in 60 s (state '$state'); logs:" >&2
  tail -n 20 "$dir"/*.log "$dir"/*.out >&2 || true
  exit 1
}

case $cmd in
  start) start "${3:-}" ;;
  stop) stop ;;
  watch)
    owner=${3:?owner pid}
    echo $$ >"$dir/watchdog.pid"
    while kill -0 "$owner" 2>/dev/null && [ -d "$dir" ]; do sleep 1; done
    stop
    ;;
  *) usage ;;
esac
