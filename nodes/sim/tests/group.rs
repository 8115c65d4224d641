//! Issue 24: a replenishment group in process, against numbers worked out
//! another way: the two-ship run it must reduce to (bit for bit), its
//! mirror image, the interaction moment on the control ship by brute-force
//! quadrature of Tuck & Newman's integrals, and the acceptance figures of
//! unrep-group.
#![allow(clippy::too_many_lines)]

use std::path::{Path, PathBuf};
use unrep_msgs::{Profile, ResolvedScenario};
use unrep_sim::{run_inproc as run_group, InProcess as GroupRun};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A shipped scenario's text with its hull paths made absolute.
fn text(name: &str) -> String {
    let hulls = root().join("config/hulls").canonicalize().unwrap();
    std::fs::read_to_string(root().join(format!("config/scenarios/{name}.toml")))
        .unwrap()
        .replace("\"../hulls/", &format!("\"{}/", hulls.display()))
}

fn load(dir: &Path, name: &str, body: &str) -> ResolvedScenario {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, body).unwrap();
    unrep_sim::load_scenario(&p, None, None).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The oiler and one receiver that starts and keeps station as the two-ship
/// scenario's receiving ship does.
const PAIR: &str = r#"
[[ship]]
name = "oiler"
role = "control"
kinematic = KINEMATIC

[[ship]]
name = "receiver"
role = "receiver"
start = { sep_long_ft = -3000.0, sep_lat_ft = 0.0 }
station = { side = "starboard", sep_lat_ft = 130.0 }
"#;

/// [`PAIR`] with the oiler a plant and the receiver starting in its lane
/// (astern of its station, at its lateral separation).
fn alongside_pair() -> String {
    PAIR.replace("KINEMATIC", "false").replace(
        "sep_long_ft = -3000.0, sep_lat_ft = 0.0",
        "sep_long_ft = -2400.0, sep_lat_ft = 130.0",
    )
}

#[test]
fn one_receiver_and_a_kinematic_control_ship_are_the_two_ship_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    for (scenario, profile, kinematic) in [
        ("unrep-full", "corrected", true),
        ("unrep-full", "corrected", false),
        ("unrep-full", "thesis-1996", true),
        ("unrep-noise", "corrected", true),
    ] {
        let base = text(scenario).replace(
            "profile = \"thesis-1996\"",
            &format!("profile = \"{profile}\""),
        );
        let two = load(
            dir.path(),
            "two",
            &format!("{base}\n[supply]\nkinematic = {kinematic}\n"),
        );
        let group = load(
            dir.path(),
            "group",
            &format!(
                "{base}\n{}",
                PAIR.replace("KINEMATIC", &kinematic.to_string())
            ),
        );
        assert_eq!(group.profile().name(), profile);
        assert_eq!(two.ships[0].kinematic, kinematic);
        assert_eq!(
            run_group(&group).unwrap().state_hash,
            run_group(&two).unwrap().state_hash,
            "{scenario} {profile} (kinematic {kinematic}): the group of two is not the two-ship run"
        );
    }
}

/// Mirrors a group's receivers to port.
fn mirrored(body: &str) -> String {
    body.replace("side = \"starboard\"", "side = \"port\"")
        .replace("sep_lat_ft = 130.0", "sep_lat_ft = -130.0")
}

