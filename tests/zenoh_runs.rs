//! Issue 3: every node its own process over zenoh. Each test spawns real
//! `unrep run` processes (which spawn the node processes) on loopback.

// Each test reads as one scenario from start to end (the workspace's
// 80-line limit is for the product's code).
#![allow(clippy::too_many_lines)]

mod common;
use std::path::{Path, PathBuf};
use std::process::Command;
use unrep_msgs::{config::load_scenario, Profile};

fn run_zenoh(scenario: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "unrep run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn inproc_hash(name: &str, p: Profile, seed: Option<u64>) -> String {
    let s = load_scenario(&common::scenario(name), Some(p), seed).unwrap();
    unrep::run_inproc(&s).unwrap().state_hash
}

#[test]
fn zenoh_and_inproc_give_the_same_hash_for_every_scenario_and_profile() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["unrep-calm", "unrep-noise", "unrep-full"] {
        for (p, pn) in [
            (Profile::Thesis1996, "thesis-1996"),
            (Profile::Corrected, "corrected"),
        ] {
            let out = dir.path().join(format!("{name}-{pn}"));
            let v = run_zenoh(&common::scenario(name), &out, &["--profile", pn]);
            assert_eq!(v["transport"], "zenoh");
            assert_eq!(
                v["state_hash"].as_str().unwrap(),
                inproc_hash(name, p, None),
                "{name} {pn}"
            );
            let procs = v["processes"].as_array().unwrap();
            let mut pids: Vec<u64> = procs.iter().map(|p| p["pid"].as_u64().unwrap()).collect();
            pids.sort();
            pids.dedup();
            assert!(pids.len() >= 5, "{name} {pn}: {} distinct pids", pids.len());
            for p in procs {
                assert!(p["host"].as_str().is_some_and(|h| !h.is_empty()));
            }
            let nodes: Vec<&str> = procs.iter().map(|p| p["node"].as_str().unwrap()).collect();
            for n in ["plant", "disturbance", "sensor", "controller", "recorder"] {
                assert!(nodes.contains(&n), "{n} missing from processes");
            }
        }
    }
}

/// Messages of a topic in a log, decoded.
fn topic<T: serde::de::DeserializeOwned>(buf: &[u8], name: &str) -> Vec<(u64, T)> {
    mcap::MessageStream::new(buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == name)
        .map(|m| (m.log_time, serde_json::from_slice(&m.data).unwrap()))
        .collect()
}

#[test]
fn the_log_reads_back_in_rust_and_python_and_rebuilds_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("full");
    run_zenoh(
        &common::scenario("unrep-full"),
        &out,
        &["--profile", "corrected", "--seed", "3"],
    );
    let path = out.join("run.mcap");
    let buf = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&buf)
        .unwrap()
        .expect("a finished file has a summary");
    // One message per topic per node period (every period is 1 here): 18001 steps.
    let steps = 18_001u64;
    let mut counts = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        *counts.entry(m.channel.topic.clone()).or_insert(0u64) += 1;
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let _: serde_json::Value = serde_json::from_slice(&m.data).expect("message is JSON");
        let _: serde_json::Value = serde_json::from_slice(&schema.data).expect("schema is JSON");
    }
    for t in [
        "/plant/state",
        "/disturbance/forces",
        "/sensor/measurement",
        "/controller/command",
        "/receiver/fix",
        "/supply/fix",
    ] {
        assert_eq!(counts.get(t).copied(), Some(steps), "{t}");
    }
    assert!(
        counts["/lockstep/control"] >= 7,
        "start, 6 joins, stop, recorded"
    );
    assert_eq!(
        summary.stats.unwrap().message_count,
        counts.values().sum::<u64>()
    );
    // Metadata: the resolved scenario, profile, seed, hull text, version.
    let meta: Vec<mcap::records::Metadata> = mcap::read::LinearReader::new(&buf)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) => Some(m),
            _ => None,
        })
        .collect();
    let m = &meta
        .iter()
        .find(|m| m.name == "unrep.run")
        .unwrap()
        .metadata;
    assert_eq!(m["profile"], "corrected");
    assert_eq!(m["seed"], "3");
    assert!(m["hull_text"].contains("RDS-2010"));
    assert_eq!(m["program_version"], env!("CARGO_PKG_VERSION"));
    let resolved: unrep_msgs::ResolvedScenario =
        serde_json::from_str(&m["resolved_scenario"]).unwrap();
    // The trajectory rebuilt from the log equals the in-process run's, bit for bit.
    let mut r = unrep::runner::InProcess::new(&resolved).unwrap();
    let mut expect = vec![];
    r.run(steps, |o| expect.push(o[1].plant)).unwrap();
    let logged: Vec<(u64, unrep_msgs::ShipState)> = topic(&buf, "/plant/state");
    assert_eq!(logged.len(), expect.len());
    for ((log_time, got), want) in logged.iter().zip(&expect) {
        assert_eq!(got, want);
        assert_eq!(
            *log_time, want.time.t_ns as u64,
            "log_time is simulated time"
        );
    }
    // Foxglove's map: LocationFix fixes start at the origin's latitude.
    let fixes: Vec<(u64, serde_json::Value)> = topic(&buf, "/supply/fix");
    assert!(
        (fixes[0].1["latitude"].as_f64().unwrap()
            - unrep_msgs::config::GeoConfig::default().origin_lat_deg)
            .abs()
            < 1e-12
    );
    // The Python mcap package reads the same file.
    let py = common::python_with(&["mcap"]);
    let o = Command::new(py)
        .arg(common::root().join("tests/read_mcap.py"))
        .arg(&path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["counts"]["/plant/state"], steps);
    assert_eq!(v["counts"]["/controller/command"], steps);
    assert_eq!(v["schemas"]["/plant/state"][1], "jsonschema");
    assert_eq!(v["schemas"]["/plant/state"][3], "object");
    assert_eq!(v["schemas"]["/receiver/fix"][0], "foxglove.LocationFix");
    assert!(v["metadata"]["unrep.run"]
        .as_array()
        .unwrap()
        .iter()
        .any(|k| k == "hull_text"));
    assert_eq!(v["log_time_is_sim_time"], true);
    let last = &v["plant_last"];
    let want = expect.last().unwrap();
    assert_eq!(
        last[2].as_f64().unwrap().to_bits(),
        want.x_north_ft.to_bits()
    );
}

