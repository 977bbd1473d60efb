//! motodyn's vehicle as an FMI 2.0 co-simulation FMU (`docs/fmu.md`).
//!
//! The binary (this crate's `cdylib`, packed as `binaries/<platform>/motodyn.so` by
//! `motodyn export-fmu`) exports the FMI 2.0 functions with their standard names. At
//! `fmi2Instantiate` it reads the scenario the FMU carries (`resources/scenario.toml`) and
//! rebuilds the variable table of [`description`] from it; the vehicle itself is
//! [`motodyn::cosim::CoSimulation`], stepped by `fmi2DoStep` with motodyn's own solver.
//!
//! No panic crosses the C interface: every function runs under `catch_unwind`, and every
//! error (a bad input, a parameter the scenario refuses, a solver failure) is logged through
//! the importer's logger with motodyn's message and returned as `fmi2Error` (a null instance
//! from `fmi2Instantiate`).

pub mod description;
pub mod state;

use description::{RealVar, Variables};
use motodyn::cosim::{override_text, CoInputs, CoSimulation, ParamValue};
use motodyn::scenario::{self, Scenario};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// `fmi2Status`.
pub type Fmi2Status = c_int;
/// `fmi2OK`.
pub const FMI2_OK: Fmi2Status = 0;
/// `fmi2Warning`.
pub const FMI2_WARNING: Fmi2Status = 1;
/// `fmi2Discard`.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// `fmi2Error`.
pub const FMI2_ERROR: Fmi2Status = 3;
/// `fmi2Fatal`.
pub const FMI2_FATAL: Fmi2Status = 4;
/// `fmi2CoSimulation` of `fmi2Type`.
pub const FMI2_CO_SIMULATION: c_int = 1;

/// `fmi2CallbackLogger` (C-variadic: the message is a printf format).
pub type Logger = Option<
    unsafe extern "C" fn(
        env: *mut c_void,
        instance: *const c_char,
        status: Fmi2Status,
        category: *const c_char,
        message: *const c_char,
        ...
    ),
>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    /// Logger.
    pub logger: Logger,
    /// `allocateMemory` (not used: the FMU allocates with Rust's allocator).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (not used).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (not used: `fmi2DoStep` returns when the step is done).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    /// The importer's environment, passed back to the logger.
    pub component_environment: *mut c_void,
}

/// Where an instance is in the FMI 2.0 co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
    Failed,
}

impl Phase {
    const ALL: [Phase; 5] = [
        Phase::Instantiated,
        Phase::Initialization,
        Phase::Stepping,
        Phase::Terminated,
        Phase::Failed,
    ];

    /// Its code in a serialised state.
    fn code(self) -> u8 {
        Self::ALL.iter().position(|&p| p == self).expect("a phase") as u8
    }
}

/// What of an instance the importer's calls change — and so what an FMU state holds and
/// `fmi2SetFMUstate` puts back (the co-simulation whole, so that getting and setting cost a
/// copy, not a rebuild).
#[derive(Debug, Clone)]
struct Live {
    /// Current parameter values, and whether the importer set each.
    params: Vec<(ParamValue, bool)>,
    inputs: CoInputs,
    tolerance: Option<f64>,
    start_time: f64,
    sim: CoSimulation,
    /// Parameters changed since `sim` was built.
    dirty: bool,
    phase: Phase,
}

/// An FMU state (`fmi2FMUstate`): the instance's [`Live`] part and the FMU it belongs to.
#[derive(Debug, Clone)]
struct Snapshot {
    guid: String,
    live: Live,
}

/// One FMU instance.
pub struct Instance {
    name: CString,
    logger: Logger,
    env: *mut c_void,
    logging_on: bool,
    scenario_text: String,
    vars: Variables,
    live: Live,
    /// The last error message (for tests and for `fmi2GetStringStatus`).
    pub last_error: Option<String>,
}

