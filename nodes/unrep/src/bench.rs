//! `unrep bench`: what a lockstep step costs over zenoh against the floor
//! of the same shape, and against the peer a user would pick instead, in
//! one invocation (docs/performance.md).
//!
//! Each repetition measures, in this order: (1) the floor ([`crate::floor`]:
//! four processes with unrep's coupling and nothing else); (2) the
//! scenario with every node its own process, the recorder and the launcher
//! on: wall time per lockstep step, CPU per step, deliveries per step, the
//! recorder's messages; (3) the in-process runner; (4) HELICS, the same
//! four-federate lockstep (`assets/helics_lock.py`), when `helics` is
//! importable. Repetitions interleave them, so the machine's noise shows in
//! the min/median/max and every figure is compared with the floor of the
//! same minute.

use crate::bus;
use anyhow::Context;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use unrep_msgs::ResolvedScenario;

/// The `q`-quantile (0..=1) of `v` by the nearest-rank method; NaN when empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let rank = (q.clamp(0.0, 1.0) * s.len() as f64).ceil() as usize;
    s[rank.saturating_sub(1).min(s.len() - 1)]
}

pub fn median(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

/// Min, median and max of a measurement over the repetitions.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(v: &[f64]) -> Spread {
        Spread {
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            median: median(v),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub cores: usize,
    pub cpu_model: String,
}

impl Machine {
    pub fn here() -> Machine {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|s| s.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        Machine {
            cores: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            cpu_model,
        }
    }
}

/// One repetition's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Rep {
    /// The floor: wall time per step and CPU of its four processes per step [us].
    pub floor_step_us: f64,
    pub floor_cpu_us_per_step: f64,
    /// unrep over zenoh: wall time from the start message to the last
    /// step's completion per step [us], and the whole run's wall time
    /// (processes started, joined, run, logs finished) [s].
    pub lockstep_step_us: f64,
    pub run_wall_s: f64,
    /// CPU time (user + system) of every process of the run per step [us].
    pub cpu_us_per_step: f64,
    /// Batches the observers received per step (the launcher's count, twice).
    pub observer_deliveries_per_step: f64,
    pub inproc_step_us: f64,
    pub inproc_node_steps_per_s: f64,
    pub recorder_msgs_per_s: f64,
    pub recorder_lost: u64,
    /// serde_json encode + decode of one ShipState (float_roundtrip) [us].
    pub json_encode_decode_us: f64,
    /// The largest peak resident memory of the run's processes [MB].
    pub peak_rss_mb: f64,
    /// HELICS, when it ran: wall time per step [us].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub helics_step_us: Option<f64>,
}

/// Samples delivered per step to the nodes that read them (the coupling).
pub fn coupling_deliveries_per_step(s: &ResolvedScenario) -> f64 {
    let names = unrep_msgs::flow::node_names(s);
    names
        .iter()
        .map(|n| {
            let readers = names
                .iter()
                .filter(|m| unrep_msgs::flow::upstream_in(s, m).contains(n))
                .count() as f64;
            readers / unrep_msgs::flow::period_of(s, n) as f64
        })
        .sum()
}

/// The report (`--json` prints it). Headline figures are medians over the
/// repetitions; `spread` has the min/median/max of each.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub floor_step_us: f64,
    pub lockstep_step_us: f64,
    /// lockstep_step_us / floor_step_us (medians of the same invocation).
    pub ratio_to_floor: f64,
    pub cpu_us_per_step: f64,
    pub floor_cpu_us_per_step: f64,
    pub run_wall_s: f64,
    pub inproc_step_us: f64,
    pub inproc_node_steps_per_s: f64,
    /// HELICS per step over unrep's (None: helics not importable).
    pub helics_step_us: Option<f64>,
    pub helics_over_unrep: Option<f64>,
    /// Why HELICS did not run, when it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub helics_skipped: Option<String>,
    pub helics_steps: u64,
    pub recorder_msgs_per_s: f64,
    pub recorder_lost: u64,
    pub json_encode_decode_us: f64,
    pub peak_rss_mb: f64,
    /// Deliveries per step: to the nodes that read them (the floor has the
    /// same), and to the observers (launcher and recorder).
    pub coupling_deliveries_per_step: f64,
    pub observer_deliveries_per_step: f64,
    pub machine: Machine,
    pub steps: u64,
    pub repetitions: usize,
    pub spread: std::collections::BTreeMap<String, Spread>,
    pub runs: Vec<Rep>,
}

