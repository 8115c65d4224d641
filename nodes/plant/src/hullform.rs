//! The shapes of both hulls: sections along the length (area, waterline
//! beam, draft) and the waterline outline, and the clearance between the two
//! outlines (docs/model.md, "Clearance").
//!
//! Frames: x forward of midships, y to starboard [ft]. Separations are the
//! receiving ship's midships relative to the supply ship's, in the supply
//! ship's course frame (longitudinal ahead +, lateral to starboard +), as in
//! [`unrep_msgs::geometry::separation_ft`].

use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::details::distance_support_map_support_map;
use parry2d_f64::shape::{ConvexPolygon, SupportMap};
use unrep_msgs::config::{Hull, SupplyHull};

/// One station of a hull.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Distance from midships, positive forward [ft].
    pub x_ft: f64,
    /// Section area below the waterline [ft^2].
    pub area_ft2: f64,
    /// Waterline beam [ft].
    pub beam_ft: f64,
    /// Local draft [ft].
    pub draft_ft: f64,
}

/// A hull as a list of sections, stern to bow (x increasing).
#[derive(Debug, Clone, PartialEq)]
pub struct HullForm {
    pub sections: Vec<Section>,
}

impl HullForm {
    /// The receiving ship, from the station table of CSGEN.M.
    pub fn receiver(h: &Hull) -> HullForm {
        let s = &h.stations;
        HullForm::from_table(&s.x_ft, &s.section_area_ft2, &s.beam_ft, |i| s.draft_ft[i])
    }

    /// The supply ship; its stations carry no draft of their own, so a
    /// section's draft is the hull's where it has a waterline beam.
    pub fn supply(h: &SupplyHull) -> HullForm {
        let s = &h.stations;
        let draft = |i: usize| {
            if s.beam_ft[i] > 0.0 {
                h.principal.draft_ft
            } else {
                0.0
            }
        };
        HullForm::from_table(&s.x_ft, &s.section_area_ft2, &s.beam_ft, draft)
    }

    /// Sections from a station table (any order), stern to bow.
    fn from_table(x: &[f64], area: &[f64], beam: &[f64], draft: impl Fn(usize) -> f64) -> HullForm {
        let mut sections: Vec<Section> = (0..x.len())
            .map(|i| Section {
                x_ft: x[i],
                area_ft2: area[i],
                beam_ft: beam[i],
                draft_ft: draft(i),
            })
            .collect();
        sections.sort_by(|a, b| a.x_ft.total_cmp(&b.x_ft));
        HullForm { sections }
    }

    /// The waterline outline: every station's half-beams, as points of a
    /// polygon (starboard side stern to bow, port side bow to stern) [ft].
    pub fn waterline(&self) -> Vec<(f64, f64)> {
        let mut pts: Vec<(f64, f64)> = self
            .sections
            .iter()
            .map(|s| (s.x_ft, 0.5 * s.beam_ft))
            .collect();
        pts.extend(
            self.sections
                .iter()
                .rev()
                .map(|s| (s.x_ft, -0.5 * s.beam_ft)),
        );
        pts.dedup();
        pts
    }

    /// Section area at `x_ft`, linear between stations, 0 off the hull [ft^2].
    pub fn area_at(&self, x_ft: f64) -> f64 {
        self.interp(x_ft, |s| s.area_ft2)
    }

    /// Local draft at `x_ft`, linear between stations, 0 off the hull [ft].
    pub fn draft_at(&self, x_ft: f64) -> f64 {
        self.interp(x_ft, |s| s.draft_ft)
    }

    fn interp(&self, x: f64, f: impl Fn(&Section) -> f64) -> f64 {
        let s = &self.sections;
        if s.is_empty() || x < s[0].x_ft || x > s[s.len() - 1].x_ft {
            return 0.0;
        }
        let j = s.partition_point(|v| v.x_ft <= x).clamp(1, s.len() - 1);
        let (a, b) = (&s[j - 1], &s[j]);
        if b.x_ft == a.x_ft {
            return f(b);
        }
        let t = (x - a.x_ft) / (b.x_ft - a.x_ft);
        f(a) + t * (f(b) - f(a))
    }

    /// Extent of the outline along x: (aft end, forward end) [ft].
    pub fn x_range_ft(&self) -> (f64, f64) {
        (
            self.sections[0].x_ft,
            self.sections[self.sections.len() - 1].x_ft,
        )
    }
}

