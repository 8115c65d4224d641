//! A ship's four node models (docs/group.md), the same for every ship of
//! every run: each built from the ship's view of the run
//! ([`ResolvedScenario::ship_view`]) around the two-ship model of its
//! kind, and each making its input from its upstreams' messages
//! ([`unrep_msgs::flow::upstream_in`]) with [`ShipNode::input`], in
//! process and over zenoh alike. The ships are coupled through what is
//! between them, Jacobi like the node set (step k reads step k-1):
//!
//! - every ship's disturbance adds the interaction of every other ship
//!   (Tuck & Newman 1974, docs/model.md "Interaction") at their true
//!   relative positions;
//! - every ship's sensor measures it from the control ship, in the frame
//!   of the replenishment course.
//!
//! A ship held on its track (thesis-1996's supply ship, or `kinematic =
//! true`) has no nodes: the disturbance and sensor that read it compute its
//! state on its track ([`Track`]) at the time of their own plant's state.
//! In thesis-1996 a receiver feels the thesis's Eq. 24 from it, as in the
//! two-ship case, and nothing from other receivers (the thesis has no
//! model for it).

use unrep_controller::autopilot::Breakaway;
use unrep_controller::Controller;
use unrep_disturbance::interaction::Interaction;
use unrep_disturbance::DisturbanceNode;
use unrep_msgs::config::CourseOrder;
use unrep_msgs::flow::Msg;
use unrep_msgs::geometry::{Track, Trail};
use unrep_msgs::{
    initial_messages, Command, Disturbance, Measurement, Node, NodeError, Profile,
    ResolvedScenario, ShipState, SimTime, Snapshot, SnapshotError, StepOutputs,
};
use unrep_plant::hullform::HullForm;
use unrep_plant::{Plant, PlantInput};
use unrep_sensor::{Guide, Sensor};

/// A node of a ship: its input made from its upstreams' messages in
/// [`unrep_msgs::flow::upstream_in`] order (a built-in node, or an FMU
/// standing in for one).
pub trait ShipNode: Node + Snapshot {
    /// Writes its input from `msgs` into `input`.
    fn input(&self, msgs: &[Msg], input: &mut Self::Input);
}

/// A built-in node model of a ship, built for ship `i` of a run.
pub trait BuiltIn: ShipNode + Sized {
    fn new(s: &ResolvedScenario, i: usize) -> Result<Self, NodeError>;
}

/// The view ship `i`'s nodes are built from ([`ResolvedScenario::ship_view`]):
/// in the corrected profile the run computes the interaction between its
/// ships, so the thesis's Eq. 24 is off in it (it stays with each receiver
/// in thesis-1996).
pub fn member_view(s: &ResolvedScenario, i: usize) -> ResolvedScenario {
    let mut view = s.ship_view(i);
    if s.profile() == Profile::Corrected {
        view.scenario.venturi.enabled = false;
    }
    view
}

/// The messages ship `i`'s nodes see at step 0: those of its view.
pub fn member_initial(s: &ResolvedScenario, i: usize) -> StepOutputs {
    initial_messages(&member_view(s, i))
}

/// The track of the run's control ship, if it is held on one.
pub fn control_track(s: &ResolvedScenario) -> Option<Track> {
    s.ships[s.control_index()].kinematic.then(|| Track::of(s))
}

/// (rho/2) L^2 U^2 [lbf], (rho/2) L^3 U^2 [lbf ft]: ship `i`'s load scales
/// (the non-dimensional loads of Eq. 20 times these are forces).
pub fn scales(s: &ResolvedScenario, i: usize) -> (f64, f64) {
    let d = unrep_plant::derive(s.ships[i].plant_hull(), s.profile());
    let q = 0.5 * d.rho * d.L_ft * d.L_ft * d.U_fps * d.U_fps;
    (q, q * d.L_ft)
}

/// A node's error naming its ship (none for the receiving ship of the
/// two-ship form, whose messages name the node alone as they always did).
fn named(mut e: NodeError, ship: &str) -> NodeError {
    if !ship.is_empty() {
        e.reason = format!("ship `{ship}`: {}", e.reason);
    }
    e
}

/// The name a ship's errors give it: its name, or none for the receiving
/// ship of the two-ship form.
fn label(s: &ResolvedScenario, i: usize) -> String {
    let ship = &s.ships[i];
    if ship.key.is_empty() {
        String::new()
    } else {
        ship.name().to_string()
    }
}

/// The plant state in `m` (or the default for another message).
fn plant_of(m: &Msg) -> ShipState {
    match m {
        Msg::Plant(p) => *p,
        _ => ShipState::default(),
    }
}

