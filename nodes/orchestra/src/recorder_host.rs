//! The recorder as its own process: `unrep node recorder --run-id R --mcap FILE`.
//! Every output of every node and the lockstep control traffic go into an
//! MCAP file (nodes/recorder); it finishes the file on `ctl/stop` or when the
//! launcher leaves, so the log is valid up to the last step it saw.
//!
//! [`Recording`] is what to write and what to ask for again, with no
//! transport (its tests feed it scripted outputs); the loop in [`run`]
//! feeds it zenoh's events.

use crate::join::{wait_members, wait_start};
use crate::store::{log_reject, Seen, Store};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use unrep_bus::{Conn, Event, Members, ProcState, COORDINATOR as LAUNCHER, REFETCH_AFTER, SILENCE};
use unrep_msgs::control::{Failed, NodeSnapshot, Start, Stop, RECORDER, SNAP_CHECKPOINT};
use unrep_msgs::flow::{node_names, outputs_upto, period_of, ship_of_node, Msg};
use unrep_msgs::ResolvedScenario;
use unrep_recorder::live::Live;
use unrep_recorder::{RunLog, Topic};
use zenoh::Wait;

/// After a successful stop, how long without an output new to the log
/// the recorder goes on asking (twice the longest back-off of an ask, and
/// well within the launcher's wait for it).
const QUIET: Duration = Duration::from_secs(5);

/// A run's log as it is written: every node output once (with every
/// ship's map fix and the 3D scene, [`RunLog`]), and the control events.
pub struct Recording {
    s: ResolvedScenario,
    /// The compute nodes, in hash order ([`unrep_msgs::flow::node_names`]),
    /// and the ship of each.
    nodes: Vec<&'static str>,
    ship_of: Vec<usize>,
    log: RunLog,
    store: Store,
    /// Every output taken, so one that arrives twice (asked for again) is written once.
    seen: Seen,
    /// Outputs taken but not yet written, by (step, node): the log is
    /// written in step order although the nodes' batches arrive one node
    /// at a time. A step is written once every node's outputs before it
    /// have arrived (or at the stop).
    pending: BTreeMap<(u64, usize), (Msg, Vec<u8>)>,
    pub written: u64,
    /// How many node outputs the run makes (fewer when it ends early).
    pub expected: u64,
    /// Outputs of the steps before a resumed run's first (in the parent's log).
    before: u64,
    last_t_ns: i64,
    last_step: u64,
    /// Every output of the steps before this one is written.
    complete_below: u64,
    /// Every output of the steps before this one is on disk, in this log
    /// or the parts before it: what this process's heartbeats say, so
    /// that a node restarted from a snapshot recomputes what the log may
    /// lack (docs/protocol.md, "Restarts").
    pub durable: u64,
    flushes: u64,
    /// Steps the launcher has completed: every output before them exists,
    /// so one not recorded was lost on the way and is asked for again.
    done: u64,
    /// The stop message and when it came.
    pub stop: Option<(Stop, Instant)>,
    /// When the latest output new to the log came.
    last_new: Option<Instant>,
    /// Snapshots written, and those after the last step or the stop.
    pub snapshots: u64,
    finals: u64,
    /// Each bridge's ship's key (its channels'), by the bridge's name.
    nmea_keys: BTreeMap<String, &'static str>,
    /// The run has an NMEA bridge whose last traffic has not come yet: it
    /// ends its traffic with an empty batch after the stop
    /// (docs/protocol.md, "NMEA"), and the log waits for it.
    pub nmea_pending: std::collections::BTreeSet<String>,
}

/// Where a log continues another: the parent log and the first step of
/// this one (a resumed run, or a restarted recorder's part).
pub type Continues = (String, u64);

/// The metadata record of a run's log: what `unrep verify` re-runs.
fn metadata(
    start: &Start,
    continues: Option<&Continues>,
) -> anyhow::Result<BTreeMap<String, String>> {
    unrep_recorder::run_metadata(
        &start.scenario,
        &unrep_recorder::runlog::Writer {
            run_id: Some(&start.run_id),
            program_version: &start.program_version,
            msgs_version: start.msgs_version,
            continues: continues.cloned(),
        },
    )
}