#[test]
fn a_receiver_to_port_in_the_mirrored_scenario_has_the_mirrored_run() {
    let dir = tempfile::tempdir().unwrap();
    // Head wind and seas (symmetric about the course), no noise.
    let base = text("unrep-full")
        .replace("profile = \"thesis-1996\"", "profile = \"corrected\"")
        .replace(
            "position_variance_ft2 = 20.0",
            "position_variance_ft2 = 0.0",
        )
        .replace("duration_s = 900.0", "duration_s = 600.0");
    let body = format!("{base}\n{}", alongside_pair());
    let stbd = load(dir.path(), "stbd", &body);
    let port = load(dir.path(), "port", &mirrored(&body));
    assert_eq!(
        port.ships[1].spec.station.as_ref().unwrap().sep_lat_ft,
        -130.0
    );
    let (mut a, mut b) = (GroupRun::new(&stbd).unwrap(), GroupRun::new(&port).unwrap());
    let mut worst = 0.0f64;
    for _ in 0..=stbd.steps() {
        a.step().unwrap();
        b.step().unwrap();
        for (x, y) in a.last().iter().zip(b.last()) {
            let (p, q) = (&x.plant, &y.plant);
            for (u, v) in [
                (p.x_north_ft, q.x_north_ft),
                (p.y_east_ft, -q.y_east_ft),
                (p.heading_rad, -q.heading_rad),
                (p.surge_fps, q.surge_fps),
                (p.sway_fps, -q.sway_fps),
                (p.yaw_rate_rad_s, -q.yaw_rate_rad_s),
                (p.rudder_deg, -q.rudder_deg),
                (x.sensor.sep_lat_ft, -y.sensor.sep_lat_ft),
                (
                    x.disturbance.venturi_n_nd * 1e6,
                    -y.disturbance.venturi_n_nd * 1e6,
                ),
            ] {
                worst = worst.max((u - v).abs());
            }
        }
    }
    // The receiver did come alongside and the oiler carried rudder: the
    // comparison is of a run that does something.
    let last = a.last();
    assert!(
        (last[1].sensor.sep_lat_ft - 130.0).abs() < 10.0,
        "{}",
        last[1].sensor.sep_lat_ft
    );
    assert!(
        last[0].plant.rudder_deg.abs() > 0.01,
        "{}",
        last[0].plant.rudder_deg
    );
    assert!(worst < 1e-9, "mirror images differ by {worst}");
}

/// dS/dx of a station table (stern to bow), piecewise linear.
fn area_at(x_ft: &[f64], area: &[f64], x: f64) -> f64 {
    // x_ft from bow to stern (decreasing); zero outside the hull.
    let n = x_ft.len();
    if x > x_ft[0] || x < x_ft[n - 1] {
        return 0.0;
    }
    let j = (1..n).find(|&j| x_ft[j] <= x).unwrap_or(n - 1);
    let t = (x - x_ft[j]) / (x_ft[j - 1] - x_ft[j]);
    area[j] + t * (area[j - 1] - area[j])
}

/// The yaw moment on ship 1 (sections x1, S1, a22 per unit length) from
/// ship 2's sources (stations x2, S2), ship 1 at (stagger s, lateral eta) of
/// ship 2, by brute force: Tuck & Newman's (1974) integrals as docs/model.md
/// writes them, w(X) = -(U2 eta / 2 pi) int S2'(xi) / r^3 dxi with S2'
/// by central differences on a fine grid, w' by a central difference in X,
/// N = -rho U1 int x S1 w' dx + U1 int a22 w dx by the trapezoid rule.
#[allow(clippy::too_many_arguments)]
fn brute_force_yaw_lbf_ft(
    x1: &[f64],
    s1: &[f64],
    a22: &[f64],
    x2: &[f64],
    s2: &[f64],
    s: f64,
    eta: f64,
    u1: f64,
    u2: f64,
    rho: f64,
) -> f64 {
    let n_xi = 20_000;
    let (lo, hi) = (x2[x2.len() - 1], x2[0]);
    let dxi = (hi - lo) / n_xi as f64;
    let w = |xx: f64| {
        let mut acc = 0.0;
        for k in 0..=n_xi {
            let xi = lo + k as f64 * dxi;
            // Inside the hull only: a transom's step to zero area is no
            // source of the slender body's outer flow (the closed form has
            // none either; docs/model.md "Interaction").
            let h = 1e-3;
            let (a, b) = ((xi - h).max(lo + 1e-9), (xi + h).min(hi - 1e-9));
            let ds = (area_at(x2, s2, b) - area_at(x2, s2, a)) / (b - a);
            let r2 = (xx - xi).powi(2) + eta * eta;
            let weight = if k == 0 || k == n_xi { 0.5 } else { 1.0 };
            acc += weight * ds / (r2 * r2.sqrt()) * dxi;
        }
        -(u2 * eta / (2.0 * std::f64::consts::PI)) * acc
    };
    let n_x = 800;
    let (lo1, hi1) = (x1[x1.len() - 1], x1[0]);
    let dx = (hi1 - lo1) / n_x as f64;
    let mut n = 0.0;
    for k in 0..=n_x {
        let x = lo1 + k as f64 * dx;
        let xx = x + s;
        let h = 0.5;
        let dw = (w(xx + h) - w(xx - h)) / (2.0 * h);
        let weight = if k == 0 || k == n_x { 0.5 } else { 1.0 };
        let sa = area_at(x1, s1, x);
        let a = area_at(x1, a22, x);
        n += weight * dx * (-rho * u1 * x * sa * dw + u1 * a * w(xx));
    }
    n
}