/// The two waterline outlines, ready for distance queries. Each outline is
/// its convex hull: a slightly hollow bow counts as full, so the clearance
/// is never over-stated.
#[derive(Clone)]
pub struct Clearance {
    receiver: Outline,
    supply: Outline,
}

impl std::fmt::Debug for Clearance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Clearance")
    }
}

fn polygon(form: &HullForm) -> ConvexPolygon {
    let pts: Vec<Vector> = form
        .waterline()
        .into_iter()
        .map(|(x, y)| Vector::new(x, y))
        .collect();
    ConvexPolygon::from_convex_hull(&pts).expect("a validated hull has a waterline of some width")
}

/// A convex outline (parry's `ConvexPolygon` of it, vertex for vertex)
/// whose support point is found as parry finds it
/// (`point_cloud_support_point`: the first vertex of the greatest
/// `p.dot(dir)`), with the coordinates held apart so that the products
/// are taken four at a time: the same products, so the same point to the
/// bit, and the same clearance. The clearance query was half of an
/// in-process step (perf, unrep-full), most of it in this search.
#[derive(Clone)]
struct Outline {
    xs: Vec<f64>,
    ys: Vec<f64>,
}

impl Outline {
    fn of(poly: &ConvexPolygon) -> Outline {
        Outline {
            xs: poly.points().iter().map(|p| p.x).collect(),
            ys: poly.points().iter().map(|p| p.y).collect(),
        }
    }

    /// The index of the first vertex of the greatest `x dx + y dy`.
    fn support_index(&self, dx: f64, dy: f64) -> usize {
        let dot = |i: usize| (self.xs[i] * dx) + (self.ys[i] * dy);
        let mut lanes = [f64::NEG_INFINITY; 4];
        let (xs, ys) = (self.xs.chunks_exact(4), self.ys.chunks_exact(4));
        let tail = xs.remainder().len();
        for (x, y) in xs.zip(ys) {
            for l in 0..4 {
                let d = (x[l] * dx) + (y[l] * dy);
                lanes[l] = if d > lanes[l] { d } else { lanes[l] };
            }
        }
        let n = self.xs.len();
        let mut max = lanes.into_iter().fold(f64::NEG_INFINITY, f64::max);
        for i in n - tail..n {
            max = max.max(dot(i));
        }
        (0..n).position(|i| dot(i) == max).unwrap_or(0)
    }
}

impl SupportMap for Outline {
    fn local_support_point(&self, dir: Vector) -> Vector {
        let i = self.support_index(dir.x, dir.y);
        Vector::new(self.xs[i], self.ys[i])
    }
}

impl Clearance {
    pub fn new(receiver: &HullForm, supply: &HullForm) -> Clearance {
        Clearance {
            receiver: Outline::of(&polygon(receiver)),
            supply: Outline::of(&polygon(supply)),
        }
    }

    /// Shortest distance between the outlines with the receiving ship at
    /// (`sep_long_ft`, `sep_lat_ft`) and turned `rel_heading_rad` (positive to
    /// starboard) from the supply ship's course; 0 when they touch or overlap
    /// [ft]. GJK, as parry's `query::distance` runs it for two convex
    /// polygons.
    pub fn clearance_ft(&self, sep_long_ft: f64, sep_lat_ft: f64, rel_heading_rad: f64) -> f64 {
        let supply = Pose::identity();
        let receiver = Pose::new(Vector::new(sep_long_ft, sep_lat_ft), rel_heading_rad);
        let pos12 = supply.inv_mul(&receiver);
        distance_support_map_support_map(&pos12, &self.supply, &self.receiver)
    }

