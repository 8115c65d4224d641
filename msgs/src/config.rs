//! Hull and scenario configuration (TOML), with errors that name the file,
//! the field and the value.
//!
//! Every struct rejects unknown fields. Loading is all-or-nothing: a
//! [`ResolvedScenario`] exists only when every file parsed and every value
//! passed validation, so no run starts (and nothing is written) on bad input.

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Knots to feet per second, as in HYDROGEN.M (`U = 14*1.689`).
pub const FPS_PER_KN: f64 = 1.689;

/// Why a configuration could not be used. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read (missing, unreadable).
    #[error("{}: cannot read file: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{}: invalid TOML: {reason}", file.display())]
    Syntax { file: PathBuf, reason: String },
    /// A field is unknown, missing or of the wrong type.
    #[error("{}: field `{field}`: {reason}", file.display())]
    Parse {
        file: PathBuf,
        field: String,
        reason: String,
    },
    /// A field parsed but its value is not acceptable.
    #[error("{}: field `{field}` = {value}: {reason}", file.display())]
    Value {
        file: PathBuf,
        field: String,
        value: String,
        reason: String,
    },
}

/// The two model profiles (docs/model.md).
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

// ---------------------------------------------------------------- hull

/// A hull: every input of HYDROGEN.M and CSGEN.M (Appendices A and B).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    pub name: String,
    #[serde(default)]
    pub source: String,
    pub principal: Principal,
    pub resistance: Resistance,
    pub rudder: Rudder,
    #[serde(rename = "appendage")]
    pub appendages: Vec<Appendage>,
    pub stations: Stations,
    pub engine: Engine,
    pub wind: WindAreas,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Principal {
    /// Displacement D [long tons] (HYDROGEN.M `D`).
    pub displacement_lt: f64,
    /// Draft T [ft].
    pub draft_ft: f64,
    /// Length L [ft]; HYDROGEN.M uses the length overall here.
    pub length_ft: f64,
    /// Length between perpendiculars LBP [ft] (wind coefficients, Eq. 22).
    pub length_bp_ft: f64,
    /// Beam B [ft].
    pub beam_ft: f64,
    /// Block coefficient Cb [-].
    pub block_coefficient: f64,
    /// Prismatic coefficient [-] (Eq. 6d: x_o/L = Cp/2).
    pub prismatic_coefficient: f64,
    /// Longitudinal centre of gravity Xg, positive forward of midships [ft].
    pub lcg_ft: f64,
    /// Longitudinal centre of flotation x_p, positive forward [ft].
    pub lcf_ft: f64,
    /// Nominal ship speed U of the nondimensionalisation [kn] (HYDROGEN.M `U = 14*1.689`).
    pub nominal_speed_kn: f64,
    /// Yaw radius of gyration as a fraction of L [-]; used by the `corrected`
    /// profile only (Iz = m k_zz^2, docs/model.md point 5).
    pub yaw_gyradius_fraction_l: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resistance {
    /// Hull drag force at `drag_speed_kn` [lbf] (HYDROGEN.M `Do`).
    pub drag_force_lbf: f64,
    /// Speed at which `drag_force_lbf` was measured [kn].
    pub drag_speed_kn: f64,
    /// Wetted surface area [ft^2] (`WSA`).
    pub wetted_surface_ft2: f64,
    /// Density of sea water [slug/ft^3] (`rhos`).
    pub water_density_slug_ft3: f64,
    /// The value HYDROGEN.M calls kinematic viscosity (`vs`) and uses as a
    /// speed in q = 0.5 rho vs^2 (docs/model.md point 4) [as printed].
    pub printed_vs: f64,
    /// The slug-per-pound-mass factor HYDROGEN.M multiplies into rho (`0.0311`).
    pub printed_rho_factor: f64,
    /// Resistance coefficient, R_s = c V^2 [lbf s^2/ft^2] (Eq. 12; code 171.7658).
    pub resistance_lbf_s2_per_ft2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rudder {
    /// Maximum rudder rate [deg/s] (`delmaxdot`).
    pub max_rate_deg_s: f64,
    /// Maximum error input of the rudder servo [deg] (`delemax`).
    pub max_error_deg: f64,
    /// Rudder stops [deg] (not in the thesis; 35 deg is usual, point 15).
    pub stop_deg: f64,
    /// Factor on Y_delta "for two rudders" (HYDROGEN.M: 4/3, point 8).
    pub ydel_factor: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AppendageKind {
    /// A steered rudder (Eq. 6g, and Y_delta, N_delta from the first one).
    Rudder,
    /// A sonar dome (Eq. 6g, as the thesis's appendix has it).
    Dome,
    /// Any other fixed lifting surface: a skeg, a bilge keel, a fixed
    /// stabiliser (Eq. 6g, never steered).
    Fin,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Appendage {
    pub name: String,
    pub kind: AppendageKind,
    /// Profile area A_f [ft^2].
    pub profile_area_ft2: f64,
    /// Span h [ft].
    pub height_ft: f64,
    /// Effective aspect ratio [-]; when absent, h^2/A (Eq. 9 as coded, point 7).
    #[serde(default)]
    pub aspect_ratio: Option<f64>,
    /// Longitudinal position, positive forward of midships [ft]; the
    /// `corrected` profile uses it for the moment arm (thesis code puts every
    /// appendage at the stern, x = -L/2).
    pub x_ft: f64,
}

impl Appendage {
    pub fn effective_aspect_ratio(&self) -> f64 {
        self.aspect_ratio
            .unwrap_or(self.height_ft * self.height_ft / self.profile_area_ft2)
    }
}

/// Station table of CSGEN.M (one entry per station, bow to stern).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stations {
    /// Section area [ft^2] (`secar`).
    pub section_area_ft2: Vec<f64>,
    /// Local draft [ft] (`d`).
    pub draft_ft: Vec<f64>,
    /// Local beam [ft] (`b`).
    pub beam_ft: Vec<f64>,
    /// Distance from midships, positive forward [ft] (`x`).
    pub x_ft: Vec<f64>,
    /// Distance from the bow [ft] (`huldist`).
    pub from_bow_ft: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Engine {
    /// Drive-train moment of inertia I [slug ft^2] (Eq. 13 says 2.0e5, code 1.9e5).
    pub shaft_inertia_slug_ft2: f64,
    /// Number of shafts (factor 2 in K1).
    pub shafts: f64,
    /// Thrust coefficient k_T [-] (Eq. 11).
    pub thrust_coefficient: f64,
    /// Torque coefficient K_Q [-] (Eq. 15).
    pub torque_coefficient: f64,
    /// Divisor on the propeller torque (code: 0.985).
    pub torque_efficiency: f64,
    /// Propeller diameter D [ft].
    pub propeller_diameter_ft: f64,
    /// Water density used in K1, K4 [slug/ft^3].
    pub water_density_slug_ft3: f64,
    /// Friction torque Q_F = c N [lbf ft s] (Eq. 14).
    pub friction_lbf_ft_s: f64,
    /// Displacement used in g/m [long tons] (code 5721).
    pub mass_displacement_lt: f64,
    /// Linearisation point of Aeng: surge speed u0 [ft/s].
    pub linearisation_speed_fps: f64,
    /// Linearisation point of Aeng: shaft speed N0 [rev/s].
    pub linearisation_shaft_rps: f64,
    /// Torque table speeds [kn] (torquefit).
    pub torque_table_speed_kn: Vec<f64>,
    /// Torque table shaft torques [lbf ft].
    pub torque_table_lbf_ft: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindAreas {
    /// Frontal area A_f [ft^2].
    pub frontal_area_ft2: f64,
    /// Side area A_s [ft^2] (thesis: 10 A_f).
    pub side_area_ft2: f64,
    /// Air density as printed [lbm/ft^3].
    pub air_density_lbm_ft3: f64,
    /// Water density as printed [lbm/ft^3].
    pub water_density_lbm_ft3: f64,
    /// Length overall as typed in the wind block of HYDROGEN.M (`LOA = 409.31`) [ft].
    pub length_oa_ft: f64,
    /// Factors HYDROGEN.M multiplies into Cwx, Cwy, Cwn (7000, 8000, 1000; point 11).
    pub code_factors: [f64; 3],
    /// Divisors Eq. 22 of the text puts under Cwx, Cwy, Cwn (7000, 8000, 1; point 11).
    pub text_divisors: [f64; 3],
    /// Longitudinal position of the centroid of the lateral area A_s, positive
    /// forward of midships [ft] (Blendermann's s_L; `corrected` only; not in the thesis).
    #[serde(default)]
    pub lateral_centroid_ft: f64,
    /// Blendermann (1994) coefficients of the ship type (`corrected` only);
    /// default: his destroyer.
    #[serde(default)]
    pub blendermann: Blendermann,
}

/// Wind-load coefficients of one ship type, Blendermann (1994), J. Wind Eng.
/// Ind. Aerodyn. 51:339-351, Table 2 (as Fossen 2021, Table 10.2, gives them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Blendermann {
    /// Transverse (beam-wind) drag coefficient C_Dt [-] (on A_s).
    pub cdt: f64,
    /// Longitudinal drag coefficient on the frontal area, wind from ahead, C_Dl,AF(0) [-].
    pub cdl_af_bow: f64,
    /// The same for wind from astern, C_Dl,AF(pi) [-].
    pub cdl_af_stern: f64,
    /// Cross-force parameter delta [-].
    pub delta: f64,
}

impl Default for Blendermann {
    /// Blendermann's destroyer: C_Dt 0.85, C_Dl,AF 0.60 (bow) and 0.65 (stern), delta 0.65.
    fn default() -> Self {
        Blendermann {
            cdt: 0.85,
            cdl_af_bow: 0.60,
            cdl_af_stern: 0.65,
            delta: 0.65,
        }
    }
}

// ---------------------------------------------------------- supply hull

/// The supply ship's hull: what the interaction model and the clearance need.
/// The supply ship is not simulated dynamically (it holds course and speed
/// over ground, Ch. III A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupplyHull {
    pub name: String,
    #[serde(default)]
    pub source: String,
    pub principal: SupplyPrincipal,
    pub stations: SupplyStations,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupplyPrincipal {
    /// Length overall [ft].
    pub length_ft: f64,
    /// Beam [ft].
    pub beam_ft: f64,
    /// Draft [ft].
    pub draft_ft: f64,
    /// Displacement [long tons].
    pub displacement_lt: f64,
}

/// Stations of the supply ship, bow to stern.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupplyStations {
    /// Distance from midships, positive forward [ft]; strictly decreasing.
    pub x_ft: Vec<f64>,
    /// Section area below the waterline [ft^2].
    pub section_area_ft2: Vec<f64>,
    /// Waterline beam [ft].
    pub beam_ft: Vec<f64>,
}

/// The supply hull shipped with unrep (`config/hulls/t-ao-187.toml`), used
/// when a scenario names none.
pub const DEFAULT_SUPPLY_HULL: &str = include_str!("../../config/hulls/t-ao-187.toml");
/// What a scenario without `supply.hull` records as its supply hull file.
pub const DEFAULT_SUPPLY_HULL_NAME: &str = "(built in) config/hulls/t-ao-187.toml";

// ------------------------------------------------------------ scenario

/// A run: hull, profile, geometry, disturbances, controller, periods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Hull file, relative to the scenario file.
    pub hull: PathBuf,
    pub profile: Profile,
    /// Seed of every random draw of the run.
    #[serde(default = "one")]
    pub seed: u64,
    /// Simulated duration [s].
    pub duration_s: f64,
    /// Base step rate [Hz] (20 Hz unless the scenario says otherwise).
    #[serde(default = "twenty")]
    pub base_rate_hz: u32,
    /// Controller name (`conning-officer`).
    #[serde(default = "default_controller")]
    pub controller: String,
    #[serde(default)]
    pub supply: Supply,
    #[serde(default)]
    pub receiver: Receiver,
    #[serde(default)]
    pub station: Station,
    #[serde(default)]
    pub noise: Noise,
    #[serde(default)]
    pub wind: Wind,
    #[serde(default)]
    pub sea: Sea,
    #[serde(default)]
    pub venturi: Venturi,
    #[serde(default)]
    pub current: Current,
    #[serde(default)]
    pub waves: Waves,
    #[serde(default)]
    pub criteria: Criteria,
    #[serde(default)]
    pub conning_officer: ConningOfficer,
    #[serde(default)]
    pub station_keeper: StationKeeper,
    #[serde(default)]
    pub lqg: Lqg,
    #[serde(default)]
    pub periods: Periods,
    #[serde(default)]
    pub network: Network,
    #[serde(default)]
    pub checkpoint: Checkpoint,
    #[serde(default)]
    pub restart: Restart,
    /// Where and when the run is on the earth (docs/hil.md).
    #[serde(default)]
    pub geo: GeoConfig,
    /// The NMEA 0183 / AIS bridge (docs/hil.md): present, the launcher
    /// starts it with the run.
    #[serde(default)]
    pub nmea: Option<Nmea>,
    /// A replenishment group (docs/group.md): one table per ship; none: the
    /// two-ship scenario of `[supply]`, `[receiver]` and `[station]`.
    #[serde(default, rename = "ship", skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<crate::group::ShipSpec>,
    /// The group's plan: course and speed changes, a breakaway.
    #[serde(default, skip_serializing_if = "crate::group::GroupPlan::is_default")]
    pub group: crate::group::GroupPlan,
}

fn one() -> u64 {
    1
}
fn twenty() -> u32 {
    20
}
fn default_controller() -> String {
    "conning-officer".into()
}

/// The supply ship: at the origin at t = 0, steady on course and speed (Ch. III A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Supply {
    /// Base course, the supply ship's course over ground [deg true].
    pub course_deg: f64,
    /// Base speed, over ground [kn].
    pub speed_kn: f64,
    /// The supply ship's hull file, relative to the scenario file (default:
    /// the built-in T-AO-187 oiler, config/hulls/t-ao-187.toml).
    pub hull: Option<PathBuf>,
}
impl Default for Supply {
    fn default() -> Self {
        Supply {
            course_deg: 0.0,
            speed_kn: 14.0,
            hull: None,
        }
    }
}

/// The receiving ship's start: 1000 yd astern, on base course and speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Receiver {
    pub start_sep_long_ft: f64,
    pub start_sep_lat_ft: f64,
    pub start_speed_kn: f64,
}
impl Default for Receiver {
    fn default() -> Self {
        Receiver {
            start_sep_long_ft: -3000.0,
            start_sep_lat_ft: 0.0,
            start_speed_kn: 14.0,
        }
    }
}

