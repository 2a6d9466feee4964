#!/usr/bin/env bash
# A one-node Slurm cluster on loopback, for running campaign arrays on one
# machine (CI does) or for trying a job script before a real cluster.
#
#   bash cluster/slurm/one-node.sh DIR -- COMMAND [ARG...]
#
# starts munged, slurmctld and slurmd (Debian's packages `slurm-wlm` and
# `munge`), all with their state, sockets and logs under DIR and listening on
# 127.0.0.1 only; waits until the node is idle; runs COMMAND with SLURM_CONF
# set (so `sbatch`, `squeue`, `sinfo` talk to this cluster); then stops the
# daemons and exits with COMMAND's status. Run as the user that submits.
set -euo pipefail

if [ "$#" -lt 3 ] || [ "$2" != "--" ]; then
  echo "usage: $0 DIR -- COMMAND [ARG...]" >&2
  exit 2
fi
dir=$(mkdir -p "$1" && cd "$1" && pwd)
shift 2

for tool in munged mungekey slurmctld slurmd sbatch sinfo; do
  if ! command -v "$tool" >/dev/null; then
    echo "$tool not found: install Debian's slurm-wlm and munge" >&2
    exit 1
  fi
done

rm -rf "$dir/state" "$dir/spool" "$dir/munge"
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
chmod 700 "$dir/munge"
user=$(id -un)
cpus=$(nproc)
memory=$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
# Fixed ports on loopback; override when they are taken.
ctld_port=${LBCBF_SLURMCTLD_PORT:-16817}
slurmd_port=${LBCBF_SLURMD_PORT:-16818}

mungekey --create --keyfile="$dir/munge/munge.key" --force
munged --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
  --seed-file="$dir/munge/munged.seed"

cat >"$dir/slurm.conf" <<EOF
ClusterName=lbcbf
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$dir/slurm.conf"

stop() {
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    if [ -f "$pidfile" ]; then
      kill "$(cat "$pidfile")" 2>/dev/null || true
    fi
  done
}
trap stop EXIT

slurmctld -f "$SLURM_CONF" -i
slurmd -f "$SLURM_CONF" -N localhost

# Up to 60 s for the node to register and become idle.
for _ in $(seq 60); do
  if sinfo --noheader --format=%T 2>/dev/null | grep -qx idle; then
    break
  fi
  sleep 1
done
if ! sinfo --noheader --format=%T | grep -qx idle; then
  echo "the one-node cluster did not become idle; logs in $dir" >&2
  sinfo || true
  tail -n 20 "$dir/slurmctld.log" "$dir/slurmd.log" >&2 || true
  exit 1
fi

status=0
"$@" || status=$?
exit "$status"
