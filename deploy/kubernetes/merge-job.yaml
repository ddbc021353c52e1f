# Merges the parts of lumis-render (render-job.yaml) into /work/final.exr
# and /work/final.png once every index has completed:
#   kubectl wait --for=condition=complete --timeout=24h job/lumis-render
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
#   kubectl wait --for=condition=complete job/lumis-merge && kubectl logs job/lumis-merge
apiVersion: batch/v1
kind: Job
metadata:
  name: lumis-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: lumis:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: SHARDS
              value: "8"
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -e
              parts=""
              k=0
              while [ "$k" -lt "$SHARDS" ]; do
                parts="$parts /work/parts/part-$k-of-$SHARDS.exr"; k=$((k + 1))
              done
              lumis merge -o /work/final.exr $parts
              lumis merge -o /work/final.png $parts
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: lumis-work
