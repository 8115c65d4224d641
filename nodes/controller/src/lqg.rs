//! The optimal station keeper (`--controller lqg`): a steady-state Kalman
//! filter and an LQR on the ship's own linearised model at the station,
//! computed at start from the hull's derivatives, so a new hull gets its
//! own controller (the thesis's Ch. VI B: "a comparison of classical and
//! optimal control"). Design notes, weights and the comparison:
//! docs/controllers.md, "The LQG station keeper".
//!
//! - **Approach**: the station keeper's (lane or pursuit, the speed
//!   schedule, the safety gate). The LQG takes over once the station keeper
//!   has the ship on station (within the fine band along, the station
//!   tolerance across), and hands it back for good if the lateral error
//!   ever leaves `[lqg] fallback_lat_ft` (a hard quartering sea can drive a
//!   rate-limited rudder into a growing oscillation that the classical
//!   helm, with its lower gains, rides out).
//! - **Models.** Lateral: sway and yaw of Eqs. (17)-(19) at the station's
//!   speed u0 (for `corrected` in real time, t' = t u/L, Eq. 4), the
//!   lateral separation y' = u sin(psi - psi0) + v, the rudder servo of
//!   Eq. (16) (its linear part) and two disturbance states, a lateral set b
//!   (current, steady sway) and a yaw acceleration d (wind and suction
//!   moments). Longitudinal: Eqs. (10)-(15) linearised at the trim of u0
//!   (shaft speed n0, torque Q0) and a set b_x along the track.
//! - **Kalman filter** (steady-state gains, DARE of the dual pair): lateral
//!   state [y, v, r, psi - psi0, b, d] from the noisy separation, the yaw
//!   rate and the heading, whose wave-frequency part counts as their
//!   measurement noise (the rudder is not to follow it); longitudinal
//!   [x, b_x] from the noisy separation and the log. The rudder angle and
//!   the shaft speed are not measured: the servo and the engine (Eqs. 10b,
//!   13-16) are deterministic, so the controller runs them on its own orders.
//! - **LQR** (DARE) on [e_y, v, r, psi - psi0, delta, int e_y, b, d, order]
//!   for the rate of the rudder order (so the orders stay within what the
//!   steering gear follows) and [e_x, u - u0, n - n0, int e_x, b_x] for the
//!   torque; weights by Bryson's rule from the largest acceptable
//!   excursions (`[lqg]`); the disturbance states decay slowly in the
//!   design so the pair stays stabilisable, which gives their feed-forward
//!   gains.
//! - Delay: the controller at step k reads the measurement of the state at
//!   t_{k-2} (Jacobi coupling through the sensor) and its order acts from
//!   t_k on; the filter runs at t_{k-2} and the LQR acts on the state
//!   predicted to t_k with the two orders already sent.
//! - Limits: the rudder order within the station-keeping limit, the torque
//!   within [0, 2 Q0]; each integral stops while its order is at a limit
//!   (anti-windup).

use crate::riccati;
use crate::station_keeper::StationKeeper;
use nalgebra::{DMatrix, DVector};
use unrep_msgs::{
    config::{Lqg as Params, FPS_PER_KN},
    Command, Measurement, Node, NodeError, Phase, Profile, ResolvedScenario, SimTime,
};
use unrep_plant::Derivatives;

/// Weights and noise model of the LQG (`[lqg]`), resolved.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Weights {
    /// Largest acceptable lateral error [ft] (Bryson's rule).
    pub lat_error_ft: f64,
    /// Largest acceptable heading offset from base course [deg].
    pub heading_deg: f64,
    /// Largest acceptable yaw rate [deg/s].
    pub yaw_rate_deg_s: f64,
    /// Largest acceptable rudder order [deg].
    pub rudder_deg: f64,
    /// Largest acceptable rate of the rudder order [deg/s].
    pub rudder_rate_deg_s: f64,
    /// Time constant of the integral weights [s]: int e weighted as e / T.
    pub integral_time_s: f64,
    /// Largest acceptable longitudinal error [ft].
    pub long_error_ft: f64,
    /// Largest acceptable speed deviation [ft/s].
    pub speed_fps: f64,
    /// Largest acceptable torque change as a fraction of the trim torque.
    pub torque_fraction: f64,
    /// Unmodelled sway acceleration: white noise intensity [(ft/s^2)^2 s].
    pub sway_accel_psd: f64,
    /// Unmodelled yaw acceleration [(rad/s^2)^2 s].
    pub yaw_accel_psd: f64,
    /// Random walk of the lateral and longitudinal sets [(ft/s)^2 / s].
    pub set_walk_psd: f64,
    /// Random walk of the yaw disturbance [(rad/s^2)^2 / s].
    pub yaw_walk_psd: f64,
    /// Wave-frequency yaw rate the filter treats as the rate gyro's noise [deg/s].
    pub wave_yaw_rate_deg_s: f64,
    /// Wave-frequency heading the filter treats as the gyro's noise [deg].
    pub wave_heading_deg: f64,
    /// Lateral error beyond which the LQG hands the ship back to the station keeper [ft].
    pub fallback_lat_ft: f64,
}

