//! Absolute state hashes and figures of the shipped scenarios, pinned
//! before the two-ship run became a group of two (issue 29).
//!
//! Every other check of the workspace compares two paths (zenoh against
//! in process, a group of one receiver against the two-ship run); a change
//! that moved both the same way would pass them all. These values were
//! taken from the build before the change (commit b1a446b, `unrep run
//! config/scenarios/unrep-<name>.toml --inproc --json --profile P`) and
//! must not move unless docs/model.md records why.
//!
//! The corrected profile's supply ship is steered by its autopilot since
//! model decision 21 was reversed; held on its track (`[supply] kinematic
//! = true`) it gives the values of before, bit for bit.

use std::path::PathBuf;
use unrep_msgs::Profile;

fn scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../config/scenarios/{name}.toml"))
}

/// (scenario, profile, state hash, time to station [s], RMS lateral error
/// [ft], closest hull clearance [ft]) of the two-ship runs.
const TWO_SHIP: [(&str, Profile, &str, f64, f64, f64); 6] = [
    (
        "unrep-calm",
        Profile::Thesis1996,
        "1db342182c11fecb727988dba91a0f981f4d350afc5aa0b81f394011ed71af42",
        397.95000000000005,
        0.7312053136281748,
        52.342324583491326,
    ),
    (
        "unrep-noise",
        Profile::Thesis1996,
        "c9f9c679c4623be4ecc2f433b3a4e3a96572aa857c019d3b68db9812be3a1785",
        397.95000000000005,
        0.48181410999517765,
        51.99279065387886,
    ),
    (
        "unrep-full",
        Profile::Thesis1996,
        "b0c3fd656699676cdbd7638a066a5d8fed5f045ea9af6a078ec7e5d620c68d4e",
        397.95000000000005,
        0.5578179449805033,
        52.33654364826116,
    ),
    (
        "unrep-calm",
        Profile::Corrected,
        "12258fb82ea52b374626ba5858fbd84bba0e644eb4288be5b40a53f7a8e65d0e",
        509.00000000000006,
        0.00789706500524369,
        53.73971354680398,
    ),
    (
        "unrep-noise",
        Profile::Corrected,
        "c91e7607a44131ef2ea8a6edcf9f2090c93860587057f69c7c11b7532d46e437",
        509.20000000000005,
        0.3392745351044325,
        53.24876697760828,
    ),
    (
        "unrep-full",
        Profile::Corrected,
        "063818490b3502676fbc30dfb5a893b80d249104bf13a5a044f556f1892ddd64",
        494.00000000000006,
        1.166201606887105,
        49.042462455383806,
    ),
];

/// config/scenarios/`name`.toml in `dir`, its supply ship held on its
/// track when `kinematic`.
fn with_supply(dir: &std::path::Path, name: &str, kinematic: bool) -> PathBuf {
    let hulls = scenario("x").parent().unwrap().join("../hulls");
    let text = std::fs::read_to_string(scenario(name))
        .unwrap()
        .replace("\"../hulls/", &format!("\"{}/", hulls.display()));
    let p = dir.join(format!("{name}.toml"));
    let supply = if kinematic {
        "\n[supply]\nkinematic = true\n"
    } else {
        ""
    };
    std::fs::write(&p, format!("{text}{supply}")).unwrap();
    p
}

#[test]
fn the_two_ship_runs_keep_their_pinned_hashes_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    for (name, profile, hash, tts, rms, clearance) in TWO_SHIP {
        let file = with_supply(dir.path(), name, profile == Profile::Corrected);
        let s = unrep_sim::load_scenario(&file, Some(profile), None).unwrap();
        let r = unrep_sim::run_inproc(&s).unwrap();
        let what = format!("{name} {profile}");
        assert_eq!(r.state_hash, hash, "{what}: state hash");
        assert_eq!(r.steps, 18001, "{what}: steps");
        let m = &r.metrics;
        assert_eq!(m.time_to_station_s, Some(tts), "{what}: time to station");
        assert_eq!(m.rms_lat_err_ft, rms, "{what}: RMS lateral error");
        assert_eq!(m.min_clearance_ft, clearance, "{what}: closest clearance");
    }
}

