//! One node of a run as an FMU sees it: real inputs and outputs by value
//! reference, stepped once per communication step, with the lockstep data
//! flow of docs/protocol.md (Jacobi: the inputs set before the step that
//! ends at t_k are the upstream outputs of t_{k-1}), so that a Jacobi
//! master with the four FMUs reproduces `unrep run --inproc` bit for bit.
//!
//! Variables: first the node's outputs, the fields of its message as
//! msgs names them (`x_north_ft`, ...; a Command's `phase` is 0 for the
//! approach, 1 for station keeping), then its inputs, the fields of the
//! upstream messages it reads ([`unrep_msgs::flow::upstream_in`]), prefixed
//! with the upstream node's name (the plant reads `controller`'s Command:
//! `controller.rudder_cmd_deg`; a disturbance of a run whose supply ship is
//! steered reads `supply.plant.x_north_ft` too).

use unrep_msgs::flow::{kind_of, period_of, ship_of_node, upstream_in, Msg};
use unrep_msgs::{
    Command, Measurement, Node, NodeError, ResolvedScenario, ShipState, Snapshot, StepOutputs,
};
use unrep_plant::PlantInput;
use unrep_sim::ships::*;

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
    /// An input's upstream: its place in [`upstream_in`]'s order (0 for an output).
    pub up: usize,
    pub field: &'static str,
    /// The start value (inputs: the run's initial messages).
    pub start: f64,
}

/// The node kinds an FMU can be (the compute nodes).
pub const NODES: [&str; 4] = unrep_msgs::NODE_NAMES;

/// The fields of a message, in the contract's order.
pub fn fields_of(m: &Msg) -> Vec<(&'static str, f64)> {
    let mut v = vec![];
    m.fields().for_each_f64(&mut |n, x| v.push((n, x)));
    v
}

/// The message of kind `kind` of a ship whose every message is the default:
/// the fields a message of that kind has.
pub fn probe(kind: &str) -> Option<Msg> {
    Msg::of(kind, &StepOutputs::default())
}

/// The message node `node` of `s` makes (or reads, as an upstream) before
/// step 0: its ship's initial message of its kind.
fn initial_of(node: &str, s: &ResolvedScenario) -> Msg {
    let i = ship_of_node(s, node).expect("a node of the run");
    Msg::of(kind_of(node), &member_initial(s, i)).expect("a compute node")
}

/// The variables of `node`'s FMU for scenario `s`: outputs, then inputs.
pub fn variables(node: &'static str, s: &ResolvedScenario) -> Vec<Variable> {
    let mut v: Vec<Variable> = fields_of(&initial_of(node, s))
        .into_iter()
        .map(|(field, start)| Variable {
            name: field.to_string(),
            causality: Causality::Output,
            node,
            up: 0,
            field,
            start,
        })
        .collect();
    for (j, up) in upstream_in(s, node).into_iter().enumerate() {
        for (field, start) in fields_of(&initial_of(up, s)) {
            v.push(Variable {
                name: format!("{up}.{field}"),
                causality: Causality::Input,
                node: up,
                up: j,
                field,
                start,
            });
        }
    }
    v
}

/// Sets `field` of `m` to `x`.
pub fn set_field(m: &mut Msg, field: &str, x: f64) {
    let mut json: serde_json::Value =
        serde_json::from_slice(&m.encode()).expect("a message is JSON");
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
    if let Some(Ok(n)) = Msg::decode(m.kind(), &bytes) {
        *m = n;
    }
}

/// Sets the time of `m`.
pub fn set_time(m: &mut Msg, t: unrep_msgs::SimTime) {
    match m {
        Msg::Plant(p) => p.time = t,
        Msg::Disturbance(d) => d.time = t,
        Msg::Sensor(s) => s.time = t,
        Msg::Controller(c) => c.time = t,
    }
}