#[test]
fn the_control_ship_carries_rudder_against_the_interaction_moment_computed_by_brute_force() {
    let dir = tempfile::tempdir().unwrap();
    // Calm water, no noise: only the receiver acts on the oiler.
    let base = text("unrep-calm").replace("profile = \"thesis-1996\"", "profile = \"corrected\"");
    let body = format!("{base}\n[venturi]\nenabled = true\n{}", alongside_pair());
    let s = load(dir.path(), "pair", &body);
    assert!(s.scenario.venturi.enabled);
    let rec = run_group(&s).unwrap();
    let oiler = &rec.ships[0];
    let steady = oiler.steady.expect("a steady window");
    let receiver = rec.ships[1].station.as_ref().unwrap();
    assert!(receiver.rms_lat_err_ft < 5.0, "{receiver:?}");
    // The mean relative position over the window: the receiver's last rows.
    let rows = &rec.rows[1];
    let tail: Vec<_> = rows.iter().filter(|r| r.t_s >= steady.from_s).collect();
    let mean = |f: &dyn Fn(&unrep_sim::Row) -> f64| {
        tail.iter().map(|r| f(r)).sum::<f64>() / tail.len() as f64
    };
    let (long_r, lat_r) = (mean(&|r| r.sep_long_ft), mean(&|r| r.sep_lat_ft));
    let (oil, rds) = (s.ships[0].plant_hull(), s.ships[1].plant_hull());
    let d = unrep_plant::derive(oil, Profile::Corrected);
    let form = unrep_plant::hullform::HullForm::receiver(oil);
    // a22 per section (stern to bow in the form; the table is bow to stern).
    let a22_form = unrep_plant::derive::sway_added_mass_slug_ft(oil, &d, &form);
    let a22: Vec<f64> = oil
        .stations
        .x_ft
        .iter()
        .map(|x| a22_form[form.sections.iter().position(|sec| sec.x_ft == *x).unwrap()])
        .collect();
    let u = 14.0 * unrep_msgs::config::FPS_PER_KN;
    // The oiler relative to the receiver: the other way round.
    let n = brute_force_yaw_lbf_ft(
        &oil.stations.x_ft,
        &oil.stations.section_area_ft2,
        &a22,
        &rds.stations.x_ft,
        &rds.stations.section_area_ft2,
        -long_r,
        -lat_r,
        u,
        u,
        d.rho,
    );
    // The model's closed form at the same position agrees with the brute force.
    let model = unrep_disturbance::interaction::Interaction::new(
        &form,
        &a22_form,
        &unrep_plant::hullform::HullForm::supply(&unrep_msgs::config::SupplyHull::from(rds)),
        d.rho,
    )
    .loads(-long_r, -lat_r, u, u);
    eprintln!(
        "at ({long_r:.1}, {lat_r:.1}) ft: model {} lbf ft, brute force {n} lbf ft; mean over the window {} lbf ft, rudder {} deg",
        model.n_lbf_ft, steady.mean_interaction_yaw_lbf_ft, steady.mean_rudder_deg
    );
    let rel = (model.n_lbf_ft - n).abs() / n.abs();
    assert!(
        rel < 0.01,
        "model {} against brute force {n} lbf ft",
        model.n_lbf_ft
    );
    // Balance: positive rudder turns to port; a moment to starboard (N > 0)
    // is held with rudder to port.
    assert!(n.abs() > 1e4, "a moment worth holding: {n} lbf ft");
    assert_eq!(
        steady.mean_rudder_deg.signum(),
        n.signum(),
        "rudder {} deg against {n} lbf ft",
        steady.mean_rudder_deg
    );
    assert!(oiler.max_heading_err_deg.unwrap() < 1.0, "{oiler:?}");
}

