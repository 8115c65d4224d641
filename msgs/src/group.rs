//! A replenishment group (docs/group.md): `[[ship]]` tables, each a ship
//! with its own hull, role, start, station and controller, and the
//! `[group]` plan of the control ship (course and speed changes, NWP
//! 4-01.4) and of an emergency breakaway.
//!
//! A group is run as one node set per ship. Each ship's nodes are built
//! from its *view* ([`ResolvedScenario::ship_view`]): a two-ship scenario in
//! which that ship is the receiving ship and the control ship the supply
//! ship, so every node model of the two-ship case serves a ship of a group.

use crate::config::{
    ConfigError, Hull, Profile, ResolvedScenario, Scenario, SupplyHull, FPS_PER_KN,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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

/// A ship of a group with its hull read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedShip {
    pub spec: ShipSpec,
    pub hull: Hull,
    pub hull_file: PathBuf,
    pub hull_text: String,
    /// Whether this (control) ship is held on its track.
    pub kinematic: bool,
    /// Its controller.
    pub controller: String,
}

impl ResolvedShip {
    pub fn name(&self) -> &str {
        &self.spec.name
    }
    pub fn role(&self) -> Role {
        self.spec.role
    }
}

/// The controllers a receiver or lifeguard can have in a group.
pub const GROUP_CONTROLLERS: &[&str] = &["conning-officer", "station-keeper", "lqg"];
/// The control ship's autopilot.
pub const AUTOPILOT: &str = "autopilot";

