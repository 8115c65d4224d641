//! One zenoh connection of a run's process: its subscriptions feed a single
//! event queue that the process's own thread drains. Callbacks only enqueue
//! (they never block zenoh's threads), so a slow process cannot stall the
//! network; the lockstep data flow bounds how far ahead anyone can get.

use crate::bus::{self, z, Keys, Msg};
use std::collections::{BTreeMap, HashMap};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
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
    ctl: std::cell::RefCell<HashMap<String, zenoh::pubsub::Publisher<'static>>>,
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
        Ok(Conn {
            session,
            keys,
            rx,
            _subs: subs,
            _alive: token,
            name: name.to_string(),
            ctl: Default::default(),
        })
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

    /// A lockstep publisher for `node`'s output, once it has found its subscribers.
    pub fn output_publisher(
        &self,
        node: &str,
    ) -> anyhow::Result<zenoh::pubsub::Publisher<'static>> {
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
}

impl Members {
    /// Applies a liveliness event; returns the node it concerns.
    pub fn apply(&mut self, keys: &Keys, key: &str, up: bool) -> Option<String> {
        let (node, pid, host) = keys.parse_alive(key)?;
        if up {
            self.up.insert(node.clone(), (pid, host));
        } else if self.up.get(&node).map(|(p, _)| *p) == Some(pid) {
            self.up.remove(&node);
        }
        Some(node)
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
    /// A second message for a step already held.
    Duplicate,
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
            if m.contains_key(&t.step) {
                return Err(Reject::Duplicate);
            }
            m.insert(t.step, msg);
            Ok(msg)
        })();
        if r.is_err() {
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
    if count <= 5 || count.is_multiple_of(1000) {
        eprintln!("unrep {who}: ignored a sample on out/{node}: {why:?} ({count} ignored so far)");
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
