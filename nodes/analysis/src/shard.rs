//! Work split over a scheduler's array (docs/cluster.md): shard K of N of
//! a campaign, sweep or envelope computes the work items whose index is K
//! modulo N and writes them as a part; the same command with `--merge`
//! checks that the parts are the N of one piece of work and assembles them
//! into the result one unsharded run writes, equal byte for byte.

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Format of a part file (2: with the build and the items' checksum).
pub const PART_VERSION: u32 = 2;

/// Shard `k` of `n` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// `K/N` (0-based K); `slurm`: the task's place in its array,
    /// (`SLURM_ARRAY_TASK_ID` - `SLURM_ARRAY_TASK_MIN`) / `SLURM_ARRAY_TASK_STEP`
    /// of `SLURM_ARRAY_TASK_COUNT` (`--array=1-5`, `--array=0-6:2`);
    /// `slurm/N`: shard `SLURM_ARRAY_TASK_ID` of N, the array's ids being
    /// the shard numbers (`--array=0-4`, and `--array=2` re-runs shard 2);
    /// or `k8s/N` (a Kubernetes Indexed Job: `JOB_COMPLETION_INDEX` of N).
    /// `env` reads the environment.
    pub fn parse(spec: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, String> {
        let num = |what: &str, v: &str| -> Result<usize, String> {
            v.trim()
                .parse()
                .map_err(|_| format!("{what} = `{v}` is not a whole number"))
        };
        let var = |name: &str| -> Result<usize, String> {
            let v = env(name)
                .ok_or_else(|| format!("{name} is not set (is this a job array's task?)"))?;
            num(name, &v)
        };
        let (k, n) = if spec == "slurm" {
            let id = var("SLURM_ARRAY_TASK_ID")?;
            let min =
                env("SLURM_ARRAY_TASK_MIN").map_or(Ok(0), |v| num("SLURM_ARRAY_TASK_MIN", &v))?;
            let step =
                env("SLURM_ARRAY_TASK_STEP").map_or(Ok(1), |v| num("SLURM_ARRAY_TASK_STEP", &v))?;
            let count = var("SLURM_ARRAY_TASK_COUNT")?;
            let from = id
                .checked_sub(min)
                .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?;
            if step == 0 || from % step != 0 {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID = {id} is not on the array's step (SLURM_ARRAY_TASK_MIN = {min}, SLURM_ARRAY_TASK_STEP = {step}): an array of shards is a range, `--array=A-B` or `--array=A-B:S`; to re-run one shard, use `--shard slurm/N` with `--array=K`"
                ));
            }
            (from / step, count)
        } else if let Some(n) = spec.strip_prefix("slurm/") {
            (var("SLURM_ARRAY_TASK_ID")?, num("N", n)?)
        } else if let Some(n) = spec.strip_prefix("k8s/") {
            (var("JOB_COMPLETION_INDEX")?, num("N", n)?)
        } else {
            let (k, n) = spec
                .split_once('/')
                .ok_or_else(|| format!("`{spec}`: expected K/N, slurm, slurm/N or k8s/N"))?;
            (num("K", k)?, num("N", n)?)
        };
        if n == 0 {
            return Err("N must be at least 1".into());
        }
        if k >= n {
            return Err(format!(
                "shard {k} of {n}: K counts from 0 and must be below N"
            ));
        }
        Ok(Shard { k, n })
    }

    /// Whether work item `i` is this shard's.
    pub fn owns(&self, i: usize) -> bool {
        i % self.n == self.k
    }

    /// Refuses more shards than items: a shard with nothing to do is a mistake in the array.
    pub fn check_work(&self, items: usize, what: &str) -> Result<(), String> {
        if self.n > items {
            return Err(format!(
                "{} shards for {items} {what}: at most {items} (a shard would have nothing to do)",
                self.n
            ));
        }
        Ok(())
    }
}

/// One shard's results: the items it computed, by their index in the
/// unsharded work.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part<T> {
    pub unrep_part: u32,
    /// `campaign`, `sweep` or `envelope`.
    pub kind: String,
    /// SHA-256 of the work's inputs (resolved scenario, options): parts of
    /// other work are refused.
    pub fingerprint: String,
    /// The build of unrep that computed it ([`this_build`]): parts of
    /// another build, whose models may differ, are refused.
    pub build: String,
    pub shard: usize,
    pub of: usize,
    /// SHA-256 of the items' JSON ([`items_sha256`]): a part whose items
    /// were edited after it was written is refused.
    pub items_sha256: String,
    pub items: Vec<(usize, T)>,
}

