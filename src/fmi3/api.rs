//! The exported FMI 3.0 functions: thin shells in the manner of [`crate::fmi2::api`].
//!
//! [`guard`] null-checks the instance, checks the FMI 3.0 state mask, runs the body inside
//! `catch_unwind` and maps the result to `fmi3Status` (logging the message of any failure).
//! Bodies turn C pointers into slices and strings with the FMI 2.0 layer's checked helpers
//! and call the safe methods of [`Instance3`]. Functions of features this FMU does not declare
//! (clocks, configuration mode, event mode in Co-Simulation, adjoint derivatives, per-element
//! dependencies, scheduled execution, types without variables) are exported, so that every
//! importer can load the binary, and refuse with a message.
//!
//! # Safety (common to every function)
//!
//! The caller must follow the FMI 3.0 standard: an instance is null or a pointer returned by
//! an `fmi3Instantiate*` function and not yet freed; a non-null array pointer points to at
//! least as many valid elements as its length argument says; a non-null string is
//! NUL-terminated; an FMU state pointer is null or was returned by this FMU and not yet freed;
//! one instance is not used by two threads at the same time.

#![allow(non_snake_case)]

use super::instance::Instance3;
use super::machine::Func3;
use super::types::*;
use crate::fmi2::api::{c_str, fmu_state, out, panic_message, slice, slice_mut, state_box};
use crate::fmi2::erased::ModelType;
use crate::fmi2::logging::{c_string, LogCategory, LogFunc, Logger};
use crate::fmi2::machine::{CallResult, Failure};
use crate::fmi2::types::Fmi2Status;
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::ptr;

/// The common shell of every function that takes an instance.
///
/// # Safety
/// `c` must be null or a live instance (see the module's safety section).
unsafe fn guard(
    c: Fmi3Instance,
    func: Func3,
    body: impl FnOnce(&mut Instance3) -> CallResult,
) -> Fmi3Status {
    if c.is_null() {
        return Fmi3Status::Error;
    }
    // SAFETY: a non-null `c` is a live `Box<Instance3>` from fmi3Instantiate*, used by one
    // thread at a time (the caller's contract).
    let inst = unsafe { &mut *(c as *mut Instance3) };
    if let Err(f) = inst.check_state(func) {
        inst.inner.log(
            f.status,
            LogCategory::StatusError,
            &format!("{}: {}", func.name(), f.message),
        );
        return f.status.into();
    }
    match catch_unwind(AssertUnwindSafe(|| body(&mut *inst))) {
        Ok(Ok(())) => Fmi3Status::Ok,
        Ok(Err(f)) => {
            let category = if f.status >= Fmi2Status::Discard {
                LogCategory::StatusError
            } else {
                LogCategory::StatusWarning
            };
            inst.inner.log(
                f.status,
                category,
                &format!("{}: {}", func.name(), f.message),
            );
            f.status.into()
        }
        Err(payload) => {
            inst.inner.mark_fatal();
            inst.inner.log(
                Fmi2Status::Fatal,
                LogCategory::StatusError,
                &format!(
                    "{}: internal error (panic: {}); the instance is unusable, free it",
                    func.name(),
                    panic_message(&*payload)
                ),
            );
            Fmi3Status::Fatal
        }
    }
}

/// Writes a Boolean out-parameter.
fn boolean(b: bool) -> Fmi3Boolean {
    if b {
        FMI3_TRUE
    } else {
        FMI3_FALSE
    }
}

/// Returns `"3.0"`.
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// Enables or disables log categories (all of them when `nCategories` is 0).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: Fmi3Instance,
    loggingOn: Fmi3Boolean,
    nCategories: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetDebugLogging, |inst| {
            let ptrs = slice(categories, nCategories, "categories[]")?;
            let mut names = Vec::with_capacity(ptrs.len());
            for (i, &p) in ptrs.iter().enumerate() {
                names.push(c_str(p, &format!("categories[{i}]"))?);
            }
            inst.inner
                .set_debug_logging(loggingOn != FMI3_FALSE, &names)
        })
    }
}

