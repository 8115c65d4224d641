//! How every process of a run joins it: the launcher's start, then every
//! member alive. Outputs that arrive before are kept.

use anyhow::bail;
use std::time::{Duration, Instant};
use unrep_bus::{Conn, Event, Members, COORDINATOR as LAUNCHER};
use unrep_msgs::control::{Start, Stop};
use unrep_msgs::MSGS_VERSION;

/// How long a node waits for the launcher's start.
pub const JOIN_TIMEOUT: Duration = Duration::from_secs(60);

/// Waits for `ctl/start`; outputs that arrive early are kept in `early`.
pub fn wait_start(
    conn: &Conn,
    members: &mut Members,
    early: &mut Vec<(String, Vec<u8>)>,
) -> anyhow::Result<Option<Start>> {
    let deadline = Instant::now() + JOIN_TIMEOUT;
    loop {
        match conn.next(deadline) {
            None => bail!(
                "no start from the launcher of run `{}` within {} s",
                conn.keys.run_id(),
                JOIN_TIMEOUT.as_secs()
            ),
            Some(Event::Start(b)) => match serde_json::from_slice::<Start>(&b) {
                // Another member's restart.
                Ok(s) if s.restart_of.as_ref().is_some_and(|n| *n != conn.name) => {}
                Ok(s) if s.msgs_version == MSGS_VERSION => return Ok(Some(s)),
                Ok(s) => bail!(
                    "the launcher speaks message version {}, this node {MSGS_VERSION}",
                    s.msgs_version
                ),
                Err(e) => tracing::warn!("ignored a malformed start message: {e}"),
            },
            Some(Event::Stop(b)) if serde_json::from_slice::<Stop>(&b).is_ok() => return Ok(None),
            Some(Event::Out { node, bytes }) => early.push((node, bytes)),
            Some(Event::Alive { key, up }) => {
                members.apply(&conn.keys, &key, up);
            }
            Some(_) => {}
        }
    }
}

/// Waits until every member (and the launcher) is alive.
pub fn wait_members(
    conn: &Conn,
    members: &mut Members,
    start: &Start,
    early: &mut Vec<(String, Vec<u8>)>,
) -> anyhow::Result<()> {
    let mut need = start.members.clone();
    need.push(LAUNCHER.to_string());
    let deadline = Instant::now() + Duration::from_secs(20);
    while !members.has_all(&need) {
        match conn.next(deadline) {
            None => {
                let missing: Vec<_> = need
                    .iter()
                    .filter(|n| !members.up.contains_key(*n))
                    .collect();
                bail!("members {missing:?} not visible within 20 s");
            }
            Some(Event::Alive { key, up }) => {
                members.apply(&conn.keys, &key, up);
            }
            Some(Event::Out { node, bytes }) => early.push((node, bytes)),
            Some(_) => {}
        }
    }
    Ok(())
}
