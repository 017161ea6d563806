//! `VehicleBridge.fmu`: the thesis' 2-DOF vehicle crossing the modal beam, coupled in one
//! solver ([`crate::physics::Simulation`]).
//!
//! Variables: every parameter of [`ParamId::ALL`] (value reference = its index), and the
//! outputs of [`OutputId::ALL`] (value reference [`OUTPUT_VR_BASE`] + index). [`VarId`] joins
//! the two; the getters and setters dispatch on it with exhaustive `match`es, so a variable
//! added to either enum cannot be forgotten.
//!
//! Model Exchange ([`super::me`]): the continuous states `state.q[n]`, `state.q_rate[n]`
//! (n = 1…[`ME_MAX_MODES`]), `state.u`, `state.theta`, `state.u_rate`, `state.theta_rate`
//! (value references [`STATE_VR_BASE`] + index in the state vector) and their derivatives
//! `der(…)` ([`DERIVATIVE_VR_BASE`] + index), local variables appended after the outputs.
//!
//! Time is absolute: the front axle enters the beam at t = 0; a `startTime` > 0 integrates
//! from 0 to `startTime` during initialization (in Model Exchange too: the states then start
//! from the stepper's solution there).

use super::common::{
    default_experiment, int_param, output_variable, param_of_vr, param_variable, param_vr,
    real_param, set_param, start_params,
};
use super::me::{self, Layout, MeRun, MeVar, Role, Slot, ME_MAX_MODES};
use crate::fmi2::model::{
    Budget, Causality, DefaultExperiment, Model, PhysicsExpected, StepError, Value, Variable,
};
use crate::physics::train::{Train, TrainOutputs};
use crate::physics::{Outputs, ParamId, ParamValue, Params, Simulation, State};
use serde::{Deserialize, Serialize};

/// Value reference of the first output.
pub const OUTPUT_VR_BASE: u32 = 1000;
/// Value reference of the first continuous state (Model Exchange).
pub const STATE_VR_BASE: u32 = 2000;
/// Value reference of the first state derivative.
pub const DERIVATIVE_VR_BASE: u32 = 3000;
/// The Model Exchange state vector: [`ME_MAX_MODES`] modes, the vehicle's u and theta.
pub const LAYOUT: Layout = Layout { dofs: 2 };
/// `numberOfContinuousStates`.
pub const STATES: usize = LAYOUT.states();
/// Index of the rear axle (Q1) and the front axle (Q2) in the train's axle order.
const REAR_AXLE: usize = 1;
const FRONT_AXLE: usize = 0;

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
    /// Continuous state i (0-based index in the state vector).
    State(usize),
    /// The derivative of continuous state i.
    Derivative(usize),
}

impl VarId {
    /// Every variable, in `ModelVariables` order (parameters, outputs, states, derivatives).
    pub fn all() -> impl Iterator<Item = VarId> {
        ParamId::ALL
            .iter()
            .map(|&p| VarId::Param(p))
            .chain(OutputId::ALL.iter().map(|&o| VarId::Output(o)))
            .chain((0..STATES).map(VarId::State))
            .chain((0..STATES).map(VarId::Derivative))
    }

    /// The value reference.
    pub fn vr(self) -> u32 {
        match self {
            VarId::Param(p) => param_vr(p),
            VarId::Output(o) => {
                OUTPUT_VR_BASE + OutputId::ALL.iter().position(|&q| q == o).unwrap_or(0) as u32
            }
            VarId::State(i) => STATE_VR_BASE + i as u32,
            VarId::Derivative(i) => DERIVATIVE_VR_BASE + i as u32,
        }
    }

