//! `unrep bench`: what lockstep costs over zenoh, against zenoh's own round
//! trip between two processes, in one run (docs/performance.md).
//!
//! Each repetition measures, in this order: (1) the zenoh pub/sub round trip
//! between this process and a `unrep bench-pong` child, same config and a
//! payload the size of a state message; (2) the full UNREP scenario with every
//! node its own process and the recorder on: wall time per lockstep step;
//! (3) the in-process runner: node-steps per second; (4) the recorder:
//! messages written per second and messages lost. Repetitions interleave the
//! measurements so machine noise shows in the min/median/max.

use crate::bus::{self, z, Keys};
use anyhow::{bail, Context};
use serde::Serialize;
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};
use unrep_msgs::ResolvedScenario;
use zenoh::Wait;

/// The `q`-quantile (0..=1) of `v` by the nearest-rank method; NaN when empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let rank = (q.clamp(0.0, 1.0) * s.len() as f64).ceil() as usize;
    s[rank.saturating_sub(1).min(s.len() - 1)]
}

pub fn median(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

/// Min, median and max of a measurement over the repetitions.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(v: &[f64]) -> Spread {
        Spread {
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            median: median(v),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub cores: usize,
    pub cpu_model: String,
}

impl Machine {
    pub fn here() -> Machine {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|s| s.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        Machine {
            cores: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            cpu_model,
        }
    }
}

/// One repetition's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Rep {
    pub zenoh_rtt_us_median: f64,
    pub zenoh_rtt_us_p99: f64,
    pub lockstep_step_us_mean: f64,
    pub lockstep_step_us_median: f64,
    pub lockstep_step_us_p99: f64,
    pub inproc_node_steps_per_s: f64,
    pub recorder_msgs_per_s: f64,
    pub recorder_lost: u64,
    /// serde_json encode + decode of one ShipState (float_roundtrip) [us].
    pub json_encode_decode_us: f64,
    /// CPU time (user + system) of all six processes per lockstep step [us].
    pub cpu_us_per_step: f64,
    /// The largest peak resident memory of the six processes [MB].
    pub peak_rss_mb: f64,
}

/// Samples delivered per step by the subscriptions of a run of `s`: to
/// the nodes that read them (the coupling), and to the launcher and the
/// recorder (observers, each following every output).
pub fn deliveries_per_step(s: &ResolvedScenario) -> (f64, f64) {
    let names = unrep_msgs::NODE_NAMES;
    let mut coupling = 0.0;
    let mut observers = 0.0;
    for n in names {
        let per_step = 1.0 / unrep_msgs::flow::period_of(s, n) as f64;
        let readers = names
            .iter()
            .filter(|m| unrep_msgs::flow::upstream(m).contains(&n))
            .count() as f64;
        coupling += readers * per_step;
        observers += 2.0 * per_step;
    }
    (coupling, observers)
}

/// The report (`--json` prints it).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub zenoh_rtt_us_median: f64,
    pub zenoh_rtt_us_p99: f64,
    pub lockstep_step_us_mean: f64,
    pub lockstep_step_us_median: f64,
    pub lockstep_step_us_p99: f64,
    /// lockstep_step_us_mean / zenoh_rtt_us_median.
    pub ratio: f64,
    pub inproc_node_steps_per_s: f64,
    pub recorder_msgs_per_s: f64,
    pub recorder_lost: u64,
    /// serde_json encode + decode of one ShipState [us] (median over repetitions).
    pub json_encode_decode_us: f64,
    /// CPU time of all processes per step [us] (median over repetitions).
    pub cpu_us_per_step: f64,
    /// Peak resident memory of the largest process [MB] (max over repetitions).
    pub peak_rss_mb: f64,
    /// Samples delivered per step to the nodes that read them, and to the
    /// observers (launcher, recorder).
    pub coupling_deliveries_per_step: f64,
    pub observer_deliveries_per_step: f64,
    pub machine: Machine,
    pub steps: u64,
    pub repetitions: usize,
    pub rtt_samples: usize,
    pub payload_bytes: usize,
    /// min/median/max of every figure over the repetitions.
    pub spread: std::collections::BTreeMap<String, Spread>,
    pub runs: Vec<Rep>,
}

