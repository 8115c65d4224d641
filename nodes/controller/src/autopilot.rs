//! The control ship's autopilot (docs/group.md): it holds the replenishment
//! course and speed of the group plan while ships are alongside.
//!
//! Heading: the helm every controller of this crate steers with
//! ([`Helm`], docs/controllers.md), on the course order the group plan
//! ramps at its turn rate; its integral carries the steady rudder that
//! balances the interaction's yaw moment (the rudder a conning officer of
//! the control ship "carries" alongside, NWP 4-01.4). Speed: the engine loop
//! of Ch. IV B, Q = Q(V) - K (u - V), with the torques the ship's own engine
//! constants predict (Eqs. 10-15 at rest) and K scaled with the ship's
//! torque at its nominal speed. The autopilot reads its own gyro and log
//! (noise-free, as Ch. III E has them); the separations of its measurement
//! are not used.

use crate::guidance::{Helm, Weather};
use crate::{default_helm, TorqueSchedule};
use unrep_msgs::config::FPS_PER_KN;
use unrep_msgs::config::{CourseOrder, GroupPlan};
use unrep_msgs::{Command, Measurement, Node, NodeError, Phase, ResolvedScenario, SimTime};

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Autopilot {
    wheel: Helm,
    torque: TorqueSchedule,
    engine_gain_lbf_ft_per_fps: f64,
    plan: GroupPlan,
    base_course_deg: f64,
    base_speed_kn: f64,
    rudder_limit_deg: f64,
    /// The rudder of the ordered turn ([`TurnFeedForward`]).
    feed: TurnFeedForward,
    dt_s: f64,
}

/// The steady yaw rate per unit rudder angle of the corrected linear model
/// (Eqs. 17-19 in real time, docs/model.md point 14) at `u_fps` [1/s]:
/// 0 = a v + b r + c delta for sway and yaw, solved for r / delta.
pub fn yaw_rate_per_rudder(d: &unrep_plant::Derivatives, u_fps: f64) -> f64 {
    let [a11, a12, a21, a22, b1, b2] = dimensional(&d.Apri, &d.Bpri, d.L_ft, u_fps);
    -(a11 * b2 - a21 * b1) / (a11 * a22 - a12 * a21)
}

/// The linear model's A', B' (Eqs. 17-19, per unit of t' = t U/L) at
/// `u_fps` in real time, for x = [v ft/s, r rad/s] and delta in rad:
/// [a11, a12, a21, a22, b1, b2].
fn dimensional(a: &[[f64; 2]; 2], b: &[f64; 2], l: f64, u_fps: f64) -> [f64; 6] {
    [
        a[0][0] * u_fps / l,
        a[0][1] * u_fps,
        a[1][0] * u_fps / (l * l),
        a[1][1] * u_fps / l,
        b[0] * u_fps * u_fps / l,
        b[1] * u_fps * u_fps / (l * l),
    ]
}

/// The rudder that makes the corrected linear sway-yaw model (Eqs.
/// 17-19 in real time, docs/model.md point 14) sail an ordered turn
/// exactly, at the speed ordered: model inversion (Fossen 2021, Sec.
/// 15.2). The yaw equation r' = a21 v + a22 r + b2 delta gives the rudder
/// of the ordered r and r'; the sway equation v' = a11 v + a12 r + b1 delta
/// carries the sway that rudder and turn set up. That sway is the
/// inversion's one state: it settles (the model's zero is stable), and is
/// zero on a straight course. The rudder servo of Eq. 16 (delta' = Kg
/// (order - delta)) is inverted too: the order leads the rudder by
/// delta' / Kg.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TurnFeedForward {
    /// A', B' of the linear model and the length they are scaled by.
    a_nd: [[f64; 2]; 2],
    b_nd: [f64; 2],
    length_ft: f64,
    servo_gain_per_s: f64,
    sway_fps: f64,
}

impl TurnFeedForward {
    pub fn new(d: &unrep_plant::Derivatives, servo_gain_per_s: f64) -> TurnFeedForward {
        TurnFeedForward {
            a_nd: d.Apri,
            b_nd: d.Bpri,
            length_ft: d.L_ft,
            servo_gain_per_s,
            sway_fps: 0.0,
        }
    }

