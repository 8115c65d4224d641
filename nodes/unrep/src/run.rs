//! `unrep run` and `unrep resume`: the one run path of every scenario,
//! two ships or a group. Check every flag against the scenario's ships
//! (bad input is exit 2, naming the flag and the value), run in process or
//! over zenoh, write the results all or nothing.

use crate::cli::*;
use crate::failure::*;
use crate::output::Staged;
use crate::results::{write_run, Ran};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use unrep_msgs::flow::{kind_of, node_names, node_of};
use unrep_msgs::ResolvedScenario;
use unrep_orchestra::resume::Continuation;

/// Controllers that run as processes of their own, not in process.
const PROCESS_CONTROLLERS: [&str; 2] = ["external", "nmea"];

/// `--controller [SHIP=]NAME`, each: a built-in controller, `external` (a
/// process started by hand: the ship's controller node is left to it),
/// `fmu:PATH` (the ship's controller node an FMU), `nmea[:SOURCE]` (a
/// device at the ship's helm, through its bridge).
fn controller_flags(a: &mut RunArgs, s: &mut ResolvedScenario) -> Result<(), Failure> {
    for spec in a.controller.clone() {
        let (ships, c) = s.controller_targets(&spec).map_err(bad)?;
        for i in ships {
            let node = node_of(s, i, "controller");
            if let Some(path) = c.strip_prefix("fmu:") {
                a.fmu_nodes.push(format!("{node}=fmu:{path}"));
                continue;
            }
            let name = if c == "nmea" || c.starts_with("nmea:") {
                nmea_device(a, s, i, c.strip_prefix("nmea:"))?;
                "nmea".to_string()
            } else {
                c.clone()
            };
            if !unrep_msgs::CONTROLLERS.contains(&name.as_str()) {
                return Err(bad(format!(
                    "--controller: unknown controller `{c}` (known: {}, fmu:PATH.fmu)",
                    unrep_msgs::CONTROLLERS.join(", ")
                )));
            }
            *s = s.with_ship_controller(i, &name);
        }
    }
    for (i, ship) in s.ships.iter().enumerate() {
        let c = ship.controller.as_str();
        if PROCESS_CONTROLLERS.contains(&c) && a.inproc {
            return Err(bad(format!(
                "ship `{}`: controller `{c}` (--controller, or its table) is a separate process: run without --inproc",
                ship.name()
            )));
        }
        let node = node_of(s, i, "controller");
        if c == "external" && !a.manual.iter().any(|m| m == node) {
            a.manual.push(node.to_string());
        }
    }
    Ok(())
}

/// A device at ship `i`'s helm (`--controller [SHIP=]nmea[:SOURCE]`):
/// the ship's own bridge, or else the scenario's `[nmea]` table (its
/// defaults when it has none) made to speak for that ship; its commands
/// from `source` (default the bridge's server).
fn nmea_device(
    a: &mut RunArgs,
    s: &mut ResolvedScenario,
    i: usize,
    source: Option<&str>,
) -> Result<(), Failure> {
    if s.ships[i].spec.nmea.is_some() {
        let set = |n: &mut Option<unrep_msgs::config::Nmea>| {
            if let (Some(n), Some(src)) = (n.as_mut(), source) {
                n.command_from = src.to_string();
            }
        };
        set(&mut s.ships[i].spec.nmea);
        if let Some(spec) = s.scenario.ships.get_mut(i) {
            set(&mut spec.nmea);
        }
    } else {
        let mut n = s.scenario.nmea.clone().unwrap_or_default();
        if let Some(src) = source {
            n.command_from = src.to_string();
        }
        if s.is_group() {
            n.ship = Some(s.ships[i].name().to_string());
        }
        s.scenario.nmea = Some(n);
    }
    if a.inproc {
        return Err(bad(
            "--controller nmea: a device steers through the bridge, a process: run without --inproc",
        ));
    }
    Ok(())
}

