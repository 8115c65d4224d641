//! A scenario with its hulls, after every check: its ships, what every node
//! is built from (each ship's view), and the names of the ships' nodes.

use super::hull::*;
use super::profile::{Profile, FPS_PER_KN};
use super::scenario::Scenario;
use super::ships::*;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A scenario with its hulls, after every check: what every node is built
/// from. [`super::load::load_scenario`] makes one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedScenario {
    pub scenario: Scenario,
    pub scenario_file: PathBuf,
    /// The scenario's `hull` (every receiver's and lifeguard's without one
    /// of its own); in a ship's view, that ship's.
    pub hull: Hull,
    pub hull_file: PathBuf,
    /// The hull file's text, recorded verbatim in logs.
    pub hull_text: String,
    /// The scenario file's text, recorded verbatim in logs.
    pub scenario_text: String,
    /// The supply ship's outline (`supply.hull`, or the built-in T-AO-187);
    /// in a ship's view, the control ship's.
    pub supply_hull: SupplyHull,
    /// The supply hull's file, or [`DEFAULT_SUPPLY_HULL_NAME`].
    pub supply_hull_file: PathBuf,
    /// The supply hull file's text, recorded verbatim in logs.
    pub supply_hull_text: String,
    /// Every ship of the run, hulls read: at least two, exactly one of them
    /// the control ship. Empty only in a ship's view ([`Self::ship_view`])
    /// and in a log written before every run was a list of ships, which
    /// [`ResolvedScenario::from_log`] expands.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<ResolvedShip>,
    /// How the file writes its ships: what errors name, and the names of
    /// the nodes (docs/protocol.md, "Channel schema").
    #[serde(default)]
    pub form: Form,
}

/// How a scenario file writes its ships.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Form {
    /// `[supply]`, `[receiver]`, `[station]`: the supply ship (the control
    /// ship, named `supply`) and one receiving ship (named `receiver`).
    #[default]
    TwoShip,
    /// `[[ship]]` tables.
    Group,
}

/// The names of the ships of the two-ship form.
pub const SUPPLY: &str = "supply";
pub const RECEIVER: &str = "receiver";

/// A ship of a run with its hull read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedShip {
    pub spec: ShipSpec,
    /// Its hull, when its file is a full hull: every ship with nodes has
    /// one; a ship held on its track may have an outline only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hull: Option<Hull>,
    /// Its outline: what the interaction and the clearance need.
    pub outline: SupplyHull,
    pub hull_file: PathBuf,
    pub hull_text: String,
    /// Held on its track (the thesis's guide, Ch. III A): a track that the
    /// nodes reading it compute, with no nodes of its own.
    pub kinematic: bool,
    /// Its controller.
    pub controller: String,
    /// The prefix of its nodes' names and channels (docs/protocol.md,
    /// "Channel schema"): its name, or empty for the receiving ship of the
    /// two-ship form, whose nodes are `plant`, ..., `controller`.
    pub key: String,
}

impl ResolvedShip {
    pub fn name(&self) -> &str {
        &self.spec.name
    }
    pub fn role(&self) -> Role {
        self.spec.role
    }
    /// The hull of a ship with nodes (checked at load: it has a full one).
    pub fn plant_hull(&self) -> &Hull {
        self.hull
            .as_ref()
            .expect("a ship with nodes has a full hull (checked at load)")
    }
    /// Whether it has nodes (a plant, its disturbance, sensor and controller).
    pub fn has_nodes(&self) -> bool {
        !self.kinematic
    }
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

    /// Whether the file writes `[[ship]]` tables.
    pub fn is_group(&self) -> bool {
        self.form == Form::Group
    }

    /// The index of the control ship.
    pub fn control_index(&self) -> usize {
        self.ships
            .iter()
            .position(|s| s.role() == Role::Control)
            .expect("validated: one control ship")
    }

    /// The ship named `name`.
    pub fn ship_named(&self, name: &str) -> Option<usize> {
        self.ships.iter().position(|s| s.name() == name)
    }

