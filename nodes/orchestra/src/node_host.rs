//! A node as its own process: `unrep node NAME --run-id R [--zenoh FILE]`.
//!
//! Sequence: open the session and subscriptions, declare the liveliness
//! token, wait for `ctl/start` (which carries the resolved scenario), wait
//! until every member of the run is alive, then for each step the node runs
//! at: wait for the upstream outputs of step k-1, step the (pure) node
//! model, publish. After the last step, wait for `ctl/stop`.
//!
//! The per-step logic is [`NodeCore`], which knows nothing of the
//! transport (its tests feed it scripted outputs); the transport loop
//! around it waits on one queue with a deadline. It stays a plain blocking
//! loop, not tokio: it waits on one source only, and every step is on the
//! critical path of the run (docs/performance.md).

use crate::store::{log_reject, Store};
use anyhow::{anyhow, bail, Context};
use serde::Serialize;
use std::time::{Duration, Instant};
use unrep_bus::{
    Conn, Event, Members, OutputPort, ProcState, COORDINATOR as LAUNCHER, REFETCH_AFTER, SILENCE,
};
use unrep_msgs::control::{
    Failed, Grant, NodeSnapshot, Resume, Start, Stop, RECORDER, SNAP_CHECKPOINT, SNAP_END,
    SNAP_STOPPED,
};
use unrep_msgs::flow::{current_step, period_of, ship_of, upstream_in, Msg};
use unrep_msgs::{
    initial_messages, Clock, Node, NodeError, ResolvedScenario, Snapshot, StepOutputs, MSGS_VERSION,
};
use unrep_sim::runner;
use zenoh::Wait;

/// How long a node waits for the launcher's start.
pub const JOIN_TIMEOUT: Duration = Duration::from_secs(60);

/// How a node makes its input from its upstreams' messages (in their order).
pub type ReadInputs<I> = Box<dyn Fn(&[Msg]) -> I + Send>;

/// A compute node's step logic: which inputs it holds, whether step k can
/// be computed, and the output of step k. No transport, no clock.
pub struct NodeCore<N: Node> {
    pub name: String,
    node: N,
    /// The node's input from its upstreams' messages, in `ups` order.
    input: ReadInputs<N::Input>,
    ups: Vec<&'static str>,
    /// The upstreams' periods, in `ups` order.
    periods: Vec<u64>,
    clock: Clock,
    last: u64,
    my_period: u64,
    store: Store,
    /// What the upstreams' messages are at step 0, in `ups` order.
    initial: Vec<Msg>,
    /// The next step to compute.
    pub k: u64,
    /// Real-time runs: the last step granted (None: none yet).
    granted: Option<u64>,
    paced: bool,
    /// Steps between checkpoints, and the next checkpoint's step.
    every: u64,
    next_checkpoint: u64,
}

