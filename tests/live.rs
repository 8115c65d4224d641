//! Issue 15: a run watched live in Foxglove, a log played back to it, and
//! the 3D scene and layout that open offline. The viewer is a plain Python
//! `websockets` client speaking the Foxglove WebSocket protocol
//! (tests/foxglove_client.py), the log is read with the mcap crate, and the
//! scene's JSON is checked against Foxglove's own published JSON schemas
//! (npm `@foxglove/schemas`) by Python's `jsonschema`.
#![allow(clippy::too_many_lines)]

mod common;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Every message of a log: (topic, log time) -> payloads; and channel -> (schema name, schema).
type Log = (
    BTreeMap<(String, u64), Vec<String>>,
    BTreeMap<String, (String, String)>,
);

fn read_log(path: &Path) -> Log {
    let buf = std::fs::read(path).unwrap();
    let mut msgs: BTreeMap<(String, u64), Vec<String>> = BTreeMap::new();
    let mut chans = BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let s = m.channel.schema.as_ref().unwrap();
        chans.insert(
            m.channel.topic.clone(),
            (s.name.clone(), String::from_utf8(s.data.to_vec()).unwrap()),
        );
        msgs.entry((m.channel.topic.clone(), m.log_time))
            .or_default()
            .push(String::from_utf8(m.data.to_vec()).unwrap());
    }
    (msgs, chans)
}

fn client(url: &str, out: &Path, extra: &[&str]) -> std::process::Child {
    let py = common::python_with(&["websockets"]);
    Command::new(py)
        .arg(common::root().join("tests/foxglove_client.py"))
        .arg(url)
        .arg(out)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// What the client saw, checked against the log: every channel advertised
/// with the log's schema, every message received equal to the log's at the
/// same simulated time, time frames monotonic. Returns messages per topic.
fn check_against_log(seen: &Value, log: &Log) -> BTreeMap<String, usize> {
    let (msgs, chans) = log;
    assert_eq!(seen["server_info"]["capabilities"][0], "time");
    let advertised: BTreeMap<String, (String, String)> = seen["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            assert_eq!(c["encoding"], "json");
            assert_eq!(c["schemaEncoding"], "jsonschema");
            (
                c["topic"].as_str().unwrap().to_string(),
                (
                    c["schemaName"].as_str().unwrap().to_string(),
                    c["schema"].as_str().unwrap().to_string(),
                ),
            )
        })
        .collect();
    for (topic, schema) in chans {
        assert_eq!(advertised.get(topic), Some(schema), "channel {topic}");
    }
    let mut per_topic = BTreeMap::new();
    for m in seen["messages"].as_array().unwrap() {
        let topic = m[0].as_str().unwrap().to_string();
        let t = m[1].as_u64().unwrap();
        let payload = m[2].as_str().unwrap();
        let logged = msgs
            .get(&(topic.clone(), t))
            .unwrap_or_else(|| panic!("{topic} at {t} ns is not in run.mcap"));
        assert!(
            logged.iter().any(|l| l == payload),
            "{topic} at {t} ns differs from run.mcap"
        );
        *per_topic.entry(topic).or_insert(0) += 1;
    }
    let times: Vec<u64> = seen["times"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    assert!(times.len() > 10, "{} time frames", times.len());
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "time goes back");
    per_topic
}

