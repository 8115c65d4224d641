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
use unrep_msgs::config::Role;
use unrep_msgs::config::SupplyHull;
use unrep_msgs::flow::{group_node, Msg};
use unrep_msgs::{
    geometry, initial_messages, Clock, Command, Disturbance, Measurement, Node, NodeError, Profile,
    ResolvedScenario, ShipState, SimTime, Snapshot, SnapshotError, StateHash, StepOutputs,
};
use unrep_plant::hullform::HullForm;
use unrep_plant::{Plant, PlantInput};
use unrep_sensor::{Guide, Sensor};

/// The view ship `i`'s nodes are built from ([`ResolvedScenario::ship_view`]):
/// in the corrected profile the group computes the interaction between its
/// ships, so the thesis's Eq. 24 is off in it (it stays with each receiver
/// in thesis-1996).
pub fn member_view(s: &ResolvedScenario, i: usize) -> ResolvedScenario {
    let mut view = s.ship_view(i);
    if s.profile() == Profile::Corrected {
        view.scenario.venturi.enabled = false;
    }
    view
}

/// The messages ship `i`'s nodes see at step 0: those of its view, the
/// kinematic control ship on its track.
pub fn member_initial(s: &ResolvedScenario, i: usize) -> StepOutputs {
    let view = member_view(s, i);
    let mut last = initial_messages(&view);
    if s.ships[i].kinematic {
        last.plant = track_state(&view, SimTime::default());
    }
    last
}

/// (rho/2) L^2 U^2 [lbf], (rho/2) L^3 U^2 [lbf ft]: ship `i`'s load scales
/// (the non-dimensional loads of Eq. 20 times these are forces).
fn scales(s: &ResolvedScenario, i: usize) -> (f64, f64) {
    let d = unrep_plant::derive(&s.ships[i].hull, s.profile());
    let q = 0.5 * d.rho * d.L_ft * d.L_ft * d.U_fps * d.U_fps;
    (q, q * d.L_ft)
}

/// The step ship `i`'s breakaway starts at: its controller's first step at
/// or after the breakaway's time, if the breakaway names it.
pub fn breakaway_start(s: &ResolvedScenario, i: usize) -> Option<u64> {
    let b = s.scenario.group.breakaway.as_ref()?;
    if !b.ships.iter().any(|n| n == s.ships[i].name()) {
        return None;
    }
    let c = s.clock();
    let pc = s.scenario.periods.controller as u64;
    let k = (b.at_s / c.dt_s()).floor().max(0.0) as u64;
    (k.saturating_sub(1)..)
        .find(|k| k.is_multiple_of(pc) && c.at(*k).t_s() >= b.at_s)
        .filter(|k| *k <= s.steps())
}

fn named(mut e: NodeError, ship: &str) -> NodeError {
    e.reason = format!("ship `{ship}`: {}", e.reason);
    e
}

// ------------------------------------------------------------ a ship's four nodes

/// A ship's plant (Eqs. 20-23 on its own hull), or a kinematic control ship
/// held on its track at the base course and speed over ground (Ch. III A).
pub struct GroupPlant {
    ship: String,
    view: ResolvedScenario,
    plant: Option<Plant>,
}

impl GroupPlant {
    pub fn new(s: &ResolvedScenario, i: usize) -> GroupPlant {
        let view = member_view(s, i);
        GroupPlant {
            ship: s.ships[i].name().to_string(),
            plant: (!s.ships[i].kinematic).then(|| Plant::new(&view)),
            view,
        }
    }
    /// Its input from the messages of its upstreams ([`unrep_msgs::flow::upstream_in`] order).
    pub fn input(msgs: &[Msg]) -> PlantInput {
        let mut o = StepOutputs::default();
        for m in msgs {
            m.place(&mut o);
        }
        crate::runner::plant_input(&o)
    }
}

impl Node for GroupPlant {
    const NAME: &'static str = "plant";
    type Input = PlantInput;
    type Output = ShipState;
    fn step(&mut self, time: SimTime, input: &PlantInput) -> Result<ShipState, NodeError> {
        match &mut self.plant {
            Some(p) => p.step(time, input).map_err(|e| named(e, &self.ship)),
            None => Ok(track_state(&self.view, time)),
        }
    }
}

impl Snapshot for GroupPlant {
    fn save(&self) -> serde_json::Value {
        self.plant
            .as_ref()
            .map_or(serde_json::Value::Null, Plant::save)
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        match &mut self.plant {
            Some(p) => p.restore(state),
            None => Ok(()),
        }
    }
}