/// The profile's defaults (docs/controllers.md, "The LQG station keeper",
/// where the search that chose them is tabulated). The noise model: the
/// measurement noise is the scenario's own variance; what the model does
/// not predict (wave, wind and suction loads) enters as white sway and yaw
/// accelerations and as random walks of the two sets. The yaw rate is
/// measured all but exactly, so the filter's sway comes mostly from the yaw
/// equation and the sway intensity matters little below 1e-6; the set walk
/// is the knob: slow for thesis-1996 (its disturbances are steady), faster
/// for corrected, whose suction and wave drift change as the ship closes.
pub fn defaults(p: Profile) -> Weights {
    let base = Weights {
        lat_error_ft: 2.0,
        heading_deg: 3.0,
        yaw_rate_deg_s: 0.5,
        rudder_deg: 5.0,
        rudder_rate_deg_s: 1.0,
        integral_time_s: 60.0,
        long_error_ft: 4.0,
        speed_fps: 1.0,
        torque_fraction: 0.3,
        sway_accel_psd: 1e-6,
        yaw_accel_psd: 1e-9,
        set_walk_psd: 1e-7,
        yaw_walk_psd: 1e-12,
        wave_yaw_rate_deg_s: 0.05,
        wave_heading_deg: 0.1,
        fallback_lat_ft: 10.0,
    };
    match p {
        Profile::Thesis1996 => Weights {
            set_walk_psd: 1e-9,
            ..base
        },
        Profile::Corrected => Weights {
            set_walk_psd: 1e-5,
            ..base
        },
    }
}

fn resolve(p: Profile, o: &Params) -> Weights {
    let d = defaults(p);
    Weights {
        lat_error_ft: o.lat_error_ft.unwrap_or(d.lat_error_ft),
        heading_deg: o.heading_deg.unwrap_or(d.heading_deg),
        yaw_rate_deg_s: o.yaw_rate_deg_s.unwrap_or(d.yaw_rate_deg_s),
        rudder_deg: o.rudder_deg.unwrap_or(d.rudder_deg),
        rudder_rate_deg_s: o.rudder_rate_deg_s.unwrap_or(d.rudder_rate_deg_s),
        integral_time_s: o.integral_time_s.unwrap_or(d.integral_time_s),
        long_error_ft: o.long_error_ft.unwrap_or(d.long_error_ft),
        speed_fps: o.speed_fps.unwrap_or(d.speed_fps),
        torque_fraction: o.torque_fraction.unwrap_or(d.torque_fraction),
        sway_accel_psd: o.sway_accel_psd.unwrap_or(d.sway_accel_psd),
        yaw_accel_psd: o.yaw_accel_psd.unwrap_or(d.yaw_accel_psd),
        set_walk_psd: o.set_walk_psd.unwrap_or(d.set_walk_psd),
        yaw_walk_psd: o.yaw_walk_psd.unwrap_or(d.yaw_walk_psd),
        wave_yaw_rate_deg_s: o.wave_yaw_rate_deg_s.unwrap_or(d.wave_yaw_rate_deg_s),
        wave_heading_deg: o.wave_heading_deg.unwrap_or(d.wave_heading_deg),
        fallback_lat_ft: o.fallback_lat_ft.unwrap_or(d.fallback_lat_ft),
    }
}

/// Sway and yaw of Eqs. (17)-(19) at surge speed `u_fps`, in real time:
/// v' = a_vv v + a_vr r + b_v delta, r' = a_rv v + a_rr r + b_r delta
/// (delta in degrees), and the servo delta' = k (order - delta), Eq. (16).
/// For thesis-1996 the plant integrates A' and B' per second (point 14);
/// for corrected, t' = t u/L, v' = v/u, r' = r L/u (Eq. 4).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lateral {
    pub a_vv: f64,
    pub a_vr: f64,
    pub b_v: f64,
    pub a_rv: f64,
    pub a_rr: f64,
    pub b_r: f64,
    pub servo_per_s: f64,
}

impl Lateral {
    pub fn at(d: &Derivatives, u_fps: f64) -> Lateral {
        let (a, b, rad) = (&d.Apri, &d.Bpri, std::f64::consts::PI / 180.0);
        match d.profile {
            Profile::Thesis1996 => Lateral {
                a_vv: a[0][0],
                a_vr: a[0][1],
                b_v: b[0] * rad,
                a_rv: a[1][0],
                a_rr: a[1][1],
                b_r: b[1] * rad,
                servo_per_s: d.Kgpri,
            },
            Profile::Corrected => {
                let (l, u) = (d.L_ft, u_fps);
                Lateral {
                    a_vv: a[0][0] * u / l,
                    a_vr: a[0][1] * u,
                    b_v: b[0] * u * u / l * rad,
                    a_rv: a[1][0] * u / (l * l),
                    a_rr: a[1][1] * u / l,
                    b_r: b[1] * u * u / (l * l) * rad,
                    servo_per_s: d.Kg,
                }
            }
        }
    }
}