/// Exports `fmi3InstantiateModelExchange`, `fmi3InstantiateCoSimulation` and
/// `fmi3InstantiateScheduledExecution` over a registry of models, as
/// [`crate::export_fmi2_instantiate`] does for FMI 2.0.
#[macro_export]
macro_rules! export_fmi3_instantiate {
    ($registry:expr) => {
        /// Creates a Model Exchange instance of the model whose instantiation token is
        /// `instantiationToken`; null (after logging why) on any error.
        ///
        /// # Safety
        /// See [`vbi::fmi3::api`].
        #[no_mangle]
        pub unsafe extern "C" fn fmi3InstantiateModelExchange(
            instance_name: $crate::fmi3::types::Fmi3String,
            token: $crate::fmi3::types::Fmi3String,
            resource_path: $crate::fmi3::types::Fmi3String,
            visible: $crate::fmi3::types::Fmi3Boolean,
            logging_on: $crate::fmi3::types::Fmi3Boolean,
            env: $crate::fmi3::types::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi2::logging::Fmi3LogMessageCallback>,
        ) -> $crate::fmi3::types::Fmi3Instance {
            let _ = visible;
            let registry: &'static [$crate::fmi2::ModelType] = &$registry;
            // SAFETY: forwarded from the importer, under the same contract.
            unsafe {
                $crate::fmi3::api::instantiate(
                    registry,
                    $crate::fmi3::api::Request {
                        instance_name,
                        token,
                        resource_path,
                        logging_on,
                        env,
                        log_message,
                        model_exchange: true,
                        event_mode_used: 0,
                    },
                )
            }
        }

        /// Creates a Co-Simulation instance (without event mode, intermediate update or
        /// early return) of the model whose instantiation token is `instantiationToken`;
        /// null (after logging why) on any error.
        ///
        /// # Safety
        /// See [`vbi::fmi3::api`].
        #[no_mangle]
        #[allow(clippy::too_many_arguments)]
        pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
            instance_name: $crate::fmi3::types::Fmi3String,
            token: $crate::fmi3::types::Fmi3String,
            resource_path: $crate::fmi3::types::Fmi3String,
            visible: $crate::fmi3::types::Fmi3Boolean,
            logging_on: $crate::fmi3::types::Fmi3Boolean,
            event_mode_used: $crate::fmi3::types::Fmi3Boolean,
            early_return_allowed: $crate::fmi3::types::Fmi3Boolean,
            required_intermediate_variables: *const $crate::fmi3::types::Fmi3ValueReference,
            n_required_intermediate_variables: usize,
            env: $crate::fmi3::types::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi2::logging::Fmi3LogMessageCallback>,
            intermediate_update: $crate::fmi3::types::Fmi3IntermediateUpdateCallback,
        ) -> $crate::fmi3::types::Fmi3Instance {
            // No early return and no intermediate update: the steps are synchronous.
            let _ = (
                visible,
                early_return_allowed,
                required_intermediate_variables,
                n_required_intermediate_variables,
                intermediate_update,
            );
            let registry: &'static [$crate::fmi2::ModelType] = &$registry;
            // SAFETY: forwarded from the importer, under the same contract.
            unsafe {
                $crate::fmi3::api::instantiate(
                    registry,
                    $crate::fmi3::api::Request {
                        instance_name,
                        token,
                        resource_path,
                        logging_on,
                        env,
                        log_message,
                        model_exchange: false,
                        event_mode_used,
                    },
                )
            }
        }

        /// Scheduled Execution is not supported: logs why and returns null.
        ///
        /// # Safety
        /// See [`vbi::fmi3::api`].
        #[no_mangle]
        #[allow(clippy::too_many_arguments)]
        pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
            instance_name: $crate::fmi3::types::Fmi3String,
            token: $crate::fmi3::types::Fmi3String,
            resource_path: $crate::fmi3::types::Fmi3String,
            visible: $crate::fmi3::types::Fmi3Boolean,
            logging_on: $crate::fmi3::types::Fmi3Boolean,
            env: $crate::fmi3::types::Fmi3InstanceEnvironment,
            log_message: Option<$crate::fmi2::logging::Fmi3LogMessageCallback>,
            clock_update: $crate::fmi3::types::Fmi3ClockUpdateCallback,
            lock_preemption: $crate::fmi3::types::Fmi3PreemptionCallback,
            unlock_preemption: $crate::fmi3::types::Fmi3PreemptionCallback,
        ) -> $crate::fmi3::types::Fmi3Instance {
            let _ = (
                token,
                resource_path,
                visible,
                clock_update,
                lock_preemption,
                unlock_preemption,
            );
            // SAFETY: forwarded from the importer, under the same contract.
            unsafe {
                $crate::fmi3::api::refuse_scheduled_execution(
                    instance_name,
                    logging_on,
                    env,
                    log_message,
                )
            }
        }
    };
}

