//! The lockstep data flow of docs/protocol.md, shared by every runner (in
//! process, over zenoh, replay): who reads whom, at which steps a node runs,
//! and the one type a node output travels as.
//!
//! Coupling is Jacobi: at step k every node reads its upstream nodes' latest
//! outputs from step k-1 or earlier. A node whose period is p steps runs at
//! steps 0, p, 2p, ...; in between its last output is held.

use crate::{Command, Disturbance, Measurement, ResolvedScenario, ShipState, SimTime, StepOutputs};

/// The nodes whose outputs a node of the two-ship run reads.
pub fn upstream(node: &str) -> &'static [&'static str] {
    match node {
        "plant" => &["controller", "disturbance"],
        "disturbance" | "sensor" => &["plant"],
        "controller" => &["sensor"],
        _ => &[],
    }
}

/// The step of the output of a producer with period `p` that is current at
/// step `k`: the last multiple of `p` not after `k`.
pub fn current_step(k: u64, p: u64) -> u64 {
    k / p * p
}

/// The period of a node in a scenario [base steps]; 1 for anything else.
/// A group's node (`<ship>.<kind>`) has the period of its kind.
pub fn period_of(s: &ResolvedScenario, node: &str) -> u64 {
    let p = &s.scenario.periods;
    (match kind_of(node) {
        "plant" => p.plant,
        "disturbance" => p.disturbance,
        "sensor" => p.sensor,
        "controller" => p.controller,
        _ => 1,
    }) as u64
}

/// How many outputs the compute nodes make over steps 0..=`last`.
pub fn outputs_upto(s: &ResolvedScenario, last: u64) -> u64 {
    node_names(s)
        .iter()
        .map(|n| last / period_of(s, n) + 1)
        .sum()
}

// ------------------------------------------------------------ a group's node set

/// `name` as a `&'static str`, the same one for every call with equal text:
/// the node names of a group, which the runners and errors pass around as
/// [`crate::NODE_NAMES`]' are passed. Memory is bounded by the distinct
/// names a process meets (a few per ship).
pub fn intern(name: &str) -> &'static str {
    use std::collections::HashSet;
    use std::sync::{Mutex, OnceLock};
    static NAMES: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
    let mut set = NAMES
        .get_or_init(Default::default)
        .lock()
        .expect("the name table");
    if let Some(n) = set.get(name) {
        return n;
    }
    let n: &'static str = Box::leak(name.to_string().into_boxed_str());
    set.insert(n);
    n
}

/// The node of kind `kind` (plant, disturbance, sensor, controller) of
/// ship `ship` of a group: `<ship>.<kind>` (docs/group.md, "Over zenoh").
pub fn group_node(ship: &str, kind: &str) -> &'static str {
    intern(&format!("{ship}.{kind}"))
}

/// The kind of a node: `plant` for `plant` and for a group's `oiler.plant`.
pub fn kind_of(node: &str) -> &str {
    node.rsplit_once('.').map_or(node, |(_, k)| k)
}

/// The ship of a group's node (`oiler` for `oiler.plant`); None for the
/// two-ship run's nodes.
pub fn ship_of(node: &str) -> Option<&str> {
    node.rsplit_once('.').map(|(s, _)| s)
}

/// The compute nodes of a run, in hash and data-flow order: the four of
/// the two-ship run, or for a group every ship's four, ship by ship.
pub fn node_names(s: &ResolvedScenario) -> Vec<&'static str> {
    if !s.is_group() {
        return crate::NODE_NAMES.to_vec();
    }
    s.ships
        .iter()
        .flat_map(|ship| crate::NODE_NAMES.map(|k| group_node(ship.name(), k)))
        .collect()
}

/// The nodes whose outputs `node` reads in a run of `s`, in the order its
/// input is made of. In a group (docs/group.md): a plant reads its ship's
/// controller and disturbance; a disturbance every ship's plant (its own
/// and, for the interaction, the others'), in the group's order; a sensor
/// its ship's plant and the control ship's; a controller its ship's sensor.
pub fn upstream_in(s: &ResolvedScenario, node: &str) -> Vec<&'static str> {
    let Some(ship) = ship_of(node).filter(|_| s.is_group()) else {
        return upstream(node).to_vec();
    };
    let own = |k: &str| group_node(ship, k);
    match kind_of(node) {
        "plant" => vec![own("controller"), own("disturbance")],
        "disturbance" => s
            .ships
            .iter()
            .map(|x| group_node(x.name(), "plant"))
            .collect(),
        "sensor" => {
            let control = group_node(s.ships[s.control_index()].name(), "plant");
            let mut v = vec![own("plant")];
            if control != v[0] {
                v.push(control);
            }
            v
        }
        "controller" => vec![own("sensor")],
        _ => vec![],
    }
}

