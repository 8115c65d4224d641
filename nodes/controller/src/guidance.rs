//! Pieces every controller of the `corrected` profile shares
//! (docs/controllers.md): the wave filter in front of the helm, and the
//! lane approach.

use unrep_msgs::config::Approach;
use unrep_msgs::Measurement;

/// A wave filter: the heading and the yaw rate the helm steers on pass two
/// cascaded first-order low-pass stages of time constant tau, so that the
/// rudder does not chase the wave-frequency yaw (periods 5-12 s) that no
/// rudder can take out, while the heading loop (about 0.1 rad/s) keeps most
/// of its phase. tau = 0: no filter (thesis-1996).
///
/// x_{k+1} = x_k + (dt/tau) (u_k - x_k), twice; the first sample initialises
/// both stages. The heading is filtered unwrapped, continuous through north.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WaveFilter {
    enabled: bool,
    gain: f64,
    heading: [f64; 2],
    rate: [f64; 2],
    last_raw_rad: f64,
    unwrapped_rad: f64,
    started: bool,
}

impl WaveFilter {
    pub fn new(tau_s: f64, dt_s: f64) -> WaveFilter {
        WaveFilter {
            enabled: tau_s > 0.0,
            gain: if tau_s > 0.0 {
                (dt_s / tau_s).min(1.0)
            } else {
                1.0
            },
            heading: [0.0; 2],
            rate: [0.0; 2],
            last_raw_rad: 0.0,
            unwrapped_rad: 0.0,
            started: false,
        }
    }

    /// Takes a gyro heading and yaw rate; returns the filtered pair.
    pub fn update(&mut self, heading_rad: f64, yaw_rate_rad_s: f64) -> (f64, f64) {
        if !self.enabled {
            return (heading_rad, yaw_rate_rad_s);
        }
        if !self.started {
            self.started = true;
            self.last_raw_rad = heading_rad;
            self.unwrapped_rad = heading_rad;
            self.heading = [heading_rad; 2];
            self.rate = [yaw_rate_rad_s; 2];
            return (heading_rad, yaw_rate_rad_s);
        }
        self.unwrapped_rad += crate::wrap_pi(heading_rad - self.last_raw_rad);
        self.last_raw_rad = heading_rad;
        let g = self.gain;
        self.heading[0] += g * (self.unwrapped_rad - self.heading[0]);
        self.heading[1] += g * (self.heading[0] - self.heading[1]);
        self.rate[0] += g * (yaw_rate_rad_s - self.rate[0]);
        self.rate[1] += g * (self.rate[0] - self.rate[1]);
        (self.heading[1], self.rate[1])
    }
}

/// A notch filter (a biquad, Tustin with the centre pre-warped):
/// H(s) = (s^2 + 2 z1 w0 s + w0^2) / (s^2 + 2 z2 w0 s + w0^2), unity at DC,
/// z1/z2 at w0. Its centre may move from step to step.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Notch {
    x: [f64; 2],
    y: [f64; 2],
    started: bool,
}

/// Depth and width of the wave notch: 0.2 at the centre, half power about
/// +-30 % around it.
pub const NOTCH_ZETA: (f64, f64) = (0.06, 0.3);

impl Notch {
    /// Restarts the filter at a steady input `x`.
    pub fn reset(&mut self, x: f64) {
        self.x = [x; 2];
        self.y = [x; 2];
        self.started = true;
    }

    /// The biquad's numerator and denominator (b0, b1, b2), (a0, a1, a2)
    /// for centre `w0` sampled every `dt_s`.
    pub fn coefficients(w0: f64, dt_s: f64) -> ([f64; 3], [f64; 3]) {
        let (z1, z2) = NOTCH_ZETA;
        let k = w0 / (0.5 * w0 * dt_s).tan();
        let (k2, w2) = (k * k, w0 * w0);
        let side = |z: f64| {
            [
                k2 + 2.0 * z * w0 * k + w2,
                2.0 * (w2 - k2),
                k2 - 2.0 * z * w0 * k + w2,
            ]
        };
        (side(z1), side(z2))
    }