/// The arguments of an `fmi3Instantiate*` call that matter here.
pub struct Request {
    pub instance_name: Fmi3String,
    pub token: Fmi3String,
    pub resource_path: Fmi3String,
    pub logging_on: Fmi3Boolean,
    pub env: Fmi3InstanceEnvironment,
    pub log_message: Option<crate::fmi2::logging::Fmi3LogMessageCallback>,
    pub model_exchange: bool,
    pub event_mode_used: Fmi3Boolean,
}

fn function_name(model_exchange: bool) -> &'static str {
    if model_exchange {
        "fmi3InstantiateModelExchange"
    } else {
        "fmi3InstantiateCoSimulation"
    }
}

/// The model of `registry` whose FMI 3.0 instantiation token is `token`.
fn find_by_token(registry: &'static [ModelType], token: &str) -> Option<&'static ModelType> {
    registry
        .iter()
        .find(|m| m.token3().is_ok_and(|own| own == token))
}

/// `fmi3InstantiateModelExchange` / `fmi3InstantiateCoSimulation` over `registry`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn instantiate(registry: &'static [ModelType], r: Request) -> Fmi3Instance {
    catch_unwind(AssertUnwindSafe(|| {
        let logger = Logger {
            func: LogFunc::Fmi3(r.log_message),
            env: r.env,
        };
        let func = function_name(r.model_exchange);
        // With loggingOn = false the callback must not be called (FMI 3.0, 2.3.1).
        let fail = |name: &str, msg: String| -> Fmi3Instance {
            if r.logging_on != FMI3_FALSE {
                logger.log(
                    &c_string(name),
                    Fmi2Status::Error,
                    LogCategory::StatusError,
                    &format!("{func}: {msg}"),
                );
            }
            ptr::null_mut()
        };
        // SAFETY: the caller's contract for strings.
        let name = match unsafe { c_str(r.instance_name, "instanceName") } {
            Ok(n) if !n.trim().is_empty() => n,
            Ok(_) => return fail("", "instanceName is empty".into()),
            Err(f) => return fail("", f.message),
        };
        if r.event_mode_used != FMI3_FALSE {
            return fail(
                name,
                "eventModeUsed = true, but the FMU has no event mode in Co-Simulation (hasEventMode=\"false\")".into(),
            );
        }
        // SAFETY: the caller's contract for strings.
        let model_type = match unsafe { c_str(r.token, "instantiationToken") } {
            Ok(t) => match find_by_token(registry, t) {
                Some(m) => m,
                None => {
                    return fail(
                        name,
                        format!(
                            "instantiationToken {t} does not match the token of any FMI 3.0 model of this binary (see the instantiationToken of its modelDescription.xml)"
                        ),
                    )
                }
            },
            Err(f) => return fail(name, f.message),
        };
        let path = if r.resource_path.is_null() {
            Err("no resourcePath was given (null)".to_string())
        } else {
            // SAFETY: non-null; NUL-terminated by the caller's contract for strings.
            let bytes = unsafe { CStr::from_ptr(r.resource_path) }.to_bytes();
            use std::os::unix::ffi::OsStrExt;
            Ok(PathBuf::from(std::ffi::OsStr::from_bytes(bytes)))
        };
        match Instance3::new(
            model_type,
            c_string(name),
            logger,
            r.logging_on != FMI3_FALSE,
            r.model_exchange,
        ) {
            Ok(mut inst) => {
                inst.set_resource_path(path);
                inst.inner.log_event("instantiated");
                Box::into_raw(Box::new(inst)) as Fmi3Instance
            }
            Err(f) => fail(name, f.message),
        }
    }))
    .unwrap_or(ptr::null_mut())
}

/// Logs that Scheduled Execution is not supported (if `loggingOn`); returns null.
///
/// # Safety
/// See the module documentation.
pub unsafe fn refuse_scheduled_execution(
    instance_name: Fmi3String,
    logging_on: Fmi3Boolean,
    env: Fmi3InstanceEnvironment,
    log_message: Option<crate::fmi2::logging::Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    let _ = catch_unwind(|| {
        if logging_on == FMI3_FALSE {
            return;
        }
        let logger = Logger {
            func: LogFunc::Fmi3(log_message),
            env,
        };
        // SAFETY: the caller's contract for strings.
        let name = unsafe { c_str(instance_name, "instanceName") }.unwrap_or("");
        logger.log(
            &c_string(name),
            Fmi2Status::Error,
            LogCategory::StatusError,
            "fmi3InstantiateScheduledExecution: not supported: the FMU implements Co-Simulation and Model Exchange, not Scheduled Execution",
        );
    });
    ptr::null_mut()
}

