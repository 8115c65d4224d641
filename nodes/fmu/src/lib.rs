//! # unrep-fmu: the nodes as FMI 2.0 co-simulation FMUs
//!
//! One library serves every node: `unrep fmu export` copies it into each
//! FMU as `binaries/linux64/<modelIdentifier>.so` and writes the node's
//! name, the resolved scenario (hull and supply hull included) and the
//! GUID into `resources/`. [`core`] is the node as the FMU sees it; this
//! module is the fmi2 C API (all 34 functions of the common and
//! co-simulation interfaces, FMI 2.0.4 standard, Sec. 2.1 and 4.2).
//!
//! Call order (Sec. 4.2.4): Instantiate, SetupExperiment,
//! EnterInitializationMode, Set/Get (inputs hold the run's initial
//! messages until set; outputs show the node's initial message),
//! ExitInitializationMode (computes the output of step 0), then DoStep
//! (t, h) once per communication step: h must be the node's period; the
//! output of the step ending at t + h is computed from the inputs as set
//! before it. Get/SetFMUstate and its serialisation carry the node's
//! snapshot (docs/protocol.md, "Snapshots").

#![allow(clippy::missing_safety_doc)]

pub mod core;
pub mod host;

use std::ffi::{c_char, c_void, CStr, CString};

pub type Status = i32;
pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;

/// fmi2CallbackLogger: (env, instance name, status, category, message, ...).
pub type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

#[repr(C)]
pub struct Callbacks {
    pub logger: Option<Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    pub component_environment: *mut c_void,
}

/// Where an instance is in the FMI state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initialising,
    Stepping,
    Terminated,
}

pub struct Instance {
    name: CString,
    logger: Option<Logger>,
    env: *mut c_void,
    core: core::Core,
    phase: Phase,
    /// The resolved scenario and node, to rebuild on Reset.
    node: String,
}

impl Instance {
    fn log(&self, status: Status, msg: &str) {
        if let Some(l) = self.logger {
            let m = CString::new(msg.replace('\0', " ")).unwrap_or_default();
            let cat = c"unrep";
            // SAFETY: the master's logger, called with a "%s" format and one C string.
            unsafe {
                l(
                    self.env,
                    self.name.as_ptr(),
                    status,
                    cat.as_ptr(),
                    c"%s".as_ptr(),
                    m.as_ptr(),
                )
            };
        }
    }
    fn fail(&self, msg: &str) -> Status {
        self.log(ERROR, msg);
        ERROR
    }
}

/// The path of a `file:` URI (`file:///a/b`, `file:/a/b`, `file://localhost/a/b`), percent-decoded.
pub fn uri_path(uri: &str) -> Option<std::path::PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let rest = if let Some(r) = rest.strip_prefix("//") {
        let slash = r.find('/')?;
        &r[slash..]
    } else {
        rest
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(std::path::PathBuf::from(String::from_utf8(out).ok()?))
}

/// What `unrep fmu export` writes into resources/fmu.json.
struct Resources {
    node: String,
    guid: String,
    scenario: unrep_msgs::ResolvedScenario,
}

/// resources/fmu.json as written (its scenario read as a log's is, so an
/// FMU exported before every run was a list of ships loads too).
#[derive(serde::Deserialize)]
struct Written {
    node: String,
    guid: String,
    scenario: serde_json::Value,
}

unsafe fn str_of<'a>(p: *const c_char) -> &'a str {
    if p.is_null() {
        ""
    } else {
        CStr::from_ptr(p).to_str().unwrap_or("")
    }
}

unsafe fn inst<'a>(c: *mut c_void) -> Option<&'a mut Instance> {
    (c as *mut Instance).as_mut()
}