/// Surge and shaft of Eqs. (10)-(15) linearised at the trim of `u0_fps`:
/// u' = K1 n|n| - K2 u|u|, n' = K5 Q - K4 n|n| - K3 n.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Longitudinal {
    pub u0_fps: f64,
    pub n0_rps: f64,
    pub q0_lbf_ft: f64,
    /// du' = a_uu du + a_un dn.
    pub a_uu: f64,
    pub a_un: f64,
    /// dn' = a_nn dn + b_n dQ/Q0.
    pub a_nn: f64,
    pub b_n: f64,
}

impl Longitudinal {
    pub fn at(d: &Derivatives, u0_fps: f64) -> Longitudinal {
        let n0 = d.trim_shaft_rps(u0_fps);
        let q0 = d.trim_torque_lbf_ft(n0);
        Longitudinal {
            u0_fps,
            n0_rps: n0,
            q0_lbf_ft: q0,
            a_uu: -2.0 * d.K2 * u0_fps,
            a_un: 2.0 * d.K1 * n0,
            a_nn: -(2.0 * d.K4 * n0 + d.K3),
            b_n: d.K5 * q0,
        }
    }
}

fn mat(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_row_slice(v))
}

/// Rows of a matrix, for the snapshot (plain data).
fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// Time constant of the disturbance states in the LQR design [s]: long
/// against the loop, so the feed-forward is nearly that of a constant.
const DISTURBANCE_DESIGN_S: f64 = 5_000.0;

/// The gains the design computes (plain rows, so a snapshot carries them).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Design {
    /// Lateral filter: x+ = Phi x + Gamma [w, delta], x = [y, v, r, psi - psi0, b, d].
    pub lat_phi: Vec<Vec<f64>>,
    pub lat_gamma: Vec<Vec<f64>>,
    /// Its gain on [y, r, psi] innovations.
    pub lat_kalman: Vec<Vec<f64>>,
    /// LQR for the rudder order on [e_y, v, r, psi, delta, int e_y, b, d].
    pub lat_lqr: Vec<f64>,
    /// Longitudinal filter: x+ = x + dt (w + b_x), gain on the x innovation.
    pub long_kalman: [f64; 2],
    /// LQR for dQ/Q0 on [e_x, du, dn, int e_x, b_x].
    pub long_lqr: Vec<f64>,
    /// The regulators' discretised models (rows of Phi, the input column),
    /// to predict the state to the step an order acts at.
    pub lat_control_model: (Vec<Vec<f64>>, Vec<f64>),
    pub long_control_model: (Vec<Vec<f64>>, Vec<f64>),
    /// Closed-loop spectral radii (lateral, longitudinal): below 1.
    pub spectral_radius: (f64, f64),
    pub lateral: Lateral,
    pub longitudinal: Longitudinal,
    pub dt_s: f64,
}

impl Design {
    /// Designs filter and regulator for `d` at speed `u0_fps`, sampled every
    /// `dt_s`, measurement variance `var_ft2`.
    pub fn new(
        d: &Derivatives,
        w: &Weights,
        u0_fps: f64,
        dt_s: f64,
        var_ft2: f64,
    ) -> Result<Design, String> {
        let la = Lateral::at(d, u0_fps);
        let lo = Longitudinal::at(d, u0_fps);
        let (lat_phi, lat_gamma, lat_kalman) = lateral_filter(&la, w, dt_s, var_ft2)?;
        let (lat_phi_c, lat_gamma_c) = lateral_lqr_model(&la, u0_fps, dt_s);
        let (lat_lqr, rho_lat) = bryson(
            &lat_phi_c,
            &lat_gamma_c,
            &lateral_largest(w),
            w.rudder_rate_deg_s,
            dt_s,
        )?;
        let long_kalman = longitudinal_filter(w, dt_s, var_ft2)?;
        let (long_phi_c, long_gamma_c) = longitudinal_lqr_model(&lo, dt_s);
        let (long_lqr, rho_long) = bryson(
            &long_phi_c,
            &long_gamma_c,
            &longitudinal_largest(w),
            w.torque_fraction,
            dt_s,
        )?;
        Ok(Design {
            lat_phi: rows(&lat_phi),
            lat_gamma: rows(&lat_gamma),
            lat_kalman: rows(&lat_kalman),

            lat_lqr: lat_lqr.iter().copied().collect(),
            long_kalman,
            long_lqr: long_lqr.iter().copied().collect(),
            lat_control_model: plain_model(&lat_phi_c, &lat_gamma_c),
            long_control_model: plain_model(&long_phi_c, &long_gamma_c),
            spectral_radius: (rho_lat, rho_long),
            lateral: la,
            longitudinal: lo,
            dt_s,
        })
    }
}