impl Instance {
    /// An instance of the FMU whose scenario is `scenario_text`.
    pub fn new(name: &str, scenario_text: &str) -> Result<Self, String> {
        let sc = scenario::parse(scenario_text, &[])
            .map_err(|e| format!("resources/{}: {e}", description::SCENARIO_RESOURCE))?;
        let vars = Variables::of(&sc).map_err(|e| e.to_string())?;
        let sim = CoSimulation::new(&sc).map_err(|e| e.to_string())?;
        Ok(Self {
            name: CString::new(name.replace('\0', " ")).unwrap_or_default(),
            logger: None,
            env: std::ptr::null_mut(),
            logging_on: false,
            scenario_text: scenario_text.to_string(),
            live: Live {
                params: vars
                    .interface
                    .parameters
                    .iter()
                    .map(|(_, v)| (v.clone(), false))
                    .collect(),
                inputs: vars.interface.input_start,
                tolerance: None,
                start_time: 0.0,
                sim,
                dirty: false,
                phase: Phase::Instantiated,
            },
            vars,
            last_error: None,
        })
    }

    fn log(&self, status: Fmi2Status, category: &str, message: &str) {
        if let Some(logger) = self.logger {
            // the message is the logger's printf format: a literal % is written %%
            let msg =
                CString::new(message.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
            let cat = CString::new(category).unwrap_or_default();
            // SAFETY: the importer's logger, called as FMI 2.0 specifies, with C strings
            // that outlive the call
            unsafe {
                logger(
                    self.env,
                    self.name.as_ptr(),
                    status,
                    cat.as_ptr(),
                    msg.as_ptr(),
                )
            };
        }
    }

    /// Log `message` as an error and remember it.
    fn error(&mut self, message: String) -> Fmi2Status {
        self.log(FMI2_ERROR, "logStatusError", &message);
        self.last_error = Some(message);
        FMI2_ERROR
    }

    /// The scenario with the parameters the importer set, and the vehicle built from it.
    fn rebuild(&mut self) -> Result<(), String> {
        let l = &self.live;
        self.live.sim = self.build_sim(&l.params, l.tolerance, l.start_time, l.inputs)?;
        self.live.dirty = false;
        Ok(())
    }

    /// The co-simulation of the FMU's scenario with `params` (those set override it), the
    /// experiment's tolerance (unless `run.rtol` is set) and start time, and `inputs`.
    fn build_sim(
        &self,
        params: &[(ParamValue, bool)],
        tolerance: Option<f64>,
        start_time: f64,
        inputs: CoInputs,
    ) -> Result<CoSimulation, String> {
        let names = &self.vars.interface.parameters;
        let overrides: Vec<String> = names
            .iter()
            .zip(params)
            .filter(|(_, (_, set))| *set)
            .map(|((k, _), (v, _))| override_text(k, v))
            .collect();
        let sc: Scenario = scenario::parse(&self.scenario_text, &overrides)
            .map_err(|e| format!("parameters: {e}"))?;
        let mut sim = CoSimulation::new(&sc).map_err(|e| e.to_string())?;
        let rtol_set = names
            .iter()
            .zip(params)
            .any(|((k, _), (_, set))| k == "run.rtol" && *set);
        if let (Some(tol), false) = (tolerance, rtol_set) {
            sim.set_rtol(tol)?;
        }
        sim.set_start_time(start_time)?;
        sim.set_inputs(inputs)?;
        Ok(sim)
    }

    /// The instance's state, to put back later.
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            guid: description::guid(&self.scenario_text),
            live: self.live.clone(),
        }
    }

    /// Put `s` back (a state of this FMU, checked by its GUID).
    fn put_back(&mut self, s: &Snapshot) -> Result<(), String> {
        let ours = description::guid(&self.scenario_text);
        if s.guid != ours {
            return Err(format!(
                "the state is of the FMU {}, this instance is of {ours}",
                s.guid
            ));
        }
        self.live.clone_from(&s.live);
        Ok(())
    }

    /// A state from its bytes ([`state::decode`]): the FMU's GUID and the list of its
    /// parameters must be this instance's; the vehicle is rebuilt from the parameters and the
    /// co-simulation's state restored onto it.
    fn snapshot_from_bytes(&self, bytes: &[u8]) -> Result<Snapshot, String> {
        let saved = state::decode(bytes)?;
        let ours = description::guid(&self.scenario_text);
        if saved.guid != ours {
            return Err(format!(
                "the state was saved by the FMU {}, this one is {ours}",
                saved.guid
            ));
        }
        let phase = *Phase::ALL
            .get(saved.phase as usize)
            .ok_or_else(|| format!("phase {}: expected 0 to 4", saved.phase))?;
        let names = &self.vars.interface.parameters;
        if saved.params.len() != names.len() {
            return Err(format!(
                "{} parameters in the state, {} in this FMU",
                saved.params.len(),
                names.len()
            ));
        }
        for ((k, ours), (theirs, _)) in names.iter().zip(&saved.params) {
            if std::mem::discriminant(ours) != std::mem::discriminant(theirs) {
                return Err(format!("{k}: a Real and an Integer parameter"));
            }
        }
        let mut sim = self.build_sim(
            &saved.params,
            saved.tolerance,
            saved.start_time,
            saved.inputs,
        )?;
        sim.restore(&saved.co)?;
        Ok(Snapshot {
            guid: saved.guid,
            live: Live {
                params: saved.params,
                inputs: saved.inputs,
                tolerance: saved.tolerance,
                start_time: saved.start_time,
                sim,
                dirty: saved.dirty,
                phase,
            },
        })
    }

    fn get_real(&mut self, vr: c_uint) -> Result<f64, String> {
        match self.vars.reals.get(vr as usize).copied() {
            Some(RealVar::Input(i)) => Ok(self.live.inputs.to_array()[i]),
            Some(RealVar::Output(i)) => {
                if self.live.dirty && self.live.phase != Phase::Stepping {
                    self.rebuild()?;
                }
                Ok(self.vars.interface.outputs[i]
                    .source
                    .value(self.live.sim.now()))
            }
            Some(RealVar::Parameter(i)) => match self.live.params[i].0 {
                ParamValue::Real(x) => Ok(x),
                ParamValue::Integer(_) => unreachable!("a Real parameter"),
            },
            None => Err(format!(
                "Real value reference {vr}: there are {} Real variables (0 to {})",
                self.vars.reals.len(),
                self.vars.reals.len().saturating_sub(1)
            )),
        }
    }

    fn set_real(&mut self, vr: c_uint, v: f64) -> Result<(), String> {
        match self.vars.reals.get(vr as usize) {
            Some(RealVar::Input(i)) => {
                // checked whole (the gear against the gearbox) before anything is held
                let mut next = self.live.inputs;
                next.set(*i, v)?;
                let next = self.live.sim.checked(next)?;
                if self.live.phase == Phase::Stepping {
                    self.live.sim.set_inputs(next)?;
                }
                self.live.inputs = next;
                Ok(())
            }
            Some(RealVar::Output(i)) => Err(format!(
                "{} is an output: it cannot be set",
                self.vars.interface.outputs[*i].name
            )),
            Some(RealVar::Parameter(i)) => {
                self.settable(*i)?;
                self.live.params[*i] = (ParamValue::Real(v), true);
                self.live.dirty = true;
                Ok(())
            }
            None => Err(format!(
                "Real value reference {vr}: there are {} Real variables",
                self.vars.reals.len()
            )),
        }
    }

    fn settable(&self, i: usize) -> Result<(), String> {
        match self.live.phase {
            Phase::Instantiated | Phase::Initialization => Ok(()),
            _ => Err(format!(
                "{} is a fixed parameter: it is set before fmi2ExitInitializationMode",
                self.vars.interface.parameters[i].0
            )),
        }
    }

    fn integer_index(&self, vr: c_uint) -> Result<usize, String> {
        self.vars.integers.get(vr as usize).copied().ok_or_else(|| {
            format!(
                "Integer value reference {vr}: there are {} Integer variables",
                self.vars.integers.len()
            )
        })
    }
}

