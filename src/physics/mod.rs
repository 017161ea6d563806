//! The physics of the thesis' system, free of any FMI type.

pub mod modes;
pub mod params;
pub mod simulation;

pub use params::{ParamError, ParamId, ParamKind, ParamValue, Params};
pub use simulation::{simulate, Outputs, Section, SimError, Simulation, State};