/// The corrected two-ship runs with their supply ship steered (decision
/// 21 reversed), pinned from the build that reversed it: (scenario, state
/// hash, time to station [s], RMS lateral error [ft], closest clearance
/// [ft], the supply ship's largest heading error [deg]).
const STEERED: [(&str, &str, f64, f64, f64, f64); 3] = [
    (
        "unrep-calm",
        "a0a6d6b48d5972e23e41942e94e375c0b388ad7bd520d6f71bb2dcab8ee3bb7a",
        509.00000000000006,
        0.007897065005261762,
        53.73971354680392,
        0.0,
    ),
    (
        "unrep-noise",
        "0615e18180c0a79364f3d90c32250d63726f5e452fb4c6195923ffa06b08ed3f",
        509.20000000000005,
        0.33927453510415706,
        53.24876697760696,
        0.0,
    ),
    (
        "unrep-full",
        "31296065692b0914869ecbf20c15bd7a185f8ae9ddaaf2c946362487ead44c33",
        491.25000000000006,
        1.8188036487245283,
        48.865050515913694,
        0.3950850385067527,
    ),
];

#[test]
fn the_corrected_two_ship_runs_with_a_steered_supply_ship_keep_their_pinned_figures() {
    for (name, hash, tts, rms, clearance, heading) in STEERED {
        let s = unrep_sim::load_scenario(&scenario(name), Some(Profile::Corrected), None).unwrap();
        assert!(!s.ships[0].kinematic, "{name}: the supply ship is steered");
        let r = unrep_sim::run_inproc(&s).unwrap();
        assert_eq!(r.state_hash, hash, "{name}: state hash");
        let m = &r.metrics;
        assert_eq!(m.time_to_station_s, Some(tts), "{name}: time to station");
        assert_eq!(m.rms_lat_err_ft, rms, "{name}: RMS lateral error");
        assert_eq!(m.min_clearance_ft, clearance, "{name}: closest clearance");
        assert_eq!(r.ships[0].max_heading_err_deg, Some(heading), "{name}");
    }
}

#[test]
fn the_shipped_group_keeps_its_pinned_hash_and_figures() {
    let s = unrep_sim::load_scenario(&scenario("unrep-group"), None, None).unwrap();
    let r = unrep_sim::run_inproc(&s).unwrap();
    assert_eq!(
        r.state_hash,
        "7fe03f06af208ff8825919c52fde2987bb231900db282f8364511adf04b74505"
    );
    assert_eq!(r.steps, 18001);
    let ship = |n: &str| r.ships.iter().find(|x| x.name == n).unwrap();
    let station = |n: &str| ship(n).station.clone().unwrap();
    assert_eq!(ship("oiler").max_heading_err_deg, Some(0.03757037091390325));
    assert_eq!(
        station("starboard").time_to_station_s,
        Some(429.45000000000005)
    );
    assert_eq!(station("starboard").rms_lat_err_ft, 1.8411082120294895);
    assert_eq!(station("port").time_to_station_s, Some(711.6500000000001));
    assert_eq!(station("port").rms_lat_err_ft, 2.149538130288791);
    assert_eq!(ship("lifeguard").max_range_err_yd, Some(2.345575049342339));
    assert_eq!(
        ship("lifeguard").max_station_err_yd,
        Some(5.904970842726697)
    );
    let pair = |a: &str, b: &str| {
        r.pairs
            .iter()
            .find(|p| p.a == a && p.b == b)
            .unwrap()
            .min_clearance_ft
    };
    assert_eq!(pair("oiler", "starboard"), 47.75953333274223);
    // Re-pinned for issue 30 (course changes without ringing): the plan's
    // turn is a minimum-jerk order the oiler's autopilot sails by model
    // inversion, and the receivers' yaw rate is measured in the turning
    // frame (before: hash b02cb43e..., oiler 0.9994 deg, starboard 730.6 s
    // and 3.72 ft, port 671.45 s and 3.42 ft, lifeguard 7.43 yd, pairs
    // 44.70 and 43.66 ft). Before that, for issue 30's lifeguard: it keeps station on the oiler's
    // track astern instead of a point pivoting with the oiler (before:
    // hash 07c0c64d..., range error 4.97 yd counted from its time to
    // station); the receivers' figures moved in the fourth digit through
    // the lifeguard's interaction. (Issue 29: the clearance takes the
    // relative heading wrapped into (-pi, pi], as the two-ship run did.)
    assert_eq!(pair("oiler", "port"), 45.533735989109424);
    assert_eq!(pair("starboard", "port"), 184.79063068333284);
}
