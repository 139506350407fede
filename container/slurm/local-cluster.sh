#!/bin/bash
# A single-node Slurm cluster on this machine (controller and node daemon on
# localhost, munge authentication), for CI and for trying the sbatch
# template before a real cluster. Needs root and the Debian packages slurmctld,
# slurmd, slurm-client and munge (container/install-deps.sh installs them).
#
#   container/slurm/local-cluster.sh start    # writes /etc/slurm/slurm.conf, starts the daemons
#   container/slurm/local-cluster.sh stop
set -euo pipefail

CONF_DIR=/etc/slurm
STATE=/var/spool/slurm-agnav
LOGS=/var/log/slurm-agnav
NODE=$(hostname -s)

start() {
  if [ "$(id -u)" -ne 0 ]; then
    echo "local-cluster: run as root" >&2
    exit 1
  fi
  for bin in munged slurmctld slurmd sinfo sbatch; do
    command -v "$bin" > /dev/null || {
      echo "local-cluster: $bin missing: install slurmctld slurmd slurm-client munge" >&2
      exit 1
    }
  done
  mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge "$CONF_DIR" "$STATE/ctld" "$STATE/d" "$LOGS"
  if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  fi
  chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
  chmod 0700 /etc/munge /var/lib/munge /var/log/munge
  chmod 0400 /etc/munge/munge.key
  if ! pgrep -x munged > /dev/null; then
    runuser -u munge -- /usr/sbin/munged
  fi
  local cpus
  cpus=$(nproc)
  cat > "$CONF_DIR/slurm.conf" <<CONF
# Written by agnav container/slurm/local-cluster.sh: one node, localhost.
ClusterName=agnav-local
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=/run/slurmctld-agnav.pid
SlurmdPidFile=/run/slurmd-agnav.pid
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobRequeue=1
MpiDefault=none
MinJobAge=600
SlurmdTimeout=60
InactiveLimit=0
KillWait=10
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
CONF
  if ! pgrep -x slurmctld > /dev/null; then slurmctld -i; fi
  if ! pgrep -x slurmd > /dev/null; then slurmd; fi
  for _ in $(seq 1 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
      echo "local-cluster: node $NODE up with $cpus CPUs"
      return 0
    fi
    scontrol update nodename="$NODE" state=resume > /dev/null 2>&1 || true
    sleep 1
  done
  echo "local-cluster: the node did not come up; logs:" >&2
  tail -n 30 "$LOGS/slurmctld.log" "$LOGS/slurmd.log" >&2 || true
  exit 1
}

stop() {
  pkill -x slurmd || true
  pkill -x slurmctld || true
  pkill -x munged || true
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  *)
    echo "usage: $0 start|stop" >&2
    exit 2
    ;;
esac
