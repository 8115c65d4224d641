//! A compute node's step logic, without its transport: which upstream
//! outputs it holds (validated against the clock), whether step k can be
//! computed (its inputs in, its grant in a paced run), the output of step
//! k, its snapshots and where it resumes. The node host
//! ([`crate::node_host`]) moves its events; its tests feed it scripted
//! outputs.

use crate::store::{log_reject, Store};
use anyhow::bail;
use serde::Serialize;
use std::time::Duration;
use unrep_msgs::control::{NodeSnapshot, Resume, SNAP_CHECKPOINT, SNAP_END, SNAP_STOPPED};
use unrep_msgs::flow::{current_step, period_of, ship_of_node, upstream_in, Msg};
use unrep_msgs::{Clock, NodeError, ResolvedScenario};
use unrep_sim::ships::ShipNode;

/// A compute node's step logic: which inputs it holds, whether step k can
/// be computed, and the output of step k. No transport, no clock.
pub struct NodeCore<N: ShipNode> {
    pub name: String,
    node: N,
    /// Its input as it last made it from its upstreams' messages.
    input: N::Input,
    ups: Vec<&'static str>,
    /// The upstreams' periods, in `ups` order.
    periods: Vec<u64>,
    clock: Clock,
    last: u64,
    my_period: u64,
    store: Store,
    /// What the upstreams' messages are at step 0, in `ups` order.
    initial: Vec<Msg>,
    /// The upstreams' messages current at the step being computed.
    msgs: Vec<Msg>,
    /// The next step to compute.
    pub k: u64,
    /// Real-time runs: the last step granted (None: none yet).
    granted: Option<u64>,
    paced: bool,
    /// Steps between checkpoints, and the next checkpoint's step.
    every: u64,
    next_checkpoint: u64,
}

