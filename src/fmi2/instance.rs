//! One FMU instance of any model: the life cycle, the communication time, the checks every
//! value reference and every step pass, and the FMU states, all in safe Rust. [`super::api`]
//! only converts C arguments and calls in.
//!
//! Rejected calls (illegal call sequence, bad arguments, unknown value references, setting a
//! fixed parameter after initialization, a wrong communication point, a step past `stopTime`)
//! return `fmi2Error` and leave the instance's state unchanged, so the importer may correct the
//! call. Failed computations (invalid parameters at `fmi2ExitInitializationMode`, a failed
//! physics step) move the instance to the `error` state, from which only the getters, the FMU
//! state functions, `fmi2Reset` and `fmi2FreeInstance` may be called. A caught panic moves it to
//! `fatal`, from which only `fmi2FreeInstance` is accepted.

use super::erased::{DynModel, ModelType};
use super::logging::{LogCategory, Logger};
use super::machine::{times_match, CallResult, Failure, Func, Interface, Mode, TIME_REL_TOL};
use super::model::{Budget, Causality, StepError, Variability};
use super::model::{Value, VarType, Variable};
use super::state::{SavedState, StateHeader};
use super::types::Fmi2Status;
use super::variables::{kind_name, VarIndex, VarInfo};
use std::ffi::CString;
use std::path::PathBuf;

/// Default of [`max_work_per_call`]: internal steps × work per step that one call may
/// integrate, about 15 s of computation in a release build.
pub const DEFAULT_MAX_WORK_PER_CALL: f64 = 1e9;
/// Environment variable that overrides [`DEFAULT_MAX_WORK_PER_CALL`] (read once per process;
/// the fuzz tests lower it so that every call is quick).
pub const MAX_WORK_ENV: &str = "VBI_FMU_MAX_WORK_PER_CALL";

/// The most work (internal steps × work per step) that one call may do.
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

fn budget() -> Budget {
    Budget {
        max_work: max_work_per_call(),
    }
}

/// One FMU instance.
pub struct Instance {
    pub(crate) name: CString,
    pub(crate) logger: Logger,
    pub(crate) categories: [bool; 4],
    pub(crate) mode: Mode,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    /// The current communication point, exactly as the last `fmi2DoStep` target.
    pub(crate) time: f64,
    model_type: &'static ModelType,
    vars: VarIndex,
    model: Box<dyn DynModel>,
    /// The FMU's `resources/` directory, or why there is none (handed to every new model).
    resources: Result<PathBuf, String>,
    /// The strings of the last `fmi2GetString`: the importer's `const char*` point into
    /// them, valid until the next `fmi2GetString` on this instance (or its end).
    strings: Vec<CString>,
    /// The model's answer to the last `fmi2GetString` (buffers reused).
    string_values: Vec<String>,
    /// Instantiated with `fmi2ModelExchange` (else `fmi2CoSimulation`).
    model_exchange: bool,
}

/// What `fmi2NewDiscreteStates` reports (`fmi2EventInfo`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}

/// The directory a `fmuResourceLocation` URI names: `file:///abs/path`, `file://localhost/…`
/// or `file:/abs/path`, percent-encoded bytes decoded (`%20`, `%C3%A9`, …). Anything else (no
/// location, another scheme, a remote host, a relative path, a bad `%` escape) is an `Err`
/// naming the URI; it only matters to a model that must read a resource.
pub fn resource_dir(uri: Result<&str, String>) -> Result<PathBuf, String> {
    let uri = uri?;
    let bad = |why: &str| format!("fmuResourceLocation \"{uri}\" {why}");
    let rest = match uri.get(..5) {
        Some(scheme) if scheme.eq_ignore_ascii_case("file:") => &uri[5..],
        _ => return Err(bad("is not a file: URI")),
    };
    let path = if let Some(after) = rest.strip_prefix("//") {
        // file://host/path: only an empty host or localhost is this machine.
        let slash = after.find('/').unwrap_or(after.len());
        let host = &after[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(bad(&format!("names the remote host \"{host}\"")));
        }
        &after[slash..]
    } else {
        rest
    };
    if !path.starts_with('/') {
        return Err(bad("has no absolute path"));
    }
    let raw = path.as_bytes();
    let mut bytes = Vec::with_capacity(raw.len());
    let mut i = 0;
    while i < raw.len() {
        if raw[i] == b'%' {
            let hex = raw
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| {
                    bad("has a bad percent escape (% not followed by two hex digits)")
                })?;
            bytes.push(hex);
            i += 3;
        } else {
            bytes.push(raw[i]);
            i += 1;
        }
    }
    if bytes.contains(&0) {
        return Err(bad("decodes to a path with a NUL byte"));
    }
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
}

