//! # unrep-analysis: the analyses over many runs
//!
//! Beneath the command line and above the simulation (`unrep-sim`): a
//! scheduler's worker, a test or a binding calls these without parsing a
//! flag.
//! - [`campaign`]: one scenario over seeds and controllers;
//! - [`sweep`]: hull and scenario fields varied over ranges, each variant re-derived;
//! - [`envelope`]: the UNREP capability envelope by relative wind direction;
//! - [`maneuver`]: turning circle, zig-zag and the IMO MSC.137(76) criteria;
//! - [`figures`] and [`plots`]: the PNG figures;
//! - [`shard`]: the work of a campaign, sweep or envelope split into parts and merged.

pub mod campaign;
pub mod envelope;
pub mod figures;
pub mod maneuver;
pub mod plots;
pub mod shard;
pub mod sweep;
