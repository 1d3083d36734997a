#!/bin/bash
# One shard of a rootdem ensemble per array task. Submit through submit.sh, or by hand:
#   sbatch --array=0-7 scripts/slurm/array.sbatch JOB.toml OUT_DIR
# SIGUSR1 arrives 120 s before the time limit (B: to this batch shell, which forwards it):
# rootdem checkpoints every active run and exits with code 130; a resubmission resumes exactly.
# `scancel --batch --signal=USR1 JOBID_TASK` does the same by hand; a plain `scancel` (SIGTERM to
# every process of the task, SIGKILL KillWait seconds later) checkpoints as well.
# Environment: ROOTDEM (the binary, default `rootdem` on PATH), SHARDS (the shard count N; needed
# when resubmitting a subset of the shards), CHECKPOINT_INTERVAL_S (overrides the job's
# run.checkpoint_interval_s; never changes results).
#SBATCH --job-name=rootdem
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --signal=B:USR1@120
#SBATCH --output=slurm-%A_%a.out
#SBATCH --requeue
set -u
JOB=${1:?usage: array.sbatch JOB.toml OUT_DIR}
OUT=${2:?usage: array.sbatch JOB.toml OUT_DIR}
ROOTDEM=${ROOTDEM:-rootdem}
# The shard count is the array's size (an explicit SHARDS overrides it: a resubmission of a
# subset of shards keeps the original N).
N=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:-}}
I=${SLURM_ARRAY_TASK_ID:-}
if [ -z "$N" ] || [ -z "$I" ]; then
  echo "array.sbatch: not an array task (submit with sbatch --array=...), or SHARDS unset" >&2
  exit 2
fi
EXTRA=()
[ -n "${CHECKPOINT_INTERVAL_S:-}" ] && EXTRA+=(--checkpoint-interval-s "$CHECKPOINT_INTERVAL_S")
echo "array.sbatch: job ${SLURM_ARRAY_JOB_ID:-?}_$I on $(hostname): shard $I/$N, $(date -u +%FT%TZ)"
"$ROOTDEM" run "$JOB" --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-0}" --shard "$I/$N" "${EXTRA[@]}" &
PID=$!
# Forward the warning signal (and Slurm's SIGTERM) to rootdem as SIGUSR1: rootdem checkpoints on
# the first signal and exits at once on a second SIGINT/SIGTERM, so a forwarded SIGTERM would
# cut short the checkpoint that Slurm's own SIGTERM to rootdem started.
SIGNALLED=0
trap 'SIGNALLED=1; echo "array.sbatch: signal received, forwarding SIGUSR1 to rootdem ($PID)"; kill -USR1 $PID 2>/dev/null' USR1 TERM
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
exit $RC