impl<N: Node + Snapshot> NodeCore<N>
where
    N::Output: Serialize,
{
    /// Node `name` (`node`, reading its input from step outputs with
    /// `input`) of a two-ship run of `s`; `paced`: real-time, compute only
    /// granted steps.
    pub fn new(
        name: &str,
        s: &ResolvedScenario,
        node: N,
        input: fn(&StepOutputs) -> N::Input,
        paced: bool,
    ) -> Self {
        let initial = initial_messages(s);
        let ups = upstream_in(s, name);
        let first = ups
            .iter()
            .map(|u| Msg::of(u, &initial).expect("a compute node"))
            .collect();
        let adapt = move |msgs: &[Msg]| {
            let mut o = initial;
            for m in msgs {
                m.place(&mut o);
            }
            input(&o)
        };
        NodeCore::with_inputs(name, s, node, Box::new(adapt), first, paced)
    }

    /// Node `name` of a group of `s` (docs/group.md): its input from its
    /// upstreams' messages with `input`, each ship's messages at step 0
    /// those of [`unrep_sim::group::member_initial`].
    pub fn group(
        name: &str,
        s: &ResolvedScenario,
        node: N,
        input: fn(&[Msg]) -> N::Input,
        paced: bool,
    ) -> Self {
        let first = upstream_in(s, name)
            .iter()
            .map(|u| {
                let i = s
                    .ships
                    .iter()
                    .position(|x| Some(x.name()) == ship_of(u))
                    .expect("a ship of the group");
                let o = unrep_sim::group::member_initial(s, i);
                Msg::of(u, &o).expect("a compute node")
            })
            .collect();
        NodeCore::with_inputs(name, s, node, Box::new(input), first, paced)
    }

    fn with_inputs(
        name: &str,
        s: &ResolvedScenario,
        node: N,
        input: ReadInputs<N::Input>,
        initial: Vec<Msg>,
        paced: bool,
    ) -> Self {
        let ups = upstream_in(s, name);
        NodeCore {
            name: name.to_string(),
            node,
            input,
            periods: ups.iter().map(|u| period_of(s, u)).collect(),
            ups,
            clock: s.clock(),
            last: s.steps(),
            my_period: period_of(s, name),
            store: Store::default(),
            initial,
            k: 0,
            granted: None,
            paced,
            every: s.checkpoint_steps(),
            next_checkpoint: s.checkpoint_steps(),
        }
    }

    /// Continues a run at `r.step`: the node's state restored from its
    /// snapshot, its upstreams' outputs current at `r.step - 1` held as if
    /// they had just arrived (docs/protocol.md, "Resuming").
    /// At step 0 without a snapshot (a node restarted before its first
    /// checkpoint) the node starts afresh.
    pub fn resume(&mut self, r: &Resume) -> anyhow::Result<()> {
        match r.snapshots.get(&self.name) {
            Some(state) => self.node.restore(state)?,
            None if r.step == 0 => {}
            None => bail!(
                "resuming at step {}: no snapshot of `{}`",
                r.step,
                self.name
            ),
        }
        self.k = r.step.div_ceil(self.my_period) * self.my_period;
        self.next_checkpoint = (r.step / self.every + 1) * self.every;
        for (n, json) in &r.held {
            self.accept(n, json.as_bytes());
        }
        Ok(())
    }

    /// The node's state before step `step` (every step before it computed).
    pub fn snapshot(&self, step: u64, reason: &str) -> NodeSnapshot {
        NodeSnapshot {
            node: self.name.clone(),
            step,
            t_s: self.clock.at(step).t_s(),
            reason: reason.to_string(),
            state: self.node.save(),
        }
    }

    /// The checkpoint due before step k, once: labelled with the latest
    /// checkpoint step at or before k (a node of period p that skips over
    /// it holds the same state there as at k).
    pub fn due_snapshot(&mut self) -> Option<NodeSnapshot> {
        if self.done() || self.k < self.next_checkpoint {
            return None;
        }
        let c = self.k / self.every * self.every;
        self.next_checkpoint = c + self.every;
        Some(self.snapshot(c, SNAP_CHECKPOINT))
    }

    /// The snapshot after the last step computed: at the end of the run
    /// (labelled with the step after the last) or when it was stopped.
    pub fn final_snapshot(&self) -> NodeSnapshot {
        if self.done() {
            self.snapshot(self.last + 1, SNAP_END)
        } else {
            self.snapshot(self.k, SNAP_STOPPED)
        }
    }

    fn period(&self, node: &str) -> u64 {
        self.ups
            .iter()
            .position(|n| *n == node)
            .map_or(1, |i| self.periods[i])
    }

    /// Every step of the run is computed.
    pub fn done(&self) -> bool {
        self.k > self.last
    }

    /// Takes an output of `node` (ignored unless it is an upstream of this one).
    pub fn accept(&mut self, node: &str, bytes: &[u8]) {
        if !self.ups.contains(&node) {
            return;
        }
        let p = self.period(node);
        if let Err(why) = self.store.insert(node, bytes, &self.clock, p, self.last) {
            log_reject(&self.name, node, why, self.store.rejected);
        }
    }

    /// Real-time runs: steps up to `until` may be computed.
    pub fn grant(&mut self, until: u64) {
        self.granted = Some(self.granted.map_or(until, |g| g.max(until)));
    }

    fn granted(&self) -> bool {
        !self.paced || self.granted.is_some_and(|g| g >= self.k)
    }

    /// The upstream outputs step k still lacks, as (node, step): those
    /// current at step k-1 (none at step 0, which reads the initial messages).
    pub fn missing(&self) -> Vec<(&'static str, u64)> {
        if self.k == 0 {
            return vec![];
        }
        self.ups
            .iter()
            .map(|u| (*u, current_step(self.k - 1, self.period(u))))
            .filter(|(u, st)| self.store.get(u, *st).is_none())
            .collect()
    }

    /// Step k can be computed now.
    pub fn ready(&self) -> bool {
        !self.done() && self.granted() && self.missing().is_empty()
    }

    /// Why step k cannot be computed, after waiting `waited`.
    pub fn why_waiting(&self, waited: Duration) -> String {
        if !self.granted() {
            return format!(
                "node `{}` waited {} s for the grant of step {}",
                self.name,
                waited.as_secs_f64(),
                self.k
            );
        }
        let missing: Vec<_> = self.missing().into_iter().map(|(u, _)| u).collect();
        format!(
            "node `{}` waited {} s at t = {:.2} s (step {}) for {missing:?}",
            self.name,
            waited.as_secs_f64(),
            self.clock.at(self.k).t_s(),
            self.k
        )
    }

    /// Computes step k from the outputs current at step k-1 (the initial
    /// messages at step 0): its step and serialized output. Call only when
    /// [`Self::ready`].
    pub fn step(&mut self) -> Result<(u64, Vec<u8>), NodeError> {
        let k = self.k;
        let mut prev = self.initial.clone();
        if k > 0 {
            for (i, u) in self.ups.iter().enumerate() {
                let st = current_step(k - 1, self.periods[i]);
                prev[i] = *self.store.get(u, st).expect("ready: every input is held");
            }
        }
        let out = self.node.step(self.clock.at(k), &(self.input)(&prev))?;
        if k > 0 {
            for (i, u) in self.ups.iter().enumerate() {
                self.store.prune(u, current_step(k - 1, self.periods[i]));
            }
        }
        self.k += self.my_period;
        Ok((k, serde_json::to_vec(&out).expect("node outputs serialise")))
    }

    /// Simulated time of step k [s].
    pub fn t_s(&self) -> f64 {
        self.clock.at(self.k).t_s()
    }
}

