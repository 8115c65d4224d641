//! Irregular long-crested waves of the `corrected` profile (docs/model.md,
//! "Waves"): a standard spectrum split into regular components with seeded
//! phases, first-order (wave-frequency) loads by strip theory in the
//! long-wave approximation, and the mean drift load by the short-wave
//! asymptote scaled with each section's reflection.
//!
//! - Spectrum (Pierson-Moskowitz in H_s and peak frequency w_p; JONSWAP with
//!   the normalisation of DNV-RP-C205 Sec. 3.5.5):
//!   `S(w) = 5/16 H_s^2 w_p^4 w^-5 exp(-5/4 (w_p/w)^4) [A_g gamma^r]`,
//!   `r = exp(-(w - w_p)^2 / (2 s^2 w_p^2))`, s = 0.07 below w_p and 0.09 above,
//!   `A_g = 1 - 0.287 ln(gamma)`.
//! - The fully developed sea of a wind V (Pierson & Moskowitz 1964, J.
//!   Geophys. Res. 69:5181; Fossen 2021 Sec. 10.2.1): `H_s = 0.2092 V^2/g`,
//!   `w_p = 0.8772 g/V`.
//! - Deep water, `k = w^2/g`. Component j has amplitude a_j = sqrt(2 S dw),
//!   a frequency drawn in its band and a phase drawn in [0, 2 pi), both
//!   from the scenario seed: the elevation is
//!   `zeta = sum a_j cos(k_j (X cos chi + Y sin chi) - w_j t + eps_j)`,
//!   chi the direction the waves travel, (X, Y) earth-fixed.
//! - First order, per unit length at a section of area S, beam b, draft d
//!   and sway added mass a22 (Froude-Krylov force of the incident wave on a
//!   wall-sided section, plus diffraction by G. I. Taylor's long-wave
//!   approximation; Newman 1977, Marine Hydrodynamics, Sec. 4.13 and 6.18):
//!   `f_y = (rho S + a22) w^2 a sin(beta) E(kd) sinc(k b sin(beta)/2) sin(theta)`,
//!   `f_x = rho S w^2 a cos(beta) E(kd) sin(theta)`, `E(x) = (1 - e^-x)/x`,
//!   beta the waves' direction of travel relative to the bow (clockwise),
//!   theta the phase at the section. Yaw: x f_y. Along the hull the
//!   sectional factors are linear between stations and the phase varies as
//!   exp(i k x cos beta): each interval is integrated exactly (Filon), so a
//!   wave shorter than the station spacing still cancels over the hull as
//!   it should, instead of aliasing into a spurious net load.
//! - Mean drift: the asymptote for short waves on a wall-sided hull
//!   (Faltinsen 1990, Sea Loads on Ships and Offshore Structures, Sec. 5.3):
//!   each waterline element facing the waves takes `rho g a^2/2 sin^2(alpha)`
//!   per unit length, alpha between the element and the wave direction,
//!   scaled by the reflection R^2 of a thin vertical barrier of the local
//!   draft (Ursell 1947, Proc. Camb. Phil. Soc. 43:374):
//!   `R = pi I1(kd) / sqrt(pi^2 I1(kd)^2 + K1(kd)^2)`, which goes to 1 in
//!   short waves and to 0 in long ones.

use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use unrep_msgs::config::{SeaState, Spectrum, Waves};
use unrep_plant::hullform::HullForm;

/// Standard gravity [ft/s^2].
pub const G_FPS2: f64 = unrep_msgs::config::G0_FPS2;
/// Components span this band around the peak frequency (98.5 % of a
/// Pierson-Moskowitz spectrum's energy) [w/w_p].
pub const BAND: (f64, f64) = (0.6, 3.0);

pub use unrep_msgs::config::fully_developed_sea as fully_developed;

/// Spectral density S(w) [ft^2 s].
pub fn spectrum(kind: Spectrum, gamma: f64, hs_ft: f64, wp: f64, w: f64) -> f64 {
    if w <= 0.0 {
        return 0.0;
    }
    let pm =
        5.0 / 16.0 * hs_ft * hs_ft * wp.powi(4) * w.powi(-5) * (-1.25 * (wp / w).powi(4)).exp();
    match kind {
        Spectrum::PiersonMoskowitz => pm,
        Spectrum::Jonswap => {
            let s = if w <= wp { 0.07 } else { 0.09 };
            let r = (-(w - wp).powi(2) / (2.0 * s * s * wp * wp)).exp();
            pm * (1.0 - 0.287 * gamma.ln()) * gamma.powf(r)
        }
    }
}

