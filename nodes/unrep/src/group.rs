//! `unrep run` of a replenishment group (docs/group.md): every ship's node
//! set in this process; summary.json (per ship and per pair) and the plots.

use crate::failure::{bad, Done, Failure};
use crate::output::Staged;
use anyhow::Context;
use std::path::Path;
use unrep_analysis::plots::{self, Chart, Series};
use unrep_msgs::config::Role;
use unrep_msgs::ResolvedScenario;
use unrep_orchestra::launcher::machine::Interrupted;
use unrep_sim::group::GroupRecord;

/// Colours of the ships in the plots, in `[[ship]]` order.
const COLOURS: [plotters::style::RGBColor; 6] = [
    plotters::style::RGBColor(40, 40, 40),
    plotters::style::RGBColor(31, 119, 180),
    plotters::style::RGBColor(214, 39, 40),
    plotters::style::RGBColor(44, 160, 44),
    plotters::style::RGBColor(148, 103, 189),
    plotters::style::RGBColor(255, 127, 14),
];

/// The flags of `unrep run` that a group cannot take: bad input, named,
/// rather than ignored.
pub fn check_flags(a: &crate::cli::RunArgs) -> Result<(), Failure> {
    let refused = [
        ("--live", a.live.is_some()),
        ("--node", !a.fmu_nodes.is_empty()),
    ];
    if let Some((flag, _)) = refused.iter().find(|(_, given)| *given) {
        return Err(bad(format!(
            "{flag}: a replenishment group does not take {flag} in this release (docs/group.md)"
        )));
    }
    if a.inproc {
        let zenoh_only = [
            ("--manual", !a.manual.is_empty()),
            ("--run-id", a.ctl.run_id.is_some()),
            ("--nmea", a.nmea.is_some()),
        ];
        if let Some((flag, _)) = zenoh_only.iter().find(|(_, given)| *given) {
            return Err(bad(format!(
                "{flag} is for a run over zenoh: run without --inproc"
            )));
        }
    }
    if let Some(c) = a.controller.as_deref() {
        if !unrep_msgs::config::GROUP_CONTROLLERS.contains(&c) {
            return Err(bad(format!(
                "--controller {c}: a ship of a group runs one of {}",
                unrep_msgs::config::GROUP_CONTROLLERS.join(", ")
            )));
        }
    }
    Ok(())
}

/// A group run over zenoh: the group's record and the processes that made it.
#[derive(serde::Serialize)]
struct ZenohGroup<'a> {
    #[serde(flatten)]
    record: &'a GroupRecord,
    mode: &'static str,
    run_id: &'a str,
    processes: &'a [unrep_orchestra::launcher::Process],
    #[serde(skip_serializing_if = "Option::is_none")]
    launcher: Option<&'a unrep_orchestra::launcher::Process>,
    restarts: &'a [unrep_orchestra::launcher::machine::Restart],
    rejected: u64,
    lockstep_wall_s: f64,
    /// Real-time runs: the pacing factor, the steps that finished after
    /// their wall-clock deadline, and the worst lateness (as a two-ship run).
    #[serde(skip_serializing_if = "Option::is_none")]
    realtime: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    overruns: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_lateness_ms: Option<f64>,
    /// A signal stopped the run here: its figures are up to this step.
    stopped: Option<&'a unrep_orchestra::launcher::machine::Interrupted>,
    /// A resumed run: the log and step it continued from.
    #[serde(skip_serializing_if = "Option::is_none")]
    resumed_from: Option<crate::report::ResumedFrom>,
    /// The NMEA bridge's counts (docs/hil.md), when it ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    nmea: Option<serde_json::Value>,
}

/// Runs the group `s` into `a.out`: in process (`--inproc`), or every
/// ship's four nodes as their own processes over zenoh, with the recorder.
pub fn run(s: &ResolvedScenario, a: &crate::cli::RunArgs) -> Done {
    run_continuing(s, a, None)
}

