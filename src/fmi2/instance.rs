//! One FMU instance: the FMI 2.0 Co-Simulation state machine, logging, the value dispatch and
//! the life cycle, all in safe Rust. [`super::api`] only converts C arguments and calls in.
//!
//! Rejected calls (illegal call sequence, bad arguments, unknown value references, setting a
//! fixed parameter after initialization, a wrong communication point, a step past `stopTime`)
//! return `fmi2Error` and leave the instance's state unchanged, so the importer may correct the
//! call. Failed computations (invalid parameters at `fmi2ExitInitializationMode`, a failed
//! physics step) move the instance to the `error` state, from which only the getters, the FMU
//! state functions, `fmi2Reset` and `fmi2FreeInstance` may be called. A caught panic moves it to
//! `fatal`, from which only `fmi2FreeInstance` is accepted.

use super::types::{Fmi2CallbackLogger, Fmi2ComponentEnvironment, Fmi2Status};
use super::variables::{start_params, OutputId, VarId};
use crate::physics::{Outputs, ParamKind, ParamValue, Params, Simulation};
use serde::{Deserialize, Serialize};
use std::ffi::CString;

/// States of the FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    Instantiated,
    InitializationMode,
    StepComplete,
    /// Never entered: `fmi2DoStep` is synchronous.
    StepInProgress,
    StepFailed,
    /// Never entered: there is no step to cancel.
    StepCanceled,
    Terminated,
    Error,
    Fatal,
}

impl Mode {
    fn bit(self) -> u16 {
        1 << (self as u16)
    }
    /// The name used in the standard's state machine.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "instantiated",
            Mode::InitializationMode => "initializationMode",
            Mode::StepComplete => "stepComplete",
            Mode::StepInProgress => "stepInProgress",
            Mode::StepFailed => "stepFailed",
            Mode::StepCanceled => "stepCanceled",
            Mode::Terminated => "terminated",
            Mode::Error => "error",
            Mode::Fatal => "fatal",
        }
    }
}

const fn mask(modes: &[Mode]) -> u16 {
    let mut m = 0;
    let mut i = 0;
    while i < modes.len() {
        m |= 1 << (modes[i] as u16);
        i += 1;
    }
    m
}

use Mode::*;
const M_SET_DEBUG_LOGGING: u16 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepInProgress,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]);
const M_RESET: u16 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]);
const M_GET: u16 = mask(&[
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
]);
const M_SET: u16 = mask(&[Instantiated, InitializationMode, StepComplete]);
const M_STATUS: u16 = mask(&[StepComplete, StepInProgress, StepFailed, Terminated]);

