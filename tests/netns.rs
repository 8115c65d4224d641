//! Runs spread over hosts: network namespaces made by this test, each with
//! its own address (10.233.<tag>.<n>, which exists only inside them), joined
//! by a bridge in a "switch" namespace, so cutting a host's cable is
//! `ip link set <its switch port> down`. Needs root and iproute2; where
//! `ip netns` is not usable each test says SKIPPED and returns (CI runs as
//! root, so there they run).

mod common;
use common::{summary_hash, KillOnDrop};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// One at a time: they cut links and time reactions.
static SERIAL: Mutex<()> = Mutex::new(());

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// Hosts on one switched LAN; everything removed on drop.
struct Lan {
    tag: u32,
    hosts: Vec<String>,
}

impl Lan {
    /// Hosts named `names`, host i at 10.233.<tag>.<i+1>. `None` (and a
    /// SKIPPED line) where network namespaces cannot be made.
    fn new(names: &[&str]) -> Option<Lan> {
        static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 5;
        let tag = 20 + (std::process::id() % 40) * 5 + n;
        let lan = Lan {
            tag,
            hosts: names.iter().map(|n| n.to_string()).collect(),
        };
        let sw = lan.ns("sw");
        if !ip(&["netns", "add", &sw]) {
            eprintln!("SKIPPED: `ip netns add` failed (needs root and iproute2)");
            return None;
        }
        let mut ok = ip(&["-n", &sw, "link", "add", "br0", "type", "bridge"])
            && ip(&["-n", &sw, "link", "set", "br0", "up"]);
        for (i, h) in names.iter().enumerate() {
            let (ns, host_if, port) = (lan.ns(h), format!("uh{tag}{h}"), lan.port(h));
            ok = ok
                && ip(&["netns", "add", &ns])
                && ip(&[
                    "link", "add", &host_if, "type", "veth", "peer", "name", &port,
                ])
                && ip(&["link", "set", &host_if, "netns", &ns])
                && ip(&["link", "set", &port, "netns", &sw])
                && ip(&["-n", &sw, "link", "set", &port, "master", "br0"])
                && ip(&["-n", &sw, "link", "set", &port, "up"])
                && ip(&[
                    "-n",
                    &ns,
                    "addr",
                    "add",
                    &format!("{}/24", lan.addr(i)),
                    "dev",
                    &host_if,
                ])
                && ip(&["-n", &ns, "link", "set", &host_if, "up"])
                && ip(&["-n", &ns, "link", "set", "lo", "up"]);
        }
        assert!(ok, "setting up the network namespaces failed");
        Some(lan)
    }
    fn ns(&self, host: &str) -> String {
        format!("unrep-{}-{host}", self.tag)
    }
    fn port(&self, host: &str) -> String {
        format!("us{}{host}", self.tag)
    }
    fn addr(&self, i: usize) -> String {
        format!("10.233.{}.{}", self.tag, i + 1)
    }
    fn addr_of(&self, host: &str) -> String {
        self.addr(self.hosts.iter().position(|h| h == host).unwrap())
    }
    /// `unrep ARGS` on `host`, from the workspace root (the shipped configs).
    fn unrep(&self, host: &str, args: &[&str], stderr: Stdio) -> Child {
        Command::new("ip")
            .args(["netns", "exec", &self.ns(host), env!("CARGO_BIN_EXE_unrep")])
            .args(args)
            .current_dir(common::root())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .unwrap()
    }
    /// Unplugs (`false`) or plugs back `host`'s cable at the switch.
    fn cable(&self, host: &str, up: bool) {
        let st = if up { "up" } else { "down" };
        assert!(ip(&[
            "-n",
            &self.ns("sw"),
            "link",
            "set",
            &self.port(host),
            st
        ]));
    }
}

impl Drop for Lan {
    fn drop(&mut self) {
        for h in self.hosts.iter().chain(std::iter::once(&"sw".to_string())) {
            ip(&["netns", "del", &self.ns(h)]);
        }
    }
}

fn inproc_hash(scenario: &Path) -> String {
    let s = unrep_msgs::config::load_scenario(scenario, None, None).unwrap();
    unrep::run_inproc(&s).unwrap().state_hash
}

