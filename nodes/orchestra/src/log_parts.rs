//! The parts of a log whose recorder was restarted. The first recorder of
//! a run writes `X.mcap`; a recorder that takes its place (restarted by the
//! launcher, or by a container's restart policy) finds the parts there
//! ([`parts`]), writes the next one (`X.1.mcap`, `X.2.mcap`, ...) from the
//! first step they lack ([`next_part`]), and merges them all into `X.mcap`
//! when it finishes ([`merge`]); the launcher merges whatever a failed run
//! leaves (docs/protocol.md, "Restarts").

use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use unrep_msgs::flow::{node_names, period_of};
use unrep_recorder::{McapLog, Topic};

/// `base` (`X.mcap`) with `tag` before its extension: `X.tag.mcap`.
fn sibling(base: &Path, tag: &str) -> PathBuf {
    let name = file_name(base);
    base.with_file_name(match name.strip_suffix(".mcap") {
        Some(stem) => format!("{stem}.{tag}.mcap"),
        None => format!("{name}.{tag}"),
    })
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

/// Part `k` of the log at `base` (0: `base` itself).
pub fn part_path(base: &Path, k: u32) -> PathBuf {
    match k {
        0 => base.to_path_buf(),
        k => sibling(base, &k.to_string()),
    }
}

/// The number of the part of `base` that `path` is (None: not one).
fn number_of(base: &Path, path: &Path) -> Option<u32> {
    let (name, this) = (file_name(base), file_name(path));
    let (stem, ext) = match name.strip_suffix(".mcap") {
        Some(stem) => (stem, ".mcap"),
        None => (name.as_str(), ""),
    };
    let k: u32 = this
        .strip_prefix(stem)?
        .strip_prefix('.')?
        .strip_suffix(ext)?
        .parse()
        .ok()?;
    (k > 0).then_some(k)
}

/// `base` and the parts after it that exist (`X.1.mcap`, `X.2.mcap`, ...),
/// in order.
pub fn parts(base: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let dir = match base.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut numbered = vec![];
    if dir.is_dir() {
        let listing =
            std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))?;
        for e in listing {
            numbered.extend(number_of(base, &e?.path()));
        }
    }
    numbered.sort_unstable();
    let mut v = vec![base.to_path_buf()];
    v.extend(numbered.into_iter().map(|k| part_path(base, k)));
    Ok(v)
}

/// A fresh recorder's log at `base`: parts left beside it by another run
/// (one that failed before it merged them) would be merged into this one,
/// so they go. Returns the ones removed.
pub fn remove_stale(base: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let stale = parts(base)?.split_off(1);
    for p in &stale {
        std::fs::remove_file(p).with_context(|| format!("removing {}", p.display()))?;
    }
    Ok(stale)
}

/// Where a restarted recorder writes: the part after the last of `base`'s,
/// continuing the latest part that can be read, from the first step it
/// (with the parts before it) lacks.
#[derive(Debug, Clone, PartialEq)]
pub struct NextPart {
    pub path: PathBuf,
    /// The part it continues, and the first step it records (0 when no
    /// part can be read; None when there is none: it writes the log itself).
    pub continues: Option<(PathBuf, u64)>,
}

/// The part a recorder that takes over the log at `base` writes.
pub fn next_part(base: &Path) -> anyhow::Result<NextPart> {
    let parts = parts(base)?;
    let existing: Vec<&PathBuf> = parts.iter().filter(|p| p.exists()).collect();
    let path = match existing.last() {
        None => base.to_path_buf(),
        Some(last) => part_path(base, number_of(base, last).unwrap_or(0) + 1),
    };
    // A predecessor killed before anything of its part could be read: the
    // one before it; none readable: from step 0 (the merge then leaves
    // out the parts before this one).
    for p in existing.iter().rev() {
        match first_unrecorded(p) {
            Ok(k) => {
                let continues = Some(((*p).clone(), k));
                return Ok(NextPart { path, continues });
            }
            Err(e) => tracing::warn!("{}: {e:#}", p.display()),
        }
    }
    let continues = existing.last().map(|p| ((*p).clone(), 0));
    Ok(NextPart { path, continues })
}

/// The first step whose output of some node the log at `path` (with its
/// chain) lacks: where a restarted recorder's part begins.
pub fn first_unrecorded(path: &Path) -> anyhow::Result<u64> {
    let log = crate::replay::read_log(path)?;
    let s = &log.scenario;
    Ok(node_names(s)
        .iter()
        .map(|n| {
            let p = period_of(s, n);
            let mut k = 0;
            while k <= s.steps() && log.outputs.contains_key(&(n.to_string(), k)) {
                k += p;
            }
            k
        })
        .min()
        .unwrap_or(0))
}

