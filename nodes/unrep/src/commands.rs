//! One function per subcommand: check the arguments (bad input is exit 2,
//! naming the flag and the value), call the library, write the results all
//! or nothing.

use crate::cli::*;
use crate::output::Staged;
use crate::results::{write_run, Ran};
use anyhow::Context;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};
use unrep_msgs::{config, ResolvedScenario};
use unrep_orchestra::resume::Continuation;

pub use crate::failure::*;

/// Runs one subcommand.
pub fn dispatch(cmd: Cmd) -> Done {
    match cmd {
        Cmd::Derive(a) => derive(a),
        Cmd::Run(a) => run(a),
        Cmd::Resume(a) => resume(a),
        Cmd::Node(a) => node(a),
        Cmd::Verify(a) => verify(a),
        Cmd::Replay(a) => replay(a),
        Cmd::Schemas(a) => schemas(a),
        Cmd::Recover(a) => {
            let n = unrep_recorder::recover(&a.input, &a.output)?;
            println!("recovered {n} messages into {}", a.output.display());
            Ok(())
        }
        Cmd::Router(a) => router(a),
        Cmd::Certs(a) => {
            crate::certs::generate(&a.out, &a.san, &a.names)?;
            let (n, d) = (a.names.len(), a.out.display());
            println!("wrote a CA, router and {n} process credentials into {d}");
            Ok(())
        }
        Cmd::Campaign(a) => campaign(a),
        Cmd::Sweep(a) => sweep(a),
        Cmd::Fmu(FmuCmd::Export(a)) => fmu_export(a),
        Cmd::Envelope(a) => envelope(a),
        Cmd::Bench(a) => bench(a),
        Cmd::BenchFloor(a) => {
            let cfg = unrep_bus::read_config(&a.zenoh, &a.role).map_err(bad)?;
            unrep_bus::config::default_runtime(&cfg);
            crate::floor::node(&a.role, a.steps, &a.run_id, &cfg)?;
            Ok(())
        }
        Cmd::Play(a) => play(a),
        Cmd::Maneuver(a) => crate::maneuver::cli(trial_args(a.trial)).map_err(|e| match e {
            crate::maneuver::Error::Config(c) => Failure::from(c),
            crate::maneuver::Error::Other(o) => Failure::from(o),
        }),
    }
}

fn play(a: PlayArgs) -> Done {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(bad(format!(
            "--rate = {}: must be a positive factor",
            a.rate
        )));
    }
    unrep_recorder::live::parse_addr(&a.live).map_err(|e| bad(format!("--live: {e:#}")))?;
    crate::play::play(&a.log, &a.live, a.rate, a.wait)
}

fn derive(a: DeriveArgs) -> Done {
    let (h, _) = config::load_hull(&a.hull)?;
    let d = unrep_plant::derive(&h, a.profile);
    if a.json {
        return print_json(&d);
    }
    print!("{}", crate::maneuver::derivatives_table(&d));
    let st = unrep_plant::derive::directional_stability(&h, a.profile);
    println!(
        "directional stability C' = Y'v (N'r - m'x'G) - N'v (Y'r - m'): {:.4e} ({}); without the rudders {:.4e} ({})",
        st.c,
        if st.c > 0.0 { "course-stable" } else { "course-unstable" },
        st.c_without_rudders,
        if st.c_without_rudders > 0.0 {
            "stable: larger rudders turn it tighter"
        } else {
            "unstable: in this linear model larger rudders turn it wider"
        }
    );
    Ok(())
}

