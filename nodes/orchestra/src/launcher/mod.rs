//! `unrep run` over zenoh: spawns every node as its own process, starts the
//! run when all have joined, follows it to the end, and fails (never hangs)
//! when a node crashes, stalls or reports an error.
//!
//! The decisions are the [`machine`]'s; this module is its driver, one
//! tokio event loop that waits on every source at once (zenoh samples,
//! child exits, the machine's next deadline, SIGINT and SIGTERM) and carries
//! out what the machine asks for.

pub mod machine;
pub mod rules;

use crate::children::{Children, Exit, Spawn};
use machine::{Action, Input, Machine, Plan};
pub use machine::{Interrupted, Restart};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tracing_indicatif::span_ext::IndicatifSpanExt;
use unrep_bus::{Conn, Event, Keys, COORDINATOR as LAUNCHER};
use unrep_msgs::control::{Start, Stop, RECORDER};
use unrep_msgs::ResolvedScenario;
use unrep_sim::RunRecord;

/// Options of a zenoh run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Zenoh config of the launcher (JSON5); `None` = embedded peer mode on
    /// loopback. A path with `{node}` is a per-node template: the launcher
    /// reads its own (`launcher`), each spawned node its own.
    pub zenoh: Option<PathBuf>,
    /// Connect endpoints replacing the config's (for the launcher and every spawned node).
    pub connect: Vec<String>,
    pub run_id: Option<String>,
    /// No step completes for this long: the run fails naming the node it waits for.
    pub step_timeout: Duration,
    /// How long to wait for every node to join.
    pub join_timeout: Duration,
    /// Nodes not spawned: the launcher waits for them to be started by hand.
    pub manual: Vec<String>,
    /// Pace simulated time at this factor of wall time (None: as fast as possible).
    pub realtime: Option<f64>,
    /// The recorder also serves the run live to Foxglove on this HOST:PORT.
    pub live: Option<String>,
    /// Continue a logged run from its snapshots (`unrep resume`).
    pub resume: Option<Arc<crate::resume::Continuation>>,
    /// Fail at once when a node's process dies (`--no-restart`) instead of
    /// restarting it (`[restart] max_restarts`).
    pub no_restart: bool,
    /// The local transport of the embedded config (no `zenoh` file).
    pub local: unrep_bus::Local,
    /// Nodes run by an FMI 2.0 co-simulation FMU: (node, FMU file).
    pub fmus: Vec<(String, PathBuf)>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            zenoh: None,
            connect: vec![],
            run_id: None,
            step_timeout: Duration::from_secs(5),
            join_timeout: Duration::from_secs(30),
            manual: vec![],
            realtime: None,
            live: None,
            resume: None,
            no_restart: false,
            local: unrep_bus::Local::Tcp,
            fmus: vec![],
        }
    }
}

/// A process of the run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Process {
    pub node: String,
    pub pid: u32,
    pub host: String,
    /// CPU time (user + system) and peak resident memory of the process at
    /// the end of the run [s, MB] (processes on the launcher's host).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_rss_mb: Option<f64>,
}

/// A completed zenoh run.
pub struct ZenohRun {
    /// The run's figures, ship by ship and pair by pair, and those of its
    /// worst receiver.
    pub record: RunRecord,
    pub processes: Vec<Process>,
    /// The launcher itself, with its CPU time and peak memory.
    pub launcher: Option<Process>,
    pub run_id: String,
    /// Samples on the run's keys that were refused (malformed, off-clock, duplicate).
    pub rejected: u64,
    /// Wall time from the start message to the last step's completion [s].
    pub lockstep_wall_s: f64,
    /// Real-time runs: steps that completed after their wall-clock deadline
    /// (the moment the next step was due).
    pub overruns: Option<u64>,
    /// Real-time runs: the latest completion past a deadline [ms] (0 if none).
    pub max_lateness_ms: Option<f64>,
    /// A signal stopped the run at this step (its results are up to it).
    pub stopped: Option<Interrupted>,
    /// Nodes whose process died and was started again.
    pub restarts: Vec<machine::Restart>,
    /// Batches of outputs the launcher received (the recorder receives the
    /// same): the observers' deliveries.
    pub observer_batches: u64,
}

/// A failed zenoh run: the message names the node and the simulated time.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct RunFailed {
    pub message: String,
}

