//! Logged runs: `unrep verify` re-runs the scenario a log carries and
//! compares every message; `unrep replay` plays the logged outputs of every
//! node but one back onto zenoh in lockstep while that one runs live.

use crate::store::Store;
use anyhow::{anyhow, bail, Context};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use unrep_bus::{Conn, Event, Members, COORDINATOR as LAUNCHER};
use unrep_msgs::control::{Failed, NodeSnapshot, Start, Stop, RECORDER};
use unrep_msgs::flow::{current_step, kind_of, node_names, period_of, ship_of_node, Msg};
use unrep_msgs::{ResolvedScenario, StepOutputs};
use zenoh::Wait;

/// A run log read back: its scenario, every node output by (node, step)
/// and every node snapshot by (node, step). A log that continues another
/// (`unrep resume`: metadata `parent_log`, `parent_step`) is read with its
/// chain: the parent's outputs before that step, then its own.
pub struct Log {
    pub scenario: ResolvedScenario,
    pub outputs: BTreeMap<(String, u64), (Msg, Vec<u8>)>,
    pub snapshots: BTreeMap<(String, u64), NodeSnapshot>,
    /// The logs read, the first run's first, with the step each one's own part starts at.
    pub chain: Vec<(PathBuf, u64)>,
}

/// Reads a run.mcap written by the recorder (an unfinished one, left by a
/// killed recorder or launcher, is read as `unrep recover` would repair it).
pub fn read_log(path: &Path) -> anyhow::Result<Log> {
    read_chain(path, 0)
}

/// A run log's `unrep.run` metadata and the scenario it ran.
fn run_metadata(
    buf: &[u8],
    path: &Path,
) -> anyhow::Result<(BTreeMap<String, String>, ResolvedScenario)> {
    let mut meta = None;
    for r in mcap::read::LinearReader::new(buf)
        .with_context(|| format!("{}: not an MCAP file", path.display()))?
    {
        if let mcap::records::Record::Metadata(m) =
            r.with_context(|| format!("{}: damaged (try `unrep recover`)", path.display()))?
        {
            if m.name == "unrep.run" {
                meta = Some(m.metadata);
            }
        }
    }
    let meta = meta.with_context(|| format!("{}: no unrep.run metadata", path.display()))?;
    let text = meta
        .get("resolved_scenario")
        .with_context(|| format!("{}: metadata lacks resolved_scenario", path.display()))?;
    let scenario = ResolvedScenario::from_log(text)
        .with_context(|| format!("{}: its resolved_scenario", path.display()))?;
    Ok((meta, scenario))
}

fn read_chain(path: &Path, depth: usize) -> anyhow::Result<Log> {
    if depth > 64 {
        bail!("{}: a chain of more than 64 parent logs", path.display());
    }
    let buf = read_mcap(path)?;
    let (meta, scenario) = run_metadata(&buf, path)?;
    let parent_step = meta
        .get("parent_step")
        .map(|x| x.parse::<u64>())
        .transpose()
        .with_context(|| format!("{}: parent_step", path.display()))?;
    // A part that begins at step 0 needs nothing of its parent.
    let mut log = match (meta.get("parent_log"), parent_step.filter(|k| *k > 0)) {
        (Some(parent), Some(step)) => {
            let mut p = read_chain(Path::new(parent), depth + 1)
                .with_context(|| format!("{}: its parent log", path.display()))?;
            if p.scenario != scenario {
                bail!(
                    "{}: its parent {parent} ran another scenario",
                    path.display()
                );
            }
            p.outputs.retain(|(_, k), _| *k < step);
            p.snapshots.retain(|(_, k), _| *k <= step);
            p.chain.push((path.to_path_buf(), step));
            p
        }
        _ => Log {
            scenario,
            outputs: BTreeMap::new(),
            snapshots: BTreeMap::new(),
            chain: vec![(path.to_path_buf(), 0)],
        },
    };
    let topics = unrep_recorder::Topic::of_run(&log.scenario);
    for m in mcap::MessageStream::new(&buf)? {
        let m = m?;
        let Some(t) = topics.iter().copied().find(|t| t.name() == m.channel.topic) else {
            continue;
        };
        if let unrep_recorder::Topic::Snapshot(node) = t {
            let snap: NodeSnapshot = serde_json::from_slice(&m.data)
                .with_context(|| format!("{}: a {node} snapshot does not parse", path.display()))?;
            log.snapshots.insert((node.to_string(), snap.step), snap);
            continue;
        }
        let Some(node) = t.node() else { continue };
        let msg = Msg::decode(node, &m.data)
            .expect("compute node")
            .with_context(|| format!("{}: a {node} message does not parse", path.display()))?;
        log.outputs.insert(
            (node.to_string(), msg.time().step),
            (msg, m.data.into_owned()),
        );
    }
    Ok(log)
}

