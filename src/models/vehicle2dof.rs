//! `Vehicle2DOF.fmu`: the thesis' 2-DOF vehicle alone ([`Vehicle`]) on two rails whose
//! deflections and velocities are inputs; the vehicle half of `VehicleBridge`.
//!
//! Value references: a parameter keeps its `VehicleBridge` value reference (its index in
//! [`ParamId::ALL`]); `rail[a].deflection` = 2000 + 2(a−1), `rail[a].velocity` = 2001 + 2(a−1)
//! (a = 1 rear, 2 front); `Q1`, `Q2`, `x_rear`, `x_front`, `u`, `theta`, `u_rate`,
//! `theta_rate` = 1000…1007.
//!
//! Output derivatives (order 1), every output: dQa/dt from the contact law, dx/dt = v, du/dt,
//! dθ/dt, and the accelerations for `u_rate` and `theta_rate`.

use super::bridge::finite_output;
use super::common::{
    check_params, default_experiment, input_variable, int_param, output_variable, param_of_vr,
    param_variable, param_vr, real_param, resolve, resolve_all, set_param, start_params,
    HALF_CO_SIMULATION_ONLY_HTML, HALF_START_TIME, WIRING_HTML,
};
use crate::fmi2::model::{
    Budget, DefaultExperiment, Model, PhysicsExpected, StepError, Value, Variable,
};
use crate::physics::vehicle::{vehicle_step, RailInput, Vehicle, VehicleState};
use crate::physics::{ParamId, Params};
use serde::{Deserialize, Serialize};

/// The parameters taken from [`ParamId::ALL`].
pub const PARAMS: [ParamId; 9] = [
    ParamId::VehicleMass,
    ParamId::VehicleInertia,
    ParamId::VehicleStiffness,
    ParamId::VehicleDamping,
    ParamId::VehicleWheelbase,
    ParamId::VehicleSpeed,
    ParamId::Gravity,
    ParamId::SolverStep,
    ParamId::SolverRhoInfinity,
];

const INPUT_BASE: u32 = 2000;
const OUTPUT_BASE: u32 = 1000;
const OUTPUTS: [Var; 8] = [
    Var::Q1,
    Var::Q2,
    Var::XRear,
    Var::XFront,
    Var::U,
    Var::Theta,
    Var::URate,
    Var::ThetaRate,
];

/// One variable of `Vehicle2DOF`. Rail indices are 0-based here (0 rear, 1 front) and
/// 1-based in the names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Var {
    Param(ParamId),
    RailDeflection(usize),
    RailVelocity(usize),
    Q1,
    Q2,
    XRear,
    XFront,
    U,
    Theta,
    URate,
    ThetaRate,
}

impl Var {
    /// Every variable in `ModelVariables` order (parameters, inputs, outputs).
    pub fn all() -> Vec<Var> {
        let mut v: Vec<Var> = PARAMS.iter().map(|&p| Var::Param(p)).collect();
        for a in 0..2 {
            v.extend([Var::RailDeflection(a), Var::RailVelocity(a)]);
        }
        v.extend(OUTPUTS);
        v
    }

    /// The value reference.
    pub fn vr(self) -> u32 {
        match self {
            Var::Param(p) => param_vr(p),
            Var::RailDeflection(a) => INPUT_BASE + 2 * a as u32,
            Var::RailVelocity(a) => INPUT_BASE + 2 * a as u32 + 1,
            out => OUTPUT_BASE + OUTPUTS.iter().position(|&o| o == out).unwrap_or(0) as u32,
        }
    }

    /// The variable with value reference `vr`, if any.
    pub fn from_vr(vr: u32) -> Option<Var> {
        Some(match vr {
            0..=99 => Var::Param(param_of_vr(vr, &PARAMS)?),
            2000..=2003 => {
                let n = (vr - INPUT_BASE) as usize;
                if n.is_multiple_of(2) {
                    Var::RailDeflection(n / 2)
                } else {
                    Var::RailVelocity(n / 2)
                }
            }
            1000..=1007 => OUTPUTS[(vr - OUTPUT_BASE) as usize],
            _ => return None,
        })
    }

    /// The variable's name.
    pub fn name(self) -> String {
        match self {
            Var::Param(p) => p.name().to_string(),
            Var::RailDeflection(n) => format!("rail[{}].deflection", n + 1),
            Var::RailVelocity(n) => format!("rail[{}].velocity", n + 1),
            Var::Q1 => "Q1".into(),
            Var::Q2 => "Q2".into(),
            Var::XRear => "x_rear".into(),
            Var::XFront => "x_front".into(),
            Var::U => "u".into(),
            Var::Theta => "theta".into(),
            Var::URate => "u_rate".into(),
            Var::ThetaRate => "theta_rate".into(),
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Var::Param(p) => p.unit(),
            Var::RailDeflection(_) | Var::XRear | Var::XFront | Var::U => "m",
            Var::Q1 | Var::Q2 => "N",
            Var::RailVelocity(_) | Var::URate => "m/s",
            Var::Theta => "rad",
            Var::ThetaRate => "rad/s",
        }
    }

