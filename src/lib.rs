//! Vehicle–bridge interaction dynamics.
//!
//! - [`physics`]: the safe, FMI-agnostic model: parameters, modal beam, 2-DOF vehicle and the
//!   coupled generalized-α stepper.
//! - [`fmi2`]: the FMI 2.0 Co-Simulation C API, the only module with `unsafe`.
//! - [`util`]: helpers of the CLI and the analysis, outside `fmi2` so the FMU layer can use
//!   them too.

#![deny(unsafe_op_in_unsafe_fn)]

pub mod analysis;
pub mod fmi2;
pub mod physics;
pub mod plot;
pub mod util;
