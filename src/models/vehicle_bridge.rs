//! `VehicleBridge.fmu`: the thesis' 2-DOF vehicle crossing the modal beam, coupled in one
//! solver ([`crate::physics::Simulation`]).
//!
//! Variables: every parameter of [`ParamId::ALL`] (value reference = its index), and the
//! outputs of [`OutputId::ALL`] (value reference [`OUTPUT_VR_BASE`] + index). [`VarId`] joins
//! the two; the getters and setters dispatch on it with exhaustive `match`es, so a variable
//! added to either enum cannot be forgotten.
//!
//! Time is absolute: the front axle enters the beam at t = 0; a `startTime` > 0 integrates
//! from 0 to `startTime` during initialization.

use super::common::{
    default_experiment, int_param, output_variable, param_of_vr, param_variable, param_vr,
    real_param, set_param, start_params,
};
use crate::fmi2::model::{
    Budget, DefaultExperiment, Model, PhysicsExpected, StepError, Value, Variable,
};
use crate::physics::{Outputs, ParamId, ParamValue, Params, Simulation, State};
use serde::{Deserialize, Serialize};

/// Value reference of the first output.
pub const OUTPUT_VR_BASE: u32 = 1000;

macro_rules! output_table {
    ($( $id:ident => $name:literal, $field:ident, $unit:literal, $desc:literal; )*) => {
        /// One output of the FMU, mapped to a field of [`Outputs`].
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum OutputId { $( $id, )* }

        impl OutputId {
            /// Every output, in value-reference order.
            pub const ALL: &'static [OutputId] = &[ $( OutputId::$id, )* ];

            /// Variable name in the model description.
            pub fn name(self) -> &'static str {
                match self { $( OutputId::$id => $name, )* }
            }
            /// Unit (a name declared in `UnitDefinitions`).
            pub fn unit(self) -> &'static str {
                match self { $( OutputId::$id => $unit, )* }
            }
            /// One-line description.
            pub fn description(self) -> &'static str {
                match self { $( OutputId::$id => $desc, )* }
            }
            /// The value of this output in `o`.
            pub fn value(self, o: &Outputs) -> f64 {
                match self { $( OutputId::$id => o.$field, )* }
            }
        }
    };
}

output_table! {
    Q1 => "Q1", q1, "N", "Contact force Q1 of the rear axle (at x_rear)";
    Q2 => "Q2", q2, "N", "Contact force Q2 of the front axle (at x_front)";
    WMid => "w_mid", w_mid, "m", "Beam deflection at mid-span w(L/2, t)";
    U => "u", u, "m", "Vertical displacement u of the vehicle's centre of gravity";
    Theta => "theta", theta, "rad", "Pitch rotation theta of the vehicle body";
    AMid => "a_mid", a_mid, "m/s2", "Beam acceleration at mid-span d2w/dt2(L/2, t)";
    MMid => "M_mid", m_mid, "N.m", "Bending moment at mid-span M(L/2, t) = -EI d2w/dx2";
    XFront => "x_front", x_front, "m", "Position of the front axle along the beam, v*t";
    XRear => "x_rear", x_rear, "m", "Position of the rear axle along the beam, v*t - W";
    WMidRate => "w_mid_rate", w_mid_rate, "m/s", "Beam velocity at mid-span dw/dt(L/2, t)";
    URate => "u_rate", u_rate, "m/s", "Vertical velocity du/dt of the vehicle's centre of gravity";
    ThetaRate => "theta_rate", theta_rate, "rad/s", "Pitch rate dtheta/dt of the vehicle body";
    VMid => "V_mid", shear_mid, "N", "Shear force at mid-span V(L/2, t) = -EI d3w/dx3";
}

/// Any variable of the FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarId {
    Param(ParamId),
    Output(OutputId),
}

impl VarId {
    /// Every variable, in `ModelVariables` order (parameters, then outputs).
    pub fn all() -> impl Iterator<Item = VarId> {
        ParamId::ALL
            .iter()
            .map(|&p| VarId::Param(p))
            .chain(OutputId::ALL.iter().map(|&o| VarId::Output(o)))
    }

    /// The value reference.
    pub fn vr(self) -> u32 {
        match self {
            VarId::Param(p) => param_vr(p),
            VarId::Output(o) => {
                OUTPUT_VR_BASE + OutputId::ALL.iter().position(|&q| q == o).unwrap_or(0) as u32
            }
        }
    }

    /// The variable with value reference `vr`, if any.
    pub fn from_vr(vr: u32) -> Option<VarId> {
        if vr >= OUTPUT_VR_BASE {
            OutputId::ALL
                .get((vr - OUTPUT_VR_BASE) as usize)
                .map(|&o| VarId::Output(o))
        } else {
            param_of_vr(vr, ParamId::ALL).map(VarId::Param)
        }
    }

