//! `unrep sweep`: the design loop of a TSSE team (the thesis's Ch. VI B:
//! "other hulls"). Numeric fields of the hull and scenario files are varied
//! over ranges; every variant is re-derived (derivatives, IMO manoeuvring
//! criteria) and run in process with each controller and seed, on every
//! core.
//!
//! A key is the dotted path of a field as the files spell it
//! (`rudder.max_rate_deg_s`, `station.sep_lat_ft`), optionally prefixed with
//! `hull.` or `scenario.`; an array of tables takes a selector:
//! `appendage[0].x_ft` (one element), `appendage[*].height_ft` (all) or
//! `appendage[kind=rudder].profile_area_ft2` (those whose field equals the
//! value). A range is `A..B[:N]` (N values, both ends included, 5 unless
//! given); `60%..140%` scales the field's own value.

use crate::plots::{self, Chart, Series};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Value;
use unrep_msgs::config::{Hull, Scenario};
use unrep_msgs::ResolvedScenario;

/// One `--vary` option, parsed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Vary {
    pub key: String,
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    /// The ends are percentages of the field's value in the files.
    pub percent: bool,
}

impl Vary {
    /// Parses `KEY=A..B[:N]`.
    pub fn parse(spec: &str) -> Result<Vary, String> {
        // The last `=`: a selector may hold one.
        let (key, range) = spec
            .rsplit_once('=')
            .ok_or_else(|| format!("`{spec}`: expected KEY=A..B[:N]"))?;
        let (range, steps) = match range.rsplit_once(':') {
            Some((r, n)) => (
                r,
                n.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("`{spec}`: the step count `{n}` is not a whole number"))?,
            ),
            None => (range, 5),
        };
        if !(2..=101).contains(&steps) {
            return Err(format!("`{spec}`: {steps} steps; give 2 to 101"));
        }
        let (a, b) = range
            .split_once("..")
            .ok_or_else(|| format!("`{spec}`: expected a range A..B"))?;
        let num = |t: &str| -> Result<(f64, bool), String> {
            let t = t.trim();
            let (t, pct) = match t.strip_suffix('%') {
                Some(x) => (x, true),
                None => (t, false),
            };
            let v: f64 = t
                .parse()
                .map_err(|_| format!("`{spec}`: `{t}` is not a number"))?;
            if !v.is_finite() {
                return Err(format!("`{spec}`: `{t}` is not finite"));
            }
            Ok((v, pct))
        };
        let ((from, pa), (to, pb)) = (num(a)?, num(b)?);
        if pa != pb {
            return Err(format!("`{spec}`: both ends in percent or neither"));
        }
        if from == to {
            return Err(format!("`{spec}`: the range is empty"));
        }
        Ok(Vary {
            key: key.trim().to_string(),
            from,
            to,
            steps,
            percent: pa,
        })
    }

    /// The values the range takes, in order.
    pub fn values(&self) -> Vec<f64> {
        (0..self.steps)
            .map(|i| self.from + (self.to - self.from) * i as f64 / (self.steps - 1) as f64)
            .collect()
    }
}

/// One part of a key's path.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Field(String),
    /// An array element: all, one index, or those with `field = value`.
    All(String),
    At(String, usize),
    Where(String, String, String),
}

fn parse_path(key: &str) -> Result<Vec<Seg>, String> {
    key.split('.')
        .map(|part| match part.split_once('[') {
            None if !part.is_empty() => Ok(Seg::Field(part.to_string())),
            None => Err(format!("`{key}`: an empty field name")),
            Some((name, rest)) => {
                let sel = rest
                    .strip_suffix(']')
                    .ok_or_else(|| format!("`{key}`: `[` without `]`"))?;
                Ok(if sel == "*" {
                    Seg::All(name.into())
                } else if let Ok(i) = sel.parse::<usize>() {
                    Seg::At(name.into(), i)
                } else if let Some((f, v)) = sel.split_once('=') {
                    Seg::Where(name.into(), f.trim().into(), v.trim().into())
                } else {
                    return Err(format!(
                        "`{key}`: selector `[{sel}]`: use an index, `*` or field=value"
                    ));
                })
            }
        })
        .collect()
}