/// Frees an instance (null is ignored), in every state.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: Fmi3Instance) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        // SAFETY: a live instance from fmi3Instantiate*, freed exactly once.
        let inst = unsafe { Box::from_raw(c as *mut Instance3) };
        inst.inner.log_event("freed");
        drop(inst);
    });
}

/// Sets the experiment's start and stop time and enters initialization mode (the tolerance
/// is not used).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: Fmi3Instance,
    toleranceDefined: Fmi3Boolean,
    tolerance: Fmi3Float64,
    startTime: Fmi3Float64,
    stopTimeDefined: Fmi3Boolean,
    stopTime: Fmi3Float64,
) -> Fmi3Status {
    let _ = (toleranceDefined, tolerance);
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::EnterInitializationMode, |inst| {
            let stop = (stopTimeDefined != FMI3_FALSE).then_some(stopTime);
            inst.enter_initialization_mode(startTime, stop)
        })
    }
}

/// Validates the parameters (an invalid one is named in the error) and starts the simulation
/// (Co-Simulation: Step Mode; Model Exchange: Event Mode).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::ExitInitializationMode, |i| {
            i.inner.exit_initialization_mode()
        })
    }
}

/// Model Exchange: enters Event Mode.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe { guard(c, Func3::EnterEventMode, |i| i.inner.enter_event_mode()) }
}

/// Terminates the simulation run.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe { guard(c, Func3::Terminate, |i| i.inner.terminate()) }
}

/// Returns to Instantiated with the start values.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe { guard(c, Func3::Reset, |i| i.inner.reset()) }
}

/// Reads Float64 variables (arrays give all their elements; `time` is the current time).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *mut Fmi3Float64,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetFloat64, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let out = slice_mut(values, nValues, "values[]")?;
            inst.get_float64(vrs, out)
        })
    }
}

/// Writes Float64 parameters and inputs.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *const Fmi3Float64,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetFloat64, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let values = slice(values, nValues, "values[]")?;
            inst.set_float64(vrs, values)
        })
    }
}

/// Reads Int32 variables.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *mut Fmi3Int32,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetInt32, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let out = slice_mut(values, nValues, "values[]")?;
            inst.get_int32(vrs, out)
        })
    }
}

/// Writes Int32 parameters.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *const Fmi3Int32,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetInt32, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let values = slice(values, nValues, "values[]")?;
            inst.set_int32(vrs, values)
        })
    }
}

/// Reads Boolean variables.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *mut Fmi3Boolean,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetBoolean, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let out = slice_mut(values, nValues, "values[]")?;
            inst.get_boolean(vrs, out)
        })
    }
}

/// Writes Boolean parameters.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *const Fmi3Boolean,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetBoolean, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let values = slice(values, nValues, "values[]")?;
            inst.set_boolean(vrs, values)
        })
    }
}

/// Reads String variables; the pointers stay valid until the next `fmi3GetString` on this
/// instance or its `fmi3FreeInstance`.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *mut Fmi3String,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetString, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let out = slice_mut(values, nValues, "values[]")?;
            let strings = inst.get_string(vrs, nValues)?;
            for (slot, s) in out.iter_mut().zip(strings) {
                *slot = s.as_ptr();
            }
            Ok(())
        })
    }
}

/// Writes String parameters; a null or non-UTF-8 string is refused before anything is
/// written.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *const Fmi3String,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetString, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let ptrs = slice(values, nValues, "values[]")?;
            let mut strings = Vec::with_capacity(ptrs.len());
            for (i, &p) in ptrs.iter().enumerate() {
                strings.push(c_str(p, &format!("values[{i}]"))?);
            }
            inst.set_string(vrs, &strings)
        })
    }
}

/// Getters and setters of the types no model has a variable of: an empty call succeeds, any
/// value reference is refused with its variable's actual type.
macro_rules! no_variables_of_type {
    ($get:ident, $fget:ident, $set:ident, $fset:ident, $t:ty, $name:literal) => {
        #[doc = concat!("No model has ", $name, " variables: refuses any value reference.")]
        ///
        /// # Safety
        /// See the module documentation.
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            c: Fmi3Instance,
            valueReferences: *const Fmi3ValueReference,
            nValueReferences: usize,
            values: *mut $t,
            nValues: usize,
        ) -> Fmi3Status {
            let _ = (values, nValues);
            // SAFETY: the caller's contract (module documentation).
            unsafe {
                guard(c, Func3::$fget, |inst| {
                    let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
                    inst.no_variables_of_type(vrs, $name)
                })
            }
        }

        #[doc = concat!("No model has ", $name, " variables: refuses any value reference.")]
        ///
        /// # Safety
        /// See the module documentation.
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            c: Fmi3Instance,
            valueReferences: *const Fmi3ValueReference,
            nValueReferences: usize,
            values: *const $t,
            nValues: usize,
        ) -> Fmi3Status {
            let _ = (values, nValues);
            // SAFETY: the caller's contract (module documentation).
            unsafe {
                guard(c, Func3::$fset, |inst| {
                    let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
                    inst.no_variables_of_type(vrs, $name)
                })
            }
        }
    };
}

