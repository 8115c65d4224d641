//! One zenoh connection of a run's process: its subscriptions feed a single
//! event queue that the process's own thread drains. Callbacks only enqueue
//! (they never block zenoh's threads), so a slow process cannot stall the
//! network; the lockstep data flow bounds how far ahead anyone can get.

use crate::bus::{self, z, Heartbeat, Keys, Msg, HEARTBEAT, LAUNCHER, REFETCH_AFTER};
use std::cell::{Cell, RefCell};
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use unrep_msgs::{Clock, StepOutputs};
use zenoh::{sample::SampleKind, Wait};

/// What arrives at a process.
#[derive(Debug)]
pub enum Event {
    /// A node output on `out/<node>`.
    Out {
        node: String,
        bytes: Vec<u8>,
    },
    Start(Vec<u8>),
    Stop(Vec<u8>),
    Grant(Vec<u8>),
    Failed {
        node: String,
        bytes: Vec<u8>,
    },
    /// A liveliness token appeared (`up`) or vanished.
    Alive {
        key: String,
        up: bool,
    },
    /// A process said it is there (`hb/<node>`).
    Heartbeat {
        node: String,
        hb: Heartbeat,
    },
}

/// A process's zenoh session, its subscriptions and its liveliness token.
pub struct Conn {
    pub session: zenoh::Session,
    pub keys: Keys,
    rx: Receiver<Event>,
    _subs: Vec<zenoh::pubsub::Subscriber<()>>,
    _alive: zenoh::liveliness::LivelinessToken,
    pub name: String,
    /// Publishers of control keys, declared on first use.
    ctl: RefCell<HashMap<String, zenoh::pubsub::Publisher<'static>>>,
    tx: Sender<Event>,
    /// The step this process's heartbeats report.
    beat: Arc<AtomicU64>,
    heart: Option<(Sender<()>, std::thread::JoinHandle<()>)>,
    /// When each (node, step) was last asked for again, and how long to wait before the next ask.
    asked: RefCell<HashMap<(String, u64), (Instant, Duration)>>,
    /// How many outputs this process asked for again.
    pub refetched: Cell<u64>,
    /// How many of those asks were answered.
    pub answered: Arc<AtomicU64>,
}

impl Drop for Conn {
    fn drop(&mut self) {
        if let Some((stop, th)) = self.heart.take() {
            drop(stop);
            let _ = th.join();
        }
    }
}

/// Outputs a node keeps for whoever missed them (`hist/<node>`): about
/// 13 minutes at 20 Hz.
pub const HISTORY_LEN: usize = 16_384;

/// A node's published outputs by step (oldest first), shared with its queryable.
type History = Arc<Mutex<VecDeque<(u64, Vec<u8>)>>>;

/// A node's output: its lockstep publisher and the queryable that serves
/// what it published again, so that samples lost in a partition are asked
/// for, not skipped.
pub struct OutputPort {
    publisher: zenoh::pubsub::Publisher<'static>,
    history: History,
    _queryable: zenoh::query::Queryable<()>,
    /// Fault injection (`unrep node --drop-steps`): steps not published,
    /// only kept for the queryable.
    drop_steps: Vec<u64>,
}

impl OutputPort {
    /// Publishes the output of `step` and keeps it for re-requests.
    pub fn publish(&self, step: u64, bytes: Vec<u8>) -> anyhow::Result<()> {
        {
            let mut h = self.history.lock().expect("history lock");
            h.push_back((step, bytes.clone()));
            if h.len() > HISTORY_LEN {
                h.pop_front();
            }
        }
        if self.drop_steps.contains(&step) {
            eprintln!("unrep: fault injection: step {step} not published");
            return Ok(());
        }
        z(self.publisher.put(bytes).wait())
    }
}

