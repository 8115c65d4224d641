//! Zenoh session configs: the embedded default (peer mode on loopback, no
//! router), files with per-node templates and `@file:` secrets, and the
//! configs of the processes a launcher spawns.

use crate::z;
use anyhow::{anyhow, Context};
use serde_json::Value;
use std::path::Path;

/// zenoh's runtime threads for a lockstep peer, unless `ZENOH_RUNTIME` is
/// already set: every runtime handed over to one application worker. On the
/// 2-core reference machine this cut the wall time of a 900 s run by 20 %
/// (docs/performance.md). Peers only: with a router in the path (client mode)
/// the handed-over runtimes stalled runs (samples never delivered), so
/// clients and routers keep zenoh's defaults. Must run before the first zenoh
/// call of the process, which spawned children inherit.
pub const LOCKSTEP_RUNTIME: &str =
    "(rx: (handover: app), acc: (handover: app), net: (handover: app), tx: (handover: app), app: (worker_threads: 1, max_blocking_threads: 1))";

pub fn default_runtime(cfg: &Value) {
    let peer = cfg.get("mode").and_then(|m| m.as_str()).unwrap_or("peer") == "peer";
    if peer && std::env::var_os("ZENOH_RUNTIME").is_none() {
        // Single-threaded at this point: main() calls this first.
        std::env::set_var("ZENOH_RUNTIME", LOCKSTEP_RUNTIME);
    }
}

/// The embedded default for the launcher: peer mode on loopback, multicast
/// scouting off, listening on `port`. No router to install.
pub fn embedded_config(port: u16) -> Value {
    embedded_config_on(port, Local::Tcp)
}

/// How the processes of an embedded run on one host reach each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Local {
    /// TCP on loopback (the default).
    #[default]
    Tcp,
    /// Unix domain stream sockets in the temporary directory (measured in
    /// docs/performance.md; not faster here, so not the default).
    Unixsock,
}

/// The unix socket of process `who` of the embedded run numbered `id`.
fn unixsock(id: u16, who: &str) -> String {
    let dir = std::env::temp_dir();
    format!("unixsock-stream/{}/unrep-{id}-{who}.sock", dir.display())
}

/// [`embedded_config`] over `local`; with unix sockets, `port` only names the run's sockets.
pub fn embedded_config_on(port: u16, local: Local) -> Value {
    let listen = match local {
        Local::Tcp => format!("tcp/127.0.0.1:{port}"),
        Local::Unixsock => {
            let ep = unixsock(port, "launcher");
            let _ = std::fs::remove_file(ep.trim_start_matches("unixsock-stream/"));
            ep
        }
    };
    serde_json::json!({
        "mode": "peer",
        "scouting": { "multicast": { "enabled": false } },
        "listen": { "endpoints": [listen] },
        "connect": { "endpoints": [] },
    })
}

/// A free TCP port on loopback (bound and released; the launcher listens on it right after).
pub fn free_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}

/// Reads a zenoh JSON5 configuration file for process `node`. `{node}` in
/// the path or the text becomes the node's name, and a string value
/// `"@file:PATH"` the trimmed contents of PATH (a secret kept out of the
/// config, e.g. a password written by `unrep certs`).
pub fn read_config(path: &Path, node: &str) -> anyhow::Result<Value> {
    let path = config_for(path, node);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading zenoh config {}", path.display()))?
        .replace("{node}", node);
    let mut v: Value =
        json5::from_str(&text).map_err(|e| anyhow!("{}: invalid JSON5: {e}", path.display()))?;
    resolve_files(&mut v).with_context(|| format!("{}", path.display()))?;
    // zenoh itself must accept it, so errors surface here, not in a child.
    z(zenoh::Config::from_json5(&v.to_string())).with_context(|| format!("{}", path.display()))?;
    Ok(v)
}

fn resolve_files(v: &mut Value) -> anyhow::Result<()> {
    match v {
        Value::String(s) => {
            if let Some(f) = s.strip_prefix("@file:") {
                *s = std::fs::read_to_string(f)
                    .with_context(|| format!("reading {f} (named by \"@file:{f}\")"))?
                    .trim()
                    .to_string();
            }
        }
        Value::Array(a) => a.iter_mut().try_for_each(resolve_files)?,
        Value::Object(o) => o.values_mut().try_for_each(resolve_files)?,
        _ => {}
    }
    Ok(())
}

/// A config path for `node`: `{node}` in it replaced by the node's name, so
/// one template names a config per node (config/zenoh/secure/{node}.json5).
pub fn config_for(path: &Path, node: &str) -> std::path::PathBuf {
    path.to_string_lossy().replace("{node}", node).into()
}

/// True when a config is a per-node template (`{node}` in its path or text):
/// every process of the run reads it for itself.
pub fn is_template(path: &Path) -> bool {
    path.to_string_lossy().contains("{node}")
        || std::fs::read_to_string(path).is_ok_and(|t| t.contains("{node}"))
}

/// Replaces the config's connect endpoints (each checked by zenoh).
pub fn set_connect(cfg: &mut Value, endpoints: &[String]) -> anyhow::Result<()> {
    set_endpoints(cfg, "connect", endpoints)
}

