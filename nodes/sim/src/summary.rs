//! Run metrics (summary.json) from the true trajectory, and the safety
//! events: hull-to-hull clearance at every step, a collision when the
//! outlines touch.

use serde::Serialize;
use unrep_msgs::ResolvedScenario;

/// One row of the recorded run, in the units the plots show.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub t_s: f64,
    pub step: u64,
    /// True longitudinal separation [ft].
    pub sep_long_ft: f64,
    /// True lateral separation [ft].
    pub sep_lat_ft: f64,
    pub meas_long_ft: f64,
    pub meas_lat_ft: f64,
    pub rudder_deg: f64,
    pub rudder_cmd_deg: f64,
    pub speed_kn: f64,
    pub speed_cmd_kn: f64,
    pub heading_deg: f64,
    /// Heading relative to the supply ship's course, positive to starboard [deg].
    pub rel_heading_deg: f64,
    pub station_keeping: bool,
    /// Shortest distance between the two waterline outlines [ft] (0: touching).
    pub clearance_ft: f64,
    /// The receiving ship's earth-fixed position [ft] and heading [deg].
    pub north_ft: f64,
    pub east_ft: f64,
}

/// A ship's earth-fixed position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Position {
    pub north_ft: f64,
    pub east_ft: f64,
    pub heading_deg: f64,
}

/// The outlines of two ships touched: the run ends here.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Collision {
    pub t_s: f64,
    pub step: u64,
    /// The two ships: `b` the control ship when it is one of them (in a
    /// two-ship run, `receiver` and `supply`).
    pub a: String,
    pub b: String,
    /// Where `a` was relative to `b` [ft], in the frame of the
    /// replenishment course when `b` is the control ship, else `b`'s own.
    pub sep_long_ft: f64,
    pub sep_lat_ft: f64,
    pub rel_heading_deg: f64,
    /// `a`'s position (the receiving ship's, in a two-ship run).
    pub receiver: Position,
    /// `b`'s position (the supply ship's, in a two-ship run).
    pub supply: Position,
}

impl std::fmt::Display for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the ships collided at t = {:.2} s (step {}): `{}` {:.1} ft {} and {:.1} ft {} of `{}`, heading {:+.1} deg off its course",
            self.t_s,
            self.step,
            self.a,
            self.sep_long_ft.abs(),
            if self.sep_long_ft >= 0.0 { "ahead" } else { "astern" },
            self.sep_lat_ft.abs(),
            if self.sep_lat_ft >= 0.0 { "to starboard" } else { "to port" },
            self.b,
            self.rel_heading_deg
        )
    }
}

/// Tolerances of "on station" (issue 2): +-10 ft longitudinal, +-5 ft lateral.
pub const STATION_LONG_TOL_FT: f64 = 10.0;
pub const STATION_LAT_TOL_FT: f64 = 5.0;
/// On station is judged on the position averaged over this window, centred
/// [s]: long enough to average out wave-frequency motion (wind seas up to
/// 40 kn have peak periods below 13 s), short against the approach.
pub const STATION_WINDOW_S: f64 = 60.0;
/// Window of the RMS errors: the last 200 s.
pub const RMS_WINDOW_S: f64 = 200.0;

/// The metrics of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Metrics {
    pub time_to_station_s: Option<f64>,
    /// The same in the wider band of the scenario's `[criteria]`.
    pub time_in_band_s: Option<f64>,
    pub t_lat5_s: Option<f64>,
    /// Closest lateral separation while the hulls overlap longitudinally,
    /// measured toward the station's side (positive when on that side) [ft].
    pub min_lat_sep_alongside_ft: Option<f64>,
    /// Shortest distance between the hull outlines over the run [ft].
    pub min_clearance_ft: f64,
    pub rms_lat_err_ft: f64,
    pub rms_long_err_ft: f64,
    /// RMS rate of the rudder angle over the same window [deg/s]: the
    /// steering gear's work, a wear measure.
    pub rms_rudder_rate_deg_s: f64,
    pub max_rudder_deg: f64,
    pub max_speed_kn: f64,
    /// The collision that ended the run, if the outlines touched.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision: Option<Collision>,
}

/// Where a run stands against the scenario's criteria.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub passed: bool,
    /// The first criterion the run fails, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limiting: Option<String>,
}

