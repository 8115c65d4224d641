//! The lockstep data flow of docs/protocol.md, shared by every runner (in
//! process, over zenoh, replay): who reads whom, at which steps a node runs,
//! and the one type a node output travels as.
//!
//! Coupling is Jacobi: at step k every node reads its upstream nodes' latest
//! outputs from step k-1 or earlier. A node whose period is p steps runs at
//! steps 0, p, 2p, ...; in between its last output is held.

use crate::{Command, Disturbance, Measurement, ResolvedScenario, ShipState, SimTime, StepOutputs};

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

// ------------------------------------------------------------ the ships' nodes

/// `name` as a `&'static str`, the same one for every call with equal text:
/// the node names of a run, which the runners and errors pass around as
/// [`crate::NODE_NAMES`]' are passed. Memory is bounded by the distinct
/// names a process meets (four per ship).
pub fn intern(name: &str) -> &'static str {
    use std::collections::HashSet;
    use std::sync::{Mutex, OnceLock};
    static NAMES: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
    if let Some(n) = crate::NODE_NAMES.iter().find(|n| **n == name) {
        return n;
    }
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

/// The node of kind `kind` (plant, disturbance, sensor, controller) of the
/// ship whose key is `key` (docs/protocol.md, "Channel schema"):
/// `<key>.<kind>`, or `<kind>` for the empty key (the receiving ship of
/// the two-ship form).
pub fn node_name(key: &str, kind: &str) -> &'static str {
    if key.is_empty() {
        intern(kind)
    } else {
        intern(&format!("{key}.{kind}"))
    }
}

/// The node of kind `kind` of ship `i` of `s`.
pub fn node_of(s: &ResolvedScenario, i: usize, kind: &str) -> &'static str {
    node_name(&s.ships[i].key, kind)
}

/// The kind of a node: `plant` for `plant` and for `oiler.plant`.
pub fn kind_of(node: &str) -> &str {
    node.rsplit_once('.').map_or(node, |(_, k)| k)
}

/// The key of the ship a node belongs to: `oiler` for `oiler.plant`, empty
/// for `plant`.
pub fn key_of(node: &str) -> &str {
    node.rsplit_once('.').map_or("", |(k, _)| k)
}

/// The ship of `s` that node `node` belongs to, if it is one of its nodes.
pub fn ship_of_node(s: &ResolvedScenario, node: &str) -> Option<usize> {
    let key = key_of(node);
    crate::NODE_NAMES.contains(&kind_of(node)).then_some(())?;
    s.ships.iter().position(|x| x.has_nodes() && x.key == key)
}

/// Ship `i`'s four nodes, in [`crate::NODE_NAMES`] order.
pub fn ship_nodes(s: &ResolvedScenario, i: usize) -> [&'static str; 4] {
    crate::NODE_NAMES.map(|k| node_of(s, i, k))
}

/// The compute nodes of a run, in hash and data-flow order: every ship's
/// four, ship by ship (a ship held on its track has none).
pub fn node_names(s: &ResolvedScenario) -> Vec<&'static str> {
    (0..s.ships.len())
        .filter(|&i| s.ships[i].has_nodes())
        .flat_map(|i| ship_nodes(s, i))
        .collect()
}

/// The nodes whose outputs `node` reads in a run of `s`, in the order its
/// input is made of (docs/protocol.md): a plant reads its ship's
/// controller and disturbance; a disturbance every ship's plant (its own
/// and, for the interaction, the others'), in the ships' order; a sensor
/// its ship's plant and the control ship's; a controller its ship's
/// sensor. A ship held on its track has no plant: who reads it computes
/// its track.
pub fn upstream_in(s: &ResolvedScenario, node: &str) -> Vec<&'static str> {
    let Some(i) = ship_of_node(s, node) else {
        return vec![];
    };
    let own = |k: &str| node_of(s, i, k);
    match kind_of(node) {
        "plant" => vec![own("controller"), own("disturbance")],
        "disturbance" => (0..s.ships.len())
            .filter(|&j| s.ships[j].has_nodes())
            .map(|j| node_of(s, j, "plant"))
            .collect(),
        "sensor" => {
            let c = s.control_index();
            let mut v = vec![own("plant")];
            if c != i && s.ships[c].has_nodes() {
                v.push(node_of(s, c, "plant"));
            }
            v
        }
        "controller" => vec![own("sensor")],
        _ => vec![],
    }
}

/// The NMEA bridge of ship `i` as a process: `<key>.nmea`, or `nmea` for
/// the empty key (the two-ship form's receiving ship, docs/hil.md).
pub fn bridge_node(s: &ResolvedScenario, i: usize) -> &'static str {
    node_name(&s.ships[i].key, "nmea")
}

/// Every bridge of a run as a process, with the ship it speaks for.
pub fn bridge_nodes(s: &ResolvedScenario) -> Vec<(&'static str, usize)> {
    s.bridges()
        .into_iter()
        .map(|(i, _)| (bridge_node(s, i), i))
        .collect()
}

/// The key patterns (under `out/`) a node subscribes to before it knows
/// its run's scenario: its own ship's upstreams by name, and for a
/// disturbance or sensor every ship's plant: `plant` and `$*.plant`
/// (zenoh's `$*` matches within a chunk; it does not match the bare name).
pub fn subscriptions(node: &str) -> Vec<String> {
    let own = |k: &str| node_name(key_of(node), k).to_string();
    match kind_of(node) {
        "plant" => vec![own("controller"), own("disturbance")],
        "disturbance" | "sensor" => vec!["plant".to_string(), "$*.plant".to_string()],
        "controller" => vec![own("sensor")],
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
    /// The kind of node that makes it (`plant`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Msg::Plant(_) => "plant",
            Msg::Disturbance(_) => "disturbance",
            Msg::Sensor(_) => "sensor",
            Msg::Controller(_) => "controller",
        }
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
    fn a_ship_s_nodes_are_named_by_its_key() {
        assert_eq!(node_name("", "plant"), "plant");
        assert_eq!(node_name("oiler", "plant"), "oiler.plant");
        assert_eq!(key_of("oiler.plant"), "oiler");
        assert_eq!(key_of("plant"), "");
        assert_eq!(kind_of("oiler.sensor"), "sensor");
        assert_eq!(subscriptions("disturbance"), ["plant", "$*.plant"]);
        assert_eq!(
            subscriptions("port.plant"),
            ["port.controller", "port.disturbance"]
        );
        assert_eq!(subscriptions("controller"), ["sensor"]);
    }
}
