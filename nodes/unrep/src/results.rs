//! What a run leaves in its output folder: summary.json (with the NMEA
//! bridge's counts when it had one) and the plots, for `unrep run`,
//! `unrep resume` and `unrep run --from` alike.

use crate::failure::write_json;
use crate::output::Staged;
use crate::report::Summary;
use unrep_msgs::ResolvedScenario;

/// What a run produced, in process or over zenoh.
pub struct Ran {
    pub rec: unrep_sim::RunRecord,
    /// Zenoh runs: the samples refused and the lockstep's wall time [s].
    pub rejected: Option<u64>,
    pub lockstep_wall_s: Option<f64>,
    pub processes: Option<Vec<crate::launcher::Process>>,
    pub launcher: Option<crate::launcher::Process>,
    pub run_id: Option<String>,
    /// Real-time runs: the pacing factor, overruns and the worst lateness [ms].
    pub realtime: Option<f64>,
    pub paced: Option<(u64, f64)>,
    /// A signal stopped the run at a step boundary.
    pub stopped: Option<crate::launcher::Interrupted>,
    pub resumed_from: Option<crate::report::ResumedFrom>,
    pub restarts: Vec<crate::launcher::Restart>,
}

impl Ran {
    /// A run in this process: no processes, no transport.
    pub fn in_process(rec: unrep_sim::RunRecord) -> Ran {
        Ran {
            rec,
            rejected: None,
            lockstep_wall_s: None,
            processes: None,
            launcher: None,
            run_id: None,
            realtime: None,
            paced: None,
            stopped: None,
            resumed_from: None,
            restarts: vec![],
        }
    }
}

/// summary.json and the plots of an in-process run into `staged`.
pub fn write_results(
    staged: &Staged,
    s: &ResolvedScenario,
    rec: unrep_sim::RunRecord,
    wall_s: f64,
) -> anyhow::Result<Summary> {
    write_run(staged, s, &Ran::in_process(rec), wall_s)
}

/// The counts bridge `bridge`'s process left in the run's directory `dir`
/// (docs/hil.md), if it ran.
pub fn nmea_stats<T: serde::de::DeserializeOwned>(
    dir: &std::path::Path,
    bridge: &str,
) -> Option<T> {
    let stats = dir.join(unrep_orchestra::nmea_host::stats_file(bridge));
    std::fs::read(stats)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
}

/// summary.json and the plots of `ran` into `staged`.
pub fn write_run(
    staged: &Staged,
    s: &ResolvedScenario,
    ran: &Ran,
    wall_s: f64,
) -> anyhow::Result<Summary> {
    let mut summary = summary(s, ran, wall_s);
    if ran.processes.is_some() {
        let bridges = unrep_msgs::flow::bridge_nodes(s);
        summary.nmea = bridges
            .first()
            .and_then(|(b, _)| nmea_stats(staged.path(), b));
        if bridges.len() > 1 {
            summary.bridges = bridges
                .iter()
                .filter_map(|(b, _)| Some((b.to_string(), nmea_stats(staged.path(), b)?)))
                .collect();
        }
    }
    write_json(&staged.path().join("summary.json"), &summary)?;
    crate::figures::plot_run(staged.path(), s, &ran.rec)?;
    Ok(summary)
}

fn summary(s: &ResolvedScenario, ran: &Ran, wall_s: f64) -> Summary {
    let rec = &ran.rec;
    Summary {
        scenario: s.scenario.name.clone(),
        profile: s.profile().to_string(),
        seed: s.seed(),
        dt_s: s.clock().dt_s(),
        steps: rec.steps,
        sim_time_s: s.clock().at(rec.steps.saturating_sub(1)).t_s(),
        transport: if ran.processes.is_some() {
            "zenoh"
        } else {
            "inproc"
        }
        .into(),
        metrics: rec.metrics.clone(),
        criteria: rec.verdict(),
        state_hash: rec.state_hash.clone(),
        ships: rec.ships.clone(),
        pairs: rec.pairs.clone(),
        warnings: warnings(s),
        rejected: ran.rejected,
        lockstep_wall_s: ran.lockstep_wall_s,
        wall_s,
        processes: ran.processes.clone(),
        launcher: ran.launcher.clone(),
        run_id: ran.run_id.clone(),
        realtime: ran.realtime,
        overruns: ran.paced.map(|p| p.0),
        max_lateness_ms: ran.paced.map(|p| p.1),
        stopped: ran.stopped.clone(),
        resumed_from: ran.resumed_from.clone(),
        restarts: ran.restarts.clone(),
        nmea: None,
        bridges: Default::default(),
    }
}