/// [`run`], over zenoh continuing a logged run from its snapshots when
/// `resume` is given (`unrep resume` of a group's log).
pub fn run_continuing(
    s: &ResolvedScenario,
    a: &crate::cli::RunArgs,
    resume: Option<std::sync::Arc<unrep_orchestra::resume::Continuation>>,
) -> Done {
    let out = &a.out;
    let nodes = unrep_msgs::flow::node_names(s);
    for m in &a.manual {
        if !nodes.contains(&m.as_str()) && m != unrep_msgs::control::RECORDER {
            return Err(bad(format!(
                "--manual: the group has no node `{m}` (its nodes are <ship>.<plant|disturbance|sensor|controller>, and recorder)"
            )));
        }
    }
    if a.inproc && s.scenario.nmea.is_some() {
        return Err(bad(
            "[nmea]: the NMEA bridge is a process of the run over zenoh: run without --inproc",
        ));
    }
    let staged =
        Staged::new(out).with_context(|| format!("creating output directory {}", out.display()))?;
    let (rec, summary, stopped, staged) = if a.inproc {
        let rec = run_inproc(s, staged.path())?;
        let summary = serde_json::to_string_pretty(&rec).expect("plain data");
        (rec, summary, None, staged)
    } else {
        over_zenoh(s, a, resume, staged)?
    };
    std::fs::write(staged.path().join("summary.json"), format!("{summary}\n"))
        .context("writing summary.json")?;
    plot(&rec, s, staged.path())?;
    staged.commit().context("moving results into place")?;
    if a.ctl.json {
        println!("{summary}");
    } else {
        print!("{}", short(&rec, out));
    }
    if let Some(i) = stopped {
        return Err(crate::commands::interrupted(&i, out));
    }
    match &rec.collision {
        Some(c) => Err(Failure::from(anyhow::anyhow!("{c}"))),
        None => Ok(()),
    }
}

/// The group's run over zenoh into `staged`: its record, summary.json's
/// text, the signal that stopped it (if one did).
fn over_zenoh(
    s: &ResolvedScenario,
    a: &crate::cli::RunArgs,
    resume: Option<std::sync::Arc<unrep_orchestra::resume::Continuation>>,
    staged: Staged,
) -> Result<(GroupRecord, String, Option<Interrupted>, Staged), Failure> {
    let resumed_from = resume.as_ref().map(|c| crate::report::ResumedFrom {
        log: c.resume.parent.clone(),
        step: c.resume.step,
        t_s: s.clock().at(c.resume.step).t_s(),
    });
    let opts = crate::commands::launcher_options(a, s, vec![], resume);
    let log = staged.path().join("logs").join("launcher.log");
    unrep_orchestra::logging::init_launcher(Some(&log))
        .with_context(|| format!("creating {}", log.display()))?;
    let r = match unrep_orchestra::launcher::run(s, staged.path(), &opts) {
        Ok(r) => r,
        Err(e) => {
            let _ = staged.commit();
            return Err(Failure::from(anyhow::Error::from(e)));
        }
    };
    let rec = r.group.clone().expect("a group's run has a group record");
    let summary = serde_json::to_string_pretty(&ZenohGroup {
        record: &rec,
        mode: "zenoh",
        run_id: &r.run_id,
        processes: &r.processes,
        launcher: r.launcher.as_ref(),
        restarts: &r.restarts,
        rejected: r.rejected,
        lockstep_wall_s: r.lockstep_wall_s,
        realtime: opts.realtime,
        overruns: r.overruns,
        max_lateness_ms: r.max_lateness_ms,
        stopped: r.stopped.as_ref(),
        resumed_from,
        nmea: s
            .scenario
            .nmea
            .as_ref()
            .and_then(|_| crate::results::nmea_stats(staged.path())),
    })
    .expect("plain data");
    Ok((rec, summary, r.stopped, staged))
}

/// The group in this process, its log written as the steps go.
fn run_inproc(s: &ResolvedScenario, dir: &Path) -> anyhow::Result<GroupRecord> {
    let names: Vec<String> = s.ships.iter().map(|x| x.name().to_string()).collect();
    let mut log = unrep_recorder::group::GroupLog::create(
        &dir.join("run.mcap"),
        &names,
        unrep_msgs::geo::Geo::of(s),
        metadata(s)?,
    )?;
    let mut failed = None;
    let rec = unrep_sim::group::run_group_observed(s, |k, out| {
        if failed.is_none() {
            failed = log.write_step(k, out).err();
        }
    })?;
    if let Some(e) = failed {
        return Err(e.context("writing run.mcap"));
    }
    log.finish().context("finishing run.mcap")?;
    Ok(rec)
}

