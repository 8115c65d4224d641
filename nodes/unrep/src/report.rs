//! summary.json: what a run reports, whatever ran it.

use serde::Serialize;
use unrep_sim::summary::{Metrics, Verdict};

/// summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub profile: String,
    pub seed: u64,
    pub dt_s: f64,
    pub steps: u64,
    pub sim_time_s: f64,
    pub transport: String,
    #[serde(flatten)]
    pub metrics: Metrics,
    /// The run against the scenario's `[criteria]`.
    pub criteria: Verdict,
    pub state_hash: String,
    pub wall_s: f64,
    /// Every ship's figures: against its station (receivers and lifeguard,
    /// with their own verdict), the control ship's heading and rudder.
    pub ships: Vec<unrep_sim::ShipReport>,
    /// Every pair of ships' closest clearance.
    pub pairs: Vec<unrep_sim::PairReport>,
    /// What the scenario sails that a ship handler would be warned of, with
    /// its figure and source (`unrep_plant::sanity::advise`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Zenoh runs: samples on the run's keys that were refused, and the
    /// wall time from the start to the last step [s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rejected: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lockstep_wall_s: Option<f64>,
    /// The processes of a zenoh run (`{node, pid, host}`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub processes: Option<Vec<unrep_orchestra::launcher::Process>>,
    /// The launcher's own CPU time and peak memory (zenoh runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub launcher: Option<unrep_orchestra::launcher::Process>,
    /// The zenoh run id.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
    /// Real-time runs: the pacing factor, the steps that finished after their
    /// wall-clock deadline, and the worst lateness.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overruns: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_lateness_ms: Option<f64>,
    /// A signal stopped the run: `{"reason": "interrupted", "signal", "t_s", "step"}`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped: Option<unrep_orchestra::launcher::Interrupted>,
    /// A resumed run: the log it continues and the step it continued at
    /// (the figures above are those of the whole run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resumed_from: Option<ResumedFrom>,
    /// Nodes whose process died and was started again: node, how it ended,
    /// the step, the step restored, the wall time lost.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub restarts: Vec<unrep_orchestra::launcher::Restart>,
    /// The NMEA bridge's counts (docs/hil.md): sentences sent, lines
    /// received, commands applied, lines refused by reason with examples,
    /// sentences slow clients lost, events (helm taken, controller silent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nmea: Option<serde_json::Value>,
    /// A run with several bridges (docs/hil.md, "Several bridges"): every
    /// bridge's counts by its name (`nmea` above is the first's).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub bridges: std::collections::BTreeMap<String, serde_json::Value>,
}

/// Where `unrep resume` continued a run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ResumedFrom {
    pub log: String,
    pub step: u64,
    pub t_s: f64,
}

/// The lines on how the run went: resumed, nodes restarted, stopped.
fn how_it_went(s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    if let Some(r) = &s.resumed_from {
        let _ = writeln!(
            o,
            "  resumed {} at t = {:.2} s (step {}): the figures below are the whole run's",
            r.log, r.t_s, r.step
        );
    }
    for r in &s.restarts {
        let from = if r.node == unrep_msgs::control::RECORDER {
            "its log continued".to_string()
        } else {
            format!("from its snapshot at step {}", r.restored_step)
        };
        let _ = writeln!(
            o,
            "  restarted `{}` ({}) at t = {:.2} s, {from}; {} of wall time lost",
            r.node,
            r.status,
            r.t_s,
            r.wall_lost_s.map_or("-".into(), |w| format!("{w:.2} s"))
        );
    }
    if let Some(i) = &s.stopped {
        let _ = writeln!(
            o,
            "  STOPPED by {} at t = {:.2} s (step {}): the figures below are up to there",
            i.signal, i.t_s, i.step
        );
    }
    o
}

fn fmt(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.1} {unit}"))
}

