#!/bin/bash
# End-to-end test of scripts/slurm/ on a real, private, single-node Slurm on localhost.
#
#   sudo scripts/slurm/test-local.sh            # from anywhere inside the repository
#   ROOTDEM=/path/to/rootdem scripts/slurm/test-local.sh
#   KEEP=1 scripts/slurm/test-local.sh          # keep the temporary folder (kept anyway on failure)
#
# Needs root and Debian/Ubuntu (apt-get). Installs slurm-wlm, munge and python3-h5py if missing.
# Then, in a fresh temporary folder (mktemp -d /tmp/rootdem-slurm-test.XXXXXX):
#   1. a private munged (own key, socket, log) and a private Slurm cluster "rootdemtest": one node
#      (this host, NodeAddr 127.0.0.1, CPUs/memory from `slurmd -C`), random free ports, no
#      cgroups (proctrack/linuxproc, task/none), select/cons_tres with CR_Core, no accounting,
#      SlurmUser root, all state/spool/log/pid files in the folder; slurmctld -D, slurmd -D and
#      munged -F run in the background of this script (no systemd needed). Nothing in /etc is
#      read or written, so a system Slurm or munge on the same host is not disturbed (clients use
#      SLURM_CONF).
#   2. a small job (2 seeds x 2 protocols x 150 grains, 16 runs, ~10 s on 2 cores), checked with
#      `rootdem check`, is submitted by scripts/slurm/submit.sh --wait as N=3 shards with a site
#      profile (partition, time, memory, CPUs), --throttle 2, a --module (a stand-in `module`
#      shell function that logs its arguments), a 0.5 s checkpoint interval, on a cluster with
#      MaxArraySize=2: so two arrays (shards 0-1, and shard 2 at offset 2), then the aggregation
#      job with an afterany dependency on both;
#   3. the first array task seen with a run in progress (its log says `start ID` and
#      runs/ID/checkpoint.h5 exists) is sent `scancel --batch --signal=USR1` (what the time-limit
#      warning does: array.sbatch forwards it, rootdem checkpoints and exits 130, and the task
#      requeues itself with `scontrol requeue`). The test checks the task's log says it
#      checkpointed and requeued, the task ends COMPLETED with Restarts=1, and the interrupted
#      runs' log.txt say "resumed from ... (checkpoint K)" at a step inside the run.
#      CANCEL=term sends a plain `scancel` (SIGTERM) instead: the task checkpoints, ends
#      CANCELLED without requeue, the aggregation job refuses (shard unfinished), and a second
#      submit.sh --wait submits exactly that shard and aggregates;
#   4. submit.sh itself returns once the aggregation job has ended (--wait; without it, it returns
#      at once: nothing stays on the login node); the aggregation wrote aggregate.h5;
#   5. the same job runs locally in one process (default checkpoint interval, all cores) into
#      another folder, and scripts/slurm/compare_folders.py compares the two folders bitwise:
#      every run's result file (all datasets and attributes; attributes wall_time_s and the
#      /checkpoint group excluded) and aggregate.h5 (without its wall_time_s columns). A negative
#      control (one byte changed in a copy) must make the comparison fail.
# The daemons are stopped on exit (also on failure or Ctrl-C); the folder is removed on success.
# Exit code 0 when everything matched; non-zero with a "FAIL:" message otherwise.
# Environment: ROOTDEM (binary; default: `cargo build --release` in the repository, then
# ${CARGO_TARGET_DIR:-REPO/target}/release/rootdem), KEEP=1, CANCEL=usr1|term (default usr1),
# TIMEOUT_S (per phase, default 600).
# Runtime on a loaded 2-core VM: 40 to 80 s (plus the build and, once, the apt install of ~1 min).
set -euo pipefail

HERE=$(cd "$(dirname "$0")" && pwd)
REPO=$(cd "$HERE/../.." && pwd)
N=3
KEEP=${KEEP:-0}
CANCEL=${CANCEL:-usr1}
TIMEOUT_S=${TIMEOUT_S:-600}
START=$SECONDS

say() { echo "test-local: $*"; }
fail() {
  echo "test-local: FAIL: $*" >&2
  exit 1
}

[ "$(id -u)" = 0 ] || fail "needs root (installs packages, runs slurmd with SlurmUser=root)"
case "$CANCEL" in usr1 | term) ;; *) fail "CANCEL must be usr1 or term, not '$CANCEL'" ;; esac

# --- packages -------------------------------------------------------------------------------
need=()
for c in slurmctld slurmd sbatch squeue scancel scontrol sinfo; do
  command -v "$c" > /dev/null || { need+=(slurm-wlm); break; }
