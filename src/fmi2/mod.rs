//! The FMI 2.0 Co-Simulation layer, generic over [`model::Model`] — the only module with
//! `unsafe`. It names no model: the models and their registry live in [`crate::models`], and
//! the crate hands the registry to [`api::instantiate`] through [`crate::export_fmi2_instantiate`].
//!
//! - [`model`]: the trait one FMU's physics implements, and its variable table.
//! - [`erased`]: [`erased::ModelType`], one FMU of the binary (a registry entry), and the
//!   object-safe side of the trait.
//! - [`machine`]: the state machine (one mask of allowed states per function) and the
//!   refused-call type.
//! - [`logging`]: log categories and the importer's logger.
//! - [`instance`]: one instance of any model: life cycle, time checks, value-reference
//!   checks, work limit, FMU states.
//! - [`state`]: FMU states, in memory and serialized (magic, version, GUID, length, checksum).
//! - [`variables`]: the canonical text and GUID of a table, value formatting, lookup by value
//!   reference.
//! - [`model_description`]: `modelDescription.xml` and `documentation/index.html` of any model.
//! - [`api`]: the exported `fmi2*` functions, thin shells around the above.
//! - [`types`]: the C types.
//!
//! Logging: messages with status `fmi2Error` or `fmi2Fatal` are always passed to the logger
//! (they explain why a call failed); warnings go out under `logStatusWarning`, life-cycle
//! events under `logEvents`, both only when enabled (by `loggingOn` at instantiation or by
//! `fmi2SetDebugLogging`, where `logAll` enables everything).

pub mod api;
pub mod erased;
pub mod instance;
pub mod logging;
pub mod machine;
pub mod model;
pub mod model_description;
pub mod state;
pub mod types;
pub mod variables;

pub use erased::ModelType;
pub use model_description::{documentation_html, model_description_xml};