/// `--nmea [IP:PORT]` (the scenario's `[nmea]` table, its defaults when it
/// has none, listening there), and a ship whose controller is `nmea` (a
/// device keeps wall-clock time: `--realtime 1` unless given); the
/// scenario checked again.
fn nmea_flags(a: &mut RunArgs, s: &mut ResolvedScenario) -> Result<(), Failure> {
    let device = s.ships.iter().any(|x| x.controller == "nmea");
    if a.nmea.is_none() && !device {
        return Ok(());
    }
    if a.inproc {
        return Err(bad(
            "--nmea: the bridge is a process of the run: run without --inproc",
        ));
    }
    if let Some(addr) = &a.nmea {
        let mut n = s.scenario.nmea.clone().unwrap_or_default();
        if !addr.is_empty() {
            n.listen = addr.clone();
        }
        s.scenario.nmea = Some(n);
    }
    if device && a.ctl.realtime.is_none() {
        eprintln!("--controller nmea: a device keeps wall-clock time; running with --realtime 1");
        a.ctl.realtime = Some(1.0);
    }
    if let Some(x) = a.ctl.realtime {
        // A device's silence is in wall time: in simulated time, times the pace.
        s.scenario.nmea.iter_mut().for_each(|n| n.pace(x));
        for ship in &mut s.ships {
            ship.spec.nmea.iter_mut().for_each(|n| n.pace(x));
        }
        for spec in &mut s.scenario.ships {
            spec.nmea.iter_mut().for_each(|n| n.pace(x));
        }
    }
    let file = s.scenario_file.clone();
    s.scenario.validate(&file).map_err(|e| {
        let m = e.to_string();
        bad(m.replace(
            "field `nmea.command_from`",
            "--controller nmea:SOURCE (nmea.command_from)",
        ))
    })?;
    Ok(())
}

/// The scenario of `unrep run` with its overrides, every flag checked.
fn run_scenario(a: &mut RunArgs) -> Result<ResolvedScenario, Failure> {
    let file = a.scenario.clone().expect("clap: a scenario without --from");
    let mut s = unrep_sim::load_scenario(&file, a.profile, a.seed)?;
    controller_flags(a, &mut s)?;
    if a.profile.is_none() && !crate::results::device_on_thesis(&s).is_empty() {
        // A device at the helm steers the ship in real time: corrected,
        // unless the user names thesis-1996 (then the run is warned).
        eprintln!(
            "a device at the helm: running the corrected profile (the scenario names thesis-1996, whose rudder and yaw are not those of the real ship; --profile thesis-1996 keeps it, with a warning)"
        );
        s = unrep_sim::load_scenario(&file, Some(unrep_msgs::Profile::Corrected), a.seed)?;
        controller_flags(a, &mut s)?;
    }
    nmea_flags(a, &mut s)?;
    check_run_flags(a, &s)?;
    fmu_nodes(a, &s)?;
    Ok(s)
}

/// `--node NODE=fmu:PATH` options: (node, FMU file), each checked against
/// the run's nodes (`plant`, ..., or a ship's `<ship>.<kind>`).
fn fmu_nodes(a: &RunArgs, s: &ResolvedScenario) -> Result<Vec<(String, PathBuf)>, Failure> {
    let nodes = node_names(s);
    let mut out: Vec<(String, PathBuf)> = vec![];
    for spec in &a.fmu_nodes {
        let (role, path) = spec
            .split_once("=fmu:")
            .ok_or_else(|| bad(format!("--node {spec}: expected NODE=fmu:PATH.fmu")))?;
        if !nodes.contains(&role) {
            return Err(bad(format!(
                "--node {spec}: `{role}` is no node of the run an FMU can be ({})",
                nodes.join(", ")
            )));
        }
        if out.iter().any(|(r, _)| r == role) {
            return Err(bad(format!("--node {spec}: `{role}` given twice")));
        }
        let p = PathBuf::from(path)
            .canonicalize()
            .map_err(|e| bad(format!("--node {spec}: {path}: {e}")))?;
        if a.inproc {
            return Err(bad(format!(
                "--node {spec}: an FMU node runs as its own process: run without --inproc"
            )));
        }
        out.push((role.to_string(), p));
    }
    Ok(out)
}

/// The flags of a run that concern its processes, checked against its nodes.
fn check_run_flags(a: &RunArgs, s: &ResolvedScenario) -> Result<(), Failure> {
    if let Some(x) = a.ctl.realtime {
        if !(x.is_finite() && x > 0.0) {
            return Err(bad(format!("--realtime = {x}: must be a positive factor")));
        }
        if a.inproc {
            return Err(bad("--realtime paces the zenoh run: run without --inproc"));
        }
    }
    let nodes = node_names(s);
    for m in &a.manual {
        let known = nodes.contains(&m.as_str())
            || m == unrep_msgs::control::RECORDER
            || m == unrep_orchestra::nmea_host::NMEA;
        if !known {
            return Err(bad(format!(
                "--manual: the run has no node `{m}` (its nodes: {}, recorder, nmea)",
                nodes.join(", ")
            )));
        }
        if a.inproc {
            return Err(bad(
                "--manual is for a run over zenoh: run without --inproc",
            ));
        }
    }
    if a.ctl.run_id.is_some() && a.inproc {
        return Err(bad(
            "--run-id is for a run over zenoh: run without --inproc",
        ));
    }
    if let Some(addr) = &a.live {
        check_live(addr, a.inproc)?;
    }
    let t = a.ctl.step_timeout_s;
    if !(t.is_finite() && t > 0.0) {
        return Err(bad(format!(
            "--step-timeout-s = {t}: must be a positive number"
        )));
    }
    Ok(())
}

