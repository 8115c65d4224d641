//! The floor of unrep's lockstep shape (`unrep bench`): four processes
//! with the run's coupling (plant <- disturbance, controller; disturbance
//! <- plant; sensor <- plant; controller <- sensor), each step waiting for
//! its inputs of step k-1 (Jacobi, as docs/protocol.md), one 255-byte
//! payload per output, and nothing else: no model, no JSON, no history, no
//! heartbeats, no observers. The same zenoh sessions (unrep-bus's embedded
//! config, its lockstep publishers and runtime setting) and the same
//! blocking loop on one queue per process as the node hosts, so what a run
//! costs beyond it is what unrep does per step.
//!
//! It is the shape of `../shared/tools/zlock` (tokio tasks there, the node
//! hosts' threads here); docs/performance.md has both side by side.

use crate::bus::{self, z};
use anyhow::{bail, Context};
use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// The coupling: each node and the nodes it reads.
pub const COUPLING: [(&str, &[&str]); 4] = [
    ("plant", &["disturbance", "controller"]),
    ("disturbance", &["plant"]),
    ("sensor", &["plant"]),
    ("controller", &["sensor"]),
];

/// The payload of every output: the size of a plant state in JSON.
pub const PAYLOAD_BYTES: usize = 255;

/// One floor run: wall time per step from the go to the plant's last
/// step, and the CPU time of the four processes per step.
#[derive(Debug, Clone, Copy)]
pub struct FloorRun {
    pub step_us: f64,
    pub cpu_us_per_step: f64,
}

fn key(run: &str, what: &str) -> String {
    format!("unrep/{run}/floor/{what}")
}

/// Runs the floor for `steps` steps: spawns the four processes (`unrep
/// bench-floor`), waits until each is ready, says go, and times the steps.
pub fn run(steps: u64, local: bus::Local) -> anyhow::Result<FloorRun> {
    let run_id = format!("floor{}-{}", std::process::id(), nanos());
    let cfg = bus::embedded_config_on(bus::free_port()?, local);
    let session = bus::open(&cfg)?;
    let (tx, rx) = channel::<String>();
    let _sub = z(session
        .declare_subscriber(key(&run_id, "ctl/**"))
        .callback(move |s| {
            let _ = tx.send(s.key_expr().as_str().to_string());
        })
        .wait())?;
    let go = z(session
        .declare_publisher(key(&run_id, "go"))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait())?;
    let child_cfg = std::env::temp_dir().join(format!("unrep-{run_id}.json5"));
    std::fs::write(&child_cfg, bus::child_config(&cfg).to_string())?;
    let exe = std::env::current_exe()?;
    let mut kids = vec![];
    for (role, _) in COUPLING {
        let child = Command::new(&exe)
            .args(["bench-floor", "--role", role, "--run-id", &run_id])
            .arg("--steps")
            .arg(steps.to_string())
            .arg("--zenoh")
            .arg(&child_cfg)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .spawn()
            .context("starting bench-floor")?;
        kids.push(child);
    }
    let result = (|| -> anyhow::Result<f64> {
        let mut ready = std::collections::HashSet::new();
        let deadline = Instant::now() + Duration::from_secs(30);
        while ready.len() < COUPLING.len() {
            let left = deadline.saturating_duration_since(Instant::now());
            let k = rx
                .recv_timeout(left)
                .context("the floor's processes did not get ready")?;
            if let Some(role) = k.strip_suffix("/ready").and_then(|k| k.rsplit('/').next()) {
                ready.insert(role.to_string());
            }
        }
        // Each process is ready once it hears every input: the mesh is up.
        std::thread::sleep(Duration::from_millis(300));
        let t0 = Instant::now();
        z(go.put(vec![1u8]).wait())?;
        loop {
            let left = Duration::from_secs(120);
            let k = rx
                .recv_timeout(left)
                .context("the floor run did not finish")?;
            if k.ends_with("/done") {
                return Ok(t0.elapsed().as_secs_f64());
            }
        }
    })();
    let _ = z(go.put(Vec::<u8>::new()).wait());
    let mut cpu_s = 0.0;
    for k in kids {
        let o = k.wait_with_output()?;
        if !o.status.success() {
            bail!("a bench-floor process failed ({})", o.status);
        }
        cpu_s += String::from_utf8_lossy(&o.stdout)
            .trim()
            .parse::<f64>()
            .unwrap_or(0.0);
    }
    let _ = std::fs::remove_file(&child_cfg);
    let wall_s = result?;
    Ok(FloorRun {
        step_us: wall_s * 1e6 / steps as f64,
        cpu_us_per_step: cpu_s * 1e6 / steps as f64,
    })
}