impl Log {
    /// Every ship's outputs current at step `k` (held outputs of slower
    /// nodes included), in the run's order, if the log has them; a ship on
    /// its track with its state as its plant's.
    pub fn step(&self, k: u64) -> Option<Vec<StepOutputs>> {
        let s = &self.scenario;
        let mut outs = vec![StepOutputs::default(); s.ships.len()];
        for n in node_names(s) {
            let st = current_step(k, period_of(s, n));
            let i = ship_of_node(s, n).expect("a ship's node");
            self.outputs
                .get(&(n.to_string(), st))?
                .0
                .place(&mut outs[i]);
        }
        if let Some(t) = unrep_sim::ships::control_track(s) {
            outs[s.control_index()].plant = t.state(s.clock().at(k));
        }
        Some(outs)
    }
}

/// The bytes of an MCAP file, an unfinished one rewritten as `unrep recover` does.
pub fn read_mcap(path: &Path) -> anyhow::Result<Vec<u8>> {
    if !path.exists() {
        bail!("{}: no such file", path.display());
    }
    if unrep_recorder::is_complete(path) {
        return std::fs::read(path).with_context(|| format!("reading {}", path.display()));
    }
    let tmp = tempfile::NamedTempFile::new()?;
    unrep_recorder::recover(path, tmp.path())
        .with_context(|| format!("{}: unfinished and not recoverable", path.display()))?;
    Ok(std::fs::read(tmp.path())?)
}

fn fields(m: &Msg) -> Vec<(&'static str, f64)> {
    let mut v = vec![];
    m.fields().for_each_f64(&mut |n, x| v.push((n, x)));
    v
}

/// Where a re-run first differs from its log.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Divergence {
    pub step: u64,
    pub t_s: f64,
    pub topic: String,
    pub field: String,
    pub logged: String,
    pub rerun: String,
}

/// The outcome of `unrep verify`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub enum Verdict {
    /// Every message of `steps` steps identical (of the `of` the scenario
    /// has: fewer when the log ends early).
    Identical {
        messages: usize,
        steps: u64,
        of: u64,
        /// The simulated time of the last step compared [s].
        last_t_s: f64,
    },
    Diverged(Divergence),
}

/// Where `mine` (the re-run's output of `node` at step `k`) first differs
/// from the log, if anywhere.
pub fn compare(log: &Log, node: &str, k: u64, mine: &Msg) -> Option<Divergence> {
    let topic = unrep_recorder::Topic::output_of(node)?.name().to_string();
    let div = |field: &str, logged: String, rerun: String| Divergence {
        step: k,
        t_s: log.scenario.clock().at(k).t_s(),
        topic: topic.clone(),
        field: field.to_string(),
        logged,
        rerun,
    };
    let Some((logged, _)) = log.outputs.get(&(node.to_string(), k)) else {
        return Some(div("(message)", "missing".into(), "present".into()));
    };
    if logged.time() != mine.time() {
        let (a, b) = (logged.time(), mine.time());
        return Some(div("time", format!("{a:?}"), format!("{b:?}")));
    }
    fields(logged)
        .into_iter()
        .zip(fields(mine))
        .find(|((_, a), (_, b))| a.to_bits() != b.to_bits())
        .map(|((name, a), (_, b))| div(name, format!("{a:?}"), format!("{b:?}")))
}

