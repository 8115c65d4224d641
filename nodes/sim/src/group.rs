//! A replenishment group in one process (docs/group.md): one node set per
//! ship (plant, disturbance, sensor, controller), each built from the
//! ship's view of the group ([`ResolvedScenario::ship_view`]), stepped in
//! lockstep with the data flow of docs/protocol.md, and the ships coupled
//! through what is between them:
//!
//! - every ship's disturbance at step k adds the interaction of every other
//!   ship (Tuck & Newman 1974, docs/model.md "Interaction"), at their true
//!   relative positions of step k-1 (the Jacobi coupling of the node set);
//! - every ship's sensor at step k measures it from the control ship's
//!   state of step k-1, in the frame of the replenishment course.
//!
//! A kinematic control ship (thesis-1996, or `kinematic = true`) is the
//! supply ship of the two-ship case: it holds course and speed over
//! ground, and nothing acts on it. In thesis-1996 the receivers feel the
//! thesis's Eq. 24 from it, as in the two-ship case, and nothing from each
//! other (the thesis has no model for it).

use crate::runner::step_node;
use unrep_controller::autopilot::Breakaway;
use unrep_controller::Controller;
use unrep_disturbance::interaction::Interaction;
use unrep_disturbance::DisturbanceNode;
use unrep_msgs::config::SupplyHull;
use unrep_msgs::group::Role;
use unrep_msgs::{
    geometry, initial_messages, Clock, Disturbance, Node, NodeError, Profile, ResolvedScenario,
    ShipState, SimTime, StateHash, StepOutputs,
};
use unrep_plant::hullform::HullForm;
use unrep_plant::{Plant, PlantInput};
use unrep_sensor::{Guide, Sensor};

/// One ship's node set.
pub struct Member {
    pub name: String,
    pub role: Role,
    /// The ship's view of the group: what its nodes are built from.
    pub view: ResolvedScenario,
    /// None: the control ship is held on its track.
    pub plant: Option<Plant>,
    pub disturbance: DisturbanceNode,
    pub sensor: Sensor,
    pub controller: Controller,
    /// The breakaway's law, from the step it starts.
    breakaway: Option<(u64, Breakaway)>,
    /// (rho/2) L^2 U^2 [lbf], (rho/2) L^3 U^2 [lbf ft]: the ship's load scales.
    scales: (f64, f64),
    last: StepOutputs,
    hash: StateHash,
}

impl Member {
    /// The ship's command at step `k`: its controller's, or from the
    /// breakaway's start on (`breaking`), the breakaway law's.
    fn command(
        &mut self,
        k: u64,
        time: SimTime,
        m: &unrep_msgs::Measurement,
        breaking: Option<&unrep_msgs::group::Breakaway>,
    ) -> Result<unrep_msgs::Command, NodeError> {
        match (breaking, &mut self.breakaway) {
            (Some(_), Some((_, law))) => law.step(time, m),
            (Some(b), None) => {
                let mut law = Breakaway::new(&self.view, b);
                let out = law.step(time, m);
                self.breakaway = Some((k, law));
                out
            }
            (None, _) => self.controller.step(time, m),
        }
        .map_err(|e| named(e, &self.name))
    }
}

/// The interaction on ship `on` from ship `from`.
struct Pair {
    on: usize,
    from: usize,
    model: Interaction,
}

/// Every ship of a group, in one process.
pub struct GroupRun {
    s: ResolvedScenario,
    pub members: Vec<Member>,
    control: usize,
    pairs: Vec<Pair>,
    periods: [u64; 4],
    clock: Clock,
    next_step: u64,
    hash: StateHash,
}

/// The state of a kinematic control ship at `time`: on its track at the
/// base course and speed over ground (Ch. III A); its speed through the
/// water is its ground speed less the current along its course.
pub fn track_state(s: &ResolvedScenario, time: SimTime) -> ShipState {
    let (n, e) = geometry::supply_position_ft(s, time.t_s());
    ShipState {
        time,
        x_north_ft: n,
        y_east_ft: e,
        heading_rad: s.scenario.supply.course_deg.to_radians(),
        surge_fps: geometry::supply_speed_through_water_fps(s),
        ..Default::default()
    }
}