// ------------------------------------------------------------ plant

/// A ship's plant: Eqs. 20-23 on its own hull.
pub struct ShipPlant {
    ship: String,
    plant: Plant,
}

impl BuiltIn for ShipPlant {
    fn new(s: &ResolvedScenario, i: usize) -> Result<ShipPlant, NodeError> {
        Ok(ShipPlant {
            ship: label(s, i),
            plant: Plant::new(&member_view(s, i)),
        })
    }
}

impl ShipNode for ShipPlant {
    /// (its controller's command, its disturbance).
    fn input(&self, msgs: &[Msg], input: &mut PlantInput) {
        for m in msgs {
            match m {
                Msg::Controller(c) => input.command = *c,
                Msg::Disturbance(d) => input.disturbance = *d,
                _ => {}
            }
        }
    }
}

impl Node for ShipPlant {
    const NAME: &'static str = "plant";
    type Input = PlantInput;
    type Output = ShipState;
    fn step(&mut self, time: SimTime, input: &PlantInput) -> Result<ShipState, NodeError> {
        self.plant
            .step(time, input)
            .map_err(|e| named(e, &self.ship))
    }
}

impl Snapshot for ShipPlant {
    fn save(&self) -> serde_json::Value {
        self.plant.save()
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        self.plant.restore(state)
    }
}

// ------------------------------------------------------------ disturbance

/// A ship's disturbance: its wind, seas and current (Eqs. 25-30, as in the
/// two-ship run), plus the interaction of every other ship (Tuck & Newman
/// 1974, docs/model.md "Interaction") at their true relative positions.
pub struct ShipDisturbance {
    ship: String,
    on: usize,
    node: DisturbanceNode,
    /// The interaction from ship `.0`.
    pairs: Vec<(usize, Interaction)>,
    scales: (f64, f64),
    /// The ships with nodes, in order: whose plants `msgs` hold.
    with_nodes: Vec<usize>,
    /// The control ship on its track, if it is: (its index, its track).
    track: Option<(usize, Track)>,
}

impl BuiltIn for ShipDisturbance {
    fn new(s: &ResolvedScenario, on: usize) -> Result<ShipDisturbance, NodeError> {
        let a = &s.ships[on];
        let corrected = s.profile() == Profile::Corrected;
        let mut pairs = vec![];
        if corrected && s.scenario.venturi.enabled {
            let hull = a.plant_hull();
            let d = unrep_plant::derive(hull, Profile::Corrected);
            let form = HullForm::receiver(hull);
            let a22 = unrep_plant::derive::sway_added_mass_slug_ft(hull, &d, &form);
            for (from, b) in s.ships.iter().enumerate() {
                if from != on {
                    let source = HullForm::supply(&b.outline);
                    pairs.push((from, Interaction::new(&form, &a22, &source, d.rho)));
                }
            }
        }
        Ok(ShipDisturbance {
            ship: label(s, on),
            on,
            node: DisturbanceNode::new(&member_view(s, on)),
            pairs,
            scales: scales(s, on),
            with_nodes: (0..s.ships.len())
                .filter(|&j| s.ships[j].has_nodes())
                .collect(),
            track: control_track(s).map(|t| (s.control_index(), t)),
        })
    }
}

impl ShipNode for ShipDisturbance {
    /// Every ship's state, in the run's order (a ship on its track at the
    /// time of this ship's own state).
    fn input(&self, msgs: &[Msg], states: &mut Vec<ShipState>) {
        let n = self.with_nodes.len() + usize::from(self.track.is_some());
        states.clear();
        states.resize(n, ShipState::default());
        for (j, m) in self.with_nodes.iter().zip(msgs) {
            states[*j] = plant_of(m);
        }
        if let Some((c, t)) = &self.track {
            states[*c] = t.state(states[self.on].time);
        }
    }
}

