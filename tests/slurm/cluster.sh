#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine, for the tests (and for trying `impb slurm`).
#   tests/slurm/cluster.sh start [DIR]   install slurm-wlm and munge if absent, start munged,
#                                        slurmctld and slurmd (as root) with state under DIR
#                                        (default /tmp/impb-slurm); prints SLURM_CONF=...
#   tests/slurm/cluster.sh stop  [DIR]   stop the daemons that `start` started (by their pids)
#   tests/slurm/cluster.sh status [DIR]  exit 0 if the cluster of DIR answers
# Everything listens on loopback: slurmctld on 127.0.0.1:16817, slurmd on 16818, munged on a
# socket of its own under DIR (a munged already running on the machine is left alone).
set -euo pipefail
cmd=${1:-}
DIR=${2:-${IMPB_SLURM_DIR:-/tmp/impb-slurm}}
CTLD_PORT=${IMPB_SLURM_CTLD_PORT:-16817}
SLURMD_PORT=${IMPB_SLURM_SLURMD_PORT:-16818}
CONF=$DIR/slurm.conf

install_packages() {
  if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
      echo "cluster.sh: slurm-wlm/munge are absent and cannot be installed (not root with apt)" >&2
      exit 3
    fi
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
  fi
}

write_conf() {
  local host cpus mem
  host=$(hostname -s)
  cpus=$(nproc)
  mem=$(awk '/MemTotal/ {print int($2 / 1024 / 2)}' /proc/meminfo)
  mkdir -p "$DIR/state" "$DIR/spool" "$DIR/munge"
  cat >"$CONF" <<CONF
# Written by tests/slurm/cluster.sh: one node, everything on loopback, state under $DIR.
ClusterName=impb-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$DIR/munge/munge.socket
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool/slurmd-%n
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
ReturnToService=2
KillWait=20
SlurmdTimeout=60
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
}

answers() {
  SLURM_CONF=$CONF timeout 10 sinfo -h -o '%T' 2>/dev/null | grep -qE 'idle|mix|alloc'
}

start() {
  if [ "$(id -u)" != 0 ]; then
    echo "cluster.sh: the test cluster's daemons run as root, and this is not root" >&2
    exit 3
  fi
  install_packages
  if [ -f "$CONF" ] && answers; then
    echo "SLURM_CONF=$CONF"
    return
  fi
  write_conf
  if [ ! -S "$DIR/munge/munge.socket" ] || ! munge -n -S "$DIR/munge/munge.socket" >/dev/null 2>&1; then
    # munged refuses to run as root without --force; its key belongs to the munge user.
    /usr/sbin/munged --force --socket="$DIR/munge/munge.socket" \
      --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/munge/munged.log" \
      --seed-file="$DIR/munge/munged.seed" --key-file=/etc/munge/munge.key
  fi
  SLURM_CONF=$CONF /usr/sbin/slurmctld -c -f "$CONF"
  SLURM_CONF=$CONF /usr/sbin/slurmd -f "$CONF"
  for _ in $(seq 60); do
    answers && break
    sleep 0.5
  done
  if ! answers; then
    echo "cluster.sh: the cluster did not come up; logs in $DIR" >&2
    tail -n 20 "$DIR/slurmctld.log" "$DIR/slurmd.log" >&2 || true
    exit 1
  fi
  echo "SLURM_CONF=$CONF"
}

stop() {
  for pidfile in "$DIR/slurmd.pid" "$DIR/slurmctld.pid" "$DIR/munge/munged.pid"; do
    if [ -f "$pidfile" ]; then
      pid=$(cat "$pidfile")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
      rm -f "$pidfile"
    fi
  done
}

case "$cmd" in
  start) start ;;
  stop) stop ;;
  status) answers ;;
  *) echo "usage: $0 start|stop|status [DIR]" >&2; exit 2 ;;
esac
