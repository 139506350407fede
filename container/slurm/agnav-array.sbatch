#!/bin/bash
# One array task per shard of an agnav run:
#
#   sbatch --array=0-<n-1> container/slurm/agnav-array.sbatch CONFIG.yaml [agnav run args...]
#   agnav merge <run_dir>        # when every task has ended (agnav status shows progress)
#
# Task i runs shard i of n (agnav reads SLURM_ARRAY_TASK_ID/COUNT) into the
# run directory of CONFIG; arguments after the config (--set k=v,
# --parallel K, ...) are passed on to `agnav run`. The binary is $AGNAV when
# set, else agnav on PATH (in a container: AGNAV="apptainer exec agnav.sif agnav").
#
# The task's SQLite files live on node-local disk ($AGNAV_SCRATCH, else
# $TMPDIR, else /tmp) while it runs -- never one SQLite file written over NFS
# from many nodes -- and are copied into the run directory when it ends,
# whatever the reason. A task resumes from the copy in the run directory.
#
# Before the time limit Slurm sends USR1 (--signal below): agnav finishes
# the step in hand, commits and exits 5; the task copies its files back and
# requeues itself, and the requeued task resumes where it stopped. Failed
# episodes are retried by the next start up to jobs.max_attempts.
#
#SBATCH --job-name=agnav
#SBATCH --output=agnav-%A_%a.log
#SBATCH --cpus-per-task=4
#SBATCH --time=24:00:00
#SBATCH --signal=B:USR1@300
#SBATCH --requeue
#SBATCH --open-mode=append
set -uo pipefail

if [ $# -lt 1 ]; then
  echo "usage: sbatch --array=0-<n-1> $0 CONFIG.yaml [agnav run args...]" >&2
  exit 2
fi
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "agnav-array: not an array task: submit with sbatch --array=0-<n-1>" >&2
  exit 2
fi
CONFIG=$1
shift
read -r -a AGNAV_CMD <<< "${AGNAV:-agnav}"

# Where this task writes (agnav run --plan: run_dir=, store=, cache= lines).
declare -A PLAN
while IFS='=' read -r key value; do PLAN[$key]=$value; done < <("${AGNAV_CMD[@]}" run "$CONFIG" "$@" --plan)
if [ -z "${PLAN[store]:-}" ]; then
  echo "agnav-array: agnav run --plan failed for $CONFIG" >&2
  exit 1
fi
RUN_DIR=${PLAN[run_dir]}
SCRATCH=${AGNAV_SCRATCH:-${TMPDIR:-/tmp}}/agnav-${SLURM_JOB_ID}-${SLURM_ARRAY_TASK_ID}
mkdir -p "$SCRATCH" "$RUN_DIR"

# One writer per shard store, for the whole task: copy in, run, copy back.
# The lock is agnav's own (flock on <store>.lock in the run directory); agnav
# run uses the descriptor passed in AGNAV_RUN_LOCK_FD. A requeued task that
# meets its original still copying back waits for it (AGNAV_LOCK_WAIT
# seconds, default 600), then resumes from what the original copied back.
LOCK="$RUN_DIR/$(basename "${PLAN[store]}").lock"
exec 9>>"$LOCK"
if ! flock -w "${AGNAV_LOCK_WAIT:-600}" 9; then
  echo "agnav-array: $LOCK is held by another agnav ($(cat "$LOCK")); not starting shard ${PLAN[shard]} twice" >&2
  exit 1
fi
export AGNAV_RUN_LOCK_FD=9
FILES=("$(basename "${PLAN[store]}")")
[ -n "${PLAN[cache]}" ] && FILES+=("$(basename "${PLAN[cache]}")")
echo "agnav-array: task ${SLURM_ARRAY_TASK_ID} of job ${SLURM_ARRAY_JOB_ID} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname): shard ${PLAN[shard]}, ${PLAN[episodes]} episodes, files in $SCRATCH"

# Resume from the run directory's copy.
for f in "${FILES[@]}"; do
  for suffix in "" -wal; do
    if [ -f "$RUN_DIR/$f$suffix" ]; then cp -f "$RUN_DIR/$f$suffix" "$SCRATCH/$f$suffix"; fi
  done
done

# Back into the run directory: stale WAL files first, then each file by rename.
copy_back() {
  for f in "${FILES[@]}"; do
    [ -f "$SCRATCH/$f" ] || continue
    rm -f "$RUN_DIR/$f-wal" "$RUN_DIR/$f-shm"
    cp -f "$SCRATCH/$f" "$RUN_DIR/.$f.copy" && mv -f "$RUN_DIR/.$f.copy" "$RUN_DIR/$f"
    if [ -s "$SCRATCH/$f-wal" ]; then
      cp -f "$SCRATCH/$f-wal" "$RUN_DIR/.$f-wal.copy" && mv -f "$RUN_DIR/.$f-wal.copy" "$RUN_DIR/$f-wal"
    fi
  done
}

STOP=""
forward() {
  STOP=$1
  [ -n "${PID:-}" ] && kill -s "$1" "$PID" 2>/dev/null
}
trap 'forward USR1' USR1
trap 'forward TERM' TERM

"${AGNAV_CMD[@]}" run "$CONFIG" "$@" --store-dir "$SCRATCH" &
PID=$!
# `wait` returns early when a trapped signal arrives: wait until agnav has exited.
while true; do
  wait "$PID"
  RC=$?
  kill -0 "$PID" 2>/dev/null || break
done
copy_back
rm -rf "$SCRATCH"
exec 9>&-  # the lock goes before the requeue: the next instance may start at once

if [ "$RC" -eq 5 ] && [ "$STOP" = USR1 ]; then
  echo "agnav-array: stopped before the time limit; requeueing ${SLURM_JOB_ID}"
  scontrol requeue "${SLURM_JOB_ID}"
  exit 0
fi
echo "agnav-array: agnav exited $RC"
exit "$RC"
