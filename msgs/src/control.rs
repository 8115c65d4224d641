//! The control messages of a run over a transport (docs/protocol.md): what
//! the launcher tells every process and what a failed node reports. They
//! travel as JSON on `ctl/*` keys; node outputs travel as [`crate::flow::Msg`].

use crate::{ResolvedScenario, MSGS_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The recorder's member name (the compute nodes are [`crate::NODE_NAMES`]).
pub const RECORDER: &str = "recorder";

/// Sent by the launcher once every declared member has joined.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// Message contract version ([`MSGS_VERSION`]); a node of another version refuses to run.
    pub msgs_version: u32,
    pub program_version: String,
    pub run_id: String,
    pub scenario: ResolvedScenario,
    /// Every member of the run (compute nodes and the recorder).
    pub members: Vec<String>,
    /// How long a node waits for one input before it gives up [ms].
    pub input_timeout_ms: u64,
    /// Real-time pacing factor: nodes compute a step only once the launcher
    /// has granted it on `ctl/grant` (None: as fast as lockstep allows).
    #[serde(default)]
    pub realtime: Option<f64>,
    /// A run continued from a log's snapshots (None: from step 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume: Option<Resume>,
    /// A start for one restarted node only (the others ignore it): the
    /// node, which restores `resume` (at step 0 without a snapshot: from the start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restart_of: Option<String>,
    /// A member restarted after the run was stopped (its recorder, which
    /// then only finishes its part of the log): the stop it missed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<Stop>,
}

impl Start {
    pub fn new(
        run_id: &str,
        scenario: &ResolvedScenario,
        members: Vec<String>,
        input_timeout_ms: u64,
        realtime: Option<f64>,
    ) -> Start {
        Start {
            msgs_version: MSGS_VERSION,
            program_version: env!("CARGO_PKG_VERSION").to_string(),
            run_id: run_id.to_string(),
            scenario: scenario.clone(),
            members,
            input_timeout_ms,
            realtime,
            resume: None,
            restart_of: None,
            stopped: None,
        }
    }
}

/// Why a node wrote a snapshot.
pub const SNAP_CHECKPOINT: &str = "checkpoint";
pub const SNAP_END: &str = "end";
pub const SNAP_STOPPED: &str = "stopped";

/// A node's state at a step boundary (docs/protocol.md, "Snapshots"): sent
/// on `snap/<node>`, logged on `/snapshot/<node>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NodeSnapshot {
    pub node: String,
    /// The next step the node computes: `state` is the node after every
    /// step before this one.
    pub step: u64,
    /// Simulated time of `step` [s].
    pub t_s: f64,
    /// `checkpoint` (every `[checkpoint] every_s`), `end` (after the last
    /// step) or `stopped` (the run was interrupted).
    pub reason: String,
    /// The node's [`crate::Snapshot::save`].
    pub state: serde_json::Value,
}

/// Where a run continues another (`unrep resume`, `unrep run --from`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resume {
    /// The log this run continues.
    pub parent: String,
    /// The first step this run computes; the parent's log holds every step before it.
    pub step: u64,
    /// Each compute node's state before `step` ([`NodeSnapshot::state`]).
    pub snapshots: BTreeMap<String, serde_json::Value>,
    /// Each compute node's output current at `step - 1`, as logged (JSON
    /// text): what its downstream nodes read at `step`. For a restarted
    /// node, those the launcher kept at its checkpoint (its producers may
    /// have died too, their history with them); the rest it asks the other
    /// nodes' history for.
    pub held: BTreeMap<String, String>,
    /// A restarted node: the run has outputs up to this step already, so
    /// the node asks for its inputs at once instead of waiting for them.
    #[serde(default)]
    pub catch_up_to: u64,
}

/// Real-time pacing: every step up to `until_step` may be computed.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grant {
    pub until_step: u64,
}

/// Sent by the launcher at the end of a run (or when it fails).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stop {
    pub ok: bool,
    pub reason: String,
    /// A run that ended before its duration (the hulls touched): its last
    /// completed step; every output after it will never exist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_step: Option<u64>,
}

/// Sent by a node whose step failed, just before it exits.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Failed {
    pub node: String,
    pub message: String,
}