    pub fn update(&mut self, x: f64, w0: f64, dt_s: f64) -> f64 {
        if !self.started {
            self.reset(x);
        }
        let ([b0, b1, b2], [a0, a1, a2]) = Notch::coefficients(w0, dt_s);
        let y = (b0 * x + b1 * self.x[0] + b2 * self.x[1] - a1 * self.y[0] - a2 * self.y[1]) / a0;
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// The seaway an autopilot's weather setting knows: its peak frequency
/// [rad/s] and the direction its waves travel toward [rad].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Weather {
    pub peak_rad_s: f64,
    pub toward_rad: f64,
}

/// The notch sits on the waves' peak encounter frequency only while that is
/// above the heading loop's bandwidth (about 0.2 rad/s): it comes in at
/// this frequency and goes out 0.05 rad/s below it, so that it does not
/// flicker on and off [rad/s].
pub const MIN_NOTCH_RAD_S: f64 = 0.3;

/// The highest centre the notch takes, for a helm sampled every `dt_s`:
/// half the Nyquist frequency, pi/(2 dt) (31 rad/s at 20 Hz). The Tustin
/// notch's pre-warp tan(w0 dt/2) runs off to infinity at Nyquist and turns
/// negative past it (an unstable filter), and waves met that often (the
/// ripples of a wind under 3 kn, met at 14 kn) neither move the ship nor
/// can be told apart in its heading. The notch goes out above this and
/// comes back in 10 % below it [rad/s].
pub fn max_notch_rad_s(dt_s: f64) -> f64 {
    0.5 * std::f64::consts::PI / dt_s
}

impl Weather {
    pub fn from_scenario(s: &unrep_msgs::ResolvedScenario) -> Option<Weather> {
        s.scenario.sea_state().map(|sea| Weather {
            peak_rad_s: 2.0 * std::f64::consts::PI / sea.peak_period_s,
            toward_rad: sea.from_deg.to_radians() + std::f64::consts::PI,
        })
    }

    /// The peak encounter frequency for own speed `u_fps` on `heading_rad`
    /// (deep water): |w - w^2 u cos(beta)/g|, beta the waves' direction of
    /// travel off the bow.
    pub fn encounter_rad_s(&self, u_fps: f64, heading_rad: f64) -> f64 {
        let w = self.peak_rad_s;
        (w - w * w * u_fps * (self.toward_rad - heading_rad).cos() / unrep_msgs::config::G0_FPS2)
            .abs()
    }
}

/// The helm of every controller: a wave filter, then rudder =
/// -(K_psi e + K_i int e) + K_r r on the filtered heading error e and yaw
/// rate r, within the limit, the integral held when the rudder is at its
/// limit (anti-windup). In the corrected profile the gains are scheduled on
/// speed ([`crate::schedule`]); thesis-1996 has no filter, no integral, no
/// schedule (its helm is the thesis's: K_psi = 1, K_r = 0).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Helm {
    /// Rudder per unit heading error [deg/deg].
    pub heading_gain: f64,
    /// Integral gain [deg of rudder per deg of heading error and second].
    pub integral_per_s: f64,
    /// Rudder per unit yaw rate [deg per deg/s].
    pub yaw_damping_s: f64,
    /// The hull's nominal speed [ft/s], for the schedule; 0: no schedule.
    pub nominal_fps: f64,
    filter: WaveFilter,
    /// The corrected profile's wave notch on heading and yaw rate, tuned
    /// to the seaway's peak encounter frequency (the weather setting).
    weather: Option<Weather>,
    notch: [Notch; 2],
    notching: bool,
    integral_deg: f64,
    dt_s: f64,
}

impl Helm {
    pub fn new(
        heading_gain: f64,
        integral_per_s: f64,
        yaw_damping_s: f64,
        nominal_fps: f64,
        wave_filter_s: f64,
        dt_s: f64,
    ) -> Helm {
        Helm {
            heading_gain,
            integral_per_s,
            yaw_damping_s,
            nominal_fps,
            filter: WaveFilter::new(wave_filter_s, dt_s),
            weather: None,
            notch: [Notch::default(); 2],
            notching: false,
            integral_deg: 0.0,
            dt_s,
        }
    }

    /// With a notch on the waves of `weather` (None: no notch).
    pub fn with_weather(mut self, weather: Option<Weather>) -> Helm {
        self.weather = weather;
        self
    }

    /// The speed factor U/u of the schedule (1 without one).
    pub fn factor(&self, surge_fps: f64) -> f64 {
        if self.nominal_fps > 0.0 {
            crate::schedule(self.nominal_fps, surge_fps)
        } else {
            1.0
        }
    }

