//! Problem geometry (Ch. III A): the supply ship starts at the earth-fixed
//! origin and holds course and speed; separations are measured in its frame.

use crate::config::{ResolvedScenario, FPS_PER_KN};
use crate::messages::ShipState;
use crate::time::SimTime;

/// Earth-fixed position of the supply ship at `t_s` [ft] (north, east).
pub fn supply_position_ft(s: &ResolvedScenario, t_s: f64) -> (f64, f64) {
    // Track::position_ft, without the rest of Track::of (the current).
    let c = s.scenario.supply.course_deg.to_radians();
    let d = s.scenario.supply.speed_kn * FPS_PER_KN * t_s;
    (d * c.cos(), d * c.sin())
}

/// A ship held on its track (the thesis's supply ship, Ch. III A): from
/// the origin at t = 0, on the base course at the base speed over ground.
/// It has no nodes: every node that reads it computes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    course_rad: f64,
    /// cos and sin of the course, once (every reader of every step asks).
    cos_sin: (f64, f64),
    /// Speed over ground [ft/s].
    speed_fps: f64,
    /// Speed through the water along the course [ft/s].
    through_water_fps: f64,
}

impl Track {
    pub fn of(s: &ResolvedScenario) -> Track {
        let course_rad = s.scenario.supply.course_deg.to_radians();
        Track {
            course_rad,
            cos_sin: (course_rad.cos(), course_rad.sin()),
            speed_fps: s.scenario.supply.speed_kn * FPS_PER_KN,
            through_water_fps: supply_speed_through_water_fps(s),
        }
    }

    /// Earth-fixed position at `t_s` [ft] (north, east).
    pub fn position_ft(&self, t_s: f64) -> (f64, f64) {
        let ((c, s), d) = (self.cos_sin, self.speed_fps * t_s);
        (d * c, d * s)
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
    let (sin, cos) = s.scenario.supply.course_deg.to_radians().sin_cos();
    let (dn, de) = (north_ft - sn, east_ft - se);
    (dn * cos + de * sin, -dn * sin + de * cos)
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

/// The control ship's track astern, as a lifeguard keeps station on it
/// (NWP 4-01.4: the lifeguard follows in the control ship's wake): the
/// ship's positions every [`Trail::SPACING_FT`] of its run, and before its
/// start the straight line it came on (its base course).
///
/// A station `D` ft astern on the track is the point `P(D)` of the track
/// that far behind the ship, along the track; its frame is the track's
/// direction there (the chord of the track [`Trail::CHORD_FT`] either side,
/// so the ship's sway in the waves does not turn it). [`Trail::guide`]
/// gives a virtual control ship `D` ahead of `P(D)` on that direction, so
/// a station keeper steering on separations from it keeps `(-D, 0)` on
/// the track: through a turn it turns where the control ship turned.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Trail {
    /// (north, east) [ft], oldest first; the last one within SPACING_FT
    /// of the ship's latest position.
    points: std::collections::VecDeque<(f64, f64)>,
    /// The ship's latest position.
    head: (f64, f64),
    /// The direction the ship came from before its first position [rad].
    base_course_rad: f64,
    /// How far astern the trail is kept [ft].
    keep_ft: f64,
}

impl Trail {
    /// Spacing of the kept positions [ft].
    pub const SPACING_FT: f64 = 10.0;
    /// Half the chord that gives the track's direction at a point [ft].
    pub const CHORD_FT: f64 = 200.0;

    /// A trail for stations up to `astern_ft` behind a ship now at
    /// (`north_ft`, `east_ft`), which came on `base_course_rad`.
    pub fn new(north_ft: f64, east_ft: f64, base_course_rad: f64, astern_ft: f64) -> Trail {
        Trail {
            points: [(north_ft, east_ft)].into(),
            head: (north_ft, east_ft),
            base_course_rad,
            keep_ft: astern_ft + 2.0 * Self::CHORD_FT + Self::SPACING_FT,
        }
    }

    /// The ship's position now.
    pub fn push(&mut self, north_ft: f64, east_ft: f64) {
        self.head = (north_ft, east_ft);
        let last = *self.points.back().expect("never empty");
        if (north_ft - last.0).hypot(east_ft - last.1) >= Self::SPACING_FT {
            self.points.push_back((north_ft, east_ft));
        }
        // Drop what lies beyond keep_ft astern (the second oldest point
        // already that far back).
        while self.points.len() > 2 && self.arc_to(1) > self.keep_ft {
            self.points.pop_front();
        }
    }

    /// Arc length from the head back to point `i` [ft].
    fn arc_to(&self, i: usize) -> f64 {
        let mut s = 0.0;
        let mut prev = self.head;
        for p in self.points.iter().skip(i).rev() {
            s += (prev.0 - p.0).hypot(prev.1 - p.1);
            prev = *p;
        }
        s
    }