fn load(resource_uri: &str, guid: &str) -> Result<Resources, String> {
    let dir = uri_path(resource_uri)
        .ok_or_else(|| format!("fmuResourceLocation `{resource_uri}` is not a file: URI"))?;
    let file = dir.join("fmu.json");
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
    let bad = |e: serde_json::Error| format!("{}: {e}", file.display());
    let w: Written = serde_json::from_str(&text).map_err(bad)?;
    let r = Resources {
        node: w.node,
        guid: w.guid,
        scenario: unrep_msgs::ResolvedScenario::from_log(&w.scenario.to_string()).map_err(bad)?,
    };
    if r.guid != guid {
        return Err(format!(
            "GUID {guid} given, but {} holds {}",
            file.display(),
            r.guid
        ));
    }
    Ok(r)
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: i32,
    guid: *const c_char,
    resource_location: *const c_char,
    callbacks: *const Callbacks,
    _visible: i32,
    _logging_on: i32,
) -> *mut c_void {
    let name = CString::new(str_of(instance_name)).unwrap_or_default();
    let (logger, env) = callbacks
        .as_ref()
        .map_or((None, std::ptr::null_mut()), |c| {
            (c.logger, c.component_environment)
        });
    let say = |msg: &str| {
        if let Some(l) = logger {
            let m = CString::new(msg).unwrap_or_default();
            l(
                env,
                name.as_ptr(),
                ERROR,
                c"unrep".as_ptr(),
                c"%s".as_ptr(),
                m.as_ptr(),
            );
        }
    };
    if fmu_type != 1 {
        say("this FMU is for co-simulation only (fmi2CoSimulation)");
        return std::ptr::null_mut();
    }
    let r = match load(str_of(resource_location), str_of(guid)) {
        Ok(r) => r,
        Err(e) => {
            say(&e);
            return std::ptr::null_mut();
        }
    };
    match core::Core::new(&r.node, r.scenario) {
        Ok(core) => Box::into_raw(Box::new(Instance {
            name,
            logger,
            env,
            core,
            phase: Phase::Instantiated,
            node: r.node,
        })) as *mut c_void,
        Err(e) => {
            say(&e);
            std::ptr::null_mut()
        }
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        drop(Box::from_raw(c as *mut Instance));
    }
}

#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    _c: *mut c_void,
    _on: i32,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: i32,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: i32,
    _stop_time: f64,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    if start_time != 0.0 {
        return i.fail(&format!(
            "start time {start_time} s: a run starts at 0 (resume a run with `unrep resume`)"
        ));
    }
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.phase = Phase::Initialising;
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    match i.core.advance() {
        Ok(()) => {
            i.phase = Phase::Stepping;
            OK
        }
        Err(e) => i.fail(&e.to_string()),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.phase = Phase::Terminated;
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    match core::Core::new(&i.node, i.core.scenario.clone()) {
        Ok(core) => {
            i.core = core;
            i.phase = Phase::Instantiated;
            OK
        }
        Err(e) => i.fail(&e),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const u32,
    n: usize,
    value: *mut f64,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    if n == 0 {
        return OK;
    }
    let (vrs, out) = (
        std::slice::from_raw_parts(vr, n),
        std::slice::from_raw_parts_mut(value, n),
    );
    for (r, o) in vrs.iter().zip(out) {
        match i.core.get(*r as usize) {
            Some(x) => *o = x,
            None => return i.fail(&format!("no real variable with value reference {r}")),
        }
    }
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const u32,
    n: usize,
    value: *const f64,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    if n == 0 {
        return OK;
    }
    let (vrs, vals) = (
        std::slice::from_raw_parts(vr, n),
        std::slice::from_raw_parts(value, n),
    );
    for (r, x) in vrs.iter().zip(vals) {
        if let Err(e) = i.core.set(*r as usize, *x) {
            return i.fail(&e);
        }
    }
    OK
}

/// Integer, Boolean and String variables: this FMU has none.
unsafe fn none(c: *mut c_void, n: usize, kind: &str) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    if n == 0 {
        OK
    } else {
        i.fail(&format!("this FMU has no {kind} variables"))
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _v: *mut i32,
) -> Status {
    none(c, n, "integer")
}
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _v: *const i32,
) -> Status {
    none(c, n, "integer")
}
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _v: *mut i32,
) -> Status {
    none(c, n, "boolean")
}
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _v: *const i32,
) -> Status {
    none(c, n, "boolean")
}
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _v: *mut *const c_char,
) -> Status {
    none(c, n, "string")
}
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _v: *const *const c_char,
) -> Status {
    none(c, n, "string")
}