/// Every function that takes an instance, with its mask of allowed states (the masks of
/// modelica/Reference-FMUs `fmi2Functions.c`, restricted to Co-Simulation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func {
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Func {
    /// The C function's name.
    pub fn name(self) -> &'static str {
        match self {
            Func::SetDebugLogging => "fmi2SetDebugLogging",
            Func::SetupExperiment => "fmi2SetupExperiment",
            Func::EnterInitializationMode => "fmi2EnterInitializationMode",
            Func::ExitInitializationMode => "fmi2ExitInitializationMode",
            Func::Terminate => "fmi2Terminate",
            Func::Reset => "fmi2Reset",
            Func::GetReal => "fmi2GetReal",
            Func::GetInteger => "fmi2GetInteger",
            Func::GetBoolean => "fmi2GetBoolean",
            Func::GetString => "fmi2GetString",
            Func::SetReal => "fmi2SetReal",
            Func::SetInteger => "fmi2SetInteger",
            Func::SetBoolean => "fmi2SetBoolean",
            Func::SetString => "fmi2SetString",
            Func::GetFmuState => "fmi2GetFMUstate",
            Func::SetFmuState => "fmi2SetFMUstate",
            Func::FreeFmuState => "fmi2FreeFMUstate",
            Func::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Func::SerializeFmuState => "fmi2SerializeFMUstate",
            Func::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Func::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Func::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Func::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Func::DoStep => "fmi2DoStep",
            Func::CancelStep => "fmi2CancelStep",
            Func::GetStatus => "fmi2GetStatus",
            Func::GetRealStatus => "fmi2GetRealStatus",
            Func::GetIntegerStatus => "fmi2GetIntegerStatus",
            Func::GetBooleanStatus => "fmi2GetBooleanStatus",
            Func::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The states in which the function may be called.
    pub fn mask(self) -> u16 {
        match self {
            Func::SetDebugLogging => M_SET_DEBUG_LOGGING,
            Func::SetupExperiment | Func::EnterInitializationMode => mask(&[Instantiated]),
            Func::ExitInitializationMode => mask(&[InitializationMode]),
            Func::Terminate => mask(&[StepComplete, StepFailed]),
            Func::Reset
            | Func::GetFmuState
            | Func::SetFmuState
            | Func::FreeFmuState
            | Func::SerializedFmuStateSize
            | Func::SerializeFmuState
            | Func::DeSerializeFmuState => M_RESET,
            Func::GetReal
            | Func::GetInteger
            | Func::GetBoolean
            | Func::GetString
            | Func::GetDirectionalDerivative => M_GET,
            Func::SetReal
            | Func::SetInteger
            | Func::SetBoolean
            | Func::SetString
            | Func::SetRealInputDerivatives => M_SET,
            Func::GetRealOutputDerivatives => {
                mask(&[StepComplete, StepFailed, StepCanceled, Terminated, Error])
            }
            Func::DoStep => mask(&[StepComplete]),
            Func::CancelStep => mask(&[StepInProgress]),
            Func::GetStatus
            | Func::GetRealStatus
            | Func::GetIntegerStatus
            | Func::GetBooleanStatus
            | Func::GetStringStatus => M_STATUS,
        }
    }

    /// Whether the function may be called in `mode`.
    pub fn allowed_in(self, mode: Mode) -> bool {
        self.mask() & mode.bit() != 0
    }
}

/// Log categories declared in the model description.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogCategory {
    StatusError,
    StatusWarning,
    Events,
    All,
}

impl LogCategory {
    pub const ALL: [LogCategory; 4] = [
        LogCategory::StatusError,
        LogCategory::StatusWarning,
        LogCategory::Events,
        LogCategory::All,
    ];
    pub fn name(self) -> &'static str {
        match self {
            LogCategory::StatusError => "logStatusError",
            LogCategory::StatusWarning => "logStatusWarning",
            LogCategory::Events => "logEvents",
            LogCategory::All => "logAll",
        }
    }
    pub fn description(self) -> &'static str {
        match self {
            LogCategory::StatusError => "Calls that return fmi2Discard, fmi2Error or fmi2Fatal, with the reason (always logged)",
            LogCategory::StatusWarning => "Calls that succeed with a remark, e.g. a parameter set out of its range",
            LogCategory::Events => "Life-cycle events: instantiation, initialization, termination, reset, FMU state save/restore",
            LogCategory::All => "Every message of every category",
        }
    }
    fn index(self) -> usize {
        self as usize
    }
    /// Looks a category up by name.
    pub fn from_name(name: &str) -> Option<LogCategory> {
        LogCategory::ALL.iter().copied().find(|c| c.name() == name)
    }
}

/// The importer's logger and environment pointer.
#[derive(Clone, Copy)]
pub struct Logger {
    pub func: Fmi2CallbackLogger,
    pub env: Fmi2ComponentEnvironment,
}

/// Makes a C string from any text: interior NULs become spaces.
pub fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).unwrap_or_default()
}

impl Logger {
    /// Calls `logger(env, instanceName, status, category, "%s", message)`.
    pub fn log(&self, instance: &CString, status: Fmi2Status, category: LogCategory, msg: &str) {
        let msg = c_string(msg);
        let category = c_string(category.name());
        // SAFETY: the logger is the importer's function from fmi2Instantiate; every pointer
        // argument is a valid NUL-terminated string that outlives the call, and the format
        // "%s" consumes exactly the one string argument passed.
        unsafe {
            (self.func)(
                self.env,
                instance.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                msg.as_ptr(),
            )
        }
    }
}

