//! # unrep-sim: a run without a transport
//!
//! - [`runner`]: every node model in one process, stepped in lockstep with
//!   the data flow of docs/protocol.md ([`unrep_msgs::flow`]);
//! - [`summary`]: what a run's outputs mean: one [`summary::Row`] per step
//!   (true separations, clearance between the outlines), the collision that
//!   ends a run, the metrics of summary.json and the verdict against the
//!   scenario's `[criteria]`.
//!
//! Every runner (this one, the zenoh launcher, replay) observes steps with
//! the same [`Observer`], so a run's figures do not depend on its transport.

pub mod observe;
pub mod record;
pub mod runner;
pub mod ships;
pub mod steady;
pub mod summary;

pub use observe::{Observer, Stats};
pub use record::{PairReport, RunRecord, ShipReport};
pub use runner::InProcess;
pub use summary::{Collision, Metrics, Row};

use unrep_msgs::{NodeError, ResolvedScenario, StepOutputs};

/// Loads a scenario (every file, every field) and checks what only the
/// hulls can tell (overlap at start and station, speeds the ship can make):
/// all-or-nothing, errors name file, field, value and limit.
pub fn load_scenario(
    path: &std::path::Path,
    profile: Option<unrep_msgs::Profile>,
    seed: Option<u64>,
) -> Result<ResolvedScenario, unrep_msgs::config::ConfigError> {
    let s = unrep_msgs::config::load_scenario(path, profile, seed)?;
    unrep_plant::sanity::check_ships(&s)?;
    Ok(s)
}

/// Runs a scenario to its end in one process, or to the step where two
/// hulls touch (`collision`).
pub fn run_inproc(s: &ResolvedScenario) -> Result<RunRecord, NodeError> {
    run_observed(s, |_, _| {})
}

/// [`run_inproc`], handing each step's outputs (every ship's, in the run's
/// order) to `observe`.
pub fn run_observed(
    s: &ResolvedScenario,
    mut observe: impl FnMut(u64, &[StepOutputs]),
) -> Result<RunRecord, NodeError> {
    run_checkpointed(s, |k, out, _| observe(k, out))
}

/// [`run_observed`], handing the runner too: what it can give between
/// steps (its nodes' snapshots) is the observer's to take.
pub fn run_checkpointed(
    s: &ResolvedScenario,
    observe: impl FnMut(u64, &[StepOutputs], &InProcess),
) -> Result<RunRecord, NodeError> {
    drive(s, InProcess::new(s)?, observe)
}

/// [`run_observed`] with the controllers of some ships plugged in from
/// outside ([`runner::InProcess::with_plugs`]; python/ plugs Python objects).
pub fn run_plugged(
    s: &ResolvedScenario,
    plugs: std::collections::BTreeMap<usize, Box<dyn ships::Plug>>,
    mut observe: impl FnMut(u64, &[StepOutputs]),
) -> Result<RunRecord, NodeError> {
    drive(s, InProcess::with_plugs(s, plugs)?, |k, out, _| {
        observe(k, out)
    })
}

/// Steps `run` of `s` to its end (or a collision), observing every step.
fn drive(
    s: &ResolvedScenario,
    mut run: InProcess,
    mut observe: impl FnMut(u64, &[StepOutputs], &InProcess),
) -> Result<RunRecord, NodeError> {
    let mut stats = Stats::new(s);
    for k in 0..=s.steps() {
        run.step()?;
        let out = run.last();
        observe(k, out, &run);
        if stats.push(k, out) {
            break;
        }
    }
    Ok(stats.finish(run.next_step(), run.state_hash()))
}