/// The numbers a path reaches in `v` (mutable), or why none.
fn reach<'a>(v: &'a mut Value, path: &[Seg]) -> Vec<&'a mut Value> {
    let Some((first, rest)) = path.split_first() else {
        return match v {
            Value::Float(_) | Value::Integer(_) => vec![v],
            _ => vec![],
        };
    };
    let Value::Table(t) = v else { return vec![] };
    let (name, seg) = match first {
        Seg::Field(n) | Seg::All(n) | Seg::At(n, _) | Seg::Where(n, _, _) => (n, first),
    };
    let Some(child) = t.get_mut(name) else {
        return vec![];
    };
    let matches = |e: &Value, f: &str, want: &str| {
        e.get(f).is_some_and(|x| match x {
            Value::String(s) => s == want,
            other => other.to_string() == want,
        })
    };
    match (seg, child) {
        (Seg::Field(_), c) => reach(c, rest),
        (Seg::All(_), Value::Array(a)) => a.iter_mut().flat_map(|e| reach(e, rest)).collect(),
        (Seg::At(_, i), Value::Array(a)) => a.get_mut(*i).map_or(vec![], |e| reach(e, rest)),
        (Seg::Where(_, f, want), Value::Array(a)) => a
            .iter_mut()
            .filter(|e| matches(e, f, want))
            .flat_map(|e| reach(e, rest))
            .collect(),
        _ => vec![],
    }
}

/// Every numeric field of `v` as a key (arrays of tables by index).
fn numeric_keys(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Float(_) | Value::Integer(_) if !prefix.is_empty() => out.push(prefix.to_string()),
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                numeric_keys(x, &p, out);
            }
        }
        Value::Array(a) if a.iter().all(|e| e.is_table()) => {
            for (i, e) in a.iter().enumerate() {
                numeric_keys(e, &format!("{prefix}[{i}]"), out);
            }
            if !a.is_empty() {
                // The `*` form of the first element's fields.
                numeric_keys(&a[0], &format!("{prefix}[*]"), out);
            }
        }
        _ => {}
    }
}

/// The hull and scenario of a run as TOML trees, every field with its value
/// (defaults included), so any numeric field can be varied.
#[derive(Debug, Clone)]
pub struct Files {
    hull: Value,
    scenario: Value,
}

impl Files {
    pub fn of(s: &ResolvedScenario) -> anyhow::Result<Files> {
        Ok(Files {
            hull: Value::try_from(&s.hull)?,
            scenario: Value::try_from(&s.scenario)?,
        })
    }

    /// Every key a `--vary` may name.
    pub fn keys(&self) -> Vec<String> {
        let mut out = vec![];
        numeric_keys(&self.hull, "hull", &mut out);
        numeric_keys(&self.scenario, "scenario", &mut out);
        out
    }

    /// Which file `key` points into, the path in it, and the values there.
    fn locate(&mut self, key: &str) -> Result<(bool, Vec<Seg>), String> {
        let (in_hull, rest) = if let Some(r) = key.strip_prefix("hull.") {
            (Some(true), r)
        } else if let Some(r) = key.strip_prefix("scenario.") {
            (Some(false), r)
        } else {
            (None, key)
        };
        let path = parse_path(rest)?;
        let found_h = !reach(&mut self.hull, &path).is_empty();
        let found_s = !reach(&mut self.scenario, &path).is_empty();
        match (in_hull, found_h, found_s) {
            (Some(true), true, _) | (None, true, false) => Ok((true, path)),
            (Some(false), _, true) | (None, false, true) => Ok((false, path)),
            (None, true, true) => Err(format!(
                "`{key}` is a field of both the hull and the scenario: write hull.{key} or scenario.{key}"
            )),
            _ => Err(format!(
                "`{key}` is no numeric field of the hull or the scenario; closest: {}",
                closest(key, &self.keys()).join(", ")
            )),
        }
    }

