//! # unrep-disturbance: nature
//!
//! Nondimensional forces on the receiving ship (docs/model.md). Input at
//! step k: the ship state of step k-1.
//!
//! - `thesis-1996`: sea (Eq. 20), wind (Eqs. 21-23) and venturi suction
//!   (Eq. 24). The wave random variable is drawn from the scenario seed's
//!   disturbance stream, one draw per step whether or not seas are on, so
//!   turning one source off never shifts another's draws.
//! - `corrected`: wind by Blendermann (1994) ([`wind`]), irregular waves with
//!   first-order and mean drift loads ([`waves`]), ship-to-ship interaction
//!   by slender-body theory from both hulls ([`interaction`]), all seen
//!   from the ship's velocity over ground or through the water as each
//!   needs (a current separates the two).

pub mod interaction;
pub mod waves;
pub mod wind;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;
use unrep_msgs::{
    config::FPS_PER_KN, geometry, rng, Disturbance, Node, NodeError, Profile, ResolvedScenario,
    ShipState, SimTime,
};

/// Venturi force amplitude (Eq. 24a) [-].
pub const VENTURI_AMPLITUDE_ND: f64 = 0.451e-5;
/// Venturi longitudinal scale (Eq. 24a) [1/ft].
pub const VENTURI_SCALE_PER_FT: f64 = 0.0029;

