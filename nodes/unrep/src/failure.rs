//! How a command fails (the exit code and message) and the small helpers
//! every command shares: bad input, JSON out, controllers that run in process.

use anyhow::Context;
use std::path::Path;
use unrep_msgs::config;

/// Exit code for bad input (files, fields, values).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that failed (a node diverged, crashed or hung).
pub const EXIT_RUN_FAILED: u8 = 1;

/// A failure with its exit code.
pub struct Failure {
    pub code: u8,
    pub err: anyhow::Error,
}

impl From<config::ConfigError> for Failure {
    fn from(e: config::ConfigError) -> Self {
        Failure {
            code: EXIT_BAD_INPUT,
            err: e.into(),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(err: anyhow::Error) -> Self {
        Failure {
            code: EXIT_RUN_FAILED,
            err,
        }
    }
}

/// Bad input: exit code 2.
pub fn bad(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: EXIT_BAD_INPUT,
        err: anyhow::anyhow!("{e:#}"),
    }
}

/// What a command returns.
pub type Done = Result<(), Failure>;

pub fn write_json(path: &Path, v: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

pub fn print_json(v: &impl serde::Serialize) -> Done {
    println!(
        "{}",
        serde_json::to_string_pretty(v).map_err(anyhow::Error::from)?
    );
    Ok(())
}

/// Controllers that run in process.
use unrep_msgs::IN_PROCESS_CONTROLLERS as INPROC_CONTROLLERS;

/// Bad input unless every ship with nodes has a controller this process
/// can run (a built-in one, or the control ship's autopilot), naming the
/// first that has not.
pub fn ships_in_process(s: &unrep_msgs::ResolvedScenario) -> Result<(), Failure> {
    let runs_here = |c: &str| INPROC_CONTROLLERS.contains(&c) || c == unrep_msgs::config::AUTOPILOT;
    match s
        .ships
        .iter()
        .find(|x| x.has_nodes() && !runs_here(&x.controller))
    {
        None => Ok(()),
        Some(x) => Err(bad(format!(
            "ship `{}`'s controller is `{}`, which runs as a process of its own: name an in-process one with --controller (known: {})",
            x.name(),
            x.controller,
            INPROC_CONTROLLERS.join(", ")
        ))),
    }
}

/// Bad input unless controller `c` (given as `what`) has a model this
/// process can run.
pub fn in_process(what: &str, c: &str) -> Result<(), Failure> {
    if INPROC_CONTROLLERS.contains(&c) {
        return Ok(());
    }
    Err(bad(format!(
        "{what}: `{c}` cannot run in process (known: {})",
        INPROC_CONTROLLERS.join(", ")
    )))
}
