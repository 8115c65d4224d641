//! # unrep-recorder: MCAP logs that open in Foxglove
//!
//! Every message goes in as received (JSON text, `json` message encoding) on a
//! channel per topic with a `jsonschema` schema generated from the message
//! type (schemars). `log_time` and `publish_time` are the simulated time in
//! ns; `sequence` is the step index. A metadata record `unrep.run` carries
//! the resolved scenario, profile, seed, hull file and program version.
//! A `foxglove.LocationFix` channel per ship puts every hull on Foxglove's
//! map, through the run's WGS-84 placement (`unrep_msgs::geo`, the scenario's
//! `[geo]` table), the same positions the NMEA bridge sends.
//!
//! The writer finishes a chunk and hands it to the OS every 2 simulated
//! seconds ([`FLUSH_EVERY_NS`]), so a killed recorder loses at most that
//! much (plus what it had not yet received when it died; a restarted one
//! records it again). Each chunk leaves an index in the writer's memory
//! until the summary is written: a chunk every half second made a 4-hour
//! run's recorder 1.31 times its 15-minute peak, every second 1.21 times
//! (docs/performance.md);
//! [`recover`] rewrites an unfinished file into a valid one.

use anyhow::Context;
use mcap::{records::MessageHeader, records::Metadata, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

pub mod live;
pub mod runlog;
pub mod scene;
pub mod topic;

pub use runlog::{run_metadata, RunLog};
pub use topic::{Topic, CHANNEL_SCHEMA};

pub use unrep_msgs::flow::intern;
pub use unrep_msgs::geo::M_PER_FT;
/// Simulated time between flushes [ns].
pub const FLUSH_EVERY_NS: u64 = 2_000_000_000;

/// One sentence of the traffic, as the recorder logs it (`/nmea/out`,
/// `/nmea/in`, `/nmea/events`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct NmeaRecord {
    /// `out`, `in` or `event`.
    pub dir: String,
    /// Simulated time: the step sent at, or the latest step seen when received [ns].
    pub t_ns: i64,
    /// Wall time, Unix [ns].
    pub wall_unix_ns: i64,
    /// The sentence without CR LF (at most 200 characters of a long line).
    pub text: String,
    /// Who sent it (`in`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub client: Option<String>,
    /// What became of it (`in`): applied, ignored, or the reason it was refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<String>,
}

impl NmeaRecord {
    /// The channel of the record's direction, for the bridge of the ship
    /// with key `key`.
    pub fn topic(&self, key: &'static str) -> Topic {
        match self.dir.as_str() {
            "out" => Topic::NmeaOut(key),
            "in" => Topic::NmeaIn(key),
            _ => Topic::NmeaEvents(key),
        }
    }
}

/// JSON schema of foxglove.LocationFix (the fields Foxglove requires, plus heading).
pub const LOCATION_FIX_SCHEMA: &str = r#"{"title":"foxglove.LocationFix","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"frame_id":{"type":"string"},"latitude":{"type":"number"},"longitude":{"type":"number"},"altitude":{"type":"number"},"position_covariance":{"type":"array","items":{"type":"number"},"minItems":9,"maxItems":9},"position_covariance_type":{"type":"integer","minimum":0,"maximum":3},"heading":{"type":"number","description":"clockwise from north [rad]"}},"required":["timestamp","frame_id","latitude","longitude","altitude","position_covariance","position_covariance_type"]}"#;

/// JSON schema of the lockstep control records.
pub const CONTROL_SCHEMA: &str = r#"{"title":"unrep.Control","type":"object","properties":{"event":{"type":"string","description":"start, join, leave, stop, failed"},"node":{"type":"string"},"detail":{"type":"string"},"step":{"type":"integer"}},"required":["event"]}"#;

/// `foxglove.LocationFix`, written with every plant state (typed, like the transforms).
#[derive(serde::Serialize)]
struct LocationFix<'a> {
    timestamp: scene::Stamp,
    frame_id: &'a str,
    latitude: f64,
    longitude: f64,
    altitude: f64,
    position_covariance: [f64; 9],
    position_covariance_type: u8,
    heading: f64,
}

