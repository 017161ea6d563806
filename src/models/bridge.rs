//! `Bridge.fmu`: the modal beam alone ([`LoadedBeam`]) under up to [`MAX_LOADS`] moving point
//! loads whose positions and forces are inputs; the bridge half of `VehicleBridge`.
//!
//! Value references (formulas, no table lookup; i = 1…64): a parameter keeps its
//! `VehicleBridge` value reference (its index in [`ParamId::ALL`]); `loads.count` is 100;
//! `load[i].position` = 2000 + 2(i−1), `load[i].force` = 2001 + 2(i−1) (2000…2127);
//! `load[i].deflection`, `.velocity`, `.velocityPartial` = B + 3(i−1) + 0, 1, 2 with B = 1000
//! for i ≤ 8 (1000…1023) and B = 3000 for i ≥ 9
//! (3024…3191: 1000 + 3(i−1) would reach 1100 at i = 34); `w_mid`, `a_mid`, `M_mid` = 1100,
//! 1101, 1102.
//!
//! Inputs. Setting an input sets its value at the current communication point; the force's
//! derivative becomes 0. `fmi2SetRealInputDerivatives` (order 1) sets the derivative used to
//! extrapolate an input linearly within the following steps, until it is set again.
//!
//! The loads' speed ẋᵢ (it moves the load within a step and makes `load[i].velocity` the
//! total derivative). Once a master has called `fmi2SetRealInputDerivatives` for
//! `load[i].position`, ẋᵢ is the derivative it gives (setting the position resets it to 0
//! until it gives the next). Until then ẋᵢ is inferred from the positions at the last two
//! communication points: a master sets xᵢ = x_k at t_k before `fmi2DoStep(t_k → t_k + H)`, and
//! ẋᵢ = (x_k − x_{k−1})/(t_k − t_{k−1}), where x_{k−1} is the position load i had when the
//! step from the previous communication point t_{k−1} began (exact at constant speed; a
//! position not set again at t_k is the extrapolated x_{k−1} + ẋᵢ(t_k − t_{k−1}), so the
//! speed is kept). Before the first step there is no t_{k−1} and ẋᵢ = 0 (the beam is at rest).
//! The flags, t_{k−1} and the positions then are part of the FMU state ([`BridgeState`]).
//!
//! Output derivatives (order 1): d/dt `load[i].deflection` = `load[i].velocity` (the total
//! derivative); d/dt `load[i].velocity` = ∂²w/∂t² + 2ẋ ∂²w/∂x∂t + ẋ² ∂²w/∂x² and d/dt
//! `load[i].velocityPartial` = ∂²w/∂t² + ẋ ∂²w/∂x∂t (from the modal coordinates, rates and
//! accelerations; the extrapolated ẍ is 0); d/dt `w_mid` and d/dt `M_mid` from the modal rates;
//! d/dt `a_mid` is not available.

use super::common::{
    check_params, default_experiment, input_variable, int_param, output_variable, param_of_vr,
    param_variable, param_vr, real_param, resolve, resolve_all, set_param, start_params,
    HALF_CO_SIMULATION_ONLY_HTML, HALF_START_TIME, WIRING_HTML,
};
use crate::fmi2::model::{
    Budget, Causality, DefaultExperiment, Model, PhysicsExpected, StepError, Value, VarType,
    Variability, Variable,
};
use crate::physics::beam::{BeamState, LoadInput, LoadedBeam, MAX_LOADS};
use crate::physics::modes::shapes_and_slopes;
use crate::physics::{ParamId, Params};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Start value of `loads.count`.
pub const DEFAULT_LOADS: i64 = 2;
/// Start value of `load[i].position` [m]: off the beam.
pub const LOAD_POSITION_START: f64 = -1.0;

/// The parameters taken from [`ParamId::ALL`].
pub const PARAMS: [ParamId; 8] = [
    ParamId::BeamLength,
    ParamId::BeamArea,
    ParamId::BeamDensity,
    ParamId::BeamEi,
    ParamId::BeamModes,
    ParamId::BeamDampingRatio,
    ParamId::SolverStep,
    ParamId::SolverRhoInfinity,
];