impl Report {
    /// Combines repetitions: the headline figures are medians over them.
    pub fn from_reps(runs: Vec<Rep>, steps: u64, helics_steps: u64, coupling: f64) -> Report {
        let col = |f: &dyn Fn(&Rep) -> f64| runs.iter().map(f).collect::<Vec<f64>>();
        let mut cols: Vec<(&str, Vec<f64>)> = vec![
            ("floor_step_us", col(&|r| r.floor_step_us)),
            ("floor_cpu_us_per_step", col(&|r| r.floor_cpu_us_per_step)),
            ("lockstep_step_us", col(&|r| r.lockstep_step_us)),
            (
                "ratio_to_floor",
                col(&|r| r.lockstep_step_us / r.floor_step_us),
            ),
            ("cpu_us_per_step", col(&|r| r.cpu_us_per_step)),
            ("run_wall_s", col(&|r| r.run_wall_s)),
            (
                "observer_deliveries_per_step",
                col(&|r| r.observer_deliveries_per_step),
            ),
            ("inproc_step_us", col(&|r| r.inproc_step_us)),
            (
                "inproc_node_steps_per_s",
                col(&|r| r.inproc_node_steps_per_s),
            ),
            ("recorder_msgs_per_s", col(&|r| r.recorder_msgs_per_s)),
            ("json_encode_decode_us", col(&|r| r.json_encode_decode_us)),
        ];
        let helics: Vec<f64> = runs.iter().filter_map(|r| r.helics_step_us).collect();
        if !helics.is_empty() {
            cols.push(("helics_step_us", helics));
        }
        let spread: std::collections::BTreeMap<String, Spread> = cols
            .iter()
            .map(|(k, v)| (k.to_string(), Spread::of(v)))
            .collect();
        let m = |k: &str| spread[k].median;
        let helics_step_us = spread.get("helics_step_us").map(|s| s.median);
        Report {
            floor_step_us: m("floor_step_us"),
            lockstep_step_us: m("lockstep_step_us"),
            ratio_to_floor: m("lockstep_step_us") / m("floor_step_us"),
            cpu_us_per_step: m("cpu_us_per_step"),
            floor_cpu_us_per_step: m("floor_cpu_us_per_step"),
            run_wall_s: m("run_wall_s"),
            inproc_step_us: m("inproc_step_us"),
            inproc_node_steps_per_s: m("inproc_node_steps_per_s"),
            helics_over_unrep: helics_step_us.map(|h| h / m("lockstep_step_us")),
            helics_step_us,
            helics_skipped: None,
            helics_steps,
            recorder_msgs_per_s: m("recorder_msgs_per_s"),
            recorder_lost: runs.iter().map(|r| r.recorder_lost).sum(),
            json_encode_decode_us: m("json_encode_decode_us"),
            peak_rss_mb: runs.iter().map(|r| r.peak_rss_mb).fold(0.0, f64::max),
            coupling_deliveries_per_step: coupling,
            observer_deliveries_per_step: m("observer_deliveries_per_step"),
            machine: Machine::here(),
            steps,
            repetitions: runs.len(),
            spread,
            runs,
        }
    }

