//! FMUs as nodes of a run (`unrep run --node ROLE=fmu:PATH`): an FMI 2.0
//! co-simulation FMU loaded with `dlopen` and stepped as the node of its
//! role, over zenoh like any node process.
//!
//! Variables are matched to the message fields by name: an FMU input named
//! `<upstream>.<field>` or `<field>` reads that field of a message the node
//! reads (a controller: `sensor.sep_lat_ft` or `sep_lat_ft`; a bare name is
//! its own ship's message where two ships' messages have the field, e.g. a
//! disturbance's `x_north_ft`); an output named `<field>`, `<kind>.<field>`
//! or `<node>.<field>` writes that field of the node's message
//! (`rudder_cmd_deg`); fields no output writes keep their default (0). The FMU's fixed step must be the node's period. At step 0 the FMU
//! is initialised with the step's inputs and its initial outputs are the
//! node's first message; every later step is one fmi2DoStep.

use crate::core::{fields_of, probe, set_field};
use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use unrep_msgs::flow::{key_of, kind_of, upstream_in, Msg};
use unrep_msgs::{NodeError, ResolvedScenario, SimTime};

type Status = i32;

/// The logger an FMU calls: (env, instance, status, category, message, ...).
/// Declared without the variable arguments (Rust cannot define a C-variadic
/// function): the message arrives as its format string.
unsafe extern "C" fn logger(
    env: *mut c_void,
    _instance: *const c_char,
    status: Status,
    _category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() || message.is_null() {
        return;
    }
    let log = &*(env as *const std::sync::Mutex<Vec<String>>);
    let m = CStr::from_ptr(message).to_string_lossy().replace("%%", "%");
    if let Ok(mut l) = log.lock() {
        l.push(format!("[status {status}] {m}"));
    }
}

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}
unsafe extern "C" fn fmu_calloc(n: usize, size: usize) -> *mut c_void {
    calloc(n, size)
}
unsafe extern "C" fn fmu_free(p: *mut c_void) {
    free(p)
}

#[repr(C)]
struct Callbacks {
    logger: unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char),
    allocate: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free: unsafe extern "C" fn(*mut c_void),
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    env: *mut c_void,
}

