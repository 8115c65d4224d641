//! # unrep-controller: the conning officer and the engine loop
//!
//! Command generation of Ch. IV A (the look-up tables of Fig. 12 are lost;
//! the words of the text are the spec, docs/model.md point 17) and the
//! root-locus engine loop of Ch. IV B. Input at step k: the measurement of
//! step k-1.

pub mod autopilot;
pub mod guidance;
pub mod lqg;
pub mod riccati;
pub mod station_keeper;

use guidance::Helm;
use unrep_msgs::{
    config::{Approach, ConningOfficer as Params, Engine, FPS_PER_KN},
    Command, Measurement, Node, NodeError, Phase, Profile, ResolvedScenario, SimTime,
};

/// The conning officer's helm gains for a profile (docs/model.md point 18).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HelmGains {
    /// Rudder per unit heading error [deg/deg].
    pub heading_gain: f64,
    /// Rudder per unit yaw rate [deg per deg/s].
    pub yaw_damping_s: f64,
    /// Rudder per unit of integrated heading error [deg per deg s].
    pub integral_per_s: f64,
    /// Station-keeping rudder limit as a fraction of psi0.
    pub rudder_limit_fraction_psi0: f64,
}

/// Defaults: the thesis's own (unit gain, no damping, psi0/5) for
/// `thesis-1996`; for `corrected`, whose ship answers the helm in real time
/// (17 times slower than the per-second reading), gains that give the heading
/// loop the damping a helmsman who checks the swing would.
pub fn default_helm(p: Profile) -> HelmGains {
    match p {
        Profile::Thesis1996 => HelmGains {
            heading_gain: 1.0,
            yaw_damping_s: 0.0,
            integral_per_s: 0.0,
            rudder_limit_fraction_psi0: 0.2,
        },
        Profile::Corrected => HelmGains {
            heading_gain: 5.0,
            yaw_damping_s: 60.0,
            integral_per_s: 0.1,
            rudder_limit_fraction_psi0: 3.5,
        },
    }
}

/// The torque ordered for a speed (Ch. IV A: "converted to a torque command
/// signal based on the predicted torques at various speeds"): the RDS-2010
/// table (HYDROGEN.M torquefit, linear interpolation) from its first speed
/// (16 kn) up, holding its last value above; below the table, where the
/// thesis gives nothing (point 10), the torque the ship's own engine
/// constants predict for steady running at that speed (Eqs. 10-15 at rest:
/// K1 N^2 = K2 u^2, K5 Q = K4 N^2 + K3 N). That curve lies 6 % above the
/// table at 16 kn; the jump does not matter because speed orders go from
/// 15 to 20 kn directly.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TorqueSchedule {
    speed_kn: Vec<f64>,
    torque_lbf_ft: Vec<f64>,
    d: unrep_plant::Derivatives,
}

impl TorqueSchedule {
    pub fn new(e: &Engine, d: unrep_plant::Derivatives) -> TorqueSchedule {
        TorqueSchedule {
            speed_kn: e.torque_table_speed_kn.clone(),
            torque_lbf_ft: e.torque_table_lbf_ft.clone(),
            d,
        }
    }
    /// Steady-running torque the engine constants predict at `speed_kn` [lbf ft].
    pub fn predicted_lbf_ft(&self, speed_kn: f64) -> f64 {
        let n = self.d.trim_shaft_rps(speed_kn.max(0.0) * FPS_PER_KN);
        self.d.trim_torque_lbf_ft(n)
    }
    /// Ordered torque for `speed_kn` [lbf ft].
    pub fn torque_lbf_ft(&self, speed_kn: f64) -> f64 {
        let (v, q) = (&self.speed_kn, &self.torque_lbf_ft);
        if speed_kn < v[0] {
            self.predicted_lbf_ft(speed_kn)
        } else if speed_kn >= v[v.len() - 1] {
            q[q.len() - 1]
        } else {
            unrep_plant::derive::interp1(v, q, speed_kn)
        }
    }
}

