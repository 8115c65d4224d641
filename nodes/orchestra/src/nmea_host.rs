//! An NMEA 0183 / AIS bridge as a process of the run: `unrep node nmea
//! --run-id R [--stats FILE]` (docs/hil.md), or `unrep node <ship>.nmea`
//! for the bridge of a ship of a group; a run has one per ship that has a
//! bridge (multi-bridge training: several conning stations, one clock).
//!
//! It follows the plant's and the controller's outputs like an observer
//! (nobody waits for it: it is off the lockstep's critical path) and serves
//! what [`unrep_nmea::Bridge`] makes of them to every device: a TCP server,
//! UDP unicast, a serial device or pty. Lines from devices go through the
//! bridge's checks and helm rule; the orders in force are published on
//! `nmea/held/<bridge>` for the device helm (the controller node of its
//! ship, `controller = "nmea"`). Every sentence both ways goes to the
//! recorder on `nmea/log/<bridge>`, in batches. A step's sentences go out
//! once every ship's plant state of that step is in: the own ship's, then
//! each AIS target's, in the ships' order, so a device sees the ships as
//! they were at one instant and the traffic does not depend on the order
//! the states arrived in.
//!
//! Sockets live on threads of their own; a client that does not read loses
//! its oldest sentences (`[nmea] client_queue`) and never slows anything.
//! A client that floods is cut to [`FLOOD_LINES_PER_S`] lines a second, the
//! rest counted and dropped unread.

use crate::join::{wait_members, wait_start};
use crate::nmea_queue::{add_client, close, push_newest, Greeting, Paced, Queues};
use anyhow::{anyhow, Context};
use std::io::Read;
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use unrep_bus::{Conn, Event, Members, ProcState, COORDINATOR as LAUNCHER, SILENCE};
use unrep_msgs::control::Stop;
use unrep_msgs::{Command, ShipState};
use unrep_nmea::{Bridge, Client, Verdict};
use zenoh::Wait;

/// The member name of the bridge of the two-ship form's receiving ship
/// (a ship's is `<key>.nmea`, [`unrep_msgs::flow::bridge_node`]).
pub const NMEA: &str = "nmea";

/// The file bridge `bridge`'s counts go to in a run's directory
/// (summary.json's `nmea` comes from it): `nmea.json`, `starboard.nmea.json`.
pub fn stats_file(bridge: &str) -> String {
    format!("{bridge}.json")
}

/// Whether `name` is a bridge's member name.
pub fn is_bridge(name: &str) -> bool {
    unrep_msgs::flow::kind_of(name) == NMEA
}

/// States held back until every ship's state of their step is in: at most
/// this many steps past the oldest incomplete one (then what is there goes
/// out, so one lost state cannot stop the bridge).
const HOLD_STEPS: u64 = 40;
/// Lines a client may send in one second of wall time; more are a flood.
pub const FLOOD_LINES_PER_S: u64 = 500;
/// Longest line read from a device before it is cut and refused [bytes].
pub const MAX_LINE: usize = 1024;
/// Lines waiting for the bridge's thread, from every device.
const INBOX: usize = 8192;
/// How often the traffic goes to the recorder, and the stats to their file.
const LOG_EVERY: Duration = Duration::from_millis(100);
const STATS_EVERY: Duration = Duration::from_secs(1);

pub use unrep_recorder::NmeaRecord;

fn wall_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// What the I/O threads count, merged into the stats.
#[derive(Default)]
struct Counters {
    dropped: AtomicU64,
    /// Lines a disconnect cut short (bytes with no line end before it).
    cut: AtomicU64,
    /// Sentences replaced unsent by a newer one of their kind, by kind.
    stale: Mutex<std::collections::BTreeMap<String, u64>>,
    flood: AtomicU64,
    connected: AtomicU64,
    refused: AtomicU64,
}

/// From the I/O threads to the bridge's thread.
enum In {
    Line(Client, Vec<u8>),
    Gone(Client),
}

/// The sockets of the bridge.
struct Io {
    queues: Queues,
    /// What a client gets first when it connects: the supply ship's latest
    /// static data (AIS message 5), so that a display names the target at
    /// once instead of after up to 6 minutes.
    greeting: Greeting,
    udp: Option<(UdpSocket, Vec<SocketAddr>)>,
    counters: Arc<Counters>,
    cap: usize,
}

