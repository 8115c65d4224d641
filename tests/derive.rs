//! `unrep derive --json` equals an independent hand port of HYDROGEN.M and
//! CSGEN.M (tests/hydrogen_port.py, written from the appendix in Python) to
//! 1e-9 relative, for both profiles.

mod common;
use serde_json::Value;

const KEYS: &[&str] = &[
    "k1", "k2", "kprime", "m2", "mz", "xbar", "int1", "int2", "int3", "Cdo", "mpri", "Izh",
    "Xgpri", "Kgpri", "Yvtot", "Yrtot", "Nvtot", "Nrtot", "Yvdot", "Yrdot", "Nvdot", "Nrdot",
    "Ydel", "Ndel", "Cwx", "Cwy", "Cwn", "K1", "K2", "K3", "K4", "K5", "M", "H", "Apri", "Aeng",
    "R", "Bpri",
];

fn flatten(v: &Value) -> Vec<f64> {
    match v {
        Value::Number(n) => vec![n.as_f64().unwrap()],
        Value::Array(a) => a.iter().flat_map(flatten).collect(),
        other => panic!("not numeric: {other}"),
    }
}

fn check(profile: &str) {
    let out = common::unrep(&[
        "derive",
        common::hull().to_str().unwrap(),
        "--profile",
        profile,
        "--json",
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let ours: Value = serde_json::from_str(&common::stdout(&out)).unwrap();
    let port = std::process::Command::new("python3")
        .arg(common::root().join("tests/hydrogen_port.py"))
        .arg(common::hull())
        .arg(profile)
        .output()
        .expect("python3 runs");
    assert!(
        port.status.success(),
        "{}",
        String::from_utf8_lossy(&port.stderr)
    );
    let theirs: Value = serde_json::from_slice(&port.stdout).unwrap();
    for k in KEYS {
        let a = flatten(
            ours.get(*k)
                .unwrap_or_else(|| panic!("{profile}: key {k} missing")),
        );
        let b = flatten(
            theirs
                .get(*k)
                .unwrap_or_else(|| panic!("{profile}: port lacks {k}")),
        );
        assert_eq!(a.len(), b.len(), "{profile}: {k} shape");
        for (x, y) in a.iter().zip(&b) {
            let tol = 1e-9 * x.abs().max(y.abs());
            assert!(
                (x - y).abs() <= tol,
                "{profile}: {k}: unrep {x} vs port {y}"
            );
        }
    }
    // matrices are 2x2 arrays of arrays, vectors arrays of 2
    for k in ["M", "H", "Apri", "Aeng"] {
        let m = ours[k].as_array().unwrap();
        assert!(
            m.len() == 2 && m.iter().all(|r| r.as_array().unwrap().len() == 2),
            "{k} is 2x2"
        );
    }
    for k in ["R", "Bpri"] {
        assert_eq!(ours[k].as_array().unwrap().len(), 2, "{k} has 2 entries");
    }
}

#[test]
fn thesis_profile_matches_the_hand_port() {
    check("thesis-1996");
}

#[test]
fn corrected_profile_matches_the_hand_port() {
    check("corrected");
}

#[test]
fn thesis_values_have_the_magnitudes_seed_notes_warn_about() {
    // Independent of both ports: SEED-NOTES gives Cdo near 2.8 and m' near 0.19
    // for the printed code; hand arithmetic: Cdo = 123559/(0.5*1.9914*1.3535^2*24204.1).
    let out = common::unrep(&["derive", common::hull().to_str().unwrap(), "--json"]);
    let v: Value = serde_json::from_str(&common::stdout(&out)).unwrap();
    let cdo = 123559.0 / (0.5 * 1.9914 * 1.3535f64.powi(2) * 24204.1);
    assert!((v["Cdo"].as_f64().unwrap() - cdo).abs() < 1e-12 * cdo);
    assert!((v["Cdo"].as_f64().unwrap() - 2.8).abs() < 0.01);
    let mpri = v["mpri"].as_f64().unwrap();
    assert!((0.18..0.20).contains(&mpri), "m' = {mpri}");
    // Kg' = (2/7) * 409.315 / (14 * 1.689)
    let kg = 2.0 / 7.0 * 409.315 / (14.0 * 1.689);
    assert!((v["Kgpri"].as_f64().unwrap() - kg).abs() < 1e-12);
}
