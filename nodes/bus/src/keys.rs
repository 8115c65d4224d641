//! The key space of a run: every key under `unrep/<run-id>/` (the table in
//! the crate's documentation).

use anyhow::bail;

/// Checks a run id: letters, digits, `-` and `_` only (it becomes a key chunk).
pub fn check_run_id(id: &str) -> anyhow::Result<()> {
    if id.is_empty()
        || !id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        bail!("run id `{id}`: use letters, digits, `-` and `_` only");
    }
    Ok(())
}

/// The keys of one run.
#[derive(Debug, Clone)]
pub struct Keys {
    run: String,
}

impl Keys {
    pub fn new(run_id: &str) -> Keys {
        Keys {
            run: run_id.to_string(),
        }
    }
    pub fn run_id(&self) -> &str {
        &self.run
    }
    pub fn out(&self, node: &str) -> String {
        format!("unrep/{}/out/{node}", self.run)
    }
    /// The liveliness key of this process: its pid and host, and an
    /// instance id that tells two processes apart when pid and host are
    /// the same (a restarted container: pid 1, the same hostname).
    pub fn alive(&self, node: &str, pid: u32, host: &str) -> String {
        self.alive_as(node, pid, host, false)
    }
    /// The liveliness key of a process that also publishes its outputs in
    /// batches on `batch/<node>` (`batches`): its instance id ends in
    /// [`BATCHES`], and observers follow those instead of `out/<node>`.
    pub fn alive_as(&self, node: &str, pid: u32, host: &str, batches: bool) -> String {
        let mark = if batches { BATCHES } else { "" };
        format!(
            "unrep/{}/alive/{node}/{pid}/{host}/{}{mark}",
            self.run,
            instance()
        )
    }
    /// A node's outputs in batches, for the observers (launcher, recorder).
    pub fn batch(&self, node: &str) -> String {
        format!("unrep/{}/batch/{node}", self.run)
    }
    pub fn batch_all(&self) -> String {
        format!("unrep/{}/batch/*", self.run)
    }
    pub fn alive_all(&self) -> String {
        format!("unrep/{}/alive/**", self.run)
    }
    pub fn start(&self) -> String {
        format!("unrep/{}/ctl/start", self.run)
    }
    pub fn grant(&self) -> String {
        format!("unrep/{}/ctl/grant", self.run)
    }
    pub fn stop(&self) -> String {
        format!("unrep/{}/ctl/stop", self.run)
    }
    /// The run is over and its log finished: lingering nodes may leave.
    pub fn finished(&self) -> String {
        format!("unrep/{}/ctl/finished", self.run)
    }
    pub fn hist(&self, node: &str) -> String {
        format!("unrep/{}/hist/{node}", self.run)
    }
    pub fn snap(&self, node: &str) -> String {
        format!("unrep/{}/snap/{node}", self.run)
    }
    pub fn snap_all(&self) -> String {
        format!("unrep/{}/snap/*", self.run)
    }
    pub fn hb(&self, node: &str) -> String {
        format!("unrep/{}/hb/{node}", self.run)
    }
    pub fn hb_all(&self) -> String {
        format!("unrep/{}/hb/*", self.run)
    }
    pub fn failed(&self, node: &str) -> String {
        format!("unrep/{}/ctl/failed/{node}", self.run)
    }
    pub fn failed_all(&self) -> String {
        format!("unrep/{}/ctl/failed/*", self.run)
    }
    /// The orders in force of NMEA bridge `bridge` (`unrep_nmea::Held`),
    /// for its ship's device helm.
    pub fn nmea_held(&self, bridge: &str) -> String {
        format!("unrep/{}/nmea/held/{bridge}", self.run)
    }
    /// NMEA bridge `bridge`'s traffic, in batches, for the recorder (`*`:
    /// every bridge's).
    pub fn nmea_log(&self, bridge: &str) -> String {
        format!("unrep/{}/nmea/log/{bridge}", self.run)
    }
    /// The last chunk after `prefix/` of `key`, e.g. the node of `out/<node>`.
    pub fn suffix<'k>(&self, key: &'k str, what: &str) -> Option<&'k str> {
        key.strip_prefix(&format!("unrep/{}/{what}/", self.run))
    }
    /// (node, pid, host) of a liveliness key.
    pub fn parse_alive(&self, key: &str) -> Option<(String, u32, String)> {
        let rest = self.suffix(key, "alive")?;
        let mut it = rest.splitn(4, '/');
        let node = it.next()?.to_string();
        let pid = it.next()?.parse().ok()?;
        let host = it.next()?.to_string();
        Some((node, pid, host))
    }
    /// The instance id of a liveliness key (empty for a key without one).
    pub fn parse_instance<'k>(&self, key: &'k str) -> &'k str {
        self.suffix(key, "alive")
            .and_then(|r| r.splitn(4, '/').nth(3))
            .unwrap_or("")
    }
}

/// The end of the instance id of a process that publishes its outputs in
/// batches (`batch/<node>`) besides `out/<node>`.
pub const BATCHES: &str = ".b";

/// Whether the process of a liveliness key's `instance` publishes batches.
pub fn batches(instance: &str) -> bool {
    instance.ends_with(BATCHES)
}

/// This process's instance id: random at its start (hex), the same for
/// every key it makes.
pub fn instance() -> &'static str {
    static ID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        let mut b = [0u8; 8];
        if std::fs::File::open("/dev/urandom")
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut b))
            .is_err()
        {
            let t = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(0);
            b = (t ^ (u64::from(std::process::id()) << 32)).to_le_bytes();
        }
        b.iter().map(|x| format!("{x:02x}")).collect()
    })
}

/// This machine's host name as a key chunk.
pub fn host_name() -> String {
    let h = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "localhost".into());
    let h: String = h
        .trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if h.is_empty() {
        "localhost".into()
    } else {
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_says_whether_its_process_publishes_batches() {
        let k = Keys::new("r1");
        let plain = k.alive("plant", 7, "h");
        let batching = k.alive_as("plant", 7, "h", true);
        assert_eq!(
            k.parse_alive(&batching),
            Some(("plant".into(), 7, "h".into()))
        );
        assert!(!batches(k.parse_instance(&plain)));
        assert!(batches(k.parse_instance(&batching)));
        assert_eq!(k.parse_instance(&batching), format!("{}.b", instance()));
        // The Python controller's token has no instance at all.
        assert!(!batches(k.parse_instance("unrep/r1/alive/controller/9/h")));
    }

    #[test]
    fn keys_are_scoped_by_run() {
        let k = Keys::new("r1");
        assert_eq!(k.out("plant"), "unrep/r1/out/plant");
        assert_eq!(k.suffix("unrep/r1/out/plant", "out"), Some("plant"));
        assert_eq!(k.suffix("unrep/r2/out/plant", "out"), None);
        assert_eq!(
            k.parse_alive("unrep/r1/alive/sensor/42/host-a"),
            Some(("sensor".into(), 42, "host-a".into()))
        );
        assert!(check_run_id("a/b").is_err());
        assert!(check_run_id("run-1_x").is_ok());
    }
}
