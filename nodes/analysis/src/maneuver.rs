//! Standard maneuvering trials on the plant alone (no controller): turning
//! circle, zig-zag, and the IMO MSC.137(76) criteria (shared/notes/ship-anchors.md §3).
//!
//! The engine holds the torque that trims the approach speed; the rudder
//! order is stepped as the trial prescribes and the rudder servo (Eq. 16)
//! moves the rudder at its rate limit. Positive rudder turns to port; the
//! trials turn to starboard first (negative rudder), as is usual.

use crate::plots::{self, Chart, Series};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use unrep_msgs::{
    config::{self, AnyHull, Hull, MmgHull, FPS_PER_KN},
    geo::M_PER_FT,
    Command, Node, Profile, ShipState, SimTime,
};
use unrep_plant::mmg::MmgPlant;
use unrep_plant::{Derivatives, Plant, PlantInput};

/// The ship a trial steers: the thesis's plant on a hull of offsets, or an
/// MMG hull (nodes/plant/src/mmg.rs).
#[derive(Debug, Clone, Copy)]
pub enum Ship<'a> {
    Thesis(&'a Hull, Profile),
    Mmg(&'a MmgHull),
}

impl Ship<'_> {
    /// L [ft]: the thesis's length, or the MMG set's L_pp.
    pub fn length_ft(&self) -> f64 {
        match self {
            Ship::Thesis(h, _) => h.principal.length_ft,
            Ship::Mmg(h) => h.mmg.length_m / M_PER_FT,
        }
    }

    /// The model's name in reports: the thesis's profile, or `mmg`.
    pub fn model(&self) -> String {
        match self {
            Ship::Thesis(_, p) => p.to_string(),
            Ship::Mmg(_) => "mmg".into(),
        }
    }

    /// The speed a trial starts from unless told [kn]: the CLI's 14 kn for
    /// a hull of offsets (RDS-2010's nominal speed), an MMG set's approach speed.
    pub fn default_speed_kn(&self) -> f64 {
        match self {
            Ship::Thesis(..) => 14.0,
            Ship::Mmg(h) => h.mmg.approach_speed_m_s / M_PER_FT / FPS_PER_KN,
        }
    }
}

/// A loaded hull file as the ship of a trial.
pub fn ship_of(h: &AnyHull, profile: Profile) -> Ship<'_> {
    match h {
        AnyHull::Thesis(h) => Ship::Thesis(h, profile),
        AnyHull::Mmg(h) => Ship::Mmg(h),
    }
}

/// Base step of the trials [s].
pub const TRIAL_DT_S: f64 = 0.05;

pub enum Kind {
    Turning { rudder_deg: f64 },
    Zigzag { angle_deg: f64 },
    Imo,
}

pub struct Args {
    pub kind: Kind,
    pub hull: PathBuf,
    /// The approach speed [kn]; `None`: the ship's default ([`Ship::default_speed_kn`]).
    pub speed_kn: Option<f64>,
    pub profile: Profile,
    pub json: bool,
    pub out: Option<PathBuf>,
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Config(#[from] config::ConfigError),
    #[error(transparent)]
    Other(#[from] anyhow::Error),
}

/// A trial's time history.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub t_s: f64,
    /// Along the original course [ft].
    pub along_ft: f64,
    /// Across the original course, to starboard + [ft].
    pub across_ft: f64,
    /// Heading change from the original course, to starboard + [deg] (unwrapped).
    pub heading_change_deg: f64,
    pub rudder_deg: f64,
    pub speed_kn: f64,
    /// Path length travelled [ft].
    pub travelled_ft: f64,
    /// Yaw rate, to starboard + [deg/s].
    pub yaw_rate_deg_s: f64,
    /// Drift angle at midships beta = atan2(-v, u), positive when the ship
    /// moves to port of its heading (as in a turn to starboard) [deg].
    pub drift_deg: f64,
}

/// A trial's plant: the state after each step, in the thesis's units.
enum TrialPlant {
    Thesis(Box<Plant>, f64),
    Mmg(Box<MmgPlant>),
}

impl TrialPlant {
    fn new(ship: Ship, speed_kn: f64) -> anyhow::Result<TrialPlant> {
        let u0 = speed_kn * FPS_PER_KN;
        Ok(match ship {
            Ship::Thesis(hull, profile) => {
                let initial = ShipState {
                    surge_fps: u0,
                    ..ShipState::default()
                };
                let plant = Plant::build(hull, profile, TRIAL_DT_S, initial);
                let torque = plant.trim_torque_lbf_ft();
                TrialPlant::Thesis(Box::new(plant), torque)
            }
            Ship::Mmg(h) => TrialPlant::Mmg(Box::new(
                MmgPlant::at_speed(&h.mmg, u0 * M_PER_FT, TRIAL_DT_S)
                    .map_err(anyhow::Error::msg)?,
            )),
        })
    }

