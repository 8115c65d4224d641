# The merge: the same command with --merge. Started with the shards, it
# waits up to 2 h for their parts, then checks them (the work, the build,
# each part's checksum) and writes campaign.json and campaign.md.
apiVersion: batch/v1
kind: Job
metadata:
  name: unrep-campaign-merge
spec:
  backoffLimit: 1
  activeDeadlineSeconds: 7500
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
        - name: merge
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
            - --merge
            - --merge-wait-s
            - "7200"
          resources:
            requests: { cpu: 100m, memory: 128Mi }
            limits: { cpu: "1", memory: 512Mi }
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
