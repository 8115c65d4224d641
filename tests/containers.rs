//! Issue 22: the node set in real containers. Rootful podman with runc
//! (Debian) builds the FROM scratch image of docker/image.sh with no image
//! registry, and podman-compose (PyPI) runs docker/compose.yaml as shipped:
//! a router and every process of the run in its own container, on an
//! internal network (no NAT, no route out). Everything runs inside a network
//! namespace the test makes (`nsenter --net`), so that podman's netavark
//! changes only that namespace's tables and sysctls, never the host's; the
//! namespace, the containers, the image and podman's cgroups are removed at
//! the end.
#![allow(clippy::too_many_lines)]

mod common;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Instant;

use common::sh;

/// podman, runc, netavark and aardvark-dns from Debian, once.
fn install_podman() {
    common::apt_install(
        &[
            "podman",
            "runc",
            "netavark",
            "aardvark-dns",
            "iptables",
            "catatonit",
        ],
        "command -v podman && command -v runc && dpkg -s netavark aardvark-dns catatonit",
    );
}

/// A network namespace of the test's, and podman's leftovers, removed when
/// dropped. One at a time: podman's containers, networks and images are
/// the machine's, not the namespace's.
struct Sandbox {
    _one: std::sync::MutexGuard<'static, ()>,
    ns: String,
    conf: std::path::PathBuf,
    image: String,
    cgroups_before: Vec<String>,
}

/// podman's cgroup folders outside the shell's own (cgroupfs, v1).
fn libpod_cgroups() -> Vec<String> {
    let o = sh("ls -d /sys/fs/cgroup/*/libpod_parent 2>/dev/null");
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(String::from)
        .collect()
}

impl Sandbox {
    fn new(dir: &Path) -> Sandbox {
        static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let one = ONE.lock().unwrap_or_else(|e| e.into_inner());
        install_podman();
        let ns = format!("unrepc{}", std::process::id());
        assert!(sh(&format!(
            "ip netns add {ns} && ip netns exec {ns} ip link set lo up"
        ))
        .status
        .success());
        // Rootful podman on this VM: limits no higher than the host's
        // (no CAP_SYS_RESOURCE), runc (crun refuses hybrid cgroups):
        // shared/notes/containers-slurm.md section 1.
        let conf = dir.join("containers.conf");
        std::fs::write(&conf, "[containers]\ndefault_ulimits = [\"nofile=20000:20000\", \"nproc=32768:32768\"]\n[engine]\nruntime = \"runc\"\n").unwrap();
        Sandbox {
            _one: one,
            ns,
            conf,
            image: "localhost/unrep:dev".into(),
            cgroups_before: libpod_cgroups(),
        }
    }

    /// `exe args` in the namespace, with the test's podman configuration.
    fn cmd(&self, exe: &str) -> Command {
        let mut c = Command::new("nsenter");
        c.arg(format!("--net=/run/netns/{}", self.ns))
            .arg(exe)
            .env("CONTAINERS_CONF", &self.conf);
        c
    }

    /// docker/image.sh with the test build's binary: the image, with no registry.
    fn build_image(&self) {
        let o = self
            .cmd(common::root().join("docker/image.sh").to_str().unwrap())
            .arg(env!("CARGO_BIN_EXE_unrep"))
            .arg(&self.image)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "docker/image.sh: {}",
            common::stderr(&o)
        );
    }

    fn run(&self, exe: &str, args: &[&str]) -> Output {
        self.cmd(exe).args(args).output().unwrap()
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = self.run("podman", &["rm", "-a", "-f", "-t", "0"]);
        let _ = self.run("podman", &["network", "rm", "-f", "docker_default"]);
        let _ = self.run("podman", &["network", "rm", "-f", "unrepdist"]);
        let _ = self.run("podman", &["rmi", "-f", &self.image]);
        let _ = sh(&format!("ip netns del {}", self.ns));
        for c in libpod_cgroups() {
            if !self.cgroups_before.contains(&c) {
                let _ = sh(&format!("find {c} -depth -type d -exec rmdir {{}} \\;"));
            }
        }
    }
}

