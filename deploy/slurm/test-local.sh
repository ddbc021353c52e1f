#!/usr/bin/env bash
# Proves the Slurm path for real on this machine: installs Debian's slurm-wlm
# and munge (as root), starts a one-node cluster (munged, slurmctld and slurmd
# on localhost, configuration in a temporary directory), submits the shard
# array and the dependent merge with deploy/slurm/submit.sh, and compares the
# merged image with a single-machine render (`lumis diff`): they must agree up
# to float rounding. Stops the daemons it started on exit.
#
#   deploy/slurm/test-local.sh            (from anywhere; builds lumis if needed)
#   LUMIS=/path/to/lumis SHARDS=4 SPP=10 deploy/slurm/test-local.sh
set -euo pipefail
start=$(date +%s)
root=$(cd "$(dirname "$0")/../.." && pwd)
SHARDS=${SHARDS:-4}
SPP=${SPP:-10}
SETTINGS=(--width 48 --max-depth 6 --spp "$SPP")
SCENE=${SCENE:-$root/scenes/cornell-small-light.gltf}
say() { printf '[%3ds] %s\n' "$(($(date +%s) - start))" "$*"; }

if [[ $(id -u) != 0 ]]; then
    echo "test-local.sh: run as root (it installs packages and starts daemons)" >&2
    exit 2
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

if [[ -z ${LUMIS:-} ]]; then
    say "building lumis"
    (cd "$root" && cargo build -q --locked -p lumis)
    LUMIS=$root/target/debug/lumis
fi
export LUMIS

work=$(mktemp -d /tmp/lumis-slurm-test.XXXXXX)
chmod 755 "$work"
cleanup() {
    local p pids=()
    for f in "$work"/slurmctld.pid "$work"/slurmd.pid "$work"/munged.pid; do
        if [[ -f $f ]]; then
            p=$(cat "$f")
            kill "$p" 2>/dev/null && pids+=("$p")
        fi
    done
    # Wait for the daemons to exit (they write their state on the way out).
    for _ in $(seq 50); do
        local alive=0
        for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
        ((alive == 0)) && break
        sleep 0.1
    done
    if [[ ${KEEP:-0} != 1 ]]; then rm -rf "$work" 2>/dev/null || true; else echo "kept $work"; fi
}
trap cleanup EXIT

say "starting munged"
mkdir -p "$work/munge"
chown munge:munge "$work/munge" 2>/dev/null || true
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
sock=/run/munge/munge.socket.2
if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged --pid-file="$work/munge/munged.pid" --force
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
    cp "$work/munge/munged.pid" "$work/munged.pid" 2>/dev/null || true
fi
munge -n | unmunge >/dev/null

host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$work/state" "$work/spool" "$work/out"
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=lumis-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=${SLURMCTLD_PORT:-6917}
SlurmdPort=${SLURMD_PORT:-6918}
AuthType=auth/munge
CryptoType=crypto/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

say "starting slurmctld and slurmd ($host, $cpus CPUs)"
slurmctld -c -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for i in $(seq 100); do
    state=$(sinfo -h -n "$host" -o %t 2>/dev/null || true)
    [[ $state == idle* ]] && break
    if ((i == 100)); then
        echo "the node did not come up (state '$state'); logs:" >&2
        tail -20 "$work/slurmctld.log" "$work/slurmd.log" >&2
        exit 1
    fi
    sleep 0.2
done
say "node $host is $state"

say "submitting $SHARDS shards of --spp $SPP and the merge"
out=$work/out
"$root/deploy/slurm/submit.sh" "$SHARDS" "$SCENE" "$out" "${SETTINGS[@]}"
for i in $(seq 600); do
    left=$(squeue -h | wc -l)
    ((left == 0)) && break
    sleep 0.5
done
if ((left != 0)); then
    echo "jobs still queued after 5 minutes:" >&2
    squeue >&2
    exit 1
fi
say "all jobs done"
for f in "$out"/lumis-*.log; do
    if [[ -s $f ]]; then echo "--- $(basename "$f")"; cat "$f"; fi
done
if [[ ! -f $out/final.exr ]]; then
    echo "no merged image $out/final.exr" >&2
    sacct 2>/dev/null || scontrol show job >&2 || true
    exit 1
fi

say "single-machine render"
"$LUMIS" render "$SCENE" "${SETTINGS[@]}" --quiet -o "$work/single.exr"
"$LUMIS" diff "$out/final.exr" "$work/single.exr"
max=$("$LUMIS" diff "$out/final.exr" "$work/single.exr" --json | sed -n 's/.*"max_abs": *\([^,]*\),*/\1/p')
# Float rounding: one f32 rounding per part of values of order 1-10.
if awk -v m="$max" 'BEGIN { exit !(m <= 1e-4) }'; then
    say "PASS: merged Slurm render equals the single-machine render (max abs $max)"
else
    say "FAIL: max abs difference $max"
    exit 1
fi