/// The key patterns (under `out/`) a node subscribes to before it knows
/// its run's scenario: its upstreams' names, or for a group's node the
/// pattern that covers every ship its kind may read (zenoh's `$*` matches
/// within a chunk: `$*.plant` is every ship's plant).
pub fn subscriptions(node: &str) -> Vec<String> {
    let Some(ship) = ship_of(node) else {
        return upstream(node).iter().map(|u| u.to_string()).collect();
    };
    match kind_of(node) {
        "plant" => vec![format!("{ship}.controller"), format!("{ship}.disturbance")],
        "disturbance" | "sensor" => vec!["$*.plant".to_string()],
        "controller" => vec![format!("{ship}.sensor")],
        _ => vec![],
    }
}

/// A node output as it travels: decoded from JSON by the node it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Msg {
    Plant(ShipState),
    Disturbance(Disturbance),
    Sensor(Measurement),
    Controller(Command),
}

impl Msg {
    /// Decodes the payload of `node`'s output; `None` for an unknown node.
    pub fn decode(node: &str, bytes: &[u8]) -> Option<Result<Msg, serde_json::Error>> {
        Some(match kind_of(node) {
            "plant" => serde_json::from_slice(bytes).map(Msg::Plant),
            "disturbance" => serde_json::from_slice(bytes).map(Msg::Disturbance),
            "sensor" => serde_json::from_slice(bytes).map(Msg::Sensor),
            "controller" => serde_json::from_slice(bytes).map(Msg::Controller),
            _ => return None,
        })
    }
    /// `node`'s message in `out`.
    pub fn of(node: &str, out: &StepOutputs) -> Option<Msg> {
        Some(match kind_of(node) {
            "plant" => Msg::Plant(out.plant),
            "disturbance" => Msg::Disturbance(out.disturbance),
            "sensor" => Msg::Sensor(out.sensor),
            "controller" => Msg::Controller(out.controller),
            _ => return None,
        })
    }
    pub fn time(&self) -> SimTime {
        self.fields().time()
    }
    /// The JSON it travels as (what [`Msg::decode`] reads back, bit for bit).
    pub fn encode(&self) -> Vec<u8> {
        match self {
            Msg::Plant(m) => serde_json::to_vec(m),
            Msg::Disturbance(m) => serde_json::to_vec(m),
            Msg::Sensor(m) => serde_json::to_vec(m),
            Msg::Controller(m) => serde_json::to_vec(m),
        }
        .expect("node messages serialise")
    }
    /// The message behind its [`crate::Fields`] view.
    pub fn fields(&self) -> &dyn crate::Fields {
        match self {
            Msg::Plant(m) => m,
            Msg::Disturbance(m) => m,
            Msg::Sensor(m) => m,
            Msg::Controller(m) => m,
        }
    }
    /// Writes this message into its field of `out`.
    pub fn place(&self, out: &mut StepOutputs) {
        match *self {
            Msg::Plant(m) => out.plant = m,
            Msg::Disturbance(m) => out.disturbance = m,
            Msg::Sensor(m) => out.sensor = m,
            Msg::Controller(m) => out.controller = m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_output_is_the_last_multiple_of_the_period() {
        assert_eq!(current_step(0, 4), 0);
        assert_eq!(current_step(3, 4), 0);
        assert_eq!(current_step(4, 4), 4);
        assert_eq!(current_step(9, 4), 8);
        assert_eq!(current_step(9, 1), 9);
    }

    #[test]
    fn every_node_reads_only_nodes_that_exist() {
        for n in crate::NODE_NAMES {
            for u in upstream(n) {
                assert!(crate::NODE_NAMES.contains(u), "{n} reads {u}");
            }
        }
        assert!(upstream("recorder").is_empty());
    }
}
