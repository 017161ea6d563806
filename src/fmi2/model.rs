//! The one trait an FMU's physics implements, and the variable table it declares.
//!
//! The FMI 2.0 layer ([`super::instance`], [`super::api`]) is written once over [`Model`]: it
//! owns the state machine, the logging, the communication time and stop time, the work limit,
//! the FMU-state framing and the model description. A model owns only its variables, its
//! values and its physics, in plain Rust: nothing here knows a C type or a state of the state
//! machine.
//!
//! Before a model is called the layer has checked every value reference: it exists in the
//! table, has the type of the call, may be written in the current state (outputs never,
//! fixed parameters only before initialization) and, for inputs, the value is finite. A model
//! answers with `Err(message)`; the layer logs it and returns `fmi2Error`.

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;

/// The FMI type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

/// A value of a variable (Integer values are kept wide; the layer narrows to `fmi2Integer`).
///
/// `String` only appears in a variable table (a start value is static text); Strings set at
/// run time reach the model as `&str` through [`Model::set_string`], never through
/// [`Model::set`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    String(&'static str),
}

/// `causality` of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    /// Model Exchange's continuous states and their derivatives.
    Local,
}

impl Causality {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

/// `variability` of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Continuous,
}

impl Variability {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Continuous => "continuous",
        }
    }
}

/// The time in a dependency list ([`Variable::dependencies`]): the value reference of FMI
/// 3.0's independent variable `time`, reserved in every table. The FMI 2.0 descriptions
/// declare no time variable, so there it cannot be listed.
pub const TIME: u32 = 999_999;

/// One row of a model's variable table: everything the model description, the documentation
/// page, the instantiation token and the layer's checks take from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub vr: u32,
    pub kind: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// `initial` attribute; `None` means the standard's default.
    pub initial: Option<&'static str>,
    pub start: Option<Value>,
    /// Unit name (declared in `UnitDefinitions`); empty for none.
    pub unit: &'static str,
    pub min: Option<Value>,
    pub max: Option<Value>,
    pub description: String,
    /// Outputs: the value references of the inputs with direct feed-through and, for a model
    /// with Model Exchange, of the continuous states they depend on and [`TIME`] if they
    /// depend on the time itself (`ModelStructure/Outputs/Unknown/@dependencies`); state
    /// derivatives: the same for the derivative
    /// (`ModelStructure/Derivatives/Unknown/@dependencies`); empty otherwise.
    pub dependencies: Vec<u32>,
    /// A state derivative: the value reference of its state (`Real/@derivative` names the
    /// state's index).
    pub derivative: Option<u32>,
}

/// `DefaultExperiment` of the model description [s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
}

/// What a saved state must hold, given the state machine's mode it was saved in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhysicsExpected {
    /// Saved before initialization: no physics yet.
    None,
    /// Saved after initialization: a physics state.
    Some,
    /// Saved in the error state: either.
    Either,
}

impl PhysicsExpected {
    /// Whether `has` (the state holds physics) is what is expected.
    pub fn admits(self, has: bool) -> bool {
        match self {
            PhysicsExpected::None => !has,
            PhysicsExpected::Some => has,
            PhysicsExpected::Either => true,
        }
    }
}

/// Why a step did not happen.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// Refused before anything changed (e.g. over the work limit); the instance stays usable.
    Refused(String),
    /// The computation failed; the model kept the state of its last communication point.
    Failed(String),
}

/// The most work one call may do: internal steps × work per step (each model
/// states its own). Without it an `fmi2DoStep` by 1e300 s, or a `startTime` of 1e300 s, would
/// never return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    pub max_work: f64,
}

impl Budget {
    /// Refuses `steps` internal steps of `step` seconds, costing `per_step` each, from `from` to
    /// `to` if that is more than one call may do. `what` names the computation ("the step").
    pub fn check(
        &self,
        what: &str,
        from: f64,
        to: f64,
        steps: f64,
        step: f64,
        per_step: f64,
    ) -> Result<(), String> {
        let work = steps * per_step;
        if work <= self.max_work {
            return Ok(());
        }
        Err(format!(
            "{what} from t = {from} s to t = {to} s needs about {steps:.3e} internal steps of {step:e} s at a work of {per_step} each, more than one call may take (internal steps × work per step <= {:e}); split it into shorter communication steps",
            self.max_work
        ))
    }
}