#[test]
fn unrep_group_meets_its_figures() {
    let s = unrep_sim::load_scenario(
        &root().join("config/scenarios/unrep-group.toml"),
        None,
        None,
    )
    .unwrap();
    let rec = run_group(&s).unwrap();
    assert!(rec.collision.is_none());
    assert_eq!(rec.ships.len(), 4);
    for sh in &rec.ships {
        match sh.role {
            unrep_msgs::config::Role::Receiver => {
                let m = sh.station.as_ref().unwrap();
                assert!(
                    m.rms_lat_err_ft <= 5.0,
                    "{}: RMS {}",
                    sh.name,
                    m.rms_lat_err_ft
                );
                let closest = m.min_lat_sep_alongside_ft.unwrap();
                assert!(
                    closest >= 130.0 - 30.0,
                    "{}: {closest} ft alongside",
                    sh.name
                );
                assert!(m.time_to_station_s.is_some(), "{} ends on station", sh.name);
            }
            unrep_msgs::config::Role::Lifeguard => {
                assert!(sh.max_range_err_yd.unwrap() <= 50.0, "{sh:?}");
            }
            unrep_msgs::config::Role::Control => {
                assert!(sh.max_heading_err_steady_deg.unwrap() <= 1.0, "{sh:?}");
                assert!(sh.max_heading_err_deg.unwrap() <= 1.5, "{sh:?}");
            }
        }
    }
    for p in &rec.pairs {
        assert!(
            p.min_clearance_ft >= 20.0,
            "{} - {}: {}",
            p.a,
            p.b,
            p.min_clearance_ft
        );
    }
    // The course was changed: the oiler ends on the new course.
    let mut g = GroupRun::new(&s).unwrap();
    for _ in 0..=s.steps() {
        g.step().unwrap();
    }
    let h = g.last()[0].plant.heading_rad.to_degrees();
    assert!((h - 5.0).abs() < 0.5, "oiler heading {h} deg at the end");
}

#[test]
fn a_breakaway_opens_to_200_ft_without_closing_in() {
    let dir = tempfile::tempdir().unwrap();
    let body = text("unrep-group").replace(
        "[[group.course_change]]\nat_s = 600.0\ncourse_deg = 5.0\n",
        "[group.breakaway]\nat_s = 600.0\nships = [\"starboard\", \"port\"]\n",
    );
    assert!(body.contains("[group.breakaway]"));
    let s = load(dir.path(), "breakaway", &body);
    let rec = run_group(&s).unwrap();
    for name in ["starboard", "port"] {
        let sh = rec.ships.iter().find(|x| x.name == name).unwrap();
        let b = sh.breakaway.expect("broke away");
        let t = b.time_to_safe_s.expect("reached 200 ft");
        // docs/group.md: within 90 s of the order (NWP 4-01.4 leaves the
        // time to the ship; the bound is ours).
        assert!(t <= 90.0, "{name}: {t} s");
        assert!(b.min_lat_sep_ft >= 130.0 - 30.0, "{name}: {b:?}");
    }
    assert!(rec.collision.is_none());
}

/// How a course change was sailed: the oiler's largest heading past the
/// final course (its overshoot), each receiver's last time off station by
/// more than 3 ft, and the run's record.
struct Turn {
    overshoot_deg: f64,
    last_off_3ft_s: Vec<(String, f64)>,
    rec: unrep_sim::RunRecord,
}