/// The controller a scenario names (`controller = "..."`), as one node type.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum Controller {
    ConningOfficer(ConningOfficer),
    StationKeeper(station_keeper::StationKeeper),
    Lqg(Box<lqg::Lqg>),
    /// The control ship of a group (docs/group.md).
    Autopilot(autopilot::Autopilot),
}

impl Controller {
    /// Builds the scenario's controller; `external` has no model in this
    /// process (it is a separate program that joins a zenoh run).
    pub fn new(s: &ResolvedScenario) -> Result<Controller, String> {
        match s.scenario.controller.as_str() {
            "conning-officer" => Ok(Controller::ConningOfficer(ConningOfficer::new(s))),
            "station-keeper" => Ok(Controller::StationKeeper(station_keeper::StationKeeper::new(s))),
            "lqg" => lqg::Lqg::new(s)
                .map(|c| Controller::Lqg(Box::new(c)))
                .map_err(|e| format!("the LQG design failed: {e}")),
            unrep_msgs::config::AUTOPILOT => Ok(Controller::Autopilot(autopilot::Autopilot::new(s))),
            other => Err(format!(
                "controller `{other}` runs as its own process: use `unrep run` (zenoh) and start it by hand"
            )),
        }
    }
}

/// A controller's snapshot is the whole controller: its gains are a few
/// numbers, and its state (phase, latches, trackers, filters, integrals)
/// is spread through it, so nothing can be left out by mistake.
impl unrep_msgs::Snapshot for Controller {
    fn save(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("plain data")
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), unrep_msgs::SnapshotError> {
        let c: Controller = unrep_msgs::restore_as("controller", state)?;
        if std::mem::discriminant(&c) != std::mem::discriminant(self) {
            return Err(unrep_msgs::SnapshotError {
                node: "controller",
                reason: "the snapshot is of another controller".into(),
            });
        }
        *self = c;
        Ok(())
    }
}

impl Node for Controller {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        match self {
            Controller::ConningOfficer(c) => c.step(time, m),
            Controller::StationKeeper(c) => c.step(time, m),
            Controller::Lqg(c) => c.step(time, m),
            Controller::Autopilot(c) => c.step(time, m),
        }
    }
}

/// Relative distance a ship runs while slowing from `from_kn` to `to_kn`
/// with no thrust, u' = -K2 u^2 (Eqs. 10a, 12), while the supply ship holds
/// `guide_kn`: ln(Va/Vb)/K2 - U_s (1/Vb - 1/Va)/K2 [ft]. 0 when not slowing.
pub fn run_out_ft(d: &unrep_plant::Derivatives, from_kn: f64, to_kn: f64, guide_kn: f64) -> f64 {
    let (va, vb, us) = (
        from_kn * FPS_PER_KN,
        to_kn * FPS_PER_KN,
        guide_kn * FPS_PER_KN,
    );
    if vb <= 0.0 || va <= vb || d.K2 <= 0.0 {
        return 0.0;
    }
    ((va / vb).ln() - us * (1.0 / vb - 1.0 / va)) / d.K2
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

/// How the conning officer approaches and keeps station, resolved against
/// the profile (docs/controllers.md).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Station {
    pub law: guidance::ApproachLaw,
    /// Heading offset ordered at the edge of the lateral band [rad].
    pub offset_rad: f64,
    /// Lateral error at which the offset is reached [ft].
    pub band_ft: f64,
    /// Rudder limit in station keeping [deg].
    pub rudder_limit_deg: f64,
    /// Heading trim per ft of lateral error and second [rad/(ft s)].
    pub trim_rad_per_ft_s: f64,
    pub max_trim_rad: f64,
    /// Wave filter time constant [s] (0: none).
    pub wave_filter_s: f64,
    /// Gains scheduled on speed ([`schedule`]).
    pub scheduled: bool,
    /// Heading offset per ft/s of lateral speed [rad per ft/s] (damping).
    pub damping_rad_per_fps: f64,
}