/// The position of `a` relative to `b` in `b`'s heading frame [ft]
/// (longitudinal positive ahead, lateral positive to starboard).
pub fn relative_ft(a: &ShipState, b: &ShipState) -> (f64, f64) {
    let (dn, de) = (a.x_north_ft - b.x_north_ft, a.y_east_ft - b.y_east_ft);
    let (s, c) = b.heading_rad.sin_cos();
    (dn * c + de * s, -dn * s + de * c)
}

impl GroupRun {
    /// Builds every ship's nodes; fails for a controller that cannot run
    /// in process.
    pub fn new(s: &ResolvedScenario) -> Result<GroupRun, NodeError> {
        let corrected = s.profile() == Profile::Corrected;
        let control = s.control_index();
        let mut members = vec![];
        for (i, ship) in s.ships.iter().enumerate() {
            let mut view = s.ship_view(i);
            // The group computes the interaction between its ships (the
            // thesis's Eq. 24 stays with each receiver's disturbance).
            if corrected {
                view.scenario.venturi.enabled = false;
            }
            // Each ship's sensor draws its own noise; the sea is the same for all.
            let sensor = {
                let mut v = view.clone();
                v.scenario.seed = ship_seed(s.seed(), i, control);
                Sensor::new(&v)
            };
            let controller = Controller::new(&view).map_err(|e| {
                NodeError::new(
                    "controller",
                    s.clock().at(0),
                    format!("ship `{}`: {e}", ship.name()),
                )
            })?;
            let d = unrep_plant::derive(&ship.hull, s.profile());
            let q = 0.5 * d.rho * d.L_ft * d.L_ft * d.U_fps * d.U_fps;
            let mut last = initial_messages(&view);
            let plant = (!ship.kinematic).then(|| Plant::new(&view));
            if ship.kinematic {
                last.plant = track_state(&view, SimTime::default());
            }
            members.push(Member {
                name: ship.name().to_string(),
                role: ship.role(),
                disturbance: DisturbanceNode::new(&view),
                sensor,
                controller,
                breakaway: None,
                scales: (q, q * d.L_ft),
                plant,
                view,
                last,
                hash: StateHash::new(),
            });
        }
        let mut pairs = vec![];
        if corrected && s.scenario.venturi.enabled {
            for (on, a) in s.ships.iter().enumerate() {
                if a.kinematic {
                    continue;
                }
                let d = unrep_plant::derive(&a.hull, Profile::Corrected);
                let form = HullForm::receiver(&a.hull);
                let a22 = unrep_plant::derive::sway_added_mass_slug_ft(&a.hull, &d, &form);
                for (from, b) in s.ships.iter().enumerate() {
                    if from != on {
                        let source = HullForm::supply(&SupplyHull::from(&b.hull));
                        let model = Interaction::new(&form, &a22, &source, d.rho);
                        pairs.push(Pair { on, from, model });
                    }
                }
            }
        }
        let p = &s.scenario.periods;
        Ok(GroupRun {
            periods: [
                p.plant as u64,
                p.disturbance as u64,
                p.sensor as u64,
                p.controller as u64,
            ],
            clock: s.clock(),
            s: s.clone(),
            members,
            control,
            pairs,
            next_step: 0,
            hash: StateHash::new(),
        })
    }

    /// The index of the control ship in [`Self::members`].
    pub fn control(&self) -> usize {
        self.control
    }

    /// The interaction on ship `on` from every other ship, at their states
    /// `prev`, in `on`'s body frame [lbf, lbf, lbf ft]; None without any.
    fn interaction(&self, on: usize, prev: &[ShipState]) -> Option<(f64, f64, f64)> {
        let mut acc: Option<(f64, f64, f64)> = None;
        for p in self.pairs.iter().filter(|p| p.on == on) {
            let (a, b) = (&prev[on], &prev[p.from]);
            let (long, lat) = relative_ft(a, b);
            let l = p.model.loads(long, lat, a.surge_fps, b.surge_fps);
            // From b's heading frame into a's.
            let (sr, cr) = (a.heading_rad - b.heading_rad).sin_cos();
            let f = (
                l.x_lbf * cr + l.y_lbf * sr,
                -l.x_lbf * sr + l.y_lbf * cr,
                l.n_lbf_ft,
            );
            acc = Some(match acc {
                None => f,
                Some(s) => (s.0 + f.0, s.1 + f.1, s.2 + f.2),
            });
        }
        acc
    }