/// The run against `[criteria]`: no collision, within the station band in
/// time, the RMS lateral error and the closest approach alongside within
/// their limits.
pub fn verdict(m: &Metrics, s: &ResolvedScenario) -> Verdict {
    let c = &s.scenario.criteria;
    let st = s.scenario.station.sep_lat_ft.abs();
    let fail = if let Some(col) = &m.collision {
        Some(format!("collision at t = {:.1} s", col.t_s))
    } else if m
        .min_lat_sep_alongside_ft
        .is_some_and(|v| v < st - c.approach_margin_ft)
    {
        Some(format!(
            "closest approach alongside {:.1} ft, below the station less {:.0} ft ({:.1} ft)",
            m.min_lat_sep_alongside_ft.unwrap_or(f64::NAN),
            c.approach_margin_ft,
            st - c.approach_margin_ft
        ))
    } else if m.time_in_band_s.is_none_or(|t| t > c.max_time_to_station_s) {
        Some(match m.time_in_band_s {
            None => format!(
                "never within +-{:.0} ft (+-{:.0} ft along) of station",
                c.lat_band_ft, c.long_band_ft
            ),
            Some(t) => format!(
                "in the station band from {t:.1} s, over {:.0} s",
                c.max_time_to_station_s
            ),
        })
    } else if m.rms_lat_err_ft > c.max_rms_lat_err_ft || m.rms_lat_err_ft.is_nan() {
        Some(format!(
            "RMS lateral error {:.2} ft, over {:.1} ft",
            m.rms_lat_err_ft, c.max_rms_lat_err_ft
        ))
    } else {
        None
    };
    Verdict {
        passed: fail.is_none(),
        limiting: fail,
    }
}

/// Computes the metrics of a run of `s` from its rows (every step's, in
/// order): a [`Tracker`] fed with them.
///
/// - time to station: the earliest time after which the position, averaged
///   over [`STATION_WINDOW_S`] centred, stays within the tolerances to the
///   end of the run (None if it is off station at the end, or the run ended
///   in a collision);
/// - t_lat5: the first time the lateral separation is within 5 ft of station;
/// - closest lateral separation while the hulls overlap longitudinally
///   (|longitudinal separation| below the sum of the half lengths), toward
///   the station's side; the closest clearance of the outlines;
/// - RMS errors over the last 200 s; maxima of |rudder| and speed.
pub fn metrics(rows: &[Row], s: &ResolvedScenario, collision: Option<Collision>) -> Metrics {
    let n = rows.len();
    let dt = if n > 1 {
        (rows[n - 1].t_s - rows[0].t_s) / (n - 1) as f64
    } else {
        1.0
    };
    let mut t = Tracker::with_dt(s, dt);
    for r in rows {
        t.push(*r);
    }
    t.finish(collision).0
}

/// Rows kept for the plots at most; beyond, every other one is dropped
/// (and so on), so a run of any length plots from bounded memory.
pub const MAX_PLOT_ROWS: usize = 20_000;

/// One row of the RMS window.
#[derive(Debug, Clone, Copy)]
struct TailRow {
    t_s: f64,
    lat_err_ft: f64,
    long_err_ft: f64,
    /// The rudder's rate since the row before [deg/s].
    rudder_rate_deg_s: f64,
}

/// The metrics of a run as its rows arrive, in memory bounded by the
/// scenario's rate (the averaging and RMS windows), not by its length: a
/// 24-hour run holds what a 15-minute one does. Gives the same metrics, bit
/// for bit, as if every row had been kept: the running sums, minima and
/// maxima are taken in the same order.
#[derive(Debug, Clone)]
pub struct Tracker {
    station: (f64, f64),
    side: f64,
    alongside_ft: f64,
    /// (longitudinal, lateral) tolerances: on station, in the criteria's band.
    tolerances: [(f64, f64); 2],
    /// Rows on each side of the centred mean.
    half: usize,
    n: usize,
    /// Running sums of the separations over rows 0..n.
    sum_long: f64,
    sum_lat: f64,
    /// For each row index from `base`: its time and the running sums before it.
    ring: std::collections::VecDeque<(f64, f64, f64)>,
    base: usize,
    /// Centred means computed so far (for rows 0..finalized).
    finalized: usize,
    first_t: Option<f64>,
    /// Per tolerance: the last row whose mean was off station, and the time
    /// of the row after it (None: that row was the last).
    last_off: [Option<(usize, Option<f64>)>; 2],
    t_lat5_s: Option<f64>,
    min_alongside: Option<f64>,
    min_clearance_ft: f64,
    max_rudder_deg: f64,
    max_speed_kn: f64,
    /// The rows of the last [`RMS_WINDOW_S`]: (time, lateral and
    /// longitudinal error, rudder rate since the row before).
    tail: std::collections::VecDeque<TailRow>,
    /// Rows for the plots: every `stride`th, and the latest.
    plot: Vec<Row>,
    stride: u64,
    last: Option<Row>,
}

