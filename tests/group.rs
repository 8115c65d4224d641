//! Issue 24 end to end: `unrep run` of a replenishment group, and bad
//! `[[ship]]` tables (exit 2, naming the ship's table and field).

mod common;

/// unrep-group's text with `edit` applied, written into `dir`.
fn edited(dir: &std::path::Path, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let hulls = common::root().join("config/hulls");
    let text = std::fs::read_to_string(common::scenario("unrep-group"))
        .unwrap()
        .replace("\"../hulls/", &format!("\"{}/", hulls.display()));
    let p = dir.join("group.toml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

/// unrep-group's text `duration_s` long, its course change at `at_s`.
fn shortened(text: String, duration_s: f64, at_s: f64) -> String {
    text.replace(
        "duration_s = 900.0",
        &format!("duration_s = {duration_s:.1}"),
    )
    .replace("at_s = 600.0", &format!("at_s = {at_s:.1}"))
}

/// unrep-group in `dir`, `duration_s` long, its course change at `at_s`.
fn cut(dir: &std::path::Path, duration_s: f64, at_s: f64) -> std::path::PathBuf {
    edited(dir, |t| shortened(t, duration_s, at_s))
}

fn run(p: &std::path::Path, out: &std::path::Path, inproc: bool) -> std::process::Output {
    let (p, o) = (p.to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["run", p, "--out", o];
    if inproc {
        args.push("--inproc");
    }
    common::unrep(&args)
}

/// run.mcap, read by the Python mcap reader: every ship's channels, every
/// step; at the end each receiver's fix is its station's distance from
/// the oiler's on the WGS-84 ellipsoid (geographiclib's inverse problem).
fn check_log(log: &std::path::Path, names: &[&str]) {
    let py = common::python_with(&["mcap", "geographiclib"]);
    let script = r#"
import json, sys
from mcap.reader import make_reader
from geographiclib.geodesic import Geodesic
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    counts = {c.topic: s.statistics.channel_message_counts.get(c.id, 0) for c in s.channels.values()}
    last = {}
    for _, ch, m in r.iter_messages(topics=[t for t in counts if t.endswith("/fix")]):
        last[ch.topic] = json.loads(m.data)
o = last["/oiler/fix"]
d = {k: Geodesic.WGS84.Inverse(o["latitude"], o["longitude"], v["latitude"], v["longitude"])["s12"] / 0.3048 for k, v in last.items()}
print(json.dumps({"counts": counts, "range_ft": d}))
"#;
    let o = std::process::Command::new(py)
        .args(["-c", script, log.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let counts = r["counts"].as_object().unwrap();
    // Every ship's four node channels, its fix and its nodes' snapshots;
    // each receiver's and the lifeguard's station; the 3D scene; the
    // control events (none in process).
    assert_eq!(counts.len(), 4 * 9 + 3 + 3 + 1, "{counts:?}");
    for ship in names {
        for ch in [
            "plant/state",
            "disturbance/forces",
            "sensor/measurement",
            "controller/command",
            "fix",
        ] {
            assert_eq!(counts[&format!("/{ship}/{ch}")], 18001, "/{ship}/{ch}");
        }
    }
    let range = |ship: &str| r["range_ft"][ship].as_f64().unwrap();
    for ship in ["/starboard/fix", "/port/fix"] {
        assert!(
            (range(ship) - 130.0).abs() < 15.0,
            "{ship}: {} ft",
            range(ship)
        );
    }
    assert!(
        (range("/lifeguard/fix") - 3000.0).abs() < 150.0,
        "{}",
        range("/lifeguard/fix")
    );
}

#[test]
fn unrep_group_runs_in_process_and_writes_its_summary_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run(&common::scenario("unrep-group"), &out, true);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let j = common::summary(&out);
    let names: Vec<&str> = j["ships"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["oiler", "starboard", "port", "lifeguard"]);
    // Every pair of four ships.
    assert_eq!(j["pairs"].as_array().unwrap().len(), 6);
    for f in [
        "trajectory.png",
        "lateral.png",
        "longitudinal.png",
        "rudder.png",
        "speed.png",
    ] {
        assert!(
            std::fs::metadata(out.join(f)).unwrap().len() > 10_000,
            "{f}"
        );
    }
    let text = common::stdout(&o);
    assert!(
        text.contains("oiler - starboard: closest clearance"),
        "{text}"
    );
    check_log(&out.join("run.mcap"), &names);
}

#[test]
fn a_campaign_runs_a_group_and_reports_its_worst_receiver_and_every_ship() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let o = common::unrep(&[
        "campaign",
        common::scenario("unrep-group").to_str().unwrap(),
        "--controllers",
        "conning-officer,station-keeper",
        "--seeds",
        "1-2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap();
    let runs = j["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for r in runs {
        let ships = r["ships"].as_array().unwrap();
        let names: Vec<&str> = ships.iter().map(|s| s["name"].as_str().unwrap()).collect();
        assert_eq!(names, ["starboard", "port", "lifeguard"]);
        // The run's figure is its worst receiver's (the lifeguard is not one).
        let worst = ships[..2]
            .iter()
            .map(|s| s["rms_lat_err_ft"].as_f64().unwrap())
            .fold(0.0, f64::max);
        assert_eq!(r["rms_lat_err_ft"].as_f64().unwrap(), worst);
        assert!(r["min_pair_clearance_ft"].as_f64().unwrap() > 20.0, "{r}");
    }
    // The receivers take the campaign's controller; the seeds differ.
    assert_ne!(runs[0]["rms_lat_err_ft"], runs[2]["rms_lat_err_ft"]);
    assert_ne!(runs[0]["rms_lat_err_ft"], runs[1]["rms_lat_err_ft"]);
}

#[test]
fn verify_finds_a_group_log_identical_and_an_altered_one_different() {
    let dir = tempfile::tempdir().unwrap();
    let p = cut(dir.path(), 60.0, 30.0);
    let out = dir.path().join("out");
    let o = run(&p, &out, true);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let log = out.join("run.mcap");
    let o = common::unrep(&["verify", log.to_str().unwrap()]);
    // 4 ships, 4 nodes, 1201 steps.
    assert!(
        common::stdout(&o).starts_with("identical (19216 messages over 1201 steps)"),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let bad = dir.path().join("altered.mcap");
    common::alter_rudder(&log, &bad, "/port/controller/command", 700, 1e-9);
    let o = common::unrep(&["verify", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let text = common::stdout(&o);
    assert!(
        text.contains("step 700") && text.contains("/port/controller/command"),
        "{text}"
    );
    // A node the group does not have is named with the ones it has.
    let o = common::unrep(&[
        "replay",
        log.to_str().unwrap(),
        "--live",
        "plant",
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("starboard.plant"),
        "{}",
        common::stderr(&o)
    );
}

#[test]
fn a_sweep_varies_the_receivers_hull_of_a_group_and_its_base_variant_is_the_plain_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = common::scenario("unrep-group");
    let o = common::unrep(&[
        "run",
        sc.to_str().unwrap(),
        "--inproc",
        "--json",
        "--out",
        dir.path().join("run").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let run: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let receivers: Vec<&serde_json::Value> = run["ships"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["role"] == "receiver")
        .map(|s| &s["station"])
        .collect();
    let worst_rms = receivers
        .iter()
        .map(|m| m["rms_lat_err_ft"].as_f64().unwrap())
        .fold(0.0, f64::max);
    let closest = receivers
        .iter()
        .map(|m| m["min_lat_sep_alongside_ft"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    let out = dir.path().join("sweep");
    let o = common::unrep(&[
        "sweep",
        sc.to_str().unwrap(),
        "--vary",
        "appendage[kind=rudder].profile_area_ft2=80%..100%:2",
        "--seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let v = j["variants"].as_array().unwrap();
    let outcome = |i: usize| &v[i]["outcomes"][0];
    // The unvaried variant is the group as loaded, run the same way.
    assert_eq!(
        outcome(1)["rms_lat_err_ft_mean"].as_f64().unwrap(),
        worst_rms
    );
    assert_eq!(
        outcome(1)["min_lat_sep_alongside_ft_min"].as_f64().unwrap(),
        closest
    );
    // The receivers' smaller rudders are felt (the oiler has its own hull).
    assert_ne!(
        outcome(0)["rms_lat_err_ft_mean"],
        outcome(1)["rms_lat_err_ft_mean"]
    );
}

#[test]
fn run_flags_reach_every_ship_or_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = cut(dir.path(), 30.0, 10.0);
    let out = dir.path().join("out");
    let (p, o) = (p.to_str().unwrap(), out.to_str().unwrap());
    let r = common::unrep(&[
        "run",
        p,
        "--inproc",
        "--json",
        "--controller",
        "lqg",
        "--out",
        o,
    ]);
    assert!(r.status.success(), "{}", common::stderr(&r));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let controllers: Vec<&str> = j["ships"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["controller"].as_str().unwrap())
        .collect();
    // The lifeguard names its own; the oiler has its autopilot.
    assert_eq!(controllers, ["autopilot", "lqg", "lqg", "station-keeper"]);
    for flags in [
        &["--live"][..],
        &["--realtime", "1"],
        &["--manual", "plant"],
        &["--nmea"],
        &["--controller", "external"],
    ] {
        let mut args = vec!["run", p, "--inproc", "--out", o];
        args.extend_from_slice(flags);
        let r = common::unrep(&args);
        assert_eq!(
            r.status.code(),
            Some(2),
            "{flags:?}: {}",
            common::stderr(&r)
        );
        assert!(
            common::stderr(&r).contains(flags[0]),
            "{flags:?}: {}",
            common::stderr(&r)
        );
    }
}

/// SIGKILL to node `victim` of run `run_id`, 1.5 s after its process
/// appears (the run takes about 6 s of wall on 2 cores, debug build).
fn kill_9_in_the_run(child: &mut std::process::Child, run_id: &str, victim: &str) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let pid = loop {
        if let Some(pid) = common::node_pid(run_id, victim) {
            break pid;
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended first");
        assert!(
            std::time::Instant::now() < deadline,
            "{victim} never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let st = std::process::Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// Issue 24's zenoh acceptance: every ship's four nodes their own
/// processes (16, and the recorder), the in-process group's state hash
/// (computed here by `--inproc`), a log `unrep verify` finds identical,
/// and kill -9 of one ship's plant survived with the same hash.
#[test]
fn a_group_over_zenoh_gives_the_in_process_hash_and_survives_kill_9_of_a_plant() {
    let dir = tempfile::tempdir().unwrap();
    let p = cut(dir.path(), 120.0, 60.0);
    let inproc = dir.path().join("inproc");
    let o = run(&p, &inproc, true);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let want = common::summary_hash(&inproc);
    // A node name the group does not have is bad input, named.
    let o = common::unrep(&[
        "run",
        p.to_str().unwrap(),
        "--manual",
        "plant",
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("no node `plant`"));

    let out = dir.path().join("zenoh");
    let run_id = format!("group-kill-{}", std::process::id());
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_unrep"))
        .args(["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--run-id", &run_id])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let victim = "starboard.plant";
    kill_9_in_the_run(&mut child, &run_id, victim);
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v = common::summary(&out);
    assert_eq!(v["state_hash"].as_str().unwrap(), want);
    assert_eq!(v["transport"], "zenoh");
    let restarts = v["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 1, "{v}");
    assert_eq!(restarts[0]["node"], victim);
    assert_eq!(restarts[0]["status"], "signal: 9 (SIGKILL)");
    // Every ship's four nodes and the recorder, each its own process.
    let procs = v["processes"].as_array().unwrap();
    let mut nodes: Vec<&str> = procs.iter().map(|x| x["node"].as_str().unwrap()).collect();
    nodes.sort_unstable();
    let mut expected: Vec<String> = ["oiler", "starboard", "port", "lifeguard"]
        .iter()
        .flat_map(|s| ["plant", "disturbance", "sensor", "controller"].map(|k| format!("{s}.{k}")))
        .chain(["recorder".to_string()])
        .collect();
    expected.sort_unstable();
    assert_eq!(nodes, expected);
    let pids: std::collections::BTreeSet<u64> =
        procs.iter().map(|x| x["pid"].as_u64().unwrap()).collect();
    assert_eq!(pids.len(), 17, "17 distinct processes: {pids:?}");
    // The figures are the in-process run's, ship by ship.
    let inproc_v = common::summary(&inproc);
    assert_eq!(v["ships"], inproc_v["ships"]);
    assert_eq!(v["pairs"], inproc_v["pairs"]);
    // 4 ships x 4 nodes x 2401 steps, each once.
    let o = common::unrep(&["verify", out.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&o).starts_with("identical (38416 messages over 2401 steps)"),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    assert!(common::processes_of(&run_id).is_empty(), "no process left");
    check_group_layout(&out.join("run.mcap"));
}

/// `--realtime 5` paces a group over zenoh: 30 s of simulated time take
/// at least 6 s of wall (and at most 3 times that), summary.json reports
/// the pacing as a two-ship run does, and the state hash is the
/// in-process one: pacing changes when steps happen, not what they compute.
#[test]
fn a_paced_group_keeps_wall_time_and_the_in_process_hash() {
    let dir = tempfile::tempdir().unwrap();
    let p = cut(dir.path(), 30.0, 10.0);
    let (inproc, out) = (dir.path().join("inproc"), dir.path().join("paced"));
    let r = run(&p, &inproc, true);
    assert!(r.status.success(), "{}", common::stderr(&r));
    let t0 = std::time::Instant::now();
    let r = common::unrep(&[
        "run",
        p.to_str().unwrap(),
        "--realtime",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    let wall_s = t0.elapsed().as_secs_f64();
    assert!(r.status.success(), "{}", common::stderr(&r));
    let s = common::summary(&out);
    assert_eq!(s["realtime"], 5.0, "{s}");
    let lockstep_s = s["lockstep_wall_s"].as_f64().unwrap();
    assert!(lockstep_s >= 6.0 * 0.99, "paced 30 s / 5 in {lockstep_s} s");
    assert!(wall_s <= 18.0, "the paced run took {wall_s} s of wall");
    assert!(
        s["overruns"].is_u64() && s["max_lateness_ms"].is_f64(),
        "{s}"
    );
    assert_eq!(common::summary_hash(&out), common::summary_hash(&inproc));
}

/// docs/foxglove/unrep-group-layout.json names only channels the zenoh
/// group's log has messages on (read by Python's mcap), and the log holds
/// every ship's snapshots beside its outputs.
fn check_group_layout(log: &std::path::Path) {
    let r = common::mcap_report(log);
    let layout: serde_json::Value = serde_json::from_slice(
        &std::fs::read(common::root().join("docs/foxglove/unrep-group-layout.json")).unwrap(),
    )
    .expect("the layout is valid JSON");
    let mut named = std::collections::BTreeSet::new();
    common::collect_topics(&layout["configById"], &mut named);
    assert!(named.len() >= 12, "{named:?}");
    for t in &named {
        assert!(
            r["counts"][t].as_u64().is_some_and(|n| n > 0),
            "the layout names {t}, which run.mcap has no message on: {r}"
        );
    }
    for ship in ["oiler", "starboard", "port", "lifeguard"] {
        let n = r["counts"][format!("/{ship}/snapshot/plant")].as_u64();
        // Every 10 s of 120 s, and the end.
        assert!(n.is_some_and(|n| n >= 12), "{ship}: {r}");
    }
}

/// `unrep resume` of a group's log: Ctrl-C (SIGINT to the run's process
/// group) a few seconds into a group run over zenoh, then the resumed run
/// ends with the uninterrupted in-process hash, and `unrep verify` finds
/// both logs identical (the stopped one up to where it ends).
#[test]
fn ctrl_c_of_a_group_then_resume_gives_the_uninterrupted_hash() {
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().unwrap();
    let p = cut(dir.path(), 240.0, 120.0);
    let inproc = dir.path().join("inproc");
    assert!(run(&p, &inproc, true).status.success());
    let want = common::summary_hash(&inproc);
    let out = dir.path().join("stopped");
    let run_id = format!("group-int-{}", std::process::id());
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_unrep"))
        .args(["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--run-id", &run_id])
        .process_group(0)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // About a fifth of the log.
    common::wait_for_log(&mut child, &out, 2_000_000);
    let st = std::process::Command::new("kill")
        .args(["-INT", "--", &format!("-{}", child.id())])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", common::stderr(&o));
    let v = common::summary(&out);
    let stopped = v["stopped"]["step"].as_u64().unwrap();
    assert!((200..4800).contains(&stopped), "{v}");
    let log = out.join("run.mcap");
    let o = common::unrep(&["verify", log.to_str().unwrap()]);
    assert!(
        common::stdout(&o).contains("the run stopped early"),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let resumed = dir.path().join("resumed");
    let o = common::unrep(&[
        "resume",
        log.to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let r = common::summary(&resumed);
    assert_eq!(r["state_hash"].as_str().unwrap(), want);
    let at = r["resumed_from"]["step"].as_u64().unwrap();
    // From the checkpoint (every 10 s: 200 steps) at or before the stop.
    assert!(
        at.is_multiple_of(200) && at <= stopped + 200,
        "{at} {stopped}"
    );
    let o = common::unrep(&["verify", resumed.join("run.mcap").to_str().unwrap()]);
    assert!(
        common::stdout(&o).starts_with("identical (76816 messages over 4801 steps)"),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
}

/// Any ship's nodes can be started by hand (on another host, or in the
/// loop): `starboard.controller` and `port.plant` join a group run over
/// the shipped launcher/peer configs, `port.plant` leaving some outputs
/// unpublished (fault injection) that every ship's disturbance, which
/// reads every plant through `out/$*.plant`, and the port sensor fetch
/// again by name. The sensors run every 2nd step and the controllers
/// every 4th, their outputs held between. The in-process hash.
#[test]
fn a_groups_nodes_started_by_hand_join_it_and_lost_plant_outputs_are_fetched_again() {
    let dir = tempfile::tempdir().unwrap();
    let p = edited(dir.path(), |t| {
        shortened(t, 60.0, 30.0).replace(
            "[checkpoint]",
            "[periods]\nsensor = 2\ncontroller = 4\n\n[checkpoint]",
        )
    });
    let inproc = dir.path().join("inproc");
    assert!(run(&p, &inproc, true).status.success());
    let (_, node_err, out) = common::run_with_hand_started(
        dir.path(),
        &p,
        "group-by-hand",
        &[
            ("starboard.controller", &[]),
            ("port.plant", &["--drop-steps", "0,7,600"]),
        ],
    );
    assert_eq!(common::summary_hash(&out), common::summary_hash(&inproc));
    assert_eq!(node_err.matches("not published").count(), 3, "{node_err}");
    // Each of the other ships' disturbances asked port.plant again.
    for ship in ["oiler", "starboard", "lifeguard"] {
        let log =
            std::fs::read_to_string(out.join(format!("logs/{ship}.disturbance.log"))).unwrap();
        assert!(
            log.contains("out/port.plant step 7 arrived on asking again"),
            "{ship}: {log}"
        );
    }
}

/// Reads a group log with pyais and Python's mcap: every ship's fixes, the
/// AIS position reports by MMSI with their log time, the static names.
const AIS_SCRIPT: &str = r#"
import json, sys
from mcap.reader import make_reader
from pyais import decode
fixes, vdm, kinds = {}, [], {}
with open(sys.argv[1], "rb") as f:
    for _, ch, m in make_reader(f).iter_messages():
        if ch.topic.endswith("/fix"):
            d = json.loads(m.data)
            fixes[(ch.topic.split("/")[1], m.log_time)] = (d["latitude"], d["longitude"])
        elif ch.topic == "/starboard/nmea/out":
            t = json.loads(m.data)["text"]
            kinds[t[3:6]] = kinds.get(t[3:6], 0) + 1
            if t.startswith("!AIVDM"):
                vdm.append((m.log_time, t))
positions, names = {}, {}
parts = []
for t, line in vdm:
    if line.split(",")[1] == "2":
        parts.append(line)
        if len(parts) < 2:
            continue
        msg, parts = decode(*parts), []
    else:
        msg = decode(line)
    if msg.msg_type == 5:
        names[msg.mmsi] = msg.shipname.strip()
        continue
    positions.setdefault(msg.mmsi, []).append((t, msg.lat, msg.lon))
print(json.dumps({"names": {str(k): v for k, v in names.items()},
                  "reports": {str(k): [[t, la, lo] for t, la, lo in v] for k, v in positions.items()},
                  "fixes": {f"{s}@{t}": v for (s, t), v in fixes.items()},
                  "kinds": kinds}))
"#;

/// The NMEA bridge in a group (`--nmea`): it speaks for the first receiver
/// (starboard) and every other ship is an AIS target from its own plant
/// states. Read back from run.mcap's `/starboard/nmea/out` (the bridge speaks for the starboard receiver) by pyais and Python's
/// mcap: each target's MMSI (the oiler `supply_mmsi`, ship i `+ i + 1`)
/// and name, and every position report where that ship's map fix of the
/// same step is, to AIS's resolution (1/10000 minute).
#[test]
fn in_a_group_every_other_ship_is_an_ais_target_where_its_fix_is() {
    let dir = tempfile::tempdir().unwrap();
    let p = cut(dir.path(), 60.0, 30.0);
    let out = dir.path().join("out");
    let port = unrep::bus::free_port().unwrap();
    let o = common::unrep(&[
        "run",
        p.to_str().unwrap(),
        "--nmea",
        &format!("127.0.0.1:{port}"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let py = common::python_with(&["mcap", "pyais==3.3.1"]);
    let r = std::process::Command::new(py)
        .args(["-c", AIS_SCRIPT, out.join("run.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", common::stderr(&r));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let base = 369_970_187u64;
    // [[ship]] order: oiler (control), starboard (own ship), port, lifeguard.
    for (mmsi, name) in [(base, "OILER"), (base + 3, "PORT"), (base + 4, "LIFEGUARD")] {
        assert_eq!(v["names"][mmsi.to_string()], name, "{}", v["names"]);
        let reports = v["reports"][mmsi.to_string()].as_array().unwrap();
        // At 14 kn one every 10 s: 0, 10, ..., 60 s.
        assert_eq!(reports.len(), 7, "{name}: {reports:?}");
        for rep in reports {
            let t = rep[0].as_u64().unwrap();
            let fix = &v["fixes"][format!("{}@{t}", name.to_lowercase())];
            let d_lat = (rep[1].as_f64().unwrap() - fix[0].as_f64().unwrap()).abs();
            let d_lon = (rep[2].as_f64().unwrap() - fix[1].as_f64().unwrap()).abs();
            // 1/10000 minute is 1.7e-6 deg.
            assert!(
                d_lat < 2e-6 && d_lon < 2e-6,
                "{name} at {t} ns: {d_lat} {d_lon}"
            );
        }
    }
    assert!(
        v["reports"].get((base + 2).to_string()).is_none(),
        "the own ship is no target"
    );
    // The bridge's own counts in summary.json are the lines the log has,
    // kind by kind, to the run's last step: 21 position reports and 3
    // static reports of 2 fragments; the own ship's HDT at 10 Hz, 0 to 60 s.
    let summary = common::summary(&out);
    let sent = summary["nmea"]["sent"].as_object().unwrap();
    assert_eq!(sent["VDM"], 27, "{}", summary["nmea"]);
    assert_eq!(sent["HDT"], 601, "{}", summary["nmea"]);
    for (kind, n) in sent {
        assert_eq!(&v["kinds"][kind], n, "{kind}: the log has {}", v["kinds"]);
    }
}

#[test]
fn thirty_ships_are_refused_a_group_is_at_most_four() {
    let dir = tempfile::tempdir().unwrap();
    let p = edited(dir.path(), |mut t| {
        for k in 0..26 {
            let aft = -4000.0 - 1000.0 * k as f64;
            t = t.replacen(
                "[[group.course_change]]",
                &format!(
                    "[[ship]]\nname = \"waiting-{k}\"\nrole = \"lifeguard\"\nstart = {{ sep_long_ft = {aft}, sep_lat_ft = 0.0 }}\nstation = {{ side = \"astern\", sep_long_ft = {aft} }}\n\n[[group.course_change]]"
                ),
                1,
            );
        }
        t
    });
    let out = dir.path().join("out");
    let o = run(&p, &out, true);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for w in [
        "ship[4].role",
        "at most one lifeguard",
        "`lifeguard`",
        "four ships",
    ] {
        assert!(err.contains(w), "`{w}` not in: {err}");
    }
    assert!(!out.exists());
}

#[test]
fn stations_at_100_ft_sail_with_a_warning_that_states_the_gap() {
    // 100 ft centre to centre: the hulls 23.7 ft apart at the station,
    // inside the 30 ft the criteria let an approach overshoot. It can be
    // sailed (issue 10's matrix holds station there), so it runs, warned.
    let dir = tempfile::tempdir().unwrap();
    let p = edited(dir.path(), |t| {
        shortened(t, 30.0, 20.0)
            .replace(
                "station = { side = \"starboard\", sep_lat_ft = 130.0 }",
                "station = { side = \"starboard\", sep_lat_ft = 100.0 }",
            )
            .replace(
                "station = { side = \"port\", sep_lat_ft = -130.0 }",
                "station = { side = \"port\", sep_lat_ft = -100.0 }",
            )
            .replace("speed_kn = 14.0", "speed_kn = 17.0")
    });
    let out = dir.path().join("out");
    let o = run(&p, &out, true);
    let (text, err) = (common::stdout(&o), common::stderr(&o));
    assert!(o.status.success(), "{err}");
    let j = common::summary(&out);
    let w: Vec<&str> = j["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(w.len(), 3, "{w:?}");
    for (ship, lat) in [("starboard", "100"), ("port", "-100")] {
        assert!(
            w.iter().any(|x| x.starts_with(&format!("ship `{ship}`"))
                && x.contains(&format!("sep_lat_ft = {lat})"))
                && x.contains("23.7 ft apart")
                && x.contains("approach_margin_ft = 30")),
            "{w:?}"
        );
    }
    assert!(
        w.iter()
            .any(|x| x.starts_with("supply.speed_kn = 17 kn") && x.contains("NWP 4-01.4 §2.2.2")),
        "{w:?}"
    );
    for x in &w {
        assert!(text.contains(&format!("WARNING: {x}")), "{text}");
    }
}

#[test]
fn the_lifeguard_keeps_its_station_on_the_oilers_track_through_the_course_change() {
    // unrep-group: the group turns 5 deg to starboard at 600 s. The
    // lifeguard's station is 3000 ft astern on the oiler's track (NWP
    // 4-01.4: in the control ship's wake), not a point that pivots with
    // the oiler (which put it 261 ft to port and turned the lifeguard
    // to -7.8 deg). Checked by a second method on the log: Python walks
    // the oiler's logged positions back 3000 ft along its track and
    // measures the lifeguard's distance from that point, every second.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run(&common::scenario("unrep-group"), &out, true);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let j = common::summary(&out);
    let lg = j["ships"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "lifeguard")
        .unwrap();
    let st = lg["max_station_err_yd"].as_f64().unwrap();
    let range = lg["max_range_err_yd"].as_f64().unwrap();
    assert!(st <= 50.0 && range <= 50.0, "{lg}");
    let py = common::python_with(&["mcap"]);
    let script = r#"
import json, math, sys
from mcap.reader import make_reader
pos = {"/oiler/plant/state": [], "/lifeguard/plant/state": []}
with open(sys.argv[1], "rb") as f:
    for _, ch, m in make_reader(f).iter_messages(topics=list(pos)):
        s = json.loads(m.data)
        pos[ch.topic].append((s["x_north_ft"], s["y_east_ft"], s["heading_rad"]))
oiler, lg = pos["/oiler/plant/state"], pos["/lifeguard/plant/state"]
def astern(k, d):
    # back along the oiler's logged track from step k, then straight
    # back along its first heading
    n, e = oiler[k][0], oiler[k][1]
    for j in range(k, 0, -1):
        a, b = oiler[j - 1], oiler[j]
        seg = math.hypot(b[0] - a[0], b[1] - a[1])
        if seg >= d:
            f = d / seg
            return b[0] + (a[0] - b[0]) * f, b[1] + (a[1] - b[1]) * f
        d -= seg
    h = oiler[0][2]
    return oiler[0][0] - d * math.cos(h), oiler[0][1] - d * math.sin(h)
worst, heading = 0.0, []
for k in range(0, len(oiler), 20):
    p = astern(k, 3000.0)
    worst = max(worst, math.hypot(lg[k][0] - p[0], lg[k][1] - p[1]))
    heading.append(math.degrees(lg[k][2]))
print(json.dumps({"worst_ft": worst, "min_heading_deg": min(heading), "max_heading_deg": max(heading), "last_heading_deg": heading[-1], "steps": len(oiler)}))
"#;
    let r = std::process::Command::new(py)
        .args(["-c", script, out.join("run.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", common::stderr(&r));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["steps"], 18001);
    let worst_yd = v["worst_ft"].as_f64().unwrap() / 3.0;
    assert!(worst_yd <= 50.0, "{v}");
    // It turns the way the oiler turned, where the oiler turned (no swing
    // to port; its station keeper overshoots the 5 deg to 7.8 deg as it
    // takes the bend, docs/group.md), and ends on the new course.
    assert!(v["min_heading_deg"].as_f64().unwrap() > -1.0, "{v}");
    assert!(v["max_heading_deg"].as_f64().unwrap() < 10.0, "{v}");
    assert!(
        (v["last_heading_deg"].as_f64().unwrap() - 5.0).abs() < 1.0,
        "{v}"
    );
    // The figure the run reports and the log's agree within a yard.
    assert!((worst_yd - st).abs() < 1.0, "{v} vs {st}");
}

#[test]
fn a_beam_wind_that_saturates_the_oilers_rudder_is_flagged_at_load_and_the_advised_course_holds() {
    // Issue 30: in 25 kn of beam wind the oiler carries most of its 10 deg
    // rudder just to hold course 0, and the 5 deg change at 600 s ends in
    // a collision. The load flags it with the rudder; `unrep advise`
    // names a course; the group sails that course in the same wind (its
    // change 5 deg from it) without a collision, both receivers on station.
    let dir = tempfile::tempdir().unwrap();
    let windy = |t: String| {
        t.replacen(
            "speed_kn = 5.0\nfrom_deg = 0.0",
            "speed_kn = 25.0\nfrom_deg = 90.0",
            1,
        )
    };
    let p = edited(dir.path(), |t| {
        let t2 = windy(t.clone());
        assert_ne!(t2, t, "unrep-group's [wind] is as this test expects");
        t2
    });
    let out = dir.path().join("beam");
    let o = run(&p, &out, true);
    let err = common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "the collision: {err}");
    let rudder = err
        .split("ship `oiler` needs ")
        .nth(1)
        .and_then(|r| r.split(" deg of its 10 deg rudder limit").next())
        .and_then(|r| r.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("the warning at load: {err}"));
    assert!((6.0..10.0).contains(&rudder.abs()), "{err}");
    let j = common::summary(&out);
    assert!(j["collision"].is_object(), "{j}");
    assert!(
        j["warnings"].to_string().contains("ship `oiler` needs"),
        "{j}"
    );
    // The advisor.
    let a = common::unrep(&["advise", p.to_str().unwrap(), "--json"]);
    assert!(a.status.success(), "{}", common::stderr(&a));
    let adv: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let course = adv["advised_course_deg"].as_f64().unwrap();
    assert!(
        adv["advised_rudder_deg"].as_f64().unwrap().abs() < 1.0,
        "{adv}"
    );
    assert_eq!(adv["courses"].as_array().unwrap().len(), 24);
    let p2 = edited(dir.path(), |t| {
        windy(t)
            .replacen("course_deg = 0.0", &format!("course_deg = {course:.1}"), 1)
            .replacen(
                "course_deg = 5.0",
                &format!("course_deg = {:.1}", course + 5.0),
                1,
            )
    });
    let out2 = dir.path().join("advised");
    let o = run(&p2, &out2, true);
    assert!(
        o.status.success(),
        "course {course}: {}",
        common::stderr(&o)
    );
    let j = common::summary(&out2);
    assert!(j["collision"].is_null(), "{j}");
    for r in ["starboard", "port"] {
        let s = j["ships"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == r)
            .unwrap();
        assert!(s["station"]["time_to_station_s"].is_number(), "{r}: {s}");
        assert_eq!(s["criteria"]["passed"], true, "{r}: {s}");
    }
}