/// A filter's discretised model (Phi, Gamma) and its steady-state gain.
type FilterDesign = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// The lateral filter's model and steady-state gain.
fn lateral_filter(
    la: &Lateral,
    w: &Weights,
    dt_s: f64,
    var_ft2: f64,
) -> Result<FilterDesign, String> {
    // x = [y, v, r, psi, b, d]; inputs [w (own lateral speed, ft/s), delta (deg)].
    #[rustfmt::skip]
    let a = mat(6, 6, &[
        0.0, 1.0, 0.0, 0.0, 1.0, 0.0,
        0.0, la.a_vv, la.a_vr, 0.0, 0.0, 0.0,
        0.0, la.a_rv, la.a_rr, 0.0, 0.0, 1.0,
        0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ]);
    #[rustfmt::skip]
    let b = mat(6, 2, &[
        1.0, 0.0,
        0.0, la.b_v,
        0.0, la.b_r,
        0.0, 0.0,
        0.0, 0.0,
        0.0, 0.0,
    ]);
    let (phi, gamma) = riccati::discretise(&a, &b, dt_s);
    let q = diag(&[
        1e-9,
        w.sway_accel_psd,
        w.yaw_accel_psd,
        1e-12,
        w.set_walk_psd,
        w.yaw_walk_psd,
    ]) * dt_s;
    // Gyro and rate gyro are exact, but the ship's wave-frequency yaw is
    // not for the rudder to follow: it counts as their measurement noise.
    let r = diag(&[
        var_ft2.max(0.01),
        w.wave_yaw_rate_deg_s.to_radians().powi(2),
        w.wave_heading_deg.to_radians().powi(2),
    ]);
    #[rustfmt::skip]
    let c = mat(3, 6, &[
        1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
    ]);
    let (l, _) = riccati::kalman(&phi, &c, &q, &r)?;
    Ok((phi, gamma, l))
}

/// The rudder LQR's model, s = [e_y, v, r, psi, delta, int e_y, b, d,
/// order], input the rate of the rudder order [deg/s]: weighting the rate
/// keeps the orders within what the steering gear can follow; discretised.
fn lateral_lqr_model(la: &Lateral, u0_fps: f64, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let tau = -1.0 / DISTURBANCE_DESIGN_S;
    let k = la.servo_per_s;
    #[rustfmt::skip]
    let a = mat(9, 9, &[
        0.0, 1.0, 0.0, u0_fps, 0.0, 0.0, 1.0, 0.0, 0.0,
        0.0, la.a_vv, la.a_vr, 0.0, la.b_v, 0.0, 0.0, 0.0, 0.0,
        0.0, la.a_rv, la.a_rr, 0.0, la.b_r, 0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, -k, 0.0, 0.0, 0.0, k,
        1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, tau, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, tau, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ]);
    let b = mat(9, 1, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    riccati::discretise(&a, &b, dt_s)
}

/// An LQR by Bryson's rule: each state weighted by the inverse square of
/// its largest acceptable value (`f64::INFINITY`: not weighted), the input
/// likewise; returns the gain row and the closed-loop spectral radius.
fn bryson(
    phi: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
    largest: &[f64],
    largest_input: f64,
    dt_s: f64,
) -> Result<(DMatrix<f64>, f64), String> {
    let inv2 = |x: f64| 1.0 / (x * x);
    let q = diag(&largest.iter().map(|&x| inv2(x)).collect::<Vec<_>>()) * dt_s;
    let r = DMatrix::from_element(1, 1, inv2(largest_input) * dt_s);
    let (k, _) = riccati::lqr(phi, gamma, &q, &r)?;
    let rho = riccati::spectral_radius(&(phi - gamma * &k));
    Ok((k, rho))
}

/// The largest acceptable values of the rudder LQR's states, [e_y, v, r,
/// psi, delta, int e_y, b, d, order] (infinite: not weighted).
fn lateral_largest(w: &Weights) -> [f64; 9] {
    let free = f64::INFINITY;
    [
        w.lat_error_ft,
        free,
        w.yaw_rate_deg_s.to_radians(),
        w.heading_deg.to_radians(),
        free,
        w.lat_error_ft * w.integral_time_s,
        free,
        free,
        w.rudder_deg,
    ]
}

/// The longitudinal filter: x+ = x + dt (w + b), b+ = b; z = x.
fn longitudinal_filter(w: &Weights, dt_s: f64, var_ft2: f64) -> Result<[f64; 2], String> {
    let phi = mat(2, 2, &[1.0, dt_s, 0.0, 1.0]);
    let q = diag(&[1e-9, w.set_walk_psd]) * dt_s;
    let r = DMatrix::from_element(1, 1, var_ft2.max(0.01));
    let (l, _) = riccati::kalman(&phi, &mat(1, 2, &[1.0, 0.0]), &q, &r)?;
    Ok([l[(0, 0)], l[(1, 0)]])
}

/// The torque LQR's model, s = [e_x, du, dn, int e_x, b_x], input dQ/Q0; discretised.
fn longitudinal_lqr_model(lo: &Longitudinal, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let tau = -1.0 / DISTURBANCE_DESIGN_S;
    #[rustfmt::skip]
    let a = mat(5, 5, &[
        0.0, 1.0, 0.0, 0.0, 1.0,
        0.0, lo.a_uu, lo.a_un, 0.0, 0.0,
        0.0, 0.0, lo.a_nn, 0.0, 0.0,
        1.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, tau,
    ]);
    let b = mat(5, 1, &[0.0, 0.0, lo.b_n, 0.0, 0.0]);
    riccati::discretise(&a, &b, dt_s)
}

/// The largest acceptable values of the torque LQR's states, [e_x, du,
/// dn, int e_x, b_x] (infinite: not weighted).
fn longitudinal_largest(w: &Weights) -> [f64; 5] {
    let free = f64::INFINITY;
    [
        w.long_error_ft,
        w.speed_fps,
        free,
        w.long_error_ft * w.integral_time_s,
        free,
    ]
}

/// The rudder servo of Eq. (16) over `dt_s`: the error limited to
/// +-`max_error_deg` (a ramp at the servo's top rate), then exponential;
/// held by the stops.
pub fn servo_deg(
    delta_deg: f64,
    order_deg: f64,
    k_per_s: f64,
    max_error_deg: f64,
    stop_deg: f64,
    dt_s: f64,
) -> f64 {
    let mut delta = delta_deg;
    let mut t = dt_s;
    let e = order_deg - delta;
    if e.abs() > max_error_deg {
        let ramp_s = (e.abs() - max_error_deg) / (k_per_s * max_error_deg);
        if ramp_s >= t {
            return (delta + e.signum() * k_per_s * max_error_deg * t).clamp(-stop_deg, stop_deg);
        }
        delta += e.signum() * (e.abs() - max_error_deg);
        t -= ramp_s;
    }
    (order_deg - (order_deg - delta) * (-k_per_s * t).exp()).clamp(-stop_deg, stop_deg)
}

/// The engine of Eq. (10b) over `dt_s` with torque `q_lbf_ft` (RK4 in 4 sub-steps).
pub fn shaft_rps(d: &Derivatives, n_rps: f64, q_lbf_ft: f64, dt_s: f64) -> f64 {
    let f = |n: f64| d.K5 * q_lbf_ft - d.K4 * n * n.abs() - d.K3 * n;
    let h = dt_s / 4.0;
    let mut n = n_rps;
    for _ in 0..4 {
        let k1 = f(n);
        let k2 = f(n + 0.5 * h * k1);
        let k3 = f(n + 0.5 * h * k2);
        let k4 = f(n + h * k3);
        n += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    n
}

/// Who steers: the station keeper (approach, or after a hand-back) or the LQG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    Approach,
    Engaged,
    /// The lateral error left the hand-back band: the station keeper has
    /// the ship for the rest of the run.
    HandedBack,
}

/// The LQG node: the station keeper until the ship is on station (within
/// the fine band along, the station tolerance across), then filter and
/// regulator; back to the station keeper for good if the lateral error
/// ever leaves `[lqg] fallback_lat_ft`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Lqg {
    sk: StationKeeper,
    design: Design,
    d: Derivatives,
    max_error_deg: f64,
    stop_deg: f64,
    rudder_limit_deg: f64,
    base_course_rad: f64,
    base_speed_fps: f64,
    station_long_ft: f64,
    station_lat_ft: f64,
    fine_band_ft: f64,
    opening: crate::guidance::Opening,
    /// Orders sent and not yet behind the measurement: (rudder deg, torque lbf ft).
    sent: std::collections::VecDeque<(f64, f64)>,
    /// Servo and engine run on the orders, at the measurement's time.
    delta_deg: f64,
    n_rps: f64,
    /// Filters: [y, v, r, psi - psi0, b, d] and [x, b_x]; the last own velocities (lateral, along).
    lat: [f64; 6],
    long: [f64; 2],
    last_w: (f64, f64),
    started: bool,
    mode: Mode,
    /// Lateral errors at which the LQG takes over and hands back [ft].
    engage_lat_ft: f64,
    fallback_lat_ft: f64,
    int_lat_ft_s: f64,
    int_long_ft_s: f64,
}

