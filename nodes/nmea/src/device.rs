//! The device helm: the controller node of a run steered by an NMEA device
//! (`controller = "nmea"`). Deterministic given the orders it is handed:
//! at step k it turns the orders in force ([`Held`]: what the bridge
//! accepted from the device, stamped with simulated time) and the
//! measurement of step k-1 into the step's [`Command`]. A rudder order goes
//! to the steering gear as given (within the hull's rudder stops); a heading
//! to steer is held by the project's helm (the conning officer's, with its
//! wave filter and gain schedule, `unrep_controller::guidance::Helm`); an
//! engine order becomes the steady-running torque of that speed or shaft
//! speed (Ch. IV A's torque table, Eqs. 10-15 at rest).
//!
//! A device silent for `[nmea] silent_after_s` of wall time (that many
//! seconds times the run's pace in simulated time, `Nmea::sim_limits_s`)
//! has lost the helm. By default (`on_silent = "hold"`) the helm then holds the
//! last heading (the one ordered, or the ship's when the device gave
//! rudder orders) and the last engine order, as a marine autopilot does on
//! a steering-data failure (IEC 62065's and ISO 11674's "heading control"
//! on loss of the remote command); the next valid command takes it back.
//! Or the step fails naming the device (`"fail"`), or the scenario's
//! fallback controller, stepped all along so that its filters are warm,
//! takes over (`"fallback"`).

use crate::command::Order;
use serde::{Deserialize, Serialize};
use unrep_controller::{guidance::Helm, Controller, TorqueSchedule};
use unrep_msgs::{
    config::{Nmea, FPS_PER_KN},
    Command, Measurement, Node, NodeError, Phase, ResolvedScenario, SimTime,
};

/// The orders in force, as the bridge publishes them on `nmea/held`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Held {
    /// The last steering order (rudder or heading to steer).
    pub steer: Option<Order>,
    /// The last engine order.
    pub engine: Option<Order>,
    /// Simulated time of the last command accepted [ns] (None: none yet).
    pub last_t_ns: Option<i64>,
    /// The device holding the helm, as the bridge names it.
    pub device: Option<String>,
}

/// True when the device has been silent at `t_ns` for longer than
/// `silent_after_s` since its last command, or has given none within
/// `first_within_s` of the start (docs/hil.md, "A device that falls silent").
pub fn silent(held: &Held, t_ns: i64, silent_after_s: f64, first_within_s: f64) -> bool {
    let ns = |s: f64| (s * 1e9).round() as i64;
    match held.last_t_ns {
        Some(last) => t_ns - last > ns(silent_after_s),
        None => t_ns > ns(first_within_s),
    }
}

/// What the device helm does when the device falls silent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum OnSilent {
    Hold,
    Fail,
    Fallback,
}

/// The device helm (see the module's documentation).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DeviceHelm {
    helm: Helm,
    torque: TorqueSchedule,
    /// sqrt(K2/K1): shaft speed per unit surge speed at steady running [rev/ft].
    rps_per_fps: f64,
    rudder_stop_deg: f64,
    /// The heading the helm steers now: it turns toward the heading ordered
    /// at no more than [`TURN_RATE_DEG_S`], as a ship's autopilot does in a
    /// course change [rad] (None: not yet steering a heading).
    heading_ref_rad: Option<f64>,
    /// The reference's rate of turn [rad/s].
    #[serde(default)]
    turn_ref_rad_s: f64,
    dt_s: f64,
    /// Before the first order: hold the start heading and speed.
    start_heading_rad: f64,
    start_speed_kn: f64,
    silent_after_s: f64,
    first_within_s: f64,
    on_silent: OnSilent,
    fallback: Option<Controller>,
    /// The fallback has the helm (from the step it took it at).
    pub fallen_back_at: Option<u64>,
    /// Holding (`on_silent = "hold"`): the heading held [rad].
    #[serde(default)]
    holding: Option<f64>,
    /// Who the failure message names.
    source: String,
}