impl<T: Serialize> Part<T> {
    /// Shard `sh`'s part of the work `fingerprint` names, by this build.
    pub fn new(kind: &str, fingerprint: &str, sh: Shard, items: Vec<(usize, T)>) -> Part<T> {
        let value = serde_json::to_value(&items).expect("items serialise");
        Part {
            unrep_part: PART_VERSION,
            kind: kind.to_string(),
            fingerprint: fingerprint.to_string(),
            build: this_build().to_string(),
            shard: sh.k,
            of: sh.n,
            items_sha256: items_sha256(&value),
            items,
        }
    }
}

/// SHA-256 of `items` as JSON (serde_json's canonical writing of a
/// value: a figure edited to another number changes it, a reformatted
/// file does not).
pub fn items_sha256(items: &serde_json::Value) -> String {
    hex(&Sha256::digest(
        serde_json::to_vec(items).expect("a JSON value"),
    ))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// What identifies this build of unrep: its version and the SHA-256 of
/// the running executable (every shard of one work runs one binary: the
/// one on a cluster's shared file system, or one image's).
pub fn this_build() -> &'static str {
    static BUILD: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    BUILD.get_or_init(|| {
        let exe = std::env::current_exe()
            .and_then(std::fs::read)
            .map(|b| hex(&Sha256::digest(b)))
            .unwrap_or_else(|e| format!("(unreadable: {e})"));
        format!(
            "unrep {} {}",
            env!("CARGO_PKG_VERSION"),
            &exe[..exe.len().min(16)]
        )
    })
}

/// An `f64` that JSON carries as `null` when it is NaN (serde_json writes
/// NaN as null): read back as NaN, so a merged result writes what the
/// unsharded one wrote.
pub fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// SHA-256 of the JSON of `inputs`.
pub fn fingerprint(inputs: &impl Serialize) -> String {
    hex(&Sha256::digest(
        serde_json::to_vec(inputs).expect("inputs serialise"),
    ))
}

/// The file name of shard `s`'s part of `kind`.
pub fn part_name(kind: &str, s: Shard) -> String {
    format!("{kind}.part-{}-of-{}.json", s.k, s.n)
}

/// Why a merge did not assemble its parts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeError {
    /// Parts are missing (none yet, or some shards'): they may still come.
    #[error("{0}")]
    NotYet(String),
    /// A part is refused: waiting will not mend it.
    #[error("{0}")]
    Refused(String),
}

impl From<String> for MergeError {
    fn from(e: String) -> MergeError {
        MergeError::Refused(e)
    }
}

/// The part files of `kind` in `dir`, sorted.
fn part_files(dir: &Path, kind: &str) -> Result<Vec<PathBuf>, MergeError> {
    let prefix = format!("{kind}.part-");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| MergeError::NotYet(format!("{}: {e}", dir.display())))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&prefix) && n.ends_with(".json"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(MergeError::NotYet(format!(
            "{}: no {kind}.part-K-of-N.json files",
            dir.display()
        )));
    }
    Ok(files)
}

/// Part file `f`, refused unless it is of `kind`, of the work `fingerprint`
/// names, of `build`, and its items are those it was written with.
fn read_part<T: DeserializeOwned>(
    f: &Path,
    kind: &str,
    fingerprint: &str,
    build: &str,
) -> Result<Part<T>, String> {
    let text = std::fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a part of a {kind}: {e}", f.display()))?;
    if value["unrep_part"] != PART_VERSION {
        return Err(format!(
            "{}: part format {} (this build writes and reads {PART_VERSION}): run its shard again",
            f.display(),
            value["unrep_part"]
        ));
    }
    let sum = items_sha256(&value["items"]);
    let p: Part<T> = serde_json::from_value(value)
        .map_err(|e| format!("{}: not a part of a {kind}: {e}", f.display()))?;
    if p.kind != kind {
        return Err(format!(
            "{}: a part of a {}, not of this {kind}",
            f.display(),
            p.kind
        ));
    }
    if p.fingerprint != fingerprint {
        return Err(format!(
            "{}: a part of other work (its scenario or options differ from this command's)",
            f.display()
        ));
    }
    if p.build != build {
        return Err(format!(
            "{}: computed by {}, not by this build ({build}): run every shard and the merge with one unrep",
            f.display(),
            p.build
        ));
    }
    if sum != p.items_sha256 {
        return Err(format!(
            "{}: its items do not match their checksum (items_sha256 {}, the items hash to {sum}): edited after it was written; run its shard again",
            f.display(),
            p.items_sha256
        ));
    }
    Ok(p)
}