    /// A text table: each shape's us per step (min / median / max), its
    /// CPU and deliveries per step, and its ratio to the floor.
    pub fn table(&self) -> String {
        let sp = |k: &str| self.spread.get(k).copied();
        let mut s = format!(
            "unrep bench: {} steps x {} repetitions, interleaved; {} cores ({})\n",
            self.steps, self.repetitions, self.machine.cores, self.machine.cpu_model
        );
        s += &format!(
            "  {:<34} {:>27} {:>12} {:>12} {:>9}\n",
            "us per step", "min / median / max", "CPU us/step", "deliveries", "x floor"
        );
        let coupling = self.coupling_deliveries_per_step;
        let rows: [(&str, Option<Spread>, Option<f64>, String); 4] = [
            (
                "floor (4 processes, coupling only)",
                sp("floor_step_us"),
                Some(self.floor_cpu_us_per_step),
                format!("{coupling:.1}"),
            ),
            (
                "unrep over zenoh (6 processes)",
                sp("lockstep_step_us"),
                Some(self.cpu_us_per_step),
                format!("{coupling:.1} + {:.2}", self.observer_deliveries_per_step),
            ),
            ("unrep in process", sp("inproc_step_us"), None, "-".into()),
            (
                "HELICS (4 federates + broker)",
                sp("helics_step_us"),
                None,
                format!("{coupling:.1}"),
            ),
        ];
        for (name, spread, cpu, deliveries) in rows {
            let Some(v) = spread else {
                let why = self.helics_skipped.as_deref().unwrap_or("not run");
                s += &format!("  {name:<34} {why}\n");
                continue;
            };
            let cpu = cpu.map_or("-".to_string(), |c| format!("{c:.0}"));
            s += &format!(
                "  {name:<34} {:>27} {cpu:>12} {deliveries:>12} {:>9.2}\n",
                format!("{:.1} / {:.1} / {:.1}", v.min, v.median, v.max),
                v.median / self.floor_step_us
            );
        }
        s += &format!(
            "  ratio to the floor {:.2} (median of the repetitions' ratios {:.2}); the whole run {:.2} s of wall\n",
            self.ratio_to_floor,
            self.spread["ratio_to_floor"].median,
            self.run_wall_s
        );
        if let Some(h) = self.helics_over_unrep {
            s += &format!(
                "  HELICS per step / unrep's: {h:.1} ({} steps a repetition)\n",
                self.helics_steps
            );
        }
        s += &format!(
            "  recorder: {:.0} messages/s, {} lost; peak resident memory {:.1} MB\n",
            self.recorder_msgs_per_s, self.recorder_lost, self.peak_rss_mb
        );
        s
    }
}

/// Wall time of one JSON encode + decode of a plant state [us] (the wire
/// format's cost per message on each side).
pub fn json_cost_us(n: usize) -> f64 {
    let bytes = state_payload();
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        let s: unrep_msgs::ShipState =
            serde_json::from_slice(std::hint::black_box(&bytes)).expect("parses");
        acc += serde_json::to_vec(&s).expect("json").len() as f64;
    }
    std::hint::black_box(acc);
    t.elapsed().as_secs_f64() * 1e6 / n as f64
}

/// A plant state as it travels.
pub fn state_payload() -> Vec<u8> {
    let s = unrep_msgs::ShipState {
        time: unrep_msgs::SimTime {
            step: 12_345,
            t_ns: 617_250_000_000,
        },
        x_north_ft: 8_123.456_789_012_3,
        y_east_ft: 129.876_543_210_9,
        heading_rad: 0.001_234_567_89,
        surge_fps: 25.339_999_999_9,
        sway_fps: -0.001_234_5,
        yaw_rate_rad_s: 1.234_5e-5,
        rudder_deg: -0.123_456,
        shaft_rps: 1.612_345,
    };
    serde_json::to_vec(&s).expect("json")
}

/// Node messages in a run log and how many of the expected are missing.
fn recorded(path: &Path, s: &ResolvedScenario) -> anyhow::Result<(u64, u64)> {
    let buf = std::fs::read(path)?;
    let summary = mcap::Summary::read(&buf)?.context("run.mcap is not finished")?;
    let stats = summary.stats.context("run.mcap has no statistics")?;
    let mut node_msgs = 0u64;
    for (id, ch) in &summary.channels {
        if unrep_recorder::Topic::of_run(s)
            .iter()
            .any(|t| t.node().is_some() && t.name() == ch.topic)
        {
            node_msgs += stats.channel_message_counts.get(id).copied().unwrap_or(0);
        }
    }
    let expected = unrep_msgs::flow::outputs_upto(s, s.steps());
    Ok((stats.message_count, expected.saturating_sub(node_msgs)))
}

/// The HELICS peer's script, shipped in the binary.
const HELICS_LOCK: &str = include_str!("../assets/helics_lock.py");

/// The HELICS peer: `python` runs it if `helics` imports there.
pub struct Helics {
    python: PathBuf,
    script: tempfile::TempPath,
    pub steps: u64,
}

