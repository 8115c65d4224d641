//! The tables of the controllers a ship can have (docs/controllers.md) and
//! of the criteria a run is judged by.

use serde::{Deserialize, Serialize};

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