/// The libpython of the `python3` on the path (or `UNREP_PYTHON`), or
/// `UNREP_LIBPYTHON` itself.
fn libpython() -> Result<PathBuf, String> {
    if let Ok(p) = std::env::var("UNREP_LIBPYTHON") {
        return Ok(PathBuf::from(p));
    }
    let py = std::env::var("UNREP_PYTHON").unwrap_or_else(|_| "python3".into());
    let o = std::process::Command::new(&py)
        .args([
            "-c",
            "import os, sysconfig; v = sysconfig.get_config_var; print(os.path.join(v('LIBDIR'), v('LDLIBRARY')))",
        ])
        .output()
        .map_err(|e| format!("{py}: {e}"))?;
    Ok(PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
}

/// Opens an FMU's library. A pythonfmu FMU leaves libpython's symbols
/// undefined (PythonFMU#202): then libpython is loaded first, its symbols
/// global, and the FMU again.
fn open_fmu_library(so: &Path) -> Result<libloading::Library, String> {
    // SAFETY: loading a shared library runs its initialisers: the FMU's own code.
    match unsafe { libloading::Library::new(so) } {
        Ok(l) => Ok(l),
        Err(e)
            if e.to_string().contains("undefined symbol: _Py")
                || e.to_string().contains("undefined symbol: Py") =>
        {
            let py = libpython()?;
            use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
            // SAFETY: as above; libpython stays loaded for the process.
            let lp = unsafe { Library::open(Some(&py), RTLD_NOW | RTLD_GLOBAL) }.map_err(|e2| {
                format!(
                    "{}: {e}; loading {} first: {e2}",
                    so.display(),
                    py.display()
                )
            })?;
            std::mem::forget(lp);
            // SAFETY: as above.
            unsafe { libloading::Library::new(so) }.map_err(|e| format!("{}: {e}", so.display()))
        }
        Err(e) => Err(format!("{}: {e}", so.display())),
    }
}

/// A variable of the FMU that maps to a message field.
#[derive(Debug, Clone)]
struct Mapped {
    vr: u32,
    /// The node whose message the field is of, and (an input) its place
    /// among the node's upstreams.
    node: &'static str,
    up: usize,
    field: &'static str,
}

/// What the model description says.
#[derive(Debug, Clone)]
pub struct Description {
    pub model_identifier: String,
    pub guid: String,
    pub step_size_s: Option<f64>,
    /// (name, value reference, causality)
    pub variables: Vec<(String, u32, String)>,
    pub can_get_set_state: bool,
}

/// Reads modelDescription.xml (FMI 2.0, co-simulation).
pub fn describe(xml: &str, file: &Path) -> Result<Description, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("{}: {e}", file.display()))?;
    let root = doc.root_element();
    if root.attribute("fmiVersion") != Some("2.0") {
        return Err(format!(
            "{}: fmiVersion {:?}: only FMI 2.0 co-simulation FMUs can be nodes",
            file.display(),
            root.attribute("fmiVersion")
        ));
    }
    let cs = root
        .children()
        .find(|n| n.has_tag_name("CoSimulation"))
        .ok_or_else(|| format!("{}: not a co-simulation FMU", file.display()))?;
    let step_size_s = root
        .children()
        .find(|n| n.has_tag_name("DefaultExperiment"))
        .and_then(|d| d.attribute("stepSize"))
        .and_then(|s| s.parse().ok());
    let variables = root
        .descendants()
        .filter(|n| n.has_tag_name("ScalarVariable"))
        .filter(|n| n.children().any(|c| c.has_tag_name("Real")))
        .filter_map(|n| {
            Some((
                n.attribute("name")?.to_string(),
                n.attribute("valueReference")?.parse().ok()?,
                n.attribute("causality").unwrap_or("local").to_string(),
            ))
        })
        .collect();
    Ok(Description {
        model_identifier: cs
            .attribute("modelIdentifier")
            .ok_or_else(|| format!("{}: no modelIdentifier", file.display()))?
            .to_string(),
        guid: root.attribute("guid").unwrap_or("").to_string(),
        step_size_s,
        variables,
        can_get_set_state: cs.attribute("canGetAndSetFMUstate") == Some("true")
            && cs.attribute("canSerializeFMUstate") == Some("true"),
    })
}

type Instantiate = unsafe extern "C" fn(
    *const c_char,
    i32,
    *const c_char,
    *const c_char,
    *const Callbacks,
    i32,
    i32,
) -> *mut c_void;
type Setup = unsafe extern "C" fn(*mut c_void, i32, f64, f64, i32, f64) -> Status;
type Simple = unsafe extern "C" fn(*mut c_void) -> Status;
type SetGetReal = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64) -> Status;
type DoStep = unsafe extern "C" fn(*mut c_void, f64, f64, i32) -> Status;
type Free = unsafe extern "C" fn(*mut c_void);

/// An FMU loaded and instantiated as the node `role` (`plant`, `oiler.plant`).
pub struct FmuNode {
    role: &'static str,
    kind: &'static str,
    path: PathBuf,
    _dir: tempfile::TempDir,
    lib: libloading::Library,
    c: *mut c_void,
    log: Box<std::sync::Mutex<Vec<String>>>,
    _callbacks: Box<Callbacks>,
    inputs: Vec<Mapped>,
    outputs: Vec<Mapped>,
    step_s: f64,
    initialised: bool,
    last_t_s: f64,
    can_get_set_state: bool,
}

// SAFETY: the instance is used by one thread at a time (the node host's).
unsafe impl Send for FmuNode {}

impl std::fmt::Debug for FmuNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FmuNode({} from {})", self.role, self.path.display())
    }
}