/// A ship's disturbance: its wind, seas and current (Eqs. 25-30, as in the
/// two-ship run), plus the interaction of every other ship (Tuck & Newman
/// 1974, docs/model.md "Interaction") at their true relative positions.
/// A kinematic control ship feels nothing.
pub struct GroupDisturbance {
    ship: String,
    on: usize,
    node: Option<DisturbanceNode>,
    /// The interaction from ship `.0`.
    pairs: Vec<(usize, Interaction)>,
    scales: (f64, f64),
}

impl GroupDisturbance {
    pub fn new(s: &ResolvedScenario, on: usize) -> GroupDisturbance {
        let a = &s.ships[on];
        let corrected = s.profile() == Profile::Corrected;
        let mut pairs = vec![];
        if corrected && s.scenario.venturi.enabled && !a.kinematic {
            let d = unrep_plant::derive(&a.hull, Profile::Corrected);
            let form = HullForm::receiver(&a.hull);
            let a22 = unrep_plant::derive::sway_added_mass_slug_ft(&a.hull, &d, &form);
            for (from, b) in s.ships.iter().enumerate() {
                if from != on {
                    let source = HullForm::supply(&SupplyHull::from(&b.hull));
                    pairs.push((from, Interaction::new(&form, &a22, &source, d.rho)));
                }
            }
        }
        GroupDisturbance {
            ship: a.name().to_string(),
            on,
            node: (!a.kinematic).then(|| DisturbanceNode::new(&member_view(s, on))),
            pairs,
            scales: scales(s, on),
        }
    }
    /// Every ship's state, in the group's order.
    pub fn input(msgs: &[Msg]) -> Vec<ShipState> {
        msgs.iter()
            .map(|m| match m {
                Msg::Plant(p) => *p,
                _ => ShipState::default(),
            })
            .collect()
    }

