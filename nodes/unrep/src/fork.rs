//! `unrep run --from RUN.mcap --at T [--controller [SHIP=]NAME]`:
//! closed-loop replay from a logged moment, in process, of any run.
//!
//! Sequence: read the log (with its chain of parents); restore every node
//! from the last snapshot at or before T (the steps before it come from the
//! log, for the hash and the figures); re-simulate to T with the logged
//! configuration, every output checked bit for bit against the log; at T
//! swap in the named controller (a fresh one, as a unit plugged in at that
//! moment) on the ship named (every receiver and lifeguard without a
//! controller of its own when none is named); go on closed loop to the end
//! of the scenario. Unlike `unrep replay` (open loop), the ships answer the
//! new controller.

use crate::cli::RunArgs;
use crate::failure::{bad, Failure};
use crate::output::Staged;
use anyhow::{anyhow, Context};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use unrep_msgs::flow::{kind_of, node_names, period_of, ship_of_node, Msg};
use unrep_msgs::{ResolvedScenario, StepOutputs};
use unrep_orchestra::replay::{add_diffs, compare, field_diffs, Diffs, FieldDiff, Log};
use unrep_sim::{InProcess, Metrics, RunRecord, Stats};

/// One run's figures in fork.json.
#[derive(Debug, Clone, Serialize)]
pub struct RunFigures {
    pub controller: String,
    pub state_hash: String,
    pub time_to_station_s: Option<f64>,
    pub min_lat_sep_alongside_ft: Option<f64>,
    pub min_clearance_ft: f64,
    pub rms_lat_err_ft: f64,
}

/// fork.json.
#[derive(Debug, Clone, Serialize)]
pub struct ForkReport {
    pub log: PathBuf,
    pub at_s: f64,
    pub at_step: u64,
    /// The snapshot every node was restored from (0: none, from the start).
    pub restored_step: u64,
    /// Steps re-simulated from the snapshot to T, each identical to the log.
    pub resimulated_steps: u64,
    pub original: RunFigures,
    pub fork: RunFigures,
    /// The first step at which any output differs (None: the same run).
    pub first_diff_step: Option<u64>,
    /// Per `node.field`, from T on: max and RMS difference to the logged run.
    pub fields: BTreeMap<String, FieldDiff>,
}

fn figures(controller: &str, hash: &str, m: &Metrics) -> RunFigures {
    RunFigures {
        controller: controller.to_string(),
        state_hash: hash.to_string(),
        time_to_station_s: m.time_to_station_s,
        min_lat_sep_alongside_ft: m.min_lat_sep_alongside_ft,
        min_clearance_ft: m.min_clearance_ft,
        rms_lat_err_ft: m.rms_lat_err_ft,
    }
}

/// Every node of `s` with its ship.
fn nodes_of(s: &ResolvedScenario) -> Vec<(&'static str, usize)> {
    node_names(s)
        .into_iter()
        .map(|n| (n, ship_of_node(s, n).expect("a ship's node")))
        .collect()
}

/// The log's run, step by step (every ship's outputs), and its record as
/// the figures see it.
fn logged_record(log: &Log) -> (Vec<Vec<StepOutputs>>, RunRecord) {
    let s = &log.scenario;
    let mut stats = Stats::new(s);
    let mut steps = vec![];
    let mut hash = unrep_msgs::StateHash::new();
    for k in 0..=s.steps() {
        let Some(out) = log.step(k) else { break };
        for (o, ship) in out.iter().zip(&s.ships) {
            if ship.has_nodes() {
                hash.feed_step(o);
            }
        }
        let ended = stats.push(k, &out);
        steps.push(out);
        if ended {
            break;
        }
    }
    let rec = stats.finish(steps.len() as u64, hash.hex());
    (steps, rec)
}