impl Io {
    fn start(n: &unrep_msgs::config::Nmea, tx: SyncSender<In>) -> anyhow::Result<Io> {
        let io = Io {
            queues: Default::default(),
            greeting: Default::default(),
            udp: None,
            counters: Default::default(),
            cap: n.client_queue,
        };
        let listen: SocketAddr = n.listen.parse().context("nmea.listen")?;
        let l =
            TcpListener::bind(listen).with_context(|| format!("listening on tcp://{listen}"))?;
        tracing::info!("NMEA 0183 on tcp://{listen}");
        io.serve(l, false, n.max_clients, tx.clone());
        let cf = n.command_from.as_str();
        if let Some(port) = cf.strip_prefix("listen:") {
            let a = SocketAddr::new(listen.ip(), port.parse()?);
            let l = TcpListener::bind(a).with_context(|| format!("listening on tcp://{a}"))?;
            io.serve(l, true, 1, tx.clone());
        } else if let Some(a) = cf.strip_prefix("tcp://") {
            io.dial(a.parse()?, tx.clone());
        } else if let Some(port) = cf.strip_prefix("udp:") {
            let a = SocketAddr::new(listen.ip(), port.parse()?);
            let u = UdpSocket::bind(a).with_context(|| format!("binding udp://{a}"))?;
            io.udp_commands(u, tx.clone());
        }
        if let Some(path) = &n.serial {
            io.serial(path, n.baud, tx)?;
        }
        let mut io = io;
        if !n.udp_to.is_empty() {
            let to: Vec<SocketAddr> = n.udp_to.iter().filter_map(|a| a.parse().ok()).collect();
            let bind = if to.iter().all(|a| a.ip().is_loopback()) {
                "127.0.0.1:0"
            } else {
                "0.0.0.0:0"
            };
            io.udp = Some((UdpSocket::bind(bind)?, to));
        }
        Ok(io)
    }

    /// Accepts clients on `l` (at most `max` at once).
    fn serve(&self, l: TcpListener, command_channel: bool, max: usize, tx: SyncSender<In>) {
        let queues = self.queues.clone();
        let greeting = self.greeting.clone();
        let counters = self.counters.clone();
        let live = Arc::new(AtomicU64::new(0));
        std::thread::spawn(move || {
            for s in l.incoming().flatten() {
                if live.load(Ordering::Relaxed) >= max as u64 {
                    counters.refused.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!("refused an NMEA client: {max} connected already");
                    continue;
                }
                let _ = s.set_nodelay(true);
                let peer = s.peer_addr().ok();
                let who = Client {
                    name: peer.map_or("tcp://?".into(), |p| format!("tcp://{p}")),
                    ip: peer.map(|p| p.ip()),
                    command_channel,
                };
                tracing::info!("NMEA client {} connected", who.name);
                counters.connected.fetch_add(1, Ordering::Relaxed);
                let Ok(r) = s.try_clone() else { continue };
                let q = add_client(&queues, &greeting, s);
                live.fetch_add(1, Ordering::Relaxed);
                let (tx, counters, live) = (tx.clone(), counters.clone(), live.clone());
                std::thread::spawn(move || {
                    read_lines(r, &who, &tx, &counters);
                    close(&q);
                    live.fetch_sub(1, Ordering::Relaxed);
                    let _ = tx.send(In::Gone(who));
                });
            }
        });
    }

    /// Connects to a device that serves (`command_from = "tcp://..."`), again every second until it answers.
    fn dial(&self, a: SocketAddr, tx: SyncSender<In>) {
        let queues = self.queues.clone();
        let greeting = self.greeting.clone();
        let counters = self.counters.clone();
        std::thread::spawn(move || loop {
            let Ok(s) = TcpStream::connect_timeout(&a, Duration::from_secs(1)) else {
                std::thread::sleep(Duration::from_secs(1));
                continue;
            };
            let who = Client {
                name: format!("tcp://{a}"),
                ip: Some(a.ip()),
                command_channel: true,
            };
            counters.connected.fetch_add(1, Ordering::Relaxed);
            let Ok(r) = s.try_clone() else { continue };
            let q = add_client(&queues, &greeting, s);
            read_lines(r, &who, &tx, &counters);
            close(&q);
            let _ = tx.send(In::Gone(who));
        });
    }

