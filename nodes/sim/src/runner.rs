//! The in-process runner: every ship's nodes in one process, stepped in
//! lockstep with the data flow of docs/protocol.md.
//!
//! Call sequence: [`InProcess::new`] builds every ship's nodes from the
//! scenario (simulation time 0, nothing stepped); [`InProcess::step`]
//! advances one base step (simulated time moves from t_k to t_{k+1}) and
//! returns every ship's outputs of it; [`InProcess::run`] steps on, calling
//! an observer after every step.
//!
//! Coupling is Jacobi: at step k every node reads its upstream nodes' latest
//! outputs from step k-1 or earlier, so the nodes of a step are independent
//! of each other and can run in parallel (or as processes). A node whose
//! period is p steps runs at steps 0, p, 2p, ...; in between its last
//! output is held. Each node makes its input from its upstreams' messages
//! with [`ShipNode::input`], as the same node does behind zenoh.

use crate::ships::*;
use unrep_msgs::flow::{kind_of, upstream_in, Msg};
use unrep_msgs::geometry::Track;
use unrep_msgs::{Clock, NodeError, ResolvedScenario, StateHash, StepOutputs, NODE_NAMES};

pub use unrep_msgs::flow::current_step;

/// Where a node's upstream message is in the outputs of a step: (ship,
/// kind as an index into [`NODE_NAMES`]).
type Source = (usize, usize);

/// A node, where its inputs come from, and its reused input and messages.
struct Slot<N: ShipNode> {
    node: N,
    from: Vec<Source>,
    msgs: Vec<Msg>,
    input: N::Input,
}

impl<N: BuiltIn> Slot<N>
where
    N::Input: Default,
{
    fn new(s: &ResolvedScenario, i: usize, kind: &str) -> Result<Slot<N>, NodeError> {
        Ok(Slot::with(s, i, kind, N::new(s, i)?))
    }
}

impl<N: ShipNode> Slot<N>
where
    N::Input: Default,
{
    /// Ship `i`'s node of `kind`, `node`, with its inputs' sources.
    fn with(s: &ResolvedScenario, i: usize, kind: &str, node: N) -> Slot<N> {
        let me = unrep_msgs::flow::node_of(s, i, kind);
        let from = upstream_in(s, me)
            .iter()
            .map(|u| {
                let ship = unrep_msgs::flow::ship_of_node(s, u).expect("a ship's node");
                let k = NODE_NAMES
                    .iter()
                    .position(|n| *n == kind_of(u))
                    .expect("a kind");
                (ship, k)
            })
            .collect();
        Slot {
            node,
            from,
            msgs: vec![],
            input: N::Input::default(),
        }
    }

    /// Its output at step `k` from the outputs `prev` of the step before
    /// (its input made as the node makes it from its upstreams' messages),
    /// or `held` between its steps.
    fn step(
        &mut self,
        prev: &[StepOutputs],
        period: u64,
        clock: &Clock,
        k: u64,
        held: N::Output,
    ) -> Result<N::Output, NodeError> {
        if !k.is_multiple_of(period) {
            return Ok(held);
        }
        self.msgs.clear();
        for &(ship, kind) in &self.from {
            self.msgs.push(msg(kind, &prev[ship]));
        }
        self.node.input(&self.msgs, &mut self.input);
        self.node.step(clock.at(k), &self.input)
    }
}

/// The message of kind `k` (an index into [`NODE_NAMES`]) in `o`.
fn msg(k: usize, o: &StepOutputs) -> Msg {
    match k {
        0 => Msg::Plant(o.plant),
        1 => Msg::Disturbance(o.disturbance),
        2 => Msg::Sensor(o.sensor),
        _ => Msg::Controller(o.controller),
    }
}

/// One ship's node set.
struct Member {
    ship: usize,
    plant: Slot<ShipPlant>,
    disturbance: Slot<ShipDisturbance>,
    sensor: Slot<ShipSensor>,
    controller: Slot<ShipController>,
}

/// Every ship of a run, in one process.
pub struct InProcess {
    members: Vec<Member>,
    /// The control ship on its track, if it is: (its index, its track).
    track: Option<(usize, Track)>,
    periods: [u64; 4],
    clock: Clock,
    /// Every ship's outputs of the last step (a ship on its track: its
    /// state as its plant's), in the run's order; before step 0 the
    /// messages every node sees at step 0.
    last: Vec<StepOutputs>,
    prev: Vec<StepOutputs>,
    next_step: u64,
    hash: StateHash,
}

impl InProcess {
    /// Builds every ship's nodes; fails for a controller that cannot run
    /// in process (`external`, `nmea`), naming it.
    pub fn new(s: &ResolvedScenario) -> Result<InProcess, NodeError> {
        InProcess::with_plugs(s, std::collections::BTreeMap::new())
    }

    /// [`InProcess::new`] with the controllers of some ships plugged in
    /// from outside (by ship index; their scenario controller may then be
    /// `external`).
    pub fn with_plugs(
        s: &ResolvedScenario,
        mut plugs: std::collections::BTreeMap<usize, Box<dyn Plug>>,
    ) -> Result<InProcess, NodeError> {
        let mut members = vec![];
        for i in (0..s.ships.len()).filter(|&i| s.ships[i].has_nodes()) {
            let controller = match plugs.remove(&i) {
                Some(p) => Slot::with(s, i, "controller", ShipController::plugged(s, i, p)),
                None => Slot::new(s, i, "controller")?,
            };
            members.push(Member {
                ship: i,
                plant: Slot::new(s, i, "plant")?,
                disturbance: Slot::new(s, i, "disturbance")?,
                sensor: Slot::new(s, i, "sensor")?,
                controller,
            });
        }
        let track = control_track(s).map(|t| (s.control_index(), t));
        let clock = s.clock();
        let last: Vec<StepOutputs> = (0..s.ships.len())
            .map(|i| match track {
                Some((c, t)) if c == i => StepOutputs {
                    plant: t.state(clock.at(0)),
                    ..StepOutputs::default()
                },
                _ => member_initial(s, i),
            })
            .collect();
        let p = &s.scenario.periods;
        Ok(InProcess {
            periods: [
                p.plant as u64,
                p.disturbance as u64,
                p.sensor as u64,
                p.controller as u64,
            ],
            clock,
            members,
            track,
            prev: last.clone(),
            last,
            next_step: 0,
            hash: StateHash::new(),
        })
    }

