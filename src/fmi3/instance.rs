//! One FMI 3.0 instance: the FMI 2.0 layer's [`Instance`] (life cycle, time checks, value
//! checks, work limit, FMU states) behind the FMI 3.0 variables, in safe Rust.
//!
//! The FMI 3.0 side adds what differs: array variables (a value reference of an array stands
//! for its elements, and `nValues` must count them all), the independent variable `time`, the
//! FMI 3.0 types, and the FMI 3.0 state masks ([`Func3`]). Values reach the model as the FMI
//! 2.0 scalars the arrays are made of, so both versions compute the same numbers.

use super::machine::Func3;
use super::variables::{
    fmi3_variables_without_dependencies, type_name, Causality3, VarIndex3, TIME_VR,
};
use crate::fmi2::erased::ModelType;
use crate::fmi2::instance::{EventInfo, Instance};
use crate::fmi2::logging::Logger;
use crate::fmi2::machine::{CallResult, Failure, Interface, Mode};
use crate::fmi2::model::{Value, VarType};
use crate::fmi2::state::SavedState;
use std::ffi::CString;
use std::path::PathBuf;

/// One FMI 3.0 instance.
pub struct Instance3 {
    pub(crate) inner: Instance,
    vars: VarIndex3,
    /// The FMI 2.0 value references of the current call's elements (buffers reused).
    elements: Vec<u32>,
    /// A second element list (the knowns of a directional derivative).
    elements2: Vec<u32>,
    /// Where `time` sits among the current call's values.
    time_at: Vec<usize>,
    reals: Vec<f64>,
    values: Vec<Value>,
    bools: Vec<bool>,
    orders: Vec<i32>,
}

/// Checks the number of values of a call against the elements of its variables.
fn check_count(n_values: usize, elements: usize) -> CallResult {
    if n_values != elements {
        return Err(Failure::error(format!(
            "nValues = {n_values}, but the value references given have {elements} values (an array counts all its elements)"
        )));
    }
    Ok(())
}

impl Instance3 {
    /// A new instance for Co-Simulation or (`model_exchange`) Model Exchange.
    pub fn new(
        model_type: &'static ModelType,
        name: CString,
        logger: Logger,
        logging_on: bool,
        model_exchange: bool,
    ) -> CallResult<Instance3> {
        let table = (model_type.variables)().map_err(Failure::error)?;
        let inner =
            Instance::with_table(model_type, &table, name, logger, logging_on, model_exchange)
                .map_err(|f| Failure::error(f.message.replace("fmi2", "fmi3")))?;
        let vars = fmi3_variables_without_dependencies(&table)
            .and_then(VarIndex3::new)
            .map_err(Failure::error)?;
        Ok(Instance3 {
            inner,
            vars,
            elements: Vec::new(),
            elements2: Vec::new(),
            time_at: Vec::new(),
            reals: Vec::new(),
            values: Vec::new(),
            bools: Vec::new(),
            orders: Vec::new(),
        })
    }

    /// The FMI 2.0 instance underneath.
    pub fn inner(&mut self) -> &mut Instance {
        &mut self.inner
    }

    /// Takes the `resourcePath` (a directory path, or null).
    pub fn set_resource_path(&mut self, path: Result<PathBuf, String>) {
        self.inner.set_resource_path(path);
    }

