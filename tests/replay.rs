//! Issue 5: `unrep verify` and `unrep replay` on logs of real zenoh runs.

mod common;
use std::path::{Path, PathBuf};

/// A 60 s noisy run over zenoh; returns its run.mcap.
fn noisy_log(dir: &Path) -> PathBuf {
    let text =
        common::scenario_text("unrep-noise").replace("duration_s = 900.0", "duration_s = 60.0");
    let s = dir.join("noise60.toml");
    std::fs::write(&s, text).unwrap();
    let out = dir.join("run");
    let o = common::unrep(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "4",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    out.join("run.mcap")
}

#[test]
fn verify_finds_a_fresh_log_identical_and_an_altered_one_different() {
    let dir = tempfile::tempdir().unwrap();
    let log = noisy_log(dir.path());
    let o = common::unrep(&["verify", log.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    assert!(
        common::stdout(&o).starts_with("identical (4804 messages over 1201 steps)"),
        "{}",
        common::stdout(&o)
    );
    let bad = dir.path().join("altered.mcap");
    common::alter_rudder(&log, &bad, "/controller/command", 300, 1e-9);
    let o = common::unrep(&["verify", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let text = common::stdout(&o);
    assert!(
        text.contains("diverges at step 300 (t = 15.00 s)"),
        "{text}"
    );
    assert!(
        text.contains("/controller/command") && text.contains("rudder_cmd_deg"),
        "{text}"
    );
    // A file that is not a log is bad input.
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    assert_eq!(
        common::unrep(&["verify", junk.to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
}

use common::replay;

#[test]
fn replay_with_the_logging_controller_is_exact_and_another_one_differs() {
    let dir = tempfile::tempdir().unwrap();
    let log = noisy_log(dir.path());
    let same = replay(&log, "controller=conning-officer", &dir.path().join("same"));
    assert_eq!(same["identical"], true);
    assert_eq!(same["compared_messages"], 1201);
    for (f, d) in same["fields"].as_object().unwrap() {
        assert_eq!(d["max_abs_diff"], 0.0, "{f}");
        assert!(d["first_diff_step"].is_null(), "{f}");
    }
    let other = replay(&log, "controller=station-keeper", &dir.path().join("other"));
    assert_eq!(other["identical"], false);
    assert_eq!(other["live_controller"], "station-keeper");
    let rudder = &other["fields"]["rudder_cmd_deg"];
    let (max, rms) = (
        rudder["max_abs_diff"].as_f64().unwrap(),
        rudder["rms_diff"].as_f64().unwrap(),
    );
    assert!(
        max > 0.0 && max <= 70.0,
        "rudder difference {max} deg (stops are +-35)"
    );
    assert!(rms > 0.0 && rms <= max);
    assert!(rudder["first_diff_step"].as_u64().is_some());
    // The replayed nodes' messages in the new log are the logged ones, byte for byte.
    let a = unrep::replay::read_log(&log).unwrap();
    let b = unrep::replay::read_log(&dir.path().join("other/replay.mcap")).unwrap();
    for ((node, step), (_, bytes)) in &a.outputs {
        if node != "controller" {
            assert_eq!(&b.outputs[&(node.clone(), *step)].1, bytes, "{node} {step}");
        }
    }
    assert_eq!(b.scenario.scenario.controller, "station-keeper");
}

#[test]
fn any_node_can_run_live_and_replays_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let log = noisy_log(dir.path());
    for node in ["sensor", "plant"] {
        let r = replay(&log, node, &dir.path().join(node));
        assert_eq!(r["live_node"], node);
        assert_eq!(r["identical"], true, "{node}: {r}");
        assert_eq!(r["compared_messages"], 1201);
    }
    // Only the controller has variants.
    let o = common::unrep(&[
        "replay",
        log.to_str().unwrap(),
        "--live",
        "plant=station-keeper",
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
}