done
command -v munged > /dev/null || need+=(munge)
python3 -c 'import h5py' 2> /dev/null || need+=(python3-h5py)
if [ ${#need[@]} -gt 0 ]; then
  say "installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q "${need[@]}" > /dev/null ||
    { apt-get update -q > /dev/null && apt-get install -y -q "${need[@]}" > /dev/null; } ||
    fail "apt-get install ${need[*]} failed"
fi

# --- rootdem binary --------------------------------------------------------------------------
if [ -z "${ROOTDEM:-}" ]; then
  ROOTDEM=${CARGO_TARGET_DIR:-$REPO/target}/release/rootdem
  if command -v cargo > /dev/null; then
    say "building rootdem (cargo build --release in $REPO)"
    (cd "$REPO" && cargo build --release -q) || fail "cargo build --release failed"
  fi
fi
[ -x "$ROOTDEM" ] || fail "no rootdem binary at $ROOTDEM (set ROOTDEM or build it)"
ROOTDEM=$(cd "$(dirname "$ROOTDEM")" && pwd)/$(basename "$ROOTDEM")
say "rootdem: $ROOTDEM ($("$ROOTDEM" --version 2> /dev/null || echo '?'))"

# --- temporary folder, cleanup ----------------------------------------------------------------
WORK=$(mktemp -d /tmp/rootdem-slurm-test.XXXXXX)
chmod 755 "$WORK" # munged wants its socket's directories searchable by all
mkdir -p "$WORK"/{munge,run,state,spool,log}
chmod 700 "$WORK/munge"
MUNGED_PID="" CTLD_PID="" SLURMD_PID="" SUBMIT_PID=""
export SLURM_CONF=$WORK/slurm.conf

cleanup() {
  local rc=$?
  set +e
  trap - EXIT INT TERM
  if [ -n "$SUBMIT_PID" ] && kill -0 "$SUBMIT_PID" 2> /dev/null; then
    pkill -TERM -P "$SUBMIT_PID" 2> /dev/null # its sbatch --wait
    kill "$SUBMIT_PID" 2> /dev/null
  fi
  if [ -n "$CTLD_PID" ] && kill -0 "$CTLD_PID" 2> /dev/null; then
    local jobs
    jobs=$(squeue -h -o %A 2> /dev/null | sort -u)
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086
      scancel $jobs 2> /dev/null
      for _ in $(seq 1 60); do
        [ -z "$(squeue -h -o %A 2> /dev/null)" ] && break
        sleep 0.5
      done
    fi
  fi
  for p in $SLURMD_PID $CTLD_PID $MUNGED_PID; do kill "$p" 2> /dev/null; done
  for p in $SLURMD_PID $CTLD_PID $MUNGED_PID; do
    for _ in $(seq 1 40); do kill -0 "$p" 2> /dev/null || break; sleep 0.25; done
    kill -9 "$p" 2> /dev/null
    wait "$p" 2> /dev/null
  done
  if [ "$rc" = 0 ] && [ "$KEEP" != 1 ]; then
    rm -rf "$WORK"
  else
    echo "test-local: files kept in $WORK (logs: $WORK/log, $WORK/slurm-out/slurm-*.out, $WORK/submit.log)" >&2
  fi
  say "daemons stopped; exit code $rc after $((SECONDS - START)) s"
  exit "$rc"
}
trap cleanup EXIT
trap 'fail "interrupted"' INT TERM

# --- munge -------------------------------------------------------------------------------------
[ -s "$WORK/munge/munge.key" ] || {
  dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
  chmod 600 "$WORK/munge/munge.key"
}
MSOCK=$WORK/run/munge.sock
munged -F --key-file="$WORK/munge/munge.key" --socket="$MSOCK" --pid-file="$WORK/run/munged.pid" \
  --log-file="$WORK/log/munged.log" --seed-file="$WORK/munge/munged.seed" \
  > "$WORK/log/munged.stdout" 2>&1 &
MUNGED_PID=$!
for _ in $(seq 1 40); do [ -S "$MSOCK" ] && break; sleep 0.25; done
munge -S "$MSOCK" -n | unmunge -S "$MSOCK" > /dev/null 2>&1 ||
  fail "munged does not work: $(tail -n 3 "$WORK/log/munged.log" "$WORK/log/munged.stdout" 2> /dev/null)"

# --- slurm.conf ----------------------------------------------------------------------------------
NODE=$(hostname -s)
# NodeName=<host> CPUs=.. Boards=.. SocketsPerBoard=.. CoresPerSocket=.. ThreadsPerCore=.. RealMemory=..
HW=$(slurmd -C | head -n 1 | sed 's/^NodeName=[^ ]* //')
CPUS=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<< "$HW")
[ "${CPUS:-0}" -ge 2 ] || fail "array.sbatch asks for 2 CPUs per task; this node has ${CPUS:-?}"
read -r CTLD_PORT SLURMD_PORT < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
cat > "$SLURM_CONF" << EOF
# Written by scripts/slurm/test-local.sh: a private single-node test cluster.
ClusterName=rootdemtest
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MSOCK
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
MaxArraySize=2
KillWait=30
MinJobAge=600
NodeName=$NODE NodeAddr=127.0.0.1 $HW State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -c -f "$SLURM_CONF" > "$WORK/log/slurmctld.stdout" 2>&1 &
CTLD_PID=$!
slurmd -D -f "$SLURM_CONF" -N "$NODE" > "$WORK/log/slurmd.stdout" 2>&1 &
SLURMD_PID=$!
state=""
for _ in $(seq 1 120); do
  state=$(sinfo -h -N -n "$NODE" -o %t 2> /dev/null || true)
  [ "$state" = idle ] && break
  kill -0 "$CTLD_PID" 2> /dev/null || fail "slurmctld died: $(tail -n 5 "$WORK/log/slurmctld.log" "$WORK/log/slurmctld.stdout")"
  kill -0 "$SLURMD_PID" 2> /dev/null || fail "slurmd died: $(tail -n 5 "$WORK/log/slurmd.log" "$WORK/log/slurmd.stdout")"
  sleep 0.5
done
[ "$state" = idle ] || fail "node $NODE not idle after 60 s (state '$state'); see $WORK/log"
say "slurm up: node $NODE ($HW) idle, ports $CTLD_PORT/$SLURMD_PORT, $((SECONDS - START)) s"

# --- job -----------------------------------------------------------------------------------------
JOB=$WORK/job.toml
cat > "$JOB" << 'EOF'
# scripts/slurm/test-local.sh's job: 4 packings of 150 grains, 4 penetrations, 8 short growths.
[ensemble]
seeds = { start = 1, count = 2 }
protocols = ["dense", "loose"]
beta = [1.54]
kb_n_m = [1e-5, 1e-3]

[deposit]
grains = 150

[root]
growth_rate_m_s = 0.05

[growth]
max_length_m = 0.01

[penetration]
speed_m_s = 0.1

[run]
checkpoint_interval_s = 60
EOF
"$ROOTDEM" check "$JOB" > "$WORK/check.txt" || fail "rootdem check rejected the job: $(cat "$WORK/check.txt")"
say "$(head -n 1 "$WORK/check.txt")"

# --- Slurm run: submit.sh in the background ------------------------------------------------------
OUT=$WORK/slurm-out
cd "$WORK"
cat > "$WORK/site.profile" << 'PROFILE'
# a site profile as a cluster's users would keep it
PARTITION=test
TIME=00:20:00
MEM=200M
CPUS=2
MAX_REQUEUES=3
PROFILE
# A stand-in for the site's `module` command (exported to the tasks through --export=ALL).
module() { echo "module $* (task ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID:-?})" >> "$WORK/modules.log"; }
export -f module
export WORK
submit() {
  ROOTDEM=$ROOTDEM "$HERE/submit.sh" --wait --profile "$WORK/site.profile" --throttle 2 \
    --module fake-hdf5/1.14 --checkpoint-interval-s 0.5 "$JOB" "$OUT" "$N"
}
submit > "$WORK/submit.log" 2>&1 &
SUBMIT_PID=$!

# Watch for the first array task with a run in progress, then cancel it.
VICTIM="" VICTIM_RUNS=""
deadline=$((SECONDS + TIMEOUT_S))
while [ -z "$VICTIM" ]; do
  kill -0 "$SUBMIT_PID" 2> /dev/null || fail "submit.sh ended before a task could be cancelled mid-run: $(cat "$WORK/submit.log")"
  [ $SECONDS -lt $deadline ] || fail "no array task seen mid-run within $TIMEOUT_S s"
  for task in $(squeue -h -r -t R -n rootdem -o %i 2> /dev/null); do
    log=$OUT/slurm-$task.out
    [ -f "$log" ] || continue
    for id in $(sed -n 's/^start //p' "$log"); do
      if [ -f "$OUT/runs/$id/checkpoint.h5" ] && ! grep -q "^done $id " "$log"; then
        VICTIM=$task
        VICTIM_RUNS="$VICTIM_RUNS $id"
      fi
    done
    [ -n "$VICTIM" ] && break
  done
  [ -n "$VICTIM" ] || sleep 0.2
done
# (scancel 22.05 can exit non-zero, e.g. 229, for an array task it did signal: its code is only
# reported; the task's end state, exit code and log are checked below.)
scancel_rc=0
if [ "$CANCEL" = usr1 ]; then
  scancel --batch --signal=USR1 "$VICTIM" || scancel_rc=$?
else
  scancel "$VICTIM" || scancel_rc=$?
fi
[ "$scancel_rc" = 0 ] || say "note: scancel exited with $scancel_rc"
say "cancelled array task $VICTIM ($CANCEL) while these runs had checkpoints and were not done:$VICTIM_RUNS"
VICTIM_SHARD=${VICTIM##*_}

# The task's rootdem checkpoints and stops with 130. Keep the checkpoints as they were then
# (physical time and step), to compare with the finished runs.
LOG=$OUT/slurm-$VICTIM.out
for _ in $(seq 1 $((TIMEOUT_S * 4))); do
  grep -q "rootdem exited with" "$LOG" 2> /dev/null && break
  sleep 0.25
done
grep -q "rootdem exited with 130" "$LOG" || fail "rootdem in $VICTIM did not stop with 130: $(tail -n 5 "$LOG")"
grep -q "stopped by a signal" "$LOG" || fail "the log of $VICTIM does not say rootdem was stopped by a signal: $(tail -n 5 "$LOG")"
# The runs the signal interrupted are those the task's log says it checkpointed: a run seen
# in progress may have finished between the watch and the signal (its checkpoint is then
# removed), while the runs started after it were checkpointed instead.
INTERRUPTED=""
for id in $(sed -n 's/^interrupted \([^ ]*\) .*checkpointed$/\1/p' "$LOG"); do
  [ -f "$OUT/runs/$id/checkpoint.h5" ] || fail "the log of $VICTIM says $id was checkpointed, but runs/$id/checkpoint.h5 is missing"
  cp "$OUT/runs/$id/checkpoint.h5" "$WORK/interrupted-$id.h5" && INTERRUPTED="$INTERRUPTED $id"
done
for id in $VICTIM_RUNS; do
  case " $INTERRUPTED " in *" $id "*) continue ;; esac
  grep -q "^done $id " "$LOG" || fail "run $id of $VICTIM was neither done nor checkpointed at the signal: $(tail -n 5 "$LOG")"
done
[ -n "$INTERRUPTED" ] || fail "no run of $VICTIM was checkpointed at the signal (watched:$VICTIM_RUNS): $(tail -n 5 "$LOG")"
say "rootdem in $VICTIM stopped with 130 and left checkpoints of:$INTERRUPTED"
if [ "$CANCEL" = usr1 ]; then
  for _ in $(seq 1 $((TIMEOUT_S * 4))); do
    grep -q "requeueing job" "$LOG" && break
    sleep 0.25
  done
  grep -q "requeueing job" "$LOG" || fail "$VICTIM did not requeue itself: $(tail -n 5 "$LOG")"
  say "$(grep -m1 'requeueing job' "$LOG")"
fi

# submit.sh --wait returns when the aggregation job has ended.
for _ in $(seq 1 $((TIMEOUT_S * 4))); do
  kill -0 "$SUBMIT_PID" 2> /dev/null || break
  sleep 0.25
done
kill -0 "$SUBMIT_PID" 2> /dev/null && fail "submit.sh still running after $TIMEOUT_S s: $(cat "$WORK/submit.log")"
submit_rc=0
wait "$SUBMIT_PID" || submit_rc=$?
SUBMIT_PID=""
sed 's/^/    submit.sh: /' "$WORK/submit.log"
[ "$(grep -c '^submitted array job' "$WORK/submit.log")" = 2 ] ||
  fail "3 shards with MaxArraySize=2 must be submitted as 2 arrays"
{ grep -q "shards 0-1%2 (offset 0)" "$WORK/submit.log" && grep -q "shards 0%2 (offset 2)" "$WORK/submit.log"; } ||
  fail "the arrays are not shards 0-1 and 2 (offset 2) throttled %2"
[ "$(grep -c '^module load fake-hdf5/1.14' "$WORK/modules.log" 2> /dev/null)" -ge 3 ] ||
  fail "module load did not run in every task: $(cat "$WORK/modules.log" 2> /dev/null)"
info=$(scontrol -o show job "$VICTIM" 2> /dev/null || true)
jstate=$(sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' <<< "$info")
restarts=$(sed -n 's/.* Restarts=\([0-9]*\).*/\1/p' <<< "$info")
say "task $VICTIM: JobState=$jstate Restarts=$restarts"
if [ "$CANCEL" = usr1 ]; then
  [ "$submit_rc" = 0 ] || fail "submit.sh --wait exited with $submit_rc (aggregation job failed?)"
  { [ "$jstate" = COMPLETED ] && [ "$restarts" = 1 ]; } ||
    fail "the self-requeued task $VICTIM ended $jstate with Restarts=$restarts, expected COMPLETED after 1 restart"
  [ "$(grep -c '^array.sbatch: job' "$LOG")" = 2 ] || fail "$VICTIM's log does not show two starts (append mode)"
else
  [ "$jstate" = CANCELLED ] || fail "task $VICTIM ended $jstate after scancel, expected CANCELLED"
  [ "$submit_rc" = 1 ] || fail "submit.sh --wait exited with $submit_rc, expected 1 (aggregation refused)"
  grep -q "not aggregating" "$OUT"/aggregate-*.out || fail "the aggregation job did not refuse while shard $VICTIM_SHARD was unfinished"
  say "second submit.sh (carries on with the unfinished shard)"
  submit > "$WORK/submit2.log" 2>&1 || fail "second submit.sh failed: $(cat "$WORK/submit2.log")"
  sed 's/^/    submit.sh (2): /' "$WORK/submit2.log"
  [ "$(grep -c '^submitted array job' "$WORK/submit2.log")" = 1 ] ||
    fail "the second submit.sh should submit one array (the cancelled shard)"
fi
for id in $INTERRUPTED; do
  grep -q "resumed from .*(checkpoint [0-9]*)" "$OUT/runs/$id/log.txt" ||
    fail "run $id was interrupted but its log.txt does not show a resume from its checkpoint"
done
say "resumed from checkpoints: $(for id in $INTERRUPTED; do grep -o 'resumed from .*' "$OUT/runs/$id/log.txt" | sed "s|$OUT/||" | tail -n 1; done | tr '\n' ';')"
[ -f "$OUT/aggregate.h5" ] || fail "the aggregation step wrote no aggregate.h5"
python3 - "$WORK" "$OUT" $INTERRUPTED << 'EOF' || fail "an interrupted run was not checkpointed mid-run"
import glob, os, sys, h5py
work, out, ids = sys.argv[1], sys.argv[2], sys.argv[3:]
for i in ids:
    with h5py.File(os.path.join(work, f"interrupted-{i}.h5"), "r") as c:
        cs = c["state"].attrs
        seq = c["checkpoint"].attrs["sequence"]
        at = (int(cs["step"]), float(cs["time_s"]))
    res = [f for f in glob.glob(os.path.join(out, "runs", i, "*.h5")) if "checkpoint" not in f][0]
    with h5py.File(res, "r") as r:
        rs = r["state"].attrs
        end = (int(rs["step"]), float(rs["time_s"]))
    print(f"test-local: {i}: checkpoint {seq} at step {at[0]}, t = {at[1]:.4f} s; finished at step {end[0]}, t = {end[1]:.4f} s")
    if not 0 < at[0] < end[0]:
        sys.exit(f"test-local: {i}: checkpoint step {at[0]} not inside the run (0, {end[0]})")
EOF

# --- local single-process reference -------------------------------------------------------------
LOCAL=$WORK/local
"$ROOTDEM" run "$JOB" --out "$LOCAL" > "$WORK/local.log" 2>&1 ||
  fail "local rootdem run failed: $(tail -n 5 "$WORK/local.log")"
say "local run: $(tail -n 1 "$WORK/local.log")"

# --- comparison ---------------------------------------------------------------------------------
python3 "$HERE/compare_folders.py" "$LOCAL" "$OUT" || fail "Slurm results differ from the local run"
# Negative control: the comparison must notice a single changed byte.
cp -r "$LOCAL" "$WORK/control"
python3 - "$WORK/control" << 'EOF'
import glob, sys, h5py
f = sorted(glob.glob(sys.argv[1] + "/runs/grow-*/growth.h5"))[0]
with h5py.File(f, "r+") as h:
    d = h["root/elements"]
    name = next(k for k in d if d[k].dtype.kind == "f")
    a = d[name][()]
    a.view("u1").ravel()[0] ^= 1
    d[name][...] = a
EOF
if python3 "$HERE/compare_folders.py" "$LOCAL" "$WORK/control" > "$WORK/control.txt" 2>&1; then
  fail "negative control: compare_folders.py did not notice a changed byte"
fi
say "negative control: $(head -n 2 "$WORK/control.txt" | tail -n 1 | sed 's/^ *//')"
say "PASS in $((SECONDS - START)) s: Slurm arrays (task $VICTIM signalled mid-run ($CANCEL), shard $VICTIM_SHARD carried on) == local single-process run"
