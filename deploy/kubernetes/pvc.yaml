# Shared volume for the scene and the parts: every shard Pod and the merge
# Pod mount it. ReadWriteMany needs a storage class that offers it (NFS,
# CephFS, EFS, Filestore, Azure Files, ...); on a one-node cluster
# ReadWriteOnce works too.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lumis-work
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 10Gi