/// Waits for `ctl/start`; outputs that arrive early are kept in `early`.
pub fn wait_start(
    conn: &Conn,
    members: &mut Members,
    early: &mut Vec<(String, Vec<u8>)>,
) -> anyhow::Result<Option<Start>> {
    let deadline = Instant::now() + JOIN_TIMEOUT;
    loop {
        match conn.next(deadline) {
            None => bail!(
                "no start from the launcher of run `{}` within {} s",
                conn.keys.run_id(),
                JOIN_TIMEOUT.as_secs()
            ),
            Some(Event::Start(b)) => match serde_json::from_slice::<Start>(&b) {
                // Another member's restart.
                Ok(s) if s.restart_of.as_ref().is_some_and(|n| *n != conn.name) => {}
                Ok(s) if s.msgs_version == MSGS_VERSION => return Ok(Some(s)),
                Ok(s) => bail!(
                    "the launcher speaks message version {}, this node {MSGS_VERSION}",
                    s.msgs_version
                ),
                Err(e) => tracing::warn!("ignored a malformed start message: {e}"),
            },
            Some(Event::Stop(b)) if serde_json::from_slice::<Stop>(&b).is_ok() => return Ok(None),
            Some(Event::Out { node, bytes }) => early.push((node, bytes)),
            Some(Event::Alive { key, up }) => {
                members.apply(&conn.keys, &key, up);
            }
            Some(_) => {}
        }
    }
}

/// Waits until every member (and the launcher) is alive.
pub fn wait_members(
    conn: &Conn,
    members: &mut Members,
    start: &Start,
    early: &mut Vec<(String, Vec<u8>)>,
) -> anyhow::Result<()> {
    let mut need = start.members.clone();
    need.push(LAUNCHER.to_string());
    let deadline = Instant::now() + Duration::from_secs(20);
    while !members.has_all(&need) {
        match conn.next(deadline) {
            None => {
                let missing: Vec<_> = need
                    .iter()
                    .filter(|n| !members.up.contains_key(*n))
                    .collect();
                bail!("members {missing:?} not visible within 20 s");
            }
            Some(Event::Alive { key, up }) => {
                members.apply(&conn.keys, &key, up);
            }
            Some(Event::Out { node, bytes }) => early.push((node, bytes)),
            Some(_) => {}
        }
    }
    Ok(())
}

/// The transport around a [`NodeCore`]: events in, outputs out, and the
/// launcher watched while waiting.
struct Host<'a> {
    conn: &'a Conn,
    members: Members,
    /// When the launcher was last heard (heartbeat or control message).
    launcher_heard: Instant,
    /// The run's partition grace.
    grace: Duration,
    input_timeout: Duration,
    /// A restarted node: up to this step its inputs exist already, so it
    /// asks for them at once.
    eager_until: u64,
}

/// What waiting ended with.
enum Waited {
    Ready,
    /// The launcher stopped the run.
    Stopped,
}