fn apply(m: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    m.iter()
        .map(|row| row.iter().zip(x).map(|(a, b)| a * b).sum())
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The LQR's discretised model of `a`, `b` as plain rows.
fn plain_model(phi: &DMatrix<f64>, gamma: &DMatrix<f64>) -> (Vec<Vec<f64>>, Vec<f64>) {
    (rows(phi), gamma.column(0).iter().copied().collect())
}

impl Lqg {
    pub fn new(s: &ResolvedScenario) -> Result<Lqg, String> {
        let sc = &s.scenario;
        let d = unrep_plant::derive(&s.hull, sc.profile);
        let w = resolve(sc.profile, &sc.lqg);
        let dt_s = s.clock().dt_s() * sc.periods.controller as f64;
        let course = sc.supply.course_deg.to_radians();
        let current_along_fps =
            sc.current.speed_kn * FPS_PER_KN * (sc.current.toward_deg.to_radians() - course).cos();
        let u0 = sc.supply.speed_kn * FPS_PER_KN - current_along_fps;
        let design = Design::new(&d, &w, u0, dt_s, sc.noise.position_variance_ft2)?;
        Ok(Lqg {
            sk: StationKeeper::new(s),
            max_error_deg: s.hull.rudder.max_error_deg,
            stop_deg: s.hull.rudder.stop_deg,
            rudder_limit_deg: s.hull.rudder.stop_deg.min(15.0),
            base_course_rad: course,
            base_speed_fps: sc.supply.speed_kn * FPS_PER_KN,
            station_long_ft: sc.station.sep_long_ft,
            station_lat_ft: sc.station.sep_lat_ft,
            fine_band_ft: sc.conning_officer.fine_long_band_ft,
            opening: crate::guidance::Opening::new(s),
            sent: Default::default(),
            delta_deg: 0.0,
            n_rps: 0.0,
            lat: [0.0; 6],
            long: [0.0; 2],
            last_w: (0.0, 0.0),
            started: false,
            mode: Mode::Approach,
            engage_lat_ft: sc.conning_officer.station_lat_tol_ft,
            fallback_lat_ft: w.fallback_lat_ft,
            int_lat_ft_s: 0.0,
            int_long_ft_s: 0.0,
            design,
            d,
        })
    }

    /// The gains computed at start.
    pub fn design(&self) -> &Design {
        &self.design
    }

    /// Own velocities relative to the guide, in its frame, from gyro and
    /// log and the filter's sway: (across, along less the guide's speed).
    fn own_fps(&self, m: &Measurement, v_fps: f64) -> (f64, f64) {
        let (s, c) = (m.heading_rad - self.base_course_rad).sin_cos();
        (
            m.surge_fps * s + v_fps * c,
            m.surge_fps * c - v_fps * s - self.base_speed_fps,
        )
    }

    /// Brings servo, engine and both filters to the measurement's time.
    fn filter(&mut self, m: &Measurement) {
        let dt = self.design.dt_s;
        if !self.started {
            self.started = true;
            let rel = crate::wrap_pi(m.heading_rad - self.base_course_rad);
            self.lat = [m.sep_lat_ft, 0.0, m.yaw_rate_rad_s, rel, 0.0, 0.0];
            self.long = [m.sep_long_ft, 0.0];
            self.n_rps = self.d.trim_shaft_rps(m.surge_fps);
            self.last_w = self.own_fps(m, 0.0);
            return;
        }
        let delta0 = self.delta_deg;
        if self.sent.len() >= 3 {
            let (rudder, torque) = self.sent.pop_front().unwrap_or_default();
            self.delta_deg = servo_deg(
                self.delta_deg,
                rudder,
                self.design.lateral.servo_per_s,
                self.max_error_deg,
                self.stop_deg,
                dt,
            );
            self.n_rps = shaft_rps(&self.d, self.n_rps, torque, dt);
        }
        // Own lateral speed from gyro and log (the sway is the filter's).
        let w = self.own_fps(m, 0.0);
        let w_lat = 0.5 * (w.0 + self.last_w.0);
        let delta = 0.5 * (delta0 + self.delta_deg);
        let mut x = apply(&self.design.lat_phi, &self.lat);
        let g = apply(&self.design.lat_gamma, &[w_lat, delta]);
        x.iter_mut().zip(&g).for_each(|(a, b)| *a += b);
        let rel = crate::wrap_pi(m.heading_rad - self.base_course_rad);
        let innov = [
            m.sep_lat_ft - x[0],
            m.yaw_rate_rad_s - x[2],
            crate::wrap_pi(rel - x[3]),
        ];
        let gain = &self.design.lat_kalman;
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += dot(&gain[i], &innov);
        }
        self.lat.copy_from_slice(&x);
        // Along: the own speed less the guide's, with the filter's sway.
        let wv = self.own_fps(m, self.lat[1]);
        let w_long = 0.5 * (wv.1 + self.last_w.1);
        let pred = self.long[0] + dt * (w_long + self.long[1]);
        let r = m.sep_long_ft - pred;
        let [k0, k1] = self.design.long_kalman;
        self.long = [pred + k0 * r, self.long[1] + k1 * r];
        self.last_w = (w.0, wv.1);
    }
}