/// A folder removed when dropped.
struct RemoveOnDrop(std::path::PathBuf);
impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Issue 31: the image runs as non-root and holds no secret. `certs`
/// holds what `unrep certs` wrote; the image's files (`podman export` of
/// a container of it) include none of them, no key, certificate or
/// password file at all, and its user is 65532:65532. A container of it
/// runs with every capability dropped, a read-only root file system and
/// no privilege gain, as uid 65532.
fn check_image_is_safe(sb: &Sandbox, certs: &Path) {
    let written: Vec<String> = std::fs::read_dir(certs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(written.iter().any(|n| n.ends_with(".key")), "{written:?}");
    let user = sb.run(
        "podman",
        &[
            "image",
            "inspect",
            "--format",
            "{{.Config.User}}",
            &sb.image,
        ],
    );
    assert_eq!(common::stdout(&user).trim(), "65532:65532");
    let c = sb.run("podman", &["create", "--name", "unrep-export", &sb.image]);
    assert!(c.status.success(), "{}", common::stderr(&c));
    let tar = sb.run("sh", &["-c", "podman export unrep-export | tar -t"]);
    let _ = sb.run("podman", &["rm", "-f", "unrep-export"]);
    assert!(tar.status.success(), "{}", common::stderr(&tar));
    let files = common::stdout(&tar);
    assert!(files.contains("opt/unrep/config/scenarios/unrep-full.toml"));
    for f in files.lines() {
        let name = f.rsplit('/').next().unwrap_or(f);
        let secret = f.contains("/certs/")
            || written.iter().any(|w| w == name)
            || [".key", ".pem", ".p12"].iter().any(|x| name.ends_with(x))
            || name.contains("password")
            || name == "credentials.txt";
        assert!(!secret, "the image holds {f}");
    }
    let id = sb.run(
        "podman",
        &[
            "run",
            "--rm",
            "--read-only",
            "--cap-drop",
            "ALL",
            "--security-opt",
            "no-new-privileges",
            "--network",
            "none",
            &sb.image,
            "--version",
        ],
    );
    assert!(id.status.success(), "{}", common::stderr(&id));
}

#[test]
fn the_compose_file_runs_the_full_unrep_in_containers_with_the_in_process_hash() {
    let dir = tempfile::tempdir().unwrap();
    let before = (
        sh("sysctl -n net.ipv4.ip_forward").stdout,
        sh("iptables-save 2>/dev/null | grep -c NETAVARK").stdout,
    );
    let sb = Sandbox::new(dir.path());
    let root = common::root();
    // The credentials of `unrep certs` where docs/security.md puts them
    // (removed after, unless they were there before).
    let certs = root.join("config/zenoh/secure/certs");
    let _certs = (!certs.exists()).then(|| {
        let o = common::unrep(&["certs", "--out", certs.to_str().unwrap()]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        RemoveOnDrop(certs.clone())
    });
    // The image, with no registry: FROM scratch, the test build's binary.
    let t0 = Instant::now();
    sb.build_image();
    let build_s = t0.elapsed().as_secs_f64();
    check_image_is_safe(&sb, &certs);
    // docker/compose.yaml as shipped, in a folder of the test's so that its
    // ../out is the test's; an override makes its network internal.
    let docker = dir.path().join("docker");
    std::fs::create_dir_all(&docker).unwrap();
    std::fs::copy(
        root.join("docker/compose.yaml"),
        docker.join("compose.yaml"),
    )
    .unwrap();
    std::fs::write(
        docker.join("internal.yaml"),
        "networks:\n  default:\n    internal: true\n    ipam:\n      config:\n        - subnet: 10.233.253.0/24\n",
    )
    .unwrap();
    // docker/README: the results folder belongs to the containers' uid.
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    assert!(sh(&format!("chown 65532:65532 {}", out.display()))
        .status
        .success());
    let py = common::python_with(&["podman-compose==1.6.0"]);
    let compose = py.parent().unwrap().join("podman-compose");
    let files = ["-f", "compose.yaml", "-f", "internal.yaml"];
    let up = sb
        .cmd(compose.to_str().unwrap())
        .current_dir(&docker)
        .args(files)
        .args(["up", "-d"])
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(up.status.success(), "up: {}", common::stderr(&up));
    // The launcher finishes its run before anything is torn down.
    let t0 = Instant::now();
    let w = sb.run("podman", &["wait", "docker_launcher_1"]);
    let run_s = t0.elapsed().as_secs_f64();
    let code = String::from_utf8_lossy(&w.stdout).trim().to_string();
    let logs = sb.run("podman", &["logs", "docker_launcher_1"]);
    assert_eq!(
        code,
        "0",
        "the launcher: {}{}",
        common::stdout(&logs),
        common::stderr(&logs)
    );
    // A stop of the router takes well under 2 s (a SIGTERM handler, and init).
    let t0 = Instant::now();
    let st = sb.run("podman", &["stop", "-t", "10", "docker_router_1"]);
    let stop_s = t0.elapsed().as_secs_f64();
    assert!(st.status.success(), "{}", common::stderr(&st));
    assert!(stop_s < 2.0, "podman stop of the router took {stop_s:.2} s");
    let down = sb
        .cmd(compose.to_str().unwrap())
        .current_dir(&docker)
        .args(files)
        .arg("down")
        .output()
        .unwrap();
    assert!(down.status.success(), "down: {}", common::stderr(&down));
    let left = sb.run("podman", &["ps", "-a", "-q"]);
    assert!(
        common::stdout(&left).trim().is_empty(),
        "left running: {}",
        common::stdout(&left)
    );
    // Every process in a container of its own (the router is the seventh);
    // the hash of the run in one process.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compose/summary.json")).unwrap())
            .unwrap();
    let hosts: std::collections::BTreeSet<&str> = v["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["host"].as_str().unwrap())
        .collect();
    assert_eq!(
        hosts.len(),
        5,
        "the four nodes and the recorder, each in its own container: {hosts:?}"
    );
    let launcher = v["launcher"]["host"].as_str().unwrap();
    assert!(
        !hosts.contains(launcher),
        "the launcher in a container of its own"
    );
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        common::inproc_hash("unrep-full", dir.path())
    );
    let o = common::unrep(&["verify", out.join("compose.mcap").to_str().unwrap()]);
    assert!(
        o.status.success() && common::stdout(&o).starts_with("identical"),
        "{}",
        common::stdout(&o)
    );
    drop(sb);
    // The host as it was: no forwarding switched on, no netavark rules.
    let after = (
        sh("sysctl -n net.ipv4.ip_forward").stdout,
        sh("iptables-save 2>/dev/null | grep -c NETAVARK").stdout,
    );
    assert_eq!(before, after, "the host's network settings changed");
    eprintln!("image {build_s:.1} s, run {run_s:.1} s, router stop {stop_s:.2} s");
}

#[test]
fn the_readmes_distributed_run_with_the_router_and_two_nodes_in_containers_survives_a_killed_container(
) {
    let dir = tempfile::tempdir().unwrap();
    let sb = Sandbox::new(dir.path());
    let root = common::root();
    sb.build_image();
    let net = "unrepdist";
    let _ = sb.run("podman", &["network", "rm", "-f", net]); // left by a killed test
    let o = sb.run(
        "podman",
        &[
            "network",
            "create",
            "--internal",
            "--subnet",
            "10.233.254.0/24",
            net,
        ],
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let podman = |args: &[&str]| {
        let o = sb.run("podman", args);
        assert!(
            o.status.success(),
            "podman {args:?}: {}",
            common::stderr(&o)
        );
        common::stdout(&o).trim().to_string()
    };
    // "on sim-server": the router, and the plant and disturbance nodes, as the README has them.
    let client = [
        "--zenoh",
        "config/zenoh/client.json5",
        "--connect",
        "tcp/sim-server:7447",
    ];
    podman(&[
        "run",
        "-d",
        "--name",
        "sim-server",
        "--network",
        net,
        &sb.image,
        "router",
        "--config",
        "config/zenoh/router.json5",
    ]);
    let router_ip = podman(&[
        "inspect",
        "-f",
        "{{range .NetworkSettings.Networks}}{{.IPAddress}}{{end}}",
        "sim-server",
    ]);
    for n in ["plant", "disturbance"] {
        let mut a = vec![
            "run",
            "-d",
            "--name",
            n,
            "--network",
            net,
            "--restart",
            "on-failure",
            &sb.image,
            "node",
            n,
            "--run-id",
            "deck1",
        ];
        a.extend_from_slice(&client);
        podman(&a);
    }
    // The recorder in a container of its own too, with the same policy,
    // writing its log into a folder of the host's (owned by the image's uid).
    let logs = dir.path().join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    assert!(sh(&format!("chown 65532:65532 {}", logs.display()))
        .status
        .success());
    let volume = format!("{}:/out", logs.display());
    let mut a = vec![
        "run",
        "-d",
        "--name",
        "recorder",
        "--network",
        net,
        "--restart",
        "on-failure",
        "-v",
        &volume,
        &sb.image,
        "node",
        "recorder",
        "--run-id",
        "deck1",
        "--mcap",
        "/out/deck1.mcap",
    ];
    a.extend_from_slice(&client);
    podman(&a);
    // "on the bench machine": the launcher, outside any container (in the
    // test's network namespace, where the containers' network is).
    let out = dir.path().join("deck1");
    let connect = format!("tcp/{router_ip}:7447");
    // The plant's container comes back by podman's restart policy, which
    // on a loaded machine (a CI runner building beside it) has taken more
    // than the scenario's 10 s of partition grace, and once (a fresh
    // clone's .ci/run, 2026-12-18) more than 30 s: 60 s here. The grace is
    // no part of the state hash.
    let scenario = dir.path().join("unrep-full-grace60.toml");
    let text = common::scenario_text("unrep-full");
    assert!(text.contains("partition_grace_s = 10.0"));
    std::fs::write(
        &scenario,
        text.replace("partition_grace_s = 10.0", "partition_grace_s = 60.0"),
    )
    .unwrap();
    let launcher = sb
        .cmd(env!("CARGO_BIN_EXE_unrep"))
        .current_dir(&root)
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--run-id",
            "deck1",
            "--zenoh",
            "config/zenoh/client.json5",
            "--connect",
            &connect,
            "--manual",
            "plant,disturbance,recorder",
            "--realtime",
            "30",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut launcher = common::KillOnDrop(launcher);
    // About 8 s after the start (the join takes a second or two; then some
    // 200 s of the 900 at 30x): kill the plant's process as a crash would;
    // its container's restart policy brings it back, and the launcher takes
    // the new process back into the run from the plant's last snapshot.
    // 4 s later the recorder's: its new process writes the next part of
    // the log and merges the parts when the run ends (issue 31: it used to
    // get no start, and the log stayed unfinished at 7,986 of 18,001 steps).
    let kill = |name: &str| {
        let pid: u32 = podman(&["inspect", "-f", "{{.State.Pid}}", name])
            .parse()
            .unwrap();
        // Only the node's own process (never 0: that would be this test's group).
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        assert!(
            pid > 1 && cmdline.contains(&format!("node {name}")),
            "pid {pid}: {cmdline}"
        );
        assert!(sh(&format!("kill -9 {pid}")).status.success());
    };
    std::thread::sleep(std::time::Duration::from_secs(8));
    kill("plant");
    std::thread::sleep(std::time::Duration::from_secs(4));
    kill("recorder");
    let status = launcher.0.wait().unwrap();
    let log = std::fs::read_to_string(out.join("logs/launcher.log")).unwrap_or_default();
    if !status.success() {
        // What podman did with the killed container, for the failure's message.
        let state = podman(&[
            "inspect",
            "-f",
            "{{.State.Status}} restarts={{.RestartCount}} exit={{.State.ExitCode}}",
            "plant",
        ]);
        let logs = sb.run("podman", &["logs", "--tail", "20", "plant"]);
        panic!(
            "{log}\nplant container: {state}\n{}{}",
            common::stdout(&logs),
            common::stderr(&logs)
        );
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let restarts = v["restarts"]
        .as_array()
        .expect("the restarts in summary.json");
    let mut restarted: Vec<&str> = restarts
        .iter()
        .map(|r| r["node"].as_str().unwrap())
        .collect();
    // Both may be taken back at one step (seen once: both at step 4827,
    // the recorder first), listed in the order their new processes joined.
    restarted.sort_unstable();
    assert_eq!(restarted, ["plant", "recorder"], "{restarts:?}");
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        common::inproc_hash("unrep-full", dir.path()),
        "the run with the restarted container"
    );
    let hosts: Vec<&str> = v["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["host"].as_str().unwrap())
        .collect();
    assert!(
        hosts[0] != hosts[2],
        "the plant in its container, the sensor beside the launcher: {hosts:?}"
    );
    // The restarted recorder's log: one file, whole, the run's own.
    let mcap = logs.join("deck1.mcap");
    let left: Vec<String> = std::fs::read_dir(&logs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["deck1.mcap"], "the parts merged into one log");
    let o = common::unrep(&["verify", mcap.to_str().unwrap()]);
    assert!(
        o.status.success()
            && common::stdout(&o).starts_with("identical (72004 messages over 18001 steps)"),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    // Python's mcap reader (not ours) reads it whole: every step's state once.
    let py = common::python_with(&["mcap"]);
    let o = Command::new(py)
        .arg(root.join("tests/read_mcap.py"))
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let counts: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(counts["counts"]["/plant/state"], 18001);
    assert_eq!(counts["counts"]["/controller/command"], 18001);
}