/// Waits until `p` knows at least one subscriber of its key, up to `timeout`.
///
/// A zenoh publisher learns which subscribers it can reach only once its
/// declaration has been answered; in client mode (through a router) a put
/// made before that is dropped at the source. Every key a process publishes
/// on has subscribers that joined before the start (their tokens were
/// visible), so once the answer is in, it names all of them.
pub fn wait_matching(p: &zenoh::pubsub::Publisher<'_>, timeout: Duration) -> bool {
    let end = Instant::now() + timeout;
    loop {
        if p.matching_status()
            .wait()
            .map(|m| m.matching())
            .unwrap_or(false)
        {
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

impl Conn {
    /// Opens a session, subscribes to the outputs of `outputs` (or all
    /// outputs when `None`), to the control keys and to liveliness, then
    /// declares this process's token (last, so whoever sees the token can
    /// rely on the subscriptions being in place).
    pub fn open(
        name: &str,
        run_id: &str,
        cfg: &serde_json::Value,
        outputs: Option<&[&str]>,
    ) -> anyhow::Result<Conn> {
        bus::check_run_id(run_id)?;
        let keys = Keys::new(run_id);
        let session = bus::open(cfg)?;
        let (tx, rx) = channel::<Event>();
        let mut subs = Vec::new();
        let out_keys: Vec<String> = match outputs {
            Some(list) => list.iter().map(|n| keys.out(n)).collect(),
            None => vec![keys.out_all()],
        };
        for key in out_keys {
            let (tx, k) = (tx.clone(), keys.clone());
            subs.push(z(session
                .declare_subscriber(key)
                .callback(move |s| {
                    let key = s.key_expr().as_str();
                    if let Some(node) = k.suffix(key, "out") {
                        let _ = tx.send(Event::Out {
                            node: node.to_string(),
                            bytes: s.payload().to_bytes().into_owned(),
                        });
                    }
                })
                .wait())?);
        }
        for (key, kind) in [
            (keys.start(), 0),
            (keys.stop(), 1),
            (keys.failed_all(), 2),
            (keys.grant(), 3),
        ] {
            let (tx, k) = (tx.clone(), keys.clone());
            subs.push(z(session
                .declare_subscriber(key)
                .callback(move |s| {
                    let bytes = s.payload().to_bytes().into_owned();
                    let ev = match kind {
                        0 => Event::Start(bytes),
                        1 => Event::Stop(bytes),
                        3 => Event::Grant(bytes),
                        _ => Event::Failed {
                            node: k
                                .suffix(s.key_expr().as_str(), "ctl/failed")
                                .unwrap_or("?")
                                .to_string(),
                            bytes,
                        },
                    };
                    let _ = tx.send(ev);
                })
                .wait())?);
        }
        {
            let (tx, k) = (tx.clone(), keys.clone());
            let key = if name == LAUNCHER {
                keys.hb_all()
            } else {
                keys.hb(LAUNCHER)
            };
            subs.push(z(session
                .declare_subscriber(key)
                .callback(move |s| {
                    let (Some(node), Ok(hb)) = (
                        k.suffix(s.key_expr().as_str(), "hb"),
                        serde_json::from_slice::<Heartbeat>(&s.payload().to_bytes()),
                    ) else {
                        return;
                    };
                    let _ = tx.send(Event::Heartbeat {
                        node: node.to_string(),
                        hb,
                    });
                })
                .wait())?);
        }
        {
            let tx = tx.clone();
            subs.push(z(session
                .liveliness()
                .declare_subscriber(keys.alive_all())
                .history(true)
                .callback(move |s| {
                    let _ = tx.send(Event::Alive {
                        key: s.key_expr().as_str().to_string(),
                        up: s.kind() == SampleKind::Put,
                    });
                })
                .wait())?);
        }
        let token = z(session
            .liveliness()
            .declare_token(keys.alive(name, std::process::id(), &bus::host_name()))
            .wait())?;
        let beat = Arc::new(AtomicU64::new(0));
        let heart = {
            let (stop, stopped) = channel::<()>();
            let (sess, key, beat) = (session.clone(), keys.hb(name), beat.clone());
            let th = std::thread::Builder::new()
                .name("heartbeat".into())
                .spawn(move || {
                    let Ok(p) = sess
                        .declare_publisher(key)
                        .congestion_control(zenoh::qos::CongestionControl::Drop)
                        .priority(zenoh::qos::Priority::DataHigh)
                        .wait()
                    else {
                        return;
                    };
                    let pid = std::process::id();
                    loop {
                        let hb = Heartbeat {
                            pid,
                            step: beat.load(Ordering::Relaxed),
                        };
                        let _ = p.put(serde_json::to_vec(&hb).unwrap_or_default()).wait();
                        if !matches!(
                            stopped.recv_timeout(HEARTBEAT),
                            Err(RecvTimeoutError::Timeout)
                        ) {
                            break;
                        }
                    }
                })?;
            Some((stop, th))
        };
        Ok(Conn {
            session,
            keys,
            rx,
            _subs: subs,
            _alive: token,
            name: name.to_string(),
            ctl: Default::default(),
            tx,
            beat,
            heart,
            asked: Default::default(),
            refetched: Cell::new(0),
            answered: Default::default(),
        })
    }

    /// The step this process's heartbeats report from now on.
    pub fn set_beat(&self, step: u64) {
        self.beat.store(step, Ordering::Relaxed);
    }

    /// Asks `node` for its output of `step` again (`hist/<node>?step=K`);
    /// the answer arrives as an ordinary [`Event::Out`]. At most once per
    /// [`REFETCH_AFTER`] for the same output.
    pub fn refetch(&self, node: &str, step: u64) {
        let now = Instant::now();
        {
            // Backing off (0.25, 0.5, 1, 2, 2 ... s): a partition must not
            // queue up asks that all come back when it heals.
            let mut asked = self.asked.borrow_mut();
            let key = (node.to_string(), step);
            let wait = match asked.get(&key) {
                Some((t, wait)) if now - *t < *wait => return,
                Some((_, wait)) => (*wait * 2).min(Duration::from_secs(2)),
                None => REFETCH_AFTER,
            };
            if asked.len() > 4096 {
                asked.retain(|_, (t, _)| now - *t < Duration::from_secs(10));
            }
            asked.insert(key, (now, wait));
        }
        let first = self.asked.borrow()[&(node.to_string(), step)].1 == REFETCH_AFTER;
        self.refetched.set(self.refetched.get() + 1);
        let (tx, who, me) = (self.tx.clone(), node.to_string(), self.name.clone());
        let answered = self.answered.clone();
        let r = self
            .session
            .get(format!("{}?step={step}", self.keys.hist(node)))
            .timeout(Duration::from_secs(2))
            .callback(move |reply| {
                if let Ok(s) = reply.result() {
                    let n = answered.fetch_add(1, Ordering::Relaxed) + 1;
                    if first && (n <= 20 || n.is_multiple_of(100)) {
                        eprintln!(
                            "unrep {me}: out/{who} step {step} arrived on asking again ({n} so far)"
                        );
                    }
                    let _ = tx.send(Event::Out {
                        node: who.clone(),
                        bytes: s.payload().to_bytes().into_owned(),
                    });
                }
            })
            .wait();
        if let Err(e) = r {
            eprintln!("unrep {}: asking out/{node} again failed: {e}", self.name);
        }
    }

    /// The next event, waiting until `deadline`; `None` on time-out.
    pub fn next(&self, deadline: Instant) -> Option<Event> {
        let wait = deadline.saturating_duration_since(Instant::now());
        match self.rx.recv_timeout(wait) {
            Ok(e) => Some(e),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => None,
        }
    }

    /// Publishes a control message (on a publisher that has found its subscribers).
    pub fn put(&self, key: String, bytes: Vec<u8>) -> anyhow::Result<()> {
        let mut ctl = self.ctl.borrow_mut();
        if !ctl.contains_key(&key) {
            let p = z(self
                .session
                .declare_publisher(key.clone())
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .priority(zenoh::qos::Priority::RealTime)
                .wait())?;
            wait_matching(&p, Duration::from_secs(2));
            ctl.insert(key.clone(), p);
        }
        z(ctl[&key].put(bytes).wait())
    }

    /// `node`'s output port: the queryable of its history, then the
    /// lockstep publisher, once it has found its subscribers.
    pub fn output_port(&self, node: &str, drop_steps: Vec<u64>) -> anyhow::Result<OutputPort> {
        let history: History = Default::default();
        let h = history.clone();
        let queryable = z(self
            .session
            .declare_queryable(self.keys.hist(node))
            .callback(move |q| {
                let Some(step) = q
                    .parameters()
                    .get("step")
                    .and_then(|x| x.parse::<u64>().ok())
                else {
                    let _ = q.reply_err("expected ?step=K").wait();
                    return;
                };
                let found = {
                    let h = h.lock().expect("history lock");
                    // Steps increase along the ring: a binary search over its index.
                    h.binary_search_by_key(&step, |(s, _)| *s)
                        .ok()
                        .map(|i| h[i].1.clone())
                };
                if let Some(bytes) = found {
                    let _ = q.reply(q.key_expr().clone(), bytes).wait();
                }
            })
            .wait())?;
        Ok(OutputPort {
            publisher: self.output_publisher(node)?,
            history,
            _queryable: queryable,
            drop_steps,
        })
    }

    /// A lockstep publisher for `node`'s output, once it has found its subscribers.
    fn output_publisher(&self, node: &str) -> anyhow::Result<zenoh::pubsub::Publisher<'static>> {
        let p = z(self
            .session
            .declare_publisher(self.keys.out(node))
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .priority(zenoh::qos::Priority::RealTime)
            .express(true)
            .wait())?;
        if !wait_matching(&p, Duration::from_secs(10)) {
            anyhow::bail!("no subscriber of out/{node} within 10 s");
        }
        Ok(p)
    }
}

/// Who is alive, from liveliness events: node -> (pid, host).
#[derive(Debug, Default, Clone)]
pub struct Members {
    pub up: BTreeMap<String, (u32, String)>,
    /// Every process seen, gone or not.
    pub known: BTreeMap<String, (u32, String)>,
}

impl Members {
    /// Applies a liveliness event; returns the node it concerns.
    pub fn apply(&mut self, keys: &Keys, key: &str, up: bool) -> Option<String> {
        let (node, pid, host) = keys.parse_alive(key)?;
        if up {
            self.known.insert(node.clone(), (pid, host.clone()));
            self.up.insert(node.clone(), (pid, host));
        } else if self.up.get(&node).map(|(p, _)| *p) == Some(pid) {
            self.up.remove(&node);
        }
        Some(node)
    }
    /// The state of `node`'s process as seen from here.
    pub fn state(&self, node: &str) -> ProcState {
        match self.known.get(node) {
            Some((pid, host)) => proc_state(*pid, host),
            None => ProcState::Remote,
        }
    }
    pub fn has_all(&self, names: &[String]) -> bool {
        names.iter().all(|n| self.up.contains_key(n))
    }
}

/// Why an output was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// Not JSON of the node's message type.
    Malformed,
    /// Its time stamp is not a step the node runs at (or past the end, or off the clock).
    BadTime,
    /// A second, different message for a step already held.
    Duplicate,
    /// The same message again (a re-request crossed the original): not counted.
    Again,
}

/// Node outputs by producer and step, validated against the run's clock and periods.
#[derive(Debug, Default)]
pub struct Store {
    by_node: HashMap<String, BTreeMap<u64, Msg>>,
    pub rejected: u64,
}

impl Store {
    /// Decodes and keeps an output; reports why it was refused.
    pub fn insert(
        &mut self,
        node: &str,
        bytes: &[u8],
        clock: &Clock,
        period: u64,
        last_step: u64,
    ) -> Result<Msg, Reject> {
        let r = (|| {
            let msg = match Msg::decode(node, bytes) {
                Some(Ok(m)) => m,
                _ => return Err(Reject::Malformed),
            };
            let t = msg.time();
            if t.step > last_step
                || !t.step.is_multiple_of(period)
                || clock.at(t.step).t_ns != t.t_ns
            {
                return Err(Reject::BadTime);
            }
            let m = self.by_node.entry(node.to_string()).or_default();
            if let Some(held) = m.get(&t.step) {
                return Err(if *held == msg {
                    Reject::Again
                } else {
                    Reject::Duplicate
                });
            }
            m.insert(t.step, msg);
            Ok(msg)
        })();
        if matches!(r, Err(e) if e != Reject::Again) {
            self.rejected += 1;
        }
        r
    }
    pub fn get(&self, node: &str, step: u64) -> Option<&Msg> {
        self.by_node.get(node)?.get(&step)
    }
    /// The latest step held for `node`.
    pub fn latest(&self, node: &str) -> Option<u64> {
        self.by_node.get(node)?.keys().next_back().copied()
    }
    /// Forgets `node`'s outputs before `step`.
    pub fn prune(&mut self, node: &str, step: u64) {
        if let Some(m) = self.by_node.get_mut(node) {
            *m = m.split_off(&step);
        }
    }
    /// Fills `out` with the outputs of `nodes` current at step `k` (their
    /// periods in `periods`); `None` if one is missing.
    pub fn assemble(
        &self,
        out: &mut StepOutputs,
        k: u64,
        nodes: &[&str],
        period: impl Fn(&str) -> u64,
    ) -> Option<()> {
        for n in nodes {
            let s = crate::runner::current_step(k, period(n));
            self.get(n, s)?.place(out);
        }
        Some(())
    }
}

/// Log lines for refused samples: the first few in full, then every 1000th.
pub fn log_reject(who: &str, node: &str, why: Reject, count: u64) {
    if why == Reject::Again {
        return;
    }
    if count <= 5 || count.is_multiple_of(1000) {
        eprintln!("unrep {who}: ignored a sample on out/{node}: {why:?} ({count} ignored so far)");
    }
}

/// Which outputs of each node have arrived: a watermark below which all
/// have, and the ones above it. What the recorder asks for again.
#[derive(Debug, Default)]
pub struct Seen {
    by_node: HashMap<String, (u64, BTreeSet<u64>)>,
}

impl Seen {
    /// Notes `step` of `node` (period `period`); false if it was seen already.
    pub fn see(&mut self, node: &str, step: u64, period: u64) -> bool {
        let (next, ahead) = self.by_node.entry(node.to_string()).or_default();
        if step < *next || !ahead.insert(step) {
            return false;
        }
        while ahead.remove(next) {
            *next += period;
        }
        true
    }
    /// The latest step of `node` that has arrived.
    pub fn latest(&self, node: &str) -> Option<u64> {
        let (next, ahead) = self.by_node.get(node)?;
        ahead.last().copied().or_else(|| next.checked_sub(1))
    }
    /// Up to `max` steps of `node` at or before `upto` that have not arrived.
    pub fn missing(&self, node: &str, upto: u64, period: u64, max: usize) -> Vec<u64> {
        let (next, ahead) = self
            .by_node
            .get(node)
            .map(|(n, a)| (*n, Some(a)))
            .unwrap_or((0, None));
        (next..=upto)
            .step_by(period as usize)
            .filter(|s| ahead.is_none_or(|a| !a.contains(s)))
            .take(max)
            .collect()
    }
}

/// What is known of a process from this machine: the run's tokens carry
/// its pid and host name, so a process on this host can be looked at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcState {
    /// On another host: only the network can tell.
    Remote,
    /// On this host, and gone (or a zombie).
    Gone,
    /// On this host, stopped (SIGSTOP, a debugger): hung, not partitioned.
    Stopped,
    Running,
}

