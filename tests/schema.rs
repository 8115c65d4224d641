//! Issue 29: the channel schema of every run a list of ships, against logs
//! of the schema before it (tests/fixtures/schema-v1, written by the build
//! of commit b1a446b; its README says how).
//!
//! - a thesis-1996 two-ship run logs what that build logged, channel by
//!   channel and byte for byte, as the Python mcap reader reads both;
//! - the old logs verify identical, replay with a node live, play to a
//!   viewer, and hold every topic the shipped Foxglove layouts name.

mod common;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn fixture(name: &str) -> PathBuf {
    common::root().join("tests/fixtures/schema-v1").join(name)
}

/// Per channel: message count and the SHA-256 of every message's
/// sequence, log time and data, in file order (the fixture's recipe).
const DIGEST: &str = r#"
import hashlib, json, sys
from mcap.reader import make_reader
out = {}
with open(sys.argv[1], "rb") as f:
    for schema, ch, m in make_reader(f).iter_messages(log_time_order=False):
        d = out.setdefault(ch.topic, {"n": 0, "h": hashlib.sha256(), "schema": schema.name})
        d["n"] += 1
        d["h"].update(m.sequence.to_bytes(4, "little") + m.log_time.to_bytes(8, "little") + m.data)
print(json.dumps({k: {"n": v["n"], "sha256": v["h"].hexdigest(), "schema": v["schema"]} for k, v in out.items()}))
"#;

#[test]
fn a_thesis_1996_run_logs_what_the_previous_schema_logged_channel_by_channel() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("full");
    common::run_ok("unrep-full", &out);
    let py = common::python_with(&["mcap"]);
    let o = Command::new(py)
        .args(["-c", DIGEST])
        .arg(out.join("run.mcap"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let mut now: Value = serde_json::from_slice(&o.stdout).unwrap();
    now.as_object_mut().unwrap().remove("/lockstep/control");
    let then: Value = serde_json::from_slice(
        &std::fs::read(fixture("unrep-full-thesis-1996.digests.json")).unwrap(),
    )
    .unwrap();
    let (a, b) = (then.as_object().unwrap(), now.as_object().unwrap());
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (topic, d) in a {
        assert_eq!(&b[topic], d, "{topic}");
    }
    // Every node's outputs, snapshots, both fixes, the scene: 14 channels.
    assert_eq!(a.len(), 14, "{a:?}");
}

/// The topics of a log that have messages.
fn topics(log: &std::path::Path) -> BTreeSet<String> {
    let buf = std::fs::read(log).unwrap();
    mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap().channel.topic.clone())
        .collect()
}

#[test]
fn logs_of_the_previous_schema_verify_replay_play_and_fit_the_layouts() {
    let dir = tempfile::tempdir().unwrap();
    let o = common::unrep(&["verify", fixture("two-ship-30s.mcap").to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(
        common::stdout(&o).trim(),
        "identical (2404 messages over 601 steps)"
    );
    // The old group log is read as it was written; its re-run differs
    // where the model changed since (issue 30: the lifeguard measures from
    // its station on the oiler's track, not from a point pivoting with the
    // oiler): first at its sensor's step 2, in the 11th digit, the ships
    // still on a straight course. Every message before it is the same.
    let o = common::unrep(&["verify", fixture("group-10s.mcap").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let text = common::stdout(&o);
    assert!(
        text.starts_with("diverges at step 2 (t = 0.10 s): topic /lifeguard/sensor/measurement"),
        "{text}"
    );
    // Replay: the old two-ship log with its controller live, the old
    // group's with one receiver's: the same node gives the logged outputs.
    for (log, live, out) in [
        ("two-ship-30s.mcap", "controller=conning-officer", "r2"),
        ("group-10s.mcap", "port.controller", "rg"),
    ] {
        let r = common::replay(&fixture(log), live, &dir.path().join(out));
        assert_eq!(r["identical"], true, "{log}: {r}");
        assert!(r["compared_messages"].as_u64().unwrap() >= 201, "{r}");
    }
    // Play: the old log streams to a viewer (every channel, 30 s at 100 x).
    let port = unrep::bus::free_port().unwrap();
    let play = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("play")
        .arg(fixture("two-ship-30s.mcap"))
        .args([
            "--live",
            &format!("127.0.0.1:{port}"),
            "--rate",
            "100",
            "--wait",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let py = common::python_with(&["websockets"]);
    let seen = dir.path().join("seen.json");
    let c = Command::new(py)
        .arg(common::root().join("tests/foxglove_client.py"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .arg(&seen)
        .output()
        .unwrap();
    assert!(c.status.success(), "client: {}", common::stderr(&c));
    let p = play.wait_with_output().unwrap();
    assert!(p.status.success(), "play: {}", common::stderr(&p));
    let seen: Value = serde_json::from_slice(&std::fs::read(&seen).unwrap()).unwrap();
    let text = seen.to_string();
    assert!(
        text.contains("/plant/state") && text.contains("/scene/ships"),
        "{text:.300}"
    );
    // The shipped layouts name only topics the old logs have.
    for (log, layout) in [
        ("two-ship-30s.mcap", "unrep-layout.json"),
        ("group-10s.mcap", "unrep-group-layout.json"),
    ] {
        let have = topics(&fixture(log));
        let l: Value = serde_json::from_slice(
            &std::fs::read(common::root().join("docs/foxglove").join(layout)).unwrap(),
        )
        .unwrap();
        let mut named = BTreeSet::new();
        common::collect_topics(&l["configById"], &mut named);
        assert!(named.len() >= 4, "{layout}: {named:?}");
        for t in &named {
            assert!(have.contains(t), "{layout} names {t}, which {log} lacks");
        }
    }
}