/// Replaces the config's listen endpoints (each checked by zenoh).
pub fn set_listen(cfg: &mut Value, endpoints: &[String]) -> anyhow::Result<()> {
    set_endpoints(cfg, "listen", endpoints)
}

fn set_endpoints(cfg: &mut Value, section: &str, endpoints: &[String]) -> anyhow::Result<()> {
    let o = cfg
        .as_object_mut()
        .ok_or_else(|| anyhow!("zenoh config is not an object"))?;
    o.entry(section)
        .or_insert_with(|| serde_json::json!({}))
        .as_object_mut()
        .ok_or_else(|| anyhow!("zenoh config: {section} is not an object"))?
        .insert("endpoints".into(), serde_json::json!(endpoints));
    z(zenoh::Config::from_json5(&cfg.to_string())).with_context(|| format!("--{section}"))?;
    Ok(())
}

fn endpoints(v: &Value, section: &str) -> Vec<String> {
    v.get(section)
        .and_then(|s| s.get("endpoints"))
        .and_then(|e| e.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// The config of a process the launcher spawns: a client keeps the launcher's
/// config (it talks through the same router); a peer listens on a random port
/// of the address the launcher listens on (so nodes on other hosts can reach
/// it too; loopback when the launcher listens on none) and connects to the
/// launcher's listen endpoints (an unspecified address taken as loopback) and
/// to whatever the launcher connects to.
pub fn child_config(launcher: &Value) -> Value {
    let mode = launcher
        .get("mode")
        .and_then(|m| m.as_str())
        .unwrap_or("peer");
    if mode == "client" {
        return launcher.clone();
    }
    let mut connect: Vec<String> = endpoints(launcher, "listen")
        .into_iter()
        .map(|e| {
            e.replace("0.0.0.0", "127.0.0.1")
                .replace("[::]", "127.0.0.1")
        })
        .collect();
    connect.extend(endpoints(launcher, "connect"));
    // A launcher on a unix socket: each child on its own (`{node}` is
    // replaced when the child reads its config).
    let listen = endpoints(launcher, "listen")
        .iter()
        .find(|e| e.starts_with("unixsock-stream/"))
        .map_or("tcp/127.0.0.1:0".to_string(), |e| {
            e.replace("-launcher.sock", "-{node}.sock")
        });
    let mut c = launcher.clone();
    let o = c.as_object_mut().expect("config is an object");
    o.insert("mode".into(), "peer".into());
    o.insert(
        "listen".into(),
        serde_json::json!({ "endpoints": [listen] }),
    );
    o.insert(
        "connect".into(),
        serde_json::json!({ "endpoints": connect, "timeout_ms": 10000, "exit_on_failure": true }),
    );
    c
}

/// Opens a zenoh session from a config value.
pub fn open(cfg: &Value) -> anyhow::Result<zenoh::Session> {
    use zenoh::Wait;
    let c = z(zenoh::Config::from_json5(&cfg.to_string()))?;
    z(zenoh::open(c).wait()).context("opening the zenoh session")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connect_and_listen_overrides_replace_the_endpoints() {
        let mut c = embedded_config(7600);
        set_connect(&mut c, &["tcp/10.0.0.1:7447".to_string()]).unwrap();
        set_listen(&mut c, &["tcp/10.0.0.2:0".to_string()]).unwrap();
        assert_eq!(endpoints(&c, "connect"), vec!["tcp/10.0.0.1:7447"]);
        assert_eq!(endpoints(&c, "listen"), vec!["tcp/10.0.0.2:0"]);
        let e = set_connect(&mut c, &["nonsense".to_string()]).unwrap_err();
        assert!(format!("{e:#}").contains("--connect"), "{e:#}");
    }

    #[test]
    fn per_node_templates_are_read_for_each_node() {
        let dir = tempfile::tempdir().unwrap();
        let secret = dir.path().join("plant.password");
        std::fs::write(&secret, "s3cret\n").unwrap();
        let f = dir.path().join("client.json5");
        let pw = format!("@file:{}", dir.path().join("{node}.password").display());
        std::fs::write(
            &f,
            format!(r#"{{ mode: "client", transport: {{ auth: {{ usrpwd: {{ user: "{{node}}", password: "{pw}" }} }} }} }}"#),
        )
        .unwrap();
        assert!(is_template(&f));
        let v = read_config(&f, "plant").unwrap();
        assert_eq!(v["transport"]["auth"]["usrpwd"]["user"], "plant");
        assert_eq!(v["transport"]["auth"]["usrpwd"]["password"], "s3cret");
        let e = read_config(&f, "sensor").unwrap_err();
        assert!(format!("{e:#}").contains("sensor.password"), "{e:#}");
    }

    #[test]
    fn children_of_a_peer_connect_to_its_listen_endpoints() {
        let c = child_config(&embedded_config(7600));
        assert_eq!(
            endpoints(&c, "connect"),
            vec!["tcp/127.0.0.1:7600".to_string()]
        );
        assert_eq!(endpoints(&c, "listen"), vec!["tcp/127.0.0.1:0".to_string()]);
        let client =
            serde_json::json!({"mode": "client", "connect": {"endpoints": ["tcp/127.0.0.1:9"]}});
        assert_eq!(child_config(&client), client);
    }
}
