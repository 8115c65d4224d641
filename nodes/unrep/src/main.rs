//! `unrep`: command-line entry point. `main` only parses arguments, wires
//! files and exit codes, and calls the library.

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use unrep::{output::Staged, summary::Summary};
use unrep_msgs::{config, Profile};

/// Exit code for bad input (files, fields, values).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that failed (a node diverged, crashed or hung).
const EXIT_RUN_FAILED: u8 = 1;

#[derive(Parser)]
#[command(
    name = "unrep",
    version,
    about = "Co-simulation of a ship's autopilot during underway replenishment (UNREP)",
    long_about = "Co-simulation of a ship's autopilot during underway replenishment (UNREP).\n\n\
The receiving ship closes from 1000 yd astern to a station 130 ft abeam of a supply ship \
and holds it in wind, seas and ship-to-ship suction (Poor 1996, NPS thesis). Plant, \
disturbance, sensor and controller are separate deterministic node models stepped in \
lockstep simulated time.\n\n\
Exit codes: 0 success, 1 the run failed (a node diverged), 2 bad input (the message names \
file, field and value)."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Print the hydrodynamic derivatives of a hull (HYDROGEN.M and CSGEN.M).
    Derive {
        /// Hull file, e.g. config/hulls/rds2010.toml.
        hull: PathBuf,
        /// Model profile: thesis-1996 (the appendix as printed) or corrected.
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run an UNREP scenario and write summary.json and plots into DIR.
    Run {
        /// Scenario file, e.g. config/scenarios/unrep-full.toml.
        scenario: PathBuf,
        /// Output directory (created if missing; files appear only when the run succeeded).
        #[arg(long)]
        out: PathBuf,
        /// Run every node in this process (the in-process runner).
        #[arg(long)]
        inproc: bool,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the scenario's model profile (thesis-1996 or corrected).
        #[arg(long)]
        profile: Option<Profile>,
    },
    /// Standard maneuvering trials of a hull.
    Maneuver {
        #[command(subcommand)]
        trial: Trial,
    },
}

#[derive(Subcommand)]
enum Trial {
    /// Turning circle: advance, transfer, tactical and steady turning diameter.
    Turning {
        hull: PathBuf,
        /// Rudder angle [deg]; positive turns to port.
        #[arg(long, default_value_t = 35.0)]
        rudder_deg: f64,
        /// Approach speed [kn].
        #[arg(long, default_value_t = 14.0)]
        speed_kn: f64,
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Write turning.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Zig-zag test: first and second overshoot angles.
    Zigzag {
        hull: PathBuf,
        /// Rudder angle and heading change of the zig-zag [deg] (10 for 10/10).
        #[arg(long, default_value_t = 10.0)]
        angle_deg: f64,
        #[arg(long, default_value_t = 14.0)]
        speed_kn: f64,
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        #[arg(long)]
        json: bool,
        /// Write zigzag.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Every IMO MSC.137(76) criterion the model can evaluate, with value, limit, margin, verdict.
    Imo {
        hull: PathBuf,
        /// Test speed [kn].
        #[arg(long, default_value_t = 14.0)]
        speed_kn: f64,
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        #[arg(long)]
        json: bool,
        /// Write turning.png and zigzag plots into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    err: anyhow::Error,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.cmd) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("unrep: error: {:#}", f.err);
            ExitCode::from(f.code)
        }
    }
}

fn write_json(path: &Path, v: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

fn dispatch(cmd: Cmd) -> Result<(), Failure> {
    match cmd {
        Cmd::Derive {
            hull,
            profile,
            json,
        } => {
            let (h, _) = config::load_hull(&hull)?;
            let d = unrep_plant::derive(&h, profile);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&d).map_err(anyhow::Error::from)?
                );
            } else {
                print!("{}", unrep::maneuver::derivatives_table(&d));
            }
            Ok(())
        }
        Cmd::Run {
            scenario,
            out,
            inproc,
            seed,
            profile,
        } => {
            let s = config::load_scenario(&scenario, profile, seed)?;
            if !inproc {
                return Err(Failure {
                    code: EXIT_BAD_INPUT,
                    err: anyhow::anyhow!(
                        "the zenoh transport is not part of this build yet; run with --inproc"
                    ),
                });
            }
            let wall = Instant::now();
            let rec = unrep::run_inproc(&s).map_err(anyhow::Error::from)?;
            let wall_s = wall.elapsed().as_secs_f64();
            let staged = Staged::new(&out)
                .with_context(|| format!("creating output directory {}", out.display()))?;
            let summary = Summary {
                scenario: s.scenario.name.clone(),
                profile: s.profile().to_string(),
                seed: s.seed(),
                dt_s: s.clock().dt_s(),
                steps: rec.steps,
                sim_time_s: rec.rows.last().map(|r| r.t_s).unwrap_or(0.0),
                transport: "inproc".into(),
                metrics: rec.metrics.clone(),
                state_hash: rec.state_hash.clone(),
                wall_s,
            };
            write_json(&staged.path().join("summary.json"), &summary)?;
            unrep::plot_run(staged.path(), &s, &rec.rows)?;
            staged.commit().context("moving results into place")?;
            println!(
                "{}",
                serde_json::to_string_pretty(&summary).map_err(anyhow::Error::from)?
            );
            Ok(())
        }
        Cmd::Maneuver { trial } => unrep::maneuver::cli(trial_args(trial)).map_err(|e| match e {
            unrep::maneuver::Error::Config(c) => Failure::from(c),
            unrep::maneuver::Error::Other(o) => Failure::from(o),
        }),
    }
}

fn trial_args(t: Trial) -> unrep::maneuver::Args {
    use unrep::maneuver::{Args, Kind};
    match t {
        Trial::Turning {
            hull,
            rudder_deg,
            speed_kn,
            profile,
            json,
            out,
        } => Args {
            kind: Kind::Turning { rudder_deg },
            hull,
            speed_kn,
            profile,
            json,
            out,
        },
        Trial::Zigzag {
            hull,
            angle_deg,
            speed_kn,
            profile,
            json,
            out,
        } => Args {
            kind: Kind::Zigzag { angle_deg },
            hull,
            speed_kn,
            profile,
            json,
            out,
        },
        Trial::Imo {
            hull,
            speed_kn,
            profile,
            json,
            out,
        } => Args {
            kind: Kind::Imo,
            hull,
            speed_kn,
            profile,
            json,
            out,
        },
    }
}
