//! Issue 22: campaigns and sweeps as job arrays of a real scheduler. A
//! one-node Slurm cluster (munged, slurmctld, slurmd from Debian, started
//! and stopped by the test, state in a temporary folder) runs `unrep sweep`
//! as an array of 4 and `unrep campaign` as an array of 5, each merged by a
//! job that depends on the array (`--dependency=afterok`); the merged
//! results equal the unsharded runs' byte for byte. Shard edge cases are
//! exit 2 with nothing written.
#![allow(clippy::too_many_lines)]

mod common;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::sh;

/// slurmctld, slurmd and munge from Debian, once.
fn install_slurm() {
    common::apt_install(
        &["slurmctld", "slurmd", "slurm-client", "munge"],
        "command -v slurmctld && command -v slurmd && command -v sbatch && command -v munged",
    );
}

/// A one-node cluster, torn down when dropped.
struct Cluster {
    conf: std::path::PathBuf,
    _daemons: Vec<common::KillOnDrop>,
    munged: Option<u32>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        self._daemons.clear();
        if let Some(pid) = self.munged {
            let _ = Command::new("kill").arg(pid.to_string()).status();
        }
    }
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        install_slurm();
        // munged: only if none answers already (then it is not ours to stop).
        let mut munged = None;
        if !sh("munge -n | unmunge").status.success() {
            assert!(sh("mkdir -p /run/munge /var/log/munge && chown munge:munge /run/munge /var/log/munge && runuser -u munge -- /usr/sbin/munged").status.success());
            let pid = std::fs::read_to_string("/run/munge/munged.pid").unwrap_or_default();
            munged = pid.trim().parse().ok();
            assert!(sh("munge -n | unmunge").status.success(), "munge works");
        }
        let host = String::from_utf8(sh("hostname -s").stdout)
            .unwrap()
            .trim()
            .to_string();
        let d = dir.display();
        let conf = dir.join("slurm.conf");
        std::fs::create_dir_all(dir.join("ctld")).unwrap();
        std::fs::create_dir_all(dir.join("d")).unwrap();
        // The note's minimal configuration (shared/notes/containers-slurm.md
        // section 2), every path in the test's folder, no cgroups.
        std::fs::write(
            &conf,
            format!(
                "ClusterName=unreptest\nSlurmctldHost={host}(127.0.0.1)\nSlurmUser=root\nAuthType=auth/munge\nMpiDefault=none\n\
                 ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nJobAcctGatherType=jobacct_gather/none\n\
                 AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/filetxt\nJobCompLoc={d}/jobcomp.log\n\
                 SchedulerType=sched/backfill\nSelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nReturnToService=2\n\
                 StateSaveLocation={d}/ctld\nSlurmdSpoolDir={d}/d\nSlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
                 SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\nSlurmctldPort=16817\nSlurmdPort=16818\n\
                 NodeName={host} NodeAddr=127.0.0.1 CPUs=2 RealMemory=2000 State=UNKNOWN\n\
                 PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP\n"
            ),
        )
        .unwrap();
        let daemon = |exe: &str| {
            common::KillOnDrop(
                Command::new(exe)
                    .args(["-D", "-f"])
                    .arg(&conf)
                    .env("SLURM_CONF", &conf)
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap_or_else(|e| panic!("{exe}: {e}")),
            )
        };
        let ctld = daemon("slurmctld");
        std::thread::sleep(Duration::from_millis(500));
        let d = daemon("slurmd");
        let c = Cluster {
            conf,
            _daemons: vec![d, ctld],
            munged,
        };
        let end = Instant::now() + Duration::from_secs(60);
        loop {
            let o = c.cmd("sinfo", &["-h", "-o", "%T"]);
            if String::from_utf8_lossy(&o.stdout).trim() == "idle" {
                break;
            }
            assert!(
                Instant::now() < end,
                "the node never became idle: {}",
                String::from_utf8_lossy(&o.stdout)
            );
            std::thread::sleep(Duration::from_millis(300));
        }
        c
    }

    fn cmd(&self, exe: &str, args: &[&str]) -> std::process::Output {
        Command::new(exe)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .unwrap()
    }

    /// Submits `wrap` (a shell command) with `args`; its job id.
    fn sbatch(&self, args: &[&str], wrap: &str) -> String {
        let mut a = vec!["--parsable", "--chdir"];
        let root = common::root();
        a.push(root.to_str().unwrap());
        a.extend_from_slice(args);
        a.extend(["--wrap", wrap]);
        let o = self.cmd("sbatch", &a);
        assert!(o.status.success(), "sbatch: {}", common::stderr(&o));
        String::from_utf8(o.stdout).unwrap().trim().to_string()
    }

    /// Waits until no job of `ids` is queued or running.
    fn wait(&self, ids: &[&str], within: Duration) {
        let end = Instant::now() + within;
        let list = ids.join(",");
        loop {
            let o = self.cmd("squeue", &["-h", "-j", &list]);
            if String::from_utf8_lossy(&o.stdout).trim().is_empty() {
                return;
            }
            assert!(
                Instant::now() < end,
                "jobs still queued: {}",
                String::from_utf8_lossy(&o.stdout)
            );
            std::thread::sleep(Duration::from_millis(500));
        }
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_sweep_and_a_campaign_as_slurm_job_arrays_merge_to_the_unsharded_results() {
    let dir = tempfile::tempdir().unwrap();
    let c = Cluster::start(&dir.path().join("slurm"));
    let exe = env!("CARGO_BIN_EXE_unrep");
    let scen = common::scenario("unrep-30s");
    let sweep = |out: &Path, extra: &str| {
        format!(
            "{exe} sweep {} --vary 'appendage[kind=rudder].profile_area_ft2=80%..120%:3' --seeds 1-2 --out {} {extra}",
            scen.display(),
            out.display()
        )
    };
    let campaign = |out: &Path, extra: &str| {
        format!(
            "{exe} campaign {} --controllers conning-officer --seeds 1-20 --out {} {extra}",
            common::scenario("unrep-noise").display(),
            out.display()
        )
    };
    // The unsharded references, on this host.
    let (sw_ref, ca_ref) = (
        dir.path().join("sweep-ref"),
        dir.path().join("campaign-ref"),
    );
    assert!(sh(&sweep(&sw_ref, "")).status.success());
    assert!(sh(&campaign(&ca_ref, "")).status.success());
    // Job arrays, each followed by its merge.
    let (sw, ca) = (dir.path().join("sweep"), dir.path().join("campaign"));
    let logs = dir.path().join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let o = format!("{}/%x-%A_%a.out", logs.display());
    // A stepped array: ids 0, 2, 4, 6 are shards 0-3 (SLURM_ARRAY_TASK_STEP).
    let a = c.sbatch(
        &["--array=0-6:2", "-J", "sweep", "-o", &o],
        &sweep(&sw, "--shard slurm"),
    );
    let am = c.sbatch(
        &[
            &format!("--dependency=afterok:{a}"),
            "-J",
            "sweep-merge",
            "-o",
            &o,
        ],
        &sweep(&sw, "--merge"),
    );
    // Array ids from 1: the shard is the task's place in the array.
    let b = c.sbatch(
        &["--array=1-5", "-J", "campaign", "-o", &o],
        &campaign(&ca, "--shard slurm"),
    );
    let bm = c.sbatch(
        &[
            &format!("--dependency=afterok:{b}"),
            "-J",
            "campaign-merge",
            "-o",
            &o,
        ],
        &campaign(&ca, "--merge"),
    );
    c.wait(&[&a, &am, &b, &bm], Duration::from_secs(600));
    let job_logs: String = std::fs::read_dir(&logs)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| format!("{}: {}", e.path().display(), read(&e.path())))
        .collect();
    for k in 0..4 {
        assert!(
            sw.join(format!("sweep.part-{k}-of-4.json")).exists(),
            "{job_logs}"
        );
    }
    for k in 0..5 {
        assert!(
            ca.join(format!("campaign.part-{k}-of-5.json")).exists(),
            "{job_logs}"
        );
    }
    assert_eq!(
        read(&sw.join("sweep.json")),
        read(&sw_ref.join("sweep.json")),
        "{job_logs}"
    );
    assert_eq!(read(&sw.join("sweep.md")), read(&sw_ref.join("sweep.md")));
    assert_eq!(
        read(&ca.join("campaign.json")),
        read(&ca_ref.join("campaign.json")),
        "{job_logs}"
    );
    assert_eq!(
        read(&ca.join("campaign.md")),
        read(&ca_ref.join("campaign.md"))
    );
    // One shard re-run alone, the usual way (`--array=2`), with its number
    // and N (`--shard slurm/5`), and merged again: the same result.
    std::fs::remove_file(ca.join("campaign.part-2-of-5.json")).unwrap();
    std::fs::remove_file(ca.join("campaign.json")).unwrap();
    let r = c.sbatch(
        &["--array=2", "-J", "campaign-rerun", "-o", &o],
        &campaign(&ca, "--shard slurm/5"),
    );
    let rm = c.sbatch(
        &[
            &format!("--dependency=afterok:{r}"),
            "-J",
            "campaign-remerge",
            "-o",
            &o,
        ],
        &campaign(&ca, "--merge"),
    );
    c.wait(&[&r, &rm], Duration::from_secs(600));
    assert_eq!(
        read(&ca.join("campaign.json")),
        read(&ca_ref.join("campaign.json")),
        "after the re-run of shard 2"
    );
    // The 20 seeds really ran (unrep-noise has noise: the seeds differ).
    let v: serde_json::Value = serde_json::from_str(&read(&ca.join("campaign.json"))).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 20);
    assert!(runs
        .iter()
        .any(|r| r["rms_lat_err_ft"] != runs[0]["rms_lat_err_ft"]));
}