/// The fork's scenario: the log's, with the named controllers; and the
/// ships whose controller changed.
fn fork_scenario(
    log: &Log,
    controllers: &[String],
) -> Result<(ResolvedScenario, Vec<usize>), Failure> {
    let mut s = log.scenario.clone();
    let mut swapped = vec![];
    for spec in controllers {
        let (ships, c) = s.controller_targets(spec).map_err(bad)?;
        crate::failure::in_process("--controller (a fork runs in process)", &c)?;
        for i in ships {
            s = s.with_ship_controller(i, &c);
            swapped.push(i);
        }
    }
    Ok((s, swapped))
}

/// A finished fork: its record, the field differences from the log, the
/// first step that differs.
type Forked = (RunRecord, BTreeMap<String, FieldDiff>, Option<u64>);

/// The fork as it runs: the runner, its figures, where it was restored.
struct Fork<'a> {
    log: &'a Log,
    from: &'a Path,
    logged: &'a [Vec<StepOutputs>],
    r: InProcess,
    stats: Stats,
    /// The step every node was restored at (0: none, from the start).
    restored: u64,
}

impl<'a> Fork<'a> {
    /// Every node restored at the last snapshot at or before `at`.
    fn restore(
        log: &'a Log,
        from: &'a Path,
        logged: &'a [Vec<StepOutputs>],
        forked: &ResolvedScenario,
        at: u64,
    ) -> Result<Fork<'a>, Failure> {
        let c = unrep_orchestra::resume::resume_point(log, at).unwrap_or(0);
        let mut r = InProcess::new(&log.scenario).map_err(|e| anyhow!(e))?;
        if c > 0 {
            let states = unrep_orchestra::resume::snapshots_at(log, c);
            r.resume(&log.scenario, &logged[..c as usize], &states)
                .map_err(|e| anyhow!(e))?;
        }
        let mut stats = Stats::new(forked);
        for (k, out) in logged[..c as usize].iter().enumerate() {
            stats.push(k as u64, out);
        }
        Ok(Fork {
            log,
            from,
            logged,
            r,
            stats,
            restored: c,
        })
    }

    /// Re-simulates to `at` with the logged configuration: every output as logged.
    fn resimulate(&mut self, at: u64) -> Result<(), Failure> {
        let s = &self.log.scenario;
        let nodes = nodes_of(s);
        for k in self.restored..at {
            let out = self.r.step().map_err(|e| anyhow!(e))?;
            for &(n, i) in &nodes {
                if !k.is_multiple_of(period_of(s, n)) {
                    continue;
                }
                let mine = Msg::of(kind_of(n), &out[i]).expect("node");
                if let Some(d) = compare(self.log, n, k, &mine) {
                    return Err(Failure::from(anyhow!(
                        "re-simulating {} from step {}: step {k} differs from the log ({} {}: logged {}, now {}); was it written by another build?",
                        self.from.display(), self.restored, d.topic, d.field, d.logged, d.rerun
                    )));
                }
            }
            self.stats.push(k, out);
        }
        Ok(())
    }

    /// From `at` to the end with `forked`'s controllers on the ships
    /// `swapped`: the record, the field differences from the log and the
    /// first step that differs.
    fn go_on(
        mut self,
        forked: &ResolvedScenario,
        swapped: &[usize],
        at: u64,
    ) -> Result<Forked, Failure> {
        for &i in swapped {
            self.r.swap_controller(forked, i).map_err(|e| anyhow!(e))?;
        }
        let nodes = nodes_of(forked);
        let mut diffs: BTreeMap<&str, Diffs> = BTreeMap::new();
        let (mut compared, mut first_diff) = (0, None);
        for k in at..=forked.steps() {
            let out = self.r.step().map_err(|e| anyhow!(e))?;
            if let Some(o) = self.logged.get(k as usize) {
                compared += 1;
                for &(n, i) in &nodes {
                    let (a, b) = (
                        Msg::of(kind_of(n), &o[i]).expect("node"),
                        Msg::of(kind_of(n), &out[i]).expect("node"),
                    );
                    add_diffs(diffs.entry(n).or_default(), &a, &b, k);
                    if first_diff.is_none() && compare(self.log, n, k, &b).is_some() {
                        first_diff = Some(k);
                    }
                }
            }
            if self.stats.push(k, out) {
                break;
            }
        }
        let fields = diffs
            .into_iter()
            .flat_map(|(n, d)| field_diffs(d, &format!("{n}."), compared))
            .collect();
        let steps = self.r.next_step();
        let rec = self.stats.finish(steps, self.r.state_hash());
        Ok((rec, fields, first_diff))
    }
}