fn failed(message: impl Into<String>) -> RunFailed {
    RunFailed {
        message: message.into(),
    }
}

/// Runs `s` with every node as its own process. `dir` receives `run.mcap`
/// and `logs/NODE.log` (on failure too: the log is valid up to the failure).
pub fn run(s: &ResolvedScenario, dir: &Path, opts: &Options) -> Result<ZenohRun, RunFailed> {
    let run_id = opts.run_id.clone().unwrap_or_else(|| {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        format!("r{}-{nanos:x}", std::process::id())
    });
    unrep_bus::check_run_id(&run_id).map_err(|e| failed(e.to_string()))?;
    let mut cfg = match &opts.zenoh {
        Some(f) => unrep_bus::read_config(f, LAUNCHER).map_err(|e| failed(format!("{e:#}")))?,
        None => {
            let port = unrep_bus::free_port().map_err(|e| failed(e.to_string()))?;
            unrep_bus::embedded_config_on(port, opts.local)
        }
    };
    if !opts.connect.is_empty() {
        unrep_bus::config::set_connect(&mut cfg, &opts.connect)
            .map_err(|e| failed(format!("{e:#}")))?;
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| failed(format!("starting the event loop: {e}")))?;
    let ctx = Ctx {
        s,
        dir,
        opts,
        run_id: &run_id,
        cfg: &cfg,
    };
    // A template names every node's own config: the children read theirs.
    if let Some(t) = opts
        .zenoh
        .as_ref()
        .filter(|f| unrep_bus::config::is_template(f))
    {
        return rt.block_on(ctx.run(t));
    }
    let child_cfg = std::env::temp_dir().join(format!("unrep-{run_id}-zenoh.json5"));
    std::fs::write(
        &child_cfg,
        serde_json::to_string_pretty(&unrep_bus::child_config(&cfg)).unwrap(),
    )
    .map_err(|e| failed(format!("writing {}: {e}", child_cfg.display())))?;
    let r = rt.block_on(ctx.run(&child_cfg));
    let _ = std::fs::remove_file(&child_cfg);
    r
}

/// One run's fixed context.
struct Ctx<'a> {
    s: &'a ResolvedScenario,
    dir: &'a Path,
    opts: &'a Options,
    run_id: &'a str,
    cfg: &'a serde_json::Value,
}

/// A zenoh event as a machine input (`None`: not the launcher's business).
fn input(keys: &Keys, e: Event) -> Option<Input> {
    Some(match e {
        Event::Out { node, bytes } => Input::Output { node, bytes },
        Event::Snapshot { node, bytes } => Input::Snapshot { node, bytes },
        Event::Failed { node, bytes } => Input::FailureReport { node, bytes },
        Event::Heartbeat { node, hb } => Input::Heartbeat {
            node,
            pid: hb.pid,
            step: hb.step,
        },
        Event::Alive { key, up } => {
            let (node, pid, host) = keys.parse_alive(&key)?;
            if up {
                let instance = keys.parse_instance(&key).to_string();
                Input::MemberUp {
                    node,
                    pid,
                    host,
                    instance,
                }
            } else {
                Input::MemberDown { node, pid }
            }
        }
        Event::Start(_) | Event::Stop(_) | Event::Grant(_) | Event::Finished => return None,
    })
}

fn exit_input(e: Exit) -> Input {
    Input::ChildExit {
        node: e.node,
        status: e.status,
        log_tail: e.log_tail,
    }
}

