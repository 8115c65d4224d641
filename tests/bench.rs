//! `unrep bench` runs end to end and prints the documented JSON shape. No
//! timing is asserted here (timings belong to the benchmark itself).

mod common;

#[test]
fn bench_json_has_every_figure() {
    let o = common::unrep(&[
        "bench",
        "--json",
        "--steps",
        "200",
        "--reps",
        "2",
        "--rtt-samples",
        "200",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    for k in [
        "zenoh_rtt_us_median",
        "zenoh_rtt_us_p99",
        "lockstep_step_us_mean",
        "lockstep_step_us_median",
        "lockstep_step_us_p99",
        "ratio",
        "inproc_node_steps_per_s",
        "recorder_msgs_per_s",
        "cpu_us_per_step",
        "peak_rss_mb",
        "coupling_deliveries_per_step",
        "observer_deliveries_per_step",
    ] {
        let x = v[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} is not a number"));
        assert!(x.is_finite() && x > 0.0, "{k} = {x}");
    }
    assert_eq!(v["recorder_lost"], 0);
    assert_eq!(v["repetitions"], 2);
    assert_eq!(v["runs"].as_array().unwrap().len(), 2);
    let ratio =
        v["lockstep_step_us_mean"].as_f64().unwrap() / v["zenoh_rtt_us_median"].as_f64().unwrap();
    assert!((v["ratio"].as_f64().unwrap() - ratio).abs() < 1e-9 * ratio);
    assert!(v["machine"]["cores"].as_u64().unwrap() >= 1);
    assert!(v["machine"]["cpu_model"].is_string());
    for k in ["zenoh_rtt_us_median", "ratio", "lockstep_step_us_mean"] {
        let s = &v["spread"][k];
        assert!(s["min"].as_f64().unwrap() <= s["median"].as_f64().unwrap());
        assert!(s["median"].as_f64().unwrap() <= s["max"].as_f64().unwrap());
    }
}