    /// The interaction on this ship from every other one at their states
    /// `states`, in its body frame [lbf, lbf, lbf ft]; None without any.
    fn interaction(&self, states: &[ShipState]) -> Option<(f64, f64, f64)> {
        let mut acc: Option<(f64, f64, f64)> = None;
        for (from, model) in &self.pairs {
            let (a, b) = (&states[self.on], &states[*from]);
            let (long, lat) = relative_ft(a, b);
            let l = model.loads(long, lat, a.surge_fps, b.surge_fps);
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
}

impl Node for GroupDisturbance {
    const NAME: &'static str = "disturbance";
    type Input = Vec<ShipState>;
    type Output = Disturbance;
    fn step(&mut self, time: SimTime, states: &Vec<ShipState>) -> Result<Disturbance, NodeError> {
        let Some(node) = &mut self.node else {
            return Ok(Disturbance {
                time,
                ..Default::default()
            });
        };
        let mut d = node
            .step(time, &states[self.on])
            .map_err(|e| named(e, &self.ship))?;
        if let Some((x, y, n)) = self.interaction(states) {
            d.venturi_x_nd = x / self.scales.0;
            d.venturi_y_nd = y / self.scales.0;
            d.venturi_n_nd = n / self.scales.1;
        }
        Ok(d)
    }
}

impl Snapshot for GroupDisturbance {
    fn save(&self) -> serde_json::Value {
        self.node
            .as_ref()
            .map_or(serde_json::Value::Null, DisturbanceNode::save)
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        match &mut self.node {
            Some(n) => n.restore(state),
            None => Ok(()),
        }
    }
}

/// A ship's sensor: its position measured from the control ship's in the
/// frame of the replenishment course (the control ship's own autopilot
/// reads its gyro as it is), with the ship's own noise.
pub struct GroupSensor {
    ship: String,
    sensor: Sensor,
    is_control: bool,
    s: ResolvedScenario,
}

impl GroupSensor {
    pub fn new(s: &ResolvedScenario, i: usize) -> GroupSensor {
        let control = s.control_index();
        // Each ship's sensor draws its own noise; the sea is the same for all.
        let mut v = member_view(s, i);
        v.scenario.seed = ship_seed(s.seed(), i, control);
        GroupSensor {
            ship: s.ships[i].name().to_string(),
            sensor: Sensor::new(&v),
            is_control: i == control,
            s: s.clone(),
        }
    }
    /// (own state, the control ship's state) from its upstreams' messages.
    pub fn input(msgs: &[Msg]) -> (ShipState, ShipState) {
        let plant = |m: Option<&Msg>| match m {
            Some(Msg::Plant(p)) => Some(*p),
            _ => None,
        };
        let own = plant(msgs.first()).unwrap_or_default();
        (own, plant(msgs.get(1)).unwrap_or(own))
    }
}

impl Node for GroupSensor {
    const NAME: &'static str = "sensor";
    type Input = (ShipState, ShipState);
    type Output = Measurement;
    fn step(
        &mut self,
        time: SimTime,
        (own, control): &(ShipState, ShipState),
    ) -> Result<Measurement, NodeError> {
        let guide = Guide {
            north_ft: control.x_north_ft,
            east_ft: control.y_east_ft,
            course_rad: if self.is_control {
                self.s.scenario.supply.course_deg.to_radians()
            } else {
                self.s.course_rad(own.time.t_s())
            },
        };
        let m = self.sensor.measure(time, own, guide);
        unrep_msgs::finite_or_fail("sensor", time, "output", m).map_err(|e| named(e, &self.ship))
    }
}

impl Snapshot for GroupSensor {
    fn save(&self) -> serde_json::Value {
        self.sensor.save()
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        self.sensor.restore(state)
    }
}

/// A ship's controller: its own (docs/controllers.md; the control ship's
/// autopilot), and from the breakaway's start on, if the breakaway names
/// the ship, the breakaway law (NWP 4-01.4).
pub struct GroupController {
    ship: String,
    view: ResolvedScenario,
    controller: Controller,
    plan: Option<unrep_msgs::config::Breakaway>,
    breakaway: Option<Breakaway>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct ControllerState {
    controller: serde_json::Value,
    breakaway: Option<Breakaway>,
}

impl GroupController {
    pub fn new(s: &ResolvedScenario, i: usize) -> Result<GroupController, NodeError> {
        let view = member_view(s, i);
        let ship = s.ships[i].name().to_string();
        let controller = Controller::new(&view).map_err(|e| {
            NodeError::new("controller", s.clock().at(0), format!("ship `{ship}`: {e}"))
        })?;
        let plan = s
            .scenario
            .group
            .breakaway
            .clone()
            .filter(|b| b.ships.contains(&ship));
        Ok(GroupController {
            ship,
            view,
            controller,
            plan,
            breakaway: None,
        })
    }
    pub fn input(msgs: &[Msg]) -> Measurement {
        match msgs.first() {
            Some(Msg::Sensor(m)) => *m,
            _ => Measurement::default(),
        }
    }
}

impl Node for GroupController {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        let out = match &self.plan {
            Some(b) if time.t_s() >= b.at_s => self
                .breakaway
                .get_or_insert_with(|| Breakaway::new(&self.view, b))
                .step(time, m),
            _ => self.controller.step(time, m),
        };
        out.map_err(|e| named(e, &self.ship))
    }
}

impl Snapshot for GroupController {
    fn save(&self) -> serde_json::Value {
        serde_json::to_value(ControllerState {
            controller: self.controller.save(),
            breakaway: self.breakaway.clone(),
        })
        .expect("plain data")
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        let st: ControllerState = unrep_msgs::restore_as("controller", state)?;
        self.controller.restore(&st.controller)?;
        self.breakaway = st.breakaway;
        Ok(())
    }
}

// ------------------------------------------------------------ the group in one process

/// One ship's node set.
pub struct Member {
    pub name: String,
    pub role: Role,
    /// The ship's view of the group: what its nodes are built from.
    pub view: ResolvedScenario,
    pub plant: GroupPlant,
    pub disturbance: GroupDisturbance,
    pub sensor: GroupSensor,
    pub controller: GroupController,
    last: StepOutputs,
    hash: StateHash,
}

/// Every ship of a group, in one process.
pub struct GroupRun {
    pub members: Vec<Member>,
    control: usize,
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
        let mut members = vec![];
        for (i, ship) in s.ships.iter().enumerate() {
            members.push(Member {
                name: ship.name().to_string(),
                role: ship.role(),
                view: member_view(s, i),
                plant: GroupPlant::new(s, i),
                disturbance: GroupDisturbance::new(s, i),
                sensor: GroupSensor::new(s, i),
                controller: GroupController::new(s, i)?,
                last: member_initial(s, i),
                hash: StateHash::new(),
            });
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
            members,
            control: s.control_index(),
            next_step: 0,
            hash: StateHash::new(),
        })
    }

    /// The index of the control ship in [`Self::members`].
    pub fn control(&self) -> usize {
        self.control
    }