    /// Computes step `k` (the next one) for every ship from the outputs of step k-1.
    pub fn step(&mut self) -> Result<(), NodeError> {
        let k = self.next_step;
        let c = self.clock;
        let time = c.at(k);
        let prev: Vec<StepOutputs> = self.members.iter().map(|m| m.last).collect();
        let states: Vec<ShipState> = prev.iter().map(|o| o.plant).collect();
        let control_prev = states[self.control];
        let loads: Vec<Option<(f64, f64, f64)>> = (0..self.members.len())
            .map(|i| self.interaction(i, &states))
            .collect();
        let [pp, pd, ps, pc] = self.periods;
        let breakaway = self.s.scenario.group.breakaway.clone();
        for (i, m) in self.members.iter_mut().enumerate() {
            let p = &prev[i];
            let plant = match &mut m.plant {
                Some(plant) => step_node(
                    plant,
                    pp,
                    &c,
                    k,
                    &PlantInput {
                        command: p.controller,
                        disturbance: p.disturbance,
                    },
                    p.plant,
                )
                .map_err(|e| named(e, &m.name))?,
                None => track_state(&m.view, time),
            };
            let mut disturbance = Disturbance {
                time,
                ..p.disturbance
            };
            if m.plant.is_some() && k.is_multiple_of(pd) {
                disturbance = m
                    .disturbance
                    .step(time, &p.plant)
                    .map_err(|e| named(e, &m.name))?;
                if let Some((x, y, n)) = loads[i] {
                    disturbance.venturi_x_nd = x / m.scales.0;
                    disturbance.venturi_y_nd = y / m.scales.0;
                    disturbance.venturi_n_nd = n / m.scales.1;
                }
            }
            let mut sensor = p.sensor;
            if k.is_multiple_of(ps) {
                let guide = Guide {
                    north_ft: control_prev.x_north_ft,
                    east_ft: control_prev.y_east_ft,
                    // The control ship's autopilot reads its gyro as it is.
                    course_rad: if i == self.control {
                        self.s.scenario.supply.course_deg.to_radians()
                    } else {
                        self.s.course_rad(p.plant.time.t_s())
                    },
                };
                sensor = m.sensor.measure(time, &p.plant, guide);
                sensor = unrep_msgs::finite_or_fail("sensor", time, "output", sensor)
                    .map_err(|e| named(e, &m.name))?;
            }
            let mut controller = p.controller;
            if k.is_multiple_of(pc) {
                let breaking = breakaway
                    .as_ref()
                    .filter(|b| time.t_s() >= b.at_s && b.ships.contains(&m.name));
                controller = m.command(k, time, &p.sensor, breaking)?;
            }
            let out = StepOutputs {
                plant,
                disturbance,
                sensor,
                controller,
            };
            m.hash.feed_step(&out);
            self.hash.feed_step(&out);
            m.last = out;
        }
        self.next_step += 1;
        Ok(())
    }

    /// Every ship's outputs of the last step, in [`Self::members`] order.
    pub fn last(&self) -> Vec<StepOutputs> {
        self.members.iter().map(|m| m.last).collect()
    }

    /// The state hash over every ship's outputs of every step so far.
    pub fn state_hash(&self) -> String {
        self.hash.hex()
    }

    /// Ship `i`'s own state hash (as a two-ship run hashes its receiver).
    pub fn ship_hash(&self, i: usize) -> String {
        self.members[i].hash.hex()
    }

    /// The step the breakaway of ship `i` started at, if it has.
    pub fn breakaway_step(&self, i: usize) -> Option<u64> {
        self.members[i].breakaway.as_ref().map(|(k, _)| *k)
    }

    /// The next step [`Self::step`] computes.
    pub fn next_step(&self) -> u64 {
        self.next_step
    }
}

