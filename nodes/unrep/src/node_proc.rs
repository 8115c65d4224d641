//! A node as its own process: `unrep node NAME --run-id R [--zenoh FILE]`.
//!
//! Sequence: open the session and subscriptions, declare the liveliness
//! token, wait for `ctl/start` (which carries the resolved scenario), wait
//! until every member of the run is alive, then for each step the node runs
//! at: wait for the upstream outputs of step k-1, step the (pure) node
//! model, publish. After the last step, wait for `ctl/stop`.

use crate::bus::{Failed, Grant, Start, Stop, LAUNCHER};
use crate::net::{log_reject, period_of, Conn, Event, Members, Store};
use crate::runner;
use anyhow::{anyhow, bail, Context};
use serde::Serialize;
use std::time::{Duration, Instant};
use unrep_msgs::{initial_messages, Node, ResolvedScenario, StepOutputs, MSGS_VERSION};
use zenoh::Wait;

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
            Some(Event::Failed { .. }) | Some(Event::Stop(_)) | Some(Event::Grant(_)) => {}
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
    let publisher = conn.output_publisher(&name)?;
    let mut inbox = Inbox {
        conn: &conn,
        s,
        ups,
        store: Store::default(),
        members,
        granted: None,
    };
    for (n, b) in early {
        inbox.take(Event::Out { node: n, bytes: b }, 0)?;
    }
    let initial = initial_messages(s);
    let mut k = 0;
    while k <= last {
        // Real-time runs: wait until the launcher grants step k.
        if start.realtime.is_some()
            && !inbox.wait(
                k,
                input_timeout,
                |i| i.granted.is_some_and(|g| g >= k),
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
            let why = |i: &Inbox| {
                let missing: Vec<_> = ups
                    .iter()
                    .filter(|u| {
                        i.store
                            .get(u, runner::current_step(k - 1, period_of(s, u)))
                            .is_none()
                    })
                    .collect();
                format!(
                    "node `{name}` waited {} s at t = {:.2} s (step {k}) for {missing:?}",
                    input_timeout.as_secs_f64(),
                    clock.at(k).t_s()
                )
            };
            if !inbox.wait(k, input_timeout, ready, why)? {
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
        crate::bus::z(publisher.put(serde_json::to_vec(&out)?).wait()).context("publishing")?;
        if k > 0 {
            for u in ups {
                inbox
                    .store
                    .prune(u, runner::current_step(k - 1, period_of(s, u)));
            }
        }
        k += my_period;
    }
    // Done: wait for the launcher's stop (or its departure).
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        match conn.next(deadline) {
            None => return Ok(()),
            Some(Event::Stop(b)) => {
                if let Ok(st) = serde_json::from_slice::<Stop>(&b) {
                    if !st.ok {
                        eprintln!("unrep {name}: run stopped: {}", st.reason);
                    }
                    return Ok(());
                }
            }
            Some(Event::Alive { key, up }) => {
                if inbox.members.apply(&conn.keys, &key, up).as_deref() == Some(LAUNCHER) && !up {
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
            Event::Grant(b) => {
                if let Ok(g) = serde_json::from_slice::<Grant>(&b) {
                    self.granted = Some(self.granted.map_or(g.until_step, |x| x.max(g.until_step)));
                }
            }
            Event::Stop(b) if serde_json::from_slice::<Stop>(&b).is_ok() => return Ok(false),
            Event::Alive { key, up } => {
                let gone = self.members.apply(&self.conn.keys, &key, up).as_deref()
                    == Some(LAUNCHER)
                    && !up;
                if gone {
                    bail!(
                        "the launcher left the run at t = {:.2} s",
                        s.clock().at(k).t_s()
                    );
                }
            }
            _ => {}
        }
        Ok(true)
    }

    /// Takes events until `ready`; `Ok(false)` if the run was stopped, an
    /// error (`why`) after `timeout`.
    fn wait(
        &mut self,
        k: u64,
        timeout: Duration,
        ready: impl Fn(&Self) -> bool,
        why: impl Fn(&Self) -> String,
    ) -> anyhow::Result<bool> {
        let deadline = Instant::now() + timeout;
        while !ready(self) {
            match self.conn.next(deadline) {
                None => bail!("{}", why(self)),
                Some(ev) => {
                    if !self.take(ev, k)? {
                        return Ok(false);
                    }
                }
            }
        }
        Ok(true)
    }
}

/// The compute nodes that can run as processes.
pub const COMPUTE: [&str; 4] = unrep_msgs::NODE_NAMES;

/// Runs node `name` of run `run_id` until the run ends.
pub fn run(name: &str, run_id: &str, cfg: &serde_json::Value) -> anyhow::Result<()> {
    let ups = runner::upstream(name);
    let conn = Conn::open(name, run_id, cfg, Some(ups))?;
    let r = match name {
        "plant" => drive(
            conn,
            |s| Ok(unrep_plant::Plant::new(s)),
            runner::plant_input,
        ),
        "disturbance" => drive(
            conn,
            |s| Ok(unrep_disturbance::DisturbanceNode::new(s)),
            runner::disturbance_input,
        ),
        "sensor" => drive(
            conn,
            |s| Ok(unrep_sensor::Sensor::new(s)),
            runner::sensor_input,
        ),
        "controller" => drive(
            conn,
            |s| unrep_controller::Controller::new(s).map_err(|e| anyhow!(e)),
            runner::controller_input,
        ),
        other => bail!(
            "unknown node `{other}` (known: plant, disturbance, sensor, controller, recorder)"
        ),
    };
    r
}