/// Every item of the work from the part files of `kind` in `dir`, in order:
/// an error names a missing shard, a file that duplicates another's shard
/// or holds an item twice, a file of other work or of another build, or
/// one edited after it was written.
pub fn merge<T: DeserializeOwned>(
    dir: &Path,
    kind: &str,
    fingerprint: &str,
    build: &str,
    items: usize,
) -> Result<Vec<T>, MergeError> {
    let files = part_files(dir, kind)?;
    let mut n_of: Option<(usize, PathBuf)> = None;
    let mut seen: Vec<Option<PathBuf>> = vec![];
    let mut out: Vec<Option<T>> = (0..items).map(|_| None).collect();
    for f in files {
        let p: Part<T> = read_part(&f, kind, fingerprint, build).map_err(MergeError::Refused)?;
        match &n_of {
            None => {
                n_of = Some((p.of, f.clone()));
                seen = vec![None; p.of];
            }
            Some((n, g)) if *n != p.of => {
                return Err(MergeError::Refused(format!(
                    "{}: shard of {}, but {} is of {n}",
                    f.display(),
                    p.of,
                    g.display()
                )))
            }
            _ => {}
        }
        if p.shard >= p.of {
            return Err(format!("{}: shard {} of {}", f.display(), p.shard, p.of).into());
        }
        if let Some(g) = &seen[p.shard] {
            return Err(format!(
                "{} and {} are both shard {} of {}",
                g.display(),
                f.display(),
                p.shard,
                p.of
            )
            .into());
        }
        seen[p.shard] = Some(f.clone());
        for (i, item) in p.items {
            let owner = Shard {
                k: p.shard,
                n: p.of,
            };
            if i >= items || !owner.owns(i) {
                return Err(format!("{}: item {i} is not shard {}'s", f.display(), p.shard).into());
            }
            if out[i].replace(item).is_some() {
                return Err(format!("{}: item {i} is in it twice", f.display()).into());
            }
        }
    }
    let missing: Vec<usize> = (0..seen.len()).filter(|k| seen[*k].is_none()).collect();
    if !missing.is_empty() {
        return Err(MergeError::NotYet(format!(
            "{}: the parts of shards {missing:?} of {} are missing",
            dir.display(),
            seen.len()
        )));
    }
    out.into_iter()
        .enumerate()
        .map(|(i, x)| {
            x.ok_or_else(|| {
                MergeError::Refused(format!("{}: item {i} is in no part", dir.display()))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_come_from_the_command_line_or_the_scheduler() {
        let none = |_: &str| None;
        assert_eq!(Shard::parse("2/5", &none).unwrap(), Shard { k: 2, n: 5 });
        assert!(Shard::parse("5/5", &none).unwrap_err().contains("below N"));
        assert!(Shard::parse("1/0", &none).is_err());
        assert!(Shard::parse("slurm", &none)
            .unwrap_err()
            .contains("SLURM_ARRAY_TASK_ID"));
        let slurm = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("4".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("1".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
            _ => None,
        };
        assert_eq!(Shard::parse("slurm", &slurm).unwrap(), Shard { k: 3, n: 4 });
        // --array=0-6:2: ids 0, 2, 4, 6, count 4, step 2 (Slurm's variables).
        for (id, k) in [("0", 0), ("2", 1), ("4", 2), ("6", 3)] {
            let stepped = |v: &str| match v {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_MIN" => Some("0".to_string()),
                "SLURM_ARRAY_TASK_STEP" => Some("2".to_string()),
                "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
                _ => None,
            };
            assert_eq!(Shard::parse("slurm", &stepped).unwrap(), Shard { k, n: 4 });
        }
        // An id off the step (a list such as --array=0,3 with step 2) is refused.
        let off = |v: &str| match v {
            "SLURM_ARRAY_TASK_ID" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("0".to_string()),
            "SLURM_ARRAY_TASK_STEP" => Some("2".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("2".to_string()),
            _ => None,
        };
        assert!(Shard::parse("slurm", &off).unwrap_err().contains("slurm/N"));
        // Re-running shard 2 of 5 alone: `sbatch --array=2` (min 2, count 1).
        let rerun = |v: &str| match v {
            "SLURM_ARRAY_TASK_ID" | "SLURM_ARRAY_TASK_MIN" => Some("2".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("1".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("slurm/5", &rerun).unwrap(),
            Shard { k: 2, n: 5 }
        );
        assert!(Shard::parse("slurm/2", &rerun)
            .unwrap_err()
            .contains("below N"));
        let k8s = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "1".to_string());
        assert_eq!(Shard::parse("k8s/3", &k8s).unwrap(), Shard { k: 1, n: 3 });
        assert!(Shard { k: 0, n: 9 }.check_work(8, "runs").is_err());
    }

    #[test]
    fn parts_merge_in_order_and_refuse_gaps_duplicates_and_strangers() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, p: &Part<u64>| {
            std::fs::write(dir.path().join(name), serde_json::to_string(p).unwrap()).unwrap()
        };
        let part = |k: usize, fp: &str| {
            Part::<u64>::new(
                "campaign",
                fp,
                Shard { k, n: 3 },
                (0..7)
                    .filter(|i| i % 3 == k)
                    .map(|i| (i, 10 * i as u64))
                    .collect(),
            )
        };
        let b = this_build();
        write("campaign.part-0-of-3.json", &part(0, "f"));
        write("campaign.part-2-of-3.json", &part(2, "f"));
        let e = merge::<u64>(dir.path(), "campaign", "f", b, 7)
            .unwrap_err()
            .to_string();
        assert!(e.contains("shards [1] of 3 are missing"), "{e}");
        write("campaign.part-1-of-3.json", &part(1, "f"));
        let all = merge::<u64>(dir.path(), "campaign", "f", b, 7).unwrap();
        assert_eq!(all, vec![0, 10, 20, 30, 40, 50, 60]);
        write("campaign.part-1-of-3.copy.json", &part(1, "f"));
        let e = merge::<u64>(dir.path(), "campaign", "f", b, 7)
            .unwrap_err()
            .to_string();
        assert!(e.contains("are both shard 1 of 3"), "{e}");
        std::fs::remove_file(dir.path().join("campaign.part-1-of-3.copy.json")).unwrap();
        write("campaign.part-1-of-3.json", &part(1, "other"));
        let e = merge::<u64>(dir.path(), "campaign", "f", b, 7)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("campaign.part-1-of-3.json: a part of other work"),
            "{e}"
        );
        // A figure edited by hand (item 4's 40 made 41), the file still
        // well-formed: refused, naming the file and the checksum.
        let text = serde_json::to_string(&part(1, "f")).unwrap();
        let edited = text.replace("[4,40]", "[4,41]");
        assert_ne!(text, edited);
        std::fs::write(dir.path().join("campaign.part-1-of-3.json"), edited).unwrap();
        let e = merge::<u64>(dir.path(), "campaign", "f", b, 7)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("campaign.part-1-of-3.json: its items do not match their checksum"),
            "{e}"
        );
        // An item twice, with its checksum made to match: refused too.
        let mut twice = part(1, "f");
        twice.items.push((4, 99));
        let v = serde_json::to_value(&twice.items).unwrap();
        twice.items_sha256 = items_sha256(&v);
        write("campaign.part-1-of-3.json", &twice);
        let e = merge::<u64>(dir.path(), "campaign", "f", b, 7)
            .unwrap_err()
            .to_string();
        assert!(e.contains("item 4 is in it twice"), "{e}");
        // A part of another build.
        write(
            "campaign.part-1-of-3.json",
            &Part {
                build: "unrep 0.0.1 0123".into(),
                ..part(1, "f")
            },
        );
        let e = merge::<u64>(dir.path(), "campaign", "f", b, 7)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("computed by unrep 0.0.1 0123, not by this build"),
            "{e}"
        );
        write("campaign.part-1-of-3.json", &part(1, "f"));
        assert_eq!(
            merge::<u64>(dir.path(), "campaign", "f", b, 7)
                .unwrap()
                .len(),
            7
        );
    }
}
