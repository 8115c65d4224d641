//! The NMEA 0183 / AIS bridge's table (docs/hil.md).

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The NMEA 0183 / AIS bridge of a run (docs/hil.md has every sentence).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Nmea {
    /// TCP server for any number of clients, HOST:PORT (loopback unless told otherwise).
    pub listen: String,
    /// UDP unicast destinations of every sentence, HOST:PORT each.
    pub udp_to: Vec<String>,
    /// A serial device or pty (e.g. one end of a socat pair) written and read like a client.
    pub serial: Option<PathBuf>,
    /// The serial line's speed [baud]: the bridge writes it no faster (10
    /// bits a character: 4800 baud carries 480 characters a second, IEC
    /// 61162-1; 38400, IEC 61162-2). None: as fast as the device takes it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baud: Option<u32>,
    /// Talker IDs: GNSS (RMC, GGA, VTG, ZDA), heading (HDT, THS, ROT),
    /// steering (RSA, HTD), engine (RPM), wind (MWV). gpsd 3.22 drops
    /// HE, AG and ER, so the defaults are GP and II.
    pub talker_gnss: String,
    pub talker_heading: String,
    pub talker_steering: String,
    pub talker_engine: String,
    pub talker_wind: String,
    /// Rates by sentence [Hz], overriding the defaults (GNSS 1 Hz, heading 10 Hz, ...).
    pub rates_hz: std::collections::BTreeMap<String, f64>,
    /// `gps` (fix quality 1, mode A: what real receivers send) or
    /// `simulator` (quality 8, mode S: honest, but some devices refuse it).
    pub gnss_quality: String,
    /// A group (docs/group.md): the ship whose sensors the bridge speaks for
    /// (default: the first receiver); every other ship is an AIS target, the
    /// control ship with `supply_mmsi`, ship i (in `[[ship]]` order) with
    /// `supply_mmsi + i + 1`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ship: Option<String>,
    /// The supply ship's AIS identity (its name and dimensions come from its hull file).
    pub supply_mmsi: u32,
    pub supply_call_sign: String,
    pub supply_imo: u32,
    /// AIS ship and cargo type (35: engaged in military operations).
    pub supply_ship_type: u8,
    pub supply_destination: String,
    /// Where a steering device's commands come from: `server` (any client
    /// of the TCP server, by the helm rule below), `listen:PORT` (a TCP port of
    /// its own on the listen host), `tcp://HOST:PORT` (the bridge connects to
    /// the device) or `udp:PORT` (datagrams to that port on the listen host).
    pub command_from: String,
    /// Who may steer: `first` (the first client whose command is valid holds
    /// the helm until it disconnects) or the device's IP address.
    pub device: String,
    /// A steering device silent this long has lost the helm [s of wall
    /// time: a device keeps the wall clock].
    pub silent_after_s: f64,
    /// Before its first command, the device has this long from the start
    /// (it may need an AIS report of the supply ship first: one every 10 s
    /// at up to 14 kn) [s of wall time].
    pub first_command_within_s: f64,
    /// The two limits above in simulated time [s]: times the run's pace
    /// (`--realtime`), written by the launcher into the run's scenario (so
    /// a log's re-run decides silence as the run did). Absent: a run at
    /// real time, where the two clocks agree.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sim_limits_s: Option<(f64, f64)>,
    /// Then: `hold` (the built-in autopilot holds the last heading and the
    /// last engine order, as a marine autopilot does on a steering-data
    /// failure; the default), `fail` (the run fails naming the device) or
    /// `fallback` (the `fallback` controller takes over). Every client is
    /// sent an alarm (ALR) either way.
    pub on_silent: String,
    pub fallback: String,
    /// Speed ordered by a full-ahead engine order (PRC lever 100 %, ETL 05) [kn].
    pub full_ahead_kn: f64,
    /// Sentences kept for a client that does not read them; older ones are dropped.
    pub client_queue: usize,
    /// Clients served at once; more are refused (and counted).
    pub max_clients: usize,
}
impl Default for Nmea {
    fn default() -> Self {
        Nmea {
            listen: "127.0.0.1:10110".into(),
            udp_to: vec![],
            serial: None,
            baud: None,
            talker_gnss: "GP".into(),
            talker_heading: "II".into(),
            talker_steering: "II".into(),
            talker_engine: "II".into(),
            talker_wind: "WI".into(),
            rates_hz: Default::default(),
            gnss_quality: "gps".into(),
            ship: None,
            supply_mmsi: 369_970_187,
            supply_call_sign: "NHJK".into(),
            supply_imo: 0,
            supply_ship_type: 35,
            supply_destination: "UNREP STATION".into(),
            command_from: "server".into(),
            device: "first".into(),
            silent_after_s: 5.0,
            first_command_within_s: 30.0,
            sim_limits_s: None,
            on_silent: "hold".into(),
            fallback: "conning-officer".into(),
            full_ahead_kn: 25.0,
            client_queue: 4096,
            max_clients: 32,
        }
    }
}

/// Sentences the bridge sends and their default rates [Hz] (docs/hil.md).
pub const NMEA_SENTENCES: [(&str, f64); 11] = [
    ("RMC", 1.0),
    ("GGA", 1.0),
    ("VTG", 1.0),
    ("ZDA", 1.0),
    ("HDT", 10.0),
    ("THS", 10.0),
    ("ROT", 10.0),
    ("RSA", 10.0),
    ("RPM", 1.0),
    ("MWV", 1.0),
    ("HTD", 1.0),
];

impl Nmea {
    /// The silence limits in simulated time [s]: (since the last command,
    /// before the first) ([`Nmea::sim_limits_s`]).
    pub fn silence_limits_sim_s(&self) -> (f64, f64) {
        self.sim_limits_s
            .unwrap_or((self.silent_after_s, self.first_command_within_s))
    }

    /// Records the run's pace: the limits in simulated time are the wall
    /// limits times `realtime` (simulated seconds per wall second).
    pub fn pace(&mut self, realtime: f64) {
        self.sim_limits_s = Some((
            self.silent_after_s * realtime,
            self.first_command_within_s * realtime,
        ));
    }
}