impl DeviceHelm {
    /// The helm of scenario `s` (whose `[nmea]` table is present: checked
    /// at load for `controller = "nmea"`).
    pub fn new(s: &ResolvedScenario) -> Result<DeviceHelm, String> {
        let n = s.scenario.nmea.clone().unwrap_or_default();
        let d = unrep_plant::derive(&s.hull, s.profile());
        let on_silent = match n.on_silent.as_str() {
            "fallback" => OnSilent::Fallback,
            "fail" => OnSilent::Fail,
            _ => OnSilent::Hold,
        };
        let fallback = match on_silent {
            OnSilent::Fallback => {
                let mut f = s.clone();
                f.scenario.controller = n.fallback.clone();
                Some(Controller::new(&f)?)
            }
            OnSilent::Fail | OnSilent::Hold => None,
        };
        let g = unrep_controller::default_helm(s.profile());
        let dt_s = s.clock().dt_s() * f64::from(s.scenario.periods.controller);
        let corrected = s.profile() == unrep_msgs::Profile::Corrected;
        let nominal = s.hull.principal.nominal_speed_kn * FPS_PER_KN;
        let helm = Helm::new(
            g.heading_gain,
            g.integral_per_s,
            g.yaw_damping_s,
            if corrected { nominal } else { 0.0 },
            if corrected {
                unrep_controller::CORRECTED_WAVE_FILTER_S
            } else {
                0.0
            },
            dt_s,
        )
        .with_weather(if corrected {
            unrep_controller::guidance::Weather::from_scenario(s)
        } else {
            None
        });
        Ok(DeviceHelm {
            helm,
            rps_per_fps: (d.K2 / d.K1).sqrt(),
            torque: TorqueSchedule::new(&s.hull.engine, d),
            rudder_stop_deg: s.hull.rudder.stop_deg,
            heading_ref_rad: None,
            turn_ref_rad_s: 0.0,
            dt_s,
            start_heading_rad: s.scenario.supply.course_deg.to_radians(),
            start_speed_kn: s.scenario.receiver.start_speed_kn,
            silent_after_s: n.silence_limits_sim_s().0,
            first_within_s: n.silence_limits_sim_s().1,
            on_silent,
            fallback,
            fallen_back_at: None,
            holding: None,
            source: source_name(&n),
        })
    }

    /// The command of step `time` from the measurement of step k-1 and the
    /// orders in force.
    pub fn command(
        &mut self,
        time: SimTime,
        m: &Measurement,
        held: &Held,
    ) -> Result<Command, NodeError> {
        let fb = match &mut self.fallback {
            Some(f) => Some(f.step(time, m)?),
            None => None,
        };
        let lost = silent(held, time.t_ns, self.silent_after_s, self.first_within_s);
        if !lost {
            // A hold ends with the device's next command.
            self.holding = None;
        } else {
            match self.on_silent {
                OnSilent::Hold => return Ok(self.hold(time, m, held)),
                OnSilent::Fail => {
                    let who = held.device.clone().unwrap_or_else(|| self.source.clone());
                    let since = held.last_t_ns.unwrap_or(0) as f64 * 1e-9;
                    return Err(NodeError::new(
                        "controller",
                        time,
                        format!(
                            "controller_silent: the NMEA device {who} sent no valid command since t = {since:.2} s (nmea.silent_after_s and first_command_within_s: {} and {} s of simulated time)",
                            self.silent_after_s, self.first_within_s
                        ),
                    ));
                }
                OnSilent::Fallback => {
                    self.fallen_back_at.get_or_insert(time.step);
                }
            }
        }
        if let (Some(_), Some(c)) = (self.fallen_back_at, fb) {
            return Ok(c);
        }
        let (rudder_cmd_deg, heading_cmd_rad) = match held.steer {
            Some(Order::Rudder { rudder_cmd_deg }) => (
                rudder_cmd_deg.clamp(-self.rudder_stop_deg, self.rudder_stop_deg),
                m.heading_rad,
            ),
            Some(Order::Heading { heading_deg, .. }) => {
                let h = heading_deg.to_radians();
                (self.steer(h, m), h)
            }
            _ => {
                let h = self.start_heading_rad;
                (self.steer(h, m), h)
            }
        };
        let (speed_cmd_kn, torque_cmd_lbf_ft) = self.engine(held);
        Ok(Command {
            time,
            rudder_cmd_deg,
            torque_cmd_lbf_ft,
            speed_cmd_kn,
            heading_cmd_rad,
            phase: Phase::Approach,
        })
    }
}

impl DeviceHelm {
    /// The command of a hold: the heading held (the one ordered last, or
    /// the ship's when the silence was found after rudder orders), steered
    /// by the helm, and the engine order in force.
    fn hold(&mut self, time: SimTime, m: &Measurement, held: &Held) -> Command {
        let h = match (self.holding, &held.steer) {
            (Some(h), _) => h,
            (None, Some(Order::Heading { heading_deg, .. })) => heading_deg.to_radians(),
            (None, _) => m.heading_rad,
        };
        self.holding = Some(h);
        let rudder_cmd_deg = self.steer(h, m);
        let (speed_cmd_kn, torque_cmd_lbf_ft) = self.engine(held);
        Command {
            time,
            rudder_cmd_deg,
            torque_cmd_lbf_ft,
            speed_cmd_kn,
            heading_cmd_rad: h,
            phase: Phase::Approach,
        }
    }