fn file_uri(p: &Path) -> String {
    let s = p.to_string_lossy();
    let mut out = String::from("file://");
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// An FMU unpacked, described and mapped to its role, not yet loaded.
struct Unpacked {
    dir: tempfile::TempDir,
    d: Description,
    step_s: f64,
    inputs: Vec<Mapped>,
    outputs: Vec<Mapped>,
}

/// Temporary directories holding an unpacked FMU are named
/// `unrep-fmu-<pid>-XXXXXX`: a node killed with SIGKILL (a restart test, or an
/// operator) never drops its `TempDir`, and its FMU (14 MB in the test
/// profile, 67 MB with full debug info) would stay behind for good.
const UNPACKED_PREFIX: &str = "unrep-fmu-";

/// Removes the unpacked FMUs of node processes that no longer exist (on
/// Linux, those whose `/proc/<pid>` is gone); elsewhere leaves them.
fn sweep_stale_unpacked() {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(UNPACKED_PREFIX))
            .and_then(|rest| rest.split('-').next())
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if !Path::new("/proc").join(pid.to_string()).exists() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Unpacks `path`, reads its model description and maps its variables to
/// `role`'s messages, checking its step against the node's period.
fn unpack(role: &'static str, path: &Path, s: &ResolvedScenario) -> Result<Unpacked, String> {
    sweep_stale_unpacked();
    let dir = tempfile::Builder::new()
        .prefix(&format!("{UNPACKED_PREFIX}{}-", std::process::id()))
        .tempdir()
        .map_err(|e| e.to_string())?;
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    zip::ZipArchive::new(file)
        .and_then(|mut z| z.extract(dir.path()))
        .map_err(|e| format!("{}: not an FMU (zip): {e}", path.display()))?;
    let md_file = dir.path().join("modelDescription.xml");
    let xml = std::fs::read_to_string(&md_file)
        .map_err(|e| format!("{}: no modelDescription.xml: {e}", path.display()))?;
    let d = describe(&xml, path)?;
    if unrep_msgs::flow::ship_of_node(s, role).is_none() {
        return Err(format!(
            "the run has no node `{role}` for {} (its nodes: {})",
            path.display(),
            unrep_msgs::flow::node_names(s).join(", ")
        ));
    }
    let step_s = s.clock().dt_s() * unrep_msgs::flow::period_of(s, role) as f64;
    if let Some(h) = d.step_size_s {
        if (h - step_s).abs() > 1e-9 * step_s {
            return Err(format!(
                "{}: its step is {h} s, the {role}'s period {step_s} s",
                path.display()
            ));
        }
    }
    let names = names_file(path)?;
    let (inputs, outputs) = map_variables(role, &upstream_in(s, role), &d, &names);
    if let Some(bad) = names
        .keys()
        .find(|k| !d.variables.iter().any(|(n, _, _)| n == *k))
    {
        return Err(format!(
            "{}.toml: `{bad}` is no real variable of the FMU",
            path.display()
        ));
    }
    announce(role, path, &inputs, &outputs);
    if outputs.is_empty() {
        return Err(format!(
            "{}: no output of the FMU is a field of the {role}'s message",
            path.display()
        ));
    }
    Ok(Unpacked {
        dir,
        d,
        step_s,
        inputs,
        outputs,
    })
}

impl FmuNode {
    /// Unpacks and instantiates `path` as node `role` (`plant`, `oiler.plant`) of scenario `s`.
    pub fn load(role: &'static str, path: &Path, s: &ResolvedScenario) -> Result<FmuNode, String> {
        let Unpacked {
            dir,
            d,
            step_s,
            inputs,
            outputs,
        } = unpack(role, path, s)?;
        let so = dir
            .path()
            .join("binaries/linux64")
            .join(format!("{}.so", d.model_identifier));
        let lib = open_fmu_library(&so)?;
        let log = Box::new(std::sync::Mutex::new(Vec::new()));
        let callbacks = Box::new(Callbacks {
            logger,
            allocate: fmu_calloc,
            free: fmu_free,
            step_finished: None,
            env: &*log as *const _ as *mut c_void,
        });
        let name = CString::new(role).unwrap_or_default();
        let guid = CString::new(d.guid.clone()).unwrap_or_default();
        let res = CString::new(file_uri(&dir.path().join("resources"))).unwrap_or_default();
        // SAFETY: the FMI 2.0 signature of fmi2Instantiate.
        let c = unsafe {
            let f: libloading::Symbol<Instantiate> =
                lib.get(b"fmi2Instantiate").map_err(|e| e.to_string())?;
            f(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                res.as_ptr(),
                &*callbacks,
                0,
                1,
            )
        };
        let node = FmuNode {
            role,
            kind: unrep_msgs::flow::intern(kind_of(role)),
            path: path.to_path_buf(),
            _dir: dir,
            lib,
            c,
            log,
            _callbacks: callbacks,
            inputs,
            outputs,
            step_s,
            initialised: false,
            last_t_s: 0.0,
            can_get_set_state: d.can_get_set_state,
        };
        if c.is_null() {
            return Err(format!(
                "{}: fmi2Instantiate failed{}",
                path.display(),
                node.fmu_log()
            ));
        }
        // SAFETY: FMI 2.0 signatures.
        unsafe {
            let setup: libloading::Symbol<Setup> = node.sym(b"fmi2SetupExperiment")?;
            node.check(setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment")?;
            let enter: libloading::Symbol<Simple> = node.sym(b"fmi2EnterInitializationMode")?;
            node.check(enter(c), "fmi2EnterInitializationMode")?;
        }
        Ok(node)
    }

    unsafe fn sym<T>(&self, name: &[u8]) -> Result<libloading::Symbol<'_, T>, String> {
        self.lib.get(name).map_err(|e| {
            format!(
                "{}: {}: {e}",
                self.path.display(),
                String::from_utf8_lossy(name)
            )
        })
    }

    /// The FMU's log since the last call, as a suffix for a message.
    fn fmu_log(&self) -> String {
        let mut l = self
            .log
            .lock()
            .map(|mut l| std::mem::take(&mut *l))
            .unwrap_or_default();
        l.retain(|m| !m.trim().is_empty());
        if l.is_empty() {
            String::new()
        } else {
            format!("; the FMU says: {}", l.join(" | "))
        }
    }

    fn check(&self, st: Status, what: &str) -> Result<(), String> {
        if st <= 1 {
            Ok(())
        } else {
            Err(format!(
                "{}: {what} returned status {st}{}",
                self.path.display(),
                self.fmu_log()
            ))
        }
    }

    fn set_inputs(&self, msgs: &[Msg]) -> Result<(), String> {
        let vals: Vec<f64> = self
            .inputs
            .iter()
            .map(|m| {
                msgs.get(m.up)
                    .map(fields_of)
                    .unwrap_or_default()
                    .into_iter()
                    .find(|(f, _)| *f == m.field)
                    .map_or(0.0, |(_, x)| x)
            })
            .collect();
        let vrs: Vec<u32> = self.inputs.iter().map(|m| m.vr).collect();
        if vrs.is_empty() {
            return Ok(());
        }
        // SAFETY: fmi2SetReal with arrays of equal length.
        unsafe {
            let f: libloading::Symbol<SetGetReal> = self.sym(b"fmi2SetReal")?;
            self.check(
                f(self.c, vrs.as_ptr(), vrs.len(), vals.as_ptr() as *mut f64),
                "fmi2SetReal",
            )
        }
    }

    fn get_outputs(&mut self, t: SimTime) -> Result<Msg, String> {
        let vrs: Vec<u32> = self.outputs.iter().map(|m| m.vr).collect();
        let mut vals = vec![0.0; vrs.len()];
        // SAFETY: fmi2GetReal with arrays of equal length.
        unsafe {
            let f: libloading::Symbol<SetGetReal> = self.sym(b"fmi2GetReal")?;
            self.check(
                f(self.c, vrs.as_ptr(), vrs.len(), vals.as_mut_ptr()),
                "fmi2GetReal",
            )?;
        }
        let mut out = probe(self.kind).ok_or_else(|| "no such node kind".to_string())?;
        for (m, x) in self.outputs.iter().zip(vals) {
            set_field(&mut out, m.field, x);
        }
        crate::core::set_time(&mut out, t);
        Ok(out)
    }

    /// Step `t` of the node with its upstreams' messages `msgs`: its message.
    pub fn step_msg(&mut self, t: SimTime, msgs: &[Msg]) -> Result<Msg, NodeError> {
        let kind = self.kind;
        let fail = |e: String| NodeError::new(kind, t, e);
        self.set_inputs(msgs).map_err(fail)?;
        let t_s = t.t_s();
        // SAFETY: FMI 2.0 signatures.
        unsafe {
            if !self.initialised {
                let exit: libloading::Symbol<Simple> =
                    self.sym(b"fmi2ExitInitializationMode").map_err(fail)?;
                self.check(exit(self.c), "fmi2ExitInitializationMode")
                    .map_err(fail)?;
                self.initialised = true;
            } else {
                let h = t_s - self.last_t_s;
                if (h - self.step_s).abs() > 1e-6 * self.step_s {
                    return Err(fail(format!(
                        "asked to step {h} s, the FMU steps {} s",
                        self.step_s
                    )));
                }
                let f: libloading::Symbol<DoStep> = self.sym(b"fmi2DoStep").map_err(fail)?;
                self.check(f(self.c, self.last_t_s, self.step_s, 1), "fmi2DoStep")
                    .map_err(fail)?;
            }
        }
        self.last_t_s = t_s;
        self.get_outputs(t).map_err(fail)
    }
}

type GetState = unsafe extern "C" fn(*mut c_void, *mut *mut c_void) -> Status;
type SetState = unsafe extern "C" fn(*mut c_void, *mut c_void) -> Status;
type FreeState = unsafe extern "C" fn(*mut c_void, *mut *mut c_void) -> Status;
type StateSize = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut usize) -> Status;
type Serialize = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_char, usize) -> Status;
type Deserialize =
    unsafe extern "C" fn(*mut c_void, *const c_char, usize, *mut *mut c_void) -> Status;