/// The replenishment station relative to the supply ship: (0, 130) ft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Station {
    pub sep_long_ft: f64,
    pub sep_lat_ft: f64,
}
impl Default for Station {
    fn default() -> Self {
        Station {
            sep_long_ft: 0.0,
            sep_lat_ft: 130.0,
        }
    }
}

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

/// Standard gravity [ft/s^2] (also lbm per slug).
pub const G0_FPS2: f64 = 32.174;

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

impl Scenario {
    /// The `corrected` profile's seaway: `[waves]`, with what it leaves out
    /// taken from the wind (a fully developed sea from the wind's
    /// direction). None: no waves.
    pub fn sea_state(&self) -> Option<SeaState> {
        let w = &self.waves;
        let (hs, tp) = fully_developed_sea(self.wind.speed_kn * FPS_PER_KN);
        let hs = w.significant_height_ft.unwrap_or(hs);
        let tp = w.peak_period_s.unwrap_or(tp);
        (w.enabled && hs > 0.0 && tp.is_finite()).then_some(SeaState {
            significant_height_ft: hs,
            peak_period_s: tp,
            from_deg: w.from_deg.unwrap_or(self.wind.from_deg),
        })
    }
}

/// What counts as reaching and holding station: `unrep envelope` and the
/// `passed` verdict of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Criteria {
    /// The station band of the criteria: the ship is on station while its
    /// position averaged over 60 s is within this much of the station
    /// laterally [ft] ...
    pub lat_band_ft: f64,
    /// ... and longitudinally [ft].
    pub long_band_ft: f64,
    /// Largest RMS lateral error over the last 200 s [ft].
    pub max_rms_lat_err_ft: f64,
    /// Closest lateral separation alongside may be the station's minus at most this [ft].
    pub approach_margin_ft: f64,
    /// Latest time to station [s].
    pub max_time_to_station_s: f64,
}
impl Default for Criteria {
    fn default() -> Self {
        Criteria {
            lat_band_ft: 10.0,
            long_band_ft: 20.0,
            max_rms_lat_err_ft: 5.0,
            approach_margin_ft: 30.0,
            max_time_to_station_s: 720.0,
        }
    }
}

