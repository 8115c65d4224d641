//! `unrep.run`: one run in process, its series, and a Python controller
//! plugged into it (the external node's contract).

use crate::{json, profile_of, resolve, ControllerError, Scenario, ScenarioError};
use numpy::PyArray1;
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use unrep_msgs::flow::Msg;
use unrep_msgs::{Command, Measurement, ResolvedScenario, SimTime, StepOutputs};

/// One ship's outputs, column by column: `t_s`, then `<node>.<field>` for
/// every f64 field of each node's message (docs/protocol.md).
#[derive(Default)]
struct Series {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Series {
    fn push(&mut self, out: &StepOutputs) {
        let first = self.names.is_empty();
        let mut row = vec![out.plant.time.t_s()];
        for (node, m) in unrep_msgs::NODE_NAMES.iter().zip(out.each()) {
            m.for_each_f64(&mut |field, x| {
                if first {
                    self.names.push(format!("{node}.{field}"));
                }
                row.push(x);
            });
        }
        if first {
            self.names.insert(0, "t_s".into());
            self.columns = vec![Vec::new(); row.len()];
        }
        for (c, x) in self.columns.iter_mut().zip(row) {
            c.push(x);
        }
    }
}

/// What [`run`] returns.
#[pyclass(module = "unrep", frozen)]
pub(crate) struct Run {
    summary_json: String,
    state_hash: String,
    ships: Vec<String>,
    series: Vec<Series>,
}

#[pymethods]
impl Run {
    /// What summary.json holds for this run in process, as JSON text.
    #[getter]
    fn summary_json(&self) -> &str {
        &self.summary_json
    }
    /// SHA-256 over every output's bit pattern (docs/protocol.md): the same
    /// run over zenoh, in process or from the CLI gives the same.
    #[getter]
    fn state_hash(&self) -> &str {
        &self.state_hash
    }
    /// Every ship's name, in the run's order.
    #[getter]
    fn ships(&self) -> Vec<String> {
        self.ships.clone()
    }
    /// Ship `ship`'s columns: name -> numpy array, one value a step.
    fn columns<'py>(&self, py: Python<'py>, ship: &str) -> PyResult<Bound<'py, PyDict>> {
        let i = self.ships.iter().position(|s| s == ship).ok_or_else(|| {
            PyValueError::new_err(format!(
                "no ship `{ship}` (ships: {})",
                self.ships.join(", ")
            ))
        })?;
        let d = PyDict::new(py);
        let s = &self.series[i];
        for (n, c) in s.names.iter().zip(&s.columns) {
            d.set_item(n, PyArray1::from_slice(py, c))?;
        }
        Ok(d)
    }
}

/// The run's summary as summary.json has it (no process or wall-time keys:
/// it ran here).
fn summary_json(s: &ResolvedScenario, rec: &unrep_sim::RunRecord) -> serde_json::Result<String> {
    let mut v = serde_json::json!({
        "scenario": s.scenario.name,
        "profile": s.profile().to_string(),
        "seed": s.seed(),
        "dt_s": s.clock().dt_s(),
        "steps": rec.steps,
        "sim_time_s": s.clock().at(rec.steps.saturating_sub(1)).t_s(),
        "transport": "inproc",
        "criteria": rec.verdict(),
        "state_hash": rec.state_hash,
        "ships": rec.ships,
        "pairs": rec.pairs,
    });
    if let (Some(o), serde_json::Value::Object(m)) =
        (v.as_object_mut(), serde_json::to_value(&rec.metrics)?)
    {
        o.extend(m);
    }
    serde_json::to_string(&v)
}

/// A Python controller: `obj.step(time, measurement)` with both as the
/// JSON the external controller node is sent (docs/protocol.md, parsed by
/// Python's json), its answer the command it would publish. The GIL is
/// taken for the call only.
struct PyPlug {
    obj: Py<PyAny>,
    ship: String,
    /// Python's `json.loads` and `json.dumps`, looked up once.
    loads: Py<PyAny>,
    dumps: Py<PyAny>,
    /// The exception it raised, for [`run`] to raise from.
    error: Arc<Mutex<Option<PyErr>>>,
}

impl PyPlug {
    fn call(&self, py: Python<'_>, time: SimTime, m: &Measurement) -> PyResult<Command> {
        let text = |b: Vec<u8>| String::from_utf8(b).unwrap_or_default();
        let t = self
            .loads
            .call1(py, (serde_json::to_string(&time).unwrap_or_default(),))?;
        let m = self.loads.call1(py, (text(Msg::Sensor(*m).encode()),))?;
        let out = self.obj.call_method1(py, "step", (t, m))?;
        let reply: String = self.dumps.call1(py, (out,))?.extract(py)?;
        let c: Command = serde_json::from_str(&reply)
            .map_err(|e| PyValueError::new_err(format!("its answer {reply} is no command: {e}")))?;
        if c.time != time {
            return Err(PyValueError::new_err(format!(
                "its command is stamped step {}, not {}",
                c.time.step, time.step
            )));
        }
        Ok(c)
    }
}

impl unrep_sim::ships::Plug for PyPlug {
    fn step(&mut self, time: SimTime, m: &Measurement) -> Result<Command, String> {
        Python::attach(|py| {
            self.call(py, time, m).map_err(|e| {
                let why = format!("ship `{}`'s Python controller: {e}", self.ship);
                *self.error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                why
            })
        })
    }
}

/// Each plugged ship's controller, by the ship's index.
type Plugs = BTreeMap<usize, Box<dyn unrep_sim::ships::Plug>>;

