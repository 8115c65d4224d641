//! Issue 6, security: the shipped config/zenoh/secure/ (mutual TLS over
//! QUIC, user/password, access control denying by default) with credentials
//! from `unrep certs`, all on loopback. (a) A peer without credentials, or
//! with a wrong password, cannot connect. (b) An authenticated peer without
//! rights publishes forged sensor data during a run: the run's hash is the
//! in-process one and the log holds none of the forgeries; the same forger
//! with the sensor's own identity does corrupt the run, so it is the access
//! control that stopped it.

mod common;
use common::KillOnDrop;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::Wait;

static SERIAL: Mutex<()> = Mutex::new(());

/// A marker no real measurement carries.
const FORGED_LAT_FT: f64 = -4242.0;

/// A copy of config/zenoh/secure/*.json5 under `dir` (the configs name
/// their files relative to the working directory), credentials from
/// `unrep certs` for every process and for `intruder`, and a router on a
/// free port. Returns the router and its endpoint.
fn secure_site(dir: &Path) -> (KillOnDrop, String) {
    let secure = dir.join("config/zenoh/secure");
    std::fs::create_dir_all(&secure).unwrap();
    for f in ["router.json5", "client.json5"] {
        std::fs::copy(
            common::root().join("config/zenoh/secure").join(f),
            secure.join(f),
        )
        .unwrap();
    }
    let o = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .args([
            "certs",
            "--names",
            "launcher,plant,disturbance,sensor,controller,recorder,intruder",
        ])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::stderr(&o));
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("quic/localhost:{port}");
    let router = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_unrep"))
            .args([
                "router",
                "--config",
                "config/zenoh/secure/router.json5",
                "--listen",
                &format!("quic/127.0.0.1:{port}"),
            ])
            .current_dir(dir)
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(700));
    (router, endpoint)
}

/// The secure client config for `who`, pointed at `endpoint`, with a short connect timeout.
fn client_cfg(dir: &Path, who: &str, endpoint: &str) -> serde_json::Value {
    let _cwd = CwdLock::enter(dir);
    let mut cfg =
        unrep::bus::read_config(Path::new("config/zenoh/secure/client.json5"), who).unwrap();
    cfg["connect"]["endpoints"] = serde_json::json!([endpoint]);
    cfg["connect"]["timeout_ms"] = serde_json::json!(3000);
    cfg
}

/// Relative paths in zenoh configs resolve against the working directory.
struct CwdLock(PathBuf);
impl CwdLock {
    fn enter(dir: &Path) -> CwdLock {
        let old = std::env::current_dir().unwrap();
        std::env::set_current_dir(dir).unwrap();
        CwdLock(old)
    }
}
impl Drop for CwdLock {
    fn drop(&mut self) {
        let _ = std::env::set_current_dir(&self.0);
    }
}

/// Opens a session as `cfg` would; the error text if it cannot.
fn try_open(dir: &Path, cfg: &serde_json::Value) -> Result<zenoh::Session, String> {
    let _cwd = CwdLock::enter(dir);
    unrep::bus::open(cfg).map_err(|e| format!("{e:#}"))
}

#[test]
fn a_peer_without_credentials_cannot_connect() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let (_router, endpoint) = secure_site(dir.path());
    // The configuration as shipped, for the controller: it connects.
    let good = client_cfg(dir.path(), "controller", &endpoint);
    let s = try_open(dir.path(), &good).expect("the controller's own credentials connect");
    drop(s);
    // No client certificate and no password.
    let mut bare = good.clone();
    bare["transport"] = serde_json::json!({ "link": { "tls": {
        "root_ca_certificate": "config/zenoh/secure/certs/ca.pem" } } });
    let e = try_open(dir.path(), &bare).expect_err("no credentials: refused");
    assert!(e.contains("Unable to connect"), "{e}");
    // A valid certificate but the wrong password.
    let mut wrong = good.clone();
    wrong["transport"]["auth"]["usrpwd"]["password"] = serde_json::json!("guess");
    let e = try_open(dir.path(), &wrong).expect_err("wrong password: refused");
    assert!(e.contains("Unable to connect"), "{e}");
    // The right password but no certificate.
    let mut no_cert = good.clone();
    no_cert["transport"]["link"] = bare["transport"]["link"].clone();
    let e = try_open(dir.path(), &no_cert).expect_err("no certificate: refused");
    assert!(e.contains("Unable to connect"), "{e}");
}

