//! Physical sanity of a scenario, checked at load (bad input, exit 2): the
//! hulls must not overlap at the start or at the station, and the
//! receiving ship must be able to make the speeds the scenario asks of it.

use crate::hullform::{Clearance, HullForm};
use unrep_msgs::config::{ConfigError, FPS_PER_KN};
use unrep_msgs::ResolvedScenario;

/// The receiving ship's top speed [kn]: steady running at the largest
/// torque of its torque table (Eqs. 10-15 at rest: K5 Q = K4 N^2 + K3 N,
/// K1 N^2 = K2 u^2).
pub fn top_speed_kn(s: &ResolvedScenario) -> f64 {
    let d = crate::derive(&s.hull, s.profile());
    let q = s
        .hull
        .engine
        .torque_table_lbf_ft
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let n = (-d.K3 + (d.K3 * d.K3 + 4.0 * d.K4 * d.K5 * q).sqrt()) / (2.0 * d.K4);
    n * (d.K1 / d.K2).sqrt() / FPS_PER_KN
}

fn fail(s: &ResolvedScenario, field: &str, value: f64, reason: String) -> ConfigError {
    ConfigError::Value {
        file: s.scenario_file.clone(),
        field: field.to_string(),
        value: format!("{value}"),
        reason,
    }
}

/// Checks what only the hulls can tell; the first failure names its field,
/// its value and the limit.
pub fn check(s: &ResolvedScenario) -> Result<(), ConfigError> {
    let sc = &s.scenario;
    let top = top_speed_kn(s);
    if sc.supply.speed_kn >= top {
        return Err(fail(
            s,
            "supply.speed_kn",
            sc.supply.speed_kn,
            format!(
                "the receiving ship cannot make it: its top speed is {top:.1} kn (its engine model at the largest torque of engine.torque_table_lbf_ft)"
            ),
        ));
    }
    let co = &sc.conning_officer;
    if co.approach_speed_kn <= sc.supply.speed_kn {
        return Err(fail(
            s,
            "conning_officer.approach_speed_kn",
            co.approach_speed_kn,
            format!(
                "must be above the supply ship's speed ({} kn), or the receiving ship never closes",
                sc.supply.speed_kn
            ),
        ));
    }
    let clearance = Clearance::new(
        &HullForm::receiver(&s.hull),
        &HullForm::supply(&s.supply_hull),
    );
    for (long_field, long, lat_field, lat) in [
        (
            "station.sep_long_ft",
            sc.station.sep_long_ft,
            "station.sep_lat_ft",
            sc.station.sep_lat_ft,
        ),
        (
            "receiver.start_sep_long_ft",
            sc.receiver.start_sep_long_ft,
            "receiver.start_sep_lat_ft",
            sc.receiver.start_sep_lat_ft,
        ),
    ] {
        let min = clearance.min_lateral_sep_ft(long);
        if lat.abs() < min {
            return Err(fail(
                s,
                lat_field,
                lat,
                format!(
                    "the hulls overlap there: with {long_field} = {long}, the waterlines of {} and {} touch unless |{lat_field}| is at least {min:.1} ft",
                    s.hull.name, s.supply_hull.name
                ),
            ));
        }
    }
    Ok(())
}