    /// Commands in UDP datagrams (`command_from = "udp:PORT"`), each sender a client.
    fn udp_commands(&self, u: UdpSocket, tx: SyncSender<In>) {
        let counters = self.counters.clone();
        std::thread::spawn(move || {
            let mut buf = vec![0u8; 65536];
            let mut flood = Flood::default();
            while let Ok((n, from)) = u.recv_from(&mut buf) {
                let who = Client {
                    name: format!("udp://{from}"),
                    ip: Some(from.ip()),
                    command_channel: true,
                };
                for line in buf[..n].split(|b| *b == b'\n').filter(|l| !l.is_empty()) {
                    if flood.over() {
                        counters.flood.fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                    let _ = tx.try_send(In::Line(who.clone(), line.to_vec()));
                }
            }
        });
    }

    /// A serial device or pty, read and written like a client.
    fn serial(&self, path: &Path, baud: Option<u32>, tx: SyncSender<In>) -> anyhow::Result<()> {
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .with_context(|| format!("opening nmea.serial {}", path.display()))?;
        let r = f.try_clone()?;
        add_client(&self.queues, &self.greeting, Paced::new(f, baud));
        let who = Client {
            name: format!("serial:{}", path.display()),
            ip: None,
            command_channel: false,
        };
        let counters = self.counters.clone();
        std::thread::spawn(move || read_lines(r, &who, &tx, &counters));
        Ok(())
    }

    /// Queues `lines` for every client (dropping a slow one's oldest) and sends them by UDP.
    fn broadcast(&self, lines: &[String]) {
        if lines.is_empty() {
            return;
        }
        let statics: Vec<Arc<str>> = lines
            .iter()
            .filter(|l| l.starts_with("!AIVDM,2,"))
            .map(|l| Arc::from(l.as_str()))
            .collect();
        if !statics.is_empty() {
            *self.greeting.lock().expect("greeting") = statics;
        }
        let mut qs = self.queues.lock().expect("queues");
        qs.retain(|q| !q.dead.load(Ordering::Relaxed));
        for q in qs.iter() {
            let mut g = q.lines.lock().expect("queue");
            for l in lines {
                if let Some(kind) = push_newest(&mut g, Arc::from(l.as_str())) {
                    let mut st = self.counters.stale.lock().expect("stale");
                    *st.entry(kind).or_default() += 1;
                }
            }
            while g.len() > self.cap {
                g.pop_front();
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
            }
            q.ready.notify_one();
        }
        if let Some((u, to)) = &self.udp {
            for a in to {
                for l in lines {
                    let _ = u.send_to(l.as_bytes(), a);
                }
            }
        }
    }
}

/// A per-second line budget.
struct Flood {
    second: Instant,
    lines: u64,
}
impl Default for Flood {
    fn default() -> Self {
        Flood {
            second: Instant::now(),
            lines: 0,
        }
    }
}
impl Flood {
    fn over(&mut self) -> bool {
        if self.second.elapsed() >= Duration::from_secs(1) {
            self.second = Instant::now();
            self.lines = 0;
        }
        self.lines += 1;
        self.lines > FLOOD_LINES_PER_S
    }
}

/// Reads CR LF (or LF) lines from a device until it closes: a line longer
/// than [`MAX_LINE`] is cut there (the bridge refuses it as overlong) and
/// the rest of it skipped; past the flood budget lines are counted and dropped.
fn read_lines(mut r: impl Read, who: &Client, tx: &SyncSender<In>, counters: &Counters) {
    let mut buf = [0u8; 4096];
    let mut cur: Vec<u8> = Vec::with_capacity(128);
    let mut skipping = false;
    let mut flood = Flood::default();
    loop {
        let n = match r.read(&mut buf) {
            Ok(0) | Err(_) => {
                if !cur.is_empty() && !skipping {
                    counters.cut.fetch_add(1, Ordering::Relaxed);
                }
                return;
            }
            Ok(n) => n,
        };
        for &b in &buf[..n] {
            if b == b'\n' {
                if !skipping || !cur.is_empty() {
                    let line = std::mem::take(&mut cur);
                    if flood.over() {
                        counters.flood.fetch_add(1, Ordering::Relaxed);
                    } else {
                        match tx.try_send(In::Line(who.clone(), line)) {
                            Ok(()) => {}
                            Err(TrySendError::Full(_)) => {
                                counters.flood.fetch_add(1, Ordering::Relaxed);
                            }
                            Err(TrySendError::Disconnected(_)) => return,
                        }
                    }
                }
                skipping = false;
                continue;
            }
            if skipping {
                continue;
            }
            cur.push(b);
            if cur.len() > MAX_LINE {
                // Sent as it is (the bridge counts it as overlong), the rest skipped.
                let line = std::mem::take(&mut cur);
                let _ = tx.try_send(In::Line(who.clone(), line));
                skipping = true;
            }
        }
    }
}

/// The traffic on its way to the recorder.
struct Traffic {
    batch: Vec<NmeaRecord>,
    last: Instant,
}

impl Traffic {
    fn push(
        &mut self,
        dir: &str,
        t_ns: i64,
        text: &[u8],
        client: Option<&Client>,
        verdict: Option<String>,
    ) {
        let s = String::from_utf8_lossy(&text[..text.len().min(200)]);
        self.batch.push(NmeaRecord {
            dir: dir.into(),
            t_ns,
            wall_unix_ns: wall_ns(),
            text: s.trim_end_matches(['\r', '\n']).to_string(),
            client: client.map(|c| c.name.clone()),
            verdict,
        });
    }
    fn flush(&mut self, conn: &Conn, force: bool) {
        if self.batch.is_empty() || (!force && self.last.elapsed() < LOG_EVERY) {
            return;
        }
        self.last = Instant::now();
        let bytes = serde_json::to_vec(&self.batch).expect("records serialise");
        self.batch.clear();
        if let Err(e) = conn
            .session
            .put(conn.keys.nmea_log(&conn.name), bytes)
            .wait()
        {
            tracing::warn!("the NMEA traffic could not go to the recorder: {e}");
        }
    }
    /// The last of the traffic, then an empty batch: the recorder's sign
    /// that nothing follows (it finishes the log after it).
    fn end(&mut self, conn: &Conn) {
        self.flush(conn, true);
        if let Err(e) = conn
            .session
            .put(conn.keys.nmea_log(&conn.name), b"[]".to_vec())
            .wait()
        {
            tracing::warn!("the end of the NMEA traffic could not go to the recorder: {e}");
        }
    }
}

/// The bridge's counts, with the I/O threads', as summary.json shows them.
fn stats_json(b: &Bridge, c: &Counters) -> serde_json::Value {
    let mut st = b.stats.clone();
    st.dropped_for_slow_clients = c.dropped.load(Ordering::Relaxed);
    st.stale = c.stale.lock().expect("stale").clone();
    st.clients_connected = c.connected.load(Ordering::Relaxed);
    st.clients_refused = c.refused.load(Ordering::Relaxed);
    let flood = c.flood.load(Ordering::Relaxed);
    if flood > 0 {
        st.rejected.insert("flood".into(), flood);
    }
    let cut = c.cut.load(Ordering::Relaxed);
    if cut > 0 {
        st.rejected.insert("cut".into(), cut);
    }
    serde_json::to_value(&st).expect("stats serialise")
}

/// Writes `v` into `path` whole (through a file beside it).
fn write_stats(path: &Path, v: &serde_json::Value) {
    let tmp = path.with_extension("json.partial");
    let ok = std::fs::write(&tmp, serde_json::to_vec_pretty(v).expect("json"))
        .and_then(|_| std::fs::rename(&tmp, path));
    if let Err(e) = ok {
        tracing::warn!("writing {}: {e}", path.display());
    }
}

/// Runs bridge `name` (`nmea`, `<ship>.nmea`) of `run_id` to the end of
/// the run; `stats`: the file its counts go to (summary.json's `nmea`),
/// rewritten every second.
pub fn run(
    run_id: &str,
    cfg: &serde_json::Value,
    stats: Option<&PathBuf>,
    name: &str,
) -> anyhow::Result<()> {
    // The ships (`plant`, `<ship>.plant`) are known with the scenario only: every ship's plant and controller.
    let conn = Conn::open(
        name,
        run_id,
        cfg,
        Some(&["plant", "controller", "$*.plant", "$*.controller"]),
    )?;
    let mut members = Members::default();
    let mut early = Vec::new();
    let Some(start) = wait_start(&conn, &mut members, &mut early)? else {
        return Ok(());
    };
    let s = start.scenario.clone();
    let (own, n) = own_bridge(&s, name)?;
    let (tx, rx) = sync_channel::<In>(INBOX);
    let io = Io::start(&n, tx)?;
    wait_members(&conn, &mut members, &start, &mut early)?;
    let held_port = conn
        .session
        .declare_publisher(conn.keys.nmea_held(name))
        .wait()
        .map_err(|e| anyhow!("declaring nmea/held: {e}"))?;
    let mut b = Bridging::new(&s, own, n, io, rx, held_port);
    for (node, bytes) in early {
        b.feed(&node, &bytes);
    }
    let grace = Duration::from_secs_f64(s.scenario.network.partition_grace_s);
    let mut launcher_heard = Instant::now();
    let mut stats_at = Instant::now();
    loop {
        b.tick(&conn);
        if let Some(path) = stats.filter(|_| stats_at.elapsed() >= STATS_EVERY) {
            stats_at = Instant::now();
            write_stats(path, &stats_json(&b.bridge, &b.io.counters));
        }
        if launcher_heard.elapsed() > grace + SILENCE {
            tracing::warn!("lost the launcher; the bridge stops");
            break;
        }
        match conn.next(Instant::now() + Duration::from_millis(20)) {
            Some(Event::Out { node, bytes }) => b.feed(&node, &bytes),
            Some(Event::Heartbeat { node, .. }) if node == LAUNCHER => {
                launcher_heard = Instant::now()
            }
            Some(Event::Stop(m)) if serde_json::from_slice::<Stop>(&m).is_ok() => break,
            Some(Event::Alive { key, up }) => {
                let who = members.apply(&conn.keys, &key, up);
                if who.as_deref() == Some(LAUNCHER)
                    && !up
                    && members.state(LAUNCHER) == ProcState::Gone
                {
                    break;
                }
            }
            _ => {}
        }
    }
    b.finish(&conn, stats);
    Ok(())
}

/// The ship whose bridge this process is, and its `[nmea]` table.
fn own_bridge(
    s: &unrep_msgs::ResolvedScenario,
    name: &str,
) -> anyhow::Result<(usize, unrep_msgs::config::Nmea)> {
    s.bridges()
        .into_iter()
        .find(|(i, _)| unrep_msgs::flow::bridge_node(s, *i) == name)
        .ok_or_else(|| {
            let names: Vec<&str> = unrep_msgs::flow::bridge_nodes(s)
                .into_iter()
                .map(|(b, _)| b)
                .collect();
            anyhow!("the run has no bridge `{name}` (its bridges: {names:?})")
        })
}

/// The bridge with its sockets, its traffic on the way to the recorder and
/// the latest simulated time it has seen.
struct Bridging<'a> {
    s: unrep_msgs::ResolvedScenario,
    /// The ship the bridge speaks for (its plant and controller); every
    /// other ship's plant is an AIS target.
    own: usize,
    /// The ships with nodes, whose plant states arrive.
    with_nodes: Vec<usize>,
    /// Plant states by step, each ship's, until the step goes out.
    pending: std::collections::BTreeMap<u64, Vec<Option<ShipState>>>,
    /// The next step to go out.
    next: u64,
    bridge: Bridge,
    io: Io,
    rx: Receiver<In>,
    held_port: zenoh::pubsub::Publisher<'a>,
    traffic: Traffic,
    t_ns: i64,
    events_logged: usize,
}