/// A rejected or failed call: the status to return and the message to log.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    pub status: Fmi2Status,
    pub message: String,
}

impl Failure {
    /// An `fmi2Error`.
    pub fn error(message: impl Into<String>) -> Failure {
        Failure {
            status: Fmi2Status::Error,
            message: message.into(),
        }
    }
    /// An `fmi2Discard`.
    pub fn discard(message: impl Into<String>) -> Failure {
        Failure {
            status: Fmi2Status::Discard,
            message: message.into(),
        }
    }
}

/// What a call returns on success.
pub type CallResult<T = ()> = Result<T, Failure>;

/// Relative tolerance for comparing communication points and the stop time.
pub const TIME_REL_TOL: f64 = 1e-9;

/// `|a - b|` within `1e-9·max(1, |a|, |b|)` plus four ulps.
pub fn times_match(a: f64, b: f64) -> bool {
    let scale = 1f64.max(a.abs()).max(b.abs());
    (a - b).abs() <= TIME_REL_TOL * scale + 4.0 * f64::EPSILON * scale
}

/// Default of [`max_work_per_call`]: internal steps × (modes + 2) one call may integrate,
/// about 15 s of computation in a release build.
pub const DEFAULT_MAX_WORK_PER_CALL: f64 = 1e9;
/// Environment variable that overrides [`DEFAULT_MAX_WORK_PER_CALL`] (read once per process;
/// the fuzz tests lower it so that every call is quick).
pub const MAX_WORK_ENV: &str = "VBI_FMU_MAX_WORK_PER_CALL";

/// The most work (internal steps × (modes + 2)) that one call may do. Without it an
/// `fmi2DoStep` by 1e300 s, or a `startTime` of 1e300 s, would never return.
pub fn max_work_per_call() -> f64 {
    static LIMIT: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *LIMIT.get_or_init(|| {
        std::env::var(MAX_WORK_ENV)
            .ok()
            .and_then(|s| s.trim().parse::<f64>().ok())
            .filter(|w| w.is_finite() && *w >= 1.0)
            .unwrap_or(DEFAULT_MAX_WORK_PER_CALL)
    })
}

/// Refuses to integrate `sim` from its time to `target` if that needs more than
/// [`max_work_per_call`].
fn check_work(sim: &Simulation, target: f64, what: &str) -> Result<(), String> {
    let h = sim.step_size();
    // +4: steps are split where an axle enters or leaves the beam.
    let steps = ((target - sim.time()) / h).ceil().max(0.0) + 4.0;
    let modes = sim.params().beam.modes as f64;
    let work = steps * (modes + 2.0);
    let limit = max_work_per_call();
    if work <= limit {
        Ok(())
    } else {
        Err(format!(
            "{what} from t = {} s to t = {target} s needs about {steps:.3e} internal steps of {h:e} s with {modes} modes, more than one call may take (internal steps × (modes + 2) <= {limit:e}); split it into shorter communication steps",
            sim.time()
        ))
    }
}

/// One FMU instance.
pub struct Instance {
    pub(crate) name: CString,
    pub(crate) logger: Logger,
    pub(crate) categories: [bool; 4],
    pub(crate) mode: Mode,
    pub(crate) params: Params,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    /// The current communication point, exactly as the last `fmi2DoStep` target.
    pub(crate) time: f64,
    pub(crate) sim: Option<Simulation>,
    /// Outputs computed before a simulation exists (initialization mode, error state), for
    /// these parameters and this start time.
    init_outputs: Option<(Params, f64, Outputs)>,
    /// `None` for `VehicleBridge`; the inputs and physics of `Bridge` or `Vehicle2DOF`
    /// (chosen by the GUID at instantiation, see [`super::part`]).
    pub(crate) part: Option<Box<super::part::Part>>,
}