impl Host<'_> {
    /// Takes one event; `Ok(false)` when the launcher has stopped the run.
    fn take<N: Node + Snapshot>(
        &mut self,
        core: &mut NodeCore<N>,
        ev: Event,
    ) -> anyhow::Result<bool>
    where
        N::Output: Serialize,
    {
        match ev {
            Event::Out { node, bytes } => core.accept(&node, &bytes),
            Event::Heartbeat { node, .. } if node == LAUNCHER => {
                self.launcher_heard = Instant::now();
            }
            Event::Grant(b) => {
                self.launcher_heard = Instant::now();
                if let Ok(g) = serde_json::from_slice::<Grant>(&b) {
                    core.grant(g.until_step);
                }
            }
            Event::Stop(b) if serde_json::from_slice::<Stop>(&b).is_ok() => return Ok(false),
            Event::Alive { key, up } => {
                let launcher =
                    self.members.apply(&self.conn.keys, &key, up).as_deref() == Some(LAUNCHER);
                if launcher && !up {
                    // Its process gone from this host: the run is over. Out
                    // of sight on another host: maybe a partition, which
                    // the heartbeats decide.
                    if self.members.state(LAUNCHER) == ProcState::Gone {
                        bail!("the launcher left the run at t = {:.2} s", core.t_s());
                    }
                    tracing::warn!(
                        t_s = core.t_s(),
                        "lost sight of the launcher; waiting up to {:.0} s",
                        self.grace.as_secs_f64()
                    );
                }
            }
            _ => {}
        }
        Ok(true)
    }

    /// Takes events until step k is ready; an error after the input
    /// time-out, or when the launcher has not been heard for longer than the
    /// partition grace. Inputs still missing after [`REFETCH_AFTER`] are
    /// asked for again.
    fn wait<N: Node + Snapshot>(
        &mut self,
        core: &mut NodeCore<N>,
        port: &mut OutputPort,
    ) -> anyhow::Result<Waited>
    where
        N::Output: Serialize,
    {
        let since = Instant::now();
        let deadline = since + self.input_timeout;
        if core.k <= self.eager_until {
            for (n, st) in core.missing() {
                self.conn.refetch(n, st);
            }
        }
        while !core.ready() {
            let now = Instant::now();
            if now >= deadline {
                bail!("{}", core.why_waiting(self.input_timeout));
            }
            let unheard = now.saturating_duration_since(self.launcher_heard);
            if unheard > self.grace + SILENCE {
                bail!(
                    "node `{}` lost the launcher for {:.1} s at t = {:.2} s (step {})",
                    core.name,
                    unheard.as_secs_f64(),
                    core.t_s(),
                    core.k
                );
            }
            if now - since >= REFETCH_AFTER {
                for (n, st) in core.missing() {
                    self.conn.refetch(n, st);
                }
            }
            // Outputs held for the observers go out while this node waits.
            port.flush_due()?;
            let wake = deadline.min(now + REFETCH_AFTER);
            let wake = port.batch_due().map_or(wake, |d| d.min(wake));
            if let Some(ev) = self.conn.next(wake) {
                if !self.take(core, ev)? {
                    return Ok(Waited::Stopped);
                }
            }
        }
        Ok(Waited::Ready)
    }

    /// After the last step: wait for the launcher's stop (or its departure),
    /// then go on answering re-requests until the recorder has finished (at
    /// most 3 s).
    fn linger(&mut self, name: &str) {
        let deadline = Instant::now() + self.grace + Duration::from_secs(30);
        let mut linger: Option<Instant> = None;
        loop {
            if let Some(until) = linger {
                if Instant::now() >= until || !self.members.up.contains_key(RECORDER) {
                    return;
                }
            }
            let wait = linger
                .unwrap_or(deadline)
                .min(Instant::now() + REFETCH_AFTER);
            match self.conn.next(wait) {
                None if Instant::now() >= deadline => return,
                Some(Event::Stop(b)) => match serde_json::from_slice::<Stop>(&b) {
                    Ok(st) if !st.ok => {
                        tracing::info!(node = name, "run stopped: {}", st.reason);
                        return;
                    }
                    Ok(_) => linger = Some(Instant::now() + Duration::from_secs(3)),
                    Err(_) => {}
                },
                Some(Event::Alive { key, up }) => {
                    let n = self.members.apply(&self.conn.keys, &key, up);
                    if n.as_deref() == Some(LAUNCHER)
                        && !up
                        && self.members.state(LAUNCHER) == ProcState::Gone
                    {
                        return;
                    }
                }
                _ => {}
            }
        }
    }
}

/// The node core of a run that `start` begins: resumed (or restarted) from
/// its snapshot when the start says so.
/// How a node's process reads its upstreams: a two-ship node from step
/// outputs, a group's node (docs/group.md) from its upstreams' messages.
pub enum InputOf<I> {
    Outputs(fn(&StepOutputs) -> I),
    Group(fn(&[Msg]) -> I),
}