impl Ctx<'_> {
    fn members(&self) -> Vec<String> {
        let mut m: Vec<String> = unrep_msgs::flow::node_names(self.s)
            .iter()
            .map(|s| s.to_string())
            .collect();
        m.push(RECORDER.to_string());
        m.extend(
            unrep_msgs::flow::bridge_nodes(self.s)
                .into_iter()
                .map(|(b, _)| b.to_string()),
        );
        m
    }

    fn plan(&self) -> Plan {
        let members = self.members();
        Plan {
            run_id: self.run_id.to_string(),
            children: members
                .iter()
                .filter(|n| !self.opts.manual.contains(n))
                .cloned()
                .collect(),
            members,
            step_timeout: self.opts.step_timeout,
            join_timeout: self.opts.join_timeout,
            grace: Duration::from_secs_f64(self.s.scenario.network.partition_grace_s),
            realtime: self.opts.realtime,
            max_restarts: if self.opts.no_restart {
                0
            } else {
                self.s.scenario.restart.max_restarts
            },
        }
    }

    /// Starts every member not started by hand.
    fn spawn_children(
        &self,
        child_cfg: &Path,
        tx: &mpsc::UnboundedSender<Input>,
    ) -> Result<Children, RunFailed> {
        let mut children = Children::default();
        for n in self.plan().children {
            self.spawn(&mut children, &n, 0, child_cfg, tx)?;
        }
        Ok(children)
    }

    /// Starts member `node` (its `attempt`th restart; 0: the first process).
    fn spawn(
        &self,
        children: &mut Children,
        n: &str,
        attempt: u32,
        child_cfg: &Path,
        tx: &mpsc::UnboundedSender<Input>,
    ) -> Result<(), RunFailed> {
        let logs = self.dir.join("logs");
        let exe = std::env::current_exe().map_err(|e| failed(e.to_string()))?;
        let mut extra: Vec<std::ffi::OsString> = vec![];
        if n == RECORDER {
            // Every recorder process of the run writes run.mcap; one whose
            // start is its own restart writes the next part (log_parts).
            extra.extend(["--mcap".into(), self.dir.join("run.mcap").into()]);
            if let Some(addr) = &self.opts.live {
                extra.extend(["--live".into(), addr.into()]);
            }
        }
        if crate::nmea_host::is_bridge(n) {
            extra.extend([
                "--stats".into(),
                self.dir.join(crate::nmea_host::stats_file(n)).into(),
            ]);
        }
        if let Some((_, fmu)) = self.opts.fmus.iter().find(|(node, _)| node == n) {
            extra.extend(["--fmu".into(), fmu.into()]);
        }
        if unrep_bus::config::is_template(child_cfg) && !self.opts.connect.is_empty() {
            extra.extend(["--connect".into(), self.opts.connect.join(",").into()]);
        }
        let sp = Spawn {
            exe: &exe,
            node: n,
            run_id: self.run_id,
            zenoh: child_cfg,
            logs: &logs,
            extra,
            attempt,
        };
        children
            .spawn(sp, tx.clone(), exit_input)
            .map_err(|e| failed(format!("starting node `{n}`: {e}")))
    }

    async fn run(&self, child_cfg: &Path) -> Result<ZenohRun, RunFailed> {
        let (tx, rx) = mpsc::unbounded_channel::<Input>();
        let keys = Keys::new(self.run_id);
        let sink = {
            let (tx, keys) = (tx.clone(), keys.clone());
            Arc::new(move |e| {
                if let Some(i) = input(&keys, e) {
                    let _ = tx.send(i);
                }
            })
        };
        let conn = Conn::open_with(LAUNCHER, self.run_id, self.cfg, None, sink)
            .map_err(|e| failed(format!("{e:#}")))?;
        std::fs::create_dir_all(self.dir.join("logs")).map_err(|e| failed(e.to_string()))?;
        let mut children = self.spawn_children(child_cfg, &tx)?;
        let mut m = Machine::new(
            self.plan(),
            self.s,
            Instant::now(),
            Box::new(unrep_bus::proc_state),
        );
        if let Some(c) = &self.opts.resume {
            m.resume(c.resume.step, c.history())
                .map_err(|e| failed(format!("resuming: {e:#}")))?;
            m.seed_snapshots(&c.resume);
        }
        let span = progress_span(self.s.steps() + 1);
        let mut ev = EventLoop {
            ctx: self,
            conn: &conn,
            rx,
            tx,
            child_cfg,
            span: &span,
            usage: Default::default(),
        };
        ev.run(&mut m, &mut children).await?;
        let usage = ev.usage.take();
        let batches = conn.batches.load(std::sync::atomic::Ordering::Relaxed);
        drop(conn);
        self.recover_log();
        self.result(m, &usage, batches)
    }

    /// A killed recorder leaves an unfinished log: rewrite it into a valid
    /// one. A restarted recorder leaves parts: merge them into run.mcap.
    fn recover_log(&self) {
        let mcap = self.dir.join("run.mcap");
        if mcap.exists() && !unrep_recorder::is_complete(&mcap) {
            let tmp = self.dir.join("run.recovered.mcap");
            match unrep_recorder::recover(&mcap, &tmp) {
                Ok(n) => {
                    let _ = std::fs::rename(&tmp, &mcap);
                    tracing::warn!("run.mcap was unfinished; recovered {n} messages");
                }
                Err(e) => tracing::error!("run.mcap could not be recovered: {e:#}"),
            }
        }
        match crate::log_parts::merge(&mcap) {
            Ok(1) => {}
            Ok(n) => tracing::info!("merged the {n} parts of the log into run.mcap"),
            Err(e) => tracing::error!("the parts of the log could not be merged: {e:#}"),
        }
    }

    fn result(&self, m: Machine, usage: &Usage, batches: u64) -> Result<ZenohRun, RunFailed> {
        if let Some(f) = m.failure {
            return Err(failed(f));
        }
        let processes: Vec<Process> = self
            .members()
            .iter()
            .map(|n| {
                let (pid, host) = m.members.known.get(n).cloned().unwrap_or_default();
                let u = usage.get(n).copied();
                Process {
                    node: n.clone(),
                    pid,
                    host,
                    cpu_s: u.map(|u| u.0),
                    peak_rss_mb: u.map(|u| u.1),
                }
            })
            .collect();
        // The launcher's own figures now, after the log's end-of-run checks:
        // its peak includes them.
        let launcher = unrep_bus::proc_usage(std::process::id()).map(|(cpu_s, rss)| Process {
            node: LAUNCHER.into(),
            pid: std::process::id(),
            host: unrep_bus::host_name(),
            cpu_s: Some(cpu_s),
            peak_rss_mb: Some(rss),
        });
        let lockstep_wall_s = m.lockstep_wall_s();
        let pacing = m.pacing();
        let stopped = m.interrupted.clone();
        let restarts = m.restarts.clone();
        let c = m.completion;
        let rejected = c.rejected();
        let state_hash = c.state_hash();
        let record = c.stats.finish(c.next, state_hash);
        Ok(ZenohRun {
            record,
            processes,
            launcher,
            run_id: self.run_id.to_string(),
            rejected,
            lockstep_wall_s,
            overruns: pacing.map(|p| p.0),
            max_lateness_ms: pacing.map(|p| p.1),
            stopped,
            restarts,
            observer_batches: batches,
        })
    }
}