impl FmuNode {
    /// The FMU's serialised state (fmi2SerializeFMUstate), where the FMU
    /// can give one (`canGetAndSetFMUstate`, `canSerializeFMUstate`).
    fn serialised_state(&self) -> Result<Vec<u8>, String> {
        if !self.can_get_set_state {
            return Err("the FMU cannot get and serialise its state".into());
        }
        // SAFETY: FMI 2.0 signatures; the state is freed before returning.
        unsafe {
            let mut st: *mut c_void = std::ptr::null_mut();
            let get: libloading::Symbol<GetState> = self.sym(b"fmi2GetFMUstate")?;
            self.check(get(self.c, &mut st), "fmi2GetFMUstate")?;
            let size_of: libloading::Symbol<StateSize> = self.sym(b"fmi2SerializedFMUstateSize")?;
            let mut n = 0usize;
            self.check(size_of(self.c, st, &mut n), "fmi2SerializedFMUstateSize")?;
            let mut buf = vec![0u8; n];
            let ser: libloading::Symbol<Serialize> = self.sym(b"fmi2SerializeFMUstate")?;
            let r = self.check(
                ser(self.c, st, buf.as_mut_ptr() as *mut c_char, n),
                "fmi2SerializeFMUstate",
            );
            let free: libloading::Symbol<FreeState> = self.sym(b"fmi2FreeFMUstate")?;
            free(self.c, &mut st);
            r.map(|_| buf)
        }
    }

