//! The two model profiles, and the units every file shares.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Knots to feet per second, as in HYDROGEN.M (`U = 14*1.689`).
pub const FPS_PER_KN: f64 = 1.689;

/// Standard gravity [ft/s^2] (also lbm per slug).
pub const G0_FPS2: f64 = 32.174;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// The appendix code as printed, integrated per second of simulated time
    /// (the reading that reproduces Chapter V; docs/model.md point 14).
    #[serde(rename = "thesis-1996")]
    Thesis1996,
    /// The physical slips of the thesis mended, each with its reason.
    Corrected,
}

impl Profile {
    pub fn name(&self) -> &'static str {
        match self {
            Profile::Thesis1996 => "thesis-1996",
            Profile::Corrected => "corrected",
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Profile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "thesis-1996" => Ok(Profile::Thesis1996),
            "corrected" => Ok(Profile::Corrected),
            other => Err(format!(
                "unknown profile `{other}` (expected `thesis-1996` or `corrected`)"
            )),
        }
    }
}