/// `--live HOST:PORT` names an address the recorder will be able to listen on.
fn check_live(addr: &str, inproc: bool) -> Result<(), Failure> {
    if inproc {
        return Err(bad(
            "--live is served by the recorder process: run without --inproc",
        ));
    }
    let (host, port) =
        unrep_recorder::live::parse_addr(addr).map_err(|e| bad(format!("--live: {e:#}")))?;
    if port == 0 {
        return Err(bad(format!(
            "--live = {addr}: give the port Foxglove will connect to (not 0)"
        )));
    }
    // Bound and released at once: a port in use is bad input, before any process starts.
    std::net::TcpListener::bind((host.as_str(), port))
        .map(drop)
        .map_err(|e| bad(format!("--live = {addr}: cannot listen there: {e}")))
}

/// A run a signal stopped: its results up to the step reached are written;
/// the exit code is the shell's for the signal (130 SIGINT, 143 SIGTERM).
pub fn interrupted(i: &unrep_orchestra::launcher::machine::Interrupted, out: &Path) -> Failure {
    Failure {
        code: i.exit_code(),
        err: anyhow::anyhow!(
            "interrupted ({}) at t = {:.2} s (step {}); results up to there in {}",
            i.signal,
            i.t_s,
            i.step,
            out.display()
        ),
    }
}

/// The launcher's options from `unrep run`'s flags.
pub fn launcher_options(
    a: &RunArgs,
    s: &ResolvedScenario,
    fmus: Vec<(String, PathBuf)>,
    resume: Option<Arc<Continuation>>,
) -> crate::launcher::Options {
    let external = s.ships.iter().any(|x| x.controller == "external");
    crate::launcher::Options {
        zenoh: a.net.zenoh.clone(),
        connect: a.net.connect.clone(),
        run_id: a.ctl.run_id.clone(),
        step_timeout: Duration::from_secs_f64(a.ctl.step_timeout_s),
        join_timeout: Duration::from_secs(if external { 120 } else { 30 }),
        manual: a.manual.clone(),
        realtime: a.ctl.realtime,
        live: a.live.clone(),
        resume,
        no_restart: a.ctl.no_restart,
        local: unrep_bus::Local::Tcp,
        fmus,
    }
}

/// The zenoh run of `unrep run`; on failure the staged directory is kept
/// (run.mcap, valid to the failure, and the node logs explain it).
fn run_zenoh(
    a: RunArgs,
    s: &ResolvedScenario,
    staged: Staged,
    resume: Option<Arc<Continuation>>,
) -> Result<(Ran, Staged), Failure> {
    let resumed_from = resume.as_ref().map(|c| crate::report::ResumedFrom {
        log: c.resume.parent.clone(),
        step: c.resume.step,
        t_s: s.clock().at(c.resume.step).t_s(),
    });
    let fmus = fmu_nodes(&a, s)?;
    let opts = launcher_options(&a, s, fmus, resume);
    if let Some(addr) = &opts.live {
        eprintln!("live: open ws://{addr} in Foxglove (Open connection -> Foxglove WebSocket)");
    }
    let log = staged.path().join("logs").join("launcher.log");
    unrep_orchestra::logging::init_launcher(Some(&log))
        .with_context(|| format!("creating {}", log.display()))?;
    match crate::launcher::run(s, staged.path(), &opts) {
        Ok(r) => Ok((
            Ran {
                rec: r.record,
                rejected: Some(r.rejected),
                lockstep_wall_s: Some(r.lockstep_wall_s),
                processes: Some(r.processes),
                launcher: r.launcher,
                run_id: Some(r.run_id),
                realtime: opts.realtime,
                paced: r.overruns.zip(r.max_lateness_ms),
                stopped: r.stopped,
                resumed_from,
                restarts: r.restarts,
            },
            staged,
        )),
        Err(e) => {
            let _ = staged.commit();
            Err(Failure::from(anyhow::Error::from(e)))
        }
    }
}

/// `unrep run`: a fork of a logged run (`--from`), or the scenario.
pub fn run(mut a: RunArgs) -> Done {
    if let Some(from) = a.from.clone() {
        return crate::fork::run(&a, &from);
    }
    let s = run_scenario(&mut a)?;
    for w in crate::results::warnings(&s) {
        eprintln!("unrep: warning: {w}");
    }
    execute(a, &s, None)
}

