#!/usr/bin/env bash
# Runs a sharded render on the current kubectl context: the volume, the
# Indexed Job, then the merge once every shard completed.
#   deploy/kubernetes/run.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
kubectl apply -f "$here/pvc.yaml"
kubectl apply -f "$here/render-job.yaml"
kubectl wait --for=condition=complete --timeout=24h job/lumis-render
kubectl apply -f "$here/merge-job.yaml"
kubectl wait --for=condition=complete --timeout=1h job/lumis-merge
kubectl logs job/lumis-merge