/// Ursell's reflection coefficient of a fixed thin vertical barrier
/// reaching `kd` below the surface in deep water.
///
/// Past kd = 300 it is 1 to machine precision (K1/I1 ~ pi e^-2kd), and
/// I1(kd)^2 would overflow a little further on (kd ~ 355, giving 0; I1
/// itself near 713, giving NaN): the ripples of a wind under 2 kn reach
/// there.
pub fn barrier_reflection(kd: f64) -> f64 {
    if kd <= 0.0 {
        return 0.0;
    }
    if kd > 300.0 {
        return 1.0;
    }
    let i1 = puruspe::In(1, kd);
    let k1 = puruspe::Kn(1, kd);
    PI * i1 / (PI * PI * i1 * i1 + k1 * k1).sqrt()
}

/// E(x) = (1 - e^-x)/x, the depth average of e^-kz over a draft.
fn depth_mean(x: f64) -> f64 {
    if x < 1e-8 {
        1.0 - 0.5 * x
    } else {
        -(-x).exp_m1() / x
    }
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        x.sin() / x
    }
}

/// The integrals of u^n e^{i kappa u} over [0, h], n = 0, 1, 2: closed
/// form, or their power series where kappa h is small (no cancellation).
fn filon(kappa: f64, h: f64) -> [Complex64; 3] {
    let kh = kappa * h;
    if kh.abs() < 0.5 {
        let mut out = [Complex64::new(0.0, 0.0); 3];
        // sum_m (i kappa)^m h^(n+m+1) / (m! (n+m+1))
        let mut term = Complex64::new(1.0, 0.0); // (i kappa h)^m / m!
        for m in 0..14 {
            for (n, o) in out.iter_mut().enumerate() {
                *o += term * (h.powi(n as i32 + 1) / (n + m + 1) as f64);
            }
            term *= Complex64::new(0.0, kh) / (m + 1) as f64;
        }
        out
    } else {
        let z = Complex64::new(0.0, kappa);
        let e = Complex64::from_polar(1.0, kh);
        let (z2, z3) = (z * z, z * z * z);
        [
            (e - 1.0) / z,
            e * (h / z - 1.0 / z2) + 1.0 / z2,
            e * (h * h / z - 2.0 * h / z2 + 2.0 / z3) - 2.0 / z3,
        ]
    }
}

/// One regular component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    /// Frequency [rad/s].
    pub w: f64,
    /// Wave number [1/ft].
    pub k: f64,
    /// Amplitude [ft].
    pub a_ft: f64,
    /// Phase [rad].
    pub eps: f64,
}

/// A station's constants for the first-order loads.
#[derive(Debug, Clone, Copy)]
struct Strip {
    x_ft: f64,
    /// rho S [slug/ft].
    mass_fk: f64,
    /// rho S + a22 [slug/ft].
    mass_y: f64,
    beam_ft: f64,
    draft_ft: f64,
}

/// Heading-dependent factors of the first-order loads: per component, the
/// hull integrals of the sectional sway, yaw and surge factors against
/// exp(i k x cos beta), kept while the waves' direction relative to the bow
/// moves less than [`BETA_TOLERANCE_RAD`]. The loads of component j at
/// phase Phi_j (the phase at midships) are then w^2 a Im(e^{i Phi_j} I).
#[derive(Debug, Clone, Default)]
struct Table {
    beta_rad: f64,
    /// [j]: (sway, yaw, surge) integrals.
    rows: Vec<[Complex64; 3]>,
}

/// The waves' direction relative to the bow may move this much before the
/// heading-dependent factors are worked out again [rad]: the phase error at
/// the ends of the hull is at most k L/2 times it, 0.03 rad for the
/// shortest component of a 25 kn sea on a 409 ft ship.
pub const BETA_TOLERANCE_RAD: f64 = 1e-3;

/// A waterline element for the drift load.
#[derive(Debug, Clone, Copy)]
struct Element {
    /// Midpoint [ft].
    x: f64,
    y: f64,
    /// Outward normal.
    nx: f64,
    ny: f64,
    /// sum_j rho g a_j^2/2 R^2(k_j d) times the element's length [lbf per unit sin^2].
    c: f64,
}

