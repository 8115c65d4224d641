//! Maneuvering trials: geometry of the turning circle against a second method
//! (the steady turn of the linear model, D = 2 u / r), zig-zag overshoots
//! present, IMO report shape.

mod common;
use unrep::maneuver;
use unrep_msgs::{config::load_hull, Profile};

#[test]
fn steady_turning_diameter_matches_the_linear_steady_turn() {
    let (h, _) = load_hull(&common::hull()).unwrap();
    for p in [Profile::Thesis1996, Profile::Corrected] {
        // A small rudder keeps the engine near trim, so the steady turn of the
        // linear model applies: r = -(A^-1 B) delta, D = 2 u / |r| (u from the trial).
        let t = maneuver::turning(&h, p, 5.0, 14.0).unwrap();
        let d = unrep_plant::derive(&h, p);
        let (a, b) = (d.Apri, d.Bpri);
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let r_per_rad = -((-a[1][0] * b[0] + a[0][0] * b[1]) / det);
        let u = t.steady_speed_kn * 1.689;
        let delta = 5.0f64.to_radians();
        let r = match p {
            Profile::Thesis1996 => r_per_rad * delta,
            // corrected: r' = r L/u
            Profile::Corrected => r_per_rad * delta * u / d.L_ft,
        };
        let expect = 2.0 * u / r.abs();
        let got = t.steady_turning_diameter_ft.unwrap();
        assert!(
            (got - expect).abs() / expect < 0.02,
            "{p}: {got} ft vs {expect} ft"
        );
        assert!(
            t.advance_ft.unwrap() > 0.0 && t.tactical_diameter_ft.unwrap() > t.transfer_ft.unwrap()
        );
    }
}

#[test]
fn zigzag_has_two_overshoots_and_imo_lists_every_criterion() {
    let o = common::unrep(&[
        "maneuver",
        "imo",
        common::hull().to_str().unwrap(),
        "--profile",
        "corrected",
        "--json",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    let c = v["criteria"].as_array().unwrap();
    assert_eq!(c.len(), 7);
    for x in c {
        for k in ["name", "value", "limit", "margin", "pass"] {
            assert!(x.get(k).is_some(), "criterion lacks {k}");
        }
    }
    let z = common::unrep(&[
        "maneuver",
        "zigzag",
        common::hull().to_str().unwrap(),
        "--angle-deg",
        "10",
        "--profile",
        "corrected",
        "--json",
    ]);
    let z: serde_json::Value = serde_json::from_str(&common::stdout(&z)).unwrap();
    assert!(z["first_overshoot_deg"].as_f64().unwrap() > 0.0);
    assert!(z["second_overshoot_deg"].as_f64().unwrap() > 0.0);
    // 10/10 first overshoot limit for L/V = 409.315/(14*1.689) = 17.31 s: 5 + 17.31/2
    let lim = c[3]["limit"].as_f64().unwrap();
    assert!((lim - (5.0 + 0.5 * 409.315 / (14.0 * 1.689))).abs() < 1e-9);
}
