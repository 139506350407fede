#!/bin/bash
# A real Slurm cluster runs container/slurm/agnav-array.sbatch:
#  1. a 4-task array with the oracle over a synthetic dataset; agnav merge
#     then holds every episode once, with the metrics and trajectories of
#     the same config run locally;
#  2. SIGUSR1 to a running task (what --signal=B:USR1@300 sends before the
#     time limit): agnav commits and exits 5, the task copies its node-local
#     files back and requeues itself, and the requeued task finishes the shard.
# Needs a controller (container/slurm/local-cluster.sh start; .ci/run starts
# one). Without one it is skipped (exit 77), unless AGNAV_REQUIRE_SLURM=1.
#
# usage: slurm_test.sh AGNAV_BINARY SOURCE_DIR
set -uo pipefail
AGNAV_BIN=$1
SRC=$2
SBATCH_FILE=$SRC/container/slurm/agnav-array.sbatch

if ! sinfo -h > /dev/null 2>&1; then
  if [ "${AGNAV_REQUIRE_SLURM:-0}" = 1 ]; then
    echo "FAIL: AGNAV_REQUIRE_SLURM=1 but no Slurm controller answers"
    exit 1
  fi
  echo "SKIP: no Slurm controller (container/slurm/local-cluster.sh start)"
  exit 77
fi

T=$(mktemp -d /tmp/agnav-slurm-XXXXXX)
trap 'rm -rf "$T"' EXIT
fail() {
  echo "FAIL: $*"
  for f in "$T"/*.log; do
    [ -f "$f" ] && { echo "== $f"; tail -n 25 "$f"; }
  done
  squeue || true
  exit 1
}
config() {  # config NAME RUN_DIR SIZE [VIEWS]
  cat > "$T/$1.yaml" <<CONF
dataset: $T/ds
split: val
run_dir: $2
sim: {width: $3, height: $3, views: ${4:-4}}
policy: {type: oracle}
CONF
}

"$AGNAV_BIN" synth --out "$T/synth" --scenes 2 --episodes 16 --seed 3 --dataset "$T/ds" \
  --split val > "$T/synth.log" 2>&1 || fail "synth"

# 1. A 4-task array, merged, against the same config run locally.
config array "$T/runs/array" 96
config local "$T/runs/local" 96
export AGNAV="$AGNAV_BIN"
sbatch --wait --array=0-3 --cpus-per-task=1 -D "$T" -o "$T/array-%a.log" "$SBATCH_FILE" \
  "$T/array.yaml" --parallel 2 > "$T/sbatch.log" 2>&1 || fail "the array job failed"
for i in 0 1 2 3; do
  [ -f "$T/runs/array/shard-$i-of-4.sqlite" ] || fail "no shard-$i-of-4.sqlite in the run directory"
done
"$AGNAV_BIN" merge "$T/runs/array" > "$T/merge.log" 2>&1 || fail "merge"
grep -q "merged 4 of 4 shards .* 16 episodes, 16 done, 0 failed, 0 unfinished" "$T/merge.log" ||
  fail "merge: $(cat "$T/merge.log")"
"$AGNAV_BIN" run "$T/local.yaml" > "$T/local.log" 2>&1 || fail "local run"
for fmt in jsonl vlnce; do
  "$AGNAV_BIN" export "$T/runs/array" --format $fmt --out "$T/array.$fmt" 2> /dev/null || fail "export"
  "$AGNAV_BIN" export "$T/runs/local" --format $fmt --out "$T/local.$fmt" 2> /dev/null || fail "export"
  cmp "$T/array.$fmt" "$T/local.$fmt" || fail "the array's $fmt export differs from the local run's"
done
[ "$(wc -l < "$T/array.jsonl")" -eq 16 ] || fail "expected 16 episodes in the export"
echo "array: 4 tasks, merged, 16 episodes identical to the local run"

# 2. SIGUSR1 -> commit, exit 5 -> requeue -> the requeued task finishes.
# 12 views of 512 x 512: steps slow enough (a few a second) that the signal
# lands mid-run.
config requeue "$T/runs/requeue" 512 12
mkdir -p "$T/scratch"
JOB=$(AGNAV_SCRATCH="$T/scratch" sbatch --parsable --array=0-1 --cpus-per-task=1 -D "$T" \
  -o "$T/requeue-%a.log" "$SBATCH_FILE" "$T/requeue.yaml") || fail "sbatch"
JOB=${JOB%%;*}
steps=0
for _ in $(seq 1 600); do
  f=$(ls "$T"/scratch/agnav-*-0/shard-0-of-2.sqlite 2> /dev/null | head -n 1)
  if [ -n "$f" ]; then
    steps=$("$AGNAV_BIN" --json status "$(dirname "$f")" 2> /dev/null |
      grep -o '"steps":[0-9]*' | head -n 1 | cut -d: -f2)
    [ "${steps:-0}" -ge 3 ] && break
  fi
  sleep 0.2
done
[ "${steps:-0}" -ge 3 ] || fail "task 0 committed no steps"
scancel --signal=USR1 --batch "${JOB}_0" || fail "scancel --signal=USR1"
for _ in $(seq 1 600); do
  # Done when the requeued task has run to its end and left the queue (the
  # queue can look empty for a moment between the requeue and the new start).
  if ! squeue -h -j "$JOB" 2> /dev/null | grep -q . &&
    grep -q "(restart 1)" "$T/requeue-0.log" && grep -q "agnav exited" "$T/requeue-0.log"; then
    break
  fi
  # Slurm holds a requeued job back a while (BeginTime); bring it forward,
  # once, to 3 s from now. Not to now: a launch in the same second as the
  # kill meets the old instance's revoked credential on the node ("Job
  # credential revoked"), and Slurm then kills the job instead of running it.
  if [ -z "${hastened:-}" ] &&
    squeue -h -j "$JOB" -t PD -o '%i %r' 2> /dev/null | grep -q BeginTime; then
    scontrol update jobid="${JOB}_0" StartTime=now+3 > /dev/null 2>&1 && hastened=1
  fi
  sleep 0.5
done
squeue -h -j "$JOB" 2> /dev/null | grep -q . && fail "the requeued job did not finish"
grep -q "stopped by SIGUSR1" "$T/requeue-0.log" || fail "agnav did not report SIGUSR1"
grep -q "requeueing" "$T/requeue-0.log" || fail "the task did not requeue itself"
grep -q "(restart 1)" "$T/requeue-0.log" || fail "the task did not run again"
scontrol show job "${JOB}_0" 2> /dev/null | grep -q "Restarts=1" || fail "Slurm reports no restart"
"$AGNAV_BIN" merge "$T/runs/requeue" > "$T/merge2.log" 2>&1 || fail "merge after requeue"
grep -q "16 episodes, 16 done, 0 failed, 0 unfinished" "$T/merge2.log" ||
  fail "merge after requeue: $(cat "$T/merge2.log")"
config requeue_local "$T/runs/requeue_local" 512 12
"$AGNAV_BIN" run "$T/requeue_local.yaml" > "$T/requeue_local.log" 2>&1 || fail "local run"
"$AGNAV_BIN" export "$T/runs/requeue" --format jsonl --out "$T/rq.jsonl" 2> /dev/null
"$AGNAV_BIN" export "$T/runs/requeue_local" --format jsonl --out "$T/rql.jsonl" 2> /dev/null
cmp "$T/rq.jsonl" "$T/rql.jsonl" || fail "the requeued run differs from the local run"
echo "requeue: SIGUSR1 after $steps steps, requeued once, finished identical to the local run"