fn fail(file: &Path, field: String, value: impl std::fmt::Display, reason: &str) -> ConfigError {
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
        if !sc.group.is_default() {
            return Err(fail(
                file,
                "group".into(),
                "(a table)",
                "a [group] plan needs [[ship]] tables",
            ));
        }
        return Ok(());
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
    validate_sides(sc, file)?;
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
    if let Some(j) = sc.ships[..i].iter().position(|o| o.name == s.name) {
        return Err(fail(
            file,
            f("name"),
            format!("{:?}", s.name),
            &format!("ship[{j}] has the same name"),
        ));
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
        if !GROUP_CONTROLLERS.contains(&c) {
            return Err(fail(
                file,
                f("controller"),
                format!("{c:?}"),
                &format!(
                    "a ship of a group runs one of {} in process",
                    GROUP_CONTROLLERS.join(", ")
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
            return Err(fail(
                file,
                format!("ship[{outer}].station.side"),
                format!("{side:?}").to_lowercase(),
                &format!(
                    "ship `{}` would be stationed on the far side of ship `{}`, which is alongside on that side already",
                    sc.ships[outer].name, sc.ships[inner].name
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
    let mut prev = (0.0, sc.supply.course_deg);
    for (i, c) in g.course_change.iter().enumerate() {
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
    let kinematic = sc.ships.iter().any(|s| {
        s.role == Role::Control && s.kinematic.unwrap_or(sc.profile == Profile::Thesis1996)
    });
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
        if !sc
            .ships
            .iter()
            .any(|s| s.name == *n && s.role == Role::Receiver)
        {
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

impl ResolvedScenario {
    /// Whether this is a group scenario (`[[ship]]` tables).
    pub fn is_group(&self) -> bool {
        !self.ships.is_empty()
    }

    /// The index of the control ship.
    pub fn control_index(&self) -> usize {
        self.ships
            .iter()
            .position(|s| s.role() == Role::Control)
            .expect("validated: one control ship")
    }

    /// Ship `i`'s view of the group: the two-ship scenario in which it is
    /// the receiving ship (its hull, start, station, controller) and the
    /// control ship the supply ship. The control ship's own view starts
    /// at the origin at the replenishment speed. Its `[[ship]]` list is
    /// empty; the group plan stays (the course every station turns with).
    pub fn ship_view(&self, i: usize) -> ResolvedScenario {
        let ship = &self.ships[i];
        let control = &self.ships[self.control_index()];
        let mut v = self.clone();
        v.ships = vec![];
        v.scenario.ships = vec![];
        v.hull = ship.hull.clone();
        v.hull_file = ship.hull_file.clone();
        v.hull_text = ship.hull_text.clone();
        v.supply_hull = SupplyHull::from(&control.hull);
        v.supply_hull_file = control.hull_file.clone();
        v.supply_hull_text = control.hull_text.clone();
        let sc = &mut v.scenario;
        sc.controller = ship.controller.clone();
        match (&ship.spec.start, &ship.spec.station) {
            (Some(start), Some(st)) => {
                sc.receiver.start_sep_long_ft = start.sep_long_ft;
                sc.receiver.start_sep_lat_ft = start.sep_lat_ft;
                sc.receiver.start_speed_kn = start.speed_kn.unwrap_or(sc.supply.speed_kn);
                sc.station.sep_long_ft = st.sep_long_ft;
                sc.station.sep_lat_ft = st.sep_lat_ft;
            }
            _ => {
                sc.receiver.start_sep_long_ft = 0.0;
                sc.receiver.start_sep_lat_ft = 0.0;
                sc.receiver.start_speed_kn = sc.supply.speed_kn;
            }
        }
        v
    }

    /// The group with `controller` for every receiver and lifeguard whose
    /// table names none (as loading it with that `controller` would give).
    pub fn with_controller(&self, controller: &str) -> ResolvedScenario {
        let mut r = self.clone();
        r.scenario.controller = controller.to_string();
        for ship in &mut r.ships {
            if ship.spec.role != Role::Control && ship.spec.controller.is_none() {
                ship.controller = controller.to_string();
            }
        }
        r
    }

    /// A group's ship the NMEA bridge speaks for: `[nmea] ship`, or the
    /// first receiver.
    pub fn nmea_ship(&self) -> Option<usize> {
        let n = self.scenario.nmea.as_ref()?;
        self.ships.iter().position(|s| match &n.ship {
            Some(name) => s.name() == name,
            None => s.role() == Role::Receiver,
        })
    }

    /// The replenishment course at `t_s` [rad] (the group plan; the base
    /// course of a two-ship scenario).
    pub fn course_rad(&self, t_s: f64) -> f64 {
        self.scenario
            .group
            .course_rad(self.scenario.supply.course_deg, t_s)
    }

    /// The replenishment speed over ground at `t_s` [ft/s].
    pub fn speed_fps(&self, t_s: f64) -> f64 {
        self.scenario
            .group
            .speed_kn(self.scenario.supply.speed_kn, t_s)
            * FPS_PER_KN
    }
}

/// Reads every ship's hull (relative to `scenario_file`).
pub fn resolve_ships(
    sc: &Scenario,
    scenario_file: &Path,
    hull: (&Hull, &Path, &str),
    supply_file: Option<&Path>,
) -> Result<Vec<ResolvedShip>, ConfigError> {
    let dir = scenario_file.parent().unwrap_or_else(|| Path::new("."));
    let mut out = vec![];
    for s in &sc.ships {
        let file = match (&s.hull, s.role, supply_file) {
            (Some(f), _, _) => Some(dir.join(f)),
            (None, Role::Control, Some(f)) => Some(f.to_path_buf()),
            (None, Role::Control, None) => None,
            (None, _, _) => Some(hull.1.to_path_buf()),
        };
        let (h, file, text) = match file {
            Some(f) if f == hull.1 => (hull.0.clone(), f, hull.2.to_string()),
            Some(f) => {
                let (h, t) = crate::config::load_hull(&f)?;
                (h, f, t)
            }
            None => {
                let f = PathBuf::from(crate::config::DEFAULT_SUPPLY_HULL_NAME);
                let h: Hull = crate::config::parse_hull(crate::config::DEFAULT_SUPPLY_HULL, &f)?;
                (h, f, crate::config::DEFAULT_SUPPLY_HULL.to_string())
            }
        };
        let controller = match s.role {
            Role::Control => AUTOPILOT.to_string(),
            _ => s
                .controller
                .clone()
                .unwrap_or_else(|| sc.controller.clone()),
        };
        if s.role != Role::Control && !GROUP_CONTROLLERS.contains(&controller.as_str()) {
            let i = out.len();
            return Err(fail(
                scenario_file,
                format!("ship[{i}].controller"),
                format!("{controller:?} (the scenario's)"),
                &format!(
                    "a ship of a group runs one of {} in process",
                    GROUP_CONTROLLERS.join(", ")
                ),
            ));
        }
        out.push(ResolvedShip {
            kinematic: s.role == Role::Control
                && s.kinematic.unwrap_or(sc.profile == Profile::Thesis1996),
            controller,
            spec: s.clone(),
            hull: h,
            hull_file: file,
            hull_text: text,
        });
    }
    Ok(out)
}