    /// The rudder order [rad] for the ordered turn now (`c`: its rate,
    /// and that rate's first two rates) at `u_fps`; the sway then advances
    /// `dt_s` (Euler, at the controller's period: the turn takes minutes).
    pub fn rudder_rad(&mut self, c: &CourseOrder, u_fps: f64, dt_s: f64) -> f64 {
        let [a11, a12, a21, a22, b1, b2] =
            dimensional(&self.a_nd, &self.b_nd, self.length_ft, u_fps);
        let (r, r_dot, r_ddot) = (c.rate_rad_s, c.accel_rad_s2, c.jerk_rad_s3);
        let v = self.sway_fps;
        let delta = (r_dot - a21 * v - a22 * r) / b2;
        let v_dot = a11 * v + a12 * r + b1 * delta;
        let delta_dot = (r_ddot - a21 * v_dot - a22 * r_dot) / b2;
        self.sway_fps += dt_s * v_dot;
        delta + delta_dot / self.servo_gain_per_s
    }
}

/// The rudder the autopilot may order [deg]: small rudder alongside.
pub const RUDDER_LIMIT_DEG: f64 = 10.0;
/// Its integral gain [deg of rudder per deg s]: a tenth of the conning
/// officer's, enough to carry the steady rudder alongside without
/// overshooting a course change (measured on unrep-group: 0.01 gives 0.99
/// deg of largest error through the 5 deg change, 0.05 1.17, 0.1 1.43).
pub const INTEGRAL_PER_S: f64 = 0.01;
/// L/U of RDS-2010 at its nominal 14 kn [s], the ship the helm's yaw
/// damping (60 s) was tuned on; a ship of longer L/U answers its rudder
/// that much more slowly, and gets the damping scaled by its own L/U.
pub const RDS_L_OVER_U_S: f64 = 409.315 / (14.0 * FPS_PER_KN);

impl Autopilot {
    /// The autopilot of the control ship whose view is `s`
    /// ([`ResolvedScenario::ship_view`]).
    pub fn new(s: &ResolvedScenario) -> Autopilot {
        let sc = &s.scenario;
        let d = unrep_plant::derive(&s.hull, sc.profile);
        let g = default_helm(sc.profile);
        let nominal_fps = s.hull.principal.nominal_speed_kn * FPS_PER_KN;
        let l_over_u_s = s.hull.principal.length_ft / nominal_fps;
        let dt_s = s.clock().dt_s() * sc.periods.controller as f64;
        let feed = TurnFeedForward::new(&d, unrep_plant::servo_gain_per_s(&d, sc.profile));
        let torque = TorqueSchedule::new(&s.hull.engine, d);
        // The conning officer's K = 1e5 lbf ft per ft/s on RDS-2010, whose
        // steady torque at 14 kn is 1.791e5 lbf ft (corrected, `unrep
        // derive`: K1 N^2 = K2 u^2, K5 Q = K4 N^2 + K3 N): the same loop
        // gain relative to the ship's own torque.
        let rds_q14 = 1.791e5;
        let k = sc.conning_officer.engine_gain_lbf_ft_per_fps
            * torque.predicted_lbf_ft(sc.supply.speed_kn)
            / rds_q14;
        Autopilot {
            wheel: Helm::new(
                g.heading_gain,
                INTEGRAL_PER_S,
                g.yaw_damping_s * l_over_u_s / RDS_L_OVER_U_S,
                nominal_fps,
                sc.conning_officer.wave_filter_s.unwrap_or(0.0),
                dt_s,
            )
            .with_weather(Weather::from_scenario(s)),
            feed,
            dt_s,
            torque,
            engine_gain_lbf_ft_per_fps: k,
            plan: sc.group.clone(),
            base_course_deg: sc.supply.course_deg,
            base_speed_kn: sc.supply.speed_kn,
            rudder_limit_deg: RUDDER_LIMIT_DEG.min(s.hull.rudder.stop_deg),
        }
    }
}

impl Node for Autopilot {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;

