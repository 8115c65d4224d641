//! Issue 33 (its first part): unrep as a Python library. The package in
//! python/ (PyO3, abi3) is built by maturin from PyPI into a wheel, the
//! wheel installed into the tests' virtual environment, and the package's
//! pytest suite (python/tests) uses it as a notebook would, each figure
//! against a second method (docs/python.md, "Tests"): the CLI's
//! summary.json, hashes and JSON, Python's mcap reader, the station
//! geometry, and the same Python controller as an external process over
//! zenoh (run here first). It ends with the design-study notebook,
//! executed by nbclient.

mod common;
use std::process::Command;

/// unrep-full with nodes/controller-py's external controller over zenoh
/// (as tests/hil.rs runs unrep-calm): its summary.json (run.mcap beside it).
fn external_run(py: &std::path::Path, dir: &std::path::Path) -> std::path::PathBuf {
    let out = dir.join("external");
    let (o, c, _) = common::run_with_python_controller(py, "unrep-full", &out, "py-lib");
    assert!(
        o.status.success() && c.status.success(),
        "run: {}\ncontroller: {}",
        common::stderr(&o),
        common::stderr(&c)
    );
    out.join("summary.json")
}

#[test]
fn the_python_package_runs_scenarios_in_process_and_reads_their_logs() {
    let py = common::python_with(&[
        "maturin==1.16.0",
        "numpy",
        "mcap",
        "pandas",
        "eclipse-zenoh==1.10.2",
        "tqdm",
        "nbclient",
        "ipykernel",
        "matplotlib",
        "pytest",
    ]);
    let bin = py.parent().unwrap();
    let root = common::root();
    install_wheel(&py);
    let dir = tempfile::tempdir().unwrap();
    let external = external_run(&py, dir.path());
    let o = Command::new(&py)
        .args(["-m", "pytest", "-q", "-rA", "-p", "no:cacheprovider"])
        .arg(root.join("python/tests"))
        .env("UNREP_CLI", env!("CARGO_BIN_EXE_unrep"))
        .env("UNREP_EXTERNAL", &external)
        .env("PATH", path_with(bin))
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "pytest: {}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let out = common::stdout(&o);
    let last = out.lines().last().unwrap_or_default();
    assert!(
        last.contains(" passed") && !last.contains("failed"),
        "{out}"
    );
    eprintln!("{last}");
}

/// The package built by maturin into a wheel (abi3) and installed into the
/// venv of `py`.
fn install_wheel(py: &std::path::Path) {
    let bin = py.parent().unwrap();
    let root = common::root();
    // In the workspace's target folder and the tests' profile: the wheel
    // links the crates this test build compiled (only pyo3 and the module
    // are built again, for the extension module's settings).
    let wheels = root.join("target/wheels-test");
    let _ = std::fs::remove_dir_all(&wheels);
    let o = Command::new(bin.join("maturin"))
        .args(["build", "--profile", "dev", "--skip-auditwheel", "-m"])
        .arg(root.join("python/Cargo.toml"))
        .arg("-o")
        .arg(&wheels)
        .arg("--interpreter")
        .arg(py)
        .output()
        .unwrap();
    assert!(o.status.success(), "maturin: {}", common::stderr(&o));
    let wheel = std::fs::read_dir(&wheels)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .expect("a wheel");
    let name = wheel.file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.contains("abi3"), "an abi3 wheel: {name}");
    let o = Command::new(py)
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--force-reinstall",
            "--no-deps",
        ])
        .arg(&wheel)
        .output()
        .unwrap();
    assert!(o.status.success(), "pip: {}", common::stderr(&o));
}

/// PATH with the virtual environment's bin first (the kernel nbclient starts).
fn path_with(bin: &std::path::Path) -> std::ffi::OsString {
    let mut v = vec![bin.to_path_buf()];
    v.extend(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    ));
    std::env::join_paths(v).unwrap()
}