    /// The speed [kn] and torque [lbf ft] of the engine order in force
    /// (before the first: the start speed).
    fn engine(&self, held: &Held) -> (f64, f64) {
        match held.engine {
            Some(Order::Engine {
                shaft_rps: Some(n), ..
            }) => (
                n / self.rps_per_fps / FPS_PER_KN,
                self.torque
                    .predicted_lbf_ft(n / self.rps_per_fps / FPS_PER_KN),
            ),
            Some(Order::Engine {
                speed_kn: Some(v), ..
            }) => (v, self.torque.torque_lbf_ft(v)),
            _ => (
                self.start_speed_kn,
                self.torque.torque_lbf_ft(self.start_speed_kn),
            ),
        }
    }

    /// The rudder that steers toward `ordered_rad`: the reference heading
    /// turns toward it at the autopilot's rate of turn, starting and
    /// checking the turn at [`TURN_ACCEL_DEG_S2`] (so that it stops on the
    /// ordered heading: rate = sqrt(2 a gap) near it); the helm tracks the
    /// reference, its yaw damping acting on the yaw rate less the
    /// reference's (so a steady turn is not fought), within
    /// [`HEADING_RUDDER_LIMIT_DEG`].
    fn steer(&mut self, ordered_rad: f64, m: &Measurement) -> f64 {
        let (r_max, a) = (TURN_RATE_DEG_S.to_radians(), TURN_ACCEL_DEG_S2.to_radians());
        let now = self.heading_ref_rad.unwrap_or(m.heading_rad);
        let gap = unrep_controller::wrap_pi(ordered_rad - now);
        let wanted = gap.signum() * r_max.min((2.0 * a * gap.abs()).sqrt());
        let dr = a * self.dt_s;
        let r = wanted.clamp(self.turn_ref_rad_s - dr, self.turn_ref_rad_s + dr);
        // Land on the order rather than step past it.
        let step = if (r * self.dt_s).abs() >= gap.abs() {
            gap
        } else {
            r * self.dt_s
        };
        self.turn_ref_rad_s = step / self.dt_s;
        let next = unrep_controller::wrap_pi(now + step);
        self.heading_ref_rad = Some(next);
        let mut tracked = *m;
        tracked.yaw_rate_rad_s -= self.turn_ref_rad_s;
        let limit = HEADING_RUDDER_LIMIT_DEG.min(self.rudder_stop_deg);
        self.helm.rudder_deg(next, &tracked, limit)
    }
}

/// Rate of turn of the device helm's course changes [deg/s] (30 deg/min,
/// a common autopilot setting for a ship of this size).
pub const TURN_RATE_DEG_S: f64 = 0.5;
/// Angular acceleration of the device helm's reference heading [deg/s^2]:
/// 0.5 deg/s is reached in 25 s.
pub const TURN_ACCEL_DEG_S2: f64 = 0.02;
/// Rudder the device helm uses to hold or change heading [deg].
pub const HEADING_RUDDER_LIMIT_DEG: f64 = 20.0;