/// A foxglove.LocationFix message (JSON) for a ship at (north, east) [ft].
pub fn location_fix_json(
    geo: &unrep_msgs::geo::Geo,
    t_ns: i64,
    frame: &str,
    north_ft: f64,
    east_ft: f64,
    heading_rad: f64,
) -> Vec<u8> {
    let (latitude, longitude) = geo.lat_lon_deg(north_ft, east_ft);
    serde_json::to_vec(&LocationFix {
        timestamp: scene::Stamp::of(t_ns),
        frame_id: frame,
        latitude,
        longitude,
        altitude: 0.0,
        position_covariance: [0.0; 9],
        position_covariance_type: 0,
        heading: heading_rad,
    })
    .expect("json")
}

/// A run log's writer on a new file at `path`, its `unrep.run` metadata
/// record written: zstd at level 1 on one thread (zstd's workers, one per
/// core by default, compete with the run's processes for the same cores),
/// 256 KiB chunks.
pub fn open_writer(
    path: &Path,
    metadata: BTreeMap<String, String>,
) -> anyhow::Result<Writer<BufWriter<File>>> {
    let f = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let opts = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .compression_threads(0)
        .chunk_size(Some(256 * 1024));
    let mut w = Writer::with_options(BufWriter::new(f), opts)?;
    w.write_metadata(&Metadata {
        name: "unrep.run".into(),
        metadata,
    })?;
    Ok(w)
}

/// An open run log.
pub struct McapLog {
    w: Writer<BufWriter<File>>,
    channels: BTreeMap<Topic, u16>,
    next_flush_ns: u64,
    messages: u64,
    flushes: u64,
    live: Option<live::Live>,
}

impl McapLog {
    /// Creates `path` with the channels `topics` ([`Topic::of_run`]) and
    /// writes the metadata record.
    pub fn create(
        path: &Path,
        metadata: BTreeMap<String, String>,
        topics: &[Topic],
    ) -> anyhow::Result<McapLog> {
        let mut w = open_writer(path, metadata)?;
        let mut channels = BTreeMap::new();
        let mut schemas = BTreeMap::new();
        for t in topics {
            let (name, schema) = t.schema();
            let sid = match schemas.get(name) {
                Some(id) => *id,
                None => {
                    let id = w.add_schema(name, "jsonschema", schema.as_bytes())?;
                    schemas.insert(name, id);
                    id
                }
            };
            let cid = w.add_channel(sid, t.name(), "json", &BTreeMap::new())?;
            channels.insert(*t, cid);
        }
        Ok(McapLog {
            w,
            channels,
            next_flush_ns: FLUSH_EVERY_NS,
            messages: 0,
            flushes: 0,
            live: None,
        })
    }

    /// Also sends every message written to a live Foxglove server, which
    /// serves the log's channels from now on.
    pub fn with_live(mut self, mut live: live::Live) -> anyhow::Result<McapLog> {
        let channels: Vec<live::ChannelSpec> = self
            .channels
            .keys()
            .map(|t| live::ChannelSpec::of(*t))
            .collect();
        live.add_channels(&channels)?;
        self.live = Some(live);
        Ok(self)
    }

    /// Writes one message; flushes every [`FLUSH_EVERY_NS`] of simulated time.
    pub fn write(&mut self, topic: Topic, step: u64, t_ns: i64, json: &[u8]) -> anyhow::Result<()> {
        let t = t_ns.max(0) as u64;
        self.w.write_to_known_channel(
            &MessageHeader {
                channel_id: self.channels[&topic],
                sequence: step as u32,
                log_time: t,
                publish_time: t,
            },
            json,
        )?;
        self.messages += 1;
        if let Some(l) = &mut self.live {
            l.send(topic.name(), t, json);
        }
        if t >= self.next_flush_ns {
            self.w.flush()?;
            self.flushes += 1;
            self.next_flush_ns = (t / FLUSH_EVERY_NS + 1) * FLUSH_EVERY_NS;
        }
        Ok(())
    }

    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// How many times the writer has handed what it wrote to the OS: all
    /// written before the latest flush is on disk (a killed process's file
    /// holds it).
    pub fn flushes(&self) -> u64 {
        self.flushes
    }

    /// Writes the summary and footer; the file is valid after this.
    pub fn finish(mut self) -> anyhow::Result<u64> {
        self.w.finish()?;
        if let Some(l) = self.live.take() {
            l.stop();
        }
        Ok(self.messages)
    }
}