/// Re-runs the log's scenario in process and compares every message of
/// every ship, bit for bit. A log that ends early (the run was stopped, or
/// ended at a collision) is compared up to where each node's output ends;
/// a log that continues another is read with its chain.
pub fn verify(path: &Path) -> anyhow::Result<Verdict> {
    let log = read_log(path)?;
    let s = &log.scenario;
    let nodes: Vec<(&'static str, usize)> = node_names(s)
        .into_iter()
        .map(|n| (n, ship_of_node(s, n).expect("a ship's node")))
        .collect();
    // Each node's last logged step: a stopped run's nodes end at different steps.
    let mut latest: BTreeMap<&str, u64> = BTreeMap::new();
    for (n, k) in log.outputs.keys() {
        latest.insert(n, *k);
    }
    let (mut seen, mut steps, mut ended) = (0usize, s.steps() + 1, false);
    let mut diverged = None;
    unrep_sim::run_observed(s, |k, out| {
        if diverged.is_some() || ended {
            return;
        }
        // Counted once the whole step is compared (a log ending within it counts none of it).
        let mut this_step = 0;
        for &(node, ship) in &nodes {
            if !k.is_multiple_of(period_of(s, node)) {
                continue;
            }
            let mine = Msg::of(kind_of(node), &out[ship]).expect("compute node");
            match compare(&log, node, k, &mine) {
                None => this_step += 1,
                // The log ends within step k (a stopped run): what is in it before is compared.
                Some(d) if d.field == "(message)" && latest.get(node).is_none_or(|l| *l < k) => {
                    steps = k;
                    ended = true;
                    return;
                }
                Some(d) => {
                    diverged = Some(d);
                    return;
                }
            }
        }
        seen += this_step;
    })
    .map_err(|e| anyhow!("{}: the re-run failed: {e}", path.display()))?;
    if let Some(d) = diverged {
        return Ok(Verdict::Diverged(d));
    }
    let in_log = log.outputs.keys().filter(|(_, k)| *k < steps).count();
    if seen != in_log {
        return Ok(Verdict::Diverged(Divergence {
            step: steps.saturating_sub(1),
            t_s: s.clock().at(steps.saturating_sub(1)).t_s(),
            topic: "(log)".into(),
            field: "(message)".into(),
            logged: format!(
                "{} messages of the steps up to {} that the run does not make",
                in_log.abs_diff(seen),
                steps.saturating_sub(1)
            ),
            rerun: String::new(),
        }));
    }
    Ok(Verdict::Identical {
        messages: seen,
        steps,
        of: s.steps() + 1,
        last_t_s: s.clock().at(steps.saturating_sub(1)).t_s(),
    })
}

/// Difference of one live output field from the log.
#[derive(Debug, Clone, Serialize)]
pub struct FieldDiff {
    pub max_abs_diff: f64,
    pub rms_diff: f64,
    /// First step whose value differs (bit for bit); None if never.
    pub first_diff_step: Option<u64>,
}

/// replay.json.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    pub log: PathBuf,
    pub live_node: String,
    /// The controller that ran live (for `controller=NAME`).
    pub live_controller: Option<String>,
    pub logged_controller: String,
    pub steps: u64,
    pub compared_messages: u64,
    pub identical: bool,
    pub fields: BTreeMap<String, FieldDiff>,
    pub note: String,
}

/// The replayed side of a replay: the launcher's connection, a token and a
/// publisher per replayed node, the live node and the recorder as children.
struct Stage<'a> {
    log: &'a Log,
    s: ResolvedScenario,
    live: &'a str,
    conn: Conn,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
    _histories: Vec<zenoh::query::Queryable<()>>,
    pubs: BTreeMap<&'static str, zenoh::pubsub::Publisher<'static>>,
    children: Vec<(String, std::process::Child)>,
    child_cfg: PathBuf,
}

