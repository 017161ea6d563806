//! FMI 2.0 Co-Simulation interface of the `VehicleBridge` FMU — the only module with `unsafe`.
//!
//! - [`variables`]: the one table of variables (parameters from
//!   [`crate::physics::ParamId::ALL`], outputs from [`variables::OutputId`]), the value
//!   references and the GUID.
//! - [`model_description`]: `modelDescription.xml` and `documentation/index.html`, generated
//!   from the table.
//! - [`instance`]: the state machine (one mask of allowed states per function), logging and the
//!   value dispatch, in safe Rust.
//! - [`state`]: FMU states, in memory and serialized (magic, version, GUID, length, checksum).
//! - [`api`]: the exported `fmi2*` functions, thin shells around the above.
//! - [`types`]: the C types.
//!
//! Logging: messages with status `fmi2Error` or `fmi2Fatal` are always passed to the logger
//! (they explain why a call failed); warnings go out under `logStatusWarning`, life-cycle
//! events under `logEvents`, both only when enabled (by `loggingOn` at instantiation or by
//! `fmi2SetDebugLogging`, where `logAll` enables everything).

pub mod api;
pub mod instance;
pub mod model_description;
pub mod part;
pub mod state;
pub mod types;
pub mod variables;

pub use model_description::{documentation_html, model_description_xml, COMMITTED_PATH};
pub use part::ModelKind;
pub use variables::{guid, MODEL_IDENTIFIER};