impl Recording {
    /// Creates the log of the run `start` begins at `mcap`.
    pub fn create(start: &Start, mcap: &Path, live: Option<Live>) -> anyhow::Result<Recording> {
        let continues = start.resume.as_ref().map(|r| (r.parent.clone(), r.step));
        Recording::create_continuing(start, mcap, live, continues)
    }

    /// Creates a log of the run `start` begins that holds its steps from
    /// `continues.1` on, the steps before in the log `continues.0`.
    pub fn create_continuing(
        start: &Start,
        mcap: &Path,
        live: Option<Live>,
        continues: Option<Continues>,
    ) -> anyhow::Result<Recording> {
        let s = start.scenario.clone();
        let meta = metadata(start, continues.as_ref())?;
        let mut log = RunLog::create(mcap, &s, meta)?;
        let nodes = node_names(&s);
        if let Some(l) = live {
            log = log.with_live(l)?;
        }
        let first = continues.as_ref().map_or(0, |c| c.1);
        let before = first.checked_sub(1).map_or(0, |k| outputs_upto(&s, k));
        let mut seen = Seen::default();
        for n in &nodes {
            seen.start_at(n, first.div_ceil(period_of(&s, n)) * period_of(&s, n));
        }
        let mut r = Recording {
            ship_of: nodes
                .iter()
                .map(|n| ship_of_node(&s, n).expect("a ship's node"))
                .collect(),
            nodes,
            log,
            store: Store::default(),
            seen,
            pending: BTreeMap::new(),
            written: 0,
            expected: outputs_upto(&s, s.steps()) - before,
            before,
            last_t_ns: s.clock().at(first).t_ns,
            last_step: first,
            complete_below: first,
            durable: first,
            flushes: 0,
            done: first,
            stop: None,
            last_new: None,
            snapshots: 0,
            finals: 0,
            nmea_keys: unrep_msgs::flow::bridge_nodes(&s)
                .into_iter()
                .map(|(b, i)| (b.to_string(), unrep_recorder::intern(&s.ships[i].key)))
                .collect(),
            nmea_pending: start
                .members
                .iter()
                .filter(|m| crate::nmea_host::is_bridge(m))
                .cloned()
                .collect(),
            s,
        };
        let detail = format!(
            "scenario {}, members {:?}",
            r.s.scenario.name, start.members
        );
        r.log.write(
            Topic::Control,
            0,
            0,
            &control_json("start", LAUNCHER, &detail, 0),
        )?;
        Ok(r)
    }

    /// Writes a control event at the latest time recorded.
    pub fn control(&mut self, event: &str, node: &str, detail: &str) -> anyhow::Result<()> {
        let (step, t_ns) = (self.last_step, self.last_t_ns);
        let j = control_json(event, node, detail, step);
        self.write(Topic::Control, step, t_ns, &j)
    }

    /// Writes a message that is not a node output.
    fn write(&mut self, topic: Topic, step: u64, t_ns: i64, json: &[u8]) -> anyhow::Result<()> {
        self.log.write(topic, step, t_ns, json)?;
        self.note_flush();
        Ok(())
    }

    /// After a write: if the log went to disk, so did every step before
    /// [`Recording::complete_below`].
    fn note_flush(&mut self) {
        if self.log.flushes() != self.flushes {
            self.flushes = self.log.flushes();
            self.durable = self.durable.max(self.complete_below);
        }
    }

