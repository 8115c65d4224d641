//! The station keeper: a controller designed for holding station in wind
//! and seas (the thesis's own recommendation, Ch. VI B). Design notes and
//! gains: docs/controllers.md.
//!
//! - A kinematic tracker on each separation takes the measurement noise out
//!   (variance 20 ft^2 in sea state 6): it predicts with the own ship's
//!   velocity, known from gyro and log, and corrects slowly.
//! - Approach as the conning officer (pure pursuit of the moving station, the
//!   same speed schedule with its run-out), so time to station is comparable.
//! - Station keeping: lateral PI on the filtered error, whose output is a
//!   heading offset (lateral speed = u sin psi):
//!   psi_cmd = base + asin((k_y e + k_i int e) / u), limited;
//!   the engine holds the longitudinal station by the conning officer's fine
//!   speed regulation, on the filtered error.
//! - Heading loop with yaw-rate damping in both profiles (a PD helm).

use crate::guidance::Helm;
use crate::{Gate, SpeedSchedule};
use unrep_msgs::{
    config::{Approach, StationKeeper as Params, FPS_PER_KN},
    Command, Measurement, Node, NodeError, Phase, Profile, ResolvedScenario, SimTime,
};

/// Gains of the station keeper.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gains {
    pub lat_gain_per_s: f64,
    pub lat_integral_per_s2: f64,
    pub heading_gain: f64,
    pub yaw_damping_s: f64,
    pub integral_per_s: f64,
    pub max_heading_offset_deg: f64,
    pub filter_alpha: f64,
}

/// Defaults per profile (docs/controllers.md): the lateral loop is set a
/// quarter of the heading loop's natural frequency, which is 17 times slower
/// in the real-time corrected ship than in the per-second thesis ship.
pub fn defaults(p: Profile) -> Gains {
    match p {
        Profile::Thesis1996 => Gains {
            lat_gain_per_s: 0.08,
            lat_integral_per_s2: 0.0008,
            heading_gain: 1.0,
            yaw_damping_s: 2.5,
            integral_per_s: 0.0,
            max_heading_offset_deg: 3.0,
            filter_alpha: 0.002,
        },
        Profile::Corrected => Gains {
            lat_gain_per_s: 0.033,
            lat_integral_per_s2: 0.00025,
            heading_gain: 5.0,
            yaw_damping_s: 60.0,
            integral_per_s: 0.1,
            max_heading_offset_deg: 10.0,
            filter_alpha: 0.004,
        },
    }
}

fn resolve(p: Profile, o: &Params) -> Gains {
    let d = defaults(p);
    Gains {
        lat_gain_per_s: o.lat_gain_per_s.unwrap_or(d.lat_gain_per_s),
        lat_integral_per_s2: o.lat_integral_per_s2.unwrap_or(d.lat_integral_per_s2),
        heading_gain: o.heading_gain.unwrap_or(d.heading_gain),
        yaw_damping_s: o.yaw_damping_s.unwrap_or(d.yaw_damping_s),
        integral_per_s: o.heading_integral_per_s.unwrap_or(d.integral_per_s),
        max_heading_offset_deg: o.max_heading_offset_deg.unwrap_or(d.max_heading_offset_deg),
        filter_alpha: o.filter_alpha.unwrap_or(d.filter_alpha),
    }
}

/// A kinematic tracker of one separation: the prediction uses the own
/// ship's velocity along that axis (known exactly from gyro and log), so the
/// correction from the noisy measurement can be small without lag; a drift
/// term (sway, current, the guide's own error) is learnt from the residuals.
/// x+ = x + (w + b) dt;  r = z - x+;  x = x+ + alpha r;  b += beta r / dt,
/// beta = alpha^2 / (2 - alpha).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tracker {
    /// Estimated separation [ft].
    pub x: f64,
    /// Estimated drift rate not explained by the own velocity [ft/s].
    pub drift_fps: f64,
    alpha: f64,
    beta: f64,
    started: bool,
}

impl Tracker {
    pub fn new(alpha: f64) -> Tracker {
        Tracker {
            x: 0.0,
            drift_fps: 0.0,
            alpha,
            beta: alpha * alpha / (2.0 - alpha),
            started: false,
        }
    }
    /// Takes measurement `z`, `dt_s` after the last, the own velocity along the axis `w_fps`.
    pub fn update(&mut self, z: f64, dt_s: f64, w_fps: f64) {
        if !self.started {
            self.x = z;
            self.started = true;
            return;
        }
        let pred = self.x + (w_fps + self.drift_fps) * dt_s;
        let r = z - pred;
        self.x = pred + self.alpha * r;
        self.drift_fps += self.beta * r / dt_s;
    }
}

/// The station keeper node.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct StationKeeper {
    g: Gains,
    co: unrep_msgs::config::ConningOfficer,
    speed: SpeedSchedule,
    base_course_rad: f64,
    base_speed_fps: f64,
    station_long_ft: f64,
    station_lat_ft: f64,
    rudder_stop_deg: f64,
    dt_s: f64,
    long: Tracker,
    lat: Tracker,
    lat_integral_ft_s: f64,
    phase: Phase,
    law: crate::guidance::ApproachLaw,
    gate: Option<Gate>,
    opening: crate::guidance::Opening,
    helm: Helm,
    /// Heading offset per ft/s of lateral speed [rad per ft/s] (corrected: damping).
    damping_rad_per_fps: f64,
}