impl<'a> Bridging<'a> {
    /// At the stop: what came before it is still queued (the last steps'
    /// states); the last sentences, the traffic's end, the last counts.
    fn finish(&mut self, conn: &Conn, stats: Option<&PathBuf>) {
        while let Some(ev) = conn.next(Instant::now()) {
            if let Event::Out { node, bytes } = ev {
                self.feed(&node, &bytes);
            }
        }
        self.emit(true);
        self.tick(conn);
        self.traffic.end(conn);
        if let Some(path) = stats {
            write_stats(path, &stats_json(&self.bridge, &self.io.counters));
        }
    }

    fn new(
        s: &unrep_msgs::ResolvedScenario,
        own: usize,
        n: unrep_msgs::config::Nmea,
        io: Io,
        rx: Receiver<In>,
        held_port: zenoh::pubsub::Publisher<'a>,
    ) -> Bridging<'a> {
        Bridging {
            s: s.clone(),
            own,
            with_nodes: (0..s.ships.len())
                .filter(|&i| s.ships[i].has_nodes())
                .collect(),
            pending: Default::default(),
            next: 0,
            bridge: Bridge::for_ship(s, own, n),
            io,
            rx,
            held_port,
            traffic: Traffic {
                batch: vec![],
                last: Instant::now(),
            },
            t_ns: 0,
            events_logged: 0,
        }
    }

    /// An output of the run: a plant's state is held until its step goes
    /// out; the own controller's command is what HTD echoes.
    fn feed(&mut self, node: &str, bytes: &[u8]) {
        let Some(ship) = unrep_msgs::flow::ship_of_node(&self.s, node) else {
            return;
        };
        match unrep_msgs::flow::kind_of(node) {
            "plant" => {
                let Ok(st) = serde_json::from_slice::<ShipState>(bytes) else {
                    return;
                };
                if st.time.step < self.next {
                    return;
                }
                let n = self.s.ships.len();
                self.pending
                    .entry(st.time.step)
                    .or_insert_with(|| vec![None; n])[ship] = Some(st);
                self.emit(false);
            }
            "controller" if ship == self.own => {
                if let Ok(c) = serde_json::from_slice::<Command>(bytes) {
                    self.bridge.on_command(&c);
                }
            }
            _ => {}
        }
    }

    /// Sends every step whose ships' states are all in, in step order (all:
    /// every step held, complete or not); a step more than [`HOLD_STEPS`]
    /// behind the newest goes out with what it has.
    fn emit(&mut self, all: bool) {
        let newest = self.pending.keys().next_back().copied().unwrap_or(0);
        while let Some(entry) = self.pending.first_entry() {
            let (k, states) = (*entry.key(), entry.get());
            let complete = self.with_nodes.iter().all(|&i| states[i].is_some());
            if !(all || complete || k + HOLD_STEPS < newest) {
                break;
            }
            let states = entry.remove();
            self.next = k + 1;
            let mut lines = vec![];
            if let Some(st) = states[self.own] {
                self.t_ns = self.t_ns.max(st.time.t_ns);
                lines.extend(self.bridge.on_plant(&st));
            }
            for (j, st) in states.iter().enumerate() {
                if let (Some(st), true) = (st, j != self.own) {
                    lines.extend(self.bridge.on_target(j, st));
                }
            }
            if let Some(t) = states.iter().flatten().next().map(|x| x.time.t_ns) {
                for l in &lines {
                    self.traffic.push("out", t, l.as_bytes(), None, None);
                }
            }
            self.io.broadcast(&lines);
        }
    }

    /// The devices' lines through the bridge, its new events logged, the traffic sent on.
    fn tick(&mut self, conn: &Conn) {
        take_lines(
            &self.rx,
            &mut self.bridge,
            self.t_ns,
            &mut self.traffic,
            &self.held_port,
        );
        for e in &self.bridge.stats.events[self.events_logged..] {
            tracing::warn!(t_s = e.t_s, "{}: {}", e.event, e.detail);
            let text = format!("{}: {}", e.event, e.detail);
            self.traffic
                .push("event", (e.t_s * 1e9) as i64, text.as_bytes(), None, None);
        }
        self.events_logged = self.bridge.stats.events.len();
        self.traffic.flush(conn, false);
    }
}

