//! Campaigns, sweeps, envelopes and the hull's derivatives and trials,
//! run on every core with the GIL released; Ctrl-C and progress are
//! looked at meanwhile ([`parallel`]).

use crate::{json, profile_of, Scenario, ScenarioError};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use unrep_analysis::sweep::Vary;
use unrep_analysis::{campaign as camp, envelope as env, maneuver};
use unrep_msgs::config::Profile;

/// Work items `0..n`, `f(i)` each, in parallel on every core with the GIL
/// released, in order. Meanwhile this thread looks every 50 ms at Python's
/// signals (Ctrl-C: no item starts after it, and KeyboardInterrupt is
/// raised once the items under way end) and calls `progress(done, total)`
/// when more are done.
fn parallel<T: Send>(
    py: Python<'_>,
    n: usize,
    progress: Option<&Bound<'_, PyAny>>,
    f: impl Fn(usize) -> Result<T, String> + Sync,
) -> PyResult<Vec<T>> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};
    let (cancel, done) = (AtomicBool::new(false), AtomicUsize::new(0));
    let progress: Option<Py<PyAny>> = progress.map(|p| p.clone().unbind());
    let mut stop: Option<PyErr> = None;
    let out = py.detach(|| {
        std::thread::scope(|sc| {
            let work = sc.spawn(|| {
                (0..n)
                    .into_par_iter()
                    .map(|i| {
                        if cancel.load(Relaxed) {
                            return Err("interrupted".to_string());
                        }
                        let r = f(i);
                        done.fetch_add(1, Relaxed);
                        r
                    })
                    .collect::<Result<Vec<T>, String>>()
            });
            let mut shown = 0;
            loop {
                let finished = work.is_finished();
                let now = done.load(Relaxed);
                if stop.is_none() {
                    Python::attach(|py| {
                        let seen = py.check_signals().and_then(|()| match &progress {
                            Some(p) if now > shown => p.call1(py, (now, n)).map(drop),
                            _ => Ok(()),
                        });
                        if let Err(e) = seen {
                            cancel.store(true, Relaxed);
                            stop = Some(e);
                        }
                    });
                    shown = now;
                }
                if finished {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            work.join().unwrap_or_else(|_| Err("a run panicked".into()))
        })
    });
    if let Some(e) = stop {
        return Err(e);
    }
    out.map_err(PyValueError::new_err)
}

/// The one result of a one-item call of the analysis (its shard form).
fn only<T>(r: anyhow::Result<Vec<T>>) -> Result<T, String> {
    r.map_err(|e| format!("{e:#}"))?
        .pop()
        .ok_or_else(|| "no result".to_string())
}

fn check_controllers(what: &str, names: &[String]) -> PyResult<()> {
    for c in names {
        if !unrep_msgs::IN_PROCESS_CONTROLLERS.contains(&c.as_str()) {
            return Err(ScenarioError::new_err(format!(
                "{what}: `{c}` cannot run in process (known: {})",
                unrep_msgs::IN_PROCESS_CONTROLLERS.join(", ")
            )));
        }
    }
    Ok(())
}

/// `unrep campaign`: every controller with every seed, in process on
/// every core; campaign.json's content as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, controllers, seeds, progress=None))]
pub(crate) fn campaign(
    py: Python<'_>,
    scenario: &Scenario,
    controllers: Vec<String>,
    seeds: Vec<u64>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    check_controllers("controllers", &controllers)?;
    let s = &scenario.resolved;
    let pairs = camp::pairs(&controllers, &seeds);
    let runs = parallel(py, pairs.len(), progress, |i| {
        only(camp::run_items(s, &pairs, &[i]))
    })?;
    json(&camp::assemble(s, &controllers, &seeds, runs))
}

/// `unrep sweep`: every combination of the `vary` specs (`KEY=A..B[:N]`,
/// ends in percent of the file's value allowed), each with its handling
/// trials and every controller and seed; sweep.json's content as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, vary, controllers, seeds, plugged=vec![], progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep(
    py: Python<'_>,
    scenario: &Scenario,
    vary: Vec<String>,
    controllers: Vec<String>,
    seeds: Vec<u64>,
    plugged: Vec<(String, Bound<'_, PyAny>)>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    check_controllers("controllers", &controllers)?;
    let s = &scenario.resolved;
    let vary = vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ScenarioError::new_err(format!("vary {e}")))?;
    let variants = unrep_analysis::sweep::variants(s, &vary)
        .map_err(|e| ScenarioError::new_err(format!("vary {e}")))?;
    let jobs = unrep_analysis::sweep::jobs_of(variants.len(), &controllers, &seeds);
    let done = parallel(py, jobs.len(), progress, |i| {
        only(unrep_analysis::sweep::run_jobs(
            &variants,
            &jobs,
            &[i],
            &|| {},
        ))
    })?;
    let mut w = unrep_analysis::sweep::assemble(s, &vary, &controllers, &seeds, &variants, done)
        .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    for (name, factory) in &plugged {
        w.controllers.push(name.clone());
        for (v, (_, r)) in w.variants.iter_mut().zip(&variants) {
            let runs = steered_runs(py, r, factory, &seeds)?;
            v.outcomes
                .push(unrep_analysis::sweep::outcome(r, name, &runs));
        }
    }
    json(&w)
}

/// A Python controller's runs of `s` over `seeds`, one at a time (its
/// calls hold the GIL), Ctrl-C looked at between them.
fn steered_runs(
    py: Python<'_>,
    s: &unrep_msgs::ResolvedScenario,
    factory: &Bound<'_, PyAny>,
    seeds: &[u64],
) -> PyResult<Vec<unrep_sim::summary::Metrics>> {
    let mut out = vec![];
    for &seed in seeds {
        py.check_signals()?;
        let mut r = s.clone();
        r.scenario.seed = seed;
        let (_, rec) = crate::run::steered(py, &r, Some(factory), None, |_, _| {})?;
        out.push(rec.metrics);
    }
    Ok(out)
}

