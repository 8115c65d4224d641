//! The channels of a run's log (docs/protocol.md, "Channel schema"):
//! every ship's things under its key, bare for the empty key of the
//! two-ship form's receiving ship, so that a two-ship log has the channels
//! it always had and a group's the channels it always had.
//!
//! | channel | what |
//! |---|---|
//! | `/<key>/plant/state`, `/<key>/disturbance/forces`, `/<key>/sensor/measurement`, `/<key>/controller/command` | node `<key>.<kind>`'s outputs |
//! | `/<key>/snapshot/<kind>` | its snapshots |
//! | `/<name>/fix` | ship `<name>`'s `foxglove.LocationFix` |
//! | `/<key>/station` | a receiver's or lifeguard's station and band |
//! | `/<key>/nmea/out`, `in`, `events` | the NMEA bridge that speaks for the ship |
//! | `/tf`, `/scene/ships`, `/scene/separation` | the 3D scene, every hull |
//! | `/lockstep/control` | the run's control events |

use unrep_msgs::flow::{intern, key_of, kind_of, node_name};
use unrep_msgs::{Command, Disturbance, Measurement, ResolvedScenario, ShipState};

/// The channel schema's version, in every log's metadata (`channel_schema`).
/// 1: the channels of before every run was a list of ships (no such key in
/// the metadata); 2: the supply ship of a two-ship run may have nodes of its
/// own (`/supply/plant/state`, ...), and each receiver its own `/station`.
/// Version 1's channels are version 2's, read the same.
pub const CHANNEL_SCHEMA: u32 = 2;

