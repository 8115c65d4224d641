"""Checks the rendered Kubernetes manifests (kubectl kustomize deploy/k8s)
against the "restricted" Pod Security Standard and the project's own rules,
and prints what a test needs to run them in order: JSON on stdout.

The restricted profile's rules, as published at
https://kubernetes.io/docs/concepts/security/pod-security-standards/
(v1.33 page, "Restricted" table, which includes "Baseline"):
host namespaces off; no privileged containers; capabilities: drop ALL, add
at most NET_BIND_SERVICE; no hostPath or other non-core volume types; no
host ports; allowPrivilegeEscalation false; runAsNonRoot true; runAsUser
not 0; seccompProfile RuntimeDefault or Localhost; no unsafe sysctls,
procMount Default, no custom SELinux user/role, AppArmor not unconfined.
"""
import json
import sys

import yaml

VOLUMES = {"configMap", "csi", "downwardAPI", "emptyDir", "ephemeral",
           "persistentVolumeClaim", "projected", "secret"}
SAFE_SYSCTLS = {"kernel.shm_rmid_forced", "net.ipv4.ip_local_port_range",
                "net.ipv4.ip_unprivileged_port_start", "net.ipv4.tcp_syncookies",
                "net.ipv4.ping_group_range", "net.ipv4.ip_local_reserved_ports",
                "net.ipv4.tcp_keepalive_time", "net.ipv4.tcp_fin_timeout",
                "net.ipv4.tcp_keepalive_intvl", "net.ipv4.tcp_keepalive_probes"}


def restricted(name, pod):
    bad = []
    psc = pod.get("securityContext") or {}
    for h in ("hostNetwork", "hostPID", "hostIPC"):
        if pod.get(h):
            bad.append(f"{name}: {h}")
    for v in pod.get("volumes") or []:
        kinds = set(v) - {"name"}
        if not kinds <= VOLUMES:
            bad.append(f"{name}: volume {v['name']} of type {sorted(kinds)}")
    for s in psc.get("sysctls") or []:
        if s["name"] not in SAFE_SYSCTLS:
            bad.append(f"{name}: sysctl {s['name']}")
    for c in (pod.get("containers") or []) + (pod.get("initContainers") or []):
        cn = f"{name}/{c['name']}"
        sc = c.get("securityContext") or {}
        get = lambda k: sc.get(k, psc.get(k))
        if sc.get("privileged"):
            bad.append(f"{cn}: privileged")
        if sc.get("allowPrivilegeEscalation") is not False:
            bad.append(f"{cn}: allowPrivilegeEscalation is not false")
        caps = sc.get("capabilities") or {}
        if "ALL" not in (caps.get("drop") or []):
            bad.append(f"{cn}: capabilities do not drop ALL")
        if set(caps.get("add") or []) - {"NET_BIND_SERVICE"}:
            bad.append(f"{cn}: adds capabilities {caps['add']}")
        if get("runAsNonRoot") is not True:
            bad.append(f"{cn}: runAsNonRoot is not true")
        if get("runAsUser") == 0:
            bad.append(f"{cn}: runAsUser 0")
        if ((get("seccompProfile") or {}).get("type")) not in ("RuntimeDefault", "Localhost"):
            bad.append(f"{cn}: seccompProfile is not RuntimeDefault or Localhost")
        if sc.get("procMount", "Default") != "Default":
            bad.append(f"{cn}: procMount")
        se = get("seLinuxOptions") or {}
        if se.get("user") or se.get("role"):
            bad.append(f"{cn}: seLinuxOptions user/role")
        if ((get("appArmorProfile") or {}).get("type")) == "Unconfined":
            bad.append(f"{cn}: appArmorProfile Unconfined")
        for p in c.get("ports") or []:
            if p.get("hostPort"):
                bad.append(f"{cn}: hostPort {p['hostPort']}")
        # The project's own: every container asks for and is held to resources.
        res = c.get("resources") or {}
        for k in ("requests", "limits"):
            if not {"cpu", "memory"} <= set(res.get(k) or {}):
                bad.append(f"{cn}: no cpu and memory {k}")
    return bad


docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
problems, jobs, claims, claimed = [], {}, set(), set()
for d in docs:
    name = f"{d['kind']}/{d['metadata']['name']}"
    if d["kind"] == "PersistentVolumeClaim":
        claims.add(d["metadata"]["name"])
    if d["kind"] != "Job":
        continue
    pod = d["spec"]["template"]["spec"]
    problems += restricted(name, pod)
    for v in pod.get("volumes") or []:
        if "persistentVolumeClaim" in v:
            claimed.add(v["persistentVolumeClaim"]["claimName"])
    c = pod["containers"][0]
    jobs[d["metadata"]["name"]] = {"image": c["image"], "args": c["args"], "spec": d["spec"]}
for c in sorted(claimed - claims):
    problems.append(f"claim {c} is mounted but defined nowhere")
print(json.dumps({"problems": problems, "jobs": jobs}))
