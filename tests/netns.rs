//! Nodes on two hosts: network namespaces made by this test, joined by a
//! veth pair (10.231.<n>.1 and .2, addresses that exist only inside them).
//! The launcher, sensor, controller and recorder run on host A; the plant
//! and the disturbance node on host B, started by hand with their own
//! zenoh config. Needs root (`ip netns`); CI runs as root.

mod common;
use std::process::{Command, Stdio};

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// The two namespaces and their link; removed on drop.
struct Hosts {
    a: String,
    b: String,
}

impl Hosts {
    fn new(tag: u32) -> Hosts {
        let h = Hosts {
            a: format!("unrep-{tag}-a"),
            b: format!("unrep-{tag}-b"),
        };
        let (va, vb) = (format!("uv{tag}a"), format!("uv{tag}b"));
        let net = format!("10.231.{}", tag % 250);
        for (ok, what) in [
            (ip(&["netns", "add", &h.a]), "netns add A"),
            (ip(&["netns", "add", &h.b]), "netns add B"),
            (
                ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]),
                "veth",
            ),
            (ip(&["link", "set", &va, "netns", &h.a]), "veth to A"),
            (ip(&["link", "set", &vb, "netns", &h.b]), "veth to B"),
            (
                ip(&[
                    "-n",
                    &h.a,
                    "addr",
                    "add",
                    &format!("{net}.1/24"),
                    "dev",
                    &va,
                ]),
                "address A",
            ),
            (
                ip(&[
                    "-n",
                    &h.b,
                    "addr",
                    "add",
                    &format!("{net}.2/24"),
                    "dev",
                    &vb,
                ]),
                "address B",
            ),
            (ip(&["-n", &h.a, "link", "set", &va, "up"]), "up A"),
            (ip(&["-n", &h.b, "link", "set", &vb, "up"]), "up B"),
            (ip(&["-n", &h.a, "link", "set", "lo", "up"]), "lo A"),
            (ip(&["-n", &h.b, "link", "set", "lo", "up"]), "lo B"),
        ] {
            assert!(
                ok,
                "network namespaces need root and iproute2: {what} failed"
            );
        }
        h
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        ip(&["netns", "del", &self.a]);
        ip(&["netns", "del", &self.b]);
    }
}

#[test]
fn a_run_spread_over_two_hosts_gives_the_same_result() {
    let tag = std::process::id() % 10_000;
    let hosts = Hosts::new(tag);
    let net = format!("10.231.{}", tag % 250);
    let dir = tempfile::tempdir().unwrap();
    let cfg_a = dir.path().join("a.json5");
    let cfg_b = dir.path().join("b.json5");
    std::fs::write(
        &cfg_a,
        format!(r#"{{ mode: "peer", scouting: {{ multicast: {{ enabled: false }} }}, listen: {{ endpoints: ["tcp/{net}.1:7447"] }} }}"#),
    )
    .unwrap();
    std::fs::write(
        &cfg_b,
        format!(
            r#"{{ mode: "peer", scouting: {{ multicast: {{ enabled: false }} }}, listen: {{ endpoints: ["tcp/{net}.2:0"] }},
               connect: {{ endpoints: ["tcp/{net}.1:7447"], timeout_ms: 10000, exit_on_failure: true }} }}"#
        ),
    )
    .unwrap();
    let exe = env!("CARGO_BIN_EXE_unrep");
    let out = dir.path().join("two-hosts");
    let run = Command::new("ip")
        .args(["netns", "exec", &hosts.a, exe, "run"])
        .arg(common::scenario("unrep-noise"))
        .arg("--out")
        .arg(&out)
        .args([
            "--run-id",
            "two-hosts",
            "--manual",
            "plant,disturbance",
            "--zenoh",
        ])
        .arg(&cfg_a)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(800));
    let nodes: Vec<_> = ["plant", "disturbance"]
        .iter()
        .map(|n| {
            Command::new("ip")
                .args([
                    "netns",
                    "exec",
                    &hosts.b,
                    exe,
                    "node",
                    n,
                    "--run-id",
                    "two-hosts",
                    "--zenoh",
                ])
                .arg(&cfg_b)
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let o = run.wait_with_output().unwrap();
    for n in nodes {
        let no = n.wait_with_output().unwrap();
        assert!(
            no.status.success(),
            "{}",
            String::from_utf8_lossy(&no.stderr)
        );
    }
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let s =
        unrep_msgs::config::load_scenario(&common::scenario("unrep-noise"), None, None).unwrap();
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        unrep::run_inproc(&s).unwrap().state_hash
    );
    assert!(unrep_recorder::is_complete(&out.join("run.mcap")));
}
