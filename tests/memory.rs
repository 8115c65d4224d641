//! Issue 23: every process's memory is bounded by the scenario's shape, not
//! its length. The same scenario (unrep-full) 5 times longer, over zenoh:
//! each process's peak resident memory, as the run's own summary.json
//! reports it (the launcher's taken after its end-of-run checks), stays
//! within a generous 1.5 times the short run's. The short run is longer than
//! a node's history ring (16 384 outputs, which fills in its first 820 s),
//! so both hold the same shape. Before the launcher stopped keeping
//! per-step figures and the observers took batches, its peak grew by about
//! 0.6 KB a step (58 MB over these 100 000 steps).

mod common;

fn peaks(duration_s: f64, dir: &std::path::Path) -> Vec<(String, f64)> {
    let text = common::scenario_text("unrep-full").replace(
        "duration_s = 900.0",
        &format!("duration_s = {duration_s:.1}"),
    );
    assert!(text.contains(&format!("duration_s = {duration_s:.1}")));
    let file = dir.join(format!("long-{duration_s}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join(format!("run-{duration_s}"));
    let o = common::unrep(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let mut all: Vec<serde_json::Value> = v["processes"].as_array().unwrap().clone();
    all.push(v["launcher"].clone());
    all.iter()
        .map(|p| {
            let mb = p["peak_rss_mb"]
                .as_f64()
                .unwrap_or_else(|| panic!("no peak_rss_mb: {p}"));
            (p["node"].as_str().unwrap().to_string(), mb)
        })
        .collect()
}

#[test]
fn every_process_keeps_its_memory_over_a_run_5_times_longer() {
    let dir = tempfile::tempdir().unwrap();
    let short = peaks(1000.0, dir.path());
    let long = peaks(5000.0, dir.path());
    assert_eq!(
        short.len(),
        6,
        "4 nodes, the recorder and the launcher: {short:?}"
    );
    assert!(short.iter().any(|(n, _)| n == "launcher"));
    eprintln!("peak RSS [MB], 20 000 steps: {short:?}\n100 000 steps: {long:?}");
    for ((n, a), (m, b)) in short.iter().zip(&long) {
        assert_eq!(n, m);
        assert!(
            *b <= 1.5 * a,
            "{n}: peak {b:.1} MB over 100 000 steps against {a:.1} MB over 20 000"
        );
    }
}
