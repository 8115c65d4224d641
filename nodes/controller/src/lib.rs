//! # unrep-controller: the conning officer and the engine loop
//!
//! Command generation of Ch. IV A (the look-up tables of Fig. 12 are lost;
//! the words of the text are the spec, docs/model.md point 17) and the
//! root-locus engine loop of Ch. IV B. Input at step k: the measurement of
//! step k-1.

use unrep_msgs::{
    config::{ConningOfficer as Params, Engine, FPS_PER_KN},
    Command, Measurement, Node, NodeError, Phase, Profile, ResolvedScenario, SimTime,
};

/// Default yaw-rate damping of the rudder order per profile [deg per deg/s]
/// (docs/model.md point 18): none in the thesis; the corrected ship turns in
/// real time and needs a helmsman who checks the swing.
pub fn default_yaw_damping_s(p: Profile) -> f64 {
    match p {
        Profile::Thesis1996 => 0.0,
        Profile::Corrected => 12.0,
    }
}

/// Torque the engine is ordered for a speed, from the RDS-2010 table
/// (HYDROGEN.M torquefit, linear interpolation). Below the first table
/// speed the torque follows the propeller law Q ~ V^2 from the first point;
/// above the last it holds the last value (point 10).
pub fn table_torque_lbf_ft(e: &Engine, speed_kn: f64) -> f64 {
    let (v, q) = (&e.torque_table_speed_kn, &e.torque_table_lbf_ft);
    if speed_kn <= v[0] {
        let r = (speed_kn.max(0.0) / v[0]).powi(2);
        q[0] * r
    } else if speed_kn >= v[v.len() - 1] {
        q[q.len() - 1]
    } else {
        unrep_plant::derive::interp1(v, q, speed_kn)
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * std::f64::consts::PI);
    if w > std::f64::consts::PI {
        w - 2.0 * std::f64::consts::PI
    } else {
        w
    }
}

/// The conning officer with its engine loop.
#[derive(Debug, Clone)]
pub struct ConningOfficer {
    p: Params,
    engine: Engine,
    yaw_damping_s: f64,
    base_course_rad: f64,
    base_speed_kn: f64,
    station_long_ft: f64,
    station_lat_ft: f64,
    /// Initial aim angle psi0 [rad] (Fig. 2).
    psi0_rad: f64,
    rudder_stop_deg: f64,
    phase: Phase,
}

impl ConningOfficer {
    pub fn new(s: &ResolvedScenario) -> ConningOfficer {
        let sc = &s.scenario;
        let dx0 = sc.station.sep_long_ft - sc.receiver.start_sep_long_ft;
        let dy0 = sc.station.sep_lat_ft - sc.receiver.start_sep_lat_ft;
        ConningOfficer {
            yaw_damping_s: sc
                .conning_officer
                .yaw_damping_s
                .unwrap_or_else(|| default_yaw_damping_s(sc.profile)),
            p: sc.conning_officer.clone(),
            engine: s.hull.engine.clone(),
            base_course_rad: sc.supply.course_deg.to_radians(),
            base_speed_kn: sc.supply.speed_kn,
            station_long_ft: sc.station.sep_long_ft,
            station_lat_ft: sc.station.sep_lat_ft,
            psi0_rad: dy0.atan2(dx0),
            rudder_stop_deg: s.hull.rudder.stop_deg,
            phase: Phase::Approach,
        }
    }

    /// psi0, the initial aim angle [rad].
    pub fn psi0_rad(&self) -> f64 {
        self.psi0_rad
    }

    /// Speed order for a distance still to go ahead, `ahead_ft` (negative when past the station).
    pub fn speed_order_kn(&self, ahead_ft: f64) -> f64 {
        let p = &self.p;
        if ahead_ft > p.slow_within_ft {
            // "bring the ship up to a speed of 20 knots ... until within 200 feet of station"
            p.approach_speed_kn
        } else if ahead_ft > p.fine_long_band_ft {
            // "slowed to 1 knot above base speed to avoid going past the station"
            self.base_speed_kn + p.slow_margin_kn
        } else {
            // "regulated to within 1 knot of base speed when within 40 feet of station;
            //  the engine will gradually speed up or slow down"
            self.base_speed_kn + p.slow_margin_kn * (ahead_ft / p.fine_long_band_ft).clamp(-1.0, 1.0)
        }
    }
}

impl Node for ConningOfficer {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;

    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        let p = &self.p;
        let dx = self.station_long_ft - m.sep_long_ft; // to go ahead
        let dy = self.station_lat_ft - m.sep_lat_ft; // to go to starboard
        // "Once the lateral distance is within 5 feet of the desired setting,
        //  the command generation subsystem toggles to the station-keeping phase."
        if self.phase == Phase::Approach && dy.abs() <= p.station_lat_tol_ft {
            self.phase = Phase::StationKeeping;
        }
        let (heading_cmd_rad, ahead_ft, rudder_limit_deg) = match self.phase {
            // Approach: steer for the (moving) station, Psi(t); D(t) drives the engine.
            Phase::Approach => (
                self.base_course_rad + dy.atan2(dx),
                dx.hypot(dy),
                self.rudder_stop_deg,
            ),
            // Station keeping: "minute adjustments" of heading within 20 ft of the
            // lateral station, rudder held to psi0/5; D(t) is the longitudinal separation only.
            Phase::StationKeeping => (
                self.base_course_rad + self.psi0_rad * (dy / p.fine_lat_band_ft).clamp(-1.0, 1.0),
                dx,
                (self.psi0_rad.to_degrees() * p.rudder_limit_fraction_psi0).abs(),
            ),
        };
        let err_deg = wrap_pi(heading_cmd_rad - m.heading_rad).to_degrees();
        // Positive rudder turns to port: a heading error to starboard needs negative rudder.
        let rudder_cmd_deg = (-p.heading_gain * err_deg
            + self.yaw_damping_s * m.yaw_rate_rad_s.to_degrees())
        .clamp(-rudder_limit_deg, rudder_limit_deg);
        let speed_cmd_kn = self.speed_order_kn(ahead_ft);
        // Ch. IV B: torque from the table, plus delta Q_T = -K (u - u_cmd) (Eqs. 28-30).
        let torque = table_torque_lbf_ft(&self.engine, speed_cmd_kn)
            - p.engine_gain_lbf_ft_per_fps * (m.surge_fps - speed_cmd_kn * FPS_PER_KN);
        let out = Command {
            time,
            rudder_cmd_deg,
            torque_cmd_lbf_ft: torque.max(0.0),
            speed_cmd_kn,
            heading_cmd_rad,
            phase: self.phase,
        };
        if let Some((f, v)) = unrep_msgs::first_non_finite(&out) {
            return Err(NodeError::new(Self::NAME, time, format!("output `{f}` is {v}")));
        }
        Ok(out)
    }
}
