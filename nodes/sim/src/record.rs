//! What a run produced, whatever ran it: the state hash, every ship's
//! figures and every pair's, and the figures the run is compared by (its
//! worst receiver's: a two-ship run's receiver).

use crate::summary::{Collision, Metrics, Row, Verdict};
use serde::Serialize;
use unrep_msgs::config::Role;
use unrep_msgs::Profile;

/// A ship's figures in a run's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShipReport {
    pub name: String,
    pub role: Role,
    pub hull: String,
    pub controller: String,
    pub kinematic: bool,
    /// Against its station (relative to the control ship in the frame of
    /// the replenishment course); None for the control ship.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub station: Option<Metrics>,
    /// A receiver against the scenario's `[criteria]`, as a two-ship run is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criteria: Option<Verdict>,
    /// Lifeguard, over the whole run: the largest |range - station range|,
    /// the range measured from its station's virtual control ship on the
    /// track astern (docs/group.md, "The lifeguard") [yd] ...
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_range_err_yd: Option<f64>,
    /// ... and the largest distance from its station on the control ship's
    /// track [yd].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_station_err_yd: Option<f64>,
    /// Control ship: the largest |heading - ordered course| [deg], over the
    /// run and outside the course changes (from a change's order until 120 s
    /// after the new course is ordered in full).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_heading_err_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_heading_err_steady_deg: Option<f64>,
    /// Control ship: its mean rudder [deg] (positive to port) and the mean
    /// interaction yaw moment on it [lbf ft] (positive bow to starboard)
    /// over the steady window ([`STEADY_S`] before any change).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady: Option<Steady>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub breakaway: Option<BreakawayReport>,
}

/// The control ship alongside, steady.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Steady {
    pub from_s: f64,
    pub to_s: f64,
    pub mean_rudder_deg: f64,
    pub mean_interaction_yaw_lbf_ft: f64,
    pub mean_interaction_sway_lbf: f64,
}

/// A breakaway as it went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BreakawayReport {
    pub at_s: f64,
    /// Time from the breakaway's start until the lateral separation from
    /// the control ship reached the safe separation (None: never).
    pub time_to_safe_s: Option<f64>,
    /// Closest lateral separation on the way, toward the station's side [ft].
    pub min_lat_sep_ft: f64,
    /// Closest clearance to the control ship on the way [ft].
    pub min_clearance_ft: f64,
}

/// A pair's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairReport {
    pub a: String,
    pub b: String,
    pub min_clearance_ft: f64,
    pub at_s: f64,
}

/// The control ship's steady window alongside [s]: the last 200 s before
/// the first course change or breakaway (or the end of the run).
pub const STEADY_S: f64 = 200.0;

/// What a run produced.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    pub scenario: String,
    pub profile: Profile,
    pub steps: u64,
    pub state_hash: String,
    /// The figures the run is compared by: its worst receiver's, figure by
    /// figure ([`worst_receiver`]); a two-ship run's receiver's.
    pub metrics: Metrics,
    pub ships: Vec<ShipReport>,
    pub pairs: Vec<PairReport>,
    /// The hulls of two ships touched: the run ended there.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision: Option<Collision>,
    /// Every ship's rows for the plots (none for the control ship), thinned
    /// as [`crate::summary::Tracker`] thins them.
    #[serde(skip)]
    pub rows: Vec<Vec<Row>>,
}

impl RunRecord {
    /// The run against `[criteria]`: the first receiver's verdict that
    /// fails (naming the ship when there are several), or a pass.
    pub fn verdict(&self) -> Verdict {
        let judged: Vec<&ShipReport> = self.ships.iter().filter(|x| x.criteria.is_some()).collect();
        let failed = judged
            .iter()
            .find(|x| x.criteria.as_ref().is_some_and(|v| !v.passed));
        match failed {
            None => Verdict {
                passed: true,
                limiting: None,
            },
            Some(x) => {
                let why = x.criteria.as_ref().and_then(|v| v.limiting.clone());
                Verdict {
                    passed: false,
                    limiting: match (why, judged.len()) {
                        (Some(w), n) if n > 1 => Some(format!("`{}`: {w}", x.name)),
                        (w, _) => w,
                    },
                }
            }
        }
    }
}

/// The figures of a run's worst receiver, figure by figure: the latest
/// time to station (None if one never settles), the largest RMS errors,
/// rudder, rudder rate and speed, the closest approach alongside, and the
/// closest clearance of any pair (what a campaign or sweep compares runs by).
pub fn worst_receiver(
    ships: &[ShipReport],
    pairs: &[PairReport],
    collision: Option<&Collision>,
) -> Metrics {
    let rs: Vec<&Metrics> = ships
        .iter()
        .filter(|x| x.role == Role::Receiver)
        .filter_map(|x| x.station.as_ref())
        .collect();
    let max = |f: &dyn Fn(&Metrics) -> f64| rs.iter().map(|m| f(m)).fold(f64::NAN, f64::max);
    let latest = |f: &dyn Fn(&Metrics) -> Option<f64>| {
        rs.iter()
            .map(|m| f(m))
            .collect::<Option<Vec<f64>>>()
            .map(|v| v.into_iter().fold(f64::NAN, f64::max))
    };
    Metrics {
        time_to_station_s: latest(&|m| m.time_to_station_s),
        time_in_band_s: latest(&|m| m.time_in_band_s),
        t_lat5_s: latest(&|m| m.t_lat5_s),
        min_lat_sep_alongside_ft: rs
            .iter()
            .filter_map(|m| m.min_lat_sep_alongside_ft)
            .reduce(f64::min),
        min_clearance_ft: pairs
            .iter()
            .map(|p| p.min_clearance_ft)
            .fold(f64::INFINITY, f64::min),
        rms_lat_err_ft: max(&|m| m.rms_lat_err_ft),
        rms_long_err_ft: max(&|m| m.rms_long_err_ft),
        rms_rudder_rate_deg_s: max(&|m| m.rms_rudder_rate_deg_s),
        max_rudder_deg: max(&|m| m.max_rudder_deg),
        max_speed_kn: max(&|m| m.max_speed_kn),
        collision: collision.cloned(),
    }
}
