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

/// One course change as sailed ([`GroupPlan::turns`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    pub at_s: f64,
    pub from_deg: f64,
    pub to_deg: f64,
    pub duration_s: f64,
}

impl Turn {
    /// When the new course is reached [s].
    pub fn end_s(&self) -> f64 {
        self.at_s + self.duration_s
    }
}

/// The largest rate of a minimum-jerk turn, in steps per duration: the
/// rate of [`min_jerk`] at its midpoint, 30/4 - 60/8 + 30/16.
pub const MIN_JERK_PEAK: f64 = 1.875;

/// The minimum-jerk profile (Flash & Hogan 1985) at `tau` in [0, 1]: the
/// fraction done, s = 10 tau^3 - 15 tau^4 + 6 tau^5, and its first three
/// derivatives in tau. Rate and acceleration are zero at both ends.
pub fn min_jerk(tau: f64) -> [f64; 4] {
    let t2 = tau * tau;
    [
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
        60.0 * (1.0 - 6.0 * tau + 6.0 * t2),
    ]
}

/// The replenishment course ordered at an instant and its first three
/// rates ([`GroupPlan::course`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CourseOrder {
    pub course_rad: f64,
    pub rate_rad_s: f64,
    pub accel_rad_s2: f64,
    pub jerk_rad_s3: f64,
}

/// The `[group]` table: the plan of the control ship and of a breakaway.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupPlan {
    #[serde(default)]
    pub course_change: Vec<CourseChange>,
    #[serde(default)]
    pub speed_change: Vec<SpeedChange>,
    /// The largest rate the replenishment course is changed at [deg/s]:
    /// the order the control ship's autopilot steers and the frame every
    /// station turns with ([`GroupPlan::course`]).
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

    /// Each course change as sailed from `base_deg`: its start [s], the
    /// course it starts from and the one it orders [deg], and how long it
    /// takes [s]: a minimum-jerk turn whose largest rate is
    /// `turn_rate_deg_s`, 1.875 x the step over the rate ([`min_jerk`]).
    pub fn turns(&self, base_deg: f64) -> impl Iterator<Item = Turn> + '_ {
        let mut from_deg = base_deg;
        self.course_change.iter().map(move |ch| {
            let t = Turn {
                at_s: ch.at_s,
                from_deg,
                to_deg: ch.course_deg,
                duration_s: MIN_JERK_PEAK * (ch.course_deg - from_deg).abs() / self.turn_rate_deg_s,
            };
            from_deg = ch.course_deg;
            t
        })
    }

    /// The replenishment course ordered at `t_s` and its rates: `base_deg`,
    /// then each change of [`GroupPlan::turns`] from its time on. The order
    /// is smooth to the acceleration, so a ship that follows it (and every
    /// station, which turns with it) is never asked for a step in turn rate.
    pub fn course(&self, base_deg: f64, t_s: f64) -> CourseOrder {
        let mut c = [base_deg, 0.0, 0.0, 0.0];
        for turn in self.turns(base_deg) {
            if t_s <= turn.at_s {
                break;
            }
            let d = turn.to_deg - turn.from_deg;
            c = if t_s >= turn.end_s() {
                [turn.to_deg, 0.0, 0.0, 0.0]
            } else {
                let s = min_jerk((t_s - turn.at_s) / turn.duration_s);
                let per = 1.0 / turn.duration_s;
                [
                    turn.from_deg + d * s[0],
                    d * s[1] * per,
                    d * s[2] * per * per,
                    d * s[3] * per * per * per,
                ]
            };
        }
        CourseOrder {
            course_rad: c[0].to_radians(),
            rate_rad_s: c[1].to_radians(),
            accel_rad_s2: c[2].to_radians(),
            jerk_rad_s3: c[3].to_radians(),
        }
    }

    /// The replenishment course at `t_s` [rad] ([`GroupPlan::course`]).
    pub fn course_rad(&self, base_deg: f64, t_s: f64) -> f64 {
        self.course(base_deg, t_s).course_rad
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> GroupPlan {
        GroupPlan {
            course_change: vec![
                CourseChange {
                    at_s: 100.0,
                    course_deg: 5.0,
                },
                CourseChange {
                    at_s: 300.0,
                    course_deg: 2.0,
                },
            ],
            turn_rate_deg_s: 0.1,
            ..Default::default()
        }
    }

    /// The turn worked out by hand: 5 deg at a peak 0.1 deg/s takes
    /// 1.875 x 5 / 0.1 = 93.75 s, is half done at its midpoint, turns at
    /// 0.1 deg/s there, and its rates are the central differences of the
    /// course (a second method).
    #[test]
    fn a_course_change_is_a_minimum_jerk_turn_at_the_ordered_peak_rate() {
        let p = plan();
        let turns: Vec<Turn> = p.turns(0.0).collect();
        assert_eq!(turns[0].duration_s, 93.75);
        assert_eq!((turns[1].from_deg, turns[1].to_deg), (5.0, 2.0));
        assert!((turns[1].duration_s - 56.25).abs() < 1e-12);
        let mid = p.course(0.0, 100.0 + 93.75 / 2.0);
        assert!((mid.course_rad.to_degrees() - 2.5).abs() < 1e-12);
        assert!((mid.rate_rad_s.to_degrees() - 0.1).abs() < 1e-12);
        assert!(mid.accel_rad_s2.abs() < 1e-15);
        for t in [100.0, 193.75, 250.0, 900.0] {
            let c = p.course(0.0, t);
            assert_eq!((c.rate_rad_s, c.accel_rad_s2), (0.0, 0.0), "{t} s");
        }
        assert_eq!(p.course_rad(0.0, 250.0), 5f64.to_radians());
        let h = 1e-3;
        for t in [110.0, 130.0, 160.0, 185.0, 310.0, 340.0] {
            let (a, b) = (p.course(0.0, t - h), p.course(0.0, t + h));
            let c = p.course(0.0, t);
            let rate = (b.course_rad - a.course_rad) / (2.0 * h);
            let accel = (b.rate_rad_s - a.rate_rad_s) / (2.0 * h);
            let jerk = (b.accel_rad_s2 - a.accel_rad_s2) / (2.0 * h);
            assert!((rate - c.rate_rad_s).abs() < 1e-9, "{t} s: rate");
            assert!((accel - c.accel_rad_s2).abs() < 1e-9, "{t} s: accel");
            assert!((jerk - c.jerk_rad_s3).abs() < 1e-9, "{t} s: jerk");
        }
    }
}