    /// The node's snapshot: the FMU's serialised state, hex, and where the
    /// host stands (JSON null where the FMU cannot give its state).
    pub fn save(&self) -> serde_json::Value {
        match self.serialised_state() {
            Ok(b) if self.initialised => serde_json::json!({
                "fmu_state_hex": b.iter().map(|x| format!("{x:02x}")).collect::<String>(),
                "last_t_s": self.last_t_s,
            }),
            _ => serde_json::Value::Null,
        }
    }

    /// Restores a [`FmuNode::save`]: the FMU leaves initialisation, then
    /// takes the state back (fmi2DeSerializeFMUstate, fmi2SetFMUstate).
    pub fn restore(&mut self, v: &serde_json::Value) -> Result<(), String> {
        let hex = v["fmu_state_hex"]
            .as_str()
            .ok_or("no FMU state in the snapshot (the FMU cannot serialise its state)")?;
        let bytes: Vec<u8> = (0..hex.len() / 2)
            .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16))
            .collect::<Result<_, _>>()
            .map_err(|e| format!("the FMU state in the snapshot: {e}"))?;
        // SAFETY: FMI 2.0 signatures.
        unsafe {
            if !self.initialised {
                let exit: libloading::Symbol<Simple> = self.sym(b"fmi2ExitInitializationMode")?;
                self.check(exit(self.c), "fmi2ExitInitializationMode")?;
                self.initialised = true;
            }
            let de: libloading::Symbol<Deserialize> = self.sym(b"fmi2DeSerializeFMUstate")?;
            let mut st: *mut c_void = std::ptr::null_mut();
            self.check(
                de(
                    self.c,
                    bytes.as_ptr() as *const c_char,
                    bytes.len(),
                    &mut st,
                ),
                "fmi2DeSerializeFMUstate",
            )?;
            let set: libloading::Symbol<SetState> = self.sym(b"fmi2SetFMUstate")?;
            let r = self.check(set(self.c, st), "fmi2SetFMUstate");
            let free: libloading::Symbol<FreeState> = self.sym(b"fmi2FreeFMUstate")?;
            free(self.c, &mut st);
            r?;
        }
        self.last_t_s = v["last_t_s"]
            .as_f64()
            .ok_or("no last_t_s in the snapshot")?;
        Ok(())
    }
}