no_variables_of_type!(
    fmi3GetFloat32,
    GetFloat32,
    fmi3SetFloat32,
    SetFloat32,
    f32,
    "Float32"
);
no_variables_of_type!(fmi3GetInt8, GetInt8, fmi3SetInt8, SetInt8, i8, "Int8");
no_variables_of_type!(fmi3GetUInt8, GetUInt8, fmi3SetUInt8, SetUInt8, u8, "UInt8");
no_variables_of_type!(fmi3GetInt16, GetInt16, fmi3SetInt16, SetInt16, i16, "Int16");
no_variables_of_type!(
    fmi3GetUInt16,
    GetUInt16,
    fmi3SetUInt16,
    SetUInt16,
    u16,
    "UInt16"
);
no_variables_of_type!(
    fmi3GetUInt32,
    GetUInt32,
    fmi3SetUInt32,
    SetUInt32,
    u32,
    "UInt32"
);
no_variables_of_type!(fmi3GetInt64, GetInt64, fmi3SetInt64, SetInt64, i64, "Int64");
no_variables_of_type!(
    fmi3GetUInt64,
    GetUInt64,
    fmi3SetUInt64,
    SetUInt64,
    u64,
    "UInt64"
);

/// No model has Binary variables: refuses any value reference.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *mut usize,
    values: *mut Fmi3Binary,
    nValues: usize,
) -> Fmi3Status {
    let _ = (valueSizes, values, nValues);
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetBinary, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            inst.no_variables_of_type(vrs, "Binary")
        })
    }
}

/// No model has Binary variables: refuses any value reference.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *const usize,
    values: *const Fmi3Binary,
    nValues: usize,
) -> Fmi3Status {
    let _ = (valueSizes, values, nValues);
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetBinary, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            inst.no_variables_of_type(vrs, "Binary")
        })
    }
}

/// No model has clocks: refuses any value reference.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *mut Fmi3Clock,
) -> Fmi3Status {
    let _ = values;
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetClock, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            inst.no_variables_of_type(vrs, "Clock")
        })
    }
}

/// No model has clocks: refuses any value reference.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    values: *const Fmi3Clock,
) -> Fmi3Status {
    let _ = values;
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetClock, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            inst.no_variables_of_type(vrs, "Clock")
        })
    }
}

/// Refuses a call of a feature the FMU does not declare.
///
/// # Safety
/// See the module documentation.
unsafe fn not_supported(c: Fmi3Instance, func: Func3, why: &'static str) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, func, |_| {
            Err(Failure::error(format!("not supported: {why}")))
        })
    }
}

const NO_PER_ELEMENT_DEPENDENCIES: &str = "the FMU does not provide per-element dependencies (providesPerElementDependencies=\"false\"); the dependencies are in <ModelStructure>";
const NO_CLOCKS: &str = "the FMU has no clocks";
const NO_CONFIGURATION: &str =
    "the FMU has no structural parameters, so there is no configuration mode";

/// Not supported (no per-element dependencies).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: Fmi3Instance,
    valueReference: Fmi3ValueReference,
    nDependencies: *mut usize,
) -> Fmi3Status {
    let _ = (valueReference, nDependencies);
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        not_supported(
            c,
            Func3::GetNumberOfVariableDependencies,
            NO_PER_ELEMENT_DEPENDENCIES,
        )
    }
}

/// Not supported (no per-element dependencies).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: Fmi3Instance,
    dependent: Fmi3ValueReference,
    elementIndicesOfDependent: *mut usize,
    independents: *mut Fmi3ValueReference,
    elementIndicesOfIndependents: *mut usize,
    dependencyKinds: *mut Fmi3DependencyKind,
    nDependencies: usize,
) -> Fmi3Status {
    let _ = (
        dependent,
        elementIndicesOfDependent,
        independents,
        elementIndicesOfIndependents,
        dependencyKinds,
        nDependencies,
    );
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        not_supported(
            c,
            Func3::GetVariableDependencies,
            NO_PER_ELEMENT_DEPENDENCIES,
        )
    }
}