    /// Ship `i`'s view of the run: the two-ship scenario in which it is
    /// the receiving ship (its hull, start, station, controller) and the
    /// control ship the supply ship. The control ship's own view starts
    /// at the origin at the replenishment speed. Its ship list is empty;
    /// the group plan stays (the course every station turns with). A ship
    /// of the two-ship form has the scenario itself as its view.
    pub fn ship_view(&self, i: usize) -> ResolvedScenario {
        let ship = &self.ships[i];
        let control = &self.ships[self.control_index()];
        let mut v = self.clone();
        v.ships = vec![];
        v.scenario.ships = vec![];
        if let Some(h) = &ship.hull {
            v.hull = h.clone();
            v.hull_file = ship.hull_file.clone();
            v.hull_text = ship.hull_text.clone();
        }
        v.supply_hull = control.outline.clone();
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

    /// The run with `controller` for every receiver and lifeguard whose
    /// table names none (as loading it with that `controller` would give).
    pub fn with_controller(&self, controller: &str) -> ResolvedScenario {
        let mut r = self.clone();
        r.scenario.controller = controller.to_string();
        for ship in &mut r.ships {
            let named = ship.spec.controller.is_some() && r.form == Form::Group;
            if ship.spec.role != Role::Control && !named {
                ship.controller = controller.to_string();
                if r.form == Form::TwoShip {
                    ship.spec.controller = Some(controller.to_string());
                }
            }
        }
        r
    }

    /// The run with `controller` for ship `i` alone (in the two-ship form
    /// the scenario's `controller` is its receiving ship's).
    pub fn with_ship_controller(&self, i: usize, controller: &str) -> ResolvedScenario {
        let mut r = self.clone();
        r.ships[i].controller = controller.to_string();
        r.ships[i].spec.controller = Some(controller.to_string());
        if r.form == Form::TwoShip && r.ships[i].role() == Role::Receiver {
            r.scenario.controller = controller.to_string();
        }
        r
    }

    /// The ships a `--controller SPEC` names, and the controller:
    /// `SHIP=NAME` for ship SHIP, `NAME` for every receiver and lifeguard
    /// whose table names none (the two-ship form's receiving ship). An
    /// error names the ships when SHIP is none of them.
    pub fn controller_targets(&self, spec: &str) -> Result<(Vec<usize>, String), String> {
        if let Some((ship, c)) = spec.split_once('=').filter(|(l, _)| !l.contains(':')) {
            let names: Vec<&str> = self.ships.iter().map(|x| x.name()).collect();
            let i = self.ship_named(ship).ok_or_else(|| {
                format!(
                    "--controller {spec}: the run has no ship `{ship}` (its ships: {})",
                    names.join(", ")
                )
            })?;
            if self.ships[i].role() == Role::Control {
                return Err(format!(
                    "--controller {spec}: `{ship}` is the control ship, steered by its autopilot"
                ));
            }
            return Ok((vec![i], c.to_string()));
        }
        let named = |i: usize| self.is_group() && self.ships[i].spec.controller.is_some();
        let targets = (0..self.ships.len())
            .filter(|&i| self.ships[i].role() != Role::Control && !named(i))
            .collect();
        Ok((targets, spec.to_string()))
    }

    /// Every NMEA bridge of the run, in the ships' order: (the ship it
    /// speaks for, its table). A ship's own table, or the top-level
    /// `[nmea]` for its ship ([`Self::nmea_ship`]).
    pub fn bridges(&self) -> Vec<(usize, super::nmea::Nmea)> {
        let top = self.nmea_ship();
        (0..self.ships.len())
            .filter_map(|i| {
                let own = self.ships[i].spec.nmea.clone();
                let top = (top == Some(i))
                    .then(|| self.scenario.nmea.clone())
                    .flatten();
                own.or(top).map(|n| (i, n))
            })
            .collect()
    }

    /// Ship `i`'s bridge's table, if it has one.
    pub fn bridge_of(&self, i: usize) -> Option<super::nmea::Nmea> {
        self.bridges()
            .into_iter()
            .find(|(j, _)| *j == i)
            .map(|(_, n)| n)
    }

    /// The ship the top-level `[nmea]` bridge speaks for: `[nmea] ship`,
    /// or the first receiver (the two-ship form's receiving ship).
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

    /// How far astern on the control ship's track ship `i` keeps station
    /// [ft]: a lifeguard's station distance (docs/group.md, "The
    /// lifeguard"); None for every other ship.
    pub fn astern_on_track_ft(&self, i: usize) -> Option<f64> {
        (self.ships[i].role() == Role::Lifeguard)
            .then(|| -self.ship_view(i).scenario.station.sep_long_ft)
    }

    /// The replenishment course ordered at `t_s` and its rates
    /// ([`GroupPlan::course`]).
    pub fn course(&self, t_s: f64) -> CourseOrder {
        self.scenario
            .group
            .course(self.scenario.supply.course_deg, t_s)
    }

    /// The replenishment speed over ground at `t_s` [ft/s].
    pub fn speed_fps(&self, t_s: f64) -> f64 {
        self.scenario
            .group
            .speed_kn(self.scenario.supply.speed_kn, t_s)
            * FPS_PER_KN
    }
}