impl Drop for FmuNode {
    fn drop(&mut self) {
        // SAFETY: FMI 2.0 signatures; the instance is not used after this.
        unsafe {
            if let Ok(f) = self.lib.get::<Simple>(b"fmi2Terminate") {
                f(self.c);
            }
            if let Ok(f) = self.lib.get::<Free>(b"fmi2FreeInstance") {
                f(self.c);
            }
        }
    }
}

/// Says on stderr (the node's log) which FMU runs the node and what maps.
fn announce(role: &str, path: &Path, inputs: &[Mapped], outputs: &[Mapped]) {
    let names = |m: &[Mapped]| {
        m.iter()
            .map(|v| format!("{}.{}", v.node, v.field))
            .collect::<Vec<_>>()
            .join(", ")
    };
    eprintln!(
        "{role}: the FMU {} (inputs {}; outputs {})",
        path.display(),
        names(inputs),
        names(outputs)
    );
}

/// The FMU's variables that are fields of the role's messages.
/// A mapping file beside the FMU (`PATH.fmu.toml`): FMU variable names to
/// message fields, for FMUs whose names differ from the contract's:
///
/// ```toml
/// [names]
/// lat_error = "sep_lat_ft"        # an input: a field of the message the role reads
/// delta_c = "rudder_cmd_deg"      # an output: a field of the role's message
/// ```
pub fn names_file(fmu: &Path) -> Result<std::collections::BTreeMap<String, String>, String> {
    let mut f = fmu.as_os_str().to_owned();
    f.push(".toml");
    let file = PathBuf::from(f);
    if !file.exists() {
        return Ok(Default::default());
    }
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Names {
        names: std::collections::BTreeMap<String, String>,
    }
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
    let n: Names =
        toml::from_str(&text).map_err(|e| format!("{}: {}", file.display(), e.message()))?;
    Ok(n.names)
}