/// The ships `controller` steers, their scenario set to `external`, and a
/// plug for each: `ship`, or else every ship whose controller is
/// `external`, or else every receiver and lifeguard. `controller` is an
/// object with `step` (one ship), or a factory called with the resolved
/// scenario (as the external node's start message carries it) that returns
/// one.
fn plugs(
    py: Python<'_>,
    s: &ResolvedScenario,
    controller: &Bound<'_, PyAny>,
    ship: Option<&str>,
    error: &Arc<Mutex<Option<PyErr>>>,
) -> PyResult<(ResolvedScenario, Plugs)> {
    let external = |r: &ResolvedScenario| -> Vec<usize> {
        (0..r.ships.len())
            .filter(|&i| r.ships[i].has_nodes() && r.ships[i].controller == "external")
            .collect()
    };
    let named = external(s);
    let (s, targets) = match ship {
        Some(name) => {
            let i = s
                .ships
                .iter()
                .position(|x| x.name() == name && x.has_nodes())
                .ok_or_else(|| {
                    ScenarioError::new_err(format!(
                        "ship `{name}`: no ship of the run with a controller of its own"
                    ))
                })?;
            (s.with_ship_controller(i, "external"), vec![i])
        }
        None if !named.is_empty() => (s.clone(), named),
        None => {
            let r = s.with_controller("external");
            let t = external(&r);
            (r, t)
        }
    };
    let json_mod = py.import("json")?;
    let (loads, dumps) = (json_mod.getattr("loads")?, json_mod.getattr("dumps")?);
    let resolved = loads.call1((json(&s)?,))?;
    // A class is a factory; an object with `step` steers one ship.
    let single =
        !controller.is_instance_of::<pyo3::types::PyType>() && controller.hasattr("step")?;
    if single && targets.len() > 1 {
        return Err(ScenarioError::new_err(format!(
            "one controller object for {} ships: give a factory (called with the resolved scenario) instead",
            targets.len()
        )));
    }
    let mut out: Plugs = BTreeMap::new();
    for i in targets {
        let obj = if single {
            controller.clone().unbind()
        } else {
            controller.call1((resolved.clone(),))?.unbind()
        };
        out.insert(
            i,
            Box::new(PyPlug {
                obj,
                ship: s.ships[i].name().to_string(),
                loads: loads.clone().unbind(),
                dumps: dumps.clone().unbind(),
                error: error.clone(),
            }),
        );
    }
    Ok((s, out))
}

/// Runs `scenario` in this process (the GIL released meanwhile), with
/// `seed` and `profile` in place of its own when given, and `controller`
/// (a Python controller, [`plugs`]) steering `ship` or the ships it names.
#[pyfunction]
#[pyo3(signature = (scenario, seed=None, profile=None, controller=None, ship=None))]
pub(crate) fn run(
    py: Python<'_>,
    scenario: &Scenario,
    seed: Option<u64>,
    profile: Option<&str>,
    controller: Option<&Bound<'_, PyAny>>,
    ship: Option<&str>,
) -> PyResult<Run> {
    let s = if seed.is_some() || profile.is_some() {
        let p = profile_of(profile)?.or(scenario.profile);
        resolve(
            &scenario.path,
            p,
            seed.or(scenario.seed),
            &scenario.overrides,
        )
        .map_err(ScenarioError::new_err)?
    } else {
        scenario.resolved.clone()
    };
    let ships: Vec<String> = s.ships.iter().map(|x| x.name().to_string()).collect();
    let mut series: Vec<Series> = ships.iter().map(|_| Series::default()).collect();
    let (s, rec) = steered(py, &s, controller, ship, |_, out| {
        for (x, o) in series.iter_mut().zip(out) {
            x.push(o);
        }
    })?;
    Ok(Run {
        summary_json: summary_json(&s, &rec).map_err(|e| PyValueError::new_err(e.to_string()))?,
        state_hash: rec.state_hash.clone(),
        ships,
        series,
    })
}

/// Runs `s` in this process with `controller` (a Python controller,
/// [`plugs`]) steering `ship` or the ships it names, `observe` seeing every
/// step: the GIL released but for the controller's calls. Returns the
/// scenario as run (its plugged ships' controller `external`) and the
/// record. A controller's exception is the cause of the ControllerError
/// raised; Ctrl-C inside its call is KeyboardInterrupt itself.
pub(crate) fn steered(
    py: Python<'_>,
    s: &ResolvedScenario,
    controller: Option<&Bound<'_, PyAny>>,
    ship: Option<&str>,
    observe: impl FnMut(u64, &[StepOutputs]) + Send,
) -> PyResult<(ResolvedScenario, unrep_sim::RunRecord)> {
    let error = Arc::new(Mutex::new(None));
    let (s, plugged) = match controller {
        Some(c) => plugs(py, s, c, ship, &error)?,
        None => (s.clone(), BTreeMap::new()),
    };
    match py.detach(|| unrep_sim::run_plugged(&s, plugged, observe)) {
        Ok(rec) => Ok((s, rec)),
        Err(e) => Err(
            match error.lock().unwrap_or_else(|p| p.into_inner()).take() {
                Some(cause) if cause.is_instance_of::<PyKeyboardInterrupt>(py) => cause,
                Some(cause) => {
                    let err = ControllerError::new_err(e.to_string());
                    err.set_cause(py, Some(cause));
                    err
                }
                None => PyValueError::new_err(e.to_string()),
            },
        ),
    }
}