    fn description(self) -> String {
        let axle = |n: usize| if n == 0 { "rear (1)" } else { "front (2)" };
        match self {
            Var::Param(p) => p.description().to_string(),
            Var::RailDeflection(n) => format!("Rail (beam) deflection under the {} axle, positive downward", axle(n)),
            Var::RailVelocity(n) => format!("Rail velocity under the {} axle, seen by its dashpot (connect the bridge's total derivative load[i].velocity)", axle(n)),
            Var::Q1 => "Contact force Q1 of the rear axle (at x_rear), compressive positive".into(),
            Var::Q2 => "Contact force Q2 of the front axle (at x_front), compressive positive".into(),
            Var::XRear => "Position of the rear axle, v*t - W".into(),
            Var::XFront => "Position of the front axle, v*t".into(),
            Var::U => "Vertical displacement u of the vehicle's centre of gravity, positive downward".into(),
            Var::Theta => "Pitch rotation theta of the vehicle body".into(),
            Var::URate => "Vertical velocity du/dt of the vehicle's centre of gravity".into(),
            Var::ThetaRate => "Pitch rate dtheta/dt of the vehicle body".into(),
        }
    }

    /// Direct feed-through: Q_a depends on the rail inputs of axle a.
    fn dependencies(self) -> Vec<u32> {
        match self {
            Var::Q1 => vec![Var::RailDeflection(0).vr(), Var::RailVelocity(0).vr()],
            Var::Q2 => vec![Var::RailDeflection(1).vr(), Var::RailVelocity(1).vr()],
            _ => Vec::new(),
        }
    }
}

/// The FMU's inputs and, once initialized, its vehicle.
pub struct Vehicle2Dof {
    params: Params,
    start_time: f64,
    /// Inputs (rear, front): value and derivative at the current communication point.
    rails: [RailInput; 2],
    vehicle: Option<Vehicle>,
}

/// The model's part of an FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vehicle2DofState {
    pub params: Params,
    pub rails: [RailInput; 2],
    pub vehicle: Option<VehicleState>,
}

impl Vehicle2Dof {
    fn var(vr: u32) -> Result<Var, String> {
        resolve(vr, Var::from_vr)
    }

    fn inputs_finite(&self) -> bool {
        self.rails.iter().all(RailInput::is_finite)
    }

    /// A vehicle for the current parameters and inputs, at the start time.
    fn build(&self) -> Result<Vehicle, String> {
        check_params(&self.params, &PARAMS)?;
        let mut v = Vehicle::new(&self.params).map_err(|e| e.to_string())?;
        v.set_time(self.start_time);
        v.set_rails(self.rails);
        if !(v.is_finite() && self.inputs_finite()) {
            return Err(
                "the inputs overflow the model (its accelerations would not be finite)".into(),
            );
        }
        Ok(v)
    }

    /// The value of output `var` (order 0) or its first time derivative (order 1).
    fn output(&mut self, var: Var, order: i32) -> Result<f64, String> {
        let built;
        let v = match &self.vehicle {
            Some(v) => v,
            None => {
                built = self
                    .build()
                    .map_err(|e| format!("outputs are not available: {e}"))?;
                &built
            }
        };
        let o = v.outputs();
        let acc = v.state().body_acc;
        let speed = self.params.vehicle.speed;
        let x = match (var, order) {
            (Var::Q1, 0) => o.q1,
            (Var::Q2, 0) => o.q2,
            (Var::Q1, _) => o.q1_rate,
            (Var::Q2, _) => o.q2_rate,
            (Var::XRear, 0) => o.x_rear,
            (Var::XFront, 0) => o.x_front,
            (Var::XRear | Var::XFront, _) => speed,
            (Var::U, 0) => o.u,
            (Var::Theta, 0) => o.theta,
            (Var::U, _) | (Var::URate, 0) => o.u_rate,
            (Var::Theta, _) | (Var::ThetaRate, 0) => o.theta_rate,
            (Var::URate, _) => acc[0],
            (Var::ThetaRate, _) => acc[1],
            _ => return Err(format!("{} is not an output", var.name())),
        };
        finite_output(var.name(), order, x)
    }
}