    /// Computes step `k` (the next one) for every ship from the outputs of
    /// step k-1; returns every ship's outputs of it, in the run's order.
    pub fn step(&mut self) -> Result<&[StepOutputs], NodeError> {
        let k = self.next_step;
        let c = self.clock;
        std::mem::swap(&mut self.prev, &mut self.last);
        let prev = &self.prev;
        let [pp, pd, ps, pc] = self.periods;
        for m in &mut self.members {
            let held = &prev[m.ship];
            let out = StepOutputs {
                plant: m.plant.step(prev, pp, &c, k, held.plant)?,
                disturbance: m.disturbance.step(prev, pd, &c, k, held.disturbance)?,
                sensor: m.sensor.step(prev, ps, &c, k, held.sensor)?,
                controller: m.controller.step(prev, pc, &c, k, held.controller)?,
            };
            self.hash.feed_step(&out);
            self.last[m.ship] = out;
        }
        if let Some((i, t)) = &self.track {
            self.last[*i].plant = t.state(c.at(k));
        }
        self.next_step += 1;
        Ok(&self.last)
    }

    /// Continues a run at step `history.len()`: `history` holds every
    /// ship's outputs of every step before it, in the run's order (they
    /// feed the state hash, as if computed here), `states` every node's
    /// snapshot before it by node name (docs/protocol.md, "Snapshots").
    /// Call on a fresh runner.
    pub fn resume(
        &mut self,
        s: &ResolvedScenario,
        history: &[Vec<StepOutputs>],
        states: &std::collections::BTreeMap<String, serde_json::Value>,
    ) -> Result<(), unrep_msgs::SnapshotError> {
        fn restore(
            node: &mut impl unrep_msgs::Snapshot,
            name: &'static str,
            states: &std::collections::BTreeMap<String, serde_json::Value>,
        ) -> Result<(), unrep_msgs::SnapshotError> {
            let state = states.get(name).ok_or(unrep_msgs::SnapshotError {
                node: name,
                reason: "no snapshot".into(),
            })?;
            node.restore(state)
        }
        for m in &mut self.members {
            let name = |k: &str| unrep_msgs::flow::node_of(s, m.ship, k);
            restore(&mut m.plant.node, name("plant"), states)?;
            restore(&mut m.disturbance.node, name("disturbance"), states)?;
            restore(&mut m.sensor.node, name("sensor"), states)?;
            restore(&mut m.controller.node, name("controller"), states)?;
        }
        for outs in history {
            for m in &mut self.members {
                self.hash.feed_step(&outs[m.ship]);
            }
        }
        if let Some(last) = history.last() {
            self.last.clone_from(last);
        }
        self.next_step = history.len() as u64;
        Ok(())
    }

    /// Ship `i`'s controller replaced by a fresh one of `s` (the same run
    /// with another controller for that ship: a unit plugged in now).
    pub fn swap_controller(&mut self, s: &ResolvedScenario, i: usize) -> Result<(), NodeError> {
        if let Some(m) = self.members.iter_mut().find(|m| m.ship == i) {
            m.controller.node = ShipController::new(s, i)?;
        }
        Ok(())
    }

    /// Every node's snapshot (docs/protocol.md, "Snapshots") of the state
    /// before step `step` (every step before it computed), for `reason`.
    pub fn snapshots(
        &self,
        s: &ResolvedScenario,
        step: u64,
        reason: &str,
    ) -> Vec<unrep_msgs::control::NodeSnapshot> {
        use unrep_msgs::Snapshot;
        let t_s = self.clock.at(step).t_s();
        let mut v = vec![];
        for m in &self.members {
            let name = |k: &str| unrep_msgs::flow::node_of(s, m.ship, k).to_string();
            for (node, state) in [
                (name("plant"), m.plant.node.save()),
                (name("disturbance"), m.disturbance.node.save()),
                (name("sensor"), m.sensor.node.save()),
                (name("controller"), m.controller.node.save()),
            ] {
                v.push(unrep_msgs::control::NodeSnapshot {
                    node,
                    step,
                    t_s,
                    reason: reason.to_string(),
                    state,
                });
            }
        }
        v
    }

    /// Every ship's outputs of the last step, in the run's order.
    pub fn last(&self) -> &[StepOutputs] {
        &self.last
    }

    /// The next step [`Self::step`] computes.
    pub fn next_step(&self) -> u64 {
        self.next_step
    }

    /// Steps `steps` times, handing each step's outputs to `observe`.
    pub fn run(
        &mut self,
        steps: u64,
        mut observe: impl FnMut(&[StepOutputs]),
    ) -> Result<(), NodeError> {
        for _ in 0..steps {
            let out = self.step()?;
            observe(out);
        }
        Ok(())
    }

    /// The state hash over every node's outputs of every step so far.
    pub fn state_hash(&self) -> String {
        self.hash.hex()
    }
}