/// The FMU's inputs and outputs that are fields of the messages node `role`
/// reads (`ups`, its upstreams) and makes.
fn map_variables(
    role: &'static str,
    ups: &[&'static str],
    d: &Description,
    names: &std::collections::BTreeMap<String, String>,
) -> (Vec<Mapped>, Vec<Mapped>) {
    let field_of = |node: &str, name: &str| -> Option<&'static str> {
        probe(kind_of(node))
            .map(|m| fields_of(&m))
            .unwrap_or_default()
            .into_iter()
            .map(|(f, _)| f)
            .find(|f| *f == name)
    };
    // Its own ship's upstreams first: a bare name is theirs.
    let mut order: Vec<usize> = (0..ups.len()).collect();
    order.sort_by_key(|&j| key_of(ups[j]) != key_of(role));
    let mut inputs = vec![];
    let mut outputs = vec![];
    for (name, vr, causality) in &d.variables {
        let name = names.get(name).map_or(name.as_str(), |s| s.as_str());
        match causality.as_str() {
            "input" => {
                let found = order.iter().find_map(|&j| {
                    let up = ups[j];
                    let bare = name.strip_prefix(&format!("{up}.")).unwrap_or(name);
                    field_of(up, bare).map(|f| (j, up, f))
                });
                if let Some((up, node, field)) = found {
                    inputs.push(Mapped {
                        vr: *vr,
                        node,
                        up,
                        field,
                    });
                }
            }
            "output" => {
                let bare = [format!("{role}."), format!("{}.", kind_of(role))]
                    .iter()
                    .find_map(|p| name.strip_prefix(p.as_str()))
                    .unwrap_or(name);
                if let Some(field) = field_of(role, bare) {
                    outputs.push(Mapped {
                        vr: *vr,
                        node: role,
                        up: 0,
                        field,
                    });
                }
            }
            _ => {}
        }
    }
    (inputs, outputs)
}

/// The node types an FMU can stand in for, one per kind (the node host
/// drives any [`unrep_sim::ships::ShipNode`]): their input is the
/// upstreams' messages as they came.
macro_rules! role {
    ($ty:ident, $name:literal, $output:ty, $variant:ident) => {
        #[doc = concat!("An FMU as a ship's ", $name, " node.")]
        #[derive(Debug)]
        pub struct $ty(pub FmuNode);

        impl $ty {
            /// The FMU at `path` as node `node` (a `", $name, "`) of `s`.
            pub fn load(
                node: &'static str,
                path: &Path,
                s: &ResolvedScenario,
            ) -> Result<$ty, String> {
                FmuNode::load(node, path, s).map($ty)
            }
        }

        impl unrep_msgs::Node for $ty {
            const NAME: &'static str = $name;
            type Input = Vec<Msg>;
            type Output = $output;
            fn step(&mut self, t: SimTime, msgs: &Vec<Msg>) -> Result<$output, NodeError> {
                match self.0.step_msg(t, msgs)? {
                    Msg::$variant(m) => Ok(m),
                    _ => Err(NodeError::new(
                        $name,
                        t,
                        "the FMU gave another node's message",
                    )),
                }
            }
        }

        impl unrep_sim::ships::ShipNode for $ty {
            fn input(&self, msgs: &[Msg], input: &mut Vec<Msg>) {
                input.clear();
                input.extend_from_slice(msgs);
            }
        }

        /// The FMU's own serialised state, where it can give one; an FMU
        /// that cannot is not restored (a restart fails the run).
        impl unrep_msgs::Snapshot for $ty {
            fn save(&self) -> serde_json::Value {
                self.0.save()
            }
            fn restore(&mut self, v: &serde_json::Value) -> Result<(), unrep_msgs::SnapshotError> {
                self.0
                    .restore(v)
                    .map_err(|reason| unrep_msgs::SnapshotError {
                        node: $name,
                        reason,
                    })
            }
        }
    };
}