/// A log part's `unrep.run` metadata record.
fn run_metadata(buf: &[u8]) -> anyhow::Result<BTreeMap<String, String>> {
    for r in mcap::read::LinearReader::new(buf)? {
        if let mcap::records::Record::Metadata(m) = r? {
            if m.name == "unrep.run" {
                return Ok(m.metadata);
            }
        }
    }
    anyhow::bail!("a part of the log has no unrep.run metadata")
}

/// The parts of a log whose recorder was restarted (`X.mcap`,
/// `X.1.mcap`, ...) merged into `X.mcap` (`base`): each part's messages before
/// the step the next part begins at (its `parent_step`), every snapshot
/// once. A part that begins at step 0 (its predecessor died before anything
/// of it could be read) makes the parts before it unneeded. Returns the
/// number of parts merged (1: nothing to do).
pub fn merge(base: &Path) -> anyhow::Result<usize> {
    let parts = parts(base)?;
    if parts.len() == 1 {
        return Ok(1);
    }
    // From the last part back to the first one needed: (buf, metadata, first step).
    let mut used = vec![];
    for (i, p) in parts.iter().enumerate().rev() {
        let buf = crate::replay::read_mcap(p)?;
        let m = run_metadata(&buf)?;
        let first = if i == 0 {
            0
        } else {
            let step = m.get("parent_step").and_then(|x| x.parse::<u64>().ok());
            step.context("a restarted recorder's part without parent_step")?
        };
        used.push((buf, m, first));
        if i > 0 && first == 0 {
            break;
        }
    }
    used.reverse();
    let mut ends: Vec<u64> = used[1..].iter().map(|u| u.2).collect();
    ends.push(u64::MAX);
    let mut metadata = used[0].1.clone();
    if used.len() < parts.len() {
        // Its parent was a part left out.
        metadata.remove("parent_log");
        metadata.remove("parent_step");
    }
    // Every channel any part has.
    let mut topics = std::collections::BTreeSet::new();
    for (buf, _, _) in &used {
        for m in mcap::MessageStream::new(buf)? {
            topics.extend(Topic::parse(&m?.channel.topic));
        }
    }
    let topics: Vec<Topic> = topics.into_iter().collect();
    let tmp = sibling(base, "merged");
    let mut log = McapLog::create(&tmp, metadata, &topics)?;
    let mut snaps = std::collections::BTreeSet::new();
    for ((buf, _, _), end) in used.iter().zip(&ends) {
        for m in mcap::MessageStream::new(buf)? {
            let m = m?;
            let Some(t) = Topic::parse(&m.channel.topic) else {
                continue;
            };
            let step = u64::from(m.sequence);
            let keep = match t {
                Topic::Snapshot(n) => snaps.insert((n, step)),
                _ => step < *end,
            };
            if keep {
                log.write(t, step, m.log_time as i64, &m.data)?;
            }
        }
    }
    log.finish()?;
    std::fs::rename(&tmp, &parts[0])?;
    for p in &parts[1..] {
        std::fs::remove_file(p)?;
    }
    Ok(parts.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topics(path: &Path) -> BTreeMap<String, usize> {
        let buf = std::fs::read(path).unwrap();
        let mut n = BTreeMap::new();
        for m in mcap::MessageStream::new(&buf).unwrap() {
            *n.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
        }
        n
    }

    /// A part with `first` step and plant states at `steps` (its parent
    /// named when `first` is given).
    fn part(path: &Path, first: Option<u64>, steps: std::ops::Range<u64>) {
        let mut meta = BTreeMap::from([("run_id".to_string(), "t".to_string())]);
        if let Some(k) = first {
            meta.insert("parent_log".into(), "prev.mcap".into());
            meta.insert("parent_step".into(), k.to_string());
        }
        let mut log = McapLog::create(path, meta, &[Topic::Node("plant")]).unwrap();
        for k in steps {
            let t_ns = k as i64 * 50_000_000;
            log.write(Topic::Node("plant"), k, t_ns, b"{}").unwrap();
        }
        log.finish().unwrap();
    }

    fn metadata_of(path: &Path) -> BTreeMap<String, String> {
        let buf = std::fs::read(path).unwrap();
        for r in mcap::read::LinearReader::new(&buf).unwrap() {
            if let mcap::records::Record::Metadata(m) = r.unwrap() {
                return m.metadata;
            }
        }
        panic!("no metadata");
    }

    #[test]
    fn parts_of_a_restarted_recorders_log_merge_into_one() {
        // run.mcap to step 9 (and a partial step 10), run.1.mcap from 10.
        let dir = tempfile::tempdir().unwrap();
        part(&dir.path().join("run.mcap"), None, 0..11);
        part(&dir.path().join("run.1.mcap"), Some(10), 10..20);
        assert_eq!(merge(&dir.path().join("run.mcap")).unwrap(), 2);
        let log = dir.path().join("run.mcap");
        assert_eq!(topics(&log)["/plant/state"], 20, "step 10 once");
        assert!(!dir.path().join("run.1.mcap").exists());
        assert!(!metadata_of(&log).contains_key("parent_step"));
        assert_eq!(
            merge(&dir.path().join("run.mcap")).unwrap(),
            1,
            "nothing left to merge"
        );
        // The first recorder killed before anything of its log could be read,
        // the second before it created its file: the third recorded from 0.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("run.mcap"), b"\x89MCAP0\r\n").unwrap();
        part(&dir.path().join("run.1.mcap"), Some(0), 0..5);
        part(&dir.path().join("run.3.mcap"), Some(0), 0..30);
        assert_eq!(merge(&dir.path().join("run.mcap")).unwrap(), 3);
        let log = dir.path().join("run.mcap");
        assert_eq!(topics(&log)["/plant/state"], 30);
        assert!(!metadata_of(&log).contains_key("parent_log"));
    }

    #[test]
    fn parts_are_named_after_their_base_and_stale_ones_go() {
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path().join("compose.mcap");
        assert_eq!(part_path(&base, 0), base);
        assert_eq!(part_path(&base, 2), dir.path().join("compose.2.mcap"));
        assert_eq!(
            part_path(Path::new("log"), 1),
            PathBuf::from("log.1"),
            "a base without .mcap"
        );
        for f in [
            "compose.mcap",
            "compose.10.mcap",
            "compose.2.mcap",
            "compose.merged.mcap",
            "compose.0.mcap",
            "compose.x.mcap",
            "other.1.mcap",
            "compose.1.mcap.bak",
        ] {
            std::fs::write(dir.path().join(f), b"").unwrap();
        }
        let names: Vec<String> = parts(&base).unwrap().iter().map(|p| file_name(p)).collect();
        assert_eq!(names, ["compose.mcap", "compose.2.mcap", "compose.10.mcap"]);
        let gone = remove_stale(&base).unwrap();
        assert_eq!(gone.len(), 2);
        assert_eq!(parts(&base).unwrap(), [base.clone()]);
        assert!(dir.path().join("other.1.mcap").exists());
        // Parts of a log in the working directory.
        assert_eq!(parts(Path::new("nothing-here.mcap")).unwrap().len(), 1);
    }

    #[test]
    fn a_recorder_that_takes_over_continues_the_latest_readable_part() {
        use crate::recorder_host::Recording;
        use unrep_msgs::control::Start;
        use unrep_msgs::{StepOutputs, NODE_NAMES};
        let s = crate::testing::scenario("unrep-calm", 2.0);
        let members = NODE_NAMES.iter().map(|n| n.to_string()).collect();
        let start = Start::new("t1", &s, members, 1000, None);
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path().join("x.mcap");
        // Nothing there: the log itself, from step 0.
        let next = next_part(&base).unwrap();
        assert_eq!(
            next,
            NextPart {
                path: base.clone(),
                continues: None
            }
        );
        // The first recorder logged steps 0 to 12 of 40 (every node), then
        // its successor began one part and died before it was readable.
        let mut rec = Recording::create(&start, &base, None).unwrap();
        let mut r = unrep_sim::InProcess::new(&s).unwrap();
        let steps: Vec<StepOutputs> = (0..=12).map(|_| r.step().unwrap()[1]).collect();
        for (k, out) in steps.iter().enumerate() {
            for n in NODE_NAMES {
                if (k as u64).is_multiple_of(unrep_msgs::flow::period_of(&s, n)) {
                    rec.record(n, &crate::testing::bytes(n, out)).unwrap();
                }
            }
        }
        rec.finish().unwrap();
        std::fs::write(part_path(&base, 1), b"\x89MCAP0\r\n").unwrap();
        let next = next_part(&base).unwrap();
        assert_eq!(next.path, part_path(&base, 2));
        assert_eq!(next.continues, Some((base.clone(), 13)));
        // Nothing readable: from step 0, after the last part.
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path().join("x.mcap");
        std::fs::write(&base, b"\x89MCAP0\r\n").unwrap();
        let next = next_part(&base).unwrap();
        assert_eq!(next.path, part_path(&base, 1));
        assert_eq!(next.continues, Some((base.clone(), 0)));
    }
}
