//! Issue 5: an external controller in Python closes the loop over zenoh, and
//! real-time pacing holds simulated time to wall time.

mod common;
use std::time::Instant;

#[test]
fn python_controller_closes_the_loop_and_reaches_station() {
    let py = common::python_with(&["eclipse-zenoh==1.10.2"]);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("py");
    let (o, c, ctrl_id) = common::run_with_python_controller(&py, "unrep-calm", &out, "py-ctrl");
    assert!(
        o.status.success(),
        "run: {}\ncontroller: {}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&c.stderr)
    );
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let procs = v["processes"].as_array().unwrap();
    let ctrl_pid = procs.iter().find(|p| p["node"] == "controller").unwrap()["pid"]
        .as_u64()
        .unwrap();
    assert_eq!(
        ctrl_pid,
        u64::from(ctrl_id),
        "the controller is the Python process"
    );
    assert_eq!(v["steps"], 18001);
    let t = v["time_to_station_s"].as_f64().expect("reaches station");
    assert!((378.0..=462.0).contains(&t), "time to station {t}");
}

#[test]
fn realtime_paces_a_30_s_run_to_30_s_of_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rt");
    let t0 = Instant::now();
    let o = common::unrep(&[
        "run",
        common::scenario("unrep-30s").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--realtime",
        "1.0",
    ]);
    let total = t0.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // Pacing bounds wall time from below; from above only generously (3x):
    // CI machines are shared, and lateness is what `overruns` reports.
    let wall = v["wall_s"].as_f64().unwrap();
    assert!((29.0..=90.0).contains(&wall), "paced run took {wall} s");
    assert!(total < 90.0, "the command took {total} s");
    assert_eq!(v["realtime"], 1.0);
    assert!(v["overruns"].as_u64().is_some(), "overruns reported");
    assert!(v["max_lateness_ms"].as_f64().is_some());
    // Pacing changes nothing in the results.
    let s = unrep_msgs::config::load_scenario(&common::scenario("unrep-30s"), None, None).unwrap();
    assert_eq!(
        v["state_hash"].as_str().unwrap(),
        unrep::run_inproc(&s).unwrap().state_hash
    );
}
