//! The rudder the control ship needs to hold its course in the scenario's
//! wind, sea and current, found by sailing it alone (issue 30): its own
//! plant, disturbance and autopilot (the run's models) on the
//! replenishment course, without the other ships' interaction, and the
//! mean rudder of its last [`MEAN_S`]. NWP 4-01.4 chooses the
//! replenishment course so that the ships ride easily; [`advise`] warns
//! where the control ship would carry much of its rudder just to hold
//! course, and [`courses`] gives that rudder on other courses (`unrep
//! advise`).

use crate::ships::member_view;
use unrep_controller::autopilot::Autopilot;
use unrep_disturbance::DisturbanceNode;
use unrep_msgs::{Measurement, Node, ResolvedScenario};
use unrep_plant::{Plant, PlantInput};

/// How long the ship sails alone [s], and the tail its rudder is averaged over.
pub const SAIL_S: f64 = 300.0;
pub const MEAN_S: f64 = 100.0;

/// A steady rudder above this share of the autopilot's limit is warned of:
/// half the rudder kept for a course change, a gust, the interaction.
pub const WARN_SHARE: f64 = 0.5;

/// The control ship's mean rudder holding course `course_deg` (positive to
/// port) and its autopilot's limit [deg]; None for a ship on its track.
pub fn control_rudder_deg(s: &ResolvedScenario, course_deg: f64) -> Option<(f64, f64)> {
    let c = s.control_index();
    if !s.ships[c].has_nodes() {
        return None;
    }
    let mut v = member_view(s, c);
    v.scenario.supply.course_deg = course_deg;
    v.scenario.group.course_change.clear();
    v.scenario.group.speed_change.clear();
    v.scenario.group.breakaway = None;
    let mut plant = Plant::new(&v);
    let mut sea = DisturbanceNode::new(&v);
    let mut pilot = Autopilot::new(&v);
    let clock = v.clock();
    let mut input = PlantInput::default();
    let (steps, from) = (clock.steps_in(SAIL_S), clock.steps_in(SAIL_S - MEAN_S));
    let (mut sum, mut n) = (0.0, 0.0);
    for k in 0..=steps {
        let t = clock.at(k);
        let state = plant.step(t, &input).ok()?;
        input.disturbance = sea.step(t, &state).ok()?;
        let m = Measurement {
            time: t,
            sep_long_ft: 0.0,
            sep_lat_ft: 0.0,
            heading_rad: state.heading_rad,
            surge_fps: state.surge_fps,
            yaw_rate_rad_s: state.yaw_rate_rad_s,
        };
        input.command = pilot.step(t, &m).ok()?;
        if k >= from {
            sum += state.rudder_deg;
            n += 1.0;
        }
    }
    let limit = unrep_controller::autopilot::RUDDER_LIMIT_DEG.min(v.hull.rudder.stop_deg);
    Some((sum / n, limit))
}

/// The control ship's steady rudder on every course `step_deg` apart
/// (the wind, sea and current as the scenario has them over ground):
/// (course, rudder, limit) [deg].
pub fn courses(s: &ResolvedScenario, step_deg: f64) -> Vec<(f64, f64, f64)> {
    let n = (360.0 / step_deg).round().max(1.0) as usize;
    (0..n)
        .filter_map(|k| {
            let course = k as f64 * 360.0 / n as f64;
            control_rudder_deg(s, course).map(|(r, l)| (course, r, l))
        })
        .collect()
}

/// The course of `courses` whose steady rudder is the least, nearest the
/// scenario's own among equals.
pub fn easiest(s: &ResolvedScenario, table: &[(f64, f64, f64)]) -> Option<(f64, f64)> {
    let own = s.scenario.supply.course_deg;
    let off = |c: f64| ((c - own + 540.0) % 360.0 - 180.0).abs();
    table
        .iter()
        .min_by(|a, b| {
            (a.1.abs(), off(a.0))
                .partial_cmp(&(b.1.abs(), off(b.0)))
                .expect("finite")
        })
        .map(|&(c, r, _)| (c, r))
}

/// A warning where the control ship carries more than [`WARN_SHARE`] of
/// its rudder limit to hold the replenishment course, with the course (of
/// every 15 deg) that needs the least.
pub fn advise(s: &ResolvedScenario) -> Option<String> {
    let course = s.scenario.supply.course_deg;
    let (rudder, limit) = control_rudder_deg(s, course)?;
    if rudder.abs() <= WARN_SHARE * limit {
        return None;
    }
    let table = courses(s, 15.0);
    let best = easiest(s, &table)
        .map(|(c, r)| {
            format!("; course {c:.0} deg needs {r:+.1} deg (`unrep advise` lists every course)")
        })
        .unwrap_or_default();
    Some(format!(
        "ship `{}` needs {rudder:+.1} deg of its {limit:.0} deg rudder limit just to hold course {course} deg in this wind, sea and current (sailed alone for {SAIL_S:.0} s, the mean of the last {MEAN_S:.0} s): little is left for a course change, a gust or the interaction. NWP 4-01.4 chooses the replenishment course so that the ships ride easily{best}",
        s.ships[s.control_index()].name()
    ))
}