/// The seed of ship `i`'s sensor: the scenario's for the first ship that is
/// not the control ship (so a group of one receiver draws the noise of the
/// two-ship run), a distinct one for each other.
fn ship_seed(seed: u64, i: usize, control: usize) -> u64 {
    let rank = if i > control { i - 1 } else { i } as u64;
    seed.wrapping_add(rank.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

fn named(mut e: NodeError, ship: &str) -> NodeError {
    e.reason = format!("ship `{ship}`: {}", e.reason);
    e
}

// ------------------------------------------------------------ observing a group

use crate::summary::{Metrics, Row, Tracker};
use serde::Serialize;
use unrep_plant::hullform::Clearance;

/// Turns every ship's outputs into rows and the pairs' clearances.
pub struct GroupObserver {
    s: ResolvedScenario,
    control: usize,
    /// Each ship against the control ship (None for the control ship itself).
    to_control: Vec<Option<Clearance>>,
    /// Every pair (a < b): its clearance geometry.
    pairs: Vec<(usize, usize, Clearance)>,
}

/// The clearance between two ships at their states [ft] (0: touching).
fn clearance_of(c: &Clearance, a: &ShipState, b: &ShipState) -> f64 {
    let (long, lat) = relative_ft(a, b);
    c.clearance_ft(long, lat, a.heading_rad - b.heading_rad)
}

impl GroupObserver {
    pub fn new(s: &ResolvedScenario) -> GroupObserver {
        let control = s.control_index();
        let form = |i: usize| HullForm::receiver(&s.ships[i].hull);
        let source = |i: usize| HullForm::supply(&SupplyHull::from(&s.ships[i].hull));
        let n = s.ships.len();
        GroupObserver {
            to_control: (0..n)
                .map(|i| (i != control).then(|| Clearance::new(&form(i), &source(control))))
                .collect(),
            pairs: (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                .map(|(a, b)| (a, b, Clearance::new(&form(a), &source(b))))
                .collect(),
            control,
            s: s.clone(),
        }
    }

    /// Ship `i`'s row: its separation from the control ship in the frame
    /// of the replenishment course, its clearance to the control ship.
    pub fn row(&self, i: usize, out: &[StepOutputs]) -> Row {
        let (o, c) = (&out[i], &out[self.control].plant);
        let p = &o.plant;
        let t_s = p.time.t_s();
        let course = self.s.course_rad(t_s);
        let own = ShipState {
            heading_rad: course,
            ..*c
        };
        let (long, lat) = relative_ft(p, &own);
        let rel = unrep_controller::wrap_pi(p.heading_rad - course);
        Row {
            t_s,
            step: p.time.step,
            sep_long_ft: long,
            sep_lat_ft: lat,
            meas_long_ft: o.sensor.sep_long_ft,
            meas_lat_ft: o.sensor.sep_lat_ft,
            rudder_deg: p.rudder_deg,
            rudder_cmd_deg: o.controller.rudder_cmd_deg,
            speed_kn: p.surge_fps / unrep_msgs::config::FPS_PER_KN,
            speed_cmd_kn: o.controller.speed_cmd_kn,
            heading_deg: p.heading_rad.to_degrees(),
            rel_heading_deg: rel.to_degrees(),
            station_keeping: o.controller.phase == unrep_msgs::Phase::StationKeeping,
            clearance_ft: self.to_control[i]
                .as_ref()
                .map_or(f64::INFINITY, |cl| clearance_of(cl, p, c)),
            north_ft: p.x_north_ft,
            east_ft: p.y_east_ft,
        }
    }

    /// Every pair's clearance at these outputs: (a, b, clearance).
    pub fn clearances<'a>(
        &'a self,
        out: &'a [StepOutputs],
    ) -> impl Iterator<Item = (usize, usize, f64)> + 'a {
        self.pairs
            .iter()
            .map(|(a, b, c)| (*a, *b, clearance_of(c, &out[*a].plant, &out[*b].plant)))
    }
}

/// A ship's figures in a group's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShipReport {
    pub name: String,
    pub role: Role,
    pub hull: String,
    pub controller: String,
    pub kinematic: bool,
    /// Against its station (the two-ship metrics, relative to the control
    /// ship in the frame of the replenishment course); None for the control ship.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub station: Option<Metrics>,
    /// Lifeguard: the largest |range to the control ship - station range|
    /// from its time to station on [yd].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_range_err_yd: Option<f64>,
    /// Control ship: the largest |heading - ordered course| [deg], over the
    /// run and outside the course changes (from a change's order until 120 s
    /// after the new course is ordered in full).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_heading_err_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_heading_err_steady_deg: Option<f64>,
    /// Control ship: its mean rudder [deg] (positive to port) and the mean
    /// interaction yaw moment on it [lbf ft] (positive bow to starboard)
    /// over the steady window ([`STEADY_S`] before any change).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady: Option<Steady>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub breakaway: Option<BreakawayReport>,
}

