//! One node of a run as an FMU sees it: real inputs and outputs by value
//! reference, stepped once per communication step, with the lockstep data
//! flow of docs/protocol.md (Jacobi: the inputs set before the step that
//! ends at t_k are the upstream outputs of t_{k-1}), so that a Jacobi
//! master with the four FMUs reproduces `unrep run --inproc` bit for bit.
//!
//! Variables: first the node's outputs, the fields of its message as
//! msgs names them (`x_north_ft`, ...; a Command's `phase` is 0 for the
//! approach, 1 for station keeping), then its inputs, the fields of the
//! upstream messages it reads, prefixed with the upstream node's name
//! (`command.rudder_cmd_deg` for the plant reads `controller`'s Command:
//! named `controller.rudder_cmd_deg`).

use unrep_msgs::flow::{upstream, Msg};
use unrep_msgs::{initial_messages, Node, NodeError, ResolvedScenario, Snapshot, StepOutputs};

/// Causality of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Output,
    Input,
}

/// One real variable of a node's FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub name: String,
    pub causality: Causality,
    /// The node whose message the field belongs to.
    pub node: &'static str,
    pub field: &'static str,
    /// The start value (inputs: the run's initial messages).
    pub start: f64,
}

/// The field names of a node's message, in the contract's order.
pub fn fields_of(node: &str, out: &StepOutputs) -> Vec<(&'static str, f64)> {
    let mut v = vec![];
    if let Some(m) = Msg::of(node, out) {
        m.fields().for_each_f64(&mut |n, x| v.push((n, x)));
    }
    v
}

/// The node names an FMU can be (the compute nodes).
pub const NODES: [&str; 4] = ["plant", "disturbance", "sensor", "controller"];

/// The variables of `node`'s FMU for scenario `s`: outputs, then inputs.
pub fn variables(node: &'static str, s: &ResolvedScenario) -> Vec<Variable> {
    let init = initial_messages(s);
    let mut v: Vec<Variable> = fields_of(node, &init)
        .into_iter()
        .map(|(field, start)| Variable {
            name: field.to_string(),
            causality: Causality::Output,
            node,
            field,
            start,
        })
        .collect();
    for &up in upstream(node) {
        for (field, start) in fields_of(up, &init) {
            v.push(Variable {
                name: format!("{up}.{field}"),
                causality: Causality::Input,
                node: up,
                field,
                start,
            });
        }
    }
    v
}

/// Sets `field` of `node`'s message in `out` to `x`.
pub fn set_field(out: &mut StepOutputs, node: &str, field: &str, x: f64) {
    let mut json = match node {
        "plant" => serde_json::to_value(out.plant),
        "disturbance" => serde_json::to_value(out.disturbance),
        "sensor" => serde_json::to_value(out.sensor),
        "controller" => serde_json::to_value(out.controller),
        _ => return,
    }
    .expect("plain data");
    json[field] = if field == "phase" {
        serde_json::json!(if x >= 0.5 {
            "station-keeping"
        } else {
            "approach"
        })
    } else {
        serde_json::json!(x)
    };
    let bytes = serde_json::to_vec(&json).expect("plain data");
    if let Some(Ok(m)) = Msg::decode(node, &bytes) {
        m.place(out);
    }
}

/// Sets the time of `node`'s message in `out`.
pub fn set_time(out: &mut StepOutputs, node: &str, t: unrep_msgs::SimTime) {
    match node {
        "plant" => out.plant.time = t,
        "disturbance" => out.disturbance.time = t,
        "sensor" => out.sensor.time = t,
        "controller" => out.controller.time = t,
        _ => {}
    }
}

/// The node inside an FMU (one per instance, built once: the size of the
/// variants does not matter).
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
pub enum AnyNode {
    Plant(unrep_plant::Plant),
    Disturbance(unrep_disturbance::DisturbanceNode),
    Sensor(unrep_sensor::Sensor),
    Controller(Box<unrep_controller::Controller>),
}

