//! The FMI 2.0 state machines of Co-Simulation (FMI 2.0.4, section 4.2.4) and Model Exchange
//! (section 3.2.3): their states, one mask of allowed states per function, which interface a
//! function belongs to, and what a refused call returns.

use super::model::PhysicsExpected;
use super::types::Fmi2Status;
use serde::{Deserialize, Serialize};

/// States of the FMI 2.0 state machines: Co-Simulation (FMI 2.0.4, section 4.2.4) and, after
/// `Fatal` (so that the encoding of the Co-Simulation states in saved FMU states is
/// unchanged), Model Exchange's event and continuous-time modes (section 3.2.3); `Instantiated`,
/// `InitializationMode`, `Terminated`, `Error` and `Fatal` are common to both.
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
    /// Model Exchange: discrete states may change (after initialization and at events).
    EventMode,
    /// Model Exchange: the importer integrates the continuous states.
    ContinuousTimeMode,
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
            Mode::EventMode => "eventMode",
            Mode::ContinuousTimeMode => "continuousTimeMode",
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
    EventMode,
    ContinuousTimeMode,
]);
const M_RESET: u16 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    EventMode,
    ContinuousTimeMode,
]);
const M_GET: u16 = mask(&[
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    EventMode,
    ContinuousTimeMode,
]);
const M_SET: u16 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    EventMode,
    ContinuousTimeMode,
]);
const M_STATUS: u16 = mask(&[StepComplete, StepInProgress, StepFailed, Terminated]);
const M_EVENT_OR_CONTINUOUS: u16 = mask(&[EventMode, ContinuousTimeMode]);
const M_GET_STATES: u16 = mask(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);
const M_GET_DERIVATIVES: u16 = mask(&[EventMode, ContinuousTimeMode, Terminated, Error]);
const M_GET_NOMINALS: u16 = mask(&[
    Instantiated,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);

/// The interface a function belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    /// Common to Co-Simulation and Model Exchange.
    Common,
    CoSimulation,
    ModelExchange,
}

/// Every function that takes an instance, with its mask of allowed states (the masks of
/// modelica/Reference-FMUs `fmi2Functions.c`) and its interface.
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
    SetTime,
    SetContinuousStates,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    GetDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
}

impl Func {
    /// Every function.
    pub const ALL: [Func; 40] = [
        Func::SetDebugLogging,
        Func::SetupExperiment,
        Func::EnterInitializationMode,
        Func::ExitInitializationMode,
        Func::Terminate,
        Func::Reset,
        Func::GetReal,
        Func::GetInteger,
        Func::GetBoolean,
        Func::GetString,
        Func::SetReal,
        Func::SetInteger,
        Func::SetBoolean,
        Func::SetString,
        Func::GetFmuState,
        Func::SetFmuState,
        Func::FreeFmuState,
        Func::SerializedFmuStateSize,
        Func::SerializeFmuState,
        Func::DeSerializeFmuState,
        Func::GetDirectionalDerivative,
        Func::SetRealInputDerivatives,
        Func::GetRealOutputDerivatives,
        Func::DoStep,
        Func::CancelStep,
        Func::GetStatus,
        Func::GetRealStatus,
        Func::GetIntegerStatus,
        Func::GetBooleanStatus,
        Func::GetStringStatus,
        Func::SetTime,
        Func::SetContinuousStates,
        Func::EnterEventMode,
        Func::NewDiscreteStates,
        Func::EnterContinuousTimeMode,
        Func::CompletedIntegratorStep,
        Func::GetDerivatives,
        Func::GetEventIndicators,
        Func::GetContinuousStates,
        Func::GetNominalsOfContinuousStates,
    ];