impl Report {
    /// Combines repetitions: the headline figures are medians over them.
    pub fn from_reps(
        runs: Vec<Rep>,
        steps: u64,
        rtt_samples: usize,
        payload_bytes: usize,
        deliveries: (f64, f64),
    ) -> Report {
        let col = |f: &dyn Fn(&Rep) -> f64| runs.iter().map(f).collect::<Vec<f64>>();
        let mut spread = std::collections::BTreeMap::new();
        let cols: [(&str, Vec<f64>); 10] = [
            ("cpu_us_per_step", col(&|r| r.cpu_us_per_step)),
            ("json_encode_decode_us", col(&|r| r.json_encode_decode_us)),
            ("zenoh_rtt_us_median", col(&|r| r.zenoh_rtt_us_median)),
            ("zenoh_rtt_us_p99", col(&|r| r.zenoh_rtt_us_p99)),
            ("lockstep_step_us_mean", col(&|r| r.lockstep_step_us_mean)),
            (
                "lockstep_step_us_median",
                col(&|r| r.lockstep_step_us_median),
            ),
            ("lockstep_step_us_p99", col(&|r| r.lockstep_step_us_p99)),
            (
                "inproc_node_steps_per_s",
                col(&|r| r.inproc_node_steps_per_s),
            ),
            ("recorder_msgs_per_s", col(&|r| r.recorder_msgs_per_s)),
            (
                "ratio",
                col(&|r| r.lockstep_step_us_mean / r.zenoh_rtt_us_median),
            ),
        ];
        for (k, v) in &cols {
            spread.insert(k.to_string(), Spread::of(v));
        }
        let m = |k: &str| spread[k].median;
        Report {
            zenoh_rtt_us_median: m("zenoh_rtt_us_median"),
            zenoh_rtt_us_p99: m("zenoh_rtt_us_p99"),
            lockstep_step_us_mean: m("lockstep_step_us_mean"),
            lockstep_step_us_median: m("lockstep_step_us_median"),
            lockstep_step_us_p99: m("lockstep_step_us_p99"),
            ratio: m("lockstep_step_us_mean") / m("zenoh_rtt_us_median"),
            inproc_node_steps_per_s: m("inproc_node_steps_per_s"),
            recorder_msgs_per_s: m("recorder_msgs_per_s"),
            recorder_lost: runs.iter().map(|r| r.recorder_lost).sum(),
            json_encode_decode_us: m("json_encode_decode_us"),
            cpu_us_per_step: m("cpu_us_per_step"),
            peak_rss_mb: runs.iter().map(|r| r.peak_rss_mb).fold(0.0, f64::max),
            coupling_deliveries_per_step: deliveries.0,
            observer_deliveries_per_step: deliveries.1,
            machine: Machine::here(),
            steps,
            repetitions: runs.len(),
            rtt_samples,
            payload_bytes,
            spread,
            runs,
        }
    }

    /// A text table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "unrep bench: {} steps x {} repetitions, {} cores ({})\n",
            self.steps, self.repetitions, self.machine.cores, self.machine.cpu_model
        );
        s += &format!(
            "  {:<28} {:>12} {:>12} {:>12}\n",
            "", "min", "median", "max"
        );
        for (k, v) in &self.spread {
            s += &format!(
                "  {k:<28} {:>12.2} {:>12.2} {:>12.2}\n",
                v.min, v.median, v.max
            );
        }
        s += &format!("  recorder_lost                {}\n", self.recorder_lost);
        s += &format!(
            "  deliveries per step          {:.1} coupling + {:.1} to observers\n",
            self.coupling_deliveries_per_step, self.observer_deliveries_per_step
        );
        s += &format!(
            "  peak resident memory         {:.1} MB\n",
            self.peak_rss_mb
        );
        s += &format!("  ratio lockstep step / zenoh RTT = {:.2}\n", self.ratio);
        s
    }
}