impl Model for Vehicle2Dof {
    const IDENTIFIER: &'static str = "Vehicle2DOF";
    const DESCRIPTION: &'static str = "A two-degree-of-freedom vehicle (mass, pitch inertia, two spring-dashpot axles) moving at constant speed on two rails whose deflections and velocities are inputs; outputs the contact forces and the axle positions. The vehicle half of VehicleBridge";
    const SOURCE: &'static str = "src/models/vehicle2dof.rs";
    const CAN_INTERPOLATE_INPUTS: bool = true;
    const MAX_OUTPUT_DERIVATIVE_ORDER: u32 = 1;
    const START_TIME: &'static str = HALF_START_TIME;
    type State = Vehicle2DofState;

    fn variables() -> Result<Vec<Variable>, String> {
        let start = start_params()?;
        Ok(Var::all()
            .into_iter()
            .map(|var| match var {
                Var::Param(p) => param_variable(p, &start),
                Var::RailDeflection(_) | Var::RailVelocity(_) => {
                    input_variable(var.name(), var.vr(), var.unit(), var.description(), 0.0)
                }
                _ => Variable {
                    dependencies: var.dependencies(),
                    derivative: None,
                    ..output_variable(var.name(), var.vr(), var.unit(), var.description())
                },
            })
            .collect())
    }

    fn default_experiment() -> Result<DefaultExperiment, String> {
        default_experiment()
    }

    fn documentation() -> Result<String, String> {
        Ok(format!(
            "{DOCUMENTATION}{HALF_CO_SIMULATION_ONLY_HTML}{WIRING_HTML}"
        ))
    }

    fn new() -> Result<Self, String> {
        Ok(Vehicle2Dof {
            params: start_params()?,
            start_time: 0.0,
            rails: [RailInput::default(); 2],
            vehicle: None,
        })
    }