/// The wave filter of the corrected profile's helms [s].
pub const CORRECTED_WAVE_FILTER_S: f64 = 0.5;

impl Station {
    /// thesis-1996: the thesis's words (pursuit, psi0 sat(dy/20 ft), rudder
    /// psi0/5, no trim, no filter). corrected: lane approach, 3 deg at the
    /// edge of the band, rudder 15 deg, a heading trim that takes out a
    /// steady set, the wave filter.
    pub fn resolve(s: &ResolvedScenario, psi0_rad: f64, helm: &HelmGains) -> Station {
        let co = &s.scenario.conning_officer;
        let corrected = s.profile() == Profile::Corrected;
        Station {
            law: guidance::ApproachLaw::resolve(s),
            offset_rad: co
                .station_heading_offset_deg
                .map(f64::to_radians)
                .unwrap_or(if corrected {
                    8f64.to_radians()
                } else {
                    psi0_rad
                }),
            band_ft: co.station_lat_band_ft.unwrap_or(if corrected {
                100.0
            } else {
                co.fine_lat_band_ft
            }),
            rudder_limit_deg: co.station_rudder_limit_deg.unwrap_or(if corrected {
                15.0
            } else {
                (psi0_rad.to_degrees() * helm.rudder_limit_fraction_psi0).abs()
            }),
            trim_rad_per_ft_s: co
                .lateral_trim_deg_per_ft_s
                .unwrap_or(if corrected { 0.0006 } else { 0.0 })
                .to_radians(),
            max_trim_rad: co.max_trim_deg.to_radians(),
            wave_filter_s: co.wave_filter_s.unwrap_or(if corrected {
                CORRECTED_WAVE_FILTER_S
            } else {
                0.0
            }),
            scheduled: corrected,
            damping_rad_per_fps: co
                .lat_damping_deg_per_fps
                .unwrap_or(if corrected { 2.0 } else { 0.0 })
                .to_radians(),
        }
    }
}

/// Gain scheduling on speed (corrected profile): the ship's rudder authority
/// grows with u^2 and its yaw response with u (Nomoto K ~ u/L, T ~ L/u), so
/// helm gains scaled by (U/u)^2 (heading) and U/u (yaw damping, lateral
/// gains) keep every loop's real-time bandwidth and margins at those of the
/// nominal speed U. The factor U/u, u limited to at least half of U.
pub fn schedule(nominal_fps: f64, surge_fps: f64) -> f64 {
    nominal_fps / surge_fps.max(0.5 * nominal_fps)
}

/// The approach's safety gate (docs/controllers.md): while the receiving
/// ship is within a ship length of overlapping the supply ship and not yet
/// clear of it laterally (on the station's side, no closer than the station
/// less the approach margin), it does not close: it holds base speed and
/// opens laterally.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gate {
    /// Longitudinal separation above which the gate watches [ft].
    pub zone_long_ft: f64,
    /// Lateral separation toward the station's side the ship must have [ft].
    pub clear_lat_ft: f64,
    /// +1 for a station to starboard, -1 to port.
    pub side: f64,
}

impl Gate {
    pub fn new(s: &ResolvedScenario) -> Gate {
        let (lr, ls) = (
            s.hull.principal.length_ft,
            s.supply_hull.principal.length_ft,
        );
        let st = s.scenario.station.sep_lat_ft;
        Gate {
            zone_long_ft: -(0.5 * (lr + ls) + lr),
            clear_lat_ft: st.abs() - s.scenario.criteria.approach_margin_ft,
            side: if st < 0.0 { -1.0 } else { 1.0 },
        }
    }
    /// True when the ship at (`sep_long_ft`, `sep_lat_ft`) must not close.
    pub fn closed(&self, sep_long_ft: f64, sep_lat_ft: f64) -> bool {
        sep_long_ft > self.zone_long_ft && self.side * sep_lat_ft < self.clear_lat_ft
    }
}

