//! Who is alive, from liveliness tokens, and what this host can tell of a
//! process (its tokens carry pid and host name).

use crate::{host_name, Keys};
use std::collections::BTreeMap;

/// Who is alive, from liveliness events: node -> (pid, host).
#[derive(Debug, Default, Clone)]
pub struct Members {
    pub up: BTreeMap<String, (u32, String)>,
    /// Every process seen, gone or not.
    pub known: BTreeMap<String, (u32, String)>,
}

impl Members {
    /// Applies a liveliness event; returns the node it concerns.
    pub fn apply(&mut self, keys: &Keys, key: &str, up: bool) -> Option<String> {
        let (node, pid, host) = keys.parse_alive(key)?;
        if up {
            self.up(&node, pid, &host);
        } else {
            self.down(&node, pid);
        }
        Some(node)
    }
    /// `node`'s process `pid` on `host` declared its token.
    pub fn up(&mut self, node: &str, pid: u32, host: &str) {
        self.known.insert(node.to_string(), (pid, host.to_string()));
        self.up.insert(node.to_string(), (pid, host.to_string()));
    }
    /// `node`'s process `pid` lost its token (a token of an older process
    /// of the same name going away changes nothing).
    pub fn down(&mut self, node: &str, pid: u32) {
        if self.up.get(node).map(|(p, _)| *p) == Some(pid) {
            self.up.remove(node);
        }
    }
    /// The state of `node`'s process as seen from here.
    pub fn state(&self, node: &str) -> ProcState {
        match self.known.get(node) {
            Some((pid, host)) => proc_state(*pid, host),
            None => ProcState::Remote,
        }
    }
    pub fn has_all(&self, names: &[String]) -> bool {
        names.iter().all(|n| self.up.contains_key(n))
    }
}

/// What is known of a process from this machine: the run's tokens carry
/// its pid and host name, so a process on this host can be looked at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcState {
    /// On another host: only the network can tell.
    Remote,
    /// On this host, and gone (or a zombie).
    Gone,
    /// On this host, stopped (SIGSTOP, a debugger): hung, not partitioned.
    Stopped,
    Running,
}

/// The state of process `pid` on `host`, from /proc when `host` is this one.
pub fn proc_state(pid: u32, host: &str) -> ProcState {
    if host != host_name() {
        return ProcState::Remote;
    }
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return if cfg!(target_os = "linux") {
            ProcState::Gone
        } else {
            ProcState::Remote
        };
    };
    // "pid (comm) S ...": the state follows the last ')'.
    match stat
        .rsplit(')')
        .next()
        .and_then(|r| r.trim().chars().next())
    {
        Some('Z') | Some('X') => ProcState::Gone,
        Some('T') | Some('t') => ProcState::Stopped,
        _ => ProcState::Running,
    }
}

/// What a process on this host has used so far: CPU time (user + system)
/// [s] and peak resident memory (VmHWM) [MB], from /proc; None if it is
/// gone or not on Linux. /proc counts CPU in USER_HZ ticks, 100 per second
/// on every Linux ABI.
pub fn proc_usage(pid: u32) -> Option<(f64, f64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after "(comm)": state is the 3rd field, utime the 14th, stime the 15th.
    let rest: Vec<&str> = stat.rsplit(')').next()?.split_whitespace().collect();
    let ticks = rest.get(11)?.parse::<f64>().ok()? + rest.get(12)?.parse::<f64>().ok()?;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let hwm_kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse::<f64>()
        .ok()?;
    Some((ticks / 100.0, hwm_kb / 1024.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_uses_cpu_and_memory() {
        // Burn some CPU, hold 64 MB touched: both show.
        let v = vec![1u8; 64 << 20];
        let mut x = 0u64;
        for i in 0..50_000_000u64 {
            x = x
                .wrapping_mul(31)
                .wrapping_add(i ^ u64::from(v[(i as usize) % v.len()]));
        }
        std::hint::black_box(x);
        let (cpu_s, rss_mb) = proc_usage(std::process::id()).unwrap();
        assert!(cpu_s > 0.0, "{cpu_s}");
        assert!(rss_mb > 64.0, "{rss_mb}");
        assert!(proc_usage(u32::MAX).is_none());
    }

    #[test]
    fn a_token_going_away_counts_only_for_the_process_that_holds_the_name() {
        let k = Keys::new("r1");
        let mut m = Members::default();
        assert_eq!(
            m.apply(&k, "unrep/r1/alive/plant/10/h", true).as_deref(),
            Some("plant")
        );
        // A restarted plant (pid 11) joins before the old token is gone.
        m.apply(&k, "unrep/r1/alive/plant/11/h", true);
        m.apply(&k, "unrep/r1/alive/plant/10/h", false);
        assert_eq!(m.up["plant"], (11, "h".to_string()));
        m.apply(&k, "unrep/r1/alive/plant/11/h", false);
        assert!(!m.has_all(&["plant".to_string()]));
        assert_eq!(m.known["plant"].0, 11);
        assert_eq!(m.apply(&k, "unrep/r2/alive/plant/1/h", true), None);
        assert_eq!(m.state("sensor"), ProcState::Remote);
    }
}