    /// Steps with the rudder ordered to `rudder_cmd_deg` (positive to port):
    /// the state after the step, in the thesis's units and signs (an MMG
    /// ship's rudder turned to positive-to-port, its revolutions as the shaft's).
    fn step(&mut self, time: SimTime, rudder_cmd_deg: f64) -> anyhow::Result<ShipState> {
        match self {
            TrialPlant::Thesis(plant, torque) => plant
                .step(
                    time,
                    &PlantInput {
                        command: Command {
                            rudder_cmd_deg,
                            torque_cmd_lbf_ft: *torque,
                            ..Command::default()
                        },
                        disturbance: Default::default(),
                    },
                )
                .map_err(anyhow::Error::from),
            TrialPlant::Mmg(p) => {
                let st = p.step(rudder_cmd_deg).map_err(anyhow::Error::msg)?;
                Ok(ShipState {
                    time,
                    x_north_ft: st.x_m / M_PER_FT,
                    y_east_ft: st.y_m / M_PER_FT,
                    heading_rad: st.psi_rad,
                    surge_fps: st.u_m_s / M_PER_FT,
                    sway_fps: st.v_m_s / M_PER_FT,
                    yaw_rate_rad_s: st.r_rad_s,
                    rudder_deg: -st.delta_rad.to_degrees(),
                    shaft_rps: p.n_rps,
                })
            }
        }
    }
}

/// Steps a plant with a rudder order chosen from the latest sample.
fn simulate(
    ship: Ship,
    speed_kn: f64,
    max_t_s: f64,
    mut order: impl FnMut(&Sample) -> Option<f64>,
) -> anyhow::Result<Vec<Sample>> {
    let mut plant = TrialPlant::new(ship, speed_kn)?;
    let mut out = Vec::new();
    let mut travelled = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    let mut rudder_cmd = 0.0;
    let steps = (max_t_s / TRIAL_DT_S).round() as u64;
    for k in 0..=steps {
        let time = SimTime {
            step: k,
            t_ns: (k as f64 * TRIAL_DT_S * 1e9).round() as i64,
        };
        let st = plant.step(time, rudder_cmd)?;
        let (x, y) = (st.x_north_ft, st.y_east_ft);
        if let Some(p) = prev {
            travelled += (x - p.0).hypot(y - p.1);
        }
        prev = Some((x, y));
        let s = Sample {
            t_s: time.t_s(),
            along_ft: x,
            across_ft: y,
            heading_change_deg: st.heading_rad.to_degrees(),
            rudder_deg: st.rudder_deg,
            speed_kn: st.surge_fps / FPS_PER_KN,
            travelled_ft: travelled,
            yaw_rate_deg_s: st.yaw_rate_rad_s.to_degrees(),
            drift_deg: (-st.sway_fps).atan2(st.surge_fps).to_degrees(),
        };
        out.push(s);
        match order(&s) {
            Some(r) => rudder_cmd = r,
            None => break,
        }
    }
    Ok(out)
}

/// Linear interpolation of `f` at the first sample where |heading change| crosses `deg`.
fn at_heading(samples: &[Sample], deg: f64, f: impl Fn(&Sample) -> f64) -> Option<f64> {
    samples.windows(2).find_map(|w| {
        let (a, b) = (w[0].heading_change_deg.abs(), w[1].heading_change_deg.abs());
        if a < deg && b >= deg {
            let t = (deg - a) / (b - a);
            Some(f(&w[0]) + t * (f(&w[1]) - f(&w[0])))
        } else {
            None
        }
    })
}

#[derive(Debug, Clone, Serialize)]
pub struct Turning {
    /// The model: the thesis's profile, or `mmg`.
    pub profile: String,
    pub rudder_deg: f64,
    pub speed_kn: f64,
    pub length_ft: f64,
    pub advance_ft: Option<f64>,
    pub advance_l: Option<f64>,
    pub transfer_ft: Option<f64>,
    pub transfer_l: Option<f64>,
    pub tactical_diameter_ft: Option<f64>,
    pub tactical_diameter_l: Option<f64>,
    pub steady_turning_diameter_ft: Option<f64>,
    pub steady_turning_diameter_l: Option<f64>,
    /// Speed once the turn is steady [kn].
    pub steady_speed_kn: f64,
    #[serde(skip)]
    pub samples: Vec<Sample>,
}

/// Turning circle with `rudder_deg` (the sign chooses the side; the geometry is reported unsigned).
pub fn turning(ship: Ship, rudder_deg: f64, speed_kn: f64) -> anyhow::Result<Turning> {
    // Turn to starboard for a positive request (negative rudder, positive = port).
    let order = -rudder_deg;
    let samples = simulate(ship, speed_kn, 3600.0, |s| {
        (s.heading_change_deg.abs() < 720.0).then_some(order)
    })?;
    let l = ship.length_ft();
    let advance = at_heading(&samples, 90.0, |s| s.along_ft);
    let transfer = at_heading(&samples, 90.0, |s| s.across_ft.abs());
    let tactical = at_heading(&samples, 180.0, |s| s.across_ft.abs());
    // Steady diameter: the span across the last full circle (heading change 360-720 deg).
    let last: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.heading_change_deg.abs() >= 360.0)
        .collect();
    let steady = if last.len() > 2 && last.last().unwrap().heading_change_deg.abs() >= 719.0 {
        let (lo, hi) = last
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s.across_ft), hi.max(s.across_ft))
            });
        Some(hi - lo)
    } else {
        None
    };
    Ok(Turning {
        profile: ship.model(),
        rudder_deg,
        speed_kn,
        length_ft: l,
        advance_ft: advance,
        advance_l: advance.map(|v| v / l),
        transfer_ft: transfer,
        transfer_l: transfer.map(|v| v / l),
        tactical_diameter_ft: tactical,
        tactical_diameter_l: tactical.map(|v| v / l),
        steady_turning_diameter_ft: steady,
        steady_turning_diameter_l: steady.map(|v| v / l),
        steady_speed_kn: samples.last().map(|s| s.speed_kn).unwrap_or(f64::NAN),
        samples,
    })
}

