//! `unrep envelope`: an UNREP capability analysis in the manner of DP
//! capability plots (DNV-ST-0111): for every relative wind direction, the
//! highest wind speed, with the fully developed sea that goes with it, at
//! which the receiving ship reaches its station and holds it by the
//! scenario's `[criteria]`.
//!
//! Per direction the speed is found by bisection: a run at the upper bound
//! first (the direction may hold at every speed tried), then halving the
//! bracket between the highest speed known to pass and the lowest known to
//! fail until it is narrower than the tolerance. Bisection assumes that a
//! ship that holds station at a wind speed holds it at every lower one; the
//! report gives the criterion that failed at the bracket's upper end.
//!
//! A seaway is random: one 200 s window of one realisation can fail by
//! chance at a speed that holds on either side of it. Each speed is
//! therefore run with several seeds (waves, noise), and passes when most of
//! them pass (as dynamic capability analyses take several realisations).

use crate::plots;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use unrep_msgs::config::SeaState;
use unrep_msgs::ResolvedScenario;
use unrep_sim::summary::Verdict;

/// How the envelope is searched.
#[derive(Debug, Clone, Serialize)]
pub struct Options {
    /// Step between relative wind directions [deg] (divides 360).
    pub step_deg: f64,
    /// Highest wind speed tried [kn].
    pub max_kn: f64,
    /// Bisection stops when the bracket is narrower [kn].
    pub tol_kn: f64,
    /// Seeds of each speed's runs; a speed passes when more than half pass.
    pub seeds: Vec<u64>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            step_deg: 15.0,
            max_kn: 60.0,
            tol_kn: 0.5,
            seeds: vec![1, 2, 3],
        }
    }
}

/// One run of the search.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Run {
    pub seed: u64,
    pub passed: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limiting: Option<String>,
    pub time_to_station_s: Option<f64>,
    pub time_in_band_s: Option<f64>,
    pub rms_lat_err_ft: f64,
    pub min_lat_sep_alongside_ft: Option<f64>,
    /// The receiver the run is judged by: the first that fails the
    /// criteria, else the one with the largest RMS lateral error (a
    /// two-ship run's receiver).
    pub worst_receiver: String,
}

/// The receiver a run is judged by (see [`Run::worst_receiver`]).
pub fn worst_receiver(rec: &unrep_sim::RunRecord) -> String {
    let receivers = || rec.ships.iter().filter(|x| x.criteria.is_some());
    receivers()
        .find(|x| x.criteria.as_ref().is_some_and(|v| !v.passed))
        .or_else(|| {
            receivers().max_by(|a, b| {
                let rms = |x: &unrep_sim::ShipReport| {
                    x.station.as_ref().map_or(f64::NAN, |m| m.rms_lat_err_ft)
                };
                rms(a).total_cmp(&rms(b))
            })
        })
        .map(|x| x.name.clone())
        .unwrap_or_default()
}

/// One wind speed of the search: its runs, one per seed.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Trial {
    pub wind_kn: f64,
    /// More than half of the runs passed.
    pub passed: bool,
    /// The criterion most of the failing runs failed first.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limiting: Option<String>,
    pub runs: Vec<Run>,
}

/// The result for one relative direction.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Direction {
    /// Where wind and waves come from, relative to the supply ship's course
    /// (0 = ahead, 90 = on the receiving ship's starboard beam) [deg].
    pub relative_deg: f64,
    /// The highest wind speed at which the ship held station [kn].
    pub wind_kn: f64,
    /// The sea state of that wind (fully developed, Pierson-Moskowitz).
    #[serde(deserialize_with = "crate::shard::f64_or_nan")]
    pub significant_height_ft: f64,
    /// NaN (null in JSON) without a sea.
    #[serde(deserialize_with = "crate::shard::f64_or_nan")]
    pub peak_period_s: f64,
    /// True when the ship held station at the highest speed tried.
    pub at_max: bool,
    /// The criterion failed at the lowest speed that failed (None at max).
    pub limiting: Option<String>,
    /// The lowest speed that failed [kn] (None at max).
    pub failed_at_kn: Option<f64>,
    pub trials: Vec<Trial>,
}

/// The whole envelope.
#[derive(Debug, Clone, Serialize)]
pub struct Envelope {
    pub scenario: String,
    pub profile: String,
    pub controller: String,
    pub seeds: Vec<u64>,
    pub base_speed_kn: f64,
    pub station_lat_ft: f64,
    pub criteria: unrep_msgs::config::Criteria,
    pub max_kn: f64,
    pub tol_kn: f64,
    /// The lowest wind speed over all directions [kn].
    pub min_wind_kn: f64,
    pub runs: usize,
    pub directions: Vec<Direction>,
}