/// Saves the FMU state in `*FMUState` (a new one if `*FMUState` is null); Co-Simulation only.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    c: Fmi3Instance,
    FMUState: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetFmuState, |inst| {
            fmu_state::save(FMUState, inst.snapshot())?;
            inst.inner
                .log_event(&format!("FMU state saved at t = {}", inst.inner.time));
            Ok(())
        })
    }
}

/// Restores a saved FMU state.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: Fmi3Instance, FMUState: Fmi3FmuState) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetFmuState, |inst| {
            inst.restore(&state_box(FMUState, "FMUState")?.state)?;
            inst.inner
                .log_event(&format!("FMU state restored at t = {}", inst.inner.time));
            Ok(())
        })
    }
}

/// Frees a saved FMU state and sets `*FMUState` to null (a null `*FMUState` is ignored).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    c: Fmi3Instance,
    FMUState: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    // FMI 3.0: "If a null pointer is provided, the call is ignored".
    unsafe {
        guard(c, Func3::FreeFmuState, |_| {
            if FMUState.is_null() {
                return Ok(());
            }
            fmu_state::free(FMUState)
        })
    }
}

/// The size of the serialized form of a saved state.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: Fmi3Instance,
    FMUState: Fmi3FmuState,
    size: *mut usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SerializedFmuStateSize, |_| {
            fmu_state::size(FMUState, size)
        })
    }
}

/// Serializes a saved state into `serializedState[0..size]`.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: Fmi3Instance,
    FMUState: Fmi3FmuState,
    serializedState: *mut Fmi3Byte,
    size: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SerializeFmuState, |_| {
            fmu_state::serialize(FMUState, serializedState, size)
        })
    }
}

/// Checks and decodes a serialized state into `*FMUState` (a new one if it is null).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: Fmi3Instance,
    serializedState: *const Fmi3Byte,
    size: usize,
    FMUState: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::DeserializeFmuState, |inst| {
            fmu_state::deserialize(inst.inner.model_type(), serializedState, size, FMUState)
        })
    }
}

/// Model Exchange: the exact directional derivative of state derivatives and outputs with
/// respect to the states; Co-Simulation: not supported.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const Fmi3ValueReference,
    nKnowns: usize,
    seed: *const Fmi3Float64,
    nSeed: usize,
    sensitivity: *mut Fmi3Float64,
    nSensitivity: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetDirectionalDerivative, |inst| {
            let unknowns = slice(unknowns, nUnknowns, "unknowns[]")?;
            let knowns = slice(knowns, nKnowns, "knowns[]")?;
            let seed = slice(seed, nSeed, "seed[]")?;
            let sensitivity = slice_mut(sensitivity, nSensitivity, "sensitivity[]")?;
            inst.get_directional_derivative(unknowns, knowns, seed, sensitivity)
        })
    }
}

/// Not supported (`providesAdjointDerivatives="false"`).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const Fmi3ValueReference,
    nKnowns: usize,
    seed: *const Fmi3Float64,
    nSeed: usize,
    sensitivity: *mut Fmi3Float64,
    nSensitivity: usize,
) -> Fmi3Status {
    let _ = (
        unknowns,
        nUnknowns,
        knowns,
        nKnowns,
        seed,
        nSeed,
        sensitivity,
        nSensitivity,
    );
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        not_supported(
            c,
            Func3::GetAdjointDerivative,
            "the FMU provides no adjoint derivatives (providesAdjointDerivatives=\"false\"); fmi3GetDirectionalDerivative gives the Jacobian in Model Exchange",
        )
    }
}

/// Not supported (no structural parameters).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe { not_supported(c, Func3::EnterConfigurationMode, NO_CONFIGURATION) }
}

/// Not supported (no structural parameters).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe { not_supported(c, Func3::ExitConfigurationMode, NO_CONFIGURATION) }
}

/// The clock functions: their C signatures, each refused (the FMU has no clocks).
macro_rules! no_clocks {
    ($($name:ident, $func:ident, ($($arg:ident: $ty:ty),*);)*) => {$(
        /// Not supported (no clocks).
        ///
        /// # Safety
        /// See the module documentation.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: Fmi3Instance,
            valueReferences: *const Fmi3ValueReference,
            nValueReferences: usize,
            $($arg: $ty),*
        ) -> Fmi3Status {
            let _ = (valueReferences, nValueReferences, $($arg),*);
            // SAFETY: the caller's contract (module documentation).
            unsafe { not_supported(c, Func3::$func, NO_CLOCKS) }
        }
    )*};
}

