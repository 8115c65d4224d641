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

mod design;

use crate::station_keeper::StationKeeper;
use design::resolve;
use unrep_msgs::{
    config::FPS_PER_KN, Command, Measurement, Node, NodeError, Phase, ResolvedScenario, SimTime,
};
use unrep_plant::Derivatives;

pub use design::{defaults, servo_deg, shaft_rps, Design, Lateral, Longitudinal, Weights};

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
    use crate::riccati;
    use design::mat;
    use nalgebra::DMatrix;
    use unrep_msgs::{config::load_scenario, Disturbance, Profile, ShipState};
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