/// The getter of a type the model has no variable of: only the empty call can reach it (the
/// layer checks every value reference's type first).
fn no_variables_of_type<T>(vrs: &[u32], _out: &mut [T], type_name: &str) -> Result<(), String> {
    match vrs.first() {
        None => Ok(()),
        Some(vr) => Err(format!(
            "internal error: value reference {vr} is not a {type_name} variable of this model"
        )),
    }
}

fn not_model_exchange() -> String {
    "internal error: the model does not implement Model Exchange".into()
}

/// One FMU's physics behind the generic FMI 2.0 layer.
///
/// Value references handed to the getters and setters are those of [`Model::variables`]
/// with the right type (checked by the layer). Warnings (e.g. a parameter set out of its
/// range, refused later by [`Model::exit_initialization`]) are pushed to `warnings`.
pub trait Model: Send + Sized + 'static {
    /// `modelName` and `modelIdentifier` (the shared library's file name in the FMU).
    const IDENTIFIER: &'static str;
    /// One-sentence description (`fmiModelDescription/@description`).
    const DESCRIPTION: &'static str;
    /// The file that declares the variable table (named in the generated XML's comment).
    const SOURCE: &'static str;
    /// `canInterpolateInputs`: inputs take an order-1 derivative.
    const CAN_INTERPOLATE_INPUTS: bool = false;
    /// `maxOutputDerivativeOrder`.
    const MAX_OUTPUT_DERIVATIVE_ORDER: u32 = 0;
    /// What t = 0 and `startTime` mean for this model (documentation and messages).
    const START_TIME: &'static str;
    /// Directories (relative to the workspace root) whose regular files the FMU carries in its
    /// `resources/` folder (packed by fmu-build; read through [`Model::set_resources`]).
    const RESOURCE_DIRS: &'static [&'static str] = &[];
    /// Whether the FMU also implements Model Exchange (`<ModelExchange>`, `fmi2Instantiate`
    /// with `fmi2ModelExchange`); the `me_*` methods are then called, else never.
    const MODEL_EXCHANGE: bool = false;
    /// `numberOfContinuousStates` in Model Exchange (fixed: the length of every state vector
    /// the `me_*` methods see).
    const CONTINUOUS_STATES: usize = 0;
    /// The model's part of an FMU state (the layer adds the mode and the times).
    type State: Serialize + DeserializeOwned + Send + 'static;

    /// Every variable, in `ModelVariables` order.
    fn variables() -> Result<Vec<Variable>, String>;
    /// The default experiment.
    fn default_experiment() -> Result<DefaultExperiment, String>;
    /// The model's own paragraphs of `documentation/index.html` (HTML): equations, sign
    /// conventions, wiring; the layer adds the capabilities, the variables and the logging.
    fn documentation() -> Result<String, String>;

    /// A new model with start values.
    fn new() -> Result<Self, String>;
    /// `fmi2SetupExperiment`'s start time [s] (finite and >= 0, checked by the layer).
    fn set_start_time(&mut self, start: f64);
    /// Reads Real variables.
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64], budget: &Budget) -> Result<(), String>;
    /// Reads Integer variables (the default: a model without any).
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<(), String> {
        no_variables_of_type(vrs, out, "Integer")
    }
    /// Reads Boolean variables (the default: a model without any).
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), String> {
        no_variables_of_type(vrs, out, "Boolean")
    }
    /// Reads String variables into `out` (cleared and refilled, so its buffers are reused;
    /// the default: a model without any). The layer keeps the C copies the importer reads.
    fn get_string(&mut self, vrs: &[u32], out: &mut [String]) -> Result<(), String> {
        no_variables_of_type(vrs, out, "String")
    }
    /// Writes String parameters; on `Err` nothing has changed (the default: a model without
    /// any).
    fn set_string(
        &mut self,
        vrs: &[u32],
        values: &[&str],
        warnings: &mut Vec<String>,
    ) -> Result<(), String> {
        let _ = (values, warnings);
        no_variables_of_type::<()>(vrs, &mut [], "String")
    }
    /// The FMU's `resources/` directory, from `fmi2Instantiate`'s `fmuResourceLocation`
    /// (called after [`Model::new`], also after `fmi2Reset`): `Err` says why there is none
    /// (no location given, not a `file:` URI, not decodable). Models that read no resource
    /// ignore it (the default).
    fn set_resources(&mut self, resources: Result<&Path, &str>) {
        let _ = resources;
    }
    /// Writes parameters or inputs (all of one type); on `Err` nothing has changed.
    fn set(
        &mut self,
        vrs: &[u32],
        values: &[Value],
        warnings: &mut Vec<String>,
    ) -> Result<(), String>;
    /// Leaving initialization mode: validates the parameters and builds the physics.
    fn exit_initialization(&mut self, budget: &Budget) -> Result<(), String>;
    /// Advances from communication point `from` to `to` [s].
    fn step_to(&mut self, from: f64, to: f64, budget: &Budget) -> Result<(), StepError>;
    /// Order-1 derivatives of inputs (only called when [`Model::CAN_INTERPOLATE_INPUTS`]).
    fn set_input_derivatives(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let _ = (vrs, values);
        Err("internal error: the model takes no input derivatives".into())
    }
    /// Output derivatives of the given orders (only called for orders 1 to
    /// [`Model::MAX_OUTPUT_DERIVATIVE_ORDER`]).
    fn get_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> Result<(), String> {
        let _ = (vrs, orders, out);
        Err("internal error: the model provides no output derivatives".into())
    }
    /// Model Exchange, after [`Model::exit_initialization`]: sets up the continuous states at
    /// the start time (the model may refuse parameters it cannot run in Model Exchange).
    fn me_initialize(&mut self) -> Result<(), String> {
        Err(not_model_exchange())
    }
    /// Model Exchange: `fmi2SetTime` (finite, checked by the layer).
    fn me_set_time(&mut self, time: f64) {
        let _ = time;
    }
    /// Model Exchange: `fmi2SetContinuousStates` ([`Model::CONTINUOUS_STATES`] finite values,
    /// checked by the layer).
    fn me_set_states(&mut self, x: &[f64]) -> Result<(), String> {
        let _ = x;
        Err(not_model_exchange())
    }
    /// Model Exchange: `fmi2GetContinuousStates` (also before initialization ends: the states
    /// the current parameters start from).
    fn me_states(&mut self, x: &mut [f64], budget: &Budget) -> Result<(), String> {
        let _ = (x, budget);
        Err(not_model_exchange())
    }
    /// Model Exchange: `fmi2GetNominalsOfContinuousStates` (also in Initialization Mode,
    /// where FMI 3.0 allows it: the scales of the states the current parameters start from).
    fn me_nominals(&mut self, x: &mut [f64], budget: &Budget) -> Result<(), String> {
        let _ = (x, budget);
        Err(not_model_exchange())
    }
    /// Model Exchange: `fmi2GetDerivatives` at the current time and states (also in
    /// Initialization Mode, where FMI 3.0 allows it: at the states the current parameters
    /// start from).
    fn me_derivatives(&mut self, dx: &mut [f64], budget: &Budget) -> Result<(), String> {
        let _ = (dx, budget);
        Err(not_model_exchange())
    }
    /// Model Exchange: `fmi2NewDiscreteStates` at the current time; returns the next time
    /// event, if any.
    fn me_event_update(&mut self) -> Result<Option<f64>, String> {
        Err(not_model_exchange())
    }
    /// Model Exchange: `fmi2GetDirectionalDerivative`: ∂unknowns/∂knowns · seed (unknowns:
    /// state derivatives and outputs; knowns: states; value references checked to exist and
    /// to be Real by the layer).
    fn me_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        let _ = (unknowns, knowns, seed, out);
        Err(not_model_exchange())
    }
    /// The model's part of an FMU state.
    fn save(&self) -> Self::State;
    /// Whether a state (decoded from anywhere) fits together: physics as `expected`, its time
    /// equal to the communication time `time`, every number finite, parameters valid.
    fn check_state(state: &Self::State, expected: PhysicsExpected, time: f64)
        -> Result<(), String>;
    /// Makes a checked state the model's own; on `Err` the model is unchanged.
    fn restore(&mut self, state: &Self::State) -> Result<(), String>;
}