/// The conning officer with its engine loop.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ConningOfficer {
    p: Params,
    speed: SpeedSchedule,
    station: Station,
    gate: Option<Gate>,
    opening: guidance::Opening,
    wheel: Helm,
    /// Tracker of the lateral separation: its rate damps the lateral loop (corrected).
    lat: station_keeper::Tracker,
    base_course_rad: f64,
    base_speed_fps: f64,
    station_long_ft: f64,
    station_lat_ft: f64,
    /// Initial aim angle psi0 [rad] (Fig. 2).
    psi0_rad: f64,
    rudder_stop_deg: f64,
    dt_s: f64,
    trim_rad: f64,
    phase: Phase,
}

impl ConningOfficer {
    pub fn new(s: &ResolvedScenario) -> ConningOfficer {
        let sc = &s.scenario;
        let dx0 = sc.station.sep_long_ft - sc.receiver.start_sep_long_ft;
        let dy0 = sc.station.sep_lat_ft - sc.receiver.start_sep_lat_ft;
        let psi0_rad = dy0.atan2(dx0);
        let helm = {
            let d = default_helm(sc.profile);
            let co = &sc.conning_officer;
            HelmGains {
                heading_gain: co.heading_gain.unwrap_or(d.heading_gain),
                yaw_damping_s: co.yaw_damping_s.unwrap_or(d.yaw_damping_s),
                integral_per_s: co.heading_integral_per_s.unwrap_or(d.integral_per_s),
                rudder_limit_fraction_psi0: co
                    .rudder_limit_fraction_psi0
                    .unwrap_or(d.rudder_limit_fraction_psi0),
            }
        };
        let station = Station::resolve(s, psi0_rad, &helm);
        let dt_s = s.clock().dt_s() * sc.periods.controller as f64;
        let nominal_fps = s.hull.principal.nominal_speed_kn * FPS_PER_KN;
        ConningOfficer {
            wheel: Helm::new(
                helm.heading_gain,
                helm.integral_per_s,
                helm.yaw_damping_s,
                if station.scheduled { nominal_fps } else { 0.0 },
                station.wave_filter_s,
                dt_s,
            )
            .with_weather(if station.scheduled {
                guidance::Weather::from_scenario(s)
            } else {
                None
            }),
            gate: (station.law.approach == Approach::Lane).then(|| Gate::new(s)),
            opening: guidance::Opening::new(s),
            lat: station_keeper::Tracker::new(station_keeper::defaults(sc.profile).filter_alpha),
            station,
            p: sc.conning_officer.clone(),
            speed: SpeedSchedule::new(s),
            base_course_rad: sc.supply.course_deg.to_radians(),
            base_speed_fps: sc.supply.speed_kn * FPS_PER_KN,
            station_long_ft: sc.station.sep_long_ft,
            station_lat_ft: sc.station.sep_lat_ft,
            psi0_rad,
            rudder_stop_deg: s.hull.rudder.stop_deg,
            dt_s,
            trim_rad: 0.0,
            phase: Phase::Approach,
        }
    }

    /// psi0, the initial aim angle [rad].
    pub fn psi0_rad(&self) -> f64 {
        self.psi0_rad
    }

    /// The resolved approach and station-keeping settings.
    pub fn station(&self) -> &Station {
        &self.station
    }

    /// Speed order for a distance still to go ahead (Ch. IV A).
    pub fn speed_order_kn(&self, ahead_ft: f64) -> f64 {
        self.speed.speed_order_kn(ahead_ft)
    }
}

/// The conning officer's speed orders (Ch. IV A) and the root-locus engine
/// loop (Ch. IV B), shared by every controller that orders speed this way.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SpeedSchedule {
    p: Params,
    base_speed_kn: f64,
    /// Distance (relative to the supply ship) the ship runs while slowing from
    /// approach speed to base + margin with the engine off [ft].
    run_out_ft: f64,
    torque: TorqueSchedule,
    /// Speed trim per ft of longitudinal error and second [kn/(ft s)] (0 in thesis-1996).
    trim_rate: f64,
    /// The trim the fine regulation has built up [kn].
    trim_kn: f64,
    dt_s: f64,
    /// Corrected: within this distance to go (plus its run-out), the speed
    /// is held to base + excess while passing the quarter [ft, kn].
    alongside: Option<(f64, f64)>,
    /// Corrected: the allowance for set along the track.
    #[serde(default)]
    set: Option<SetAllowance>,
}