impl AnyNode {
    pub fn new(node: &str, s: &ResolvedScenario) -> Result<AnyNode, String> {
        Ok(match node {
            "plant" => AnyNode::Plant(unrep_plant::Plant::new(s)),
            "disturbance" => AnyNode::Disturbance(unrep_disturbance::DisturbanceNode::new(s)),
            "sensor" => AnyNode::Sensor(unrep_sensor::Sensor::new(s)),
            "controller" => AnyNode::Controller(Box::new(unrep_controller::Controller::new(s)?)),
            other => return Err(format!("no node `{other}` (known: {})", NODES.join(", "))),
        })
    }

    /// Steps the node at `t` with the upstream outputs `prev`; its output
    /// goes into `out`.
    pub fn step(
        &mut self,
        t: unrep_msgs::SimTime,
        prev: &StepOutputs,
        out: &mut StepOutputs,
    ) -> Result<(), NodeError> {
        use unrep_sim::runner::*;
        match self {
            AnyNode::Plant(n) => out.plant = n.step(t, &plant_input(prev))?,
            AnyNode::Disturbance(n) => out.disturbance = n.step(t, &disturbance_input(prev))?,
            AnyNode::Sensor(n) => out.sensor = n.step(t, &sensor_input(prev))?,
            AnyNode::Controller(n) => out.controller = n.step(t, &controller_input(prev))?,
        }
        Ok(())
    }

    pub fn save(&self) -> serde_json::Value {
        match self {
            AnyNode::Plant(n) => n.save(),
            AnyNode::Disturbance(n) => n.save(),
            AnyNode::Sensor(n) => n.save(),
            AnyNode::Controller(n) => n.save(),
        }
    }

    pub fn restore(&mut self, v: &serde_json::Value) -> Result<(), String> {
        match self {
            AnyNode::Plant(n) => n.restore(v),
            AnyNode::Disturbance(n) => n.restore(v),
            AnyNode::Sensor(n) => n.restore(v),
            AnyNode::Controller(n) => n.restore(v),
        }
        .map_err(|e| e.to_string())
    }
}

/// An FMU's node with its variables and the messages it holds.
#[derive(Debug)]
pub struct Core {
    pub node: &'static str,
    pub vars: Vec<Variable>,
    inner: AnyNode,
    /// Upstream messages as the inputs set them.
    pub inputs: StepOutputs,
    /// This node's output (before step 0: its initial message).
    pub outputs: StepOutputs,
    pub scenario: ResolvedScenario,
    /// The next base step to compute.
    pub next_step: u64,
    pub period: u64,
}

/// What [`Core::state`] saves: everything that changes as the FMU runs.
pub fn state_of(c: &Core) -> serde_json::Value {
    serde_json::json!({
        "node": c.inner.save(),
        "inputs": c.inputs,
        "outputs": c.outputs,
        "next_step": c.next_step,
    })
}

impl Core {
    pub fn new(node: &str, s: ResolvedScenario) -> Result<Core, String> {
        let node = NODES
            .iter()
            .copied()
            .find(|n| *n == node)
            .ok_or_else(|| format!("no node `{node}` (known: {})", NODES.join(", ")))?;
        let init = initial_messages(&s);
        Ok(Core {
            node,
            vars: variables(node, &s),
            inner: AnyNode::new(node, &s)?,
            inputs: init,
            outputs: init,
            period: unrep_msgs::flow::period_of(&s, node),
            next_step: 0,
            scenario: s,
        })
    }

    /// The communication step [s]: the node's period.
    pub fn step_s(&self) -> f64 {
        self.scenario.clock().dt_s() * self.period as f64
    }

    pub fn get(&self, vr: usize) -> Option<f64> {
        let v = self.vars.get(vr)?;
        let src = match v.causality {
            Causality::Output => &self.outputs,
            Causality::Input => &self.inputs,
        };
        fields_of(v.node, src)
            .into_iter()
            .find(|(f, _)| *f == v.field)
            .map(|(_, x)| x)
    }