    /// The rudder order for `heading_cmd_rad` [deg], within +-`limit_deg`.
    pub fn rudder_deg(&mut self, heading_cmd_rad: f64, m: &Measurement, limit_deg: f64) -> f64 {
        let (mut heading, mut yaw_rate) = self.filter.update(m.heading_rad, m.yaw_rate_rad_s);
        if let Some(w) = self.weather {
            let we = w.encounter_rad_s(m.surge_fps, m.heading_rad);
            let top = max_notch_rad_s(self.dt_s);
            let (on, off) = if self.notching {
                (MIN_NOTCH_RAD_S - 0.05, top)
            } else {
                (MIN_NOTCH_RAD_S, 0.9 * top)
            };
            if we >= on && we <= off {
                if !self.notching {
                    self.notch[0].reset(heading);
                    self.notch[1].reset(yaw_rate);
                    self.notching = true;
                }
                heading = self.notch[0].update(heading, we, self.dt_s);
                yaw_rate = self.notch[1].update(yaw_rate, we, self.dt_s);
            } else {
                self.notching = false;
            }
        }
        let f = self.factor(m.surge_fps);
        let f2 = f * f;
        let err_deg = crate::wrap_pi(heading_cmd_rad - heading).to_degrees();
        let free = -(self.heading_gain * f2 * err_deg + self.integral_deg)
            + self.yaw_damping_s * f * yaw_rate.to_degrees();
        if self.integral_per_s > 0.0 {
            // Integrate only while the order is inside the limit, or when
            // the integral would bring it back (no wind-up at the stops).
            let step = self.integral_per_s * f2 * err_deg * self.dt_s;
            if free.abs() < limit_deg || (free > 0.0) == (step > 0.0) {
                self.integral_deg = (self.integral_deg + step).clamp(-limit_deg, limit_deg);
            }
        }
        free.clamp(-limit_deg, limit_deg)
    }
}

/// The opened lane (corrected): the lateral separation aimed at is the
/// station's plus `open_ft` on the station's side while more than
/// `band_ft + close_in_ft` is still to go ahead, taken in linearly over the
/// next `close_in_ft`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Opening {
    /// Signed opening (toward the station's side) [ft].
    pub open_ft: f64,
    pub close_in_ft: f64,
    pub band_ft: f64,
}

impl Opening {
    pub fn new(s: &unrep_msgs::ResolvedScenario) -> Opening {
        let co = &s.scenario.conning_officer;
        let side = if s.scenario.station.sep_lat_ft < 0.0 {
            -1.0
        } else {
            1.0
        };
        let open = co.lane_open_ft.unwrap_or(match s.profile() {
            unrep_msgs::Profile::Thesis1996 => 0.0,
            unrep_msgs::Profile::Corrected => 0.0,
        });
        Opening {
            open_ft: side * open,
            close_in_ft: co.close_in_ft,
            band_ft: co.fine_long_band_ft,
        }
    }

    /// The lateral separation aimed at with `ahead_ft` still to go [ft].
    pub fn target_lat_ft(&self, station_lat_ft: f64, ahead_ft: f64) -> f64 {
        if self.open_ft == 0.0 {
            return station_lat_ft;
        }
        let w = ((ahead_ft - self.band_ft) / self.close_in_ft).clamp(0.0, 1.0);
        station_lat_ft + self.open_ft * w
    }
}

/// How a controller approaches the station: the law of
/// [`approach_offset_rad`] with its lane look-ahead and offset limit,
/// resolved against the profile (corrected: lane; thesis-1996: pursuit).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ApproachLaw {
    pub approach: Approach,
    pub lookahead_ft: f64,
    pub max_offset_rad: f64,
}

impl ApproachLaw {
    pub fn resolve(s: &unrep_msgs::ResolvedScenario) -> ApproachLaw {
        let co = &s.scenario.conning_officer;
        let corrected = s.profile() == unrep_msgs::Profile::Corrected;
        ApproachLaw {
            approach: co.approach.unwrap_or(if corrected {
                Approach::Lane
            } else {
                Approach::Pursuit
            }),
            lookahead_ft: co.lane_lookahead_ft,
            max_offset_rad: co.max_approach_offset_deg.to_radians(),
        }
    }

