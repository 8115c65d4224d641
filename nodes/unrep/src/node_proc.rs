//! A node as its own process: `unrep node NAME --run-id R [--zenoh FILE]`.
//!
//! Sequence: open the session and subscriptions, declare the liveliness
//! token, wait for `ctl/start` (which carries the resolved scenario), wait
//! until every member of the run is alive, then for each step the node runs
//! at: wait for the upstream outputs of step k-1, step the (pure) node
//! model, publish. After the last step, wait for `ctl/stop`.

use crate::bus::{Failed, Grant, Start, Stop, LAUNCHER, RECORDER, REFETCH_AFTER, SILENCE};
use crate::net::{log_reject, period_of, Conn, Event, Members, ProcState, Store};
use crate::runner;
use anyhow::{anyhow, bail, Context};
use serde::Serialize;
use std::time::{Duration, Instant};
use unrep_msgs::{initial_messages, Node, ResolvedScenario, StepOutputs, MSGS_VERSION};

/// How long a node waits for the launcher's start.
pub const JOIN_TIMEOUT: Duration = Duration::from_secs(60);

/// Waits for `ctl/start`; outputs that arrive early are kept in `store` later.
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
                Ok(s) if s.msgs_version == MSGS_VERSION => return Ok(Some(s)),
                Ok(s) => bail!(
                    "the launcher speaks message version {}, this node {MSGS_VERSION}",
                    s.msgs_version
                ),
                Err(e) => eprintln!(
                    "unrep {}: ignored a malformed start message: {e}",
                    conn.name
                ),
            },
            Some(Event::Stop(b)) if serde_json::from_slice::<Stop>(&b).is_ok() => return Ok(None),
            Some(Event::Out { node, bytes }) => early.push((node, bytes)),
            Some(Event::Alive { key, up }) => {
                members.apply(&conn.keys, &key, up);
            }
            Some(Event::Failed { .. })
            | Some(Event::Stop(_))
            | Some(Event::Grant(_))
            | Some(Event::Heartbeat { .. }) => {}
        }
    }
}

/// Waits until every member (and the launcher) is alive.
pub fn wait_members(
    conn: &Conn,
    members: &mut Members,
    start: &Start,
    store_early: &mut Vec<(String, Vec<u8>)>,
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
            Some(Event::Out { node, bytes }) => store_early.push((node, bytes)),
            Some(_) => {}
        }
    }
    Ok(())
}

/// Runs a compute node to the end of the run.
fn drive<N>(
    conn: Conn,
    make: impl FnOnce(&ResolvedScenario) -> anyhow::Result<N>,
    input: fn(&StepOutputs) -> N::Input,
    drop_steps: Vec<u64>,
) -> anyhow::Result<()>
where
    N: Node,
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
    let clock = s.clock();
    let last = s.steps();
    let my_period = period_of(s, &name);
    let ups = runner::upstream(&name);
    let input_timeout = Duration::from_millis(start.input_timeout_ms);
    let mut node = make(s)?;
    let port = conn.output_port(&name, drop_steps)?;
    let grace = Duration::from_secs_f64(s.scenario.network.partition_grace_s);
    let mut inbox = Inbox {
        conn: &conn,
        s,
        ups,
        store: Store::default(),
        members,
        granted: None,
        launcher_heard: Instant::now(),
        grace,
    };
    for (n, b) in early {
        inbox.take(Event::Out { node: n, bytes: b }, 0)?;
    }
    let initial = initial_messages(s);
    let mut k = 0;
    while k <= last {
        // Real-time runs: wait until the launcher grants step k.
        conn.set_beat(k);
        if start.realtime.is_some()
            && !inbox.wait(
                k,
                input_timeout,
                |i| i.granted.is_some_and(|g| g >= k),
                |_| vec![],
                |_| {
                    format!(
                        "node `{name}` waited {} s for the grant of step {k}",
                        input_timeout.as_secs_f64()
                    )
                },
            )?
        {
            return Ok(());
        }
        // The outputs current at step k-1 (the initial messages at step 0).
        let mut prev = initial;
        if k > 0 {
            let ready = |i: &Inbox| {
                i.store
                    .assemble(&mut prev.clone(), k - 1, ups, |n| period_of(s, n))
                    .is_some()
            };
            let missing = |i: &Inbox| {
                ups.iter()
                    .map(|u| (*u, runner::current_step(k - 1, period_of(s, u))))
                    .filter(|(u, st)| i.store.get(u, *st).is_none())
                    .collect::<Vec<_>>()
            };
            let why = |i: &Inbox| {
                let missing: Vec<_> = missing(i).into_iter().map(|(u, _)| u).collect();
                format!(
                    "node `{name}` waited {} s at t = {:.2} s (step {k}) for {missing:?}",
                    input_timeout.as_secs_f64(),
                    clock.at(k).t_s()
                )
            };
            if !inbox.wait(k, input_timeout, ready, missing, why)? {
                return Ok(());
            }
            inbox
                .store
                .assemble(&mut prev, k - 1, ups, |n| period_of(s, n));
        }
        let out = match node.step(clock.at(k), &input(&prev)) {
            Ok(o) => o,
            Err(e) => {
                let f = Failed {
                    node: name.clone(),
                    message: e.to_string(),
                };
                let _ = conn.put(conn.keys.failed(&name), serde_json::to_vec(&f)?);
                return Err(anyhow!(e));
            }
        };
        port.publish(k, serde_json::to_vec(&out)?)
            .context("publishing")?;
        if k > 0 {
            for u in ups {
                inbox
                    .store
                    .prune(u, runner::current_step(k - 1, period_of(s, u)));
            }
        }
        k += my_period;
    }
    // Done: wait for the launcher's stop (or its departure), then go on
    // answering re-requests until the recorder has finished (at most 3 s).
    conn.set_beat(last + 1);
    let deadline = Instant::now() + grace + Duration::from_secs(30);
    let mut linger: Option<Instant> = None;
    loop {
        if let Some(until) = linger {
            if Instant::now() >= until || !inbox.members.up.contains_key(RECORDER) {
                return Ok(());
            }
        }
        match conn.next(
            linger
                .unwrap_or(deadline)
                .min(Instant::now() + REFETCH_AFTER),
        ) {
            None if Instant::now() >= deadline => return Ok(()),
            None => {}
            Some(Event::Stop(b)) => {
                if let Ok(st) = serde_json::from_slice::<Stop>(&b) {
                    if !st.ok {
                        eprintln!("unrep {name}: run stopped: {}", st.reason);
                        return Ok(());
                    }
                    linger = Some(Instant::now() + Duration::from_secs(3));
                }
            }
            Some(Event::Alive { key, up }) => {
                let n = inbox.members.apply(&conn.keys, &key, up);
                if n.as_deref() == Some(LAUNCHER)
                    && !up
                    && inbox.members.state(LAUNCHER) == ProcState::Gone
                {
                    return Ok(());
                }
            }
            Some(_) => {}
        }
    }
}