/// A run's ships: each receiver and the lifeguard against the control
/// ship as [`check`] has it (its view), and every two of them at their
/// starts and stations. Errors name the ship's table (`ship[i]`) in the
/// `[[ship]]` form, the two-ship form's own fields in it.
pub fn check_ships(s: &ResolvedScenario) -> Result<(), ConfigError> {
    let control = s.control_index();
    let others: Vec<usize> = (0..s.ships.len()).filter(|&i| i != control).collect();
    for &i in &others {
        check(&s.ship_view(i)).map_err(|e| match s.form {
            unrep_msgs::config::Form::Group => in_ship(e, i, &s.ships[i].spec.name),
            unrep_msgs::config::Form::TwoShip => e,
        })?;
    }
    for (n, &a) in others.iter().enumerate() {
        for &b in &others[n + 1..] {
            let (sa, sb) = (&s.ships[a].spec, &s.ships[b].spec);
            let clearance = Clearance::new(
                &HullForm::receiver(s.ships[a].plant_hull()),
                &HullForm::supply(&s.ships[b].outline),
            );
            let at = |p: Option<(f64, f64)>, q: Option<(f64, f64)>| {
                p.zip(q)
                    .map(|(p, q)| clearance.clearance_ft(p.0 - q.0, p.1 - q.1, 0.0))
            };
            let start = |x: &unrep_msgs::config::ShipSpec| {
                x.start.as_ref().map(|v| (v.sep_long_ft, v.sep_lat_ft))
            };
            let station = |x: &unrep_msgs::config::ShipSpec| {
                x.station.as_ref().map(|v| (v.sep_long_ft, v.sep_lat_ft))
            };
            for (what, c) in [
                ("start", at(start(sa), start(sb))),
                ("station", at(station(sa), station(sb))),
            ] {
                if c.is_some_and(|c| c <= 0.0) {
                    return Err(ConfigError::Value {
                        file: s.scenario_file.clone(),
                        field: format!("ship[{b}].{what}"),
                        value: format!("{:?}", if what == "start" { start(sb) } else { station(sb) }.unwrap_or_default()),
                        reason: format!(
                            "ship `{}` overlaps ship `{}` (ship[{a}]) there: their waterlines touch",
                            sb.name, sa.name
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// An error of ship `i`'s view, named as its `[[ship]]` table's field.
fn in_ship(e: ConfigError, i: usize, name: &str) -> ConfigError {
    match e {
        ConfigError::Value {
            file,
            field,
            value,
            reason,
        } => {
            let field = match field.as_str() {
                "receiver.start_sep_long_ft" => "start.sep_long_ft".to_string(),
                "receiver.start_sep_lat_ft" => "start.sep_lat_ft".to_string(),
                f => f.to_string(),
            };
            let field = if field.starts_with("station.") || field.starts_with("start.") {
                format!("ship[{i}].{field}")
            } else {
                field
            };
            ConfigError::Value {
                file,
                field,
                value,
                reason: format!("ship `{name}`: {reason}"),
            }
        }
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::config::load_scenario;

    fn full() -> ResolvedScenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-full.toml");
        load_scenario(&p, None, None).unwrap()
    }

    #[test]
    fn top_speed_balances_the_largest_torque() {
        // Second method: step the engine and hull to rest at the table's top torque.
        let s = full();
        let d = crate::derive(&s.hull, s.profile());
        let q = 689169.0;
        let (mut n, mut u) = (2.0f64, 40.0f64);
        for _ in 0..2_000_000 {
            n += 0.01 * (d.K5 * q - d.K4 * n * n - d.K3 * n);
            u += 0.01 * (d.K1 * n * n - d.K2 * u * u);
        }
        assert!(
            (top_speed_kn(&s) - u / FPS_PER_KN).abs() < 1e-6,
            "{} vs {}",
            top_speed_kn(&s),
            u / FPS_PER_KN
        );
        assert!((27.0..29.0).contains(&top_speed_kn(&s)));
    }

    #[test]
    fn overlapping_stations_starts_and_impossible_speeds_are_refused() {
        let mut s = full();
        assert!(check(&s).is_ok());
        s.scenario.station.sep_lat_ft = 0.0;
        let e = check(&s).unwrap_err().to_string();
        assert!(
            e.contains("station.sep_lat_ft") && e.contains("76.3 ft"),
            "{e}"
        );
        let mut s = full();
        s.scenario.receiver.start_sep_long_ft = -100.0;
        s.scenario.receiver.start_sep_lat_ft = 50.0;
        assert!(check(&s)
            .unwrap_err()
            .to_string()
            .contains("receiver.start_sep_lat_ft"));
        // 1000 yd astern the hulls are far apart whatever the lateral start.
        let mut s = full();
        s.scenario.receiver.start_sep_lat_ft = 0.0;
        assert!(check(&s).is_ok());
        let mut s = full();
        s.scenario.supply.speed_kn = 60.0;
        let e = check(&s).unwrap_err().to_string();
        assert!(
            e.contains("supply.speed_kn") && e.contains("top speed"),
            "{e}"
        );
        let mut s = full();
        s.scenario.supply.speed_kn = 21.0;
        assert!(check(&s)
            .unwrap_err()
            .to_string()
            .contains("conning_officer.approach_speed_kn"));
    }
}
