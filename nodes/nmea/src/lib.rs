//! # unrep-nmea: NMEA 0183 and AIS, pure
//!
//! What a run looks like to marine equipment, and what such equipment may
//! order (docs/hil.md):
//! - [`frame`]: sentence framing and checksum, and why a line is refused;
//! - [`sentences`]: the own ship's RMC, GGA, VTG, ZDA, HDT, THS, ROT, RSA, RPM, MWV and HTD;
//! - [`ais`]: the supply ship as an AIS target (messages 1 and 5);
//! - [`command`]: ROR, HTC, APB, PRC and ETL as orders;
//! - [`device`]: the device helm, the controller node of a run steered by a device;
//! - [`bridge`]: the bridge's schedule, helm rule and counts.
//!
//! No sockets and no clock: `unrep_orchestra::nmea_host` is the transport.

pub mod ais;
pub mod bridge;
pub mod command;
pub mod device;
pub mod frame;
pub mod sentences;

pub use bridge::{Bridge, Client, Stats, Verdict};
pub use device::{DeviceHelm, Held};
