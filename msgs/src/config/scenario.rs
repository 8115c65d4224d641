//! A scenario file: its run, ships, sea and air, controllers and network.

use super::controllers::{ConningOfficer, Criteria, Lqg, StationKeeper};
use super::environment::{
    fully_developed_sea, Current, Noise, Sea, SeaState, Venturi, Waves, Wind,
};
use super::nmea::Nmea;
use super::profile::{Profile, FPS_PER_KN};
use super::run::{Checkpoint, GeoConfig, Network, Periods, Restart};
use super::ships::{GroupPlan, ShipSpec};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A run: hull, profile, geometry, disturbances, controller, periods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Hull file, relative to the scenario file.
    pub hull: PathBuf,
    pub profile: Profile,
    /// Seed of every random draw of the run.
    #[serde(default = "one")]
    pub seed: u64,
    /// Simulated duration [s].
    pub duration_s: f64,
    /// Base step rate [Hz] (20 Hz unless the scenario says otherwise).
    #[serde(default = "twenty")]
    pub base_rate_hz: u32,
    /// Controller name (`conning-officer`).
    #[serde(default = "default_controller")]
    pub controller: String,
    #[serde(default)]
    pub supply: Supply,
    #[serde(default)]
    pub receiver: Receiver,
    #[serde(default)]
    pub station: Station,
    #[serde(default)]
    pub noise: Noise,
    #[serde(default)]
    pub wind: Wind,
    #[serde(default)]
    pub sea: Sea,
    #[serde(default)]
    pub venturi: Venturi,
    #[serde(default)]
    pub current: Current,
    #[serde(default)]
    pub waves: Waves,
    #[serde(default)]
    pub criteria: Criteria,
    #[serde(default)]
    pub conning_officer: ConningOfficer,
    #[serde(default)]
    pub station_keeper: StationKeeper,
    #[serde(default)]
    pub lqg: Lqg,
    #[serde(default)]
    pub periods: Periods,
    #[serde(default)]
    pub network: Network,
    #[serde(default)]
    pub checkpoint: Checkpoint,
    #[serde(default)]
    pub restart: Restart,
    /// Where and when the run is on the earth (docs/hil.md).
    #[serde(default)]
    pub geo: GeoConfig,
    /// The NMEA 0183 / AIS bridge (docs/hil.md): present, the launcher
    /// starts it with the run.
    #[serde(default)]
    pub nmea: Option<Nmea>,
    /// A replenishment group (docs/group.md): one table per ship; none: the
    /// two-ship scenario of `[supply]`, `[receiver]` and `[station]`.
    #[serde(default, rename = "ship", skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<ShipSpec>,
    /// The group's plan: course and speed changes, a breakaway.
    #[serde(default, skip_serializing_if = "GroupPlan::is_default")]
    pub group: GroupPlan,
}

fn one() -> u64 {
    1
}
fn twenty() -> u32 {
    20
}
fn default_controller() -> String {
    "conning-officer".into()
}

/// The supply ship: at the origin at t = 0, steady on course and speed (Ch. III A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Supply {
    /// Base course, the supply ship's course over ground [deg true].
    pub course_deg: f64,
    /// Base speed, over ground [kn].
    pub speed_kn: f64,
    /// The supply ship's hull file, relative to the scenario file (default:
    /// the built-in T-AO-187 oiler, config/hulls/t-ao-187.toml).
    pub hull: Option<PathBuf>,
    /// Held on its track (the thesis's guide, Ch. III A) instead of steered
    /// by its autopilot. Default: on its track in thesis-1996, steered in
    /// corrected (docs/model.md, decision 21).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kinematic: Option<bool>,
}
impl Default for Supply {
    fn default() -> Self {
        Supply {
            course_deg: 0.0,
            speed_kn: 14.0,
            hull: None,
            kinematic: None,
        }
    }
}

/// The receiving ship's start: 1000 yd astern, on base course and speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Receiver {
    pub start_sep_long_ft: f64,
    pub start_sep_lat_ft: f64,
    pub start_speed_kn: f64,
}
impl Default for Receiver {
    fn default() -> Self {
        Receiver {
            start_sep_long_ft: -3000.0,
            start_sep_lat_ft: 0.0,
            start_speed_kn: 14.0,
        }
    }
}

/// The replenishment station relative to the supply ship: (0, 130) ft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Station {
    pub sep_long_ft: f64,
    pub sep_lat_ft: f64,
}
impl Default for Station {
    fn default() -> Self {
        Station {
            sep_long_ft: 0.0,
            sep_lat_ft: 130.0,
        }
    }
}

impl Scenario {
    /// The `corrected` profile's seaway: `[waves]`, with what it leaves out
    /// taken from the wind (a fully developed sea from the wind's
    /// direction). None: no waves.
    pub fn sea_state(&self) -> Option<SeaState> {
        let w = &self.waves;
        let (hs, tp) = fully_developed_sea(self.wind.speed_kn * FPS_PER_KN);
        let hs = w.significant_height_ft.unwrap_or(hs);
        let tp = w.peak_period_s.unwrap_or(tp);
        (w.enabled && hs > 0.0 && tp.is_finite()).then_some(SeaState {
            significant_height_ft: hs,
            peak_period_s: tp,
            from_deg: w.from_deg.unwrap_or(self.wind.from_deg),
        })
    }
}
