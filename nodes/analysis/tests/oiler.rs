//! Issue 24: the oiler (config/hulls/t-ao-187.toml) is a ship of a group,
//! a plant derived like RDS-2010: checked against numbers from outside the
//! model.

use unrep_msgs::Profile;

#[test]
fn the_oiler_as_derived_agrees_with_clarkes_regression_and_passes_the_imo_criteria() {
    let p =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/hulls/t-ao-187.toml");
    let (h, _) = unrep_msgs::config::load_hull(&p).unwrap();
    let d = unrep_plant::derive(&h, Profile::Corrected);
    // Clarke, Gedling & Hine (1983), as MSS clarke83.m writes them, for
    // the oiler's L (the stations' 650 ft), B, T and Cb.
    let (l, b, t, cb) = (650.0, 97.5, 35.0, 0.642);
    let k = std::f64::consts::PI * (t / l) * (t / l);
    let clarke = [
        ("Y'v", d.Yvtot, -k * (1.0 + 0.40 * cb * b / t)),
        ("Y'r", d.Yrtot, -k * (-0.5 + 2.2 * b / l - 0.080 * b / t)),
        ("N'v", d.Nvtot, -k * (0.5 + 2.4 * t / l)),
        ("N'r", d.Nrtot, -k * (0.25 + 0.039 * b / t - 0.56 * b / l)),
    ];
    for (name, model, reference) in clarke {
        let ratio = model / reference;
        // The regression's own scatter for hulls outside its data is a factor
        // of about 2 (docs/model.md, Validation); this hull is well inside it.
        assert!(
            (0.7..=1.3).contains(&ratio),
            "{name}: {model} against {reference}"
        );
    }
    let st = unrep_plant::derive::directional_stability(&h, Profile::Corrected);
    assert!(
        st.c > 0.0,
        "course-stable, as a ship that passes a 10/10 zig-zag is: {}",
        st.c
    );
    let (imo, ..) = unrep_analysis::maneuver::imo(
        unrep_analysis::maneuver::Ship::Thesis(&h, Profile::Corrected),
        14.0,
    )
    .unwrap();
    for c in &imo.criteria {
        assert!(
            c.pass != Some(false),
            "{}: {:?} against {}",
            c.name,
            c.value,
            c.limit
        );
    }
    assert!(imo.criteria.iter().filter(|c| c.pass == Some(true)).count() >= 6);
}