/// An FMU state: the node's snapshot and the messages it holds, as JSON.
struct State(serde_json::Value);

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    if state.is_null() {
        return ERROR;
    }
    let s = State(i.core.state());
    if !(*state).is_null() {
        drop(Box::from_raw(*state as *mut State));
    }
    *state = Box::into_raw(Box::new(s)) as *mut c_void;
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    let Some(s) = (state as *mut State).as_ref() else {
        return i.fail("no FMU state given");
    };
    match i.core.restore(&s.0) {
        Ok(()) => OK,
        Err(e) => i.fail(&e),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(_c: *mut c_void, state: *mut *mut c_void) -> Status {
    if !state.is_null() && !(*state).is_null() {
        drop(Box::from_raw(*state as *mut State));
        *state = std::ptr::null_mut();
    }
    OK
}

fn bytes_of(s: &State) -> Vec<u8> {
    serde_json::to_vec(&s.0).unwrap_or_default()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    _c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    match ((state as *mut State).as_ref(), size.as_mut()) {
        (Some(s), Some(out)) => {
            *out = bytes_of(s).len();
            OK
        }
        _ => ERROR,
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    state: *mut c_void,
    bytes: *mut c_char,
    size: usize,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    let Some(s) = (state as *mut State).as_ref() else {
        return i.fail("no FMU state given");
    };
    let b = bytes_of(s);
    if b.len() > size {
        return i.fail(&format!("the state takes {} bytes, {size} given", b.len()));
    }
    std::ptr::copy_nonoverlapping(b.as_ptr(), bytes as *mut u8, b.len());
    OK
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    bytes: *const c_char,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    let b = std::slice::from_raw_parts(bytes as *const u8, size);
    match serde_json::from_slice::<serde_json::Value>(b) {
        Ok(v) => {
            if !(*state).is_null() {
                drop(Box::from_raw(*state as *mut State));
            }
            *state = Box::into_raw(Box::new(State(v))) as *mut c_void;
            OK
        }
        Err(e) => i.fail(&format!("not a serialised state of this FMU: {e}")),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _unknown: *const u32,
    _nu: usize,
    _known: *const u32,
    _nk: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.fail("directional derivatives are not provided (providesDirectionalDerivative is false)")
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const u32,
    _n: usize,
    _order: *const i32,
    _value: *const f64,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.fail("input derivatives are not used (canInterpolateInputs is false)")
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const u32,
    _n: usize,
    _order: *const i32,
    _value: *mut f64,
) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.fail("output derivatives are not provided (maxOutputDerivativeOrder is 0)")
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(c: *mut c_void, t: f64, h: f64, _no_set_prior: i32) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    if i.phase != Phase::Stepping {
        return i.fail("fmi2DoStep before fmi2ExitInitializationMode, or after fmi2Terminate");
    }
    let step_s = i.core.step_s();
    if (h - step_s).abs() > 1e-9 * step_s {
        return i.fail(&format!(
            "communication step {h} s: this node steps every {step_s} s (its period; canHandleVariableCommunicationStepSize is false)"
        ));
    }
    let expect = (i.core.next_step - i.core.period) as f64 * i.core.scenario.clock().dt_s();
    if (t - expect).abs() > 0.5 * step_s {
        return i.fail(&format!(
            "step from t = {t} s: this FMU is at t = {expect} s"
        ));
    }
    match i.core.advance() {
        Ok(()) => OK,
        Err(e) => i.fail(&e.to_string()),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.fail("fmi2DoStep never runs asynchronously")
}

unsafe fn no_status(c: *mut c_void) -> Status {
    let Some(i) = inst(c) else { return ERROR };
    i.log(
        WARNING,
        "fmi2DoStep never returns fmi2Pending: no status to ask for",
    );
    DISCARD
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: *mut c_void, _k: i32, _v: *mut i32) -> Status {
    no_status(c)
}
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, _k: i32, _v: *mut f64) -> Status {
    no_status(c)
}
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: *mut c_void, _k: i32, _v: *mut i32) -> Status {
    no_status(c)
}
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: *mut c_void, _k: i32, _v: *mut i32) -> Status {
    no_status(c)
}
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: *mut c_void,
    _k: i32,
    _v: *mut *const c_char,
) -> Status {
    no_status(c)
}