/// The gain of the set allowance's tracker.
pub const SET_TRACKER_ALPHA: f64 = 0.002;

/// A navigator's allowance for set along the track (corrected): the speed
/// orders are meant relative to the guide, who holds course and speed over
/// ground, so the drift of the longitudinal separation that the own speed
/// through the water does not explain (a current along the track) is
/// taken off the speed ordered through the water. The drift is learnt by
/// the station keeper's alpha-beta tracker on the measured separation,
/// with the own velocity relative to the guide as its input,
/// u cos(psi - psi_0) - U_guide (docs/controllers.md, item 7).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetAllowance {
    tracker: station_keeper::Tracker,
    max_kn: f64,
    base_course_rad: f64,
    guide_fps: f64,
}

impl SetAllowance {
    /// The allowance of scenario `s`, if its profile makes one.
    pub fn new(s: &ResolvedScenario) -> Option<SetAllowance> {
        let sc = &s.scenario;
        let max_kn = sc
            .conning_officer
            .max_set_allowance_kn
            .unwrap_or(match sc.profile {
                Profile::Thesis1996 => 0.0,
                Profile::Corrected => 3.0,
            });
        (max_kn > 0.0).then(|| SetAllowance {
            tracker: station_keeper::Tracker::new(SET_TRACKER_ALPHA),
            max_kn,
            base_course_rad: sc.supply.course_deg.to_radians(),
            guide_fps: sc.supply.speed_kn * FPS_PER_KN,
        })
    }

    /// Takes the measurement `m`, `dt_s` after the last.
    pub fn update(&mut self, m: &Measurement, dt_s: f64) {
        let rel = m.heading_rad - self.base_course_rad;
        self.tracker.update(
            m.sep_long_ft,
            dt_s,
            m.surge_fps * rel.cos() - self.guide_fps,
        );
    }

    /// The set along the track learnt so far, within the limit [kn].
    pub fn set_kn(&self) -> f64 {
        (self.tracker.drift_fps / FPS_PER_KN).clamp(-self.max_kn, self.max_kn)
    }
}

impl SpeedSchedule {
    pub fn new(s: &ResolvedScenario) -> SpeedSchedule {
        let sc = &s.scenario;
        let d = unrep_plant::derive(&s.hull, sc.profile);
        let p = sc.conning_officer.clone();
        let alongside = p
            .alongside_excess_kn
            .or((sc.profile == Profile::Corrected).then_some(3.0))
            .map(|excess| {
                let v = sc.supply.speed_kn + excess;
                let (lr, ls) = (
                    s.hull.principal.length_ft,
                    s.supply_hull.principal.length_ft,
                );
                let zone = sc.station.sep_long_ft + 0.5 * (lr + ls) + lr;
                (
                    zone + run_out_ft(&d, p.approach_speed_kn, v, sc.supply.speed_kn),
                    v,
                )
            });
        SpeedSchedule {
            run_out_ft: run_out_ft(
                &d,
                p.approach_speed_kn,
                sc.supply.speed_kn + p.slow_margin_kn,
                sc.supply.speed_kn,
            ),
            torque: TorqueSchedule::new(&s.hull.engine, d),
            base_speed_kn: sc.supply.speed_kn,
            trim_rate: p.speed_trim_kn_per_ft_s.unwrap_or(match sc.profile {
                Profile::Thesis1996 => 0.0,
                Profile::Corrected => 0.0004,
            }),
            trim_kn: 0.0,
            dt_s: s.clock().dt_s() * sc.periods.controller as f64,
            alongside,
            set: SetAllowance::new(s),
            p,
        }
    }

