//! The figures of a run: relative trajectory, lateral and longitudinal
//! separation, rudder and speed against time. A collision is marked with a
//! cross on the trajectory and a vertical line at its time on the others.

use crate::plots::{draw, Chart, Series, BLUE_, GREY_, ORANGE_, RED_};
use std::path::Path;
use unrep_msgs::ResolvedScenario;
use unrep_sim::{Collision, Row};

/// The points `f` makes of every row.
fn pts(rows: &[Row], f: impl Fn(&Row) -> (f64, f64)) -> Vec<(f64, f64)> {
    rows.iter().map(f).collect()
}

/// A vertical line at the collision's time over the range of `f`.
fn marker<'a>(rows: &[Row], c: Option<&Collision>, f: impl Fn(&Row) -> f64) -> Vec<Series<'a>> {
    let (lo, hi) = rows
        .iter()
        .map(f)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    c.map(|c| Series {
        label: "collision",
        points: vec![(c.t_s, lo), (c.t_s, hi)],
        color: RED_,
    })
    .into_iter()
    .collect()
}

/// A quantity against time, 1000 x 500.
fn time_chart(
    path: &Path,
    title: &str,
    y_label: &str,
    series: Vec<Series>,
    hlines: Vec<(f64, &str)>,
) -> anyhow::Result<()> {
    let chart = Chart {
        title,
        x_label: "time [s]",
        y_label,
        series,
        hlines,
        equal_aspect: false,
    };
    draw(path, &chart, 1000, 500)
}

fn trajectory(
    dir: &Path,
    s: &ResolvedScenario,
    rows: &[Row],
    collision: Option<&Collision>,
) -> anyhow::Result<()> {
    let st = &s.scenario.station;
    let cross = |x: f64, y: f64, r: f64| {
        vec![
            (x - r, y - r),
            (x + r, y + r),
            (x, y),
            (x - r, y + r),
            (x + r, y - r),
        ]
    };
    let half = 0.5 * s.supply_hull.principal.length_ft;
    let mut series = vec![
        Series {
            label: "receiving ship (true)",
            points: pts(rows, |r| (r.sep_lat_ft, r.sep_long_ft)),
            color: BLUE_,
        },
        Series {
            label: "station",
            points: vec![
                (st.sep_lat_ft, st.sep_long_ft - 5.0),
                (st.sep_lat_ft, st.sep_long_ft + 5.0),
            ],
            color: RED_,
        },
        Series {
            label: "supply ship",
            points: vec![(0.0, -half), (0.0, half)],
            color: GREY_,
        },
    ];
    series.extend(collision.map(|c| Series {
        label: "collision",
        points: cross(c.sep_lat_ft, c.sep_long_ft, 40.0),
        color: RED_,
    }));
    let title = format!("{} ({}): relative trajectory", s.scenario.name, s.profile());
    let chart = Chart {
        title: &title,
        x_label: "lateral separation from supply ship, starboard + [ft]",
        y_label: "longitudinal separation, ahead + [ft]",
        series,
        hlines: vec![],
        equal_aspect: false,
    };
    draw(&dir.join("trajectory.png"), &chart, 800, 900)
}

/// Draws every figure of a run into `dir`.
pub fn plot_run(
    dir: &Path,
    s: &ResolvedScenario,
    rows: &[Row],
    collision: Option<&Collision>,
) -> anyhow::Result<()> {
    trajectory(dir, s, rows, collision)?;
    let title = |what: &str| format!("{} ({}): {what}", s.scenario.name, s.profile());
    let st = &s.scenario.station;
    let measured_and_true = |m: fn(&Row) -> f64, t: fn(&Row) -> f64| {
        let mut v = vec![
            Series {
                label: "measured",
                points: pts(rows, |r| (r.t_s, m(r))),
                color: GREY_,
            },
            Series {
                label: "true",
                points: pts(rows, |r| (r.t_s, t(r))),
                color: BLUE_,
            },
        ];
        v.extend(marker(rows, collision, t));
        v
    };
    let ordered = |label, o: fn(&Row) -> f64, a: fn(&Row) -> f64| {
        vec![
            Series {
                label: "ordered",
                points: pts(rows, |r| (r.t_s, o(r))),
                color: ORANGE_,
            },
            Series {
                label,
                points: pts(rows, |r| (r.t_s, a(r))),
                color: BLUE_,
            },
        ]
    };
    time_chart(
        &dir.join("lateral.png"),
        &title("lateral separation"),
        "lateral separation [ft]",
        measured_and_true(|r| r.meas_lat_ft, |r| r.sep_lat_ft),
        vec![(st.sep_lat_ft, "station")],
    )?;
    time_chart(
        &dir.join("longitudinal.png"),
        &title("longitudinal separation"),
        "longitudinal separation [ft]",
        measured_and_true(|r| r.meas_long_ft, |r| r.sep_long_ft),
        vec![(st.sep_long_ft, "station")],
    )?;
    time_chart(
        &dir.join("rudder.png"),
        &title("rudder angle"),
        "rudder angle, port + [deg]",
        ordered("rudder", |r| r.rudder_cmd_deg, |r| r.rudder_deg),
        vec![],
    )?;
    time_chart(
        &dir.join("speed.png"),
        &title("speed"),
        "speed [kn]",
        ordered("surge speed", |r| r.speed_cmd_kn, |r| r.speed_kn),
        vec![(s.scenario.supply.speed_kn, "supply ship")],
    )
}