/// How the conning officer approaches the station (docs/controllers.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Approach {
    /// Steer straight for the moving station (Ch. III A, Psi(t)): the thesis's.
    Pursuit,
    /// Join the station's lane (the line parallel to the supply ship's track
    /// through the station) well astern, then close along it.
    Lane,
}

/// Thresholds of the conning officer (Ch. IV A) and the engine loop (Ch. IV B).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConningOfficer {
    /// Approach speed ordered until near station [kn] (20 kn).
    pub approach_speed_kn: f64,
    /// Distance to station below which the ship slows to base + `slow_margin_kn` [ft] (200 ft).
    pub slow_within_ft: f64,
    /// Margin above base speed when slowed, and the band of the fine speed regulation [kn] (1 kn).
    pub slow_margin_kn: f64,
    /// Lateral error that switches approach to station keeping [ft] (5 ft).
    pub station_lat_tol_ft: f64,
    /// Lateral error band of the fine rudder adjustments [ft] (20 ft).
    pub fine_lat_band_ft: f64,
    /// Longitudinal error band of the fine speed regulation [ft] (40 ft).
    pub fine_long_band_ft: f64,
    /// Rudder limit in station keeping as a fraction of psi0 (thesis: 1/5).
    /// When absent the profile's default applies (docs/model.md point 18).
    pub rudder_limit_fraction_psi0: Option<f64>,
    /// Rudder ordered per unit heading error [deg/deg] (thesis: 1, the
    /// heading error is the rudder input, Fig. 3). When absent the profile's default applies.
    pub heading_gain: Option<f64>,
    /// Rudder ordered per unit yaw rate [deg per deg/s] (thesis: 0). When
    /// absent the profile's default applies.
    pub yaw_damping_s: Option<f64>,
    /// Rudder ordered per unit of integrated heading error [deg per deg s]
    /// (thesis: 0): the steady rudder a helmsman carries against a steady
    /// yaw moment. When absent the profile's default applies.
    pub heading_integral_per_s: Option<f64>,
    /// Engine loop gain K [lbf ft per ft/s] (Ch. IV B: 100000).
    pub engine_gain_lbf_ft_per_fps: f64,
    /// Approach guidance; absent: the profile's (thesis-1996 pursuit, corrected lane).
    pub approach: Option<Approach>,
    /// Lane approach: the lateral error is taken out over this distance
    /// closed on the supply ship (line-of-sight look-ahead) [ft].
    pub lane_lookahead_ft: f64,
    /// Largest heading offset from base course in the approach [deg].
    pub max_approach_offset_deg: f64,
    /// The ship keeps this much wider than the station until it is
    /// `close_in_ft` from it, then closes in (a conning officer's margin for
    /// the suction at the supply ship's quarter) [ft]; absent: 0. Also the
    /// station keeper's.
    pub lane_open_ft: Option<f64>,
    /// Distance to go ahead over which the opening is taken in, ending at
    /// the fine longitudinal band [ft].
    pub close_in_ft: f64,
    /// Station keeping: heading offset ordered at the edge of the fine band,
    /// [deg]; absent: psi0 (thesis-1996) or the corrected default.
    pub station_heading_offset_deg: Option<f64>,
    /// Station keeping: lateral error at which that offset is reached [ft];
    /// absent: `fine_lat_band_ft` (thesis-1996) or 100 ft (corrected).
    pub station_lat_band_ft: Option<f64>,
    /// Station keeping: rudder limit [deg]; absent: the fraction of psi0
    /// (thesis-1996) or the corrected default.
    pub station_rudder_limit_deg: Option<f64>,
    /// Station keeping: heading trim per ft of lateral error and second,
    /// the helmsman's correction for a steady set [deg/(ft s)]; absent: the profile's.
    pub lateral_trim_deg_per_ft_s: Option<f64>,
    /// Largest heading trim [deg].
    pub max_trim_deg: f64,
    /// Station keeping: heading offset taken off per ft/s of lateral speed
    /// toward the station [deg per ft/s], damping the lateral loop; absent:
    /// 0 (thesis-1996) or 0.5 (corrected). Also the station keeper's.
    pub lat_damping_deg_per_fps: Option<f64>,
    /// Speed trim per ft of longitudinal error and second [kn/(ft s)];
    /// absent: the profile's (0 in thesis-1996).
    pub speed_trim_kn_per_ft_s: Option<f64>,
    /// Largest speed trim [kn].
    pub max_speed_trim_kn: f64,
    /// Largest allowance for set along the track [kn]: every speed order is
    /// meant relative to the guide, so the along-track drift a tracker of
    /// the longitudinal separation learns (a current along the track) is
    /// taken off the speed ordered through the water; absent: 0, none
    /// (thesis-1996), or 3 kn (corrected).
    pub max_set_allowance_kn: Option<f64>,
    /// Speed above base while the ship passes the supply ship's quarter and
    /// closes alongside, from a ship length before the hulls overlap [kn];
    /// absent: no such limit (thesis-1996) or 3 kn (corrected; NWP 4-01.4
    /// advises 3-5 kn over the guide's speed for the approach).
    pub alongside_excess_kn: Option<f64>,
    /// Time constant of each of the wave filter's two stages [s]; absent:
    /// the profile's (0, no filter, in thesis-1996). Also the station keeper's.
    pub wave_filter_s: Option<f64>,
}
impl Default for ConningOfficer {
    fn default() -> Self {
        ConningOfficer {
            approach_speed_kn: 20.0,
            slow_within_ft: 200.0,
            slow_margin_kn: 1.0,
            station_lat_tol_ft: 5.0,
            fine_lat_band_ft: 20.0,
            fine_long_band_ft: 40.0,
            rudder_limit_fraction_psi0: None,
            heading_gain: None,
            yaw_damping_s: None,
            heading_integral_per_s: None,
            engine_gain_lbf_ft_per_fps: 100_000.0,
            approach: None,
            lane_lookahead_ft: 400.0,
            max_approach_offset_deg: 30.0,
            lane_open_ft: None,
            close_in_ft: 150.0,
            station_heading_offset_deg: None,
            station_lat_band_ft: None,
            station_rudder_limit_deg: None,
            lateral_trim_deg_per_ft_s: None,
            max_trim_deg: 12.0,
            lat_damping_deg_per_fps: None,
            speed_trim_kn_per_ft_s: None,
            max_speed_trim_kn: 2.0,
            max_set_allowance_kn: None,
            alongside_excess_kn: None,
            wave_filter_s: None,
        }
    }
}