/// What the scenario sails that a ship handler would be warned of, each
/// with its figure and source: the load checks' ([`unrep_plant::sanity::advise`])
/// and the control ship's steady rudder ([`unrep_sim::steady::advise`]).
pub fn warnings(s: &ResolvedScenario) -> Vec<String> {
    let mut w = unrep_plant::sanity::advise(s);
    w.extend(unrep_sim::steady::advise(s));
    w.extend(device_on_thesis(s));
    w.extend(serial_too_slow(s));
    w
}

/// Each bridge whose serial line (`baud`) cannot carry its rate set: the
/// figures, and what the bridge does about it (newest wins).
pub fn serial_too_slow(s: &ResolvedScenario) -> Vec<String> {
    s.bridges()
        .into_iter()
        .filter_map(|(own, n)| {
            let baud = n.baud?;
            let line = f64::from(baud) / 10.0;
            let need = unrep_nmea::bridge::Bridge::chars_per_s(s, own, n);
            (need > line).then(|| {
                format!(
                    "ship `{}`'s bridge: nmea.baud = {baud} carries {line:.0} characters a second, and its sentences take {need:.0}: the line sends the newest of each kind and drops the older (summary.json nmea.stale); set nmea.rates_hz to a set that fits (docs/hil.md, \"Serial lines\")",
                    s.ships[own].name()
                )
            })
        })
        .collect()
}

/// Each ship steered by a device (controller `nmea`) in thesis-1996, with
/// why that misleads: the thesis's servo takes Kg' per second (model
/// decision 14), so the rudder moves at Kg' x the servo's error limit, far
/// past the hull's steering gear, where corrected moves it at Kg x that.
pub fn device_on_thesis(s: &ResolvedScenario) -> Vec<String> {
    if s.scenario.profile != unrep_msgs::Profile::Thesis1996 {
        return vec![];
    }
    s.ships
        .iter()
        .filter(|x| x.controller == "nmea")
        .map(|x| {
            let h = x.plant_hull();
            let thesis = unrep_plant::derive(h, unrep_msgs::Profile::Thesis1996);
            let real = unrep_plant::derive(h, unrep_msgs::Profile::Corrected);
            format!(
                "ship `{}` is steered by a device (controller nmea) on thesis-1996: its rudder moves at up to {:.1} deg/s (Kg' = {:.3} per second, model decision 14), where the ship's gear moves it at {:.1} deg/s (corrected), and it turns that much faster; an autopilot tuned on this run would be thrown off on a real ship. Run the corrected profile (the default with a device at the helm)",
                x.name(),
                thesis.Kgpri * h.rudder.max_error_deg,
                thesis.Kgpri,
                real.Kg * h.rudder.max_error_deg,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(profile: unrep_msgs::Profile) -> ResolvedScenario {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-30s.toml");
        unrep_sim::load_scenario(&p, Some(profile), None).unwrap()
    }

    /// The figures worked out by hand from RDS-2010's file: Kg = 2 deg/s
    /// over the 7 deg servo error limit = 0.2857 per second; Kg' = Kg L/U
    /// = 0.2857 x 409.315 / (14 x 1.6878) = 4.949 per second, taken per
    /// second by thesis-1996: 4.949 x 7 = 34.6 deg/s.
    #[test]
    fn a_device_on_thesis_1996_is_warned_with_the_rudder_rate_it_gets() {
        let s = scenario(unrep_msgs::Profile::Thesis1996);
        assert!(device_on_thesis(&s).is_empty(), "no device, no warning");
        let receiver = (0..s.ships.len())
            .find(|&i| i != s.control_index())
            .unwrap();
        let d = s.with_ship_controller(receiver, "nmea");
        let w = device_on_thesis(&d);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("up to 34.6 deg/s"), "{}", w[0]);
        assert!(w[0].contains("at 2.0 deg/s (corrected)"), "{}", w[0]);
        assert!(warnings(&d).contains(&w[0]));
        let c = scenario(unrep_msgs::Profile::Corrected);
        let c = c.with_ship_controller(receiver, "nmea");
        assert!(device_on_thesis(&c).is_empty(), "corrected is not warned");
    }
}