/// `unrep envelope`: for each relative direction the highest wind (and its
/// sea) at which the ship holds station; envelope.json's content as JSON
/// text. Ctrl-C stops it once the directions under way are searched.
#[pyfunction]
#[pyo3(signature = (scenario, seeds, step_deg=15.0, max_kn=60.0, tol_kn=0.5, controller=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn envelope(
    py: Python<'_>,
    scenario: &Scenario,
    seeds: Vec<u64>,
    step_deg: f64,
    max_kn: f64,
    tol_kn: f64,
    controller: Option<String>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let n = 360.0 / step_deg;
    if !(step_deg > 0.0 && (n - n.round()).abs() < 1e-9) {
        return Err(ScenarioError::new_err(format!(
            "step_deg = {step_deg}: must divide 360"
        )));
    }
    if !(max_kn.is_finite() && max_kn > 0.0 && max_kn <= 100.0) {
        return Err(ScenarioError::new_err(format!(
            "max_kn = {max_kn}: must lie in (0, 100]"
        )));
    }
    if !(tol_kn.is_finite() && tol_kn > 0.0 && tol_kn < max_kn) {
        return Err(ScenarioError::new_err(format!(
            "tol_kn = {tol_kn}: must be positive and below max_kn"
        )));
    }
    let mut s = scenario.resolved.clone();
    if let Some(c) = &controller {
        check_controllers("controller", std::slice::from_ref(c))?;
        s = s.with_controller(c);
    }
    let o = env::Options {
        step_deg,
        max_kn,
        tol_kn,
        seeds,
    };
    let dirs = env::directions_of(&o).len();
    let found = parallel(py, dirs, progress, |i| {
        only(env::run_directions(&s, &o, &[i], &|| {}))
    })?;
    json(&env::assemble(&s, &o, found))
}

/// `unrep derive`: the hull's hydrodynamic derivatives (docs/model.md) as
/// JSON text.
#[pyfunction]
#[pyo3(signature = (hull, profile="thesis-1996"))]
pub(crate) fn derive(hull: PathBuf, profile: &str) -> PyResult<String> {
    let p = profile_of(Some(profile))?.unwrap_or(Profile::Thesis1996);
    let (h, _) =
        unrep_msgs::config::load_hull(&hull).map_err(|e| ScenarioError::new_err(e.to_string()))?;
    json(&unrep_plant::derive::derive(&h, p))
}

/// `unrep maneuver`: `kind` is "turning" (`angle_deg` of rudder), "zigzag"
/// (`angle_deg`/`angle_deg`) or "imo" (MSC.137(76)); the result as JSON
/// text and, for a turning circle or zigzag, its time history as columns.
#[pyfunction(name = "maneuver")]
#[pyo3(signature = (hull, kind, angle_deg=35.0, speed_kn=None, profile="thesis-1996"))]
pub(crate) fn maneuver_(
    py: Python<'_>,
    hull: PathBuf,
    kind: &str,
    angle_deg: f64,
    speed_kn: Option<f64>,
    profile: &str,
) -> PyResult<(String, Option<Py<PyDict>>)> {
    let p = profile_of(Some(profile))?.unwrap_or(Profile::Thesis1996);
    let h = unrep_msgs::config::load_any_hull(&hull)
        .map_err(|e| ScenarioError::new_err(e.to_string()))?;
    let ship = maneuver::ship_of(&h, p);
    let v = speed_kn.unwrap_or(match &h {
        unrep_msgs::config::AnyHull::Thesis(h) => h.principal.nominal_speed_kn,
        unrep_msgs::config::AnyHull::Mmg(_) => ship.default_speed_kn(),
    });
    if !(v.is_finite() && v > 0.0) {
        return Err(ScenarioError::new_err(format!(
            "speed_kn = {v}: must be a positive number"
        )));
    }
    let err = |e: anyhow::Error| PyValueError::new_err(format!("{e:#}"));
    let (text, samples) = match kind {
        "turning" => {
            let t = py
                .detach(|| maneuver::turning(ship, angle_deg, v))
                .map_err(err)?;
            (json(&t)?, Some(t.samples))
        }
        "zigzag" => {
            let z = py
                .detach(|| maneuver::zigzag(ship, angle_deg, v))
                .map_err(err)?;
            (json(&z)?, Some(z.samples))
        }
        "imo" => {
            let (r, ..) = py.detach(|| maneuver::imo(ship, v)).map_err(err)?;
            (json(&r)?, None)
        }
        other => {
            return Err(ScenarioError::new_err(format!(
                "kind `{other}`: turning, zigzag or imo"
            )))
        }
    };
    let cols = match samples {
        None => None,
        Some(x) => {
            let d = PyDict::new(py);
            let columns: [(&str, fn(&maneuver::Sample) -> f64); 9] = [
                ("t_s", |s| s.t_s),
                ("along_ft", |s| s.along_ft),
                ("across_ft", |s| s.across_ft),
                ("heading_change_deg", |s| s.heading_change_deg),
                ("rudder_deg", |s| s.rudder_deg),
                ("speed_kn", |s| s.speed_kn),
                ("travelled_ft", |s| s.travelled_ft),
                ("yaw_rate_deg_s", |s| s.yaw_rate_deg_s),
                ("drift_deg", |s| s.drift_deg),
            ];
            for (name, f) in columns {
                d.set_item(name, PyArray1::from_vec(py, x.iter().map(f).collect()))?;
            }
            Some(d.unbind())
        }
    };
    Ok((text, cols))
}
