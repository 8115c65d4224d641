//! # unrep: the command-line tool
//!
//! The binary (src/main.rs) parses arguments and wires files and exit
//! codes; the commands are here and in the crates below:
//!
//! - [`cli`]: the subcommands, their arguments and help;
//! - [`commands`]: one function per subcommand; [`run`]: `unrep run` and
//!   `unrep resume`, the one run path of every scenario;
//! - [`failure`]: exit codes, bad input, JSON out;
//! - [`results`]: summary.json and the plots a run leaves;
//! - [`report`]: what summary.json holds;
//! - [`fork`], [`play`]: forks of logged runs, a log streamed to Foxglove;
//! - [`bench`]: what lockstep over zenoh costs;
//! - [`certs`]: credentials of a secured run;
//! - [`output`]: all-or-nothing output directories.
//!
//! Layers, each depending only on those above it: `unrep-msgs` (the
//! contract) -> the node models -> `unrep-sim` (a run in one process) and
//! `unrep-bus` (the zenoh transport) -> `unrep-orchestra` (the processes of
//! a run) and `unrep-analysis` (campaigns, sweeps, envelopes, manoeuvring
//! trials, figures, shards) -> this crate. docs/architecture.md draws the map.

pub mod bench;
pub mod certs;
pub mod cli;
pub mod commands;
pub mod failure;
pub mod floor;
pub mod fmu;
pub mod fork;
pub mod output;
pub mod play;
pub mod report;
pub mod results;
pub mod run;

// The crates below under the names this crate's users (and its tests) know.
pub use unrep_analysis::{campaign, envelope, figures, maneuver, plots, shard, sweep};
pub use unrep_bus as bus;
pub use unrep_orchestra::{launcher, node_host, recorder_host, replay};
pub use unrep_sim::{load_scenario, run_inproc, runner, summary, Observer, RunRecord};

/// One channel of each schema a log carries.
const SCHEMA_TOPICS: [unrep_recorder::Topic; 11] = {
    use unrep_recorder::Topic::*;
    [
        Node("plant"),
        Node("disturbance"),
        Node("sensor"),
        Node("controller"),
        Snapshot("plant"),
        Fix("supply"),
        Station(""),
        Control,
        Transforms,
        SceneShips,
        NmeaOut(""),
    ]
};

/// The JSON schemas of the contract, as (file name, pretty JSON): the four
/// node messages, the control messages, and the log's LocationFix.
pub fn schema_files() -> Vec<(String, String)> {
    fn pretty(text: &str) -> String {
        let v: serde_json::Value = serde_json::from_str(text).expect("schema is JSON");
        serde_json::to_string_pretty(&v).expect("json") + "\n"
    }
    let mut out: Vec<(String, String)> = SCHEMA_TOPICS
        .iter()
        .map(|t| {
            let (name, schema) = t.schema();
            (format!("{name}.json"), pretty(&schema))
        })
        .collect();
    out.sort();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn docs_schemas_match_the_contract() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schemas");
        for (file, text) in super::schema_files() {
            let on_disk = std::fs::read_to_string(dir.join(&file)).unwrap_or_default();
            assert_eq!(
                on_disk, text,
                "docs/schemas/{file} is stale: run `unrep schemas`"
            );
        }
    }
}