    /// Checks the interface and the state mask of an FMI 3.0 function.
    pub fn check_state(&self, func: Func3) -> CallResult {
        let me = self.inner.is_model_exchange();
        let (own, this, other) = if me {
            (Interface::ModelExchange, "Model Exchange", "Co-Simulation")
        } else {
            (Interface::CoSimulation, "Co-Simulation", "Model Exchange")
        };
        let interface = func.interface();
        if interface != Interface::Common && interface != own {
            return Err(Failure::error(format!(
                "illegal call: {} is a {other} function, and this instance was instantiated for {this}",
                func.name()
            )));
        }
        if me
            && matches!(
                func,
                Func3::GetFmuState
                    | Func3::SetFmuState
                    | Func3::SerializedFmuStateSize
                    | Func3::SerializeFmuState
                    | Func3::DeserializeFmuState
            )
        {
            return Err(Failure::error(format!(
                "not supported: {} in Model Exchange (canGetAndSetFMUState=\"false\" and canSerializeFMUState=\"false\" in <ModelExchange>; FMU states are a Co-Simulation feature of this FMU)",
                func.name()
            )));
        }
        if func.allowed_in(self.inner.mode()) {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "illegal call sequence: {} is not allowed in state {}",
                func.name(),
                mode_name(self.inner.mode())
            )))
        }
    }

    // ----- value references -----

    /// Expands `vrs` (all of type `kind`) into their FMI 2.0 elements in `self.elements`;
    /// `time` (Float64 only) is left out and its positions are kept in `self.time_at`.
    /// Returns the number of values.
    fn expand(&mut self, vrs: &[u32], kind: VarType) -> CallResult<usize> {
        self.elements.clear();
        self.time_at.clear();
        let mut n = 0;
        for &vr in vrs {
            let v = self.vars.get(vr).ok_or_else(|| {
                Failure::error(format!(
                    "unknown value reference {vr} (model {})",
                    self.inner.model_type().identifier
                ))
            })?;
            if v.kind != kind {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is of type {}, not {}",
                    v.name,
                    type_name(v.kind),
                    type_name(kind)
                )));
            }
            if v.causality == Causality3::Independent {
                self.time_at.push(n);
                n += 1;
            } else {
                self.elements.extend_from_slice(&v.elements);
                n += v.elements.len();
            }
        }
        Ok(n)
    }

    /// Refuses a call of a type the models have no variable of; an empty call is fine.
    pub fn no_variables_of_type(&self, vrs: &[u32], type_name3: &str) -> CallResult {
        let Some(&vr) = vrs.first() else {
            return Ok(());
        };
        match self.vars.get(vr) {
            Some(v) => Err(Failure::error(format!(
                "variable {} (value reference {vr}) is of type {}, not {type_name3}",
                v.name,
                type_name(v.kind)
            ))),
            None => Err(Failure::error(format!(
                "unknown value reference {vr} (model {}); it has no {type_name3} variables",
                self.inner.model_type().identifier
            ))),
        }
    }

    /// `fmi3GetFloat64`.
    pub fn get_float64(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        let n = self.expand(vrs, VarType::Real)?;
        check_count(out.len(), n)?;
        if self.time_at.is_empty() {
            return self.inner.get_real(&self.elements, out);
        }
        self.reals.resize(self.elements.len(), 0.0);
        self.inner.get_real(&self.elements, &mut self.reals)?;
        let mut from_model = self.reals.iter();
        let mut times = self.time_at.iter().peekable();
        for (i, slot) in out.iter_mut().enumerate() {
            if times.peek() == Some(&&i) {
                times.next();
                *slot = self.inner.time;
            } else if let Some(&x) = from_model.next() {
                *slot = x;
            }
        }
        Ok(())
    }

    /// Refuses setting `time`.
    fn refuse_time(&self) -> CallResult {
        if self.time_at.is_empty() {
            Ok(())
        } else {
            Err(Failure::error(
                "variable time (value reference 999999) is the independent variable and cannot be set",
            ))
        }
    }

    /// `fmi3SetFloat64`.
    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64]) -> CallResult {
        let n = self.expand(vrs, VarType::Real)?;
        check_count(values.len(), n)?;
        self.refuse_time()?;
        self.values.clear();
        self.values.extend(values.iter().map(|&x| Value::Real(x)));
        self.inner.set(&self.elements, &self.values, VarType::Real)
    }

    /// `fmi3GetInt32`.
    pub fn get_int32(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        let n = self.expand(vrs, VarType::Integer)?;
        check_count(out.len(), n)?;
        self.inner.get_integer(&self.elements, out)
    }

    /// `fmi3SetInt32`.
    pub fn set_int32(&mut self, vrs: &[u32], values: &[i32]) -> CallResult {
        let n = self.expand(vrs, VarType::Integer)?;
        check_count(values.len(), n)?;
        self.values.clear();
        self.values
            .extend(values.iter().map(|&x| Value::Integer(i64::from(x))));
        self.inner
            .set(&self.elements, &self.values, VarType::Integer)
    }

    /// `fmi3GetBoolean` (as bytes: 1 true, 0 false).
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [u8]) -> CallResult {
        let n = self.expand(vrs, VarType::Boolean)?;
        check_count(out.len(), n)?;
        self.bools.clear();
        self.bools.resize(n, false);
        self.inner.get_boolean(&self.elements, &mut self.bools)?;
        for (slot, &b) in out.iter_mut().zip(&self.bools) {
            *slot = u8::from(b);
        }
        Ok(())
    }

    /// `fmi3SetBoolean` (any non-zero byte is true).
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[u8]) -> CallResult {
        let n = self.expand(vrs, VarType::Boolean)?;
        check_count(values.len(), n)?;
        self.values.clear();
        self.values
            .extend(values.iter().map(|&b| Value::Boolean(b != 0)));
        self.inner
            .set(&self.elements, &self.values, VarType::Boolean)
    }

    /// `fmi3GetString`: the strings, kept until the next `fmi3GetString` on this instance.
    pub fn get_string(&mut self, vrs: &[u32], n_values: usize) -> CallResult<&[CString]> {
        let n = self.expand(vrs, VarType::String)?;
        check_count(n_values, n)?;
        self.inner.get_string(&self.elements)
    }

    /// `fmi3SetString`.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> CallResult {
        let n = self.expand(vrs, VarType::String)?;
        check_count(values.len(), n)?;
        self.inner.set_string(&self.elements, values)
    }

    // ----- life cycle -----

    /// `fmi3EnterInitializationMode`: the experiment's times, then initialization mode (the
    /// tolerance is not used: the step is set by the model's solver parameters).
    pub fn enter_initialization_mode(&mut self, start: f64, stop: Option<f64>) -> CallResult {
        self.inner.setup_experiment(start, stop)?;
        self.inner.enter_initialization_mode()
    }

    /// `fmi3DoStep`: returns `lastSuccessfulTime`.
    pub fn do_step(&mut self, t: f64, h: f64) -> CallResult<f64> {
        self.inner.do_step(t, h)?;
        Ok(self.inner.time)
    }

    /// `fmi3UpdateDiscreteStates`.
    pub fn update_discrete_states(&mut self) -> CallResult<EventInfo> {
        self.inner.new_discrete_states()
    }

    /// `fmi3GetDirectionalDerivative`: unknowns and knowns may be arrays; `seed` has one
    /// value per known element, `sensitivity` one per unknown element.
    pub fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> CallResult {
        let nk = self.expand(knowns, VarType::Real)?;
        self.refuse_time_as("knowns")?;
        std::mem::swap(&mut self.elements, &mut self.elements2);
        let nu = self.expand(unknowns, VarType::Real)?;
        self.refuse_time_as("unknowns")?;
        if seed.len() != nk {
            return Err(Failure::error(format!(
                "nSeed = {}, but the knowns have {nk} values",
                seed.len()
            )));
        }
        if sensitivity.len() != nu {
            return Err(Failure::error(format!(
                "nSensitivity = {}, but the unknowns have {nu} values",
                sensitivity.len()
            )));
        }
        self.inner
            .get_directional_derivative(&self.elements, &self.elements2, seed, sensitivity)
    }

    fn refuse_time_as(&self, what: &str) -> CallResult {
        if self.time_at.is_empty() {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "time (value reference {TIME_VR}) cannot be among the {what} of a directional derivative"
            )))
        }
    }

    /// `fmi3GetOutputDerivatives`: `orders` has one entry per value reference, `out` one
    /// value per element.
    pub fn get_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> CallResult {
        self.orders.clear();
        let mut count = 0;
        for (&vr, &order) in vrs.iter().zip(orders) {
            let n = self.expand(std::slice::from_ref(&vr), VarType::Real)?;
            self.refuse_time_as("variables")?;
            self.orders.extend(std::iter::repeat_n(order, n));
            count += n;
        }
        check_count(out.len(), count)?;
        self.expand(vrs, VarType::Real)?;
        self.inner
            .get_real_output_derivatives(&self.elements, &self.orders, out)
    }

    // ----- FMU states -----

    /// This instance's state.
    pub fn snapshot(&self) -> SavedState {
        self.inner.snapshot()
    }

    /// Makes `saved` this instance's state.
    pub fn restore(&mut self, saved: &SavedState) -> CallResult {
        self.inner.restore(saved)
    }
}

