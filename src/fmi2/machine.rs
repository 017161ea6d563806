//! The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4): its states, one mask of
//! allowed states per function, and what a refused call returns.

use super::model::PhysicsExpected;
use super::types::Fmi2Status;
use serde::{Deserialize, Serialize};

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
    pub(crate) fn bit(self) -> u16 {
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

/// What a saved state in `mode` must hold.
pub fn physics_expected(mode: Mode) -> CallResult<PhysicsExpected> {
    match mode {
        Mode::Instantiated | Mode::InitializationMode => Ok(PhysicsExpected::None),
        Mode::StepComplete | Mode::StepFailed | Mode::Terminated => Ok(PhysicsExpected::Some),
        Mode::Error => Ok(PhysicsExpected::Either),
        Mode::StepInProgress | Mode::StepCanceled | Mode::Fatal => Err(Failure::error(format!(
            "the FMU state has mode {}, which cannot be restored",
            mode.name()
        ))),
    }
}
