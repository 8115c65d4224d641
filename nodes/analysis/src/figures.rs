//! The figures of a run, every ship but the control ship on each: the
//! trajectory relative to the control ship, lateral and longitudinal
//! separation, rudder and speed against time. A collision is marked with
//! a cross on the trajectory and a vertical line at its time on the others.
//! A two-ship run's receiving ship is drawn as it always was: measured in
//! grey, true in blue, orders in orange.

use crate::plots::{draw, Chart, Series, BLUE_, GREY_, ORANGE_, RED_};
use plotters::style::RGBColor;
use std::path::Path;
use unrep_msgs::ResolvedScenario;
use unrep_sim::{Collision, Row, RunRecord};

/// The colour of the n-th ship drawn (the first as a two-ship run's receiver).
const COLOURS: [RGBColor; 4] = [
    BLUE_,
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// The points `f` makes of every row.
fn pts(rows: &[Row], f: impl Fn(&Row) -> (f64, f64)) -> Vec<(f64, f64)> {
    rows.iter().map(f).collect()
}

/// A ship drawn: its label (empty for a run of one receiver), its rows,
/// its colour, its station (longitudinal, lateral) [ft].
struct Drawn<'a> {
    label: String,
    rows: &'a [Row],
    color: RGBColor,
    station: (f64, f64),
}

impl Drawn<'_> {
    /// `what` named after the ship when there are several.
    fn name(&self, what: &str) -> String {
        if self.label.is_empty() {
            what.to_string()
        } else {
            format!("{} {what}", self.label)
        }
    }
}

/// Every ship with rows, in the run's order.
fn drawn<'a>(s: &ResolvedScenario, rec: &'a RunRecord) -> Vec<Drawn<'a>> {
    let with_rows: Vec<usize> = (0..rec.rows.len())
        .filter(|&i| !rec.rows[i].is_empty())
        .collect();
    let several = with_rows.len() > 1;
    with_rows
        .iter()
        .enumerate()
        .map(|(n, &i)| {
            let st = s.ships[i].spec.station.as_ref();
            Drawn {
                label: if several {
                    s.ships[i].name().to_string()
                } else {
                    String::new()
                },
                rows: &rec.rows[i],
                color: COLOURS[n % COLOURS.len()],
                station: st.map_or((0.0, 0.0), |x| (x.sep_long_ft, x.sep_lat_ft)),
            }
        })
        .collect()
}

/// A vertical line at the collision's time over the range of `f`.
fn marker<'a>(ships: &[Drawn], c: Option<&Collision>, f: impl Fn(&Row) -> f64) -> Vec<Series<'a>> {
    let (lo, hi) = ships
        .iter()
        .flat_map(|d| d.rows.iter().map(&f))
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
    ships: &[Drawn],
    labels: &[String],
    collision: Option<&Collision>,
) -> anyhow::Result<()> {
    let cross = |x: f64, y: f64, r: f64| {
        vec![
            (x - r, y - r),
            (x + r, y + r),
            (x, y),
            (x - r, y + r),
            (x + r, y - r),
        ]
    };
    let control = &s.ships[s.control_index()];
    let half = 0.5 * control.outline.principal.length_ft;
    let mut series = vec![];
    for (d, l) in ships.iter().zip(labels) {
        series.push(Series {
            label: l,
            points: pts(d.rows, |r| (r.sep_lat_ft, r.sep_long_ft)),
            color: d.color,
        });
    }
    for d in ships {
        let (long, lat) = d.station;
        series.push(Series {
            label: "station",
            points: vec![(lat, long - 5.0), (lat, long + 5.0)],
            color: RED_,
        });
    }
    series.push(Series {
        label: "supply ship",
        points: vec![(0.0, -half), (0.0, half)],
        color: GREY_,
    });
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

/// Each ship's ordered and actual values against time.
fn orders<'a>(
    ships: &[Drawn],
    ordered: &'a [String],
    labels: &'a [String],
    o: fn(&Row) -> f64,
    a: fn(&Row) -> f64,
) -> Vec<Series<'a>> {
    paired(ships, (ordered, ORANGE_, o), labels, a)
}

/// Each ship's two curves over time: `first` (its labels, one colour for
/// every ship, what it draws), then `second` in the ship's own colour.
fn paired<'a>(
    ships: &[Drawn],
    first: (&'a [String], RGBColor, fn(&Row) -> f64),
    labels: &'a [String],
    second: fn(&Row) -> f64,
) -> Vec<Series<'a>> {
    let mut v = vec![];
    for (i, d) in ships.iter().enumerate() {
        v.push(Series {
            label: &first.0[i],
            points: pts(d.rows, |r| (r.t_s, (first.2)(r))),
            color: first.1,
        });
        v.push(Series {
            label: &labels[i],
            points: pts(d.rows, |r| (r.t_s, second(r))),
            color: d.color,
        });
    }
    v
}

/// Draws every figure of a run into `dir`.
pub fn plot_run(dir: &Path, s: &ResolvedScenario, rec: &RunRecord) -> anyhow::Result<()> {
    let ships = drawn(s, rec);
    let collision = rec.collision.as_ref();
    let names = |what: &str| ships.iter().map(|d| d.name(what)).collect::<Vec<_>>();
    let (truth, measured) = (
        names(if ships.len() > 1 { "" } else { "true" }),
        names("measured"),
    );
    let truth: Vec<String> = truth.iter().map(|t| t.trim().to_string()).collect();
    let (ordered, rudder, surge) = (names("ordered"), names("rudder"), names("surge speed"));
    trajectory(
        dir,
        s,
        &ships,
        &names(if ships.len() > 1 {
            ""
        } else {
            "receiving ship (true)"
        })
        .iter()
        .map(|t| t.trim().to_string())
        .collect::<Vec<_>>(),
        collision,
    )?;
    let title = |what: &str| format!("{} ({}): {what}", s.scenario.name, s.profile());
    let measured_and_true = |m: fn(&Row) -> f64, t: fn(&Row) -> f64| {
        let mut v = paired(&ships, (&measured, GREY_, m), &truth, t);
        v.extend(marker(&ships, collision, t));
        v
    };
    let stations = |f: fn(&(f64, f64)) -> f64| -> Vec<(f64, &'static str)> {
        ships.iter().map(|d| (f(&d.station), "station")).collect()
    };
    time_chart(
        &dir.join("lateral.png"),
        &title("lateral separation"),
        "lateral separation [ft]",
        measured_and_true(|r| r.meas_lat_ft, |r| r.sep_lat_ft),
        stations(|x| x.1),
    )?;
    time_chart(
        &dir.join("longitudinal.png"),
        &title("longitudinal separation"),
        "longitudinal separation [ft]",
        measured_and_true(|r| r.meas_long_ft, |r| r.sep_long_ft),
        stations(|x| x.0),
    )?;
    time_chart(
        &dir.join("rudder.png"),
        &title("rudder angle"),
        "rudder angle, port + [deg]",
        orders(
            &ships,
            &ordered,
            &rudder,
            |r| r.rudder_cmd_deg,
            |r| r.rudder_deg,
        ),
        vec![],
    )?;
    time_chart(
        &dir.join("speed.png"),
        &title("speed"),
        "speed [kn]",
        orders(&ships, &ordered, &surge, |r| r.speed_cmd_kn, |r| r.speed_kn),
        vec![(s.scenario.supply.speed_kn, "supply ship")],
    )
}