/// MATLAB's `sinc(x) = sin(pi x)/(pi x)` (point 13).
pub fn sinc(x: f64) -> f64 {
    if x == 0.0 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

/// Lateral separation multiplier Q of Eq. 24: 1 at 100 ft falling linearly
/// to 0.5 at 200 ft, clamped outside (point 13).
pub fn venturi_q(sep_lat_ft: f64) -> f64 {
    let s = sep_lat_ft.abs();
    (1.0 - 0.5 * (s - 100.0) / 100.0).clamp(0.5, 1.0)
}

/// Eq. 24: suction toward the supply ship. Returns (Y', N'); Y' is signed
/// toward the supply ship (negative when the receiver is to starboard) and
/// N' = -Y' (Eq. 24b).
pub fn venturi(sep_long_ft: f64, sep_lat_ft: f64) -> (f64, f64) {
    let y = VENTURI_AMPLITUDE_ND * sinc(VENTURI_SCALE_PER_FT * sep_long_ft) * venturi_q(sep_lat_ft);
    let y = if sep_lat_ft >= 0.0 { -y } else { y };
    (y, -y)
}

/// Eqs. 21-23: relative wind and the nondimensional wind forces.
/// `to_rad` is the direction the wind blows toward. Returns (X', Y', N', V_RW [ft/s], psi_RW [rad]).
#[allow(clippy::too_many_arguments)]
pub fn wind(
    vw_fps: f64,
    to_rad: f64,
    heading_rad: f64,
    u_fps: f64,
    v_fps: f64,
    nominal_u_fps: f64,
    cw: [f64; 3],
) -> (f64, f64, f64, f64, f64) {
    let a = vw_fps * (to_rad - heading_rad).cos() - u_fps; // Eq. 21a, x part
    let b = vw_fps * (to_rad - heading_rad).sin() - v_fps; // Eq. 21a, y part
    let vrw = a.hypot(b);
    let psi_rw = b.atan2(a); // Eq. 21b, quadrant-correct
    let q = (vrw / nominal_u_fps).powi(2);
    (
        q * cw[0] * (9.0 / 7.0 * (psi_rw.abs() - PI)).sin(), // Eq. 23a
        q * cw[1] * psi_rw.sin(),                            // Eq. 23b
        q * cw[2] * (2.0 * psi_rw).sin(),                    // Eq. 23c
        vrw,
        psi_rw,
    )
}

/// Eq. 20a: total wave force for encounter phase `phase_rad`.
pub fn wave_force(wf: f64, wrv: f64, wl_nd: f64, phase_rad: f64) -> f64 {
    wf * (1.0 + wrv) * phase_rad.sin() + PI * wf * wf / wl_nd * (2.0 * phase_rad).sin()
}

/// Eq. 20b: nondimensional encounter frequency 2 pi (u + WS cos psi_RS)/(U WL).
pub fn encounter_frequency_nd(
    u_fps: f64,
    ws_fps: f64,
    psi_rs: f64,
    nominal_u_fps: f64,
    wl_nd: f64,
) -> f64 {
    2.0 * PI / (nominal_u_fps * wl_nd) * (u_fps + ws_fps * psi_rs.cos())
}

/// The disturbance node.
#[derive(Debug, Clone)]
pub struct DisturbanceNode {
    scenario: ResolvedScenario,
    cw: [f64; 3],
    nominal_u_fps: f64,
    dt_s: f64,
    phase_rad: f64,
    rng: ChaCha8Rng,
    wrv: Normal<f64>,
    /// The `corrected` profile's models (None in `thesis-1996`).
    corrected: Option<Corrected>,
}

/// The loads of the `corrected` profile.
#[derive(Debug, Clone)]
pub struct Corrected {
    pub seaway: Option<waves::Seaway>,
    pub interaction: Option<interaction::Interaction>,
    /// (rho/2) L^2 U^2 [lbf] and (rho/2) L^3 U^2 [lbf ft]: the nondimensionalisation.
    pub force_scale_lbf: f64,
    pub moment_scale_lbf_ft: f64,
    /// The current over ground [ft/s] (north, east).
    pub current_fps: (f64, f64),
    /// The supply ship's speed through the water [ft/s].
    pub supply_stw_fps: f64,
}

impl Corrected {
    pub fn new(s: &ResolvedScenario) -> Corrected {
        let d = unrep_plant::derive(&s.hull, Profile::Corrected);
        let receiver = unrep_plant::hullform::HullForm::receiver(&s.hull);
        let a22 = unrep_plant::derive::sway_added_mass_slug_ft(&s.hull, &d, &receiver);
        let sc = &s.scenario;
        let rho = d.rho;
        let seaway = sc.sea_state().map(|sea| {
            waves::Seaway::new(
                &sea,
                &sc.waves,
                &receiver,
                &a22,
                rho,
                &mut waves::rng(s.seed()),
            )
        });
        let interaction = sc.venturi.enabled.then(|| {
            interaction::Interaction::new(
                &receiver,
                &a22,
                &unrep_plant::hullform::HullForm::supply(&s.supply_hull),
                rho,
            )
        });
        let q = 0.5 * rho * d.L_ft * d.L_ft * d.U_fps * d.U_fps;
        Corrected {
            seaway,
            interaction,
            force_scale_lbf: q,
            moment_scale_lbf_ft: q * d.L_ft,
            current_fps: geometry::current_fps(s),
            supply_stw_fps: geometry::supply_speed_through_water_fps(s),
        }
    }

    /// Every load on the ship whose state is `ship`, nondimensional.
    pub fn step(&mut self, s: &ResolvedScenario, time: SimTime, ship: &ShipState) -> Disturbance {
        let sc = &s.scenario;
        let (fs, ms) = (self.force_scale_lbf, self.moment_scale_lbf_ft);
        let mut out = Disturbance {
            time,
            ..Default::default()
        };
        let psi = ship.heading_rad;
        let (sp, cp) = psi.sin_cos();
        if sc.wind.speed_kn > 0.0 {
            // The air's velocity relative to the ship, in the ship's frame: the
            // wind over ground less the ship's velocity over ground (its
            // velocity through the water plus the current).
            let (cn, ce) = self.current_fps;
            let (wn, we) = {
                let to = sc.wind.from_deg.to_radians() + PI;
                let v = sc.wind.speed_kn * FPS_PER_KN;
                (v * to.cos(), v * to.sin())
            };
            let (an, ae) = (wn - cn, we - ce);
            let u_air = an * cp + ae * sp - ship.surge_fps;
            let v_air = -an * sp + ae * cp - ship.sway_fps;
            let (x, y, n) = wind::loads(&s.hull.wind, u_air, v_air);
            out.wind_x_nd = x / fs;
            out.wind_y_nd = y / fs;
            out.wind_n_nd = n / ms;
        }
        if let Some(sea) = &mut self.seaway {
            let f = sea.first_order(time.t_s(), ship.x_north_ft, ship.y_east_ft, psi);
            out.sea_x_nd = f.x_lbf / fs;
            out.sea_y_nd = f.y_lbf / fs;
            out.sea_n_nd = f.n_lbf_ft / ms;
            let d = sea.drift(psi);
            out.drift_x_nd = d.x_lbf / fs;
            out.drift_y_nd = d.y_lbf / fs;
            out.drift_n_nd = d.n_lbf_ft / ms;
        }
        if let Some(i) = &self.interaction {
            let (long, lat) = geometry::true_separation_ft(s, ship);
            let l = i.loads(long, lat, ship.surge_fps, self.supply_stw_fps);
            // From the supply ship's course frame into the receiving ship's.
            let (sr, cr) = (psi - sc.supply.course_deg.to_radians()).sin_cos();
            out.venturi_x_nd = (l.x_lbf * cr + l.y_lbf * sr) / fs;
            out.venturi_y_nd = (-l.x_lbf * sr + l.y_lbf * cr) / fs;
            out.venturi_n_nd = l.n_lbf_ft / ms;
        }
        out
    }
}

impl DisturbanceNode {
    pub fn new(s: &ResolvedScenario) -> DisturbanceNode {
        let d = unrep_plant::derive(&s.hull, s.profile());
        let mut rng = ChaCha8Rng::from_seed(rng::chacha_seed(s.seed()));
        rng.set_stream(rng::STREAM_DISTURBANCE);
        DisturbanceNode {
            cw: [d.Cwx, d.Cwy, d.Cwn],
            nominal_u_fps: d.U_fps,
            dt_s: s.clock().dt_s(),
            phase_rad: 0.0,
            rng,
            wrv: Normal::new(0.0, s.scenario.sea.random_variance.sqrt()).expect("validated"),
            corrected: (s.profile() == Profile::Corrected).then(|| Corrected::new(s)),
            scenario: s.clone(),
        }
    }

    /// The corrected profile's models, if this is a corrected run.
    pub fn corrected(&self) -> Option<&Corrected> {
        self.corrected.as_ref()
    }
}

/// What the disturbance's steps change: the sea's encounter phase and
/// random number generator (thesis-1996) and the relative wave direction whose transfer
/// factors are in use (corrected).
#[derive(serde::Serialize, serde::Deserialize)]
struct State {
    phase_rad: f64,
    rng: ChaCha8Rng,
    wave_table_beta_rad: Option<f64>,
}

impl unrep_msgs::Snapshot for DisturbanceNode {
    fn save(&self) -> serde_json::Value {
        let beta = self
            .corrected
            .as_ref()
            .and_then(|c| c.seaway.as_ref())
            .and_then(|w| w.table_beta_rad());
        serde_json::to_value(State {
            phase_rad: self.phase_rad,
            rng: self.rng.clone(),
            wave_table_beta_rad: beta,
        })
        .expect("state")
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), unrep_msgs::SnapshotError> {
        let st: State = unrep_msgs::restore_as("disturbance", state)?;
        self.rng = st.rng;
        self.phase_rad = st.phase_rad;
        if let Some(w) = self.corrected.as_mut().and_then(|c| c.seaway.as_mut()) {
            w.set_table_beta_rad(st.wave_table_beta_rad);
        }
        Ok(())
    }
}

impl Node for DisturbanceNode {
    const NAME: &'static str = "disturbance";
    type Input = ShipState;
    type Output = Disturbance;

    fn step(&mut self, time: SimTime, ship: &ShipState) -> Result<Disturbance, NodeError> {
        if let Some(c) = &mut self.corrected {
            let out = c.step(&self.scenario, time, ship);
            return unrep_msgs::finite_or_fail(Self::NAME, time, "output", out);
        }
        let sc = &self.scenario.scenario;
        let mut out = Disturbance {
            time,
            ..Default::default()
        };
        let wrv = self.wrv.sample(&mut self.rng);
        // Sea, Eq. 20; psi_TS is the direction the seas come from.
        if sc.sea.max_force_nd > 0.0 {
            let psi_rs = sc.sea.from_deg.to_radians() - ship.heading_rad; // Eq. 20c
            let wef = encounter_frequency_nd(
                ship.surge_fps,
                sc.sea.speed_kn * FPS_PER_KN,
                psi_rs,
                self.nominal_u_fps,
                sc.sea.wavelength_nd,
            );
            let w = wave_force(
                sc.sea.max_force_nd,
                wrv,
                sc.sea.wavelength_nd,
                self.phase_rad,
            );
            // Point 12: WEF is a frequency; the phase is its integral over
            // time, per second (the thesis's time scale, point 14).
            self.phase_rad = (self.phase_rad + wef * self.dt_s).rem_euclid(2.0 * PI);
            out.sea_x_nd = w * psi_rs.cos(); // Eq. 20d
            out.sea_y_nd = w * psi_rs.sin(); // Eq. 20e
            out.sea_n_nd = w * (2.0 * psi_rs).sin() * out.sea_x_nd; // Eq. 20f as printed
        }
        if sc.wind.speed_kn > 0.0 {
            let (x, y, n, _, _) = wind(
                sc.wind.speed_kn * FPS_PER_KN,
                sc.wind.from_deg.to_radians() + PI,
                ship.heading_rad,
                ship.surge_fps,
                ship.sway_fps,
                self.nominal_u_fps,
                self.cw,
            );
            out.wind_x_nd = x;
            out.wind_y_nd = y;
            out.wind_n_nd = n;
        }
        if sc.venturi.enabled {
            let (long, lat) = geometry::true_separation_ft(&self.scenario, ship);
            let (y, n) = venturi(long, lat);
            out.venturi_y_nd = y;
            out.venturi_n_nd = n;
        }
        unrep_msgs::finite_or_fail(Self::NAME, time, "output", out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinc_is_matlabs() {
        assert_eq!(sinc(0.0), 1.0);
        assert!(sinc(1.0).abs() < 1e-15);
        assert!((sinc(0.5) - 2.0 / PI).abs() < 1e-15);
    }

    #[test]
    fn venturi_q_is_linear_between_100_and_200_ft_and_clamped() {
        assert_eq!(venturi_q(50.0), 1.0);
        assert_eq!(venturi_q(100.0), 1.0);
        assert_eq!(venturi_q(150.0), 0.75);
        assert_eq!(venturi_q(200.0), 0.5);
        assert_eq!(venturi_q(400.0), 0.5);
        assert_eq!(venturi_q(-150.0), 0.75);
    }

    #[test]
    fn venturi_pulls_toward_the_supply_ship_alongside() {
        // Abeam (LS = 0) at 130 ft: Y' = 0.451e-5 * 1 * Q(130) = 0.451e-5 * 0.85.
        let (y, n) = venturi(0.0, 130.0);
        assert!((y + 0.451e-5 * 0.85).abs() < 1e-18);
        assert_eq!(n, -y);
        let (y, _) = venturi(0.0, -130.0);
        assert!(y > 0.0);
    }

    #[test]
    fn pure_head_wind_has_no_side_force_and_as_printed_no_surge_force() {
        // Ship heading 000 at 14 kn, wind 5 kn from 000 (blowing toward 180).
        let u = 14.0 * FPS_PER_KN;
        let (x, y, n, vrw, psi) = wind(5.0 * FPS_PER_KN, PI, 0.0, u, 0.0, u, [1.0, 1.0, 1.0]);
        assert!((vrw - 19.0 * FPS_PER_KN).abs() < 1e-9);
        assert!((psi.abs() - PI).abs() < 1e-12);
        assert!(y.abs() < 1e-12 && n.abs() < 1e-12);
        // sin(9/7 (|pi| - pi)) = 0: Eq. 23a gives no surge force dead ahead.
        assert!(x.abs() < 1e-12);
    }

    #[test]
    fn beam_wind_pushes_to_leeward() {
        // Wind from the port beam (from 270, blowing toward 090) on a ship heading 000 at rest.
        let (_, y, _, vrw, psi) = wind(10.0, PI / 2.0, 0.0, 0.0, 0.0, 10.0, [1.0, 2.0, 1.0]);
        assert!((vrw - 10.0).abs() < 1e-12);
        assert!((psi - PI / 2.0).abs() < 1e-12);
        assert!((y - 2.0).abs() < 1e-12);
    }

    #[test]
    fn encounter_frequency_and_wave_force_follow_eq_20() {
        // Head seas at 5 kn, ship at 14 kn, WL = 0.1: 2 pi (u + WS)/(U WL).
        let u = 14.0 * FPS_PER_KN;
        let w = encounter_frequency_nd(u, 5.0 * FPS_PER_KN, 0.0, u, 0.1);
        assert!((w - 2.0 * PI * 19.0 / 14.0 / 0.1).abs() < 1e-9);
        // Quarter period: sin = 1, sin(2x) = 0.
        let f = wave_force(0.01, 0.0, 0.1, PI / 2.0);
        assert!((f - 0.01).abs() < 1e-15);
        // At 45 deg the harmonic is at its peak: pi WF^2/WL.
        let f = wave_force(0.01, 0.0, 0.1, PI / 4.0);
        assert!((f - (0.01 * (PI / 4.0).sin() + PI * 1e-4 / 0.1)).abs() < 1e-15);
    }
}
