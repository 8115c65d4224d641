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
    Rudder,
    Dome,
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
}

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
    pub conning_officer: ConningOfficer,
    #[serde(default)]
    pub station_keeper: StationKeeper,
    #[serde(default)]
    pub periods: Periods,
    #[serde(default)]
    pub network: Network,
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
    pub course_deg: f64,
    pub speed_kn: f64,
}
impl Default for Supply {
    fn default() -> Self {
        Supply {
            course_deg: 0.0,
            speed_kn: 14.0,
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

/// Ship-to-ship suction (Eq. 24).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Venturi {
    pub enabled: bool,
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
    /// Engine loop gain K [lbf ft per ft/s] (Ch. IV B: 100000).
    pub engine_gain_lbf_ft_per_fps: f64,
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
            engine_gain_lbf_ft_per_fps: 100_000.0,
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
    /// Largest heading offset from base course ordered in station keeping [deg].
    pub max_heading_offset_deg: Option<f64>,
    /// Correction gain alpha of the separation trackers, per step [-] (drift gain beta = alpha^2/(2 - alpha)).
    pub filter_alpha: Option<f64>,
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
    let hull: Hull = parse_toml(&text, path)?;
    hull.validate(path)?;
    Ok((hull, text))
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
    Ok(ResolvedScenario {
        scenario,
        scenario_file: path.to_path_buf(),
        hull,
        hull_file,
        hull_text,
        scenario_text,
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
        Ok(())
    }
}

impl Scenario {
    /// Checks every value; the first failure names its field.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let c = Checker { file };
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
        c.non_negative(
            "conning_officer.engine_gain_lbf_ft_per_fps",
            co.engine_gain_lbf_ft_per_fps,
        )?;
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