/// The instance behind a component pointer.
///
/// # Safety
/// `c` is null or a pointer returned by [`fmi2Instantiate`] and not yet freed.
unsafe fn instance<'a>(c: *mut c_void) -> Option<&'a mut Instance> {
    (c as *mut Instance).as_mut()
}

/// Run `f` on the instance `c`: null and panics become `fmi2Error`.
fn with(c: *mut c_void, what: &str, f: impl FnOnce(&mut Instance) -> Fmi2Status) -> Fmi2Status {
    // SAFETY: the importer passes back the pointer fmi2Instantiate returned
    let Some(inst) = (unsafe { instance(c) }) else {
        return FMI2_ERROR;
    };
    let ptr: *mut Instance = inst;
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(s) => s,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            // SAFETY: the same instance; the closure that borrowed it has unwound
            let inst = unsafe { &mut *ptr };
            inst.live.phase = Phase::Failed;
            inst.error(format!("{what}: internal error (a bug in motodyn: {msg})"))
        }
    }
}

/// The instance's phase must be one of `ok` for `what`.
fn require(inst: &mut Instance, what: &str, ok: &[Phase]) -> Result<(), Fmi2Status> {
    if ok.contains(&inst.live.phase) {
        Ok(())
    } else {
        let msg = match inst.live.phase {
            Phase::Failed => {
                format!("{what}: the instance failed earlier (call fmi2Reset or free it)")
            }
            p => format!("{what}: not allowed in the {p:?} state"),
        };
        Err(inst.error(msg))
    }
}