fn core_of<N>(
    name: &str,
    start: &Start,
    node: N,
    input: InputOf<N::Input>,
) -> anyhow::Result<NodeCore<N>>
where
    N: Node + Snapshot,
    N::Output: Serialize,
{
    let s = &start.scenario;
    let paced = start.realtime.is_some();
    let mut core = match input {
        InputOf::Outputs(f) => NodeCore::new(name, s, node, f, paced),
        InputOf::Group(f) => NodeCore::group(name, s, node, f, paced),
    };
    if let Some(r) = &start.resume {
        core.resume(r)?;
        if start.restart_of.is_some() {
            tracing::info!(
                node = name,
                "restarted: from step {}, catching up to step {}",
                r.step,
                r.catch_up_to
            );
        }
    }
    Ok(core)
}

fn publish_snapshot(
    port: &zenoh::pubsub::Publisher<'_>,
    snap: &NodeSnapshot,
) -> anyhow::Result<()> {
    let bytes = serde_json::to_vec(snap).expect("snapshots serialise");
    port.put(bytes)
        .wait()
        .map_err(|e| anyhow!("publishing a snapshot: {e}"))
}

/// Runs a compute node to the end of the run.
fn drive<N>(
    conn: Conn,
    make: impl FnOnce(&ResolvedScenario) -> anyhow::Result<N>,
    input: InputOf<N::Input>,
    drop_steps: Vec<u64>,
) -> anyhow::Result<()>
where
    N: Node + Snapshot,
    N::Output: Serialize,
{
    let name = conn.name.clone();
    let mut members = Members::default();
    let mut early = Vec::new();
    let Some(start) = wait_start(&conn, &mut members, &mut early)? else {
        return Ok(());
    };
    wait_members(&conn, &mut members, &start, &mut early)?;
    let s = &start.scenario;
    let mut core = core_of(&name, &start, make(s)?, input)?;
    let snaps = conn.snapshot_port(&name)?;
    let put_snapshot = |snap: NodeSnapshot| publish_snapshot(&snaps, &snap);
    // Real-time runs send the observers every output at once (they are
    // not short of CPU, and their pacing counts late steps); the others
    // hold outputs for the observers' batches.
    let batch_wait = match start.realtime {
        Some(_) => Duration::ZERO,
        None => unrep_bus::BATCH_WAIT,
    };
    let mut port = conn.output_port(&name, drop_steps, batch_wait)?;
    let mut host = Host {
        conn: &conn,
        members,
        launcher_heard: Instant::now(),
        grace: Duration::from_secs_f64(s.scenario.network.partition_grace_s),
        input_timeout: Duration::from_millis(start.input_timeout_ms),
        eager_until: start.resume.as_ref().map_or(0, |r| r.catch_up_to),
    };
    for (n, b) in early {
        core.accept(&n, &b);
    }
    let crash_at = crash_injection(&name);
    while !core.done() {
        conn.set_beat(core.k);
        if crash_at == Some(core.k) {
            tracing::error!(node = name, step = core.k, "fault injection: crashing");
            std::process::abort();
        }
        if let Some(snap) = core.due_snapshot() {
            put_snapshot(snap)?;
        }
        if let Waited::Stopped = host.wait(&mut core, &mut port)? {
            port.flush()?;
            put_snapshot(core.final_snapshot())?;
            return Ok(());
        }
        let (k, bytes) = match core.step() {
            Ok(o) => o,
            Err(e) => {
                let f = Failed {
                    node: name.clone(),
                    message: e.to_string(),
                };
                let _ = port.flush();
                let _ = conn.put(conn.keys.failed(&name), serde_json::to_vec(&f)?);
                return Err(anyhow!(e));
            }
        };
        port.publish(k, bytes).context("publishing")?;
    }
    port.flush().context("publishing")?;
    conn.set_beat(s.steps() + 1);
    put_snapshot(core.final_snapshot())?;
    host.linger(&name);
    Ok(())
}

/// Fault injection for tests: `UNREP_CRASH_AT=NODE@STEP` makes node NODE
/// abort before computing step STEP, every time it gets there (restarted
/// processes inherit it).
fn crash_injection(name: &str) -> Option<u64> {
    let v = std::env::var("UNREP_CRASH_AT").ok()?;
    let (node, step) = v.split_once('@')?;
    (node == name).then(|| step.parse().ok()).flatten()
}

/// The compute nodes that can run as processes.
pub const COMPUTE: [&str; 4] = unrep_msgs::NODE_NAMES;