/// The control ship alongside, steady.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Steady {
    pub from_s: f64,
    pub to_s: f64,
    pub mean_rudder_deg: f64,
    pub mean_interaction_yaw_lbf_ft: f64,
    pub mean_interaction_sway_lbf: f64,
}

/// A breakaway as it went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BreakawayReport {
    pub at_s: f64,
    /// Time from the breakaway's start until the lateral separation from
    /// the control ship reached the safe separation (None: never).
    pub time_to_safe_s: Option<f64>,
    /// Closest lateral separation on the way, toward the station's side [ft].
    pub min_lat_sep_ft: f64,
    /// Closest clearance to the control ship on the way [ft].
    pub min_clearance_ft: f64,
}

/// A pair's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairReport {
    pub a: String,
    pub b: String,
    pub min_clearance_ft: f64,
    pub at_s: f64,
}

/// The hulls of two ships touched: the run ends here.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupCollision {
    pub t_s: f64,
    pub step: u64,
    pub a: String,
    pub b: String,
}

impl std::fmt::Display for GroupCollision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ships `{}` and `{}` collided at t = {:.2} s (step {})",
            self.a, self.b, self.t_s, self.step
        )
    }
}

/// What a group run produced.
#[derive(Debug, Clone, Serialize)]
pub struct GroupRecord {
    pub scenario: String,
    pub profile: Profile,
    pub steps: u64,
    pub state_hash: String,
    pub ships: Vec<ShipReport>,
    pub pairs: Vec<PairReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision: Option<GroupCollision>,
    /// Every ship's rows for the plots (thinned as [`Tracker`] thins them).
    #[serde(skip)]
    pub rows: Vec<Vec<Row>>,
}

/// The control ship's steady window alongside [s]: the last 200 s before
/// the first course change or breakaway (or the end of the run).
pub const STEADY_S: f64 = 200.0;

impl GroupRecord {
    /// The two-ship metrics of the group's worst receiver, figure by
    /// figure: the latest time to station (None if one never settles), the
    /// largest RMS errors, rudder, rudder rate and speed, the closest
    /// approach alongside, and the closest clearance of any pair (what a
    /// campaign or sweep compares a group by).
    pub fn worst_receiver(&self) -> Metrics {
        let rs: Vec<&Metrics> = self
            .ships
            .iter()
            .filter(|x| x.role == Role::Receiver)
            .filter_map(|x| x.station.as_ref())
            .collect();
        let max = |f: &dyn Fn(&Metrics) -> f64| rs.iter().map(|m| f(m)).fold(f64::NAN, f64::max);
        let latest = |f: &dyn Fn(&Metrics) -> Option<f64>| {
            rs.iter()
                .map(|m| f(m))
                .collect::<Option<Vec<f64>>>()
                .map(|v| v.into_iter().fold(f64::NAN, f64::max))
        };
        Metrics {
            time_to_station_s: latest(&|m| m.time_to_station_s),
            time_in_band_s: latest(&|m| m.time_in_band_s),
            t_lat5_s: latest(&|m| m.t_lat5_s),
            min_lat_sep_alongside_ft: rs
                .iter()
                .filter_map(|m| m.min_lat_sep_alongside_ft)
                .reduce(f64::min),
            min_clearance_ft: self
                .pairs
                .iter()
                .map(|p| p.min_clearance_ft)
                .fold(f64::INFINITY, f64::min),
            rms_lat_err_ft: max(&|m| m.rms_lat_err_ft),
            rms_long_err_ft: max(&|m| m.rms_long_err_ft),
            rms_rudder_rate_deg_s: max(&|m| m.rms_rudder_rate_deg_s),
            max_rudder_deg: max(&|m| m.max_rudder_deg),
            max_speed_kn: max(&|m| m.max_speed_kn),
            collision: None,
        }
    }
}

/// Sums over the control ship's steady window.
#[derive(Default)]
struct Window {
    n: f64,
    rudder: f64,
    yaw: f64,
    sway: f64,
}

/// Runs a group scenario to its end in one process, or to the step where
/// two hulls touch.
pub fn run_group(s: &ResolvedScenario) -> Result<GroupRecord, NodeError> {
    run_group_observed(s, |_, _| {})
}

