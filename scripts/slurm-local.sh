#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the tests (label `slurm`) and for trying
# `handkin serve --executor slurm` without a cluster: Debian 12's slurmctld and slurmd 22.05
# with munge, every file (configuration, key, state, spool, logs, sockets) under one folder,
# no systemd, the machine's real host name, one partition `debug` of all its cores.
#
#   scripts/slurm-local.sh start DIR   # prints: export SLURM_CONF=DIR/slurm.conf
#   scripts/slurm-local.sh stop DIR    # stops the daemons it started (and the jobs with them)
#
# Clients (sbatch, squeue, sacct, scancel - and handkin serve) find the cluster through
# SLURM_CONF. Accounting is off (no slurmdbd): sacct answers "accounting storage is disabled",
# and finished jobs are known from squeue for MinJobAge (10 min). Runs as root (the daemons
# and the jobs); install with scripts/install-deps.sh (or apt-get install slurmctld slurmd
# slurm-client munge).
set -euo pipefail

cmd=${1:-}
dir=${2:-}
[[ -n $cmd && -n $dir ]] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }

# The socket folder of an earlier start of DIR, removed.
stop_socket() {
  if [[ -f $dir/slurm.conf ]]; then
    local old
    old=$(sed -n 's|^AuthInfo=socket=\(.*\)/munge.socket$|\1|p' "$dir/slurm.conf")
    if [[ $old == /tmp/handkin-slurm.* ]]; then rm -rf "$old"; fi
  fi
}

stop() {
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [[ -f $pidfile ]] || continue
    pid=$(cat "$pidfile")
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
    rm -f "$pidfile"
  done
}

if [[ $cmd == stop ]]; then
  stop
  stop_socket
  exit 0
fi
[[ $cmd == start ]] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }
for program in munged slurmctld slurmd sbatch; do
  command -v "$program" >/dev/null || {
    echo "slurm-local: $program not found (apt-get install slurmctld slurmd slurm-client munge)" >&2
    exit 1
  }
done

mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
chmod 700 "$dir/munge"
[[ -f $dir/munge/munge.key ]] || {
  head -c 1024 /dev/urandom >"$dir/munge/munge.key"
  chmod 400 "$dir/munge/munge.key"
}

# Ports from the folder's name, so two clusters (two test runs) on one machine do not meet.
base=$(( 20000 + $(printf '%s' "$dir" | cksum | cut -d' ' -f1) % 20000 ))
stop  # daemons of an earlier start of this folder
# munged insists that everybody can reach its socket, through every folder above it: the
# socket lives in a fresh folder of /tmp (mktemp: nobody else's), not in a private test folder.
stop_socket
socket=$(mktemp -d /tmp/handkin-slurm.XXXXXXXX)
chmod 755 "$socket"
host=$(hostname -s)
cpus=$(nproc)
memory=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
cat >"$dir/slurm.conf" <<EOF
# Written by scripts/slurm-local.sh: a one-node cluster for tests.
ClusterName=handkin-local
SlurmctldHost=$host
SlurmctldPort=$base
SlurmdPort=$(( base + 1 ))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=600
MpiDefault=none
SwitchType=switch/none
NodeName=$host CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

munged --key-file="$dir/munge/munge.key" --socket="$socket/munge.socket" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
  --seed-file="$dir/munge/munged.seed"
export SLURM_CONF=$dir/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
  if sinfo --noheader --format=%T 2>/dev/null | grep -qx idle; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  sleep 0.2
done
echo "slurm-local: the node did not become idle; see $dir/log" >&2
sinfo >&2 || true
tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
exit 1