/// True when `path` is a complete MCAP file (summary and end magic readable).
///
/// Reads the file's tail only (the footer, then the summary section it
/// points to), so that checking a 4-hour log costs kilobytes, not the log.
pub fn is_complete(path: &Path) -> bool {
    summary_section(path)
        .is_some_and(|buf| mcap::read::LinearReader::sans_magic(&buf).all(|r| r.is_ok()))
}

/// The summary section of a finished MCAP file (the records between the
/// summary start its footer names and the footer), read from the file's end.
fn summary_section(path: &Path) -> Option<Vec<u8>> {
    use std::io::{Read, Seek, SeekFrom};
    // The footer record: opcode 0x02, length 20, summary start, summary
    // offset start, summary CRC; then the magic.
    const TAIL: u64 = 1 + 8 + 20 + 8;
    let mut f = File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    if len < TAIL + 8 {
        return None;
    }
    let mut tail = [0u8; TAIL as usize];
    f.seek(SeekFrom::Start(len - TAIL)).ok()?;
    f.read_exact(&mut tail).ok()?;
    if &tail[29..] != mcap::MAGIC || tail[0] != 0x02 || tail[1..9] != 20u64.to_le_bytes() {
        return None;
    }
    let start = u64::from_le_bytes(tail[9..17].try_into().ok()?);
    let footer = len - TAIL;
    if start == 0 || start > footer {
        return None;
    }
    let mut buf = vec![0u8; (footer - start) as usize];
    f.seek(SeekFrom::Start(start)).ok()?;
    f.read_exact(&mut buf).ok()?;
    Some(buf)
}

/// Rewrites a possibly unfinished MCAP file into a valid one: its metadata and
/// every message up to the first damaged record. Returns the number of messages kept.
pub fn recover(input: &Path, output: &Path) -> anyhow::Result<u64> {
    let buf = std::fs::read(input).with_context(|| format!("reading {}", input.display()))?;
    let opts = enumset_ignore_end();
    let mut metadata = Vec::new();
    if let Ok(reader) = mcap::read::LinearReader::new_with_options(&buf, opts) {
        for r in reader {
            match r {
                Ok(mcap::records::Record::Metadata(m)) => metadata.push(m),
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    let tmp = output.with_extension("mcap.partial");
    let mut out = Writer::new(BufWriter::new(File::create(&tmp)?))?;
    for m in &metadata {
        out.write_metadata(m)?;
    }
    let mut n = 0;
    if let Ok(stream) = mcap::MessageStream::new_with_options(&buf, opts) {
        for m in stream {
            match m {
                Ok(m) => {
                    out.write(&m)?;
                    n += 1;
                }
                Err(_) => break,
            }
        }
    }
    out.finish()?;
    drop(out);
    std::fs::rename(&tmp, output)?;
    Ok(n)
}

fn enumset_ignore_end() -> enumset::EnumSet<mcap::read::Options> {
    enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_killed_log_recovers_its_metadata_and_flushed_messages() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.mcap");
        let mut log = McapLog::create(
            &p,
            BTreeMap::from([("k".to_string(), "v".to_string())]),
            &[Topic::Control],
        )
        .unwrap();
        for k in 0..100u64 {
            log.write(
                Topic::Control,
                k,
                k as i64 * 50_000_000,
                br#"{"event":"x"}"#,
            )
            .unwrap();
        }
        // Simulate a kill: the writer is never finished (forget skips Drop's finish).
        std::mem::forget(log);
        assert!(!is_complete(&p));
        let q = dir.path().join("b.mcap");
        let n = recover(&p, &q).unwrap();
        // Flushed at 2 s and 4 s: the messages of steps 0..=80 are on disk.
        assert!(n >= 81, "recovered {n}");
        assert!(is_complete(&q));
        let buf = std::fs::read(&q).unwrap();
        let meta: Vec<_> = mcap::read::LinearReader::new(&buf)
            .unwrap()
            .filter_map(|r| match r.unwrap() {
                mcap::records::Record::Metadata(m) => Some(m),
                _ => None,
            })
            .collect();
        assert_eq!(meta.len(), 1);
        assert_eq!(meta[0].metadata["k"], "v");
    }
}