const INPUT_BASE: u32 = 2000;
const OUTPUT_BASE: u32 = 1000;
/// The output base of loads 9…64 (`OUTPUT_BASE` + 3(i−1) would collide with `w_mid` = 1100).
const OUTPUT_BASE_HIGH: u32 = 3000;
/// Loads whose outputs start at `OUTPUT_BASE` (the 8 of the first `Bridge`).
const LOW_LOADS: usize = 8;
const LOADS_COUNT_VR: u32 = 100;
/// Version of [`BridgeState`]'s layout (2: the inferred speeds' flags and previous
/// communication point, 64 loads); a state of another version is refused.
pub const STATE_VERSION: u32 = 2;

/// The value reference of output `k` (0 deflection, 1 velocity, 2 velocityPartial) of load
/// `n` (0-based).
fn load_output_vr(n: usize, k: u32) -> u32 {
    let base = if n < LOW_LOADS {
        OUTPUT_BASE
    } else {
        OUTPUT_BASE_HIGH
    };
    base + 3 * n as u32 + k
}

/// One variable of `Bridge`. Load indices are 0-based here and 1-based in the names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Var {
    Param(ParamId),
    LoadsCount,
    LoadPosition(usize),
    LoadForce(usize),
    LoadDeflection(usize),
    LoadVelocity(usize),
    LoadVelocityPartial(usize),
    WMid,
    AMid,
    MMid,
}

impl Var {
    /// Every variable in `ModelVariables` order (parameters, inputs, outputs).
    pub fn all() -> Vec<Var> {
        let mut v: Vec<Var> = PARAMS.iter().map(|&p| Var::Param(p)).collect();
        v.push(Var::LoadsCount);
        for i in 0..MAX_LOADS {
            v.extend([Var::LoadPosition(i), Var::LoadForce(i)]);
        }
        for i in 0..MAX_LOADS {
            v.extend([
                Var::LoadDeflection(i),
                Var::LoadVelocity(i),
                Var::LoadVelocityPartial(i),
            ]);
        }
        v.extend([Var::WMid, Var::AMid, Var::MMid]);
        v
    }

    /// The value reference.
    pub fn vr(self) -> u32 {
        let i = |n: usize| n as u32;
        match self {
            Var::Param(p) => param_vr(p),
            Var::LoadsCount => LOADS_COUNT_VR,
            Var::LoadPosition(n) => INPUT_BASE + 2 * i(n),
            Var::LoadForce(n) => INPUT_BASE + 2 * i(n) + 1,
            Var::LoadDeflection(n) => load_output_vr(n, 0),
            Var::LoadVelocity(n) => load_output_vr(n, 1),
            Var::LoadVelocityPartial(n) => load_output_vr(n, 2),
            Var::WMid => OUTPUT_BASE + 100,
            Var::AMid => OUTPUT_BASE + 101,
            Var::MMid => OUTPUT_BASE + 102,
        }
    }

    /// The variable with value reference `vr`, if any.
    pub fn from_vr(vr: u32) -> Option<Var> {
        let inputs = INPUT_BASE..INPUT_BASE + 2 * MAX_LOADS as u32;
        let low = 3 * LOW_LOADS as u32;
        let low_outputs = OUTPUT_BASE..OUTPUT_BASE + low;
        let high_outputs = OUTPUT_BASE_HIGH + low..OUTPUT_BASE_HIGH + 3 * MAX_LOADS as u32;
        Some(match vr {
            0..=99 => Var::Param(param_of_vr(vr, &PARAMS)?),
            LOADS_COUNT_VR => Var::LoadsCount,
            _ if inputs.contains(&vr) => {
                let n = (vr - INPUT_BASE) as usize;
                if n.is_multiple_of(2) {
                    Var::LoadPosition(n / 2)
                } else {
                    Var::LoadForce(n / 2)
                }
            }
            _ if low_outputs.contains(&vr) || high_outputs.contains(&vr) => {
                let base = if vr < OUTPUT_BASE_HIGH {
                    OUTPUT_BASE
                } else {
                    OUTPUT_BASE_HIGH
                };
                let n = (vr - base) as usize;
                match n % 3 {
                    0 => Var::LoadDeflection(n / 3),
                    1 => Var::LoadVelocity(n / 3),
                    _ => Var::LoadVelocityPartial(n / 3),
                }
            }
            1100 => Var::WMid,
            1101 => Var::AMid,
            1102 => Var::MMid,
            _ => return None,
        })
    }

