//! How a run ends: success, a signal or a failure publishes the stop; the
//! recorder is given time to finish its log (and, killed meanwhile, is
//! restarted to finish it), then every child is reaped.

use super::*;

/// The longest a successful run's stop waits for a recorder that is still
/// writing.
const STOPPING_MAX: Duration = Duration::from_secs(60);

impl Machine {
    /// The stop, once published.
    pub fn stop_message(&self) -> Option<&Stop> {
        self.stop_msg.as_ref().map(|(s, _)| s)
    }

    /// Every step is complete (or the hulls touched): the run succeeded.
    pub(super) fn finish(&mut self, now: Instant, act: &mut Vec<Action>) {
        let (reason, last_step) = match self.completion.ended() {
            Some((what, step)) => (what, Some(step)),
            None => ("run complete".into(), None),
        };
        self.stop(now, true, reason, last_step, act);
    }

    /// A signal: stop at the step boundary reached; every member stops, the
    /// recorder finishes its log, and the run's results are those of the
    /// steps complete. Nothing after the last complete step is expected.
    pub(super) fn interrupt(&mut self, now: Instant, signal: String, act: &mut Vec<Action>) {
        let step = self.completion.next.saturating_sub(1);
        let t_s = self.completion.done_t_s();
        let reason = format!("interrupted ({signal}) at t = {t_s:.2} s (step {step})");
        act.push(Action::Notice {
            warn: false,
            text: reason.clone(),
        });
        self.interrupted = Some(Interrupted {
            reason: "interrupted",
            signal,
            t_s,
            step,
        });
        self.stop(now, false, reason, Some(step), act);
    }

    /// The run failed with `message`.
    pub(super) fn fail(&mut self, now: Instant, message: String, act: &mut Vec<Action>) {
        self.failure = Some(message.clone());
        self.stop(now, false, message, None, act);
    }

    fn stop(
        &mut self,
        now: Instant,
        ok: bool,
        reason: String,
        last_step: Option<u64>,
        act: &mut Vec<Action>,
    ) {
        let stop = Stop {
            ok,
            reason,
            last_step,
        };
        self.stop_msg = Some((stop.clone(), now));
        act.push(Action::Stop(stop));
        // The recorder finishes its file on stop; give it time, then end
        // everyone. A recorder being restarted has its new process to start
        // and its predecessor's log to read first.
        let wait = match (ok, self.restarting.contains_key(RECORDER)) {
            (true, true) => self.plan.join_timeout.max(Duration::from_secs(10)),
            (true, false) => Duration::from_secs(10),
            (false, _) => Duration::from_millis(1500),
        };
        self.state = State::Stopping {
            ok,
            until: now + wait,
        };
        // A recorder started by hand (on another host) is done when its
        // token goes; one not there is not waited for.
        if !self.recorder_is_child() && !self.members.up.contains_key(RECORDER) {
            self.reap(act);
        }
    }

    fn recorder_is_child(&self) -> bool {
        self.plan.children.iter().any(|c| c == RECORDER)
    }

    pub(super) fn stopping(&mut self, now: Instant, input: Input, act: &mut Vec<Action>) {
        let State::Stopping { ok, until } = self.state else {
            return;
        };
        let recorder_done = match input {
            Input::Signal(sig) => {
                // A second signal while stopping: kill every child at once.
                act.push(Action::Notice {
                    warn: true,
                    text: format!("{sig} again: killing every process now"),
                });
                act.push(Action::Reap {
                    within: Duration::ZERO,
                });
                self.state = State::Failed;
                return;
            }
            Input::ChildExit { node, status, .. } if node == RECORDER => {
                // Killed before it finished a successful run's log: a new
                // process finishes it from the nodes' history (they linger
                // until `ctl/finished`).
                let again = ok && status != "exit status: 0" && self.restartable(&node, &status);
                if again {
                    self.restart(now, node, status, act);
                    self.state = State::Stopping {
                        ok,
                        until: until.max(now + self.plan.join_timeout),
                    };
                }
                !again
            }
            Input::ChildExit { node, status, .. }
                if ok && status != "exit status: 0" && self.restartable(&node, &status) =>
            {
                // A node killed after the last step, while the recorder
                // still finishes the log (a recorder restarted near the
                // end asks the nodes' history): a new process computes its
                // steps again from its snapshot and answers those asks.
                self.restart(now, node, status, act);
                self.state = State::Stopping {
                    ok,
                    until: until.max(now + self.plan.join_timeout),
                };
                false
            }
            Input::Heartbeat { node, step, .. } if node == RECORDER => {
                self.recorder_writes(now, step);
                false
            }
            Input::MemberDown { node, pid } if node == RECORDER => {
                self.members.down(&node, pid);
                !self.recorder_is_child()
            }
            Input::MemberUp {
                node,
                pid,
                host,
                instance,
            } if self.restarting.contains_key(&node) => {
                // Its start carries the stop it missed (`Start::stopped`).
                self.note_up(&node, pid, &host, instance);
                self.restarted(now, &node, act);
                false
            }
            _ => false,
        };
        let State::Stopping { until, .. } = self.state else {
            return;
        };
        if recorder_done || now >= until {
            self.reap(act);
        }
    }

    /// The recorder's heartbeat while stopping: writing still (a recorder
    /// restarted near the end catching up), it is given 5 s more, up to a
    /// minute after the stop.
    fn recorder_writes(&mut self, now: Instant, step: u64) {
        let State::Stopping { ok, until } = self.state else {
            return;
        };
        if self.snapshots.recorded(step) {
            let cap = self.stop_msg.as_ref().map_or(now, |(_, at)| *at) + STOPPING_MAX;
            self.state = State::Stopping {
                ok,
                until: until.max(now + Duration::from_secs(5)).min(cap).max(until),
            };
        }
    }

    fn reap(&mut self, act: &mut Vec<Action>) {
        let State::Stopping { ok, .. } = self.state else {
            return;
        };
        act.push(Action::Reap {
            within: if ok {
                Duration::from_secs(5)
            } else {
                Duration::from_millis(200)
            },
        });
        self.state = if ok { State::Finished } else { State::Failed };
    }
}