/// Wall time of one JSON encode + decode of a plant state [us] (the wire
/// format's cost per message on each side).
pub fn json_cost_us(n: usize) -> f64 {
    let bytes = state_payload();
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        let s: unrep_msgs::ShipState =
            serde_json::from_slice(std::hint::black_box(&bytes)).expect("parses");
        acc += serde_json::to_vec(&s).expect("json").len() as f64;
    }
    std::hint::black_box(acc);
    t.elapsed().as_secs_f64() * 1e6 / n as f64
}

/// The payload of the round trip: a plant state as it travels.
pub fn state_payload() -> Vec<u8> {
    let s = unrep_msgs::ShipState {
        time: unrep_msgs::SimTime {
            step: 12_345,
            t_ns: 617_250_000_000,
        },
        x_north_ft: 8_123.456_789_012_3,
        y_east_ft: 129.876_543_210_9,
        heading_rad: 0.001_234_567_89,
        surge_fps: 25.339_999_999_9,
        sway_fps: -0.001_234_5,
        yaw_rate_rad_s: 1.234_5e-5,
        rudder_deg: -0.123_456,
        shaft_rps: 1.612_345,
    };
    serde_json::to_vec(&s).expect("json")
}

/// The echo side of the round trip (`unrep bench-pong`): republishes every ping.
pub fn pong(run_id: &str, cfg: &serde_json::Value) -> anyhow::Result<()> {
    let keys = Keys::new(run_id);
    let session = bus::open(cfg)?;
    let publisher = z(session
        .declare_publisher(format!("unrep/{}/bench/pong", keys.run_id()))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .priority(zenoh::qos::Priority::RealTime)
        .express(true)
        .wait())?;
    let (tx, rx) = channel::<Vec<u8>>();
    let _sub = z(session
        .declare_subscriber(format!("unrep/{}/bench/ping", keys.run_id()))
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().into_owned());
        })
        .wait())?;
    let _token = z(session
        .liveliness()
        .declare_token(keys.alive("pong", std::process::id(), "bench"))
        .wait())?;
    loop {
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(b) if b.is_empty() => return Ok(()),
            Ok(b) => z(publisher.put(b).wait())?,
            Err(_) => return Ok(()),
        }
    }
}

/// Round trips to a pong child: returns the RTTs [us].
pub fn rtt(samples: usize, warmup: usize, local: bus::Local) -> anyhow::Result<Vec<f64>> {
    let run_id = format!(
        "bench{}-{}",
        std::process::id(),
        Instant::now().elapsed().subsec_nanos()
    );
    let keys = Keys::new(&run_id);
    let port = bus::free_port()?;
    let cfg = bus::embedded_config_on(port, local);
    let session = bus::open(&cfg)?;
    let (tx, rx) = channel::<()>();
    let _sub = z(session
        .declare_subscriber(format!("unrep/{run_id}/bench/pong"))
        .callback(move |_| {
            let _ = tx.send(());
        })
        .wait())?;
    let (ltx, lrx) = channel::<()>();
    let _alive = z(session
        .liveliness()
        .declare_subscriber(keys.alive_all())
        .history(true)
        .callback(move |_| {
            let _ = ltx.send(());
        })
        .wait())?;
    let child_cfg = std::env::temp_dir().join(format!("unrep-{run_id}-pong.json5"));
    std::fs::write(&child_cfg, bus::child_config(&cfg).to_string())?;
    let mut child = Command::new(std::env::current_exe()?)
        .args(["bench-pong", "--run-id", &run_id, "--zenoh"])
        .arg(&child_cfg)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .context("starting bench-pong")?;
    let result = (|| {
        lrx.recv_timeout(Duration::from_secs(20))
            .context("bench-pong did not join")?;
        let publisher = z(session
            .declare_publisher(format!("unrep/{run_id}/bench/ping"))
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .priority(zenoh::qos::Priority::RealTime)
            .express(true)
            .wait())?;
        // The pong's subscription is declared before its token; give the
        // declaration a moment to settle, then ping until the first echo.
        let payload = state_payload();
        let first = Instant::now();
        loop {
            z(publisher.put(payload.clone()).wait())?;
            if rx.recv_timeout(Duration::from_millis(200)).is_ok() {
                break;
            }
            if first.elapsed() > Duration::from_secs(10) {
                bail!("no echo from bench-pong");
            }
        }
        let mut out = Vec::with_capacity(samples);
        for i in 0..warmup + samples {
            let t = Instant::now();
            z(publisher.put(payload.clone()).wait())?;
            rx.recv_timeout(Duration::from_secs(5))
                .context("a ping was lost")?;
            if i >= warmup {
                out.push(t.elapsed().as_secs_f64() * 1e6);
            }
        }
        let _ = publisher.put(Vec::<u8>::new()).wait();
        Ok(out)
    })();
    let _ = child.wait_timeout_or_kill(Duration::from_secs(2));
    let _ = std::fs::remove_file(&child_cfg);
    result
}

