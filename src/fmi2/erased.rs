//! [`ModelType`]: one FMU of the binary, built from any [`Model`] and stored in a registry.
//!
//! The layer holds models as `Box<dyn DynModel>` (object safe, implemented for every
//! [`Model`]) and their FMU states as `Box<dyn Any>`; a [`ModelType`] carries the model's
//! static side (variables, model description, documentation, state encoding) as plain
//! function pointers, so that a registry is a `static` array of them.

use super::model::Value;
use super::model::{Budget, DefaultExperiment, Model, PhysicsExpected, StepError, Variable};
use super::variables::{canonical_text, fnv1a128, format_guid, GUID_LEN};
use std::any::Any;
use std::path::Path;
use std::sync::OnceLock;

/// Declares [`DynModel`] with the given methods and implements it for every [`Model`] by
/// forwarding each to the `Model` method of the same name.
macro_rules! dyn_model {
    ($(fn $name:ident(&mut self $(, $arg:ident: $ty:ty)* $(,)?) $(-> $ret:ty)?;)*) => {
        /// The instance side of a [`Model`], object safe.
        pub trait DynModel: Send {
            $(fn $name(&mut self $(, $arg: $ty)*) $(-> $ret)?;)*
            fn save(&self) -> Box<dyn Any + Send>;
            /// Restores a state of this model type (checked by [`ModelType::check_state`]).
            fn restore(&mut self, state: &(dyn Any + Send)) -> Result<(), String>;
        }

        impl<M: Model> DynModel for M {
            $(fn $name(&mut self $(, $arg: $ty)*) $(-> $ret)? {
                Model::$name(self $(, $arg)*)
            })*
            fn save(&self) -> Box<dyn Any + Send> {
                Box::new(Model::save(self))
            }
            fn restore(&mut self, state: &(dyn Any + Send)) -> Result<(), String> {
                let state = state
                    .downcast_ref::<M::State>()
                    .ok_or_else(|| format!("the FMU state does not belong to {}", M::IDENTIFIER))?;
                Model::restore(self, state)
            }
        }
    };
}

dyn_model! {
    fn set_start_time(&mut self, start: f64);
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64], budget: &Budget) -> Result<(), String>;
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<(), String>;
    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), String>;
    fn get_string(&mut self, vrs: &[u32], out: &mut [String]) -> Result<(), String>;
    fn set_string(
        &mut self,
        vrs: &[u32],
        values: &[&str],
        warnings: &mut Vec<String>,
    ) -> Result<(), String>;
    fn set_resources(&mut self, resources: Result<&Path, &str>);
    fn set(
        &mut self,
        vrs: &[u32],
        values: &[Value],
        warnings: &mut Vec<String>,
    ) -> Result<(), String>;
    fn exit_initialization(&mut self, budget: &Budget) -> Result<(), String>;
    fn step_to(&mut self, from: f64, to: f64, budget: &Budget) -> Result<(), StepError>;
    fn set_input_derivatives(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String>;
    fn get_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> Result<(), String>;
    fn me_initialize(&mut self) -> Result<(), String>;
    fn me_set_time(&mut self, time: f64);
    fn me_set_states(&mut self, x: &[f64]) -> Result<(), String>;
    fn me_states(&mut self, x: &mut [f64], budget: &Budget) -> Result<(), String>;
    fn me_nominals(&mut self, x: &mut [f64], budget: &Budget) -> Result<(), String>;
    fn me_derivatives(&mut self, dx: &mut [f64], budget: &Budget) -> Result<(), String>;
    fn me_event_update(&mut self) -> Result<Option<f64>, String>;
    fn me_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), String>;
}

/// A decoded model state and the number of bytes it took.
pub type Decoded = (Box<dyn Any + Send>, usize);

/// One FMU of the binary: a [`Model`]'s static side behind function pointers.
pub struct ModelType {
    /// `modelIdentifier`.
    pub identifier: &'static str,
    pub description: &'static str,
    pub source: &'static str,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub start_time: &'static str,
    /// [`Model::RESOURCE_DIRS`].
    pub resource_dirs: &'static [&'static str],
    /// [`Model::MODEL_EXCHANGE`].
    pub model_exchange: bool,
    /// [`Model::CONTINUOUS_STATES`].
    pub continuous_states: usize,
    pub variables: fn() -> Result<Vec<Variable>, String>,
    pub default_experiment: fn() -> Result<DefaultExperiment, String>,
    pub documentation: fn() -> Result<String, String>,
    new: fn() -> Result<Box<dyn DynModel>, String>,
    encode: fn(&(dyn Any + Send)) -> Result<Vec<u8>, String>,
    decode: fn(&[u8]) -> Result<Decoded, String>,
    check: fn(&(dyn Any + Send), PhysicsExpected, f64) -> Result<(), String>,
    /// The instantiation token, cached in a fixed-size array: a process-lifetime heap
    /// allocation inside the shared library would never be freed, so an importer that loads
    /// and unloads the FMU for each run (FMPy does) would leak it on every load.
    guid: OnceLock<Result<[u8; GUID_LEN], String>>,
    /// The FMI 3.0 instantiation token, cached the same way (`fmi3Instantiate*` compares it
    /// with every model's).
    token3: OnceLock<Result<[u8; GUID_LEN], String>>,
}

