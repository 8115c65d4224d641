//! Issue 14: the nodes as FMI 2.0 co-simulation FMUs, checked by tools no
//! one on this team wrote: FMPy validates every model description, loads
//! the FMUs and steps them with a Jacobi master (tests/fmi_master.py);
//! libcosim runs the UNREP from the OSP system structure alone
//! (tests/fmi_libcosim.py). Both must give the in-process run's plant
//! state bit for bit: the FMUs are the same node libraries under the same
//! data flow.

mod common;
use std::path::Path;
use std::process::Command;
use unrep_msgs::config::load_scenario;

/// `unrep fmu export NODE --scenario SCENARIO --out DIR [extra]`.
fn export_node(node: &str, dir: &Path, scenario: &str, extra: &[&str]) -> std::process::Output {
    let sc = common::scenario(scenario);
    let mut args = vec![
        "fmu",
        "export",
        node,
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    common::unrep(&args)
}

fn export(dir: &Path, scenario: &str) -> std::process::Output {
    export_node("all", dir, scenario, &[])
}

/// The in-process run's plant state at every step, by field name.
fn inproc_plant(scenario: &str) -> Vec<serde_json::Value> {
    let s = load_scenario(&common::scenario(scenario), None, None).unwrap();
    let mut r = unrep_sim::InProcess::new(&s).unwrap();
    (0..=s.steps())
        .map(|_| serde_json::to_value(r.step().unwrap()[1].plant).unwrap())
        .collect()
}

fn assert_same_plant(got: &serde_json::Value, want: &serde_json::Value, what: &str) {
    for f in [
        "x_north_ft",
        "y_east_ft",
        "heading_rad",
        "surge_fps",
        "sway_fps",
        "yaw_rate_rad_s",
        "rudder_deg",
        "shaft_rps",
    ] {
        let (g, w) = (got[f].as_f64().unwrap(), want[f].as_f64().unwrap());
        assert_eq!(g.to_bits(), w.to_bits(), "{what}: {f} {g} vs {w}");
    }
}

#[test]
fn fmpy_validates_and_steps_the_exported_fmus_as_the_inproc_run() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = dir.path().join("fmus");
    let o = export(&fmus, "unrep-30s");
    assert!(o.status.success(), "{}", common::stderr(&o));
    for n in ["plant", "disturbance", "sensor", "controller"] {
        assert!(fmus.join(format!("unrep_{n}.fmu")).exists(), "{n}");
    }
    let want = inproc_plant("unrep-30s");
    let steps = want.len() - 1;
    let py = common::python_with(&["fmpy", "libcosimpy"]);

    // FMPy: validation, a Jacobi master, FMU state round trips.
    let lines = dir.path().join("plant.jsonl");
    let o = Command::new(&py)
        .arg(common::root().join("tests/fmi_master.py"))
        .arg(&fmus)
        .arg(steps.to_string())
        .arg(&lines)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "FMPy: {}", common::stderr(&o));
    let got: Vec<serde_json::Value> = std::fs::read_to_string(&lines)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g["step"], k);
        assert_same_plant(g, w, &format!("FMPy, step {k}"));
    }
}

/// libcosim runs unrep-full, both profiles, from the exported FMUs and
/// OspSystemStructure.xml alone: the plant's state at every one of the
/// 18,000 steps is the in-process run's, bit for bit (libcosim's fixed-step
/// algorithm steps every FMU, then passes outputs to inputs: the lockstep's
/// Jacobi coupling).
#[test]
fn libcosim_runs_unrep_full_from_the_osp_structure_as_the_inproc_run() {
    let py = common::python_with(&["fmpy", "libcosimpy"]);
    for profile in ["thesis-1996", "corrected"] {
        let dir = tempfile::tempdir().unwrap();
        let fmus = dir.path().join("fmus");
        let o = export_node("all", &fmus, "unrep-full", &["--profile", profile]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let s = load_scenario(
            &common::scenario("unrep-full"),
            Some(profile.parse().unwrap()),
            None,
        )
        .unwrap();
        let mut r = unrep_sim::InProcess::new(&s).unwrap();
        let want: Vec<serde_json::Value> = (0..=s.steps())
            .map(|_| serde_json::to_value(r.step().unwrap()[1].plant).unwrap())
            .collect();
        let steps = want.len() - 1;
        let o = Command::new(&py)
            .arg(common::root().join("tests/fmi_libcosim.py"))
            .arg(&fmus)
            .arg(steps.to_string())
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "libcosim: {}", common::stderr(&o));
        let got: Vec<serde_json::Value> = common::stdout(&o)
            .lines()
            .filter(|l| l.starts_with('{'))
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(got.len(), steps, "{profile}");
        for g in &got {
            let k = g["step"].as_u64().unwrap() as usize;
            assert_same_plant(g, &want[k], &format!("libcosim, {profile}, step {k}"));
        }
    }
}

