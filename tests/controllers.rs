//! Issue 5: the station keeper against the conning officer on unrep-full,
//! both profiles (in process; the same node code runs over zenoh); issue
//! 16: the LQG against both, seeds 1-20.
//!
//! The LQG must reach station on every seed, hold a mean RMS lateral error
//! at least 30 % below the conning officer's and not above the station
//! keeper's, and never come closer alongside than 100 ft.
//!
//! thesis-1996 keeps issue 5's figures: the station keeper's mean RMS
//! lateral error at most 70 % of the conning officer's. In the corrected
//! profile both controllers share the helm, the lane approach and the
//! lateral damping (issue 10, docs/controllers.md) and what is left of the
//! lateral error is the suction transient, not the measurement noise the
//! station keeper filters: there both must hold station within the
//! scenario's criteria on every seed, and the station keeper may not be worse.

mod common;
use unrep_msgs::{config::load_scenario, Profile};

#[test]
fn station_keeper_and_lqg_beat_the_conning_officer_in_wind_and_seas() {
    for p in [Profile::Thesis1996, Profile::Corrected] {
        let calm = load_scenario(&common::scenario("unrep-calm"), Some(p), None).unwrap();
        let calm_t = unrep::run_inproc(&calm)
            .unwrap()
            .metrics
            .time_to_station_s
            .unwrap();
        let full = load_scenario(&common::scenario("unrep-full"), Some(p), None).unwrap();
        let seeds: Vec<u64> = (1..=20).collect();
        let c = unrep::campaign::run(
            &full,
            &[
                "conning-officer".into(),
                "station-keeper".into(),
                "lqg".into(),
            ],
            &seeds,
        )
        .unwrap();
        let sk: Vec<_> = c
            .runs
            .iter()
            .filter(|r| r.controller == "station-keeper")
            .collect();
        assert_eq!(sk.len(), 20);
        for r in &sk {
            let t = r
                .time_to_station_s
                .unwrap_or_else(|| panic!("{p} seed {}: never on station", r.seed));
            assert!(
                t <= 1.1 * calm_t,
                "{p} seed {}: {t} s vs calm {calm_t} s",
                r.seed
            );
            let min = r.min_lat_sep_alongside_ft.unwrap();
            assert!(min >= 100.0, "{p} seed {}: {min} ft", r.seed);
        }
        let mean = |name: &str| {
            c.rows
                .iter()
                .find(|r| r.controller == name)
                .unwrap()
                .rms_lat_err_ft_mean
        };
        let (co, skm, lqg) = (mean("conning-officer"), mean("station-keeper"), mean("lqg"));
        for r in c.runs.iter().filter(|r| r.controller == "lqg") {
            assert!(
                r.time_to_station_s.is_some(),
                "{p} seed {}: the LQG never on station",
                r.seed
            );
            let min = r.min_lat_sep_alongside_ft.unwrap();
            assert!(min >= 100.0, "{p} seed {}: LQG {min} ft alongside", r.seed);
            assert!(r.rms_rudder_rate_deg_s.is_finite());
        }
        assert!(
            lqg <= 0.7 * co && lqg <= skm,
            "{p}: LQG {lqg:.3} ft, conning officer {co:.3} ft, station keeper {skm:.3} ft"
        );
        let ratio = match p {
            Profile::Thesis1996 => 0.7,
            Profile::Corrected => 1.0,
        };
        assert!(
            skm <= ratio * co,
            "{p}: station keeper {skm:.3} ft vs conning officer {co:.3} ft"
        );
        if p == Profile::Corrected {
            for r in &c.runs {
                assert!(
                    r.rms_lat_err_ft <= full.scenario.criteria.max_rms_lat_err_ft,
                    "{} seed {}: {} ft",
                    r.controller,
                    r.seed,
                    r.rms_lat_err_ft
                );
            }
        }
    }
}

