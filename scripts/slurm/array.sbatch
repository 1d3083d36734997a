#!/bin/bash
# One shard of a rootdem ensemble per array task. Submit through submit.sh, or by hand:
#   sbatch --array=0-7 scripts/slurm/array.sbatch JOB.toml OUT_DIR
# SIGUSR1 arrives 120 s before the time limit (B: to this batch shell, which forwards it):
# rootdem checkpoints every active run and exits with code 130; a resubmission resumes exactly.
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
N=${SHARDS:-$SLURM_ARRAY_TASK_COUNT}
I=$SLURM_ARRAY_TASK_ID
"$ROOTDEM" run "$JOB" --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-0}" --shard "$I/$N" &
PID=$!
# Forward the warning signal to rootdem, then wait for it to finish checkpointing.
trap 'kill -USR1 $PID 2>/dev/null' USR1 TERM
wait $PID
RC=$?
while kill -0 $PID 2>/dev/null; do wait $PID; RC=$?; done
exit $RC
