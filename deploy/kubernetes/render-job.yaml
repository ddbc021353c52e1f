# A sharded lumis render as an Indexed Job: Pod K (JOB_COMPLETION_INDEX,
# set by Kubernetes) renders shard K/N of the render into
# /work/parts/part-K-of-N.exr on the shared volume. N is `completions`;
# change it and SHARDS together. A Pod that is retried (backoffLimitPerIndex)
# continues its part with --resume instead of starting over.
#
#   kubectl apply -f deploy/kubernetes/pvc.yaml
#   (copy the scene to the volume as /work/scene/…)
#   kubectl apply -f deploy/kubernetes/render-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/lumis-render
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: lumis-render
spec:
  completionMode: Indexed
  completions: 8          # N, the number of shards
  parallelism: 8          # Pods at a time
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: lumis
          image: lumis:latest           # built from deploy/Containerfile
          imagePullPolicy: IfNotPresent
          env:
            - name: SHARDS
              value: "8"                # = completions
            - name: SCENE
              value: /work/scene/scene.gltf
            - name: LUMIS_ARGS
              value: "--spp 1024 --width 1280 --height 720"
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -e
              mkdir -p /work/parts
              part=/work/parts/part-$JOB_COMPLETION_INDEX-of-$SHARDS.exr
              resume=""
              if [ -f "$part" ]; then resume="--resume $part"; fi
              exec lumis render "$SCENE" $LUMIS_ARGS --shard "$JOB_COMPLETION_INDEX/$SHARDS" \
                --quiet $resume -o "$part"
          resources:
            requests:
              cpu: "4"
            limits:
              cpu: "4"
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: lumis-work