#[derive(Debug, Clone, Serialize)]
pub struct Zigzag {
    /// The model: the thesis's profile, or `mmg`.
    pub profile: String,
    pub angle_deg: f64,
    pub speed_kn: f64,
    pub first_overshoot_deg: Option<f64>,
    pub second_overshoot_deg: Option<f64>,
    /// Path length travelled when the heading had changed by `angle_deg` (first execute) [ft].
    pub travelled_at_first_execute_ft: Option<f64>,
    pub travelled_at_first_execute_l: Option<f64>,
    #[serde(skip)]
    pub samples: Vec<Sample>,
}

/// Zig-zag `angle`/`angle`: rudder to starboard, counter-rudder each time the
/// heading has changed by `angle` to that side; overshoots after the 2nd and 3rd executes.
pub fn zigzag(ship: Ship, angle_deg: f64, speed_kn: f64) -> anyhow::Result<Zigzag> {
    let a = angle_deg.abs();
    // To starboard first for a positive angle, to port for a negative one:
    // `side` mirrors the heading and the orders.
    let side = if angle_deg < 0.0 { -1.0 } else { 1.0 };
    // executes: 0 = first (starboard rudder), 1 = after +a heading, 2 = after -a heading
    let mut executes = 0;
    let mut peak1 = f64::NEG_INFINITY;
    let mut peak2 = f64::INFINITY;
    let mut done = false;
    let samples = simulate(ship, speed_kn, 1800.0, |s| {
        let h = side * s.heading_change_deg;
        match executes {
            0 if h >= a => executes = 1,
            1 => {
                peak1 = peak1.max(h);
                if h <= -a {
                    executes = 2;
                }
            }
            2 => {
                peak2 = peak2.min(h);
                if h > peak2 + 1e-9 && h > -a {
                    done = true;
                }
            }
            _ => {}
        }
        if done {
            return None;
        }
        Some(
            side * match executes {
                0 => -a,
                1 => a,
                _ => -a,
            },
        )
    })?;
    let travelled = at_heading(&samples, a, |s| s.travelled_ft);
    let l = ship.length_ft();
    Ok(Zigzag {
        profile: ship.model(),
        angle_deg,
        speed_kn,
        first_overshoot_deg: (executes >= 2).then_some(peak1 - a),
        second_overshoot_deg: done.then_some(-peak2 - a),
        travelled_at_first_execute_ft: travelled,
        travelled_at_first_execute_l: travelled.map(|v| v / l),
        samples,
    })
}

