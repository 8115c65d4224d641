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
        let (co, skm, lqg) = (
            mean("conning-officer"),
            mean("station-keeper"),
            mean("lqg"),
        );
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
    for f in ["campaign-rms-lateral.png", "campaign-time-to-station.png"] {
        assert_eq!(&std::fs::read(out.join(f)).unwrap()[1..4], b"PNG");
    }
}