    /// Computes step `k` (the next one) for every ship from the outputs of
    /// step k-1, each node fed what [`unrep_msgs::flow::upstream_in`] says
    /// it reads (the node set over zenoh feeds it the same).
    pub fn step(&mut self) -> Result<(), NodeError> {
        let k = self.next_step;
        let c = self.clock;
        let prev: Vec<StepOutputs> = self.members.iter().map(|m| m.last).collect();
        let states: Vec<ShipState> = prev.iter().map(|o| o.plant).collect();
        let control_prev = states[self.control];
        let [pp, pd, ps, pc] = self.periods;
        for (i, m) in self.members.iter_mut().enumerate() {
            let p = &prev[i];
            let input = crate::runner::plant_input(p);
            let out = StepOutputs {
                plant: step_node(&mut m.plant, pp, &c, k, &input, p.plant)?,
                disturbance: step_node(&mut m.disturbance, pd, &c, k, &states, p.disturbance)?,
                sensor: step_node(&mut m.sensor, ps, &c, k, &(p.plant, control_prev), p.sensor)?,
                controller: step_node(&mut m.controller, pc, &c, k, &p.sensor, p.controller)?,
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

    /// The next step [`Self::step`] computes.
    pub fn next_step(&self) -> u64 {
        self.next_step
    }
}

/// The nodes of ship `i` of a group, by kind, as [`unrep_msgs::flow::node_names`] names them.
pub fn member_nodes(s: &ResolvedScenario, i: usize) -> [&'static str; 4] {
    unrep_msgs::NODE_NAMES.map(|k| group_node(s.ships[i].name(), k))
}

/// The seed of ship `i`'s sensor: the scenario's for the first ship that is
/// not the control ship (so a group of one receiver draws the noise of the
/// two-ship run), a distinct one for each other.
fn ship_seed(seed: u64, i: usize, control: usize) -> u64 {
    let rank = if i > control { i - 1 } else { i } as u64;
    seed.wrapping_add(rank.wrapping_mul(0x9E37_79B9_7F4A_7C15))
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
    let mut stats = GroupStats::new(s);
    for _ in 0..=s.steps() {
        run.step()?;
        let out = run.last();
        let k = run.next_step() - 1;
        observe(k, &out);
        if stats.push(k, &out) {
            break;
        }
    }
    Ok(stats.finish(run.next_step(), run.state_hash()))
}

/// What a group run's figures are made of, as its steps arrive (memory
/// bounded by the scenario's rate, as [`Tracker`]'s, plus the lifeguard's
/// range once a second): the same in process and over zenoh, where the
/// launcher feeds it the steps it completes.
pub struct GroupStats {
    s: ResolvedScenario,
    views: Vec<ResolvedScenario>,
    breakaway_at: Vec<Option<u64>>,
    control_scales: (f64, f64),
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

impl GroupStats {
    pub fn new(s: &ResolvedScenario) -> GroupStats {
        let control = s.control_index();
        let n = s.ships.len();
        let views: Vec<ResolvedScenario> = (0..n).map(|i| member_view(s, i)).collect();
        let obs = GroupObserver::new(s);
        let plan = &s.scenario.group;
        let to = plan
            .course_change
            .first()
            .map(|c| c.at_s)
            .into_iter()
            .chain(plan.breakaway.as_ref().map(|b| b.at_s))
            .fold(s.scenario.duration_s, f64::min);
        GroupStats {
            trackers: (0..n)
                .map(|i| (i != control).then(|| Tracker::new(&views[i])))
                .collect(),
            breakaway_at: (0..n).map(|i| breakaway_start(s, i)).collect(),
            control_scales: scales(s, control),
            views,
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

    /// Takes step `k`'s outputs (every ship's, in the group's order); true
    /// when two hulls touch (the run ends there).
    pub fn push(&mut self, k: u64, out: &[StepOutputs]) -> bool {
        self.ships(k, out);
        self.control(out);
        self.pairs(k, out)
    }

    /// Every ship but the control ship against its station; the
    /// lifeguard's range; a breakaway's progress.
    fn ships(&mut self, k: u64, out: &[StepOutputs]) {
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
            if self.s.ships[i].role() == Role::Lifeguard && k.is_multiple_of(self.one_s) {
                self.lifeguard[i].push((t, row.sep_long_ft.hypot(row.sep_lat_ft)));
            }
            if let Some(k0) = self.breakaway_at[i].filter(|k0| k >= *k0) {
                let side = self.views[i].scenario.station.sep_lat_ft.signum();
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
    fn control(&mut self, out: &[StepOutputs]) {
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
            let (fs, ms) = self.control_scales;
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

    /// The collision the run ended at, if two hulls touched.
    pub fn collision(&self) -> Option<GroupCollision> {
        self.collision.clone()
    }

    /// The record of a run of `steps` steps whose state hash is `state_hash`.
    pub fn finish(self, steps: u64, state_hash: String) -> GroupRecord {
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
                let st = &self.views[i].scenario.station;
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
            steps,
            state_hash,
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
