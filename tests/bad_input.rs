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

/// Runs `unrep run` and checks exit 2, the message parts, and that --out was not created.
fn expect_bad(scenario: &Path, parts: &[&str], what: &str) {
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
    assert_eq!(o.status.code(), Some(2), "{what}: exit code; stderr: {err}");
    for p in parts {
        assert!(err.contains(p), "{what}: message lacks `{p}`: {err}");
    }
    assert_eq!(err.trim().lines().count(), 1, "{what}: one message: {err}");
    assert!(!out.exists(), "{what}: output directory was created");
}

#[test]
fn every_case_of_the_bad_scenario_table_is_refused_naming_its_field() {
    let cases = common::bad_cases();
    assert!(cases.len() >= 25, "{} cases", cases.len());
    for case in cases {
        let dir = tempfile::tempdir().unwrap();
        let s = case.write(dir.path());
        let parts: Vec<&str> = case.want.iter().map(String::as_str).collect();
        expect_bad(&s, &parts, &case.what);
    }
}

#[test]
fn missing_scenario_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nope.toml");
    expect_bad(&p, &["nope.toml", "cannot read file"], "");
}

#[test]
fn missing_hull_file() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario_for(dir.path(), &dir.path().join("no-hull.toml"), "");
    expect_bad(&s, &["no-hull.toml", "cannot read file"], "");
}

#[test]
fn malformed_toml() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "name = \"x\"\nduration_s = = 3\n").unwrap();
    expect_bad(&p, &["bad.toml", "line 2"], "");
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
    let s = common::BadCase {
        what: "a stiff shaft".into(),
        scenario: "unrep-calm".into(),
        edits: vec![],
        append: String::new(),
        hull: Some("rds2010.toml".into()),
        hull_edits: vec![[
            "shaft_inertia_slug_ft2 = 1.9e5".into(),
            "shaft_inertia_slug_ft2 = 1e-9".into(),
        ]],
        want: vec![],
    }
    .write(dir.path());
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
