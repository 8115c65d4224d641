//! The in-process runner: every node in one process, stepped in lockstep
//! with the data flow of docs/protocol.md.
//!
//! Call sequence: [`InProcess::new`] builds every node from the scenario
//! (simulation time 0, nothing stepped); [`InProcess::step`] advances one
//! base step (simulated time moves from t_k to t_{k+1}); [`InProcess::run`]
//! steps to the end, calling an observer after every step.
//!
//! Coupling is Jacobi: at step k every node reads its upstream nodes' latest
//! outputs from step k-1 or earlier, so the four nodes of a step are
//! independent of each other and can run in parallel (or in four processes).
//! A node whose period is p steps runs at steps 0, p, 2p, ...; in between its
//! last output is held.

use unrep_controller::Controller;
use unrep_disturbance::DisturbanceNode;
use unrep_msgs::{
    initial_messages, Clock, Measurement, Node, NodeError, ResolvedScenario, ShipState, Snapshot,
    StateHash, StepOutputs,
};
use unrep_plant::{Plant, PlantInput};
use unrep_sensor::Sensor;

/// Plant input at step k from the outputs of step k-1 (docs/protocol.md).
pub fn plant_input(prev: &StepOutputs) -> PlantInput {
    PlantInput {
        command: prev.controller,
        disturbance: prev.disturbance,
    }
}
/// Disturbance input at step k.
pub fn disturbance_input(prev: &StepOutputs) -> ShipState {
    prev.plant
}
/// Sensor input at step k.
pub fn sensor_input(prev: &StepOutputs) -> ShipState {
    prev.plant
}
/// Controller input at step k.
pub fn controller_input(prev: &StepOutputs) -> Measurement {
    prev.sensor
}

pub use unrep_msgs::flow::{current_step, upstream};

/// Every node of a run, in one process.
pub struct InProcess {
    pub plant: Plant,
    pub disturbance: DisturbanceNode,
    pub sensor: Sensor,
    pub controller: Controller,
    periods: [u64; 4],
    clock: Clock,
    /// Outputs of the last completed step (or the initial messages before step 0).
    last: StepOutputs,
    next_step: u64,
    hash: StateHash,
}

/// Advances a node of period `period` at `step`, or holds its last output.
pub fn step_node<N: Node>(
    node: &mut N,
    period: u64,
    clock: &Clock,
    step: u64,
    input: &N::Input,
    held: N::Output,
) -> Result<N::Output, NodeError> {
    if step.is_multiple_of(period) {
        node.step(clock.at(step), input)
    } else {
        Ok(held)
    }
}

impl InProcess {
    /// Builds every node; fails only for a controller that cannot run in
    /// process (`external`).
    pub fn new(s: &ResolvedScenario) -> Result<InProcess, NodeError> {
        let p = &s.scenario.periods;
        let controller =
            Controller::new(s).map_err(|e| NodeError::new("controller", s.clock().at(0), e))?;
        Ok(InProcess {
            plant: Plant::new(s),
            disturbance: DisturbanceNode::new(s),
            sensor: Sensor::new(s),
            controller,
            periods: [
                p.plant as u64,
                p.disturbance as u64,
                p.sensor as u64,
                p.controller as u64,
            ],
            clock: s.clock(),
            last: initial_messages(s),
            next_step: 0,
            hash: StateHash::new(),
        })
    }

    /// Computes step `k` (the next one) from the outputs of step k-1.
    pub fn step(&mut self) -> Result<&StepOutputs, NodeError> {
        let k = self.next_step;
        let prev = self.last;
        let c = &self.clock;
        let out = StepOutputs {
            plant: step_node(
                &mut self.plant,
                self.periods[0],
                c,
                k,
                &plant_input(&prev),
                prev.plant,
            )?,
            disturbance: step_node(
                &mut self.disturbance,
                self.periods[1],
                c,
                k,
                &disturbance_input(&prev),
                prev.disturbance,
            )?,
            sensor: step_node(
                &mut self.sensor,
                self.periods[2],
                c,
                k,
                &sensor_input(&prev),
                prev.sensor,
            )?,
            controller: step_node(
                &mut self.controller,
                self.periods[3],
                c,
                k,
                &controller_input(&prev),
                prev.controller,
            )?,
        };
        self.hash.feed_step(&out);
        self.last = out;
        self.next_step += 1;
        Ok(&self.last)
    }

    /// Continues a run at step `history.len()`: `history` holds the outputs
    /// of every step before it (they feed the state hash, as if computed
    /// here), `states` every node's snapshot before it (docs/protocol.md,
    /// "Snapshots"). Call on a fresh runner.
    pub fn resume(
        &mut self,
        history: &[StepOutputs],
        states: &std::collections::BTreeMap<String, serde_json::Value>,
    ) -> Result<(), unrep_msgs::SnapshotError> {
        fn restore(
            node: &mut impl Snapshot,
            name: &'static str,
            states: &std::collections::BTreeMap<String, serde_json::Value>,
        ) -> Result<(), unrep_msgs::SnapshotError> {
            let state = states.get(name).ok_or(unrep_msgs::SnapshotError {
                node: name,
                reason: "no snapshot".into(),
            })?;
            node.restore(state)
        }
        restore(&mut self.plant, "plant", states)?;
        restore(&mut self.disturbance, "disturbance", states)?;
        restore(&mut self.sensor, "sensor", states)?;
        restore(&mut self.controller, "controller", states)?;
        for out in history {
            self.hash.feed_step(out);
        }
        if let Some(last) = history.last() {
            self.last = *last;
        }
        self.next_step = history.len() as u64;
        Ok(())
    }

    /// The next step [`Self::step`] computes.
    pub fn next_step(&self) -> u64 {
        self.next_step
    }

    /// Steps `steps` times, handing each step's outputs to `observe`.
    pub fn run(
        &mut self,
        steps: u64,
        mut observe: impl FnMut(&StepOutputs),
    ) -> Result<(), NodeError> {
        for _ in 0..steps {
            let out = self.step()?;
            observe(out);
        }
        Ok(())
    }

    /// The state hash over every step so far.
    pub fn state_hash(&self) -> String {
        self.hash.hex()
    }
}