    /// The helm acts on the error to the ordered course and on the yaw
    /// rate less the ordered turn's; a feed-forward rudder sails the ordered
    /// turn in the linear model at the ordered speed ([`TurnFeedForward`]): the
    /// reference-model autopilot of Fossen (2021, Sec. 15.2), on the plan's
    /// minimum-jerk order ([`GroupPlan::course`]).
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        let t = time.t_s();
        let order = self.plan.course(self.base_course_deg, t);
        let speed_cmd_kn = self.plan.speed_kn(self.base_speed_kn, t);
        let (heading_cmd_rad, turn_rad_s) = (order.course_rad, order.rate_rad_s);
        let relative = Measurement {
            yaw_rate_rad_s: m.yaw_rate_rad_s - turn_rad_s,
            ..*m
        };
        let feed_deg = self
            .feed
            .rudder_rad(&order, speed_cmd_kn * FPS_PER_KN, self.dt_s)
            .to_degrees();
        let rudder_cmd_deg =
            (self
                .wheel
                .rudder_deg(heading_cmd_rad, &relative, self.rudder_limit_deg)
                + feed_deg)
                .clamp(-self.rudder_limit_deg, self.rudder_limit_deg);
        let torque_cmd_lbf_ft = (self.torque.predicted_lbf_ft(speed_cmd_kn)
            - self.engine_gain_lbf_ft_per_fps * (m.surge_fps - speed_cmd_kn * FPS_PER_KN))
            .max(0.0);
        let out = Command {
            time,
            rudder_cmd_deg,
            torque_cmd_lbf_ft,
            speed_cmd_kn,
            heading_cmd_rad,
            phase: Phase::StationKeeping,
        };
        unrep_msgs::finite_or_fail("controller", time, "output", out)
    }
}

/// An emergency breakaway (NWP 4-01.4): the receiver comes off its station
/// by speeding up and opening out at a small angle, with small rudder, so
/// that its stern does not swing in toward the control ship. It orders a
/// heading `open_deg` off the replenishment course, away from the control
/// ship, with the rudder within `rudder_limit_deg`, and the replenishment
/// speed plus `speed_increase_kn` through the engine loop of Ch. IV B.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Breakaway {
    wheel: Helm,
    torque: TorqueSchedule,
    engine_gain_lbf_ft_per_fps: f64,
    heading_cmd_rad: f64,
    speed_cmd_kn: f64,
    rudder_limit_deg: f64,
}

impl Breakaway {
    /// The breakaway of the receiver whose view is `s`.
    pub fn new(s: &ResolvedScenario, b: &unrep_msgs::config::Breakaway) -> Breakaway {
        let sc = &s.scenario;
        let g = default_helm(sc.profile);
        let d = unrep_plant::derive(&s.hull, sc.profile);
        let dt_s = s.clock().dt_s() * sc.periods.controller as f64;
        let away = sc.station.sep_lat_ft.signum();
        Breakaway {
            wheel: Helm::new(
                g.heading_gain,
                0.0,
                g.yaw_damping_s,
                s.hull.principal.nominal_speed_kn * FPS_PER_KN,
                0.0,
                dt_s,
            ),
            torque: TorqueSchedule::new(&s.hull.engine, d),
            engine_gain_lbf_ft_per_fps: sc.conning_officer.engine_gain_lbf_ft_per_fps,
            heading_cmd_rad: sc.supply.course_deg.to_radians() + away * b.open_deg.to_radians(),
            speed_cmd_kn: sc.supply.speed_kn + b.speed_increase_kn,
            rudder_limit_deg: b.rudder_limit_deg.min(s.hull.rudder.stop_deg),
        }
    }
}

impl Node for Breakaway {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;