/// The seaway and the ship's response to it.
#[derive(Debug, Clone)]
pub struct Seaway {
    pub components: Vec<Component>,
    /// Direction the waves travel toward [rad, clockwise from north].
    pub toward_rad: f64,
    pub hs_ft: f64,
    pub tp_s: f64,
    /// Every station, stern to bow.
    strips: Vec<Strip>,
    /// [j][i]: the depth factor E(k_j d_i).
    depth: Vec<Vec<f64>>,
    elements: Vec<Element>,
    table: Option<Table>,
}

/// Loads of the seaway on the ship [lbf, lbf, lbf ft].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Loads {
    pub x_lbf: f64,
    pub y_lbf: f64,
    pub n_lbf_ft: f64,
}

impl Seaway {
    /// The seaway `sea` with the spectrum and components of `waves`.
    /// `a22_slug_ft[i]` is the sway added mass per unit length of the hull's
    /// i-th section (stern to bow, as `hull`); `rho` the water density
    /// [slug/ft^3]. Frequencies and phases are drawn from `rng`.
    pub fn new(
        sea: &SeaState,
        waves: &Waves,
        hull: &HullForm,
        a22_slug_ft: &[f64],
        rho: f64,
        rng: &mut ChaCha8Rng,
    ) -> Seaway {
        let (hs_ft, tp_s) = (sea.significant_height_ft, sea.peak_period_s);
        let wp = 2.0 * PI / tp_s;
        let n = waves.components.max(1) as usize;
        let (w0, w1) = (BAND.0 * wp, BAND.1 * wp);
        let dw = (w1 - w0) / n as f64;
        let components = (0..n)
            .map(|j| {
                let lo = w0 + j as f64 * dw;
                // Band energy by Simpson's rule on 8 panels; the frequency is
                // drawn inside the band so the record does not repeat.
                let h = dw / 8.0;
                let e: f64 = (0..=8)
                    .map(|m| {
                        let c = if m == 0 || m == 8 {
                            1.0
                        } else if m % 2 == 1 {
                            4.0
                        } else {
                            2.0
                        };
                        c * spectrum(waves.spectrum, waves.gamma, hs_ft, wp, lo + m as f64 * h)
                    })
                    .sum::<f64>()
                    * h
                    / 3.0;
                let w = lo + dw * rng.gen::<f64>();
                let eps = 2.0 * PI * rng.gen::<f64>();
                Component {
                    w,
                    k: w * w / G_FPS2,
                    a_ft: (2.0 * e).sqrt(),
                    eps,
                }
            })
            .collect::<Vec<_>>();
        let toward_rad = sea.from_deg.to_radians() + PI;
        let mut s = Seaway::from_components(components, toward_rad, hull, a22_slug_ft, rho);
        s.hs_ft = hs_ft;
        s.tp_s = tp_s;
        s
    }