trait WaitOrKill {
    fn wait_timeout_or_kill(&mut self, d: Duration) -> std::io::Result<()>;
}
impl WaitOrKill for std::process::Child {
    fn wait_timeout_or_kill(&mut self, d: Duration) -> std::io::Result<()> {
        let end = Instant::now() + d;
        while Instant::now() < end {
            if self.try_wait()?.is_some() {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.kill()?;
        self.wait().map(|_| ())
    }
}

/// Node messages in a run log and how many of the expected are missing.
fn recorded(path: &std::path::Path, s: &ResolvedScenario) -> anyhow::Result<(u64, u64)> {
    let buf = std::fs::read(path)?;
    let summary = mcap::Summary::read(&buf)?.context("run.mcap is not finished")?;
    let stats = summary.stats.context("run.mcap has no statistics")?;
    let mut node_msgs = 0u64;
    for (id, ch) in &summary.channels {
        if unrep_recorder::Topic::ALL
            .iter()
            .any(|t| t.node().is_some() && t.name() == ch.topic)
        {
            node_msgs += stats.channel_message_counts.get(id).copied().unwrap_or(0);
        }
    }
    let expected = unrep_msgs::flow::outputs_upto(s, s.steps());
    Ok((stats.message_count, expected.saturating_sub(node_msgs)))
}

/// Runs the benchmark.
pub fn run(
    base: &ResolvedScenario,
    steps: u64,
    reps: usize,
    rtt_samples: usize,
    progress: bool,
    local: bus::Local,
) -> anyhow::Result<Report> {
    let mut s = base.clone();
    s.scenario.duration_s = steps as f64 * s.clock().dt_s();
    let mut runs = Vec::new();
    for rep in 0..reps {
        if progress {
            eprintln!(
                "unrep bench: repetition {}/{reps}: zenoh round trip",
                rep + 1
            );
        }
        let r = rtt(rtt_samples, rtt_samples / 5, local)?;
        if progress {
            eprintln!(
                "unrep bench: repetition {}/{reps}: lockstep run, {steps} steps, 5 processes",
                rep + 1
            );
        }
        let dir = tempfile::tempdir()?;
        let opts = crate::launcher::Options {
            local,
            ..Default::default()
        };
        let z = crate::launcher::run(&s, dir.path(), &opts)?;
        let (msgs, lost) = recorded(&dir.path().join("run.mcap"), &s)?;
        let wall = Instant::now();
        let inproc = crate::run_inproc(&s)?;
        let inproc_s = wall.elapsed().as_secs_f64();
        let lock_mean = z.lockstep_wall_s * 1e6 / z.record.steps as f64;
        let all = z.processes.iter().chain(z.launcher.iter());
        let cpu_s: f64 = all.clone().filter_map(|p| p.cpu_s).sum();
        let peak_rss_mb = all.filter_map(|p| p.peak_rss_mb).fold(0.0, f64::max);
        runs.push(Rep {
            zenoh_rtt_us_median: median(&r),
            zenoh_rtt_us_p99: quantile(&r, 0.99),
            lockstep_step_us_mean: lock_mean,
            lockstep_step_us_median: median(&z.step_wall_us),
            lockstep_step_us_p99: quantile(&z.step_wall_us, 0.99),
            inproc_node_steps_per_s: 4.0 * inproc.steps as f64 / inproc_s,
            recorder_msgs_per_s: msgs as f64 / z.lockstep_wall_s,
            recorder_lost: lost,
            json_encode_decode_us: json_cost_us(20_000),
            cpu_us_per_step: cpu_s * 1e6 / z.record.steps as f64,
            peak_rss_mb,
        });
    }
    Ok(Report::from_reps(
        runs,
        steps,
        rtt_samples,
        state_payload().len(),
        deliveries_per_step(&s),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        assert_eq!(median(&v), 50.0);
        assert_eq!(quantile(&v, 0.99), 99.0);
        assert_eq!(quantile(&v, 1.0), 100.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert!(median(&[]).is_nan());
    }

    /// The data flow of docs/protocol.md: plant -> disturbance and sensor,
    /// disturbance -> plant, sensor -> controller, controller -> plant: 5
    /// deliveries to readers per step, and each of the 4 outputs to both
    /// observers; a sensor at every other step and a controller at every
    /// fourth halve and quarter theirs.
    #[test]
    fn deliveries_follow_the_data_flow_and_the_periods() {
        let mut s = unrep_sim::load_scenario(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../config/scenarios/unrep-calm.toml"),
            None,
            None,
        )
        .unwrap();
        assert_eq!(deliveries_per_step(&s), (5.0, 8.0));
        s.scenario.periods.sensor = 2;
        s.scenario.periods.controller = 4;
        // plant 2 readers + disturbance 1 + sensor 1/2 + controller 1/4.
        assert_eq!(deliveries_per_step(&s), (3.75, 2.0 * 2.75));
    }

    #[test]
    fn report_takes_medians_over_repetitions() {
        let rep = |rtt: f64, step: f64, lost: u64| Rep {
            zenoh_rtt_us_median: rtt,
            zenoh_rtt_us_p99: rtt * 2.0,
            lockstep_step_us_mean: step,
            lockstep_step_us_median: step,
            lockstep_step_us_p99: step * 3.0,
            inproc_node_steps_per_s: 1e6,
            recorder_msgs_per_s: 1e4,
            recorder_lost: lost,
            json_encode_decode_us: 1.0,
            cpu_us_per_step: step * 2.0,
            peak_rss_mb: 40.0 + lost as f64,
        };
        let r = Report::from_reps(
            vec![
                rep(100.0, 150.0, 0),
                rep(120.0, 300.0, 1),
                rep(80.0, 200.0, 0),
            ],
            10,
            5,
            9,
            (5.0, 8.0),
        );
        assert_eq!(r.cpu_us_per_step, 400.0);
        assert_eq!(r.peak_rss_mb, 41.0);
        assert_eq!(r.zenoh_rtt_us_median, 100.0);
        assert_eq!(r.lockstep_step_us_mean, 200.0);
        assert_eq!(r.ratio, 2.0);
        assert_eq!(r.recorder_lost, 1);
        assert_eq!(
            r.spread["zenoh_rtt_us_median"],
            Spread {
                min: 80.0,
                median: 100.0,
                max: 120.0
            }
        );
        let v = serde_json::to_value(&r).unwrap();
        for k in [
            "zenoh_rtt_us_median",
            "zenoh_rtt_us_p99",
            "lockstep_step_us_mean",
            "lockstep_step_us_median",
            "lockstep_step_us_p99",
            "ratio",
            "inproc_node_steps_per_s",
            "recorder_msgs_per_s",
            "recorder_lost",
            "machine",
        ] {
            assert!(v.get(k).is_some(), "{k}");
        }
        assert!(v["machine"]["cores"].as_u64().unwrap() >= 1);
    }
}