#[test]
fn fmu_export_names_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f");
    let o = export_node("rudder", &out, "unrep-30s", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    let e = common::stderr(&o);
    assert!(
        e.contains("plant, disturbance, sensor, controller") && e.contains("or all"),
        "{e}"
    );
    assert!(!out.exists());
    let o = export_node(
        "controller",
        &out,
        "unrep-30s",
        &["--controller", "external"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(!out.exists());
}

/// docs/fmi.md's example runs as documented: libcosim steps the exported
/// FMUs and matplotlib plots the sensor FMU's lateral separation.
#[test]
fn the_documented_libcosim_example_plots_the_lateral_separation() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = dir.path().join("fmus");
    let o = export(&fmus, "unrep-30s");
    assert!(o.status.success(), "{}", common::stderr(&o));
    let py = common::python_with(&["fmpy", "libcosimpy", "matplotlib"]);
    let png = dir.path().join("lateral.png");
    let o = Command::new(&py)
        .arg(common::root().join("docs/examples/fmi_libcosim_lateral.py"))
        .arg(&fmus)
        .arg(&png)
        .arg("30")
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    // The sensor's last sample is the measured lateral separation at 29.95 s.
    let s = load_scenario(&common::scenario("unrep-30s"), None, None).unwrap();
    let mut r = unrep_sim::InProcess::new(&s).unwrap();
    let mut last = 0.0;
    for _ in 0..s.steps() {
        last = r.step().unwrap()[1].sensor.sep_lat_ft;
    }
    let out = common::stdout(&o);
    assert!(
        out.contains(&format!("last {last:.1} ft at t = 29.9 s")),
        "{out} vs {last}"
    );
}

/// The conning officer exported as an FMU and imported as the controller
/// of a zenoh run gives the native run's state hash.
#[test]
fn the_exported_controller_fmu_as_a_run_node_gives_the_native_state_hash() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = dir.path().join("fmus");
    let o = export_node("controller", &fmus, "unrep-30s", &[]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let native = dir.path().join("native");
    let o = common::unrep(&[
        "run",
        common::scenario("unrep-30s").to_str().unwrap(),
        "--inproc",
        "--out",
        native.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = dir.path().join("fmu-run");
    let fmu = format!("fmu:{}", fmus.join("unrep_controller.fmu").display());
    let o = common::unrep(&[
        "run",
        common::scenario("unrep-30s").to_str().unwrap(),
        "--controller",
        &fmu,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(common::summary_hash(&out), common::summary_hash(&native));
    let log = std::fs::read_to_string(out.join("logs/controller.log")).unwrap();
    assert!(log.contains("the FMU"), "{log}");

    // kill -9 of the FMU's process 4 s into a 10 s (3x real time) run: it
    // is restarted from its last snapshot (the FMU's serialised state) and
    // the run still gives the native hash.
    let out = dir.path().join("fmu-killed");
    let run_id = format!("fmukill{}", std::process::id());
    let child = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(common::scenario("unrep-30s"))
        .args(["--controller", &fmu, "--realtime", "3", "--run-id", &run_id])
        .arg("--out")
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let pid = loop {
        if let Some(p) = common::node_pid(&run_id, "controller") {
            if t0.elapsed() > std::time::Duration::from_secs(4) {
                break p;
            }
        }
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(30),
            "no controller process"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert!(Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    let err = common::stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("restarting it, from its snapshot"), "{err}");
    assert_eq!(common::summary_hash(&out), common::summary_hash(&native));
}

/// A controller written in Python with pythonfmu (a heading-and-speed law
/// of the test's own, tests/fmu_heading_speed.py) holds unrep-calm over
/// zenoh; the same FMU made to raise fails the run naming the controller,
/// the simulated time and the FMU's error.
#[test]
fn a_pythonfmu_controller_reaches_station_and_a_raising_one_fails_the_run() {
    let py = common::python_with(&["pythonfmu"]);
    let dir = tempfile::tempdir().unwrap();
    let site = String::from_utf8(
        Command::new(&py)
            .args(["-c", "import site; print(site.getsitepackages()[0])"])
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    let build = |script: &Path| {
        let o = Command::new(&py)
            .args(["-m", "pythonfmu", "build", "-f"])
            .arg(script)
            .arg("--dest")
            .arg(dir.path())
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "pythonfmu: {}", common::stderr(&o));
    };
    let good = common::root().join("tests/fmu_heading_speed.py");
    build(&good);
    let text = std::fs::read_to_string(&good).unwrap();
    let raising = dir.path().join("raising.py");
    std::fs::write(
        &raising,
        text.replace("    RAISE_AT_S = None", "    RAISE_AT_S = 5.0")
            .replace("class HeadingSpeed(", "class Raising("),
    )
    .unwrap();
    build(&raising);
    let run = |fmu: &str, out: &Path| {
        Command::new(env!("CARGO_BIN_EXE_unrep"))
            .args(["run"])
            .arg(common::scenario("unrep-calm"))
            .arg("--controller")
            .arg(format!("fmu:{}", dir.path().join(fmu).display()))
            .arg("--out")
            .arg(out)
            .env("PYTHONPATH", site.trim())
            .env("UNREP_PYTHON", &py)
            .output()
            .unwrap()
    };
    let out = dir.path().join("good");
    let o = run("HeadingSpeed.fmu", &out);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let s = common::summary(&out);
    assert!(
        s["time_to_station_s"].as_f64().is_some(),
        "never on station: {s}"
    );
    let o = run("Raising.fmu", &dir.path().join("bad"));
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let e = common::stderr(&o);
    for want in [
        "controller",
        "t = 5.05 s",
        "deliberate failure of the test FMU",
    ] {
        assert!(e.contains(want), "{want}: {e}");
    }
}
