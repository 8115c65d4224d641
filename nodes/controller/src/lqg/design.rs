//! The LQG's design (docs/controllers.md, "The LQG station keeper"): its
//! weights (`[lqg]`), the linearised lateral and longitudinal models of the
//! hull at the station's speed, the steady-state Kalman gains and the LQR
//! gains (DARE), and the servo and engine the controller runs on its own
//! orders. Pure functions of the hull, the profile and the weights.

use crate::riccati;
use nalgebra::{DMatrix, DVector};
use unrep_msgs::{config::Lqg as Params, Profile};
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

pub(super) fn resolve(p: Profile, o: &Params) -> Weights {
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

pub(super) fn mat(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

pub(super) fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_row_slice(v))
}

/// Rows of a matrix, for the snapshot (plain data).
pub(super) fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// Time constant of the disturbance states in the LQR design [s]: long
/// against the loop, so the feed-forward is nearly that of a constant.
pub(super) const DISTURBANCE_DESIGN_S: f64 = 5_000.0;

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
pub(super) fn lateral_filter(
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
pub(super) fn lateral_lqr_model(
    la: &Lateral,
    u0_fps: f64,
    dt_s: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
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
pub(super) fn bryson(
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
pub(super) fn lateral_largest(w: &Weights) -> [f64; 9] {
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
pub(super) fn longitudinal_filter(
    w: &Weights,
    dt_s: f64,
    var_ft2: f64,
) -> Result<[f64; 2], String> {
    let phi = mat(2, 2, &[1.0, dt_s, 0.0, 1.0]);
    let q = diag(&[1e-9, w.set_walk_psd]) * dt_s;
    let r = DMatrix::from_element(1, 1, var_ft2.max(0.01));
    let (l, _) = riccati::kalman(&phi, &mat(1, 2, &[1.0, 0.0]), &q, &r)?;
    Ok([l[(0, 0)], l[(1, 0)]])
}

/// The torque LQR's model, s = [e_x, du, dn, int e_x, b_x], input dQ/Q0; discretised.
pub(super) fn longitudinal_lqr_model(lo: &Longitudinal, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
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
pub(super) fn longitudinal_largest(w: &Weights) -> [f64; 5] {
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

/// The LQR's discretised model of `a`, `b` as plain rows.
pub(super) fn plain_model(phi: &DMatrix<f64>, gamma: &DMatrix<f64>) -> (Vec<Vec<f64>>, Vec<f64>) {
    (rows(phi), gamma.column(0).iter().copied().collect())
}