    /// The variable with value reference `vr`, if any.
    pub fn from_vr(vr: u32) -> Option<VarId> {
        let index = |base: u32| {
            let i = (vr - base) as usize;
            (i < STATES).then_some(i)
        };
        if vr >= DERIVATIVE_VR_BASE {
            index(DERIVATIVE_VR_BASE).map(VarId::Derivative)
        } else if vr >= STATE_VR_BASE {
            index(STATE_VR_BASE).map(VarId::State)
        } else if vr >= OUTPUT_VR_BASE {
            OutputId::ALL
                .get((vr - OUTPUT_VR_BASE) as usize)
                .map(|&o| VarId::Output(o))
        } else {
            param_of_vr(vr, ParamId::ALL).map(VarId::Param)
        }
    }

    /// The variable's name.
    pub fn name(self) -> String {
        match self {
            VarId::Param(p) => p.name().to_string(),
            VarId::Output(o) => o.name().to_string(),
            VarId::State(i) => state_name(i),
            VarId::Derivative(i) => format!("der({})", state_name(i)),
        }
    }
}

impl MeVar for VarId {
    fn from_vr(vr: u32) -> Option<VarId> {
        VarId::from_vr(vr)
    }
    fn name(self) -> String {
        VarId::name(self)
    }
    fn role(self) -> Role {
        match self {
            VarId::State(i) => Role::State(i),
            VarId::Derivative(i) => Role::Derivative(i),
            VarId::Output(_) => Role::Output,
            VarId::Param(_) => Role::Other,
        }
    }
}

/// The name of continuous state i.
fn state_name(i: usize) -> String {
    match LAYOUT.slot(i) {
        Slot::Q(n) => format!("state.q[{}]", n + 1),
        Slot::QRate(n) => format!("state.q_rate[{}]", n + 1),
        Slot::Y(0) => "state.u".into(),
        Slot::Y(_) => "state.theta".into(),
        Slot::YRate(0) => "state.u_rate".into(),
        Slot::YRate(_) => "state.theta_rate".into(),
    }
}

/// Unit and description of continuous state i and of its derivative.
fn state_doc(i: usize) -> (&'static str, &'static str, String) {
    let unused =
        format!("; 0 for n > beam.modes (the state vector has room for {ME_MAX_MODES} modes)");
    match LAYOUT.slot(i) {
        Slot::Q(n) => (
            "m",
            "m/s",
            format!(
                "Model Exchange state: modal coordinate q_{} of the mode sin({}*pi*x/L){unused}",
                n + 1,
                n + 1
            ),
        ),
        Slot::QRate(n) => (
            "m/s",
            "m/s2",
            format!("Model Exchange state: modal rate dq_{}/dt{unused}", n + 1),
        ),
        Slot::Y(0) => (
            "m",
            "m/s",
            "Model Exchange state: vertical displacement u of the vehicle's centre of gravity"
                .into(),
        ),
        Slot::Y(_) => (
            "rad",
            "rad/s",
            "Model Exchange state: pitch rotation theta of the vehicle body".into(),
        ),
        Slot::YRate(0) => ("m/s", "m/s2", "Model Exchange state: du/dt".into()),
        Slot::YRate(_) => ("rad/s", "rad/s2", "Model Exchange state: dtheta/dt".into()),
    }
}

/// The states an output depends on in Model Exchange and the time, if it depends on the time
/// itself ([`me::dependency_list`]).
fn output_dependencies(o: OutputId) -> Vec<u32> {
    let l = LAYOUT;
    let (indices, time): (Vec<usize>, bool) = match o {
        OutputId::WMid | OutputId::MMid | OutputId::VMid => (l.all(Slot::Q), false),
        OutputId::WMidRate => (l.all(Slot::QRate), false),
        OutputId::U => (vec![l.index(Slot::Y(0))], false),
        OutputId::Theta => (vec![l.index(Slot::Y(1))], false),
        OutputId::URate => (vec![l.index(Slot::YRate(0))], false),
        OutputId::ThetaRate => (vec![l.index(Slot::YRate(1))], false),
        OutputId::XFront | OutputId::XRear => (Vec::new(), true),
        OutputId::Q1 | OutputId::Q2 | OutputId::AMid => ((0..STATES).collect(), true),
    };
    me::dependency_list(indices, time, |i| VarId::State(i).vr())
}