impl Helics {
    /// The peer, or why it cannot run.
    pub fn find(python: &Path, steps: u64) -> Result<Helics, String> {
        let ok = Command::new(python)
            .args(["-c", "import helics"])
            .output()
            .map_err(|e| format!("{}: {e}", python.display()))?;
        if !ok.status.success() {
            return Err(format!(
                "skipped: `import helics` fails in {} (pip install helics; or --python PATH)",
                python.display()
            ));
        }
        let mut f = tempfile::Builder::new()
            .suffix(".py")
            .tempfile()
            .map_err(|e| e.to_string())?;
        std::io::Write::write_all(&mut f, HELICS_LOCK.as_bytes()).map_err(|e| e.to_string())?;
        Ok(Helics {
            python: python.to_path_buf(),
            script: f.into_temp_path(),
            steps,
        })
    }

    /// One run: wall time per step [us].
    pub fn run(&self) -> anyhow::Result<f64> {
        let o = Command::new(&self.python)
            .arg(&self.script)
            .arg(self.steps.to_string())
            .output()
            .context("running the HELICS peer")?;
        if !o.status.success() {
            anyhow::bail!(
                "the HELICS peer failed ({}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr)
            );
        }
        let out = String::from_utf8_lossy(&o.stdout);
        let last = out.lines().rev().find(|l| l.starts_with('{')).unwrap_or("");
        let v: serde_json::Value = serde_json::from_str(last)
            .with_context(|| format!("the HELICS peer's report: {out}"))?;
        v["step_us"].as_f64().context("the HELICS peer's step_us")
    }
}

/// What to measure.
pub struct Plan {
    pub steps: u64,
    pub reps: usize,
    pub local: bus::Local,
    /// HELICS, or why not.
    pub helics: Result<Helics, String>,
}

/// One repetition of unrep over zenoh and in process, beside `floor`.
fn unrep_rep(
    s: &ResolvedScenario,
    local: bus::Local,
    floor: crate::floor::FloorRun,
) -> anyhow::Result<Rep> {
    let dir = tempfile::tempdir()?;
    let opts = crate::launcher::Options {
        local,
        ..Default::default()
    };
    let t = Instant::now();
    let z = crate::launcher::run(s, dir.path(), &opts)?;
    let run_wall_s = t.elapsed().as_secs_f64();
    let (msgs, lost) = recorded(&dir.path().join("run.mcap"), s)?;
    let wall = Instant::now();
    let inproc = crate::run_inproc(s)?;
    let inproc_s = wall.elapsed().as_secs_f64();
    let steps = z.record.steps as f64;
    let all = z.processes.iter().chain(z.launcher.iter());
    let cpu_s: f64 = all.clone().filter_map(|p| p.cpu_s).sum();
    let peak_rss_mb = all.filter_map(|p| p.peak_rss_mb).fold(0.0, f64::max);
    Ok(Rep {
        floor_step_us: floor.step_us,
        floor_cpu_us_per_step: floor.cpu_us_per_step,
        lockstep_step_us: z.lockstep_wall_s * 1e6 / steps,
        run_wall_s,
        cpu_us_per_step: cpu_s * 1e6 / steps,
        observer_deliveries_per_step: 2.0 * z.observer_batches as f64 / steps,
        inproc_step_us: inproc_s * 1e6 / inproc.steps as f64,
        inproc_node_steps_per_s: unrep_msgs::flow::node_names(s).len() as f64 * inproc.steps as f64
            / inproc_s,
        recorder_msgs_per_s: msgs as f64 / z.lockstep_wall_s,
        recorder_lost: lost,
        json_encode_decode_us: json_cost_us(20_000),
        peak_rss_mb,
        helics_step_us: None,
    })
}

