//! A live Foxglove view of a run: a Foxglove WebSocket server (the
//! `foxglove` crate, subprotocol `foxglove.sdk.v1`) that carries the same
//! channels, schemas and JSON bytes as run.mcap, stamped with simulated time,
//! and broadcasts simulated time (the `Time` capability) so the app follows
//! the run's clock rather than its own.
//!
//! Rate: a channel sends at most one simulated instant per
//! [`MIN_INTERVAL`] of wall time (30 Hz); every message of an instant it
//! sends goes out (both transforms of a step, say). At real time every
//! 20 Hz message passes; a lockstep run at 300 times real time is thinned
//! to what a screen shows. Sending never blocks: the server queues per
//! client and drops a slow client's oldest messages, so a viewer that
//! stalls cannot stall the run.

use anyhow::Context as _;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{
    Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Wall time between two instants sent on one channel (30 Hz).
pub const MIN_INTERVAL: Duration = Duration::from_micros(33_333);
/// Default address of `--live`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// One channel to serve: topic, schema name, JSON schema text.
pub struct ChannelSpec {
    pub topic: String,
    pub schema_name: String,
    pub schema: String,
}

impl ChannelSpec {
    /// A log's channel, as the log declares it.
    pub fn of(t: crate::Topic) -> ChannelSpec {
        let (name, schema) = t.schema();
        ChannelSpec {
            topic: t.name().to_string(),
            schema_name: name.to_string(),
            schema,
        }
    }
}

struct Sent {
    at: Instant,
    t_ns: u64,
}

/// Counts subscriptions, so `unrep play --wait` can start on the first.
#[derive(Default)]
struct Subscriptions(AtomicUsize);

impl ServerListener for Subscriptions {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.0.fetch_add(1, Ordering::SeqCst);
    }
}

/// A running live server.
pub struct Live {
    server: WebSocketServerHandle,
    /// The server holds its context weakly: it lives as long as this.
    ctx: Arc<Context>,
    index: BTreeMap<String, usize>,
    channels: Vec<(Arc<RawChannel>, Option<Sent>)>,
    /// The latest simulated time broadcast, and when.
    time: Option<Sent>,
    subscriptions: Arc<Subscriptions>,
    addr: String,
}

/// Splits `HOST:PORT` (the port may be 0: any free one).
pub fn parse_addr(addr: &str) -> anyhow::Result<(String, u16)> {
    let (host, port) = addr
        .rsplit_once(':')
        .with_context(|| format!("live address `{addr}` is not HOST:PORT"))?;
    let port: u16 = port
        .parse()
        .with_context(|| format!("live address `{addr}`: port `{port}` is not a number 0-65535"))?;
    Ok((host.trim_matches(['[', ']']).to_string(), port))
}

impl Live {
    /// Starts serving `channels` on `addr` (`HOST:PORT`).
    pub fn start(addr: &str, channels: &[ChannelSpec]) -> anyhow::Result<Live> {
        let (host, port) = parse_addr(addr)?;
        let ctx = Context::new();
        let subscriptions = Arc::new(Subscriptions::default());
        let server = WebSocketServer::new()
            .name("unrep")
            .bind(host.clone(), port)
            .capabilities([Capability::Time])
            .listener(subscriptions.clone())
            .context(&ctx)
            .start_blocking()
            .with_context(|| format!("starting the live server on {addr}"))?;
        let addr = format!("{host}:{}", server.port());
        let mut live = Live {
            server,
            ctx,
            index: BTreeMap::new(),
            channels: vec![],
            time: None,
            subscriptions,
            addr,
        };
        live.add_channels(channels)?;
        Ok(live)
    }

    /// Serves `channels` too (those it serves already are left as they are):
    /// a recorder starts its server before it knows the run's ships.
    pub fn add_channels(&mut self, channels: &[ChannelSpec]) -> anyhow::Result<()> {
        for c in channels {
            if self.index.contains_key(&c.topic) {
                continue;
            }
            let ch = self
                .ctx
                .channel_builder(c.topic.clone())
                .message_encoding("json")
                .schema(Schema::new(
                    c.schema_name.clone(),
                    "jsonschema",
                    c.schema.clone().into_bytes(),
                ))
                .build_raw()
                .with_context(|| format!("live channel {}", c.topic))?;
            self.index.insert(c.topic.clone(), self.channels.len());
            self.channels.push((ch, None));
        }
        Ok(())
    }

    /// `HOST:PORT` it listens on (the real port when 0 was asked for).
    pub fn addr(&self) -> &str {
        &self.addr
    }

    /// What to open in Foxglove ("Open connection", Foxglove WebSocket).
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Subscriptions made so far, over all clients.
    pub fn subscriptions(&self) -> usize {
        self.subscriptions.0.load(Ordering::SeqCst)
    }

    /// Connected clients.
    pub fn clients(&self) -> usize {
        self.server.client_count()
    }

    /// Sends one message of `topic` at simulated time `t_ns`, unless the
    /// channel sent another instant less than [`MIN_INTERVAL`] ago. With
    /// nobody subscribed it costs a lookup and an atomic load.
    pub fn send(&mut self, topic: &str, t_ns: u64, json: &[u8]) {
        let Some(&i) = self.index.get(topic) else {
            return;
        };
        let (ch, last) = &mut self.channels[i];
        if !ch.has_sinks() {
            return;
        }
        let now = Instant::now();
        if let Some(l) = last {
            if l.t_ns != t_ns && now.duration_since(l.at) < MIN_INTERVAL {
                return;
            }
        }
        *last = Some(Sent { at: now, t_ns });
        ch.log_with_meta(json, PartialMetadata::with_log_time(t_ns));
        self.broadcast_time(now, t_ns);
    }

    /// The viewer's clock: the latest simulated time sent, at most 30 times a second.
    fn broadcast_time(&mut self, now: Instant, t_ns: u64) {
        let due = match &self.time {
            None => true,
            Some(l) => t_ns > l.t_ns && now.duration_since(l.at) >= MIN_INTERVAL,
        };
        if due {
            self.time = Some(Sent { at: now, t_ns });
            self.server.broadcast_time(t_ns);
        }
    }

    /// Closes every connection.
    pub fn stop(self) {
        self.server.stop().wait_blocking();
    }
}
