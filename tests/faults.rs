//! Issue 3: a crashed or hung node never hangs the run. Each test starts a
//! real run, kills or stops one node process mid-run, and checks that
//! `unrep run` fails quickly, naming the node and the simulated time, with
//! run.mcap finished and valid up to the failure. With `--no-restart`, the
//! fail-fast mode (by default a dead node is restarted: tests/restart.rs).

mod common;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Fault tests measure reaction times: one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

use common::node_pid;

fn start(dir: &Path, run_id: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-calm"))
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--run-id", run_id, "--no-restart"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until the run is well under way (its log has grown past the first flushes).
fn wait_mid_run(dir: &Path, run_id: &str, node: &str) -> i32 {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        assert!(Instant::now() < deadline, "the run did not get going");
        if let Some(pid) = node_pid(run_id, node) {
            let grown = std::fs::read_dir(dir.join("out"))
                .into_iter()
                .flatten()
                .flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(".staging"))
                .any(|e| {
                    std::fs::metadata(e.path().join("run.mcap"))
                        .map(|m| m.len() > 200_000)
                        .unwrap_or(false)
                });
            if grown {
                return pid;
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Sends `signal` to `node` mid-run; returns (seconds until `unrep run` exited, its stderr).
fn fault(node: &str, signal: &str) -> (f64, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let run_id = format!(
        "fault-{node}-{}",
        signal.trim_start_matches('-').to_lowercase()
    );
    let mut child = start(dir.path(), &run_id);
    let pid = wait_mid_run(dir.path(), &run_id, node);
    let st = Command::new("kill")
        .arg(signal)
        .arg(pid.to_string())
        .status()
        .unwrap();
    assert!(st.success());
    let t0 = Instant::now();
    let deadline = t0 + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "unrep run hung after {signal} of {node}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let took = t0.elapsed().as_secs_f64();
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(
        !status.success(),
        "the run must fail after {signal} of {node}"
    );
    // The stopped process must not outlive the run.
    std::thread::sleep(Duration::from_millis(200));
    assert!(node_pid(&run_id, node).is_none(), "{node} still running");
    (took, err, dir)
}

/// run.mcap is a finished MCAP file whose plant states reach the failure time.
fn check_log(dir: &Path, message: &str) {
    let path = dir.join("out/run.mcap");
    let buf = std::fs::read(&path).expect("run.mcap is kept on failure");
    assert!(
        mcap::Summary::read(&buf).unwrap().is_some(),
        "run.mcap is finished"
    );
    let last = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/plant/state")
        .map(|m| m.log_time)
        .max()
        .unwrap_or(0);
    // "... at t = 123.45 s ..." in the message
    let t: f64 = message
        .split("t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no simulated time in: {message}"));
    let last_s = last as f64 * 1e-9;
    assert!(
        last_s > 1.0,
        "the log holds the run up to the failure ({last_s} s)"
    );
    // The recorder finishes a chunk every FLUSH_EVERY_NS (2 s) of simulated
    // time: a killed one loses at most that of what it had written, and the
    // step before the boundary. A killed recorder is also behind the
    // launcher, whose time the message gives, by what it had not yet
    // written (its batches, its compression: seconds of simulated time in
    // the debug build on a loaded machine, 5.1 s seen); any other node's
    // failure leaves it to finish the log.
    let flush_s = unrep_recorder::FLUSH_EVERY_NS as f64 * 1e-9;
    let behind_s = if message.contains("node `recorder`") {
        8.0
    } else {
        0.0
    };
    assert!(
        last_s >= t - flush_s - behind_s - 0.06,
        "log reaches {last_s} s, failure at {t} s: {message}"
    );
}

#[test]
fn kill_9_of_any_node_fails_the_run_within_3_s() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for node in ["plant", "disturbance", "sensor", "controller", "recorder"] {
        let (took, err, dir) = fault(node, "-9");
        assert!(took < 3.0, "{node}: took {took:.2} s; {err}");
        assert!(err.contains(&format!("node `{node}`")), "{node}: {err}");
        assert!(err.contains("t = "), "{node}: {err}");
        check_log(dir.path(), &err);
    }
}

#[test]
fn a_stopped_node_fails_the_run_within_the_step_timeout() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (took, err, dir) = fault("sensor", "-STOP");
    // The default step timeout (5 s), plus the launcher's polling and the
    // recorder's 1.5 s to finish the log: bounded at 3x the timeout only,
    // so that a loaded CI machine does not fail it.
    assert!(took < 15.0, "took {took:.2} s: {err}");
    assert!(err.contains("node `sensor` stalled at t = "), "{err}");
    check_log(dir.path(), &err);
}

#[test]
fn a_diverging_node_over_zenoh_names_itself_and_the_time() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let hull = std::fs::read_to_string(common::hull()).unwrap().replacen(
        "shaft_inertia_slug_ft2 = 1.9e5",
        "shaft_inertia_slug_ft2 = 1e-9",
        1,
    );
    let h = dir.path().join("hull.toml");
    std::fs::write(&h, hull).unwrap();
    let s = dir.path().join("s.toml");
    std::fs::write(
        &s,
        format!(
            "name = \"t\"\nhull = \"{}\"\nprofile = \"thesis-1996\"\nduration_s = 20.0\n",
            h.display()
        ),
    )
    .unwrap();
    let o = common::unrep(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("node `plant` failed at t = "), "{err}");
    assert!(!dir.path().join("o/summary.json").exists());
}