/// One IMO criterion.
#[derive(Debug, Clone, Serialize)]
pub struct Criterion {
    pub name: String,
    pub value: Option<f64>,
    pub limit: f64,
    pub unit: String,
    /// limit - value (positive = inside the limit).
    pub margin: Option<f64>,
    /// true = pass, false = fail, null = not evaluated.
    pub pass: Option<bool>,
    pub note: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Imo {
    /// The model: the thesis's profile, or `mmg`.
    pub profile: String,
    pub speed_kn: f64,
    /// L/V [s] (L in ft, V in ft/s; the ratio is the same in m and m/s).
    pub l_over_v_s: f64,
    pub criteria: Vec<Criterion>,
    pub all_pass: bool,
}

/// MSC.137(76) §5.3.3.1: 10/10 first overshoot limit for L/V [deg].
pub fn limit_10_10_first(l_over_v: f64) -> f64 {
    if l_over_v < 10.0 {
        10.0
    } else if l_over_v >= 30.0 {
        20.0
    } else {
        5.0 + 0.5 * l_over_v
    }
}

/// MSC.137(76) §5.3.3.2: 10/10 second overshoot limit for L/V [deg].
pub fn limit_10_10_second(l_over_v: f64) -> f64 {
    if l_over_v < 10.0 {
        25.0
    } else if l_over_v >= 30.0 {
        40.0
    } else {
        17.5 + 0.75 * l_over_v
    }
}

fn criterion(name: &str, value: Option<f64>, limit: f64, unit: &str, note: &str) -> Criterion {
    Criterion {
        name: name.into(),
        value,
        limit,
        unit: unit.into(),
        margin: value.map(|v| limit - v),
        pass: value.map(|v| v <= limit),
        note: note.into(),
    }
}

/// Every criterion of MSC.137(76) §5.3 the model can evaluate.
pub fn imo(ship: Ship, speed_kn: f64) -> anyhow::Result<(Imo, Turning, Zigzag, Zigzag, Zigzag)> {
    let l = ship.length_ft();
    let lv = l / (speed_kn * FPS_PER_KN);
    let t = turning(ship, 35.0, speed_kn)?;
    let z10 = zigzag(ship, 10.0, speed_kn)?;
    let z20 = zigzag(ship, 20.0, speed_kn)?;
    // Initial turning: 10 deg rudder, distance travelled at 10 deg heading change.
    let init = zigzag(ship, 10.0, speed_kn)?;
    let mut criteria = vec![
        criterion(
            "turning: advance (35 deg rudder)",
            t.advance_l,
            4.5,
            "L",
            "§5.3.1",
        ),
        criterion(
            "turning: tactical diameter (35 deg rudder)",
            t.tactical_diameter_l,
            5.0,
            "L",
            "§5.3.1",
        ),
        criterion(
            "initial turning: distance travelled at 10 deg heading change (10 deg rudder)",
            init.travelled_at_first_execute_l,
            2.5,
            "L",
            "§5.3.2",
        ),
        criterion(
            "10/10 zig-zag: first overshoot",
            z10.first_overshoot_deg,
            limit_10_10_first(lv),
            "deg",
            "§5.3.3.1, limit from L/V",
        ),
        criterion(
            "10/10 zig-zag: second overshoot",
            z10.second_overshoot_deg,
            limit_10_10_second(lv),
            "deg",
            "§5.3.3.2, limit from L/V",
        ),
        criterion(
            "20/20 zig-zag: first overshoot",
            z20.first_overshoot_deg,
            25.0,
            "deg",
            "§5.3.3.3",
        ),
    ];
    criteria.push(Criterion {
        name: "stopping: track reach (full astern)".into(),
        value: None,
        limit: 15.0,
        unit: "L".into(),
        margin: None,
        pass: None,
        note: match ship {
            Ship::Thesis(..) => "§5.3.4: not evaluated; the engine model (Eqs. 10-15, torque table) has no astern torque",
            Ship::Mmg(_) => "§5.3.4: not evaluated; the MMG set's K_T(J) is for ahead revolutions only",
        }
        .into(),
    });
    let all_pass = criteria.iter().all(|c| c.pass != Some(false));
    Ok((
        Imo {
            profile: ship.model(),
            speed_kn,
            l_over_v_s: lv,
            criteria,
            all_pass,
        },
        t,
        z10,
        z20,
        init,
    ))
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    v.map(|x| format!("{x:.prec$}"))
        .unwrap_or_else(|| "n/a".into())
}

fn plot_turning(dir: &std::path::Path, t: &Turning) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let title = format!(
        "Turning circle, {} deg rudder, {:.2} kn ({})",
        t.rudder_deg, t.speed_kn, t.profile
    );
    plots::draw(
        &dir.join("turning.png"),
        &Chart {
            title: &title,
            x_label: "transfer, to starboard [ft]",
            y_label: "advance, along the original course [ft]",
            series: vec![Series {
                label: "track of midships",
                points: t
                    .samples
                    .iter()
                    .map(|s| (s.across_ft, s.along_ft))
                    .collect(),
                color: plots::BLUE_,
            }],
            hlines: vec![],
            equal_aspect: true,
        },
        900,
        900,
    )?;
    plot_history(dir, "turning", &title, &t.samples)
}

