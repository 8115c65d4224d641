# Where every shard writes its part and the merge its result: a volume all
# pods mount at once (ReadWriteMany: NFS, CephFS, EFS, Azure Files...).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: unrep-results
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 1Gi