    pub fn run_out_ft(&self) -> f64 {
        self.run_out_ft
    }

    /// Speed order for a distance still to go ahead, `ahead_ft` (negative when past the station).
    pub fn speed_order_kn(&self, ahead_ft: f64) -> f64 {
        let p = &self.p;
        if ahead_ft > p.slow_within_ft + self.run_out_ft {
            // "bring the ship up to a speed of 20 knots ... until within 200 feet of station";
            // the order to slow comes early by the run-out, so that the ship is
            // at base + 1 kn when 200 ft from station. Corrected: no more than
            // base + 3 kn while passing the quarter.
            match self.alongside {
                Some((within, v)) if ahead_ft <= within => v.min(p.approach_speed_kn),
                _ => p.approach_speed_kn,
            }
        } else if ahead_ft > p.fine_long_band_ft {
            // "slowed to 1 knot above base speed to avoid going past the station"
            self.base_speed_kn + p.slow_margin_kn
        } else {
            // "regulated to within 1 knot of base speed when within 40 feet of station;
            //  the engine will gradually speed up or slow down"
            self.base_speed_kn
                + p.slow_margin_kn * (ahead_ft / p.fine_long_band_ft).clamp(-1.0, 1.0)
        }
    }

    /// The controller's output: the given heading and rudder orders, the
    /// speed order for `ahead_ft` (or `hold_kn` when the approach gate
    /// holds the ship back) and its torque. In station keeping within the
    /// fine band the speed trim integrates the longitudinal error: a
    /// steady drag (head wind) is taken out. Every order is less the set
    /// along the track (corrected, [`SetAllowance`]).
    #[allow(clippy::too_many_arguments)]
    pub fn command(
        &mut self,
        time: SimTime,
        m: &Measurement,
        heading_cmd_rad: f64,
        rudder_cmd_deg: f64,
        ahead_ft: f64,
        phase: Phase,
        hold_kn: Option<f64>,
    ) -> Result<Command, NodeError> {
        let band = self.p.fine_long_band_ft;
        if phase == Phase::StationKeeping && ahead_ft.abs() < band {
            let max = self.p.max_speed_trim_kn;
            self.trim_kn = (self.trim_kn + self.trim_rate * ahead_ft * self.dt_s).clamp(-max, max);
        }
        let set_kn = match &mut self.set {
            Some(a) => {
                a.update(m, self.dt_s);
                a.set_kn()
            }
            None => 0.0,
        };
        let speed_cmd_kn = match hold_kn {
            Some(v) => v,
            None if phase == Phase::StationKeeping => self.speed_order_kn(ahead_ft) + self.trim_kn,
            None => self.speed_order_kn(ahead_ft),
        } - set_kn;
        let out = Command {
            time,
            rudder_cmd_deg,
            torque_cmd_lbf_ft: self.torque_order_lbf_ft(speed_cmd_kn, m.surge_fps),
            speed_cmd_kn,
            heading_cmd_rad,
            phase,
        };
        unrep_msgs::finite_or_fail("controller", time, "output", out)
    }

    /// Ch. IV B: torque from the table, plus delta Q_T = -K (u - u_cmd) (Eqs. 28-30), never negative.
    pub fn torque_order_lbf_ft(&self, speed_cmd_kn: f64, surge_fps: f64) -> f64 {
        (self.torque.torque_lbf_ft(speed_cmd_kn)
            - self.p.engine_gain_lbf_ft_per_fps * (surge_fps - speed_cmd_kn * FPS_PER_KN))
            .max(0.0)
    }
}