/// [`run_group`], handing each step's outputs (every ship's) to `observe`.
pub fn run_group_observed(
    s: &ResolvedScenario,
    mut observe: impl FnMut(u64, &[StepOutputs]),
) -> Result<GroupRecord, NodeError> {
    let mut run = GroupRun::new(s)?;
    let mut stats = Stats::new(s, &run);
    for _ in 0..=s.steps() {
        run.step()?;
        let out = run.last();
        let k = run.next_step() - 1;
        observe(k, &out);
        stats.ships(&run, k, &out);
        stats.control(&run, &out);
        if stats.pairs(k, &out) {
            break;
        }
    }
    Ok(stats.finish(&run))
}

/// What a group run's figures are made of, as its steps arrive (memory
/// bounded by the scenario's rate, as [`Tracker`]'s, plus the lifeguard's
/// range once a second).
struct Stats {
    s: ResolvedScenario,
    obs: GroupObserver,
    control: usize,
    trackers: Vec<Option<Tracker>>,
    pair_min: Vec<(f64, f64)>,
    collision: Option<GroupCollision>,
    max_err: f64,
    max_err_steady: f64,
    /// The steady window [s) and its sums.
    steady: (f64, f64, Window),
    lifeguard: Vec<Vec<(f64, f64)>>,
    breaking: Vec<Option<BreakawayReport>>,
    one_s: u64,
}

/// The time after a course change is ordered in full that the control
/// ship's heading error still counts to the change [s].
const SETTLE_S: f64 = 120.0;

impl Stats {
    fn new(s: &ResolvedScenario, run: &GroupRun) -> Stats {
        let control = run.control();
        let n = s.ships.len();
        let obs = GroupObserver::new(s);
        let plan = &s.scenario.group;
        let to = plan
            .course_change
            .first()
            .map(|c| c.at_s)
            .into_iter()
            .chain(plan.breakaway.as_ref().map(|b| b.at_s))
            .fold(s.scenario.duration_s, f64::min);
        Stats {
            trackers: (0..n)
                .map(|i| (i != control).then(|| Tracker::new(&run.members[i].view)))
                .collect(),
            pair_min: vec![(f64::INFINITY, 0.0); obs.pairs.len()],
            obs,
            collision: None,
            max_err: 0.0,
            max_err_steady: 0.0,
            steady: ((to - STEADY_S).max(0.0), to, Window::default()),
            lifeguard: vec![vec![]; n],
            breaking: vec![None; n],
            one_s: s.clock().steps_in(1.0).max(1),
            control,
            s: s.clone(),
        }
    }

    /// Whether `t` is within a course change (from its order until
    /// [`SETTLE_S`] after the new course is ordered in full).
    fn in_change(&self, t: f64) -> bool {
        let plan = &self.s.scenario.group;
        let mut from = self.s.scenario.supply.course_deg;
        plan.course_change.iter().any(|c| {
            let full = c.at_s + (c.course_deg - from).abs() / plan.turn_rate_deg_s;
            from = c.course_deg;
            t >= c.at_s && t <= full + SETTLE_S
        })
    }

    /// Every ship but the control ship against its station; the
    /// lifeguard's range; a breakaway's progress.
    fn ships(&mut self, run: &GroupRun, k: u64, out: &[StepOutputs]) {
        let t = out[self.control].plant.time.t_s();
        let safe = self
            .s
            .scenario
            .group
            .breakaway
            .as_ref()
            .map_or(200.0, |b| b.safe_sep_lat_ft);
        for (i, tr) in self.trackers.iter_mut().enumerate() {
            let Some(tr) = tr.as_mut() else { continue };
            let row = self.obs.row(i, out);
            tr.push(row);
            if run.members[i].role == Role::Lifeguard && k.is_multiple_of(self.one_s) {
                self.lifeguard[i].push((t, row.sep_long_ft.hypot(row.sep_lat_ft)));
            }
            if let Some(k0) = run.breakaway_step(i) {
                let side = run.members[i].view.scenario.station.sep_lat_ft.signum();
                let b = self.breaking[i].get_or_insert(BreakawayReport {
                    at_s: self.s.clock().at(k0).t_s(),
                    time_to_safe_s: None,
                    min_lat_sep_ft: f64::INFINITY,
                    min_clearance_ft: f64::INFINITY,
                });
                if b.time_to_safe_s.is_none() {
                    b.min_lat_sep_ft = b.min_lat_sep_ft.min(side * row.sep_lat_ft);
                    b.min_clearance_ft = b.min_clearance_ft.min(row.clearance_ft);
                    if side * row.sep_lat_ft >= safe {
                        b.time_to_safe_s = Some(t - b.at_s);
                    }
                }
            }
        }
    }