/// A run split over hosts: the launcher (with sensor, controller and
/// recorder) on one, plant and disturbance started by hand on another, and
/// maybe a router on a third.
struct Distributed {
    // The router goes before its namespace does.
    _router: Option<KillOnDrop>,
    lan: Lan,
    launcher: Option<Child>,
    nodes: Vec<Child>,
    out: PathBuf,
}

impl Distributed {
    /// A router on `r`, plant and disturbance on `sim`, the launcher on
    /// `bench`, all with the given router and client configs (the shipped
    /// ones as README's "Distributed runs" says, or variants).
    fn start(
        scenario: &Path,
        out: &Path,
        run_id: &str,
        client: &str,
        router: &str,
    ) -> Option<Self> {
        let lan = Lan::new(&["r", "sim", "bench"])?;
        let at = format!("tcp/{}:7447", lan.addr_of("r"));
        let router = KillOnDrop(lan.unrep(
            "r",
            &["router", "--config", router, "--listen", &at],
            Stdio::null(),
        ));
        std::thread::sleep(Duration::from_millis(500));
        let zenoh = ["--zenoh", client, "--connect", &at];
        Some(Self::spawn(
            lan,
            Some(router),
            scenario,
            out,
            run_id,
            ("bench", &zenoh),
            ("sim", &zenoh),
        ))
    }

    /// The launcher on `launcher.0` with zenoh arguments `launcher.1`, plant
    /// and disturbance on `nodes.0` with `nodes.1`.
    fn spawn(
        lan: Lan,
        router: Option<KillOnDrop>,
        scenario: &Path,
        out: &Path,
        run_id: &str,
        launcher: (&str, &[&str]),
        nodes: (&str, &[&str]),
    ) -> Self {
        let mut args = vec![
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--run-id",
            run_id,
            "--manual",
            "plant,disturbance",
        ];
        args.extend_from_slice(launcher.1);
        let launcher = lan.unrep(launcher.0, &args, Stdio::piped());
        std::thread::sleep(Duration::from_millis(500));
        let nodes = ["plant", "disturbance"]
            .iter()
            .map(|n| {
                let mut args = vec!["node", n, "--run-id", run_id];
                args.extend_from_slice(nodes.1);
                lan.unrep(nodes.0, &args, Stdio::piped())
            })
            .collect();
        Distributed {
            _router: router,
            lan,
            launcher: Some(launcher),
            nodes,
            out: out.to_path_buf(),
        }
    }

