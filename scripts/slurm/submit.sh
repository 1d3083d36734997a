#!/bin/bash
# Runs a rootdem ensemble on Slurm: an array of N shards, resubmitted (up to ROUNDS times) for
# the shards that still have runs to do, then the aggregation step once everything succeeded.
#   scripts/slurm/submit.sh JOB.toml OUT_DIR N [ROUNDS]
# Each round waits for the previous one (sbatch --wait); run it inside tmux/screen or as a
# small job itself. Failed runs are not resubmitted: see `rootdem status OUT_DIR`, then
# `rootdem run JOB --out OUT_DIR --retry ID`.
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
  LAST=$(sbatch --parsable --wait --array="$ARRAY" --export=ALL "$HERE/array.sbatch" "$JOB" "$OUT" || true)
  LAST=${LAST%%;*}
  ARRAY=$("$ROOTDEM" status "$OUT" --pending-shards "$N")
  [ -z "$ARRAY" ] && break
done
if [ -n "$ARRAY" ]; then
  echo "shards $ARRAY still unfinished after $ROUNDS rounds" >&2
  exit 1
fi
# Aggregation only if the last array ended well (afterok): a shard with failed runs exits 1 and
# the aggregation is then never started (see `rootdem status`, retry, and aggregate by hand).
sbatch --wait --dependency=afterok:"$LAST" --kill-on-invalid-dep=yes --job-name=rootdem-aggregate \
  --output="$OUT/aggregate-%j.out" --wrap "\"$ROOTDEM\" aggregate \"$OUT\""
"$ROOTDEM" status "$OUT" | tail -1