/// Runs the benchmark.
pub fn run(base: &ResolvedScenario, plan: &Plan, progress: bool) -> anyhow::Result<Report> {
    let mut s = base.clone();
    s.scenario.duration_s = plan.steps as f64 * s.clock().dt_s();
    let reps = plan.reps;
    let say = |rep: usize, what: &str| {
        if progress {
            eprintln!("unrep bench: repetition {}/{reps}: {what}", rep + 1);
        }
    };
    let mut runs = Vec::new();
    for rep in 0..reps {
        say(rep, "the floor, 4 processes");
        let floor = crate::floor::run(plan.steps, plan.local)?;
        say(rep, "unrep over zenoh, 6 processes, then in process");
        let mut r = unrep_rep(&s, plan.local, floor)?;
        if let Ok(h) = &plan.helics {
            say(rep, &format!("HELICS, {} steps", h.steps));
            r.helics_step_us = Some(h.run()?);
        }
        runs.push(r);
    }
    let helics_steps = plan.helics.as_ref().map_or(0, |h| h.steps);
    let mut report = Report::from_reps(
        runs,
        plan.steps,
        helics_steps,
        coupling_deliveries_per_step(&s),
    );
    report.helics_skipped = plan.helics.as_ref().err().cloned();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        assert_eq!(median(&v), 50.0);
        assert_eq!(quantile(&v, 0.99), 99.0);
        assert_eq!(quantile(&v, 1.0), 100.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert!(median(&[]).is_nan());
    }

    /// The data flow of docs/protocol.md: plant -> disturbance and sensor,
    /// disturbance -> plant, sensor -> controller, controller -> plant: 5
    /// deliveries to readers per step; a sensor at every other step and a
    /// controller at every fourth halve and quarter theirs.
    #[test]
    fn deliveries_follow_the_data_flow_and_the_periods() {
        let mut s = unrep_sim::load_scenario(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../config/scenarios/unrep-calm.toml"),
            None,
            None,
        )
        .unwrap();
        assert_eq!(coupling_deliveries_per_step(&s), 5.0);
        let floor: usize = crate::floor::COUPLING
            .iter()
            .map(|(_, ups)| ups.len())
            .sum();
        assert_eq!(floor, 5, "the floor has the run's coupling");
        s.scenario.periods.sensor = 2;
        s.scenario.periods.controller = 4;
        // plant 2 readers + disturbance 1 + sensor 1/2 + controller 1/4.
        assert_eq!(coupling_deliveries_per_step(&s), 3.75);
    }

    fn rep(floor: f64, step: f64, lost: u64, helics: Option<f64>) -> Rep {
        Rep {
            floor_step_us: floor,
            floor_cpu_us_per_step: floor * 2.0,
            lockstep_step_us: step,
            run_wall_s: 4.0,
            cpu_us_per_step: step * 2.0,
            observer_deliveries_per_step: 0.1,
            inproc_step_us: 1.0,
            inproc_node_steps_per_s: 4e6,
            recorder_msgs_per_s: 1e4,
            recorder_lost: lost,
            json_encode_decode_us: 1.0,
            peak_rss_mb: 40.0 + lost as f64,
            helics_step_us: helics,
        }
    }

    #[test]
    fn report_takes_medians_over_repetitions_and_ratios_to_the_floor() {
        let r = Report::from_reps(
            vec![
                rep(100.0, 150.0, 0, Some(1500.0)),
                rep(120.0, 300.0, 1, Some(1000.0)),
                rep(80.0, 200.0, 0, Some(1200.0)),
            ],
            10,
            7,
            5.0,
        );
        assert_eq!(r.floor_step_us, 100.0);
        assert_eq!(r.lockstep_step_us, 200.0);
        assert_eq!(r.ratio_to_floor, 2.0);
        // Per repetition: 1.5, 2.5, 2.5.
        assert_eq!(
            r.spread["ratio_to_floor"],
            Spread {
                min: 1.5,
                median: 2.5,
                max: 2.5
            }
        );
        assert_eq!(r.cpu_us_per_step, 400.0);
        assert_eq!(r.peak_rss_mb, 41.0);
        assert_eq!(r.recorder_lost, 1);
        assert_eq!(r.helics_step_us, Some(1200.0));
        assert_eq!(r.helics_over_unrep, Some(6.0));
        let t = r.table();
        assert!(t.contains("80.0 / 100.0 / 120.0"), "{t}");
        assert!(t.contains("HELICS per step / unrep's: 6.0"), "{t}");
        // Without HELICS: no figure, and the table says why.
        let mut r = Report::from_reps(vec![rep(100.0, 150.0, 0, None)], 10, 0, 5.0);
        assert_eq!(r.helics_over_unrep, None);
        r.helics_skipped = Some("skipped: no helics".into());
        assert!(r.table().contains("skipped: no helics"));
    }
}