    /// Validates and writes one node output (and, for the plant, both ships' map fixes).
    pub fn record(&mut self, node: &str, bytes: &[u8]) -> anyhow::Result<()> {
        let s = &self.s;
        let p = period_of(s, node);
        let msg = match self.store.insert(node, bytes, &s.clock(), p, s.steps()) {
            Ok(m) => m,
            Err(why) => {
                log_reject(RECORDER, node, why, self.store.rejected);
                return Ok(());
            }
        };
        let t = msg.time();
        self.store.prune(node, t.step);
        if !self.seen.see(node, t.step, p) {
            return Ok(());
        }
        self.last_new = Some(Instant::now());
        let Some(i) = self.nodes.iter().position(|n| *n == node) else {
            return Ok(());
        };
        self.pending.insert((t.step, i), (msg, bytes.to_vec()));
        self.write_ready(self.stop.is_some())
    }

    /// Writes the outputs taken, in step order, up to the first step some
    /// node's output before it is still missing for (`all`: every one).
    fn write_ready(&mut self, all: bool) -> anyhow::Result<()> {
        let upto = if all {
            u64::MAX
        } else {
            self.nodes
                .iter()
                .map(|n| self.seen.next(n))
                .min()
                .unwrap_or(0)
        };
        while let Some(entry) = self.pending.first_entry() {
            if entry.key().0 >= upto {
                break;
            }
            let ship = self.ship_of[entry.key().1];
            // Written in step order: every step before this one is in.
            self.complete_below = self.complete_below.max(entry.key().0);
            let (msg, bytes) = entry.remove();
            let t = msg.time();
            self.log.output(ship, &msg, &bytes)?;
            self.note_flush();
            self.written += 1;
            self.last_t_ns = self.last_t_ns.max(t.t_ns);
            self.last_step = self.last_step.max(t.step);
        }
        let next = self.pending.first_key_value().map_or(upto, |(k, _)| k.0);
        self.complete_below = self
            .complete_below
            .max(upto.min(next).min(self.s.steps() + 1));
        Ok(())
    }

    /// Validates and writes one node snapshot.
    pub fn snapshot(&mut self, node: &str, bytes: &[u8]) -> anyhow::Result<()> {
        let snap = match serde_json::from_slice::<NodeSnapshot>(bytes) {
            Ok(s) if s.node == node && s.step <= self.s.steps() + 1 => s,
            _ => {
                tracing::warn!("ignored a malformed snapshot on snap/{node}");
                return Ok(());
            }
        };
        let Some(topic) = Topic::snapshot_of(node) else {
            return Ok(());
        };
        let t_ns = self.s.clock().at(snap.step).t_ns;
        self.write(topic, snap.step, t_ns, bytes)?;
        self.snapshots += 1;
        if snap.reason != SNAP_CHECKPOINT {
            self.finals += 1;
        }
        Ok(())
    }

    /// A batch of bridge `bridge`'s traffic (`nmea/log/<bridge>`): each
    /// sentence on its ship's channel at its simulated time.
    pub fn nmea(&mut self, bridge: &str, batch: &[u8]) -> anyhow::Result<()> {
        let Ok(records) = serde_json::from_slice::<Vec<unrep_recorder::NmeaRecord>>(batch) else {
            tracing::warn!("ignored a malformed batch on nmea/log");
            return Ok(());
        };
        if records.is_empty() {
            // The bridge's last word: nothing follows.
            self.nmea_pending.remove(bridge);
        }
        let key = self.nmea_keys.get(bridge).copied().unwrap_or("");
        let dt = self.s.clock().dt_ns;
        for r in records {
            let json = serde_json::to_vec(&r)?;
            self.write(r.topic(key), (r.t_ns / dt).max(0) as u64, r.t_ns, &json)?;
        }
        Ok(())
    }

    /// The launcher has completed `steps` steps.
    pub fn completed(&mut self, steps: u64) {
        self.done = self.done.max(steps);
    }

    /// The launcher's stop at `now`: after a success every output exists,
    /// and so does every output up to the stop's last step when it names
    /// one (a collision or a signal ended the run there).
    pub fn stopped(&mut self, msg: Stop, now: Instant) -> anyhow::Result<()> {
        self.write_ready(true)?;
        self.control("stop", LAUNCHER, &msg.reason)?;
        let last = self.s.steps();
        if let Some(k) = msg.last_step {
            // Ended early: nothing after step k exists.
            self.expected = outputs_upto(&self.s, k.min(last)).saturating_sub(self.before);
            self.done = k.min(last) + 1;
        } else if msg.ok {
            self.done = last + 1;
        }
        self.stop = Some((msg, now));
        Ok(())
    }

