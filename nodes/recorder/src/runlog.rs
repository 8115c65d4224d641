//! A run's log as it is written, the one writer of every run's channels
//! (in process and by the recorder process alike): every node's outputs,
//! every ship's map fix with its state, the 3D scene of every hull, and the
//! metadata that says what ran.

use crate::scene::Scene;
use crate::{location_fix_json, McapLog, Topic};
use std::collections::BTreeMap;
use std::path::Path;
use unrep_msgs::flow::{node_of, period_of, Msg};
use unrep_msgs::geometry::Track;
use unrep_msgs::{ResolvedScenario, ShipState, StepOutputs, NODE_NAMES};

/// What a log's metadata says of the process that wrote it.
#[derive(Debug, Clone, Default)]
pub struct Writer<'a> {
    /// The zenoh run id (none in process).
    pub run_id: Option<&'a str>,
    pub program_version: &'a str,
    pub msgs_version: u32,
    /// The log this one continues and the first step of this one (a resumed
    /// run, or a restarted recorder's part).
    pub continues: Option<(String, u64)>,
}

/// The `unrep.run` metadata of a log of `s`: the scenario and its text,
/// the resolved scenario (what `unrep verify` re-runs), the profile and
/// seed, every ship's hull file and its text, the versions, and where it
/// continues another log.
pub fn run_metadata(s: &ResolvedScenario, w: &Writer) -> anyhow::Result<BTreeMap<String, String>> {
    let mut m = BTreeMap::from([
        ("scenario".to_string(), serde_json::to_string(&s.scenario)?),
        (
            "scenario_file".to_string(),
            s.scenario_file.display().to_string(),
        ),
        ("scenario_text".to_string(), s.scenario_text.clone()),
        ("profile".to_string(), s.profile().to_string()),
        ("seed".to_string(), s.seed().to_string()),
        ("hull_file".to_string(), s.hull_file.display().to_string()),
        ("hull_text".to_string(), s.hull_text.clone()),
        ("program_version".to_string(), w.program_version.to_string()),
        ("msgs_version".to_string(), w.msgs_version.to_string()),
        (
            "channel_schema".to_string(),
            crate::CHANNEL_SCHEMA.to_string(),
        ),
        ("resolved_scenario".to_string(), serde_json::to_string(s)?),
    ]);
    if let Some(id) = w.run_id {
        m.insert("run_id".into(), id.to_string());
    }
    for ship in &s.ships {
        let n = ship.name();
        m.insert(
            format!("ship.{n}.hull_file"),
            ship.hull_file.display().to_string(),
        );
        m.insert(format!("ship.{n}.hull_text"), ship.hull_text.clone());
    }
    if let Some((parent, step)) = &w.continues {
        m.insert("parent_log".into(), parent.clone());
        m.insert("parent_step".into(), step.to_string());
    }
    Ok(m)
}

/// An open run log.
pub struct RunLog {
    log: McapLog,
    s: ResolvedScenario,
    geo: unrep_msgs::geo::Geo,
    scene: Scene,
    /// Every ship's name, in the run's order.
    names: Vec<&'static str>,
    /// The control ship on its track, if it is.
    track: Option<(usize, Track)>,
    /// Every ship's latest state, and how many ships with nodes have given
    /// theirs for the step `step`.
    states: Vec<ShipState>,
    step: u64,
    given: usize,
    with_nodes: usize,
}

impl RunLog {
    /// Creates `path` with the channels of a log of `s` ([`Topic::of_run`]).
    pub fn create(
        path: &Path,
        s: &ResolvedScenario,
        metadata: BTreeMap<String, String>,
    ) -> anyhow::Result<RunLog> {
        let log = McapLog::create(path, metadata, &Topic::of_run(s))?;
        Ok(RunLog {
            log,
            geo: unrep_msgs::geo::Geo::of(s),
            scene: Scene::new(s),
            names: s.ships.iter().map(|x| crate::intern(x.name())).collect(),
            track: s.ships[s.control_index()]
                .kinematic
                .then(|| (s.control_index(), Track::of(s))),
            states: vec![ShipState::default(); s.ships.len()],
            step: u64::MAX,
            given: 0,
            with_nodes: s.ships.iter().filter(|x| x.has_nodes()).count(),
            s: s.clone(),
        })
    }

