//! A scenario with its hulls, after every check: what every node is built
//! from, and each ship's view of it.

use super::check::{parse_toml, read, ConfigError};
use super::hull::*;
use super::profile::{Profile, FPS_PER_KN};
use super::scenario::Scenario;
use super::ships::*;
use super::validate_ships::fail;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A scenario with its hull, after every check: what every node is built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedScenario {
    pub scenario: Scenario,
    pub scenario_file: PathBuf,
    pub hull: Hull,
    pub hull_file: PathBuf,
    /// The hull file's text, recorded verbatim in logs.
    pub hull_text: String,
    /// The scenario file's text, recorded verbatim in logs.
    pub scenario_text: String,
    pub supply_hull: SupplyHull,
    /// The supply hull's file, or [`DEFAULT_SUPPLY_HULL_NAME`].
    pub supply_hull_file: PathBuf,
    /// The supply hull file's text, recorded verbatim in logs.
    pub supply_hull_text: String,
    /// The ships of a group, hulls read (empty: the two-ship case).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<ResolvedShip>,
}

impl ResolvedScenario {
    pub fn profile(&self) -> Profile {
        self.scenario.profile
    }
    pub fn seed(&self) -> u64 {
        self.scenario.seed
    }
    pub fn clock(&self) -> crate::time::Clock {
        crate::time::Clock::from_rate_hz(self.scenario.base_rate_hz).expect("validated at load")
    }
    pub fn steps(&self) -> u64 {
        self.clock().steps_in(self.scenario.duration_s)
    }
    /// Steps between checkpoints (`[checkpoint] every_s`, at least 1).
    pub fn checkpoint_steps(&self) -> u64 {
        self.clock()
            .steps_in(self.scenario.checkpoint.every_s)
            .max(1)
    }
}

pub fn load_scenario(
    path: &Path,
    profile: Option<Profile>,
    seed: Option<u64>,
) -> Result<ResolvedScenario, ConfigError> {
    let scenario_text = read(path)?;
    let mut scenario: Scenario = parse_toml(&scenario_text, path)?;
    if let Some(p) = profile {
        scenario.profile = p;
    }
    if let Some(s) = seed {
        scenario.seed = s;
    }
    scenario.validate(path)?;
    let hull_file = path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(&scenario.hull);
    let (hull, hull_text) = load_hull(&hull_file)?;
    let (supply_hull, supply_hull_file, supply_hull_text) = match &scenario.supply.hull {
        Some(f) => {
            let file = path.parent().unwrap_or_else(|| Path::new(".")).join(f);
            let (h, t) = load_supply_hull(&file)?;
            (h, file, t)
        }
        None => {
            let file = PathBuf::from(DEFAULT_SUPPLY_HULL_NAME);
            (
                parse_supply_hull(DEFAULT_SUPPLY_HULL, &file)?,
                file,
                DEFAULT_SUPPLY_HULL.to_string(),
            )
        }
    };
    let ships = resolve_ships(
        &scenario,
        path,
        (&hull, &hull_file, &hull_text),
        scenario
            .supply
            .hull
            .is_some()
            .then_some(supply_hull_file.as_path()),
    )?;
    Ok(ResolvedScenario {
        ships,
        scenario,
        scenario_file: path.to_path_buf(),
        hull,
        hull_file,
        hull_text,
        scenario_text,
        supply_hull,
        supply_hull_file,
        supply_hull_text,
    })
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
                let (h, t) = load_hull(&f)?;
                (h, f, t)
            }
            None => {
                let f = PathBuf::from(DEFAULT_SUPPLY_HULL_NAME);
                let h: Hull = parse_hull(DEFAULT_SUPPLY_HULL, &f)?;
                (h, f, DEFAULT_SUPPLY_HULL.to_string())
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