/// The span whose progress bar the terminal shows (when a tracing-indicatif
/// layer is installed; otherwise its progress calls do nothing).
fn progress_span(len: u64) -> tracing::Span {
    let span = tracing::info_span!("run", indicatif.pb_show = tracing::field::Empty);
    span.pb_set_style(
        &indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    span.pb_set_length(len);
    span
}

/// The launcher's event loop: inputs from every source into the machine,
/// its actions out to zenoh, the children and the terminal.
struct EventLoop<'a> {
    ctx: &'a Ctx<'a>,
    conn: &'a Conn,
    rx: mpsc::UnboundedReceiver<Input>,
    /// Where a respawned child's exit is reported.
    tx: mpsc::UnboundedSender<Input>,
    child_cfg: &'a Path,
    span: &'a tracing::Span,
    /// What each process on this host had used when the run stopped.
    usage: std::cell::RefCell<Usage>,
}

/// CPU time [s] and peak resident memory [MB] by member.
type Usage = std::collections::BTreeMap<String, (f64, f64)>;

impl EventLoop<'_> {
    async fn run(&mut self, m: &mut Machine, children: &mut Children) -> Result<(), RunFailed> {
        use tokio::signal::unix::{signal, SignalKind};
        let sig = |k| signal(k).map_err(|e| failed(format!("installing a signal handler: {e}")));
        let (mut int, mut term) = (sig(SignalKind::interrupt())?, sig(SignalKind::terminate())?);
        let _entered = self.span.enter();
        while !m.is_over() {
            let wake = m.next_wake(Instant::now());
            let input = tokio::select! {
                biased;
                i = self.rx.recv() => i.unwrap_or(Input::Tick),
                _ = int.recv() => Input::Signal("SIGINT".into()),
                _ = term.recv() => Input::Signal("SIGTERM".into()),
                _ = tokio::time::sleep_until(wake.into()) => Input::Tick,
            };
            if let Input::MemberUp { node, instance, .. } = &input {
                // A member of another program (no batches): its every output.
                if let Err(e) = self.conn.follow_unbatched(node, instance) {
                    return Err(failed(format!("following out/{node}: {e:#}")));
                }
            }
            for a in m.handle(Instant::now(), input) {
                if let Some(e) = self.act(m, a, children).await? {
                    // The launcher's own transport failed: the run fails with it.
                    for a in m.fail_now(Instant::now(), e) {
                        self.act(m, a, children).await?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Carries out one action; `Ok(Some(message))` when publishing failed.
    async fn act(
        &self,
        m: &Machine,
        a: Action,
        children: &mut Children,
    ) -> Result<Option<String>, RunFailed> {
        let conn = self.conn;
        match a {
            Action::Start => {
                let start = self.start_message();
                conn.put(conn.keys.start(), serde_json::to_vec(&start).unwrap())
                    .map_err(|e| failed(format!("{e:#}")))?;
                // Said at the end, when its subscribers may be leaving.
                conn.declare_ctl(&conn.keys.finished())
                    .map_err(|e| failed(format!("{e:#}")))?;
                tracing::info!(run_id = self.ctx.run_id, "every member joined; started");
            }
            Action::Grant(until) => {
                let g = unrep_msgs::control::Grant { until_step: until };
                if let Err(e) = conn.put(conn.keys.grant(), serde_json::to_vec(&g).unwrap()) {
                    return Ok(Some(format!("publishing a grant: {e:#}")));
                }
            }
            Action::Refetch { node, step } => conn.refetch(node, step),
            Action::Beat(step) => conn.set_beat(step),
            Action::Progress { done, t_s } => {
                let wall = m.started.map_or(0.0, |t| t.elapsed().as_secs_f64());
                self.span.pb_set_position(done);
                self.span.pb_set_message(&format!(
                    "{t_s:.0} s simulated, {:.0}x real time",
                    t_s / wall.max(1e-9)
                ));
            }
            Action::Notice { warn: true, text } => tracing::warn!("{text}"),
            Action::Notice { warn: false, text } => tracing::info!("{text}"),
            Action::Stop(stop) => {
                self.sample_usage(m);
                self.stop(stop);
            }
            Action::Reap { within } => {
                // The log is finished: lingering nodes may go.
                let _ = conn.put(conn.keys.finished(), b"{}".to_vec());
                children.reap(within).await
            }
            Action::Respawn { node, attempt } => {
                let ctx = self.ctx;
                if let Err(e) = ctx.spawn(children, &node, attempt, self.child_cfg, &self.tx) {
                    return Ok(Some(e.message));
                }
            }
            Action::Restart { node, resume } => {
                let mut start = self.start_message();
                start.resume = Some(resume);
                start.restart_of = Some(node);
                start.stopped = m.stop_message().cloned();
                if let Err(e) = conn.put(conn.keys.start(), serde_json::to_vec(&start).unwrap()) {
                    return Ok(Some(format!("publishing a restart: {e:#}")));
                }
            }
        }
        Ok(None)
    }

    /// What every process on this host has used, just before the stop
    /// (after it, they exit and /proc forgets them).
    fn sample_usage(&self, m: &Machine) {
        let host = unrep_bus::host_name();
        let mut u = self.usage.borrow_mut();
        for (node, (pid, h)) in &m.members.known {
            if *h == host {
                if let Some(x) = unrep_bus::proc_usage(*pid) {
                    u.insert(node.clone(), x);
                }
            }
        }
    }

    fn start_message(&self) -> Start {
        let (s, opts) = (self.ctx.s, self.ctx.opts);
        // A node gives up on an input only well after the launcher would have
        // failed the run (stall or partition): the launcher decides.
        let grace = Duration::from_secs_f64(s.scenario.network.partition_grace_s);
        let input_timeout_ms =
            (opts.step_timeout.as_millis() as u64) * 2 + grace.as_millis() as u64;
        let mut start = Start::new(
            self.ctx.run_id,
            s,
            self.ctx.members(),
            input_timeout_ms,
            opts.realtime,
        );
        start.resume = opts.resume.as_ref().map(|c| c.resume.clone());
        start
    }

    fn stop(&self, stop: Stop) {
        // The failure itself reaches the terminal as the command's error.
        tracing::info!(ok = stop.ok, reason = %stop.reason, "stopping");
        let conn = self.conn;
        let _ = conn.put(conn.keys.stop(), serde_json::to_vec(&stop).unwrap());
    }
}

#[cfg(test)]
mod tests;