/// Gains of the station keeper (docs/controllers.md). Every gain left out
/// takes the profile's default (unrep_controller::station_keeper::defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct StationKeeper {
    /// Lateral position gain: lateral speed ordered per ft of error [1/s].
    pub lat_gain_per_s: Option<f64>,
    /// Lateral integral gain [1/s^2].
    pub lat_integral_per_s2: Option<f64>,
    /// Rudder per unit heading error [deg/deg].
    pub heading_gain: Option<f64>,
    /// Rudder per unit yaw rate [deg per deg/s].
    pub yaw_damping_s: Option<f64>,
    /// Rudder per unit of integrated heading error [deg per deg s].
    pub heading_integral_per_s: Option<f64>,
    /// Largest heading offset from base course ordered in station keeping [deg].
    pub max_heading_offset_deg: Option<f64>,
    /// Correction gain alpha of the separation trackers, per step [-] (drift gain beta = alpha^2/(2 - alpha)).
    pub filter_alpha: Option<f64>,
}

/// Weights and noise model of the LQG station keeper (docs/controllers.md,
/// "The LQG station keeper"). Every field left out takes the profile's
/// default (unrep_controller::lqg::defaults). The regulator's weights follow
/// Bryson's rule: each state or order weighted by the inverse square of
/// its largest acceptable value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Lqg {
    /// Largest acceptable lateral error [ft].
    pub lat_error_ft: Option<f64>,
    /// Largest acceptable heading offset from base course [deg].
    pub heading_deg: Option<f64>,
    /// Largest acceptable yaw rate [deg/s].
    pub yaw_rate_deg_s: Option<f64>,
    /// Largest acceptable rudder order [deg].
    pub rudder_deg: Option<f64>,
    /// Largest acceptable rate of the rudder order [deg/s].
    pub rudder_rate_deg_s: Option<f64>,
    /// Time constant of the integral weights [s].
    pub integral_time_s: Option<f64>,
    /// Largest acceptable longitudinal error [ft].
    pub long_error_ft: Option<f64>,
    /// Largest acceptable speed deviation [ft/s].
    pub speed_fps: Option<f64>,
    /// Largest acceptable torque change, as a fraction of the trim torque [-].
    pub torque_fraction: Option<f64>,
    /// Kalman filter: unmodelled sway acceleration, white [(ft/s^2)^2 s].
    pub sway_accel_psd: Option<f64>,
    /// Unmodelled yaw acceleration, white [(rad/s^2)^2 s].
    pub yaw_accel_psd: Option<f64>,
    /// Random walk of the lateral and longitudinal sets [(ft/s)^2/s].
    pub set_walk_psd: Option<f64>,
    /// Random walk of the yaw disturbance [(rad/s^2)^2/s].
    pub yaw_walk_psd: Option<f64>,
    /// Wave-frequency yaw rate the filter treats as the rate gyro's noise [deg/s].
    pub wave_yaw_rate_deg_s: Option<f64>,
    /// Wave-frequency heading the filter treats as the gyro's noise [deg].
    pub wave_heading_deg: Option<f64>,
    /// Lateral error beyond which the LQG hands the ship back to the station keeper for good [ft].
    pub fallback_lat_ft: Option<f64>,
}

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
    /// A steering device silent this long has lost the helm [s of simulated time].
    pub silent_after_s: f64,
    /// Before its first command, the device has this long from the start
    /// (it may need an AIS report of the supply ship first: one every 10 s
    /// at up to 14 kn) [s of simulated time].
    pub first_command_within_s: f64,
    /// Then: `fail` (the run fails naming the device) or `fallback` (the
    /// `fallback` controller takes over, recorded as an event).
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
            on_silent: "fail".into(),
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

// ------------------------------------------------------------ loading

/// A scenario with its hull, after every check: what every node is built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedScenario {
    pub scenario: Scenario,
    pub scenario_file: PathBuf,
    pub hull: Hull,
    pub hull_file: PathBuf,
    /// The hull file's text, recorded verbatim in logs.
    pub hull_text: String,
    /// The scenario file's text, recorded verbatim in logs.
    pub scenario_text: String,
    pub supply_hull: SupplyHull,
    /// The supply hull's file, or [`DEFAULT_SUPPLY_HULL_NAME`].
    pub supply_hull_file: PathBuf,
    /// The supply hull file's text, recorded verbatim in logs.
    pub supply_hull_text: String,
    /// The ships of a group, hulls read (empty: the two-ship case).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<crate::group::ResolvedShip>,
}

impl ResolvedScenario {
    pub fn profile(&self) -> Profile {
        self.scenario.profile
    }
    pub fn seed(&self) -> u64 {
        self.scenario.seed
    }
    pub fn clock(&self) -> crate::time::Clock {
        crate::time::Clock::from_rate_hz(self.scenario.base_rate_hz).expect("validated at load")
    }
    pub fn steps(&self) -> u64 {
        self.clock().steps_in(self.scenario.duration_s)
    }
    /// Steps between checkpoints (`[checkpoint] every_s`, at least 1).
    pub fn checkpoint_steps(&self) -> u64 {
        self.clock()
            .steps_in(self.scenario.checkpoint.every_s)
            .max(1)
    }
}

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        file: path.to_path_buf(),
        source,
    })
}

/// Parses TOML into `T`, reporting the dotted path of the failing field.
pub fn parse_toml<T: DeserializeOwned>(text: &str, file: &Path) -> Result<T, ConfigError> {
    let line_of = |e: &toml::de::Error| {
        e.span()
            .map(|s| {
                let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                format!(" (line {line})")
            })
            .unwrap_or_default()
    };
    let one_line = |m: &str| m.split_whitespace().collect::<Vec<_>>().join(" ");
    // Syntax first, so a typo is never reported as a field problem.
    if let Err(e) = text.parse::<toml::Table>() {
        return Err(ConfigError::Syntax {
            file: file.to_path_buf(),
            reason: format!("{}{}", one_line(e.message()), line_of(&e)),
        });
    }
    serde_path_to_error::deserialize(toml::Deserializer::new(text)).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let msg = one_line(inner.message());
        let field = if path != "." {
            path
        } else if let Some(name) = msg
            .strip_prefix("missing field `")
            .and_then(|r| r.split('`').next())
        {
            name.to_string()
        } else {
            "(top level)".to_string()
        };
        ConfigError::Parse {
            file: file.to_path_buf(),
            field,
            reason: format!("{msg}{}", line_of(&inner)),
        }
    })
}

/// Reads and validates a hull file.
pub fn load_hull(path: &Path) -> Result<(Hull, String), ConfigError> {
    let text = read(path)?;
    Ok((parse_hull(&text, path)?, text))
}

/// Parses and validates a hull from its text (`file` names it in errors).
pub fn parse_hull(text: &str, file: &Path) -> Result<Hull, ConfigError> {
    let hull: Hull = parse_toml(text, file)?;
    hull.validate(file)?;
    Ok(hull)
}