/// The scenario of `unrep run` with its overrides, every flag checked.
fn run_scenario(a: &mut RunArgs) -> Result<ResolvedScenario, Failure> {
    let file = a.scenario.clone().expect("clap: a scenario without --from");
    let mut s = unrep_sim::load_scenario(&file, a.profile, a.seed)?;
    if s.is_group() {
        crate::group::check_flags(a)?;
    }
    if let Some(path) = a.controller.as_deref().and_then(|c| c.strip_prefix("fmu:")) {
        a.fmu_nodes.push(format!("controller=fmu:{path}"));
        a.controller = None;
    }
    nmea_flags(a, &mut s)?;
    if let Some(c) = &a.controller {
        if !unrep_msgs::CONTROLLERS.contains(&c.as_str()) {
            return Err(bad(format!(
                "--controller: unknown controller `{c}` (known: {})",
                unrep_msgs::CONTROLLERS.join(", ")
            )));
        }
        s.scenario.controller = c.clone();
    }
    if s.scenario.controller == "external" {
        if a.inproc {
            return Err(bad(
                "controller `external` is a separate process: run without --inproc",
            ));
        }
        if !a.manual.iter().any(|m| m == "controller") {
            a.manual.push("controller".into());
        }
    }
    check_run_flags(a)?;
    fmu_nodes(a)?;
    Ok(s)
}