role!(FmuPlant, "plant", unrep_msgs::ShipState, Plant);
role!(
    FmuDisturbance,
    "disturbance",
    unrep_msgs::Disturbance,
    Disturbance
);
role!(FmuSensor, "sensor", unrep_msgs::Measurement, Sensor);
role!(FmuController, "controller", unrep_msgs::Command, Controller);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unpacked_fmus_of_dead_processes_are_swept_and_live_ones_kept() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let make = |pid: u32| {
            tempfile::Builder::new()
                .prefix(&format!("{UNPACKED_PREFIX}{pid}-"))
                .tempdir()
                .unwrap()
                .keep()
        };
        let (gone, mine) = (make(dead), make(std::process::id()));
        std::fs::write(gone.join("modelDescription.xml"), "x").unwrap();
        sweep_stale_unpacked();
        let (gone_exists, mine_exists) = (gone.exists(), mine.exists());
        let _ = std::fs::remove_dir_all(&gone);
        std::fs::remove_dir_all(&mine).unwrap();
        assert!(
            !gone_exists,
            "{} (pid {dead} has exited) was left",
            gone.display()
        );
        assert!(
            mine_exists,
            "this process's own {} was removed",
            mine.display()
        );
    }

    #[test]
    fn variables_map_to_fields_by_name_or_through_the_names_file() {
        let xml = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{g}">
  <CoSimulation modelIdentifier="m"/>
  <DefaultExperiment stepSize="0.05"/>
  <ModelVariables>
    <ScalarVariable name="sensor.sep_long_ft" valueReference="1" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="lat_error" valueReference="2" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="yaw_rate_rad_s" valueReference="3" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="delta_c" valueReference="4" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="torque_cmd_lbf_ft" valueReference="5" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="unrelated" valueReference="6" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;
        let d = describe(xml, Path::new("m.fmu")).unwrap();
        assert_eq!(d.model_identifier, "m");
        assert_eq!(d.step_size_s, Some(0.05));
        let names = [
            ("lat_error".to_string(), "sep_lat_ft".to_string()),
            ("delta_c".to_string(), "rudder_cmd_deg".to_string()),
        ]
        .into_iter()
        .collect();
        let (inputs, outputs) = map_variables("controller", &["sensor"], &d, &names);
        let pairs = |m: &[Mapped]| {
            m.iter()
                .map(|v| (v.vr, v.node, v.field))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            pairs(&inputs),
            vec![
                (1, "sensor", "sep_long_ft"),
                (2, "sensor", "sep_lat_ft"),
                (3, "sensor", "yaw_rate_rad_s")
            ]
        );
        assert_eq!(
            pairs(&outputs),
            vec![
                (4, "controller", "rudder_cmd_deg"),
                (5, "controller", "torque_cmd_lbf_ft")
            ]
        );
        // FMI 3.0 and model exchange are refused with the reason.
        let e = describe(
            &xml.replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\""),
            Path::new("m.fmu"),
        )
        .unwrap_err();
        assert!(e.contains("only FMI 2.0"), "{e}");
    }

    #[test]
    fn file_uris_are_percent_encoded_and_read_back() {
        let p = Path::new("/tmp/a dir/résumé");
        let uri = file_uri(p);
        assert_eq!(uri, "file:///tmp/a%20dir/r%C3%A9sum%C3%A9");
        assert_eq!(crate::uri_path(&uri).unwrap(), p);
        assert_eq!(crate::uri_path("file:/x/y").unwrap(), Path::new("/x/y"));
        assert_eq!(
            crate::uri_path("file://localhost/x").unwrap(),
            Path::new("/x")
        );
    }
}