/// `unrep resume`: the run of the log's scenario over zenoh, continued from its snapshots.
pub fn resume(r: ResumeArgs) -> Done {
    let log = unrep_orchestra::replay::read_log(&r.log).map_err(bad)?;
    let c = unrep_orchestra::resume::continuation(&log, &r.log, u64::MAX).map_err(bad)?;
    let s = c.scenario.clone();
    eprintln!(
        "resuming {} at t = {:.2} s (step {} of {})",
        r.log.display(),
        s.clock().at(c.resume.step).t_s(),
        c.resume.step,
        s.steps() + 1
    );
    let mut a = RunArgs {
        scenario: Some(r.log),
        from: None,
        at: None,
        out: r.out,
        inproc: false,
        net: r.net,
        ctl: r.ctl,
        manual: vec![],
        controller: vec![],
        fmu_nodes: vec![],
        seed: None,
        profile: None,
        live: None,
        nmea: None,
    };
    for (i, ship) in s.ships.iter().enumerate() {
        if ship.controller == "external" {
            a.manual.push(node_of(&s, i, "controller").to_string());
        }
    }
    check_run_flags(&a, &s)?;
    execute(a, &s, Some(Arc::new(c)))
}

/// Runs `s` in this process, writing its log as the steps go: every
/// node's outputs, every ship's fix, the 3D scene, and every node's
/// snapshot at each checkpoint and at the end, so that the log resumes
/// and forks as a zenoh run's does.
fn run_inproc(s: &ResolvedScenario, dir: &Path) -> anyhow::Result<unrep_sim::RunRecord> {
    let meta = unrep_recorder::run_metadata(
        s,
        &unrep_recorder::runlog::Writer {
            run_id: None,
            program_version: env!("CARGO_PKG_VERSION"),
            msgs_version: unrep_msgs::MSGS_VERSION,
            continues: None,
        },
    )?;
    let mut log = unrep_recorder::RunLog::create(&dir.join("run.mcap"), s, meta)?;
    let (every, last) = (s.checkpoint_steps(), s.steps());
    let mut failed = None;
    let rec = unrep_sim::run_checkpointed(s, |k, out, run| {
        if failed.is_some() {
            return;
        }
        let next = k + 1;
        let snaps = if next > last {
            run.snapshots(s, next, unrep_msgs::control::SNAP_END)
        } else if next.is_multiple_of(every) {
            run.snapshots(s, next, unrep_msgs::control::SNAP_CHECKPOINT)
        } else {
            vec![]
        };
        failed = log.step(k, out).and_then(|()| log.snapshots(&snaps)).err();
    })?;
    if let Some(e) = failed {
        return Err(e.context("writing run.mcap"));
    }
    log.finish().context("finishing run.mcap")?;
    Ok(rec)
}

/// Runs `s` (continuing `resume`) and writes its results into `a.out`.
fn execute(a: RunArgs, s: &ResolvedScenario, resume: Option<Arc<Continuation>>) -> Done {
    if !a.inproc {
        let cfg = zenoh_config(
            &a.net,
            unrep_bus::COORDINATOR,
            unrep_bus::embedded_config(0),
        )?;
        unrep_bus::config::default_runtime(&cfg);
    }
    let out = a.out.clone();
    let (json, live) = (a.ctl.json, a.live.clone());
    let staged = Staged::new(&out)
        .with_context(|| format!("creating output directory {}", out.display()))?;
    let wall = Instant::now();
    let (ran, staged) = if a.inproc {
        (Ran::in_process(run_inproc(s, staged.path())?), staged)
    } else {
        run_zenoh(a, s, staged, resume)?
    };
    let summary = write_run(&staged, s, &ran, wall.elapsed().as_secs_f64())?;
    staged.commit().context("moving results into place")?;
    if json {
        print_json(&summary)?;
    } else {
        print!("{}", crate::report::short(&summary, &out, live.as_deref()));
    }
    if let Some(i) = &ran.stopped {
        return Err(interrupted(i, &out));
    }
    match &ran.rec.collision {
        // The run ended on contact: a failed run, with its summary and plots.
        Some(c) => Err(Failure::from(anyhow::anyhow!("{c}"))),
        None => Ok(()),
    }
}

/// The zenoh config process `name` reads (`default` without `--zenoh`),
/// with `--connect` applied; the threads zenoh will use are set from it.
pub fn zenoh_config(
    net: &ZenohArgs,
    name: &str,
    default: serde_json::Value,
) -> Result<serde_json::Value, Failure> {
    let mut cfg = match &net.zenoh {
        Some(f) => unrep_bus::read_config(f, name).map_err(bad)?,
        None => default,
    };
    if !net.connect.is_empty() {
        unrep_bus::config::set_connect(&mut cfg, &net.connect).map_err(bad)?;
    }
    Ok(cfg)
}

/// Whether `node` is a compute node's name (`plant`, `oiler.plant`).
pub fn is_compute(node: &str) -> bool {
    unrep_msgs::NODE_NAMES.contains(&kind_of(node))
}
