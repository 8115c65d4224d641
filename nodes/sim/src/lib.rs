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

pub mod group;
pub mod runner;
pub mod summary;

pub use runner::InProcess;
pub use summary::{Collision, Metrics, Observer, Row};

use unrep_msgs::{NodeError, ResolvedScenario};

/// Loads a scenario (every file, every field) and checks what only the
/// hulls can tell (overlap at start and station, speeds the ship can make):
/// all-or-nothing, errors name file, field, value and limit.
pub fn load_scenario(
    path: &std::path::Path,
    profile: Option<unrep_msgs::Profile>,
    seed: Option<u64>,
) -> Result<ResolvedScenario, unrep_msgs::config::ConfigError> {
    let s = unrep_msgs::config::load_scenario(path, profile, seed)?;
    if s.is_group() {
        unrep_plant::sanity::check_group(&s)?;
    } else {
        unrep_plant::sanity::check(&s)?;
    }
    Ok(s)
}

/// What a run produced, whatever ran it.
pub struct RunRecord {
    /// The rows for the plots: every step's up to [`summary::MAX_PLOT_ROWS`],
    /// evenly thinned beyond, and the last.
    pub rows: Vec<Row>,
    pub metrics: Metrics,
    pub state_hash: String,
    pub steps: u64,
}

/// Runs a scenario to its end in one process, or to the step where the
/// hulls touch (`metrics.collision`).
pub fn run_inproc(s: &ResolvedScenario) -> Result<RunRecord, NodeError> {
    let steps = s.steps() + 1; // steps 0..=N: the state at t = 0 and at every base step to the end
    let mut r = InProcess::new(s)?;
    let observer = Observer::new(s);
    let mut tracker = summary::Tracker::new(s);
    let mut collision = None;
    for _ in 0..steps {
        let row = observer.row(r.step()?);
        tracker.push(row);
        if let Some(c) = observer.collision(&row) {
            collision = Some(c);
            break;
        }
    }
    let n = tracker.rows() as u64;
    let (metrics, rows) = tracker.finish(collision);
    Ok(RunRecord {
        metrics,
        state_hash: r.state_hash(),
        steps: n,
        rows,
    })
}