impl Instance {
    /// A new instance in state `instantiated`, parameters at their start values.
    pub fn new(name: CString, logger: Logger, logging_on: bool) -> CallResult<Instance> {
        let params = start_params().map_err(Failure::error)?;
        Ok(Instance {
            name,
            logger,
            categories: [logging_on; 4],
            mode: Mode::Instantiated,
            params,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            sim: None,
            init_outputs: None,
            part: None,
        })
    }

    /// The current state.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Logs `msg` if `status` is an error (always) or `category` is enabled.
    pub fn log(&self, status: Fmi2Status, category: LogCategory, msg: &str) {
        // A refused call (fmi2Discard, fmi2Error, fmi2Fatal) always says why.
        let always = status >= Fmi2Status::Discard;
        let enabled =
            self.categories[category.index()] || self.categories[LogCategory::All.index()];
        if always || enabled {
            self.logger.log(&self.name, status, category, msg);
        }
    }

    /// Logs an error (always).
    pub fn log_error(&self, msg: &str) {
        self.log(Fmi2Status::Error, LogCategory::StatusError, msg);
    }

    /// Logs a warning (if `logStatusWarning` or `logAll` is enabled).
    pub fn log_warning(&self, msg: &str) {
        self.log(Fmi2Status::Warning, LogCategory::StatusWarning, msg);
    }

    /// Logs a life-cycle event (if `logEvents` or `logAll` is enabled).
    pub fn log_event(&self, msg: &str) {
        self.log(Fmi2Status::Ok, LogCategory::Events, msg);
    }

