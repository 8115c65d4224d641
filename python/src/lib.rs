//! # unrep in Python (`import unrep`)
//!
//! The extension module `unrep._unrep`: the same Rust as the CLI's
//! in-process path (`unrep_sim::run_observed`, the sweep keys of
//! `unrep_analysis::sweep::Files`), with the GIL released while it runs.
//! python/unrep/__init__.py wraps it; docs/python.md says how to use it.
//!
//! - [`Scenario`]: a scenario file with its profile, seed and overrides by
//!   sweep key, resolved and checked when made;
//! - [`run`]: one run in process; its [`Run`] holds what summary.json holds
//!   for an in-process run, the state hash, and every step of every ship's
//!   nodes' outputs (docs/protocol.md's field names, which carry the units);
//! - [`read_log`]: every channel of a run.mcap, its numeric fields as columns.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use unrep_analysis::sweep::Files;
use unrep_msgs::config::Profile;
use unrep_msgs::ResolvedScenario;

pyo3::create_exception!(
    unrep,
    ControllerError,
    pyo3::exceptions::PyRuntimeError,
    "A Python controller raised, or answered what is no command: the message names the ship, the step and the simulated time; the controller's own exception is its __cause__."
);

pyo3::create_exception!(
    unrep,
    ScenarioError,
    PyValueError,
    "A scenario, a hull or an override that cannot run: the message names the file, the field, the value and the rule (what the CLI exits 2 with)."
);

/// A scenario to run: its file, profile, seed and overrides.
#[pyclass(module = "unrep", frozen, from_py_object)]
#[derive(Clone)]
pub(crate) struct Scenario {
    pub(crate) path: PathBuf,
    pub(crate) profile: Option<Profile>,
    pub(crate) seed: Option<u64>,
    /// (sweep key, value), applied in order.
    pub(crate) overrides: Vec<(String, f64)>,
    pub(crate) resolved: ResolvedScenario,
}

/// `path`'s scenario with `profile`, `seed` and `overrides` (sweep keys).
pub(crate) fn resolve(
    path: &std::path::Path,
    profile: Option<Profile>,
    seed: Option<u64>,
    overrides: &[(String, f64)],
) -> Result<ResolvedScenario, String> {
    let s = unrep_sim::load_scenario(path, profile, seed).map_err(|e| e.to_string())?;
    if overrides.is_empty() {
        return Ok(s);
    }
    let mut files = Files::of(&s).map_err(|e| e.to_string())?;
    for (key, x) in overrides {
        files.set(key, *x, false)?;
    }
    files.resolve(&s)
}

pub(crate) fn profile_of(name: Option<&str>) -> PyResult<Option<Profile>> {
    name.map(str::parse)
        .transpose()
        .map_err(|e: String| ScenarioError::new_err(format!("profile: {e}")))
}

impl Scenario {
    fn new(
        path: PathBuf,
        profile: Option<Profile>,
        seed: Option<u64>,
        overrides: Vec<(String, f64)>,
    ) -> PyResult<Scenario> {
        let resolved = resolve(&path, profile, seed, &overrides).map_err(ScenarioError::new_err)?;
        Ok(Scenario {
            path,
            profile,
            seed,
            overrides,
            resolved,
        })
    }
}

#[pymethods]
impl Scenario {
    /// Loads and checks a scenario file (and its hulls), as `unrep run` does.
    #[staticmethod]
    #[pyo3(signature = (path, profile=None, seed=None))]
    fn load(path: PathBuf, profile: Option<&str>, seed: Option<u64>) -> PyResult<Scenario> {
        Scenario::new(path, profile_of(profile)?, seed, vec![])
    }

    /// This scenario with fields set, by the keys of `unrep sweep --vary`
    /// (`station.sep_lat_ft`, `hull.rudder_area_ft2`, ...): a dict, or
    /// keyword arguments with `__` for each `.`.
    #[pyo3(signature = (overrides=None, **kwargs))]
    fn with_(
        &self,
        overrides: Option<&Bound<'_, PyDict>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Scenario> {
        let mut all = self.overrides.clone();
        for (d, dunder) in [(overrides, false), (kwargs, true)] {
            let Some(d) = d else { continue };
            for (k, v) in d.iter() {
                let key: String = k.extract()?;
                let key = if dunder { key.replace("__", ".") } else { key };
                let x: f64 = v.extract().map_err(|_| {
                    ScenarioError::new_err(format!("{key}: a number is needed, not {v}"))
                })?;
                all.push((key, x));
            }
        }
        Scenario::new(self.path.clone(), self.profile, self.seed, all)
    }

    /// Every key `with_` (and `unrep sweep --vary`) may set.
    fn keys(&self) -> PyResult<Vec<String>> {
        let files = Files::of(&self.resolved).map_err(|e| ScenarioError::new_err(e.to_string()))?;
        Ok(files.keys())
    }

    #[getter]
    fn name(&self) -> String {
        self.resolved.scenario.name.clone()
    }
    #[getter]
    fn profile(&self) -> &'static str {
        self.resolved.profile().name()
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.resolved.seed()
    }
    /// The base step [s].
    #[getter]
    fn dt_s(&self) -> f64 {
        self.resolved.clock().dt_s()
    }
    /// The steps a run makes (the state at t = 0 and every base step to the end).
    #[getter]
    fn steps(&self) -> u64 {
        self.resolved.steps() + 1
    }
    /// Every ship's name, in the run's order.
    #[getter]
    fn ships(&self) -> Vec<String> {
        self.resolved
            .ships
            .iter()
            .map(|s| s.name().to_string())
            .collect()
    }
    #[getter]
    fn overrides(&self) -> Vec<(String, f64)> {
        self.overrides.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, profile={:?}, seed={}, overrides={:?})",
            self.path.display().to_string(),
            self.profile(),
            self.seed(),
            self.overrides
        )
    }
}

/// `v` as JSON text.
pub(crate) fn json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))
}

mod log;
mod run;
mod studies;

#[pymodule]
fn _unrep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("ControllerError", m.py().get_type::<ControllerError>())?;
    m.add_class::<Scenario>()?;
    m.add_class::<run::Run>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(log::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(studies::campaign, m)?)?;
    m.add_function(wrap_pyfunction!(studies::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(studies::envelope, m)?)?;
    m.add_function(wrap_pyfunction!(studies::derive, m)?)?;
    m.add_function(wrap_pyfunction!(studies::maneuver_, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
