//! Continuing a logged run from its snapshots (`unrep resume`, `unrep run
//! --from`): which step to continue at, what every node restores, and what
//! the launcher completes from the parent's log (docs/protocol.md,
//! "Resuming").
//!
//! A step C is a place to continue at when the log holds, for every compute
//! node, its snapshot before C and every output before C. Then each node
//! restores its state, holds its upstreams' outputs current at C - 1 (the
//! logged ones), and computes from its first step at or after C: it can
//! neither see an input twice (nothing before C is sent again) nor miss
//! one (every output at or after C is computed by the resumed run).

use crate::replay::Log;
use anyhow::bail;
use std::collections::BTreeMap;
use std::path::Path;
use unrep_msgs::control::Resume;
use unrep_msgs::flow::{current_step, node_names, period_of};
use unrep_msgs::ResolvedScenario;

/// A run continued from a log: what the nodes restore, and the parent's
/// outputs of every step before (which the launcher completes first, so
/// that the state hash and the summary cover the whole run).
#[derive(Debug, Clone)]
pub struct Continuation {
    pub resume: Resume,
    pub scenario: ResolvedScenario,
    pub history: Vec<(String, Vec<u8>)>,
}

impl Continuation {
    /// The parent's outputs before the resumed step, as (node, JSON).
    pub fn history(&self) -> impl Iterator<Item = (&str, &[u8])> {
        self.history.iter().map(|(n, b)| (n.as_str(), b.as_slice()))
    }
}

/// Whether the log holds every output of every node before step `c`.
fn outputs_before(log: &Log, s: &ResolvedScenario, c: u64) -> bool {
    node_names(s).iter().all(|n| {
        let p = period_of(s, n);
        let want = c.div_ceil(p);
        let have = log
            .outputs
            .range((n.to_string(), 0)..(n.to_string(), c))
            .count() as u64;
        have == want
    })
}

/// The latest step at or before `at` (and at least 1) a run logged in
/// `log` can continue at, if any.
pub fn resume_point(log: &Log, at: u64) -> Option<u64> {
    let mut by_step: BTreeMap<u64, usize> = BTreeMap::new();
    for (_, k) in log.snapshots.keys() {
        *by_step.entry(*k).or_default() += 1;
    }
    by_step
        .range(1..=at)
        .rev()
        .filter(|(_, n)| **n == node_names(&log.scenario).len())
        .map(|(k, _)| *k)
        .find(|k| outputs_before(log, &log.scenario, *k))
}

/// The continuation of the run in `log` (read from `path`) at the latest
/// step at or before `at` where every node has a snapshot and the log every
/// output before it. None of that: an error saying what is missing.
pub fn continuation(log: &Log, path: &Path, at: u64) -> anyhow::Result<Continuation> {
    let last = log.scenario.steps();
    let Some(c) = resume_point(log, at.min(last + 1)) else {
        let nodes: Vec<&str> = node_names(&log.scenario)
            .into_iter()
            .filter(|n| !log.snapshots.keys().any(|(m, _)| m == n))
            .collect();
        if !nodes.is_empty() {
            bail!(
                "{}: no snapshot of {nodes:?} (an external node, or a log written before snapshots)",
                path.display()
            );
        }
        bail!(
            "{}: no step at or before {at} with a snapshot of every node and every output before it",
            path.display()
        );
    };
    if c > last {
        bail!(
            "{}: the run is complete ({} steps): nothing to resume",
            path.display(),
            last + 1
        );
    }
    Ok(continuation_at(log, path, c))
}

/// Every node's state at step `c`, a [`resume_point`] of `log`.
pub fn snapshots_at(log: &Log, c: u64) -> BTreeMap<String, serde_json::Value> {
    node_names(&log.scenario)
        .iter()
        .map(|n| {
            (
                n.to_string(),
                log.snapshots[&(n.to_string(), c)].state.clone(),
            )
        })
        .collect()
}

/// The continuation of the run in `log` (read from `path`) at step `c`, a
/// [`resume_point`] of it.
pub fn continuation_at(log: &Log, path: &Path, c: u64) -> Continuation {
    let s = &log.scenario;
    let snapshots = snapshots_at(log, c);
    let held = node_names(s)
        .iter()
        .map(|n| {
            let k = current_step(c - 1, period_of(s, n));
            let bytes = &log.outputs[&(n.to_string(), k)].1;
            (n.to_string(), String::from_utf8_lossy(bytes).into_owned())
        })
        .collect();
    let history = log
        .outputs
        .iter()
        .filter(|((_, k), _)| *k < c)
        .map(|((n, _), (_, b))| (n.clone(), b.clone()))
        .collect();
    let parent = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    Continuation {
        resume: Resume {
            parent: parent.display().to_string(),
            step: c,
            snapshots,
            held,
            catch_up_to: 0,
        },
        scenario: s.clone(),
        history,
    }
}
