//! The physics of the thesis' system, free of any FMI type.
//!
//! - [`simulation`]: the coupled vehicle–beam system (`VehicleBridge.fmu`, `vbi simulate`), the
//!   one-vehicle case of [`train`].
//! - [`beam`]: the modal beam alone under prescribed moving loads (`Bridge.fmu`).
//! - [`vehicle`]: the 2-DOF vehicle alone on prescribed rails (`Vehicle2DOF.fmu`).
//! - [`train`]: any train (moving forces, 2-DOF cars, bogie cars) on the beam, the one coupled
//!   stepper (`vbi simulate --train`, `vbi sweep --train`); [`train_file`]: train files (TOML, CSV) and
//!   the built-in trains (HSLM-A1 … A10, ICE3-Velaro-E).
//! - [`moving_forces`]: the exact closed-form modal response to a train of constant moving
//!   forces (every vehicle `force`), no time step: the reference the stepper converges to.
//!
//! All three share the mode shapes ([`modes`]), the parameter table ([`params`]) and the
//! generalized-α integrator ([`integrator`]).

pub mod beam;
pub mod free_vibration;
pub mod integrator;
pub mod modes;
pub mod moving_forces;
pub mod params;
pub mod simulation;
pub mod train;
pub mod train_file;
pub mod vehicle;

pub use params::{ParamError, ParamId, ParamKind, ParamValue, Params};
pub use simulation::{
    simulate, simulate_each, Outputs, RunSize, Section, SimError, Simulation, State,
};