    /// The variable's name.
    pub fn name(self) -> String {
        match self {
            Var::Param(p) => p.name().to_string(),
            Var::LoadsCount => "loads.count".into(),
            Var::LoadPosition(n) => format!("load[{}].position", n + 1),
            Var::LoadForce(n) => format!("load[{}].force", n + 1),
            Var::LoadDeflection(n) => format!("load[{}].deflection", n + 1),
            Var::LoadVelocity(n) => format!("load[{}].velocity", n + 1),
            Var::LoadVelocityPartial(n) => format!("load[{}].velocityPartial", n + 1),
            Var::WMid => "w_mid".into(),
            Var::AMid => "a_mid".into(),
            Var::MMid => "M_mid".into(),
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Var::Param(p) => p.unit(),
            Var::LoadsCount => "",
            Var::LoadPosition(_) | Var::LoadDeflection(_) | Var::WMid => "m",
            Var::LoadForce(_) => "N",
            Var::LoadVelocity(_) | Var::LoadVelocityPartial(_) => "m/s",
            Var::AMid => "m/s2",
            Var::MMid => "N.m",
        }
    }

    fn description(self) -> String {
        let i = |n: usize| n + 1;
        match self {
            Var::Param(p) => p.description().to_string(),
            Var::LoadsCount => format!("Number of moving loads that act (1 to {MAX_LOADS}); loads above it are ignored"),
            Var::LoadPosition(n) => format!("Position x of load {} along the beam; outside [0, L] it is off the beam (no force on the beam, deflection 0)", i(n)),
            Var::LoadForce(n) => format!("Force of load {} on the beam, positive downward", i(n)),
            Var::LoadDeflection(n) => format!("Beam deflection w(x, t) under load {} (0 off the beam), positive downward", i(n)),
            Var::LoadVelocity(n) => format!("Total derivative d/dt w(x(t), t) = dw/dt + (dx/dt) dw/dx under the moving load {} (the rate a wheel rolling with it sees); dx/dt is the position input's derivative once a master has given one, until then the speed from the positions at the last two communication points", i(n)),
            Var::LoadVelocityPartial(n) => format!("Partial derivative dw/dt (x fixed) at the position of load {}", i(n)),
            Var::WMid => "Beam deflection at mid-span w(L/2, t)".into(),
            Var::AMid => "Beam acceleration at mid-span d2w/dt2(L/2, t)".into(),
            Var::MMid => "Bending moment at mid-span M(L/2, t) = -EI d2w/dx2".into(),
        }
    }

    /// The inputs with direct feed-through to this output: the deflection and its rates under
    /// load i depend on its position; a_mid on every load (the accelerations are made
    /// consistent with the inputs). Everything else depends on the inputs only through the
    /// state.
    fn dependencies(self) -> Vec<u32> {
        match self {
            Var::LoadDeflection(i) | Var::LoadVelocity(i) | Var::LoadVelocityPartial(i) => {
                vec![Var::LoadPosition(i).vr()]
            }
            Var::AMid => (0..MAX_LOADS)
                .flat_map(|i| [Var::LoadPosition(i).vr(), Var::LoadForce(i).vr()])
                .collect(),
            _ => Vec::new(),
        }
    }
}

/// Where the loads' speeds come from (see the module doc): per load, whether a master has
/// given its position's derivative, and the communication point the last step began at.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Speeds {
    /// `fmi2SetRealInputDerivatives` was called for `load[i].position`.
    given: [bool; MAX_LOADS],
    /// t_{k−1} and the positions then; `None` before the first step.
    previous: Option<(f64, [f64; MAX_LOADS])>,
}

impl Speeds {
    const NONE: Speeds = Speeds {
        given: [false; MAX_LOADS],
        previous: None,
    };

    /// The inferred speed of load `i` at position `x` and communication time `now`:
    /// (x − x_{k−1})/(now − t_{k−1}), or 0 before the first step.
    fn inferred(&self, i: usize, x: f64, now: f64) -> f64 {
        match self.previous {
            Some((t, positions)) if now > t => (x - positions[i]) / (now - t),
            _ => 0.0,
        }
    }
}