/// Parses and validates a supply hull from its text (`file` names it in errors).
/// A full hull file (one with an `[engine]` table, which a ship of a group
/// needs to be a plant) serves as a supply hull too: its length overall is
/// `wind.length_oa_ft`.
pub fn parse_supply_hull(text: &str, file: &Path) -> Result<SupplyHull, ConfigError> {
    let full = text
        .parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("engine"));
    let hull = if full {
        SupplyHull::from(&parse_hull(text, file)?)
    } else {
        parse_toml(text, file)?
    };
    hull.validate(file)?;
    Ok(hull)
}

impl From<&Hull> for SupplyHull {
    fn from(h: &Hull) -> SupplyHull {
        SupplyHull {
            name: h.name.clone(),
            source: h.source.clone(),
            principal: SupplyPrincipal {
                length_ft: h.wind.length_oa_ft,
                beam_ft: h.principal.beam_ft,
                draft_ft: h.principal.draft_ft,
                displacement_lt: h.principal.displacement_lt,
            },
            stations: SupplyStations {
                x_ft: h.stations.x_ft.clone(),
                section_area_ft2: h.stations.section_area_ft2.clone(),
                beam_ft: h.stations.beam_ft.clone(),
            },
        }
    }
}

/// Reads and validates a supply hull file.
pub fn load_supply_hull(path: &Path) -> Result<(SupplyHull, String), ConfigError> {
    let text = read(path)?;
    Ok((parse_supply_hull(&text, path)?, text))
}

/// Reads a scenario and its hull, applies command-line overrides, validates everything.
pub fn load_scenario(
    path: &Path,
    profile: Option<Profile>,
    seed: Option<u64>,
) -> Result<ResolvedScenario, ConfigError> {
    let scenario_text = read(path)?;
    let mut scenario: Scenario = parse_toml(&scenario_text, path)?;
    if let Some(p) = profile {
        scenario.profile = p;
    }
    if let Some(s) = seed {
        scenario.seed = s;
    }
    scenario.validate(path)?;
    let hull_file = path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(&scenario.hull);
    let (hull, hull_text) = load_hull(&hull_file)?;
    let (supply_hull, supply_hull_file, supply_hull_text) = match &scenario.supply.hull {
        Some(f) => {
            let file = path.parent().unwrap_or_else(|| Path::new(".")).join(f);
            let (h, t) = load_supply_hull(&file)?;
            (h, file, t)
        }
        None => {
            let file = PathBuf::from(DEFAULT_SUPPLY_HULL_NAME);
            (
                parse_supply_hull(DEFAULT_SUPPLY_HULL, &file)?,
                file,
                DEFAULT_SUPPLY_HULL.to_string(),
            )
        }
    };
    let ships = crate::group::resolve_ships(
        &scenario,
        path,
        (&hull, &hull_file, &hull_text),
        scenario
            .supply
            .hull
            .is_some()
            .then_some(supply_hull_file.as_path()),
    )?;
    Ok(ResolvedScenario {
        ships,
        scenario,
        scenario_file: path.to_path_buf(),
        hull,
        hull_file,
        hull_text,
        scenario_text,
        supply_hull,
        supply_hull_file,
        supply_hull_text,
    })
}

/// Collects value checks for one file.
struct Checker<'a> {
    file: &'a Path,
}

impl Checker<'_> {
    fn fail(&self, field: &str, value: impl fmt::Display, reason: &str) -> ConfigError {
        ConfigError::Value {
            file: self.file.to_path_buf(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
    fn finite(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.fail(field, v, "must be a finite number"))
        }
    }
    fn positive(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        self.finite(field, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.fail(field, v, "must be greater than zero"))
        }
    }
    fn non_negative(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        self.finite(field, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.fail(field, v, "must not be negative"))
        }
    }
    fn table(&self, field: &str, v: &[f64], len: usize, min: f64) -> Result<(), ConfigError> {
        if v.len() != len {
            return Err(self.fail(
                field,
                format!("{} entries", v.len()),
                &format!(
                    "station tables must all have the same length ({len}, as the first table)"
                ),
            ));
        }
        for (i, x) in v.iter().enumerate() {
            let f = format!("{field}[{i}]");
            self.finite(&f, *x)?;
            if *x < min {
                return Err(self.fail(&f, x, "must not be negative"));
            }
        }
        Ok(())
    }
    fn increasing(&self, field: &str, v: &[f64]) -> Result<(), ConfigError> {
        for i in 1..v.len() {
            if v[i].partial_cmp(&v[i - 1]) != Some(std::cmp::Ordering::Greater) {
                return Err(self.fail(&format!("{field}[{i}]"), v[i], "must increase strictly"));
            }
        }
        Ok(())
    }
}

