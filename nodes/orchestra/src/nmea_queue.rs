//! The NMEA bridge's outgoing side: each client's bounded queue, which
//! keeps only the newest sentence of each kind, and its writer thread (a
//! serial line's paced to its baud rate). Used by [`crate::nmea_host`].

use std::collections::VecDeque;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// A client's outgoing queue: bounded, oldest dropped, and at most one
/// sentence of each kind waiting (newest wins, [`push_newest`]).
pub struct Queue {
    pub lines: Mutex<VecDeque<Arc<str>>>,
    pub ready: Condvar,
    pub dead: AtomicBool,
}

/// Queues `line`; a sentence of its kind still waiting is dropped (its
/// kind returned): a client or line slower than the rate set gets the
/// newest of each kind, never an old one (issue 31). AIS fragments and
/// alarms are never dropped so: a message's fragments belong together,
/// and every alarm is news.
pub fn push_newest(q: &mut VecDeque<Arc<str>>, line: Arc<str>) -> Option<String> {
    let address = line
        .get(..6)
        .filter(|a| a.starts_with('$') && !a.ends_with("ALR"));
    let stale = address.and_then(|a| q.iter().position(|l| l.get(..6) == Some(a)));
    let kind = stale.and_then(|i| q.remove(i)).map(|l| l[3..6].to_string());
    q.push_back(line);
    kind
}

/// A writer no faster than a serial line of `baud` (10 bits a character):
/// the bridge's own pacing, for a pty or a device that takes any rate.
pub struct Paced<W> {
    w: W,
    s_per_char: f64,
    next: Option<Instant>,
}

impl<W: Write> Paced<W> {
    pub fn new(w: W, baud: Option<u32>) -> Paced<W> {
        Paced {
            w,
            s_per_char: baud.map_or(0.0, |b| 10.0 / f64::from(b)),
            next: None,
        }
    }
}

impl<W: Write> Write for Paced<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.write_all(buf)?;
        Ok(buf.len())
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        if self.s_per_char > 0.0 {
            let now = Instant::now();
            let at = self.next.filter(|t| *t > now).unwrap_or(now);
            std::thread::sleep(at - now);
            self.next = Some(at + Duration::from_secs_f64(self.s_per_char * buf.len() as f64));
        }
        self.w.write_all(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Every client's outgoing queue.
pub type Queues = Arc<Mutex<Vec<Arc<Queue>>>>;
pub type Greeting = Arc<Mutex<Vec<Arc<str>>>>;

/// A client's queue, holding `greeting` first, and its writer thread.
pub fn add_client(
    queues: &Queues,
    greeting: &Greeting,
    mut w: impl Write + Send + 'static,
) -> Arc<Queue> {
    let first: VecDeque<Arc<str>> = greeting.lock().expect("greeting").iter().cloned().collect();
    let q = Arc::new(Queue {
        lines: Mutex::new(first),
        ready: Condvar::new(),
        dead: AtomicBool::new(false),
    });
    queues.lock().expect("queues").push(q.clone());
    let q2 = q.clone();
    std::thread::spawn(move || loop {
        let line = {
            let mut g = q2.lines.lock().expect("queue");
            while g.is_empty() && !q2.dead.load(Ordering::Relaxed) {
                g = q2.ready.wait(g).expect("queue");
            }
            match g.pop_front() {
                Some(l) => l,
                None => return,
            }
        };
        if w.write_all(line.as_bytes()).is_err() {
            q2.dead.store(true, Ordering::Relaxed);
            return;
        }
    });
    q
}

/// A client is gone: its writer thread ends.
pub fn close(q: &Queue) {
    q.dead.store(true, Ordering::Relaxed);
    q.ready.notify_all();
}
