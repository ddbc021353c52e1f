#!/usr/bin/env bash
# Submits a sharded lumis render to Slurm: a job array of N shards and a merge
# job that runs once every shard succeeded.
#
#   deploy/slurm/submit.sh N SCENE OUT_DIR [render settings and budget...]
#   deploy/slurm/submit.sh 16 /shared/scenes/kitchen.glb /shared/kitchen --spp 4096 --width 1920
#
# LUMIS (the binary, default: lumis on PATH) and extra sbatch options
# (SBATCH_ARGS, e.g. "--partition=cpu --time=04:00:00") come from the
# environment. Prints the two job ids; the result is OUT_DIR/final.exr.
set -euo pipefail
if (($# < 3)); then
    sed -n '2,10p' "$0" >&2
    exit 2
fi
n=$1 scene=$2 out=$3
shift 3
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
export SCENE=$scene OUT_DIR=$out SHARDS=$n LUMIS_ARGS="$*" LUMIS=${LUMIS:-lumis}
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_ARGS:-} --chdir="$out" --array="0-$((n - 1))" "$here/render-shard.sbatch")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --chdir="$out" --dependency="afterok:$array" --kill-on-invalid-dep=yes "$here/merge.sbatch")
merge=${merge%%;*}
echo "array job $array ($n shards), merge job $merge -> $out/final.exr"
