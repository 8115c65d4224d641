//! What a run's outputs mean, step by step: each ship's row against the
//! control ship (true separations in the frame of the replenishment
//! course, clearance between the outlines), every pair's clearance, the
//! collision that ends a run, and the figures of summary.json ([`Stats`]),
//! the same in process and over zenoh, where the launcher feeds it the
//! steps it completes.

use crate::record::*;
use crate::ships::{member_view, relative_ft, scales};
use crate::summary::{verdict, Collision, Position, Row, Tracker};
use unrep_msgs::config::Role;
use unrep_msgs::{ResolvedScenario, ShipState, StepOutputs};
use unrep_plant::hullform::{Clearance, HullForm};

/// The clearance between two ships at their states [ft] (0: touching):
/// `a`'s outline as seen from `b`'s frame.
fn clearance_of(c: &Clearance, a: &ShipState, b: &ShipState) -> f64 {
    let (long, lat) = relative_ft(a, b);
    let rel = unrep_controller::wrap_pi(a.heading_rad - b.heading_rad);
    c.clearance_ft(long, lat, rel)
}

/// Turns every ship's outputs (in the run's order, a ship on its track
/// with its state as its plant's) into rows and the pairs' clearances.
pub struct Observer {
    s: ResolvedScenario,
    control: usize,
    /// Each ship against the control ship (None for the control ship itself).
    to_control: Vec<Option<Clearance>>,
    /// Every pair (a < b) of ships that are not the control ship.
    others: Vec<(usize, usize, Clearance)>,
    /// Each lifeguard's station distance astern on the control ship's track.
    astern_ft: Vec<Option<f64>>,
    /// The farthest of them: how far astern the track is kept (None: no lifeguard).
    trail_ft: Option<f64>,
    /// The control ship's track (with a lifeguard), as its sensor keeps it.
    trail: Option<unrep_msgs::geometry::Trail>,
}

