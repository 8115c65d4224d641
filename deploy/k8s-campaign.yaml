# A campaign of 100 seeds as a Kubernetes Indexed Job of 10 shards, and the
# merge as a Job started once it completes (docs/cluster.md). The image is
# docker/'s; results go to a ReadWriteMany volume every pod mounts.
apiVersion: batch/v1
kind: Job
metadata:
  name: unrep-campaign
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 10
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: localhost/unrep:scratch
          args: ["campaign", "config/scenarios/unrep-full.toml", "--controllers", "conning-officer,station-keeper,lqg",
                 "--seeds", "1-100", "--out", "/results/campaign", "--shard", "k8s/10"]
          resources: { requests: { cpu: "2", memory: 1Gi } }
          volumeMounts: [{ name: results, mountPath: /results }]
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: unrep-results }
---
# kubectl wait --for=condition=complete job/unrep-campaign && kubectl apply -f this file's second half
apiVersion: batch/v1
kind: Job
metadata:
  name: unrep-campaign-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: localhost/unrep:scratch
          args: ["campaign", "config/scenarios/unrep-full.toml", "--controllers", "conning-officer,station-keeper,lqg",
                 "--seeds", "1-100", "--out", "/results/campaign", "--merge"]
          volumeMounts: [{ name: results, mountPath: /results }]
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: unrep-results }