    /// `m` is the receiver's measurement (its heading in the frame of the
    /// replenishment course plus the base course, as the sensor gives it).
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        let rudder_cmd_deg = self
            .wheel
            .rudder_deg(self.heading_cmd_rad, m, self.rudder_limit_deg);
        let torque_cmd_lbf_ft = (self.torque.torque_lbf_ft(self.speed_cmd_kn)
            - self.engine_gain_lbf_ft_per_fps * (m.surge_fps - self.speed_cmd_kn * FPS_PER_KN))
            .max(0.0);
        let out = Command {
            time,
            rudder_cmd_deg,
            torque_cmd_lbf_ft,
            speed_cmd_kn: self.speed_cmd_kn,
            heading_cmd_rad: self.heading_cmd_rad,
            phase: Phase::Approach,
        };
        unrep_msgs::finite_or_fail("controller", time, "output", out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::{Profile, ShipState};

    /// The oiler's plant (the nonlinear model of Ch. III) at `speed_kn` and
    /// its steady torque, steered by `rudder_deg(t)` for `seconds`; the
    /// state every step.
    fn sail(
        speed_kn: f64,
        seconds: f64,
        mut rudder_deg: impl FnMut(f64) -> f64,
    ) -> (Vec<ShipState>, unrep_plant::Derivatives) {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/hulls/t-ao-187.toml");
        let (h, _) = unrep_msgs::config::load_hull(&p).unwrap();
        let d = unrep_plant::derive(&h, Profile::Corrected);
        let u = speed_kn * FPS_PER_KN;
        let q = d.trim_torque_lbf_ft(d.trim_shaft_rps(u));
        let mut plant = unrep_plant::Plant::build(
            &h,
            Profile::Corrected,
            0.05,
            ShipState {
                surge_fps: u,
                ..Default::default()
            },
        );
        let mut states = vec![];
        for k in 0..=(seconds / 0.05) as u64 {
            let input = unrep_plant::PlantInput {
                command: Command {
                    rudder_cmd_deg: rudder_deg(k as f64 * 0.05),
                    torque_cmd_lbf_ft: q,
                    ..Default::default()
                },
                disturbance: Default::default(),
            };
            let time = SimTime {
                step: k,
                t_ns: k as i64 * 50_000_000,
            };
            states.push(plant.step(time, &input).unwrap());
        }
        (states, d)
    }

    /// Second method: the oiler's plant held at 2 deg of rudder and its
    /// steady torque settles into the turn the linear formula predicts.
    #[test]
    fn the_steady_turn_per_rudder_is_the_plants() {
        let (states, d) = sail(14.0, 3000.0, |_| 2.0);
        let last = states.last().unwrap();
        let measured = last.yaw_rate_rad_s / 2f64.to_radians();
        let predicted = yaw_rate_per_rudder(&d, last.surge_fps);
        assert!(
            predicted < 0.0,
            "positive rudder turns to port: {predicted}"
        );
        assert!(
            ((measured - predicted) / predicted).abs() < 0.01,
            "plant {measured} against formula {predicted} 1/s"
        );
    }

    /// The feed-forward alone, open loop, on the nonlinear plant with its
    /// servo: a 5 deg minimum-jerk turn at a peak 0.1 deg/s (93.75 s) is
    /// sailed to within 0.02 deg of the order all the way (0.3 deg at 14 kn
    /// without the servo's inversion), and ends on the new course, at the
    /// replenishment speeds of NWP 4-01.4 and the oiler's 14 kn.
    #[test]
    fn the_turn_feed_forward_alone_sails_the_ordered_turn() {
        let plan = GroupPlan {
            course_change: vec![unrep_msgs::config::CourseChange {
                at_s: 10.0,
                course_deg: 5.0,
            }],
            turn_rate_deg_s: 0.1,
            ..Default::default()
        };
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/hulls/t-ao-187.toml");
        let (h, _) = unrep_msgs::config::load_hull(&p).unwrap();
        let d = unrep_plant::derive(&h, Profile::Corrected);
        for speed_kn in [12.0, 14.0, 18.0] {
            let mut feed =
                TurnFeedForward::new(&d, unrep_plant::servo_gain_per_s(&d, Profile::Corrected));
            let u_fps = speed_kn * FPS_PER_KN;
            let (states, _) = sail(speed_kn, 300.0, |t| {
                feed.rudder_rad(&plan.course(0.0, t), u_fps, 0.05)
                    .to_degrees()
            });
            let mut worst_deg: f64 = 0.0;
            for st in &states {
                let order_deg = plan.course_rad(0.0, st.time.t_s()).to_degrees();
                worst_deg = worst_deg.max((st.heading_rad.to_degrees() - order_deg).abs());
            }
            let end_deg = states.last().unwrap().heading_rad.to_degrees();
            assert!(
                worst_deg < 0.02,
                "{speed_kn} kn: {worst_deg} deg off the order"
            );
            assert!(
                (end_deg - 5.0).abs() < 0.02,
                "{speed_kn} kn: ends on {end_deg} deg"
            );
        }
    }
}