/// The directory of a `file:` URI (`file:///tmp/x/resources`, `file:/tmp/x/resources/`).
fn file_uri_path(uri: &str) -> Result<PathBuf, String> {
    let rest = if let Some(r) = uri.strip_prefix("file://") {
        r.strip_prefix("localhost").unwrap_or(r)
    } else if let Some(r) = uri.strip_prefix("file:") {
        r
    } else {
        return Err(format!("resource location {uri:?}: expected a file: URI"));
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    let mut path = String::from_utf8(out)
        .map_err(|_| format!("resource location {uri:?}: not UTF-8 once decoded"))?;
    // file:///C:/dir on Windows
    if cfg!(windows) && path.len() > 2 && path.as_bytes()[0] == b'/' && path.as_bytes()[2] == b':' {
        path.remove(0);
    }
    Ok(PathBuf::from(path))
}

/// A C string as `&str` (`None` for null or invalid UTF-8).
///
/// # Safety
/// `s` is null or a NUL-terminated string valid for the call.
unsafe fn text<'a>(s: *const c_char) -> Option<&'a str> {
    if s.is_null() {
        None
    } else {
        CStr::from_ptr(s).to_str().ok()
    }
}

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: reads `resources/scenario.toml` under `resource_location`.
///
/// # Safety
/// The arguments are as FMI 2.0 specifies: C strings or null, `functions` null or valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let res = catch_unwind(AssertUnwindSafe(|| {
        let name = text(instance_name).unwrap_or("motodyn").to_string();
        let (logger, env) = match functions.as_ref() {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        let fail = |msg: String| {
            if let Some(l) = logger {
                let n = CString::new(name.replace('\0', " ")).unwrap_or_default();
                let m = CString::new(msg.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
                l(
                    env,
                    n.as_ptr(),
                    FMI2_ERROR,
                    c"logStatusError".as_ptr(),
                    m.as_ptr(),
                );
            }
            std::ptr::null_mut::<c_void>()
        };
        if fmu_type != FMI2_CO_SIMULATION {
            return fail(format!(
                "fmuType = {fmu_type}: this FMU is for co-simulation only (fmi2CoSimulation = 1)"
            ));
        }
        let Some(loc) = text(resource_location) else {
            return fail("no resource location: the FMU reads its scenario from resources/".into());
        };
        let dir = match file_uri_path(loc) {
            Ok(d) => d,
            Err(e) => return fail(e),
        };
        let file = dir.join(description::SCENARIO_RESOURCE);
        let scenario_text = match std::fs::read_to_string(&file) {
            Ok(t) => t,
            Err(e) => return fail(format!("{}: cannot read: {e}", file.display())),
        };
        let ours = description::guid(&scenario_text);
        match text(fmu_guid) {
            Some(g) if g == ours => {}
            g => {
                return fail(format!(
                    "GUID {:?} does not match this FMU's {ours} (modelDescription.xml and resources/{} come from different exports)",
                    g.unwrap_or("(null)"),
                    description::SCENARIO_RESOURCE
                ))
            }
        }
        match Instance::new(&name, &scenario_text) {
            Ok(mut inst) => {
                inst.logger = logger;
                inst.env = env;
                inst.logging_on = logging_on != 0;
                Box::into_raw(Box::new(inst)) as *mut c_void
            }
            Err(e) => fail(e),
        }
    }));
    res.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is null or an instance from [`fmi2Instantiate`], not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(c as *mut Instance))));
    }
}

/// `fmi2SetDebugLogging`.
#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Fmi2Status {
    with(c, "fmi2SetDebugLogging", |inst| {
        inst.logging_on = logging_on != 0;
        FMI2_OK
    })
}