/// A trial's drift angle and yaw rate against time (the time histories a
/// tank reports beside the track): `{stem}-drift.png`, `{stem}-yaw-rate.png`.
fn plot_history(
    dir: &std::path::Path,
    stem: &str,
    title: &str,
    samples: &[Sample],
) -> anyhow::Result<()> {
    let series = |f: fn(&Sample) -> f64| samples.iter().map(|s| (s.t_s, f(s))).collect::<Vec<_>>();
    for (name, label, points, color) in [
        (
            "drift",
            "drift angle at midships, beta [deg]",
            series(|s| s.drift_deg),
            plots::BLUE_,
        ),
        (
            "yaw-rate",
            "yaw rate, starboard + [deg/s]",
            series(|s| s.yaw_rate_deg_s),
            plots::ORANGE_,
        ),
    ] {
        plots::draw(
            &dir.join(format!("{stem}-{name}.png")),
            &Chart {
                title,
                x_label: "time [s]",
                y_label: label,
                series: vec![Series {
                    label,
                    points,
                    color,
                }],
                hlines: vec![],
                equal_aspect: false,
            },
            1000,
            400,
        )?;
    }
    Ok(())
}

fn plot_zigzag(dir: &std::path::Path, z: &Zigzag) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let title = format!(
        "{0}/{0} zig-zag, {1:.2} kn ({2})",
        z.angle_deg, z.speed_kn, z.profile
    );
    plots::draw(
        &dir.join(format!("zigzag-{}.png", z.angle_deg)),
        &Chart {
            title: &title,
            x_label: "time [s]",
            y_label: "[deg]",
            series: vec![
                Series {
                    label: "heading change, starboard +",
                    points: z
                        .samples
                        .iter()
                        .map(|s| (s.t_s, s.heading_change_deg))
                        .collect(),
                    color: plots::BLUE_,
                },
                Series {
                    label: "rudder, starboard +",
                    points: z.samples.iter().map(|s| (s.t_s, -s.rudder_deg)).collect(),
                    color: plots::ORANGE_,
                },
            ],
            hlines: vec![(z.angle_deg, "execute"), (-z.angle_deg, "execute")],
            equal_aspect: false,
        },
        1000,
        500,
    )?;
    plot_history(dir, &format!("zigzag-{}", z.angle_deg), &title, &z.samples)
}

fn turning_text(t: &Turning) -> String {
    let l = t.length_ft;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "turning circle: {} deg rudder, {:.2} kn, profile {}, L = {l:.1} ft",
        t.rudder_deg, t.speed_kn, t.profile
    );
    for (n, ft, ll) in [
        ("advance", t.advance_ft, t.advance_l),
        ("transfer", t.transfer_ft, t.transfer_l),
        (
            "tactical diameter",
            t.tactical_diameter_ft,
            t.tactical_diameter_l,
        ),
        (
            "steady turning diameter",
            t.steady_turning_diameter_ft,
            t.steady_turning_diameter_l,
        ),
    ] {
        let _ = writeln!(
            s,
            "  {n:<24} {:>10} ft  {:>7} L",
            fmt_opt(ft, 1),
            fmt_opt(ll, 2)
        );
    }
    let _ = writeln!(
        s,
        "  steady speed             {:>10.2} kn",
        t.steady_speed_kn
    );
    s
}