#[test]
fn shard_edge_cases_are_bad_input_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let s30 = common::scenario("unrep-30s");
    let camp_cmd = |out: &Path, seeds: &str, extra: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_unrep"));
        c.args(["campaign", s30.to_str().unwrap()])
            .args(["--controllers", "conning-officer", "--seeds", seeds])
            .arg("--out")
            .arg(out)
            .args(extra);
        c
    };
    let camp =
        |out: &Path, seeds: &str, extra: &[&str]| camp_cmd(out, seeds, extra).output().unwrap();
    // More shards than runs.
    let out = dir.path().join("many");
    let o = camp(&out, "1-3", &["--shard", "0/4"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("4 shards for 3 runs"),
        "{}",
        common::stderr(&o)
    );
    assert!(!out.exists(), "nothing written");
    // K out of range.
    let o = camp(&out, "1-3", &["--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("must be below N"),
        "{}",
        common::stderr(&o)
    );
    assert!(!out.exists());
    // Parts of two different scenarios in one folder: the merge names the stranger.
    let out = dir.path().join("mixed");
    assert!(camp(&out, "1-4", &["--shard", "0/2"]).status.success());
    let other = common::unrep(&[
        "campaign",
        common::scenario("unrep-noise").to_str().unwrap(),
        "--controllers",
        "conning-officer",
        "--seeds",
        "1-4",
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "1/2",
    ]);
    assert!(other.status.success());
    let o = camp(&out, "1-4", &["--merge"]);
    assert_eq!(o.status.code(), Some(2));
    let e = common::stderr(&o);
    assert!(
        e.contains("campaign.part-1-of-2.json: a part of other work"),
        "{e}"
    );
    assert!(!out.join("campaign.json").exists(), "nothing written");
    // A missing part.
    std::fs::remove_file(out.join("campaign.part-1-of-2.json")).unwrap();
    let o = camp(&out, "1-4", &["--merge"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("shards [1] of 2 are missing"),
        "{}",
        common::stderr(&o)
    );
    // A merge started beside its shards waits for the missing part
    // (--merge-wait-s, as a Kubernetes Job does), then merges.
    let waiting = camp_cmd(&out, "1-4", &["--merge", "--merge-wait-s", "300"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(2));
    assert!(!out.join("campaign.json").exists(), "it waits");
    // The right part: the merge is the unsharded campaign.
    assert!(camp(&out, "1-4", &["--shard", "1/2"]).status.success());
    let o = waiting.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(camp(&out, "1-4", &["--merge"]).status.success());
    let whole = dir.path().join("whole");
    assert!(camp(&whole, "1-4", &[]).status.success());
    assert_eq!(
        read(&out.join("campaign.json")),
        read(&whole.join("campaign.json"))
    );
    // A figure of a part edited by hand, the file still well-formed JSON
    // (issue 31: it was merged with exit 0): refused, naming the file.
    let part = out.join("campaign.part-1-of-2.json");
    let mut v: serde_json::Value = serde_json::from_str(&read(&part)).unwrap();
    let run = &mut v["items"][0][1];
    let rms = run["rms_lat_err_ft"].as_f64().expect("a run's RMS");
    run["rms_lat_err_ft"] = serde_json::json!(rms * 0.5);
    std::fs::write(&part, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    std::fs::remove_file(out.join("campaign.json")).unwrap();
    let o = camp(&out, "1-4", &["--merge"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o)
            .contains("campaign.part-1-of-2.json: its items do not match their checksum"),
        "{}",
        common::stderr(&o)
    );
    assert!(!out.join("campaign.json").exists(), "nothing written");
    // Waiting does not mend an edited part: refused at once.
    let t0 = std::time::Instant::now();
    let o = camp(&out, "1-4", &["--merge", "--merge-wait-s", "300"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        t0.elapsed() < std::time::Duration::from_secs(100),
        "no wait"
    );
    // An envelope's directions split and merge the same way.
    let env = |out: &Path, extra: &[&str]| {
        let mut a = vec![
            "envelope",
            s30.to_str().unwrap(),
            "--controller",
            "conning-officer",
            "--step-deg",
            "90",
            "--max-kn",
            "20",
            "--tol-kn",
            "5",
            "--seeds",
            "1",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        common::unrep(&a)
    };
    let (e1, e2) = (dir.path().join("env"), dir.path().join("env-whole"));
    for k in 0..3 {
        let o = env(&e1, &["--shard", &format!("{k}/3")]);
        assert!(o.status.success(), "{}", common::stderr(&o));
    }
    assert!(env(&e1, &["--merge"]).status.success());
    assert!(env(&e2, &[]).status.success());
    assert_eq!(
        read(&e1.join("envelope.json")),
        read(&e2.join("envelope.json"))
    );
}

/// kustomize from the npm registry (the `kustomize` package ships the
/// project's own release binary, 4.5.4), under target/ once: for a machine
/// without kubectl.
fn npm_kustomize() -> std::path::PathBuf {
    let dir = common::root().join("target/kustomize");
    let bin = dir.join("node_modules/.bin/kustomize");
    if !bin.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let st = Command::new("npm")
            .args(["install", "--no-audit", "--no-fund", "kustomize@4.5.4"])
            .current_dir(&dir)
            .stdout(Stdio::null())
            .status()
            .expect("npm runs");
        assert!(st.success(), "npm install kustomize");
    }
    bin
}

/// deploy/k8s rendered: `kubectl kustomize` (kubectl's built-in
/// kustomize, what `kubectl apply -k` uses) where kubectl is installed,
/// else `kustomize build` of kustomize 4.5.4 from npm.
fn render_k8s(dir: &Path) -> std::path::PathBuf {
    let k8s = common::root().join("deploy/k8s");
    let kubectl = Command::new("kubectl")
        .args(["version", "--client"])
        .output()
        .is_ok_and(|o| o.status.success());
    let o = if kubectl {
        Command::new("kubectl").arg("kustomize").arg(&k8s).output()
    } else {
        Command::new(npm_kustomize())
            .arg("build")
            .arg(&k8s)
            .output()
    }
    .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let p = dir.join("k8s.yaml");
    std::fs::write(&p, &o.stdout).unwrap();
    p
}

/// tests/k8s/check.py on `rendered`: its problems and the Jobs' specs.
fn check_k8s(py: &Path, rendered: &Path) -> serde_json::Value {
    let o = Command::new(py)
        .arg(common::root().join("tests/k8s/check.py"))
        .arg(rendered)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Issue 31: the Kubernetes files as shipped. kubectl's kustomize renders
/// them; kubernetes-validate (strict: unknown fields are errors) checks
/// them against the API schemas of 1.33 (backoffLimitPerIndex is GA there)
/// and 1.37; tests/k8s/check.py against the restricted Pod Security
/// Standard, a claim for every volume, resources for every container.
/// The image is the one docker/image.sh builds, N is written once. Then
/// the two Jobs' commands run as the cluster would run them, merge and
/// shards started at once (JOB_COMPLETION_INDEX 0-9), and the merge waits
/// for the parts and writes the unsharded campaign, byte for byte.
#[test]
fn the_kubernetes_files_validate_and_their_jobs_run_in_order_as_shipped() {
    let dir = tempfile::tempdir().unwrap();
    let py = common::python_with(&["kubernetes-validate==1.37.0"]);
    let rendered = render_k8s(dir.path());
    let validate = py.with_file_name("kubernetes-validate");
    for version in ["1.33.0", "1.37.0"] {
        let o = Command::new(&validate)
            .args(["--strict", "-k", version])
            .arg(&rendered)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{version}: {}{}",
            common::stdout(&o),
            common::stderr(&o)
        );
    }
    let v = check_k8s(&py, &rendered);
    assert_eq!(v["problems"], serde_json::json!([]), "{v}");
    // The checks can fail: a container allowed to escalate, and a claim
    // that is defined nowhere.
    let bad = dir.path().join("bad.yaml");
    let text = std::fs::read_to_string(&rendered).unwrap();
    std::fs::write(
        &bad,
        text.replacen(
            "allowPrivilegeEscalation: false",
            "allowPrivilegeEscalation: true",
            1,
        )
        .replace("claimName: unrep-results", "claimName: elsewhere"),
    )
    .unwrap();
    let b = check_k8s(&py, &bad);
    let problems = b["problems"].to_string();
    assert!(problems.contains("allowPrivilegeEscalation"), "{b}");
    assert!(problems.contains("claim elsewhere"), "{b}");
    // The image docker/image.sh tags by default (unrep:dev; podman names a
    // local image localhost/...).
    let image_sh = std::fs::read_to_string(common::root().join("docker/image.sh")).unwrap();
    assert!(
        image_sh.contains("tag=${2:-unrep:dev}"),
        "docker/image.sh's default tag"
    );
    let jobs = &v["jobs"];
    let (shards, merge) = (&jobs["unrep-campaign"], &jobs["unrep-campaign-merge"]);
    for j in [shards, merge] {
        assert_eq!(j["image"], "localhost/unrep:dev", "{j}");
    }
    let spec = &shards["spec"];
    assert_eq!(spec["completionMode"], "Indexed");
    assert!(spec["backoffLimitPerIndex"].as_u64().is_some(), "{spec}");
    assert!(spec.get("backoffLimit").is_none(), "per index, not per Job");
    let n = spec["completions"].as_u64().unwrap();
    let args = |j: &serde_json::Value| -> Vec<String> {
        j["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| {
                a.as_str()
                    .unwrap()
                    .replace("/results", dir.path().to_str().unwrap())
            })
            .collect()
    };
    let (shard_args, merge_args) = (args(shards), args(merge));
    let at = shard_args.iter().position(|a| a == "--shard").unwrap();
    assert_eq!(
        shard_args[at + 1],
        format!("k8s/{n}"),
        "N once: {shard_args:?}"
    );
    // Their work is one: the same command but for --shard / --merge.
    assert_eq!(shard_args[..at], merge_args[..at]);
    assert!(merge_args.contains(&"--merge-wait-s".to_string()));
    // Both Jobs at once, as `kubectl apply -k` starts them (from the
    // image's WORKDIR, /opt/unrep, which holds config/).
    let unrep = |a: &[String]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_unrep"));
        c.args(a).current_dir(common::root());
        c
    };
    let mut waiting = common::KillOnDrop(
        unrep(&merge_args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let out = dir.path().join("campaign");
    std::thread::sleep(Duration::from_secs(1));
    for k in 0..n {
        let o = unrep(&shard_args)
            .env("JOB_COMPLETION_INDEX", k.to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "shard {k}: {}", common::stderr(&o));
        assert!(out.join(format!("campaign.part-{k}-of-{n}.json")).exists());
    }
    let status = waiting.0.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut waiting.0.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "merge: {err}");
    // The unsharded campaign, byte for byte.
    let whole = dir.path().join("whole");
    let mut whole_args = merge_args[..at].to_vec();
    whole_args[at - 1] = whole.to_str().unwrap().to_string();
    let o = unrep(&whole_args).output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(
        read(&out.join("campaign.json")),
        read(&whole.join("campaign.json"))
    );
}
