//! Problem geometry (Ch. III A): the supply ship starts at the earth-fixed
//! origin and holds course and speed; separations are measured in its frame.

use crate::config::{ResolvedScenario, FPS_PER_KN};
use crate::messages::ShipState;
use crate::time::SimTime;

/// Earth-fixed position of the supply ship at `t_s` [ft] (north, east).
pub fn supply_position_ft(s: &ResolvedScenario, t_s: f64) -> (f64, f64) {
    Track::of(s).position_ft(t_s)
}

/// A ship held on its track (the thesis's supply ship, Ch. III A): from
/// the origin at t = 0, on the base course at the base speed over ground.
/// It has no nodes: every node that reads it computes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    course_rad: f64,
    /// Speed over ground [ft/s].
    speed_fps: f64,
    /// Speed through the water along the course [ft/s].
    through_water_fps: f64,
}

impl Track {
    pub fn of(s: &ResolvedScenario) -> Track {
        Track {
            course_rad: s.scenario.supply.course_deg.to_radians(),
            speed_fps: s.scenario.supply.speed_kn * FPS_PER_KN,
            through_water_fps: supply_speed_through_water_fps(s),
        }
    }

    /// Earth-fixed position at `t_s` [ft] (north, east).
    pub fn position_ft(&self, t_s: f64) -> (f64, f64) {
        let (c, d) = (self.course_rad, self.speed_fps * t_s);
        (d * c.cos(), d * c.sin())
    }

    /// The ship's state at `time`, as a plant would report it.
    pub fn state(&self, time: SimTime) -> ShipState {
        let (n, e) = self.position_ft(time.t_s());
        ShipState {
            time,
            x_north_ft: n,
            y_east_ft: e,
            heading_rad: self.course_rad,
            surge_fps: self.through_water_fps,
            ..Default::default()
        }
    }
}

/// Separation of a point from the supply ship, in the supply ship's base-course
/// frame: (longitudinal positive ahead, lateral positive to starboard) [ft].
pub fn separation_ft(s: &ResolvedScenario, t_s: f64, north_ft: f64, east_ft: f64) -> (f64, f64) {
    let (sn, se) = supply_position_ft(s, t_s);
    let c = s.scenario.supply.course_deg.to_radians();
    let (dn, de) = (north_ft - sn, east_ft - se);
    (dn * c.cos() + de * c.sin(), -dn * c.sin() + de * c.cos())
}

/// The current's velocity over ground [ft/s] (north, east).
pub fn current_fps(s: &ResolvedScenario) -> (f64, f64) {
    let c = &s.scenario.current;
    let t = c.toward_deg.to_radians();
    let v = c.speed_kn * FPS_PER_KN;
    (v * t.cos(), v * t.sin())
}

/// The supply ship's speed through the water along its course [ft/s]: its
/// speed over ground less the current's component along the course.
pub fn supply_speed_through_water_fps(s: &ResolvedScenario) -> f64 {
    let (cn, ce) = current_fps(s);
    let c = s.scenario.supply.course_deg.to_radians();
    s.scenario.supply.speed_kn * FPS_PER_KN - (cn * c.cos() + ce * c.sin())
}

/// True separation of the receiving ship.
pub fn true_separation_ft(s: &ResolvedScenario, st: &ShipState) -> (f64, f64) {
    separation_ft(s, st.time.t_s(), st.x_north_ft, st.y_east_ft)
}

/// The receiving ship at t = 0: at its start separation, on base course, at
/// start speed. The shaft speed is 0 here because it depends on the plant's
/// engine model; no node reads it before the plant's own step-0 output, which
/// carries the trimmed value.
pub fn initial_ship_state(s: &ResolvedScenario) -> ShipState {
    let c = s.scenario.supply.course_deg.to_radians();
    let (l, t) = (
        s.scenario.receiver.start_sep_long_ft,
        s.scenario.receiver.start_sep_lat_ft,
    );
    ShipState {
        time: SimTime::default(),
        x_north_ft: l * c.cos() - t * c.sin(),
        y_east_ft: l * c.sin() + t * c.cos(),
        heading_rad: c,
        surge_fps: s.scenario.receiver.start_speed_kn * FPS_PER_KN,
        sway_fps: 0.0,
        yaw_rate_rad_s: 0.0,
        rudder_deg: 0.0,
        shaft_rps: 0.0,
    }
}