no_clocks! {
    fmi3GetIntervalDecimal, GetIntervalDecimal,
        (intervals: *mut Fmi3Float64, qualifiers: *mut Fmi3IntervalQualifier);
    fmi3GetIntervalFraction, GetIntervalFraction,
        (counters: *mut u64, resolutions: *mut u64, qualifiers: *mut Fmi3IntervalQualifier);
    fmi3GetShiftDecimal, GetShiftDecimal, (shifts: *mut Fmi3Float64);
    fmi3GetShiftFraction, GetShiftFraction, (counters: *mut u64, resolutions: *mut u64);
    fmi3SetIntervalDecimal, SetIntervalDecimal, (intervals: *const Fmi3Float64);
    fmi3SetIntervalFraction, SetIntervalFraction,
        (counters: *const u64, resolutions: *const u64);
    fmi3SetShiftDecimal, SetShiftDecimal, (shifts: *const Fmi3Float64);
    fmi3SetShiftFraction, SetShiftFraction, (counters: *const u64, resolutions: *const u64);
}

/// Not supported (no clocked discrete states).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        not_supported(
            c,
            Func3::EvaluateDiscreteStates,
            "the FMU does not provide fmi3EvaluateDiscreteStates (providesEvaluateDiscreteStates=\"false\")",
        )
    }
}

/// Model Exchange: updates the discrete state (which axles are on the beam) at the current
/// time and names the next time event.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: Fmi3Instance,
    discreteStatesNeedUpdate: *mut Fmi3Boolean,
    terminateSimulation: *mut Fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut Fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut Fmi3Boolean,
    nextEventTimeDefined: *mut Fmi3Boolean,
    nextEventTime: *mut Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::UpdateDiscreteStates, |inst| {
            let need = out(discreteStatesNeedUpdate, "discreteStatesNeedUpdate")?;
            let terminate = out(terminateSimulation, "terminateSimulation")?;
            let nominals = out(
                nominalsOfContinuousStatesChanged,
                "nominalsOfContinuousStatesChanged",
            )?;
            let values = out(
                valuesOfContinuousStatesChanged,
                "valuesOfContinuousStatesChanged",
            )?;
            let defined = out(nextEventTimeDefined, "nextEventTimeDefined")?;
            let next = out(nextEventTime, "nextEventTime")?;
            let e = inst.update_discrete_states()?;
            *need = boolean(e.new_discrete_states_needed);
            *terminate = boolean(e.terminate_simulation);
            *nominals = boolean(e.nominals_changed);
            *values = boolean(e.values_changed);
            *defined = boolean(e.next_event_time.is_some());
            *next = e.next_event_time.unwrap_or(0.0);
            Ok(())
        })
    }
}

/// Model Exchange: enters Continuous-Time Mode.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::EnterContinuousTimeMode, |inst| {
            inst.inner.enter_continuous_time_mode()
        })
    }
}

/// Model Exchange: no step event, no termination.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    c: Fmi3Instance,
    noSetFMUStatePriorToCurrentPoint: Fmi3Boolean,
    enterEventMode: *mut Fmi3Boolean,
    terminateSimulation: *mut Fmi3Boolean,
) -> Fmi3Status {
    let _ = noSetFMUStatePriorToCurrentPoint;
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::CompletedIntegratorStep, |inst| {
            let enter = out(enterEventMode, "enterEventMode")?;
            let terminate = out(terminateSimulation, "terminateSimulation")?;
            let (e, t) = inst.inner.completed_integrator_step()?;
            *enter = boolean(e);
            *terminate = boolean(t);
            Ok(())
        })
    }
}

/// Model Exchange: sets the time.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(c: Fmi3Instance, time: Fmi3Float64) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe { guard(c, Func3::SetTime, |inst| inst.inner.set_time(time)) }
}

/// Model Exchange: sets the continuous states (every value finite).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    c: Fmi3Instance,
    continuousStates: *const Fmi3Float64,
    nContinuousStates: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::SetContinuousStates, |inst| {
            let x = slice(continuousStates, nContinuousStates, "continuousStates[]")?;
            inst.inner.set_continuous_states(x)
        })
    }
}

/// Model Exchange: the state derivatives at the current time and states.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    c: Fmi3Instance,
    derivatives: *mut Fmi3Float64,
    nContinuousStates: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetContinuousStateDerivatives, |inst| {
            let dx = slice_mut(derivatives, nContinuousStates, "derivatives[]")?;
            inst.inner.get_derivatives(dx)
        })
    }
}

