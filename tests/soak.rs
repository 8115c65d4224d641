//! Issue 29's survival acceptance: a kill soak of a replenishment group.
//! 20 runs of unrep-group (cut to 60 s) over zenoh, one at a time, each
//! with one or two SIGKILLs drawn among all 17 of its processes (the
//! recorder included) at random moments; each run must end with the
//! in-process state hash and a valid, merged log that `unrep verify` finds
//! identical and Python's mcap reader counts complete. Its own test
//! binary, so that it runs alone. A run whose checks fail is kept, and its
//! directory named, for its logs.

mod common;
use common::node_pid;
use std::hash::{BuildHasher, Hasher};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A random number in [0, 1) (std's randomly seeded hasher: no dependency).
fn uniform() -> f64 {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(0);
    (h.finish() >> 11) as f64 / (1u64 << 53) as f64
}

/// The processes of unrep-group over zenoh: every ship's four nodes and
/// the recorder.
fn group_processes() -> Vec<String> {
    ["oiler", "starboard", "port", "lifeguard"]
        .iter()
        .flat_map(|s| ["plant", "disturbance", "sensor", "controller"].map(|k| format!("{s}.{k}")))
        .chain(["recorder".to_string()])
        .collect()
}

/// One soak trial of a group: 60 s at 10x real time (6 s of lockstep),
/// one or two SIGKILLs, each of a process drawn from all 17 of the run
/// (the same one twice may be drawn: its restarted process is killed),
/// each at a random moment up to 5 s after the one before.
fn group_trial(scenario: &Path, i: usize, want: &str) {
    let names = group_processes();
    // Kept when a check fails (its logs tell what happened).
    let mut dir = tempfile::tempdir().unwrap();
    dir.disable_cleanup(true);
    let out = dir.path().join("run");
    let run_id = format!("soak-{i}");
    let mut run = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(&out)
        .args(["--run-id", &run_id, "--realtime", "10"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let kills = 1 + (uniform() * 2.0) as usize;
    let mut killed = vec![];
    for _ in 0..kills {
        let victim = &names[(uniform() * names.len() as f64) as usize % names.len()];
        let deadline = Instant::now() + Duration::from_secs(60);
        let pid = loop {
            if let Some(p) = node_pid(&run_id, victim) {
                break Some(p);
            }
            if run.try_wait().unwrap().is_some() || Instant::now() > deadline {
                break None;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let wait_s = 5.0 * uniform();
        std::thread::sleep(Duration::from_secs_f64(wait_s));
        let Some(pid) = pid else { break };
        // A process that has ended with the run is not killed.
        if Command::new("kill")
            .args(["-9", &pid.to_string()])
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success()
        {
            killed.push(format!("{victim} at {wait_s:.2} s"));
        }
    }
    let o = run.wait_with_output().unwrap();
    let ctx = format!(
        "group trial {i}, killed {killed:?} (the run in {})",
        out.display()
    );
    assert!(o.status.success(), "{ctx}: {}", common::stderr(&o));
    let v = common::summary(&out);
    assert_eq!(v["state_hash"].as_str().unwrap(), want, "{ctx}");
    let restarts = v["restarts"].as_array().cloned().unwrap_or_default();
    // A kill in the instant after the process's last output, as the run
    // ends, may be heard as its end: at most one restart a kill.
    assert!(restarts.len() <= killed.len(), "{ctx}: {v}");
    for r in &restarts {
        assert_eq!(r["status"], "signal: 9 (SIGKILL)", "{ctx}: {r}");
        let node = r["node"].as_str().unwrap();
        assert!(killed.iter().any(|k| k.starts_with(node)), "{ctx}: {r}");
    }
    // Every output of every ship's node once, in one finished, merged log:
    // 4 ships x 4 nodes x 1201 steps.
    let log = out.join("run.mcap");
    let verify = common::unrep(&["verify", log.to_str().unwrap()]);
    assert!(
        common::stdout(&verify).starts_with("identical (19216 messages over 1201 steps)"),
        "{ctx}: {}{}",
        common::stdout(&verify),
        common::stderr(&verify)
    );
    assert!(unrep_recorder::is_complete(&log), "{ctx}");
    assert!(!out.join("run.1.mcap").exists(), "{ctx}: parts merged");
    let r = common::mcap_report(&log);
    for ship in ["oiler", "starboard", "port", "lifeguard"] {
        for t in common::NODE_TOPICS {
            let topic = format!("/{ship}{t}");
            assert_eq!(r["counts"][&topic], 1201, "{ctx}: {topic}");
        }
    }
    assert!(
        common::processes_of(&run_id).is_empty(),
        "{ctx}: no process left"
    );
    eprintln!("{ctx}: {} restart(s)", restarts.len());
    dir.disable_cleanup(false);
}

/// Issue 29's survival: a kill soak of unrep-group (cut to 60 s), 20 runs,
/// one at a time, each with one or two random SIGKILLs among all of its 17
/// processes, the recorder included; each ends with the in-process hash
/// and a valid, merged log.
#[test]
fn a_group_survives_a_soak_of_random_kill_9s_of_any_of_its_processes() {
    let dir = tempfile::tempdir().unwrap();
    let hulls = common::root().join("config/hulls");
    let text = common::scenario_text("unrep-group")
        .replace("\"../hulls/", &format!("\"{}/", hulls.display()))
        .replace("duration_s = 900.0", "duration_s = 60.0")
        .replace("at_s = 600.0", "at_s = 30.0");
    let p = dir.path().join("group.toml");
    std::fs::write(&p, text).unwrap();
    let s = unrep_msgs::config::load_scenario(&p, None, None).unwrap();
    let want = unrep::run_inproc(&s).unwrap().state_hash;
    // One at a time: with two runs of 17 debug processes each on two
    // cores, a restarted node once got its inputs only by asking (about 15
    // outputs a second) until the others' 20 s input timeout ended the run
    // (once in the about 60 trials run two at a time).
    for i in 0..20 {
        group_trial(&p, i, &want);
    }
}