impl Lqg {
    /// The regulators' states predicted from the measurement's time to the
    /// step the next order acts at, with the orders sent since.
    fn predicted(&self, m: &Measurement) -> (Vec<f64>, Vec<f64>) {
        let [y, v, r, psi, b, dd] = self.lat;
        let dx = self.station_long_ft - self.long[0];
        let target = self.opening.target_lat_ft(self.station_lat_ft, dx);
        let lo = &self.design.longitudinal;
        let mut lat = vec![
            y - target,
            v,
            r,
            psi,
            self.delta_deg,
            self.int_lat_ft_s,
            b,
            dd,
            self.sent.back().map_or(0.0, |o| o.0),
        ];
        let mut long = vec![
            self.long[0] - self.station_long_ft,
            m.surge_fps - lo.u0_fps,
            self.n_rps - lo.n0_rps,
            self.int_long_ft_s,
            self.long[1],
        ];
        let (lp, _) = &self.design.lat_control_model;
        let (gp, gg) = &self.design.long_control_model;
        // The orders not yet behind the measurement, oldest first (all but
        // the one consumed next step when three are queued).
        for &(rudder, torque) in self.sent.iter().skip(self.sent.len().saturating_sub(2)) {
            // Each order held over its step (the order state is the order).
            lat[8] = rudder;
            lat = apply(lp, &lat);
            let q = torque / lo.q0_lbf_ft - 1.0;
            long = apply(gp, &long);
            long.iter_mut().zip(gg).for_each(|(x, g)| *x += g * q);
        }
        // The integrals are the controller's own: not predicted.
        lat[5] = self.int_lat_ft_s;
        long[3] = self.int_long_ft_s;
        (lat, long)
    }