/// Runs `s` step by step, watching from `from_s` on: the oiler's heading
/// against `final_deg` (on the side the change turned to) and each
/// receiver's true lateral separation against its station.
fn sail_turn(s: &ResolvedScenario, from_s: f64, final_deg: f64, turn_sign: f64) -> Turn {
    let mut obs = unrep_sim::Observer::new(s);
    let control = s.control_index();
    let receivers: Vec<(usize, f64)> = (0..s.ships.len())
        .filter(|&i| s.ships[i].role() == unrep_msgs::config::Role::Receiver)
        .map(|i| {
            (
                i,
                unrep_sim::ships::member_view(s, i)
                    .scenario
                    .station
                    .sep_lat_ft,
            )
        })
        .collect();
    let mut overshoot_deg = f64::NEG_INFINITY;
    let mut last_off = vec![0.0; receivers.len()];
    let rec = unrep_sim::run_observed(s, |_, out| {
        obs.see(out);
        let t = out[control].plant.time.t_s();
        if t < from_s {
            return;
        }
        let h = out[control].plant.heading_rad.to_degrees();
        overshoot_deg = overshoot_deg.max(turn_sign * (h - final_deg));
        for (j, &(i, station)) in receivers.iter().enumerate() {
            if (obs.row(i, out).sep_lat_ft - station).abs() > 3.0 {
                last_off[j] = t;
            }
        }
    })
    .unwrap();
    Turn {
        overshoot_deg,
        last_off_3ft_s: receivers
            .iter()
            .zip(last_off)
            .map(|(&(i, _), t)| (s.ships[i].name().to_string(), t))
            .collect(),
        rec,
    }
}

/// Issue 30: a 5 deg course change sailed without ringing. The change's
/// end is worked out here from the plan (a minimum-jerk turn whose peak
/// rate is `turn_rate_deg_s`: 1.875 x 5 / 0.1 = 93.75 s, docs/group.md).
#[test]
fn a_five_degree_course_change_ends_without_overshoot_and_the_receivers_settle() {
    let s = unrep_sim::load_scenario(
        &root().join("config/scenarios/unrep-group.toml"),
        None,
        None,
    )
    .unwrap();
    let end_s = 600.0 + 1.875 * 5.0 / 0.1;
    let turn = sail_turn(&s, 600.0, 5.0, 1.0);
    assert!(
        turn.overshoot_deg <= 0.5,
        "overshoot {} deg",
        turn.overshoot_deg
    );
    for (name, t) in &turn.last_off_3ft_s {
        assert!(
            *t <= end_s + 120.0,
            "{name}: off station by 3 ft at {t} s (the change ends at {end_s} s)"
        );
    }
    assert!(turn.rec.collision.is_none());
}

/// Issue 30: two 5 deg steps, at 600 s and 700 s: every receiver's RMS
/// lateral error (the criterion's window, the last 200 s) within 5 ft.
#[test]
fn two_five_degree_steps_keep_every_receiver_within_the_rms_criterion() {
    let dir = tempfile::tempdir().unwrap();
    let body = text("unrep-group").replace(
        "[[group.course_change]]\nat_s = 600.0\ncourse_deg = 5.0\n",
        "[[group.course_change]]\nat_s = 600.0\ncourse_deg = 5.0\n\n\
         [[group.course_change]]\nat_s = 700.0\ncourse_deg = 10.0\n",
    );
    assert!(body.contains("course_deg = 10.0"));
    let s = load(dir.path(), "two-steps", &body);
    let turn = sail_turn(&s, 700.0, 10.0, 1.0);
    assert!(turn.rec.collision.is_none());
    for sh in &turn.rec.ships {
        if let (unrep_msgs::config::Role::Receiver, Some(m)) = (sh.role, &sh.station) {
            assert!(
                m.rms_lat_err_ft <= 5.0,
                "{}: RMS {} ft",
                sh.name,
                m.rms_lat_err_ft
            );
        }
    }
}
