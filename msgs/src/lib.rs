//! # unrep-msgs: the one message contract
//!
//! Everything two nodes must agree on lives here and nowhere else:
//! - [`time`]: integer simulated time ([`SimTime`], [`Clock`]);
//! - [`messages`]: the output of each node, units in every field name;
//! - [`config`]: hull and scenario files, loaded all-or-nothing;
//! - [`flow`]: the lockstep data flow (who reads whom, periods, [`flow::Msg`]);
//! - [`control`]: the control messages of a run over a transport;
//! - [`Node`]: the call sequence every node model implements;
//! - [`geo`]: the run on the earth (WGS-84 positions, UTC);
//! - [`geometry`]: the supply ship's motion and the separations derived from it;
//! - [`StateHash`]: the run fingerprint over every output's bit pattern.

pub mod config;
pub mod control;
pub mod flow;
pub mod geo;
pub mod geometry;

pub mod messages;
pub mod rng;
pub mod time;

pub use config::{Profile, ResolvedScenario};
pub use messages::*;
pub use time::{Clock, SimTime};

use sha2::{Digest, Sha256};

/// Controllers a scenario may name: the thesis's conning officer, the
/// station keeper (docs/controllers.md), `external` (a controller process
/// started separately, in any language, that speaks this contract), or
/// `nmea` (a device that steers through the NMEA 0183 bridge, docs/hil.md).
pub const CONTROLLERS: &[&str] = &[
    "conning-officer",
    "station-keeper",
    "lqg",
    "external",
    "nmea",
];

/// The controllers that run in process (every one of [`CONTROLLERS`] but
/// `external` and `nmea`, which are other programs).
pub const IN_PROCESS_CONTROLLERS: &[&str] = &["conning-officer", "station-keeper", "lqg"];

/// The names of the nodes, in hash and data-flow order.
pub const NODE_NAMES: [&str; 4] = ["plant", "disturbance", "sensor", "controller"];

/// A failure inside a node's step: always fatal for the run. The runner adds
/// nothing but the node name and the simulated time, so the message names both.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("node `{node}` failed at t = {t_s:.2} s (step {step}): {reason}")]
pub struct NodeError {
    pub node: &'static str,
    pub step: u64,
    pub t_s: f64,
    pub reason: String,
}

impl NodeError {
    pub fn new(node: &'static str, time: SimTime, reason: impl Into<String>) -> Self {
        NodeError {
            node,
            step: time.step,
            t_s: time.t_s(),
            reason: reason.into(),
        }
    }
}

/// A node model: pure and deterministic.
///
/// Call sequence:
/// 1. `new(&ResolvedScenario)` (each node's own constructor): configure from the scenario;
///    randomness is seeded from the scenario's seed only.
/// 2. `step(t_0, inputs_0)`, `step(t_1, inputs_1)`, ... in step order, once per period.
///    `inputs_k` are the latest outputs of the node's upstream nodes from
///    step k-1 or earlier (Jacobi coupling, docs/protocol.md); at step 0 they
///    are [`initial_messages`].
///
/// `step` does no I/O and reads no clock: the same inputs give the same
/// outputs, bit for bit, in-process or behind zenoh.
pub trait Node {
    /// Node name, as in [`NODE_NAMES`].
    const NAME: &'static str;
    type Input: 'static;
    type Output: Fields;
    /// Computes the node's output at `time` from inputs of the previous step.
    fn step(&mut self, time: SimTime, input: &Self::Input) -> Result<Self::Output, NodeError>;
}

/// A node's complete state at a step boundary (docs/protocol.md,
/// "Snapshots"): what a fresh node of the same scenario needs so that its
/// outputs from the next step on are bit-identical to the node that saved
/// it. Everything the node rebuilds from the scenario (derivatives, tables,
/// gains) stays out; what its steps change (integrator state, random number
/// generator, latches, filters, integrals) goes in. JSON, with every float
/// exact (`float_roundtrip`).
///
/// Call order: build the node from the scenario, `restore` the state saved
/// after step k, then `step` at k + 1 with the inputs of step k.
pub trait Snapshot {
    fn save(&self) -> serde_json::Value;
    /// Fails, naming the node, if `state` is not a state of this node.
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError>;
}