/// The lines `unrep run --from` prints.
fn print_report(r: &ForkReport, out: &Path) {
    println!(
        "fork of {} at t = {} s (restored at step {}, re-simulated {} steps, identical to the log)",
        r.log.display(),
        r.at_s,
        r.restored_step,
        r.resimulated_steps
    );
    for f in [&r.original, &r.fork] {
        println!(
            "  {:16} time to station {}, closest alongside {}, hash {}",
            f.controller,
            f.time_to_station_s
                .map_or("never".into(), |t| format!("{t:.1} s")),
            f.min_lat_sep_alongside_ft
                .map_or("-".into(), |d| format!("{d:.1} ft")),
            &f.state_hash[..12]
        );
    }
    println!(
        "  first difference: {}; results in {}",
        r.first_diff_step
            .map_or("none (the same run)".into(), |k| format!("step {k}")),
        out.display()
    );
}

/// The controllers of a run's ships but the control ship's, as one name
/// (a two-ship run's: its receiving ship's).
fn controllers(s: &ResolvedScenario) -> String {
    let mut names: Vec<&str> = s
        .ships
        .iter()
        .filter(|x| x.role() != unrep_msgs::config::Role::Control)
        .map(|x| x.controller.as_str())
        .collect();
    names.dedup();
    names.join("+")
}

/// Runs the fork and writes summary.json, fork.json and the plots into `a.out`.
pub fn run(a: &RunArgs, from: &Path) -> Result<(), Failure> {
    let log = unrep_orchestra::replay::read_log(from).map_err(bad)?;
    let s = &log.scenario;
    let at_s = a.at.expect("clap: --at with --from");
    if !(at_s.is_finite() && (0.0..=s.scenario.duration_s).contains(&at_s)) {
        return Err(bad(format!(
            "--at = {at_s}: must be within the run (0 to {} s)",
            s.scenario.duration_s
        )));
    }
    let (forked, swapped) = fork_scenario(&log, &a.controller)?;
    let at = s.clock().steps_in(at_s);
    let (logged, original) = logged_record(&log);
    if (logged.len() as u64) <= at {
        return Err(bad(format!(
            "--at = {at_s}: the log ends at step {}",
            logged.len()
        )));
    }
    let staged = Staged::new(&a.out)
        .with_context(|| format!("creating output directory {}", a.out.display()))?;
    let wall = std::time::Instant::now();
    let mut fork = Fork::restore(&log, from, &logged, &forked, at)?;
    fork.resimulate(at)?;
    let restored_step = fork.restored;
    let (rec, fields, first_diff_step) = fork.go_on(&forked, &swapped, at)?;
    let report = ForkReport {
        log: from.to_path_buf(),
        at_s,
        at_step: at,
        restored_step,
        resimulated_steps: at - restored_step,
        original: figures(&controllers(s), &original.state_hash, &original.metrics),
        fork: figures(&controllers(&forked), &rec.state_hash, &rec.metrics),
        first_diff_step,
        fields,
    };
    crate::results::write_results(&staged, &forked, rec, wall.elapsed().as_secs_f64())?;
    crate::failure::write_json(&staged.path().join("fork.json"), &report)?;
    staged.commit().context("moving results into place")?;
    if a.ctl.json {
        crate::failure::print_json(&report)?;
    } else {
        print_report(&report, &a.out);
    }
    Ok(())
}
