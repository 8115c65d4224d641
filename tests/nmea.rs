//! Issue 21: the NMEA 0183 / AIS bridge, checked by programs nobody on the
//! team wrote: geographiclib (the WGS-84 placement), pyais and gpsd's
//! gpsdecode (the AIS encoder), gpsd itself (a run's positions, speed,
//! heading and AIS targets), pynmeagps and pyais (a third-party controller
//! that speaks only NMEA), and a fuzzer and a second client (bad input and
//! who may steer).
// Each test reads as one scenario, run and checked top to bottom.
#![allow(clippy::too_many_lines)]

mod common;
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn script(name: &str) -> PathBuf {
    common::root().join("tests/nmea").join(name)
}

/// Runs `py script` with `input` on stdin; its stdout as JSON.
fn python_json(py: &Path, name: &str, input: &Value) -> Value {
    let mut c = Command::new(py)
        .arg(script(name))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    c.stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let o = c.wait_with_output().unwrap();
    assert!(o.status.success(), "{name}: {}", common::stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Installs Debian packages the test needs (gpsd, gpsd-clients), once.
fn apt(packages: &[&str], probe: &str) {
    common::apt_install(packages, &format!("command -v {probe}"));
}

#[test]
fn wgs84_positions_match_geographiclib_within_1_m_over_200_km() {
    let py = common::python_with(&["geographiclib==2.1"]);
    let mut rng = rand::rngs::StdRng::seed_from_u64(21);
    let mut cases = vec![];
    // Origins in both hemispheres, on the date line and near the poles'
    // limit; tracks up to 200 km in every direction, and the shipped default.
    let origins = [
        (36.70, -122.05),
        (-33.9, 18.4),
        (0.0, 179.9),
        (60.5, -0.01),
        (-84.0, 45.0),
    ];
    for (lat0, lon0) in origins {
        let geo = unrep_msgs::geo::Geo::new(
            lat0,
            lon0,
            unrep_msgs::geo::parse_utc("2026-06-15T12:00:00Z").unwrap(),
        );
        for i in 0..200 {
            let r_m = if i < 20 {
                200_000.0
            } else {
                rng.gen_range(0.0..200_000.0)
            };
            let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let (n, e) = (r_m * a.cos(), r_m * a.sin());
            let (lat, lon) = geo.lat_lon_deg(n / 0.3048, e / 0.3048);
            cases.push(json!({"lat0": lat0, "lon0": lon0, "north_m": n, "east_m": e, "lat": lat, "lon": lon}));
        }
    }
    let r = python_json(&py, "geo_check.py", &Value::Array(cases));
    assert_eq!(r["cases"], 1000);
    let err = r["max_error_m"].as_f64().unwrap();
    assert!(err < 1.0, "worst case {err} m: {}", r["worst"]);
    // Karney's algorithm in both: they agree to far better than a metre.
    assert!(err < 1e-3, "worst case {err} m: {}", r["worst"]);
}

/// Random position reports and static data, with what each field should decode to.
fn random_ais(n: usize) -> Vec<(Vec<String>, Value)> {
    use unrep_nmea::ais::{position_report, static_report, Position, Static};
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut out = vec![];
    for i in 0..n {
        let na = i % 10 == 0; // every tenth: the "not available" values
        let lat: f64 = rng.gen_range(-90.0..90.0);
        let lon: f64 = rng.gen_range(-180.0..180.0);
        let sog: f64 = rng.gen_range(0.0..102.2);
        let cog: f64 = rng.gen_range(0.0..359.9);
        let hdg: u16 = rng.gen_range(0..360);
        let mmsi: u32 = rng.gen_range(100_000_000..999_999_999);
        let p = Position {
            mmsi,
            status: rng.gen_range(0..9),
            rot_deg_min: (!na).then_some(0.0),
            sog_kn: (!na).then_some(sog),
            high_accuracy: rng.gen(),
            lat_lon_deg: (!na).then_some((lat, lon)),
            cog_deg: (!na).then_some(cog),
            heading_deg: (!na).then_some(hdg),
            second: Some(rng.gen_range(0..60)),
        };
        let q = |x: f64| (x * 600_000.0).round() / 600_000.0;
        let want = if na {
            json!({"msg_type": 1, "mmsi": mmsi, "status": p.status, "lat": 91.0, "lon": 181.0,
                   "speed": 102.3, "course": 360.0, "heading": 511, "second": p.second.unwrap()})
        } else {
            json!({"msg_type": 1, "mmsi": mmsi, "status": p.status, "lat": q(lat), "lon": q(lon),
                   "speed": (sog * 10.0).round() / 10.0, "course": (cog * 10.0).round() / 10.0,
                   "heading": hdg, "accuracy": p.high_accuracy, "second": p.second.unwrap()})
        };
        out.push((vec![position_report(&p, "AI")], want));
        let s = Static {
            mmsi,
            imo: rng.gen_range(0..9_999_999),
            call_sign: format!("N{}", rng.gen_range(100..999)),
            name: format!("USNS TEST {i}"),
            // Types pyais keeps as they are (it folds reserved ones together).
            ship_type: [
                30, 31, 32, 33, 34, 35, 36, 37, 50, 51, 52, 53, 54, 55, 58, 59, 60, 70, 80, 90,
            ][i % 20],
            to_bow_m: rng.gen_range(0..511),
            to_stern_m: rng.gen_range(0..511),
            to_port_m: rng.gen_range(0..63),
            to_starboard_m: rng.gen_range(0..63),
            epfd: 1,
            eta: None,
            draught_m: f64::from(rng.gen_range(0u8..255)) / 10.0,
            destination: "UNREP STATION".into(),
        };
        let want = json!({"msg_type": 5, "mmsi": mmsi, "ais_version": 2, "imo": s.imo, "callsign": s.call_sign, "shipname": s.name,
            "ship_type": s.ship_type, "to_bow": s.to_bow_m, "to_stern": s.to_stern_m, "to_port": s.to_port_m,
            "to_starboard": s.to_starboard_m, "epfd": 1, "draught": s.draught_m, "destination": "UNREP STATION"});
        out.push((static_report(&s, "AI", (i % 10) as u8, 'A').to_vec(), want));
    }
    out
}

#[test]
fn ais_messages_decode_with_pyais_and_gpsdecode_over_random_values() {
    let cases = random_ais(300);
    let py = common::python_with(&["pyais==3.3.1"]);
    let input: Vec<Value> = cases
        .iter()
        .map(|(l, w)| json!({"lines": l.iter().map(|x| x.trim_end()).collect::<Vec<_>>(), "want": w}))
        .collect();
    let r = python_json(&py, "ais_check.py", &Value::Array(input));
    assert_eq!(r["cases"], 600);
    assert_eq!(r["mismatches"], json!([]), "pyais disagrees");

    // gpsd's own AIS decoder, gpsdecode, on the same sentences.
    apt(&["gpsd-clients"], "gpsdecode");
    let mut c = Command::new("gpsdecode")
        .args(["-j", "-u"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let text: String = cases.iter().flat_map(|(l, _)| l.iter().cloned()).collect();
    c.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
    let o = c.wait_with_output().unwrap();
    let decoded: Vec<Value> = common::stdout(&o)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .filter(|v: &Value| v["class"] == "AIS")
        .collect();
    assert_eq!(
        decoded.len(),
        cases.len(),
        "gpsdecode decoded every message"
    );
    for (d, (lines, w)) in decoded.iter().zip(&cases) {
        assert_eq!(d["mmsi"], w["mmsi"], "{lines:?}");
        assert_eq!(d["type"], w["msg_type"], "{lines:?}");
        if w["msg_type"] == 1 {
            // -u: unscaled, as on the air: 1/10000 min, 0.1 kn, 0.1 deg.
            let f = |k: &str| w[k].as_f64().unwrap();
            for (k, unit) in [
                ("lat", 600_000.0),
                ("lon", 600_000.0),
                ("speed", 10.0),
                ("course", 10.0),
            ] {
                assert_eq!(
                    d[k].as_i64().unwrap(),
                    (f(k) * unit).round() as i64,
                    "{k}: {lines:?}"
                );
            }
            assert_eq!(d["heading"], w["heading"], "{lines:?}");
        } else {
            assert_eq!(d["shipname"], w["shipname"], "{lines:?}");
            assert_eq!(d["ais_version"], 2, "M.1371-5: {lines:?}");
            assert_eq!(d["callsign"], w["callsign"], "{lines:?}");
            assert_eq!(d["to_bow"], w["to_bow"], "{lines:?}");
            assert_eq!(d["to_starboard"], w["to_starboard"], "{lines:?}");
            assert_eq!(
                d["draught"].as_i64().unwrap(),
                (w["draught"].as_f64().unwrap() * 10.0).round() as i64
            );
        }
    }
}

/// Every message of `topic` in an MCAP file: (log time [ns], JSON).
fn topic(mcap: &Path, name: &str) -> Vec<(u64, Value)> {
    let buf = std::fs::read(mcap).unwrap();
    mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == name)
        .map(|m| (m.log_time, serde_json::from_slice(&m.data).unwrap()))
        .collect()
}

/// Waits until something listens on 127.0.0.1:`port` (the bridge has started).
fn wait_listening(port: u16, within: Duration) {
    let end = Instant::now() + within;
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < end, "nothing listens on port {port}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `unrep run SCENARIO --out OUT ARGS...`, started.
fn spawn_run(scenario: &Path, out: &Path, args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Speed over ground of a logged plant state (no current in these scenarios) [kn].
fn sog_kn(p: &Value) -> f64 {
    let f = |k: &str| p[k].as_f64().unwrap();
    f("surge_fps").hypot(f("sway_fps")) / (1852.0 / 0.3048 / 3600.0)
}

#[test]
fn gpsd_reads_the_run_as_the_log_has_it_and_the_supply_ship_as_an_ais_target() {
    apt(&["gpsd", "gpsd-clients"], "gpsd");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gpsd");
    let port = unrep::bus::free_port().unwrap();
    let gpsd_port = unrep::bus::free_port().unwrap();
    let nmea = format!("127.0.0.1:{port}");
    let run = spawn_run(
        &common::scenario("unrep-30s"),
        &out,
        &["--nmea", &nmea, "--realtime", "3"],
    );
    let run = common::KillOnDrop(run);
    wait_listening(port, Duration::from_secs(30));
    let _gpsd = common::KillOnDrop(
        Command::new("gpsd")
            // Without -n: gpsd opens the bridge when gpspipe watches, so
            // the static data that greet a new client reach gpspipe too.
            .args(["-N", "-b", "-S", &gpsd_port.to_string(), "-F"])
            .arg(dir.path().join("gpsd.sock"))
            .arg("-P")
            .arg(dir.path().join("gpsd.pid"))
            .arg(format!("tcp://{nmea}"))
            .stderr(Stdio::null())
            .spawn()
            .expect("gpsd starts"),
    );
    std::thread::sleep(Duration::from_millis(300));
    let mut pipe = common::KillOnDrop(
        Command::new("gpspipe")
            .args(["-w", &format!("127.0.0.1:{gpsd_port}")])
            .stdout(Stdio::piped())
            .spawn()
            .expect("gpspipe starts"),
    );
    let lines = {
        let stdout = pipe.0.stdout.take().unwrap();
        let reader = std::thread::spawn(move || {
            BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
                .filter_map(|l| serde_json::from_str::<Value>(&l).ok())
                .collect::<Vec<_>>()
        });
        let mut run = run;
        let st = run.0.wait().unwrap();
        assert!(st.success(), "the run failed: {}", out.display());
        drop(pipe);
        reader.join().unwrap()
    };
    let mcap = out.join("run.mcap");
    let fixes = topic(&mcap, "/receiver/fix");
    let plant = topic(&mcap, "/plant/state");
    let supply = topic(&mcap, "/supply/fix");
    let at = |list: &[(u64, Value)], t_ns: u64| -> Value {
        list.iter()
            .find(|(t, _)| *t == t_ns)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("no message at {t_ns}"))
    };
    let start = chrono::DateTime::parse_from_rfc3339("2026-06-15T12:00:00Z").unwrap();
    let (mut tpv, mut att, mut last_tpv) = (0, 0, None::<(u64, u32)>);
    let (mut ais1, mut ais5) = (0, 0);
    for v in &lines {
        match v["class"].as_str() {
            Some("TPV") if v["mode"] == 3 => {
                let utc =
                    chrono::DateTime::parse_from_rfc3339(v["time"].as_str().unwrap()).unwrap();
                let t_ns = (utc - start).num_nanoseconds().unwrap() as u64;
                let fix = at(&fixes, t_ns);
                for k in ["lat", "lon"] {
                    let want = fix[if k == "lat" { "latitude" } else { "longitude" }]
                        .as_f64()
                        .unwrap();
                    let got = v[k].as_f64().unwrap();
                    assert!(
                        (got - want).abs() < 1e-6,
                        "{k} at {}: gpsd {got}, log {want}",
                        v["time"]
                    );
                }
                let kn = v["speed"].as_f64().unwrap() * 3600.0 / 1852.0;
                let want = sog_kn(&at(&plant, t_ns));
                assert!(
                    (kn - want).abs() < 0.05,
                    "speed at {}: gpsd {kn} kn, log {want}",
                    v["time"]
                );
                last_tpv = Some((t_ns, 0));
                tpv += 1;
            }
            // gpsd reports each HDT as it comes: the first after a fix is
            // at the fix's time, then one every 0.1 s (heading at 10 Hz).
            Some("ATT") => {
                if let Some((t0, i)) = last_tpv.as_mut() {
                    let t_ns = *t0 + u64::from(*i) * 100_000_000;
                    *i += 1;
                    let want = at(&plant, t_ns)["heading_rad"]
                        .as_f64()
                        .unwrap()
                        .to_degrees()
                        .rem_euclid(360.0);
                    let got = v["heading"].as_f64().unwrap();
                    let d = (got - want + 540.0).rem_euclid(360.0) - 180.0;
                    assert!(
                        d.abs() < 0.05,
                        "heading {:.3} s: gpsd {got}, log {want}",
                        t_ns as f64 * 1e-9
                    );
                    att += 1;
                }
            }
            Some("AIS") => {
                assert_eq!(v["mmsi"], 369_970_187);
                if v["type"] == 1 {
                    // Unscaled: 1/10000 min (1.7e-6 deg, 0.19 m): within half of
                    // that of the log. The report of second s is the supply ship at t = s.
                    let t_ns = v["second"].as_u64().unwrap() * 1_000_000_000;
                    let fix = at(&supply, t_ns);
                    let lat = v["lat"].as_f64().unwrap() / 600_000.0;
                    let want = fix["latitude"].as_f64().unwrap();
                    assert!(
                        (lat - want).abs() <= 0.5 / 600_000.0 + 1e-12,
                        "{v}: {lat} against the log's {want}"
                    );
                    assert_eq!(v["speed"], 140, "14.0 kn");
                    ais1 += 1;
                } else if v["type"] == 5 {
                    assert_eq!(v["shipname"], "T-AO-187");
                    // config/hulls/t-ao-187.toml: 677.5 ft x 97.5 ft x 35 ft.
                    assert_eq!(v["to_bow"], (677.5_f64 * 0.3048 / 2.0).round() as i64);
                    assert_eq!(v["to_port"], (97.5_f64 * 0.3048 / 2.0).round() as i64);
                    assert_eq!(v["draught"], (35.0_f64 * 0.3048 * 10.0).round() as i64);
                    ais5 += 1;
                }
            }
            _ => {}
        }
    }
    assert!(tpv >= 15, "{tpv} fixes from gpsd");
    assert!(att >= 150, "{att} headings from gpsd");
    assert!(
        ais1 >= 2 && ais5 >= 1,
        "AIS: {ais1} position reports, {ais5} static"
    );
    let s = common::summary(&out);
    assert!(
        s["nmea"]["clients_connected"].as_u64().unwrap() >= 1,
        "{}",
        s["nmea"]
    );
    assert_eq!(s["nmea"]["sent"]["RMC"], 31);
    // Every own-ship sentence the bridge counts is in the log, to the run's
    // last step (a paced run's last ~100 ms of traffic once missed it; AIS
    // also goes to each new client, which the log holds once).
    let mut logged = std::collections::BTreeMap::<String, u64>::new();
    for (_, r) in topic(&mcap, "/nmea/out") {
        *logged
            .entry(r["text"].as_str().unwrap()[3..6].to_string())
            .or_default() += 1;
    }
    for (kind, n) in s["nmea"]["sent"].as_object().unwrap() {
        if kind != "VDM" {
            assert_eq!(logged.get(kind), n.as_u64().as_ref(), "{kind}: {logged:?}");
        }
    }
}

/// Runs tests/nmea/fuzz.py against the bridge at `addr` with `args`.
fn spawn_fuzz(py: &Path, addr: &str, args: &[&str]) -> std::process::Child {
    Command::new(py)
        .arg(script("fuzz.py"))
        .arg(addr)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn output_json(c: std::process::Child, what: &str) -> Value {
    let o = c.wait_with_output().unwrap();
    assert!(o.status.success(), "{what}: {}", common::stderr(&o));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{what}: {e}: {}", common::stdout(&o)))
}

#[test]
fn bad_input_and_a_flood_change_nothing_and_are_counted_by_kind() {
    let py = common::python_with(&[]);
    let dir = tempfile::tempdir().unwrap();
    let reference = common::inproc_hash("unrep-30s", dir.path());
    let out = dir.path().join("fuzz");
    let port = unrep::bus::free_port().unwrap();
    let addr = format!("127.0.0.1:{port}");
    let t0 = Instant::now();
    let run = spawn_run(
        &common::scenario("unrep-30s"),
        &out,
        &["--nmea", &addr, "--realtime", "2"],
    );
    wait_listening(port, Duration::from_secs(30));
    // 10 000 malformed lines from 10 devices, and 10 000 lines in 2 s from an 11th.
    let fuzz = spawn_fuzz(
        &py,
        &addr,
        &[
            "--clients",
            "10",
            "--per-client",
            "1000",
            "--flood-lines",
            "10000",
            "--flood-rate",
            "5000",
        ],
    );
    let sent = output_json(fuzz, "fuzz.py");
    let o = run.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let wall = t0.elapsed().as_secs_f64();
    // Paced at 2x: 15 s; the flood never slowed the lockstep (generously, 3x).
    assert!(wall < 45.0, "{wall} s");
    assert_eq!(
        common::summary_hash(&out),
        reference,
        "the bridge changed the run"
    );
    let s = common::summary(&out);
    let n = &s["nmea"];
    let r = &n["rejected"];
    // What fuzz.py sends, by kind: every malformation, and valid commands.
    const KINDS: [&str; 8] = [
        "checksum",
        "garbage",
        "binary",
        "overlong",
        "unknown",
        "out_of_range",
        "unapplicable",
        "command",
    ];
    for k in &KINDS[..7] {
        let k = *k;
        assert_eq!(r[k], sent[k], "{k}: {n}");
        assert!(
            !n["rejected_examples"][k].as_array().unwrap().is_empty(),
            "{k} examples"
        );
    }
    // The flood beyond 500 lines a second is counted unread; what was read
    // of it, and every valid command, is refused: the bridge only watches.
    let flood = r["flood"].as_u64().unwrap();
    assert!(
        flood >= 10_000 - 500 * 4,
        "{flood} of the flood's 10 000 dropped"
    );
    assert_eq!(
        r["refused"].as_u64().unwrap(),
        sent["command"].as_u64().unwrap() + 10_000 - flood,
        "{n}"
    );
    let total: u64 = KINDS.iter().map(|k| sent[*k].as_u64().unwrap()).sum();
    assert_eq!(total, 10_000);
    assert_eq!(n["received"].as_u64().unwrap() + flood, total + 10_000);
    // The bridge's memory stays bounded: its queues and line buffers are.
    let bridge = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["node"] == "nmea")
        .unwrap()
        .clone();
    let mb = bridge["peak_rss_mb"].as_f64().unwrap();
    assert!(mb < 64.0, "the bridge peaked at {mb} MB");
}

#[test]
fn a_controller_that_speaks_only_nmea_takes_station_and_a_second_client_cannot_steer() {
    let py = common::python_with(&["pyais==3.3.1", "pynmea2==1.19.0", "pynmeagps==1.1.8"]);
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("device.toml");
    let text =
        common::scenario_text("unrep-calm").replace("duration_s = 900.0", "duration_s = 700.0");
    std::fs::write(&sc, text + "\n[nmea]\n").unwrap();
    let out = dir.path().join("device");
    let port = unrep::bus::free_port().unwrap();
    let addr = format!("127.0.0.1:{port}");
    // unrep-calm names thesis-1996; a device at the helm runs corrected
    // unless --profile thesis-1996 is given (issue 31).
    let run = spawn_run(
        &sc,
        &out,
        &["--nmea", &addr, "--controller", "nmea", "--realtime", "10"],
    );
    let ctrl = Command::new(&py)
        .arg(script("nmea_controller.py"))
        .arg(&addr)
        .args(["--station-lat-ft", "130", "--full-ahead-kn", "25"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_listening(port, Duration::from_secs(30));
    // Once the device steers, a second client orders 33 deg to starboard
    // every 50 ms, and two more send 2000 malformed lines.
    let intruder = spawn_fuzz(
        &py,
        &addr,
        &["--after-helm", "--intruder-deg", "33", "--clients", "2"],
    );
    let o = run.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let c = output_json(ctrl, "nmea_controller.py");
    let sent = output_json(intruder, "fuzz.py");
    let s = common::summary(&out);
    assert_eq!(s["profile"], "corrected", "a device steers the real ship");
    assert!(
        common::stderr(&o).contains("a device at the helm: running the corrected profile"),
        "{}",
        common::stderr(&o)
    );
    assert!(
        s["time_to_station_s"].as_f64().is_some(),
        "never on station: {}",
        common::stdout(&o)
    );
    assert_eq!(s["criteria"]["passed"], true, "{}", s["criteria"]);
    assert!(s["min_clearance_ft"].as_f64().unwrap() > 20.0);
    assert_eq!(s["realtime"], 10.0, "a device runs paced");
    let n = &s["nmea"];
    assert!(c["sent"].as_u64().unwrap() > 1000, "{c}");
    // Every line is accounted for, but for the few in flight when the run
    // ended (the device answers the last fix; the intruder sends every 50 ms).
    let in_flight = |got: u64, sent: u64| got <= sent && got + 4 >= sent;
    let applied = n["applied"]["ROR"].as_u64().unwrap() + n["applied"]["PRC"].as_u64().unwrap();
    assert!(
        in_flight(applied, c["sent"].as_u64().unwrap()),
        "{applied} applied: {c}"
    );
    let intruded = sent["intruder"].as_u64().unwrap();
    assert!(intruded > 100, "{sent}");
    let refused = n["rejected"]["refused"].as_u64().unwrap();
    assert!(
        in_flight(refused, intruded + sent["command"].as_u64().unwrap()),
        "{refused} refused: {sent}"
    );
    let taken: Vec<_> = n["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["event"] == "helm_taken")
        .collect();
    assert_eq!(taken.len(), 1, "{n}");
    // The intruder's 33 deg never reached the steering gear (the device orders at most 20).
    let cmds = topic(&out.join("run.mcap"), "/controller/command");
    let worst = cmds
        .iter()
        .map(|(_, v)| v["rudder_cmd_deg"].as_f64().unwrap())
        .fold(0.0_f64, |a, x| a.max(x.abs()));
    assert!(worst <= 20.0 + 1e-9, "a rudder order of {worst} deg");
    // Both directions of the traffic are in the log.
    let inbound = topic(&out.join("run.mcap"), "/nmea/in");
    assert!(inbound.iter().any(
        |(_, v)| v["text"].as_str().unwrap().starts_with("$IIROR") && v["verdict"] == "applied"
    ));
    assert!(inbound
        .iter()
        .any(|(_, v)| v["verdict"].as_str().unwrap().starts_with("refused")));
    assert!(topic(&out.join("run.mcap"), "/nmea/out").len() > 10_000);
}

/// Signal K server 2.23 and its NMEA 0183 output plugin, installed from npm
/// under target/ once (shared/notes/nmea-hil.md section 6: 2.32 needs node 22).
fn signalk() -> PathBuf {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _g = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = common::root().join("target/signalk");
    let bin = dir.join("node_modules/signalk-server/bin/signalk-server");
    if !bin.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let st = Command::new("npm")
            .args([
                "install",
                "--omit=optional",
                "--no-audit",
                "--no-fund",
                "signalk-server@2.23.0",
                "@signalk/signalk-to-nmea0183@1.18.3",
            ])
            .current_dir(&dir)
            .stdout(Stdio::null())
            .status()
            .expect("npm runs");
        assert!(st.success(), "npm install signalk-server");
    }
    bin
}

/// A Signal K server on loopback ports of its own, reading NMEA 0183 from
/// the bridge at `bridge_port`: (process, HTTP port, its NMEA 0183 output port).
fn start_signalk(dir: &Path, bridge_port: u16, apb: bool) -> (common::KillOnDrop, u16, u16) {
    let bin = signalk();
    let cfg = dir.join("signalk");
    std::fs::create_dir_all(cfg.join("plugin-config-data")).unwrap();
    std::os::unix::fs::symlink(
        common::root().join("target/signalk/node_modules"),
        cfg.join("node_modules"),
    )
    .unwrap();
    let settings = json!({"pipedProviders": [{"id": "unrep", "enabled": true, "pipeElements": [{"type": "providers/simple",
        "options": {"type": "NMEA0183", "subOptions": {"type": "tcp", "host": "127.0.0.1", "port": bridge_port}}}]}],
        "interfaces": {}, "mdns": false});
    std::fs::write(cfg.join("settings.json"), settings.to_string()).unwrap();
    if apb {
        let plugin =
            json!({"enabled": true, "configuration": {"conversions": [{"sentence": "APB-true"}]}});
        std::fs::write(
            cfg.join("plugin-config-data/sk-to-nmea0183.json"),
            plugin.to_string(),
        )
        .unwrap();
    }
    let (http, nmea, tcp) = (
        unrep::bus::free_port().unwrap(),
        unrep::bus::free_port().unwrap(),
        unrep::bus::free_port().unwrap(),
    );
    let p = Command::new("node")
        .arg(bin)
        .arg("-c")
        .arg(&cfg)
        .env("PORT", http.to_string())
        .env("NMEA0183PORT", nmea.to_string())
        .env("TCPSTREAMPORT", tcp.to_string())
        .env("SIGNALK_DISABLE_SERVER_UPDATES", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("node runs");
    let p = common::KillOnDrop(p);
    wait_listening(http, Duration::from_secs(60));
    (p, http, nmea)
}

/// GET `path` of the server on `port` as JSON (None if it does not answer or has no such path).
fn http_get(port: u16, path: &str) -> Option<Value> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    write!(s, "GET {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").ok()?;
    let mut body = String::new();
    std::io::Read::read_to_string(&mut s, &mut body).ok()?;
    let (head, json) = body.split_once("\r\n\r\n")?;
    head.starts_with("HTTP/1.1 200")
        .then(|| serde_json::from_str(json).ok())?
}

fn http_put(port: u16, path: &str, body: &Value) -> String {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let b = body.to_string();
    write!(s, "PUT {path} HTTP/1.0\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{b}", b.len()).unwrap();
    let mut out = String::new();
    let _ = std::io::Read::read_to_string(&mut s, &mut out);
    out
}

#[test]
fn signal_k_serves_the_ship_and_the_supply_ship_as_the_log_has_them() {
    let dir = tempfile::tempdir().unwrap();
    let port = unrep::bus::free_port().unwrap();
    let (_sk, http, _) = start_signalk(dir.path(), port, false);
    let out = dir.path().join("sk");
    let run = spawn_run(
        &common::scenario("unrep-30s"),
        &out,
        &["--nmea", &format!("127.0.0.1:{port}"), "--realtime", "2"],
    );
    let o = run.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    // The bridge is gone: Signal K holds what it sent last, at t = 30 s.
    std::thread::sleep(Duration::from_millis(500));
    let vessels = http_get(http, "/signalk/v1/api/vessels").expect("Signal K answers");
    let (own, supply) = {
        let m = vessels.as_object().unwrap();
        let own = m
            .iter()
            .find(|(k, _)| k.starts_with("urn:mrn:signalk:uuid"))
            .expect("own vessel")
            .1
            .clone();
        let supply = m
            .get("urn:mrn:imo:mmsi:369970187")
            .expect("the supply ship as an AIS vessel")
            .clone();
        (own, supply)
    };
    let mcap = out.join("run.mcap");
    let last = |t: &str| topic(&mcap, t).last().unwrap().1.clone();
    let (fix, st) = (last("/receiver/fix"), last("/plant/state"));
    let v = |x: &Value, path: &str| {
        x.pointer(path)
            .and_then(Value::as_f64)
            .unwrap_or_else(|| panic!("{path} in {x}"))
    };
    let close = |what: &str, got: f64, want: f64, tol: f64| {
        assert!(
            (got - want).abs() <= tol,
            "{what}: Signal K {got}, log {want}"
        )
    };
    close(
        "latitude",
        v(&own, "/navigation/position/value/latitude"),
        fix["latitude"].as_f64().unwrap(),
        1e-6,
    );
    close(
        "longitude",
        v(&own, "/navigation/position/value/longitude"),
        fix["longitude"].as_f64().unwrap(),
        1e-6,
    );
    let f = |k: &str| st[k].as_f64().unwrap();
    close(
        "heading",
        v(&own, "/navigation/headingTrue/value"),
        f("heading_rad").rem_euclid(std::f64::consts::TAU),
        0.005_f64.to_radians(),
    );
    close(
        "rate of turn",
        v(&own, "/navigation/rateOfTurn/value"),
        f("yaw_rate_rad_s"),
        (0.005_f64 / 60.0).to_radians(),
    );
    // Signal K's rudder angle is positive to starboard (from RSA); the simulator's to port.
    close(
        "rudder",
        v(&own, "/steering/rudderAngle/value"),
        -f("rudder_deg").to_radians(),
        0.005_f64.to_radians(),
    );
    let shaft = own["propulsion"]
        .as_object()
        .unwrap()
        .values()
        .next()
        .unwrap()
        .clone();
    close(
        "shaft",
        v(&shaft, "/revolutions/value"),
        f("shaft_rps"),
        0.05 / 60.0,
    );
    // The supply ship: its last report (every 10 s at 14 kn) at 30 s.
    let sfix = topic(&mcap, "/supply/fix")
        .into_iter()
        .find(|(t, _)| *t == 30_000_000_000)
        .unwrap()
        .1;
    close(
        "supply latitude",
        v(&supply, "/navigation/position/value/latitude"),
        sfix["latitude"].as_f64().unwrap(),
        1.0 / 600_000.0,
    );
    close(
        "supply SOG",
        v(&supply, "/navigation/speedOverGround/value"),
        14.0 * 1852.0 / 3600.0,
        0.05,
    );
    assert_eq!(supply["name"], "T-AO-187");
    close(
        "supply length",
        v(&supply, "/design/length/value/overall"),
        2.0 * (677.5_f64 * 0.3048 / 2.0).round(),
        1e-9,
    );
}

#[test]
fn signal_k_steers_the_ship_onto_the_bearing_of_its_destination() {
    let dir = tempfile::tempdir().unwrap();
    let port = unrep::bus::free_port().unwrap();
    let (_sk, http, sk_nmea) = start_signalk(dir.path(), port, true);
    let sc = dir.path().join("sk.toml");
    let text =
        common::scenario_text("unrep-calm").replace("duration_s = 900.0", "duration_s = 240.0");
    std::fs::write(
        &sc,
        text + "\n[nmea]\nfirst_command_within_s = 120.0\nsilent_after_s = 20.0\n",
    )
    .unwrap();
    let out = dir.path().join("steer");
    let run = spawn_run(
        &sc,
        &out,
        &[
            "--profile",
            "corrected",
            "--nmea",
            &format!("127.0.0.1:{port}"),
            "--controller",
            &format!("nmea:tcp://127.0.0.1:{sk_nmea}"),
            "--realtime",
            "4",
        ],
    );
    let run = common::KillOnDrop(run);
    // Once Signal K knows where the ship is: a destination 5 nm off on 045.
    let end = Instant::now() + Duration::from_secs(60);
    while http_get(http, "/signalk/v1/api/vessels/self/navigation/position").is_none() {
        assert!(
            Instant::now() < end,
            "Signal K never had the ship's position"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let geo = unrep_msgs::geo::Geo::new(
        36.70,
        -122.05,
        unrep_msgs::geo::parse_utc("2026-06-15T12:00:00Z").unwrap(),
    );
    let nm_ft = 1852.0 / 0.3048;
    let (lat, lon) = geo.lat_lon_deg(
        5.0 * nm_ft * 45f64.to_radians().cos(),
        5.0 * nm_ft * 45f64.to_radians().sin(),
    );
    let r = http_put(
        http,
        "/signalk/v2/api/vessels/self/navigation/course/destination",
        &json!({"position": {"latitude": lat, "longitude": lon}}),
    );
    assert!(r.starts_with("HTTP/1.1 200"), "{r}");
    let mut run = run;
    let st = run.0.wait().unwrap();
    assert!(
        st.success(),
        "the run failed: {}",
        std::fs::read_to_string(out.join("logs/launcher.log")).unwrap_or_default()
    );
    let mcap = out.join("run.mcap");
    let apb: Vec<(u64, f64)> = topic(&mcap, "/nmea/in")
        .into_iter()
        .filter(|(_, v)| v["verdict"] == "applied" && v["text"].as_str().unwrap().contains("APB,"))
        .map(|(t, v)| {
            (
                t,
                v["text"]
                    .as_str()
                    .unwrap()
                    .split(',')
                    .nth(13)
                    .unwrap()
                    .parse()
                    .unwrap(),
            )
        })
        .collect();
    assert!(!apb.is_empty(), "Signal K sent no APB");
    let t1 = apb[0].0 + 120_000_000_000;
    let want = apb.iter().take_while(|(t, _)| *t <= t1).last().unwrap().1;
    // Signal K's bearing from the ship to the destination: about 045 from the start.
    assert!((want - 45.0).abs() < 5.0, "Signal K steers {want}");
    let plant = topic(&mcap, "/plant/state");
    let h = plant.iter().find(|(t, _)| *t >= t1).unwrap().1["heading_rad"]
        .as_f64()
        .unwrap()
        .to_degrees();
    let d = (h - want + 540.0).rem_euclid(360.0) - 180.0;
    let trace: Vec<String> = plant
        .iter()
        .step_by(200)
        .map(|(t, v)| {
            format!(
                "{:.0}s:{:.1}",
                *t as f64 * 1e-9,
                v["heading_rad"].as_f64().unwrap().to_degrees()
            )
        })
        .collect();
    let apbs: Vec<String> = apb
        .iter()
        .step_by(5)
        .map(|(t, h)| format!("{:.0}s:{h}", *t as f64 * 1e-9))
        .collect();
    assert!(d.abs() <= 2.0, "120 s after the first APB the ship heads {h:.2}, Signal K {want}; heading {trace:?}; APB {apbs:?}");
    let s = common::summary(&out);
    assert!(
        s["nmea"]["applied"]["APB"].as_u64().unwrap() > 10,
        "{}",
        s["nmea"]
    );
}

#[test]
fn a_device_that_never_speaks_fails_the_run_naming_it_and_the_time() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("silent.toml");
    let text = common::scenario_text("unrep-30s");
    // UDP unicast to a socket of the test's: every sentence, one datagram each.
    let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    udp.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let to = udp.local_addr().unwrap();
    std::fs::write(
        &sc,
        format!("{text}\n[nmea]\nfirst_command_within_s = 2.0\non_silent = \"fail\"\nudp_to = [\"{to}\"]\n"),
    )
    .unwrap();
    let port = unrep::bus::free_port().unwrap();
    let out = dir.path().join("silent");
    let run = spawn_run(
        &sc,
        &out,
        &[
            "--nmea",
            &format!("127.0.0.1:{port}"),
            "--controller",
            "nmea",
            "--realtime",
            "4",
        ],
    );
    let mut got = vec![];
    let mut buf = [0u8; 256];
    let end = Instant::now() + Duration::from_secs(20);
    while Instant::now() < end && got.len() < 200 {
        if let Ok(n) = udp.recv(&mut buf) {
            got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
        }
    }
    let o = run.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let err = common::stderr(&o);
    assert!(
        // 2 s of wall time at --realtime 4: 8 s simulated (issue 31: the
        // limit is the device's, in wall time).
        err.contains("controller_silent")
            && err.contains("t = 8.05 s")
            && err.contains(&format!("tcp://127.0.0.1:{port}")),
        "{err}"
    );
    assert!(
        got.iter()
            .any(|d| d.starts_with("$GPRMC,") && d.ends_with("\r\n")),
        "{got:?}"
    );
    assert!(
        got.iter()
            .all(|d| unrep_nmea::frame::parse(d.as_bytes()).is_ok()),
        "{got:?}"
    );
}

/// Issue 29, multi-bridge training: unrep-group with each receiver at its
/// own bridge (its own port) and steered by its own NMEA-only controller
/// (tests/nmea/nmea_controller.py: pyais, pynmea2, pynmeagps), under one
/// lockstep clock at ten times real time. Each controller, once steering,
/// also sends its orders to the other ship's bridge: refused there, every
/// one, for the other holds that helm.
#[test]
fn two_nmea_controllers_each_steer_a_receiver_of_the_group_and_are_refused_at_the_others_helm() {
    let py = common::python_with(&["pyais==3.3.1", "pynmea2==1.19.0", "pynmeagps==1.1.8"]);
    let dir = tempfile::tempdir().unwrap();
    let (p1, p2) = (
        unrep::bus::free_port().unwrap(),
        unrep::bus::free_port().unwrap(),
    );
    let (a1, a2) = (format!("127.0.0.1:{p1}"), format!("127.0.0.1:{p2}"));
    let hulls = common::root().join("config/hulls");
    let text = common::scenario_text("unrep-group")
        .replace("\"../hulls/", &format!("\"{}/", hulls.display()))
        .replace("[[group.course_change]]\nat_s = 600.0\ncourse_deg = 5.0\n", "")
        .replace(
            "name = \"starboard\"\nrole = \"receiver\"\n",
            &format!("name = \"starboard\"\nrole = \"receiver\"\ncontroller = \"nmea\"\nnmea = {{ listen = \"{a1}\" }}\n"),
        )
        .replace(
            "name = \"port\"\nrole = \"receiver\"\n",
            &format!("name = \"port\"\nrole = \"receiver\"\ncontroller = \"nmea\"\nnmea = {{ listen = \"{a2}\" }}\n"),
        );
    assert!(text.contains(&a1) && text.contains(&a2) && !text.contains("course_change"));
    let sc = dir.path().join("bridges.toml");
    std::fs::write(&sc, text).unwrap();
    let out = dir.path().join("bridges");
    let run = spawn_run(&sc, &out, &["--realtime", "10"]);
    let conning = |own: &str, lat: &str, other: &str| {
        Command::new(&py)
            .arg(script("nmea_controller.py"))
            .arg(own)
            .args(["--station-lat-ft", lat, "--full-ahead-kn", "25"])
            .args(["--also", other, "--also-after-s", "5"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (c1, c2) = (conning(&a1, "130", &a2), conning(&a2, "-130", &a1));
    let o = run.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let (c1, c2) = (
        output_json(c1, "starboard's controller"),
        output_json(c2, "port's controller"),
    );
    let s = common::summary(&out);
    assert_eq!(s["realtime"], 10.0);
    for (ship, c, other) in [("starboard", &c1, &c2), ("port", &c2, &c1)] {
        let sh = s["ships"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["name"] == ship)
            .unwrap();
        assert_eq!(sh["controller"], "nmea");
        let st = &sh["station"];
        assert!(
            st["time_to_station_s"].as_f64().is_some(),
            "{ship} never on station: {}",
            common::stdout(&o)
        );
        assert_eq!(sh["criteria"]["passed"], true, "{ship}: {}", sh["criteria"]);
        let n = &s["bridges"][format!("{ship}.nmea")];
        let applied = n["applied"]["ROR"].as_u64().unwrap() + n["applied"]["PRC"].as_u64().unwrap();
        let sent = c["sent"].as_u64().unwrap();
        assert!(
            sent > 1000 && applied <= sent && applied + 4 >= sent,
            "{ship}: {applied} of {c}"
        );
        // The other's orders, every one refused (but the few in flight at the end).
        let refused = n["rejected"]["refused"].as_u64().unwrap_or(0);
        let tried = other["also_sent"].as_u64().unwrap();
        assert!(tried > 500, "{other}");
        assert!(
            refused <= tried && refused + 4 >= tried,
            "{ship}: {refused} refused of {tried}"
        );
        let taken = n["events"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["event"] == "helm_taken")
            .count();
        assert_eq!(taken, 1, "{ship}: {n}");
        // Each bridge's traffic is on its ship's channels.
        let inbound = topic(&out.join("run.mcap"), &format!("/{ship}/nmea/in"));
        assert!(inbound
            .iter()
            .any(|(_, v)| v["verdict"].as_str().unwrap().starts_with("refused")));
        let cmds = topic(
            &out.join("run.mcap"),
            &format!("/{ship}/controller/command"),
        );
        let worst = cmds
            .iter()
            .map(|(_, v)| v["rudder_cmd_deg"].as_f64().unwrap())
            .fold(0.0_f64, |a, x| a.max(x.abs()));
        assert!(
            worst <= 20.0 + 1e-9,
            "{ship}: a rudder order of {worst} deg"
        );
    }
    assert!(s["collision"].is_null());
}

/// Issue 31: a device that steers a heading and then falls silent (still
/// on the line): the bridge sends every client ALR 001 (read back by
/// pynmeagps; pynmea2 1.19 has no ALR), the device's ACK acknowledges it, and the ship goes on
/// holding the last heading ordered with the simulator's own autopilot
/// (`on_silent = "hold"`, the default): within 2 deg of it for 60 s.
#[test]
fn a_device_that_falls_silent_gets_an_alarm_and_the_ship_holds_its_last_heading() {
    let py = common::python_with(&["pynmeagps==1.1.8"]);
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("hold.toml");
    let text =
        common::scenario_text("unrep-calm").replace("duration_s = 900.0", "duration_s = 120.0");
    std::fs::write(&sc, text + "\n[nmea]\n").unwrap();
    let out = dir.path().join("hold");
    let port = unrep::bus::free_port().unwrap();
    let addr = format!("127.0.0.1:{port}");
    let run = common::KillOnDrop(spawn_run(
        &sc,
        &out,
        &["--nmea", &addr, "--controller", "nmea", "--realtime", "4"],
    ));
    wait_listening(port, Duration::from_secs(30));
    let mut dev = TcpStream::connect(&addr).unwrap();
    dev.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let mut lines = BufReader::new(dev.try_clone().unwrap()).lines();
    // HTC, heading control to 010 deg true, for 2 s of wall time (8 s simulated).
    let htc = unrep_nmea::frame::frame('$', "IIHTC,V,,,H,N,,,,,10.0,,,T");
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(2) {
        dev.write_all(htc.as_bytes()).unwrap();
        let _ = lines.next();
        std::thread::sleep(Duration::from_millis(100));
    }
    // Silent: the first ALR arrives 5 s (simulated) after the last HTC.
    let alr = loop {
        let l = lines.next().expect("the bridge is up").unwrap();
        if l.contains("ALR,") {
            break l;
        }
    };
    dev.write_all(unrep_nmea::frame::frame('$', "IIACK,001").as_bytes())
        .unwrap();
    let acked = loop {
        let l = lines.next().expect("the bridge is up").unwrap();
        if l.contains("ALR,") {
            break l;
        }
    };
    let parsed = Command::new(&py)
        .args([
            "-c",
            "import json, sys\nfrom pynmeagps import NMEAReader\nms = [NMEAReader.parse(a) for a in sys.argv[1:]]\nprint(json.dumps([[m.alarmnum, m.alarmcond, m.alarmstate, m.alarmtext] for m in ms]))",
            &alr,
            &acked,
        ])
        .output()
        .unwrap();
    assert!(parsed.status.success(), "{}", common::stderr(&parsed));
    let v: Value = serde_json::from_slice(&parsed.stdout).unwrap();
    assert_eq!(
        v,
        json!([
            ["001", "A", "V", "STEERING COMMAND LOST"],
            ["001", "A", "A", "STEERING COMMAND LOST"]
        ]),
        "{alr} {acked}"
    );
    // A second client whose line a disconnect cuts short: counted.
    let mut cut = TcpStream::connect(&addr).unwrap();
    cut.write_all(b"$IIROR,5.0,A").unwrap();
    drop(cut);
    let mut run = run;
    let status = run.0.wait().unwrap();
    assert!(status.success());
    let s = common::summary(&out);
    assert_eq!(s["nmea"]["rejected"]["cut"], 1, "{}", s["nmea"]);
    let events: Vec<&str> = s["nmea"]["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["event"].as_str().unwrap())
        .collect();
    assert_eq!(
        events,
        [
            "helm_taken",
            "controller_silent",
            "alarm",
            "alarm_acknowledged"
        ],
        "{}",
        s["nmea"]
    );
    let silent_s = s["nmea"]["events"][1]["t_s"].as_f64().unwrap();
    // The limit is the device's 5 s of wall time: 20 s simulated at 4x.
    let detail = s["nmea"]["events"][1]["detail"].as_str().unwrap();
    assert!(
        detail.contains("5 s of wall time (20 s simulated)"),
        "{detail}"
    );
    // The heading, from the plant's log: within 2 deg of 010 for 60 s,
    // from 30 s after the silence (the turn of 10 deg at 0.5 deg/s first).
    let states = topic(&out.join("run.mcap"), "/plant/state");
    let window: Vec<f64> = states
        .iter()
        .filter(|(t, _)| {
            let t = *t as f64 * 1e-9;
            t >= silent_s + 30.0 && t <= silent_s + 90.0
        })
        .map(|(_, v)| v["heading_rad"].as_f64().unwrap().to_degrees())
        .collect();
    assert!(window.len() > 1000, "{} states", window.len());
    let worst = window.iter().map(|h| (h - 10.0).abs()).fold(0.0, f64::max);
    assert!(worst < 2.0, "{worst} deg off 010 while holding");
}

/// Issue 31: a serial line at 4800 baud (IEC 61162-1), here a socat pty
/// pair, carries 480 characters a second, and the default rate set needs
/// more than twice that. The bridge writes the line no faster (its own
/// pacing: a pty takes any rate), sends the newest sentence of each kind
/// and drops the older ones, counted by kind; the run is warned at load
/// with the figures. So no RMC (1 Hz) arrives later than its period: its
/// time field against the wall clock, for 30 s at --realtime 1.
#[test]
fn a_4800_baud_line_gets_the_newest_sentences_never_stale_ones() {
    common::apt_install(&["socat"], "command -v socat");
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("ttyA"), dir.path().join("ttyB"));
    let _socat = common::KillOnDrop(
        Command::new("socat")
            .arg(format!("pty,raw,echo=0,link={}", a.display()))
            .arg(format!("pty,raw,echo=0,link={}", b.display()))
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let end = Instant::now() + Duration::from_secs(10);
    while !(a.exists() && b.exists()) {
        assert!(Instant::now() < end, "socat made no ptys");
        std::thread::sleep(Duration::from_millis(50));
    }
    let sc = dir.path().join("serial.toml");
    let text = common::scenario_text("unrep-30s");
    std::fs::write(
        &sc,
        format!(
            "{text}\n[nmea]\nserial = \"{}\"\nbaud = 4800\n",
            a.display()
        ),
    )
    .unwrap();
    // The reader: every line from the far end, with its arrival.
    let rd = std::fs::File::open(&b).unwrap();
    let reader = std::thread::spawn(move || {
        let mut got = vec![];
        for l in BufReader::new(rd).lines() {
            let Ok(l) = l else { break };
            got.push((Instant::now(), l));
            if got.len() > 100_000 {
                break;
            }
        }
        got
    });
    let port = unrep::bus::free_port().unwrap();
    let out = dir.path().join("out");
    let o = spawn_run(
        &sc,
        &out,
        &["--nmea", &format!("127.0.0.1:{port}"), "--realtime", "1"],
    )
    .wait_with_output()
    .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let s = common::summary(&out);
    let warned = s["warnings"].to_string();
    assert!(
        warned.contains("nmea.baud = 4800 carries 480 characters a second"),
        "{warned}"
    );
    let stale = &s["nmea"]["stale"];
    assert!(stale["HDT"].as_u64().unwrap_or(0) > 0, "{}", s["nmea"]);
    // Stop the reader: socat gone, the pty reads end.
    drop(_socat);
    let got = reader.join().unwrap();
    let chars: usize = got.iter().map(|(_, l)| l.len() + 2).sum();
    let (first, last) = (got.first().unwrap().0, got.last().unwrap().0);
    let rate = chars as f64 / (last - first).as_secs_f64();
    assert!(
        rate <= 480.0 * 1.05,
        "{rate:.0} characters a second on a 4800 baud line"
    );
    // Each RMC's lateness: (arrival - its time) against the earliest.
    let rmc: Vec<(Instant, f64)> = got
        .iter()
        .filter(|(_, l)| l.starts_with("$GPRMC,"))
        .map(|(at, l)| {
            let t = &l.split(',').nth(1).unwrap();
            let sim_s = t[0..2].parse::<f64>().unwrap() * 3600.0
                + t[2..4].parse::<f64>().unwrap() * 60.0
                + t[4..].parse::<f64>().unwrap()
                - 12.0 * 3600.0;
            (*at, sim_s)
        })
        .collect();
    assert!(rmc.len() >= 25, "{} RMC in 30 s", rmc.len());
    let offsets: Vec<f64> = rmc
        .iter()
        .map(|(at, sim)| (*at - first).as_secs_f64() - sim)
        .collect();
    let best = offsets.iter().copied().fold(f64::INFINITY, f64::min);
    let worst = offsets.iter().map(|o| o - best).fold(0.0, f64::max);
    eprintln!(
        "4800 baud: {rate:.0} characters a second, RMC at most {worst:.2} s late, stale {stale}"
    );
    assert!(
        worst <= 1.0,
        "an RMC arrived {worst:.2} s later than the earliest did"
    );
}