/// The node inside an FMU (one per instance, built once: the size of the
/// variants does not matter), with its input as it last made it.
#[allow(clippy::large_enum_variant)]
pub enum AnyNode {
    Plant(ShipPlant, PlantInput),
    Disturbance(ShipDisturbance, Vec<ShipState>),
    Sensor(ShipSensor, (ShipState, ShipState)),
    Controller(Box<ShipController>, Measurement),
}

impl std::fmt::Debug for AnyNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AnyNode::Plant(..) => "plant",
            AnyNode::Disturbance(..) => "disturbance",
            AnyNode::Sensor(..) => "sensor",
            AnyNode::Controller(..) => "controller",
        })
    }
}

impl AnyNode {
    pub fn new(node: &str, s: &ResolvedScenario) -> Result<AnyNode, String> {
        let i = ship_of_node(s, node).ok_or_else(|| {
            format!(
                "no node `{node}` in the run (its nodes: {})",
                unrep_msgs::flow::node_names(s).join(", ")
            )
        })?;
        let e = |e: NodeError| e.to_string();
        Ok(match kind_of(node) {
            "plant" => AnyNode::Plant(ShipPlant::new(s, i).map_err(e)?, PlantInput::default()),
            "disturbance" => AnyNode::Disturbance(ShipDisturbance::new(s, i).map_err(e)?, vec![]),
            "sensor" => AnyNode::Sensor(ShipSensor::new(s, i).map_err(e)?, Default::default()),
            _ => AnyNode::Controller(
                Box::new(ShipController::new(s, i).map_err(e)?),
                Measurement::default(),
            ),
        })
    }

    /// Steps the node at `t` with its upstreams' messages `msgs`: its output.
    pub fn step(&mut self, t: unrep_msgs::SimTime, msgs: &[Msg]) -> Result<Msg, NodeError> {
        Ok(match self {
            AnyNode::Plant(n, i) => {
                n.input(msgs, i);
                Msg::Plant(n.step(t, i)?)
            }
            AnyNode::Disturbance(n, i) => {
                n.input(msgs, i);
                Msg::Disturbance(n.step(t, i)?)
            }
            AnyNode::Sensor(n, i) => {
                n.input(msgs, i);
                Msg::Sensor(n.step(t, i)?)
            }
            AnyNode::Controller(n, i) => {
                n.input(msgs, i);
                let c: Command = n.step(t, i)?;
                Msg::Controller(c)
            }
        })
    }

    pub fn save(&self) -> serde_json::Value {
        match self {
            AnyNode::Plant(n, _) => n.save(),
            AnyNode::Disturbance(n, _) => n.save(),
            AnyNode::Sensor(n, _) => n.save(),
            AnyNode::Controller(n, _) => n.save(),
        }
    }