#[test]
fn campaign_command_writes_table_json_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let o = common::unrep(&[
        "campaign",
        common::scenario("unrep-noise").to_str().unwrap(),
        "--seeds",
        "1-2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(v["runs"].as_array().unwrap().len(), 4);
    assert!(std::fs::read_to_string(out.join("campaign.md"))
        .unwrap()
        .contains("| station-keeper | 2/2 |"));
    for f in [
        "campaign-rms-lateral.png",
        "campaign-time-to-station.png",
        "campaign-rudder-rate.png",
    ] {
        assert_eq!(&std::fs::read(out.join(f)).unwrap()[1..4], b"PNG");
    }
}

/// The tactical diameter of RDS-2010 with both rudders' profile area scaled
/// by `pct`, the hull file edited as text (not through the sweep's keys).
fn tactical_diameter_l(pct: f64) -> f64 {
    let text = std::fs::read_to_string(common::hull()).unwrap();
    let edited = text.replace(
        "profile_area_ft2 = 117.4",
        &format!("profile_area_ft2 = {}", 117.4 * pct / 100.0),
    );
    assert_eq!(edited.matches("profile_area_ft2 = ").count(), 3);
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("hull.toml");
    std::fs::write(&f, edited).unwrap();
    let (hull, _) = unrep_msgs::config::load_hull(&f).unwrap();
    let t = unrep::maneuver::turning(
        unrep::maneuver::Ship::Thesis(&hull, Profile::Corrected),
        35.0,
        14.0,
    )
    .unwrap();
    t.tactical_diameter_l.unwrap()
}

/// Issue 16: `unrep sweep` over both rudders' area, 60-140 % in 5 steps,
/// the conning officer and the LQG, seeds 1-5, corrected. Every variant's
/// tactical diameter is that of the hull file edited by hand, every run is
/// there, and the LQG holds station on every variant.
#[test]
fn sweep_over_the_rudder_area_rederives_each_hull_and_runs_every_variant() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = common::unrep(&[
        "sweep",
        common::scenario("unrep-full").to_str().unwrap(),
        "--profile",
        "corrected",
        "--vary",
        "appendage[kind=rudder].profile_area_ft2=60%..140%:5",
        "--controllers",
        "conning-officer,lqg",
        "--seeds",
        "1-5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let variants = v["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 5);
    for (i, var) in variants.iter().enumerate() {
        let pct = 60.0 + 20.0 * i as f64;
        assert_eq!(
            var["values"]["appendage[kind=rudder].profile_area_ft2"].as_f64(),
            Some(pct)
        );
        let td = var["handling"]["tactical_diameter_l"].as_f64().unwrap();
        let want = tactical_diameter_l(pct);
        assert!((td - want).abs() < 1e-9, "{pct} %: {td} L vs {want} L");
        let outcomes = var["outcomes"].as_array().unwrap();
        assert_eq!(outcomes.len(), 2);
        for oc in outcomes {
            assert_eq!(oc["runs"], 5);
        }
        let lqg = &outcomes[1];
        assert_eq!(lqg["controller"], "lqg");
        assert_eq!(lqg["reached"], 5, "{pct} %: {lqg}");
        assert!(lqg["min_lat_sep_alongside_ft_min"].as_f64().unwrap() >= 100.0);
    }
    // Larger rudders: more rudder force per degree, so the 10/10 zig-zag
    // overshoots less (the rudder checks the swing sooner).
    let over: Vec<f64> = variants
        .iter()
        .map(|v| {
            v["handling"]["zigzag_10_first_overshoot_deg"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(over.windows(2).all(|w| w[1] < w[0]), "{over:?}");
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert_eq!(md.matches("| lqg |").count(), 5);
    for f in [
        "tactical-diameter",
        "rms-lateral",
        "time-to-station",
        "rudder-rate",
    ] {
        let png = out.join(format!(
            "sweep-{f}-vs-appendage-kind-rudder--profile-area-ft2.png"
        ));
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG", "{f}");
    }
}

#[test]
fn a_misspelt_sweep_key_is_bad_input_naming_the_closest_keys() {
    // The table of tests/fixtures/bad-scenarios.toml: misspelt keys name the
    // closest ones, a value the hull cannot take names its field.
    let dir = tempfile::tempdir().unwrap();
    let varies = common::bad_varies();
    assert!(varies.len() >= 4);
    for v in varies {
        let out = dir.path().join("s");
        let o = common::unrep(&[
            "sweep",
            common::scenario("unrep-full").to_str().unwrap(),
            "--vary",
            &v.spec,
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = common::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {e}", v.spec);
        for w in &v.want {
            assert!(e.contains(w.as_str()), "{}: `{w}` not in: {e}", v.spec);
        }
        assert!(!out.exists(), "nothing written for a bad key");
    }
}