    /// The values `key` has in the files (one per element it selects).
    pub fn values_of(&mut self, key: &str) -> Result<Vec<f64>, String> {
        let (h, path) = self.locate(key)?;
        let root = if h {
            &mut self.hull
        } else {
            &mut self.scenario
        };
        Ok(reach(root, &path)
            .into_iter()
            .filter_map(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
            .collect())
    }

    /// Sets every value `key` selects: to `x`, or to `x` percent of itself.
    pub fn set(&mut self, key: &str, x: f64, percent: bool) -> Result<(), String> {
        let (h, path) = self.locate(key)?;
        let root = if h {
            &mut self.hull
        } else {
            &mut self.scenario
        };
        for v in reach(root, &path) {
            let old = v
                .as_float()
                .or(v.as_integer().map(|i| i as f64))
                .unwrap_or(0.0);
            let new = if percent { old * x / 100.0 } else { x };
            *v = match v {
                Value::Integer(_) if new.fract() == 0.0 && !percent => Value::Integer(new as i64),
                Value::Integer(_) => {
                    return Err(format!(
                        "`{key}` is a whole number; {new} is not (give whole values, not percent)"
                    ))
                }
                _ => Value::Float(new),
            };
        }
        Ok(())
    }

    /// The run of these files: `base` with its hull and scenario replaced,
    /// both validated again.
    pub fn resolve(&self, base: &ResolvedScenario) -> Result<ResolvedScenario, String> {
        let hull: Hull = self
            .hull
            .clone()
            .try_into()
            .map_err(|e| format!("hull: {e}"))?;
        let scenario: Scenario = self
            .scenario
            .clone()
            .try_into()
            .map_err(|e| format!("scenario: {e}"))?;
        hull.validate(&base.hull_file).map_err(|e| e.to_string())?;
        scenario
            .validate(&base.scenario_file)
            .map_err(|e| e.to_string())?;
        let hull_text = toml::to_string(&hull).map_err(|e| e.to_string())?;
        let mut r = base
            .varied(scenario, hull, hull_text)
            .map_err(|e| e.to_string())?;
        r.scenario_text = toml::to_string(&r.scenario).map_err(|e| e.to_string())?;
        unrep_plant::sanity::check_ships(&r).map_err(|e| e.to_string())?;
        Ok(r)
    }
}

/// The keys nearest to `key` (edit distance on the part after any prefix).
pub fn closest(key: &str, keys: &[String]) -> Vec<String> {
    let bare = |k: &str| {
        k.strip_prefix("hull.")
            .or(k.strip_prefix("scenario."))
            .unwrap_or(k)
            .to_string()
    };
    let want = bare(key);
    let mut scored: Vec<(usize, &String)> = keys
        .iter()
        .map(|k| (strsim::levenshtein(&want, &bare(k)), k))
        .collect();
    scored.sort();
    scored.into_iter().take(3).map(|(_, k)| k.clone()).collect()
}

/// The manoeuvring figures of a variant's hull (MSC.137(76), at the hull's
/// nominal speed, the scenario's profile).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Handling {
    pub tactical_diameter_l: Option<f64>,
    pub advance_l: Option<f64>,
    pub zigzag_10_first_overshoot_deg: Option<f64>,
    pub zigzag_20_first_overshoot_deg: Option<f64>,
    /// Every evaluated IMO criterion met.
    pub imo_pass: bool,
    /// The IMO criteria failed, by name.
    pub imo_failed: Vec<String>,
    /// Directional stability C of the linear model, with and without the
    /// rudders (unrep_plant::derive::DirectionalStability).
    pub stability: unrep_plant::derive::DirectionalStability,
}