fn new_model<M: Model>() -> Result<Box<dyn DynModel>, String> {
    Ok(Box::new(M::new()?))
}

fn encode_state<M: Model>(state: &(dyn Any + Send)) -> Result<Vec<u8>, String> {
    let state = state
        .downcast_ref::<M::State>()
        .ok_or_else(|| format!("the FMU state does not belong to {}", M::IDENTIFIER))?;
    postcard::to_allocvec(state).map_err(|e| e.to_string())
}

/// Decodes the model's state from the front of `bytes`; returns it and the bytes used.
fn decode_state<M: Model>(bytes: &[u8]) -> Result<Decoded, String> {
    let (state, rest): (M::State, &[u8]) =
        postcard::take_from_bytes(bytes).map_err(|e| e.to_string())?;
    Ok((Box::new(state), bytes.len() - rest.len()))
}

fn check_state<M: Model>(
    state: &(dyn Any + Send),
    expected: PhysicsExpected,
    time: f64,
) -> Result<(), String> {
    let state = state
        .downcast_ref::<M::State>()
        .ok_or_else(|| format!("the FMU state does not belong to {}", M::IDENTIFIER))?;
    M::check_state(state, expected, time)
}

impl ModelType {
    /// The entry of model `M`.
    pub const fn of<M: Model>() -> ModelType {
        ModelType {
            identifier: M::IDENTIFIER,
            description: M::DESCRIPTION,
            source: M::SOURCE,
            can_interpolate_inputs: M::CAN_INTERPOLATE_INPUTS,
            max_output_derivative_order: M::MAX_OUTPUT_DERIVATIVE_ORDER,
            start_time: M::START_TIME,
            resource_dirs: M::RESOURCE_DIRS,
            model_exchange: M::MODEL_EXCHANGE,
            continuous_states: M::CONTINUOUS_STATES,
            variables: M::variables,
            default_experiment: M::default_experiment,
            documentation: M::documentation,
            new: new_model::<M>,
            encode: encode_state::<M>,
            decode: decode_state::<M>,
            check: check_state::<M>,
            guid: OnceLock::new(),
            token3: OnceLock::new(),
        }
    }

    /// A new model with its start values.
    pub fn new_model(&self) -> Result<Box<dyn DynModel>, String> {
        (self.new)()
    }

    /// The `postcard` encoding of a state of this model.
    pub fn encode_state(&self, state: &(dyn Any + Send)) -> Result<Vec<u8>, String> {
        (self.encode)(state)
    }

    /// Decodes a state of this model from the front of `bytes`: the state and the bytes used.
    pub fn decode_state(&self, bytes: &[u8]) -> Result<Decoded, String> {
        (self.decode)(bytes)
    }

    /// [`Model::check_state`].
    pub fn check_state(
        &self,
        state: &(dyn Any + Send),
        expected: PhysicsExpected,
        time: f64,
    ) -> Result<(), String> {
        (self.check)(state, expected, time)
    }

    /// The canonical text of the variable table; the GUID is its hash.
    pub fn table_text(&self) -> Result<String, String> {
        Ok(canonical_text(
            self.identifier,
            self.model_exchange,
            &(self.variables)()?,
        ))
    }

    /// The instantiation token: FNV-1a 128 of [`ModelType::table_text`], formatted as a GUID.
    /// The table is built, hashed and dropped (not cached) for the reason given at `guid`.
    pub fn guid(&self) -> Result<&str, String> {
        let cached = self.guid.get_or_init(|| {
            let g = format_guid(fnv1a128(self.table_text()?.as_bytes()));
            <[u8; GUID_LEN]>::try_from(g.as_bytes())
                .map_err(|_| format!("internal error: GUID {g} is not {GUID_LEN} bytes long"))
        });
        match cached {
            Ok(bytes) => std::str::from_utf8(bytes).map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        }
    }

    /// The FMI 3.0 instantiation token ([`crate::fmi3::variables::instantiation_token`]),
    /// computed once.
    pub fn token3(&self) -> Result<&str, String> {
        let cached = self.token3.get_or_init(|| {
            let t = crate::fmi3::variables::instantiation_token(
                self.identifier,
                self.model_exchange,
                &(self.variables)()?,
            )?;
            <[u8; GUID_LEN]>::try_from(t.as_bytes())
                .map_err(|_| format!("internal error: token {t} is not {GUID_LEN} bytes long"))
        });
        match cached {
            Ok(bytes) => std::str::from_utf8(bytes).map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        }
    }

    /// The committed model description, relative to the workspace root.
    pub fn committed_path(&self) -> String {
        format!("modelDescription/{}.xml", self.identifier)
    }
}

/// The model of `registry` with instantiation token `guid`.
pub fn find_by_guid<'a>(registry: &'a [ModelType], guid: &str) -> Option<&'a ModelType> {
    registry
        .iter()
        .find(|m| m.guid().is_ok_and(|own| own == guid))
}