impl Tracker {
    /// A tracker for a run of `s`, one row per base step.
    pub fn new(s: &ResolvedScenario) -> Tracker {
        Tracker::with_dt(s, s.clock().dt_s())
    }

    /// A tracker for rows `dt` apart [s].
    pub fn with_dt(s: &ResolvedScenario, dt: f64) -> Tracker {
        let st = &s.scenario.station;
        let cr = &s.scenario.criteria;
        Tracker {
            station: (st.sep_long_ft, st.sep_lat_ft),
            side: if st.sep_lat_ft < 0.0 { -1.0 } else { 1.0 },
            alongside_ft: 0.5 * (s.hull.principal.length_ft + s.supply_hull.principal.length_ft),
            tolerances: [
                (STATION_LONG_TOL_FT, STATION_LAT_TOL_FT),
                (cr.long_band_ft, cr.lat_band_ft),
            ],
            half: (0.5 * STATION_WINDOW_S / dt.max(1e-9)).round() as usize,
            n: 0,
            sum_long: 0.0,
            sum_lat: 0.0,
            ring: Default::default(),
            base: 0,
            finalized: 0,
            first_t: None,
            last_off: [None, None],
            t_lat5_s: None,
            min_alongside: None,
            min_clearance_ft: f64::INFINITY,
            max_rudder_deg: 0.0,
            max_speed_kn: f64::NEG_INFINITY,
            tail: Default::default(),
            plot: vec![],
            stride: 1,
            last: None,
        }
    }

    /// Rows taken so far.
    pub fn rows(&self) -> usize {
        self.n
    }

    /// The latest row taken.
    pub fn last(&self) -> Option<&Row> {
        self.last.as_ref()
    }

    /// Takes the next row of the run.
    pub fn push(&mut self, r: Row) {
        self.ring.push_back((r.t_s, self.sum_long, self.sum_lat));
        self.sum_long += r.sep_long_ft;
        self.sum_lat += r.sep_lat_ft;
        self.n += 1;
        self.first_t.get_or_insert(r.t_s);
        let (long0, lat0) = self.station;
        if self.t_lat5_s.is_none() && (r.sep_lat_ft - lat0).abs() <= STATION_LAT_TOL_FT {
            self.t_lat5_s = Some(r.t_s);
        }
        if r.sep_long_ft.abs() < self.alongside_ft {
            let v = self.side * r.sep_lat_ft;
            self.min_alongside = Some(self.min_alongside.map_or(v, |m| m.min(v)));
        }
        self.min_clearance_ft = self.min_clearance_ft.min(r.clearance_ft);
        self.max_rudder_deg = self.max_rudder_deg.max(r.rudder_deg.abs());
        self.max_speed_kn = self.max_speed_kn.max(r.speed_kn);
        let rudder_rate = self
            .last
            .filter(|l| r.t_s > l.t_s)
            .map_or(0.0, |l| (r.rudder_deg - l.rudder_deg) / (r.t_s - l.t_s));
        self.tail.push_back(TailRow {
            t_s: r.t_s,
            lat_err_ft: r.sep_lat_ft - lat0,
            long_err_ft: r.sep_long_ft - long0,
            rudder_rate_deg_s: rudder_rate,
        });
        while self
            .tail
            .front()
            .is_some_and(|x| x.t_s <= r.t_s - RMS_WINDOW_S)
        {
            self.tail.pop_front();
        }
        // Every mean whose window is now complete.
        while self.finalized + self.half < self.n {
            self.finalize_mean();
        }
        self.keep_for_plot(r);
    }

    fn keep_for_plot(&mut self, r: Row) {
        if r.step.is_multiple_of(self.stride) {
            self.plot.push(r);
            if self.plot.len() > MAX_PLOT_ROWS {
                self.stride *= 2;
                let stride = self.stride;
                self.plot.retain(|x| x.step.is_multiple_of(stride));
            }
        }
        self.last = Some(r);
    }