#[test]
fn two_runs_at_once_match_each_alone() {
    let dir = tempfile::tempdir().unwrap();
    let spawn = |seed: &str, id: &str| {
        Command::new(env!("CARGO_BIN_EXE_unrep"))
            .arg("run")
            .arg(common::scenario("unrep-noise"))
            .arg("--out")
            .arg(dir.path().join(id))
            .args(["--seed", seed, "--run-id", id])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let a = spawn("1", "together-a");
    let b = spawn("2", "together-b");
    for c in [a, b] {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for (id, seed) in [("together-a", 1), ("together-b", 2)] {
        let v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(id).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(v["run_id"], id);
        assert_eq!(
            v["state_hash"].as_str().unwrap(),
            inproc_hash("unrep-noise", Profile::Thesis1996, Some(seed))
        );
    }
}

#[test]
fn garbage_on_the_run_keys_is_ignored() {
    // The launcher listens on a known port so this test can join the run and publish.
    let dir = tempfile::tempdir().unwrap();
    let port = unrep::bus::free_port().unwrap();
    let cfg_path: PathBuf = dir.path().join("launcher.json5");
    std::fs::write(&cfg_path, unrep::bus::embedded_config(port).to_string()).unwrap();
    let out = dir.path().join("g");
    let child = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-noise"))
        .arg("--out")
        .arg(&out)
        .args(["--run-id", "garbage", "--zenoh"])
        .arg(&cfg_path)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let vandal = std::thread::spawn(move || {
        use zenoh::Wait;
        std::thread::sleep(std::time::Duration::from_secs(2));
        let cfg = unrep::bus::child_config(&unrep::bus::embedded_config(port));
        let s = unrep::bus::open(&cfg).unwrap();
        let payloads: [&[u8]; 6] = [
            b"\x00\xff\xfe garbage",
            b"{not json",
            br#"{"time":{"step":5,"t_ns":250000000}}"#,
            br#"{"rudder_cmd_deg":"port","torque_cmd_lbf_ft":1}"#,
            br#"{"time":{"step":999999999,"t_ns":1},"x_north_ft":0,"y_east_ft":0,"heading_rad":0,"surge_fps":0,"sway_fps":0,"yaw_rate_rad_s":0,"rudder_deg":0,"shaft_rps":0}"#,
            b"[]",
        ];
        for i in 0..40 {
            for node in ["plant", "disturbance", "sensor", "controller"] {
                let p = payloads[(i + node.len()) % payloads.len()];
                s.put(format!("unrep/garbage/out/{node}"), p.to_vec())
                    .wait()
                    .unwrap();
            }
            for k in ["ctl/start", "ctl/stop", "ctl/failed/plant"] {
                s.put(
                    format!("unrep/garbage/{k}"),
                    payloads[i % payloads.len()].to_vec(),
                )
                .wait()
                .unwrap();
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        s.close().wait().unwrap();
    });
    let o = child.wait_with_output().unwrap();
    vandal.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    // The run either completes with the undisturbed result or fails with a clear message; never a panic.
    for log in std::fs::read_dir(out.join("logs")).unwrap() {
        let text = std::fs::read_to_string(log.unwrap().path()).unwrap();
        assert!(!text.contains("panicked"), "{text}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(o.status.success(), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        inproc_hash("unrep-noise", Profile::Thesis1996, None)
    );
    let logs: String = ["plant", "controller", "recorder"]
        .iter()
        .map(|n| std::fs::read_to_string(out.join("logs").join(format!("{n}.log"))).unwrap())
        .collect();
    assert!(
        logs.contains("ignored a sample"),
        "the refusals are logged: {logs}"
    );
}

#[test]
fn client_mode_through_a_router_gives_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let port = unrep::bus::free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let root = common::root();
    let _router = common::KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_unrep"))
            .args(["router", "--config"])
            .arg(root.join("config/zenoh/router.json5"))
            .args(["--listen", &endpoint])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(std::time::Duration::from_millis(500));
    // The shipped client config, pointed at this router as README says.
    let v = run_zenoh(
        &common::scenario("unrep-calm"),
        &dir.path().join("c"),
        &[
            "--zenoh",
            root.join("config/zenoh/client.json5").to_str().unwrap(),
            "--connect",
            &endpoint,
        ],
    );
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        inproc_hash("unrep-calm", Profile::Thesis1996, None)
    );
}

#[test]
fn a_node_started_by_hand_joins_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, out) = common::run_with_hand_started(
        dir.path(),
        &common::scenario("unrep-noise"),
        "by-hand",
        &[("controller", &[])],
    );
    assert_eq!(
        common::summary_hash(&out),
        inproc_hash("unrep-noise", Profile::Thesis1996, None)
    );
}

/// Issue 6: lost samples are asked for again, not skipped. The plant and
/// the sensor leave some outputs unpublished (fault injection); every
/// consumer and the recorder must fetch them from the producer's history.
#[test]
fn outputs_lost_on_the_way_are_asked_for_again() {
    let dir = tempfile::tempdir().unwrap();
    let (err, node_err, out) = common::run_with_hand_started(
        dir.path(),
        &common::scenario("unrep-noise"),
        "lossy",
        &[
            ("plant", &["--drop-steps", "0,7,3000"]),
            ("sensor", &["--drop-steps", "100,101,17999,18000"]),
        ],
    );
    assert_eq!(
        common::summary_hash(&out),
        inproc_hash("unrep-noise", Profile::Thesis1996, None)
    );
    assert_eq!(node_err.matches("not published").count(), 7, "{node_err}");
    // The launcher and the recorder asked too (the consumers of the plant
    // and the sensor, in their own logs).
    let log = |n: &str| std::fs::read_to_string(out.join(format!("logs/{n}.log"))).unwrap();
    let launcher = log("launcher");
    assert!(launcher.contains("arrived on asking again"), "{launcher}");
    assert!(
        !err.contains("arrived on asking again"),
        "info stays off the terminal: {err}"
    );
    // An ask is for one step (`out/plant step 0 arrived ...`) or, where
    // several in a row are missing, for their range (`out/sensor steps
    // 17999..=18000 arrived ...`: the recorder asks ranges).
    let answered = |line: &str, key: &str, step: u64| {
        let Some(rest) = line.split(&format!("{key} step")).nth(1) else {
            return false;
        };
        let Some(what) = rest.split(" arrived on asking again").next() else {
            return false;
        };
        let what = what.trim_start_matches('s').trim();
        match what.split_once("..=") {
            Some((a, b)) => {
                a.parse::<u64>().is_ok_and(|a| a <= step)
                    && b.parse::<u64>().is_ok_and(|b| step <= b)
            }
            None => what.parse::<u64>() == Ok(step),
        }
    };
    for (who, key, step) in [
        ("recorder", "out/plant", 0),
        ("recorder", "out/sensor", 18000),
        ("controller", "out/sensor", 100),
        ("disturbance", "out/plant", 3000),
    ] {
        let text = log(who);
        assert!(
            text.lines()
                .any(|l| l.contains(&format!("node={who} ")) && answered(l, key, step)),
            "{who} {key} {step}: {text}"
        );
    }
    // The log holds every output exactly once.
    let o = common::unrep(&["verify", out.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&o).starts_with("identical (72004 messages"),
        "{}",
        common::stdout(&o)
    );
}

#[test]
fn multi_rate_periods_give_the_same_run_over_zenoh() {
    // Sensor every 2 base steps, disturbance every 4, controller every 10 (2 Hz).
    let dir = tempfile::tempdir().unwrap();
    let text = common::scenario_text("unrep-full")
        .replace("duration_s = 900.0", "duration_s = 120.0")
        + "\n[periods]\nplant = 1\ndisturbance = 4\nsensor = 2\ncontroller = 10\n";
    let s = dir.path().join("multirate.toml");
    std::fs::write(&s, &text).unwrap();
    let out = dir.path().join("mr");
    let v = run_zenoh(&s, &out, &[]);
    let r = load_scenario(&s, None, None).unwrap();
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        unrep::run_inproc(&r).unwrap().state_hash
    );
    // One message per topic per node period in the log.
    let buf = std::fs::read(out.join("run.mcap")).unwrap();
    let count = |t: &str| {
        mcap::MessageStream::new(&buf)
            .unwrap()
            .filter(|m| m.as_ref().unwrap().channel.topic == t)
            .count()
    };
    assert_eq!(count("/plant/state"), 2401);
    assert_eq!(count("/disturbance/forces"), 601);
    assert_eq!(count("/sensor/measurement"), 1201);
    assert_eq!(count("/controller/command"), 241);
    // The slower loop still holds the run together: the same verdict from verify.
    let o = common::unrep(&["verify", out.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&o).starts_with("identical"),
        "{}",
        common::stdout(&o)
    );
}