/// One controller over the seeds, for one variant.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub controller: String,
    pub runs: usize,
    /// Runs that met the scenario's `[criteria]`.
    pub passed: usize,
    pub reached: usize,
    pub time_to_station_s_mean: Option<f64>,
    pub rms_lat_err_ft_mean: f64,
    pub rms_long_err_ft_mean: f64,
    pub rms_rudder_rate_deg_s_mean: f64,
    pub min_lat_sep_alongside_ft_min: Option<f64>,
    /// The first criterion failed, per failing seed.
    pub limiting: Vec<String>,
}

/// One variant: the values of the varied keys, its hull's handling, each
/// controller's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct Variant {
    pub values: BTreeMap<String, f64>,
    pub handling: Handling,
    pub outcomes: Vec<Outcome>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    pub scenario: String,
    pub profile: String,
    pub vary: Vec<Vary>,
    pub controllers: Vec<String>,
    pub seeds: Vec<u64>,
    pub variants: Vec<Variant>,
}

/// A variant: the values of the varied keys, and the run they make.
pub type VariantRun = (BTreeMap<String, f64>, ResolvedScenario);

/// Every variant's files, checked before any run: the cartesian product of
/// the ranges, the first key varying slowest.
pub fn variants(s: &ResolvedScenario, vary: &[Vary]) -> Result<Vec<VariantRun>, String> {
    let base = Files::of(s).map_err(|e| e.to_string())?;
    // Every key must name a field before anything runs.
    for v in vary {
        base.clone().values_of(&v.key)?;
    }
    let mut combos: Vec<Vec<f64>> = vec![vec![]];
    for v in vary {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                v.values().into_iter().map(move |x| {
                    let mut c = c.clone();
                    c.push(x);
                    c
                })
            })
            .collect();
    }
    combos
        .into_iter()
        .map(|combo| {
            let mut f = base.clone();
            let mut values = BTreeMap::new();
            for (v, &x) in vary.iter().zip(&combo) {
                f.set(&v.key, x, v.percent)?;
                values.insert(v.key.clone(), x);
            }
            let r = f.resolve(s).map_err(|e| {
                let at: Vec<String> = values.iter().map(|(k, x)| format!("{k} = {x}")).collect();
                format!("the variant {}: {e}", at.join(", "))
            })?;
            Ok((values, r))
        })
        .collect()
}

fn handling(s: &ResolvedScenario) -> anyhow::Result<Handling> {
    let (imo, turning, z10, z20, _) = crate::maneuver::imo(
        crate::maneuver::Ship::Thesis(&s.hull, s.profile()),
        s.hull.principal.nominal_speed_kn,
    )?;
    Ok(Handling {
        tactical_diameter_l: turning.tactical_diameter_l,
        advance_l: turning.advance_l,
        zigzag_10_first_overshoot_deg: z10.first_overshoot_deg,
        zigzag_20_first_overshoot_deg: z20.first_overshoot_deg,
        imo_pass: imo.all_pass,
        imo_failed: imo
            .criteria
            .iter()
            .filter(|c| c.pass == Some(false))
            .map(|c| c.name.clone())
            .collect(),
        stability: unrep_plant::derive::directional_stability(&s.hull, s.profile()),
    })
}

/// A controller's outcome over its runs of variant `s` (one per seed).
pub fn outcome(
    s: &ResolvedScenario,
    controller: &str,
    runs: &[unrep_sim::summary::Metrics],
) -> Outcome {
    let n = runs.len().max(1) as f64;
    let verdicts: Vec<_> = runs
        .iter()
        .map(|m| unrep_sim::summary::verdict(m, s))
        .collect();
    let times: Vec<f64> = runs.iter().filter_map(|m| m.time_to_station_s).collect();
    Outcome {
        controller: controller.to_string(),
        runs: runs.len(),
        passed: verdicts.iter().filter(|v| v.passed).count(),
        reached: times.len(),
        time_to_station_s_mean: (!times.is_empty())
            .then(|| times.iter().sum::<f64>() / times.len() as f64),
        rms_lat_err_ft_mean: runs.iter().map(|m| m.rms_lat_err_ft).sum::<f64>() / n,
        rms_long_err_ft_mean: runs.iter().map(|m| m.rms_long_err_ft).sum::<f64>() / n,
        rms_rudder_rate_deg_s_mean: runs.iter().map(|m| m.rms_rudder_rate_deg_s).sum::<f64>() / n,
        min_lat_sep_alongside_ft_min: runs
            .iter()
            .filter_map(|m| m.min_lat_sep_alongside_ft)
            .reduce(f64::min),
        limiting: verdicts.into_iter().filter_map(|v| v.limiting).collect(),
    }
}