/// Model Exchange: there are no event indicators.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    c: Fmi3Instance,
    eventIndicators: *mut Fmi3Float64,
    nEventIndicators: usize,
) -> Fmi3Status {
    let _ = eventIndicators;
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetEventIndicators, |inst| {
            inst.inner.get_event_indicators(nEventIndicators)
        })
    }
}

/// Model Exchange: the continuous states.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    c: Fmi3Instance,
    continuousStates: *mut Fmi3Float64,
    nContinuousStates: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetContinuousStates, |inst| {
            let x = slice_mut(continuousStates, nContinuousStates, "continuousStates[]")?;
            inst.inner.get_continuous_states(x)
        })
    }
}

/// Model Exchange: the nominal values of the continuous states.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    c: Fmi3Instance,
    nominals: *mut Fmi3Float64,
    nContinuousStates: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetNominalsOfContinuousStates, |inst| {
            let x = slice_mut(nominals, nContinuousStates, "nominals[]")?;
            inst.inner.get_nominals(x)
        })
    }
}

/// Model Exchange: 0.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    c: Fmi3Instance,
    nEventIndicators: *mut usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetNumberOfEventIndicators, |_| {
            *out(nEventIndicators, "nEventIndicators")? = 0;
            Ok(())
        })
    }
}

/// Model Exchange: the number of continuous states (fixed by the model description).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    c: Fmi3Instance,
    nContinuousStates: *mut usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetNumberOfContinuousStates, |inst| {
            *out(nContinuousStates, "nContinuousStates")? =
                inst.inner.model_type().continuous_states;
            Ok(())
        })
    }
}

/// Not supported: without event mode (`hasEventMode="false"`) a Co-Simulation instance is in
/// Step Mode right after `fmi3ExitInitializationMode`.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        not_supported(
            c,
            Func3::EnterStepMode,
            "the FMU has no event mode in Co-Simulation (hasEventMode=\"false\"): the instance is in Step Mode after fmi3ExitInitializationMode",
        )
    }
}

/// Co-Simulation: output derivatives (`orders` per value reference, `values` per element).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    c: Fmi3Instance,
    valueReferences: *const Fmi3ValueReference,
    nValueReferences: usize,
    orders: *const Fmi3Int32,
    values: *mut Fmi3Float64,
    nValues: usize,
) -> Fmi3Status {
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::GetOutputDerivatives, |inst| {
            let vrs = slice(valueReferences, nValueReferences, "valueReferences[]")?;
            let orders = slice(orders, nValueReferences, "orders[]")?;
            let out = slice_mut(values, nValues, "values[]")?;
            inst.get_output_derivatives(vrs, orders, out)
        })
    }
}

/// Co-Simulation: advances from `currentCommunicationPoint` by `communicationStepSize`; never
/// returns early, needs no event handling.
///
/// # Safety
/// See the module documentation.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3DoStep(
    c: Fmi3Instance,
    currentCommunicationPoint: Fmi3Float64,
    communicationStepSize: Fmi3Float64,
    noSetFMUStatePriorToCurrentPoint: Fmi3Boolean,
    eventHandlingNeeded: *mut Fmi3Boolean,
    terminateSimulation: *mut Fmi3Boolean,
    earlyReturn: *mut Fmi3Boolean,
    lastSuccessfulTime: *mut Fmi3Float64,
) -> Fmi3Status {
    let _ = noSetFMUStatePriorToCurrentPoint;
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        guard(c, Func3::DoStep, |inst| {
            let event = out(eventHandlingNeeded, "eventHandlingNeeded")?;
            let terminate = out(terminateSimulation, "terminateSimulation")?;
            let early = out(earlyReturn, "earlyReturn")?;
            let last = out(lastSuccessfulTime, "lastSuccessfulTime")?;
            *event = FMI3_FALSE;
            *terminate = FMI3_FALSE;
            *early = FMI3_FALSE;
            let result = inst.do_step(currentCommunicationPoint, communicationStepSize);
            *last = inst.inner.time;
            result.map(|_| ())
        })
    }
}

/// Not supported (no Scheduled Execution).
///
/// # Safety
/// See the module documentation.
#[no_mangle]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    c: Fmi3Instance,
    clockReference: Fmi3ValueReference,
    activationTime: Fmi3Float64,
) -> Fmi3Status {
    let _ = (clockReference, activationTime);
    // SAFETY: the caller's contract (module documentation).
    unsafe {
        not_supported(
            c,
            Func3::ActivateModelPartition,
            "the FMU does not implement Scheduled Execution",
        )
    }
}
