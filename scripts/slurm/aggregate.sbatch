#!/bin/bash
# The aggregation step of submit.sh: runs after every array task of the ensemble has ended
# (--dependency=afterany on all its arrays; self-requeued tasks do not end until they finish).
# Aggregates only when no run is pending, interrupted or failed; otherwise says what is left.
#SBATCH --job-name=rootdem-aggregate
#SBATCH --time=00:30:00
set -u
OUT=${1:?usage: aggregate.sbatch OUT_DIR}
ROOTDEM=${ROOTDEM:-rootdem}
if [ -n "${MODULES:-}" ]; then
  # shellcheck disable=SC2086
  module load $MODULES || { echo "aggregate.sbatch: module load $MODULES failed" >&2; exit 2; }
fi
SUMMARY=$("$ROOTDEM" status "$OUT" | grep -E "^[0-9]+ runs: " | tail -1)
echo "aggregate.sbatch: $SUMMARY"
LEFT=$("$ROOTDEM" status "$OUT" --pending-shards "${SHARDS:?}")
if [ -n "$LEFT" ] || ! grep -q " 0 failed, 0 blocked," <<< "$SUMMARY"; then
  echo "aggregate.sbatch: not aggregating (unfinished shards: ${LEFT:-none}); see rootdem status $OUT, then run submit.sh again" >&2
  exit 1
fi
exec "$ROOTDEM" aggregate "$OUT"