/// The FMU's inputs and, once initialized, its beam.
pub struct Bridge {
    params: Params,
    start_time: f64,
    loads_count: i64,
    /// Inputs (value and derivative at the current communication point).
    loads: [LoadInput; MAX_LOADS],
    speeds: Speeds,
    beam: Option<LoadedBeam>,
    /// The beam's state before the current step or input change, to roll back to; its
    /// buffers are reused (no allocation per step).
    backup: BeamState,
}

/// The communication point the last step began at, in an FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PreviousPoint {
    /// t_{k−1} [s].
    pub time: f64,
    /// Every load's position then [m] ([`MAX_LOADS`] of them).
    pub positions: Vec<f64>,
}

/// The model's part of an FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BridgeState {
    /// [`STATE_VERSION`].
    pub version: u32,
    pub params: Params,
    pub loads_count: i64,
    pub loads: Vec<LoadInput>,
    /// Per load: a master has given its position's derivative ([`MAX_LOADS`] of them).
    pub derivative_given: Vec<bool>,
    /// The point the inferred speeds are measured from; `None` before the first step.
    pub previous: Option<PreviousPoint>,
    pub beam: Option<BeamState>,
}

fn empty_beam_state() -> BeamState {
    BeamState {
        t: 0.0,
        q: Vec::new(),
        q_rate: Vec::new(),
        q_acc: Vec::new(),
        loads: Vec::new(),
    }
}

impl Bridge {
    fn active_loads(&self) -> usize {
        self.loads_count.clamp(1, MAX_LOADS as i64) as usize
    }

    fn inputs_finite(&self) -> bool {
        self.loads.iter().all(LoadInput::is_finite)
    }

    fn var(vr: u32) -> Result<Var, String> {
        resolve(vr, Var::from_vr)
    }

    /// Pushes the inputs into the beam; `set_loads` changes the generalized-α accelerations
    /// by the change of the forcing only (O(N·A)).
    fn apply_inputs(loads: &[LoadInput], beam: &mut LoadedBeam) {
        beam.set_loads(loads);
    }

    /// The communication time: the beam's, or the start time before there is a beam.
    fn now(&self) -> f64 {
        self.beam.as_ref().map_or(self.start_time, LoadedBeam::time)
    }

    /// A beam for the current parameters and inputs, at the start time.
    fn build(&self) -> Result<LoadedBeam, String> {
        check_params(&self.params, &PARAMS)?;
        if !(1..=MAX_LOADS as i64).contains(&self.loads_count) {
            return Err(format!(
                "parameter loads.count = {} is invalid: allowed [1, {MAX_LOADS}]",
                self.loads_count
            ));
        }
        let mut b = LoadedBeam::new(&self.params.beam, &self.params.solver, self.active_loads())
            .map_err(|e| e.to_string())?;
        b.set_time(self.start_time);
        Self::apply_inputs(&self.loads, &mut b);
        if !(b.is_finite() && self.inputs_finite()) {
            return Err(
                "the inputs overflow the model (its accelerations would not be finite)".into(),
            );
        }
        Ok(b)
    }

