//! The processes a launcher (or a replay) starts: one tokio task per child
//! waits for its exit and reports it as an event; reaping waits for every
//! child up to a deadline, then kills the rest. A child never outlives the
//! value that started it (`kill_on_drop`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;
use tokio::sync::{mpsc, oneshot};

/// How a child ended, as reported to the event loop.
#[derive(Debug, Clone)]
pub struct Exit {
    pub node: String,
    /// The exit status, as the shell would put it (`exit status: 1`, `signal: 9 (SIGKILL)`).
    pub status: String,
    /// The last lines of its log.
    pub log_tail: String,
}

struct Handle {
    kill: Option<oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

/// The children of one run.
#[derive(Default)]
pub struct Children {
    procs: BTreeMap<String, Handle>,
}

/// The log file of a child: `NAME.log`, `NAME.restart-N.log` for its Nth restart.
pub fn log_name(node: &str, attempt: u32) -> String {
    if attempt == 0 {
        format!("{node}.log")
    } else {
        format!("{node}.restart-{attempt}.log")
    }
}

/// The last lines of a child's log, for error messages.
pub fn log_tail(logs: &Path, file: &str) -> String {
    let text = std::fs::read_to_string(logs.join(file)).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(3)..].join(" | ")
}

/// `unrep node NAME --run-id R --zenoh CFG [more]` with stderr into logs/NAME.log.
pub struct Spawn<'a> {
    pub exe: &'a Path,
    pub node: &'a str,
    pub run_id: &'a str,
    pub zenoh: &'a Path,
    pub logs: &'a Path,
    pub extra: Vec<std::ffi::OsString>,
    /// 0 for the first process of the node, N for its Nth restart.
    pub attempt: u32,
}

impl Children {
    /// Starts a child in its own process group (a terminal's Ctrl-C reaches
    /// the launcher, which stops the run in order); its exit is sent on
    /// `exits` through `wrap`.
    pub fn spawn<E: Send + 'static>(
        &mut self,
        sp: Spawn<'_>,
        exits: mpsc::UnboundedSender<E>,
        wrap: fn(Exit) -> E,
    ) -> std::io::Result<()> {
        let file = log_name(sp.node, sp.attempt);
        let log = std::fs::File::create(sp.logs.join(&file))?;
        let mut cmd = tokio::process::Command::new(sp.exe);
        cmd.args(["node", sp.node, "--run-id", sp.run_id, "--zenoh"])
            .arg(sp.zenoh)
            .args(&sp.extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .kill_on_drop(true);
        #[cfg(unix)]
        cmd.process_group(0);
        let mut child = cmd.spawn()?;
        let (kill, killed) = oneshot::channel::<()>();
        let (node, logs): (String, PathBuf) = (sp.node.to_string(), sp.logs.to_path_buf());
        let task = tokio::spawn(async move {
            let status = tokio::select! {
                st = child.wait() => st,
                _ = killed => {
                    let _ = child.start_kill();
                    child.wait().await
                }
            };
            let status = status.map_or_else(|e| format!("unknown: {e}"), |s| s.to_string());
            let log_tail = log_tail(&logs, &file);
            let _ = exits.send(wrap(Exit {
                node,
                status,
                log_tail,
            }));
        });
        self.procs.insert(
            sp.node.to_string(),
            Handle {
                kill: Some(kill),
                task,
            },
        );
        Ok(())
    }

    /// Waits for every child up to `within`, then kills the rest.
    pub async fn reap(&mut self, within: Duration) {
        let deadline = tokio::time::Instant::now() + within;
        for h in self.procs.values_mut() {
            if tokio::time::timeout_at(deadline, &mut h.task)
                .await
                .is_err()
            {
                if let Some(k) = h.kill.take() {
                    let _ = k.send(());
                }
                let _ = (&mut h.task).await;
            }
        }
        self.procs.clear();
    }
}
