//! The log of a replenishment group (docs/group.md): every ship's node
//! outputs on channels named per ship (`/<ship>/plant/state`, ...), and
//! every ship's `foxglove.LocationFix` (`/<ship>/fix`), so the map shows
//! every hull. The metadata record is a run log's (`unrep.run`).

use crate::{location_fix_json, McapLog, Topic};
use std::collections::BTreeMap;
use std::path::Path;
use unrep_msgs::flow::{group_node, Msg};
use unrep_msgs::{StepOutputs, NODE_NAMES};

/// The channel of `node`'s output of ship `ship` (`/<ship>/plant/state`).
pub fn topic(ship: &str, node: &str) -> String {
    Topic::Node(group_node(ship, node)).name().to_string()
}

/// The map fix channel of ship `ship`.
pub fn fix_topic(ship: &str) -> String {
    Topic::Fix(crate::intern(ship)).name().to_string()
}

/// An open group log of the in-process group: the ships' channels of
/// [`Topic::of_group`] (the zenoh recorder writes the same, with the
/// control events and snapshots beside them).
pub struct GroupLog {
    log: McapLog,
    ships: Vec<&'static str>,
    geo: unrep_msgs::geo::Geo,
}

impl GroupLog {
    /// Creates `path` for the ships `ships` (in the group's order).
    pub fn create(
        path: &Path,
        ships: &[String],
        geo: unrep_msgs::geo::Geo,
        metadata: BTreeMap<String, String>,
    ) -> anyhow::Result<GroupLog> {
        let ships: Vec<&'static str> = ships.iter().map(|s| crate::intern(s)).collect();
        // No control events or snapshots in process: only the ships' channels.
        let topics: Vec<Topic> = Topic::of_group(&ships)
            .into_iter()
            .filter(|t| matches!(t, Topic::Node(_) | Topic::Fix(_)))
            .collect();
        let log = McapLog::create_with(path, metadata, &topics)?;
        Ok(GroupLog { log, ships, geo })
    }

    /// Writes step `step` of every ship (`out` in the group's order).
    pub fn write_step(&mut self, step: u64, out: &[StepOutputs]) -> anyhow::Result<()> {
        for (o, ship) in out.iter().zip(&self.ships) {
            let t = o.plant.time.t_ns;
            for node in NODE_NAMES {
                let json = Msg::of(node, o).expect("compute node").encode();
                self.log
                    .write(Topic::Node(group_node(ship, node)), step, t, &json)?;
            }
            let fix = ship_fix(&self.geo, ship, &o.plant);
            self.log.write(Topic::Fix(ship), step, t, &fix)?;
        }
        Ok(())
    }

    /// Writes the summary and footer; returns the messages written.
    pub fn finish(self) -> anyhow::Result<u64> {
        self.log.finish()
    }
}

/// Ship `ship`'s map fix at its state `p`.
pub fn ship_fix(geo: &unrep_msgs::geo::Geo, ship: &str, p: &unrep_msgs::ShipState) -> Vec<u8> {
    location_fix_json(
        geo,
        p.time.t_ns,
        ship,
        p.x_north_ft,
        p.y_east_ft,
        p.heading_rad,
    )
}

/// The metadata entries of a group's log beyond a run log's: each ship's
/// hull file and its text, so the log says what ran.
pub fn ship_metadata(s: &unrep_msgs::ResolvedScenario) -> Vec<(String, String)> {
    s.ships
        .iter()
        .flat_map(|ship| {
            [
                (
                    format!("ship.{}.hull_file", ship.name()),
                    ship.hull_file.display().to_string(),
                ),
                (
                    format!("ship.{}.hull_text", ship.name()),
                    ship.hull_text.clone(),
                ),
            ]
        })
        .collect()
}
