//! `unrep play RUN.mcap`: a logged run streamed to Foxglove over its
//! WebSocket protocol at X times real time, with simulated time as the
//! clock, as `ros2 bag play` does for a bag. The channels, schemas and
//! bytes are the log's own; the rate limit per channel is the live view's
//! (unrep_recorder::live).

use crate::failure::{bad, Failure};
use anyhow::Context;
use std::path::Path;
use std::time::{Duration, Instant};
use unrep_recorder::live::{ChannelSpec, Live};

/// Every channel of a log with its schema, in the log's order.
fn channels(buf: &[u8], log: &Path) -> Result<Vec<ChannelSpec>, Failure> {
    let summary = mcap::Summary::read(buf)
        .map_err(|e| bad(format!("{}: not an MCAP file: {e}", log.display())))?
        .ok_or_else(|| {
            bad(format!(
                "{}: the log is unfinished (no summary): `unrep recover` it first",
                log.display()
            ))
        })?;
    Ok(summary
        .channels
        .values()
        .map(|c| {
            let (name, text) = c
                .schema
                .as_ref()
                .map_or((String::new(), String::new()), |s| {
                    (
                        s.name.clone(),
                        String::from_utf8_lossy(&s.data).into_owned(),
                    )
                });
            ChannelSpec {
                topic: c.topic.clone(),
                schema_name: name,
                schema: text,
            }
        })
        .collect())
}

/// Plays `log` on `addr` at `rate` times real time; with `wait`, from the
/// first subscription on.
pub fn play(log: &Path, addr: &str, rate: f64, wait: bool) -> Result<(), Failure> {
    let buf = std::fs::read(log).map_err(|e| bad(format!("reading {}: {e}", log.display())))?;
    let specs = channels(&buf, log)?;
    let mut live = Live::start(addr, &specs).map_err(|e| bad(format!("--live: {e:#}")))?;
    eprintln!(
        "playing {} on {} (open it in Foxglove), {rate} x real time",
        log.display(),
        live.url()
    );
    if wait {
        eprintln!("waiting for a client to subscribe");
        while live.subscriptions() == 0 {
            std::thread::sleep(Duration::from_millis(20));
        }
        // Subscriptions of one client arrive together; give the rest a moment.
        std::thread::sleep(Duration::from_millis(300));
    }
    let wall0 = Instant::now();
    let (mut t0, mut n) = (None, 0u64);
    let mut last_ns = 0u64;
    for m in mcap::MessageStream::new(&buf).context("reading the log")? {
        let m = m.context("reading the log")?;
        let t = m.log_time;
        let start = *t0.get_or_insert(t);
        let due = Duration::from_secs_f64(t.saturating_sub(start) as f64 * 1e-9 / rate);
        if let Some(ahead) = due.checked_sub(wall0.elapsed()) {
            std::thread::sleep(ahead);
        }
        live.send(&m.channel.topic, t, &m.data);
        last_ns = last_ns.max(t);
        n += 1;
    }
    eprintln!(
        "played {n} messages, {:.1} s simulated, in {:.1} s",
        last_ns.saturating_sub(t0.unwrap_or(0)) as f64 * 1e-9,
        wall0.elapsed().as_secs_f64()
    );
    // Let the queues drain before the server closes.
    std::thread::sleep(Duration::from_millis(500));
    live.stop();
    Ok(())
}