    /// The approach's heading order [rad]: base course plus the offset
    /// toward the station or lane, less, on a lane approach, the allowance
    /// for the set the lateral tracker has learnt (`drift_fps`: a current
    /// across the track, a steady side force). Past the gate (`gated`) the
    /// lane is held with the guide taken as still. `d_ft`: (dx, dy) to the aim point.
    pub fn heading_order_rad(
        &self,
        base_course_rad: f64,
        gated: bool,
        (dx_ft, dy_ft): (f64, f64),
        m: &Measurement,
        guide_fps: f64,
        drift_fps: f64,
    ) -> f64 {
        let offset = approach_offset_rad(
            if gated { Approach::Lane } else { self.approach },
            dx_ft,
            dy_ft,
            self.lookahead_ft,
            m.surge_fps,
            if gated { 0.0 } else { guide_fps },
            self.max_offset_rad,
        );
        let allowance = if self.approach == Approach::Lane {
            (drift_fps / m.surge_fps.max(1.0)).clamp(-0.5, 0.5).asin()
        } else {
            0.0
        };
        base_course_rad + offset - allowance
    }
}

/// The approach heading, relative to base course [rad].
///
/// - `Pursuit`: straight at the moving station, atan2(dy, dx) (Ch. III A).
/// - `Lane`: line-of-sight guidance onto the station's lane in the supply
///   ship's frame. The relative track wanted makes the angle
///   chi = atan2(dy, lookahead) with the lane, so that the lateral error
///   decays as exp(-closed/lookahead) with the distance closed on the supply
///   ship; the heading that gives that relative track at own speed u with
///   the guide at U_g solves u sin(th) = tan(chi) (u cos(th) - U_g):
///   th = chi - asin((U_g/u) sin(chi)).
///
/// `dx`, `dy`: distance still to go ahead and to starboard [ft].
pub fn approach_offset_rad(
    approach: Approach,
    dx_ft: f64,
    dy_ft: f64,
    lookahead_ft: f64,
    own_fps: f64,
    guide_fps: f64,
    max_offset_rad: f64,
) -> f64 {
    match approach {
        Approach::Pursuit => dy_ft.atan2(dx_ft),
        Approach::Lane => {
            let chi = dy_ft.atan2(lookahead_ft);
            let r = (guide_fps / own_fps.max(1.0) * chi.sin()).clamp(-1.0, 1.0);
            (chi - r.asin()).clamp(-max_offset_rad, max_offset_rad)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_notch_takes_out_its_centre_and_passes_dc_and_slow_signals() {
        // Steady-state amplitude ratio of H(jw) = (w0^2 - w^2 + 2j z1 w0 w)/(w0^2 - w^2 + 2j z2 w0 w):
        // at w0 it is z1/z2; at w0/4, in units of w0^2, |0.9375 + 0.5 z1 j|/|0.9375 + 0.5 z2 j|.
        let (w0, dt) = (0.65, 0.05);
        let (z1, z2) = NOTCH_ZETA;
        for (w, want) in [
            (w0, z1 / z2),
            (w0 / 4.0, {
                let a: f64 = 0.9375;
                (a * a + (0.5 * z1).powi(2)).sqrt() / (a * a + (0.5 * z2).powi(2)).sqrt()
            }),
        ] {
            let mut n = Notch::default();
            let mut peak: f64 = 0.0;
            for k in 0..40_000 {
                let t = k as f64 * dt;
                let y = n.update((w * t).sin(), w0, dt);
                if t > 1000.0 {
                    peak = peak.max(y.abs());
                }
            }
            assert!((peak - want).abs() < 0.01, "at {w}: {peak} vs {want}");
        }
        let mut n = Notch::default();
        for _ in 0..100 {
            n.update(3.0, w0, dt);
        }
        assert!((n.update(3.0, w0, dt) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn the_notch_is_out_where_its_sampled_form_would_be_unstable() {
        let dt = 0.05;
        // The pole radius of the Tustin biquad is sqrt(a2/a0): inside the
        // unit circle below Nyquist (pi/dt = 62.8 rad/s), outside past it,
        // where tan(w0 dt/2) < 0 (at 70 rad/s, tan(1.75) = -5.52).
        let radius = |w0: f64| {
            let (_, [a0, _, a2]) = Notch::coefficients(w0, dt);
            (a2 / a0).sqrt()
        };
        assert!(radius(max_notch_rad_s(dt)) < 1.0);
        assert!(radius(70.0) > 1.0);
        assert!((max_notch_rad_s(dt) - std::f64::consts::PI * 10.0).abs() < 1e-12);
        // A helm in a seaway met past the limit (waves 30 rad/s, head on at
        // 23.6 ft/s: 30 + 900 x 23.6/32.174 = 690 rad/s) orders the same
        // rudder as one without a weather setting; met at 0.65 rad/s it
        // does not.
        let helm = || Helm::new(5.0, 0.1, 60.0, 23.6, 2.5, dt);
        let ripples = Weather {
            peak_rad_s: 30.0,
            toward_rad: std::f64::consts::PI,
        };
        let swell = Weather {
            peak_rad_s: 0.5,
            toward_rad: std::f64::consts::PI,
        };
        let (mut plain, mut high, mut low) = (
            helm(),
            helm().with_weather(Some(ripples)),
            helm().with_weather(Some(swell)),
        );
        let mut differs = false;
        for k in 0..400 {
            let t = k as f64 * dt;
            let m = Measurement {
                heading_rad: 0.02 * (0.65 * t).sin(),
                yaw_rate_rad_s: 0.013 * (0.65 * t).cos(),
                surge_fps: 23.6,
                ..Default::default()
            };
            let want = plain.rudder_deg(0.0, &m, 15.0);
            assert_eq!(high.rudder_deg(0.0, &m, 15.0), want, "step {k}");
            differs |= (low.rudder_deg(0.0, &m, 15.0) - want).abs() > 1e-3;
        }
        assert!(differs, "the notch at 0.65 rad/s changes the order");
    }

    #[test]
    fn encounter_frequency_is_higher_in_head_seas_than_in_following_seas() {
        // 0.67 rad/s waves, 23.6 ft/s: w^2 u/g = 0.3292.
        let w = Weather {
            peak_rad_s: 0.67,
            toward_rad: std::f64::consts::PI,
        };
        let k = 0.67 * 0.67 * 23.6 / unrep_msgs::config::G0_FPS2;
        assert!((w.encounter_rad_s(23.6, 0.0) - (0.67 + k)).abs() < 1e-12);
        assert!((w.encounter_rad_s(23.6, std::f64::consts::PI) - (0.67 - k)).abs() < 1e-12);
    }

    #[test]
    fn the_filter_passes_steady_values_and_damps_wave_frequencies() {
        // Two first-order stages of tau = 2.5 s: the amplitude ratio at w is
        // 1/(1 + (w tau)^2); at 0.67 rad/s (a 9.4 s sea) 0.26.
        let dt = 0.05;
        let mut f = WaveFilter::new(2.5, dt);
        let w: f64 = 0.67;
        let mut peak: f64 = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let (_, r) = f.update(0.3, 0.01 * (w * t).sin());
            if t > 100.0 {
                peak = peak.max(r.abs());
            }
        }
        let expect = 0.01 / (1.0 + (w * 2.5f64).powi(2));
        assert!((peak - expect).abs() < 0.03 * expect, "{peak} vs {expect}");
        // A steady heading passes unchanged, through north too.
        let mut f = WaveFilter::new(2.5, dt);
        for k in 0..2000 {
            let h = if k % 2 == 0 {
                0.001
            } else {
                -0.001 + 2.0 * std::f64::consts::PI
            };
            f.update(h, 0.0);
        }
        let (h, _) = f.update(0.0, 0.0);
        assert!(h.abs() < 0.002, "{h}");
    }

    #[test]
    fn lane_guidance_heads_for_the_lane_and_leaves_it_alone_on_it() {
        let kn = 1.689;
        // On the lane: no offset.
        assert_eq!(
            approach_offset_rad(
                Approach::Lane,
                3000.0,
                0.0,
                400.0,
                20.0 * kn,
                14.0 * kn,
                0.5
            ),
            0.0
        );
        // 130 ft to go to starboard at 20 kn behind a 14 kn guide: chi = atan(130/400);
        // the relative track is then at chi: u sin th / (u cos th - U) = tan chi.
        let th = approach_offset_rad(
            Approach::Lane,
            3000.0,
            130.0,
            400.0,
            20.0 * kn,
            14.0 * kn,
            0.5,
        );
        let chi = (130.0f64 / 400.0).atan();
        let rel = (20.0 * th.sin()).atan2(20.0 * th.cos() - 14.0);
        assert!((rel - chi).abs() < 1e-12 && th > 0.0, "{th} {rel} {chi}");
        // Pursuit is the thesis's Psi(t).
        assert_eq!(
            approach_offset_rad(Approach::Pursuit, 3000.0, 130.0, 400.0, 1.0, 1.0, 0.5),
            130.0f64.atan2(3000.0)
        );
    }
}