/// How a failure names the device before it has spoken: where its commands come from.
pub fn source_name(n: &Nmea) -> String {
    match n.command_from.as_str() {
        "server" => format!("on tcp://{} (device {})", n.listen, n.device),
        other => format!("on {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::ShipState;

    fn scenario(on_silent: &str) -> ResolvedScenario {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios");
        let mut s =
            unrep_msgs::config::load_scenario(&dir.join("unrep-calm.toml"), None, None).unwrap();
        s.scenario.profile = unrep_msgs::Profile::Corrected;
        s.scenario.nmea = Some(Nmea {
            on_silent: on_silent.into(),
            ..Nmea::default()
        });
        s
    }

    fn meas() -> Measurement {
        Measurement {
            surge_fps: 20.0 * FPS_PER_KN,
            ..Measurement::default()
        }
    }

    #[test]
    fn a_rudder_order_reaches_the_gear_with_the_simulators_sign_and_stops() {
        let s = scenario("fail");
        let mut h = DeviceHelm::new(&s).unwrap();
        let t = s.clock().at(20);
        let mut held = Held {
            steer: Some(Order::Rudder {
                rudder_cmd_deg: 50.0,
            }),
            last_t_ns: Some(t.t_ns),
            ..Held::default()
        };
        let c = h.command(t, &meas(), &held).unwrap();
        assert_eq!(c.rudder_cmd_deg, s.hull.rudder.stop_deg);
        held.steer = Some(Order::Rudder {
            rudder_cmd_deg: -7.5,
        });
        assert_eq!(h.command(t, &meas(), &held).unwrap().rudder_cmd_deg, -7.5);
    }

    #[test]
    fn a_heading_to_starboard_gives_starboard_rudder_and_an_rpm_order_its_steady_torque() {
        let s = scenario("fail");
        let mut h = DeviceHelm::new(&s).unwrap();
        let d = unrep_plant::derive(&s.hull, s.profile());
        let t = s.clock().at(1);
        let held = Held {
            steer: Some(Order::Heading {
                heading_deg: 20.0,
                mode: 'H',
            }),
            engine: Some(Order::Engine {
                speed_kn: None,
                shaft_rps: Some(1.5),
            }),
            last_t_ns: Some(0),
            device: None,
        };
        let c = h.command(t, &meas(), &held).unwrap();
        // Positive rudder turns to port: a turn to starboard needs negative rudder.
        assert!(c.rudder_cmd_deg < 0.0, "{}", c.rudder_cmd_deg);
        // Eq. 10b at rest: K5 Q = K4 N^2 + K3 N.
        let q = (d.K4 * 1.5 * 1.5 + d.K3 * 1.5) / d.K5;
        assert!(
            (c.torque_cmd_lbf_ft - q).abs() < 1e-6 * q,
            "{} {q}",
            c.torque_cmd_lbf_ft
        );
    }

    /// The ship (the corrected plant, exact measurements, calm water) under
    /// the device helm of `on_silent`, the orders in force at each step
    /// `held(k)`; its heading every second.
    fn sail(on_silent: &str, seconds: u64, mut held: impl FnMut(SimTime) -> Held) -> Vec<f64> {
        use unrep_msgs::{Disturbance, Snapshot as _};
        let s = scenario(on_silent);
        let mut plant = unrep_plant::Plant::new(&s);
        let _ = plant.save();
        let mut h = DeviceHelm::new(&s).unwrap();
        let mut cmd = unrep_msgs::initial_messages(&s).controller;
        let mut out = vec![];
        let mut last = None;
        for k in 0..=(20 * seconds) {
            let t = s.clock().at(k);
            let st = plant
                .step(
                    t,
                    &unrep_plant::PlantInput {
                        command: cmd,
                        disturbance: Disturbance::default(),
                    },
                )
                .unwrap();
            if let Some(prev) = last {
                let (sep_long_ft, sep_lat_ft) = unrep_msgs::geometry::true_separation_ft(&s, &prev);
                let p: &ShipState = &prev;
                let m = Measurement {
                    time: p.time,
                    sep_long_ft,
                    sep_lat_ft,
                    heading_rad: p.heading_rad,
                    surge_fps: p.surge_fps,
                    yaw_rate_rad_s: p.yaw_rate_rad_s,
                };
                cmd = h.command(t, &m, &held(t)).unwrap();
            }
            if k % 20 == 0 {
                out.push(st.heading_rad.to_degrees());
            }
            last = Some(st);
        }
        out
    }

    /// [`sail`] ordered `to_deg` from the start course, the device
    /// repeating its order every step.
    fn course_change(to_deg: f64, seconds: u64) -> Vec<f64> {
        sail("fail", seconds, |t| Held {
            steer: Some(Order::Heading {
                heading_deg: to_deg,
                mode: 'H',
            }),
            last_t_ns: Some(t.t_ns),
            ..Held::default()
        })
    }

    /// Issue 31: the silence limit is the device's, in wall time: at four
    /// times real time its 5 s are 20 s of simulated time.
    #[test]
    fn the_silence_limit_is_wall_time_times_the_pace() {
        let mut s = scenario("fail");
        s.scenario.nmea.as_mut().unwrap().pace(4.0);
        let mut h = DeviceHelm::new(&s).unwrap();
        let spoke = Held {
            last_t_ns: Some(10_000_000_000),
            ..Held::default()
        };
        // Last word at 10 s: still steering at 30 s, silent just after.
        assert!(h.command(s.clock().at(20 * 30), &meas(), &spoke).is_ok());
        assert!(h
            .command(s.clock().at(20 * 30 + 1), &meas(), &spoke)
            .is_err());
    }

    /// Issue 31: a device that steers 20 deg to starboard and falls silent
    /// at 120 s (its last order stays in force, and the device stays on
    /// the line): 5 s later (`silent_after_s`) the built-in helm holds the
    /// heading, within 2 deg of the last ordered for the next 60 s; with
    /// `on_silent = "fail"` the same silence ends the run instead.
    #[test]
    fn a_silent_device_leaves_the_ship_holding_its_last_heading() {
        let orders = |t: SimTime| Held {
            steer: Some(Order::Heading {
                heading_deg: 20.0,
                mode: 'H',
            }),
            last_t_ns: Some(t.t_ns.min(120_000_000_000)),
            ..Held::default()
        };
        let h = sail("hold", 190, orders);
        let worst = h[125..=185]
            .iter()
            .map(|x| (x - 20.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2.0, "{worst} deg off 20 deg: {h:?}");
        let s = scenario("fail");
        let mut d = DeviceHelm::new(&s).unwrap();
        let t = s.clock().at(20 * 126);
        assert!(d.command(t, &meas(), &orders(t)).is_err());
    }

    /// A device that gave rudder orders (5 deg, turning the ship to
    /// starboard at 0.32 deg/s) and falls silent at 30 s: the helm holds
    /// the heading of the moment silence is found (35 s). A turning ship
    /// cannot stop on it: it swings 2.6 deg past (measured), and is back
    /// within 1 deg of it and steady within 60 s.
    #[test]
    fn a_silent_rudder_device_leaves_the_ship_checked_on_the_heading_it_had() {
        let orders = |t: SimTime| Held {
            steer: Some(Order::Rudder {
                rudder_cmd_deg: -5.0,
            }),
            last_t_ns: Some(t.t_ns.min(30_000_000_000)),
            ..Held::default()
        };
        let h = sail("hold", 100, orders);
        assert!(
            h[30] > h[10] + 1.0,
            "turning while the device speaks: {h:?}"
        );
        let held_deg = h[35];
        let past = h[36..=95].iter().fold(f64::MIN, |a, x| a.max(*x)) - held_deg;
        assert!(past < 3.0, "{past} deg past {held_deg}: {h:?}");
        assert!((h[95] - held_deg).abs() < 1.0, "{h:?}");
        assert!((h[95] - h[85]).abs() < 0.1, "steady: {h:?}");
    }

    #[test]
    fn a_course_change_is_steered_at_the_autopilots_rate_and_settles_without_swinging() {
        // 42 deg at 0.5 deg/s: 84 s of turning, then settled.
        let h = course_change(42.0, 240);
        let err_120 = (h[120] - 42.0).abs();
        assert!(err_120 < 2.0, "120 s: heading {:.1}", h[120]);
        let overshoot = h.iter().fold(f64::MIN, |a, x| a.max(*x)) - 42.0;
        assert!(overshoot < 3.0, "overshoot {overshoot:.2} deg");
        // Never faster than the reference (plus the ship's lag): about 30 deg after 60 s.
        assert!(h[60] < 32.0 && h[60] > 20.0, "60 s: {:.1}", h[60]);
        assert!((h[240] - 42.0).abs() < 0.5, "240 s: {:.2}", h[240]);
    }

    #[test]
    fn a_silent_device_fails_the_step_or_hands_over_to_the_fallback() {
        let s = scenario("fail");
        let mut h = DeviceHelm::new(&s).unwrap();
        // Last word at 10 s: silent past 15 s (the 5 s default).
        let spoke = Held {
            last_t_ns: Some(10_000_000_000),
            ..Held::default()
        };
        assert!(h.command(s.clock().at(20 * 15), &meas(), &spoke).is_ok());
        let e = h
            .command(s.clock().at(20 * 15 + 1), &meas(), &spoke)
            .unwrap_err();
        assert!(
            e.to_string().contains("controller_silent")
                && e.to_string().contains("since t = 10.00 s"),
            "{e}"
        );
        // Never a word: 30 s from the start.
        let mut h = DeviceHelm::new(&s).unwrap();
        assert!(h
            .command(s.clock().at(20 * 30), &meas(), &Held::default())
            .is_ok());
        assert!(h
            .command(s.clock().at(20 * 30 + 1), &meas(), &Held::default())
            .is_err());

        let s = scenario("fallback");
        let mut h = DeviceHelm::new(&s).unwrap();
        let mut co = Controller::new(&{
            let mut f = s.clone();
            f.scenario.controller = "conning-officer".into();
            f
        })
        .unwrap();
        for k in 0..=(20 * 31) {
            let t = s.clock().at(k);
            let want = co.step(t, &meas()).unwrap();
            let got = h.command(t, &meas(), &Held::default()).unwrap();
            if k > 20 * 30 {
                assert_eq!(got, want, "step {k}: the fallback's own command");
            } else {
                assert_ne!(
                    got.torque_cmd_lbf_ft, want.torque_cmd_lbf_ft,
                    "step {k}: the device helm's own"
                );
            }
        }
        assert_eq!(h.fallen_back_at, Some(20 * 30 + 1));
    }
}
