//! API skeleton; implementation in progress.
use super::params::{ParamError, Params};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Everything that evolves in time; plain data, cloneable and serializable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub time: f64,
}

/// Outputs at the current time. Units: N, m, rad, s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Outputs {
    pub time: f64,
    pub q1: f64,
    pub q2: f64,
    pub w_mid: f64,
    pub w_mid_rate: f64,
    pub a_mid: f64,
    pub m_mid: f64,
    pub shear_mid: f64,
    pub u: f64,
    pub u_rate: f64,
    pub theta: f64,
    pub theta_rate: f64,
    pub x_front: f64,
    pub x_rear: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    Backwards { time: f64, target: f64 },
    NonFinite { time: f64 },
    StateMismatch(String),
}
impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{self:?}")
    }
}
impl std::error::Error for SimError {}

pub struct Simulation {
    params: Params,
    state: State,
}

impl Simulation {
    pub fn new(params: Params) -> Result<Simulation, ParamError> {
        params.validate()?;
        Ok(Simulation { params, state: State { time: 0.0 } })
    }
    pub fn params(&self) -> &Params { &self.params }
    pub fn time(&self) -> f64 { self.state.time }
    pub fn step_size(&self) -> f64 { todo!() }
    pub fn advance_to(&mut self, _t: f64) -> Result<(), SimError> { todo!() }
    pub fn outputs(&self) -> Outputs { todo!() }
    pub fn state(&self) -> State { self.state.clone() }
    pub fn restore(&mut self, state: &State) -> Result<(), SimError> { self.state = state.clone(); Ok(()) }
    pub fn reset(&mut self) { todo!() }
}