/// Runs node `name` of run `run_id` until the run ends. `drop_steps`:
/// fault injection, outputs not published (only kept for re-requests).
pub fn run(
    name: &str,
    run_id: &str,
    cfg: &serde_json::Value,
    drop_steps: Vec<u64>,
    fmu: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let subs = unrep_msgs::flow::subscriptions(name);
    let subs: Vec<&str> = subs.iter().map(String::as_str).collect();
    let conn = Conn::open_node(name, run_id, cfg, &subs)?;
    if let Some(path) = fmu {
        return run_fmu(conn, name, path, drop_steps);
    }
    if let Some(ship) = unrep_msgs::flow::ship_of(name) {
        return run_group_node(conn, ship.to_string(), drop_steps);
    }
    match name {
        "plant" => drive(
            conn,
            |s| Ok(unrep_plant::Plant::new(s)),
            InputOf::Outputs(runner::plant_input),
            drop_steps,
        ),
        "disturbance" => drive(
            conn,
            |s| Ok(unrep_disturbance::DisturbanceNode::new(s)),
            InputOf::Outputs(runner::disturbance_input),
            drop_steps,
        ),
        "sensor" => drive(
            conn,
            |s| Ok(unrep_sensor::Sensor::new(s)),
            InputOf::Outputs(runner::sensor_input),
            drop_steps,
        ),
        "controller" => {
            // A run steered by an NMEA device: the orders in force come from the bridge.
            let (held, _sub) = crate::nmea_host::follow_held(&conn)?;
            drive(
                conn,
                move |s| AnyController::new(s, held),
                InputOf::Outputs(runner::controller_input),
                drop_steps,
            )
        }
        other => bail!(
            "unknown node `{other}` (known: plant, disturbance, sensor, controller, recorder)"
        ),
    }
}

/// Node `<ship>.<kind>` of a group (docs/group.md): the ship's node model
/// of unrep_sim::group, the same code the in-process group steps.
fn run_group_node(conn: Conn, ship: String, drop_steps: Vec<u64>) -> anyhow::Result<()> {
    use unrep_sim::group::*;
    let kind = unrep_msgs::flow::kind_of(&conn.name).to_string();
    let index = move |s: &ResolvedScenario| {
        s.ships
            .iter()
            .position(|x| x.name() == ship)
            .ok_or_else(|| anyhow!("the run's group has no ship `{ship}`"))
    };
    match kind.as_str() {
        "plant" => drive(
            conn,
            |s| Ok(GroupPlant::new(s, index(s)?)),
            InputOf::Group(GroupPlant::input),
            drop_steps,
        ),
        "disturbance" => drive(
            conn,
            |s| Ok(GroupDisturbance::new(s, index(s)?)),
            InputOf::Group(GroupDisturbance::input),
            drop_steps,
        ),
        "sensor" => drive(
            conn,
            |s| Ok(GroupSensor::new(s, index(s)?)),
            InputOf::Group(GroupSensor::input),
            drop_steps,
        ),
        "controller" => drive(
            conn,
            |s| GroupController::new(s, index(s)?).map_err(|e| anyhow!(e)),
            InputOf::Group(GroupController::input),
            drop_steps,
        ),
        other => bail!("unknown node kind `{other}` (plant, disturbance, sensor, controller)"),
    }
}

/// The controller node of a process: a built-in controller, or the device
/// helm of a run steered through the NMEA bridge (`controller = "nmea"`),
/// which reads the orders in force when it steps.
pub enum AnyController {
    Builtin(Box<unrep_controller::Controller>),
    Device {
        helm: Box<unrep_nmea::DeviceHelm>,
        held: std::sync::Arc<std::sync::Mutex<unrep_nmea::Held>>,
    },
}

impl AnyController {
    fn new(
        s: &ResolvedScenario,
        held: std::sync::Arc<std::sync::Mutex<unrep_nmea::Held>>,
    ) -> anyhow::Result<AnyController> {
        if s.scenario.controller == "nmea" {
            let helm = unrep_nmea::DeviceHelm::new(s).map_err(|e| anyhow!(e))?;
            return Ok(AnyController::Device {
                helm: Box::new(helm),
                held,
            });
        }
        unrep_controller::Controller::new(s)
            .map(|c| AnyController::Builtin(Box::new(c)))
            .map_err(|e| anyhow!(e))
    }
}

impl Node for AnyController {
    const NAME: &'static str = "controller";
    type Input = unrep_msgs::Measurement;
    type Output = unrep_msgs::Command;
    fn step(
        &mut self,
        time: unrep_msgs::SimTime,
        m: &unrep_msgs::Measurement,
    ) -> Result<unrep_msgs::Command, NodeError> {
        match self {
            AnyController::Builtin(c) => c.step(time, m),
            AnyController::Device { helm, held } => {
                let h = held.lock().expect("held orders").clone();
                helm.command(time, m, &h)
            }
        }
    }
}