impl ShipDisturbance {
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

impl Node for ShipDisturbance {
    const NAME: &'static str = "disturbance";
    type Input = Vec<ShipState>;
    type Output = Disturbance;
    fn step(&mut self, time: SimTime, states: &Vec<ShipState>) -> Result<Disturbance, NodeError> {
        let mut d = self
            .node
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

impl Snapshot for ShipDisturbance {
    fn save(&self) -> serde_json::Value {
        self.node.save()
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        self.node.restore(state)
    }
}

// ------------------------------------------------------------ sensor

/// A ship's sensor: its position measured from the control ship's in the
/// frame of the replenishment course (the control ship's own autopilot
/// reads its gyro as it is), with the ship's own noise.
pub struct ShipSensor {
    ship: String,
    sensor: Sensor,
    is_control: bool,
    track: Option<Track>,
    s: ResolvedScenario,
    /// A lifeguard: its station's distance astern on the control ship's
    /// track [ft], and that track (from its first input on).
    astern_ft: Option<f64>,
    trail: Option<Trail>,
}

/// How far astern on the control ship's track ship `i` keeps station [ft]:
/// a lifeguard's station distance (docs/group.md, "The lifeguard").
pub fn astern_on_track_ft(s: &ResolvedScenario, i: usize) -> Option<f64> {
    s.astern_on_track_ft(i)
}

/// The control ship's track, its first position `control`'s.
pub fn new_trail(s: &ResolvedScenario, control: &ShipState, astern_ft: f64) -> Trail {
    Trail::new(
        control.x_north_ft,
        control.y_east_ft,
        s.scenario.supply.course_deg.to_radians(),
        astern_ft,
    )
}

impl BuiltIn for ShipSensor {
    fn new(s: &ResolvedScenario, i: usize) -> Result<ShipSensor, NodeError> {
        let control = s.control_index();
        // Each ship's sensor draws its own noise; the sea is the same for all.
        let mut v = member_view(s, i);
        v.scenario.seed = ship_seed(s.seed(), i, control);
        Ok(ShipSensor {
            ship: label(s, i),
            sensor: Sensor::new(&v),
            is_control: i == control,
            track: control_track(s),
            s: s.clone(),
            astern_ft: astern_on_track_ft(s, i),
            trail: None,
        })
    }
}

impl ShipNode for ShipSensor {
    /// (its own state, the control ship's state).
    fn input(&self, msgs: &[Msg], input: &mut (ShipState, ShipState)) {
        let own = msgs.first().map(plant_of).unwrap_or_default();
        let control = match (msgs.get(1), &self.track) {
            (Some(m), _) => plant_of(m),
            (None, Some(t)) => t.state(own.time),
            (None, None) => own,
        };
        *input = (own, control);
    }
}

impl Node for ShipSensor {
    const NAME: &'static str = "sensor";
    type Input = (ShipState, ShipState);
    type Output = Measurement;
    fn step(
        &mut self,
        time: SimTime,
        (own, control): &(ShipState, ShipState),
    ) -> Result<Measurement, NodeError> {
        let guide = if let Some(d) = self.astern_ft {
            // A lifeguard measures from its station on the track astern.
            let s = &self.s;
            let tr = self.trail.get_or_insert_with(|| new_trail(s, control, d));
            tr.push(control.x_north_ft, control.y_east_ft);
            let (north_ft, east_ft, course_rad) = tr.guide(d);
            Guide {
                north_ft,
                east_ft,
                course_rad,
                course_rate_rad_s: 0.0,
            }
        } else {
            let c = if self.is_control {
                CourseOrder {
                    course_rad: self.s.scenario.supply.course_deg.to_radians(),
                    ..Default::default()
                }
            } else {
                self.s.course(own.time.t_s())
            };
            Guide {
                north_ft: control.x_north_ft,
                east_ft: control.y_east_ft,
                course_rad: c.course_rad,
                course_rate_rad_s: c.rate_rad_s,
            }
        };
        let m = self.sensor.measure(time, own, guide);
        unrep_msgs::finite_or_fail("sensor", time, "output", m).map_err(|e| named(e, &self.ship))
    }
}

/// A sensor's snapshot: its noise generator's; a lifeguard's also the
/// control ship's track it has seen (`{"sensor": ..., "trail": ...}`).
impl Snapshot for ShipSensor {
    fn save(&self) -> serde_json::Value {
        match &self.trail {
            Some(t) => serde_json::json!({"sensor": self.sensor.save(), "trail": t}),
            None => self.sensor.save(),
        }
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        match (state.get("sensor"), state.get("trail")) {
            (Some(rng), Some(trail)) => {
                self.sensor.restore(rng)?;
                self.trail = Some(unrep_msgs::restore_as("sensor", trail)?);
                Ok(())
            }
            _ => self.sensor.restore(state),
        }
    }
}

/// The seed of ship `i`'s sensor: the scenario's for the first ship that is
/// not the control ship (so a group of one receiver draws the noise of the
/// two-ship run), a distinct one for each other.
fn ship_seed(seed: u64, i: usize, control: usize) -> u64 {
    let rank = if i > control { i - 1 } else { i } as u64;
    seed.wrapping_add(rank.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

// ------------------------------------------------------------ controller

/// A ship's controller: its own (docs/controllers.md; the control ship's
/// autopilot), and from the breakaway's start on, if the breakaway names
/// the ship, the breakaway law (NWP 4-01.4).
pub struct ShipController {
    ship: String,
    view: ResolvedScenario,
    controller: Steer,
    plan: Option<unrep_msgs::config::Breakaway>,
    breakaway: Option<Breakaway>,
}

/// A controller from outside the node models (python/: a Python object in
/// process), with the controller's contract: the measurement of its step
/// in, the command out (docs/protocol.md). Its error is the reason the
/// step failed.
pub trait Plug: Send {
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, String>;
}

/// What steers a ship. One a ship, made once: the built-in one stays
/// unboxed (no indirection in its step).
#[allow(clippy::large_enum_variant)]
enum Steer {
    BuiltIn(Controller),
    Plugged(Box<dyn Plug>),
}

impl Steer {
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        match self {
            Steer::BuiltIn(c) => c.step(time, m),
            Steer::Plugged(p) => p
                .step(time, m)
                .map_err(|e| NodeError::new("controller", time, e)),
        }
    }
}

impl ShipController {
    /// Ship `i`'s controller node with `plug` steering it (and the
    /// scenario's breakaway, if it names the ship).
    pub fn plugged(s: &ResolvedScenario, i: usize, plug: Box<dyn Plug>) -> ShipController {
        ShipController {
            ship: label(s, i),
            view: member_view(s, i),
            controller: Steer::Plugged(plug),
            plan: breakaway_plan(s, i),
            breakaway: None,
        }
    }
}

/// The scenario's breakaway, if it names ship `i`.
fn breakaway_plan(s: &ResolvedScenario, i: usize) -> Option<unrep_msgs::config::Breakaway> {
    let name = s.ships[i].name().to_string();
    s.scenario
        .group
        .breakaway
        .clone()
        .filter(|b| b.ships.contains(&name))
}

#[derive(serde::Serialize, serde::Deserialize)]
struct ControllerState {
    controller: serde_json::Value,
    breakaway: Option<Breakaway>,
}

impl BuiltIn for ShipController {
    fn new(s: &ResolvedScenario, i: usize) -> Result<ShipController, NodeError> {
        let view = member_view(s, i);
        let ship = label(s, i);
        let controller = Controller::new(&view)
            .map_err(|e| named(NodeError::new("controller", s.clock().at(0), e), &ship))?;
        Ok(ShipController {
            ship,
            view,
            controller: Steer::BuiltIn(controller),
            plan: breakaway_plan(s, i),
            breakaway: None,
        })
    }
}

impl ShipNode for ShipController {
    /// Its sensor's measurement.
    fn input(&self, msgs: &[Msg], input: &mut Measurement) {
        if let Some(Msg::Sensor(m)) = msgs.first() {
            *input = *m;
        }
    }
}

impl Node for ShipController {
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

impl Snapshot for ShipController {
    /// A plugged controller's state is its owner's: it saves null.
    fn save(&self) -> serde_json::Value {
        let Steer::BuiltIn(c) = &self.controller else {
            return serde_json::Value::Null;
        };
        // A ship that never breaks away saves its controller's state alone,
        // as the two-ship node always has.
        if self.plan.is_none() {
            return c.save();
        }
        serde_json::to_value(ControllerState {
            controller: c.save(),
            breakaway: self.breakaway.clone(),
        })
        .expect("plain data")
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), SnapshotError> {
        let Steer::BuiltIn(c) = &mut self.controller else {
            return Err(SnapshotError {
                node: "controller",
                reason: "a controller plugged in from outside keeps its own state".into(),
            });
        };
        // A group's log of before saved every ship's as {controller, breakaway}.
        let wrapped = state.get("controller").is_some() && state.get("breakaway").is_some();
        if self.plan.is_none() && !wrapped {
            return c.restore(state);
        }
        let st: ControllerState = unrep_msgs::restore_as("controller", state)?;
        c.restore(&st.controller)?;
        self.breakaway = st.breakaway;
        Ok(())
    }
}

/// The position of `a` relative to `b` in `b`'s heading frame [ft]
/// (longitudinal positive ahead, lateral positive to starboard).
pub fn relative_ft(a: &ShipState, b: &ShipState) -> (f64, f64) {
    let (dn, de) = (a.x_north_ft - b.x_north_ft, a.y_east_ft - b.y_east_ft);
    let (s, c) = b.heading_rad.sin_cos();
    (dn * c + de * s, -dn * s + de * c)
}