/// The log's metadata: what a run log carries (scenario, its text, the
/// hulls' texts), so the log says what ran.
fn metadata(s: &ResolvedScenario) -> anyhow::Result<std::collections::BTreeMap<String, String>> {
    let mut m = std::collections::BTreeMap::from([
        ("scenario".to_string(), serde_json::to_string(&s.scenario)?),
        (
            "scenario_file".to_string(),
            s.scenario_file.display().to_string(),
        ),
        ("scenario_text".to_string(), s.scenario_text.clone()),
        ("profile".to_string(), s.profile().to_string()),
        ("seed".to_string(), s.seed().to_string()),
        (
            "program_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("resolved_scenario".to_string(), serde_json::to_string(s)?),
    ]);
    m.extend(unrep_recorder::group::ship_metadata(s));
    Ok(m)
}

fn fmt(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.1} {unit}"))
}

/// The report on the terminal.
pub fn short(r: &GroupRecord, out: &Path) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} ({}), {} steps, state hash {}",
        r.scenario,
        r.profile.name(),
        r.steps,
        r.state_hash
    );
    for sh in &r.ships {
        let _ = write!(
            s,
            "  {:<12} {:<9} {:<28}",
            sh.name,
            format!("{:?}", sh.role).to_lowercase(),
            sh.hull
        );
        if let Some(m) = &sh.station {
            let _ = write!(
                s,
                " on station {}, RMS lateral {:.2} ft, closest alongside {}",
                fmt(m.time_to_station_s, "s"),
                m.rms_lat_err_ft,
                fmt(m.min_lat_sep_alongside_ft, "ft")
            );
        }
        if let Some(e) = sh.max_range_err_yd {
            let _ = write!(s, ", range held within {e:.1} yd");
        }
        if let (Some(e), Some(st)) = (sh.max_heading_err_deg, sh.steady) {
            let _ = write!(
                s,
                " heading within {e:.2} deg; alongside: rudder {:+.2} deg against {:+.0} ft lbf of interaction",
                st.mean_rudder_deg, st.mean_interaction_yaw_lbf_ft
            );
        }
        if let Some(b) = sh.breakaway {
            let _ = write!(
                s,
                "; breakaway at {:.0} s: clear in {}, closest {:.1} ft",
                b.at_s,
                fmt(b.time_to_safe_s, "s"),
                b.min_lat_sep_ft
            );
        }
        let _ = writeln!(s);
    }
    for p in &r.pairs {
        let _ = writeln!(
            s,
            "  {} - {}: closest clearance {:.1} ft at {:.0} s",
            p.a, p.b, p.min_clearance_ft, p.at_s
        );
    }
    let _ = writeln!(
        s,
        "results in {} (run.mcap: import docs/foxglove/unrep-group-layout.json in Foxglove)",
        out.display()
    );
    s
}

/// group-tracks.png (every ship relative to the control ship, in the frame
/// of the replenishment course) and group-lateral.png (each lateral
/// separation against time).
fn plot(r: &GroupRecord, s: &ResolvedScenario, dir: &Path) -> anyhow::Result<()> {
    let mut tracks = vec![];
    let mut lateral = vec![];
    for (i, rows) in r.rows.iter().enumerate() {
        if rows.is_empty() {
            continue;
        }
        let name = &s.ships[i].spec.name;
        let colour = COLOURS[i % COLOURS.len()];
        tracks.push(Series {
            label: name,
            points: rows.iter().map(|x| (x.sep_lat_ft, x.sep_long_ft)).collect(),
            color: colour,
        });
        if s.ships[i].role() == Role::Receiver {
            lateral.push(Series {
                label: name,
                points: rows.iter().map(|x| (x.t_s, x.sep_lat_ft.abs())).collect(),
                color: colour,
            });
        }
    }
    plots::draw(
        &dir.join("group-tracks.png"),
        &Chart {
            title: "every ship relative to the control ship",
            x_label: "lateral separation [ft] (starboard +)",
            y_label: "longitudinal separation [ft] (ahead +)",
            series: tracks,
            hlines: vec![],
            equal_aspect: false,
        },
        900,
        900,
    )?;
    plots::draw(
        &dir.join("group-lateral.png"),
        &Chart {
            title: "receivers: lateral separation from the control ship",
            x_label: "t [s]",
            y_label: "|lateral separation| [ft]",
            series: lateral,
            hlines: vec![(130.0, "station")],
            equal_aspect: false,
        },
        1000,
        600,
    )
}