    /// Waits until the recorder's (staged) log has grown past `bytes`.
    fn wait_for_log(&mut self, bytes: u64) {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            assert!(Instant::now() < deadline, "the run did not get going");
            if let Some(st) = self.launcher.as_mut().unwrap().try_wait().unwrap() {
                let o = self.launcher.take().unwrap().wait_with_output().unwrap();
                panic!("the run ended early ({st}): {}", common::stderr(&o));
            }
            let grown = std::fs::read_dir(&self.out)
                .into_iter()
                .flatten()
                .flatten()
                .any(|e| {
                    e.file_name().to_string_lossy().starts_with(".staging")
                        && std::fs::metadata(e.path().join("run.mcap"))
                            .is_ok_and(|m| m.len() > bytes)
                });
            if grown {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The launcher's result, and the hand-started nodes' (exit ok, stderr).
    fn finish(&mut self) -> (Output, Vec<(bool, String)>) {
        let o = self.launcher.take().unwrap().wait_with_output().unwrap();
        let nodes = self
            .nodes
            .drain(..)
            .map(|n| {
                let no = n.wait_with_output().unwrap();
                (
                    no.status.success(),
                    String::from_utf8_lossy(&no.stderr).into_owned(),
                )
            })
            .collect();
        (o, nodes)
    }
}

impl Drop for Distributed {
    fn drop(&mut self) {
        for c in self.launcher.iter_mut().chain(self.nodes.iter_mut()) {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

const CLIENT: &str = "config/zenoh/client.json5";
const ROUTER: &str = "config/zenoh/router.json5";

#[test]
fn three_hosts_through_a_router_give_the_in_process_hash() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let scenario = common::scenario("unrep-noise");
    let out = dir.path().join("three");
    let Some(mut d) = Distributed::start(&scenario, &out, "three-hosts", CLIENT, ROUTER) else {
        return;
    };
    let (o, nodes) = d.finish();
    for (ok, err) in nodes {
        assert!(ok, "{err}");
    }
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(summary_hash(&out), inproc_hash(&scenario));
    assert!(unrep_recorder::is_complete(&out.join("run.mcap")));
    // The processes really were on three hosts' worth of addresses: the
    // summary lists every node's pid, two of them started in `sim`.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["processes"].as_array().unwrap().len(), 5);
}

/// Cuts `sim`'s cable for `cut` mid-run; returns the launcher's output and
/// the two hand-started nodes' results.
fn cut_mid_run(
    scenario: &Path,
    out: &Path,
    run_id: &str,
    client: &str,
    router: &str,
    cut: Duration,
) -> Option<(Output, Vec<(bool, String)>)> {
    let mut d = Distributed::start(scenario, out, run_id, client, router)?;
    d.wait_for_log(1_500_000);
    d.lan.cable("sim", false);
    std::thread::sleep(cut);
    d.lan.cable("sim", true);
    Some(d.finish())
}

/// A run that survived its cut: launcher and nodes succeeded, the hash is
/// the in-process one and the log is identical under `unrep verify`.
/// Returns the launcher's and the nodes' stderr.
fn assert_survived(
    o: &Output,
    nodes: Vec<(bool, String)>,
    out: &Path,
    scenario: &Path,
) -> (String, String) {
    let err = common::stderr(o);
    assert!(o.status.success(), "{err}");
    let mut node_err = String::new();
    for (ok, e) in nodes {
        assert!(ok, "{e}");
        node_err += &e;
    }
    assert!(err.contains("reachable again"), "{err}");
    assert_eq!(summary_hash(out), inproc_hash(scenario));
    let v = common::unrep(&["verify", out.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&v).starts_with("identical (72004 messages"),
        "{}",
        common::stdout(&v)
    );
    (err, node_err)
}

#[test]
fn a_two_second_cut_holds_simulated_time_and_the_run_ends_identical() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let scenario = common::scenario("unrep-full");
    let out = dir.path().join("cut2");
    let Some((o, nodes)) = cut_mid_run(
        &scenario,
        &out,
        "cut-2s",
        CLIENT,
        ROUTER,
        Duration::from_secs(2),
    ) else {
        return;
    };
    let (err, _) = assert_survived(&o, nodes, &out, &scenario);
    assert!(
        err.contains("cannot reach plant, disturbance")
            || (err.contains("cannot reach plant") && err.contains("cannot reach disturbance")),
        "the launcher saw the partition: {err}"
    );
    assert!(err.contains("holding simulated time"), "{err}");
}

/// With a 2 s zenoh lease, a 4 s cut ends the zenoh sessions across it:
/// the clients reconnect, and what was in flight when the sessions dropped
/// is lost and must be asked for again.
#[test]
fn a_cut_longer_than_the_zenoh_lease_is_survived_by_asking_again() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let lease = r#"transport: { link: { tx: { lease: 2000, keep_alive: 4 } } },"#;
    let short = |src: &str, name: &str| {
        let text = std::fs::read_to_string(common::root().join(src))
            .unwrap()
            .replacen("scouting:", &format!("{lease}\n  scouting:"), 1);
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let (client, router) = (short(CLIENT, "client.json5"), short(ROUTER, "router.json5"));
    let scenario = common::scenario("unrep-full");
    let out = dir.path().join("cut4");
    let Some((o, nodes)) = cut_mid_run(
        &scenario,
        &out,
        "cut-4s",
        &client,
        &router,
        Duration::from_secs(4),
    ) else {
        return;
    };
    let (_, node_err) = assert_survived(&o, nodes, &out, &scenario);
    // The sessions did drop: the plant lost the launcher's token.
    assert!(
        node_err.contains("lost sight of the launcher"),
        "{node_err}"
    );
}

#[test]
fn a_cut_longer_than_the_grace_fails_naming_the_unreachable_nodes() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let full = common::scenario_text("unrep-full");
    assert!(full.contains("partition_grace_s = 10.0"), "fixture line");
    let text = full.replace("partition_grace_s = 10.0", "partition_grace_s = 3.0");
    let scenario = dir.path().join("short-grace.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.path().join("cut6");
    let t0 = Instant::now();
    let Some((o, nodes)) = cut_mid_run(
        &scenario,
        &out,
        "cut-6s",
        CLIENT,
        ROUTER,
        Duration::from_secs(6),
    ) else {
        return;
    };
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("node `plant`, `disturbance` unreachable for")
            || err.contains("node `disturbance`, `plant` unreachable for"),
        "{err}"
    );
    assert!(err.contains("(partition grace 3 s) at t = "), "{err}");
    // The nodes cut off gave up on their own (no hang), naming the launcher.
    for (ok, e) in &nodes {
        assert!(!ok, "{e}");
        assert!(e.contains("lost the launcher for"), "{e}");
    }
    assert!(t0.elapsed() < Duration::from_secs(90));
    // run.mcap is finished and reaches the failure time.
    let mcap = out.join("run.mcap");
    assert!(unrep_recorder::is_complete(&mcap), "run.mcap is finished");
    let buf = std::fs::read(&mcap).unwrap();
    let last_s = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/plant/state")
        .map(|m| m.log_time)
        .max()
        .unwrap() as f64
        * 1e-9;
    let t: f64 = err
        .split("at t = ")
        .last()
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no simulated time in: {err}"));
    assert!(
        last_s > 10.0 && last_s >= t - 0.051,
        "log ends at {last_s} s, failure at {t} s"
    );
    assert!(!out.join("summary.json").exists());
    // Issue 12: the failed run continues from its last snapshots, here on
    // one host, to the hash of the run never cut.
    let resumed = dir.path().join("resumed");
    let o = common::unrep(&[
        "resume",
        mcap.to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(summary_hash(&resumed), inproc_hash(&scenario));
    let v = common::unrep(&["verify", resumed.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&v).starts_with("identical (72004 messages over 18001 steps)"),
        "{}",
        common::stdout(&v)
    );
}

/// Peer mode across hosts, no router: the launcher listens on `a`'s
/// address, the hand-started nodes on `b` connect to it.
#[test]
fn peers_on_two_hosts_give_the_same_result() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let Some(lan) = Lan::new(&["a", "b"]) else {
        return;
    };
    let (a, b) = (lan.addr_of("a"), lan.addr_of("b"));
    let dir = tempfile::tempdir().unwrap();
    let cfg_a = dir.path().join("a.json5");
    let cfg_b = dir.path().join("b.json5");
    std::fs::write(
        &cfg_a,
        format!(r#"{{ mode: "peer", scouting: {{ multicast: {{ enabled: false }} }}, listen: {{ endpoints: ["tcp/{a}:7447"] }} }}"#),
    )
    .unwrap();
    std::fs::write(
        &cfg_b,
        format!(
            r#"{{ mode: "peer", scouting: {{ multicast: {{ enabled: false }} }}, listen: {{ endpoints: ["tcp/{b}:0"] }},
               connect: {{ endpoints: ["tcp/{a}:7447"], timeout_ms: 10000, exit_on_failure: true }} }}"#
        ),
    )
    .unwrap();
    let scenario = common::scenario("unrep-noise");
    let out = dir.path().join("two-hosts");
    let (cfg_a, cfg_b) = (cfg_a.to_str().unwrap(), cfg_b.to_str().unwrap());
    let mut d = Distributed::spawn(
        lan,
        None,
        &scenario,
        &out,
        "two-hosts",
        ("a", &["--zenoh", cfg_a]),
        ("b", &["--zenoh", cfg_b]),
    );
    let (o, nodes) = d.finish();
    for (ok, err) in nodes {
        assert!(ok, "{err}");
    }
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(summary_hash(&out), inproc_hash(&scenario));
    assert!(unrep_recorder::is_complete(&out.join("run.mcap")));
}