fn run_live(scenario: &str, out: &Path, port: u16, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario(scenario))
        .arg("--out")
        .arg(out)
        .arg("--live")
        .arg(format!("127.0.0.1:{port}"))
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_viewer_sees_the_live_run_as_run_mcap_has_it() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let out = dir.path().join("run");
    // The viewer first (it retries until the server is up): Python and its
    // packages may take seconds to prepare on a fresh clone, and a viewer
    // that joins late sees only the end of the run.
    let seen_path = dir.path().join("seen.json");
    let c = client(&format!("ws://127.0.0.1:{port}"), &seen_path, &[]);
    let run = run_live("unrep-30s", &out, port, &["--realtime", "5"]);
    let c = c.wait_with_output().unwrap();
    assert!(c.status.success(), "client: {}", common::stderr(&c));
    let r = run.wait_with_output().unwrap();
    assert!(r.status.success(), "run: {}", common::stderr(&r));
    // The short report names the live address.
    assert!(
        common::stdout(&r).contains(&format!("ws://127.0.0.1:{port}")),
        "{}",
        common::stdout(&r)
    );
    let seen: Value = serde_json::from_slice(&std::fs::read(&seen_path).unwrap()).unwrap();
    let log = read_log(&out.join("run.mcap"));
    let per_topic = check_against_log(&seen, &log);
    // 30 s at 5 x real time = 6 s of wall; at 100 Hz of plant state the
    // channel is thinned to 30 Hz: at most about 180 each. The viewer is
    // connected before the run starts; ask for 2 s of stream all the same
    // (a loaded machine may delay its first subscription).
    for t in [
        "/plant/state",
        "/controller/command",
        "/tf",
        "/receiver/fix",
    ] {
        assert!(
            per_topic.get(t).copied().unwrap_or(0) > 60,
            "{t}: {per_topic:?}"
        );
    }
    for t in ["/scene/ships", "/scene/separation", "/station"] {
        assert!(
            per_topic.get(t).copied().unwrap_or(0) > 3,
            "{t}: {per_topic:?}"
        );
    }
    // Log times are simulated times: within the 30 s run, not wall clock.
    let max_t = seen["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m[1].as_u64().unwrap())
        .max()
        .unwrap();
    assert!(max_t <= 30_000_000_000 && max_t > 20_000_000_000, "{max_t}");
}

/// A zenoh run of unrep-30s in a fresh directory: (the directory, its run output).
fn run_30s() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    common::run_ok("unrep-30s", &out);
    (dir, out)
}

