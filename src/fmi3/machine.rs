//! The FMI 3.0 state machines of Co-Simulation (without event mode) and Model Exchange, over
//! the FMI 2.0 layer's [`Mode`]s: `stepComplete` is FMI 3.0's Step Mode, the other states
//! have the same meaning. One mask of allowed states per function, after
//! modelica/Reference-FMUs `fmi3Functions.c`, narrowed to what this FMU declares (no
//! configuration mode, no event mode in Co-Simulation, no clocks).

use crate::fmi2::machine::{Interface, Mode};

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
const ANY_BUT_FATAL: u16 = !mask(&[Fatal]);
/// Values: also in Instantiated (start values and what was set; outputs as they would be at
/// the start for the current parameters), as Reference-FMUs allows.
const GET: u16 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    EventMode,
    ContinuousTimeMode,
]);
/// Directional and adjoint derivatives: once initialization has begun.
const DERIVATIVES: u16 = GET & !mask(&[Instantiated]);
const SET: u16 = mask(&[
    Instantiated,
    InitializationMode,
    StepComplete,
    EventMode,
    ContinuousTimeMode,
]);
const STATES: u16 = mask(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);
const NOMINALS: u16 = mask(&[
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);
/// Model Exchange inquiries: every state of a Model Exchange instance but `fatal`.
const ME_ANY: u16 = mask(&[
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
]);
const TERMINATE: u16 = mask(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]);
const OUTPUT_DERIVATIVES: u16 = mask(&[StepComplete, StepFailed, Terminated, Error]);
const INSTANTIATED: u16 = mask(&[Instantiated]);
const INITIALIZATION: u16 = mask(&[InitializationMode]);
const STEP: u16 = mask(&[StepComplete]);
const EVENT: u16 = mask(&[EventMode]);
const CONTINUOUS: u16 = mask(&[ContinuousTimeMode]);
const EVENT_OR_CONTINUOUS: u16 = mask(&[EventMode, ContinuousTimeMode]);

macro_rules! functions {
    ($($v:ident => $name:literal, $iface:ident, $mask:expr;)*) => {
        /// Every FMI 3.0 function that takes an instance.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Func3 { $($v),* }

        impl Func3 {
            /// Every function.
            pub const ALL: &'static [Func3] = &[$(Func3::$v),*];
            /// The C function's name.
            pub fn name(self) -> &'static str {
                match self { $(Func3::$v => $name),* }
            }
            /// The interface the function belongs to.
            pub fn interface(self) -> Interface {
                match self { $(Func3::$v => Interface::$iface),* }
            }
            /// The states in which the function may be called.
            pub fn mask(self) -> u16 {
                match self { $(Func3::$v => $mask),* }
            }
        }
    };
}

