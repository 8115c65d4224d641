//! The scenario's sea and air: measurement noise, wind, the thesis's sea,
//! venturi suction, current, and the corrected profile's waves.

use super::profile::G0_FPS2;
use serde::{Deserialize, Serialize};

/// Measurement noise on the observed supply-ship position (Ch. II C4):
/// variance 5, 10, 20 ft^2 for sea states 0, 3, 6; 0 = no noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Noise {
    pub position_variance_ft2: f64,
}

/// True wind (Eqs. 21-23). `from_deg` is where it blows from; 0 kn = off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Wind {
    pub speed_kn: f64,
    pub from_deg: f64,
}

/// Seas (Eq. 20). `from_deg` is where the waves come from; `max_force_nd` = 0 = off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sea {
    /// Wave speed WS [kn].
    pub speed_kn: f64,
    pub from_deg: f64,
    /// Wave length normalised by the ship length, WL = WLT/LOA [-].
    pub wavelength_nd: f64,
    /// Maximum wave force WF [-] (not given in the thesis; point 12).
    pub max_force_nd: f64,
    /// Variance of the wave random variable WRV [-] (0.01 in the thesis).
    pub random_variance: f64,
}
impl Default for Sea {
    fn default() -> Self {
        Sea {
            speed_kn: 0.0,
            from_deg: 0.0,
            wavelength_nd: 0.1,
            max_force_nd: 0.0,
            random_variance: 0.01,
        }
    }
}

/// Ship-to-ship suction: Eq. 24 in `thesis-1996`, slender-body interaction
/// from both hulls in `corrected` (docs/model.md, "Interaction").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Venturi {
    pub enabled: bool,
}

/// A steady, uniform current (not in the thesis). The supply ship holds its
/// course and speed over ground, so a current sets the receiving ship
/// relative to it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Current {
    /// Speed [kn]; 0 = no current.
    pub speed_kn: f64,
    /// Direction the current flows toward (its set) [deg true].
    pub toward_deg: f64,
}

/// The wave spectrum of the `corrected` profile's seaway.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Spectrum {
    /// Pierson-Moskowitz (a fully developed sea).
    PiersonMoskowitz,
    /// JONSWAP (a fetch-limited sea), peak enhancement `gamma`.
    Jonswap,
}

/// Irregular long-crested waves, `corrected` profile (docs/model.md, "Waves").
/// Every field left out follows the wind: a fully developed sea
/// (Pierson-Moskowitz) from the wind's direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Waves {
    /// false: no waves.
    pub enabled: bool,
    /// Significant wave height H_s [ft]; absent: 0.2092 V^2/g of the wind (Pierson-Moskowitz).
    pub significant_height_ft: Option<f64>,
    /// Peak period T_p [s]; absent: 2 pi V/(0.8772 g) of the wind.
    pub peak_period_s: Option<f64>,
    /// Direction the waves come from [deg true]; absent: the wind's.
    pub from_deg: Option<f64>,
    pub spectrum: Spectrum,
    /// JONSWAP peak enhancement factor [-] (3.3 is the JONSWAP mean).
    pub gamma: f64,
    /// Number of regular components the spectrum is split into.
    pub components: u32,
}
impl Default for Waves {
    fn default() -> Self {
        Waves {
            enabled: true,
            significant_height_ft: None,
            peak_period_s: None,
            from_deg: None,
            spectrum: Spectrum::PiersonMoskowitz,
            gamma: 3.3,
            components: 20,
        }
    }
}

/// Significant height [ft] and peak period [s] of the fully developed sea
/// of a wind of `wind_fps` (Pierson & Moskowitz 1964, J. Geophys. Res.
/// 69:5181; Fossen 2021, Sec. 10.2.1): H_s = 0.2092 V^2/g, w_p = 0.8772 g/V.
pub fn fully_developed_sea(wind_fps: f64) -> (f64, f64) {
    if wind_fps <= 0.0 {
        return (0.0, f64::INFINITY);
    }
    (
        0.2092 * wind_fps * wind_fps / G0_FPS2,
        2.0 * std::f64::consts::PI * wind_fps / (0.8772 * G0_FPS2),
    )
}

/// The seaway of a `corrected` run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeaState {
    /// Significant wave height [ft].
    pub significant_height_ft: f64,
    /// Peak period [s].
    pub peak_period_s: f64,
    /// Direction the waves come from [deg true].
    pub from_deg: f64,
}