    /// The seaway of given components travelling toward `toward_rad`.
    pub fn from_components(
        components: Vec<Component>,
        toward_rad: f64,
        hull: &HullForm,
        a22_slug_ft: &[f64],
        rho: f64,
    ) -> Seaway {
        let s = &hull.sections;
        let strips: Vec<Strip> = (0..s.len())
            .map(|i| Strip {
                x_ft: s[i].x_ft,
                mass_fk: rho * s[i].area_ft2,
                mass_y: rho * s[i].area_ft2 + a22_slug_ft[i],
                beam_ft: s[i].beam_ft,
                draft_ft: s[i].draft_ft,
            })
            .collect();
        let depth = components
            .iter()
            .map(|c| {
                strips
                    .iter()
                    .map(|s| depth_mean(c.k * s.draft_ft))
                    .collect()
            })
            .collect();
        // The outline runs along the starboard side stern to bow, then the
        // port side bow to stern: clockwise with y (starboard) drawn up, so
        // the tangent turned +90 deg is the outward normal.
        let pts = hull.waterline();
        let elements = (0..pts.len())
            .filter_map(|i| {
                let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
                let (dx, dy) = (q.0 - p.0, q.1 - p.1);
                let len = dx.hypot(dy);
                if len == 0.0 {
                    return None;
                }
                let (x, y) = (0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1));
                let d = hull.draft_at(x);
                let c = components
                    .iter()
                    .map(|cmp| {
                        let r = barrier_reflection(cmp.k * d);
                        0.5 * rho * G_FPS2 * cmp.a_ft * cmp.a_ft * r * r
                    })
                    .sum::<f64>()
                    * len;
                Some(Element {
                    x,
                    y,
                    nx: -dy / len,
                    ny: dx / len,
                    c,
                })
            })
            .collect();
        let m0: f64 = components.iter().map(|c| 0.5 * c.a_ft * c.a_ft).sum();
        let wp = components
            .iter()
            .max_by(|a, b| a.a_ft.total_cmp(&b.a_ft))
            .map(|c| c.w)
            .unwrap_or(1.0);
        Seaway {
            components,
            toward_rad,
            hs_ft: 4.0 * m0.sqrt(),
            tp_s: 2.0 * PI / wp,
            strips,
            depth,
            elements,
            table: None,
        }
    }

    /// The heading-dependent factors for waves travelling `beta_rad` off the bow.
    fn table_for(&self, beta_rad: f64) -> Table {
        let (sb, cb) = beta_rad.sin_cos();
        let st = &self.strips;
        let rows = self
            .components
            .iter()
            .zip(&self.depth)
            .map(|(c, depth)| {
                let kappa = c.k * cb;
                let fy: Vec<f64> = st
                    .iter()
                    .zip(depth)
                    .map(|(s, e)| s.mass_y * sb * e * sinc(0.5 * c.k * sb * s.beam_ft))
                    .collect();
                let fx: Vec<f64> = st
                    .iter()
                    .zip(depth)
                    .map(|(s, e)| s.mass_fk * cb * e)
                    .collect();
                let mut acc = [Complex64::new(0.0, 0.0); 3];
                for i in 1..st.len() {
                    let (xa, h) = (st[i - 1].x_ft, st[i].x_ft - st[i - 1].x_ft);
                    if h <= 0.0 {
                        continue;
                    }
                    let [a0, a1, a2] = filon(kappa, h);
                    let ph = Complex64::from_polar(1.0, kappa * xa);
                    let (ya, sy) = (fy[i - 1], (fy[i] - fy[i - 1]) / h);
                    let (xa_f, sx) = (fx[i - 1], (fx[i] - fx[i - 1]) / h);
                    // int (f_a + s u) e^{i kappa (x_a + u)} du, and with x = x_a + u for the moment.
                    acc[0] += ph * (a0 * ya + a1 * sy);
                    acc[1] += ph * (a0 * (xa * ya) + a1 * (xa * sy + ya) + a2 * sy);
                    acc[2] += ph * (a0 * xa_f + a1 * sx);
                }
                acc
            })
            .collect();
        Table { beta_rad, rows }
    }

    /// The relative direction of the waves whose factors are in use (part
    /// of the state: a snapshot must carry it).
    pub fn table_beta_rad(&self) -> Option<f64> {
        self.table.as_ref().map(|t| t.beta_rad)
    }

    /// Puts back the factors for the relative direction a snapshot carried
    /// (rebuilt from the same inputs: the same numbers, bit for bit).
    pub fn set_table_beta_rad(&mut self, beta_rad: Option<f64>) {
        self.table = beta_rad.map(|b| self.table_for(b));
    }

    /// First-order loads at time `t_s` on the ship at (`north_ft`, `east_ft`) heading `heading_rad`.
    pub fn first_order(
        &mut self,
        t_s: f64,
        north_ft: f64,
        east_ft: f64,
        heading_rad: f64,
    ) -> Loads {
        let beta = self.toward_rad - heading_rad;
        let stale = self
            .table
            .as_ref()
            .is_none_or(|t| (t.beta_rad - beta).abs() > BETA_TOLERANCE_RAD);
        if stale {
            self.table = Some(self.table_for(beta));
        }
        let table = self.table.as_ref().expect("just built");
        let (sc, cc) = self.toward_rad.sin_cos();
        let mut out = Loads::default();
        for (c, row) in self.components.iter().zip(&table.rows) {
            let phi = c.k * (north_ft * cc + east_ft * sc) - c.w * t_s + c.eps;
            let e = Complex64::from_polar(c.w * c.w * c.a_ft, phi);
            out.y_lbf += (e * row[0]).im;
            out.n_lbf_ft += (e * row[1]).im;
            out.x_lbf += (e * row[2]).im;
        }
        out
    }

    /// Mean drift loads on the ship heading `heading_rad`.
    pub fn drift(&self, heading_rad: f64) -> Loads {
        let (sb, cb) = (self.toward_rad - heading_rad).sin_cos();
        let mut out = Loads::default();
        for e in &self.elements {
            let dot = e.nx * cb + e.ny * sb;
            if dot < 0.0 {
                let p = e.c * dot * dot;
                let (fx, fy) = (-p * e.nx, -p * e.ny);
                out.x_lbf += fx;
                out.y_lbf += fy;
                out.n_lbf_ft += e.x * fy - e.y * fx;
            }
        }
        out
    }
}