/// A replayed node's history, `hist/<node>?step=K`, answered from the log,
/// as a node answers from its ring: an observer that missed an output (the
/// recorder follows a member that sends no batches only once it has seen
/// it join, so the first outputs can pass it by) asks for it again.
fn serve_history(
    conn: &Conn,
    node: &str,
    log: &Log,
) -> anyhow::Result<zenoh::query::Queryable<()>> {
    let logged: BTreeMap<u64, Vec<u8>> = log
        .outputs
        .range((node.to_string(), 0)..=(node.to_string(), u64::MAX))
        .map(|((_, k), (_, bytes))| (*k, bytes.clone()))
        .collect();
    unrep_bus::z(
        conn.session
            .declare_queryable(conn.keys.hist(node))
            .callback(move |q| {
                let step = q
                    .parameters()
                    .get("step")
                    .and_then(|x| x.parse::<u64>().ok());
                if let Some(bytes) = step.and_then(|k| logged.get(&k)) {
                    let _ = q.reply(q.key_expr().clone(), bytes.clone()).wait();
                }
            })
            .wait(),
    )
}

/// Field differences of the live node from the log: max, sum of squares, first step.
pub type Diffs = BTreeMap<String, (f64, f64, Option<u64>)>;

impl<'a> Stage<'a> {
    fn new(log: &'a Log, s: ResolvedScenario, live: &'a str, dir: &Path) -> anyhow::Result<Self> {
        let run_id = format!("replay{}", std::process::id());
        let cfg = unrep_bus::embedded_config(unrep_bus::free_port()?);
        let child_cfg = dir.join(".zenoh-child.json5");
        std::fs::write(&child_cfg, unrep_bus::child_config(&cfg).to_string())?;
        let conn = Conn::open(LAUNCHER, &run_id, &cfg, Some(&[live]))?;
        // The replayed nodes join under their own names, so the live node sees a full run.
        let host = unrep_bus::host_name();
        let (mut tokens, mut histories, mut pubs) = (vec![], vec![], BTreeMap::new());
        for n in node_names(&s).into_iter().filter(|n| *n != live) {
            let key = conn.keys.alive(n, std::process::id(), &host);
            tokens.push(unrep_bus::z(
                conn.session.liveliness().declare_token(key).wait(),
            )?);
            histories.push(serve_history(&conn, n, log)?);
            pubs.insert(
                n,
                conn.lockstep_publisher(&conn.keys.out(n), Duration::ZERO)?,
            );
        }
        let mut stage = Stage {
            log,
            s,
            live,
            conn,
            _tokens: tokens,
            _histories: histories,
            pubs,
            children: vec![],
            child_cfg,
        };
        stage.spawn(dir, &run_id)?;
        Ok(stage)
    }

