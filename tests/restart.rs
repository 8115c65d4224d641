//! Issue 12 (respawn): kill -9 of any of the five processes of a run at a
//! random moment; the launcher restarts it, the node restores its last
//! snapshot and catches up from the other nodes' history (the recorder
//! continues its log), and the run ends with the state hash of the run
//! never disturbed (computed here in process), a log `unrep verify` finds
//! identical, and the restart in the summary.

mod common;
use std::hash::{BuildHasher, Hasher};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const TRIALS: usize = 10;

/// A random number in [0, 1) (std's randomly seeded hasher: no dependency).
fn uniform() -> f64 {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(0);
    (h.finish() >> 11) as f64 / (1u64 << 53) as f64
}

use common::node_pid;

fn start(out: &Path, run_id: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-30s"))
        .arg("--out")
        .arg(out)
        .args(["--run-id", run_id])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn reference_hash() -> String {
    let s = unrep_msgs::config::load_scenario(&common::scenario("unrep-30s"), None, None).unwrap();
    unrep::run_inproc(&s).unwrap().state_hash
}

/// One trial: a 30 s run at 6x real time (5 s of wall), `node` killed
/// with SIGKILL at a random moment 0 to 4.5 s after its process appears
/// (before the run has started, too).
fn trial(node: &str, i: usize, want: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run_id = format!("restart-{node}-{i}");
    let mut run = start(&out, &run_id, &["--realtime", "6"]);
    let deadline = Instant::now() + Duration::from_secs(60);
    let pid = loop {
        if let Some(p) = node_pid(&run_id, node) {
            break p;
        }
        if run.try_wait().unwrap().is_some() {
            let o = run.wait_with_output().unwrap();
            panic!(
                "{node} trial {i}: the run ended first: {}",
                common::stderr(&o)
            );
        }
        assert!(Instant::now() < deadline, "{node} never started");
        std::thread::sleep(Duration::from_millis(10));
    };
    let wait_s = 4.5 * uniform();
    std::thread::sleep(Duration::from_secs_f64(wait_s));
    let st = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = run.wait_with_output().unwrap();
    let ctx = format!("{node} trial {i}, killed {wait_s:.2} s in");
    assert!(o.status.success(), "{ctx}: {}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["state_hash"].as_str().unwrap(), want, "{ctx}");
    let restarts = v["restarts"]
        .as_array()
        .unwrap_or_else(|| panic!("{ctx}: {v}"));
    assert_eq!(restarts.len(), 1, "{ctx}: {v}");
    assert_eq!(restarts[0]["node"], node, "{ctx}");
    assert_eq!(restarts[0]["status"], "signal: 9 (SIGKILL)", "{ctx}");
    assert!(restarts[0]["wall_lost_s"].as_f64().is_some(), "{ctx}: {v}");
    // Every output of every step, exactly once, in one finished log.
    let verify = common::unrep(&["verify", out.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&verify).starts_with("identical (2404 messages over 601 steps)"),
        "{ctx}: {}",
        common::stdout(&verify)
    );
    assert!(unrep_recorder::is_complete(&out.join("run.mcap")), "{ctx}");
    assert!(!out.join("run.1.mcap").exists(), "{ctx}: parts merged");
    assert!(
        out.join(format!("logs/{node}.restart-1.log")).exists(),
        "{ctx}"
    );
    if node == "recorder" {
        // The merged log, read by Python's mcap: every output once.
        let r = common::mcap_report(&out.join("run.mcap"));
        for t in common::NODE_TOPICS {
            assert_eq!(r["counts"][t], 601, "{ctx}: {t}: {r}");
        }
    }
}

/// The trials of `node`, three runs at a time (paced runs mostly wait).
fn trials(node: &str) {
    let want = reference_hash();
    let ids: Vec<usize> = (0..TRIALS).collect();
    for chunk in ids.chunks(3) {
        std::thread::scope(|sc| {
            for &i in chunk {
                let want = &want;
                sc.spawn(move || trial(node, i, want));
            }
        });
    }
}

#[test]
fn kill_9_of_the_plant_is_survived() {
    trials("plant");
}

#[test]
fn kill_9_of_the_disturbance_is_survived() {
    trials("disturbance");
}

#[test]
fn kill_9_of_the_sensor_is_survived() {
    trials("sensor");
}

#[test]
fn kill_9_of_the_controller_is_survived() {
    trials("controller");
}

#[test]
fn kill_9_of_the_recorder_is_survived_and_its_log_continued() {
    trials("recorder");
}

/// The CI failure of issue 23's first stop: a controller killed early and
/// restarted on a loaded machine came up after the paced run had granted
/// its every step. Grants are puts, so the new process never saw one and
/// the run stalled. Here the new process is frozen (SIGSTOP) before it
/// joins, past the run's last grant but within the step timeout (so that a
/// freeze that came late, after it joined, is no stall either), then let
/// go: the launcher says its latest grant again and the run ends with the
/// hash of the run never disturbed.
#[test]
fn a_node_restarted_after_every_step_was_granted_catches_up() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run_id = "restart-late-grant";
    // 30 s at 6x: every step is granted 5 s after the start.
    let run = start(&out, run_id, &["--realtime", "6"]);
    let deadline = Instant::now() + Duration::from_secs(60);
    let find = |not: Option<i32>| loop {
        if let Some(p) = node_pid(run_id, "controller").filter(|p| Some(*p) != not) {
            break p;
        }
        assert!(Instant::now() < deadline, "no controller process");
        std::thread::sleep(Duration::from_millis(1));
    };
    let old = find(None);
    std::thread::sleep(Duration::from_millis(3500));
    let signal = |sig: &str, pid: i32| {
        let st = Command::new("kill").args([sig, &pid.to_string()]).status();
        assert!(st.unwrap().success());
    };
    signal("-KILL", old);
    let new = find(Some(old));
    signal("-STOP", new);
    std::thread::sleep(Duration::from_millis(3500));
    signal("-CONT", new);
    let o = run.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["state_hash"].as_str().unwrap(), reference_hash());
    assert_eq!(v["restarts"][0]["node"], "controller", "{v}");
}