    /// The LQG's orders (rudder deg, torque lbf ft) from the filtered state.
    fn regulate(&mut self, m: &Measurement) -> (f64, f64) {
        let (lat, long) = self.predicted(m);
        let dt = self.design.dt_s;
        let lim = self.rudder_limit_deg;
        let rate = -dot(&self.design.lat_lqr, &lat);
        let free = lat[8] + rate * dt;
        let rudder = free.clamp(-lim, lim);
        // Anti-windup: integrate while the order is inside its limit, or
        // when the integral would bring it back.
        let k_int = self.design.lat_lqr[5];
        if free.abs() < lim || (free > 0.0) == (-k_int * lat[0] < 0.0) {
            self.int_lat_ft_s += lat[0] * dt;
        }
        let lo = self.design.longitudinal;
        let free_q = -dot(&self.design.long_lqr, &long);
        let q = free_q.clamp(-1.0, 1.0);
        let k_int = self.design.long_lqr[3];
        if free_q.abs() < 1.0 || (free_q > 0.0) == (-k_int * long[0] < 0.0) {
            self.int_long_ft_s += long[0] * dt;
        }
        (rudder, lo.q0_lbf_ft * (1.0 + q))
    }
}

impl Node for Lqg {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;

    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        // The station keeper runs throughout: it steers the approach, and
        // its trackers stay warm.
        let sk = self.sk.step(time, m)?;
        self.filter(m);
        let e_x = self.long[0] - self.station_long_ft;
        let e_y = self.lat[0] - self.opening.target_lat_ft(self.station_lat_ft, -e_x);
        match self.mode {
            // Takes over once the station keeper has the ship on station.
            Mode::Approach
                if self.sk.phase() == Phase::StationKeeping
                    && e_x.abs() <= self.fine_band_ft
                    && e_y.abs() <= self.engage_lat_ft =>
            {
                self.mode = Mode::Engaged;
            }
            // Hands the ship back, for good, when it has lost the station.
            Mode::Engaged if e_y.abs() > self.fallback_lat_ft => self.mode = Mode::HandedBack,
            _ => {}
        }
        let out = if self.mode == Mode::Engaged {
            let (rudder_cmd_deg, torque_cmd_lbf_ft) = self.regulate(m);
            Command {
                time,
                rudder_cmd_deg,
                torque_cmd_lbf_ft,
                speed_cmd_kn: self.design.longitudinal.u0_fps / FPS_PER_KN,
                heading_cmd_rad: self.base_course_rad,
                phase: Phase::StationKeeping,
            }
        } else {
            sk
        };
        self.sent
            .push_back((out.rudder_cmd_deg, out.torque_cmd_lbf_ft));
        unrep_msgs::finite_or_fail("controller", time, "output", out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::{config::load_scenario, Disturbance, ShipState};
    use unrep_plant::{Plant, PlantInput};

    fn scenario(p: Profile) -> ResolvedScenario {
        let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-full.toml");
        load_scenario(&f, Some(p), None).unwrap()
    }

    /// The accelerations of the plant itself (one RK4 step of 1e-4 s from
    /// a state), by finite differences: an independent check of the
    /// linearisation the design uses.
    fn plant_accelerations(s: &ResolvedScenario, u: f64, v: f64, r: f64, delta: f64) -> (f64, f64) {
        let h = 1e-4;
        let st = ShipState {
            surge_fps: u,
            sway_fps: v,
            yaw_rate_rad_s: r,
            rudder_deg: delta,
            ..Default::default()
        };
        let mut p = Plant::build(&s.hull, s.profile(), h, st);
        let zero = SimTime { step: 0, t_ns: 0 };
        let a = p.step(zero, &PlantInput::default()).unwrap();
        let input = PlantInput {
            command: Command {
                rudder_cmd_deg: delta,
                torque_cmd_lbf_ft: 0.0,
                ..Default::default()
            },
            disturbance: Disturbance::default(),
        };
        let b = p
            .step(
                SimTime {
                    step: 1,
                    t_ns: 100_000,
                },
                &input,
            )
            .unwrap();
        (
            (b.sway_fps - a.sway_fps) / h,
            (b.yaw_rate_rad_s - a.yaw_rate_rad_s) / h,
        )
    }

    #[test]
    fn the_lateral_model_is_the_plants_own_linearisation() {
        for p in [Profile::Thesis1996, Profile::Corrected] {
            let s = scenario(p);
            let d = unrep_plant::derive(&s.hull, p);
            let u = 14.0 * FPS_PER_KN;
            let la = Lateral::at(&d, u);
            // The plant is linear in v, r and delta at a fixed surge speed:
            // each unit state alone gives one column.
            for (v, r, delta, want) in [
                (1.0, 0.0, 0.0, (la.a_vv, la.a_rv)),
                (0.0, 0.01, 0.0, (la.a_vr * 0.01, la.a_rr * 0.01)),
                (0.0, 0.0, 5.0, (la.b_v * 5.0, la.b_r * 5.0)),
            ] {
                let got = plant_accelerations(&s, u, v, r, delta);
                for (g, w) in [(got.0, want.0), (got.1, want.1)] {
                    assert!(
                        (g - w).abs() <= 1e-3 * w.abs().max(1e-9),
                        "{p}: v {v} r {r} delta {delta}: plant {g:e}, model {w:e}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_engine_model_is_the_plants_own_linearisation() {
        let s = scenario(Profile::Corrected);
        let d = unrep_plant::derive(&s.hull, Profile::Corrected);
        let u0 = 14.0 * FPS_PER_KN;
        let lo = Longitudinal::at(&d, u0);
        // Trim: steady shaft and surge (Eqs. 10a, 10b at rest).
        assert!((d.K1 * lo.n0_rps.powi(2) - d.K2 * u0 * u0).abs() < 1e-9 * d.K2 * u0 * u0);
        assert!((shaft_rps(&d, lo.n0_rps, lo.q0_lbf_ft, 1.0) - lo.n0_rps).abs() < 1e-9 * lo.n0_rps);
        // Central differences of the nonlinear shaft and surge terms.
        let (dn, du) = (1e-4, 1e-4);
        let f_n = |n: f64| d.K5 * lo.q0_lbf_ft - d.K4 * n * n - d.K3 * n;
        let f_u = |u: f64, n: f64| d.K1 * n * n - d.K2 * u * u;
        let a_nn = (f_n(lo.n0_rps + dn) - f_n(lo.n0_rps - dn)) / (2.0 * dn);
        let a_un = (f_u(u0, lo.n0_rps + dn) - f_u(u0, lo.n0_rps - dn)) / (2.0 * dn);
        let a_uu = (f_u(u0 + du, lo.n0_rps) - f_u(u0 - du, lo.n0_rps)) / (2.0 * du);
        for (got, want) in [(lo.a_nn, a_nn), (lo.a_un, a_un), (lo.a_uu, a_uu)] {
            assert!((got - want).abs() < 1e-6 * want.abs(), "{got} vs {want}");
        }
    }

    #[test]
    fn the_servo_ramps_at_its_top_rate_then_closes_exponentially() {
        // Gain 0.5 /s, error limited to 4 deg: top rate 2 deg/s. From 0 to
        // an order of 10 deg: the ramp lasts (10 - 4)/2 = 3 s, then the
        // error decays as 4 e^(-0.5 t).
        let at = |t: f64| servo_deg(0.0, 10.0, 0.5, 4.0, 35.0, t);
        assert!((at(1.5) - 3.0).abs() < 1e-12);
        assert!((at(5.0) - (10.0 - 4.0 * (-1.0f64).exp())).abs() < 1e-12);
        // Stepwise over 0.05 s it is the same curve.
        let mut x = 0.0;
        for _ in 0..100 {
            x = servo_deg(x, 10.0, 0.5, 4.0, 35.0, 0.05);
        }
        assert!((x - at(5.0)).abs() < 1e-9, "{x} vs {}", at(5.0));
        // The stops hold it.
        assert_eq!(servo_deg(34.0, 90.0, 0.5, 4.0, 35.0, 10.0), 35.0);
    }

    #[test]
    fn it_takes_over_on_station_and_hands_back_for_good_when_off_it() {
        let s = scenario(Profile::Corrected);
        let mut lqg = Lqg::new(&s).unwrap();
        let mut sk = StationKeeper::new(&s);
        let mut k = 0;
        let mut step = |lqg: &mut Lqg, lat: f64| {
            let t = s.clock().at(k);
            let m = Measurement {
                time: t,
                sep_long_ft: 0.0,
                sep_lat_ft: lat,
                heading_rad: 0.0,
                surge_fps: 14.0 * FPS_PER_KN,
                yaw_rate_rad_s: 0.0,
            };
            k += 1;
            (lqg.step(t, &m).unwrap(), sk.step(t, &m).unwrap())
        };
        // On station: the LQG takes over (its own speed order, u0).
        for _ in 0..200 {
            step(&mut lqg, 130.0);
        }
        assert_eq!(lqg.mode, Mode::Engaged);
        // 30 ft off: once the filter sees it beyond 10 ft, the station
        // keeper steers again, and stays in charge back on station.
        for _ in 0..2_000 {
            step(&mut lqg, 160.0);
        }
        assert_eq!(lqg.mode, Mode::HandedBack);
        for _ in 0..200 {
            let (a, b) = step(&mut lqg, 130.0);
            assert_eq!(a, b);
        }
        assert_eq!(lqg.mode, Mode::HandedBack);
    }

    #[test]
    fn both_profiles_get_stable_loops_from_the_hull() {
        for p in [Profile::Thesis1996, Profile::Corrected] {
            let s = scenario(p);
            let c = Lqg::new(&s).unwrap();
            let (lat, long) = c.design().spectral_radius;
            assert!(lat < 1.0 && long < 1.0, "{p}: {lat} {long}");
            // The filter's error dynamics (I - L C) Phi are stable too.
            let dz = c.design();
            let phi = DMatrix::from_fn(6, 6, |i, j| dz.lat_phi[i][j]);
            let l = DMatrix::from_fn(6, 3, |i, j| dz.lat_kalman[i][j]);
            #[rustfmt::skip]
            let cm = mat(3, 6, &[
                1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            ]);
            let e = (DMatrix::identity(6, 6) - l * cm) * phi;
            let rho = riccati::spectral_radius(&e);
            assert!(rho < 1.0, "{p}: filter {rho}");
        }
    }
}
