#!/usr/bin/env bash
# One shard of a lumis render, as one task of a Slurm job array:
#   sbatch --array=0-$((N-1)) deploy/slurm/render-shard.sbatch
# renders shard $SLURM_ARRAY_TASK_ID/N (N = the array's task count) into
# $OUT_DIR/part-K-of-N.exr. deploy/slurm/submit.sh submits it with the merge.
#
# Environment (sbatch passes the submitter's environment by default):
#   LUMIS       the lumis binary              [default: lumis on PATH]
#   SCENE       scene file, on a file system all nodes see (required)
#   OUT_DIR     shared directory for the parts (required)
#   LUMIS_ARGS  render settings and budget, the same for every shard and for
#               the merge's checks, e.g. "--spp 1024 --width 1920 --height 1080"
#   SHARDS      N, if the array is not 0-(N-1) [default: SLURM_ARRAY_TASK_COUNT]
#
# A task that is requeued or resubmitted continues its part (--resume): the
# passes already written are kept. At the time limit Slurm sends SIGTERM, on
# which lumis finishes the pass in progress and writes the part (exit 130).
#SBATCH --job-name=lumis-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=lumis-shard-%A_%a.log
#SBATCH --requeue
#SBATCH --signal=TERM@60
set -euo pipefail
: "${SCENE:?set SCENE to the scene file}" "${OUT_DIR:?set OUT_DIR to a shared directory}"
LUMIS=${LUMIS:-lumis}
K=${SLURM_ARRAY_TASK_ID:?not a Slurm array task (submit with sbatch --array=0-N-1)}
N=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?}}
part="$OUT_DIR/part-$K-of-$N.exr"
resume=()
if [[ -f $part ]]; then resume=(--resume "$part"); fi
# shellcheck disable=SC2086 # LUMIS_ARGS is a list of words
exec "$LUMIS" render "$SCENE" ${LUMIS_ARGS:-} --shard "$K/$N" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "${resume[@]}" -o "$part"
