# Shard K of N (K = JOB_COMPLETION_INDEX): every Nth run of the campaign.
# A failed shard is retried on its own (backoffLimitPerIndex), twice.
apiVersion: batch/v1
kind: Job
metadata:
  name: unrep-campaign
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 10
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        fsGroup: 65532
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: shard
          image: unrep
          imagePullPolicy: IfNotPresent
          args:
            - campaign
            - config/scenarios/unrep-full.toml
            - --controllers
            - conning-officer,station-keeper,lqg
            - --seeds
            - 1-100
            - --out
            - /results/campaign
            - --shard
            - k8s/N
          resources:
            requests: { cpu: "2", memory: 256Mi }
            limits: { cpu: "2", memory: 1Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - { name: results, mountPath: /results }
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: unrep-results }
        - name: tmp
          emptyDir: {}
