#!/bin/bash
# `make test-slurm`: a real single-node Slurm cluster (no systemd) under a temporary folder runs the
# 4-task array and the merge job on the shipped micrographs; the merged tables must equal one
# process's byte for byte. Installs Debian's slurmctld, slurmd, slurm-client and munge with apt-get
# when they are missing, and stops every daemon it started, by its PID, however it ends.
#
#   scripts/slurm/test-cluster.sh SEMVIS_BINARY
set -euo pipefail
semvis=$(realpath "${1:?usage: $0 SEMVIS_BINARY}")
root=$(cd "$(dirname "$0")/../.." && pwd)

need() {
  local missing=()
  for tool in slurmctld slurmd sbatch scontrol sinfo munged mungekey; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "test-slurm: installing slurmctld slurmd slurm-client munge (missing: ${missing[*]})"
  if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null; then
    echo "test-slurm: cannot install them here (needs apt-get as root)" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null 2>&1 || {
    apt-get update -q >/dev/null
    apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null
  }
}
need

tmp=$(mktemp -d /tmp/semvis-slurm.XXXXXX)
chmod 755 "$tmp"
pids=()
cleanup() {
  local code=$?
  for pid in "${pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  if [ "$code" -ne 0 ]; then
    echo "test-slurm: FAILED; logs:" >&2
    tail -n 20 "$tmp"/*.log "$tmp"/out/*.log 2>/dev/null >&2 || true
  fi
  rm -rf "$tmp"
  exit "$code"
}
trap cleanup EXIT INT TERM

# munge: its own key and socket (in a folder of mode 755), no system paths.
mkdir -p "$tmp/munge" && chmod 755 "$tmp/munge"
mungekey -c -k "$tmp/munge/munge.key"
chmod 600 "$tmp/munge/munge.key"
munged --foreground --force --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/munge.socket" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munged.log" --seed-file="$tmp/munge/seed" \
  >>"$tmp/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$tmp/munge/munge.socket" ] && break; sleep 0.1; done

# Ports away from a system Slurm's 6817/6818.
ctld_port=$((20000 + RANDOM % 20000))
node_port=$((ctld_port + 1))
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/out"
# The node offers most of the machine's memory (analyze.sbatch asks 1 GB per CPU).
mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
cat >"$tmp/slurm.conf" <<EOF
ClusterName=semvistest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$node_port
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
MpiDefault=none
ReturnToService=2
NodeName=semvisnode NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=semvisnode Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >>"$tmp/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -N semvisnode -f "$SLURM_CONF" >>"$tmp/slurmd.log" 2>&1 &
pids+=($!)
for _ in $(seq 300); do
  state=$(sinfo -h -n semvisnode -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { echo "test-slurm: the node did not come up (state '$state')" >&2; exit 1; }

# The batch: a manifest of the shipped micrographs, 4 array tasks, the merge after them.
cd "$root"
"$semvis" manifest data/micrographs --out "$tmp/out/m.tsv"
jobs=$(SEMVIS=$semvis SBATCH_ARGS="--chdir=$root --output=$tmp/out/%x-%A_%a.log" \
  scripts/slurm/submit.sh "$tmp/out/m.tsv" "$tmp/out/sharded" 4 --nodes random:200)
echo "test-slurm: submitted $jobs"
array=$(echo "$jobs" | awk '{print $2}')
merge=$(echo "$jobs" | awk '{print $4}')
job_state() { scontrol -o show job "$1" 2>/dev/null | tr ' ' '\n' | sed -n 's/^JobState=//p' | sort -u | tr '\n' ' '; }
# Waits (two minutes at most) until job $1 has ended; its states end up in $s.
wait_job() {
  for _ in $(seq 600); do
    s=$(job_state "$1")
    case "$s" in
      *COMPLETED*|*FAILED*|*CANCELLED*|*TIMEOUT*) return ;;
    esac
    sleep 0.2
  done
}
wait_job "$merge"
echo "test-slurm: array $(job_state "$array")| merge $s"
[ "$s" = "COMPLETED " ] || { echo "test-slurm: the merge job ended '$s'" >&2; exit 1; }

# A lost shard: merge names its images and exits 2; resubmitting that one task completes it.
lost=$(tail -n +2 "$tmp/out/sharded/features.1-of-4.csv" | cut -d, -f1)
[ -n "$lost" ] || { echo "test-slurm: shard 1 holds no image" >&2; exit 1; }
for name in $lost; do rm "$tmp/out/sharded/${name//\//__}.json"; done
rm "$tmp/out/sharded/features.csv" "$tmp/out/sharded/errors.csv"
set +e
"$semvis" merge "$tmp/out/sharded" --manifest "$tmp/out/m.tsv" 2>"$tmp/merge.err"
code=$?
set -e
[ "$code" -eq 2 ] || { echo "test-slurm: merge with a lost shard exited $code, not 2" >&2; exit 1; }
for name in $lost; do
  grep -qF "$name (shard 1): no result" "$tmp/merge.err" ||
    { echo "test-slurm: merge did not name $name" >&2; cat "$tmp/merge.err" >&2; exit 1; }
done
[ ! -e "$tmp/out/sharded/features.csv" ]
again=$(SEMVIS=$semvis sbatch --parsable --chdir="$root" --output="$tmp/out/again-%A_%a.log" \
  --array=1 scripts/slurm/analyze.sbatch "$tmp/out/m.tsv" "$tmp/out/sharded" --nodes random:200)
again=${again%%;*}
wait_job "$again"
[ "$s" = "COMPLETED " ] || { echo "test-slurm: the resubmitted task ended '$s'" >&2; exit 1; }
"$semvis" merge "$tmp/out/sharded" --manifest "$tmp/out/m.tsv"
echo "test-slurm: a lost shard was named ($(echo $lost | wc -w) images), resubmitted and merged"

# One process over the same files: identical tables.
"$semvis" analyze data/micrographs --out "$tmp/single" --nodes random:200 --quiet || [ $? -eq 2 ]
for table in features.csv errors.csv; do
  cmp "$tmp/single/$table" "$tmp/out/sharded/$table"
done
for k in 0 1 2 3; do
  test -f "$tmp/out/sharded/features.$k-of-4.csv"
done
echo "test-slurm: ok: 4 array tasks and the merge equal one process byte for byte" \
  "($(($(wc -l <"$tmp/single/features.csv") - 1)) micrographs)"