/// `fmi2SetupExperiment`: the tolerance (if defined) is the solver's relative tolerance
/// unless the parameter `run.rtol` is set; the start time is where the run starts.
#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    tolerance_defined: c_int,
    tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Fmi2Status {
    with(c, "fmi2SetupExperiment", |inst| {
        if let Err(s) = require(inst, "fmi2SetupExperiment", &[Phase::Instantiated]) {
            return s;
        }
        if !start_time.is_finite() {
            return inst.error(format!("start time {start_time} s: expected a finite time"));
        }
        if tolerance_defined != 0 {
            match motodyn::cosim::checked_rtol(tolerance) {
                Ok(rtol) => inst.live.tolerance = Some(rtol),
                Err(e) => return inst.error(e),
            }
        }
        inst.live.start_time = start_time;
        inst.live.dirty = true;
        FMI2_OK
    })
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2EnterInitializationMode", |inst| {
        if let Err(s) = require(inst, "fmi2EnterInitializationMode", &[Phase::Instantiated]) {
            return s;
        }
        inst.live.phase = Phase::Initialization;
        FMI2_OK
    })
}

/// `fmi2ExitInitializationMode`: the vehicle is built from the scenario with the
/// parameters set (a value the scenario refuses is an error naming its key).
#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2ExitInitializationMode", |inst| {
        if let Err(s) = require(inst, "fmi2ExitInitializationMode", &[Phase::Initialization]) {
            return s;
        }
        if let Err(e) = inst.rebuild() {
            return inst.error(e);
        }
        inst.live.phase = Phase::Stepping;
        FMI2_OK
    })
}

/// `fmi2Terminate`.
#[no_mangle]
pub extern "C" fn fmi2Terminate(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2Terminate", |inst| {
        if let Err(s) = require(inst, "fmi2Terminate", &[Phase::Stepping]) {
            return s;
        }
        inst.live.phase = Phase::Terminated;
        FMI2_OK
    })
}

/// `fmi2Reset`: back to the instantiated state with the start values.
#[no_mangle]
pub extern "C" fn fmi2Reset(c: *mut c_void) -> Fmi2Status {
    with(c, "fmi2Reset", |inst| {
        match Instance::new(inst.name.to_str().unwrap_or("motodyn"), &inst.scenario_text) {
            Ok(mut fresh) => {
                fresh.logger = inst.logger;
                fresh.env = inst.env;
                fresh.logging_on = inst.logging_on;
                fresh.name = inst.name.clone();
                *inst = fresh;
                FMI2_OK
            }
            Err(e) => inst.error(e),
        }
    })
}

/// The value references and values of a get or set call as slices (empty when `n` is 0).
///
/// # Safety
/// `p` points to `n` valid values (or `n` is 0).
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

/// # Safety
/// `p` points to `n` writable values (or `n` is 0).
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

/// `fmi2GetReal`.
///
/// # Safety
/// `vr` holds `nvr` value references and `value` room for `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetReal", |inst| {
        let (Some(vr), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
            return inst.error("fmi2GetReal: null array".into());
        };
        for (r, o) in vr.iter().zip(out.iter_mut()) {
            match inst.get_real(*r) {
                Ok(v) => *o = v,
                Err(e) => return inst.error(format!("fmi2GetReal: {e}")),
            }
        }
        FMI2_OK
    })
}

/// `fmi2SetReal`: inputs (checked against their ranges) at any time, parameters before
/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// `vr` and `value` hold `nvr` entries.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    with(c, "fmi2SetReal", |inst| {
        let (Some(vr), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
            return inst.error("fmi2SetReal: null array".into());
        };
        if let Err(s) = require(
            inst,
            "fmi2SetReal",
            &[Phase::Instantiated, Phase::Initialization, Phase::Stepping],
        ) {
            return s;
        }
        for (r, v) in vr.iter().zip(vals) {
            if let Err(e) = inst.set_real(*r, *v) {
                return inst.error(format!("fmi2SetReal: {e}"));
            }
        }
        FMI2_OK
    })
}

