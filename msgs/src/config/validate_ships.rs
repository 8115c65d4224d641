//! The checks of a run's ships and of the group plan that need no hull.

use super::check::ConfigError;
use super::profile::Profile;
use super::scenario::Scenario;
use super::ships::*;
use std::path::Path;

pub fn fail(
    file: &Path,
    field: String,
    value: impl std::fmt::Display,
    reason: &str,
) -> ConfigError {
    ConfigError::Value {
        file: file.to_path_buf(),
        field,
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// Checks the `[[ship]]` tables and the `[group]` plan (what needs no hull).
pub fn validate(sc: &Scenario, file: &Path) -> Result<(), ConfigError> {
    let ships = &sc.ships;
    if ships.is_empty() {
        // The two-ship form: its supply ship and its plan.
        if sc.profile == Profile::Thesis1996 && sc.supply.kinematic == Some(false) {
            return Err(fail(
                file,
                "supply.kinematic".into(),
                false,
                "thesis-1996 has the thesis's kinematic guide (Ch. III A): a steered supply ship needs the corrected profile",
            ));
        }
        return validate_plan(sc, file);
    }
    let controls: Vec<usize> = (0..ships.len())
        .filter(|&i| ships[i].role == Role::Control)
        .collect();
    match controls.as_slice() {
        [_] => {}
        [] => {
            return Err(fail(
                file,
                "ship.role".into(),
                "(none is \"control\")",
                "a group has exactly one control ship",
            ))
        }
        [a, b, ..] => {
            return Err(fail(
                file,
                format!("ship[{b}].role"),
                format!("\"control\" (ship `{}`)", ships[*b].name),
                &format!(
                    "a group has exactly one control ship, and ship[{a}] (`{}`) is one",
                    ships[*a].name
                ),
            ))
        }
    }
    if !ships.iter().any(|s| s.role == Role::Receiver) {
        return Err(fail(
            file,
            "ship.role".into(),
            "(none is \"receiver\")",
            "a group has at least one receiver",
        ));
    }
    for (i, s) in ships.iter().enumerate() {
        validate_ship(sc, file, i, s)?;
    }
    let lifeguards: Vec<usize> = (0..ships.len())
        .filter(|&i| ships[i].role == Role::Lifeguard)
        .collect();
    if let [a, b, ..] = lifeguards.as_slice() {
        return Err(fail(
            file,
            format!("ship[{b}].role"),
            "\"lifeguard\"",
            &format!(
                "a group has at most one lifeguard, and ship[{a}] (`{}`) is one: with a receiver on each side at the most, a group is at most four ships (NWP 4-01.4: the next ship to replenish waits as lifeguard astern)",
                ships[*a].name
            ),
        ));
    }
    validate_sides(sc, file)?;
    validate_starts(sc, file)?;
    validate_plan(sc, file)
}

fn validate_ship(sc: &Scenario, file: &Path, i: usize, s: &ShipSpec) -> Result<(), ConfigError> {
    let f = |field: &str| format!("ship[{i}].{field}");
    if s.name.is_empty()
        || !s
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(fail(
            file,
            f("name"),
            format!("{:?}", s.name),
            "a ship's name is letters, digits, - and _ (it names topics and files)",
        ));
    }
    if let Some(j) = sc.ships[..i]
        .iter()
        .position(|o| o.name.eq_ignore_ascii_case(&s.name))
    {
        let why = if sc.ships[j].name == s.name {
            format!("ship[{j}] has the same name")
        } else {
            format!(
                "ship[{j}] is `{}`: names may not differ only in case (a ship's name names its log files, which a case-insensitive file system would merge)",
                sc.ships[j].name
            )
        };
        return Err(fail(file, f("name"), format!("{:?}", s.name), &why));
    }
    match s.role {
        Role::Control => validate_control(sc, file, i, s),
        Role::Receiver | Role::Lifeguard => validate_alongside(file, i, s),
    }
}

/// The control ship's table: no start or station of its own, its autopilot.
fn validate_control(sc: &Scenario, file: &Path, i: usize, s: &ShipSpec) -> Result<(), ConfigError> {
    let f = |field: &str| format!("ship[{i}].{field}");
    let who = format!("ship `{}`", s.name);
    for (field, given) in [
        ("start", s.start.is_some()),
        ("station", s.station.is_some()),
    ] {
        if given {
            return Err(fail(
                    file,
                    f(field),
                    "(a table)",
                    &format!("{who} is the control ship: it starts at the origin and every station is relative to it"),
                ));
        }
    }
    if let Some(c) = s.controller.as_deref().filter(|c| *c != AUTOPILOT) {
        return Err(fail(
            file,
            f("controller"),
            format!("{c:?}"),
            &format!("the control ship is steered by `{AUTOPILOT}`"),
        ));
    }
    if sc.profile == Profile::Thesis1996 && s.kinematic == Some(false) {
        return Err(fail(
                file,
                f("kinematic"),
                false,
                "thesis-1996 has the thesis's kinematic guide (Ch. III A): a control ship with a plant needs the corrected profile",
            ));
    }
    Ok(())
}

/// A receiver's or the lifeguard's table: its start and station, on its side.
fn validate_alongside(file: &Path, i: usize, s: &ShipSpec) -> Result<(), ConfigError> {
    let f = |field: &str| format!("ship[{i}].{field}");
    let who = format!("ship `{}`", s.name);
    if s.kinematic.is_some() {
        return Err(fail(
            file,
            f("kinematic"),
            s.kinematic.unwrap_or_default(),
            "only the control ship can be held on its track",
        ));
    }
    let Some(st) = &s.station else {
        return Err(fail(
            file,
            f("station"),
            "(missing)",
            &format!("{who} needs a station"),
        ));
    };
    let Some(start) = &s.start else {
        return Err(fail(
            file,
            f("start"),
            "(missing)",
            &format!("{who} needs a start"),
        ));
    };
    for (field, v) in [
        ("station.sep_long_ft", st.sep_long_ft),
        ("station.sep_lat_ft", st.sep_lat_ft),
        ("start.sep_long_ft", start.sep_long_ft),
        ("start.sep_lat_ft", start.sep_lat_ft),
    ] {
        if !v.is_finite() {
            return Err(fail(file, f(field), v, "must be a finite number"));
        }
    }
    if let Some(v) = start.speed_kn {
        if !(v.is_finite() && v > 0.0) {
            return Err(fail(
                file,
                f("start.speed_kn"),
                v,
                "must be greater than zero",
            ));
        }
    }
    validate_side(file, i, s, st)?;
    if let Some(c) = s.controller.as_deref() {
        if !SHIP_CONTROLLERS.contains(&c) {
            return Err(fail(
                file,
                f("controller"),
                format!("{c:?}"),
                &format!(
                    "unknown controller (known: {})",
                    SHIP_CONTROLLERS.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// A station on its ship's side: a receiver's alongside, the lifeguard's astern.
fn validate_side(file: &Path, i: usize, s: &ShipSpec, st: &ShipStation) -> Result<(), ConfigError> {
    let f = |field: &str| format!("ship[{i}].{field}");
    let who = format!("ship `{}`", s.name);
    let side_ok = match (s.role, st.side) {
        (Role::Receiver, Side::Starboard) => st.sep_lat_ft > 0.0,
        (Role::Receiver, Side::Port) => st.sep_lat_ft < 0.0,
        (Role::Lifeguard, Side::Astern) => st.sep_long_ft < 0.0,
        _ => {
            return Err(fail(
                file,
                f("station.side"),
                format!("{:?}", st.side).to_lowercase(),
                if s.role == Role::Receiver {
                    "a receiver's station is alongside: side = \"port\" or \"starboard\""
                } else {
                    "the lifeguard's station is astern: side = \"astern\""
                },
            ))
        }
    };
    if !side_ok {
        let (field, v, why) = match st.side {
            Side::Starboard => (
                "station.sep_lat_ft",
                st.sep_lat_ft,
                "a starboard station has sep_lat_ft > 0",
            ),
            Side::Port => (
                "station.sep_lat_ft",
                st.sep_lat_ft,
                "a port station has sep_lat_ft < 0",
            ),
            Side::Astern => (
                "station.sep_long_ft",
                st.sep_long_ft,
                "a station astern has sep_long_ft < 0",
            ),
        };
        return Err(fail(
            file,
            f(field),
            v,
            &format!("{who}: the station is on the wrong side: {why}"),
        ));
    }
    Ok(())
}

/// Receivers alongside: one to a side (a second receiver on a side would
/// have to pass through the first to reach its station).
fn validate_sides(sc: &Scenario, file: &Path) -> Result<(), ConfigError> {
    for side in [Side::Port, Side::Starboard] {
        let on: Vec<usize> = (0..sc.ships.len())
            .filter(|&i| {
                sc.ships[i]
                    .station
                    .as_ref()
                    .is_some_and(|st| st.side == side)
            })
            .collect();
        if let [a, b, ..] = on.as_slice() {
            let (inner, outer) = {
                let lat = |i: usize| {
                    sc.ships[i]
                        .station
                        .as_ref()
                        .map_or(0.0, |s| s.sep_lat_ft.abs())
                };
                if lat(*a) <= lat(*b) {
                    (*a, *b)
                } else {
                    (*b, *a)
                }
            };
            let same = |i: usize| {
                sc.ships[i]
                    .station
                    .as_ref()
                    .map(|s| (s.sep_long_ft, s.sep_lat_ft))
            };
            let why = if same(*a) == same(*b) {
                format!(
                    "ship `{}` has the station of ship `{}`: one receiver to a side",
                    sc.ships[outer].name, sc.ships[inner].name
                )
            } else {
                format!(
                    "ship `{}` would be stationed on the far side of ship `{}`, which is alongside on that side already",
                    sc.ships[outer].name, sc.ships[inner].name
                )
            };
            return Err(fail(
                file,
                format!("ship[{outer}].station.side"),
                format!("{side:?}").to_lowercase(),
                &why,
            ));
        }
    }
    Ok(())
}

/// Starts a ship can sail from (NWP 4-01.4 §2.2.3: the approach is from
/// astern): no receiver on the far side of the control ship's track from
/// its station (it would cross the track, and the other receiver's lane),
/// no ship ahead of its station (the controllers close from astern; none
/// drops back), and the lifeguard astern in the control ship's wake, inside
/// the receivers' lanes (else it is a third ship alongside).
fn validate_starts(sc: &Scenario, file: &Path) -> Result<(), ConfigError> {
    let band_ft = sc.criteria.long_band_ft;
    let inner_lane_ft = sc
        .ships
        .iter()
        .filter(|s| s.role == Role::Receiver)
        .filter_map(|s| s.station.as_ref().map(|st| st.sep_lat_ft.abs()))
        .fold(f64::INFINITY, f64::min);
    for (i, s) in sc.ships.iter().enumerate() {
        let (Some(start), Some(st)) = (&s.start, &s.station) else {
            continue;
        };
        let f = |field: &str| format!("ship[{i}].{field}");
        if s.role == Role::Receiver && start.sep_lat_ft * st.sep_lat_ft < 0.0 {
            let side = |v: f64| if v > 0.0 { "starboard" } else { "port" };
            return Err(fail(
                file,
                f("start.sep_lat_ft"),
                start.sep_lat_ft,
                &format!(
                    "ship `{}` starts to {} of the control ship's track and its station is to {}: its approach would cross the track and the other side's lane. Start it on its station's side or in the control ship's wake (sep_lat_ft = 0)",
                    s.name,
                    side(start.sep_lat_ft),
                    side(st.sep_lat_ft)
                ),
            ));
        }
        if start.sep_long_ft > st.sep_long_ft + band_ft {
            return Err(fail(
                file,
                f("start.sep_long_ft"),
                start.sep_long_ft,
                &format!(
                    "ship `{}` starts {:.0} ft ahead of its station (station.sep_long_ft = {}): the approach is from astern (NWP 4-01.4 §2.2.3) and no controller drops back; start it astern of its station, or within criteria.long_band_ft = {band_ft} ft of it",
                    s.name,
                    start.sep_long_ft - st.sep_long_ft,
                    st.sep_long_ft
                ),
            ));
        }
        if s.role == Role::Lifeguard && st.sep_lat_ft.abs() >= inner_lane_ft {
            return Err(fail(
                file,
                f("station.sep_lat_ft"),
                st.sep_lat_ft,
                &format!(
                    "ship `{}`: the lifeguard's station is astern in the control ship's wake, inside the receivers' lanes (|sep_lat_ft| < {inner_lane_ft} ft); this far out it is a third ship alongside",
                    s.name
                ),
            ));
        }
    }
    Ok(())
}

fn validate_plan(sc: &Scenario, file: &Path) -> Result<(), ConfigError> {
    let g = &sc.group;
    if !(g.turn_rate_deg_s.is_finite() && g.turn_rate_deg_s > 0.0) {
        return Err(fail(
            file,
            "group.turn_rate_deg_s".into(),
            g.turn_rate_deg_s,
            "must be greater than zero",
        ));
    }
    validate_course_changes(sc, file)?;
    let mut t = 0.0;
    for (i, c) in g.speed_change.iter().enumerate() {
        if !(c.at_s.is_finite() && c.at_s >= t && c.at_s <= sc.duration_s) {
            return Err(fail(
                file,
                format!("group.speed_change[{i}].at_s"),
                c.at_s,
                "changes are in time order, within the run",
            ));
        }
        if !(c.speed_kn.is_finite() && c.speed_kn > 0.0) {
            return Err(fail(
                file,
                format!("group.speed_change[{i}].speed_kn"),
                c.speed_kn,
                "must be greater than zero",
            ));
        }
        t = c.at_s;
    }
    if let Some(b) = &g.breakaway {
        validate_breakaway(sc, file, b)?;
    }
    let thesis = sc.profile == Profile::Thesis1996;
    let kinematic = if sc.ships.is_empty() {
        sc.supply.kinematic.unwrap_or(thesis)
    } else {
        sc.ships
            .iter()
            .any(|s| s.role == Role::Control && s.kinematic.unwrap_or(thesis))
    };
    if kinematic && !(g.course_change.is_empty() && g.speed_change.is_empty()) {
        return Err(fail(
            file,
            "group.course_change".into(),
            "(changes)",
            "a kinematic control ship holds course and speed (Ch. III A): course and speed changes need its plant (the corrected profile)",
        ));
    }
    Ok(())
}

/// The breakaway: within the run, of receivers, its settings positive.
fn validate_breakaway(sc: &Scenario, file: &Path, b: &Breakaway) -> Result<(), ConfigError> {
    if !(b.at_s.is_finite() && b.at_s >= 0.0 && b.at_s <= sc.duration_s) {
        return Err(fail(
            file,
            "group.breakaway.at_s".into(),
            b.at_s,
            "must be within the run",
        ));
    }
    for (i, n) in b.ships.iter().enumerate() {
        let receiver = if sc.ships.is_empty() {
            n == crate::config::RECEIVER
        } else {
            sc.ships
                .iter()
                .any(|s| s.name == *n && s.role == Role::Receiver)
        };
        if !receiver {
            return Err(fail(
                file,
                format!("group.breakaway.ships[{i}]"),
                format!("{n:?}"),
                "names no receiver of the group",
            ));
        }
    }
    for (field, v) in [
        ("speed_increase_kn", b.speed_increase_kn),
        ("open_deg", b.open_deg),
        ("rudder_limit_deg", b.rudder_limit_deg),
        ("safe_sep_lat_ft", b.safe_sep_lat_ft),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(fail(
                file,
                format!("group.breakaway.{field}"),
                v,
                "must be greater than zero",
            ));
        }
    }
    Ok(())
}

/// The plan's course changes: in time order within the run, each step at
/// most 5 deg and ordered once the one before has ended (NWP 4-01.4).
fn validate_course_changes(sc: &Scenario, file: &Path) -> Result<(), ConfigError> {
    let g = &sc.group;
    let mut prev = (0.0, sc.supply.course_deg);
    let ends: Vec<f64> = g.turns(sc.supply.course_deg).map(|t| t.end_s()).collect();
    for (i, c) in g.course_change.iter().enumerate() {
        if i > 0 && c.at_s < ends[i - 1] {
            return Err(fail(
                file,
                format!("group.course_change[{i}].at_s"),
                c.at_s,
                &format!(
                    "the change before it ends at {:.1} s (at turn_rate_deg_s = {} deg/s, a turn of d deg takes 1.875 d / rate s): each step is completed before the next is ordered (NWP 4-01.4)",
                    ends[i - 1],
                    g.turn_rate_deg_s
                ),
            ));
        }
        if !(c.at_s.is_finite() && c.at_s >= prev.0 && c.at_s <= sc.duration_s) {
            return Err(fail(
                file,
                format!("group.course_change[{i}].at_s"),
                c.at_s,
                "changes are in time order, within the run",
            ));
        }
        let step = (c.course_deg - prev.1).abs();
        if !(step.is_finite() && step <= 5.0) {
            return Err(fail(
                file,
                format!("group.course_change[{i}].course_deg"),
                c.course_deg,
                &format!(
                    "with ships alongside the course is changed in steps of at most 5 deg (NWP 4-01.4); from {} deg that is {step} deg",
                    prev.1
                ),
            ));
        }
        prev = (c.at_s, c.course_deg);
    }
    Ok(())
}