    /// The centred mean of row `finalized`, over the rows there are so far.
    fn finalize_mean(&mut self) {
        let i = self.finalized;
        let (a, b) = (i.saturating_sub(self.half), (i + self.half + 1).min(self.n));
        let sums = |j: usize| -> (f64, f64) {
            if j == self.n {
                (self.sum_long, self.sum_lat)
            } else {
                let e = self.ring[j - self.base];
                (e.1, e.2)
            }
        };
        let ((la, ta), (lb, tb)) = (sums(a), sums(b));
        let k = (b - a) as f64;
        let mean = ((lb - la) / k, (tb - ta) / k);
        let (long0, lat0) = self.station;
        for (slot, (lt, at)) in self.last_off.iter_mut().zip(self.tolerances) {
            let on = (mean.0 - long0).abs() <= lt && (mean.1 - lat0).abs() <= at;
            if !on {
                let next = (i + 1 < self.n).then(|| self.ring[i + 1 - self.base].0);
                *slot = Some((i, next));
            }
        }
        self.finalized += 1;
        // Rows before the next window's start are needed no more.
        let keep_from = self.finalized.saturating_sub(self.half);
        while self.base < keep_from {
            self.ring.pop_front();
            self.base += 1;
        }
    }

    /// The metrics of the run (it ended at `collision`, if any) and the rows for its plots.
    pub fn finish(mut self, collision: Option<Collision>) -> (Metrics, Vec<Row>) {
        while self.finalized < self.n {
            self.finalize_mean();
        }
        let settled = |slot: Option<(usize, Option<f64>)>| {
            if collision.is_some() {
                return None;
            }
            match slot {
                None => self.first_t,
                Some((_, next)) => next,
            }
        };
        let rms = |f: &dyn Fn(&TailRow) -> f64| {
            if self.tail.is_empty() {
                return f64::NAN;
            }
            (self.tail.iter().map(|r| f(r).powi(2)).sum::<f64>() / self.tail.len() as f64).sqrt()
        };
        let m = Metrics {
            time_to_station_s: settled(self.last_off[0]),
            time_in_band_s: settled(self.last_off[1]),
            t_lat5_s: self.t_lat5_s,
            min_lat_sep_alongside_ft: self.min_alongside,
            min_clearance_ft: self.min_clearance_ft,
            rms_lat_err_ft: rms(&|r| r.lat_err_ft),
            rms_long_err_ft: rms(&|r| r.long_err_ft),
            rms_rudder_rate_deg_s: rms(&|r| r.rudder_rate_deg_s),
            max_rudder_deg: self.max_rudder_deg,
            max_speed_kn: self.max_speed_kn,
            collision,
        };
        let mut rows = self.plot;
        if let Some(l) = self.last {
            if rows.last().is_none_or(|r| r.step != l.step) {
                rows.push(l);
            }
        }
        (m, rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::config::load_scenario;

    // The metrics as they were computed before the tracker, every row kept:
    // the oracle the tracker must equal bit for bit.
    /// The separations averaged over [`STATION_WINDOW_S`] centred on each row
    /// (fewer rows at the ends of the run), by running sums.
    fn centred_means(rows: &[Row]) -> Vec<(f64, f64)> {
        let n = rows.len();
        if n == 0 {
            return vec![];
        }
        let dt = if n > 1 {
            (rows[n - 1].t_s - rows[0].t_s) / (n - 1) as f64
        } else {
            1.0
        };
        let half = (0.5 * STATION_WINDOW_S / dt.max(1e-9)).round() as usize;
        let mut cl = vec![0.0; n + 1];
        let mut ct = vec![0.0; n + 1];
        for (i, r) in rows.iter().enumerate() {
            cl[i + 1] = cl[i] + r.sep_long_ft;
            ct[i + 1] = ct[i] + r.sep_lat_ft;
        }
        (0..n)
            .map(|i| {
                let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
                let k = (b - a) as f64;
                ((cl[b] - cl[a]) / k, (ct[b] - ct[a]) / k)
            })
            .collect()
    }

    fn metrics_batch(rows: &[Row], s: &ResolvedScenario, collision: Option<Collision>) -> Metrics {
        let st = &s.scenario.station;
        let (station_long_ft, station_lat_ft) = (st.sep_long_ft, st.sep_lat_ft);
        let side = if station_lat_ft < 0.0 { -1.0 } else { 1.0 };
        let alongside_ft = 0.5 * (s.hull.principal.length_ft + s.supply_hull.principal.length_ft);
        let means = centred_means(rows);
        // The start of the last stretch of rows whose mean position is within
        // (long, lat) of station and stays so to the end.
        let settled = |long_tol: f64, lat_tol: f64| {
            if collision.is_some() {
                return None;
            }
            let on = |m: &(f64, f64)| {
                (m.0 - station_long_ft).abs() <= long_tol && (m.1 - station_lat_ft).abs() <= lat_tol
            };
            match means.iter().rposition(|m| !on(m)) {
                None => rows.first().map(|r| r.t_s),
                Some(i) if i + 1 < rows.len() => Some(rows[i + 1].t_s),
                Some(_) => None,
            }
        };
        let cr = &s.scenario.criteria;
        let time_to_station_s = settled(STATION_LONG_TOL_FT, STATION_LAT_TOL_FT);
        let time_in_band_s = settled(cr.long_band_ft, cr.lat_band_ft);
        let t_lat5_s = rows
            .iter()
            .find(|r| (r.sep_lat_ft - station_lat_ft).abs() <= STATION_LAT_TOL_FT)
            .map(|r| r.t_s);
        let min_lat_sep_alongside_ft = rows
            .iter()
            .filter(|r| r.sep_long_ft.abs() < alongside_ft)
            .map(|r| side * r.sep_lat_ft)
            .reduce(f64::min);
        let t_end = rows.last().map(|r| r.t_s).unwrap_or(0.0);
        let window: Vec<&Row> = rows
            .iter()
            .filter(|r| r.t_s > t_end - RMS_WINDOW_S)
            .collect();
        let rms = |f: &dyn Fn(&Row) -> f64| {
            if window.is_empty() {
                return f64::NAN;
            }
            (window.iter().map(|r| f(r).powi(2)).sum::<f64>() / window.len() as f64).sqrt()
        };
        Metrics {
            time_to_station_s,
            time_in_band_s,
            t_lat5_s,
            min_lat_sep_alongside_ft,
            min_clearance_ft: rows
                .iter()
                .map(|r| r.clearance_ft)
                .fold(f64::INFINITY, f64::min),
            rms_lat_err_ft: rms(&|r| r.sep_lat_ft - station_lat_ft),
            rms_long_err_ft: rms(&|r| r.sep_long_ft - station_long_ft),
            // The rate by differences between neighbouring rows (0 for the first).
            rms_rudder_rate_deg_s: {
                let rates: Vec<f64> = rows
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| r.t_s > t_end - RMS_WINDOW_S)
                    .map(|(i, r)| match i {
                        0 => 0.0,
                        _ => (r.rudder_deg - rows[i - 1].rudder_deg) / (r.t_s - rows[i - 1].t_s),
                    })
                    .collect();
                (rates.iter().map(|x| x * x).sum::<f64>() / rates.len().max(1) as f64).sqrt()
            },
            max_rudder_deg: rows.iter().map(|r| r.rudder_deg.abs()).fold(0.0, f64::max),
            max_speed_kn: rows
                .iter()
                .map(|r| r.speed_kn)
                .fold(f64::NEG_INFINITY, f64::max),
            collision,
        }
    }

    fn scenario() -> ResolvedScenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-calm.toml");
        load_scenario(&p, None, None).unwrap()
    }

