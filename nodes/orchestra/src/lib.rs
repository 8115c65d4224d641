//! # unrep-orchestra: the processes of a run
//!
//! - [`launcher`]: `unrep run` over zenoh: the [`launcher::machine`] decides
//!   (joining, running, holding for a partition, stopping, finished,
//!   failed) and the tokio driver around it spawns the processes and moves
//!   events and actions;
//! - [`node_host`]: a compute node as a process ([`node_core::NodeCore`]
//!   steps it, the host loop moves its inputs and outputs); [`join`]: how
//!   every process joins its run;
//! - [`recorder_host`]: the recorder as a process ([`recorder_host::Recording`]
//!   decides what goes into the log); [`log_parts`]: the parts a restarted
//!   recorder writes, and their merge;
//! - [`nmea_host`]: the NMEA 0183 / AIS bridge as a process (devices in and out);
//! - [`replay`]: `unrep verify` and `unrep replay` of logged runs (and
//!   reading logs, with their chain of parents);
//! - [`resume`]: where a logged run can continue, and what it restores;
//! - [`store`]: received outputs, validated against the run's clock;
//! - [`children`]: processes started and reaped;
//! - [`logging`]: one tracing subscriber per process.
//!
//! Depends on the transport (`unrep-bus`), the simulation without it
//! (`unrep-sim`) and the node models; nothing below depends on it.

pub mod children;
pub mod join;
pub mod launcher;
pub mod log_parts;
pub mod logging;
pub mod nmea_host;
pub mod nmea_queue;
pub mod node_core;
pub mod node_host;
pub mod recorder_host;
pub mod replay;
pub mod resume;
pub mod store;

/// What the unit tests of this crate share: a shipped scenario made short,
/// and node outputs as they travel.
#[cfg(test)]
pub(crate) mod testing {
    use unrep_msgs::flow::Msg;
    use unrep_msgs::{ResolvedScenario, StepOutputs};

    /// config/scenarios/`name`.toml, `duration_s` long.
    pub fn scenario(name: &str, duration_s: f64) -> ResolvedScenario {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../config/scenarios/{name}.toml"));
        let mut s = unrep_msgs::config::load_scenario(&path, None, None).unwrap();
        s.scenario.duration_s = duration_s;
        s
    }

    /// `node`'s output in `out`, as JSON.
    pub fn bytes(node: &str, out: &StepOutputs) -> Vec<u8> {
        Msg::of(node, out).unwrap().encode()
    }
}
