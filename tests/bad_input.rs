//! Bad input: exit code 2, one message naming file, field and value, and no
//! output directory left behind. A diverging state stops the run with a
//! message naming the node and the simulated time.

mod common;
use std::path::Path;

/// Writes a scenario pointing at `hull` (absolute) into `dir`.
fn scenario_for(dir: &Path, hull: &Path, extra: &str) -> std::path::PathBuf {
    let text = format!(
        "name = \"t\"\nhull = \"{}\"\nprofile = \"thesis-1996\"\nduration_s = 20.0\n{extra}\n",
        hull.display()
    );
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The RDS-2010 hull with `from` replaced by `to`.
fn hull_with(dir: &Path, from: &str, to: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(common::hull()).unwrap();
    assert!(
        text.contains(from),
        "fixture text `{from}` not in hull file"
    );
    let p = dir.join("hull.toml");
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

/// Runs `unrep run` and checks exit 2, the message parts, and that --out was not created.
fn expect_bad(scenario: &Path, parts: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = common::unrep(&[
        "run",
        scenario.to_str().unwrap(),
        "--inproc",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "exit code; stderr: {err}");
    for p in parts {
        assert!(err.contains(p), "message lacks `{p}`: {err}");
    }
    assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
    assert!(!out.exists(), "output directory was created");
}

#[test]
fn missing_scenario_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nope.toml");
    expect_bad(&p, &["nope.toml", "cannot read file"]);
}

#[test]
fn missing_hull_file() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario_for(dir.path(), &dir.path().join("no-hull.toml"), "");
    expect_bad(&s, &["no-hull.toml", "cannot read file"]);
}

#[test]
fn malformed_toml() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "name = \"x\"\nduration_s = = 3\n").unwrap();
    expect_bad(&p, &["bad.toml", "line 2"]);
}

#[test]
fn unknown_field() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario_for(dir.path(), &common::hull(), "[wind]\nspeed_kts = 5.0\n");
    expect_bad(&s, &["s.toml", "wind", "speed_kts"]);
}

#[test]
fn missing_field() {
    let dir = tempfile::tempdir().unwrap();
    let h = hull_with(dir.path(), "draft_ft = 15.01 ", "");
    let s = scenario_for(dir.path(), &h, "");
    expect_bad(&s, &["hull.toml", "principal", "draft_ft"]);
}

#[test]
fn negative_draft() {
    let dir = tempfile::tempdir().unwrap();
    let h = hull_with(dir.path(), "draft_ft = 15.01 ", "draft_ft = -15.01 ");
    let s = scenario_for(dir.path(), &h, "");
    expect_bad(&s, &["hull.toml", "principal.draft_ft", "-15.01"]);
}

#[test]
fn nan_draft() {
    let dir = tempfile::tempdir().unwrap();
    let h = hull_with(dir.path(), "draft_ft = 15.01 ", "draft_ft = nan ");
    let s = scenario_for(dir.path(), &h, "");
    expect_bad(&s, &["hull.toml", "principal.draft_ft", "NaN"]);
}

#[test]
fn station_table_of_uneven_length() {
    let dir = tempfile::tempdir().unwrap();
    let h = hull_with(
        dir.path(),
        "beam_ft = [0, 0, 0, 2.452,",
        "beam_ft = [0, 0, 2.452,",
    );
    let s = scenario_for(dir.path(), &h, "");
    expect_bad(&s, &["hull.toml", "stations.beam_ft", "22 entries", "23"]);
}

#[test]
fn bad_override_on_the_command_line_is_bad_input() {
    let o = common::unrep(&[
        "run",
        common::scenario("unrep-calm").to_str().unwrap(),
        "--inproc",
        "--out",
        "/tmp/x",
        "--profile",
        "nonsense",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(common::stderr(&o).contains("nonsense"));
}

#[test]
fn a_diverging_state_names_the_node_and_the_time() {
    // A shaft inertia of 1e-9 slug ft^2 makes the engine equation so stiff
    // that RK4 at 20 Hz blows up within a few steps.
    let dir = tempfile::tempdir().unwrap();
    let h = hull_with(
        dir.path(),
        "shaft_inertia_slug_ft2 = 1.9e5",
        "shaft_inertia_slug_ft2 = 1e-9",
    );
    let s = scenario_for(dir.path(), &h, "");
    let out = dir.path().join("out");
    let o = common::unrep(&[
        "run",
        s.to_str().unwrap(),
        "--inproc",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("node `plant`"), "{err}");
    assert!(err.contains("t = ") && err.contains(" s (step "), "{err}");
    assert!(!out.exists());
}

#[test]
fn partition_grace_must_be_positive() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario_for(
        dir.path(),
        &common::hull(),
        "[network]\npartition_grace_s = 0.0",
    );
    expect_bad(&s, &["s.toml", "network.partition_grace_s", "0"]);
}

#[test]
fn a_zenoh_config_naming_a_missing_secret_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("z.json5");
    std::fs::write(
        &cfg,
        r#"{ mode: "client", transport: { auth: { usrpwd: { user: "{node}", password: "@file:/nonexistent/{node}.password" } } } }"#,
    )
    .unwrap();
    let o = common::unrep(&[
        "node",
        "plant",
        "--run-id",
        "x",
        "--zenoh",
        cfg.to_str().unwrap(),
    ]);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("z.json5"), "{err}");
    assert!(err.contains("/nonexistent/plant.password"), "{err}");
}

#[test]
fn checkpoint_interval_and_restart_limit_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario_for(dir.path(), &common::hull(), "[checkpoint]\nevery_s = 0.0");
    expect_bad(&s, &["s.toml", "checkpoint.every_s", "0"]);
    let s = scenario_for(
        dir.path(),
        &common::hull(),
        "[restart]\nmax_restarts = 1000",
    );
    expect_bad(
        &s,
        &["s.toml", "restart.max_restarts", "1000", "at most 100"],
    );
}

#[test]
fn resume_and_fork_of_what_is_not_a_run_log_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let not_a_log = dir.path().join("x.mcap");
    std::fs::write(&not_a_log, "not an mcap file").unwrap();
    for args in [
        vec!["resume", "/nonexistent/run.mcap"],
        vec!["resume", not_a_log.to_str().unwrap()],
        vec!["run", "--from", not_a_log.to_str().unwrap(), "--at", "10"],
    ] {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = common::unrep(&a);
        let err = common::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(args[args.len() - 1]) || err.contains("x.mcap"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?}: output directory was created");
    }
    // --at without --from, and a scenario with --from, are refused by the parser.
    let o = common::unrep(&["run", "--at", "10", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
}