fn zigzag_text(z: &Zigzag) -> String {
    format!(
        "{0}/{0} zig-zag, {1:.2} kn, profile {2}\n  first overshoot   {3} deg\n  second overshoot  {4} deg\n",
        z.angle_deg,
        z.speed_kn,
        z.profile,
        fmt_opt(z.first_overshoot_deg, 2),
        fmt_opt(z.second_overshoot_deg, 2)
    )
}

fn imo_text(r: &Imo) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "IMO MSC.137(76), profile {}, {:.2} kn, L/V = {:.2} s",
        r.profile, r.speed_kn, r.l_over_v_s
    );
    let _ = writeln!(
        s,
        "  {:<78} {:>9} {:>9} {:>9}  verdict",
        "criterion", "value", "limit", "margin"
    );
    for c in &r.criteria {
        let verdict = match c.pass {
            Some(true) => "pass",
            Some(false) => "FAIL",
            None => "n/a",
        };
        let _ = writeln!(
            s,
            "  {:<78} {:>9} {:>9.2} {:>9}  {verdict} ({})",
            format!("{} [{}]", c.name, c.unit),
            fmt_opt(c.value, 2),
            c.limit,
            fmt_opt(c.margin, 2),
            c.note
        );
    }
    s
}

/// The `unrep maneuver` command.
pub fn cli(a: Args) -> Result<(), Error> {
    let hull = config::load_any_hull(&a.hull)?;
    let ship = ship_of(&hull, a.profile);
    let speed_kn = a.speed_kn.unwrap_or_else(|| ship.default_speed_kn());
    if !(speed_kn.is_finite() && speed_kn > 0.0) {
        return Err(Error::Other(anyhow::anyhow!(
            "--speed-kn = {speed_kn}: must be a positive number"
        )));
    }
    let print = |v: &dyn erased::Json, text: String| -> anyhow::Result<()> {
        if a.json {
            println!("{}", v.json()?);
        } else {
            print!("{text}");
        }
        Ok(())
    };
    match a.kind {
        Kind::Turning { rudder_deg } => {
            let t = turning(ship, rudder_deg, speed_kn)?;
            if let Some(d) = &a.out {
                plot_turning(d, &t)?;
            }
            print(&t, turning_text(&t))?;
        }
        Kind::Zigzag { angle_deg } => {
            let z = zigzag(ship, angle_deg, speed_kn)?;
            if let Some(d) = &a.out {
                plot_zigzag(d, &z)?;
            }
            print(&z, zigzag_text(&z))?;
        }
        Kind::Imo => {
            let (r, t, z10, z20, _) = imo(ship, speed_kn)?;
            if let Some(d) = &a.out {
                plot_turning(d, &t)?;
                plot_zigzag(d, &z10)?;
                plot_zigzag(d, &z20)?;
            }
            print(&r, imo_text(&r))?;
        }
    }
    Ok(())
}

mod erased {
    pub trait Json {
        fn json(&self) -> anyhow::Result<String>;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> anyhow::Result<String> {
            Ok(serde_json::to_string_pretty(self)?)
        }
    }
}

/// A text table of the derivatives (`unrep derive` without `--json`).
pub fn derivatives_table(d: &Derivatives) -> String {
    let v = serde_json::to_value(d).unwrap_or_default();
    let mut s = format!("hydrodynamic derivatives, profile {}\n", d.profile);
    if let Some(o) = v.as_object() {
        for (k, val) in o {
            if k == "profile" || k == "Cs" {
                continue;
            }
            let _ = writeln!(s, "  {k:<8} {val}");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imo_overshoot_limits_follow_l_over_v() {
        assert_eq!(limit_10_10_first(5.0), 10.0);
        assert_eq!(limit_10_10_first(20.0), 15.0);
        assert_eq!(limit_10_10_first(30.0), 20.0);
        assert_eq!(limit_10_10_second(5.0), 25.0);
        assert_eq!(limit_10_10_second(20.0), 32.5);
        assert_eq!(limit_10_10_second(40.0), 40.0);
    }
}