/// Publishes forged measurements for every step of `s` on `out/sensor`
/// of `run_id`, over and over, until `stop`.
fn forge(
    session: zenoh::Session,
    s: &unrep_msgs::ResolvedScenario,
    run_id: &str,
    stop: Arc<AtomicBool>,
) {
    let clock = s.clock();
    let mut m = unrep_msgs::initial_messages(s).sensor;
    let key = unrep::bus::Keys::new(run_id).out("sensor");
    let p = session.declare_publisher(key).wait().unwrap();
    while !stop.load(Ordering::Relaxed) {
        for k in 0..=s.steps() {
            m.time = clock.at(k);
            m.sep_lat_ft = FORGED_LAT_FT;
            let _ = p.put(serde_json::to_vec(&m).unwrap()).wait();
            if stop.load(Ordering::Relaxed) {
                break;
            }
        }
    }
}

/// Runs unrep-30s on the secure site while a forger with `forger`'s
/// identity floods `out/sensor`; returns (run succeeded, its hash or stderr,
/// forged samples in the log, sensor samples in the log).
fn run_with_forger(
    dir: &Path,
    endpoint: &str,
    forger: &str,
    run_id: &str,
) -> (bool, String, usize, usize) {
    let scenario = common::scenario("unrep-30s");
    let s = unrep_msgs::config::load_scenario(&scenario, None, None).unwrap();
    let out = dir.join(format!("out-{run_id}"));
    let run = Command::new(env!("CARGO_BIN_EXE_unrep"))
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .args([
            "--run-id",
            run_id,
            "--zenoh",
            "config/zenoh/secure/client.json5",
            "--connect",
            endpoint,
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let session = try_open(dir, &client_cfg(dir, forger, endpoint))
        .expect("the forger is authenticated: it connects");
    let stop = Arc::new(AtomicBool::new(false));
    let th = {
        let (stop, s, id) = (stop.clone(), s.clone(), run_id.to_string());
        std::thread::spawn(move || forge(session, &s, &id, stop))
    };
    let o = run.wait_with_output().unwrap();
    stop.store(true, Ordering::Relaxed);
    th.join().unwrap();
    let (mut forged, mut sensor) = (0, 0);
    if let Ok(buf) = std::fs::read(out.join("run.mcap")) {
        for m in mcap::MessageStream::new(&buf).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == "/sensor/measurement" {
                sensor += 1;
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                if v["sep_lat_ft"].as_f64() == Some(FORGED_LAT_FT) {
                    forged += 1;
                }
            }
        }
    }
    let detail = if o.status.success() {
        common::summary_hash(&out)
    } else {
        common::stderr(&o)
    };
    (o.status.success(), detail, forged, sensor)
}

#[test]
fn forged_sensor_data_from_a_peer_without_rights_never_reaches_the_run() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let (_router, endpoint) = secure_site(dir.path());
    let s = unrep_msgs::config::load_scenario(&common::scenario("unrep-30s"), None, None).unwrap();
    let inproc = unrep::run_inproc(&s).unwrap().state_hash;

    let (ok, hash, forged, sensor) = run_with_forger(dir.path(), &endpoint, "intruder", "forged");
    assert!(ok, "{hash}");
    assert_eq!(hash, inproc, "the forgeries changed the run");
    assert_eq!(forged, 0, "forged samples in the log");
    assert_eq!(
        sensor as u64,
        s.steps() + 1,
        "one real measurement per step"
    );

    // The control: the same forger holding the sensor's credentials is let
    // through, and the run no longer is the in-process one (or fails).
    let (ok, detail, forged, _) = run_with_forger(dir.path(), &endpoint, "sensor", "impostor");
    assert!(
        !ok || detail != inproc || forged > 0,
        "the sensor's identity should have let the forgeries in"
    );
}