/// `fmi2GetInteger`: the integer parameters.
///
/// # Safety
/// As [`fmi2GetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    with(c, "fmi2GetInteger", |inst| {
        let (Some(vr), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
            return inst.error("fmi2GetInteger: null array".into());
        };
        for (r, o) in vr.iter().zip(out.iter_mut()) {
            match inst.integer_index(*r) {
                Ok(i) => match inst.live.params[i].0 {
                    ParamValue::Integer(x) => {
                        *o = x.clamp(c_int::MIN as i64, c_int::MAX as i64) as c_int
                    }
                    ParamValue::Real(_) => unreachable!("an Integer parameter"),
                },
                Err(e) => return inst.error(format!("fmi2GetInteger: {e}")),
            }
        }
        FMI2_OK
    })
}

/// `fmi2SetInteger`: the integer parameters, before `fmi2ExitInitializationMode`.
///
/// # Safety
/// As [`fmi2SetReal`].
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    with(c, "fmi2SetInteger", |inst| {
        let (Some(vr), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
            return inst.error("fmi2SetInteger: null array".into());
        };
        for (r, v) in vr.iter().zip(vals) {
            let res = inst.integer_index(*r).and_then(|i| {
                inst.settable(i)?;
                inst.live.params[i] = (ParamValue::Integer(*v as i64), true);
                inst.live.dirty = true;
                Ok(())
            });
            if let Err(e) = res {
                return inst.error(format!("fmi2SetInteger: {e}"));
            }
        }
        FMI2_OK
    })
}

/// `fmi2GetBoolean`: there are no Boolean variables.
#[no_mangle]
pub extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *mut c_int,
) -> Fmi2Status {
    none_of(c, "fmi2GetBoolean", "Boolean", nvr)
}

/// `fmi2SetBoolean`: there are no Boolean variables.
#[no_mangle]
pub extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *const c_int,
) -> Fmi2Status {
    none_of(c, "fmi2SetBoolean", "Boolean", nvr)
}

/// `fmi2GetString`: there are no String variables.
#[no_mangle]
pub extern "C" fn fmi2GetString(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *mut *const c_char,
) -> Fmi2Status {
    none_of(c, "fmi2GetString", "String", nvr)
}

/// `fmi2SetString`: there are no String variables.
#[no_mangle]
pub extern "C" fn fmi2SetString(
    c: *mut c_void,
    _vr: *const c_uint,
    nvr: usize,
    _value: *const *const c_char,
) -> Fmi2Status {
    none_of(c, "fmi2SetString", "String", nvr)
}

fn none_of(c: *mut c_void, what: &str, kind: &str, nvr: usize) -> Fmi2Status {
    with(c, what, |inst| {
        if nvr == 0 {
            FMI2_OK
        } else {
            inst.error(format!("{what}: this FMU has no {kind} variables"))
        }
    })
}

fn unsupported(c: *mut c_void, what: &str, why: &str) -> Fmi2Status {
    with(c, what, |inst| {
        inst.error(format!("{what}: not supported ({why})"))
    })
}

/// `fmi2GetFMUstate`: a copy of the instance (parameters, inputs, phase, the co-simulation's
/// state), into `*state` if it holds one this FMU returned, else newly allocated.
///
/// # Safety
/// `state` is null or points to an `fmi2FMUstate` that is null or one this FMU returned and
/// has not freed.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Fmi2Status {
    with(c, "fmi2GetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2GetFMUstate: no place for the state (null)".into());
        }
        let snap = inst.snapshot();
        // SAFETY: checked non-null; the importer's storage
        let slot = unsafe { &mut *state };
        match unsafe { (*slot as *mut Snapshot).as_mut() } {
            Some(old) => *old = snap,
            None => *slot = Box::into_raw(Box::new(snap)) as *mut c_void,
        }
        FMI2_OK
    })
}

/// `fmi2SetFMUstate`: the instance as it was when `state` was taken (also after a failed
/// step: the importer rolls back to a state before it).
///
/// # Safety
/// `state` is null or a state this FMU returned and has not freed.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> Fmi2Status {
    with(c, "fmi2SetFMUstate", |inst| {
        // SAFETY: a state from fmi2GetFMUstate or fmi2DeSerializeFMUstate, or null
        let Some(snap) = (unsafe { (state as *const Snapshot).as_ref() }) else {
            return inst.error("fmi2SetFMUstate: no state (null)".into());
        };
        match inst.put_back(snap) {
            Ok(()) => FMI2_OK,
            Err(e) => inst.error(format!("fmi2SetFMUstate: {e}")),
        }
    })
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to null (a null state is nothing to free).
///
/// # Safety
/// `state` is null or points to an `fmi2FMUstate` that is null or one this FMU returned and
/// has not freed.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Fmi2Status {
    with(c, "fmi2FreeFMUstate", |_| {
        if !state.is_null() {
            // SAFETY: checked non-null; the state is this FMU's box, freed once
            unsafe {
                if !(*state).is_null() {
                    drop(Box::from_raw(*state as *mut Snapshot));
                }
                *state = std::ptr::null_mut();
            }
        }
        FMI2_OK
    })
}