/// `--nmea [IP:PORT]` and `--controller nmea[:SOURCE]`: the scenario's
/// `[nmea]` table (its defaults when it has none) with the listen address
/// and the command source; a device in the loop runs in real time.
fn nmea_flags(a: &mut RunArgs, s: &mut ResolvedScenario) -> Result<(), Failure> {
    let device = match a.controller.as_deref() {
        Some("nmea") => Some("server".to_string()),
        Some(c) => c.strip_prefix("nmea:").map(String::from),
        None => (s.scenario.controller == "nmea").then(|| {
            s.scenario
                .nmea
                .as_ref()
                .map_or("server".into(), |n| n.command_from.clone())
        }),
    };
    if a.nmea.is_none() && device.is_none() {
        return Ok(());
    }
    let mut n = s.scenario.nmea.clone().unwrap_or_default();
    if let Some(addr) = a.nmea.as_deref().filter(|x| !x.is_empty()) {
        n.listen = addr.to_string();
    }
    if let Some(d) = &device {
        n.command_from = d.clone();
        a.controller = Some("nmea".into());
        if a.inproc {
            return Err(bad("--controller nmea: a device steers through the bridge, a process: run without --inproc"));
        }
        if a.ctl.realtime.is_none() {
            eprintln!(
                "--controller nmea: a device keeps wall-clock time; running with --realtime 1"
            );
            a.ctl.realtime = Some(1.0);
        }
    }
    if a.inproc {
        return Err(bad(
            "--nmea: the bridge is a process of the run: run without --inproc",
        ));
    }
    s.scenario.nmea = Some(n);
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

/// `--node ROLE=fmu:PATH` options: (role, FMU file), each checked.
fn fmu_nodes(a: &RunArgs) -> Result<Vec<(String, std::path::PathBuf)>, Failure> {
    let mut out: Vec<(String, std::path::PathBuf)> = vec![];
    for spec in &a.fmu_nodes {
        let (role, path) = spec
            .split_once("=fmu:")
            .ok_or_else(|| bad(format!("--node {spec}: expected ROLE=fmu:PATH.fmu")))?;
        if !crate::node_host::COMPUTE.contains(&role) {
            return Err(bad(format!(
                "--node {spec}: `{role}` is no node an FMU can be (plant, disturbance, sensor, controller)"
            )));
        }
        if out.iter().any(|(r, _)| r == role) {
            return Err(bad(format!("--node {spec}: `{role}` given twice")));
        }
        let p = std::path::PathBuf::from(path);
        let p = p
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

/// The flags of a run that do not touch its scenario.
fn check_run_flags(a: &RunArgs) -> Result<(), Failure> {
    if let Some(x) = a.ctl.realtime {
        if !(x.is_finite() && x > 0.0) {
            return Err(bad(format!("--realtime = {x}: must be a positive factor")));
        }
        if a.inproc {
            return Err(bad("--realtime paces the zenoh run: run without --inproc"));
        }
    }
    for m in &a.manual {
        // A group's `<ship>.<kind>` is checked against its ships with the scenario.
        if !crate::node_host::COMPUTE.contains(&unrep_msgs::flow::kind_of(m))
            && m != unrep_msgs::control::RECORDER
            && m != unrep_orchestra::nmea_host::NMEA
        {
            return Err(bad(format!("--manual: unknown node `{m}`")));
        }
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
    fmus: Vec<(String, std::path::PathBuf)>,
    resume: Option<Arc<Continuation>>,
) -> crate::launcher::Options {
    let external = s.scenario.controller == "external";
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
    let fmus = fmu_nodes(&a)?;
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

fn run(mut a: RunArgs) -> Done {
    if let Some(from) = a.from.clone() {
        return crate::fork::run(&a, &from);
    }
    let s = run_scenario(&mut a)?;
    if s.is_group() {
        let s = s.with_controller(&s.scenario.controller.clone());
        return crate::group::run(&s, &a);
    }
    execute(a, &s, None)
}

/// `unrep resume`: the run of the log's scenario over zenoh, continued from its snapshots.
fn resume(r: ResumeArgs) -> Done {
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
    let a = RunArgs {
        scenario: Some(r.log),
        from: None,
        at: None,
        out: r.out,
        inproc: false,
        net: r.net,
        ctl: r.ctl,
        manual: vec![],
        controller: None,
        fmu_nodes: vec![],
        seed: None,
        profile: None,
        live: None,
        nmea: None,
    };
    if s.is_group() {
        return crate::group::run_continuing(&s, &a, Some(Arc::new(c)));
    }
    check_run_flags(&a)?;
    execute(a, &s, Some(Arc::new(c)))
}

/// Runs `s` (continuing `resume`) and writes its results into `a.out`.
fn execute(a: RunArgs, s: &ResolvedScenario, resume: Option<Arc<Continuation>>) -> Done {
    if let Some(m) = a
        .manual
        .iter()
        .find(|m| unrep_msgs::flow::ship_of(m).is_some())
    {
        return Err(bad(format!(
            "--manual: `{m}` is a group's node, and this scenario has no [[ship]] tables"
        )));
    }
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
        let rec = unrep_sim::run_inproc(s).map_err(anyhow::Error::from)?;
        (Ran::in_process(rec), staged)
    } else {
        run_zenoh(a, s, staged, resume)?
    };
    let summary = write_run(&staged, s, &ran, wall.elapsed().as_secs_f64())?;
    let rec = &ran.rec;
    staged.commit().context("moving results into place")?;
    if json {
        print_json(&summary)?;
    } else {
        print!("{}", crate::report::short(&summary, &out, live.as_deref()));
    }
    if let Some(i) = &ran.stopped {
        return Err(interrupted(i, &out));
    }
    match &rec.metrics.collision {
        // The run ended on contact: a failed run, with its summary and plots.
        Some(c) => Err(Failure::from(anyhow::anyhow!("{c}"))),
        None => Ok(()),
    }
}

/// The zenoh config process `name` reads (`default` without `--zenoh`),
/// with `--connect` applied; the threads zenoh will use are set from it.
fn zenoh_config(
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

fn node(a: NodeArgs) -> Done {
    let default = unrep_bus::child_config(&unrep_bus::embedded_config(7447));
    let cfg = zenoh_config(&a.net, &a.name, default)?;
    unrep_bus::config::default_runtime(&cfg);
    unrep_orchestra::logging::init_node();
    let _span = tracing::info_span!("node", node = %a.name, run_id = %a.run_id).entered();
    if a.name == unrep_msgs::control::RECORDER {
        let mcap = a
            .mcap
            .ok_or_else(|| bad("the recorder needs --mcap FILE"))?;
        let continues = a.continues.as_deref();
        crate::recorder_host::run(&a.run_id, &cfg, &mcap, a.live.as_deref(), continues)?;
        return Ok(());
    }
    if a.name == unrep_orchestra::nmea_host::NMEA {
        unrep_orchestra::nmea_host::run(&a.run_id, &cfg, a.stats.as_ref())?;
        return Ok(());
    }
    if !crate::node_host::COMPUTE.contains(&unrep_msgs::flow::kind_of(&a.name)) {
        return Err(bad(format!(
            "unknown node `{}` (known: plant, disturbance, sensor, controller, recorder, nmea; a group's <ship>.<plant|disturbance|sensor|controller>)",
            a.name
        )));
    }
    crate::node_host::run(&a.name, &a.run_id, &cfg, a.drop_steps, a.fmu.as_deref())?;
    Ok(())
}

fn verify(a: VerifyArgs) -> Done {
    if !a.log.exists() {
        return Err(bad(format!("{}: cannot read file", a.log.display())));
    }
    match crate::replay::verify(&a.log).map_err(bad)? {
        crate::replay::Verdict::Identical {
            messages,
            steps,
            of,
        } => {
            if steps < of {
                println!(
                    "identical ({messages} messages over {steps} steps; the log ends there, of {of}: the run stopped early)"
                );
            } else {
                println!("identical ({messages} messages over {steps} steps)");
            }
            Ok(())
        }
        crate::replay::Verdict::Diverged(d) => {
            println!(
                "diverges at step {} (t = {:.2} s): topic {}, field {}: logged {}, re-run {}",
                d.step, d.t_s, d.topic, d.field, d.logged, d.rerun
            );
            Err(Failure {
                code: EXIT_RUN_FAILED,
                err: anyhow::anyhow!("the log differs from a re-run at step {}", d.step),
            })
        }
    }
}

fn replay(a: ReplayArgs) -> Done {
    let (node, controller) = match a.live.split_once('=') {
        Some((n, c)) => (n.to_string(), Some(c.to_string())),
        None => (a.live.clone(), None),
    };
    if let Some(c) = &controller {
        if !["conning-officer", "station-keeper"].contains(&c.as_str()) {
            return Err(bad(format!(
                "--live: controller `{c}` cannot be started by replay"
            )));
        }
    }
    if !a.log.exists() {
        return Err(bad(format!("{}: cannot read file", a.log.display())));
    }
    unrep_bus::config::default_runtime(&unrep_bus::embedded_config(0));
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let timeout = Duration::from_secs_f64(a.step_timeout_s);
    let r = crate::replay::replay(&a.log, &node, controller.as_deref(), staged.path(), timeout)?;
    write_json(&staged.path().join("replay.json"), &r)?;
    staged.commit().context("moving results into place")?;
    print_json(&r)
}

fn schemas(a: SchemasArgs) -> Done {
    let out = &a.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    for (file, text) in crate::schema_files() {
        std::fs::write(out.join(file), text).map_err(anyhow::Error::from)?;
    }
    Ok(())
}

fn router(a: RouterArgs) -> Done {
    let mut cfg = match &a.config {
        Some(f) => unrep_bus::read_config(f, "router").map_err(bad)?,
        None => serde_json::json!({
            "mode": "router",
            "scouting": { "multicast": { "enabled": false } },
            "listen": { "endpoints": ["tcp/127.0.0.1:7447"] },
        }),
    };
    if cfg.get("mode").and_then(|m| m.as_str()) != Some("router") {
        return Err(bad(format!(
            "{}: mode must be \"router\"",
            a.config.as_deref().unwrap_or(Path::new("?")).display()
        )));
    }
    if !a.listen.is_empty() {
        unrep_bus::config::set_listen(&mut cfg, &a.listen).map_err(bad)?;
    }
    let session = unrep_bus::open(&cfg)?;
    let eps = cfg
        .pointer("/listen/endpoints")
        .map(|e| e.to_string())
        .unwrap_or_default();
    eprintln!("unrep router {} listening on {eps}", session.zid());
    // Until SIGTERM or SIGINT (as a container's PID 1 nothing else ends it:
    // a signal without a handler is ignored there).
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the signal handler")?;
    let sig = rt
        .block_on(async {
            use tokio::signal::unix::{signal, SignalKind};
            let (mut term, mut int) = (
                signal(SignalKind::terminate())?,
                signal(SignalKind::interrupt())?,
            );
            tokio::select! {
                _ = term.recv() => Ok::<_, std::io::Error>("SIGTERM"),
                _ = int.recv() => Ok("SIGINT"),
            }
        })
        .context("waiting for a signal")?;
    eprintln!("unrep router: {sig}, closing");
    drop(session);
    Ok(())
}

fn campaign(a: CampaignArgs) -> Done {
    let s = unrep_sim::load_scenario(&a.scenario, a.profile, None)?;
    let seeds = crate::campaign::parse_seeds(&a.seeds).map_err(|e| bad(format!("--seeds: {e}")))?;
    for c in &a.controllers {
        in_process("--controllers", c)?;
    }
    let pairs = crate::campaign::pairs(&a.controllers, &seeds);
    let work = Work {
        mode: shard_mode(a.shard.as_deref(), a.merge)?,
        out: &a.out,
        kind: "campaign",
        fingerprint: crate::shard::fingerprint(&(
            &s.scenario,
            &s.hull,
            &s.supply_hull,
            &a.controllers,
            &seeds,
            &s.ships,
        )),
        items: pairs.len(),
        what: "runs",
    };
    let Some(runs) = work.run(|which| crate::campaign::run_items(&s, &pairs, which))? else {
        return Ok(());
    };
    let c = crate::campaign::assemble(&s, &a.controllers, &seeds, runs);
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    write_json(&staged.path().join("campaign.json"), &c)?;
    std::fs::write(staged.path().join("campaign.md"), c.markdown()).map_err(anyhow::Error::from)?;
    c.plot(staged.path())?;
    staged.commit().context("moving results into place")?;
    print!("{}", c.markdown());
    Ok(())
}

fn fmu_export(a: FmuExportArgs) -> Done {
    let mut s = unrep_sim::load_scenario(&a.scenario, a.profile, a.seed)?;
    let nodes = crate::fmu::nodes(&a.node).map_err(bad)?;
    if let Some(c) = &a.controller {
        s.scenario.controller = c.clone();
    }
    in_process("the FMU's controller", &s.scenario.controller)?;
    let lib = crate::fmu::library()?;
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    for n in &nodes {
        crate::fmu::export(n, &s, &lib, staged.path())?;
    }
    if nodes.len() > 1 {
        std::fs::write(
            staged.path().join("OspSystemStructure.xml"),
            crate::fmu::osp_system_structure(&s),
        )
        .map_err(anyhow::Error::from)?;
    }
    staged.commit().context("moving results into place")?;
    for n in &nodes {
        println!(
            "{}",
            a.out
                .join(format!("{}.fmu", crate::fmu::model_identifier(n)))
                .display()
        );
    }
    Ok(())
}

fn sweep(a: SweepArgs) -> Done {
    let s = unrep_sim::load_scenario(&a.scenario, a.profile, None)?;
    let seeds = crate::campaign::parse_seeds(&a.seeds).map_err(|e| bad(format!("--seeds: {e}")))?;
    for c in &a.controllers {
        in_process("--controllers", c)?;
    }
    let vary = a
        .vary
        .iter()
        .map(|v| crate::sweep::Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(format!("--vary {e}")))?;
    let variants = crate::sweep::variants(&s, &vary).map_err(|e| bad(format!("--vary {e}")))?;
    let jobs = crate::sweep::jobs_of(variants.len(), &a.controllers, &seeds);
    let work = Work {
        mode: shard_mode(a.shard.as_deref(), a.merge)?,
        out: &a.out,
        kind: "sweep",
        fingerprint: crate::shard::fingerprint(&(
            &s.scenario,
            &s.hull,
            &s.supply_hull,
            &vary,
            &a.controllers,
            &seeds,
        )),
        items: jobs.len(),
        what: "runs and handling trials",
    };
    let bar = indicatif::ProgressBar::new(work.share() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs and handling trials  {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let tick = || bar.inc(1);
    let done = work.run(|which| crate::sweep::run_jobs(&variants, &jobs, which, &tick))?;
    bar.finish_and_clear();
    let Some(done) = done else {
        return Ok(());
    };
    let w = crate::sweep::assemble(&s, &vary, &a.controllers, &seeds, &variants, done)?;
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    write_json(&staged.path().join("sweep.json"), &w)?;
    std::fs::write(staged.path().join("sweep.md"), w.markdown()).map_err(anyhow::Error::from)?;
    w.plot(staged.path())?;
    staged.commit().context("moving results into place")?;
    print!("{}", w.markdown());
    Ok(())
}

/// How a shardable command (campaign, sweep, envelope) does its work.
enum Mode {
    All,
    Shard(crate::shard::Shard),
    Merge,
}

fn shard_mode(shard: Option<&str>, merge: bool) -> Result<Mode, Failure> {
    Ok(match (shard, merge) {
        (Some(spec), _) => Mode::Shard(
            crate::shard::Shard::parse(spec, &|k| std::env::var(k).ok())
                .map_err(|e| bad(format!("--shard {spec}: {e}")))?,
        ),
        (None, true) => Mode::Merge,
        (None, false) => Mode::All,
    })
}

/// A shardable command's work: `items` work items of `kind`, whose inputs
/// hash to `fingerprint`.
struct Work<'a> {
    mode: Mode,
    out: &'a Path,
    kind: &'static str,
    fingerprint: String,
    items: usize,
    what: &'static str,
}

impl Work<'_> {
    /// How many items this invocation computes.
    fn share(&self) -> usize {
        match &self.mode {
            Mode::All => self.items,
            Mode::Shard(sh) => (0..self.items).filter(|i| sh.owns(*i)).count(),
            Mode::Merge => 0,
        }
    }

    /// Every item's result in order (the whole work, or the merged parts),
    /// or None once a shard has written its part.
    fn run<T: serde::Serialize + serde::de::DeserializeOwned>(
        &self,
        compute: impl FnOnce(&[usize]) -> anyhow::Result<Vec<T>>,
    ) -> Result<Option<Vec<T>>, Failure> {
        match &self.mode {
            Mode::All => Ok(Some(compute(&(0..self.items).collect::<Vec<_>>())?)),
            Mode::Merge => crate::shard::merge(self.out, self.kind, &self.fingerprint, self.items)
                .map(Some)
                .map_err(bad),
            Mode::Shard(sh) => {
                sh.check_work(self.items, self.what)
                    .map_err(|e| bad(format!("--shard: {e}")))?;
                let which: Vec<usize> = (0..self.items).filter(|i| sh.owns(*i)).collect();
                let results = compute(&which)?;
                let part = crate::shard::Part {
                    unrep_part: crate::shard::PART_VERSION,
                    kind: self.kind.to_string(),
                    fingerprint: self.fingerprint.clone(),
                    shard: sh.k,
                    of: sh.n,
                    items: which.into_iter().zip(results).collect(),
                };
                let name = crate::shard::part_name(self.kind, *sh);
                let staged = Staged::new(self.out)
                    .with_context(|| format!("creating {}", self.out.display()))?;
                write_json(&staged.path().join(&name), &part)?;
                staged.commit().context("moving results into place")?;
                println!(
                    "shard {} of {}: {} of {} {} in {}",
                    sh.k,
                    sh.n,
                    part.items.len(),
                    self.items,
                    self.what,
                    self.out.join(name).display()
                );
                Ok(None)
            }
        }
    }
}

/// The options of `unrep envelope`, every flag checked.
fn envelope_options(
    a: &EnvelopeArgs,
    first_seed: u64,
) -> Result<crate::envelope::Options, Failure> {
    let seeds = match &a.seeds {
        Some(t) => crate::campaign::parse_seeds(t).map_err(|e| bad(format!("--seeds: {e}")))?,
        None => (0..3).map(|i| first_seed + i).collect(),
    };
    let (step, max, tol) = (a.step_deg, a.max_kn, a.tol_kn);
    let n = 360.0 / step;
    if !(step > 0.0 && (n - n.round()).abs() < 1e-9) {
        return Err(bad(format!("--step-deg = {step}: must divide 360")));
    }
    if !(max.is_finite() && max > 0.0 && max <= 100.0) {
        return Err(bad(format!("--max-kn = {max}: must lie in (0, 100]")));
    }
    if !(tol.is_finite() && tol > 0.0 && tol < max) {
        return Err(bad(format!(
            "--tol-kn = {tol}: must be positive and below --max-kn"
        )));
    }
    Ok(crate::envelope::Options {
        step_deg: step,
        max_kn: max,
        tol_kn: tol,
        seeds,
    })
}

fn envelope(a: EnvelopeArgs) -> Done {
    let mut s = unrep_sim::load_scenario(&a.scenario, a.profile, a.seed)?;
    let opts = envelope_options(&a, s.seed())?;
    if let Some(c) = &a.controller {
        in_process("--controller", c)?;
        s.scenario.controller = c.clone();
    } else if s.scenario.controller == "external" {
        return Err(bad(
            "the scenario's controller is `external`: name one with --controller",
        ));
    }
    let directions = crate::envelope::directions_of(&opts);
    let work = Work {
        mode: shard_mode(a.shard.as_deref(), a.merge)?,
        out: &a.out,
        kind: "envelope",
        fingerprint: crate::shard::fingerprint(&(&s.scenario, &s.hull, &s.supply_hull, &opts)),
        items: directions.len(),
        what: "directions",
    };
    let per_direction = crate::envelope::max_runs(&opts) / directions.len() as u64;
    let bar = indicatif::ProgressBar::new(per_direction * work.share() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos} runs (at most {len})  {elapsed_precise}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let tick = || bar.inc(1);
    let found = work.run(|which| crate::envelope::run_directions(&s, &opts, which, &tick))?;
    bar.finish_and_clear();
    let Some(found) = found else {
        return Ok(());
    };
    let e = crate::envelope::assemble(&s, &opts, found);
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    write_json(&staged.path().join("envelope.json"), &e)?;
    std::fs::write(staged.path().join("envelope.md"), e.markdown()).map_err(anyhow::Error::from)?;
    e.plot(&staged.path().join("envelope.png"))?;
    staged.commit().context("moving results into place")?;
    print!("{}", e.markdown());
    Ok(())
}

fn bench(a: BenchArgs) -> Done {
    let s = unrep_sim::load_scenario(&a.scenario, None, None)?;
    if a.steps == 0 || a.reps == 0 || a.helics_steps == 0 {
        return Err(bad("--steps, --reps and --helics-steps must be at least 1"));
    }
    unrep_bus::config::default_runtime(&unrep_bus::embedded_config(0));
    let local = match a.transport.as_str() {
        "tcp" => unrep_bus::Local::Tcp,
        "unixsock" => unrep_bus::Local::Unixsock,
        other => return Err(bad(format!("--transport = {other}: tcp or unixsock"))),
    };
    let helics = if a.no_helics {
        Err("left out (--no-helics)".to_string())
    } else {
        crate::bench::Helics::find(&a.python, a.helics_steps)
    };
    let plan = crate::bench::Plan {
        steps: a.steps,
        reps: a.reps,
        local,
        helics,
    };
    let r = crate::bench::run(&s, &plan, !a.json)?;
    if a.json {
        return print_json(&r);
    }
    print!("{}", r.table());
    Ok(())
}

fn trial_args(t: Trial) -> crate::maneuver::Args {
    use crate::maneuver::{Args, Kind};
    let (kind, hull, speed_kn, profile, json, out) = match t {
        Trial::Turning {
            hull,
            rudder_deg,
            speed_kn,
            profile,
            json,
            out,
        } => (
            Kind::Turning { rudder_deg },
            hull,
            speed_kn,
            profile,
            json,
            out,
        ),
        Trial::Zigzag {
            hull,
            angle_deg,
            speed_kn,
            profile,
            json,
            out,
        } => (
            Kind::Zigzag { angle_deg },
            hull,
            speed_kn,
            profile,
            json,
            out,
        ),
        Trial::Imo {
            hull,
            speed_kn,
            profile,
            json,
            out,
        } => (Kind::Imo, hull, speed_kn, profile, json, out),
    };
    Args {
        kind,
        hull,
        speed_kn,
        profile,
        json,
        out,
    }
}