    /// The smallest |lateral separation| at which the outlines, parallel and
    /// `sep_long_ft` apart, do not touch [ft] (0 when they never overlap).
    pub fn min_lateral_sep_ft(&self, sep_long_ft: f64) -> f64 {
        if self.clearance_ft(sep_long_ft, 0.0, 0.0) > 0.0 {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        while self.clearance_ft(sep_long_ft, hi, 0.0) <= 0.0 {
            hi *= 2.0;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.clearance_ft(sep_long_ft, mid, 0.0) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn box_form(len: f64, beam: f64) -> HullForm {
        let x = [-0.5 * len, 0.5 * len];
        HullForm::from_table(&x, &[beam * 10.0; 2], &[beam; 2], |_| 10.0)
    }

    #[test]
    fn clearance_of_two_boxes_side_by_side_and_end_to_end() {
        // Two rectangles 100 x 20 and 200 x 40: alongside at 50 ft between
        // centrelines the gap is 50 - 10 - 20 = 20 ft; astern by 200 ft the
        // gap is 200 - 50 - 100 = 50 ft; turned 90 deg and 130 ft ahead, its
        // half-beam (10 ft) lies along x: 130 - 10 - 100 = 20 ft.
        let c = Clearance::new(&box_form(100.0, 20.0), &box_form(200.0, 40.0));
        assert!((c.clearance_ft(0.0, 50.0, 0.0) - 20.0).abs() < 1e-9);
        assert!((c.clearance_ft(0.0, -50.0, 0.0) - 20.0).abs() < 1e-9);
        assert!((c.clearance_ft(-200.0, 0.0, 0.0) - 50.0).abs() < 1e-9);
        assert!((c.clearance_ft(130.0, 0.0, std::f64::consts::FRAC_PI_2) - 20.0).abs() < 1e-9);
        assert_eq!(c.clearance_ft(0.0, 25.0, 0.0), 0.0);
        // Corner to corner: the receiver at (160, 60) has its corner at
        // (110, 50), the supply ship's is at (100, 20): gap sqrt(10^2 + 30^2).
        assert!((c.clearance_ft(160.0, 60.0, 0.0) - (100.0f64 + 900.0).sqrt()).abs() < 1e-9);
        assert!((c.min_lateral_sep_ft(0.0) - 30.0).abs() < 1e-9);
        assert_eq!(c.min_lateral_sep_ft(400.0), 0.0);
    }

    /// The outline's search against parry's own polygon, bit for bit:
    /// the support point in 20,000 directions (the axes among them, where
    /// vertices of a straight side tie), and the clearance at 20,000 poses
    /// of RDS-2010 beside and astern of the oiler (parry's `query::distance`
    /// on its `ConvexPolygon`s is the second method).
    #[test]
    fn the_outlines_search_is_parrys_to_the_bit() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let s = unrep_msgs::config::load_scenario(
            &root.join("config/scenarios/unrep-full.toml"),
            None,
            None,
        )
        .unwrap();
        let c = s.control_index();
        let rec = HullForm::receiver(s.ships[1 - c].plant_hull());
        let sup = HullForm::supply(&s.ships[c].outline);
        let (pr, ps) = (polygon(&rec), polygon(&sup));
        let cl = Clearance::new(&rec, &sup);
        // splitmix64: uniform in [lo, hi).
        let mut state = 7u64;
        let mut uniform = |lo: f64, hi: f64| {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
        };
        let axes = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)];
        for k in 0..20_000 {
            let (dx, dy) = match axes.get(k % 50) {
                Some(a) => *a,
                None => (uniform(-1.0, 1.0), uniform(-1.0, 1.0)),
            };
            let dir = Vector::new(dx, dy);
            for (poly, out) in [(&pr, &cl.receiver), (&ps, &cl.supply)] {
                let want = poly.local_support_point(dir);
                let got = out.local_support_point(dir);
                assert_eq!(
                    (got.x.to_bits(), got.y.to_bits()),
                    (want.x.to_bits(), want.y.to_bits())
                );
            }
        }
        for k in 0..20_000 {
            let long = uniform(-3000.0, 600.0);
            let lat = if k % 10 == 0 {
                0.0
            } else {
                uniform(-400.0, 400.0)
            };
            let rel = if k % 7 == 0 { 0.0 } else { uniform(-0.5, 0.5) };
            let receiver = Pose::new(Vector::new(long, lat), rel);
            let want = parry2d_f64::query::distance(&Pose::identity(), &ps, &receiver, &pr)
                .unwrap()
                .distance;
            let got = cl.clearance_ft(long, lat, rel);
            assert_eq!(got.to_bits(), want.to_bits(), "at ({long}, {lat}, {rel})");
        }
    }

    #[test]
    fn sections_interpolate_and_vanish_off_the_hull() {
        let f = box_form(100.0, 20.0);
        assert_eq!(f.area_at(0.0), 200.0);
        assert_eq!(f.area_at(60.0), 0.0);
        assert_eq!(f.draft_at(-50.0), 10.0);
        assert_eq!(f.x_range_ft(), (-50.0, 50.0));
        assert_eq!(f.waterline().len(), 4);
    }
}