/// A fresh generator for the waves' draws (their own stream of the seed).
pub fn rng(seed: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::from_seed(unrep_msgs::rng::chacha_seed(seed));
    r.set_stream(unrep_msgs::rng::STREAM_WAVES);
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_plant::hullform::Section;

    #[test]
    fn fully_developed_sea_of_25_kn() {
        // 25 kn = 42.225 ft/s: H_s = 0.2092 V^2/g = 11.59 ft (3.53 m), T_p = 9.40 s.
        let (hs, tp) = fully_developed(25.0 * 1.689);
        assert!((hs - 0.2092 * 42.225f64.powi(2) / 32.174).abs() < 1e-12);
        assert!((hs * 0.3048 - 3.532).abs() < 0.01, "{hs}");
        assert!((tp - 9.40).abs() < 0.01, "{tp}");
    }

    #[test]
    fn spectra_integrate_to_the_significant_height() {
        // m0 = H_s^2/16 for both forms (the JONSWAP normalisation keeps it within 1-2 %).
        for (kind, tol) in [
            (Spectrum::PiersonMoskowitz, 1e-3),
            (Spectrum::Jonswap, 0.03),
        ] {
            let (hs, wp) = (10.0, 0.7);
            let n = 200_000;
            let dw = 10.0 / n as f64;
            let m0: f64 = (1..n)
                .map(|i| spectrum(kind, 3.3, hs, wp, i as f64 * dw) * dw)
                .sum();
            assert!((m0 / (hs * hs / 16.0) - 1.0).abs() < tol, "{kind:?}: {m0}");
        }
    }

    #[test]
    fn ursell_reflection_limits_and_a_tabled_value() {
        // Short waves reflect fully, long waves pass; at kd = 1, I1 = 0.565159,
        // K1 = 0.601907 (Abramowitz & Stegun Table 9.8): R = 0.9471.
        assert!(barrier_reflection(10.0) > 0.999);
        assert!(barrier_reflection(0.01) < 1e-3);
        // Either side of the asymptote's switch, and far past where I1
        // overflows: 1 (R = 1/sqrt(1 + (K1/I1)^2/pi^2), K1/I1 < 1e-250).
        for kd in [290.0, 299.9, 300.1, 400.0, 800.0, 5000.0] {
            assert!((barrier_reflection(kd) - 1.0).abs() < 1e-15, "{kd}");
        }
        let r = barrier_reflection(1.0);
        let i1: f64 = 0.565_159;
        let k1: f64 = 0.601_907;
        let expect = PI * i1 / (PI * PI * i1 * i1 + k1 * k1).sqrt();
        assert!((r - expect).abs() < 1e-5, "{r} vs {expect}");
    }

    fn barge(len: f64, beam: f64, draft: f64) -> HullForm {
        // A wall-sided box, stations every 10 ft.
        let n = (len / 10.0) as usize;
        HullForm {
            sections: (0..=n)
                .map(|i| Section {
                    x_ft: -0.5 * len + i as f64 * 10.0,
                    area_ft2: beam * draft,
                    beam_ft: beam,
                    draft_ft: draft,
                })
                .collect(),
        }
    }

    fn one_wave(w: f64, a: f64, from_deg: f64, hull: &HullForm) -> Seaway {
        Seaway::from_components(
            vec![Component {
                w,
                k: w * w / G_FPS2,
                a_ft: a,
                eps: 0.0,
            }],
            from_deg.to_radians() + PI,
            hull,
            &vec![0.0; hull.sections.len()],
            2.0,
        )
    }

    #[test]
    fn long_beam_waves_push_a_box_with_its_displaced_mass_times_the_water_acceleration() {
        // Beam seas from port (from 270 on a ship heading 000 travel toward 090, beta = 90 deg),
        // a long wave (k b << 1): Y = rho V w^2 a E(kd) sinc(kb/2) sin(theta), in phase along the hull.
        let h = barge(200.0, 20.0, 10.0);
        let (w, a) = (0.3, 2.0);
        let mut s = one_wave(w, a, 270.0, &h);
        let k = w * w / G_FPS2;
        // At t = 0 and the origin theta = 0: find the peak a quarter period later.
        let t = -0.25 * 2.0 * PI / w;
        let l = s.first_order(t, 0.0, 0.0, 0.0);
        let vol = 200.0 * 20.0 * 10.0;
        let expect = 2.0 * vol * w * w * a * depth_mean(k * 10.0) * sinc(0.5 * k * 20.0);
        assert!(
            (l.y_lbf - expect).abs() < 1e-9 * expect,
            "{} vs {expect}",
            l.y_lbf
        );
        assert!(l.n_lbf_ft.abs() < 1e-6 * expect * 100.0);
        assert!(l.x_lbf.abs() < 1e-6 * expect);
    }

    #[test]
    fn oblique_waves_cancel_over_the_hull_however_coarse_the_stations() {
        // A uniform box met by waves at 45 deg: the sway force is the sectional
        // force times int e^{i kappa x} dx = L sinc(kappa L/2) (kappa = k cos beta),
        // exactly, with stations every 10 ft or only at the two ends; a wave
        // 60 ft long is far shorter than either spacing.
        let (w, a) = (1.8, 1.0);
        let k = w * w / G_FPS2;
        let expect = |len: f64| {
            let (b, d) = (20.0, 10.0);
            let f = 2.0
                * b
                * d
                * w
                * w
                * a
                * (0.5f64).sqrt()
                * depth_mean(k * d)
                * sinc(0.5 * k * (0.5f64).sqrt() * b);
            let kappa = k * (0.5f64).sqrt();
            f * len * sinc(0.5 * kappa * len)
        };
        for hull in [barge(200.0, 20.0, 10.0), {
            let mut h = barge(200.0, 20.0, 10.0);
            h.sections = vec![h.sections[0], *h.sections.last().unwrap()];
            h
        }] {
            // Waves from 225 travel toward 045: beta = 45 deg off the bow.
            let mut s = one_wave(w, a, 225.0, &hull);
            // The peak over a period at the origin.
            let peak = (0..400)
                .map(|i| {
                    s.first_order(i as f64 * 0.01 * 2.0 * PI / w, 0.0, 0.0, 0.0)
                        .y_lbf
                        .abs()
                })
                .fold(0.0, f64::max);
            let want = expect(200.0).abs();
            assert!((peak - want).abs() < 2e-3 * want, "{peak} vs {want}");
        }
    }

    #[test]
    fn filon_integrals_match_their_series_and_a_direct_sum() {
        for (kappa, h) in [(0.001, 20.0), (0.05, 20.0), (0.5, 20.0)] {
            let got = filon(kappa, h);
            let n = 200_000;
            let du = h / n as f64;
            for (p, g) in got.iter().enumerate() {
                let direct: Complex64 = (0..n)
                    .map(|i| {
                        let u = (i as f64 + 0.5) * du;
                        Complex64::from_polar(u.powi(p as i32) * du, kappa * u)
                    })
                    .sum();
                assert!(
                    (g - direct).norm() < 1e-6 * direct.norm(),
                    "n={p} {kappa}: {g} vs {direct}"
                );
            }
        }
    }

    #[test]
    fn short_beam_waves_drift_a_box_by_half_rho_g_a_squared_per_foot() {
        // Full reflection on the weather side: F = rho g a^2/2 L toward leeward, no moment.
        let h = barge(200.0, 20.0, 30.0);
        let (w, a) = (3.0, 1.5); // k d = 8.4: R^2 = 1 - 1e-8
        let s = one_wave(w, a, 270.0, &h);
        let d = s.drift(0.0);
        let expect = 0.5 * 2.0 * G_FPS2 * a * a * 200.0;
        assert!(
            (d.y_lbf - expect).abs() < 1e-4 * expect,
            "{} vs {expect}",
            d.y_lbf
        );
        assert!(d.x_lbf.abs() < 1e-9 * expect && d.n_lbf_ft.abs() < 1e-6 * expect * 100.0);
        // Head seas on the same box push it aft by the same pressure on its 20 ft bow.
        let s = one_wave(w, a, 0.0, &h);
        let d = s.drift(0.0);
        assert!(
            (d.x_lbf + expect / 10.0).abs() < 1e-4 * expect,
            "{}",
            d.x_lbf
        );
    }
}