#[test]
fn a_node_that_crashes_at_the_same_step_every_time_fails_after_its_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-30s"))
        .arg("--out")
        .arg(&out)
        .env("UNREP_CRASH_AT", "controller@300")
        .output()
        .unwrap();
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    // Three restarts, each back to step 300, from the latest checkpoint
    // (every 200 steps) that the recorder's log holds on disk by then, as
    // its heartbeat told the launcher (docs/protocol.md, "Restarts"): the
    // one at step 200, or at 0 when the log's last flush (every 2 s
    // simulated) had not been heard of yet. Never one the log lacks.
    let froms: Vec<&str> = err
        .split("restarting it, from its snapshot at step ")
        .skip(1)
        .map(|r| r.split(' ').next().unwrap_or_default())
        .collect();
    assert_eq!(froms.len(), 3, "{err}");
    assert!(froms.iter().all(|s| *s == "0" || *s == "200"), "{err}");
    assert!(err.contains("(restart 3 of 3)"), "{err}");
    assert!(err.contains("node `controller`"), "{err}");
    assert!(err.contains("after 3 restarts"), "{err}");
    // The controller dies before its step 300. The run's completion, which
    // the message names, is behind it by what the launcher had not yet
    // received: the dead process's last batch (at most 20 ms of outputs,
    // and 256 of them) is gone with it. It is past the snapshot at step 200.
    let failure = err.lines().last().unwrap_or_default();
    let step: u64 = failure
        .split("(step ")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no step in: {err}"));
    assert!((200..300).contains(&step), "{err}");
    assert!(
        failure.contains("left the run") || failure.contains("exited"),
        "{err}"
    );
    for k in 1..=3 {
        assert!(out
            .join(format!("logs/controller.restart-{k}.log"))
            .exists());
    }
    assert!(!out.join("logs/controller.restart-4.log").exists());
    // [restart] max_restarts = 0 in the scenario: fail-fast, as --no-restart.
    let text = common::scenario_text("unrep-30s") + "\n[restart]\nmax_restarts = 0\n";
    let s = dir.path().join("no-restart.toml");
    std::fs::write(&s, text).unwrap();
    let out2 = dir.path().join("run2");
    let o = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(&s)
        .arg("--out")
        .arg(&out2)
        .env("UNREP_CRASH_AT", "controller@300")
        .output()
        .unwrap();
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("restarting"), "{err}");
    // Which the launcher hears first, the child's exit status or the loss
    // of its liveliness token, depends on the machine's load: either
    // message names the node and its death.
    assert!(
        err.contains("node `controller` exited (signal: 6 (SIGABRT))")
            || err.contains("node `controller` left the run (its process died)"),
        "{err}"
    );
}