/// The state of process `pid` on `host`, from /proc when `host` is this one.
pub fn proc_state(pid: u32, host: &str) -> ProcState {
    if host != bus::host_name() {
        return ProcState::Remote;
    }
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return if cfg!(target_os = "linux") {
            ProcState::Gone
        } else {
            ProcState::Remote
        };
    };
    // "pid (comm) S ...": the state follows the last ')'.
    match stat
        .rsplit(')')
        .next()
        .and_then(|r| r.trim().chars().next())
    {
        Some('Z') | Some('X') => ProcState::Gone,
        Some('T') | Some('t') => ProcState::Stopped,
        _ => ProcState::Running,
    }
}

/// The period of a node in a scenario.
pub fn period_of(s: &unrep_msgs::ResolvedScenario, node: &str) -> u64 {
    let p = &s.scenario.periods;
    (match node {
        "plant" => p.plant,
        "disturbance" => p.disturbance,
        "sensor" => p.sensor,
        "controller" => p.controller,
        _ => 1,
    }) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seen_finds_the_gaps_and_writes_each_output_once() {
        let mut s = Seen::default();
        // Period 2: steps 0, 2, 4, ... ; 4 and 8 lost on the way.
        for k in [0, 2, 6, 10] {
            assert!(s.see("sensor", k, 2));
        }
        assert!(!s.see("sensor", 6, 2), "a second copy is not new");
        assert_eq!(s.latest("sensor"), Some(10));
        assert_eq!(s.missing("sensor", 10, 2, 64), vec![4, 8]);
        assert_eq!(s.missing("sensor", 14, 2, 1), vec![4]);
        assert!(s.see("sensor", 4, 2));
        assert!(s.see("sensor", 8, 2));
        assert_eq!(s.missing("sensor", 10, 2, 64), Vec::<u64>::new());
        assert!(!s.see("sensor", 0, 2), "below the watermark");
        assert_eq!(
            s.missing("plant", 2, 1, 64),
            vec![0, 1, 2],
            "nothing seen yet"
        );
        assert_eq!(s.latest("plant"), None);
    }

    #[test]
    fn the_same_output_twice_is_not_a_refusal() {
        let s = unrep_msgs::config::load_scenario(
            &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../config/scenarios/unrep-calm.toml"),
            None,
            None,
        )
        .unwrap();
        let clock = s.clock();
        let mut m = unrep_msgs::initial_messages(&s).sensor;
        m.time = clock.at(3);
        let bytes = serde_json::to_vec(&m).unwrap();
        let mut store = Store::default();
        assert!(store.insert("sensor", &bytes, &clock, 1, 100).is_ok());
        assert_eq!(
            store.insert("sensor", &bytes, &clock, 1, 100),
            Err(Reject::Again)
        );
        assert_eq!(store.rejected, 0);
        m.sep_lat_ft += 1.0;
        let other = serde_json::to_vec(&m).unwrap();
        assert_eq!(
            store.insert("sensor", &other, &clock, 1, 100),
            Err(Reject::Duplicate)
        );
        assert_eq!(store.rejected, 1);
    }
}
