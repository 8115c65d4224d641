# A campaign of 100 seeds as a Kubernetes Indexed Job of 10 shards, and its
# merge (docs/cluster.md): `kubectl apply -k deploy/k8s`. Both Jobs start
# at once; the merge waits for every part (--merge-wait-s) and then writes
# campaign.json beside them on the claim.
#
# N is written once: spec.completions of the shards' Job; the replacement
# below puts it into their `--shard k8s/N`.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/name: unrep
    includeSelectors: false
resources:
  - results-pvc.yaml
  - campaign-shards.yaml
  - campaign-merge.yaml
images:
  # What docker/image.sh builds (podman names it localhost/unrep:dev); load
  # it into the cluster's nodes (kind load, minikube image load, ctr import)
  # or push it to your registry and name that here.
  - name: unrep
    newName: localhost/unrep
    newTag: dev
replacements:
  - source:
      kind: Job
      name: unrep-campaign
      fieldPath: spec.completions
    targets:
      - select:
          kind: Job
          name: unrep-campaign
        fieldPaths:
          - spec.template.spec.containers.[name=shard].args.[=k8s/N]
        options:
          delimiter: /
          index: 1
