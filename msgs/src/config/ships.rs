//! The ships of a run (docs/group.md): `[[ship]]` tables, each a ship with
//! its own hull, role, start, station and controller, and the `[group]`
//! plan of the control ship (course and speed changes, NWP 4-01.4) and of
//! an emergency breakaway.

use super::nmea::Nmea;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What a ship does in the group (NWP 4-01.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// The control ship: holds the replenishment course and speed (the
    /// supply ship of a two-ship scenario).
    Control,
    /// A receiving ship: closes to its station alongside and holds it.
    Receiver,
    /// The lifeguard ship: keeps station astern of the group.
    Lifeguard,
}

/// The side of the control ship a station is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    Port,
    Starboard,
    Astern,
}

/// A ship's start, relative to the control ship's start (its midships at
/// the origin), in the frame of the replenishment course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShipStart {
    /// Longitudinal separation, positive ahead [ft].
    pub sep_long_ft: f64,
    /// Lateral separation, positive to starboard [ft].
    pub sep_lat_ft: f64,
    /// Speed through the water [kn]; default: the replenishment speed.
    #[serde(default)]
    pub speed_kn: Option<f64>,
}

/// A station relative to the control ship, in the frame of the
/// replenishment course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShipStation {
    pub side: Side,
    /// Longitudinal separation, positive ahead [ft].
    #[serde(default)]
    pub sep_long_ft: f64,
    /// Lateral separation, positive to starboard [ft] (its sign is the side's).
    #[serde(default)]
    pub sep_lat_ft: f64,
}

/// One `[[ship]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShipSpec {
    pub name: String,
    pub role: Role,
    /// Hull file, relative to the scenario file. Default: the scenario's
    /// `hull` for a receiver or lifeguard, `supply.hull` (or the built-in
    /// T-AO-187) for the control ship.
    #[serde(default)]
    pub hull: Option<PathBuf>,
    /// Start (receivers and lifeguard; the control ship starts at the origin).
    #[serde(default)]
    pub start: Option<ShipStart>,
    /// Station (receivers and lifeguard).
    #[serde(default)]
    pub station: Option<ShipStation>,
    /// Controller: `autopilot` for the control ship (its default), one of
    /// the in-process controllers for the others (default: the scenario's
    /// `controller`).
    #[serde(default)]
    pub controller: Option<String>,
    /// Control ship only: held on its track (the thesis's guide, Ch. III A)
    /// instead of a plant. Default: kinematic in thesis-1996, a plant in
    /// corrected.
    #[serde(default)]
    pub kinematic: Option<bool>,
    /// A receiver's or lifeguard's own NMEA 0183 / AIS bridge (docs/hil.md):
    /// its sentences on its own port and talkers, every other ship an AIS
    /// target, and (`controller = "nmea"`) its own device at its helm. The
    /// top-level `[nmea]` is the bridge of `[nmea] ship`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nmea: Option<Nmea>,
}

/// A scheduled change of the replenishment course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CourseChange {
    pub at_s: f64,
    /// The new replenishment course [deg true].
    pub course_deg: f64,
}

/// A scheduled change of the replenishment speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedChange {
    pub at_s: f64,
    /// The new replenishment speed over ground [kn].
    pub speed_kn: f64,
}

/// An emergency breakaway (NWP 4-01.4): at `at_s` the ships named open out
/// from the control ship and speed up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Breakaway {
    pub at_s: f64,
    /// The receivers that break away.
    pub ships: Vec<String>,
    /// Speed ordered above the replenishment speed [kn].
    #[serde(default = "five")]
    pub speed_increase_kn: f64,
    /// Heading ordered away from the control ship, off the replenishment
    /// course [deg]: small, so the stern does not swing in.
    #[serde(default = "five")]
    pub open_deg: f64,
    /// The rudder limit while breaking away [deg].
    #[serde(default = "ten")]
    pub rudder_limit_deg: f64,
    /// The lateral separation counted as clear [ft].
    #[serde(default = "two_hundred")]
    pub safe_sep_lat_ft: f64,
}

fn five() -> f64 {
    5.0
}
fn ten() -> f64 {
    10.0
}
fn two_hundred() -> f64 {
    200.0
}
fn half() -> f64 {
    0.5
}

/// The `[group]` table: the plan of the control ship and of a breakaway.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupPlan {
    #[serde(default)]
    pub course_change: Vec<CourseChange>,
    #[serde(default)]
    pub speed_change: Vec<SpeedChange>,
    /// The rate the replenishment course is changed at [deg/s]: the order
    /// the control ship's autopilot steers and the frame every station
    /// turns with.
    #[serde(default = "half")]
    pub turn_rate_deg_s: f64,
    #[serde(default)]
    pub breakaway: Option<Breakaway>,
}

impl Default for GroupPlan {
    fn default() -> Self {
        GroupPlan {
            course_change: vec![],
            speed_change: vec![],
            turn_rate_deg_s: 0.5,
            breakaway: None,
        }
    }
}

impl GroupPlan {
    pub fn is_default(&self) -> bool {
        *self == GroupPlan::default()
    }

    /// The replenishment course at `t_s` [rad]: `base_deg`, then each
    /// change taken at `turn_rate_deg_s` from its time on.
    pub fn course_rad(&self, base_deg: f64, t_s: f64) -> f64 {
        let mut c = base_deg;
        for ch in &self.course_change {
            if t_s <= ch.at_s {
                break;
            }
            let d = ch.course_deg - c;
            let done = self.turn_rate_deg_s * (t_s - ch.at_s);
            c = if done >= d.abs() {
                ch.course_deg
            } else {
                c + done * d.signum()
            };
        }
        c.to_radians()
    }

    /// The replenishment speed over ground at `t_s` [kn]: a step at each change.
    pub fn speed_kn(&self, base_kn: f64, t_s: f64) -> f64 {
        self.speed_change
            .iter()
            .take_while(|ch| t_s > ch.at_s)
            .last()
            .map_or(base_kn, |ch| ch.speed_kn)
    }
}

/// The controllers a receiver or lifeguard can have: the built-in ones,
/// `external` (a process started by hand) and `nmea` (a device at its
/// helm, through its bridge).
pub const SHIP_CONTROLLERS: &[&str] = &[
    "conning-officer",
    "station-keeper",
    "lqg",
    "external",
    "nmea",
];
/// The control ship's autopilot.
pub const AUTOPILOT: &str = "autopilot";