    fn row(t: f64, long: f64, lat: f64) -> Row {
        Row {
            t_s: t,
            step: (t * 20.0) as u64,
            sep_long_ft: long,
            sep_lat_ft: lat,
            meas_long_ft: long,
            meas_lat_ft: lat,
            rudder_deg: 0.0,
            rudder_cmd_deg: 0.0,
            speed_kn: 14.0,
            speed_cmd_kn: 14.0,
            heading_deg: 0.0,
            rel_heading_deg: 0.0,
            station_keeping: false,
            clearance_ft: lat.abs(),
            north_ft: long,
            east_ft: lat,
        }
    }

    /// Rows every 0.05 s from t0 to t1 of a constant position.
    fn hold(t0: f64, t1: f64, long: f64, lat: f64) -> Vec<Row> {
        let n = ((t1 - t0) / 0.05).round() as usize;
        (0..n)
            .map(|k| row(t0 + k as f64 * 0.05, long, lat))
            .collect()
    }

    #[test]
    fn time_to_station_is_the_start_of_the_final_stretch_on_station_averaged_over_60_s() {
        let s = scenario();
        // Lateral 150 ft until t = 100 s, then on station (130 ft) to 300 s.
        // The mean over [t - 30, t + 30] is 150 - 20 f with f the share of
        // the window past 100 s; it is within 5 ft of 130 once f >= 3/4,
        // i.e. from t = 100 - 30 + 45 = 115 s.
        let mut rows = hold(0.0, 100.0, 0.0, 150.0);
        rows.extend(hold(100.0, 300.0, 0.0, 130.0));
        let m = metrics(&rows, &s, None);
        let t = m.time_to_station_s.unwrap();
        assert!((t - 115.0).abs() < 0.06, "{t}");
        // A wave-frequency swing of +-6 ft (period 8 s) on station does not
        // break it; the instantaneous band would.
        let mut rows = hold(0.0, 100.0, 0.0, 150.0);
        rows.extend((0..4000).map(|k| {
            let t = 100.0 + k as f64 * 0.05;
            row(
                t,
                0.0,
                130.0 + 6.0 * (2.0 * std::f64::consts::PI * t / 8.0).sin(),
            )
        }));
        assert!(metrics(&rows, &s, None).time_to_station_s.is_some());
        assert_eq!(m.t_lat5_s, Some(100.0));
    }