impl Instance {
    /// A new Co-Simulation instance of `model_type` in state `instantiated`, at its start
    /// values.
    pub fn new(
        model_type: &'static ModelType,
        name: CString,
        logger: Logger,
        logging_on: bool,
    ) -> CallResult<Instance> {
        Instance::of_interface(model_type, name, logger, logging_on, false)
    }

    /// A new instance for Co-Simulation or (`model_exchange`) Model Exchange, which the model
    /// must implement (else the reason is the error).
    pub fn of_interface(
        model_type: &'static ModelType,
        name: CString,
        logger: Logger,
        logging_on: bool,
        model_exchange: bool,
    ) -> CallResult<Instance> {
        let table = (model_type.variables)().map_err(Failure::error)?;
        Instance::with_table(model_type, &table, name, logger, logging_on, model_exchange)
    }

    /// [`Instance::of_interface`] with the model's variable table already built (the FMI 3.0
    /// layer builds its variables from the same table).
    pub fn with_table(
        model_type: &'static ModelType,
        table: &[Variable],
        name: CString,
        logger: Logger,
        logging_on: bool,
        model_exchange: bool,
    ) -> CallResult<Instance> {
        if model_exchange && !model_type.model_exchange {
            return Err(Failure::error(format!(
                "fmuType fmi2ModelExchange is not supported by {}: it implements Co-Simulation only",
                model_type.identifier
            )));
        }
        Ok(Instance {
            name,
            logger,
            categories: [logging_on; 4],
            mode: Mode::Instantiated,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            model_type,
            vars: VarIndex::new(table).map_err(Failure::error)?,
            model: model_type.new_model().map_err(Failure::error)?,
            resources: Err("no fmuResourceLocation was given".into()),
            strings: Vec::new(),
            string_values: Vec::new(),
            model_exchange,
        })
    }

    /// Whether the instance is for Model Exchange.
    pub fn is_model_exchange(&self) -> bool {
        self.model_exchange
    }

    /// Takes `fmi2Instantiate`'s `fmuResourceLocation` (see [`resource_dir`]) and hands the
    /// directory to the model.
    pub fn set_resource_location(&mut self, uri: Result<&str, String>) {
        self.resources = resource_dir(uri);
        self.model
            .set_resources(self.resources.as_deref().map_err(String::as_str));
    }

    /// Takes the FMU's `resources/` directory as a path (FMI 3.0's `resourcePath`), or why
    /// there is none, and hands it to the model.
    pub fn set_resource_path(&mut self, path: Result<PathBuf, String>) {
        self.resources = path;
        self.model
            .set_resources(self.resources.as_deref().map_err(String::as_str));
    }

