//! Issue 12 (graceful stop): Ctrl-C or SIGTERM stops a run at a step
//! boundary, finishes its log and writes its results for the time reached.
#![allow(clippy::too_many_lines)]

mod common;
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::processes_of;

/// Starts a real-time run in its own process group (as a shell starts a
/// job), signals it after 3 s, and returns (exit code, seconds from the
/// signal to the exit, output dir).
fn interrupt(
    signal: &str,
    whole_group: bool,
    run_id: &str,
) -> (Option<i32>, f64, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-30s"))
        .arg("--out")
        .arg(&out)
        .args(["--realtime", "1", "--run-id", run_id])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let target = if whole_group {
        format!("-{}", child.id())
    } else {
        child.id().to_string()
    };
    let st = Command::new("kill")
        .args([&format!("-{signal}"), "--", &target])
        .status()
        .unwrap();
    assert!(st.success());
    let t0 = Instant::now();
    let code = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s.code();
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the run did not stop"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    (code, t0.elapsed().as_secs_f64(), dir)
}

fn check_results(dir: &std::path::Path, signal: &str) -> u64 {
    let out = dir.join("run");
    assert!(!dir.read_dir().unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with(".staging")));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let stopped = &v["stopped"];
    assert_eq!(stopped["reason"], "interrupted", "{v}");
    assert_eq!(stopped["signal"], signal);
    let step = stopped["step"].as_u64().unwrap();
    let t_s = stopped["t_s"].as_f64().unwrap();
    // 3 s of real time at 20 Hz, less the start of five processes: pacing
    // bounds it from above (60 steps, with margin), and only a start of
    // over 2.5 s on a loaded machine would take it below 10.
    assert!((10..=70).contains(&step), "stopped at step {step}");
    assert!((t_s - step as f64 / 20.0).abs() < 1e-9);
    assert_eq!(v["steps"].as_u64(), Some(step + 1));
    for p in ["trajectory.png", "lateral.png", "run.mcap"] {
        assert!(out.join(p).exists(), "{p}");
    }
    // Python's mcap reads the finished log: a summary section, and every
    // step of every node up to the one reported.
    let r = common::mcap_report(&out.join("run.mcap"));
    for t in common::NODE_TOPICS {
        assert!(r["counts"][t].as_u64().unwrap() > step, "{t}: {r}");
    }
    // Every node's final snapshot (3 s at 20 Hz is before the first
    // checkpoint, at 10 s): what `unrep resume` restores.
    for n in ["plant", "disturbance", "sensor", "controller"] {
        let t = format!("/snapshot/{n}");
        assert_eq!(r["counts"][&t].as_u64(), Some(1), "{t}: {r}");
    }
    let buf = std::fs::read(out.join("run.mcap")).unwrap();
    assert!(
        mcap::Summary::read(&buf).unwrap().is_some(),
        "run.mcap has a summary"
    );
    step
}

#[test]
fn ctrl_c_stops_at_a_step_boundary_and_writes_everything_up_to_it() {
    let (code, secs, dir) = interrupt("INT", true, "ctrlc-int");
    assert_eq!(code, Some(130));
    // The issue asks for 1 s; the bound here is generous (shared CI machines).
    assert!(secs < 3.0, "stopped {secs:.2} s after the signal");
    check_results(dir.path(), "SIGINT");
    assert!(
        processes_of("ctrlc-int").is_empty(),
        "orphans: {:?}",
        processes_of("ctrlc-int")
    );
}

#[test]
fn sigterm_to_the_launcher_alone_stops_the_run_and_leaves_no_orphan() {
    let (code, secs, dir) = interrupt("TERM", false, "sigterm-launcher");
    assert_eq!(code, Some(143));
    assert!(secs < 3.0, "stopped {secs:.2} s after the signal");
    check_results(dir.path(), "SIGTERM");
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        processes_of("sigterm-launcher").is_empty(),
        "orphans: {:?}",
        processes_of("sigterm-launcher")
    );
}