#[test]
fn play_streams_a_log_to_a_viewer_at_its_rate() {
    let (dir, out) = run_30s();
    let log_path = out.join("run.mcap");
    let port = free_port();
    let t0 = std::time::Instant::now();
    let play = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("play")
        .arg(&log_path)
        .args([
            "--live",
            &format!("127.0.0.1:{port}"),
            "--rate",
            "20",
            "--wait",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let seen_path = dir.path().join("seen.json");
    let c = client(&format!("ws://127.0.0.1:{port}"), &seen_path, &[]);
    let c = c.wait_with_output().unwrap();
    assert!(c.status.success(), "client: {}", common::stderr(&c));
    let p = play.wait_with_output().unwrap();
    assert!(p.status.success(), "play: {}", common::stderr(&p));
    // 30 s at 20 x real time takes at least 1.5 s of wall time (pacing).
    assert!(t0.elapsed().as_secs_f64() >= 1.5, "{:?}", t0.elapsed());
    let seen: Value = serde_json::from_slice(&std::fs::read(&seen_path).unwrap()).unwrap();
    let per_topic = check_against_log(&seen, &read_log(&log_path));
    // 20 Hz x 20 = 400 Hz thinned to 30 Hz for 1.5 s: about 45 plant states.
    let n = per_topic.get("/plant/state").copied().unwrap_or(0);
    assert!((30..=80).contains(&n), "{n} plant states: {per_topic:?}");
}

#[test]
fn a_viewer_that_never_reads_neither_stalls_nor_changes_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let inproc = dir.path().join("inproc");
    let o = common::unrep(&[
        "run",
        common::scenario("unrep-calm").to_str().unwrap(),
        "--inproc",
        "--out",
        inproc.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let port = free_port();
    let out = dir.path().join("run");
    // Connects, subscribes to everything, then reads nothing for longer than the run.
    let seen_path = dir.path().join("seen.json");
    let mut c = client(
        &format!("ws://127.0.0.1:{port}"),
        &seen_path,
        &["--stall", "300", "--timeout", "400"],
    );
    let run = run_live("unrep-calm", &out, port, &[]);
    let r = run.wait_with_output().unwrap();
    let _ = c.kill();
    let _ = c.wait();
    assert!(r.status.success(), "run: {}", common::stderr(&r));
    assert_eq!(
        common::summary_hash(&out),
        common::summary_hash(&inproc),
        "a stalled viewer changed the run"
    );
    // Nothing lost from the log: verify re-runs it and finds every message.
    let v = common::unrep(&["verify", out.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&v).starts_with("identical (72004 messages"),
        "{}",
        common::stdout(&v)
    );
}

/// Foxglove's published JSON schemas (npm @foxglove/schemas), as one JSON object.
fn foxglove_schemas(dir: &Path) -> PathBuf {
    let st = Command::new("npm")
        .args([
            "pack",
            "--silent",
            "@foxglove/schemas@2.1.0",
            "--pack-destination",
        ])
        .arg(dir)
        .stdout(Stdio::null())
        .status()
        .expect("npm runs (Node.js is needed for Foxglove's published schemas)");
    assert!(st.success(), "npm pack @foxglove/schemas");
    let st = Command::new("tar")
        .arg("xzf")
        .arg(dir.join("foxglove-schemas-2.1.0.tgz"))
        .arg("-C")
        .arg(dir)
        .status()
        .unwrap();
    assert!(st.success());
    let out = dir.join("schemas.json");
    let js = format!(
        "const s = require('{}/package/dist/jsonschema/index.js'); \
         const o = {{}}; for (const k of ['SceneUpdate', 'FrameTransform', 'LocationFix']) o['foxglove.' + k] = s[k]; \
         require('fs').writeFileSync('{}', JSON.stringify(o));",
        dir.display(),
        out.display()
    );
    let st = Command::new("node").args(["-e", &js]).status().unwrap();
    assert!(st.success(), "node reads the schemas");
    out
}

#[test]
fn scene_and_transforms_validate_against_foxglove_schemas_and_the_layout_names_real_topics() {
    let (dir, out) = run_30s();
    let schemas = foxglove_schemas(dir.path());
    let py = common::python_with(&["mcap", "jsonschema"]);
    let o = Command::new(py)
        .arg(common::root().join("tests/validate_foxglove.py"))
        .arg(&schemas)
        .arg(out.join("run.mcap"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let counts: Value = serde_json::from_slice(&o.stdout).unwrap();
    // 30 s: two transforms at 10 Hz; hulls every 2 s, separation every 0.5 s.
    assert_eq!(counts["/tf"], 2 * 301, "{counts}");
    assert_eq!(counts["/scene/ships"], 16, "{counts}");
    assert_eq!(counts["/scene/separation"], 61, "{counts}");
    assert_eq!(counts["/receiver/fix"], 601, "{counts}");

    // The layout: valid JSON naming only topics run.mcap has.
    let (_, chans) = read_log(&out.join("run.mcap"));
    let layout_path = common::root().join("docs/foxglove/unrep-layout.json");
    let layout: Value = serde_json::from_slice(&std::fs::read(&layout_path).unwrap())
        .expect("the layout is valid JSON");
    let mut named = BTreeSet::new();
    common::collect_topics(&layout["configById"], &mut named);
    assert!(named.len() >= 6, "{named:?}");
    for t in &named {
        assert!(
            chans.contains_key(t),
            "the layout names {t}, which run.mcap lacks"
        );
    }
    // Its panels: a 3D view following the receiving ship, plots, the map, raw messages.
    let ids: Vec<&String> = layout["configById"].as_object().unwrap().keys().collect();
    for kind in ["3D!", "Plot!", "map!", "RawMessages!"] {
        assert!(
            ids.iter().any(|i| i.starts_with(kind)),
            "no {kind} panel: {ids:?}"
        );
    }
}

#[test]
fn a_live_address_that_cannot_serve_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let sc = common::scenario("unrep-30s");
    let out = dir.path().join("run");
    let addr = format!("127.0.0.1:{port}");
    for (extra, says) in [
        (vec!["--live", addr.as_str()], "cannot listen there"),
        (
            vec!["--live", "127.0.0.1:8765", "--inproc"],
            "without --inproc",
        ),
        (vec!["--live", "localhost"], "not HOST:PORT"),
    ] {
        let mut args = vec!["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(extra.iter().copied());
        let o = common::unrep(&args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{extra:?}: {}",
            common::stderr(&o)
        );
        let err = common::stderr(&o);
        assert!(
            err.contains("--live") && err.contains(says),
            "{extra:?}: {err}"
        );
        assert!(!out.exists(), "nothing is written on bad input");
    }
}