impl Hull {
    /// Checks every value; the first failure names its field.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let c = Checker { file };
        self.validate_principal(&c)?;
        self.validate_resistance_rudder_appendages(&c)?;
        self.validate_stations(&c)?;
        self.validate_engine(&c)?;
        self.validate_wind(&c)
    }

    fn validate_principal(&self, c: &Checker) -> Result<(), ConfigError> {
        let p = &self.principal;
        c.positive("principal.displacement_lt", p.displacement_lt)?;
        c.positive("principal.draft_ft", p.draft_ft)?;
        c.positive("principal.length_ft", p.length_ft)?;
        c.positive("principal.length_bp_ft", p.length_bp_ft)?;
        c.positive("principal.beam_ft", p.beam_ft)?;
        c.positive("principal.block_coefficient", p.block_coefficient)?;
        c.positive("principal.prismatic_coefficient", p.prismatic_coefficient)?;
        c.finite("principal.lcg_ft", p.lcg_ft)?;
        c.finite("principal.lcf_ft", p.lcf_ft)?;
        c.positive("principal.nominal_speed_kn", p.nominal_speed_kn)?;
        c.positive(
            "principal.yaw_gyradius_fraction_l",
            p.yaw_gyradius_fraction_l,
        )?;
        Ok(())
    }

    fn validate_resistance_rudder_appendages(&self, c: &Checker) -> Result<(), ConfigError> {
        let r = &self.resistance;
        c.positive("resistance.drag_force_lbf", r.drag_force_lbf)?;
        c.positive("resistance.drag_speed_kn", r.drag_speed_kn)?;
        c.positive("resistance.wetted_surface_ft2", r.wetted_surface_ft2)?;
        c.positive(
            "resistance.water_density_slug_ft3",
            r.water_density_slug_ft3,
        )?;
        c.positive("resistance.printed_vs", r.printed_vs)?;
        c.positive("resistance.printed_rho_factor", r.printed_rho_factor)?;
        c.positive(
            "resistance.resistance_lbf_s2_per_ft2",
            r.resistance_lbf_s2_per_ft2,
        )?;
        let rd = &self.rudder;
        c.positive("rudder.max_rate_deg_s", rd.max_rate_deg_s)?;
        c.positive("rudder.max_error_deg", rd.max_error_deg)?;
        c.positive("rudder.stop_deg", rd.stop_deg)?;
        c.positive("rudder.ydel_factor", rd.ydel_factor)?;
        if !self
            .appendages
            .iter()
            .any(|a| a.kind == AppendageKind::Rudder)
        {
            return Err(c.fail(
                "appendage",
                "no rudder",
                "at least one appendage must be a rudder",
            ));
        }
        for (i, a) in self.appendages.iter().enumerate() {
            c.positive(
                &format!("appendage[{i}].profile_area_ft2"),
                a.profile_area_ft2,
            )?;
            c.positive(&format!("appendage[{i}].height_ft"), a.height_ft)?;
            if let Some(ar) = a.aspect_ratio {
                c.positive(&format!("appendage[{i}].aspect_ratio"), ar)?;
            }
            c.finite(&format!("appendage[{i}].x_ft"), a.x_ft)?;
        }
        Ok(())
    }

    fn validate_stations(&self, c: &Checker) -> Result<(), ConfigError> {
        let s = &self.stations;
        let n = s.section_area_ft2.len();
        if n < 2 {
            return Err(c.fail(
                "stations.section_area_ft2",
                format!("{n} entries"),
                "needs at least two stations",
            ));
        }
        c.table("stations.section_area_ft2", &s.section_area_ft2, n, 0.0)?;
        c.table("stations.draft_ft", &s.draft_ft, n, 0.0)?;
        c.table("stations.beam_ft", &s.beam_ft, n, 0.0)?;
        c.table("stations.x_ft", &s.x_ft, n, f64::NEG_INFINITY)?;
        c.table("stations.from_bow_ft", &s.from_bow_ft, n, 0.0)?;
        c.increasing("stations.from_bow_ft", &s.from_bow_ft)?;
        Ok(())
    }

    fn validate_engine(&self, c: &Checker) -> Result<(), ConfigError> {
        let e = &self.engine;
        c.positive("engine.shaft_inertia_slug_ft2", e.shaft_inertia_slug_ft2)?;
        c.positive("engine.shafts", e.shafts)?;
        c.positive("engine.thrust_coefficient", e.thrust_coefficient)?;
        c.positive("engine.torque_coefficient", e.torque_coefficient)?;
        c.positive("engine.torque_efficiency", e.torque_efficiency)?;
        c.positive("engine.propeller_diameter_ft", e.propeller_diameter_ft)?;
        c.positive("engine.water_density_slug_ft3", e.water_density_slug_ft3)?;
        c.non_negative("engine.friction_lbf_ft_s", e.friction_lbf_ft_s)?;
        c.positive("engine.mass_displacement_lt", e.mass_displacement_lt)?;
        c.positive("engine.linearisation_speed_fps", e.linearisation_speed_fps)?;
        c.positive("engine.linearisation_shaft_rps", e.linearisation_shaft_rps)?;
        let m = e.torque_table_speed_kn.len();
        if m < 2 {
            return Err(c.fail(
                "engine.torque_table_speed_kn",
                format!("{m} entries"),
                "needs at least two points",
            ));
        }
        c.table(
            "engine.torque_table_speed_kn",
            &e.torque_table_speed_kn,
            m,
            0.0,
        )?;
        c.table("engine.torque_table_lbf_ft", &e.torque_table_lbf_ft, m, 0.0)?;
        c.increasing("engine.torque_table_speed_kn", &e.torque_table_speed_kn)?;
        Ok(())
    }

    fn validate_wind(&self, c: &Checker) -> Result<(), ConfigError> {
        let p = &self.principal;
        let w = &self.wind;
        c.positive("wind.frontal_area_ft2", w.frontal_area_ft2)?;
        c.positive("wind.side_area_ft2", w.side_area_ft2)?;
        c.positive("wind.length_oa_ft", w.length_oa_ft)?;
        c.positive("wind.air_density_lbm_ft3", w.air_density_lbm_ft3)?;
        c.positive("wind.water_density_lbm_ft3", w.water_density_lbm_ft3)?;
        for (i, f) in w.code_factors.iter().enumerate() {
            c.positive(&format!("wind.code_factors[{i}]"), *f)?;
        }
        for (i, f) in w.text_divisors.iter().enumerate() {
            c.positive(&format!("wind.text_divisors[{i}]"), *f)?;
        }
        c.finite("wind.lateral_centroid_ft", w.lateral_centroid_ft)?;
        if w.lateral_centroid_ft.abs() > 0.5 * p.length_ft {
            return Err(c.fail(
                "wind.lateral_centroid_ft",
                w.lateral_centroid_ft,
                &format!(
                    "must lie on the ship, within +-{:.1} ft (half of principal.length_ft)",
                    0.5 * p.length_ft
                ),
            ));
        }
        let b = &w.blendermann;
        c.positive("wind.blendermann.cdt", b.cdt)?;
        c.positive("wind.blendermann.cdl_af_bow", b.cdl_af_bow)?;
        c.positive("wind.blendermann.cdl_af_stern", b.cdl_af_stern)?;
        c.non_negative("wind.blendermann.delta", b.delta)?;
        if b.delta >= 2.0 {
            return Err(c.fail(
                "wind.blendermann.delta",
                b.delta,
                "must be below 2 (the coefficients' denominator would vanish)",
            ));
        }
        Ok(())
    }
}

impl SupplyHull {
    /// Checks every value; the first failure names its field.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let c = Checker { file };
        let p = &self.principal;
        c.positive("principal.length_ft", p.length_ft)?;
        c.positive("principal.beam_ft", p.beam_ft)?;
        c.positive("principal.draft_ft", p.draft_ft)?;
        c.positive("principal.displacement_lt", p.displacement_lt)?;
        let s = &self.stations;
        let n = s.x_ft.len();
        if n < 3 {
            return Err(c.fail(
                "stations.x_ft",
                format!("{n} entries"),
                "needs at least three stations",
            ));
        }
        c.table("stations.x_ft", &s.x_ft, n, f64::NEG_INFINITY)?;
        c.table("stations.section_area_ft2", &s.section_area_ft2, n, 0.0)?;
        c.table("stations.beam_ft", &s.beam_ft, n, 0.0)?;
        for i in 1..n {
            if s.x_ft[i].partial_cmp(&s.x_ft[i - 1]) != Some(std::cmp::Ordering::Less) {
                return Err(c.fail(
                    &format!("stations.x_ft[{i}]"),
                    s.x_ft[i],
                    "stations go from bow to stern: x_ft must decrease strictly",
                ));
            }
        }
        if s.beam_ft.iter().all(|b| *b == 0.0) {
            return Err(c.fail("stations.beam_ft", "all 0", "the waterline has no width"));
        }
        Ok(())
    }
}

