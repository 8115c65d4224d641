//! `unrep bench` runs end to end, floor, unrep over zenoh, in process and
//! HELICS (installed from PyPI into the tests' venv), and prints the
//! documented JSON shape. No timing is asserted here (timings belong to the
//! benchmark itself): only that every figure is there, consistent with the
//! others, and that no output went missing.

mod common;

#[test]
fn bench_json_has_every_figure_and_the_peer() {
    let py = common::python_with(&["helics"]);
    let o = common::unrep(&[
        "bench",
        "--json",
        "--steps",
        "300",
        "--reps",
        "2",
        "--helics-steps",
        "200",
        "--python",
        py.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    for k in [
        "floor_step_us",
        "lockstep_step_us",
        "ratio_to_floor",
        "cpu_us_per_step",
        "floor_cpu_us_per_step",
        "run_wall_s",
        "inproc_step_us",
        "inproc_node_steps_per_s",
        "helics_step_us",
        "helics_over_unrep",
        "recorder_msgs_per_s",
        "peak_rss_mb",
        "coupling_deliveries_per_step",
        "observer_deliveries_per_step",
    ] {
        let x = v[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} is not a number: {v}"));
        assert!(x.is_finite() && x > 0.0, "{k} = {x}");
    }
    assert_eq!(v["recorder_lost"], 0);
    assert_eq!(v["repetitions"], 2);
    assert_eq!(v["helics_steps"], 200);
    assert_eq!(v["runs"].as_array().unwrap().len(), 2);
    assert_eq!(v["coupling_deliveries_per_step"], 5.0);
    let f = |k: &str| v[k].as_f64().unwrap();
    assert!((f("ratio_to_floor") - f("lockstep_step_us") / f("floor_step_us")).abs() < 1e-9);
    assert!((f("helics_over_unrep") - f("helics_step_us") / f("lockstep_step_us")).abs() < 1e-9);
    // The observers take batches: far fewer deliveries than the 8 per step
    // they took when they followed every output.
    assert!(f("observer_deliveries_per_step") < 2.0, "{v}");
    assert!(v["machine"]["cores"].as_u64().unwrap() >= 1);
    for k in ["floor_step_us", "lockstep_step_us", "helics_step_us"] {
        let s = &v["spread"][k];
        assert!(s["min"].as_f64().unwrap() <= s["median"].as_f64().unwrap());
        assert!(s["median"].as_f64().unwrap() <= s["max"].as_f64().unwrap());
    }
}

#[test]
fn bench_without_helics_says_why_and_bad_counts_are_exit_2() {
    let o = common::unrep(&[
        "bench",
        "--steps",
        "100",
        "--reps",
        "1",
        "--python",
        "/nonexistent/python3",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    assert!(out.contains("floor (4 processes"), "{out}");
    assert!(out.contains("/nonexistent/python3"), "{out}");
    let o = common::unrep(&["bench", "--reps", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
}