/// The bytes of `state` ([`state::encode`]).
///
/// # Safety
/// `state` is null or a state this FMU returned and has not freed.
unsafe fn bytes_of(state: *mut c_void) -> Option<Vec<u8>> {
    let snap = (state as *const Snapshot).as_ref()?;
    let l = &snap.live;
    Some(state::encode(&state::Saved {
        guid: snap.guid.clone(),
        phase: l.phase.code(),
        dirty: l.dirty,
        tolerance: l.tolerance,
        start_time: l.start_time,
        params: l.params.clone(),
        inputs: l.inputs,
        co: l.sim.save(),
    }))
}

/// `fmi2SerializedFMUstateSize`: the number of bytes of `state` serialised.
///
/// # Safety
/// `state` is null or a state this FMU returned and has not freed; `size` null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", |inst| {
        if size.is_null() {
            return inst.error("fmi2SerializedFMUstateSize: no place for the size (null)".into());
        }
        // SAFETY: the importer's state, or null
        match unsafe { bytes_of(state) } {
            Some(b) => {
                // SAFETY: checked non-null; the importer's storage
                unsafe { *size = b.len() };
                FMI2_OK
            }
            None => inst.error("fmi2SerializedFMUstateSize: no state (null)".into()),
        }
    })
}

/// `fmi2SerializeFMUstate`: `state` as bytes (`docs/fmu.md`) into `bytes`, which holds `size`
/// (as `fmi2SerializedFMUstateSize` gave).
///
/// # Safety
/// `state` is null or a state this FMU returned and has not freed; `bytes` null or writable
/// for `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    state: *mut c_void,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    with(c, "fmi2SerializeFMUstate", |inst| {
        // SAFETY: the importer's state, or null
        let Some(b) = (unsafe { bytes_of(state) }) else {
            return inst.error("fmi2SerializeFMUstate: no state (null)".into());
        };
        if bytes.is_null() || size < b.len() {
            return inst.error(format!(
                "fmi2SerializeFMUstate: room for {size} bytes{}: the state takes {} (fmi2SerializedFMUstateSize)",
                if bytes.is_null() { " at null" } else { "" },
                b.len()
            ));
        }
        // SAFETY: checked non-null and at least b.len() bytes long
        unsafe { std::ptr::copy_nonoverlapping(b.as_ptr(), bytes as *mut u8, b.len()) };
        FMI2_OK
    })
}

/// `fmi2DeSerializeFMUstate`: a state from the bytes `fmi2SerializeFMUstate` wrote (by this
/// FMU, in this or another process), into `*state` as `fmi2GetFMUstate` does.
///
/// # Safety
/// `bytes` is null or readable for `size` bytes; `state` as for [`fmi2GetFMUstate`].
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    bytes: *const c_char,
    size: usize,
    state: *mut *mut c_void,
) -> Fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", |inst| {
        if bytes.is_null() || state.is_null() {
            return inst.error(
                "fmi2DeSerializeFMUstate: no bytes or no place for the state (null)".into(),
            );
        }
        // SAFETY: checked non-null, readable for size bytes as the importer says
        let data = unsafe { std::slice::from_raw_parts(bytes as *const u8, size) };
        let snap = match inst.snapshot_from_bytes(data) {
            Ok(s) => s,
            Err(e) => return inst.error(format!("fmi2DeSerializeFMUstate: {e}")),
        };
        // SAFETY: checked non-null; the importer's storage
        let slot = unsafe { &mut *state };
        match unsafe { (*slot as *mut Snapshot).as_mut() } {
            Some(old) => *old = snap,
            None => *slot = Box::into_raw(Box::new(snap)) as *mut c_void,
        }
        FMI2_OK
    })
}