    /// The outputs to ask for again, as (node, first step, last step) of
    /// each run of them (one ask each, `Conn::refetch_range`), up to
    /// [`unrep_bus::MAX_RANGE`] steps a node. A producer's samples arrive in
    /// order, so a step missing below the latest one seen from it was lost
    /// on the way. Missing above it is only sure once nothing has arrived
    /// for a while (`idle`: a recorder behind the run has them still
    /// queued). A restarted recorder asks for everything its new log lacks
    /// so: its predecessor's last steps, at 250 ms a round.
    pub fn to_ask(&self, idle: bool) -> Vec<(&'static str, u64, u64)> {
        if self.done == 0 {
            return vec![];
        }
        let mut asks = vec![];
        for n in self.nodes.iter().copied() {
            let upto = (self.done - 1).min(self.s.steps());
            let upto = match (idle, self.seen.latest(n)) {
                (true, _) => upto,
                (false, Some(l)) => upto.min(l),
                (false, None) => continue,
            };
            let p = period_of(&self.s, n);
            let missing = self
                .seen
                .missing(n, upto, p, (unrep_bus::MAX_RANGE / p) as usize);
            for st in missing {
                match asks.last_mut() {
                    Some((m, _, to)) if *m == n && *to + p == st => *to = st,
                    _ => asks.push((n, st, st)),
                }
            }
        }
        asks
    }

    /// After a stop: finished once everything is written (every node's
    /// last snapshot, at the end or when stopped, too), or once [`QUIET`]
    /// has passed since the stop with no output new to the log (a recorder
    /// restarted near the end catches up long after the stop, the nodes
    /// answering until the log is finished); after a failure 1 s on: what
    /// is missing then may never have existed.
    pub fn finished(&self, now: Instant) -> bool {
        self.stop.as_ref().is_some_and(|(m, at)| {
            let quiet_since = if m.ok {
                self.last_new.map_or(*at, |t| t.max(*at)) + QUIET
            } else {
                *at + Duration::from_secs(1)
            };
            (self.written >= self.expected
                && self.finals >= self.nodes.len() as u64
                && self.nmea_pending.is_empty())
                || now >= quiet_since
        })
    }

    /// Writes the closing record and finishes the file.
    pub fn finish(mut self) -> anyhow::Result<()> {
        self.write_ready(true)?;
        let lost = self.expected.saturating_sub(self.written);
        let detail = format!(
            "{} node messages, {lost} missing, {} refused, {} snapshots",
            self.written, self.store.rejected, self.snapshots
        );
        self.control("recorded", RECORDER, &detail)?;
        self.log.finish()?;
        Ok(())
    }
}

fn control_json(event: &str, node: &str, detail: &str, step: u64) -> Vec<u8> {
    let j = serde_json::json!({"event": event, "node": node, "detail": detail, "step": step});
    serde_json::to_vec(&j).expect("JSON")
}