functions! {
    SetDebugLogging => "fmi3SetDebugLogging", Common, ANY_BUT_FATAL;
    EnterInitializationMode => "fmi3EnterInitializationMode", Common, INSTANTIATED;
    ExitInitializationMode => "fmi3ExitInitializationMode", Common, INITIALIZATION;
    EnterEventMode => "fmi3EnterEventMode", ModelExchange, CONTINUOUS;
    Terminate => "fmi3Terminate", Common, TERMINATE;
    Reset => "fmi3Reset", Common, ANY_BUT_FATAL;
    GetFloat32 => "fmi3GetFloat32", Common, GET;
    GetFloat64 => "fmi3GetFloat64", Common, GET;
    GetInt8 => "fmi3GetInt8", Common, GET;
    GetUInt8 => "fmi3GetUInt8", Common, GET;
    GetInt16 => "fmi3GetInt16", Common, GET;
    GetUInt16 => "fmi3GetUInt16", Common, GET;
    GetInt32 => "fmi3GetInt32", Common, GET;
    GetUInt32 => "fmi3GetUInt32", Common, GET;
    GetInt64 => "fmi3GetInt64", Common, GET;
    GetUInt64 => "fmi3GetUInt64", Common, GET;
    GetBoolean => "fmi3GetBoolean", Common, GET;
    GetString => "fmi3GetString", Common, GET;
    GetBinary => "fmi3GetBinary", Common, GET;
    GetClock => "fmi3GetClock", Common, GET;
    SetFloat32 => "fmi3SetFloat32", Common, SET;
    SetFloat64 => "fmi3SetFloat64", Common, SET;
    SetInt8 => "fmi3SetInt8", Common, SET;
    SetUInt8 => "fmi3SetUInt8", Common, SET;
    SetInt16 => "fmi3SetInt16", Common, SET;
    SetUInt16 => "fmi3SetUInt16", Common, SET;
    SetInt32 => "fmi3SetInt32", Common, SET;
    SetUInt32 => "fmi3SetUInt32", Common, SET;
    SetInt64 => "fmi3SetInt64", Common, SET;
    SetUInt64 => "fmi3SetUInt64", Common, SET;
    SetBoolean => "fmi3SetBoolean", Common, SET;
    SetString => "fmi3SetString", Common, SET;
    SetBinary => "fmi3SetBinary", Common, SET;
    SetClock => "fmi3SetClock", Common, SET;
    GetNumberOfVariableDependencies => "fmi3GetNumberOfVariableDependencies", Common, ANY_BUT_FATAL;
    GetVariableDependencies => "fmi3GetVariableDependencies", Common, ANY_BUT_FATAL;
    GetFmuState => "fmi3GetFMUState", Common, ANY_BUT_FATAL;
    SetFmuState => "fmi3SetFMUState", Common, ANY_BUT_FATAL;
    FreeFmuState => "fmi3FreeFMUState", Common, ANY_BUT_FATAL;
    SerializedFmuStateSize => "fmi3SerializedFMUStateSize", Common, ANY_BUT_FATAL;
    SerializeFmuState => "fmi3SerializeFMUState", Common, ANY_BUT_FATAL;
    DeserializeFmuState => "fmi3DeserializeFMUState", Common, ANY_BUT_FATAL;
    GetDirectionalDerivative => "fmi3GetDirectionalDerivative", Common, DERIVATIVES;
    GetAdjointDerivative => "fmi3GetAdjointDerivative", Common, DERIVATIVES;
    EnterConfigurationMode => "fmi3EnterConfigurationMode", Common, ANY_BUT_FATAL;
    ExitConfigurationMode => "fmi3ExitConfigurationMode", Common, ANY_BUT_FATAL;
    GetIntervalDecimal => "fmi3GetIntervalDecimal", Common, ANY_BUT_FATAL;
    GetIntervalFraction => "fmi3GetIntervalFraction", Common, ANY_BUT_FATAL;
    GetShiftDecimal => "fmi3GetShiftDecimal", Common, ANY_BUT_FATAL;
    GetShiftFraction => "fmi3GetShiftFraction", Common, ANY_BUT_FATAL;
    SetIntervalDecimal => "fmi3SetIntervalDecimal", Common, ANY_BUT_FATAL;
    SetIntervalFraction => "fmi3SetIntervalFraction", Common, ANY_BUT_FATAL;
    SetShiftDecimal => "fmi3SetShiftDecimal", Common, ANY_BUT_FATAL;
    SetShiftFraction => "fmi3SetShiftFraction", Common, ANY_BUT_FATAL;
    EvaluateDiscreteStates => "fmi3EvaluateDiscreteStates", Common, ANY_BUT_FATAL;
    UpdateDiscreteStates => "fmi3UpdateDiscreteStates", ModelExchange, EVENT;
    EnterContinuousTimeMode => "fmi3EnterContinuousTimeMode", ModelExchange, EVENT;
    CompletedIntegratorStep => "fmi3CompletedIntegratorStep", ModelExchange, CONTINUOUS;
    SetTime => "fmi3SetTime", ModelExchange, EVENT_OR_CONTINUOUS;
    SetContinuousStates => "fmi3SetContinuousStates", ModelExchange, CONTINUOUS;
    GetContinuousStateDerivatives => "fmi3GetContinuousStateDerivatives", ModelExchange, STATES;
    GetEventIndicators => "fmi3GetEventIndicators", ModelExchange, STATES;
    GetContinuousStates => "fmi3GetContinuousStates", ModelExchange, STATES;
    GetNominalsOfContinuousStates => "fmi3GetNominalsOfContinuousStates", ModelExchange, NOMINALS;
    GetNumberOfEventIndicators => "fmi3GetNumberOfEventIndicators", ModelExchange, ME_ANY;
    GetNumberOfContinuousStates => "fmi3GetNumberOfContinuousStates", ModelExchange, ME_ANY;
    EnterStepMode => "fmi3EnterStepMode", CoSimulation, ANY_BUT_FATAL;
    GetOutputDerivatives => "fmi3GetOutputDerivatives", CoSimulation, OUTPUT_DERIVATIVES;
    DoStep => "fmi3DoStep", CoSimulation, STEP;
    ActivateModelPartition => "fmi3ActivateModelPartition", Common, ANY_BUT_FATAL;
}

impl Func3 {
    /// Whether the function may be called in `mode`.
    pub fn allowed_in(self, mode: Mode) -> bool {
        self.mask() & mode.bit() != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_keep_the_interfaces_apart_and_fatal_allows_nothing() {
        let mut names: Vec<&str> = Func3::ALL.iter().map(|f| f.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Func3::ALL.len());
        for &f in Func3::ALL {
            assert!(!f.allowed_in(Fatal), "{}", f.name());
            match f.interface() {
                Interface::ModelExchange => {
                    assert!(!f.allowed_in(StepComplete), "{}", f.name())
                }
                Interface::CoSimulation => {
                    assert!(
                        !f.allowed_in(EventMode) || f == Func3::EnterStepMode,
                        "{}",
                        f.name()
                    );
                    assert!(!f.allowed_in(ContinuousTimeMode) || f == Func3::EnterStepMode);
                }
                Interface::Common => {}
            }
        }
        for f in [Func3::GetFloat64, Func3::SetFloat64, Func3::Terminate] {
            assert!(f.allowed_in(StepComplete) && f.allowed_in(EventMode));
        }
        assert!(Func3::DoStep.allowed_in(StepComplete));
        assert!(!Func3::DoStep.allowed_in(Instantiated));
    }
}
