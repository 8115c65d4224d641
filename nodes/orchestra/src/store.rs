//! What a process of a run has received: node outputs validated against the
//! run's clock and periods ([`Store`]), and which have arrived at all
//! ([`Seen`], what the recorder asks for again).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use unrep_msgs::flow::{current_step, Msg};
use unrep_msgs::{Clock, StepOutputs};

/// Why an output was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// Not JSON of the node's message type.
    Malformed,
    /// Its time stamp is not a step the node runs at (or past the end, or off the clock).
    BadTime,
    /// A second, different message for a step already held.
    Duplicate,
    /// The same message again (a re-request crossed the original): not counted.
    Again,
}

/// Node outputs by producer and step, validated against the run's clock and periods.
#[derive(Debug, Default)]
pub struct Store {
    by_node: HashMap<String, BTreeMap<u64, Msg>>,
    pub rejected: u64,
}

impl Store {
    /// Decodes and keeps an output; reports why it was refused.
    pub fn insert(
        &mut self,
        node: &str,
        bytes: &[u8],
        clock: &Clock,
        period: u64,
        last_step: u64,
    ) -> Result<Msg, Reject> {
        let r = (|| {
            let msg = match Msg::decode(node, bytes) {
                Some(Ok(m)) => m,
                _ => return Err(Reject::Malformed),
            };
            let t = msg.time();
            if t.step > last_step
                || !t.step.is_multiple_of(period)
                || clock.at(t.step).t_ns != t.t_ns
            {
                return Err(Reject::BadTime);
            }
            // Looked up before it is made: a String per output was a
            // tenth of this function on every process's per-step path.
            if !self.by_node.contains_key(node) {
                self.by_node.insert(node.to_string(), BTreeMap::new());
            }
            let m = self.by_node.get_mut(node).expect("made above");
            if let Some(held) = m.get(&t.step) {
                return Err(if *held == msg {
                    Reject::Again
                } else {
                    Reject::Duplicate
                });
            }
            m.insert(t.step, msg);
            Ok(msg)
        })();
        if matches!(r, Err(e) if e != Reject::Again) {
            self.rejected += 1;
        }
        r
    }
    pub fn get(&self, node: &str, step: u64) -> Option<&Msg> {
        self.by_node.get(node)?.get(&step)
    }
    /// The latest step held for `node`.
    pub fn latest(&self, node: &str) -> Option<u64> {
        self.by_node.get(node)?.keys().next_back().copied()
    }
    /// Forgets `node`'s outputs before `step`.
    pub fn prune(&mut self, node: &str, step: u64) {
        // In place: `split_off` builds a new tree on every call, and this
        // runs for every output in every process.
        if let Some(m) = self.by_node.get_mut(node) {
            while let Some(e) = m.first_entry() {
                if *e.key() >= step {
                    break;
                }
                e.remove();
            }
        }
    }
    /// Fills `out` with the outputs of `nodes` current at step `k` (their
    /// periods in `periods`); `None` if one is missing.
    pub fn assemble(
        &self,
        out: &mut StepOutputs,
        k: u64,
        nodes: &[&str],
        period: impl Fn(&str) -> u64,
    ) -> Option<()> {
        for n in nodes {
            let s = current_step(k, period(n));
            self.get(n, s)?.place(out);
        }
        Some(())
    }
}

/// Log lines for refused samples: the first few in full, then every 1000th.
pub fn log_reject(who: &str, node: &str, why: Reject, count: u64) {
    if why == Reject::Again {
        return;
    }
    if count <= 5 || count.is_multiple_of(1000) {
        tracing::warn!(
            who,
            from = node,
            ignored = count,
            "ignored a sample on out/{node}: {why:?}"
        );
    }
}

/// Which outputs of each node have arrived: a watermark below which all
/// have, and the ones above it. What the recorder asks for again.
#[derive(Debug, Default)]
pub struct Seen {
    by_node: HashMap<String, (u64, BTreeSet<u64>)>,
}