/// The FMI 3.0 name of a state.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::StepComplete => "Step Mode",
        Mode::StepFailed | Mode::StepCanceled => "Step Discarded",
        Mode::StepInProgress => "Step Mode (in progress)",
        Mode::Instantiated => "Instantiated",
        Mode::InitializationMode => "Initialization Mode",
        Mode::Terminated => "Terminated",
        Mode::Error => "Error",
        Mode::Fatal => "Fatal",
        Mode::EventMode => "Event Mode",
        Mode::ContinuousTimeMode => "Continuous-Time Mode",
    }
}

/// FMI 2.0 names in a message of the shared layer, in FMI 3.0 words.
pub fn fmi3_wording(msg: &str) -> String {
    const NAMES: [(&str, &str); 16] = [
        ("fmi2GetReal", "fmi3GetFloat64"),
        ("fmi2SetReal", "fmi3SetFloat64"),
        ("fmi2GetInteger", "fmi3GetInt32"),
        ("fmi2SetInteger", "fmi3SetInt32"),
        ("fmi2Integer", "fmi3Int32"),
        ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
        ("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
        ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
        ("fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"),
        ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"),
        ("FMUstate", "FMUState"),
        ("dvKnown", "seed"),
        ("dvUnknown", "sensitivity"),
        ("fmi2Instantiate", "fmi3Instantiate"),
        ("nx = ", "nContinuousStates = "),
        ("ni = ", "nEventIndicators = "),
    ];
    let mut s = msg.to_string();
    for (from, to) in NAMES {
        if s.contains(from) {
            s = s.replace(from, to);
        }
    }
    s.replace("fmi2", "fmi3")
}
