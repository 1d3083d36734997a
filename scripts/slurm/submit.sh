#!/bin/bash
# Submits a rootdem ensemble to Slurm and returns: the shards as job arrays (split above the
# cluster's MaxArraySize, throttled with %K), then the aggregation as a job that runs once every
# array task has ended. Tasks checkpoint on the pre-timeout signal and requeue themselves
# (array.sbatch), so nothing needs to stay alive on the login node.
#
#   scripts/slurm/submit.sh [OPTIONS] JOB.toml OUT_DIR N
#
# Options (each also settable in a site profile, a shell file of KEY=value lines: the key in
# brackets; command-line flags win over the profile):
#   --profile FILE         site profile (default: $ROOTDEM_SLURM_PROFILE if set)
#   --account A            [ACCOUNT]    sbatch --account
#   --partition P          [PARTITION]  sbatch --partition
#   --qos Q                [QOS]        sbatch --qos
#   --time T               [TIME]       per task, sbatch --time (default 04:00:00)
#   --mem M                [MEM]        per task, sbatch --mem (e.g. 4G; default: the site's)
#   --cpus C               [CPUS]       threads per task, sbatch --cpus-per-task (default 2)
#   --module NAME          [MODULES]    `module load NAME` in every task (repeatable; profile:
#                                       space-separated list), e.g. an HDF5 module
#   --throttle K           [THROTTLE]   at most K tasks of an array at once (%K)
#   --max-array-size M     [MAX_ARRAY_SIZE] default: the cluster's (scontrol show config)
#   --max-requeues R       [MAX_REQUEUES]   self-requeues per task (default 10)
#   --checkpoint-interval-s S               passed on (CHECKPOINT_INTERVAL_S)
#   --rootdem PATH         [ROOTDEM]    the binary, a path valid on the compute nodes
#   --allow-cost           submit a job estimated above rootdem's cost guard (1000 core-hours,
#                          `rootdem check` prints the estimate): without it submit.sh refuses
#                          such a job as a whole (each task's `rootdem run --shard` guards only
#                          its own shard, which a fine split keeps below the guard), and with it
#                          every task runs `rootdem run --allow-cost`
#   --wait                 block until the aggregation job has ended (tests, scripts)
#   --dry-run              print the sbatch commands instead of running them
# Only the shards with work left are submitted (`rootdem status DIR --pending-shards N`), so
# running the same command again after a cancellation or a failure carries on. Logs:
# OUT_DIR/slurm-<array job>_<task>.out (appended across requeues), OUT_DIR/aggregate-<job>.out.
# Prints the job ids; exit code 0 when everything was submitted (with --wait: the aggregation
# job's exit code, 1 when it refused because runs are unfinished or failed).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
die() { echo "submit.sh: $*" >&2; exit 2; }

PROFILE=${ROOTDEM_SLURM_PROFILE:-}
declare -A FLAG=()
MODS=() WAIT=0 DRY=0 ALLOW_COST=0 POS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --profile) PROFILE=${2:?--profile needs a file}; shift 2 ;;
    --account | --partition | --qos | --time | --mem | --cpus | --throttle | --max-array-size | \
      --max-requeues | --checkpoint-interval-s | --rootdem)
      [ $# -ge 2 ] || die "$1 needs a value"
      k=${1#--}; k=${k//-/_}; FLAG[${k^^}]=$2; shift 2 ;;
    --module) MODS+=("${2:?--module needs a name}"); shift 2 ;;
    --wait) WAIT=1; shift ;;
    --allow-cost) ALLOW_COST=1; shift ;;
    --dry-run) DRY=1; shift ;;
    -h | --help) sed -n '2,36p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --*) die "unknown option $1 (see --help)" ;;
    *) POS+=("$1"); shift ;;
  esac