impl Seen {
    /// Notes `step` of `node` (period `period`); false if it was seen already.
    pub fn see(&mut self, node: &str, step: u64, period: u64) -> bool {
        if !self.by_node.contains_key(node) {
            self.by_node.insert(node.to_string(), Default::default());
        }
        let (next, ahead) = self.by_node.get_mut(node).expect("made above");
        if step < *next {
            return false;
        }
        // In order (nearly always) nothing is held above the watermark.
        if step == *next && ahead.is_empty() {
            *next += period;
            return true;
        }
        if !ahead.insert(step) {
            return false;
        }
        while ahead.remove(next) {
            *next += period;
        }
        true
    }
    /// A run resumed at `step` (a step of `node`): nothing before it is expected.
    pub fn start_at(&mut self, node: &str, step: u64) {
        self.by_node.entry(node.to_string()).or_default().0 = step;
    }
    /// The first step of `node` not yet seen: every one before it has been.
    pub fn next(&self, node: &str) -> u64 {
        self.by_node.get(node).map_or(0, |(n, _)| *n)
    }
    /// The latest step of `node` that has arrived.
    pub fn latest(&self, node: &str) -> Option<u64> {
        let (next, ahead) = self.by_node.get(node)?;
        ahead.last().copied().or_else(|| next.checked_sub(1))
    }
    /// Up to `max` steps of `node` at or before `upto` that have not arrived.
    pub fn missing(&self, node: &str, upto: u64, period: u64, max: usize) -> Vec<u64> {
        let (next, ahead) = self
            .by_node
            .get(node)
            .map(|(n, a)| (*n, Some(a)))
            .unwrap_or((0, None));
        (next..=upto)
            .step_by(period as usize)
            .filter(|s| ahead.is_none_or(|a| !a.contains(s)))
            .take(max)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seen_finds_the_gaps_and_writes_each_output_once() {
        let mut s = Seen::default();
        // Period 2: steps 0, 2, 4, ... ; 4 and 8 lost on the way.
        for k in [0, 2, 6, 10] {
            assert!(s.see("sensor", k, 2));
        }
        assert!(!s.see("sensor", 6, 2), "a second copy is not new");
        assert_eq!(s.latest("sensor"), Some(10));
        assert_eq!(s.missing("sensor", 10, 2, 64), vec![4, 8]);
        assert_eq!(s.missing("sensor", 14, 2, 1), vec![4]);
        assert!(s.see("sensor", 4, 2));
        assert!(s.see("sensor", 8, 2));
        assert_eq!(s.missing("sensor", 10, 2, 64), Vec::<u64>::new());
        assert!(!s.see("sensor", 0, 2), "below the watermark");
        assert_eq!(
            s.missing("plant", 2, 1, 64),
            vec![0, 1, 2],
            "nothing seen yet"
        );
        assert_eq!(s.latest("plant"), None);
    }

    #[test]
    fn the_same_output_twice_is_not_a_refusal() {
        let s = unrep_msgs::config::load_scenario(
            &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../config/scenarios/unrep-calm.toml"),
            None,
            None,
        )
        .unwrap();
        let clock = s.clock();
        let mut m = unrep_msgs::initial_messages(&s).sensor;
        m.time = clock.at(3);
        let bytes = serde_json::to_vec(&m).unwrap();
        let mut store = Store::default();
        assert!(store.insert("sensor", &bytes, &clock, 1, 100).is_ok());
        assert_eq!(
            store.insert("sensor", &bytes, &clock, 1, 100),
            Err(Reject::Again)
        );
        assert_eq!(store.rejected, 0);
        m.sep_lat_ft += 1.0;
        let other = serde_json::to_vec(&m).unwrap();
        assert_eq!(
            store.insert("sensor", &other, &clock, 1, 100),
            Err(Reject::Duplicate)
        );
        assert_eq!(store.rejected, 1);
    }
}