    /// The value of output `var` (order 0) or its first time derivative (order 1), from the
    /// beam or, before there is one, from a beam built for the current inputs.
    fn output(&mut self, var: Var, order: i32) -> Result<f64, String> {
        let mut built = None;
        if self.beam.is_none() {
            built = Some(
                self.build()
                    .map_err(|e| format!("outputs are not available: {e}"))?,
            );
        }
        let b = match (self.beam.as_mut(), built.as_mut()) {
            (Some(b), _) | (None, Some(b)) => b,
            (None, None) => return Err("internal error: no beam".into()),
        };
        let (ei, length) = (self.params.beam.ei, self.params.beam.length);
        let active = self.loads_count.clamp(1, MAX_LOADS as i64) as usize;
        let x = match (var, order) {
            (Var::LoadDeflection(i) | Var::LoadVelocity(i) | Var::LoadVelocityPartial(i), _)
                if i >= active =>
            {
                0.0
            }
            (Var::LoadDeflection(i), 0) => b.load_response(i).deflection,
            (Var::LoadVelocity(i), 0) | (Var::LoadDeflection(i), 1) => b.load_response(i).velocity,
            (Var::LoadVelocityPartial(i), 0) => b.load_response(i).velocity_partial,
            (Var::LoadVelocity(i) | Var::LoadVelocityPartial(i), _) => {
                let l = b.load(i);
                let (_, w_tt, w_xt, w_xx) = beam_second_derivatives(&b.state(), length, l.position);
                let v = l.position_rate;
                if matches!(var, Var::LoadVelocity(_)) {
                    w_tt + 2.0 * v * w_xt + v * v * w_xx
                } else {
                    w_tt + v * w_xt
                }
            }
            (Var::WMid, 0) => b.mid_span().0,
            (Var::AMid, 0) => b.mid_span().1,
            (Var::MMid, 0) => b.mid_span().2,
            (Var::WMid | Var::MMid, _) => {
                let s = b.state();
                let (mut w, mut m) = (0.0, 0.0);
                for (i, qd) in s.q_rate.iter().enumerate() {
                    let n = i as f64 + 1.0;
                    let shape = (n * PI / 2.0).sin();
                    let k = n * PI / length;
                    w += shape * qd;
                    m += ei * k * k * shape * qd;
                }
                if var == Var::WMid {
                    w
                } else {
                    m
                }
            }
            (Var::AMid, _) => {
                return Err("the derivative of a_mid (the mid-span jerk) is not available".into())
            }
            _ => return Err(format!("{} is not an output", var.name())),
        };
        finite_output(var.name(), order, x)
    }
}

/// Refuses a non-finite output: finite inputs can still overflow one (e.g. a huge force),
/// and a non-finite number is never returned with fmi2OK.
pub(crate) fn finite_output(name: String, order: i32, x: f64) -> Result<f64, String> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!(
            "{}{name} = {x} is not finite: the inputs or the state overflow",
            if order == 0 { "" } else { "the derivative of " }
        ))
    }
}

/// ∂w/∂x, ∂²w/∂t², ∂²w/∂x∂t, ∂²w/∂x² at x from a beam state (0 off the beam).
fn beam_second_derivatives(s: &BeamState, length: f64, x: f64) -> (f64, f64, f64, f64) {
    if !(0.0..=length).contains(&x) {
        return (0.0, 0.0, 0.0, 0.0);
    }
    let n = s.q.len();
    let (mut phi, mut dphi) = (vec![0.0; n], vec![0.0; n]);
    shapes_and_slopes(x, length, &mut phi, &mut dphi);
    let (mut w_x, mut w_tt, mut w_xt, mut w_xx) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let k = (i as f64 + 1.0) * PI / length;
        w_x += dphi[i] * s.q[i];
        w_tt += phi[i] * s.q_acc[i];
        w_xt += dphi[i] * s.q_rate[i];
        w_xx -= k * k * phi[i] * s.q[i];
    }
    (w_x, w_tt, w_xt, w_xx)
}

impl Model for Bridge {
    const IDENTIFIER: &'static str = "Bridge";
    const DESCRIPTION: &'static str = "A simply supported Euler-Bernoulli beam (modal superposition, generalized-alpha time stepping) loaded by up to 64 moving point forces whose positions and magnitudes are inputs; outputs the deflection and its rate under each load and the mid-span response. The bridge half of VehicleBridge";
    const SOURCE: &'static str = "src/models/bridge.rs";
    const CAN_INTERPOLATE_INPUTS: bool = true;
    const MAX_OUTPUT_DERIVATIVE_ORDER: u32 = 1;
    const START_TIME: &'static str = HALF_START_TIME;
    type State = BridgeState;