/// A snapshot that does not fit the node it is restored into.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("node `{node}`: cannot restore its snapshot: {reason}")]
pub struct SnapshotError {
    pub node: &'static str,
    pub reason: String,
}

/// Restores a serde state for `node` (the common case of [`Snapshot::restore`]).
pub fn restore_as<T: serde::de::DeserializeOwned>(
    node: &'static str,
    state: &serde_json::Value,
) -> Result<T, SnapshotError> {
    T::deserialize(state).map_err(|e| SnapshotError {
        node,
        reason: e.to_string(),
    })
}

/// The messages every node sees at step 0 (the state "before" the run):
/// the initial ship state, no disturbance, an exact measurement, and orders
/// that hold base speed with the rudder amidships.
/// The first field of `msg` that is NaN or infinite, if any.
pub fn first_non_finite(msg: &dyn Fields) -> Option<(&'static str, f64)> {
    let mut bad = None;
    msg.for_each_f64(&mut |name, x| {
        if bad.is_none() && !x.is_finite() {
            bad = Some((name, x));
        }
    });
    bad
}

/// `Ok(out)` if every field of `out` is finite, else the error naming `node`,
/// the simulated time and the field (what = "output" or "state").
pub fn finite_or_fail<T: Fields>(
    node: &'static str,
    time: SimTime,
    what: &str,
    out: T,
) -> Result<T, NodeError> {
    match first_non_finite(&out) {
        None => Ok(out),
        Some((field, v)) => Err(NodeError::new(
            node,
            time,
            format!("{what} `{field}` became {v}"),
        )),
    }
}

pub fn initial_messages(s: &ResolvedScenario) -> StepOutputs {
    let plant = geometry::initial_ship_state(s);
    let sensor = Measurement {
        time: SimTime::default(),
        sep_long_ft: s.scenario.receiver.start_sep_long_ft,
        sep_lat_ft: s.scenario.receiver.start_sep_lat_ft,
        heading_rad: plant.heading_rad,
        surge_fps: plant.surge_fps,
        yaw_rate_rad_s: 0.0,
    };
    StepOutputs {
        plant,
        disturbance: Disturbance::default(),
        sensor,
        controller: Command {
            speed_cmd_kn: s.scenario.receiver.start_speed_kn,
            heading_cmd_rad: plant.heading_rad,
            torque_cmd_lbf_ft: 0.0, // never applied: the plant ignores its inputs at step 0
            ..Command::default()
        },
    }
}

/// SHA-256 over the step index and the IEEE-754 bit pattern (little endian)
/// of every `f64` of every message, in the order of [`Fields::for_each_f64`],
/// messages in [`NODE_NAMES`] order, steps in increasing order.
#[derive(Clone, Default)]
pub struct StateHash(Sha256);

impl StateHash {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn feed(&mut self, msg: &dyn Fields) {
        self.0.update(msg.time().step.to_le_bytes());
        msg.for_each_f64(&mut |_, x| self.0.update(x.to_bits().to_le_bytes()));
    }
    pub fn feed_step(&mut self, out: &StepOutputs) {
        for m in out.each() {
            self.feed(m);
        }
    }
    pub fn hex(&self) -> String {
        self.0
            .clone()
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::Digest;

    /// A message of `n` fields, 0.5, 1.5, ... (more than a block holds).
    struct Wide(usize);
    impl Fields for Wide {
        fn time(&self) -> SimTime {
            SimTime {
                step: 77,
                t_ns: 3_850_000_000,
            }
        }
        fn for_each_f64(&self, f: &mut dyn FnMut(&'static str, f64)) {
            for i in 0..self.0 {
                f("x", i as f64 + 0.5);
            }
        }
    }

    /// The hash is SHA-256 of the bytes docs/protocol.md states, however
    /// many fields a message has (more than one SHA-256 block among them).
    #[test]
    fn the_state_hash_is_sha256_of_the_step_and_every_fields_bits() {
        for n in [0, 1, 12, 31, 32, 63, 64, 100] {
            let mut bytes = 77u64.to_le_bytes().to_vec();
            for i in 0..n {
                bytes.extend((i as f64 + 0.5).to_bits().to_le_bytes());
            }
            let want: String = sha2::Sha256::digest(&bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            let mut h = StateHash::new();
            h.feed(&Wide(n));
            assert_eq!(h.hex(), want, "{n} fields");
        }
    }
}
