//! The in-process step's wall time, as docs/performance.md measures it
//! against an older build: the fastest of N runs of a scenario through
//! [`unrep_sim::run_inproc`] (setup, every step, the observer and the
//! state hash), per step [us]. One run of unrep-full is some 30 ms, too
//! short for one sample to tell a few percent (`unrep bench` takes one
//! per repetition); the fastest of 40 is steady to about 0.5 %.
//!
//! ```sh
//! cargo run --release -p unrep-sim --example inproc_step -- config/scenarios/unrep-full.toml 40
//! ```
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(runs)) = (
        args.get(1),
        args.get(2).and_then(|n| n.parse::<usize>().ok()),
    ) else {
        eprintln!("usage: inproc_step SCENARIO.toml RUNS");
        std::process::exit(2);
    };
    let s = match unrep_msgs::config::load_scenario(std::path::Path::new(path), None, None) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let steps = (s.steps() + 1) as f64;
    let mut best = f64::MAX;
    for _ in 0..runs {
        let t = Instant::now();
        let r = unrep_sim::run_inproc(&s).expect("the run");
        std::hint::black_box(&r);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("{:.4}", best * 1e6 / steps);
}