/// A channel of a run log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// A node's outputs (`/<key>/plant/state`, ...; `/plant/state` for the
    /// empty key).
    Node(&'static str),
    /// A node's state snapshots (`unrep.NodeSnapshot`), every `[checkpoint]
    /// every_s`, at the end and when the run is stopped.
    Snapshot(&'static str),
    /// A ship's map fix, by its name (`/<name>/fix`).
    Fix(&'static str),
    /// A receiver's or lifeguard's station and band (`unrep.Station`), by its key.
    Station(&'static str),
    /// The run's control events.
    Control,
    /// Every ship's `foxglove.FrameTransform`, 10 Hz.
    Transforms,
    /// Hull outlines and the station markers (`foxglove.SceneUpdate`).
    SceneShips,
    /// The separation lines (`foxglove.SceneUpdate`).
    SceneSeparation,
    /// The NMEA bridge of the ship with this key: sentences to devices,
    /// from devices, and its events (`unrep.NmeaRecord`).
    NmeaOut(&'static str),
    NmeaIn(&'static str),
    NmeaEvents(&'static str),
}

/// The channel of a node kind's outputs, after the ship's key.
fn kind_channel(kind: &str) -> &'static str {
    match kind {
        "plant" => "/plant/state",
        "disturbance" => "/disturbance/forces",
        "sensor" => "/sensor/measurement",
        "controller" => "/controller/command",
        _ => "/other",
    }
}

/// `/<key><rest>`, or `<rest>` for the empty key.
fn under(key: &str, rest: &str) -> &'static str {
    if key.is_empty() {
        intern(rest)
    } else {
        intern(&format!("/{key}{rest}"))
    }
}

impl Topic {
    /// MCAP topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Node(n) => under(key_of(n), kind_channel(kind_of(n))),
            Topic::Snapshot(n) => under(key_of(n), &format!("/snapshot/{}", kind_of(n))),
            Topic::Fix(ship) => intern(&format!("/{ship}/fix")),
            Topic::Station(key) => under(key, "/station"),
            Topic::Control => "/lockstep/control",
            Topic::Transforms => "/tf",
            Topic::SceneShips => "/scene/ships",
            Topic::SceneSeparation => "/scene/separation",
            Topic::NmeaOut(key) => under(key, "/nmea/out"),
            Topic::NmeaIn(key) => under(key, "/nmea/in"),
            Topic::NmeaEvents(key) => under(key, "/nmea/events"),
        }
    }

    /// The channel named `name` (the inverse of [`Topic::name`]), if it is
    /// one a run's log has.
    pub fn parse(name: &str) -> Option<Topic> {
        let fixed = [
            Topic::Control,
            Topic::Transforms,
            Topic::SceneShips,
            Topic::SceneSeparation,
        ];
        if let Some(t) = fixed.into_iter().find(|t| t.name() == name) {
            return Some(t);
        }
        let rest = name.strip_prefix('/')?;
        // `/<key>/...` or `/...` (the empty key).
        let (key, tail) = match rest.split_once('/') {
            Some((k, t))
                if !matches!(
                    k,
                    "plant"
                        | "disturbance"
                        | "sensor"
                        | "controller"
                        | "snapshot"
                        | "nmea"
                        | "station"
                ) =>
            {
                (k, format!("/{t}"))
            }
            _ => ("", name.to_string()),
        };
        let node = |kind: &str| Topic::Node(node_name(key, kind));
        let t = match tail.as_str() {
            "/plant/state" => node("plant"),
            "/disturbance/forces" => node("disturbance"),
            "/sensor/measurement" => node("sensor"),
            "/controller/command" => node("controller"),
            "/fix" if !key.is_empty() => Topic::Fix(intern(key)),
            "/station" => Topic::Station(intern(key)),
            "/nmea/out" => Topic::NmeaOut(intern(key)),
            "/nmea/in" => Topic::NmeaIn(intern(key)),
            "/nmea/events" => Topic::NmeaEvents(intern(key)),
            t => {
                let kind = t.strip_prefix("/snapshot/")?;
                unrep_msgs::NODE_NAMES.contains(&kind).then_some(())?;
                Topic::Snapshot(node_name(key, kind))
            }
        };
        (t.name() == name).then_some(t)
    }

    /// The channels of a log of `s`: the control events, per ship with
    /// nodes its four node channels and their snapshots, per ship its map
    /// fix and (receivers and lifeguard) its station, the 3D scene, and the
    /// NMEA bridges' traffic.
    pub fn of_run(s: &ResolvedScenario) -> Vec<Topic> {
        let mut v = vec![Topic::Control];
        let control = s.control_index();
        for (i, ship) in s.ships.iter().enumerate() {
            let key = intern(&ship.key);
            if ship.has_nodes() {
                let nodes = unrep_msgs::NODE_NAMES.map(|k| node_name(key, k));
                v.extend(nodes.map(Topic::Node));
                v.extend(nodes.map(Topic::Snapshot));
            }
            v.push(Topic::Fix(intern(ship.name())));
            if i != control {
                v.push(Topic::Station(key));
            }
        }
        v.extend([Topic::Transforms, Topic::SceneShips, Topic::SceneSeparation]);
        for key in nmea_keys(s) {
            v.extend([
                Topic::NmeaOut(key),
                Topic::NmeaIn(key),
                Topic::NmeaEvents(key),
            ]);
        }
        v
    }

    /// The channel `node`'s outputs go on, if it is a compute node.
    pub fn output_of(node: &str) -> Option<Topic> {
        unrep_msgs::NODE_NAMES
            .contains(&kind_of(node))
            .then(|| Topic::Node(intern(node)))
    }

    /// The snapshot channel of a compute node.
    pub fn snapshot_of(node: &str) -> Option<Topic> {
        unrep_msgs::NODE_NAMES
            .contains(&kind_of(node))
            .then(|| Topic::Snapshot(intern(node)))
    }

    /// The node whose output this topic carries, if any.
    pub fn node(self) -> Option<&'static str> {
        match self {
            Topic::Node(n) => Some(n),
            _ => None,
        }
    }

    /// Schema name and JSON schema of the topic's messages.
    pub fn schema(self) -> (&'static str, String) {
        fn of<T: schemars::JsonSchema>() -> String {
            serde_json::to_string(&schemars::schema_for!(T)).expect("schema serialises")
        }
        match self {
            Topic::Node(n) => match kind_of(n) {
                "plant" => ("unrep.ShipState", of::<ShipState>()),
                "disturbance" => ("unrep.Disturbance", of::<Disturbance>()),
                "sensor" => ("unrep.Measurement", of::<Measurement>()),
                "controller" => ("unrep.Command", of::<Command>()),
                _ => ("unrep.Other", "{}".to_string()),
            },
            Topic::Fix(_) => (
                "foxglove.LocationFix",
                crate::LOCATION_FIX_SCHEMA.to_string(),
            ),
            Topic::Control => ("unrep.Control", crate::CONTROL_SCHEMA.to_string()),
            Topic::Transforms => (
                "foxglove.FrameTransform",
                crate::scene::FRAME_TRANSFORM_SCHEMA.to_string(),
            ),
            Topic::Station(_) => ("unrep.Station", crate::scene::STATION_SCHEMA.to_string()),
            Topic::SceneShips | Topic::SceneSeparation => (
                "foxglove.SceneUpdate",
                crate::scene::SCENE_UPDATE_SCHEMA.to_string(),
            ),
            Topic::NmeaOut(_) | Topic::NmeaIn(_) | Topic::NmeaEvents(_) => {
                ("unrep.NmeaRecord", of::<crate::NmeaRecord>())
            }
            Topic::Snapshot(_) => (
                "unrep.NodeSnapshot",
                of::<unrep_msgs::control::NodeSnapshot>(),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_channel_name_reads_back_as_its_topic() {
        for t in [
            Topic::Node("plant"),
            Topic::Node("oiler.sensor"),
            Topic::Snapshot("controller"),
            Topic::Snapshot("port.plant"),
            Topic::Fix("supply"),
            Topic::Fix("receiver"),
            Topic::Station(""),
            Topic::Station("starboard"),
            Topic::NmeaOut(""),
            Topic::NmeaEvents("port"),
            Topic::Control,
            Topic::Transforms,
            Topic::SceneShips,
            Topic::SceneSeparation,
        ] {
            assert_eq!(Topic::parse(t.name()), Some(t), "{}", t.name());
        }
        assert_eq!(Topic::Node("plant").name(), "/plant/state");
        assert_eq!(Topic::Node("oiler.plant").name(), "/oiler/plant/state");
        assert_eq!(Topic::Snapshot("plant").name(), "/snapshot/plant");
        assert_eq!(Topic::Station("").name(), "/station");
        assert_eq!(Topic::parse("/nonsense"), None);
        assert_eq!(Topic::parse("/oiler/snapshot/rudder"), None);
    }
}

/// The keys of the ships an NMEA bridge speaks for in a run of `s`
/// ([`ResolvedScenario::bridges`]).
pub fn nmea_keys(s: &ResolvedScenario) -> Vec<&'static str> {
    s.bridges()
        .into_iter()
        .map(|(i, _)| intern(&s.ships[i].key))
        .collect()
}
