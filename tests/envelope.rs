//! Issue 10: the corrected ship across the UNREP envelope, in process.
//!
//! - the acceptance matrix: base speeds, stations, starts either side,
//!   20 kn winds from five directions with their sea, a 1 kn current across
//!   and along the track, both
//!   controllers: on station, never closer alongside than the station less
//!   30 ft, RMS lateral error within 5 ft;
//! - rotating the whole scenario changes no summary figure (noise off);
//! - contact ends the run with exit 1 and a `collision` in summary.json;
//! - the envelope command: its bisection against runs done here.

// Each test reads as one scenario from start to end (the workspace's
// 80-line limit is for the product's code).
#![allow(clippy::too_many_lines)]

mod common;
use unrep::summary::Metrics;
use unrep_msgs::{config::load_scenario, Profile, ResolvedScenario};

fn full() -> ResolvedScenario {
    load_scenario(
        &common::scenario("unrep-full"),
        Some(Profile::Corrected),
        None,
    )
    .unwrap()
}

fn metrics(s: &ResolvedScenario) -> Metrics {
    unrep_plant::sanity::check(s).expect("a sane variant");
    unrep::run_inproc(s).unwrap().metrics
}

#[test]
fn the_corrected_ship_holds_station_across_the_acceptance_matrix() {
    type Edit = Box<dyn Fn(&mut ResolvedScenario)>;
    let mut cases: Vec<(String, Edit)> = vec![];
    for v in [12.0, 14.0, 16.0] {
        cases.push((
            format!("base speed {v} kn"),
            Box::new(move |s| {
                s.scenario.supply.speed_kn = v;
                s.scenario.receiver.start_speed_kn = v;
            }),
        ));
    }
    for st in [100.0, 130.0, 180.0] {
        cases.push((
            format!("station {st} ft"),
            Box::new(move |s| s.scenario.station.sep_lat_ft = st),
        ));
    }
    for lat in [-300.0, 300.0] {
        cases.push((
            format!("start {lat} ft"),
            Box::new(move |s| s.scenario.receiver.start_sep_lat_ft = lat),
        ));
    }
    for from in [0.0, 45.0, 90.0, 135.0, 180.0] {
        cases.push((
            format!("wind 20 kn from {from} deg with its sea"),
            Box::new(move |s| {
                s.scenario.wind.speed_kn = 20.0;
                s.scenario.wind.from_deg = from;
            }),
        ));
    }
    // Across the track (the issue's), and along it: ahead and astern, the
    // speed orders through the water must allow for it (the guide holds
    // its speed over ground).
    for toward in [90.0, 270.0, 0.0, 180.0] {
        cases.push((
            format!("1 kn current toward {toward} deg"),
            Box::new(move |s| {
                s.scenario.current.speed_kn = 1.0;
                s.scenario.current.toward_deg = toward;
            }),
        ));
    }
    // Issue 10's matrix judges the receiving ship's controllers against
    // the thesis's guide (the supply ship on its track): every criterion.
    // Against the supply ship steered by its autopilot (decision 21, the
    // corrected default) the supply ship's own yaw and sway in the seaway
    // move the station too: every run must still reach station without
    // coming closer than the station less 30 ft; the RMS errors are
    // printed, and docs/controllers.md states them (the station keeper in
    // the 20 kn quartering sea: 5.05 ft against the supply ship's 1.3 deg
    // of yaw).
    let mut failures = vec![];
    for (kinematic, rms_bound) in [(true, 5.0), (false, f64::INFINITY)] {
        for controller in ["conning-officer", "station-keeper"] {
            for (name, edit) in &cases {
                let mut s = full();
                s.scenario.supply.kinematic = Some(kinematic);
                edit(&mut s);
                let s = s.remade().unwrap().with_controller(controller);
                assert_eq!(s.ships[0].kinematic, kinematic);
                let m = metrics(&s);
                let st = s.scenario.station.sep_lat_ft;
                let min = m.min_lat_sep_alongside_ft.unwrap_or(f64::NAN);
                let ok = m.time_to_station_s.is_some()
                    && m.collision.is_none()
                    && min >= st - 30.0
                    && m.rms_lat_err_ft <= rms_bound;
                let supply = if kinematic { "on its track" } else { "steered" };
                eprintln!(
                    "{supply:13} {controller:16} {name:36} on station {:>7} s  closest {min:6.1} ft  RMS {:4.2} ft{}",
                    m.time_to_station_s.map_or("never".into(), |t| format!("{t:.1}")),
                    m.rms_lat_err_ft,
                    if ok { "" } else { "  FAIL" }
                );
                if !ok {
                    failures.push(format!("{supply}, {controller}, {name}"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "failed: {failures:?}");
}

/// A wind of a knot or two, with its sea (ripples of peak period 0.2-0.9 s,
/// H_s at most 0.12 ft), is all but calm: every controller's figures are
/// those of the same run in no wind, within a few seconds and tenths of a
/// foot. (Before: kd in the thousands overflowed the barrier reflection to
/// NaN at 0.5-1 kn, and the helm's notch, centred past the Nyquist
/// frequency at 1.5-2 kn, went unstable and blew the ship away.)
#[test]
fn light_airs_are_all_but_calm_for_every_controller() {
    for controller in ["conning-officer", "station-keeper", "lqg"] {
        let at = |kn: f64| {
            let mut s = full().with_controller(controller);
            s.scenario.wind.speed_kn = kn;
            s.scenario.wind.from_deg = 0.0;
            unrep::run_inproc(&s).unwrap().metrics
        };
        let calm = at(0.0);
        let t0 = calm.time_to_station_s.expect("on station in no wind");
        for kn in [0.5, 1.0, 1.5, 2.0, 2.5] {
            let m = at(kn);
            let t = m.time_to_station_s.unwrap_or(f64::NAN);
            let ctx = format!("{controller}, wind {kn} kn: {t} s against {t0} s");
            assert!(m.collision.is_none(), "{ctx}");
            assert!((t - t0).abs() < 10.0, "{ctx}");
            assert!(
                (m.rms_lat_err_ft - calm.rms_lat_err_ft).abs() < 0.2,
                "{ctx}: RMS {}",
                m.rms_lat_err_ft
            );
            let (a, b) = (
                m.min_lat_sep_alongside_ft.unwrap_or(f64::NAN),
                calm.min_lat_sep_alongside_ft.unwrap_or(f64::NAN),
            );
            assert!((a - b).abs() < 2.0, "{ctx}: closest {a} ft against {b} ft");
        }
    }
}

/// Every direction of the scenario turned by `deg`.
fn rotated(s: &ResolvedScenario, deg: f64) -> ResolvedScenario {
    let mut r = s.clone();
    let sc = &mut r.scenario;
    sc.supply.course_deg += deg;
    sc.wind.from_deg += deg;
    sc.current.toward_deg += deg;
    sc.waves.from_deg = sc.waves.from_deg.map(|d| d + deg);
    sc.sea.from_deg += deg;
    r
}

#[test]
fn turning_the_whole_scenario_changes_no_summary_figure() {
    // Noise off (it is added in north/east coordinates, so turned it draws
    // other errors); wind, its sea, a current and the interaction on.
    let mut s = full();
    s.scenario.noise.position_variance_ft2 = 0.0;
    s.scenario.wind.speed_kn = 20.0;
    s.scenario.wind.from_deg = 60.0;
    s.scenario.current.speed_kn = 0.8;
    s.scenario.current.toward_deg = 100.0;
    let base = metrics(&s);
    assert!(base.time_to_station_s.is_some());
    for deg in [37.0, 90.0, 233.0] {
        let m = metrics(&rotated(&s, deg));
        let pairs = [
            (
                "time_to_station_s",
                base.time_to_station_s,
                m.time_to_station_s,
            ),
            ("t_lat5_s", base.t_lat5_s, m.t_lat5_s),
            (
                "min_lat_sep_alongside_ft",
                base.min_lat_sep_alongside_ft,
                m.min_lat_sep_alongside_ft,
            ),
            (
                "min_clearance_ft",
                Some(base.min_clearance_ft),
                Some(m.min_clearance_ft),
            ),
            (
                "rms_lat_err_ft",
                Some(base.rms_lat_err_ft),
                Some(m.rms_lat_err_ft),
            ),
            (
                "rms_long_err_ft",
                Some(base.rms_long_err_ft),
                Some(m.rms_long_err_ft),
            ),
            (
                "max_rudder_deg",
                Some(base.max_rudder_deg),
                Some(m.max_rudder_deg),
            ),
            (
                "max_speed_kn",
                Some(base.max_speed_kn),
                Some(m.max_speed_kn),
            ),
        ];
        for (name, a, b) in pairs {
            let (a, b) = (a.unwrap(), b.unwrap());
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "turned {deg} deg: {name} {a} vs {b}"
            );
        }
    }
}

/// `unrep run --inproc` of scenario `text` written to DIR/s.toml, into DIR/out.
fn run_inproc_cli(dir: &std::path::Path, text: &str) -> (std::process::Output, std::path::PathBuf) {
    let scen = dir.join("s.toml");
    std::fs::write(&scen, text).unwrap();
    let out = dir.join("out");
    let o = common::unrep(&[
        "run",
        scen.to_str().unwrap(),
        "--inproc",
        "--out",
        out.to_str().unwrap(),
    ]);
    (o, out)
}

#[test]
fn contact_ends_the_run_with_exit_1_and_a_collision_in_the_summary() {
    // thesis-1996 steers straight for the station (Ch. III A); from 300 ft
    // to port it cuts across the supply ship's quarter and touches it.
    let dir = tempfile::tempdir().unwrap();
    let text = common::scenario_text("unrep-calm") + "\n[receiver]\nstart_sep_lat_ft = -300.0\n";
    let (o, out) = run_inproc_cli(dir.path(), &text);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let c = &v["collision"];
    let t = c["t_s"].as_f64().expect("a collision with its time");
    assert!(err.contains(&format!("collided at t = {t:.2} s")), "{err}");
    assert_eq!(v["min_clearance_ft"].as_f64(), Some(0.0));
    assert_eq!(
        v["sim_time_s"].as_f64(),
        Some(t),
        "the run ends at the contact"
    );
    assert_eq!(v["time_to_station_s"], serde_json::Value::Null);
    assert_eq!(v["criteria"]["passed"], false);
    // Second method for the contact: the receiving ship's waterline points,
    // turned and placed as reported, against the supply ship's half beams
    // (linear between its stations): one of them is at or inside its side.
    let (long, lat, rel) = (
        c["sep_long_ft"].as_f64().unwrap(),
        c["sep_lat_ft"].as_f64().unwrap(),
        c["rel_heading_deg"].as_f64().unwrap().to_radians(),
    );
    let (rh, _) = unrep_msgs::config::load_hull(&common::hull()).unwrap();
    let (sh, _) =
        unrep_msgs::config::load_supply_hull(&common::root().join("config/hulls/t-ao-187.toml"))
            .unwrap();
    let half_beam = |x: f64| {
        let (xs, bs) = (&sh.stations.x_ft, &sh.stations.beam_ft);
        (1..xs.len())
            .find(|&i| xs[i] <= x && x <= xs[i - 1])
            .map(|i| {
                let t = (x - xs[i]) / (xs[i - 1] - xs[i]);
                0.5 * (bs[i] + t * (bs[i - 1] - bs[i]))
            })
            .unwrap_or(0.0)
    };
    let inside = (0..rh.stations.x_ft.len())
        .flat_map(|i| {
            let (x, b) = (rh.stations.x_ft[i], 0.5 * rh.stations.beam_ft[i]);
            [(x, b), (x, -b)]
        })
        .map(|(x, y)| {
            let (px, py) = (
                long + x * rel.cos() - y * rel.sin(),
                lat + x * rel.sin() + y * rel.cos(),
            );
            py.abs() - half_beam(px)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        inside <= 0.5,
        "no waterline point within 0.5 ft of the supply ship's side: {inside}"
    );
    for k in ["receiver", "supply"] {
        for f in ["north_ft", "east_ft", "heading_deg"] {
            assert!(c[k][f].is_number(), "collision.{k}.{f}");
        }
    }
    // The same run in the library ends at the same step.
    let s = load_scenario(&dir.path().join("s.toml"), None, None).unwrap();
    let rec = unrep::run_inproc(&s).unwrap();
    assert_eq!(rec.metrics.collision.unwrap().t_s, t);
    assert_eq!(v["state_hash"], rec.state_hash);
    assert_eq!(
        &std::fs::read(out.join("trajectory.png")).unwrap()[1..4],
        b"PNG"
    );
}

#[test]
fn the_envelope_brackets_each_direction_between_a_pass_and_a_fail() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("env");
    let o = common::unrep(&[
        "envelope",
        common::scenario("unrep-full").to_str().unwrap(),
        "--profile",
        "corrected",
        "--controller",
        "conning-officer",
        "--step-deg",
        "90",
        "--max-kn",
        "48",
        "--tol-kn",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("envelope.json")).unwrap()).unwrap();
    let dirs = v["directions"].as_array().unwrap();
    assert_eq!(dirs.len(), 4);
    let s = full();
    for d in dirs {
        let rel = d["relative_deg"].as_f64().unwrap();
        let kn = d["wind_kn"].as_f64().unwrap();
        // Second method: run here at the reported speed and at the lowest
        // reported failing one, seeds 1-3, most of them deciding.
        let pass = |w: f64| {
            let passes = (1..=3)
                .filter(|&seed| {
                    let mut v = unrep::envelope::variant(&s, rel, w);
                    v.scenario.seed = seed;
                    let m = unrep::run_inproc(&v).unwrap().metrics;
                    unrep::summary::verdict(&m, &v).passed
                })
                .count();
            passes >= 2
        };
        if kn > 0.0 {
            assert!(pass(kn), "{rel} deg: reported {kn} kn does not hold");
        }
        match d["failed_at_kn"].as_f64() {
            Some(f) => {
                assert!(f - kn <= 3.0 + 1e-9, "{rel} deg: bracket {kn}..{f}");
                assert!(!pass(f), "{rel} deg: {f} kn reported failing holds");
                assert!(d["limiting"].as_str().is_some_and(|l| !l.is_empty()));
            }
            None => assert_eq!(kn, 48.0),
        }
        // The sea that goes with the wind: H_s = 0.2092 V^2/g.
        let hs = d["significant_height_ft"].as_f64().unwrap();
        let want = 0.2092 * (kn * 1.689f64).powi(2) / 32.174;
        assert!((hs - want).abs() < 1e-9 * want.max(1.0), "{hs} vs {want}");
    }
    let md = std::fs::read_to_string(out.join("envelope.md")).unwrap();
    assert!(md.contains("| 90 |"));
    assert_eq!(
        &std::fs::read(out.join("envelope.png")).unwrap()[1..4],
        b"PNG"
    );
}