/// A line per ship and per pair, when the run has more to say than its
/// one receiver's figures: several ships beside the control ship, or a
/// steered control ship.
fn ships(s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let steered = s.ships.iter().any(|x| x.max_heading_err_deg.is_some());
    if s.ships.len() <= 2 && !steered {
        return o;
    }
    for sh in &s.ships {
        let role = format!("{:?}", sh.role).to_lowercase();
        let _ = write!(o, "  {:<12} {role:<9} {:<28}", sh.name, sh.hull);
        if let Some(m) = &sh.station {
            let _ = write!(
                o,
                " on station {}, RMS lateral {:.2} ft, closest alongside {}",
                fmt(m.time_to_station_s, "s"),
                m.rms_lat_err_ft,
                fmt(m.min_lat_sep_alongside_ft, "ft")
            );
        }
        if let Some(v) = &sh.criteria {
            let _ = match (&v.limiting, v.passed) {
                (None, true) => write!(o, ", pass"),
                (Some(why), _) => write!(o, ", FAIL: {why}"),
                (None, false) => write!(o, ", FAIL"),
            };
        }
        if let (Some(e), Some(st)) = (sh.max_range_err_yd, sh.max_station_err_yd) {
            let _ = write!(
                o,
                ", on the track astern: range held within {e:.1} yd, station within {st:.1} yd"
            );
        }
        if let (Some(e), Some(st)) = (sh.max_heading_err_deg, sh.steady) {
            let _ = write!(
                o,
                " heading within {e:.2} deg; alongside: rudder {:+.2} deg against {:+.0} ft lbf of interaction",
                st.mean_rudder_deg, st.mean_interaction_yaw_lbf_ft
            );
        }
        if let Some(b) = sh.breakaway {
            let _ = write!(
                o,
                "; breakaway at {:.0} s: clear in {}, closest {:.1} ft",
                b.at_s,
                fmt(b.time_to_safe_s, "s"),
                b.min_lat_sep_ft
            );
        }
        let _ = writeln!(o);
    }
    for p in &s.pairs {
        let _ = writeln!(
            o,
            "  {} - {}: closest clearance {:.1} ft at {:.0} s",
            p.a, p.b, p.min_clearance_ft, p.at_s
        );
    }
    o
}

/// The few lines `unrep run` prints at the end (`--json` prints summary.json instead).
pub fn short(s: &Summary, dir: &std::path::Path, live: Option<&str>) -> String {
    use std::fmt::Write;
    let m = &s.metrics;
    let mut o = String::new();
    let transport = match &s.processes {
        Some(p) => format!("{} processes over zenoh", p.len()),
        None => "in process".to_string(),
    };
    let _ = writeln!(
        o,
        "{} ({}, seed {}): {:.1} s simulated in {:.2} s, {transport}",
        s.scenario, s.profile, s.seed, s.sim_time_s, s.wall_s
    );
    o.push_str(&how_it_went(s));
    for w in &s.warnings {
        let _ = writeln!(o, "  WARNING: {w}");
    }
    let _ = match m.time_to_station_s {
        Some(t) => writeln!(o, "  on station at {t:.1} s"),
        None => writeln!(o, "  never on station"),
    };
    if let Some(c) = &m.collision {
        let _ = writeln!(o, "  COLLISION: {c}");
    }
    let alongside = m
        .min_lat_sep_alongside_ft
        .map_or("never alongside".to_string(), |v| {
            format!("{v:.1} ft lateral alongside")
        });
    let _ = writeln!(
        o,
        "  closest approach: {alongside}; hull clearance {:.1} ft",
        m.min_clearance_ft
    );
    let _ = writeln!(
        o,
        "  RMS error on station: lateral {:.2} ft, longitudinal {:.2} ft; max rudder {:.1} deg, RMS rudder rate {:.2} deg/s",
        m.rms_lat_err_ft, m.rms_long_err_ft, m.max_rudder_deg, m.rms_rudder_rate_deg_s
    );
    o.push_str(&ships(s));
    let verdict = match &s.criteria.limiting {
        None if s.criteria.passed => "pass".to_string(),
        Some(why) => format!("FAIL: {why}"),
        None => "FAIL".to_string(),
    };
    let _ = writeln!(o, "  criteria: {verdict}");
    if let (Some(x), Some(n), Some(l)) = (s.realtime, s.overruns, s.max_lateness_ms) {
        let _ = writeln!(o, "  real time x{x}: {n} overruns, worst {l:.1} ms late");
    }
    o.push_str(&written(s, dir, live));
    o
}

/// Where `unrep run` wrote what it wrote: the summary, plots and log.
fn written(s: &Summary, dir: &std::path::Path, live: Option<&str>) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let d = dir.display();
    let _ = writeln!(
        o,
        "  summary: {d}/summary.json (state hash {})",
        &s.state_hash[..16.min(s.state_hash.len())]
    );
    let _ = writeln!(
        o,
        "  plots:   {d}/trajectory.png, lateral.png, longitudinal.png, rudder.png, speed.png"
    );
    let logs = if s.processes.is_some() {
        format!(", {d}/logs/")
    } else {
        String::new()
    };
    if dir.join("run.mcap").exists() {
        let layout = if s.ships.len() > 2 {
            "unrep-group-layout"
        } else {
            "unrep-layout"
        };
        let _ = writeln!(
            o,
            "  log:     {d}/run.mcap (Foxglove: import docs/foxglove/{layout}.json){logs}"
        );
    } else if s.processes.is_some() {
        // A recorder started by hand writes its own --mcap, maybe on another host.
        let _ = writeln!(
            o,
            "  log:     written by the recorder started by hand (its --mcap){logs}"
        );
    }
    if let Some(addr) = live {
        let _ = writeln!(o, "  live:    was served on ws://{addr}");
    }
    o
}