done
[ ${#POS[@]} -eq 3 ] || die "usage: submit.sh [OPTIONS] JOB.toml OUT_DIR N (see --help)"
JOB=${POS[0]} OUT=${POS[1]} N=${POS[2]}
[[ "$N" =~ ^[1-9][0-9]*$ ]] || die "N (shards) must be a positive integer, not '$N'"

ACCOUNT="" PARTITION="" QOS="" TIME=04:00:00 MEM="" CPUS=2 MODULES="" THROTTLE="" MAX_ARRAY_SIZE=""
MAX_REQUEUES=10 CHECKPOINT_INTERVAL_S=${CHECKPOINT_INTERVAL_S:-} ROOTDEM=${ROOTDEM:-rootdem}
if [ -n "$PROFILE" ]; then
  [ -f "$PROFILE" ] || die "profile $PROFILE: no such file"
  while IFS= read -r line; do
    line=${line%%#*}
    [[ "$line" =~ ^[[:space:]]*$ ]] && continue
    [[ "$line" =~ ^[[:space:]]*([A-Z_]+)=(.*)$ ]] || die "profile $PROFILE: not KEY=value: '$line'"
    key=${BASH_REMATCH[1]} val=${BASH_REMATCH[2]}
    val=${val%"${val##*[![:space:]]}"}; val=${val#\"}; val=${val%\"}
    case "$key" in
      ACCOUNT | PARTITION | QOS | TIME | MEM | CPUS | MODULES | THROTTLE | MAX_ARRAY_SIZE | \
        MAX_REQUEUES | CHECKPOINT_INTERVAL_S | ROOTDEM) printf -v "$key" '%s' "$val" ;;
      *) die "profile $PROFILE: unknown key $key" ;;
    esac
  done < "$PROFILE"
fi
for k in "${!FLAG[@]}"; do printf -v "$k" '%s' "${FLAG[$k]}"; done
[ ${#MODS[@]} -gt 0 ] && MODULES="${MODS[*]}"
[[ "$CPUS" =~ ^[1-9][0-9]*$ ]] || die "cpus must be a positive integer, not '$CPUS'"
[ -z "$THROTTLE" ] || [[ "$THROTTLE" =~ ^[1-9][0-9]*$ ]] || die "throttle must be a positive integer, not '$THROTTLE'"
[[ "$MAX_REQUEUES" =~ ^[0-9]+$ ]] || die "max-requeues must be an integer >= 0, not '$MAX_REQUEUES'"
if [ -z "$MAX_ARRAY_SIZE" ]; then
  MAX_ARRAY_SIZE=$(scontrol show config 2> /dev/null | sed -n 's/^MaxArraySize *= *\([0-9]*\).*/\1/p')
  MAX_ARRAY_SIZE=${MAX_ARRAY_SIZE:-1001}
fi
[[ "$MAX_ARRAY_SIZE" =~ ^[1-9][0-9]*$ ]] || die "max-array-size must be a positive integer, not '$MAX_ARRAY_SIZE'"

CHECK=$("$ROOTDEM" check "$JOB") || exit
# The whole job against the cost guard: `rootdem check` names the guard when above it.
COST=$(grep '^estimated cost' <<< "$CHECK" || true)
if [ "$ALLOW_COST" = 0 ] && grep -q 'core-hour guard' <<< "$COST"; then
  die "$JOB, the whole job (all $N shards): ${COST#estimated cost: }; submit.sh --allow-cost submits it"
fi
RUN_FLAGS=()
[ "$ALLOW_COST" = 1 ] && RUN_FLAGS+=(--allow-cost)
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
if [ -f "$OUT/job.toml" ]; then
  SHARD_LIST=$("$ROOTDEM" status "$OUT" --pending-shards "$N")
else
  SHARD_LIST=$(seq -s, 0 $((N - 1)))
fi
export ROOTDEM SHARDS=$N MODULES MAX_REQUEUES CHECKPOINT_INTERVAL_S
COMMON=(--parsable --export=ALL --time="$TIME" --cpus-per-task="$CPUS")
[ -n "$ACCOUNT" ] && COMMON+=(--account="$ACCOUNT")
[ -n "$PARTITION" ] && COMMON+=(--partition="$PARTITION")
[ -n "$QOS" ] && COMMON+=(--qos="$QOS")
[ -n "$MEM" ] && COMMON+=(--mem="$MEM")
run_sbatch() {
  if [ "$DRY" = 1 ]; then
    echo "sbatch $*" >&2
    echo "DRY$RANDOM"
  else
    local id
    id=$(sbatch "$@") || die "sbatch failed: sbatch $*"
    echo "${id%%;*}"
  fi
}

# "0,1,2,5,7,8" -> "0-2,5,7-8" (Slurm array specs have a length limit).
ranges() {
  local out="" a="" p="" x
  for x in $(tr , '\n' <<< "$1" | sort -n); do
    if [ -n "$p" ] && [ "$x" = $((p + 1)) ]; then p=$x; continue; fi
    [ -n "$a" ] && out+="${out:+,}$a$([ "$p" != "$a" ] && echo "-$p")"
    a=$x p=$x
  done
  [ -n "$a" ] && out+="${out:+,}$a$([ "$p" != "$a" ] && echo "-$p")"
  echo "$out"
}

# One array per block of MAX_ARRAY_SIZE shard numbers: indices = shard − offset < MaxArraySize.
IDS=()
if [ -n "$SHARD_LIST" ]; then
  declare -A BLOCK=()
  IFS=, read -r -a SH <<< "$SHARD_LIST"
  for s in "${SH[@]}"; do
    b=$((s / MAX_ARRAY_SIZE))
    BLOCK[$b]="${BLOCK[$b]:+${BLOCK[$b]},}$((s - b * MAX_ARRAY_SIZE))"
  done
  for b in $(printf '%s\n' "${!BLOCK[@]}" | sort -n); do
    spec=$(ranges "${BLOCK[$b]}")${THROTTLE:+%$THROTTLE}
    id=$(SHARD_OFFSET=$((b * MAX_ARRAY_SIZE)) run_sbatch "${COMMON[@]}" --array="$spec" \
      --output="$OUT/slurm-%A_%a.out" "$HERE/array.sbatch" "$JOB" "$OUT" "${RUN_FLAGS[@]}")
    echo "submitted array job $id: shards $spec (offset $((b * MAX_ARRAY_SIZE)))"
    IDS+=("$id")
  done
else
  echo "no shard has work left"
fi
DEP=()
[ ${#IDS[@]} -gt 0 ] && DEP=(--dependency="afterany:$(IFS=:; echo "${IDS[*]}")")
AGG=(--parsable --export=ALL --output="$OUT/aggregate-%j.out")
[ -n "$ACCOUNT" ] && AGG+=(--account="$ACCOUNT")
[ -n "$PARTITION" ] && AGG+=(--partition="$PARTITION")
[ -n "$QOS" ] && AGG+=(--qos="$QOS")
if [ "$WAIT" = 1 ] && [ "$DRY" = 0 ]; then
  # sbatch --wait prints the id at submission and exits with the job's exit code at its end.
  echo "submitting the aggregation job (after ${IDS[*]:-nothing}) and waiting for it"
  rc=0
  id=$(sbatch "${AGG[@]}" --wait "${DEP[@]}" "$HERE/aggregate.sbatch" "$OUT") || rc=$?
  id=${id%%;*}
  [ -n "$id" ] || die "sbatch did not submit the aggregation job"
  echo "aggregation job $id ended with exit code $rc (log: $OUT/aggregate-$id.out)"
  exit "$rc"
fi
id=$(run_sbatch "${AGG[@]}" "${DEP[@]}" "$HERE/aggregate.sbatch" "$OUT")
echo "submitted aggregation job $id (after ${IDS[*]:-nothing})"