impl Scenario {
    /// Checks every value; the first failure names its field.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let c = Checker { file };
        self.validate_run(&c)?;
        self.validate_ships_and_environment(&c)?;
        self.validate_waves(&c)?;
        self.validate_criteria(&c)?;
        self.validate_conning_officer(&c)?;
        self.validate_periods_and_network(&c)?;
        self.validate_geo(&c)?;
        crate::group::validate(self, file)?;
        match &self.nmea {
            Some(n) => self.validate_nmea(&c, n),
            None if self.controller == "nmea" => Err(c.fail(
                "controller",
                "\"nmea\"",
                "an NMEA device steers through the bridge: add an [nmea] table (or run with --controller nmea)",
            )),
            None => Ok(()),
        }
    }

    fn validate_geo(&self, c: &Checker) -> Result<(), ConfigError> {
        let g = &self.geo;
        c.finite("geo.origin_lat_deg", g.origin_lat_deg)?;
        c.finite("geo.origin_lon_deg", g.origin_lon_deg)?;
        if g.origin_lat_deg.abs() > 85.0 {
            return Err(c.fail(
                "geo.origin_lat_deg",
                g.origin_lat_deg,
                "must be within 85 deg of the equator",
            ));
        }
        if !(-180.0..=180.0).contains(&g.origin_lon_deg) {
            return Err(c.fail(
                "geo.origin_lon_deg",
                g.origin_lon_deg,
                "must be in [-180, 180]",
            ));
        }
        crate::geo::parse_utc(&g.start_utc)
            .map(drop)
            .map_err(|e: String| c.fail("geo.start_utc", format!("\"{}\"", g.start_utc), &e))
    }

    fn validate_nmea(&self, c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
        let addr = |field: &str, a: &str| {
            a.parse::<std::net::SocketAddr>().map(drop).map_err(|_| {
                c.fail(
                    field,
                    format!("\"{a}\""),
                    "must be IP:PORT, e.g. 127.0.0.1:10110",
                )
            })
        };
        addr("nmea.listen", &n.listen)?;
        for (i, u) in n.udp_to.iter().enumerate() {
            addr(&format!("nmea.udp_to[{i}]"), u)?;
        }
        for (field, t) in [
            ("nmea.talker_gnss", &n.talker_gnss),
            ("nmea.talker_heading", &n.talker_heading),
            ("nmea.talker_steering", &n.talker_steering),
            ("nmea.talker_engine", &n.talker_engine),
            ("nmea.talker_wind", &n.talker_wind),
        ] {
            if t.len() != 2 || !t.bytes().all(|b| b.is_ascii_uppercase()) {
                return Err(c.fail(field, format!("\"{t}\""), "must be two capital letters"));
            }
        }
        let base = f64::from(self.base_rate_hz);
        for (k, hz) in &n.rates_hz {
            let field = format!("nmea.rates_hz.{k}");
            if !NMEA_SENTENCES.iter().any(|(s, _)| s == k) {
                let known: Vec<_> = NMEA_SENTENCES.iter().map(|(s, _)| *s).collect();
                return Err(c.fail(
                    &field,
                    hz,
                    &format!("unknown sentence (known: {})", known.join(", ")),
                ));
            }
            c.non_negative(&field, *hz)?;
            if *hz > base {
                return Err(c.fail(&field, hz, "must not exceed the base rate (base_rate_hz)"));
            }
        }
        if !["gps", "simulator"].contains(&n.gnss_quality.as_str()) {
            return Err(c.fail(
                "nmea.gnss_quality",
                format!("\"{}\"", n.gnss_quality),
                "must be `gps` or `simulator`",
            ));
        }
        self.validate_nmea_identity_and_helm(c, n)
    }

    /// A group's bridge: the ship it speaks for, and room for every ship's MMSI.
    fn validate_nmea_group(&self, c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
        if !self.ships.is_empty() && n.supply_mmsi as usize + self.ships.len() > 999_999_999 {
            return Err(c.fail(
                "nmea.supply_mmsi",
                n.supply_mmsi,
                "a group's ships take supply_mmsi + 1, + 2, ...: they must have 9 digits too",
            ));
        }
        if let Some(ship) = &n.ship {
            let ok = self
                .ships
                .iter()
                .any(|s| s.name == *ship && s.role != crate::group::Role::Control);
            if !ok {
                return Err(c.fail(
                    "nmea.ship",
                    format!("\"{ship}\""),
                    "must name a receiver or lifeguard of the group's [[ship]] tables",
                ));
            }
        }
        Ok(())
    }

    fn validate_nmea_identity_and_helm(&self, c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
        if !(100_000_000..=999_999_999).contains(&n.supply_mmsi) {
            return Err(c.fail("nmea.supply_mmsi", n.supply_mmsi, "must have 9 digits"));
        }
        self.validate_nmea_group(c, n)?;
        if n.supply_imo > 999_999_999 {
            return Err(c.fail(
                "nmea.supply_imo",
                n.supply_imo,
                "must have at most 9 digits (0: not available)",
            ));
        }
        for (field, t, max) in [
            ("nmea.supply_call_sign", &n.supply_call_sign, 7),
            ("nmea.supply_destination", &n.supply_destination, 20),
        ] {
            let ok = t.len() <= max && t.bytes().all(|b| (0x20..0x60).contains(&b));
            if !ok {
                return Err(c.fail(field, format!("\"{t}\""), &format!("must be at most {max} characters of AIS text (capitals, digits, space and punctuation)")));
            }
        }
        let cf = &n.command_from;
        let cf_ok = cf == "server"
            || cf
                .strip_prefix("listen:")
                .is_some_and(|p| p.parse::<u16>().is_ok())
            || cf
                .strip_prefix("udp:")
                .is_some_and(|p| p.parse::<u16>().is_ok())
            || cf
                .strip_prefix("tcp://")
                .is_some_and(|a| a.parse::<std::net::SocketAddr>().is_ok());
        if !cf_ok {
            return Err(c.fail(
                "nmea.command_from",
                format!("\"{cf}\""),
                "must be `server`, `listen:PORT`, `tcp://IP:PORT` or `udp:PORT`",
            ));
        }
        if n.device != "first" && n.device.parse::<std::net::IpAddr>().is_err() {
            return Err(c.fail(
                "nmea.device",
                format!("\"{}\"", n.device),
                "must be `first` or an IP address",
            ));
        }
        c.positive("nmea.silent_after_s", n.silent_after_s)?;
        c.positive("nmea.first_command_within_s", n.first_command_within_s)?;
        if !["fail", "fallback"].contains(&n.on_silent.as_str()) {
            return Err(c.fail(
                "nmea.on_silent",
                format!("\"{}\"", n.on_silent),
                "must be `fail` or `fallback`",
            ));
        }
        if !["conning-officer", "station-keeper", "lqg"].contains(&n.fallback.as_str()) {
            return Err(c.fail(
                "nmea.fallback",
                format!("\"{}\"", n.fallback),
                "must be a built-in controller (conning-officer, station-keeper, lqg)",
            ));
        }
        c.positive("nmea.full_ahead_kn", n.full_ahead_kn)?;
        if n.client_queue == 0 || n.max_clients == 0 {
            return Err(c.fail(
                "nmea.client_queue",
                n.client_queue,
                "client_queue and max_clients must be at least 1",
            ));
        }
        Ok(())
    }

    fn validate_run(&self, c: &Checker) -> Result<(), ConfigError> {
        c.positive("duration_s", self.duration_s)?;
        if crate::time::Clock::from_rate_hz(self.base_rate_hz).is_none() {
            return Err(c.fail(
                "base_rate_hz",
                self.base_rate_hz,
                "must be a positive rate that divides one second into whole nanoseconds",
            ));
        }
        if self.duration_s > 86_400.0 * 30.0 {
            return Err(c.fail("duration_s", self.duration_s, "must be at most 30 days"));
        }
        if !crate::CONTROLLERS.contains(&self.controller.as_str()) {
            return Err(c.fail(
                "controller",
                format!("\"{}\"", self.controller),
                &format!(
                    "unknown controller (known: {})",
                    crate::CONTROLLERS.join(", ")
                ),
            ));
        }
        Ok(())
    }

    fn validate_ships_and_environment(&self, c: &Checker) -> Result<(), ConfigError> {
        c.finite("supply.course_deg", self.supply.course_deg)?;
        c.positive("supply.speed_kn", self.supply.speed_kn)?;
        c.finite(
            "receiver.start_sep_long_ft",
            self.receiver.start_sep_long_ft,
        )?;
        c.finite("receiver.start_sep_lat_ft", self.receiver.start_sep_lat_ft)?;
        c.positive("receiver.start_speed_kn", self.receiver.start_speed_kn)?;
        c.finite("station.sep_long_ft", self.station.sep_long_ft)?;
        c.finite("station.sep_lat_ft", self.station.sep_lat_ft)?;
        c.non_negative(
            "noise.position_variance_ft2",
            self.noise.position_variance_ft2,
        )?;
        c.non_negative("wind.speed_kn", self.wind.speed_kn)?;
        c.finite("wind.from_deg", self.wind.from_deg)?;
        c.non_negative("sea.speed_kn", self.sea.speed_kn)?;
        c.finite("sea.from_deg", self.sea.from_deg)?;
        c.positive("sea.wavelength_nd", self.sea.wavelength_nd)?;
        c.non_negative("sea.max_force_nd", self.sea.max_force_nd)?;
        c.non_negative("sea.random_variance", self.sea.random_variance)?;
        c.non_negative("current.speed_kn", self.current.speed_kn)?;
        c.finite("current.toward_deg", self.current.toward_deg)?;
        Ok(())
    }

    fn validate_waves(&self, c: &Checker) -> Result<(), ConfigError> {
        let w = &self.waves;
        if let Some(h) = w.significant_height_ft {
            c.non_negative("waves.significant_height_ft", h)?;
            if h > 60.0 {
                return Err(c.fail(
                    "waves.significant_height_ft",
                    h,
                    "must be at most 60 ft (a phenomenal sea, WMO code 9, starts at 46 ft)",
                ));
            }
        }
        if let Some(t) = w.peak_period_s {
            c.positive("waves.peak_period_s", t)?;
            if !(2.0..=30.0).contains(&t) {
                return Err(c.fail(
                    "waves.peak_period_s",
                    t,
                    "must lie between 2 and 30 s (wind seas and swell)",
                ));
            }
        }
        if let Some(d) = w.from_deg {
            c.finite("waves.from_deg", d)?;
        }
        if !(1.0..=10.0).contains(&w.gamma) {
            return Err(c.fail(
                "waves.gamma",
                w.gamma,
                "must lie between 1 (Pierson-Moskowitz) and 10",
            ));
        }
        if !(1..=200).contains(&w.components) {
            return Err(c.fail(
                "waves.components",
                w.components,
                "must lie between 1 and 200",
            ));
        }
        Ok(())
    }

    fn validate_criteria(&self, c: &Checker) -> Result<(), ConfigError> {
        let cr = &self.criteria;
        c.positive("criteria.lat_band_ft", cr.lat_band_ft)?;
        c.positive("criteria.long_band_ft", cr.long_band_ft)?;
        c.positive("criteria.max_rms_lat_err_ft", cr.max_rms_lat_err_ft)?;
        c.non_negative("criteria.approach_margin_ft", cr.approach_margin_ft)?;
        c.positive("criteria.max_time_to_station_s", cr.max_time_to_station_s)?;
        Ok(())
    }

    fn validate_conning_officer(&self, c: &Checker) -> Result<(), ConfigError> {
        let co = &self.conning_officer;
        c.positive("conning_officer.approach_speed_kn", co.approach_speed_kn)?;
        c.positive("conning_officer.slow_within_ft", co.slow_within_ft)?;
        c.non_negative("conning_officer.slow_margin_kn", co.slow_margin_kn)?;
        c.positive("conning_officer.station_lat_tol_ft", co.station_lat_tol_ft)?;
        c.positive("conning_officer.fine_lat_band_ft", co.fine_lat_band_ft)?;
        c.positive("conning_officer.fine_long_band_ft", co.fine_long_band_ft)?;
        if let Some(f) = co.rudder_limit_fraction_psi0 {
            c.positive("conning_officer.rudder_limit_fraction_psi0", f)?;
        }
        if let Some(g) = co.heading_gain {
            c.positive("conning_officer.heading_gain", g)?;
        }
        if let Some(d) = co.yaw_damping_s {
            c.non_negative("conning_officer.yaw_damping_s", d)?;
        }
        if let Some(d) = co.heading_integral_per_s {
            c.non_negative("conning_officer.heading_integral_per_s", d)?;
        }
        c.non_negative(
            "conning_officer.engine_gain_lbf_ft_per_fps",
            co.engine_gain_lbf_ft_per_fps,
        )?;
        c.positive("conning_officer.lane_lookahead_ft", co.lane_lookahead_ft)?;
        c.positive("conning_officer.close_in_ft", co.close_in_ft)?;
        if let Some(v) = co.lane_open_ft {
            c.non_negative("conning_officer.lane_open_ft", v)?;
        }
        c.positive(
            "conning_officer.max_approach_offset_deg",
            co.max_approach_offset_deg,
        )?;
        if co.max_approach_offset_deg > 60.0 {
            return Err(c.fail(
                "conning_officer.max_approach_offset_deg",
                co.max_approach_offset_deg,
                "must be at most 60 deg",
            ));
        }
        self.validate_conning_officer_station(c)
    }

    fn validate_conning_officer_station(&self, c: &Checker) -> Result<(), ConfigError> {
        let co = &self.conning_officer;
        for (name, v) in [
            (
                "conning_officer.station_heading_offset_deg",
                co.station_heading_offset_deg,
            ),
            (
                "conning_officer.station_rudder_limit_deg",
                co.station_rudder_limit_deg,
            ),
            (
                "conning_officer.station_lat_band_ft",
                co.station_lat_band_ft,
            ),
        ] {
            if let Some(v) = v {
                c.positive(name, v)?;
            }
        }
        for (name, v) in [
            (
                "conning_officer.lateral_trim_deg_per_ft_s",
                co.lateral_trim_deg_per_ft_s,
            ),
            (
                "conning_officer.speed_trim_kn_per_ft_s",
                co.speed_trim_kn_per_ft_s,
            ),
        ] {
            if let Some(v) = v {
                c.non_negative(name, v)?;
            }
        }
        c.non_negative("conning_officer.max_trim_deg", co.max_trim_deg)?;
        if let Some(v) = co.lat_damping_deg_per_fps {
            c.non_negative("conning_officer.lat_damping_deg_per_fps", v)?;
        }
        if let Some(v) = co.alongside_excess_kn {
            c.non_negative("conning_officer.alongside_excess_kn", v)?;
        }
        if let Some(v) = co.max_set_allowance_kn {
            c.non_negative("conning_officer.max_set_allowance_kn", v)?;
        }
        if let Some(t) = co.wave_filter_s {
            c.non_negative("conning_officer.wave_filter_s", t)?;
        }
        c.non_negative("conning_officer.max_speed_trim_kn", co.max_speed_trim_kn)?;
        Ok(())
    }

    fn validate_periods_and_network(&self, c: &Checker) -> Result<(), ConfigError> {
        for (name, p) in [
            ("periods.plant", self.periods.plant),
            ("periods.disturbance", self.periods.disturbance),
            ("periods.sensor", self.periods.sensor),
            ("periods.controller", self.periods.controller),
        ] {
            if p == 0 {
                return Err(c.fail(name, p, "must be at least 1 base step"));
            }
        }
        c.positive("network.partition_grace_s", self.network.partition_grace_s)?;
        if self.network.partition_grace_s > 3600.0 {
            return Err(c.fail(
                "network.partition_grace_s",
                self.network.partition_grace_s,
                "must be at most 3600 s",
            ));
        }
        c.positive("checkpoint.every_s", self.checkpoint.every_s)?;
        if self.restart.max_restarts > 100 {
            return Err(c.fail(
                "restart.max_restarts",
                self.restart.max_restarts,
                "must be at most 100",
            ));
        }
        if self.periods.plant != 1 {
            return Err(c.fail(
                "periods.plant",
                self.periods.plant,
                "the plant integrates every base step; its period must be 1",
            ));
        }
        Ok(())
    }
}