    /// The interface the function belongs to.
    pub fn interface(self) -> Interface {
        match self {
            Func::SetRealInputDerivatives
            | Func::GetRealOutputDerivatives
            | Func::DoStep
            | Func::CancelStep
            | Func::GetStatus
            | Func::GetRealStatus
            | Func::GetIntegerStatus
            | Func::GetBooleanStatus
            | Func::GetStringStatus => Interface::CoSimulation,
            Func::SetTime
            | Func::SetContinuousStates
            | Func::EnterEventMode
            | Func::NewDiscreteStates
            | Func::EnterContinuousTimeMode
            | Func::CompletedIntegratorStep
            | Func::GetDerivatives
            | Func::GetEventIndicators
            | Func::GetContinuousStates
            | Func::GetNominalsOfContinuousStates => Interface::ModelExchange,
            _ => Interface::Common,
        }
    }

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
            Func::SetTime => "fmi2SetTime",
            Func::SetContinuousStates => "fmi2SetContinuousStates",
            Func::EnterEventMode => "fmi2EnterEventMode",
            Func::NewDiscreteStates => "fmi2NewDiscreteStates",
            Func::EnterContinuousTimeMode => "fmi2EnterContinuousTimeMode",
            Func::CompletedIntegratorStep => "fmi2CompletedIntegratorStep",
            Func::GetDerivatives => "fmi2GetDerivatives",
            Func::GetEventIndicators => "fmi2GetEventIndicators",
            Func::GetContinuousStates => "fmi2GetContinuousStates",
            Func::GetNominalsOfContinuousStates => "fmi2GetNominalsOfContinuousStates",
        }
    }

    /// The states in which the function may be called.
    pub fn mask(self) -> u16 {
        match self {
            Func::SetDebugLogging => M_SET_DEBUG_LOGGING,
            Func::SetupExperiment | Func::EnterInitializationMode => mask(&[Instantiated]),
            Func::ExitInitializationMode => mask(&[InitializationMode]),
            Func::Terminate => mask(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]),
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
            Func::SetReal | Func::SetInteger | Func::SetBoolean | Func::SetString => M_SET,
            Func::SetRealInputDerivatives => {
                mask(&[Instantiated, InitializationMode, StepComplete])
            }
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
            Func::SetTime | Func::EnterEventMode => M_EVENT_OR_CONTINUOUS,
            Func::NewDiscreteStates | Func::EnterContinuousTimeMode => mask(&[EventMode]),
            Func::SetContinuousStates | Func::CompletedIntegratorStep => {
                mask(&[ContinuousTimeMode])
            }
            Func::GetDerivatives => M_GET_DERIVATIVES,
            Func::GetEventIndicators | Func::GetContinuousStates => M_GET_STATES,
            Func::GetNominalsOfContinuousStates => M_GET_NOMINALS,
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
        Mode::StepInProgress
        | Mode::StepCanceled
        | Mode::Fatal
        | Mode::EventMode
        | Mode::ContinuousTimeMode => Err(Failure::error(format!(
            "the FMU state has mode {}, which cannot be restored (FMU states are Co-Simulation only)",
            mode.name()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The masks keep the interfaces apart: a Model Exchange function is never allowed in a
    /// Co-Simulation step state, a Co-Simulation function never in event or continuous-time
    /// mode; the common functions that work after initialization are allowed in both.
    #[test]
    fn masks_keep_the_interfaces_apart() {
        let cs_only = [StepComplete, StepInProgress, StepFailed, StepCanceled];
        let me_only = [EventMode, ContinuousTimeMode];
        let mut names: Vec<&str> = Func::ALL.iter().map(|f| f.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Func::ALL.len());
        for f in Func::ALL {
            match f.interface() {
                Interface::ModelExchange => {
                    assert!(cs_only.iter().all(|&m| !f.allowed_in(m)), "{}", f.name())
                }
                Interface::CoSimulation => {
                    assert!(me_only.iter().all(|&m| !f.allowed_in(m)), "{}", f.name())
                }
                Interface::Common => {}
            }
            assert!(!f.allowed_in(Fatal), "{}", f.name());
        }
        for f in [
            Func::GetReal,
            Func::SetReal,
            Func::Terminate,
            Func::Reset,
            Func::GetDirectionalDerivative,
        ] {
            assert!(
                f.allowed_in(StepComplete) && f.allowed_in(EventMode),
                "{}",
                f.name()
            );
            assert!(f.allowed_in(ContinuousTimeMode), "{}", f.name());
        }
        // FMU states saved in Model Exchange modes cannot be restored.
        assert!(physics_expected(EventMode).is_err());
        assert!(physics_expected(ContinuousTimeMode).is_err());
    }
}