    /// Checks the state mask; logs and refuses an illegal call.
    pub fn check_state(&self, func: Func) -> CallResult {
        if func.allowed_in(self.mode) {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "illegal call sequence: {} is not allowed in state {}",
                func.name(),
                self.mode.name()
            )))
        }
    }

    /// Marks the instance unusable after a caught panic.
    pub fn mark_fatal(&mut self) {
        self.mode = Mode::Fatal;
    }

    // ----- logging -----

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> CallResult {
        if categories.is_empty() {
            self.categories = [on; 4];
            return Ok(());
        }
        let mut parsed = Vec::with_capacity(categories.len());
        for name in categories {
            let c = LogCategory::from_name(name).ok_or_else(|| {
                let known: Vec<&str> = LogCategory::ALL.iter().map(|c| c.name()).collect();
                Failure::error(format!(
                    "unknown log category '{name}'; known categories: {}",
                    known.join(", ")
                ))
            })?;
            parsed.push(c);
        }
        for c in parsed {
            self.categories[c.index()] = on;
        }
        Ok(())
    }

    // ----- life cycle -----

    /// `fmi2SetupExperiment`. The tolerance is ignored (fixed internal grid).
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> CallResult {
        if !start.is_finite() || start < 0.0 {
            return Err(Failure::error(format!(
                "startTime = {start} is invalid: the model's time is absolute (the front axle enters the beam at t = 0), so startTime must be finite and >= 0"
            )));
        }
        if let Some(stop) = stop {
            if !stop.is_finite() || stop < start {
                return Err(Failure::error(format!(
                    "stopTime = {stop} is invalid: it must be finite and >= startTime = {start}"
                )));
            }
        }
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        self.log_event(&format!(
            "experiment: startTime = {start}, stopTime = {}",
            stop.map_or("undefined".to_string(), |s| s.to_string())
        ));
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> CallResult {
        self.mode = Mode::InitializationMode;
        self.log_event("entered initialization mode");
        Ok(())
    }

    /// Builds a simulation for the current parameters, advanced to the start time.
    fn initial_simulation(&self) -> Result<Simulation, String> {
        let mut sim = Simulation::new(self.params.clone()).map_err(|e| e.to_string())?;
        if self.start_time > 0.0 {
            check_work(&sim, self.start_time, "integrating to startTime")?;
            sim.advance_to(self.start_time).map_err(|e| {
                format!("integrating from 0 to startTime = {}: {e}", self.start_time)
            })?;
        }
        Ok(sim)
    }

    /// `fmi2ExitInitializationMode`: validates the parameters and builds the simulation.
    pub fn exit_initialization_mode(&mut self) -> CallResult {
        if self.part.is_some() {
            return self.exit_initialization_mode_part();
        }
        match self.initial_simulation() {
            Ok(sim) => {
                self.sim = Some(sim);
                self.time = self.start_time;
                self.init_outputs = None;
                self.mode = Mode::StepComplete;
                self.log_event("initialization complete");
                Ok(())
            }
            Err(e) => {
                self.mode = Mode::Error;
                Err(Failure::error(format!("cannot initialize: {e}")))
            }
        }
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> CallResult {
        self.mode = Mode::Terminated;
        self.log_event(&format!("terminated at t = {}", self.time));
        Ok(())
    }

    /// `fmi2Reset`: back to `instantiated` with start values (logging settings are kept).
    pub fn reset(&mut self) -> CallResult {
        if self.part.is_some() {
            return self.reset_part();
        }
        self.params = start_params().map_err(Failure::error)?;
        self.mode = Mode::Instantiated;
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.sim = None;
        self.init_outputs = None;
        self.log_event("reset to the start values");
        Ok(())
    }

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64) -> CallResult {
        if !t.is_finite() {
            return Err(Failure::error(format!(
                "currentCommunicationPoint = {t} is not finite"
            )));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(Failure::error(format!(
                "communicationStepSize = {h} is invalid: it must be finite and > 0"
            )));
        }
        if !times_match(t, self.time) {
            return Err(Failure::error(format!(
                "currentCommunicationPoint = {t} does not match the FMU's time {} (relative tolerance {TIME_REL_TOL:e})",
                self.time
            )));
        }
        let target = t + h;
        if let Some(stop) = self.stop_time {
            if target > stop && !times_match(target, stop) {
                return Err(Failure::error(format!(
                    "a step from {t} by {h} to {target} goes past stopTime = {stop}"
                )));
            }
        }
        if self.part.is_some() {
            return self.do_step_part(target);
        }
        let sim = self
            .sim
            .as_mut()
            .ok_or_else(|| Failure::error("no simulation (internal error)"))?;
        check_work(sim, target, "the step").map_err(Failure::error)?;
        match sim.advance_to(target) {
            Ok(()) => {
                self.time = target;
                Ok(())
            }
            Err(e) => {
                self.mode = Mode::Error;
                Err(Failure::error(format!(
                    "the step from {t} to {target} failed: {e}"
                )))
            }
        }
    }

    // ----- values -----

    /// The outputs now: from the simulation, or before it exists from an initial simulation
    /// for the current parameters (cached).
    fn outputs(&mut self) -> CallResult<Outputs> {
        if let Some(sim) = &self.sim {
            return Ok(sim.outputs());
        }
        if let Some((p, t0, o)) = &self.init_outputs {
            if *p == self.params && *t0 == self.start_time {
                return Ok(*o);
            }
        }
        let sim = self
            .initial_simulation()
            .map_err(|e| Failure::error(format!("outputs are not available: {e}")))?;
        let o = sim.outputs();
        self.init_outputs = Some((self.params.clone(), self.start_time, o));
        Ok(o)
    }

    fn resolve(vr: u32, kind: ParamKind) -> CallResult<VarId> {
        let id = VarId::from_vr(vr)
            .ok_or_else(|| Failure::error(format!("unknown value reference {vr}")))?;
        if id.kind() != kind {
            return Err(Failure::error(format!(
                "variable {} (value reference {vr}) is of type {}, not {}",
                id.name(),
                super::variables::kind_name(id.kind()),
                super::variables::kind_name(kind)
            )));
        }
        Ok(id)
    }

    /// Reads `vrs` of type `kind`, converting each value with `convert`.
    fn get<T>(
        &mut self,
        vrs: &[u32],
        out: &mut [T],
        kind: ParamKind,
        convert: impl Fn(ParamValue) -> CallResult<T>,
    ) -> CallResult {
        let mut outputs: Option<Outputs> = None;
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let value = match Self::resolve(*vr, kind)? {
                VarId::Param(p) => self.params.get(p),
                VarId::Output(o) => {
                    let outs = match outputs {
                        Some(x) => x,
                        None => {
                            let x = self.outputs()?;
                            outputs = Some(x);
                            x
                        }
                    };
                    ParamValue::Real(output_value(o, &outs))
                }
            };
            *slot = convert(value)?;
        }
        Ok(())
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        if self.part.is_some() {
            return self.get_real_part(vrs, out);
        }
        self.get(vrs, out, ParamKind::Real, |v| match v {
            ParamValue::Real(x) => Ok(x),
            _ => Err(Failure::error("internal type error")),
        })
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        if self.part.is_some() {
            return self.get_integer_part(vrs, out);
        }
        self.get(vrs, out, ParamKind::Integer, |v| match v {
            ParamValue::Integer(n) => i32::try_from(n)
                .map_err(|_| Failure::error(format!("value {n} does not fit an fmi2Integer"))),
            _ => Err(Failure::error("internal type error")),
        })
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> CallResult {
        if self.part.is_some() {
            return self.no_variables_of_type_part(vrs, "Boolean");
        }
        self.get(vrs, out, ParamKind::Boolean, |v| match v {
            ParamValue::Boolean(b) => Ok(b),
            _ => Err(Failure::error("internal type error")),
        })
    }

    /// `fmi2GetString` / `fmi2SetString`: the model has no String variable.
    pub fn no_string_variables(&self, vrs: &[u32]) -> CallResult {
        if self.part.is_some() {
            return self.no_variables_of_type_part(vrs, "String");
        }
        match vrs.first() {
            None => Ok(()),
            Some(&vr) => match VarId::from_vr(vr) {
                None => Err(Failure::error(format!("unknown value reference {vr}"))),
                Some(id) => Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is of type {}, not String",
                    id.name(),
                    super::variables::kind_name(id.kind())
                ))),
            },
        }
    }

    /// Writes parameters; every value reference is checked before any value is written.
    pub fn set(&mut self, vrs: &[u32], values: &[ParamValue], kind: ParamKind) -> CallResult {
        if self.part.is_some() {
            return self.set_part(vrs, values, kind);
        }
        let mut targets = Vec::with_capacity(vrs.len());
        for (&vr, &value) in vrs.iter().zip(values) {
            match Self::resolve(vr, kind)? {
                VarId::Param(p) => {
                    if !matches!(self.mode, Mode::Instantiated | Mode::InitializationMode) {
                        return Err(Failure::error(format!(
                            "parameter {} (value reference {vr}) has variability fixed and cannot be set after initialization (state {})",
                            p.name(),
                            self.mode.name()
                        )));
                    }
                    targets.push((p, value));
                }
                VarId::Output(o) => {
                    return Err(Failure::error(format!(
                        "variable {} (value reference {vr}) is an output and cannot be set",
                        o.name()
                    )))
                }
            }
        }
        for (p, value) in targets {
            if let Err(e) = p.check(value) {
                self.log_warning(&format!(
                    "{e}; fmi2ExitInitializationMode will refuse it unless it is corrected"
                ));
            }
            self.params
                .set(p, value)
                .map_err(|e| Failure::error(e.to_string()))?;
        }
        Ok(())
    }

    /// `fmi2GetRealStatus`.
    pub fn real_status(&self, kind: i32) -> CallResult<f64> {
        if kind == super::types::FMI2_LAST_SUCCESSFUL_TIME {
            Ok(self.time)
        } else {
            Err(Failure::discard(format!(
                "status kind {kind} is not available as a Real"
            )))
        }
    }

    /// `fmi2GetBooleanStatus`.
    pub fn boolean_status(&self, kind: i32) -> CallResult<bool> {
        if kind == super::types::FMI2_TERMINATED {
            Ok(false)
        } else {
            Err(Failure::discard(format!(
                "status kind {kind} is not available as a Boolean"
            )))
        }
    }
}

/// The value of output `o`; kept as a function so the dispatch is one exhaustive `match`.
fn output_value(o: OutputId, outs: &Outputs) -> f64 {
    o.value(outs)
}