/// What a compute node has received: its upstream outputs, who is alive,
/// how far real-time pacing has granted.
struct Inbox<'a> {
    conn: &'a Conn,
    s: &'a ResolvedScenario,
    ups: &'static [&'static str],
    store: Store,
    members: Members,
    granted: Option<u64>,
    /// When the launcher was last heard (heartbeat or control message).
    launcher_heard: Instant,
    /// The run's partition grace.
    grace: Duration,
}

impl Inbox<'_> {
    /// Takes one event; `Ok(false)` when the launcher has stopped the run.
    fn take(&mut self, ev: Event, k: u64) -> anyhow::Result<bool> {
        let s = self.s;
        match ev {
            Event::Out { node, bytes } if self.ups.contains(&node.as_str()) => {
                if let Err(why) =
                    self.store
                        .insert(&node, &bytes, &s.clock(), period_of(s, &node), s.steps())
                {
                    log_reject(&self.conn.name, &node, why, self.store.rejected);
                }
            }
            Event::Heartbeat { node, .. } if node == LAUNCHER => {
                self.launcher_heard = Instant::now();
            }
            Event::Grant(b) => {
                self.launcher_heard = Instant::now();
                if let Ok(g) = serde_json::from_slice::<Grant>(&b) {
                    self.granted = Some(self.granted.map_or(g.until_step, |x| x.max(g.until_step)));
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
                        bail!(
                            "the launcher left the run at t = {:.2} s",
                            s.clock().at(k).t_s()
                        );
                    }
                    eprintln!(
                        "unrep {}: lost sight of the launcher at t = {:.2} s; waiting up to {:.0} s",
                        self.conn.name,
                        s.clock().at(k).t_s(),
                        self.grace.as_secs_f64()
                    );
                }
            }
            _ => {}
        }
        Ok(true)
    }

    /// Takes events until `ready`; `Ok(false)` if the run was stopped, an
    /// error (`why`) after `timeout`, or when the launcher has not been
    /// heard for longer than the partition grace. Outputs still `missing`
    /// after [`REFETCH_AFTER`] are asked for again.
    fn wait(
        &mut self,
        k: u64,
        timeout: Duration,
        ready: impl Fn(&Self) -> bool,
        missing: impl Fn(&Self) -> Vec<(&'static str, u64)>,
        why: impl Fn(&Self) -> String,
    ) -> anyhow::Result<bool> {
        let since = Instant::now();
        let deadline = since + timeout;
        while !ready(self) {
            let now = Instant::now();
            if now >= deadline {
                bail!("{}", why(self));
            }
            let unheard = now.saturating_duration_since(self.launcher_heard);
            if unheard > self.grace + SILENCE {
                bail!(
                    "node `{}` lost the launcher for {:.1} s at t = {:.2} s (step {k})",
                    self.conn.name,
                    unheard.as_secs_f64(),
                    self.s.clock().at(k).t_s()
                );
            }
            if now - since >= REFETCH_AFTER {
                for (n, st) in missing(self) {
                    self.conn.refetch(n, st);
                }
            }
            if let Some(ev) = self.conn.next(deadline.min(now + REFETCH_AFTER)) {
                if !self.take(ev, k)? {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }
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
) -> anyhow::Result<()> {
    let ups = runner::upstream(name);
    let conn = Conn::open(name, run_id, cfg, Some(ups))?;
    let r = match name {
        "plant" => drive(
            conn,
            |s| Ok(unrep_plant::Plant::new(s)),
            runner::plant_input,
            drop_steps,
        ),
        "disturbance" => drive(
            conn,
            |s| Ok(unrep_disturbance::DisturbanceNode::new(s)),
            runner::disturbance_input,
            drop_steps,
        ),
        "sensor" => drive(
            conn,
            |s| Ok(unrep_sensor::Sensor::new(s)),
            runner::sensor_input,
            drop_steps,
        ),
        "controller" => drive(
            conn,
            |s| unrep_controller::Controller::new(s).map_err(|e| anyhow!(e)),
            runner::controller_input,
            drop_steps,
        ),
        other => bail!(
            "unknown node `{other}` (known: plant, disturbance, sensor, controller, recorder)"
        ),
    };
    r
}
