//! Helpers shared by the end-to-end tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

pub fn hull() -> PathBuf {
    root().join("config/hulls/rds2010.toml")
}

pub fn scenario(name: &str) -> PathBuf {
    root().join(format!("config/scenarios/{name}.toml"))
}

/// Runs the `unrep` binary with `args`.
pub fn unrep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_unrep"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("unrep runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
