#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for trying the job scripts and for CI: munged, slurmctld and
# slurmd as root, every file (configuration, state, logs) under one directory, no cgroups
# (proctrack/linuxproc, task/none), one partition holding this node's CPUs.
#
#   scripts/slurm/cluster.sh start DIR   write DIR/slurm.conf, start the daemons, wait for the node;
#                                        prints "export SLURM_CONF=DIR/slurm.conf" for the shell
#   scripts/slurm/cluster.sh stop DIR    stop what start started
#
# start exits 3 (not 1) where the daemons cannot start here, saying which and why, so that a caller can
# skip rather than fail.
set -euo pipefail

cmd=${1:-}
dir=${2:-}
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }

stop() {
  for pid in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munged.pid"; do
    [ -f "$pid" ] && kill "$(cat "$pid")" 2>/dev/null || true
  done
  sleep 1
}

cannot() {  # the reason, then the log that says more
  echo "cluster.sh: cannot start a Slurm cluster here: $1" >&2
  [ -n "${2:-}" ] && [ -f "$2" ] && tail -n 5 "$2" >&2
  stop
  exit 3
}

case "$cmd" in
  stop) stop; exit 0 ;;
  start) ;;
  *) echo "usage: $0 start|stop DIR" >&2; exit 2 ;;
esac

[ "$(id -u)" -eq 0 ] || cannot "the daemons run as root here, and this is uid $(id -u)"
for p in munged slurmctld slurmd sbatch; do
  command -v "$p" >/dev/null || cannot "$p is not installed (bash scripts/setup.sh installs Slurm and munge)"
done
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
dir=$(cd "$dir" && pwd)
node=$(hostname -s)
cpus=$(nproc)
memory=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))

# munge: its own key and socket under DIR, so that nothing of the system's is touched.
[ -f "$dir/munge/munge.key" ] || dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 700 "$dir/munge"
chmod 400 "$dir/munge/munge.key"
socket="$dir/munge/munge.socket"
munged --force --key-file="$dir/munge/munge.key" --socket="$socket" --pid-file="$dir/munged.pid" \
       --log-file="$dir/munged.log" --seed-file="$dir/munge/munge.seed" 2>>"$dir/munged.log" ||
  cannot "munged did not start" "$dir/munged.log"

cat >"$dir/slurm.conf" <<CONF
ClusterName=raycurve
SlurmctldHost=$node
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
ReturnToService=2
MpiDefault=none
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$node CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=batch Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -f "$SLURM_CONF" 2>>"$dir/slurmctld.log" || cannot "slurmctld did not start" "$dir/slurmctld.log"
slurmd -f "$SLURM_CONF" 2>>"$dir/slurmd.log" || cannot "slurmd did not start" "$dir/slurmd.log"
for _ in $(seq 60); do
  state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1 || true)
  case "$state" in idle|mixed|allocated) echo "export SLURM_CONF=$SLURM_CONF"; exit 0 ;; esac
  sleep 1
done
cannot "the node $node did not come up (state '${state:-none}' after 60 s)" "$dir/slurmd.log"