/// `VehicleBridge`'s outputs from the train outputs of a Model Exchange run and its states.
fn me_outputs(o: &TrainOutputs, run: &MeRun) -> Outputs {
    let y = |s| run.state(LAYOUT.index(s));
    Outputs {
        time: o.time,
        q1: o.forces[REAR_AXLE],
        q2: o.forces[FRONT_AXLE],
        w_mid: o.w_mid,
        w_mid_rate: o.w_mid_rate,
        a_mid: o.a_mid,
        m_mid: o.m_mid,
        shear_mid: o.shear_mid,
        u: y(Slot::Y(0)),
        u_rate: y(Slot::YRate(0)),
        theta: y(Slot::Y(1)),
        theta_rate: y(Slot::YRate(1)),
        x_front: o.positions[FRONT_AXLE],
        x_rear: o.positions[REAR_AXLE],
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
    /// Model Exchange: the run, after initialization.
    me: Option<MeRun>,
    /// The continuous states of the Co-Simulation stepper (or, before initialization ends,
    /// of an initial one), for reading the state variables outside a Model Exchange run.
    view: Option<MeRun>,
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
        if let Some(run) = self.me.as_mut() {
            let (o, _) = run.outputs()?;
            let o = o.clone();
            return Ok(me_outputs(&o, run));
        }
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

    /// The Model Exchange run, or a view of the stepper's current states.
    fn states_view(&mut self, budget: &Budget) -> Result<&mut MeRun, String> {
        if self.me.is_some() {
            return me::run(&mut self.me);
        }
        let built;
        let sim = match &self.sim {
            Some(sim) => sim,
            None => {
                built = self
                    .initial_simulation(budget)
                    .map_err(|e| format!("the states are not available: {e}"))?;
                self.view = None;
                &built
            }
        };
        let ts = sim.train_simulation();
        match &mut self.view {
            Some(view) if self.sim.is_some() => view.sync(ts),
            slot => {
                *slot = Some(MeRun::new(
                    ts.params(),
                    &Train::two_dof(ts.params()),
                    LAYOUT,
                    ts,
                )?);
            }
        }
        self.view
            .as_mut()
            .ok_or_else(|| "internal error: no state view".to_string())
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
    const MODEL_EXCHANGE: bool = true;
    const CONTINUOUS_STATES: usize = STATES;
    type State = VehicleBridgeState;

    fn variables() -> Result<Vec<Variable>, String> {
        let start = start_params()?;
        Ok(VarId::all()
            .map(|id| match id {
                VarId::Param(p) => param_variable(p, &start),
                VarId::Output(o) => Variable {
                    dependencies: output_dependencies(o),
                    ..output_variable(
                        o.name().to_string(),
                        id.vr(),
                        o.unit(),
                        o.description().to_string(),
                    )
                },
                VarId::State(i) => {
                    let (unit, _, description) = state_doc(i);
                    Variable {
                        causality: Causality::Local,
                        initial: Some("calculated"),
                        ..output_variable(id.name(), id.vr(), unit, description)
                    }
                }
                VarId::Derivative(i) => {
                    let (_, unit, _) = state_doc(i);
                    Variable {
                        causality: Causality::Local,
                        initial: Some("calculated"),
                        dependencies: LAYOUT
                            .derivative_dependencies(i, 2, |j| VarId::State(j).vr()),
                        derivative: Some(VarId::State(i).vr()),
                        ..output_variable(
                            id.name(),
                            id.vr(),
                            unit,
                            format!("Model Exchange: time derivative of {}", state_name(i)),
                        )
                    }
                }
            })
            .collect())
    }

    fn default_experiment() -> Result<DefaultExperiment, String> {
        default_experiment()
    }

    fn documentation() -> Result<String, String> {
        Ok(format!(
            "{DOCUMENTATION}{}",
            super::me::documentation_html(&format!(
                "<code>state.q[n]</code>, <code>state.q_rate[n]</code> (n = 1..{ME_MAX_MODES}), <code>state.u</code>, <code>state.theta</code>, <code>state.u_rate</code>, <code>state.theta_rate</code> ({STATES})"
            ))
        ))
    }

    fn new() -> Result<Self, String> {
        Ok(VehicleBridge {
            params: start_params()?,
            start_time: 0.0,
            sim: None,
            init_outputs: None,
            me: None,
            view: None,
        })
    }

    fn set_start_time(&mut self, start: f64) {
        self.start_time = start;
    }

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64], budget: &Budget) -> Result<(), String> {
        let mut outputs: Option<Outputs> = None;
        let mut derivatives: Option<Vec<f64>> = None;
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
                Some(VarId::State(i)) => self.states_view(budget)?.state(i),
                Some(VarId::Derivative(i)) => {
                    if derivatives.is_none() {
                        let mut dx = vec![0.0; STATES];
                        self.states_view(budget)?.derivatives(&mut dx)?;
                        derivatives = Some(dx);
                    }
                    derivatives.as_ref().map_or(0.0, |d| d[i])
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
        self.view = None;
        Ok(())
    }

    fn me_initialize(&mut self) -> Result<(), String> {
        let sim = self
            .sim
            .as_ref()
            .ok_or("internal error: Model Exchange without a simulation")?
            .train_simulation();
        self.me = Some(MeRun::new(
            sim.params(),
            &Train::two_dof(sim.params()),
            LAYOUT,
            sim,
        )?);
        Ok(())
    }

    fn me_set_time(&mut self, time: f64) {
        me::set_time(&mut self.me, time)
    }

    fn me_set_states(&mut self, x: &[f64]) -> Result<(), String> {
        me::set_states(&mut self.me, x)
    }

    fn me_states(&mut self, x: &mut [f64], budget: &Budget) -> Result<(), String> {
        self.states_view(budget).map(|run| run.states(x))
    }

    fn me_nominals(&mut self, x: &mut [f64], budget: &Budget) -> Result<(), String> {
        self.states_view(budget).map(|run| run.nominals(x))
    }

    fn me_derivatives(&mut self, dx: &mut [f64], budget: &Budget) -> Result<(), String> {
        self.states_view(budget)?.derivatives(dx)
    }

    fn me_event_update(&mut self) -> Result<Option<f64>, String> {
        me::event_update(&mut self.me)
    }

    fn me_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), String> {
        me::check_directional::<VarId>(unknowns, knowns)?;
        let seeded = |s: Slot| {
            knowns
                .iter()
                .zip(seed)
                .filter(|(&vr, _)| vr == VarId::State(LAYOUT.index(s)).vr())
                .map(|(_, &v)| v)
                .sum::<f64>()
        };
        let mut linear = None;
        me::run(&mut self.me)?.directional(unknowns, knowns, seed, out, |v, lin, _| {
            let linear = linear.get_or_insert_with(|| Outputs {
                time: 0.0,
                q1: lin.forces[REAR_AXLE],
                q2: lin.forces[FRONT_AXLE],
                w_mid: lin.w_mid,
                w_mid_rate: lin.w_mid_rate,
                a_mid: lin.a_mid,
                m_mid: lin.m_mid,
                shear_mid: lin.shear_mid,
                u: seeded(Slot::Y(0)),
                u_rate: seeded(Slot::YRate(0)),
                theta: seeded(Slot::Y(1)),
                theta_rate: seeded(Slot::YRate(1)),
                x_front: 0.0,
                x_rear: 0.0,
            });
            match v {
                VarId::Output(o) => o.value(linear),
                _ => 0.0,
            }
        });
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
        // What was derived from the replaced run (its sizes among it) goes with it.
        self.init_outputs = None;
        self.me = None;
        self.view = None;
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
