//! Run metrics (summary.json) from the true trajectory.

use serde::Serialize;
use unrep_msgs::{geometry, Phase, ResolvedScenario, StepOutputs};

/// One row of the recorded run, in the units the plots show.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub t_s: f64,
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
    pub station_keeping: bool,
}

impl Row {
    pub fn from_step(s: &ResolvedScenario, o: &StepOutputs) -> Row {
        let (long, lat) = geometry::true_separation_ft(s, &o.plant);
        Row {
            t_s: o.plant.time.t_s(),
            sep_long_ft: long,
            sep_lat_ft: lat,
            meas_long_ft: o.sensor.sep_long_ft,
            meas_lat_ft: o.sensor.sep_lat_ft,
            rudder_deg: o.plant.rudder_deg,
            rudder_cmd_deg: o.controller.rudder_cmd_deg,
            speed_kn: o.plant.surge_fps / unrep_msgs::config::FPS_PER_KN,
            speed_cmd_kn: o.controller.speed_cmd_kn,
            heading_deg: o.plant.heading_rad.to_degrees(),
            station_keeping: o.controller.phase == Phase::StationKeeping,
        }
    }
}

/// Tolerances of "on station" (issue 2): +-10 ft longitudinal, +-5 ft lateral.
pub const STATION_LONG_TOL_FT: f64 = 10.0;
pub const STATION_LAT_TOL_FT: f64 = 5.0;
/// Window of the RMS errors: the last 200 s.
pub const RMS_WINDOW_S: f64 = 200.0;
/// |longitudinal separation| below which the ships count as alongside [ft].
pub const ALONGSIDE_FT: f64 = 500.0;

/// The metrics of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub time_to_station_s: Option<f64>,
    pub t_lat5_s: Option<f64>,
    pub min_lat_sep_alongside_ft: Option<f64>,
    pub rms_lat_err_ft: f64,
    pub rms_long_err_ft: f64,
    pub max_rudder_deg: f64,
    pub max_speed_kn: f64,
}

/// Computes the metrics of a run against its station.
///
/// - time to station: the earliest time after which the true position stays
///   within the tolerances to the end of the run (None if the last row is off station);
/// - t_lat5: the first time the lateral separation is within 5 ft of station;
/// - min lateral separation while |longitudinal separation| < 500 ft;
/// - RMS errors over the last 200 s; maxima of |rudder| and speed.
pub fn metrics(rows: &[Row], station_long_ft: f64, station_lat_ft: f64) -> Metrics {
    let on = |r: &Row| {
        (r.sep_long_ft - station_long_ft).abs() <= STATION_LONG_TOL_FT
            && (r.sep_lat_ft - station_lat_ft).abs() <= STATION_LAT_TOL_FT
    };
    let time_to_station_s = match rows.iter().rposition(|r| !on(r)) {
        None => rows.first().map(|r| r.t_s),
        Some(i) if i + 1 < rows.len() => Some(rows[i + 1].t_s),
        Some(_) => None,
    };
    let t_lat5_s = rows
        .iter()
        .find(|r| (r.sep_lat_ft - station_lat_ft).abs() <= STATION_LAT_TOL_FT)
        .map(|r| r.t_s);
    let min_lat_sep_alongside_ft = rows
        .iter()
        .filter(|r| r.sep_long_ft.abs() < ALONGSIDE_FT)
        .map(|r| r.sep_lat_ft)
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
        t_lat5_s,
        min_lat_sep_alongside_ft,
        rms_lat_err_ft: rms(&|r| r.sep_lat_ft - station_lat_ft),
        rms_long_err_ft: rms(&|r| r.sep_long_ft - station_long_ft),
        max_rudder_deg: rows.iter().map(|r| r.rudder_deg.abs()).fold(0.0, f64::max),
        max_speed_kn: rows
            .iter()
            .map(|r| r.speed_kn)
            .fold(f64::NEG_INFINITY, f64::max),
    }
}

/// summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub profile: String,
    pub seed: u64,
    pub dt_s: f64,
    pub steps: u64,
    pub sim_time_s: f64,
    pub transport: String,
    #[serde(flatten)]
    pub metrics: Metrics,
    pub state_hash: String,
    pub wall_s: f64,
    /// The processes of a zenoh run (`{node, pid, host}`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub processes: Option<Vec<crate::launcher::Process>>,
    /// The zenoh run id.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
    /// Real-time runs: the pacing factor, the steps that finished after their
    /// wall-clock deadline, and the worst lateness.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overruns: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_lateness_ms: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, long: f64, lat: f64) -> Row {
        Row {
            t_s: t,
            sep_long_ft: long,
            sep_lat_ft: lat,
            meas_long_ft: long,
            meas_lat_ft: lat,
            rudder_deg: 0.0,
            rudder_cmd_deg: 0.0,
            speed_kn: 14.0,
            speed_cmd_kn: 14.0,
            heading_deg: 0.0,
            station_keeping: false,
        }
    }

    #[test]
    fn time_to_station_is_the_start_of_the_final_on_station_stretch() {
        // on at t=1, off at t=2 (lateral 6 ft off), on from t=3 to the end.
        let rows = vec![
            row(0.0, -100.0, 0.0),
            row(1.0, 0.0, 130.0),
            row(2.0, 0.0, 136.0),
            row(3.0, 9.9, 134.9),
            row(4.0, -10.0, 125.0),
        ];
        let m = metrics(&rows, 0.0, 130.0);
        assert_eq!(m.time_to_station_s, Some(3.0));
        assert_eq!(m.t_lat5_s, Some(1.0));
        // alongside rows are those with |long| < 500: all; min lat = 0 at t=0
        assert_eq!(m.min_lat_sep_alongside_ft, Some(0.0));
    }

    #[test]
    fn never_on_station_at_the_end_gives_none() {
        let rows = vec![row(0.0, 0.0, 130.0), row(1.0, 0.0, 140.0)];
        assert_eq!(metrics(&rows, 0.0, 130.0).time_to_station_s, None);
    }

    #[test]
    fn rms_is_over_the_last_200_s_only() {
        // 0..=400 s: lateral error 10 ft before t = 200, 3 ft after.
        let rows: Vec<Row> = (0..=400)
            .map(|t| row(t as f64, 0.0, if t <= 200 { 140.0 } else { 133.0 }))
            .collect();
        let m = metrics(&rows, 0.0, 130.0);
        assert!((m.rms_lat_err_ft - 3.0).abs() < 1e-12);
        assert_eq!(m.rms_long_err_ft, 0.0);
    }
}