    fn variables() -> Result<Vec<Variable>, String> {
        let start = start_params()?;
        Ok(Var::all()
            .into_iter()
            .map(|var| match var {
                Var::Param(p) => param_variable(p, &start),
                Var::LoadsCount => Variable {
                    name: var.name(),
                    vr: var.vr(),
                    kind: VarType::Integer,
                    causality: Causality::Parameter,
                    variability: Variability::Fixed,
                    initial: Some("exact"),
                    start: Some(Value::Integer(DEFAULT_LOADS)),
                    unit: "",
                    min: Some(Value::Integer(1)),
                    max: Some(Value::Integer(MAX_LOADS as i64)),
                    description: var.description(),
                    dependencies: Vec::new(),
                    derivative: None,
                },
                Var::LoadPosition(_) | Var::LoadForce(_) => input_variable(
                    var.name(),
                    var.vr(),
                    var.unit(),
                    var.description(),
                    if matches!(var, Var::LoadPosition(_)) {
                        LOAD_POSITION_START
                    } else {
                        0.0
                    },
                ),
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
        Ok(Bridge {
            params: start_params()?,
            start_time: 0.0,
            loads_count: DEFAULT_LOADS,
            loads: [LoadInput {
                position: LOAD_POSITION_START,
                ..LoadInput::default()
            }; MAX_LOADS],
            speeds: Speeds::NONE,
            beam: None,
            backup: empty_beam_state(),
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
                Var::LoadPosition(i) => self.loads[i].position,
                Var::LoadForce(i) => self.loads[i].force,
                Var::LoadsCount => return Err("internal type error".into()),
                _ => self.output(var, 0)?,
            };
        }
        Ok(())
    }

    fn get_integer(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = match Self::var(vr)? {
                Var::LoadsCount => self.loads_count,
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
        // Finite inputs can still overflow the accelerations (e.g. load[1].force = 1.8e308
        // after -1.8e308): such a call is refused and undone, or every later output and the
        // FMU state would be non-finite.
        let saved_loads = self.loads;
        if let Some(b) = &self.beam {
            b.save_into(&mut self.backup);
        }
        let now = self.now();
        let mut inputs_changed = false;
        for (var, &value) in targets.into_iter().zip(values) {
            match (var, value) {
                (Var::Param(p), _) => set_param(&mut self.params, p, value, warnings)?,
                (Var::LoadsCount, Value::Integer(n)) => {
                    if !(1..=MAX_LOADS as i64).contains(&n) {
                        warnings.push(format!(
                            "parameter loads.count = {n} is invalid: allowed [1, {MAX_LOADS}]"
                        ));
                    }
                    self.loads_count = n;
                }
                (Var::LoadPosition(i), Value::Real(x)) => {
                    self.loads[i].position = x;
                    self.loads[i].position_rate = if self.speeds.given[i] {
                        0.0
                    } else {
                        self.speeds.inferred(i, x, now)
                    };
                    inputs_changed = true;
                }
                (Var::LoadForce(i), Value::Real(x)) => {
                    self.loads[i].force = x;
                    self.loads[i].force_rate = 0.0;
                    inputs_changed = true;
                }
                _ => return Err("internal type error".into()),
            }
        }
        if inputs_changed {
            if let Some(b) = self.beam.as_mut() {
                Self::apply_inputs(&self.loads, b);
            }
            let finite = self.beam.as_ref().is_none_or(|b| b.is_finite());
            if !finite || !self.inputs_finite() {
                self.loads = saved_loads;
                if let Some(b) = self.beam.as_mut() {
                    b.restore_saved(&self.backup);
                }
                return Err("the inputs overflow the model (its accelerations would not be finite); refused, the inputs are unchanged".into());
            }
        }
        Ok(())
    }

    fn exit_initialization(&mut self, _budget: &Budget) -> Result<(), String> {
        let b = self.build()?;
        self.backup = b.state();
        self.beam = Some(b);
        Ok(())
    }

    fn step_to(&mut self, from: f64, to: f64, budget: &Budget) -> Result<(), StepError> {
        let h = to - from;
        let loads = self.active_loads() as f64;
        let b = self
            .beam
            .as_mut()
            .ok_or_else(|| StepError::Refused("no physics (internal error)".into()))?;
        let sub = b.max_step();
        // Pieces end where a load enters or leaves the beam.
        let steps = (h / sub).ceil() + 2.0 * loads + 1.0;
        // Per internal step: the modal force of every load (N each) and N modes.
        let per_step = self.params.beam.modes as f64 * (loads + 1.0) + 2.0;
        budget
            .check("the step", from, to, steps, sub, per_step)
            .map_err(StepError::Refused)?;
        // One call: the physics divides it into equal sub-steps of at most `sub`; the clock
        // then takes the exact target, so communication points do not accumulate rounding.
        b.save_into(&mut self.backup);
        let saved_loads = self.loads;
        let saved_speeds = self.speeds;
        let mut positions = [0.0; MAX_LOADS];
        for (p, l) in positions.iter_mut().zip(&self.loads) {
            *p = l.position;
        }
        self.speeds.previous = Some((from, positions));
        let mut result = b
            .advance(h)
            .map(|()| b.set_time(to))
            .map_err(|e| e.to_string());
        if result.is_ok() {
            for (i, slot) in self.loads.iter_mut().enumerate().take(b.load_count()) {
                *slot = b.load(i);
            }
            if !(b.is_finite() && self.loads.iter().all(LoadInput::is_finite)) {
                result = Err(format!(
                    "the state or the extrapolated inputs overflow (not finite) at t = {to}"
                ));
            }
        }
        result.map_err(|e| {
            // Keep the state of the last successful communication point (finite, at
            // fmi2LastSuccessfulTime: its outputs and FMU state stay usable).
            b.restore_saved(&self.backup);
            self.loads = saved_loads;
            self.speeds = saved_speeds;
            StepError::Failed(e)
        })
    }

    fn set_input_derivatives(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let targets = resolve_all(vrs, Var::from_vr)?;
        for (var, &d) in targets.into_iter().zip(values) {
            match var {
                Var::LoadPosition(i) => {
                    self.loads[i].position_rate = d;
                    self.speeds.given[i] = true;
                }
                Var::LoadForce(i) => self.loads[i].force_rate = d,
                _ => return Err("internal error: not an input".into()),
            }
        }
        if let Some(b) = self.beam.as_mut() {
            Self::apply_inputs(&self.loads, b);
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

    fn save(&self) -> BridgeState {
        BridgeState {
            version: STATE_VERSION,
            params: self.params.clone(),
            loads_count: self.loads_count,
            loads: self.loads.to_vec(),
            derivative_given: self.speeds.given.to_vec(),
            previous: self.speeds.previous.map(|(time, p)| PreviousPoint {
                time,
                positions: p.to_vec(),
            }),
            beam: self.beam.as_ref().map(LoadedBeam::state),
        }
    }

    fn check_state(
        state: &BridgeState,
        expected: PhysicsExpected,
        time: f64,
    ) -> Result<(), String> {
        let has = state.beam.is_some();
        if !expected.admits(has) {
            return Err(format!(
                "its mode does not fit: it {} a physics state",
                if has { "holds" } else { "lacks" }
            ));
        }
        if state.version != STATE_VERSION {
            return Err(format!(
                "Bridge state version {}, expected {STATE_VERSION}",
                state.version
            ));
        }
        if state.loads.len() != MAX_LOADS
            || state.derivative_given.len() != MAX_LOADS
            || (has && !(1..=MAX_LOADS as i64).contains(&state.loads_count))
        {
            return Err("wrong number of loads".into());
        }
        if !state.loads.iter().all(LoadInput::is_finite) {
            return Err("it holds non-finite or inconsistent physics values".into());
        }
        if let Some(p) = &state.previous {
            // The previous communication point exists only after a step, before `time`.
            if !has || p.positions.len() != MAX_LOADS {
                return Err("its previous communication point does not fit".into());
            }
            if !(p.time.is_finite() && p.time < time && p.positions.iter().all(|x| x.is_finite())) {
                return Err(format!(
                    "previous communication point {} s is not a finite time before {time} s",
                    p.time
                ));
            }
        }
        if let Some(b) = &state.beam {
            // Restoring rebuilds the beam from the parameters, so an invalid one (e.g.
            // beam.modes = 2^31 − 1, whose beam would never be built) is refused here.
            check_params(&state.params, &PARAMS)?;
            if !(b.coordinates_finite() && b.loads.len() as i64 == state.loads_count) {
                return Err("it holds non-finite or inconsistent physics values".into());
            }
            if b.t != time {
                return Err(format!(
                    "communication time {time} but physics time {}",
                    b.t
                ));
            }
        }
        Ok(())
    }

    fn restore(&mut self, state: &BridgeState) -> Result<(), String> {
        let beam = match &state.beam {
            None => None,
            Some(s) => {
                let n = usize::try_from(state.loads_count).map_err(|e| e.to_string())?;
                let mut b = LoadedBeam::new(&state.params.beam, &state.params.solver, n)
                    .map_err(|e| e.to_string())?;
                b.restore(s).map_err(|e| e.to_string())?;
                Some(b)
            }
        };
        let mut loads = [LoadInput::default(); MAX_LOADS];
        for (slot, l) in loads.iter_mut().zip(&state.loads) {
            *slot = *l;
        }
        let mut speeds = Speeds::NONE;
        for (slot, &g) in speeds.given.iter_mut().zip(&state.derivative_given) {
            *slot = g;
        }
        speeds.previous = state.previous.as_ref().map(|p| {
            let mut positions = [0.0; MAX_LOADS];
            for (slot, &x) in positions.iter_mut().zip(&p.positions) {
                *slot = x;
            }
            (p.time, positions)
        });
        self.params = state.params.clone();
        self.loads_count = state.loads_count;
        self.loads = loads;
        self.speeds = speeds;
        if let Some(b) = &beam {
            self.backup = b.state();
        }
        self.beam = beam;
        Ok(())
    }
}

const DOCUMENTATION: &str =
    "<p>Per mode n: m_b (q&#776;n + 2&zeta;&omega;n q&#775;n + &omega;n&sup2; qn) = \
&Sigma;i Fi &phi;n(xi), &phi;n = sin(n&pi;x/L), m_b = &rho;AL/2. Load i acts only while \
0 &le; xi &le; L; off the beam it exerts no force on the beam and reads deflection 0. \
Loads above <code>loads.count</code> are ignored (their outputs are 0).</p>\n\
<p><b>Sign conventions.</b> Deflections w and forces are positive downward; positions x run \
from the left support (x = 0) to the right one (x = L).</p>\n\
<p><b><code>load[i].velocity</code> is the total derivative</b> d/dt w(xi(t), t) = \
&part;w/&part;t + &xdot;i &part;w/&part;x, the rate a wheel moving with the load sees. The \
partial derivative &part;w/&part;t at xi is <code>load[i].velocityPartial</code>. Connect \
<code>load[i].deflection</code> and <code>load[i].velocity</code> to a vehicle's rail \
inputs.</p>\n\
<p><b>The loads' speed &xdot;i</b> moves load i within a step and enters \
<code>load[i].velocity</code>. Once the master has called fmi2SetRealInputDerivatives for \
<code>load[i].position</code>, &xdot;i is the derivative it gives (0 after the position is set, \
until the next derivative). Until then it is inferred from the positions at the last two \
communication points: the master sets x<sub>k</sub> at t<sub>k</sub> before fmi2DoStep(t<sub>k</sub> \
&rarr; t<sub>k</sub> + H), and &xdot;i = (x<sub>k</sub> &minus; x<sub>k&minus;1</sub>) / \
(t<sub>k</sub> &minus; t<sub>k&minus;1</sub>), with x<sub>k&minus;1</sub> the position at the start \
of the step from t<sub>k&minus;1</sub>. It is exact at constant speed, and 0 before the second \
communication point (the beam is then still at rest), so a master that passes no input \
derivatives (FMPy's SSP runner, libcosim, most tools) still gets the total derivative. The \
inferred speeds are part of the FMU state.</p>\n\
<p><b>Output derivatives</b> (<code>maxOutputDerivativeOrder=\"1\"</code>): d/dt \
load[i].deflection = load[i].velocity; d/dt load[i].velocity = &part;&sup2;w/&part;t&sup2; + \
2&xdot; &part;&sup2;w/&part;x&part;t + &xdot;&sup2; &part;&sup2;w/&part;x&sup2; and d/dt \
load[i].velocityPartial = &part;&sup2;w/&part;t&sup2; + &xdot; &part;&sup2;w/&part;x&part;t from \
the modal sums; d/dt w_mid and d/dt M_mid from the modal rates. d/dt a_mid is not available \
(fmi2Error).</p>\n\
<p><b>Internal step.</b> The automatic step resolves the modes up to 30 Hz (at least 3); \
the loads' speed is not known in advance, so for fast loads set <code>solver.step</code> \
&le; L/(2Nv). a_mid converges more slowly than the deflection (see VehicleBridge).</p>\n";