/// Runs the recorder of `run_id`, writing `mcap`.
/// With `live`, it also serves every message to Foxglove on that HOST:PORT
/// (started first, so a viewer can connect before the run begins).
/// A recorder whose start is its own restart (by the launcher, or a
/// container's restart policy) writes the next part of `mcap` and merges
/// the parts when it finishes ([`crate::log_parts`]).
pub fn run(
    run_id: &str,
    cfg: &serde_json::Value,
    mcap: &Path,
    live: Option<&str>,
) -> anyhow::Result<()> {
    let live = live.map(|addr| Live::start(addr, &[])).transpose()?;
    if let Some(l) = &live {
        tracing::info!("live view on {}", l.url());
    }
    let conn = Conn::open(RECORDER, run_id, cfg, None)?;
    // The NMEA bridge's traffic, when the run has one, beside the lockstep's events.
    let (nmea_tx, nmea_rx) = std::sync::mpsc::channel::<(String, Vec<u8>)>();
    let prefix = conn.keys.nmea_log("");
    let _nmea = conn
        .session
        .declare_subscriber(conn.keys.nmea_log("*"))
        .callback(move |s| {
            let bridge = s.key_expr().as_str().strip_prefix(&prefix).unwrap_or("");
            let _ = nmea_tx.send((bridge.to_string(), s.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to nmea/log: {e}"))?;
    let mut members = Members::default();
    let mut early = Vec::new();
    let Some(start) = wait_start(&conn, &mut members, &mut early)? else {
        return Ok(());
    };
    let restarted = start.restart_of.as_deref() == Some(RECORDER);
    let (mut rec, path) = open_log(&start, mcap, live, restarted)?;
    if !restarted {
        wait_members(&conn, &mut members, &start, &mut early)?;
        for (n, _) in members.up.clone() {
            rec.control("join", &n, "")?;
        }
    }
    // A recorder restarted once the run had stopped finishes its part.
    if let Some(stop) = start.stopped.clone() {
        rec.stopped(stop, Instant::now())?;
    }
    for (n, b) in early {
        rec.record(&n, &b)?;
    }
    follow(&conn, &mut rec, &mut members, &start.scenario, &nmea_rx)?;
    for (bridge, b) in nmea_rx.try_iter() {
        rec.nmea(&bridge, &b)?;
    }
    rec.finish()?;
    if path != mcap {
        let n = crate::log_parts::merge(mcap)?;
        tracing::info!("merged the {n} parts of the log into {}", mcap.display());
    }
    Ok(())
}

/// The log this recorder writes, and where: `mcap` for the run's first
/// recorder (any parts an earlier run left beside it removed), the next
/// part of it for one that takes a predecessor's place
/// ([`crate::log_parts`]).
fn open_log(
    start: &Start,
    mcap: &Path,
    live: Option<Live>,
    restarted: bool,
) -> anyhow::Result<(Recording, PathBuf)> {
    if !restarted {
        if start.resume.is_none() {
            for p in crate::log_parts::remove_stale(mcap)? {
                tracing::warn!("removed {}, a part of an earlier run's log", p.display());
            }
        }
        return Ok((Recording::create(start, mcap, live)?, mcap.to_path_buf()));
    }
    let next = crate::log_parts::next_part(mcap)?;
    let continues = next.continues.map(|(prev, first)| {
        tracing::info!(
            "restarted: {} holds every step before {first}",
            prev.display()
        );
        (prev.display().to_string(), first)
    });
    if continues.as_ref().is_none_or(|c| c.1 == 0) {
        tracing::warn!(
            "restarted with no readable log at {}: recording from step 0",
            mcap.display()
        );
    }
    let rec = Recording::create_continuing(start, &next.path, live, continues)?;
    Ok((rec, next.path))
}

/// Records the run's events until the stop (and what was missing has
/// arrived) or the launcher is gone.
fn follow(
    conn: &Conn,
    rec: &mut Recording,
    members: &mut Members,
    s: &ResolvedScenario,
    nmea: &std::sync::mpsc::Receiver<(String, Vec<u8>)>,
) -> anyhow::Result<()> {
    let grace = Duration::from_secs_f64(s.scenario.network.partition_grace_s);
    let mut launcher_heard = Instant::now();
    let mut last_ask = Instant::now();
    let mut idle = false;
    loop {
        // The heartbeats say what is on disk (docs/protocol.md, "Restarts").
        conn.set_beat(rec.durable);
        let now = Instant::now();
        if rec.finished(now) {
            return Ok(());
        }
        if rec.stop.is_none() && now - launcher_heard > grace + SILENCE {
            let gone = (now - launcher_heard).as_secs_f64();
            rec.control("lost", LAUNCHER, &format!("not heard for {gone:.1} s"))?;
            tracing::warn!("lost the launcher; finishing the log");
            return Ok(());
        }
        if now - last_ask >= REFETCH_AFTER {
            last_ask = now;
            for (n, step, to) in rec.to_ask(idle) {
                conn.refetch_range(n, step, to);
            }
        }
        let deadline = match &rec.stop {
            Some((m, at)) => *at + Duration::from_secs(if m.ok { 3 } else { 1 }),
            None => now + REFETCH_AFTER,
        };
        for (bridge, b) in nmea.try_iter() {
            rec.nmea(&bridge, &b)?;
        }
        let ev = conn.next(deadline.min(now + REFETCH_AFTER));
        idle = ev.is_none();
        match ev {
            None => {}
            Some(Event::Heartbeat { node, hb }) if node == LAUNCHER => {
                launcher_heard = Instant::now();
                rec.completed(hb.step);
            }
            Some(Event::Out { node, bytes }) => rec.record(&node, &bytes)?,
            Some(Event::Snapshot { node, bytes }) => rec.snapshot(&node, &bytes)?,
            Some(Event::Stop(b)) => match serde_json::from_slice::<Stop>(&b) {
                Ok(msg) => rec.stopped(msg, Instant::now())?,
                Err(_) => tracing::warn!("ignored a malformed stop message"),
            },
            Some(Event::Failed { node, bytes }) => {
                if let Ok(f) = serde_json::from_slice::<Failed>(&bytes) {
                    rec.control("failed", &node, &f.message)?;
                }
            }
            Some(Event::Alive { key, up }) => {
                if let Some(n) = members.apply(&conn.keys, &key, up) {
                    rec.control(if up { "join" } else { "leave" }, &n, "")?;
                    if crate::nmea_host::is_bridge(&n) {
                        // A bridge gone says nothing more (its last batch
                        // is on the queue before its leave); one back will.
                        for (bridge, b) in nmea.try_iter() {
                            rec.nmea(&bridge, &b)?;
                        }
                        if up {
                            rec.nmea_pending.insert(n.clone());
                        } else {
                            rec.nmea_pending.remove(&n);
                        }
                    }
                    if n == LAUNCHER && !up && members.state(LAUNCHER) == ProcState::Gone {
                        return Ok(());
                    }
                }
            }
            Some(_) => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::bytes;
    use unrep_msgs::{StepOutputs, NODE_NAMES};

    fn start() -> Start {
        let mut s = crate::testing::scenario("unrep-calm", 2.0);
        s.scenario.periods.sensor = 2;
        let members = NODE_NAMES.iter().map(|n| n.to_string()).collect();
        Start::new("t1", &s, members, 1000, None)
    }

    fn topics(path: &Path) -> BTreeMap<String, usize> {
        let buf = std::fs::read(path).unwrap();
        let mut n = BTreeMap::new();
        for m in mcap::MessageStream::new(&buf).unwrap() {
            *n.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
        }
        n
    }

    #[test]
    fn a_recording_writes_each_output_once_and_asks_for_the_lost_ones() {
        let st = start();
        let s = &st.scenario;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut rec = Recording::create(&st, &path, None).unwrap();
        // 41 steps at 20 Hz; the sensor at every other step: 3 x 41 + 21 outputs.
        assert_eq!(rec.expected, 3 * 41 + 21);
        let mut r = unrep_sim::InProcess::new(s).unwrap();
        let steps: Vec<StepOutputs> = (0..=s.steps()).map(|_| r.step().unwrap()[1]).collect();
        for (k, out) in steps.iter().enumerate() {
            for n in NODE_NAMES {
                let lost = n == "disturbance" && (k == 7 || k == 8);
                if (k as u64).is_multiple_of(period_of(s, n)) && !lost {
                    rec.record(n, &bytes(n, out)).unwrap();
                }
            }
        }
        // A second copy (asked again, crossed the original) is taken once.
        rec.record("plant", &bytes("plant", &steps[3])).unwrap();
        assert_eq!(rec.written + rec.pending.len() as u64, rec.expected - 2);
        // The log is in step order: written up to the gap (steps 0 to 6,
        // the sensor's at 0, 2, 4, 6), the rest held until it is filled.
        assert_eq!(rec.written, 3 * 7 + 4);
        assert!(
            rec.to_ask(false).is_empty(),
            "nothing is known lost before the launcher says"
        );
        rec.completed(20);
        assert_eq!(rec.to_ask(false), vec![("disturbance", 7, 8)]);
        rec.record("disturbance", &bytes("disturbance", &steps[7]))
            .unwrap();
        assert_eq!(rec.written, 3 * 8 + 4, "step 7 written, 8 waits");
        let t0 = Instant::now();
        let ok = Stop {
            ok: true,
            reason: "run complete".into(),
            last_step: None,
        };
        rec.stopped(ok, t0).unwrap();
        assert_eq!(rec.written, rec.expected - 1, "at the stop, all it has");
        assert_eq!(rec.to_ask(true), vec![("disturbance", 8, 8)]);
        assert!(!rec.finished(t0 + Duration::from_secs(4)));
        assert!(
            rec.finished(t0 + Duration::from_secs(5)),
            "given up 5 s after the stop, nothing new since"
        );
        rec.record("disturbance", &bytes("disturbance", &steps[8]))
            .unwrap();
        assert!(
            !rec.finished(t0),
            "every output, but no node's last snapshot"
        );
        let snap = |node: &str, reason: &str| {
            let n = NodeSnapshot {
                node: node.into(),
                step: s.steps() + 1,
                t_s: 2.05,
                reason: reason.into(),
                state: serde_json::json!({"x": 1.5}),
            };
            serde_json::to_vec(&n).unwrap()
        };
        // Refused: another node's snapshot on this node's key, and nonsense.
        rec.snapshot("plant", &snap("sensor", "end")).unwrap();
        rec.snapshot("plant", b"{").unwrap();
        rec.snapshot("plant", &snap("plant", SNAP_CHECKPOINT))
            .unwrap();
        assert!(!rec.finished(t0), "a checkpoint is not the last snapshot");
        for n in NODE_NAMES {
            rec.snapshot(n, &snap(n, "end")).unwrap();
        }
        assert!(rec.finished(t0), "everything is here");
        rec.finish().unwrap();
        let t = topics(&path);
        assert_eq!(t["/snapshot/plant"], 2);
        assert_eq!(t["/snapshot/sensor"], 1);
        assert_eq!(t["/plant/state"], 41);
        assert_eq!(t["/disturbance/forces"], 41);
        assert_eq!(t["/sensor/measurement"], 21);
        assert_eq!(t["/receiver/fix"], 41);
        // start, stop, recorded.
        assert_eq!(t["/lockstep/control"], 3);
    }

    #[test]
    fn a_run_ended_by_a_collision_expects_outputs_only_up_to_it() {
        let st = start();
        let dir = tempfile::tempdir().unwrap();
        let mut rec = Recording::create(&st, &dir.path().join("run.mcap"), None).unwrap();
        let stop = Stop {
            ok: true,
            reason: "the ships collided".into(),
            last_step: Some(9),
        };
        rec.stopped(stop, Instant::now()).unwrap();
        // Steps 0..=9: 10 each of three nodes, 5 of the sensor.
        assert_eq!(rec.expected, 35);
        // One ask a node, for its every step (the sensor's: 0, 2, ..., 8).
        let asks = rec.to_ask(true);
        let want = [
            ("plant", 9),
            ("disturbance", 9),
            ("sensor", 8),
            ("controller", 9),
        ];
        assert_eq!(asks.len(), 4, "{asks:?}");
        for (n, last) in want {
            assert!(asks.contains(&(n, 0, last)), "{n}: {asks:?}");
        }
        let failed = Stop {
            ok: false,
            reason: "node `plant` stalled".into(),
            last_step: None,
        };
        let t0 = Instant::now();
        rec.stopped(failed, t0).unwrap();
        assert!(rec.finished(t0 + Duration::from_secs(1)));
    }
}
