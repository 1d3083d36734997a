#!/bin/bash
# Runs a rootdem ensemble on Slurm: an array of N shards, resubmitted (up to ROUNDS times) for
# the shards that still have runs to do, then the aggregation step once everything succeeded.
#   scripts/slurm/submit.sh JOB.toml OUT_DIR N [ROUNDS]
# Each round waits for the previous one (sbatch --wait); run it inside tmux/screen or as a
# small job itself. Failed runs are not resubmitted: see `rootdem status OUT_DIR`, then
# `rootdem run JOB --out OUT_DIR --retry ID`.
# The array tasks' logs go to OUT_DIR/slurm-<array job>_<task>.out, the aggregation's to
# OUT_DIR/aggregate-<job>.out. Environment: ROOTDEM (the binary; give a path valid on the compute
# nodes), CHECKPOINT_INTERVAL_S (passed on to array.sbatch), SBATCH_* (sbatch's own input
# variables, e.g. SBATCH_PARTITION, SBATCH_TIMELIMIT, SBATCH_ACCOUNT).
set -euo pipefail
JOB=${1:?usage: submit.sh JOB.toml OUT_DIR N [ROUNDS]}
OUT=${2:?}
N=${3:?}
ROUNDS=${4:-5}
ROOTDEM=${ROOTDEM:-rootdem}
HERE=$(cd "$(dirname "$0")" && pwd)
export ROOTDEM SHARDS=$N
"$ROOTDEM" check "$JOB" > /dev/null
mkdir -p "$OUT"
ARRAY=$(seq -s, 0 $((N - 1)))
LAST=""
for round in $(seq 1 "$ROUNDS"); do
  echo "round $round: shards $ARRAY"
  # --wait: return when the array has ended; a non-zero code (interrupted shards, exit 130) is
  # expected and handled by asking the folder what is left.
  LAST=$(sbatch --parsable --wait --array="$ARRAY" --export=ALL --output="$OUT/slurm-%A_%a.out" \
    "$HERE/array.sbatch" "$JOB" "$OUT" || true)
  LAST=${LAST%%;*}
  if [ -z "$LAST" ]; then
    echo "submit.sh: sbatch did not submit the array (see its error above)" >&2
    exit 1
  fi
  echo "round $round: array job $LAST ended"
  ARRAY=$("$ROOTDEM" status "$OUT" --pending-shards "$N")
  [ -z "$ARRAY" ] && break
done
if [ -n "$ARRAY" ]; then
  echo "shards $ARRAY still unfinished after $ROUNDS rounds" >&2
  exit 1
fi
# Aggregation only if no run failed (a failure in an earlier round is not seen by the last
# array's exit codes) and the last array ended well (afterok): otherwise see `rootdem status`,
# retry, and aggregate by hand.
SUMMARY=$("$ROOTDEM" status "$OUT" | tail -1)
if ! grep -q " 0 failed, 0 blocked," <<< "$SUMMARY"; then
  echo "submit.sh: not aggregating: $SUMMARY" >&2
  exit 1
fi
sbatch --wait --dependency=afterok:"$LAST" --kill-on-invalid-dep=yes --job-name=rootdem-aggregate \
  --output="$OUT/aggregate-%j.out" --wrap "\"$ROOTDEM\" aggregate \"$OUT\""
"$ROOTDEM" status "$OUT" | tail -1