    /// Also sends every message written to a live Foxglove server.
    pub fn with_live(mut self, live: crate::live::Live) -> anyhow::Result<RunLog> {
        self.log = self.log.with_live(live)?;
        Ok(self)
    }

    /// Writes the output `msg` (as `bytes`) of ship `ship`'s node. Outputs
    /// come in step order; with a plant's state comes the ship's fix, and
    /// with the last plant's of a step the fix of a ship on its track and
    /// the scene of that step.
    pub fn output(&mut self, ship: usize, msg: &Msg, bytes: &[u8]) -> anyhow::Result<()> {
        let t = msg.time();
        let kind = msg.kind();
        let node = node_of(&self.s, ship, kind);
        self.log.write(Topic::Node(node), t.step, t.t_ns, bytes)?;
        let Msg::Plant(p) = msg else {
            return Ok(());
        };
        self.fix(ship, p)?;
        if t.step != self.step {
            self.step = t.step;
            self.given = 0;
        }
        self.states[ship] = *p;
        self.given += 1;
        if self.given == self.with_nodes {
            if let Some((c, track)) = self.track {
                self.states[c] = track.state(t);
                self.fix(c, &self.states[c].clone())?;
            }
            for (topic, json) in self.scene.at(t.t_ns, &self.states) {
                self.log.write(topic, t.step, t.t_ns, &json)?;
            }
        }
        Ok(())
    }

    /// Ship `ship`'s map fix at its state `p`.
    fn fix(&mut self, ship: usize, p: &ShipState) -> anyhow::Result<()> {
        let name = self.names[ship];
        let fix = location_fix_json(
            &self.geo,
            p.time.t_ns,
            name,
            p.x_north_ft,
            p.y_east_ft,
            p.heading_rad,
        );
        self.log
            .write(Topic::Fix(name), p.time.step, p.time.t_ns, &fix)
    }

    /// Writes step `k` of a run in process: every ship's outputs (in the
    /// run's order) of the nodes that ran at it.
    pub fn step(&mut self, k: u64, out: &[StepOutputs]) -> anyhow::Result<()> {
        for (i, o) in out.iter().enumerate() {
            if !self.s.ships[i].has_nodes() {
                continue;
            }
            for kind in NODE_NAMES {
                if k.is_multiple_of(period_of(&self.s, kind)) {
                    let m = Msg::of(kind, o).expect("compute node");
                    self.output(i, &m, &m.encode())?;
                }
            }
        }
        Ok(())
    }

    /// Writes node snapshots, each on its node's channel at its step.
    pub fn snapshots(&mut self, snaps: &[unrep_msgs::control::NodeSnapshot]) -> anyhow::Result<()> {
        for snap in snaps {
            let Some(topic) = Topic::snapshot_of(&snap.node) else {
                continue;
            };
            let t_ns = self.s.clock().at(snap.step).t_ns;
            self.log
                .write(topic, snap.step, t_ns, &serde_json::to_vec(snap)?)?;
        }
        Ok(())
    }

    /// Writes one message on `topic` (control events, snapshots, NMEA).
    pub fn write(&mut self, topic: Topic, step: u64, t_ns: i64, json: &[u8]) -> anyhow::Result<()> {
        self.log.write(topic, step, t_ns, json)
    }

    pub fn messages(&self) -> u64 {
        self.log.messages()
    }

    /// [`McapLog::flushes`].
    pub fn flushes(&self) -> u64 {
        self.log.flushes()
    }

    /// Writes the summary and footer; returns the messages written.
    pub fn finish(self) -> anyhow::Result<u64> {
        self.log.finish()
    }
}