    /// Starts the live node and the recorder.
    fn spawn(&mut self, dir: &Path, run_id: &str) -> anyhow::Result<()> {
        let logs = dir.join("logs");
        std::fs::create_dir_all(&logs)?;
        let exe = std::env::current_exe()?;
        for n in [self.live, RECORDER] {
            let mut cmd = std::process::Command::new(&exe);
            cmd.args(["node", n, "--run-id", run_id, "--zenoh"])
                .arg(&self.child_cfg)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(logs.join(format!("{n}.log")))?);
            if n == RECORDER {
                cmd.arg("--mcap").arg(dir.join("replay.mcap"));
            }
            self.children.push((n.to_string(), cmd.spawn()?));
        }
        Ok(())
    }

    /// Waits for every member, then starts the replay.
    fn start(&self, step_timeout: Duration) -> anyhow::Result<Members> {
        let members: Vec<String> = node_names(&self.s)
            .iter()
            .map(|n| n.to_string())
            .chain([RECORDER.to_string()])
            .collect();
        let mut alive = Members::default();
        let deadline = Instant::now() + Duration::from_secs(30);
        while !alive.has_all(&members) {
            if Instant::now() > deadline {
                bail!("the live node and the recorder did not join within 30 s");
            }
            if let Some(Event::Alive { key, up }) =
                self.conn.next(Instant::now() + Duration::from_millis(50))
            {
                alive.apply(&self.conn.keys, &key, up);
            }
        }
        let run_id = self.conn.keys.run_id();
        let timeout_ms = step_timeout.as_millis() as u64 * 2;
        let start = Start::new(run_id, &self.s, members, timeout_ms, None);
        self.conn
            .put(self.conn.keys.start(), serde_json::to_vec(&start)?)?;
        Ok(alive)
    }

    /// Publishes the logged outputs of every replayed node that runs at step `k`.
    fn publish(&self, k: u64) -> anyhow::Result<()> {
        for (n, p) in &self.pubs {
            if k.is_multiple_of(period_of(&self.s, n)) {
                let (_, bytes) = self
                    .log
                    .outputs
                    .get(&(n.to_string(), k))
                    .with_context(|| format!("the log lacks {n} at step {k}"))?;
                unrep_bus::z(p.put(bytes.clone()).wait())?;
            }
        }
        Ok(())
    }

    /// Plays the log in lockstep: each replayed step waits, as in a run, for
    /// the live output it would have consumed. (They are replayed open loop:
    /// their logged values do not react to it.) Returns the compared count.
    fn play(
        &self,
        alive: &mut Members,
        timeout: Duration,
        diffs: &mut Diffs,
    ) -> anyhow::Result<u64> {
        let (clock, last, live) = (self.s.clock(), self.s.steps(), self.live);
        let p_live = period_of(&self.s, live);
        let mut store = Store::default();
        let mut compared = 0u64;
        self.publish(0)?;
        let mut done_live: Option<u64> = None;
        for k in 1..=last + 1 {
            let need = current_step(k - 1, p_live);
            let deadline = Instant::now() + timeout;
            while done_live.is_none_or(|d| d < need) {
                let t = clock.at(need).t_s();
                match self.conn.next(deadline) {
                    None => bail!("node `{live}` stalled at t = {t:.2} s (step {need})"),
                    Some(Event::Out { node, bytes }) if node == live => {
                        let Ok(m) = store.insert(&node, &bytes, &clock, p_live, last) else {
                            continue;
                        };
                        let step = m.time().step;
                        done_live = Some(done_live.map_or(step, |d| d.max(step)));
                        if let Some((logged, _)) = self.log.outputs.get(&(live.to_string(), step)) {
                            compared += 1;
                            add_diffs(diffs, logged, &m, step);
                        }
                    }
                    Some(Event::Alive { key, up: false }) => {
                        if let Some(n) = alive.apply(&self.conn.keys, &key, false) {
                            bail!("node `{n}` left the replay at t = {t:.2} s");
                        }
                    }
                    Some(Event::Failed { bytes, .. }) => {
                        if let Ok(f) = serde_json::from_slice::<Failed>(&bytes) {
                            bail!("{}", f.message);
                        }
                    }
                    _ => {}
                }
            }
            // Every step before k is complete: the recorder asks for what it lacks below it.
            self.conn.set_beat(k);
            if k <= last {
                self.publish(k)?;
            }
        }
        Ok(compared)
    }

    /// Stops the replay, waits for the children (10 s) and cleans up.
    fn stop(mut self, result: &anyhow::Result<ReplayReport>) {
        let stop = Stop {
            ok: result.is_ok(),
            reason: result
                .as_ref()
                .err()
                .map(|e| e.to_string())
                .unwrap_or_else(|| "replay complete".into()),
            last_step: None,
        };
        let _ = self
            .conn
            .put(self.conn.keys.stop(), serde_json::to_vec(&stop).unwrap());
        // The recorder first: once its log is finished, the live nodes,
        // which answer its re-requests until then, are told they may go.
        let end = Instant::now() + Duration::from_secs(10);
        self.children.sort_by_key(|(n, _)| n != RECORDER);
        for (i, (_, c)) in self.children.iter_mut().enumerate() {
            if i == 1 {
                let _ = self.conn.put(self.conn.keys.finished(), b"{}".to_vec());
            }
            while Instant::now() < end && c.try_wait().ok().flatten().is_none() {
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
        if self.children.len() < 2 {
            let _ = self.conn.put(self.conn.keys.finished(), b"{}".to_vec());
        }
        let _ = std::fs::remove_file(&self.child_cfg);
    }
}

/// Each field's differences over `n` compared messages, its name after `prefix`.
pub fn field_diffs(diffs: Diffs, prefix: &str, n: u64) -> BTreeMap<String, FieldDiff> {
    let n = n.max(1) as f64;
    diffs
        .into_iter()
        .map(|(k, (max, sq, first))| {
            let d = FieldDiff {
                max_abs_diff: max,
                rms_diff: (sq / n).sqrt(),
                first_diff_step: first,
            };
            (format!("{prefix}{k}"), d)
        })
        .collect()
}

/// Adds the differences of `live` from `logged` (one message, at `step`).
pub fn add_diffs(diffs: &mut Diffs, logged: &Msg, live: &Msg, step: u64) {
    for ((name, a), (_, b)) in fields(logged).into_iter().zip(fields(live)) {
        let e = diffs.entry(name.to_string()).or_insert((0.0, 0.0, None));
        let d = (b - a).abs();
        e.0 = e.0.max(d);
        e.1 += d * d;
        if a.to_bits() != b.to_bits() && e.2.is_none() {
            e.2 = Some(step);
        }
    }
}

/// The scenario a replay of `log` runs with `live` (a node name, of the
/// log's run) live, `controller` its controller if given (only a
/// controller has variants), and the ship of the live node. An error says
/// what of that does not fit the log, naming what would.
pub fn live_scenario(
    log: &Log,
    live: &str,
    controller: Option<&str>,
) -> anyhow::Result<(ResolvedScenario, usize)> {
    let mut s = log.scenario.clone();
    let Some(ship) = ship_of_node(&s, live) else {
        bail!(
            "--live: the log's run has no node `{live}` (its nodes: {})",
            node_names(&s).join(", ")
        );
    };
    if let Some(c) = controller {
        if kind_of(live) != "controller" {
            bail!("--live {live}={c}: only a controller has variants");
        }
        s = s.with_ship_controller(ship, c);
    }
    Ok((s, ship))
}

/// Plays `log` (read from `log_path`) back with `live` (a node name)
/// running live as its own process; writes `dir/replay.mcap` and returns
/// the report.
pub fn replay(
    log: &Log,
    log_path: &Path,
    live: &str,
    controller: Option<&str>,
    dir: &Path,
    step_timeout: Duration,
) -> anyhow::Result<ReplayReport> {
    let (s, ship) = live_scenario(log, live, controller)?;
    let logged_controller = log.scenario.ships[ship].controller.clone();
    let is_controller = kind_of(live) == "controller";
    let stage = Stage::new(log, s.clone(), live, dir)?;
    let result = (|| -> anyhow::Result<ReplayReport> {
        let mut alive = stage.start(step_timeout)?;
        let mut diffs = Diffs::new();
        let compared = stage.play(&mut alive, step_timeout, &mut diffs)?;
        let fields = field_diffs(diffs, "", compared);
        Ok(ReplayReport {
            log: log_path.to_path_buf(),
            live_node: live.to_string(),
            live_controller: is_controller.then(|| s.ships[ship].controller.clone()),
            logged_controller,
            steps: s.steps() + 1,
            compared_messages: compared,
            identical: fields.values().all(|f| f.first_diff_step.is_none()),
            fields,
            note: "open loop: the logged nodes do not react to the live node".into(),
        })
    })();
    stage.stop(&result);
    result
}
