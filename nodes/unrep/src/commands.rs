//! One function per subcommand: check the arguments (bad input is exit 2,
//! naming the flag and the value), call the library, write the results all
//! or nothing.

use crate::cli::*;
use crate::output::Staged;
use crate::run::zenoh_config;
use anyhow::Context;
use std::path::Path;
use std::time::{Duration, Instant};
use unrep_msgs::config;

pub use crate::failure::*;

/// Runs one subcommand.
pub fn dispatch(cmd: Cmd) -> Done {
    match cmd {
        Cmd::Derive(a) => derive(a),
        Cmd::Advise(a) => advise(a),
        Cmd::Run(a) => crate::run::run(a),
        Cmd::Resume(a) => crate::run::resume(a),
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
    let h = match config::load_any_hull(&a.hull)? {
        config::AnyHull::Thesis(h) => *h,
        config::AnyHull::Mmg(h) => return derive_mmg(&h, a.json),
    };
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

/// `unrep derive` of an MMG hull: its straight running at the approach
/// speed and the sway-yaw motion linearised there, per side of beta_R.
fn derive_mmg(h: &config::MmgHull, json: bool) -> Done {
    use unrep_plant::mmg;
    let m = &h.mmg;
    let u = m.approach_speed_m_s;
    let n = mmg::trial_rps(m, u).map_err(|e| bad(format!("{}: {e}", h.name)))?;
    let lin = mmg::linearised(m, u, n);
    if json {
        return print_json(&serde_json::json!({
            "model": "mmg",
            "name": h.name,
            "approach_speed_m_s": u,
            "propeller_rps": n,
            "linearised": lin,
        }));
    }
    println!("{}: straight running at {u} m/s, {n:.4} 1/s", h.name);
    for (side, s) in ["beta_R < 0", "beta_R > 0"].iter().zip(&lin.sides) {
        let e = s.eigenvalues_per_s;
        println!(
            "  {side} (gamma_R = {}): sway-yaw eigenvalues {:.5} {:+.5}i, {:.5} {:+.5}i 1/s",
            s.gamma_r, e[0].0, e[0].1, e[1].0, e[1].1
        );
    }
    println!(
        "  {}",
        if lin.stable {
            "course-stable: a disturbed heading rate dies away with the rudder amidships"
        } else {
            "course-unstable: with the rudder amidships a small yaw rate grows (the ship needs steering to hold a course)"
        }
    );
    Ok(())
}

fn advise(a: AdviseArgs) -> Done {
    if !(a.step_deg.is_finite() && a.step_deg > 0.0 && a.step_deg <= 180.0) {
        return Err(bad(format!(
            "--step-deg = {}: must be above 0 and at most 180",
            a.step_deg
        )));
    }
    let s = unrep_sim::load_scenario(&a.scenario, a.profile, None)?;
    let table = unrep_sim::steady::courses(&s, a.step_deg);
    let Some((course, rudder)) = unrep_sim::steady::easiest(&s, &table) else {
        return Err(bad(format!(
            "{}: its control ship is held on its track (thesis-1996's guide): no rudder to advise on",
            a.scenario.display()
        )));
    };
    let own = s.scenario.supply.course_deg;
    let here = unrep_sim::steady::control_rudder_deg(&s, own);
    if a.json {
        return print_json(&serde_json::json!({
            "scenario": s.scenario.name,
            "course_deg": own,
            "rudder_deg": here.map(|h| h.0),
            "limit_deg": here.map(|h| h.1),
            "advised_course_deg": course,
            "advised_rudder_deg": rudder,
            "courses": table.iter().map(|(c, r, l)| serde_json::json!({"course_deg": c, "rudder_deg": r, "limit_deg": l})).collect::<Vec<_>>(),
        }));
    }
    let w = &s.scenario.wind;
    println!(
        "{} ({}): ship `{}` alone, wind {} kn from {} deg, current {} kn toward {} deg",
        s.scenario.name,
        s.profile(),
        s.ships[s.control_index()].name(),
        w.speed_kn,
        w.from_deg,
        s.scenario.current.speed_kn,
        s.scenario.current.toward_deg
    );
    println!("| course [deg] | steady rudder [deg] | of its limit |");
    println!("|---|---|---|");
    for (c, r, l) in &table {
        println!("| {c:.0} | {r:+.2} | {:.0} % |", 100.0 * r.abs() / l);
    }
    if let Some((r, l)) = here {
        println!("scenario's course {own} deg: {r:+.2} deg of {l:.0}");
    }
    println!("advised: course {course:.0} deg ({rudder:+.2} deg)");
    Ok(())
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
        crate::recorder_host::run(&a.run_id, &cfg, &mcap, a.live.as_deref())?;
        return Ok(());
    }
    if unrep_orchestra::nmea_host::is_bridge(&a.name) {
        unrep_orchestra::nmea_host::run(&a.run_id, &cfg, a.stats.as_ref(), &a.name)?;
        return Ok(());
    }
    if !crate::run::is_compute(&a.name) {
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
            last_t_s,
        } => {
            if steps < of {
                println!(
                    "identical ({messages} messages over {steps} steps; the log ends there, after step {} at t = {last_t_s:.2} s, of {of}: the run stopped early)",
                    steps.saturating_sub(1)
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
    let log = crate::replay::read_log(&a.log).map_err(bad)?;
    crate::replay::live_scenario(&log, &node, controller.as_deref()).map_err(bad)?;
    unrep_bus::config::default_runtime(&unrep_bus::embedded_config(0));
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let timeout = Duration::from_secs_f64(a.step_timeout_s);
    let r = crate::replay::replay(
        &log,
        &a.log,
        &node,
        controller.as_deref(),
        staged.path(),
        timeout,
    )?;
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
        mode: shard_mode(&a.sharding)?,
        out: &a.out,
        kind: "campaign",
        fingerprint: crate::shard::fingerprint(&(
            &s.scenario,
            &s.hull,
            &s.ships,
            &a.controllers,
            &seeds,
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
    for spec in &a.controller {
        let (ships, c) = s.controller_targets(spec).map_err(bad)?;
        in_process("the FMU's controller", &c)?;
        for i in ships {
            s = s.with_ship_controller(i, &c);
        }
    }
    ships_in_process(&s)?;
    let nodes = crate::fmu::nodes(&a.node, &s).map_err(bad)?;
    let lib = crate::fmu::library()?;
    let staged = Staged::new(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    for n in &nodes {
        crate::fmu::export(n, &s, &lib, staged.path())?;
    }
    if nodes.len() > 1 {
        std::fs::write(
            staged.path().join("OspSystemStructure.xml"),
            crate::fmu::osp_system_structure(&s, &nodes),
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
        mode: shard_mode(&a.sharding)?,
        out: &a.out,
        kind: "sweep",
        fingerprint: crate::shard::fingerprint(&(
            &s.scenario,
            &s.hull,
            &s.ships,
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
    /// Merge, waiting up to this long for missing parts [s].
    Merge(f64),
}

fn shard_mode(a: &crate::cli::Sharding) -> Result<Mode, Failure> {
    Ok(match (&a.shard, a.merge) {
        (Some(spec), _) => Mode::Shard(
            crate::shard::Shard::parse(spec, &|k| std::env::var(k).ok())
                .map_err(|e| bad(format!("--shard {spec}: {e}")))?,
        ),
        (None, true) => {
            let wait_s = a.merge_wait_s.unwrap_or(0.0);
            if !(wait_s.is_finite() && wait_s >= 0.0) {
                return Err(bad(format!(
                    "--merge-wait-s = {wait_s}: must be a number of seconds, 0 or more"
                )));
            }
            Mode::Merge(wait_s)
        }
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
            Mode::Merge(_) => 0,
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
            Mode::Merge(wait_s) => {
                let deadline = Instant::now() + Duration::from_secs_f64(*wait_s);
                loop {
                    let merged = crate::shard::merge(
                        self.out,
                        self.kind,
                        &self.fingerprint,
                        crate::shard::this_build(),
                        self.items,
                    );
                    match merged {
                        Err(crate::shard::MergeError::NotYet(_)) if Instant::now() < deadline => {
                            std::thread::sleep(Duration::from_secs(5));
                        }
                        r => return r.map(Some).map_err(|e| bad(e.to_string())),
                    }
                }
            }
            Mode::Shard(sh) => {
                sh.check_work(self.items, self.what)
                    .map_err(|e| bad(format!("--shard: {e}")))?;
                let which: Vec<usize> = (0..self.items).filter(|i| sh.owns(*i)).collect();
                let results = compute(&which)?;
                let part = crate::shard::Part::new(
                    self.kind,
                    &self.fingerprint,
                    *sh,
                    which.into_iter().zip(results).collect(),
                );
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
        s = s.with_controller(c);
    }
    ships_in_process(&s)?;
    let directions = crate::envelope::directions_of(&opts);
    let work = Work {
        mode: shard_mode(&a.sharding)?,
        out: &a.out,
        kind: "envelope",
        fingerprint: crate::shard::fingerprint(&(&s.scenario, &s.hull, &s.ships, &opts)),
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
    let nodes = unrep_msgs::flow::node_names(&s);
    if nodes.len() != crate::floor::COUPLING.len() {
        return Err(bad(format!(
            "{}: its run has {} nodes ({}); the floor `unrep bench` compares with is the shape of one ship's four (a two-ship run whose supply ship is on its track, as in thesis-1996 or with supply.kinematic = true)",
            a.scenario.display(),
            nodes.len(),
            nodes.join(", ")
        )));
    }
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