    /// The variable's name.
    pub fn name(self) -> &'static str {
        match self {
            VarId::Param(p) => p.name(),
            VarId::Output(o) => o.name(),
        }
    }
}

/// The FMU's physics: the parameters, and the coupled simulation once initialized.
pub struct VehicleBridge {
    params: Params,
    start_time: f64,
    sim: Option<Simulation>,
    /// Outputs computed before a simulation exists (initialization mode, error state), for
    /// these parameters and this start time.
    init_outputs: Option<(Params, f64, Outputs)>,
}

/// The model's part of an FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleBridgeState {
    pub params: Params,
    pub sim: Option<State>,
}

impl VehicleBridge {
    /// Builds a simulation for the current parameters, advanced to the start time.
    fn initial_simulation(&self, budget: &Budget) -> Result<Simulation, String> {
        let mut sim = Simulation::new(self.params.clone()).map_err(|e| e.to_string())?;
        if self.start_time > 0.0 {
            check_work(&sim, self.start_time, "integrating to startTime", budget)?;
            sim.advance_to(self.start_time).map_err(|e| {
                format!("integrating from 0 to startTime = {}: {e}", self.start_time)
            })?;
        }
        Ok(sim)
    }

    /// The outputs now: from the simulation, or before it exists from an initial simulation
    /// for the current parameters (cached).
    fn outputs(&mut self, budget: &Budget) -> Result<Outputs, String> {
        if let Some(sim) = &self.sim {
            return Ok(sim.outputs());
        }
        if let Some((p, t0, o)) = &self.init_outputs {
            if *p == self.params && *t0 == self.start_time {
                return Ok(*o);
            }
        }
        let sim = self
            .initial_simulation(budget)
            .map_err(|e| format!("outputs are not available: {e}"))?;
        let o = sim.outputs();
        self.init_outputs = Some((self.params.clone(), self.start_time, o));
        Ok(o)
    }

    fn param(vr: u32) -> Result<ParamId, String> {
        match VarId::from_vr(vr) {
            Some(VarId::Param(p)) => Ok(p),
            _ => Err(format!("internal error: {vr} is not a parameter")),
        }
    }
}

/// Refuses to integrate `sim` from its time to `target` if that needs more than `budget`.
fn check_work(sim: &Simulation, target: f64, what: &str, budget: &Budget) -> Result<(), String> {
    let h = sim.step_size();
    // +4: steps are split where an axle enters or leaves the beam.
    let steps = ((target - sim.time()) / h).ceil().max(0.0) + 4.0;
    let per_step = sim.params().beam.modes as f64 + 2.0;
    budget.check(what, sim.time(), target, steps, h, per_step)
}

impl Model for VehicleBridge {
    const IDENTIFIER: &'static str = "VehicleBridge";
    const DESCRIPTION: &'static str = "A two-degree-of-freedom vehicle (mass, pitch inertia, two spring-dashpot axles) crossing a simply supported Euler-Bernoulli beam at constant speed; modal beam, generalized-alpha time stepping";
    const SOURCE: &'static str = "src/models/vehicle_bridge.rs";
    const START_TIME: &'static str = "Time is absolute: the vehicle's front axle enters the beam at t = 0. A startTime > 0 integrates from 0 to startTime during initialization.";
    type State = VehicleBridgeState;

    fn variables() -> Result<Vec<Variable>, String> {
        let start = start_params()?;
        Ok(VarId::all()
            .map(|id| match id {
                VarId::Param(p) => param_variable(p, &start),
                VarId::Output(o) => output_variable(
                    o.name().to_string(),
                    id.vr(),
                    o.unit(),
                    o.description().to_string(),
                ),
            })
            .collect())
    }

    fn default_experiment() -> Result<DefaultExperiment, String> {
        default_experiment()
    }

    fn documentation() -> Result<String, String> {
        Ok(DOCUMENTATION.to_string())
    }

    fn new() -> Result<Self, String> {
        Ok(VehicleBridge {
            params: start_params()?,
            start_time: 0.0,
            sim: None,
            init_outputs: None,
        })
    }

