//! How a run is stepped, networked and kept: node periods, partitions,
//! restarts, checkpoints, and where it is on the earth.

use serde::{Deserialize, Serialize};

/// Period of each node as a multiple of the base step (multi-rate).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Periods {
    pub plant: u32,
    pub disturbance: u32,
    pub sensor: u32,
    pub controller: u32,
}
impl Default for Periods {
    fn default() -> Self {
        Periods {
            plant: 1,
            disturbance: 1,
            sensor: 1,
            controller: 1,
        }
    }
}

/// How a distributed run lives with its network (docs/protocol.md, "Partitions").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Network {
    /// A node that cannot be heard (no heartbeat, no output) holds simulated
    /// time for at most this long; the run resumes if it comes back sooner,
    /// and fails naming it otherwise [s].
    pub partition_grace_s: f64,
}
impl Default for Network {
    fn default() -> Self {
        Network {
            partition_grace_s: 10.0,
        }
    }
}

/// What the launcher does when a node's process dies (docs/protocol.md,
/// "Restarts").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Restart {
    /// A node process that dies is started again this many times at most
    /// (per node): it restores its last snapshot and catches up from the
    /// other nodes' history. 0: the run fails at once (as `--no-restart`).
    pub max_restarts: u32,
}
impl Default for Restart {
    fn default() -> Self {
        Restart { max_restarts: 3 }
    }
}

/// Node state snapshots in the run log (docs/protocol.md, "Snapshots").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Checkpoint {
    /// Every node writes a snapshot of its state every this much simulated
    /// time, and at the end; `unrep resume` and `unrep run --from` restore
    /// from them [s].
    pub every_s: f64,
}
impl Default for Checkpoint {
    fn default() -> Self {
        Checkpoint { every_s: 10.0 }
    }
}

/// The frame's origin on the WGS-84 ellipsoid and the UTC instant of
/// simulated time 0 (`crate::geo`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeoConfig {
    /// Latitude of the frame's origin, north positive [deg].
    pub origin_lat_deg: f64,
    /// Longitude of the frame's origin, east positive [deg].
    pub origin_lon_deg: f64,
    /// UTC at simulated time 0, ISO 8601 with offset.
    pub start_utc: String,
}
impl Default for GeoConfig {
    /// Monterey Bay, off the Naval Postgraduate School where the thesis was written.
    fn default() -> Self {
        GeoConfig {
            origin_lat_deg: 36.70,
            origin_lon_deg: -122.05,
            start_utc: "2026-06-15T12:00:00Z".into(),
        }
    }
}