impl StationKeeper {
    pub fn new(s: &ResolvedScenario) -> StationKeeper {
        let sc = &s.scenario;
        let g = resolve(sc.profile, &sc.station_keeper);
        let corrected = sc.profile == Profile::Corrected;
        let law = crate::guidance::ApproachLaw::resolve(s);
        let dt_s = s.clock().dt_s() * sc.periods.controller as f64;
        StationKeeper {
            law,
            gate: (law.approach == Approach::Lane).then(|| Gate::new(s)),
            opening: crate::guidance::Opening::new(s),
            damping_rad_per_fps: sc
                .conning_officer
                .lat_damping_deg_per_fps
                .unwrap_or(if corrected { 2.0 } else { 0.0 })
                .to_radians(),
            helm: Helm::new(
                g.heading_gain,
                g.integral_per_s,
                g.yaw_damping_s,
                if corrected {
                    s.hull.principal.nominal_speed_kn * FPS_PER_KN
                } else {
                    0.0
                },
                sc.conning_officer.wave_filter_s.unwrap_or(if corrected {
                    crate::CORRECTED_WAVE_FILTER_S
                } else {
                    0.0
                }),
                dt_s,
            )
            .with_weather(if corrected {
                crate::guidance::Weather::from_scenario(s)
            } else {
                None
            }),
            speed: SpeedSchedule::new(s),
            co: sc.conning_officer.clone(),
            base_course_rad: sc.supply.course_deg.to_radians(),
            base_speed_fps: sc.supply.speed_kn * FPS_PER_KN,
            station_long_ft: sc.station.sep_long_ft,
            station_lat_ft: sc.station.sep_lat_ft,
            rudder_stop_deg: s.hull.rudder.stop_deg,
            dt_s,
            long: Tracker::new(g.filter_alpha),
            lat: Tracker::new(g.filter_alpha),
            lat_integral_ft_s: 0.0,
            phase: Phase::Approach,
            g,
        }
    }
}

impl StationKeeper {
    /// Approach or station keeping.
    pub fn phase(&self) -> Phase {
        self.phase
    }
}

impl Node for StationKeeper {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;

    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        let g = self.g;
        // Own velocity relative to the guide, in the guide's frame (sway is
        // left to the drift term).
        let rel = m.heading_rad - self.base_course_rad;
        self.long.update(
            m.sep_long_ft,
            self.dt_s,
            m.surge_fps * rel.cos() - self.base_speed_fps,
        );
        self.lat
            .update(m.sep_lat_ft, self.dt_s, m.surge_fps * rel.sin());
        let dx = self.station_long_ft - self.long.x; // to go ahead
        let dy = self.opening.target_lat_ft(self.station_lat_ft, dx) - self.lat.x; // to go to starboard
        if self.phase == Phase::Approach && dy.abs() <= self.co.station_lat_tol_ft {
            self.phase = Phase::StationKeeping;
        }
        let u = m.surge_fps.max(1.0);
        let gated = self.phase == Phase::Approach
            && self
                .gate
                .is_some_and(|gt| gt.closed(self.long.x, self.lat.x));
        let (heading_cmd_rad, ahead_ft, limit_deg) = match self.phase {
            Phase::Approach => {
                let heading_rad = self.law.heading_order_rad(
                    self.base_course_rad,
                    gated,
                    (dx, dy),
                    m,
                    self.base_speed_fps,
                    self.lat.drift_fps,
                );
                (heading_rad, dx.hypot(dy), self.rudder_stop_deg)
            }
            Phase::StationKeeping => {
                self.lat_integral_ft_s += dy * self.dt_s;
                let max = g.max_heading_offset_deg.to_radians();
                // Anti-windup: the integral alone may not ask for more than the limit.
                let i_max = max.sin() * u / g.lat_integral_per_s2.max(1e-12);
                self.lat_integral_ft_s = self.lat_integral_ft_s.clamp(-i_max, i_max);
                // Lateral speed wanted: PI on the filtered error. Lateral speed
                // is u sin(psi) (plus the sway drift the integral takes out),
                // so the loop is first order with rate lat_gain_per_s.
                // Corrected: less the set the tracker has learnt (sway from a
                // steady side force, a current across the track), so that a
                // steady set is taken out at the tracker's pace, not the integral's.
                let want_fps =
                    g.lat_gain_per_s * dy + g.lat_integral_per_s2 * self.lat_integral_ft_s;
                // Corrected: less a damping term on the lateral speed (own
                // velocity across the track plus the tracker's drift).
                let lat_fps = u * rel.sin() + self.lat.drift_fps;
                let offset = ((want_fps / u).clamp(-max.sin(), max.sin()).asin()
                    - self.damping_rad_per_fps * lat_fps)
                    .clamp(-max, max);
                (
                    self.base_course_rad + offset,
                    dx,
                    self.rudder_stop_deg.min(15.0),
                )
            }
        };
        let rudder_cmd_deg = self.helm.rudder_deg(heading_cmd_rad, m, limit_deg);
        let hold = gated.then_some(self.base_speed_fps / FPS_PER_KN);
        self.speed.command(
            time,
            m,
            heading_cmd_rad,
            rudder_cmd_deg,
            ahead_ft,
            self.phase,
            hold,
        )
    }
}