    fn set_start_time(&mut self, start: f64) {
        self.start_time = start;
    }

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64], budget: &Budget) -> Result<(), String> {
        let mut outputs: Option<Outputs> = None;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = match VarId::from_vr(vr) {
                Some(VarId::Param(p)) => real_param(&self.params, p)?,
                Some(VarId::Output(o)) => {
                    let outs = match outputs {
                        Some(x) => x,
                        None => *outputs.insert(self.outputs(budget)?),
                    };
                    o.value(&outs)
                }
                None => return Err(format!("internal error: unknown value reference {vr}")),
            };
        }
        Ok(())
    }

    fn get_integer(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = int_param(&self.params, Self::param(vr)?)?;
        }
        Ok(())
    }

    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = match self.params.get(Self::param(vr)?) {
                ParamValue::Boolean(b) => b,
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
        let targets = vrs
            .iter()
            .map(|&vr| Self::param(vr))
            .collect::<Result<Vec<_>, _>>()?;
        for (p, &value) in targets.into_iter().zip(values) {
            set_param(&mut self.params, p, value, warnings)?;
        }
        Ok(())
    }

    fn exit_initialization(&mut self, budget: &Budget) -> Result<(), String> {
        let sim = self.initial_simulation(budget)?;
        self.sim = Some(sim);
        self.init_outputs = None;
        Ok(())
    }

    fn step_to(&mut self, _from: f64, to: f64, budget: &Budget) -> Result<(), StepError> {
        let sim = self
            .sim
            .as_mut()
            .ok_or_else(|| StepError::Refused("no simulation (internal error)".into()))?;
        check_work(sim, to, "the step", budget).map_err(StepError::Refused)?;
        sim.advance_to(to)
            .map_err(|e| StepError::Failed(e.to_string()))
    }

    fn save(&self) -> VehicleBridgeState {
        VehicleBridgeState {
            params: self.params.clone(),
            sim: self.sim.as_ref().map(|s| s.state()),
        }
    }

    fn check_state(
        state: &VehicleBridgeState,
        expected: PhysicsExpected,
        time: f64,
    ) -> Result<(), String> {
        if !expected.admits(state.sim.is_some()) {
            return Err(format!(
                "its mode does not fit: it {} a simulation state",
                if state.sim.is_some() {
                    "holds"
                } else {
                    "lacks"
                }
            ));
        }
        if let Some(sim) = &state.sim {
            // The simulation reports outputs at `sim.time`; the instance's communication time
            // must be the same instant, or GetReal would answer for another time.
            if sim.time != time {
                return Err(format!(
                    "communication time {time} but simulation time {}",
                    sim.time
                ));
            }
            let finite = [&sim.prev, &sim.next].iter().all(|g| {
                g.t.is_finite()
                    && g.q
                        .iter()
                        .chain(&g.q_rate)
                        .chain(&g.q_acc)
                        .all(|v| v.is_finite())
                    && g.y
                        .iter()
                        .chain(&g.y_rate)
                        .chain(&g.y_acc)
                        .all(|v| v.is_finite())
            });
            if !finite {
                return Err("it holds non-finite simulation values".into());
            }
        }
        Ok(())
    }

    fn restore(&mut self, state: &VehicleBridgeState) -> Result<(), String> {
        // A fresh simulation each time: a failed restore leaves the model untouched.
        let sim = match &state.sim {
            None => None,
            Some(s) => {
                let mut sim = Simulation::new(state.params.clone()).map_err(|e| e.to_string())?;
                sim.restore(s).map_err(|e| e.to_string())?;
                Some(sim)
            }
        };
        self.params = state.params.clone();
        self.sim = sim;
        Ok(())
    }
}

const DOCUMENTATION: &str = "<p>Equations of motion (thesis chapter 2): M&nbsp;u'' = M&nbsp;g &minus; Q1 &minus; Q2; \
J&nbsp;&theta;'' = &minus;(W/2)&nbsp;Q1 + (W/2)&nbsp;Q2; \
EI&nbsp;&part;&#8308;w/&part;x&#8308; + &rho;A&nbsp;&part;&sup2;w/&part;t&sup2; = f(x,&nbsp;t), with the \
contact forces Q1, Q2 of the spring-dashpot axles acting on the beam at x_rear = v&nbsp;t &minus; W \
and x_front = v&nbsp;t. The beam is expanded in the modes sin(n&pi;x/L), n = 1..beam.modes.</p>\n\
<p><b>Sign conventions.</b> u (the body's centre of gravity) and w (the beam) are positive \
downward; &theta; is the pitch, positive when the rear goes down. Q2 is the front axle at \
x_front = v&nbsp;t, Q1 the rear axle at x_rear = v&nbsp;t &minus; W. Contact forces are \
compressive-positive; the model is linear, so a negative force means the wheel would lift off. \
The vehicle starts in static equilibrium on rigid ground (u = Mg/(2k), &theta; = 0, \
Q1 = Q2 = Mg/2), the beam at rest; off the beam the ground is rigid.</p>\n\
<p><b>Contact rate.</b> With <code>contact.totalDerivative = true</code> (default) the dashpot \
sees the total derivative d/dt w(x_a(t), t) = &part;w/&part;t + v&nbsp;&part;w/&part;x; \
<code>false</code> reproduces the thesis' partial derivative &part;w/&part;t.</p>\n\
<p><b>Accuracy of a_mid.</b> The automatic step resolves the vehicle and the modes up to \
30 Hz; the mid-span acceleration a_mid lives in the higher modes too and converges more \
slowly than the deflection (train-bridge preset: a_mid 3.9 % of its maximum off an \
h = 1e-5 s run, w_mid 2.1e-5 of its maximum). For deck accelerations set \
<code>solver.step</code> small and check convergence.</p>\n";