    #[test]
    fn never_on_station_at_the_end_gives_none_and_a_collision_too() {
        let s = scenario();
        let mut rows = hold(0.0, 100.0, 0.0, 130.0);
        rows.extend(hold(100.0, 200.0, 0.0, 150.0));
        assert_eq!(metrics(&rows, &s, None).time_to_station_s, None);
        let rows = hold(0.0, 100.0, 0.0, 130.0);
        let m = metrics(&rows, &s, Some(touching(99.0)));
        assert_eq!(m.time_to_station_s, None);
        assert!(!verdict(&m, &s).passed);
        assert!(verdict(&m, &s)
            .limiting
            .unwrap()
            .contains("collision at t = 99.0 s"));
    }

    #[test]
    fn rms_is_over_the_last_200_s_only_and_alongside_is_where_the_hulls_overlap() {
        let s = scenario();
        // 0..=400 s: lateral error 10 ft before t = 200, 3 ft after.
        let rows: Vec<Row> = (0..=400)
            .map(|t| row(t as f64, 0.0, if t <= 200 { 140.0 } else { 133.0 }))
            .collect();
        let m = metrics(&rows, &s, None);
        assert!((m.rms_lat_err_ft - 3.0).abs() < 1e-12);
        assert_eq!(m.rms_long_err_ft, 0.0);
        // The hulls overlap while |long| < (409.315 + 677.5)/2 = 543.4 ft:
        // a pass at 50 ft lateral 600 ft astern is not alongside, at 500 it is.
        let rows = vec![
            row(0.0, -600.0, 50.0),
            row(1.0, -500.0, 90.0),
            row(2.0, 0.0, 130.0),
        ];
        assert_eq!(
            metrics(&rows, &s, None).min_lat_sep_alongside_ft,
            Some(90.0)
        );
        // A station to port counts separation to port.
        let mut p = s.clone();
        p.scenario.station.sep_lat_ft = -130.0;
        let rows = vec![row(0.0, -100.0, -120.0), row(1.0, 0.0, 10.0)];
        assert_eq!(
            metrics(&rows, &p, None).min_lat_sep_alongside_ft,
            Some(-10.0)
        );
    }

    /// A run's rows, bit for bit as the batch computation gives them, for
    /// runs that end on station, off it, early (collision) and short.
    #[test]
    fn the_tracker_gives_the_batch_metrics_bit_for_bit() {
        let s = scenario();
        let mut r = crate::InProcess::new(&s).unwrap();
        let o = crate::Observer::new(&s);
        let rows: Vec<Row> = (0..=s.steps())
            .map(|_| o.row(1, r.step().unwrap()))
            .collect();
        // A wavy synthetic run too: on and off station, several times.
        let wavy: Vec<Row> = (0..30_000)
            .map(|k| {
                let t = k as f64 * 0.05;
                let mut r = row(t, 8.0 * (t / 37.0).sin(), 130.0 + 9.0 * (t / 53.0).cos());
                r.rudder_deg = 5.0 * (t / 11.0).sin();
                r
            })
            .collect();
        for rows in [
            &rows[..],
            &rows[..1],
            &rows[..700],
            &wavy[..],
            &wavy[..12_345],
        ] {
            for col in [None, Some(touching(1.0))] {
                let a = metrics_batch(rows, &s, col.clone());
                let b = metrics(rows, &s, col);
                let bits = |m: &Metrics| {
                    let mut v = vec![
                        m.min_clearance_ft,
                        m.rms_lat_err_ft,
                        m.rms_long_err_ft,
                        m.rms_rudder_rate_deg_s,
                        m.max_rudder_deg,
                        m.max_speed_kn,
                    ];
                    v.extend(
                        [
                            m.time_to_station_s,
                            m.time_in_band_s,
                            m.t_lat5_s,
                            m.min_lat_sep_alongside_ft,
                        ]
                        .map(|x| x.unwrap_or(-1e300)),
                    );
                    v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                };
                assert_eq!(bits(&a), bits(&b), "{} rows: {a:?} vs {b:?}", rows.len());
            }
        }
        assert!(metrics(&wavy, &s, None).time_in_band_s.is_some());
    }