fn nanos() -> u32 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0)
}

/// One process of the floor (`unrep bench-floor --role R`): prints its CPU
/// time [s] on stdout at the end.
pub fn node(role: &str, steps: u64, run_id: &str, cfg: &serde_json::Value) -> anyhow::Result<()> {
    let Some((_, ups)) = COUPLING.iter().find(|(r, _)| *r == role) else {
        bail!("--role = {role}: one of plant, disturbance, sensor, controller");
    };
    let session = bus::open(cfg)?;
    let (tx, rx) = channel::<(usize, u64)>();
    let mut subs = vec![];
    for (i, u) in ups.iter().enumerate() {
        let tx = tx.clone();
        subs.push(z(session
            .declare_subscriber(key(run_id, &format!("out/{u}")))
            .callback(move |s| {
                let b = s.payload().to_bytes();
                if let Some(k) = b.get(..8).and_then(|x| x.try_into().ok()) {
                    let _ = tx.send((i, u64::from_le_bytes(k)));
                }
            })
            .wait())?);
    }
    let (gtx, grx) = channel::<bool>();
    let _go = z(session
        .declare_subscriber(key(run_id, "go"))
        .callback(move |s| {
            let _ = gtx.send(s.payload().is_empty());
        })
        .wait())?;
    let out = z(session
        .declare_publisher(key(run_id, &format!("out/{role}")))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .priority(zenoh::qos::Priority::RealTime)
        .express(true)
        .wait())?;
    // Ready once this process's output has found its readers (every output
    // has at least one) and the launcher hears it.
    if !bus::conn::wait_matching(&out, Duration::from_secs(20)) {
        bail!("{role}: no reader of its output");
    }
    let ctl = z(session
        .declare_publisher(key(run_id, &format!("ctl/{role}/ready")))
        .wait())?;
    loop {
        z(ctl.put(vec![1u8]).wait())?;
        match grx.recv_timeout(Duration::from_millis(100)) {
            Ok(false) => break,
            Ok(true) => return Ok(()),
            Err(_) => {}
        }
    }
    let timeout = Duration::from_secs(10);
    lockstep(ups.len(), steps, &rx, timeout, |payload| {
        z(out.put(payload).wait())
    })?;
    if role == "plant" {
        z(session.put(key(run_id, "ctl/done"), vec![1u8]).wait())?;
    }
    // Readers still take this process's last outputs; then it may go.
    let _ = grx.recv_timeout(Duration::from_secs(5));
    println!("{}", cpu_s());
    Ok(())
}

/// The lockstep loop: step k waits for every input of step k-1, then
/// publishes its output (the step number in the first 8 bytes).
fn lockstep(
    inputs: usize,
    steps: u64,
    rx: &Receiver<(usize, u64)>,
    timeout: Duration,
    mut publish: impl FnMut(Vec<u8>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut have: HashMap<usize, i64> = (0..inputs).map(|i| (i, -1)).collect();
    let mut payload = vec![0u8; PAYLOAD_BYTES];
    for k in 0..steps {
        let need = k as i64 - 1;
        while have.values().any(|&v| v < need) {
            let (i, st) = rx
                .recv_timeout(timeout)
                .with_context(|| format!("no input for step {k} within {timeout:?}"))?;
            have.insert(i, st as i64);
        }
        payload[..8].copy_from_slice(&k.to_le_bytes());
        publish(payload.clone())?;
    }
    Ok(())
}

/// This process's CPU time so far (user + system) [s].
fn cpu_s() -> f64 {
    let own = unrep_bus::proc_usage(std::process::id());
    own.map_or(0.0, |u| u.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node waits for every input of step k-1 before its step k: fed
    /// inputs of steps 0 and 1, a two-input node publishes steps 0, 1, 2.
    #[test]
    fn a_step_waits_for_every_input_of_the_step_before() {
        let (tx, rx) = channel();
        for k in 0..2u64 {
            tx.send((0, k)).unwrap();
            tx.send((1, k)).unwrap();
        }
        let mut sent = vec![];
        let r = lockstep(2, 4, &rx, Duration::from_millis(50), |p| {
            sent.push(u64::from_le_bytes(p[..8].try_into().unwrap()));
            Ok(())
        });
        assert_eq!(sent, vec![0, 1, 2], "step 3 lacks the inputs of step 2");
        assert!(r.unwrap_err().to_string().contains("step 3"));
    }
}
