//! Issue 12 (resume, fork): a run stopped by Ctrl-C, or whose launcher was
//! killed, continues from its log's snapshots with `unrep resume` to the
//! state hash of the run never interrupted (computed here in process, a
//! second way); `unrep run --from --at` forks a logged run closed loop.
#![allow(clippy::too_many_lines)]

mod common;
use common::processes_of;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn inproc_hash(profile: &str) -> String {
    let s = unrep_msgs::config::load_scenario(
        &common::scenario("unrep-full"),
        Some(profile.parse().unwrap()),
        None,
    )
    .unwrap();
    unrep::run_inproc(&s).unwrap().state_hash
}

/// unrep-full over zenoh in its own process group (as a shell starts a job).
fn start_full(out: &Path, profile: &str, run_id: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-full"))
        .arg("--out")
        .arg(out)
        .args(["--profile", profile, "--run-id", run_id])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap()
}

/// The staged run.mcap in `out` once it has grown past `bytes`.
fn kill(signal: &str, target: &str) {
    let st = Command::new("kill")
        .args([&format!("-{signal}"), "--", target])
        .status()
        .unwrap();
    assert!(st.success());
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

/// `unrep resume log --out out`: its summary.
fn resume(log: &Path, out: &Path) -> serde_json::Value {
    let o = common::unrep(&[
        "resume",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    summary(out)
}

/// Every step exactly once over the chain: verify re-runs the whole scenario
/// against the parent's steps before the resume and the resumed log's after.
fn verify_chain(log: &Path, profile: &str) {
    // Four nodes a step; eight in corrected, whose supply ship is steered.
    let nodes = if profile == "corrected" { 8 } else { 4 };
    let want = format!("identical ({} messages over 18001 steps)", nodes * 18001);
    let v = common::unrep(&["verify", log.to_str().unwrap()]);
    assert!(
        common::stdout(&v).starts_with(&want),
        "{}{}",
        common::stdout(&v),
        common::stderr(&v)
    );
}

/// Every node's snapshot steps in the log at `log`, read with the mcap crate.
fn snapshot_steps(log: &Path) -> std::collections::BTreeMap<String, Vec<u64>> {
    let buf = std::fs::read(log).unwrap();
    let mut by_node = std::collections::BTreeMap::<String, Vec<u64>>::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if let Some(node) = m.channel.topic.strip_prefix("/snapshot/") {
            let j: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let v = by_node.entry(node.to_string()).or_default();
            v.push(j["step"].as_u64().unwrap());
        }
    }
    by_node
}

fn ctrl_c_then_resume(profile: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run_id = format!("resume-int-{profile}");
    let mut run = start_full(&out, profile, &run_id);
    // About a third of the run (11 MB in all).
    common::wait_for_log(&mut run, &out, 4_000_000);
    kill("INT", &format!("-{}", run.id()));
    let o = run.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", common::stderr(&o));
    let stopped = summary(&out)["stopped"].clone();
    let step = stopped["step"].as_u64().unwrap();
    assert!((1000..17000).contains(&step), "{stopped}");
    let resumed = dir.path().join("resumed");
    let s = resume(&out.join("run.mcap"), &resumed);
    assert_eq!(s["state_hash"].as_str().unwrap(), inproc_hash(profile));
    assert_eq!(s["steps"], 18001);
    // It continued no earlier than the checkpoint before the stop, and no
    // later than a step every node has a snapshot of in the stopped log.
    // The nodes run a few steps ahead of the launcher's count of complete
    // steps (the stop takes a moment to reach them), so their last
    // snapshots, and outputs, may lie past `stopped.step`.
    let at = s["resumed_from"]["step"].as_u64().unwrap();
    let reached = snapshot_steps(&out.join("run.mcap"));
    assert_eq!(reached.len(), 4, "{reached:?}");
    assert!(
        at + 200 > step && reached.values().all(|v| v.contains(&at)),
        "resumed at {at}, stopped at {step}, snapshots {reached:?}"
    );
    assert!(s["stopped"].is_null());
    verify_chain(&resumed.join("run.mcap"), profile);
}

#[test]
fn ctrl_c_then_resume_gives_the_uninterrupted_hash_thesis_1996() {
    ctrl_c_then_resume("thesis-1996");
}

#[test]
fn ctrl_c_then_resume_gives_the_uninterrupted_hash_corrected() {
    ctrl_c_then_resume("corrected");
}

fn launcher_killed_then_resume(profile: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run_id = format!("resume-kill-{profile}");
    let mut run = start_full(&out, profile, &run_id);
    let log = common::wait_for_log(&mut run, &out, 4_000_000);
    kill("KILL", &run.id().to_string());
    let _ = run.wait();
    // The nodes see their launcher's process gone and end on their own.
    let deadline = Instant::now() + Duration::from_secs(30);
    while !processes_of(&run_id).is_empty() {
        assert!(
            Instant::now() < deadline,
            "orphans: {:?}",
            processes_of(&run_id)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(!out.join("summary.json").exists());
    let resumed = dir.path().join("resumed");
    let s = resume(&log, &resumed);
    assert_eq!(s["state_hash"].as_str().unwrap(), inproc_hash(profile));
    assert!(s["resumed_from"]["step"].as_u64().unwrap() >= 200);
    verify_chain(&resumed.join("run.mcap"), profile);
}

#[test]
fn kill_9_of_the_launcher_then_resume_gives_the_uninterrupted_hash_thesis_1996() {
    launcher_killed_then_resume("thesis-1996");
}

#[test]
fn kill_9_of_the_launcher_then_resume_gives_the_uninterrupted_hash_corrected() {
    launcher_killed_then_resume("corrected");
}

#[test]
fn resume_of_a_complete_run_or_a_log_without_snapshots_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    common::run_ok("unrep-30s", &out);
    let log = out.join("run.mcap");
    let never = dir.path().join("never");
    let never = never.to_str().unwrap();
    let r = common::unrep(&["resume", log.to_str().unwrap(), "--out", never]);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        common::stderr(&r).contains("the run is complete (601 steps): nothing to resume"),
        "{}",
        common::stderr(&r)
    );
    // The same log without its snapshot channels (a log of an external
    // node, or of an older build): rewritten with Python's mcap.
    let py = common::python_with(&["mcap"]);
    let stripped = dir.path().join("stripped.mcap");
    let o = Command::new(py)
        .arg("-c")
        .arg(
            "import sys\n\
             from mcap.reader import make_reader\n\
             from mcap.writer import Writer\n\
             r = make_reader(open(sys.argv[1], 'rb'))\n\
             w = Writer(open(sys.argv[2], 'wb')); w.start()\n\
             for m in r.iter_metadata(): w.add_metadata(m.name, m.metadata)\n\
             ids = {}\n\
             for s, c, m in r.iter_messages():\n\
             \x20   if c.topic.startswith('/snapshot') or m.log_time > 10_000_000_000: continue\n\
             \x20   if c.id not in ids:\n\
             \x20       sid = w.register_schema(s.name, s.encoding, s.data)\n\
             \x20       ids[c.id] = w.register_channel(c.topic, c.message_encoding, sid)\n\
             \x20   w.add_message(ids[c.id], m.log_time, m.data, m.publish_time, m.sequence)\n\
             w.finish()\n",
        )
        .arg(&log)
        .arg(&stripped)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let r = common::unrep(&["resume", stripped.to_str().unwrap(), "--out", never]);
    assert_eq!(r.status.code(), Some(2), "{}", common::stderr(&r));
    let err = common::stderr(&r);
    assert!(
        err.contains("no snapshot of [\"plant\", \"disturbance\", \"sensor\", \"controller\"]"),
        "{err}"
    );
    assert!(!Path::new(never).exists());
}

/// `unrep run --from log --at 300 --out out [extra]`: its fork.json.
fn fork_of(log: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "run",
        "--from",
        log.to_str().unwrap(),
        "--at",
        "300",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = common::unrep(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    serde_json::from_slice(&std::fs::read(out.join("fork.json")).unwrap()).unwrap()
}

#[test]
fn a_fork_at_300_s_reproduces_the_run_and_swaps_the_controller_there() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    common::run_ok("unrep-full", &out);
    let log = out.join("run.mcap");
    let original = summary(&out);
    // The logged controller: the original run, bit for bit.
    let same = fork_of(&log, &dir.path().join("same"), &[]);
    assert_eq!(same["fork"]["state_hash"], original["state_hash"]);
    assert_eq!(same["original"]["state_hash"], original["state_hash"]);
    assert!(same["first_diff_step"].is_null(), "{same}");
    // Restored at the checkpoint at 300 s (every 10 s), nothing re-simulated.
    assert_eq!(same["restored_step"], 6000);
    assert_eq!(same["resimulated_steps"], 0);
    assert_eq!(
        summary(&dir.path().join("same"))["state_hash"],
        original["state_hash"]
    );
    // The station keeper from 300 s on: differs from step 6000 on, only.
    let sk = fork_of(
        &log,
        &dir.path().join("sk"),
        &["--controller", "station-keeper"],
    );
    assert_eq!(sk["first_diff_step"], 6000, "{sk}");
    assert_ne!(sk["fork"]["state_hash"], original["state_hash"]);
    assert_eq!(sk["fork"]["controller"], "station-keeper");
    assert_eq!(sk["original"]["controller"], "conning-officer");
    let fields = sk["fields"].as_object().unwrap();
    let first = fields
        .values()
        .filter_map(|f| f["first_diff_step"].as_u64())
        .min();
    assert_eq!(first, Some(6000), "the controller's first own order");
    // The plant answers a step later (Jacobi coupling).
    let plant_first = fields
        .iter()
        .filter(|(k, _)| k.starts_with("plant."))
        .filter_map(|(_, f)| f["first_diff_step"].as_u64())
        .min();
    assert_eq!(plant_first, Some(6001));
    // Both runs' figures: the original's are those of its summary.
    assert_eq!(
        sk["original"]["time_to_station_s"],
        original["time_to_station_s"]
    );
    assert_eq!(
        sk["original"]["min_clearance_ft"],
        original["min_clearance_ft"]
    );
    assert!(sk["fork"]["min_clearance_ft"].as_f64().unwrap() > 0.0);
    // The optimal controller plugs in the same way; a controller that is
    // not a model in this process (external, an FMU) is bad input.
    let lqg = fork_of(&log, &dir.path().join("lqg"), &["--controller", "lqg"]);
    assert_eq!(lqg["first_diff_step"], 6000, "{lqg}");
    assert_eq!(lqg["fork"]["controller"], "lqg");
    let ext = dir.path().join("ext");
    let args = ["--at", "300", "--controller", "external"];
    fork_refused(
        &log,
        &ext,
        &args,
        "known: conning-officer, station-keeper, lqg",
    );
    // A fork that is not a different run: --at past the end is bad input.
    let late = dir.path().join("late");
    fork_refused(&log, &late, &["--at", "5000"], "--at = 5000");
}

/// `unrep run --from log ARGS --out out` is bad input, saying `why`.
fn fork_refused(log: &Path, out: &Path, args: &[&str], why: &str) {
    let mut all = vec!["run", "--from", log.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend(["--out", out.to_str().unwrap()]);
    let o = common::unrep(&all);
    assert_eq!(o.status.code(), Some(2));
    assert!(common::stderr(&o).contains(why), "{}", common::stderr(&o));
}

#[test]
fn a_fork_between_checkpoints_resimulates_from_the_one_before() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    common::run_ok("unrep-30s", &out);
    let log = out.join("run.mcap");
    let f = {
        let o = common::unrep(&[
            "run",
            "--from",
            log.to_str().unwrap(),
            "--at",
            "17.5",
            "--controller",
            "station-keeper",
            "--out",
            dir.path().join("f").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("f/fork.json")).unwrap())
                .unwrap();
        v
    };
    assert_eq!(f["at_step"], 350);
    assert_eq!(f["restored_step"], 200);
    assert_eq!(f["resimulated_steps"], 150);
    assert_eq!(f["first_diff_step"], 350);
    // Before T the fork's trajectory is the log's: the plots' data starts identical.
    assert!(dir.path().join("f/trajectory.png").exists());
}