/// `fmi2GetDirectionalDerivative`: not supported.
#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _unknown: *const c_uint,
    _n_unknown: usize,
    _known: *const c_uint,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetDirectionalDerivative",
        "providesDirectionalDerivative is false",
    )
}

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs = false`: inputs are
/// held over each step).
#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2SetRealInputDerivatives",
        "canInterpolateInputs is false: inputs are held over each step",
    )
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder = 0`).
#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetRealOutputDerivatives",
        "maxOutputDerivativeOrder is 0",
    )
}

/// `fmi2DoStep`: integrate from `t` to `t + h` with the inputs held; returns when done.
#[no_mangle]
pub extern "C" fn fmi2DoStep(c: *mut c_void, t: f64, h: f64, _no_set_prior: c_int) -> Fmi2Status {
    with(c, "fmi2DoStep", |inst| {
        if let Err(s) = require(inst, "fmi2DoStep", &[Phase::Stepping]) {
            return s;
        }
        let now = inst.live.sim.time();
        if !(t.is_finite() && (t - now).abs() <= 1e-9 * now.abs().max(1.0)) {
            return inst.error(format!(
                "fmi2DoStep at t = {t} s: the FMU is at t = {now} s (communication points follow each other)"
            ));
        }
        if !(h.is_finite() && h > 0.0) {
            return inst.error(format!(
                "fmi2DoStep: communication step {h} s: expected a step > 0"
            ));
        }
        match inst.live.sim.step(h) {
            Ok(()) => FMI2_OK,
            Err(e) => {
                inst.live.phase = Phase::Failed;
                inst.error(format!("fmi2DoStep from t = {t} s: {e}"))
            }
        }
    })
}

/// `fmi2CancelStep`: not supported (`fmi2DoStep` is synchronous).
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: *mut c_void) -> Fmi2Status {
    unsupported(
        c,
        "fmi2CancelStep",
        "fmi2DoStep returns when the step is done",
    )
}

/// `fmi2GetStatus`: `fmi2DoStepStatus` is always `fmi2OK` once a step has returned.
///
/// # Safety
/// `value` is null or points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    with(c, "fmi2GetStatus", |inst| {
        if value.is_null() || kind != 0 {
            return inst.error(format!("fmi2GetStatus: status kind {kind} not provided"));
        }
        // SAFETY: checked non-null; the importer's storage
        unsafe { *value = FMI2_OK };
        FMI2_OK
    })
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (kind 2) is the time reached.
///
/// # Safety
/// `value` is null or points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetRealStatus", |inst| {
        if value.is_null() || kind != 2 {
            return inst.error(format!(
                "fmi2GetRealStatus: status kind {kind} not provided"
            ));
        }
        // SAFETY: checked non-null
        unsafe { *value = inst.live.sim.time() };
        FMI2_OK
    })
}

/// `fmi2GetIntegerStatus`: none provided.
#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: *mut c_void,
    kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    with(c, "fmi2GetIntegerStatus", |inst| {
        inst.error(format!(
            "fmi2GetIntegerStatus: status kind {kind} not provided"
        ))
    })
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (kind 3) is false (the FMU never asks to stop).
///
/// # Safety
/// `value` is null or points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> Fmi2Status {
    with(c, "fmi2GetBooleanStatus", |inst| {
        if value.is_null() || kind != 3 {
            return inst.error(format!(
                "fmi2GetBooleanStatus: status kind {kind} not provided"
            ));
        }
        // SAFETY: checked non-null
        unsafe { *value = 0 };
        FMI2_OK
    })
}

/// `fmi2GetStringStatus`: none provided.
#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: *mut c_void,
    kind: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    with(c, "fmi2GetStringStatus", |inst| {
        inst.error(format!(
            "fmi2GetStringStatus: status kind {kind} not provided"
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_become_paths() {
        assert_eq!(
            file_uri_path("file:///tmp/a%20b/resources").unwrap(),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(
            file_uri_path("file:/tmp/x/").unwrap(),
            PathBuf::from("/tmp/x/")
        );
        assert_eq!(
            file_uri_path("file://localhost/tmp/x").unwrap(),
            PathBuf::from("/tmp/x")
        );
        assert!(file_uri_path("http://x/y").is_err());
    }
}