/// Every line the devices sent since the last call, through the bridge.
fn take_lines(
    rx: &Receiver<In>,
    bridge: &mut Bridge,
    t_ns: i64,
    traffic: &mut Traffic,
    held_port: &zenoh::pubsub::Publisher<'_>,
) {
    while let Ok(m) = rx.try_recv() {
        match m {
            In::Line(who, line) => {
                let verdict = match bridge.on_line(&who, &line, t_ns) {
                    Verdict::Applied(held) => {
                        let _ = held_port
                            .put(serde_json::to_vec(&held).expect("held"))
                            .wait();
                        "applied".to_string()
                    }
                    Verdict::Ignored => "ignored".into(),
                    Verdict::Rejected(why, detail) => {
                        tracing::info!(client = %who.name, "refused ({}): {detail}", why.name());
                        format!("{}: {detail}", why.name())
                    }
                };
                traffic.push("in", t_ns, &line, Some(&who), Some(verdict));
            }
            In::Gone(who) => {
                tracing::info!("NMEA client {} left", who.name);
                bridge.on_disconnect(&who, t_ns);
            }
        }
    }
}

/// The orders in force as the device helm sees them: updated by a
/// subscriber on `nmea/held/<bridge>` (the controller process of a ship
/// steered by an NMEA device through bridge `bridge`).
pub fn follow_held(
    conn: &Conn,
    bridge: &str,
) -> anyhow::Result<(Arc<Mutex<unrep_nmea::Held>>, zenoh::pubsub::Subscriber<()>)> {
    let held = Arc::new(Mutex::new(unrep_nmea::Held::default()));
    let h = held.clone();
    let sub = conn
        .session
        .declare_subscriber(conn.keys.nmea_held(bridge))
        .callback(move |s| {
            if let Ok(v) = serde_json::from_slice::<unrep_nmea::Held>(&s.payload().to_bytes()) {
                *h.lock().expect("held") = v;
            }
        })
        .wait()
        .map_err(|e| anyhow!("subscribing to nmea/held: {e}"))?;
    Ok((held, sub))
}