    /// The control ship's heading error and its steady window.
    fn control(&mut self, run: &GroupRun, out: &[StepOutputs]) {
        if self.s.ships[self.control].kinematic {
            return;
        }
        let c = &out[self.control];
        let t = c.plant.time.t_s();
        let err = unrep_controller::wrap_pi(c.plant.heading_rad - self.s.course_rad(t))
            .to_degrees()
            .abs();
        self.max_err = self.max_err.max(err);
        if !self.in_change(t) {
            self.max_err_steady = self.max_err_steady.max(err);
        }
        let (from, to, w) = &mut self.steady;
        if t >= *from && t < *to {
            let (fs, ms) = run.members[self.control].scales;
            w.n += 1.0;
            w.rudder += c.plant.rudder_deg;
            w.yaw += c.disturbance.venturi_n_nd * ms;
            w.sway += c.disturbance.venturi_y_nd * fs;
        }
    }

    /// Every pair's clearance; true when two hulls touch (the run ends).
    fn pairs(&mut self, k: u64, out: &[StepOutputs]) -> bool {
        let t = out[self.control].plant.time.t_s();
        for (slot, (a, b, cl)) in self.pair_min.iter_mut().zip(self.obs.clearances(out)) {
            if cl < slot.0 {
                *slot = (cl, t);
            }
            if cl <= 0.0 && self.collision.is_none() {
                self.collision = Some(GroupCollision {
                    t_s: t,
                    step: k,
                    a: self.s.ships[a].name().to_string(),
                    b: self.s.ships[b].name().to_string(),
                });
            }
        }
        self.collision.is_some()
    }

    fn finish(self, run: &GroupRun) -> GroupRecord {
        let s = &self.s;
        let mut ships = vec![];
        let mut rows = vec![];
        for (i, tr) in self.trackers.into_iter().enumerate() {
            let ship = &s.ships[i];
            let (metrics, plot) = match tr {
                Some(tr) => {
                    let (m, plot) = tr.finish(None);
                    (Some(m), plot)
                }
                None => (None, vec![]),
            };
            let max_range_err_yd = (ship.role() == Role::Lifeguard).then(|| {
                let st = &run.members[i].view.scenario.station;
                let range = st.sep_long_ft.hypot(st.sep_lat_ft);
                let from = metrics
                    .as_ref()
                    .and_then(|m| m.time_to_station_s)
                    .unwrap_or(0.0);
                self.lifeguard[i]
                    .iter()
                    .filter(|(t, _)| *t >= from)
                    .map(|(_, r)| (r - range).abs() / 3.0)
                    .fold(0.0, f64::max)
            });
            let dynamic_control = i == self.control && !ship.kinematic;
            let (from, to, w) = &self.steady;
            ships.push(ShipReport {
                name: ship.name().to_string(),
                role: ship.role(),
                hull: ship.hull.name.clone(),
                controller: ship.controller.clone(),
                kinematic: ship.kinematic,
                station: metrics,
                max_range_err_yd,
                max_heading_err_deg: dynamic_control.then_some(self.max_err),
                max_heading_err_steady_deg: dynamic_control.then_some(self.max_err_steady),
                steady: (dynamic_control && w.n > 0.0).then(|| Steady {
                    from_s: *from,
                    to_s: *to,
                    mean_rudder_deg: w.rudder / w.n,
                    mean_interaction_yaw_lbf_ft: w.yaw / w.n,
                    mean_interaction_sway_lbf: w.sway / w.n,
                }),
                breakaway: self.breaking[i],
            });
            rows.push(plot);
        }
        GroupRecord {
            scenario: s.scenario.name.clone(),
            profile: s.profile(),
            steps: run.next_step(),
            state_hash: run.state_hash(),
            pairs: self
                .obs
                .pairs
                .iter()
                .zip(self.pair_min)
                .map(|((a, b, _), (m, t))| PairReport {
                    a: s.ships[*a].name().to_string(),
                    b: s.ships[*b].name().to_string(),
                    min_clearance_ft: m,
                    at_s: t,
                })
                .collect(),
            ships,
            collision: self.collision,
            rows,
        }
    }
}
