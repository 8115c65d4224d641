//! # unrep: the command-line tool
//!
//! The binary (src/main.rs) parses arguments and wires files and exit
//! codes; the commands are here and in the crates below:
//!
//! - [`cli`]: the subcommands, their arguments and help;
//! - [`commands`]: one function per subcommand;
//! - [`report`]: what summary.json holds;
//! - [`figures`]: the PNG figures of a run, drawn with [`plots`];
//! - [`campaign`]: many seeds, several controllers;
//! - [`envelope`]: the UNREP capability plot;
//! - [`maneuver`]: turning circle, zig-zag and the IMO MSC.137(76) criteria;
//! - [`bench`]: what lockstep over zenoh costs;
//! - [`certs`]: credentials of a secured run;
//! - [`output`]: all-or-nothing output directories.
//!
//! Layers, each depending only on those above it: `unrep-msgs` (the
//! contract) -> the node models -> `unrep-sim` (a run in one process) and
//! `unrep-bus` (the zenoh transport) -> `unrep-orchestra` (the processes of
//! a run) -> this crate. docs/architecture.md draws the map.

pub mod bench;
pub mod campaign;
pub mod certs;
pub mod cli;
pub mod commands;
pub mod envelope;
pub mod figures;
pub mod fmu;
pub mod fork;
pub mod maneuver;
pub mod output;
pub mod play;
pub mod plots;
pub mod report;
pub mod shard;
pub mod sweep;

// The crates below under the names this crate's users (and its tests) know.
pub use unrep_bus as bus;
pub use unrep_orchestra::{launcher, node_host, recorder_host, replay};
pub use unrep_sim::{load_scenario, run_inproc, runner, summary, Observer, RunRecord};

/// The JSON schemas of the contract, as (file name, pretty JSON): the four
/// node messages, the control messages, and the log's LocationFix.
pub fn schema_files() -> Vec<(String, String)> {
    fn pretty(text: &str) -> String {
        let v: serde_json::Value = serde_json::from_str(text).expect("schema is JSON");
        serde_json::to_string_pretty(&v).expect("json") + "\n"
    }
    let mut out: Vec<(String, String)> = unrep_recorder::Topic::ALL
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