impl<N: ShipNode> NodeCore<N>
where
    N::Output: Serialize,
    N::Input: Default,
{
    /// Node `name` (`node`) of a run of `s`, reading what
    /// [`unrep_msgs::flow::upstream_in`] says, each upstream's message at
    /// step 0 its ship's initial one; `paced`: real-time, compute only
    /// granted steps.
    pub fn new(name: &str, s: &ResolvedScenario, node: N, paced: bool) -> Self {
        let ups = upstream_in(s, name);
        let initial = ups
            .iter()
            .map(|u| {
                let i = ship_of_node(s, u).expect("a ship's node");
                let o = unrep_sim::ships::member_initial(s, i);
                Msg::of(u, &o).expect("a compute node")
            })
            .collect();
        NodeCore {
            name: name.to_string(),
            node,
            input: N::Input::default(),
            periods: ups.iter().map(|u| period_of(s, u)).collect(),
            ups,
            clock: s.clock(),
            last: s.steps(),
            my_period: period_of(s, name),
            store: Store::default(),
            initial,
            msgs: vec![],
            k: 0,
            granted: None,
            paced,
            every: s.checkpoint_steps(),
            next_checkpoint: s.checkpoint_steps(),
        }
    }

    /// Continues a run at `r.step`: the node's state restored from its
    /// snapshot, its upstreams' outputs current at `r.step - 1` held as if
    /// they had just arrived (docs/protocol.md, "Resuming").
    /// At step 0 without a snapshot (a node restarted before its first
    /// checkpoint) the node starts afresh.
    pub fn resume(&mut self, r: &Resume) -> anyhow::Result<()> {
        match r.snapshots.get(&self.name) {
            Some(state) => self.node.restore(state)?,
            None if r.step == 0 => {}
            None => bail!(
                "resuming at step {}: no snapshot of `{}`",
                r.step,
                self.name
            ),
        }
        self.k = r.step.div_ceil(self.my_period) * self.my_period;
        self.next_checkpoint = (r.step / self.every + 1) * self.every;
        for (n, json) in &r.held {
            self.accept(n, json.as_bytes());
        }
        Ok(())
    }

    /// The node's state before step `step` (every step before it computed).
    pub fn snapshot(&self, step: u64, reason: &str) -> NodeSnapshot {
        NodeSnapshot {
            node: self.name.clone(),
            step,
            t_s: self.clock.at(step).t_s(),
            reason: reason.to_string(),
            state: self.node.save(),
        }
    }

    /// The checkpoint due before step k, once: labelled with the latest
    /// checkpoint step at or before k (a node of period p that skips over
    /// it holds the same state there as at k).
    pub fn due_snapshot(&mut self) -> Option<NodeSnapshot> {
        if self.done() || self.k < self.next_checkpoint {
            return None;
        }
        let c = self.k / self.every * self.every;
        self.next_checkpoint = c + self.every;
        Some(self.snapshot(c, SNAP_CHECKPOINT))
    }

    /// The snapshot after the last step computed: at the end of the run
    /// (labelled with the step after the last) or when it was stopped.
    pub fn final_snapshot(&self) -> NodeSnapshot {
        if self.done() {
            self.snapshot(self.last + 1, SNAP_END)
        } else {
            self.snapshot(self.k, SNAP_STOPPED)
        }
    }

    fn period(&self, node: &str) -> u64 {
        self.ups
            .iter()
            .position(|n| *n == node)
            .map_or(1, |i| self.periods[i])
    }

    /// Every step of the run is computed.
    pub fn done(&self) -> bool {
        self.k > self.last
    }

    /// Takes an output of `node` (ignored unless it is an upstream of this one).
    pub fn accept(&mut self, node: &str, bytes: &[u8]) {
        if !self.ups.contains(&node) {
            return;
        }
        let p = self.period(node);
        if let Err(why) = self.store.insert(node, bytes, &self.clock, p, self.last) {
            log_reject(&self.name, node, why, self.store.rejected);
        }
    }

    /// Real-time runs: steps up to `until` may be computed.
    pub fn grant(&mut self, until: u64) {
        self.granted = Some(self.granted.map_or(until, |g| g.max(until)));
    }

    fn granted(&self) -> bool {
        !self.paced || self.granted.is_some_and(|g| g >= self.k)
    }

    /// The upstream outputs step k still lacks, as (node, step): those
    /// current at step k-1 (none at step 0, which reads the initial messages).
    pub fn missing(&self) -> Vec<(&'static str, u64)> {
        if self.k == 0 {
            return vec![];
        }
        self.ups
            .iter()
            .map(|u| (*u, current_step(self.k - 1, self.period(u))))
            .filter(|(u, st)| self.store.get(u, *st).is_none())
            .collect()
    }

    /// Step k can be computed now.
    pub fn ready(&self) -> bool {
        !self.done() && self.granted() && self.missing().is_empty()
    }

    /// Why step k cannot be computed, after waiting `waited`.
    pub fn why_waiting(&self, waited: Duration) -> String {
        if !self.granted() {
            return format!(
                "node `{}` waited {} s for the grant of step {}",
                self.name,
                waited.as_secs_f64(),
                self.k
            );
        }
        let missing: Vec<_> = self.missing().into_iter().map(|(u, _)| u).collect();
        format!(
            "node `{}` waited {} s at t = {:.2} s (step {}) for {missing:?}",
            self.name,
            waited.as_secs_f64(),
            self.clock.at(self.k).t_s(),
            self.k
        )
    }

    /// Computes step k from the outputs current at step k-1 (the initial
    /// messages at step 0): its step and serialized output. Call only when
    /// [`Self::ready`].
    pub fn step(&mut self) -> Result<(u64, Vec<u8>), NodeError> {
        let k = self.k;
        self.msgs.clone_from(&self.initial);
        if k > 0 {
            for (i, u) in self.ups.iter().enumerate() {
                let st = current_step(k - 1, self.periods[i]);
                self.msgs[i] = *self.store.get(u, st).expect("ready: every input is held");
            }
        }
        self.node.input(&self.msgs, &mut self.input);
        let out = self.node.step(self.clock.at(k), &self.input)?;
        if k > 0 {
            for (i, u) in self.ups.iter().enumerate() {
                self.store.prune(u, current_step(k - 1, self.periods[i]));
            }
        }
        self.k += self.my_period;
        Ok((k, serde_json::to_vec(&out).expect("node outputs serialise")))
    }

    /// Simulated time of step k [s].
    pub fn t_s(&self) -> f64 {
        self.clock.at(self.k).t_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::bytes;
    use unrep_msgs::StepOutputs;
    use unrep_sim::runner;
    use unrep_sim::ships::*;

    fn scenario(periods: bool) -> ResolvedScenario {
        let mut s = crate::testing::scenario("unrep-noise", 10.0);
        if periods {
            s.scenario.periods.sensor = 2;
            s.scenario.periods.controller = 4;
        }
        s
    }

    /// The controller fed the sensor's outputs of an in-process run gives
    /// that run's controller outputs, bit for bit, at every step it runs.
    fn replays_the_in_process_controller(periods: bool) {
        let s = scenario(periods);
        let mut r = runner::InProcess::new(&s).unwrap();
        // The receiving ship's outputs (the supply ship is on its track).
        let reference: Vec<StepOutputs> = (0..=s.steps()).map(|_| r.step().unwrap()[1]).collect();
        let node = ShipController::new(&s, 1).unwrap();
        let mut core = NodeCore::new("controller", &s, node, false);
        let ps = period_of(&s, "sensor");
        let mut computed = 0;
        for (k, out) in reference.iter().enumerate() {
            let k = k as u64;
            if k == core.k {
                assert!(
                    core.ready(),
                    "step {k}: {}",
                    core.why_waiting(Duration::ZERO)
                );
                let (step, b) = core.step().unwrap();
                assert_eq!(step, k);
                assert_eq!(b, bytes("controller", out), "step {k}");
                computed += 1;
            }
            // The sensor's output of step k, when it runs then, arrives after the step.
            if k.is_multiple_of(ps) {
                core.accept("sensor", &bytes("sensor", out));
            }
            // Outputs of other nodes are not the controller's business.
            core.accept("plant", &bytes("plant", out));
        }
        assert!(core.done());
        assert_eq!(computed, s.steps() / period_of(&s, "controller") + 1);
    }

    #[test]
    fn a_node_core_reproduces_the_in_process_run() {
        replays_the_in_process_controller(false);
    }

    #[test]
    fn a_node_core_holds_outputs_of_slower_upstreams() {
        replays_the_in_process_controller(true);
    }

    /// Node `name` run alone on an in-process run's outputs: its
    /// checkpoints, then a fresh node resumed from the middle one, whose
    /// outputs from there on are the uninterrupted node's, bit for bit.
    fn resumes_mid_run<N: BuiltIn>(name: &str)
    where
        N::Output: Serialize,
        N::Input: Default,
    {
        let make = |s: &ResolvedScenario| N::new(s, 1).unwrap();
        let mut s = scenario(true);
        s.scenario.checkpoint.every_s = 0.55; // 11 steps: not a multiple of the periods
        let mut r = runner::InProcess::new(&s).unwrap();
        let reference: Vec<StepOutputs> = (0..=s.steps()).map(|_| r.step().unwrap()[1]).collect();
        let feed = |core: &mut NodeCore<N>, k: usize| {
            for u in unrep_msgs::NODE_NAMES {
                if (k as u64).is_multiple_of(period_of(&s, u)) {
                    core.accept(u, &bytes(u, &reference[k]));
                }
            }
        };
        let mut a = NodeCore::new(name, &s, make(&s), false);
        let mut snaps = vec![];
        for k in 0..reference.len() {
            snaps.extend(a.due_snapshot());
            if k as u64 == a.k {
                a.step().unwrap();
            }
            feed(&mut a, k);
        }
        let steps: Vec<u64> = snaps.iter().map(|n| n.step).collect();
        let every_11: Vec<u64> = (1..=s.steps() / 11).map(|i| 11 * i).collect();
        assert_eq!(steps, every_11, "{name}");
        assert_eq!(a.final_snapshot().step, s.steps() + 1);
        assert_eq!(a.final_snapshot().reason, SNAP_END);
        let snap = &snaps[snaps.len() / 2];
        let c = snap.step;
        let resume = Resume {
            parent: "test".into(),
            step: c,
            // Through JSON text, as it travels.
            snapshots: [(
                name.to_string(),
                serde_json::from_str(&serde_json::to_string(&snap.state).unwrap()).unwrap(),
            )]
            .into(),
            held: unrep_msgs::NODE_NAMES
                .iter()
                .map(|n| {
                    let k = current_step(c - 1, period_of(&s, n)) as usize;
                    let b = bytes(n, &reference[k]);
                    (n.to_string(), String::from_utf8(b).unwrap())
                })
                .collect(),
            catch_up_to: 0,
        };
        let mut b = NodeCore::new(name, &s, make(&s), false);
        b.resume(&resume).unwrap();
        assert!(b.k >= c && b.k < c + period_of(&s, name), "{name}: {}", b.k);
        let mut compared = 0;
        for (k, want) in reference.iter().enumerate().skip(c as usize) {
            if k as u64 == b.k {
                assert!(b.ready(), "{name} {k}: {}", b.why_waiting(Duration::ZERO));
                let (step, out) = b.step().unwrap();
                assert_eq!(step, k as u64);
                assert_eq!(
                    String::from_utf8_lossy(&out),
                    String::from_utf8_lossy(&bytes(name, want)),
                    "{name} step {k}"
                );
                compared += 1;
            }
            feed(&mut b, k);
        }
        assert!(b.done());
        assert!(compared >= 5, "{name}: {compared}");
        // A snapshot of another node is refused, naming the node.
        let mut other = resume.clone();
        other.snapshots = [(name.to_string(), serde_json::json!({"nonsense": true}))].into();
        let mut c2 = NodeCore::new(name, &s, make(&s), false);
        let e = c2.resume(&other).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }

    #[test]
    fn every_node_core_resumes_from_its_checkpoint_bit_for_bit() {
        resumes_mid_run::<ShipPlant>("plant");
        resumes_mid_run::<ShipDisturbance>("disturbance");
        resumes_mid_run::<ShipSensor>("sensor");
        resumes_mid_run::<ShipController>("controller");
    }

    #[test]
    fn a_node_core_waits_for_its_inputs_and_its_grant() {
        let s = scenario(false);
        let mut r = runner::InProcess::new(&s).unwrap();
        let o0 = r.step().unwrap()[1];
        let node = ShipSensor::new(&s, 1).unwrap();
        let mut core = NodeCore::new("sensor", &s, node, true);
        assert!(!core.ready(), "a paced node waits for its grant");
        assert!(core
            .why_waiting(Duration::from_secs(3))
            .contains("grant of step 0"));
        core.grant(1);
        assert!(core.ready());
        core.step().unwrap();
        assert_eq!(core.missing(), vec![("plant", 0)]);
        let why = core.why_waiting(Duration::from_secs(3));
        assert!(why.contains("step 1") && why.contains("plant"), "{why}");
        // Malformed and off-clock outputs are refused.
        core.accept("plant", b"{not json");
        let mut off = o0.plant;
        off.time.t_ns += 1;
        core.accept("plant", &serde_json::to_vec(&off).unwrap());
        assert!(!core.ready());
        core.accept("plant", &bytes("plant", &o0));
        assert!(core.ready());
        core.step().unwrap();
        assert!(!core.ready(), "step 2 is not granted");
        core.grant(5);
        assert_eq!(core.missing(), vec![("plant", 1)]);
    }
}
