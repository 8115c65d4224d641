//! Simulated time: an integer step index and integer nanoseconds.
//!
//! Time is never an `f64` key. `t_ns = step * dt_ns` exactly; the float seconds
//! shown to users are derived (`t_s()`), with round-off below 1 ns for runs
//! shorter than 100 days.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A point of simulated time on the base-step grid.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    Default,
    JsonSchema,
)]
pub struct SimTime {
    /// Base-step index k (0 at the start of the run).
    pub step: u64,
    /// Simulated time since the start of the run [ns]; equals `step * dt_ns`.
    pub t_ns: i64,
}

impl SimTime {
    /// Simulated time in seconds (derived; for display and physics only).
    pub fn t_s(&self) -> f64 {
        self.t_ns as f64 * 1e-9
    }
}

/// The base step of a run: every node period is an integer multiple of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    /// Base step [ns].
    pub dt_ns: i64,
}

impl Clock {
    /// A clock ticking at `rate_hz` (must divide 1e9 exactly, e.g. 1, 10, 20, 50, 100 Hz).
    pub fn from_rate_hz(rate_hz: u32) -> Option<Clock> {
        if rate_hz == 0 || !1_000_000_000u32.is_multiple_of(rate_hz) {
            return None;
        }
        Some(Clock {
            dt_ns: 1_000_000_000 / rate_hz as i64,
        })
    }
    /// Base step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_ns as f64 * 1e-9
    }
    /// The time of step `k`.
    pub fn at(&self, step: u64) -> SimTime {
        SimTime {
            step,
            t_ns: step as i64 * self.dt_ns,
        }
    }
    /// Number of base steps in `duration_s` seconds (rounded to the nearest step).
    pub fn steps_in(&self, duration_s: f64) -> u64 {
        (duration_s * 1e9 / self.dt_ns as f64).round() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_exact_multiples() {
        let c = Clock::from_rate_hz(20).unwrap();
        assert_eq!(c.dt_ns, 50_000_000);
        for k in 1..20_000u64 {
            assert_eq!(c.at(k).t_ns - c.at(k - 1).t_ns, c.dt_ns);
        }
        assert_eq!(c.steps_in(900.0), 18_000);
    }

    #[test]
    fn rates_that_do_not_divide_a_second_are_refused() {
        assert!(Clock::from_rate_hz(3).is_none());
        assert!(Clock::from_rate_hz(0).is_none());
        assert!(Clock::from_rate_hz(7).is_none());
    }
}
