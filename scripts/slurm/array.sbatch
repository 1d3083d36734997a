#!/bin/bash
# One shard of a rootdem ensemble per array task. Submit through submit.sh (which sets the
# resources, the throttle and the shard offset), or by hand:
#   sbatch --array=0-7 --time=04:00:00 --cpus-per-task=2 scripts/slurm/array.sbatch JOB.toml OUT_DIR [RUN_FLAGS...]
# RUN_FLAGS are passed on to `rootdem run` (submit.sh --allow-cost passes --allow-cost).
# SIGUSR1 arrives 120 s before the time limit (B: to this batch shell, which forwards it):
# rootdem checkpoints every active run and exits with code 130, and the task requeues itself
# (`scontrol requeue`, up to MAX_REQUEUES times): the requeued task resumes exactly from the
# checkpoints, with nothing left running on the login node. `scancel --batch --signal=USR1
# JOBID_TASK` does the same by hand. A plain `scancel` (SIGTERM) checkpoints too but does not
# requeue: the task ends CANCELLED; `submit.sh` again submits the unfinished shards.
# Environment: ROOTDEM (the binary, default `rootdem` on PATH), SHARDS (the shard count N),
# SHARD_OFFSET (added to the array index: arrays above MaxArraySize are split), MODULES (module
# names to `module load` first), MAX_REQUEUES (default 10), CHECKPOINT_INTERVAL_S (overrides the
# job's run.checkpoint_interval_s; never changes results).
#SBATCH --job-name=rootdem
#SBATCH --signal=B:USR1@120
#SBATCH --output=slurm-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
set -u
JOB=${1:?usage: array.sbatch JOB.toml OUT_DIR}
OUT=${2:?usage: array.sbatch JOB.toml OUT_DIR}
ROOTDEM=${ROOTDEM:-rootdem}
N=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:-}}
if [ -z "$N" ] || [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "array.sbatch: not an array task (submit with sbatch --array=...), or SHARDS unset" >&2
  exit 2
fi
I=$((SLURM_ARRAY_TASK_ID + ${SHARD_OFFSET:-0}))
if [ -n "${MODULES:-}" ]; then
  # shellcheck disable=SC2086
  module load $MODULES || { echo "array.sbatch: module load $MODULES failed" >&2; exit 2; }
fi
EXTRA=()
[ -n "${CHECKPOINT_INTERVAL_S:-}" ] && EXTRA+=(--checkpoint-interval-s "$CHECKPOINT_INTERVAL_S")
echo "array.sbatch: job ${SLURM_JOB_ID:-?} (${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID}) on $(hostname): shard $I/$N, restart ${SLURM_RESTART_COUNT:-0}, $(date -u +%FT%TZ)"
"$ROOTDEM" run "$JOB" --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-0}" --shard "$I/$N" "${EXTRA[@]}" "${@:3}" &
PID=$!
# Forward the warning signal (and Slurm's SIGTERM) to rootdem as SIGUSR1: rootdem checkpoints on
# the first signal and exits at once on a second SIGINT/SIGTERM, so a forwarded SIGTERM would
# cut short the checkpoint that Slurm's own SIGTERM to rootdem started. Only the warning signal
# (USR1) asks for a requeue.
SIGNALLED=0 WARNED=0
trap 'SIGNALLED=1; WARNED=1; echo "array.sbatch: time-limit warning (USR1), forwarding SIGUSR1 to rootdem ($PID)"; kill -USR1 $PID 2>/dev/null' USR1
trap 'SIGNALLED=1; echo "array.sbatch: SIGTERM, forwarding SIGUSR1 to rootdem ($PID)"; kill -USR1 $PID 2>/dev/null' TERM
# A trapped signal makes `wait` return early (status > 128) while rootdem is still checkpointing:
# wait again until rootdem has exited and `wait` returns its own exit status. (A second wait after
# the status was collected returns 127: keep the collected one.)
RC=
while :; do
  SIGNALLED=0
  wait $PID
  S=$?
  if [ -n "$RC" ] && [ "$S" = 127 ]; then :; else RC=$S; fi
  [ "$SIGNALLED" = 1 ] || break
done
echo "array.sbatch: rootdem exited with $RC, $(date -u +%FT%TZ)"
if [ "$RC" = 130 ] && [ "$WARNED" = 1 ]; then
  if [ "${SLURM_RESTART_COUNT:-0}" -lt "${MAX_REQUEUES:-10}" ]; then
    echo "array.sbatch: checkpointed; requeueing job $SLURM_JOB_ID (restart $((${SLURM_RESTART_COUNT:-0} + 1)) of at most ${MAX_REQUEUES:-10})"
    scontrol requeue "$SLURM_JOB_ID" && exit 0
    echo "array.sbatch: scontrol requeue failed: resubmit with submit.sh" >&2
  else
    echo "array.sbatch: checkpointed; not requeueing: MAX_REQUEUES=${MAX_REQUEUES:-10} reached" >&2
  fi
fi
exit $RC