impl Observer {
    pub fn new(s: &ResolvedScenario) -> Observer {
        let control = s.control_index();
        let form = |i: usize| HullForm::receiver(s.ships[i].plant_hull());
        let source = |i: usize| HullForm::supply(&s.ships[i].outline);
        let n = s.ships.len();
        Observer {
            to_control: (0..n)
                .map(|i| (i != control).then(|| Clearance::new(&form(i), &source(control))))
                .collect(),
            others: (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                .filter(|&(a, b)| a != control && b != control)
                .map(|(a, b)| (a, b, Clearance::new(&form(a), &source(b))))
                .collect(),
            control,
            astern_ft: (0..n)
                .map(|i| crate::ships::astern_on_track_ft(s, i))
                .collect(),
            trail_ft: (0..n)
                .filter_map(|i| crate::ships::astern_on_track_ft(s, i))
                .reduce(f64::max),
            trail: None,
            s: s.clone(),
        }
    }

    /// Takes a step's outputs before their rows: the control ship's track
    /// grows (for a lifeguard's station on it).
    pub fn see(&mut self, out: &[StepOutputs]) {
        let Some(d) = self.trail_ft else {
            return;
        };
        let c = &out[self.control].plant;
        let s = &self.s;
        self.trail
            .get_or_insert_with(|| crate::ships::new_trail(s, c, d))
            .push(c.x_north_ft, c.y_east_ft);
    }

    /// Every pair of ships (a < b, in the run's order).
    pub fn pairs(&self) -> Vec<(usize, usize)> {
        let n = self.s.ships.len();
        (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .collect()
    }

    /// Ship `i`'s row: its separation from the control ship in the frame
    /// of the replenishment course (a lifeguard's: from its station's
    /// virtual control ship on the track astern, `Trail::guide`, after
    /// [`Observer::see`]), its clearance to the control ship.
    pub fn row(&self, i: usize, out: &[StepOutputs]) -> Row {
        let (o, c) = (&out[i], &out[self.control].plant);
        let p = &o.plant;
        let t_s = p.time.t_s();
        let (frame, course) = match (self.astern_ft[i], &self.trail) {
            (Some(d), Some(tr)) => {
                let (north, east, course) = tr.guide(d);
                let frame = ShipState {
                    x_north_ft: north,
                    y_east_ft: east,
                    heading_rad: course,
                    ..*c
                };
                (frame, course)
            }
            _ => {
                let course = self.s.course_rad(t_s);
                let frame = ShipState {
                    heading_rad: course,
                    ..*c
                };
                (frame, course)
            }
        };
        let (long, lat) = relative_ft(p, &frame);
        let rel = unrep_controller::wrap_pi(p.heading_rad - course);
        Row {
            t_s,
            step: p.time.step,
            sep_long_ft: long,
            sep_lat_ft: lat,
            meas_long_ft: o.sensor.sep_long_ft,
            meas_lat_ft: o.sensor.sep_lat_ft,
            rudder_deg: p.rudder_deg,
            rudder_cmd_deg: o.controller.rudder_cmd_deg,
            speed_kn: p.surge_fps / unrep_msgs::config::FPS_PER_KN,
            speed_cmd_kn: o.controller.speed_cmd_kn,
            heading_deg: p.heading_rad.to_degrees(),
            rel_heading_deg: rel.to_degrees(),
            station_keeping: o.controller.phase == unrep_msgs::Phase::StationKeeping,
            clearance_ft: self.to_control[i]
                .as_ref()
                .map_or(f64::INFINITY, |cl| clearance_of(cl, p, c)),
            north_ft: p.x_north_ft,
            east_ft: p.y_east_ft,
        }
    }

    /// The clearance of pair (a, b) at these outputs [ft]: with the control
    /// ship, the other ship's outline from the control ship's frame (as its
    /// row has it); else `a`'s from `b`'s.
    pub fn clearance(&self, a: usize, b: usize, out: &[StepOutputs]) -> f64 {
        let c = self.control;
        let (pa, pb) = (&out[a].plant, &out[b].plant);
        if a == c || b == c {
            let (other, po, pc) = if a == c { (b, pb, pa) } else { (a, pa, pb) };
            let cl = self.to_control[other]
                .as_ref()
                .expect("not the control ship");
            return clearance_of(cl, po, pc);
        }
        let (_, _, cl) = self
            .others
            .iter()
            .find(|(x, y, _)| *x == a && *y == b)
            .expect("a pair of the run");
        clearance_of(cl, pa, pb)
    }

    /// The collision of pair (a, b) at step `k`, touching: where `a` is
    /// relative to `b` (the control ship's frame of the replenishment
    /// course when `b` is the control ship).
    pub fn collision(&self, k: u64, a: usize, b: usize, out: &[StepOutputs]) -> Collision {
        let (a, b) = if a == self.control { (b, a) } else { (a, b) };
        let (pa, pb) = (&out[a].plant, &out[b].plant);
        let t_s = pa.time.t_s();
        let (long, lat, rel) = if b == self.control {
            let r = self.row(a, out);
            (r.sep_long_ft, r.sep_lat_ft, r.rel_heading_deg)
        } else {
            let (long, lat) = relative_ft(pa, pb);
            let rel = unrep_controller::wrap_pi(pa.heading_rad - pb.heading_rad);
            (long, lat, rel.to_degrees())
        };
        let pos = |p: &ShipState| Position {
            north_ft: p.x_north_ft,
            east_ft: p.y_east_ft,
            heading_deg: p.heading_rad.to_degrees(),
        };
        Collision {
            t_s,
            step: k,
            a: self.s.ships[a].name().to_string(),
            b: self.s.ships[b].name().to_string(),
            sep_long_ft: long,
            sep_lat_ft: lat,
            rel_heading_deg: rel,
            receiver: pos(pa),
            supply: pos(pb),
        }
    }
}

/// Sums over the control ship's steady window.
#[derive(Default)]
struct Window {
    n: f64,
    rudder: f64,
    yaw: f64,
    sway: f64,
}

/// What a run's figures are made of, as its steps arrive (memory bounded
/// by the scenario's rate, as [`Tracker`]'s, plus the lifeguard's range
/// once a second).
pub struct Stats {
    s: ResolvedScenario,
    views: Vec<ResolvedScenario>,
    breakaway_at: Vec<Option<u64>>,
    control_scales: Option<(f64, f64)>,
    obs: Observer,
    control: usize,
    trackers: Vec<Option<Tracker>>,
    /// Every pair's closest clearance and its time.
    pairs: Vec<(usize, usize, f64, f64)>,
    collision: Option<Collision>,
    max_err: f64,
    max_err_steady: f64,
    /// The steady window [s) and its sums.
    steady: (f64, f64, Window),
    /// A lifeguard's (time, range from its station's virtual control ship,
    /// distance from its station on the track) every second [s, ft, ft].
    lifeguard: Vec<Vec<(f64, f64, f64)>>,
    breaking: Vec<Option<BreakawayReport>>,
    one_s: u64,
    /// This step's clearance of each ship to the control ship (its row's):
    /// a pair with the control ship reuses it rather than measure again.
    to_control_ft: Vec<f64>,
}

/// The time after a course change is ordered in full that the control
/// ship's heading error still counts to the change [s].
const SETTLE_S: f64 = 120.0;

/// The step ship `i`'s breakaway starts at: its controller's first step at
/// or after the breakaway's time, if the breakaway names it.
pub fn breakaway_start(s: &ResolvedScenario, i: usize) -> Option<u64> {
    let b = s.scenario.group.breakaway.as_ref()?;
    if !b.ships.iter().any(|n| n == s.ships[i].name()) {
        return None;
    }
    let c = s.clock();
    let pc = s.scenario.periods.controller as u64;
    let k = (b.at_s / c.dt_s()).floor().max(0.0) as u64;
    (k.saturating_sub(1)..)
        .find(|k| k.is_multiple_of(pc) && c.at(*k).t_s() >= b.at_s)
        .filter(|k| *k <= s.steps())
}

impl Stats {
    pub fn new(s: &ResolvedScenario) -> Stats {
        let control = s.control_index();
        let n = s.ships.len();
        let views: Vec<ResolvedScenario> = (0..n).map(|i| member_view(s, i)).collect();
        let obs = Observer::new(s);
        let plan = &s.scenario.group;
        let to = plan
            .course_change
            .first()
            .map(|c| c.at_s)
            .into_iter()
            .chain(plan.breakaway.as_ref().map(|b| b.at_s))
            .fold(s.scenario.duration_s, f64::min);
        Stats {
            trackers: (0..n)
                .map(|i| (i != control).then(|| Tracker::new(&views[i])))
                .collect(),
            breakaway_at: (0..n).map(|i| breakaway_start(s, i)).collect(),
            control_scales: s.ships[control].has_nodes().then(|| scales(s, control)),
            views,
            pairs: obs
                .pairs()
                .into_iter()
                .map(|(a, b)| (a, b, f64::INFINITY, 0.0))
                .collect(),
            obs,
            collision: None,
            max_err: 0.0,
            max_err_steady: 0.0,
            steady: ((to - STEADY_S).max(0.0), to, Window::default()),
            lifeguard: vec![vec![]; n],
            breaking: vec![None; n],
            one_s: s.clock().steps_in(1.0).max(1),
            to_control_ft: vec![f64::INFINITY; n],
            control,
            s: s.clone(),
        }
    }

    /// Whether `t` is within a course change (from its order until
    /// [`SETTLE_S`] after the new course is ordered in full).
    fn in_change(&self, t: f64) -> bool {
        self.s
            .scenario
            .group
            .turns(self.s.scenario.supply.course_deg)
            .any(|c| t >= c.at_s && t <= c.end_s() + SETTLE_S)
    }

    /// Takes step `k`'s outputs (every ship's, in the run's order, a ship
    /// on its track with its state as its plant's); true when two hulls
    /// touch (the run ends there).
    pub fn push(&mut self, k: u64, out: &[StepOutputs]) -> bool {
        self.obs.see(out);
        self.ships(k, out);
        self.control(out);
        self.pairs(k, out)
    }

    /// Every ship but the control ship against its station; the
    /// lifeguard's range; a breakaway's progress.
    fn ships(&mut self, k: u64, out: &[StepOutputs]) {
        let t = out[self.control].plant.time.t_s();
        let safe = self
            .s
            .scenario
            .group
            .breakaway
            .as_ref()
            .map_or(200.0, |b| b.safe_sep_lat_ft);
        for (i, tr) in self.trackers.iter_mut().enumerate() {
            let Some(tr) = tr.as_mut() else { continue };
            let row = self.obs.row(i, out);
            self.to_control_ft[i] = row.clearance_ft;
            tr.push(row);
            if self.s.ships[i].role() == Role::Lifeguard && k.is_multiple_of(self.one_s) {
                let st = &self.views[i].scenario.station;
                self.lifeguard[i].push((
                    t,
                    row.sep_long_ft.hypot(row.sep_lat_ft),
                    (row.sep_long_ft - st.sep_long_ft).hypot(row.sep_lat_ft - st.sep_lat_ft),
                ));
            }
            if let Some(k0) = self.breakaway_at[i].filter(|k0| k >= *k0) {
                let side = self.views[i].scenario.station.sep_lat_ft.signum();
                let b = self.breaking[i].get_or_insert(BreakawayReport {
                    at_s: self.s.clock().at(k0).t_s(),
                    time_to_safe_s: None,
                    min_lat_sep_ft: f64::INFINITY,
                    min_clearance_ft: f64::INFINITY,
                });
                if b.time_to_safe_s.is_none() {
                    b.min_lat_sep_ft = b.min_lat_sep_ft.min(side * row.sep_lat_ft);
                    b.min_clearance_ft = b.min_clearance_ft.min(row.clearance_ft);
                    if side * row.sep_lat_ft >= safe {
                        b.time_to_safe_s = Some(t - b.at_s);
                    }
                }
            }
        }
    }

    /// The control ship's heading error and its steady window.
    fn control(&mut self, out: &[StepOutputs]) {
        let Some((fs, ms)) = self.control_scales else {
            return;
        };
        let c = &out[self.control];
        let t = c.plant.time.t_s();
        let err = unrep_controller::wrap_pi(c.plant.heading_rad - self.s.course_rad(t))
            .to_degrees()
            .abs();
        self.max_err = self.max_err.max(err);
        if !self.in_change(t) {
            self.max_err_steady = self.max_err_steady.max(err);
        }
        let (from, to, w) = &mut self.steady;
        if t >= *from && t < *to {
            w.n += 1.0;
            w.rudder += c.plant.rudder_deg;
            w.yaw += c.disturbance.venturi_n_nd * ms;
            w.sway += c.disturbance.venturi_y_nd * fs;
        }
    }

    /// Every pair's clearance; true when two hulls touch (the run ends).
    fn pairs(&mut self, k: u64, out: &[StepOutputs]) -> bool {
        let t = out[self.control].plant.time.t_s();
        for i in 0..self.pairs.len() {
            let (a, b, min, _) = self.pairs[i];
            let cl = match (a == self.control, b == self.control) {
                (true, _) => self.to_control_ft[b],
                (_, true) => self.to_control_ft[a],
                _ => self.obs.clearance(a, b, out),
            };
            if cl < min {
                self.pairs[i].2 = cl;
                self.pairs[i].3 = t;
            }
            if cl <= 0.0 && self.collision.is_none() {
                self.collision = Some(self.obs.collision(k, a, b, out));
            }
        }
        self.collision.is_some()
    }

    /// The collision the run ended at, if two hulls touched.
    pub fn collision(&self) -> Option<&Collision> {
        self.collision.as_ref()
    }

    /// The record of a run of `steps` steps whose state hash is `state_hash`.
    pub fn finish(self, steps: u64, state_hash: String) -> RunRecord {
        let s = &self.s;
        let mut ships = vec![];
        let mut rows = vec![];
        for (i, tr) in self.trackers.into_iter().enumerate() {
            let ship = &s.ships[i];
            let (metrics, plot) = match tr {
                Some(tr) => {
                    let (m, plot) = tr.finish(self.collision.clone());
                    (Some(m), plot)
                }
                None => (None, vec![]),
            };
            // A lifeguard's figures cover the whole run (it starts at its
            // station; its time on station is its metrics').
            let lifeguard = (ship.role() == Role::Lifeguard).then(|| {
                let st = &self.views[i].scenario.station;
                let range = st.sep_long_ft.hypot(st.sep_lat_ft);
                let max = |f: &dyn Fn(&(f64, f64, f64)) -> f64| {
                    self.lifeguard[i].iter().map(f).fold(0.0, f64::max)
                };
                (max(&|x| (x.1 - range).abs() / 3.0), max(&|x| x.2 / 3.0))
            });
            let max_range_err_yd = lifeguard.map(|l| l.0);
            let max_station_err_yd = lifeguard.map(|l| l.1);
            let steered_control = i == self.control && self.control_scales.is_some();
            let (from, to, w) = &self.steady;
            ships.push(ShipReport {
                name: ship.name().to_string(),
                role: ship.role(),
                hull: ship.outline.name.clone(),
                controller: ship.controller.clone(),
                kinematic: ship.kinematic,
                criteria: metrics
                    .as_ref()
                    .filter(|_| ship.role() == Role::Receiver)
                    .map(|m| verdict(m, &self.views[i])),
                station: metrics,
                max_range_err_yd,
                max_station_err_yd,
                max_heading_err_deg: steered_control.then_some(self.max_err),
                max_heading_err_steady_deg: steered_control.then_some(self.max_err_steady),
                steady: (steered_control && w.n > 0.0).then(|| Steady {
                    from_s: *from,
                    to_s: *to,
                    mean_rudder_deg: w.rudder / w.n,
                    mean_interaction_yaw_lbf_ft: w.yaw / w.n,
                    mean_interaction_sway_lbf: w.sway / w.n,
                }),
                breakaway: self.breaking[i],
            });
            rows.push(plot);
        }
        let pairs: Vec<PairReport> = self
            .pairs
            .iter()
            .map(|&(a, b, m, t)| PairReport {
                a: s.ships[a].name().to_string(),
                b: s.ships[b].name().to_string(),
                min_clearance_ft: m,
                at_s: t,
            })
            .collect();
        RunRecord {
            scenario: s.scenario.name.clone(),
            profile: s.profile(),
            steps,
            state_hash,
            metrics: worst_receiver(&ships, &pairs, self.collision.as_ref()),
            ships,
            pairs,
            collision: self.collision,
            rows,
        }
    }
}