    /// The current state.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The model this instance runs.
    pub fn model_type(&self) -> &'static ModelType {
        self.model_type
    }

    /// Logs `msg` if `status` is an error (always, in FMI 2.0) or `category` is enabled.
    pub fn log(&self, status: Fmi2Status, category: LogCategory, msg: &str) {
        // FMI 2.0: a refused call (fmi2Discard, fmi2Error, fmi2Fatal) always says why. FMI 3.0:
        // with logging off the callback must not be called at all (FMI 3.0, 2.3.1), so only
        // the enabled categories log.
        let always = status >= Fmi2Status::Discard && !self.logger.is_fmi3();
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

    /// Checks the interface and the state mask; logs and refuses an illegal call.
    pub fn check_state(&self, func: Func) -> CallResult {
        let (own, other) = if self.model_exchange {
            (Interface::ModelExchange, "Co-Simulation")
        } else {
            (Interface::CoSimulation, "Model Exchange")
        };
        let interface = func.interface();
        if interface != Interface::Common && interface != own {
            return Err(Failure::error(format!(
                "illegal call: {} is a {other} function, and this instance was instantiated for {}",
                func.name(),
                if self.model_exchange {
                    "Model Exchange"
                } else {
                    "Co-Simulation"
                }
            )));
        }
        if self.model_exchange
            && matches!(
                func,
                Func::GetFmuState
                    | Func::SetFmuState
                    | Func::SerializedFmuStateSize
                    | Func::SerializeFmuState
                    | Func::DeSerializeFmuState
            )
        {
            return Err(Failure::error(format!(
                "not supported: {} in Model Exchange (canGetAndSetFMUstate=\"false\" and canSerializeFMUstate=\"false\" in <ModelExchange>; FMU states are a Co-Simulation feature of this FMU)",
                func.name()
            )));
        }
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
                "startTime = {start} is refused: this model's time starts at 0, so startTime must be finite and >= 0 ({})",
                self.model_type.start_time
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
        self.model.set_start_time(start);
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

    /// `fmi2ExitInitializationMode`: the model validates its parameters and builds its physics
    /// (Co-Simulation: to `stepComplete`; Model Exchange: the continuous states too, to
    /// `eventMode`).
    pub fn exit_initialization_mode(&mut self) -> CallResult {
        let me = self.model_exchange;
        let result = self.model.exit_initialization(&budget()).and_then(|()| {
            if me {
                self.model.me_initialize()
            } else {
                Ok(())
            }
        });
        match result {
            Ok(()) => {
                self.time = self.start_time;
                if me {
                    self.model.me_set_time(self.start_time);
                }
                self.mode = if me {
                    Mode::EventMode
                } else {
                    Mode::StepComplete
                };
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
        self.model = self.model_type.new_model().map_err(Failure::error)?;
        self.model
            .set_resources(self.resources.as_deref().map_err(String::as_str));
        self.mode = Mode::Instantiated;
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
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
        // The model steps from its own time (the last target, exactly), not from the
        // caller's rounded `t`.
        match self.model.step_to(self.time, target, &budget()) {
            Ok(()) => {
                self.time = target;
                Ok(())
            }
            Err(StepError::Refused(e)) => Err(Failure::error(e)),
            Err(StepError::Failed(e)) => {
                self.mode = Mode::Error;
                Err(Failure::error(format!(
                    "the step from {t} to {target} failed: {e}"
                )))
            }
        }
    }

    // ----- Model Exchange -----

    /// Refuses a state vector whose length is not `numberOfContinuousStates`.
    fn check_nx(&self, what: &str, n: usize) -> CallResult {
        let nx = self.model_type.continuous_states;
        if n != nx {
            return Err(Failure::error(format!(
                "{what} = {n}, but the model has numberOfContinuousStates = {nx}"
            )));
        }
        Ok(())
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, t: f64) -> CallResult {
        if !t.is_finite() {
            return Err(Failure::error(format!("time = {t} is not finite")));
        }
        self.time = t;
        self.model.me_set_time(t);
        Ok(())
    }

    /// `fmi2SetContinuousStates`: every value must be finite.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> CallResult {
        self.check_nx("nx", x.len())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(Failure::error(format!(
                "x[{i}] = {} is not finite; the continuous states are unchanged",
                x[i]
            )));
        }
        self.model.me_set_states(x).map_err(Failure::error)
    }

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> CallResult {
        self.check_nx("nx", x.len())?;
        self.model.me_states(x, &budget()).map_err(Failure::error)
    }

    /// `fmi2GetNominalsOfContinuousStates`: 1 before initialization ends (the scales follow
    /// from the parameters).
    pub fn get_nominals(&mut self, x: &mut [f64]) -> CallResult {
        self.check_nx("nx", x.len())?;
        if self.mode == Mode::Instantiated {
            x.fill(1.0);
            return Ok(());
        }
        self.model.me_nominals(x, &budget()).map_err(Failure::error)
    }

    /// `fmi2GetDerivatives`.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> CallResult {
        self.check_nx("nx", dx.len())?;
        self.model
            .me_derivatives(dx, &budget())
            .map_err(Failure::error)
    }

    /// `fmi2GetEventIndicators`: the models have none (`numberOfEventIndicators="0"`).
    pub fn get_event_indicators(&mut self, n: usize) -> CallResult {
        if n != 0 {
            return Err(Failure::error(format!(
                "ni = {n}, but the model has numberOfEventIndicators = 0"
            )));
        }
        Ok(())
    }

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> CallResult {
        self.mode = Mode::EventMode;
        self.log_event(&format!("entered event mode at t = {}", self.time));
        Ok(())
    }

    /// `fmi2NewDiscreteStates`: the model updates its discrete state for the current time and
    /// names the next time event.
    pub fn new_discrete_states(&mut self) -> CallResult<EventInfo> {
        let next = self.model.me_event_update().map_err(Failure::error)?;
        self.log_event(&format!(
            "discrete states updated at t = {}; next time event {}",
            self.time,
            next.map_or("none".to_string(), |t| format!("at t = {t}"))
        ));
        Ok(EventInfo {
            next_event_time: next,
            ..EventInfo::default()
        })
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> CallResult {
        self.mode = Mode::ContinuousTimeMode;
        Ok(())
    }

    /// `fmi2CompletedIntegratorStep`: no step event, no termination (the models have no
    /// dynamic state selection and no state events).
    pub fn completed_integrator_step(&mut self) -> CallResult<(bool, bool)> {
        Ok((false, false))
    }

    /// `fmi2GetDirectionalDerivative`: Model Exchange only (Co-Simulation declares
    /// `providesDirectionalDerivative="false"`).
    pub fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> CallResult {
        if !self.model_exchange {
            return Err(Failure::error(
                "not supported in Co-Simulation: the FMU provides directional derivatives in Model Exchange only (providesDirectionalDerivative=\"false\" in <CoSimulation>)",
            ));
        }
        self.check_all(unknowns, VarType::Real)?;
        self.check_all(knowns, VarType::Real)?;
        if let Some(i) = seed.iter().position(|v| !v.is_finite()) {
            return Err(Failure::error(format!(
                "dvKnown[{i}] = {} is not finite",
                seed[i]
            )));
        }
        self.model
            .me_directional_derivative(unknowns, knowns, seed, out)
            .map_err(Failure::error)?;
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(Failure::error(format!(
                "dvUnknown[{i}] = {} overflows (dvKnown too large)",
                out[i]
            )));
        }
        Ok(())
    }

    // ----- values -----

    /// The variable `vr`, which must be of type `kind`.
    fn resolve(&self, vr: u32, kind: VarType) -> CallResult<&VarInfo> {
        let v = self.resolve_any(vr)?;
        if v.kind != kind {
            return Err(Failure::error(format!(
                "variable {} (value reference {vr}) is of type {}, not {}",
                v.name,
                kind_name(v.kind),
                kind_name(kind)
            )));
        }
        Ok(v)
    }

    fn resolve_any(&self, vr: u32) -> CallResult<&VarInfo> {
        self.vars.get(vr).ok_or_else(|| {
            Failure::error(format!(
                "unknown value reference {vr} (model {})",
                self.model_type.identifier
            ))
        })
    }

    fn check_all(&self, vrs: &[u32], kind: VarType) -> CallResult {
        for &vr in vrs {
            self.resolve(vr, kind)?;
        }
        Ok(())
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        self.check_all(vrs, VarType::Real)?;
        self.model
            .get_real(vrs, out, &budget())
            .map_err(Failure::error)
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        self.check_all(vrs, VarType::Integer)?;
        let mut wide = vec![0i64; vrs.len()];
        self.model
            .get_integer(vrs, &mut wide)
            .map_err(Failure::error)?;
        for (slot, n) in out.iter_mut().zip(wide) {
            *slot = i32::try_from(n)
                .map_err(|_| Failure::error(format!("value {n} does not fit an fmi2Integer")))?;
        }
        Ok(())
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> CallResult {
        self.check_all(vrs, VarType::Boolean)?;
        self.model.get_boolean(vrs, out).map_err(Failure::error)
    }

    /// `fmi2GetString`: the strings, kept by the instance until the next `fmi2GetString`.
    pub fn get_string(&mut self, vrs: &[u32]) -> CallResult<&[CString]> {
        self.check_all(vrs, VarType::String)?;
        self.string_values.resize_with(vrs.len(), String::new);
        self.model
            .get_string(vrs, &mut self.string_values)
            .map_err(Failure::error)?;
        self.strings.clear();
        self.strings.extend(
            self.string_values
                .iter()
                .map(|s| super::logging::c_string(s)),
        );
        Ok(&self.strings)
    }

    /// Refuses writing `v` in the current state: outputs and calculated parameters never,
    /// fixed parameters only before the end of initialization, inputs only finite values.
    fn check_settable(&self, v: &VarInfo, value: Option<&Value>) -> CallResult {
        let vr = v.vr;
        match v.causality {
            Causality::Parameter => {
                let fixed = v.variability == Variability::Fixed;
                if fixed && !matches!(self.mode, Mode::Instantiated | Mode::InitializationMode) {
                    return Err(Failure::error(format!(
                        "parameter {} (value reference {vr}) has variability fixed and cannot be set after initialization (state {})",
                        v.name,
                        self.mode.name()
                    )));
                }
            }
            Causality::Input => {
                if let Some(Value::Real(x)) = value {
                    if !x.is_finite() {
                        return Err(Failure::error(format!(
                            "input {} (value reference {vr}) = {x} is not finite",
                            v.name
                        )));
                    }
                }
            }
            Causality::Output | Causality::CalculatedParameter => {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is an {} and cannot be set",
                    v.name,
                    if v.causality == Causality::Output {
                        "output"
                    } else {
                        "calculated parameter"
                    }
                )))
            }
            Causality::Local => {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is a continuous state or a state derivative and cannot be set by fmi2SetReal (Model Exchange sets the states with fmi2SetContinuousStates)",
                    v.name
                )))
            }
        }
        Ok(())
    }

    fn log_set_warnings(&self, warnings: Vec<String>) {
        for w in warnings {
            self.log_warning(&format!(
                "{w}; fmi2ExitInitializationMode will refuse it unless it is corrected"
            ));
        }
    }

    /// `fmi2SetReal`/`Integer`/`Boolean`; every value reference is checked before any value
    /// is written.
    pub fn set(&mut self, vrs: &[u32], values: &[Value], kind: VarType) -> CallResult {
        for (&vr, value) in vrs.iter().zip(values) {
            let v = self.resolve(vr, kind)?;
            self.check_settable(v, Some(value))?;
        }
        let mut warnings = Vec::new();
        let result = self.model.set(vrs, values, &mut warnings);
        self.log_set_warnings(warnings);
        result.map_err(Failure::error)
    }

    /// `fmi2SetString`; every value reference is checked before any value is written.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> CallResult {
        for &vr in vrs {
            let v = self.resolve(vr, VarType::String)?;
            self.check_settable(v, None)?;
        }
        let mut warnings = Vec::new();
        let result = self.model.set_string(vrs, values, &mut warnings);
        self.log_set_warnings(warnings);
        result.map_err(Failure::error)
    }

    /// `fmi2SetRealInputDerivatives`: order 1 of Real inputs.
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> CallResult {
        if !self.model_type.can_interpolate_inputs {
            return Err(Failure::error(
                "not supported: the FMU has no inputs (canInterpolateInputs=\"false\")",
            ));
        }
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let v = self.resolve_any(vr)?;
            if v.causality != Causality::Input {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is not an input",
                    v.name
                )));
            }
            if order != 1 {
                return Err(Failure::error(format!(
                    "order {order} for {} is not supported: inputs are extrapolated linearly, only order 1 is accepted",
                    v.name
                )));
            }
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "derivative of {} = {value} is not finite",
                    v.name
                )));
            }
        }
        self.model
            .set_input_derivatives(vrs, values)
            .map_err(Failure::error)
    }

    /// `fmi2GetRealOutputDerivatives`.
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> CallResult {
        let max = self.model_type.max_output_derivative_order;
        if max == 0 {
            return Err(Failure::error(
                "not supported: the FMU provides no output derivatives (maxOutputDerivativeOrder=\"0\")",
            ));
        }
        for (&vr, &order) in vrs.iter().zip(orders) {
            let v = self.resolve_any(vr)?;
            if v.causality != Causality::Output {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is not an output",
                    v.name
                )));
            }
            if order < 1 || order as u32 > max {
                return Err(Failure::error(format!(
                    "order {order} for {} is not supported (maxOutputDerivativeOrder=\"{max}\")",
                    v.name
                )));
            }
        }
        self.model
            .get_output_derivatives(vrs, orders, out)
            .map_err(Failure::error)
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

    // ----- FMU states -----

    /// This instance's state.
    pub fn snapshot(&self) -> SavedState {
        SavedState {
            model_type: self.model_type,
            header: StateHeader {
                mode: self.mode,
                start_time: self.start_time,
                stop_time: self.stop_time,
                time: self.time,
            },
            model: self.model.save(),
        }
    }

    /// Makes `saved` this instance's state; on failure the instance is unchanged.
    pub fn restore(&mut self, saved: &SavedState) -> CallResult {
        if !std::ptr::eq(saved.model_type, self.model_type) {
            return Err(Failure::error(format!(
                "the FMU state belongs to {}, not to {}",
                saved.model_type.identifier, self.model_type.identifier
            )));
        }
        saved.check()?;
        self.model
            .restore(&*saved.model)
            .map_err(|e| Failure::error(format!("cannot restore the FMU state: {e}")))?;
        let h = &saved.header;
        self.mode = h.mode;
        self.start_time = h.start_time;
        self.stop_time = h.stop_time;
        self.time = h.time;
        self.model.set_start_time(h.start_time);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::resource_dir;
    use std::path::PathBuf;

    #[test]
    fn resource_locations_are_decoded_or_refused_with_the_reason() {
        let ok = |uri: &str| resource_dir(Ok(uri)).unwrap();
        assert_eq!(
            ok("file:///tmp/x/resources"),
            PathBuf::from("/tmp/x/resources")
        );
        assert_eq!(
            ok("file:///tmp/x/resources/"),
            PathBuf::from("/tmp/x/resources/")
        );
        assert_eq!(ok("FILE://localhost/a%20b/%C3%A9"), PathBuf::from("/a b/é"));
        assert_eq!(ok("file:/a/b"), PathBuf::from("/a/b"));
        // Non-UTF-8 bytes are a valid Unix path.
        use std::os::unix::ffi::OsStrExt;
        assert_eq!(ok("file:///a%FF").as_os_str().as_bytes(), b"/a\xff");
        for (uri, why) in [
            ("http://example.com/r", "is not a file: URI"),
            ("", "is not a file: URI"),
            ("file://host/r", "remote host \"host\""),
            ("file:relative/r", "has no absolute path"),
            ("file:///a%2", "bad percent escape"),
            ("file:///a%zz", "bad percent escape"),
            ("file:///a%00b", "NUL byte"),
        ] {
            let e = resource_dir(Ok(uri)).unwrap_err();
            assert!(e.contains(why) && e.contains(uri), "{uri}: {e}");
        }
        assert_eq!(
            resource_dir(Err("no location".into())).unwrap_err(),
            "no location"
        );
    }
}