    #[test]
    fn rms_rudder_rate_of_a_sinusoid_is_amplitude_times_frequency_over_root_two() {
        // delta = A sin(w t): delta' = A w cos(w t), RMS A w / sqrt(2) over
        // whole periods (the 200 s window holds 10 periods of 20 s).
        let s = scenario();
        let (a_deg, w) = (6.0, 2.0 * std::f64::consts::PI / 20.0);
        let rows: Vec<Row> = (0..=8_000)
            .map(|k| {
                let t = k as f64 * 0.05;
                let mut r = row(t, 0.0, 130.0);
                r.rudder_deg = a_deg * (w * t).sin();
                r
            })
            .collect();
        let got = metrics(&rows, &s, None).rms_rudder_rate_deg_s;
        let want = a_deg * w / 2f64.sqrt();
        // Differences over 0.05 s: sinc(w dt/2) = 1 - 4e-5 of the true rate.
        assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
    }

    #[test]
    fn the_tracker_keeps_bounded_rows_for_the_plots() {
        let s = scenario();
        let mut t = Tracker::new(&s);
        for k in 0..200_001u64 {
            let mut r = row(k as f64 * 0.05, 0.0, 130.0);
            r.step = k;
            t.push(r);
        }
        assert_eq!(t.rows(), 200_001);
        // The windows held: 60 s of running sums, 200 s of errors.
        assert!(t.ring.len() <= 2 * 600 + 2, "{}", t.ring.len());
        assert!(t.tail.len() <= 4001, "{}", t.tail.len());
        let (_, rows) = t.finish(None);
        assert!(rows.len() <= MAX_PLOT_ROWS + 1, "{}", rows.len());
        assert!(rows.len() > MAX_PLOT_ROWS / 2, "{}", rows.len());
        // Evenly spaced, from the first step to the last.
        assert_eq!(rows[0].step, 0);
        assert_eq!(rows.last().unwrap().step, 200_000);
        let d = rows[1].step - rows[0].step;
        assert!(rows
            .windows(2)
            .take(rows.len() - 2)
            .all(|w| w[1].step - w[0].step == d));
    }

    /// A collision at `t_s` (where it was does not enter the metrics).
    fn touching(t_s: f64) -> Collision {
        let at = Position {
            north_ft: 0.0,
            east_ft: 0.0,
            heading_deg: 0.0,
        };
        Collision {
            t_s,
            step: (t_s * 20.0) as u64,
            a: "receiver".into(),
            b: "supply".into(),
            sep_long_ft: 0.0,
            sep_lat_ft: 0.0,
            rel_heading_deg: 0.0,
            receiver: at,
            supply: at,
        }
    }

    #[test]
    fn the_observer_measures_clearance_from_both_outlines() {
        // Parallel, 130 ft between centrelines, with the widest station of
        // RDS-2010 (55.05 ft, 43.468 ft abaft midships) abreast the oiler's
        // midships (97.5 ft): 130 - 55.05/2 - 97.5/2.
        let s = scenario();
        let o = crate::Observer::new(&s);
        let mut out = [unrep_msgs::StepOutputs::default(); 2];
        out[1].plant.x_north_ft = 43.468;
        out[1].plant.y_east_ft = 130.0;
        let c = o.clearance(0, 1, &out);
        assert!((c - (130.0 - 55.05 / 2.0 - 97.5 / 2.0)).abs() < 1e-6, "{c}");
        assert_eq!(o.row(1, &out).clearance_ft, c, "the row's is the pair's");
    }
}