/// A sweep's work item: a variant's handling trials (no controller), or
/// one run of it with a controller and seed.
pub type Job = (usize, Option<(String, u64)>);

/// The work of a sweep, in order: per variant its handling, then every
/// (controller, seed).
pub fn jobs_of(variants: usize, controllers: &[String], seeds: &[u64]) -> Vec<Job> {
    (0..variants)
        .flat_map(|i| {
            std::iter::once((i, None)).chain(
                controllers
                    .iter()
                    .flat_map(move |c| seeds.iter().map(move |&k| (i, Some((c.clone(), k))))),
            )
        })
        .collect()
}

/// What a sweep's work item gives.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Done {
    Handling(Handling),
    Run(unrep_sim::summary::Metrics),
}

/// Work items `which` of `jobs` (in parallel), in that order; `tick` after each.
pub fn run_jobs(
    variants: &[VariantRun],
    jobs: &[Job],
    which: &[usize],
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Vec<Done>> {
    use rayon::prelude::*;
    which
        .par_iter()
        .map(|&j| {
            let (i, job) = &jobs[j];
            let v = &variants[*i].1;
            let out = match job {
                None => Done::Handling(handling(v)?),
                Some((c, seed)) => {
                    let mut r = v.with_controller(c);
                    r.scenario.seed = *seed;
                    Done::Run(unrep_sim::run_inproc(&r)?.metrics)
                }
            };
            tick();
            Ok(out)
        })
        .collect()
}

/// Runs every variant with each controller and seed, in parallel; `tick`
/// after every run and every handling trial (progress).
pub fn run(
    s: &ResolvedScenario,
    vary: &[Vary],
    controllers: &[String],
    seeds: &[u64],
    variants: Vec<VariantRun>,
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Sweep> {
    let jobs = jobs_of(variants.len(), controllers, seeds);
    let all: Vec<usize> = (0..jobs.len()).collect();
    let done = run_jobs(&variants, &jobs, &all, tick)?;
    assemble(s, vary, controllers, seeds, &variants, done)
}

/// The sweep of every work item's result, in [`jobs_of`]'s order.
pub fn assemble(
    s: &ResolvedScenario,
    vary: &[Vary],
    controllers: &[String],
    seeds: &[u64],
    variants: &[VariantRun],
    done: Vec<Done>,
) -> anyhow::Result<Sweep> {
    let mut done = done.into_iter();
    let mut out = vec![];
    for (values, v) in variants {
        let Some(Done::Handling(h)) = done.next() else {
            anyhow::bail!("sweep: results out of order");
        };
        let mut outcomes = vec![];
        for c in controllers {
            let metrics: Vec<_> = done
                .by_ref()
                .take(seeds.len())
                .filter_map(|d| match d {
                    Done::Run(m) => Some(m),
                    Done::Handling(_) => None,
                })
                .collect();
            outcomes.push(outcome(v, c, &metrics));
        }
        out.push(Variant {
            values: values.clone(),
            handling: h,
            outcomes,
        });
    }
    Ok(Sweep {
        scenario: s.scenario.name.clone(),
        profile: s.profile().to_string(),
        vary: vary.to_vec(),
        controllers: controllers.to_vec(),
        seeds: seeds.to_vec(),
        variants: out,
    })
}

/// How many progress ticks a sweep makes.
pub fn jobs(variants: usize, controllers: usize, seeds: usize) -> u64 {
    (variants * (1 + controllers * seeds)) as u64
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.prec$}"))
}

/// A figure of a variant, per controller or of the hull.
type Figure = (
    &'static str,
    &'static str,
    fn(&Variant, &Outcome) -> Option<f64>,
);

const FIGURES: [Figure; 6] = [
    (
        "tactical-diameter",
        "tactical diameter, 35 deg rudder [L]",
        |v, _| v.handling.tactical_diameter_l,
    ),
    (
        "rms-lateral",
        "mean RMS lateral error, last 200 s [ft]",
        |_, o| Some(o.rms_lat_err_ft_mean),
    ),
    ("time-to-station", "mean time to station [s]", |_, o| {
        o.time_to_station_s_mean
    }),
    (
        "rudder-rate",
        "mean RMS rudder rate, last 200 s [deg/s]",
        |_, o| Some(o.rms_rudder_rate_deg_s_mean),
    ),
    (
        "closest-alongside",
        "closest lateral separation alongside [ft]",
        |_, o| o.min_lat_sep_alongside_ft_min,
    ),
    ("passed", "runs meeting the criteria [fraction]", |_, o| {
        Some(o.passed as f64 / o.runs.max(1) as f64)
    }),
];

impl Sweep {
    /// sweep.md: a row per variant and controller.
    pub fn markdown(&self) -> String {
        let keys: Vec<&str> = self.vary.iter().map(|v| v.key.as_str()).collect();
        let unit = |v: &Vary| if v.percent { " [%]" } else { "" };
        let mut t = format!(
            "# Sweep: {} ({})\n\nSeeds {:?}; every variant re-derived from its files and run in process. Handling at the hull's nominal speed (MSC.137(76)).\n\n",
            self.scenario, self.profile, self.seeds
        );
        let head: Vec<String> = self
            .vary
            .iter()
            .map(|v| format!("{}{}", v.key, unit(v)))
            .collect();
        let unstable_bare = self
            .variants
            .iter()
            .filter(|v| v.handling.stability.c_without_rudders < 0.0)
            .count();
        if unstable_bare > 0 {
            t += &format!(
                "**Read the handling with care.** {unstable_bare} of {} variants are directionally unstable without their rudders (C' without rudders < 0, column below). In this linear model a larger rudder then stabilises faster than it steers: the steady turning rate per degree of rudder, K' = c a / (C0 + C1 a) for rudder area a, falls as a grows, and the tactical diameter rises, where a real ship's 35 deg turn, ruled by nonlinear hull forces, tightens (docs/controllers.md, \"Design sweeps\").\n\n",
                self.variants.len()
            );
        }
        t += &format!(
            "| {} | C' x 1e5 (without rudders) | tactical diameter [L] | 10/10 overshoot [deg] | IMO | controller | passed | time to station [s] | RMS lateral [ft] | RMS longitudinal [ft] | RMS rudder rate [deg/s] | closest alongside [ft] |\n|{}---|---|---|---|---|---|---|---|---|---|---|\n",
            head.join(" | "),
            "---|".repeat(keys.len())
        );
        for v in &self.variants {
            let vals: Vec<String> = keys.iter().map(|k| format!("{}", v.values[*k])).collect();
            let h = &v.handling;
            let c = format!(
                "{:.2} ({:.2})",
                h.stability.c * 1e5,
                h.stability.c_without_rudders * 1e5
            );
            let imo = if h.imo_pass {
                "pass".to_string()
            } else {
                format!("fails: {}", h.imo_failed.join("; "))
            };
            for o in &v.outcomes {
                t += &format!(
                    "| {} | {c} | {} | {} | {imo} | {} | {}/{} | {} | {:.3} | {:.3} | {:.3} | {} |\n",
                    vals.join(" | "),
                    opt(h.tactical_diameter_l, 2),
                    opt(h.zigzag_10_first_overshoot_deg, 1),
                    o.controller,
                    o.passed,
                    o.runs,
                    opt(o.time_to_station_s_mean, 1),
                    o.rms_lat_err_ft_mean,
                    o.rms_long_err_ft_mean,
                    o.rms_rudder_rate_deg_s_mean,
                    opt(o.min_lat_sep_alongside_ft_min, 1),
                );
            }
        }
        t
    }

    /// One PNG per figure and varied key: the figure against the key's
    /// value, a line per controller (averaged over the other keys' values).
    pub fn plot(&self, dir: &Path) -> anyhow::Result<Vec<String>> {
        let colors = [plots::BLUE_, plots::ORANGE_, plots::GREEN_, plots::RED_];
        let mut files = vec![];
        for vary in &self.vary {
            let slug: String = vary
                .key
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
                .collect();
            for (name, label, f) in FIGURES {
                let series: Vec<Series<'_>> = self
                    .controllers
                    .iter()
                    .enumerate()
                    .map(|(i, c)| Series {
                        label: c.as_str(),
                        points: marginal(&self.variants, &vary.key, c, f),
                        color: colors[i % colors.len()],
                    })
                    .collect();
                let file = format!("sweep-{name}-vs-{slug}.png");
                let title = format!("{} ({}): {label}", self.scenario, self.profile);
                let x_label = format!("{}{}", vary.key, if vary.percent { " [%]" } else { "" });
                plots::draw(
                    &dir.join(&file),
                    &Chart {
                        title: &title,
                        x_label: &x_label,
                        y_label: label,
                        series,
                        hlines: vec![],
                        equal_aspect: false,
                    },
                    900,
                    500,
                )?;
                files.push(file);
            }
        }
        Ok(files)
    }
}

/// (key value, mean of the figure over the variants with that value) for
/// one controller, in order of the value.
fn marginal(
    variants: &[Variant],
    key: &str,
    controller: &str,
    f: fn(&Variant, &Outcome) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let mut by: BTreeMap<u64, (f64, f64, usize)> = BTreeMap::new();
    for v in variants {
        let x = v.values[key];
        if let Some(y) = v
            .outcomes
            .iter()
            .find(|o| o.controller == controller)
            .and_then(|o| f(v, o))
        {
            let e = by.entry(x.to_bits()).or_insert((x, 0.0, 0));
            e.1 += y;
            e.2 += 1;
        }
    }
    let mut pts: Vec<(f64, f64)> = by
        .into_values()
        .map(|(x, s, n)| (x, s / n as f64))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> ResolvedScenario {
        let p =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios/unrep-full.toml");
        unrep_sim::load_scenario(&p, None, None).unwrap()
    }

    #[test]
    fn ranges_parse_with_their_ends_and_steps() {
        let v = Vary::parse("appendage[kind=rudder].profile_area_ft2=60%..140%:5").unwrap();
        assert_eq!(v.values(), vec![60.0, 80.0, 100.0, 120.0, 140.0]);
        assert!(v.percent);
        assert_eq!(Vary::parse("wind.speed_kn=0..30").unwrap().steps, 5);
        for bad in ["x=1..1", "x=1..", "x", "x=1..2:1", "x=1%..2", "x=a..2"] {
            assert!(Vary::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn keys_reach_fields_of_either_file_and_arrays_by_selector() {
        let s = base();
        let mut f = Files::of(&s).unwrap();
        assert_eq!(
            f.values_of("appendage[kind=rudder].profile_area_ft2")
                .unwrap(),
            vec![117.4, 117.4]
        );
        assert_eq!(
            f.values_of("hull.rudder.max_rate_deg_s").unwrap(),
            vec![2.0]
        );
        assert_eq!(f.values_of("station.sep_lat_ft").unwrap(), vec![130.0]);
        // A default the scenario file leaves out is a key too.
        assert_eq!(f.values_of("current.speed_kn").unwrap(), vec![0.0]);
        assert_eq!(f.values_of("appendage[*].height_ft").unwrap().len(), 3);
        f.set("appendage[kind=rudder].profile_area_ft2", 50.0, true)
            .unwrap();
        let r = f.resolve(&s).unwrap();
        let areas: Vec<f64> = r
            .hull
            .appendages
            .iter()
            .map(|a| a.profile_area_ft2)
            .collect();
        assert_eq!(areas, vec![58.7, 58.7, 1400.0]);
    }

    /// The note sweep.md gives, checked by a second method: the sign of the
    /// directional stability without the rudders, from the linear
    /// derivatives, tells which way a time-simulated turn goes as the
    /// rudders grow. RDS-2010 (unstable without its rudders) turns wider
    /// with larger rudders; with a large fixed fin aft (stable without them)
    /// it turns tighter.
    #[test]
    fn the_stability_without_rudders_tells_which_way_the_turn_goes_as_rudders_grow() {
        use unrep_msgs::config::{Appendage, AppendageKind};
        use unrep_msgs::Profile;
        let s = base();
        let speed_kn = s.hull.principal.nominal_speed_kn;
        let mut finned = s.hull.clone();
        finned.appendages.push(Appendage {
            name: "fin".into(),
            kind: AppendageKind::Fin,
            profile_area_ft2: 800.0,
            height_ft: 20.0,
            aspect_ratio: Some(1.0),
            x_ft: -190.0,
        });
        // By hand from Eq. 6g (corrected: area over L^2, each fin at its own
        // arm x/L): the two rudders' terms taken off the damping matrix.
        let l = s.hull.principal.length_ft;
        let h = unrep_plant::derive(&s.hull, Profile::Corrected).H;
        let (a, span) = (117.4, 11.95);
        let yv =
            -2.0 * a / (l * l) * (2.0 * std::f64::consts::PI / (1.0 + 2.0 / (span * span / a)));
        let arm = -204.6575 / l;
        let bare = [
            [h[0][0] - yv, h[0][1] - arm * yv],
            [h[1][0] - arm * yv, h[1][1] - arm * arm * yv],
        ];
        let c0 = bare[0][0] * bare[1][1] - bare[0][1] * bare[1][0];
        let st = unrep_plant::derive::directional_stability(&s.hull, Profile::Corrected);
        assert!(
            (st.c_without_rudders - c0).abs() < 1e-9 * c0.abs(),
            "{st:?} against {c0}"
        );
        for (hull, unstable_bare) in [(&s.hull, true), (&finned, false)] {
            let st = unrep_plant::derive::directional_stability(hull, Profile::Corrected);
            assert!(st.c > 0.0, "{st:?}");
            assert_eq!(st.c_without_rudders < 0.0, unstable_bare, "{st:?}");
            let diameters: Vec<f64> = [0.8, 1.0, 1.25]
                .iter()
                .map(|k| {
                    let mut h = hull.clone();
                    for a in h
                        .appendages
                        .iter_mut()
                        .filter(|a| a.kind == AppendageKind::Rudder)
                    {
                        a.profile_area_ft2 *= k;
                    }
                    crate::maneuver::turning(
                        crate::maneuver::Ship::Thesis(&h, Profile::Corrected),
                        10.0,
                        speed_kn,
                    )
                    .unwrap()
                    .tactical_diameter_l
                    .unwrap()
                })
                .collect();
            let wider = diameters.windows(2).all(|w| w[1] > w[0]);
            let tighter = diameters.windows(2).all(|w| w[1] < w[0]);
            assert!(
                if unstable_bare { wider } else { tighter },
                "unstable without rudders: {unstable_bare}, tactical diameters at 10 deg for rudders 80/100/125 %: {diameters:?}"
            );
        }
    }

    #[test]
    fn a_misspelt_key_names_the_closest_ones() {
        let mut f = Files::of(&base()).unwrap();
        let e = f.values_of("rudder.max_rate_deg").unwrap_err();
        assert!(e.contains("hull.rudder.max_rate_deg_s"), "{e}");
    }
}