    /// Sets an input (outputs cannot be set).
    pub fn set(&mut self, vr: usize, x: f64) -> Result<(), String> {
        let v = self
            .vars
            .get(vr)
            .ok_or_else(|| format!("no variable with value reference {vr}"))?;
        if v.causality != Causality::Input {
            return Err(format!("`{}` is an output", v.name));
        }
        let (node, field) = (v.node, v.field);
        set_field(&mut self.inputs, node, field, x);
        Ok(())
    }

    /// Computes the output of the next base step from the inputs as set.
    pub fn advance(&mut self) -> Result<(), NodeError> {
        let k = self.next_step;
        let clock = self.scenario.clock();
        let t = clock.at(k);
        // The inputs are the upstream outputs current at step k - 1 (an
        // upstream node of period p last ran at a multiple of p): the
        // values the master set, with those outputs' times.
        if k > 0 {
            for &up in upstream(self.node) {
                let at = clock.at(unrep_msgs::flow::current_step(
                    k - 1,
                    unrep_msgs::flow::period_of(&self.scenario, up),
                ));
                set_time(&mut self.inputs, up, at);
            }
        }
        let prev = self.inputs;
        self.inner.step(t, &prev, &mut self.outputs)?;
        self.next_step = k + self.period;
        Ok(())
    }

    /// Everything that changes, as JSON (FMU state).
    pub fn state(&self) -> serde_json::Value {
        state_of(self)
    }

    pub fn restore(&mut self, v: &serde_json::Value) -> Result<(), String> {
        self.inner.restore(&v["node"])?;
        self.inputs = serde_json::from_value(v["inputs"].clone()).map_err(|e| e.to_string())?;
        self.outputs = serde_json::from_value(v["outputs"].clone()).map_err(|e| e.to_string())?;
        self.next_step = v["next_step"].as_u64().ok_or("no next_step")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> ResolvedScenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-30s.toml");
        unrep_sim::load_scenario(&p, None, None).unwrap()
    }

    /// Four cores stepped by a Jacobi master give the in-process run's
    /// messages bit for bit.
    #[test]
    fn four_cores_under_a_jacobi_master_are_the_inproc_run() {
        let s = scenario();
        let mut cores: Vec<Core> = NODES
            .iter()
            .map(|n| Core::new(n, s.clone()).unwrap())
            .collect();
        let mut r = unrep_sim::InProcess::new(&s).unwrap();
        for k in 0..=s.steps() {
            for c in cores.iter_mut() {
                c.advance().unwrap();
            }
            let want = *r.step().unwrap();
            // Transfer: every output to every input that reads it.
            let outs: Vec<(usize, Vec<f64>)> = cores
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    (
                        i,
                        (0..c.vars.len())
                            .filter(|&v| c.vars[v].causality == Causality::Output)
                            .map(|v| c.get(v).unwrap())
                            .collect(),
                    )
                })
                .collect();
            for (i, vals) in &outs {
                let name = cores[*i].node;
                let fields: Vec<&'static str> = cores[*i]
                    .vars
                    .iter()
                    .filter(|v| v.causality == Causality::Output)
                    .map(|v| v.field)
                    .collect();
                for c in cores.iter_mut() {
                    for vr in 0..c.vars.len() {
                        let v = &c.vars[vr];
                        if v.causality == Causality::Input && v.node == name {
                            let j = fields.iter().position(|f| *f == v.field).unwrap();
                            c.set(vr, vals[j]).unwrap();
                        }
                    }
                }
            }
            let got = StepOutputs {
                plant: cores[0].outputs.plant,
                disturbance: cores[1].outputs.disturbance,
                sensor: cores[2].outputs.sensor,
                controller: cores[3].outputs.controller,
            };
            assert_eq!(got, want, "step {k}");
        }
    }
}