    fn set_start_time(&mut self, start: f64) {
        self.start_time = start;
    }

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64], _budget: &Budget) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let var = Self::var(vr)?;
            *slot = match var {
                Var::Param(p) => real_param(&self.params, p)?,
                Var::RailDeflection(a) => self.rails[a].deflection,
                Var::RailVelocity(a) => self.rails[a].velocity,
                _ => self.output(var, 0)?,
            };
        }
        Ok(())
    }

    fn get_integer(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = match Self::var(vr)? {
                Var::Param(p) => int_param(&self.params, p)?,
                _ => return Err("internal type error".into()),
            };
        }
        Ok(())
    }

    fn set(
        &mut self,
        vrs: &[u32],
        values: &[Value],
        warnings: &mut Vec<String>,
    ) -> Result<(), String> {
        let targets = resolve_all(vrs, Var::from_vr)?;
        let saved_rails = self.rails;
        let saved_state = self.vehicle.as_ref().map(Vehicle::state);
        let mut inputs_changed = false;
        for (var, &value) in targets.into_iter().zip(values) {
            match (var, value) {
                (Var::Param(p), _) => set_param(&mut self.params, p, value, warnings)?,
                (Var::RailDeflection(a), Value::Real(x)) => {
                    self.rails[a].deflection = x;
                    self.rails[a].deflection_rate = 0.0;
                    inputs_changed = true;
                }
                (Var::RailVelocity(a), Value::Real(x)) => {
                    self.rails[a].velocity = x;
                    self.rails[a].velocity_rate = 0.0;
                    inputs_changed = true;
                }
                _ => return Err("internal type error".into()),
            }
        }
        if inputs_changed {
            if let Some(v) = self.vehicle.as_mut() {
                v.set_rails(self.rails);
            }
            let finite = self.vehicle.as_ref().is_none_or(Vehicle::is_finite);
            if !finite || !self.inputs_finite() {
                // Finite inputs can still overflow the accelerations: refused and undone.
                self.rails = saved_rails;
                if let (Some(v), Some(s)) = (self.vehicle.as_mut(), &saved_state) {
                    v.restore(s).map_err(|e| e.to_string())?;
                }
                return Err("the inputs overflow the model (its accelerations would not be finite); refused, the inputs are unchanged".into());
            }
        }
        Ok(())
    }

    fn exit_initialization(&mut self, _budget: &Budget) -> Result<(), String> {
        self.vehicle = Some(self.build()?);
        Ok(())
    }

    fn step_to(&mut self, from: f64, to: f64, budget: &Budget) -> Result<(), StepError> {
        let h = to - from;
        let sub = vehicle_step(&self.params);
        let v = self
            .vehicle
            .as_mut()
            .ok_or_else(|| StepError::Refused("no physics (internal error)".into()))?;
        // As for Bridge: the step may be cut where one of the two axles enters or leaves.
        let steps = (h / sub).ceil() + 2.0 * 2.0 + 1.0;
        budget
            .check("the step", from, to, steps, sub, 2.0)
            .map_err(StepError::Refused)?;
        let saved = v.state();
        let saved_rails = self.rails;
        let mut result = v
            .advance(h)
            .map(|()| v.set_time(to))
            .map_err(|e| e.to_string());
        if result.is_ok() {
            self.rails = v.rails();
            if !(v.is_finite() && self.rails.iter().all(RailInput::is_finite)) {
                result = Err(format!(
                    "the state or the extrapolated inputs overflow (not finite) at t = {to}"
                ));
            }
        }
        result.map_err(|e| {
            // Keep the state of the last successful communication point.
            self.rails = saved_rails;
            match v.restore(&saved) {
                Ok(()) => StepError::Failed(e),
                Err(r) => StepError::Failed(format!("{e}; restoring the last state: {r}")),
            }
        })
    }

    fn set_input_derivatives(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let targets = resolve_all(vrs, Var::from_vr)?;
        for (var, &d) in targets.into_iter().zip(values) {
            match var {
                Var::RailDeflection(a) => self.rails[a].deflection_rate = d,
                Var::RailVelocity(a) => self.rails[a].velocity_rate = d,
                _ => return Err("internal error: not an input".into()),
            }
        }
        if let Some(v) = self.vehicle.as_mut() {
            v.set_rails(self.rails);
        }
        Ok(())
    }

    fn get_output_derivatives(
        &mut self,
        vrs: &[u32],
        _orders: &[i32],
        out: &mut [f64],
    ) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = self.output(Self::var(vr)?, 1)?;
        }
        Ok(())
    }

    fn save(&self) -> Vehicle2DofState {
        Vehicle2DofState {
            params: self.params.clone(),
            rails: self.rails,
            vehicle: self.vehicle.as_ref().map(Vehicle::state),
        }
    }

    fn check_state(
        state: &Vehicle2DofState,
        expected: PhysicsExpected,
        time: f64,
    ) -> Result<(), String> {
        let has = state.vehicle.is_some();
        if !expected.admits(has) {
            return Err(format!(
                "its mode does not fit: it {} a physics state",
                if has { "holds" } else { "lacks" }
            ));
        }
        if !state.rails.iter().all(RailInput::is_finite) {
            return Err("it holds non-finite or inconsistent physics values".into());
        }
        if let Some(v) = &state.vehicle {
            check_params(&state.params, &PARAMS)?;
            if !v.body_finite() {
                return Err("it holds non-finite or inconsistent physics values".into());
            }
            if v.t != time {
                return Err(format!(
                    "communication time {time} but physics time {}",
                    v.t
                ));
            }
        }
        Ok(())
    }

    fn restore(&mut self, state: &Vehicle2DofState) -> Result<(), String> {
        let vehicle = match &state.vehicle {
            None => None,
            Some(s) => {
                let mut v = Vehicle::new(&state.params).map_err(|e| e.to_string())?;
                v.restore(s).map_err(|e| e.to_string())?;
                Some(v)
            }
        };
        self.params = state.params.clone();
        self.rails = state.rails;
        self.vehicle = vehicle;
        Ok(())
    }
}

const DOCUMENTATION: &str = "<p>M u'' + 2c u' + 2k u = M g + k(r1 + r2) + c(r1' + r2'); \
J &theta;'' + (cW&sup2;/2) &theta;' + (kW&sup2;/2) &theta; = (W/2)[k(r1 &minus; r2) + c(r1' &minus; r2')], \
Qa = k(za &minus; ra) + c(za' &minus; ra'), z1 = u + (W/2)&theta; (rear), z2 = u &minus; (W/2)&theta; \
(front). ra is <code>rail[a].deflection</code>, ra' is <code>rail[a].velocity</code> (connect \
the bridge's total derivative). The vehicle starts in static equilibrium on level rails \
(u = Mg/(2k)); x_front = v t, x_rear = v t &minus; W.</p>\n\
<p><b>Sign conventions.</b> u, the rail deflections and the contact forces are positive \
downward (forces compressive-positive); &theta; is positive when the rear goes down. Rail 1 \
and Q1 are the rear axle, rail 2 and Q2 the front axle.</p>\n\
<p><b>Output derivatives</b> (<code>maxOutputDerivativeOrder=\"1\"</code>), every output: \
dQa/dt = k(za' &minus; ra') + c(za'' &minus; ra''), dx/dt = v, du/dt, d&theta;/dt, and the \
accelerations for u_rate and theta_rate.</p>\n";