    /// The point `d_ft` astern of the ship along its track.
    pub fn point(&self, d_ft: f64) -> (f64, f64) {
        let mut left = d_ft.max(0.0);
        let mut prev = self.head;
        for p in self.points.iter().rev() {
            let seg = (prev.0 - p.0).hypot(prev.1 - p.1);
            if seg >= left && seg > 0.0 {
                let f = left / seg;
                return (prev.0 + (p.0 - prev.0) * f, prev.1 + (p.1 - prev.1) * f);
            }
            left -= seg;
            prev = *p;
        }
        // Before the first position: the straight line it came on.
        let (s, c) = self.base_course_rad.sin_cos();
        (prev.0 - left * c, prev.1 - left * s)
    }

    /// The direction of the track at `d_ft` astern [rad]: the chord from
    /// CHORD_FT further astern to CHORD_FT nearer (no nearer than the ship).
    pub fn direction_rad(&self, d_ft: f64) -> f64 {
        let near = (d_ft - Self::CHORD_FT).max(0.0);
        let (a, b) = (self.point(d_ft + Self::CHORD_FT), self.point(near));
        (b.1 - a.1).atan2(b.0 - a.0)
    }

    /// The virtual control ship of a station `d_ft` astern on the track:
    /// (north, east, course) `d_ft` ahead of `P(d_ft)` along the track's
    /// direction there.
    pub fn guide(&self, d_ft: f64) -> (f64, f64, f64) {
        let (n, e) = self.point(d_ft);
        let course = self.direction_rad(d_ft);
        let (s, c) = course.sin_cos();
        (n + d_ft * c, e + d_ft * s, course)
    }
}

#[cfg(test)]
mod trail_tests {
    use super::Trail;

    /// A ship at 20 ft/s on course 0 for 200 s, then turning at 0.1 deg/s
    /// to 5 deg and on: its positions every 0.05 s, by exact integration
    /// of the course.
    fn sailed() -> (Trail, Vec<(f64, f64, f64)>) {
        let mut t = Trail::new(0.0, 0.0, 0.0, 3000.0);
        let (mut n, mut e) = (0.0f64, 0.0f64);
        let mut states = vec![];
        let dt = 0.05;
        for k in 1..=(600.0 / dt) as usize {
            let time = k as f64 * dt;
            let psi = (0.1f64 * (time - 200.0).clamp(0.0, 50.0)).to_radians();
            n += 20.0 * psi.cos() * dt;
            e += 20.0 * psi.sin() * dt;
            t.push(n, e);
            states.push((n, e, psi));
        }
        (t, states)
    }

    #[test]
    fn on_a_straight_track_the_guide_is_the_ship() {
        let mut t = Trail::new(100.0, 50.0, 0.0, 3000.0);
        for k in 1..=2000 {
            t.push(100.0 + 1.2 * k as f64, 50.0);
        }
        let (n, e, c) = t.guide(3000.0);
        assert!(
            (n - 2500.0).abs() < 1e-9 && (e - 50.0).abs() < 1e-9,
            "{n} {e}"
        );
        assert!(c.abs() < 1e-12);
        // Early on, astern of where the ship started: the line it came on.
        let early = Trail::new(0.0, 0.0, 90f64.to_radians(), 3000.0);
        let p = early.point(3000.0);
        assert!((p.0).abs() < 1e-9 && (p.1 + 3000.0).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn after_a_turn_the_station_lies_where_the_ship_was_not_on_a_pivot() {
        let (t, states) = sailed();
        // 3000 ft astern at 20 ft/s is 150 s ago, by arc length: at 600 s,
        // the ship's position at 450 s (after the turn, which ended at 250 s).
        let want = states[(450.0 / 0.05) as usize - 1];
        let p = t.point(3000.0);
        assert!(
            (p.0 - want.0).hypot(p.1 - want.1) < 0.5,
            "{p:?} vs {want:?}"
        );
        let c = t.direction_rad(3000.0);
        assert!((c - 5f64.to_radians()).abs() < 1e-6, "{}", c.to_degrees());
        // Part way through, at 300 s: the station at 150 s' position, on
        // the old course, and its frame the old course (a pivot about the
        // ship would put it 3000 sin 5 deg = 261 ft to port of the track).
        let mut mid = Trail::new(0.0, 0.0, 0.0, 3000.0);
        for s in &states[..(300.0 / 0.05) as usize] {
            mid.push(s.0, s.1);
        }
        let at150 = states[(150.0 / 0.05) as usize - 1];
        let p = mid.point(3000.0);
        assert!(
            (p.0 - at150.0).hypot(p.1 - at150.1) < 0.5,
            "{p:?} vs {at150:?}"
        );
        assert!(p.1.abs() < 1e-9, "on the old track: {p:?}");
        assert!(mid.direction_rad(3000.0).abs() < 1e-9);
        // Kept no further than needed.
        assert!(t.points.len() <= (3000.0 + 2.0 * Trail::CHORD_FT) as usize / 10 + 3);
    }
}