    pub fn restore(&mut self, v: &serde_json::Value) -> Result<(), String> {
        match self {
            AnyNode::Plant(n, _) => n.restore(v),
            AnyNode::Disturbance(n, _) => n.restore(v),
            AnyNode::Sensor(n, _) => n.restore(v),
            AnyNode::Controller(n, _) => n.restore(v),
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
    /// Its upstreams ([`upstream_in`]) and their periods.
    ups: Vec<(&'static str, u64)>,
    /// Upstream messages as the inputs set them, in [`upstream_in`] order.
    pub inputs: Vec<Msg>,
    /// This node's output (before step 0: its initial message).
    pub output: Msg,
    pub scenario: ResolvedScenario,
    /// The next base step to compute.
    pub next_step: u64,
    pub period: u64,
}

/// The messages as an FMU state keeps them.
#[derive(serde::Serialize, serde::Deserialize)]
struct Held {
    kind: String,
    json: serde_json::Value,
}

fn held(m: &Msg) -> Held {
    Held {
        kind: m.kind().to_string(),
        json: serde_json::from_slice(&m.encode()).expect("JSON"),
    }
}

fn unheld(h: &Held) -> Result<Msg, String> {
    let bytes = serde_json::to_vec(&h.json).map_err(|e| e.to_string())?;
    Msg::decode(&h.kind, &bytes)
        .ok_or_else(|| format!("no node kind `{}`", h.kind))?
        .map_err(|e| e.to_string())
}

/// What [`Core::state`] saves: everything that changes as the FMU runs.
pub fn state_of(c: &Core) -> serde_json::Value {
    serde_json::json!({
        "node": c.inner.save(),
        "inputs": c.inputs.iter().map(held).collect::<Vec<_>>(),
        "output": held(&c.output),
        "next_step": c.next_step,
    })
}

impl Core {
    pub fn new(node: &str, s: ResolvedScenario) -> Result<Core, String> {
        let inner = AnyNode::new(node, &s)?;
        let node = unrep_msgs::flow::intern(node);
        let ups: Vec<(&'static str, u64)> = upstream_in(&s, node)
            .into_iter()
            .map(|u| (u, period_of(&s, u)))
            .collect();
        Ok(Core {
            node,
            vars: variables(node, &s),
            inputs: ups.iter().map(|(u, _)| initial_of(u, &s)).collect(),
            output: initial_of(node, &s),
            ups,
            inner,
            period: period_of(&s, node),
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
            Causality::Output => &self.output,
            Causality::Input => self.inputs.get(v.up)?,
        };
        fields_of(src)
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
        let (up, field) = (v.up, v.field);
        set_field(&mut self.inputs[up], field, x);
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
            for (m, (_, p)) in self.inputs.iter_mut().zip(&self.ups) {
                set_time(m, clock.at(unrep_msgs::flow::current_step(k - 1, *p)));
            }
        }
        self.output = self.inner.step(t, &self.inputs)?;
        self.next_step = k + self.period;
        Ok(())
    }

    /// Everything that changes, as JSON (FMU state).
    pub fn state(&self) -> serde_json::Value {
        state_of(self)
    }

    pub fn restore(&mut self, v: &serde_json::Value) -> Result<(), String> {
        self.inner.restore(&v["node"])?;
        let inputs: Vec<Held> =
            serde_json::from_value(v["inputs"].clone()).map_err(|e| e.to_string())?;
        self.inputs = inputs.iter().map(unheld).collect::<Result<_, _>>()?;
        let output: Held =
            serde_json::from_value(v["output"].clone()).map_err(|e| e.to_string())?;
        self.output = unheld(&output)?;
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

    /// A core per node stepped by a Jacobi master gives the in-process
    /// run's messages bit for bit.
    #[test]
    fn cores_under_a_jacobi_master_are_the_inproc_run() {
        let s = scenario();
        let nodes = unrep_msgs::flow::node_names(&s);
        let mut cores: Vec<Core> = nodes
            .iter()
            .map(|n| Core::new(n, s.clone()).unwrap())
            .collect();
        let mut r = unrep_sim::InProcess::new(&s).unwrap();
        for k in 0..=s.steps() {
            for c in cores.iter_mut() {
                c.advance().unwrap();
            }
            let want = r.step().unwrap().to_vec();
            // Transfer: every output to every input that reads it.
            let outs: Vec<(&'static str, Msg)> = cores.iter().map(|c| (c.node, c.output)).collect();
            for c in cores.iter_mut() {
                for vr in 0..c.vars.len() {
                    let v = &c.vars[vr];
                    if v.causality != Causality::Input {
                        continue;
                    }
                    let (_, m) = outs.iter().find(|(n, _)| *n == v.node).unwrap();
                    let x = fields_of(m)
                        .into_iter()
                        .find(|(f, _)| *f == v.field)
                        .unwrap()
                        .1;
                    c.set(vr, x).unwrap();
                }
            }
            for c in &cores {
                let i = ship_of_node(&s, c.node).unwrap();
                let w = Msg::of(kind_of(c.node), &want[i]).unwrap();
                assert_eq!(c.output, w, "{} at step {k}", c.node);
            }
        }
    }
}
