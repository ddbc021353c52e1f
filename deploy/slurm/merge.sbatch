#!/usr/bin/env bash
# Merges the parts of a sharded lumis render (deploy/slurm/render-shard.sbatch):
#   sbatch --dependency=afterok:ARRAY_JOB_ID deploy/slurm/merge.sbatch
# Environment: LUMIS, OUT_DIR, SHARDS (N, required), OUTPUT [default:
# $OUT_DIR/final.exr], EXPOSURE (for a .png OUTPUT) [default 0].
#SBATCH --job-name=lumis-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=lumis-merge-%j.log
set -euo pipefail
: "${OUT_DIR:?}" "${SHARDS:?set SHARDS to N}"
LUMIS=${LUMIS:-lumis}
parts=()
for ((k = 0; k < SHARDS; k++)); do parts+=("$OUT_DIR/part-$k-of-$SHARDS.exr"); done
exec "$LUMIS" merge -o "${OUTPUT:-$OUT_DIR/final.exr}" --exposure "${EXPOSURE:-0}" "${parts[@]}"