/// The scenario with wind (and the sea that goes with it) of `wind_kn`
/// from `relative_deg` off the supply ship's course.
pub fn variant(s: &ResolvedScenario, relative_deg: f64, wind_kn: f64) -> ResolvedScenario {
    let mut v = s.clone();
    let sc = &mut v.scenario;
    sc.wind.speed_kn = wind_kn;
    sc.wind.from_deg = sc.supply.course_deg + relative_deg;
    // The sea is the wind's: fully developed, from the same direction.
    sc.waves.enabled = true;
    sc.waves.significant_height_ft = None;
    sc.waves.peak_period_s = None;
    sc.waves.from_deg = None;
    v
}

fn trial(
    s: &ResolvedScenario,
    relative_deg: f64,
    wind_kn: f64,
    seeds: &[u64],
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Trial> {
    let mut runs = Vec::with_capacity(seeds.len());
    for &seed in seeds {
        let mut v = variant(s, relative_deg, wind_kn);
        v.scenario.seed = seed;
        let rec = unrep_sim::run_inproc(&v)?;
        let Verdict { passed, limiting } = rec.verdict();
        runs.push(Run {
            worst_receiver: worst_receiver(&rec),
            seed,
            passed,
            limiting,
            time_to_station_s: rec.metrics.time_to_station_s,
            time_in_band_s: rec.metrics.time_in_band_s,
            rms_lat_err_ft: rec.metrics.rms_lat_err_ft,
            min_lat_sep_alongside_ft: rec.metrics.min_lat_sep_alongside_ft,
        });
        tick();
    }
    let passes = runs.iter().filter(|r| r.passed).count();
    let passed = 2 * passes > runs.len();
    // The reason most often given, first criterion of each failing run
    // (without the numbers, which differ from run to run).
    let limiting = (!passed).then(|| {
        let mut kinds: Vec<(String, usize, String)> = vec![];
        for r in runs.iter().filter(|r| !r.passed) {
            let l = r.limiting.clone().unwrap_or_default();
            let key: String = l.chars().take_while(|c| !c.is_ascii_digit()).collect();
            match kinds.iter_mut().find(|k| k.0 == key) {
                Some(k) => k.1 += 1,
                None => kinds.push((key, 1, l)),
            }
        }
        kinds.sort_by_key(|k| std::cmp::Reverse(k.1));
        kinds
            .first()
            .map(|k| format!("{} (seed {} of {})", k.2, k.1, runs.len()))
            .unwrap_or_default()
    });
    Ok(Trial {
        wind_kn,
        passed,
        limiting: limiting.filter(|l| !l.is_empty()),
        runs,
    })
}

/// The sea state of a wind [ft, s].
fn sea_of(s: &ResolvedScenario, relative_deg: f64, wind_kn: f64) -> (f64, f64) {
    variant(s, relative_deg, wind_kn)
        .scenario
        .sea_state()
        .map(
            |SeaState {
                 significant_height_ft,
                 peak_period_s,
                 ..
             }| (significant_height_ft, peak_period_s),
        )
        .unwrap_or((0.0, f64::NAN))
}

fn direction(
    s: &ResolvedScenario,
    relative_deg: f64,
    o: &Options,
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Direction> {
    let mut trials = Vec::new();
    let mut run = |v: f64| -> anyhow::Result<Trial> {
        let t = trial(s, relative_deg, v, &o.seeds, tick)?;
        trials.push(t.clone());
        Ok(t)
    };
    let top = run(o.max_kn)?;
    let (mut lo, mut hi, mut fail) = if top.passed {
        (o.max_kn, None, None)
    } else {
        let calm = run(0.0)?;
        if calm.passed {
            (0.0, Some(o.max_kn), Some(top))
        } else {
            (0.0, Some(0.0), Some(calm))
        }
    };
    while let Some(h) = hi {
        if h - lo <= o.tol_kn {
            break;
        }
        let mid = 0.5 * (lo + h);
        let t = run(mid)?;
        if t.passed {
            lo = mid;
        } else {
            hi = Some(mid);
            fail = Some(t);
        }
    }
    let (hs, tp) = sea_of(s, relative_deg, lo);
    Ok(Direction {
        relative_deg,
        wind_kn: lo,
        significant_height_ft: hs,
        peak_period_s: tp,
        at_max: hi.is_none(),
        limiting: fail.as_ref().and_then(|f| f.limiting.clone()),
        failed_at_kn: hi,
        trials,
    })
}

/// The relative directions of the envelope, in order: its work items.
pub fn directions_of(o: &Options) -> Vec<f64> {
    let n = (360.0 / o.step_deg).round() as usize;
    (0..n).map(|i| i as f64 * o.step_deg).collect()
}

/// The searches of directions `which` (in parallel), in that order.
pub fn run_directions(
    s: &ResolvedScenario,
    o: &Options,
    which: &[usize],
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Vec<Direction>> {
    let all = directions_of(o);
    which
        .par_iter()
        .map(|&i| direction(s, all[i], o, tick))
        .collect()
}

/// Runs the envelope of `s`; `tick` is called after every run (progress).
pub fn run(
    s: &ResolvedScenario,
    o: &Options,
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Envelope> {
    let all: Vec<usize> = (0..directions_of(o).len()).collect();
    Ok(assemble(s, o, run_directions(s, o, &all, tick)?))
}

/// The envelope of every direction's search, in [`directions_of`]'s order.
pub fn assemble(s: &ResolvedScenario, o: &Options, directions: Vec<Direction>) -> Envelope {
    Envelope {
        scenario: s.scenario.name.clone(),
        profile: s.profile().to_string(),
        controller: s.scenario.controller.clone(),
        seeds: o.seeds.clone(),
        base_speed_kn: s.scenario.supply.speed_kn,
        station_lat_ft: s.scenario.station.sep_lat_ft,
        criteria: s.scenario.criteria.clone(),
        max_kn: o.max_kn,
        tol_kn: o.tol_kn,
        min_wind_kn: directions
            .iter()
            .map(|d| d.wind_kn)
            .fold(f64::INFINITY, f64::min),
        runs: directions
            .iter()
            .map(|d| d.trials.iter().map(|t| t.runs.len()).sum::<usize>())
            .sum(),
        directions,
    }
}

/// The most runs a search can take per direction (for a progress bar).
pub fn max_runs(o: &Options) -> u64 {
    let n = (360.0 / o.step_deg).round() as u64;
    n * (2 + (o.max_kn / o.tol_kn).log2().ceil().max(0.0) as u64) * o.seeds.len() as u64
}

impl Envelope {
    /// envelope.md: the table a report takes.
    pub fn markdown(&self) -> String {
        let c = &self.criteria;
        let mut s = format!(
            "# UNREP capability: {} ({}, {})\n\n\
             Station {:.0} ft abeam, base speed {:.1} kn, seeds {:?} (a speed holds when most \
             of its runs hold). Wind and a fully developed sea \
             (Pierson-Moskowitz) from each direction relative to the supply ship's course; the \
             highest wind at which the ship is within +-{:.0} ft of station laterally and +-{:.0} ft \
             along (60 s means) from {:.0} s on, holds it with an RMS lateral error of at most {:.1} ft \
             over the last 200 s, and never comes closer alongside than the station less {:.0} ft. \
             Bisection to {} kn, up to {} kn.\n\n\
             Lowest over all directions: **{:.1} kn**.\n\n\
             | from [deg] | wind [kn] | H_s [ft] | T_p [s] | limited by |\n|---|---|---|---|---|\n",
            self.scenario,
            self.profile,
            self.controller,
            self.station_lat_ft,
            self.base_speed_kn,
            self.seeds,
            c.lat_band_ft,
            c.long_band_ft,
            c.max_time_to_station_s,
            c.max_rms_lat_err_ft,
            c.approach_margin_ft,
            self.tol_kn,
            self.max_kn,
            self.min_wind_kn
        );
        for d in &self.directions {
            s += &format!(
                "| {:.0} | {}{:.1} | {:.1} | {:.1} | {} |\n",
                d.relative_deg,
                if d.at_max { ">= " } else { "" },
                d.wind_kn,
                d.significant_height_ft,
                d.peak_period_s,
                match (&d.limiting, d.failed_at_kn) {
                    (Some(l), Some(k)) => format!("{l} (at {k:.1} kn)"),
                    _ => "held at every speed tried".into(),
                }
            );
        }
        s
    }

    /// envelope.png: the polar capability plot, bow up, directions clockwise.
    pub fn plot(&self, path: &Path) -> anyhow::Result<()> {
        let pts: Vec<(f64, f64)> = self
            .directions
            .iter()
            .chain(self.directions.first())
            .map(|d| {
                let a = d.relative_deg.to_radians();
                (d.wind_kn * a.sin(), d.wind_kn * a.cos())
            })
            .collect();
        let title = format!(
            "UNREP capability, {} ({}, {}): wind [kn] by relative direction",
            self.scenario, self.profile, self.controller
        );
        plots::polar(path, &title, self.max_kn, &pts)
    }
}