/// The device helm's snapshot is its own state (helm filters, fallback);
/// the orders in force are the device's, not the node's.
impl Snapshot for AnyController {
    fn save(&self) -> serde_json::Value {
        match self {
            AnyController::Builtin(c) => c.save(),
            AnyController::Device { helm, .. } => serde_json::to_value(helm).expect("plain data"),
        }
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), unrep_msgs::SnapshotError> {
        match self {
            AnyController::Builtin(c) => c.restore(state),
            AnyController::Device { helm, .. } => {
                **helm = unrep_msgs::restore_as("controller", state)?;
                Ok(())
            }
        }
    }
}

/// Runs an FMI 2.0 co-simulation FMU as node `name` (unrep_fmu::host).
fn run_fmu(
    conn: Conn,
    name: &str,
    path: &std::path::Path,
    drop_steps: Vec<u64>,
) -> anyhow::Result<()> {
    use unrep_fmu::host::*;
    let p = path.to_path_buf();
    let err = |e: String| anyhow!(e);
    match name {
        "plant" => drive(
            conn,
            move |s| FmuPlant::load(&p, s).map_err(err),
            InputOf::Outputs(runner::plant_input),
            drop_steps,
        ),
        "disturbance" => drive(
            conn,
            move |s| FmuDisturbance::load(&p, s).map_err(err),
            InputOf::Outputs(runner::disturbance_input),
            drop_steps,
        ),
        "sensor" => drive(
            conn,
            move |s| FmuSensor::load(&p, s).map_err(err),
            InputOf::Outputs(runner::sensor_input),
            drop_steps,
        ),
        "controller" => drive(
            conn,
            move |s| FmuController::load(&p, s).map_err(err),
            InputOf::Outputs(runner::controller_input),
            drop_steps,
        ),
        other => {
            bail!("an FMU cannot be node `{other}` (plant, disturbance, sensor or controller)")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::bytes;

    fn scenario(periods: bool) -> ResolvedScenario {
        let mut s = crate::testing::scenario("unrep-noise", 10.0);
        if periods {
            s.scenario.periods.sensor = 2;
            s.scenario.periods.controller = 4;
        }
        s
    }

    /// The controller fed the sensor's outputs of an in-process run gives
    /// that run's controller outputs, bit for bit, at every step it runs.
    fn replays_the_in_process_controller(periods: bool) {
        let s = scenario(periods);
        let mut r = runner::InProcess::new(&s).unwrap();
        let reference: Vec<StepOutputs> = (0..=s.steps()).map(|_| *r.step().unwrap()).collect();
        let node = unrep_controller::Controller::new(&s).unwrap();
        let mut core = NodeCore::new("controller", &s, node, runner::controller_input, false);
        let ps = period_of(&s, "sensor");
        let mut computed = 0;
        for (k, out) in reference.iter().enumerate() {
            let k = k as u64;
            if k == core.k {
                assert!(
                    core.ready(),
                    "step {k}: {}",
                    core.why_waiting(Duration::ZERO)
                );
                let (step, b) = core.step().unwrap();
                assert_eq!(step, k);
                assert_eq!(b, bytes("controller", out), "step {k}");
                computed += 1;
            }
            // The sensor's output of step k, when it runs then, arrives after the step.
            if k.is_multiple_of(ps) {
                core.accept("sensor", &bytes("sensor", out));
            }
            // Outputs of other nodes are not the controller's business.
            core.accept("plant", &bytes("plant", out));
        }
        assert!(core.done());
        assert_eq!(computed, s.steps() / period_of(&s, "controller") + 1);
    }

    #[test]
    fn a_node_core_reproduces_the_in_process_run() {
        replays_the_in_process_controller(false);
    }

    #[test]
    fn a_node_core_holds_outputs_of_slower_upstreams() {
        replays_the_in_process_controller(true);
    }

    /// Node `name` run alone on an in-process run's outputs: its
    /// checkpoints, then a fresh node resumed from the middle one, whose
    /// outputs from there on are the uninterrupted node's, bit for bit.
    fn resumes_mid_run<N: Node + Snapshot>(
        name: &str,
        make: impl Fn(&ResolvedScenario) -> N,
        input: fn(&StepOutputs) -> N::Input,
    ) where
        N::Output: Serialize,
    {
        let mut s = scenario(true);
        s.scenario.checkpoint.every_s = 0.55; // 11 steps: not a multiple of the periods
        let mut r = runner::InProcess::new(&s).unwrap();
        let reference: Vec<StepOutputs> = (0..=s.steps()).map(|_| *r.step().unwrap()).collect();
        let feed = |core: &mut NodeCore<N>, k: usize| {
            for u in unrep_msgs::NODE_NAMES {
                if (k as u64).is_multiple_of(period_of(&s, u)) {
                    core.accept(u, &bytes(u, &reference[k]));
                }
            }
        };
        let mut a = NodeCore::new(name, &s, make(&s), input, false);
        let mut snaps = vec![];
        for k in 0..reference.len() {
            snaps.extend(a.due_snapshot());
            if k as u64 == a.k {
                a.step().unwrap();
            }
            feed(&mut a, k);
        }
        let steps: Vec<u64> = snaps.iter().map(|n| n.step).collect();
        let every_11: Vec<u64> = (1..=s.steps() / 11).map(|i| 11 * i).collect();
        assert_eq!(steps, every_11, "{name}");
        assert_eq!(a.final_snapshot().step, s.steps() + 1);
        assert_eq!(a.final_snapshot().reason, SNAP_END);
        let snap = &snaps[snaps.len() / 2];
        let c = snap.step;
        let resume = Resume {
            parent: "test".into(),
            step: c,
            // Through JSON text, as it travels.
            snapshots: [(
                name.to_string(),
                serde_json::from_str(&serde_json::to_string(&snap.state).unwrap()).unwrap(),
            )]
            .into(),
            held: unrep_msgs::NODE_NAMES
                .iter()
                .map(|n| {
                    let k = current_step(c - 1, period_of(&s, n)) as usize;
                    let b = bytes(n, &reference[k]);
                    (n.to_string(), String::from_utf8(b).unwrap())
                })
                .collect(),
            catch_up_to: 0,
        };
        let mut b = NodeCore::new(name, &s, make(&s), input, false);
        b.resume(&resume).unwrap();
        assert!(b.k >= c && b.k < c + period_of(&s, name), "{name}: {}", b.k);
        let mut compared = 0;
        for (k, want) in reference.iter().enumerate().skip(c as usize) {
            if k as u64 == b.k {
                assert!(b.ready(), "{name} {k}: {}", b.why_waiting(Duration::ZERO));
                let (step, out) = b.step().unwrap();
                assert_eq!(step, k as u64);
                assert_eq!(
                    String::from_utf8_lossy(&out),
                    String::from_utf8_lossy(&bytes(name, want)),
                    "{name} step {k}"
                );
                compared += 1;
            }
            feed(&mut b, k);
        }
        assert!(b.done());
        assert!(compared >= 5, "{name}: {compared}");
        // A snapshot of another node is refused, naming the node.
        let mut other = resume.clone();
        other.snapshots = [(name.to_string(), serde_json::json!({"nonsense": true}))].into();
        let mut c2 = NodeCore::new(name, &s, make(&s), input, false);
        let e = c2.resume(&other).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }

    #[test]
    fn every_node_core_resumes_from_its_checkpoint_bit_for_bit() {
        resumes_mid_run("plant", unrep_plant::Plant::new, runner::plant_input);
        resumes_mid_run(
            "disturbance",
            unrep_disturbance::DisturbanceNode::new,
            runner::disturbance_input,
        );
        resumes_mid_run("sensor", unrep_sensor::Sensor::new, runner::sensor_input);
        resumes_mid_run(
            "controller",
            |s| unrep_controller::Controller::new(s).unwrap(),
            runner::controller_input,
        );
    }

    #[test]
    fn a_node_core_waits_for_its_inputs_and_its_grant() {
        let s = scenario(false);
        let mut r = runner::InProcess::new(&s).unwrap();
        let o0 = *r.step().unwrap();
        let node = unrep_sensor::Sensor::new(&s);
        let mut core = NodeCore::new("sensor", &s, node, runner::sensor_input, true);
        assert!(!core.ready(), "a paced node waits for its grant");
        assert!(core
            .why_waiting(Duration::from_secs(3))
            .contains("grant of step 0"));
        core.grant(1);
        assert!(core.ready());
        core.step().unwrap();
        assert_eq!(core.missing(), vec![("plant", 0)]);
        let why = core.why_waiting(Duration::from_secs(3));
        assert!(why.contains("step 1") && why.contains("plant"), "{why}");
        // Malformed and off-clock outputs are refused.
        core.accept("plant", b"{not json");
        let mut off = o0.plant;
        off.time.t_ns += 1;
        core.accept("plant", &serde_json::to_vec(&off).unwrap());
        assert!(!core.ready());
        core.accept("plant", &bytes("plant", &o0));
        assert!(core.ready());
        core.step().unwrap();
        assert!(!core.ready(), "step 2 is not granted");
        core.grant(5);
        assert_eq!(core.missing(), vec![("plant", 1)]);
    }
}
