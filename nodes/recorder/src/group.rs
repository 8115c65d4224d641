//! The log of a replenishment group (docs/group.md): every ship's node
//! outputs on channels named per ship (`/<ship>/plant/state`, ...), and
//! every ship's `foxglove.LocationFix` (`/<ship>/fix`), so the map shows
//! every hull. The metadata record is a run log's (`unrep.run`).

use crate::{location_fix_json, Topic, FLUSH_EVERY_NS, LOCATION_FIX_SCHEMA};
use mcap::{records::MessageHeader, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use unrep_msgs::{StepOutputs, NODE_NAMES};

/// The channel of `node`'s output of ship `ship` (`/<ship>/plant/state`).
pub fn topic(ship: &str, node: &str) -> String {
    let t = Topic::for_node(node).expect("a compute node");
    format!("/{ship}{}", t.name())
}

/// The map fix channel of ship `ship`.
pub fn fix_topic(ship: &str) -> String {
    format!("/{ship}/fix")
}

/// An open group log.
pub struct GroupLog {
    w: Writer<BufWriter<File>>,
    /// Per ship: its four node channels, then its fix channel.
    channels: Vec<[u16; 5]>,
    ships: Vec<String>,
    geo: unrep_msgs::geo::Geo,
    next_flush_ns: u64,
    messages: u64,
}

impl GroupLog {
    /// Creates `path` for the ships `ships` (in the group's order).
    pub fn create(
        path: &Path,
        ships: &[String],
        geo: unrep_msgs::geo::Geo,
        metadata: BTreeMap<String, String>,
    ) -> anyhow::Result<GroupLog> {
        let mut w = crate::open_writer(path, metadata)?;
        let mut schemas = BTreeMap::new();
        for node in NODE_NAMES {
            let (name, schema) = Topic::for_node(node).expect("compute node").schema();
            schemas.insert(node, w.add_schema(name, "jsonschema", schema.as_bytes())?);
        }
        let fix = w.add_schema(
            "foxglove.LocationFix",
            "jsonschema",
            LOCATION_FIX_SCHEMA.as_bytes(),
        )?;
        let mut channels = vec![];
        for ship in ships {
            let mut ids = [0u16; 5];
            for (i, node) in NODE_NAMES.iter().enumerate() {
                ids[i] =
                    w.add_channel(schemas[node], &topic(ship, node), "json", &BTreeMap::new())?;
            }
            ids[4] = w.add_channel(fix, &fix_topic(ship), "json", &BTreeMap::new())?;
            channels.push(ids);
        }
        Ok(GroupLog {
            w,
            channels,
            ships: ships.to_vec(),
            geo,
            next_flush_ns: FLUSH_EVERY_NS,
            messages: 0,
        })
    }

    fn put(&mut self, channel_id: u16, step: u64, t: u64, json: &[u8]) -> anyhow::Result<()> {
        self.w.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence: step as u32,
                log_time: t,
                publish_time: t,
            },
            json,
        )?;
        self.messages += 1;
        Ok(())
    }

    /// Writes step `step` of every ship (`out` in the group's order).
    pub fn write_step(&mut self, step: u64, out: &[StepOutputs]) -> anyhow::Result<()> {
        for (i, o) in out.iter().enumerate() {
            let ids = self.channels[i];
            let t = o.plant.time.t_ns.max(0) as u64;
            for (j, node) in NODE_NAMES.iter().enumerate() {
                let json = unrep_msgs::flow::Msg::of(node, o)
                    .expect("compute node")
                    .encode();
                self.put(ids[j], step, t, &json)?;
            }
            let p = &o.plant;
            let fix = location_fix_json(
                &self.geo,
                t as i64,
                &self.ships[i],
                p.x_north_ft,
                p.y_east_ft,
                p.heading_rad,
            );
            self.put(ids[4], step, t, &fix)?;
            if t >= self.next_flush_ns {
                self.w.flush()?;
                self.next_flush_ns = (t / FLUSH_EVERY_NS + 1) * FLUSH_EVERY_NS;
            }
        }
        Ok(())
    }

    /// Writes the summary and footer; returns the messages written.
    pub fn finish(mut self) -> anyhow::Result<u64> {
        self.w.finish()?;
        Ok(self.messages)
    }
}