impl Node for ConningOfficer {
    const NAME: &'static str = "controller";
    type Input = Measurement;
    type Output = Command;

    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, NodeError> {
        let p = &self.p;
        let st = self.station;
        let dx = self.station_long_ft - m.sep_long_ft; // to go ahead
                                                       // to go to starboard (to the opened lane in the corrected profile)
        let dy = self.opening.target_lat_ft(self.station_lat_ft, dx) - m.sep_lat_ft;
        // "Once the lateral distance is within 5 feet of the desired setting,
        //  the command generation subsystem toggles to the station-keeping phase."
        if self.phase == Phase::Approach && dy.abs() <= p.station_lat_tol_ft {
            self.phase = Phase::StationKeeping;
        }
        let f = self.wheel.factor(m.surge_fps);
        let rel = m.heading_rad - self.base_course_rad;
        let own_lat_fps = m.surge_fps * rel.sin();
        self.lat.update(m.sep_lat_ft, self.dt_s, own_lat_fps);
        let gated = self.phase == Phase::Approach
            && self
                .gate
                .is_some_and(|g| g.closed(m.sep_long_ft, m.sep_lat_ft));
        let (heading_cmd_rad, ahead_ft, rudder_limit_deg) = match self.phase {
            // Approach: steer for the (moving) station, Psi(t), or onto its
            // lane (corrected); D(t) drives the engine.
            Phase::Approach => {
                let heading_rad = st.law.heading_order_rad(
                    self.base_course_rad,
                    gated,
                    (dx, dy),
                    m,
                    self.base_speed_fps,
                    self.lat.drift_fps,
                );
                (heading_rad, dx.hypot(dy), self.rudder_stop_deg)
            }
            // Station keeping: "minute adjustments" of heading within 20 ft of the
            // lateral station, rudder held to psi0/5 (thesis); the trim holds a
            // steady set (corrected); D(t) is the longitudinal separation only.
            Phase::StationKeeping => {
                let max = st.max_trim_rad;
                self.trim_rad =
                    (self.trim_rad + f * st.trim_rad_per_ft_s * dy * self.dt_s).clamp(-max, max);
                // Lateral speed toward starboard: own (gyro and log) plus the drift the tracker learnt.
                let lat_fps = own_lat_fps + self.lat.drift_fps;
                (
                    self.base_course_rad
                        + self.trim_rad
                        + (f * (st.offset_rad * dy / st.band_ft
                            - st.damping_rad_per_fps * lat_fps))
                            .clamp(-st.offset_rad, st.offset_rad),
                    dx,
                    st.rudder_limit_deg,
                )
            }
        };
        let rudder_cmd_deg = self.wheel.rudder_deg(heading_cmd_rad, m, rudder_limit_deg);
        let hold = gated.then_some(self.speed.base_speed_kn);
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

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::config::load_scenario;

    fn scenario(p: Profile) -> ResolvedScenario {
        let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-calm.toml");
        load_scenario(&f, Some(p), None).unwrap()
    }

    fn meas(long: f64, lat: f64) -> Measurement {
        Measurement {
            sep_long_ft: long,
            sep_lat_ft: lat,
            surge_fps: 14.0 * FPS_PER_KN,
            ..Default::default()
        }
    }

    #[test]
    fn phase_switches_within_5_ft_laterally_and_stays_switched() {
        let s = scenario(Profile::Thesis1996);
        let mut c = ConningOfficer::new(&s);
        let t = SimTime::default();
        assert_eq!(
            c.step(t, &meas(-2000.0, 124.9)).unwrap().phase,
            Phase::Approach
        );
        assert_eq!(
            c.step(t, &meas(-2000.0, 125.0)).unwrap().phase,
            Phase::StationKeeping
        );
        // Drifting out again does not toggle back.
        assert_eq!(
            c.step(t, &meas(-2000.0, 100.0)).unwrap().phase,
            Phase::StationKeeping
        );
    }

    #[test]
    fn approach_steers_for_the_station_and_orders_20_kn() {
        let s = scenario(Profile::Thesis1996);
        let mut c = ConningOfficer::new(&s);
        let o = c.step(SimTime::default(), &meas(-3000.0, 0.0)).unwrap();
        // Psi(0) = atan(130/3000) to starboard; heading 0 -> error +2.48 deg -> rudder -2.48 deg (port +).
        let psi0 = (130.0f64 / 3000.0).atan();
        assert!((o.heading_cmd_rad - psi0).abs() < 1e-15);
        assert!((o.rudder_cmd_deg + psi0.to_degrees()).abs() < 1e-12);
        assert_eq!(o.speed_cmd_kn, 20.0);
    }

    #[test]
    fn station_keeping_rudder_is_held_to_a_fifth_of_psi0() {
        let s = scenario(Profile::Thesis1996);
        let mut c = ConningOfficer::new(&s);
        let t = SimTime::default();
        c.step(t, &meas(-100.0, 130.0)).unwrap();
        // 60 ft wide of station: the heading order saturates at psi0, the rudder at psi0/5.
        let o = c.step(t, &meas(-100.0, 70.0)).unwrap();
        let lim = (130.0f64 / 3000.0).atan().to_degrees() / 5.0;
        assert!(
            (o.rudder_cmd_deg.abs() - lim).abs() < 1e-12,
            "{}",
            o.rudder_cmd_deg
        );
    }

    #[test]
    fn speed_orders_follow_the_200_ft_and_40_ft_thresholds() {
        let s = scenario(Profile::Thesis1996);
        let c = ConningOfficer::new(&s);
        let ro = c.speed.run_out_ft();
        assert!(ro > 0.0 && ro < 10.0, "thesis run-out {ro}");
        assert_eq!(c.speed_order_kn(1000.0), 20.0);
        assert_eq!(c.speed_order_kn(200.0 + ro + 0.1), 20.0);
        assert_eq!(c.speed_order_kn(150.0), 15.0);
        assert_eq!(c.speed_order_kn(41.0), 15.0);
        assert_eq!(c.speed_order_kn(20.0), 14.5);
        assert_eq!(c.speed_order_kn(0.0), 14.0);
        assert_eq!(c.speed_order_kn(-20.0), 13.5);
        assert_eq!(c.speed_order_kn(-400.0), 13.0);
    }

    #[test]
    fn run_out_matches_a_numerical_coast_down() {
        // Second method: integrate u' = -K2 u^2 from 20 kn to 15 kn, relative to 14 kn.
        let s = scenario(Profile::Corrected);
        let d = unrep_plant::derive(&s.hull, Profile::Corrected);
        let (mut u, mut x, dt) = (20.0 * FPS_PER_KN, 0.0, 1e-3);
        while u > 15.0 * FPS_PER_KN {
            let f = |u: f64| -d.K2 * u * u;
            let k1 = f(u);
            let k2 = f(u + 0.5 * dt * k1);
            let k3 = f(u + 0.5 * dt * k2);
            let k4 = f(u + dt * k3);
            let un = u + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            x += 0.5 * (u + un) * dt - 14.0 * FPS_PER_KN * dt;
            u = un;
        }
        let r = run_out_ft(&d, 20.0, 15.0, 14.0);
        assert!((r - x).abs() < 0.05, "{r} vs {x}");
        assert!(r > 100.0, "the corrected ship coasts {r} ft relative");
    }

    #[test]
    fn torque_schedule_interpolates_the_table_and_uses_the_prediction_below_it() {
        let s = scenario(Profile::Thesis1996);
        let d = unrep_plant::derive(&s.hull, Profile::Thesis1996);
        let ts = TorqueSchedule::new(&s.hull.engine, d.clone());
        let q20 = 219597.0 + (20.0 - 16.0) / (25.26 - 16.0) * (586322.0 - 219597.0);
        assert!((ts.torque_lbf_ft(20.0) - q20).abs() < 1e-6);
        assert_eq!(ts.torque_lbf_ft(16.0), 219597.0);
        assert_eq!(ts.torque_lbf_ft(30.0), 689169.0);
        // 14 kn: the torque that holds 14 kn in the model (Eq. 10b at rest).
        let n = 14.0 * FPS_PER_KN * (d.K2 / d.K1).sqrt();
        let q14 = (d.K4 * n * n + d.K3 * n) / d.K5;
        assert!((ts.torque_lbf_ft(14.0) - q14).abs() < 1e-6 * q14);
    }
}
