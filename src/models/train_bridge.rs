//! `TrainBridge.fmu`: the modal beam under a whole train ([`TrainSimulation`]): built-in
//! trains (HSLM-A1 … A10, the shipped train files) or a train file named by `train.name`.
//!
//! Value references (formulas, no table lookup): a parameter keeps its `VehicleBridge` value
//! reference (its index in [`ParamId::ALL`]); `train.speed` is `vehicle.speed`'s (the speed
//! the physics reads); `train.name` 100; `train.axles`, `train.vehicles` 101, 102; `w_mid`,
//! `w_mid_rate`, `a_mid`, `M_mid`, `V_mid` 1000…1004; `axle[i].force` 2000 + (i−1),
//! `axle[i].position` 3000 + (i−1) (i = 1…[`MAX_AXLES`]); `vehicle[j].acceleration`
//! 4000 + (j−1) (j = 1…[`MAX_VEHICLES`]).
//!
//! The EN 1991-2 check's variables (what `vbi check` evaluates, [`crate::analysis::check`]):
//! the calculated parameters `band.frequency`, `band.modes`, `quasiStatic.w_mid`,
//! `train.length`, `solver.internalStep` 103…107, `train.label` 108 (String) and
//! `check.samplingStep` 109;
//! `section[k].x` 5000 + (k−1) and the outputs `section[k].w`, `section[k].a_band`,
//! `section[k].M`, `section[k].V` 5100, 5200, 5300, 5400 + (k−1), at the
//! [`SECTIONS`] = [`check::DEFAULT_POINTS`] sections x_k = (k−1)·L/(SECTIONS − 1),
//! k = 1…SECTIONS. The section outputs are [`Sections::evaluate`] on
//! [`TrainSimulation::modal_outputs_into`], computed when one of them is first read at a new
//! time (into buffers sized at initialization, so reading them allocates nothing).
//!
//! Model Exchange ([`super::me`]): the continuous states `state.q[n]`, `state.q_rate[n]`
//! (n = 1…[`ME_MAX_MODES`]), `state.y[k]`, `state.y_rate[k]` (k = 1…[`DOF_SLOTS`], the
//! vehicle DOFs in train order) at [`STATE_BASE`] + index in the state vector, and their
//! derivatives `der(…)` at [`DERIVATIVE_BASE`] + index.
//!
//! Time is absolute, as in `VehicleBridge`: the leading axle enters the beam at t = 0; a
//! `startTime` > 0 integrates from 0 to `startTime` during initialization.
//!
//! `train.name` is looked up as a built-in name ([`Train::builtin`], case ignored), then as a
//! file in the FMU's `resources/` directory (where fmu-build packs `presets/trains/*.toml`),
//! then as a path; files are read through [`crate::util::open_user_file`] (a regular file of
//! at most 16 MiB). The train is resolved at `fmi2ExitInitializationMode` (and, before it, for
//! the outputs and `train.axles`/`train.vehicles` read in initialization mode) and kept in the
//! FMU state, so a restored state does not read any file.

use super::common::{
    check_params, default_experiment as common_experiment, output_variable, param_of_vr,
    param_variable, param_vr, real_param, resolve, resolve_all, round_significant, set_param,
    start_params, DEFAULT_STEP_SIZE,
};
use super::me::{self, Layout, MeRun, MeVar, Role, Slot, ME_MAX_MODES};
use crate::analysis::check::{self, SectionValues, Sections};
use crate::analysis::en1991::acceleration_band;
use crate::analysis::train_sweep::quasi_static_max_w_mid;
use crate::fmi2::model::{
    Budget, Causality, DefaultExperiment, Model, PhysicsExpected, StepError, Value, VarType,
    Variability, Variable,
};
use crate::physics::train::{
    default_end_time, ModalOutputs, Train, TrainOutputs, TrainSimulation, TrainState, VehicleModel,
    VehicleSpec,
};
use crate::physics::train_file::builtin_names;
use crate::physics::{ParamId, ParamValue, Params};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Most axles a train may have (`axle[i].*` slots).
pub const MAX_AXLES: usize = 64;
/// Most vehicles a train may have (`vehicle[j].acceleration` slots).
pub const MAX_VEHICLES: usize = 32;
/// Vehicle-DOF slots of the Model Exchange state vector: every vehicle a bogie car (6 DOFs).
pub const DOF_SLOTS: usize = 6 * MAX_VEHICLES;
/// The Model Exchange state vector.
pub const LAYOUT: Layout = Layout { dofs: DOF_SLOTS };
/// `numberOfContinuousStates`.
pub const STATES: usize = LAYOUT.states();
/// Value reference of the first continuous state and of the first state derivative.
pub const STATE_BASE: u32 = 6000;
pub const DERIVATIVE_BASE: u32 = 7000;
const _: () = assert!(STATES <= 1000);
/// Sections of the EN check (`section[k].*` slots): `vbi check`'s default.
pub const SECTIONS: usize = check::DEFAULT_POINTS;
// The section variables' value references are blocks of 100.
const _: () = assert!(SECTIONS >= 2 && SECTIONS <= 100);
/// Start value of `train.name`.
pub const START_TRAIN: &str = "HSLM-A1";
/// Start value of `train.speed` [m/s].
pub const START_SPEED: f64 = 83.33;

/// The beam, gravity, contact and solver parameters taken from [`ParamId::ALL`].
pub const PARAMS: [ParamId; 11] = [
    ParamId::BeamLength,
    ParamId::BeamArea,
    ParamId::BeamDensity,
    ParamId::BeamEi,
    ParamId::BeamModes,
    ParamId::BeamDampingRatio,
    ParamId::Gravity,
    ParamId::ContactTotalDerivative,
    ParamId::SolverStep,
    ParamId::SolverRhoInfinity,
    ParamId::SolverTolerance,
];

const TRAIN_NAME_VR: u32 = 100;
const TRAIN_AXLES_VR: u32 = 101;
const TRAIN_VEHICLES_VR: u32 = 102;
const OUTPUT_BASE: u32 = 1000;
const FORCE_BASE: u32 = 2000;
const POSITION_BASE: u32 = 3000;
const ACCELERATION_BASE: u32 = 4000;
const BAND_FREQUENCY_VR: u32 = 103;
const BAND_MODES_VR: u32 = 104;
const QUASI_STATIC_VR: u32 = 105;
const TRAIN_LENGTH_VR: u32 = 106;
const INTERNAL_STEP_VR: u32 = 107;
const TRAIN_LABEL_VR: u32 = 108;
const SAMPLING_STEP_VR: u32 = 109;
const SECTION_X_BASE: u32 = 5000;
const SECTION_W_BASE: u32 = 5100;
const SECTION_A_BASE: u32 = 5200;
const SECTION_M_BASE: u32 = 5300;
const SECTION_V_BASE: u32 = 5400;

/// One variable of `TrainBridge`. Axle, vehicle and section indices are 0-based here, 1-based
/// in the names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Var {
    Param(ParamId),
    TrainName,
    TrainSpeed,
    TrainAxles,
    TrainVehicles,
    WMid,
    WMidRate,
    AMid,
    MMid,
    VMid,
    AxleForce(usize),
    AxlePosition(usize),
    VehicleAcceleration(usize),
    BandFrequency,
    BandModes,
    QuasiStaticWMid,
    TrainLength,
    InternalStep,
    TrainLabel,
    SamplingStep,
    SectionX(usize),
    SectionW(usize),
    SectionABand(usize),
    SectionM(usize),
    SectionV(usize),
    /// Continuous state i (0-based index in the state vector).
    State(usize),
    /// The derivative of continuous state i.
    Derivative(usize),
}

impl Var {
    /// Every variable in `ModelVariables` order.
    pub fn all() -> Vec<Var> {
        let mut v: Vec<Var> = PARAMS.iter().map(|&p| Var::Param(p)).collect();
        v.extend([
            Var::TrainName,
            Var::TrainSpeed,
            Var::TrainAxles,
            Var::TrainVehicles,
            Var::WMid,
            Var::WMidRate,
            Var::AMid,
            Var::MMid,
            Var::VMid,
        ]);
        v.extend((0..MAX_AXLES).map(Var::AxleForce));
        v.extend((0..MAX_AXLES).map(Var::AxlePosition));
        v.extend((0..MAX_VEHICLES).map(Var::VehicleAcceleration));
        v.extend([
            Var::BandFrequency,
            Var::BandModes,
            Var::QuasiStaticWMid,
            Var::TrainLength,
            Var::InternalStep,
            Var::TrainLabel,
            Var::SamplingStep,
        ]);
        for section in [
            Var::SectionX,
            Var::SectionW,
            Var::SectionABand,
            Var::SectionM,
            Var::SectionV,
        ] {
            v.extend((0..SECTIONS).map(section));
        }
        v.extend((0..STATES).map(Var::State));
        v.extend((0..STATES).map(Var::Derivative));
        v
    }

    /// The value reference.
    pub fn vr(self) -> u32 {
        let i = |n: usize| n as u32;
        match self {
            Var::Param(p) => param_vr(p),
            Var::TrainName => TRAIN_NAME_VR,
            Var::TrainSpeed => param_vr(ParamId::VehicleSpeed),
            Var::TrainAxles => TRAIN_AXLES_VR,
            Var::TrainVehicles => TRAIN_VEHICLES_VR,
            Var::WMid => OUTPUT_BASE,
            Var::WMidRate => OUTPUT_BASE + 1,
            Var::AMid => OUTPUT_BASE + 2,
            Var::MMid => OUTPUT_BASE + 3,
            Var::VMid => OUTPUT_BASE + 4,
            Var::AxleForce(n) => FORCE_BASE + i(n),
            Var::AxlePosition(n) => POSITION_BASE + i(n),
            Var::VehicleAcceleration(n) => ACCELERATION_BASE + i(n),
            Var::BandFrequency => BAND_FREQUENCY_VR,
            Var::BandModes => BAND_MODES_VR,
            Var::QuasiStaticWMid => QUASI_STATIC_VR,
            Var::TrainLength => TRAIN_LENGTH_VR,
            Var::InternalStep => INTERNAL_STEP_VR,
            Var::SamplingStep => SAMPLING_STEP_VR,
            Var::TrainLabel => TRAIN_LABEL_VR,
            Var::SectionX(k) => SECTION_X_BASE + i(k),
            Var::SectionW(k) => SECTION_W_BASE + i(k),
            Var::SectionABand(k) => SECTION_A_BASE + i(k),
            Var::SectionM(k) => SECTION_M_BASE + i(k),
            Var::SectionV(k) => SECTION_V_BASE + i(k),
            Var::State(k) => STATE_BASE + i(k),
            Var::Derivative(k) => DERIVATIVE_BASE + i(k),
        }
    }

    /// The variable with value reference `vr`, if any.
    pub fn from_vr(vr: u32) -> Option<Var> {
        let index = |base: u32, n: usize| {
            (base..base + n as u32)
                .contains(&vr)
                .then(|| (vr - base) as usize)
        };
        if vr == param_vr(ParamId::VehicleSpeed) {
            return Some(Var::TrainSpeed);
        }
        Some(match vr {
            0..=99 => Var::Param(param_of_vr(vr, &PARAMS)?),
            TRAIN_NAME_VR => Var::TrainName,
            TRAIN_AXLES_VR => Var::TrainAxles,
            TRAIN_VEHICLES_VR => Var::TrainVehicles,
            BAND_FREQUENCY_VR => Var::BandFrequency,
            BAND_MODES_VR => Var::BandModes,
            QUASI_STATIC_VR => Var::QuasiStaticWMid,
            TRAIN_LENGTH_VR => Var::TrainLength,
            INTERNAL_STEP_VR => Var::InternalStep,
            SAMPLING_STEP_VR => Var::SamplingStep,
            TRAIN_LABEL_VR => Var::TrainLabel,
            1000 => Var::WMid,
            1001 => Var::WMidRate,
            1002 => Var::AMid,
            1003 => Var::MMid,
            1004 => Var::VMid,
            _ => {
                if let Some(n) = index(FORCE_BASE, MAX_AXLES) {
                    Var::AxleForce(n)
                } else if let Some(n) = index(POSITION_BASE, MAX_AXLES) {
                    Var::AxlePosition(n)
                } else if let Some(n) = index(ACCELERATION_BASE, MAX_VEHICLES) {
                    Var::VehicleAcceleration(n)
                } else if let Some(k) = index(SECTION_X_BASE, SECTIONS) {
                    Var::SectionX(k)
                } else if let Some(k) = index(SECTION_W_BASE, SECTIONS) {
                    Var::SectionW(k)
                } else if let Some(k) = index(SECTION_A_BASE, SECTIONS) {
                    Var::SectionABand(k)
                } else if let Some(k) = index(SECTION_M_BASE, SECTIONS) {
                    Var::SectionM(k)
                } else if let Some(k) = index(STATE_BASE, STATES) {
                    Var::State(k)
                } else if let Some(k) = index(DERIVATIVE_BASE, STATES) {
                    Var::Derivative(k)
                } else {
                    Var::SectionV(index(SECTION_V_BASE, SECTIONS)?)
                }
            }
        })
    }

    /// The variable's name.
    pub fn name(self) -> String {
        match self {
            Var::Param(p) => p.name().to_string(),
            Var::TrainName => "train.name".into(),
            Var::TrainSpeed => "train.speed".into(),
            Var::TrainAxles => "train.axles".into(),
            Var::TrainVehicles => "train.vehicles".into(),
            Var::WMid => "w_mid".into(),
            Var::WMidRate => "w_mid_rate".into(),
            Var::AMid => "a_mid".into(),
            Var::MMid => "M_mid".into(),
            Var::VMid => "V_mid".into(),
            Var::AxleForce(n) => format!("axle[{}].force", n + 1),
            Var::AxlePosition(n) => format!("axle[{}].position", n + 1),
            Var::VehicleAcceleration(n) => format!("vehicle[{}].acceleration", n + 1),
            Var::BandFrequency => "band.frequency".into(),
            Var::BandModes => "band.modes".into(),
            Var::QuasiStaticWMid => "quasiStatic.w_mid".into(),
            Var::TrainLength => "train.length".into(),
            Var::InternalStep => "solver.internalStep".into(),
            Var::SamplingStep => "check.samplingStep".into(),
            Var::TrainLabel => "train.label".into(),
            Var::SectionX(k) => format!("section[{}].x", k + 1),
            Var::SectionW(k) => format!("section[{}].w", k + 1),
            Var::SectionABand(k) => format!("section[{}].a_band", k + 1),
            Var::SectionM(k) => format!("section[{}].M", k + 1),
            Var::SectionV(k) => format!("section[{}].V", k + 1),
            Var::State(k) => state_name(k),
            Var::Derivative(k) => format!("der({})", state_name(k)),
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Var::Param(p) => p.unit(),
            Var::TrainName
            | Var::TrainAxles
            | Var::TrainVehicles
            | Var::BandModes
            | Var::TrainLabel => "",
            Var::TrainSpeed | Var::WMidRate => "m/s",
            Var::WMid
            | Var::AxlePosition(_)
            | Var::QuasiStaticWMid
            | Var::TrainLength
            | Var::SectionX(_)
            | Var::SectionW(_) => "m",
            Var::AMid | Var::VehicleAcceleration(_) | Var::SectionABand(_) => "m/s2",
            Var::MMid | Var::SectionM(_) => "N.m",
            Var::VMid | Var::AxleForce(_) | Var::SectionV(_) => "N",
            Var::BandFrequency => "Hz",
            Var::InternalStep | Var::SamplingStep => "s",
            Var::State(k) => match LAYOUT.slot(k) {
                Slot::Q(_) => "m",
                Slot::QRate(_) => "m/s",
                Slot::Y(_) | Slot::YRate(_) => "",
            },
            Var::Derivative(k) => match LAYOUT.slot(k) {
                Slot::Q(_) => "m/s",
                Slot::QRate(_) => "m/s2",
                Slot::Y(_) | Slot::YRate(_) => "",
            },
        }
    }

    fn description(self) -> String {
        let i = |n: usize| n + 1;
        match self {
            Var::Param(p) => p.description().to_string(),
            Var::TrainName => format!("The train: a built-in name ({}), a train file in the FMU's resources directory, or the path of a train file (TOML or CSV position,load)", builtin_list()),
            Var::TrainSpeed => "Constant speed v of the train".into(),
            Var::TrainAxles => format!("Number of axles of the train (at most {MAX_AXLES}); axle slots above it read 0"),
            Var::TrainVehicles => format!("Number of vehicles of the train (at most {MAX_VEHICLES}); vehicle slots above it read 0"),
            Var::WMid => "Beam deflection at mid-span w(L/2, t)".into(),
            Var::WMidRate => "Beam velocity at mid-span dw/dt(L/2, t)".into(),
            Var::AMid => "Beam acceleration at mid-span d2w/dt2(L/2, t)".into(),
            Var::MMid => "Bending moment at mid-span M(L/2, t) = -EI d2w/dx2".into(),
            Var::VMid => "Shear force at mid-span V(L/2, t) = -EI d3w/dx3".into(),
            Var::AxleForce(n) => format!("Contact force of axle {} (1 = the leading axle; train order), compressive positive; 0 above train.axles", i(n)),
            Var::AxlePosition(n) => format!("Position of axle {} along the beam, v*t - its distance behind the leading axle; 0 above train.axles", i(n)),
            Var::VehicleAcceleration(n) => format!("Vertical acceleration of vehicle {} (file order) at its body's centre of gravity, positive downward; 0 for force vehicles and above train.vehicles", i(n)),
            Var::BandFrequency => "Upper end of the deck-acceleration band of EN 1990 A2.4.4.2.1, max(30 Hz, 1.5*f1, f3), f1 and f3 the beam's first and third natural frequencies".into(),
            Var::BandModes => "Number of the computed modes (beam.modes) with a natural frequency up to band.frequency: the modes that make section[k].a_band".into(),
            Var::QuasiStaticWMid => "Quasi-static maximum of w_mid: the largest mid-span deflection under the train's static axle loads at any position (the denominator of the dynamic amplification max w_mid / quasiStatic.w_mid of vbi check)".into(),
            Var::TrainLength => "Distance of the train's last axle behind its leading one; the last axle leaves the beam at t = (beam.length + train.length)/train.speed".into(),
            Var::InternalStep => "Internal integration step h: solver.step if > 0, else the automatic step for this beam, train and speed (with solver.tolerance > 0 the first step of the error control, which then varies)".into(),
            Var::SamplingStep => "Step vbi check samples a crossing at, t = i*h: solver.internalStep for trains with suspensions, for moving-force trains (known in closed form) solver.step if > 0, else 72 samples per period of the fastest motion that matters".into(),
            Var::TrainLabel => "The train's own name (a built-in name, or the name in its train file), by which vbi check names its rows".into(),
            Var::SectionX(k) => format!("Position x of section {} along the beam; the {SECTIONS} sections divide the span into {} equal parts, supports included (section 1 at x = 0, section {SECTIONS} at x = beam.length)", i(k), SECTIONS - 1),
            Var::SectionW(k) => format!("Beam deflection w(x, t) at section {} (x = section[{}].x), positive downward, all modes", i(k), i(k)),
            Var::SectionABand(k) => format!("Deck acceleration at section {} (x = section[{}].x) in the EN 1990 band: the sum over the band.modes modes up to band.frequency only (modal truncation), positive downward", i(k), i(k)),
            Var::SectionM(k) => format!("Bending moment M = -EI d2w/dx2 at section {} (x = section[{}].x), sagging positive, with the static correction (mode-acceleration method: the exact static moment of the contact forces plus the modal dynamic part)", i(k), i(k)),
            Var::SectionV(k) => format!("Shear force V = -EI d3w/dx3 at section {} (x = section[{}].x; just right of a load there), with the static correction (as section[{}].M)", i(k), i(k), i(k)),
            Var::State(k) => {
                let unused = |what: &str| format!("; 0 above {what} (room for {ME_MAX_MODES} modes and {DOF_SLOTS} vehicle DOFs)");
                match LAYOUT.slot(k) {
                    Slot::Q(n) => format!("Model Exchange state: modal coordinate q_{} of the mode sin({}*pi*x/L){}", n + 1, n + 1, unused("beam.modes")),
                    Slot::QRate(n) => format!("Model Exchange state: modal rate dq_{}/dt{}", n + 1, unused("beam.modes")),
                    Slot::Y(j) => format!("Model Exchange state: vehicle DOF {} of the train, vehicles in file order (two-dof: u [m], theta [rad]; bogie: z_c, theta_c, z_b1, theta_b1, z_b2, theta_b2; force vehicles have none){}", j + 1, unused("the train's DOFs")),
                    Slot::YRate(j) => format!("Model Exchange state: rate of vehicle DOF {} [m/s or rad/s]{}", j + 1, unused("the train's DOFs")),
                }
            }
            Var::Derivative(k) => format!("Model Exchange: time derivative of {}", state_name(k)),
        }
    }

    /// The states an output or a state derivative depends on in Model Exchange and the time
    /// if it depends on the time itself ([`me::dependency_list`]).
    fn dependencies(self) -> Vec<u32> {
        let l = LAYOUT;
        let (indices, time): (Vec<usize>, bool) = match self {
            Var::WMid | Var::MMid | Var::VMid | Var::SectionW(_) => (l.all(Slot::Q), false),
            Var::WMidRate => (l.all(Slot::QRate), false),
            Var::AxlePosition(_) => (Vec::new(), true),
            Var::AMid
            | Var::AxleForce(_)
            | Var::VehicleAcceleration(_)
            | Var::SectionABand(_)
            | Var::SectionM(_)
            | Var::SectionV(_) => ((0..STATES).collect(), true),
            Var::Derivative(k) => return l.derivative_dependencies(k, 6, |i| Var::State(i).vr()),
            _ => (Vec::new(), false),
        };
        me::dependency_list(indices, time, |i| Var::State(i).vr())
    }
}

impl MeVar for Var {
    fn from_vr(vr: u32) -> Option<Var> {
        Var::from_vr(vr)
    }
    fn name(self) -> String {
        Var::name(self)
    }
    fn role(self) -> Role {
        match self {
            Var::State(i) => Role::State(i),
            Var::Derivative(i) => Role::Derivative(i),
            Var::WMid
            | Var::WMidRate
            | Var::AMid
            | Var::MMid
            | Var::VMid
            | Var::AxleForce(_)
            | Var::AxlePosition(_)
            | Var::VehicleAcceleration(_)
            | Var::SectionW(_)
            | Var::SectionABand(_)
            | Var::SectionM(_)
            | Var::SectionV(_) => Role::Output,
            Var::Param(_)
            | Var::TrainName
            | Var::TrainSpeed
            | Var::TrainAxles
            | Var::TrainVehicles
            | Var::BandFrequency
            | Var::BandModes
            | Var::QuasiStaticWMid
            | Var::TrainLength
            | Var::InternalStep
            | Var::TrainLabel
            | Var::SamplingStep
            | Var::SectionX(_) => Role::Other,
        }
    }
}

/// The name of continuous state i.
fn state_name(i: usize) -> String {
    match LAYOUT.slot(i) {
        Slot::Q(n) => format!("state.q[{}]", n + 1),
        Slot::QRate(n) => format!("state.q_rate[{}]", n + 1),
        Slot::Y(k) => format!("state.y[{}]", k + 1),
        Slot::YRate(k) => format!("state.y_rate[{}]", k + 1),
    }
}

/// The table row of a calculated parameter (fixed: it follows from the parameters).
fn calculated(var: Var, kind: VarType) -> Variable {
    Variable {
        name: var.name(),
        vr: var.vr(),
        kind,
        causality: Causality::CalculatedParameter,
        variability: Variability::Fixed,
        initial: None,
        start: None,
        unit: var.unit(),
        min: None,
        max: None,
        description: var.description(),
        dependencies: Vec::new(),
        derivative: None,
    }
}

/// The built-in names, for descriptions and messages.
fn builtin_list() -> String {
    let names = builtin_names();
    match (names.first(), names.get(names.len().saturating_sub(2))) {
        (Some(first), Some(last_hslm)) if names.len() > 2 => format!(
            "{first} ... {last_hslm}, {}",
            names.last().map(String::as_str).unwrap_or("")
        ),
        _ => names.join(", "),
    }
}

/// The start values: the train-bridge beam at [`START_SPEED`].
fn start_values() -> Result<Params, String> {
    let mut p = start_params()?;
    p.vehicle.speed = START_SPEED;
    Ok(p)
}

/// Looks `name` up: a built-in train, then a file in `resources`, then a path.
pub fn lookup_train(name: &str, resources: Result<&Path, &str>) -> Result<Train, String> {
    if name.trim().is_empty() {
        return Err(format!(
            "train.name is empty: give a built-in train ({}) or a train file",
            builtin_list()
        ));
    }
    if let Some(t) = Train::builtin(name) {
        return Ok(t);
    }
    let relative = Path::new(name).is_relative();
    let mut searched = String::new();
    match resources {
        Ok(dir) if relative => {
            let candidate = dir.join(name);
            if std::fs::symlink_metadata(&candidate).is_ok() {
                return Train::from_file(&candidate)
                    .map_err(|e| format!("train.name = \"{name}\" (in the resources): {e}"));
            }
            searched = format!(", not a file in the resources directory {}", dir.display());
        }
        Ok(_) => {}
        Err(why) if relative => searched = format!(", the resources were not searched ({why})"),
        Err(_) => {}
    }
    if std::fs::symlink_metadata(name).is_err() {
        return Err(format!(
            "train.name = \"{name}\" is not a built-in train ({}){searched}, and no file {name} exists",
            builtin_list()
        ));
    }
    Train::from_file(Path::new(name)).map_err(|e| format!("train.name = \"{name}\": {e}"))
}

/// Refuses a train with more axles or vehicles than the FMU has slots.
fn check_counts(train: &Train) -> Result<(), String> {
    let (axles, vehicles) = (train.axle_count(), train.vehicles.len());
    if axles > MAX_AXLES || vehicles > MAX_VEHICLES {
        return Err(format!(
            "train {} has {axles} axles and {vehicles} vehicles; TrainBridge takes at most {MAX_AXLES} axles and {MAX_VEHICLES} vehicles",
            train.name
        ));
    }
    Ok(())
}

/// `vehicle.speed` is `train.speed` in this FMU.
fn speed_name(message: String) -> String {
    message.replace("vehicle.speed", "train.speed")
}

/// Refuses to integrate `sim` from its time to `target` if that needs more than `budget`.
/// Work per step as for `vbi simulate --train`: the modes plus (modes + 1) per axle.
fn check_work(
    sim: &TrainSimulation,
    target: f64,
    what: &str,
    budget: &Budget,
) -> Result<(), String> {
    let h = sim.step_size();
    let axles = sim.axle_count() as f64;
    // Steps are split where an axle enters or leaves the beam.
    let steps = ((target - sim.time()) / h).ceil().max(0.0) + 4.0 + 2.0 * axles;
    let n = sim.params().beam.modes as f64;
    let per_step = n + 2.0 + (n + 1.0) * axles;
    budget.check(what, sim.time(), target, steps, h, per_step)
}

/// A simulation of `train` under `params`, advanced to `start_time`.
fn initial_simulation(
    params: &Params,
    train: Train,
    start_time: f64,
    budget: &Budget,
) -> Result<TrainSimulation, String> {
    check_counts(&train)?;
    let mut sim =
        TrainSimulation::new(params.clone(), train).map_err(|e| speed_name(e.to_string()))?;
    if start_time > 0.0 {
        check_work(&sim, start_time, "integrating to startTime", budget)?;
        sim.advance_to(start_time)
            .map_err(|e| format!("integrating from 0 to startTime = {start_time}: {e}"))?;
    }
    Ok(sim)
}

/// What the EN check's variables take besides the simulation: the sections and the band of
/// one beam (the sections' axle order from its train).
struct CheckSetup {
    sections: Sections,
    /// f_band [Hz].
    band: f64,
}

impl CheckSetup {
    /// `vbi check`'s sections for `train` on the beam of `params` (valid): band
    /// `acceleration_band(f1, f3)`, [`SECTIONS`] sections, the static correction.
    fn new(params: &Params, train: &Train) -> Result<CheckSetup, String> {
        let f = check::frequencies_hz(params, 3);
        let band = acceleration_band(f[0], f[2]);
        let sections = Sections::new(params, train, SECTIONS, band, true)?;
        Ok(CheckSetup { sections, band })
    }

    /// The sections' positions and the band, which do not depend on the train (only the
    /// order of its axles does, which they do not use).
    fn of_beam(params: &Params) -> Result<CheckSetup, String> {
        let none = Train {
            name: String::new(),
            vehicles: Vec::new(),
        };
        CheckSetup::new(params, &none)
    }
}

/// The outputs of a simulation computed before initialization ends, and what they are for.
struct InitOutputs {
    params: Params,
    name: String,
    start_time: f64,
    train: Train,
    outputs: TrainOutputs,
    /// The section outputs at that time.
    sections: SectionValues,
}

/// The FMU's parameters and, once initialized, the train's simulation.
pub struct TrainBridge {
    params: Params,
    train_name: String,
    start_time: f64,
    resources: Result<PathBuf, String>,
    sim: Option<TrainSimulation>,
    /// The outputs at the current time (vectors allocated at initialization, reused).
    out: TrainOutputs,
    init: Option<InitOutputs>,
    /// The EN check's sections, with `sim`.
    check: Option<CheckSetup>,
    /// The modal state and the section outputs (buffers sized at initialization, reused),
    /// and the time the section outputs are for (`None`: to be computed).
    modal: ModalOutputs,
    sections: SectionValues,
    sections_at: Option<f64>,
    /// `quasiStatic.w_mid` of `sim`, once read.
    quasi_static: Option<f64>,
    /// Model Exchange: the run, after initialization, and the section outputs' linear part
    /// for `fmi2GetDirectionalDerivative` (reused).
    me: Option<MeRun>,
    linear_sections: SectionValues,
    /// The continuous states of the Co-Simulation stepper (or, before initialization ends,
    /// of an initial one), for reading the state variables outside a Model Exchange run.
    view: Option<MeRun>,
}

/// One vehicle of a train in an FMU state (the physics' [`VehicleModel`] is internally
/// tagged, which the state's encoding cannot decode).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SavedVehicle {
    Force {
        offset: f64,
        axles: Vec<f64>,
        loads: Vec<f64>,
    },
    TwoDof {
        offset: f64,
        /// mass, inertia, stiffness, damping, wheelbase.
        values: [f64; 5],
    },
    Bogie {
        offset: f64,
        /// body_mass, body_inertia, bogie_mass, bogie_inertia, wheelset_mass,
        /// secondary_stiffness, secondary_damping, primary_stiffness, primary_damping,
        /// bogie_distance, axle_distance.
        values: [f64; 11],
    },
}

/// A train in an FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedTrain {
    pub name: String,
    pub vehicles: Vec<SavedVehicle>,
}

impl SavedTrain {
    pub fn of(train: &Train) -> SavedTrain {
        let vehicles = train
            .vehicles
            .iter()
            .map(|v| {
                let offset = v.offset;
                match &v.model {
                    VehicleModel::Force { axles, loads } => SavedVehicle::Force {
                        offset,
                        axles: axles.clone(),
                        loads: loads.clone(),
                    },
                    &VehicleModel::TwoDof {
                        mass,
                        inertia,
                        stiffness,
                        damping,
                        wheelbase,
                    } => SavedVehicle::TwoDof {
                        offset,
                        values: [mass, inertia, stiffness, damping, wheelbase],
                    },
                    &VehicleModel::Bogie {
                        body_mass,
                        body_inertia,
                        bogie_mass,
                        bogie_inertia,
                        wheelset_mass,
                        secondary_stiffness,
                        secondary_damping,
                        primary_stiffness,
                        primary_damping,
                        bogie_distance,
                        axle_distance,
                    } => SavedVehicle::Bogie {
                        offset,
                        values: [
                            body_mass,
                            body_inertia,
                            bogie_mass,
                            bogie_inertia,
                            wheelset_mass,
                            secondary_stiffness,
                            secondary_damping,
                            primary_stiffness,
                            primary_damping,
                            bogie_distance,
                            axle_distance,
                        ],
                    },
                }
            })
            .collect();
        SavedTrain {
            name: train.name.clone(),
            vehicles,
        }
    }

    /// The train, validated and within the FMU's slots.
    pub fn train(&self) -> Result<Train, String> {
        // Counts first: a decoded state may hold any number of vehicles and axles.
        let axles: usize = self
            .vehicles
            .iter()
            .map(|v| match v {
                SavedVehicle::Force { axles, .. } => axles.len(),
                SavedVehicle::TwoDof { .. } => 2,
                SavedVehicle::Bogie { .. } => 4,
            })
            .sum();
        if axles > MAX_AXLES || self.vehicles.len() > MAX_VEHICLES {
            return Err(format!(
                "train {} has {axles} axles and {} vehicles; TrainBridge takes at most {MAX_AXLES} axles and {MAX_VEHICLES} vehicles",
                self.name,
                self.vehicles.len()
            ));
        }
        let vehicles = self
            .vehicles
            .iter()
            .map(|v| match v {
                SavedVehicle::Force {
                    offset,
                    axles,
                    loads,
                } => VehicleSpec {
                    offset: *offset,
                    model: VehicleModel::Force {
                        axles: axles.clone(),
                        loads: loads.clone(),
                    },
                },
                SavedVehicle::TwoDof { offset, values: x } => VehicleSpec {
                    offset: *offset,
                    model: VehicleModel::TwoDof {
                        mass: x[0],
                        inertia: x[1],
                        stiffness: x[2],
                        damping: x[3],
                        wheelbase: x[4],
                    },
                },
                SavedVehicle::Bogie { offset, values: x } => VehicleSpec {
                    offset: *offset,
                    model: VehicleModel::Bogie {
                        body_mass: x[0],
                        body_inertia: x[1],
                        bogie_mass: x[2],
                        bogie_inertia: x[3],
                        wheelset_mass: x[4],
                        secondary_stiffness: x[5],
                        secondary_damping: x[6],
                        primary_stiffness: x[7],
                        primary_damping: x[8],
                        bogie_distance: x[9],
                        axle_distance: x[10],
                    },
                },
            })
            .collect();
        let train = Train {
            name: self.name.clone(),
            vehicles,
        };
        train.validate().map_err(|e| e.to_string())?;
        Ok(train)
    }
}

/// The model's part of an FMU state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainBridgeState {
    pub params: Params,
    pub train_name: String,
    /// The resolved train and the simulation, once initialized.
    pub train: Option<SavedTrain>,
    pub sim: Option<TrainState>,
}

impl TrainBridge {
    fn var(vr: u32) -> Result<Var, String> {
        resolve(vr, Var::from_vr)
    }

    /// The Model Exchange run, or a view of the stepper's current states.
    fn states_view(&mut self, budget: &Budget) -> Result<&mut MeRun, String> {
        if self.me.is_some() {
            return me::run(&mut self.me);
        }
        if let Some(sim) = &self.sim {
            match &mut self.view {
                Some(view) => view.sync(sim),
                slot => *slot = Some(MeRun::new(sim.params(), sim.train(), LAYOUT, sim)?),
            }
        } else {
            let unavailable = |e: String| format!("the states are not available: {e}");
            check_params(&self.params, &PARAMS).map_err(unavailable)?;
            let train = self.lookup().map_err(unavailable)?;
            let sim = initial_simulation(&self.params, train, self.start_time, budget)
                .map_err(unavailable)?;
            self.view = Some(MeRun::new(sim.params(), sim.train(), LAYOUT, &sim)?);
        }
        self.view
            .as_mut()
            .ok_or_else(|| "internal error: no state view".to_string())
    }

    fn lookup(&self) -> Result<Train, String> {
        lookup_train(
            &self.train_name,
            self.resources.as_deref().map_err(String::as_str),
        )
    }

    /// Fills `self.out` with the outputs now: from the simulation, or before it exists from
    /// an initial simulation for the current parameters and train (cached).
    fn refresh_outputs(&mut self, budget: &Budget) -> Result<(), String> {
        if let Some(run) = self.me.as_mut() {
            self.out.clone_from(run.outputs()?.0);
            return Ok(());
        }
        if let Some(sim) = &self.sim {
            sim.outputs_into(&mut self.out);
            return Ok(());
        }
        self.ensure_init(budget)?;
        if let Some(init) = &self.init {
            self.out.clone_from(&init.outputs);
        }
        Ok(())
    }

    /// Builds (or reuses) the outputs and train of an initial simulation before
    /// initialization ends.
    fn ensure_init(&mut self, budget: &Budget) -> Result<(), String> {
        let fresh = self.init.as_ref().is_some_and(|i| {
            i.params == self.params && i.name == self.train_name && i.start_time == self.start_time
        });
        if fresh {
            return Ok(());
        }
        let unavailable = |e: String| format!("outputs are not available: {e}");
        check_params(&self.params, &PARAMS).map_err(unavailable)?;
        let train = self.lookup().map_err(unavailable)?;
        let sim = initial_simulation(&self.params, train.clone(), self.start_time, budget)
            .map_err(unavailable)?;
        let setup = CheckSetup::new(&self.params, &train).map_err(unavailable)?;
        let mut modal = ModalOutputs::default();
        sim.modal_outputs_into(&mut modal);
        let mut sections = SectionValues::default();
        setup.sections.evaluate(&modal, &mut sections);
        self.init = Some(InitOutputs {
            params: self.params.clone(),
            name: self.train_name.clone(),
            start_time: self.start_time,
            train,
            outputs: sim.outputs(),
            sections,
        });
        Ok(())
    }

    /// Fills `self.sections` with the section outputs now, unless they are for this time
    /// already; before initialization ends, those of an initial simulation (cached).
    fn refresh_sections(&mut self, budget: &Budget) -> Result<(), String> {
        if let Some(run) = self.me.as_mut() {
            let setup = self
                .check
                .as_ref()
                .ok_or("internal error: a simulation without sections")?;
            setup
                .sections
                .evaluate(run.outputs()?.1, &mut self.sections);
            let s = &self.sections;
            if !s
                .w
                .iter()
                .chain(&s.a_band)
                .chain(&s.moment)
                .chain(&s.shear)
                .all(|v| v.is_finite())
            {
                return Err("the states overflow the section outputs (states too large)".into());
            }
            self.sections_at = None;
            return Ok(());
        }
        if let Some(sim) = &self.sim {
            let time = sim.time();
            if self.sections_at != Some(time) {
                let setup = self
                    .check
                    .as_ref()
                    .ok_or("internal error: a simulation without sections")?;
                sim.modal_outputs_into(&mut self.modal);
                setup.sections.evaluate(&self.modal, &mut self.sections);
                self.sections_at = Some(time);
            }
            return Ok(());
        }
        self.ensure_init(budget)?;
        if let Some(init) = &self.init {
            self.sections.clone_from(&init.sections);
        }
        self.sections_at = None;
        Ok(())
    }

    fn section_output(&self, var: Var) -> f64 {
        let s = &self.sections;
        let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(0.0);
        match var {
            Var::SectionW(k) => at(&s.w, k),
            Var::SectionABand(k) => at(&s.a_band, k),
            Var::SectionM(k) => at(&s.moment, k),
            Var::SectionV(k) => at(&s.shear, k),
            _ => 0.0,
        }
    }

    /// The train before initialization ends: that of the cached initial simulation if it is
    /// for the current name, else looked up.
    fn pending_train(&self) -> Result<Train, String> {
        match &self.init {
            Some(i) if i.name == self.train_name => Ok(i.train.clone()),
            _ => self.lookup(),
        }
    }

    /// A Real calculated parameter: from the simulation once initialized (no allocation but
    /// for `quasiStatic.w_mid`'s first read), before that from the parameters and train now.
    fn calculated_real(&mut self, var: Var) -> Result<f64, String> {
        if let Some(sim) = &self.sim {
            let setup = self
                .check
                .as_ref()
                .ok_or("internal error: a simulation without sections")?;
            return Ok(match var {
                Var::BandFrequency => setup.band,
                Var::SectionX(k) => setup.sections.x.get(k).copied().unwrap_or(0.0),
                Var::TrainLength => sim.train().length(),
                Var::InternalStep => sim.step_size(),
                Var::SamplingStep => check::sampling_step(sim.params(), sim.train()),
                Var::QuasiStaticWMid => *self
                    .quasi_static
                    .get_or_insert_with(|| quasi_static_max_w_mid(sim.params(), sim.train())),
                _ => return Err("internal type error".into()),
            });
        }
        let unavailable = |e: String| format!("{} is not available: {e}", var.name());
        check_params(&self.params, &PARAMS).map_err(unavailable)?;
        Ok(match var {
            Var::BandFrequency => CheckSetup::of_beam(&self.params).map_err(unavailable)?.band,
            Var::SectionX(k) => CheckSetup::of_beam(&self.params)
                .map_err(unavailable)?
                .sections
                .x
                .get(k)
                .copied()
                .unwrap_or(0.0),
            Var::TrainLength => self.pending_train().map_err(unavailable)?.length(),
            Var::InternalStep => {
                ParamId::VehicleSpeed
                    .check(self.params.get(ParamId::VehicleSpeed))
                    .map_err(|e| unavailable(speed_name(e.to_string())))?;
                let train = self.pending_train().map_err(unavailable)?;
                if self.params.solver.step > 0.0 {
                    self.params.solver.step
                } else {
                    crate::physics::train::automatic_step(&self.params, &train)
                }
            }
            Var::SamplingStep => {
                ParamId::VehicleSpeed
                    .check(self.params.get(ParamId::VehicleSpeed))
                    .map_err(|e| unavailable(speed_name(e.to_string())))?;
                let train = self.pending_train().map_err(unavailable)?;
                check::sampling_step(&self.params, &train)
            }
            Var::QuasiStaticWMid => {
                let train = self.pending_train().map_err(unavailable)?;
                quasi_static_max_w_mid(&self.params, &train)
            }
            _ => return Err("internal type error".into()),
        })
    }

    /// `band.modes`.
    fn band_modes(&self) -> Result<usize, String> {
        if let Some(setup) = &self.check {
            return Ok(setup.sections.band_modes());
        }
        let unavailable = |e: String| format!("band.modes is not available: {e}");
        check_params(&self.params, &PARAMS).map_err(unavailable)?;
        Ok(CheckSetup::of_beam(&self.params)
            .map_err(unavailable)?
            .sections
            .band_modes())
    }

    /// The train's axle and vehicle counts.
    fn counts(&mut self) -> Result<(usize, usize), String> {
        if let Some(sim) = &self.sim {
            return Ok((sim.axle_count(), sim.train().vehicles.len()));
        }
        let fresh = self
            .init
            .as_ref()
            .is_some_and(|i| i.name == self.train_name);
        let train = if fresh {
            self.init.as_ref().map(|i| i.train.clone())
        } else {
            None
        };
        let train = match train {
            Some(t) => t,
            None => self.lookup()?,
        };
        Ok((train.axle_count(), train.vehicles.len()))
    }

    fn output(&self, var: Var) -> f64 {
        let o = &self.out;
        let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        match var {
            Var::WMid => o.w_mid,
            Var::WMidRate => o.w_mid_rate,
            Var::AMid => o.a_mid,
            Var::MMid => o.m_mid,
            Var::VMid => o.shear_mid,
            Var::AxleForce(i) => at(&o.forces, i),
            Var::AxlePosition(i) => at(&o.positions, i),
            Var::VehicleAcceleration(j) => at(&o.body_acc, j),
            _ => 0.0,
        }
    }
}

impl Model for TrainBridge {
    const IDENTIFIER: &'static str = "TrainBridge";
    const DESCRIPTION: &'static str = "A train (moving forces, two-dof cars, bogie cars; built-in HSLM-A1 to A10 and shipped trains, or a train file) crossing a simply supported Euler-Bernoulli beam at constant speed, coupled in one solver; modal beam, generalized-alpha time stepping";
    const SOURCE: &'static str = "src/models/train_bridge.rs";
    const RESOURCE_DIRS: &'static [&'static str] = &["presets/trains"];
    const START_TIME: &'static str = "Time is absolute: the train's leading axle enters the beam at t = 0. A startTime > 0 integrates from 0 to startTime during initialization.";
    const MODEL_EXCHANGE: bool = true;
    const CONTINUOUS_STATES: usize = STATES;
    type State = TrainBridgeState;

    fn variables() -> Result<Vec<Variable>, String> {
        let start = start_values()?;
        let (lo, hi) = ParamId::VehicleSpeed.range();
        Ok(Var::all()
            .into_iter()
            .map(|var| match var {
                Var::Param(p) => param_variable(p, &start),
                Var::TrainName => Variable {
                    name: var.name(),
                    vr: var.vr(),
                    kind: VarType::String,
                    causality: Causality::Parameter,
                    variability: Variability::Fixed,
                    initial: Some("exact"),
                    start: Some(Value::String(START_TRAIN)),
                    unit: "",
                    min: None,
                    max: None,
                    description: var.description(),
                    dependencies: Vec::new(),
                    derivative: None,
                },
                Var::TrainSpeed => Variable {
                    name: var.name(),
                    description: var.description(),
                    start: Some(Value::Real(START_SPEED)),
                    min: Some(Value::Real(lo)),
                    max: Some(Value::Real(hi)),
                    ..param_variable(ParamId::VehicleSpeed, &start)
                },
                Var::TrainLabel => calculated(var, VarType::String),
                Var::BandFrequency
                | Var::QuasiStaticWMid
                | Var::TrainLength
                | Var::InternalStep
                | Var::SamplingStep
                | Var::SectionX(_) => calculated(var, VarType::Real),
                Var::TrainAxles | Var::TrainVehicles | Var::BandModes => {
                    calculated(var, VarType::Integer)
                }
                Var::State(_) => Variable {
                    causality: Causality::Local,
                    initial: Some("calculated"),
                    ..output_variable(var.name(), var.vr(), var.unit(), var.description())
                },
                Var::Derivative(k) => Variable {
                    causality: Causality::Local,
                    initial: Some("calculated"),
                    dependencies: var.dependencies(),
                    derivative: Some(Var::State(k).vr()),
                    ..output_variable(var.name(), var.vr(), var.unit(), var.description())
                },
                _ => Variable {
                    dependencies: var.dependencies(),
                    ..output_variable(var.name(), var.vr(), var.unit(), var.description())
                },
            })
            .collect())
    }

    fn default_experiment() -> Result<DefaultExperiment, String> {
        let p = start_values()?;
        let train = Train::builtin(START_TRAIN)
            .ok_or_else(|| format!("internal error: {START_TRAIN} is not built in"))?;
        Ok(DefaultExperiment {
            stop_time: round_significant(default_end_time(&p, &train), 6),
            step_size: DEFAULT_STEP_SIZE,
            ..common_experiment()?
        })
    }

    fn documentation() -> Result<String, String> {
        let (p, intervals) = (SECTIONS, SECTIONS - 1);
        Ok(format!(
            "{DOCUMENTATION}<p><b>The EN 1991-2 check.</b> The outputs <code>section[k].w</code>, \
<code>section[k].a_band</code>, <code>section[k].M</code> and <code>section[k].V</code> at the \
{p} sections x_k = (k&minus;1)&nbsp;L/{intervals}, k = 1&hellip;{p} (<code>section[k].x</code>, \
supports included) are the quantities <code>vbi check</code> takes its maxima of: the \
deflection from all modes, the deck acceleration from the <code>band.modes</code> modes up to \
<code>band.frequency</code> = max(30&nbsp;Hz, 1.5&nbsp;f1, f3) (EN 1990 A2.4.4.2.1, modal \
truncation), the bending moment and shear with the static correction (the exact static \
response to the contact forces plus the modal dynamic part). They are computed when one of \
them is first read at a new time. <code>quasiStatic.w_mid</code> is the denominator of the \
check's dynamic amplification max&nbsp;w_mid&nbsp;/&nbsp;w_qs; <code>train.length</code>, \
<code>check.samplingStep</code> and <code>train.label</code> give the check's evaluation \
time (beam.length + train.length)/v + free vibration, its sampling step and the name of its \
rows (<code>scripts/sweep_fmu.py --check</code> runs the check through this FMU).</p>\n\
<p><b>Built-in trains.</b> {}.</p>\n{}",
            builtin_names().join(", "),
            super::me::documentation_html(&format!(
                "<code>state.q[n]</code>, <code>state.q_rate[n]</code> (n = 1..{ME_MAX_MODES}), <code>state.y[k]</code>, <code>state.y_rate[k]</code> (k = 1..{DOF_SLOTS}, the vehicle DOFs in train order) ({STATES})"
            ))
        ))
    }

    fn new() -> Result<Self, String> {
        Ok(TrainBridge {
            params: start_values()?,
            train_name: START_TRAIN.to_string(),
            start_time: 0.0,
            resources: Err("no fmuResourceLocation was given".into()),
            sim: None,
            out: TrainOutputs::default(),
            init: None,
            check: None,
            modal: ModalOutputs::default(),
            sections: SectionValues::default(),
            sections_at: None,
            quasi_static: None,
            me: None,
            linear_sections: SectionValues::default(),
            view: None,
        })
    }

    fn set_resources(&mut self, resources: Result<&Path, &str>) {
        self.resources = resources.map(Path::to_path_buf).map_err(str::to_string);
    }

    fn set_start_time(&mut self, start: f64) {
        self.start_time = start;
    }

    fn get_real(&mut self, vrs: &[u32], out: &mut [f64], budget: &Budget) -> Result<(), String> {
        let (mut refreshed, mut sections) = (false, false);
        let mut derivatives: Option<Vec<f64>> = None;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let var = Self::var(vr)?;
            *slot = match var {
                Var::Param(p) => real_param(&self.params, p)?,
                Var::TrainSpeed => self.params.vehicle.speed,
                Var::TrainName
                | Var::TrainAxles
                | Var::TrainVehicles
                | Var::BandModes
                | Var::TrainLabel => return Err("internal type error".into()),
                Var::BandFrequency
                | Var::QuasiStaticWMid
                | Var::TrainLength
                | Var::InternalStep
                | Var::SamplingStep
                | Var::SectionX(_) => self.calculated_real(var)?,
                Var::State(k) => self.states_view(budget)?.state(k),
                Var::Derivative(k) => {
                    if derivatives.is_none() {
                        let mut dx = vec![0.0; STATES];
                        self.states_view(budget)?.derivatives(&mut dx)?;
                        derivatives = Some(dx);
                    }
                    derivatives.as_ref().map_or(0.0, |d| d[k])
                }
                Var::SectionW(_) | Var::SectionABand(_) | Var::SectionM(_) | Var::SectionV(_) => {
                    if !sections {
                        self.refresh_sections(budget)?;
                        sections = true;
                    }
                    self.section_output(var)
                }
                _ => {
                    if !refreshed {
                        self.refresh_outputs(budget)?;
                        refreshed = true;
                    }
                    self.output(var)
                }
            };
        }
        Ok(())
    }

    fn get_integer(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = match Self::var(vr)? {
                Var::Param(p) => match self.params.get(p) {
                    ParamValue::Integer(n) => n,
                    _ => return Err("internal type error".into()),
                },
                Var::TrainAxles => self.counts()?.0 as i64,
                Var::TrainVehicles => self.counts()?.1 as i64,
                Var::BandModes => self.band_modes()? as i64,
                _ => return Err("internal type error".into()),
            };
        }
        Ok(())
    }

    fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = match Self::var(vr)? {
                Var::Param(p) => match self.params.get(p) {
                    ParamValue::Boolean(b) => b,
                    _ => return Err("internal type error".into()),
                },
                _ => return Err("internal type error".into()),
            };
        }
        Ok(())
    }

    fn get_string(&mut self, vrs: &[u32], out: &mut [String]) -> Result<(), String> {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            match Self::var(vr)? {
                Var::TrainName => {
                    slot.clear();
                    slot.push_str(&self.train_name);
                }
                Var::TrainLabel => {
                    let pending;
                    let name = match &self.sim {
                        Some(sim) => &sim.train().name,
                        None => {
                            pending = self
                                .pending_train()
                                .map_err(|e| format!("train.label is not available: {e}"))?;
                            &pending.name
                        }
                    };
                    slot.clear();
                    slot.push_str(name);
                }
                _ => return Err("internal type error".into()),
            }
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
        let mut params = self.params.clone();
        let mut w = Vec::new();
        for (var, &value) in targets.into_iter().zip(values) {
            let p = match var {
                Var::Param(p) => p,
                Var::TrainSpeed => ParamId::VehicleSpeed,
                _ => return Err("internal type error".into()),
            };
            set_param(&mut params, p, value, &mut w)?;
        }
        warnings.extend(w.into_iter().map(speed_name));
        self.params = params;
        Ok(())
    }

    fn set_string(
        &mut self,
        vrs: &[u32],
        values: &[&str],
        _warnings: &mut Vec<String>,
    ) -> Result<(), String> {
        let targets = resolve_all(vrs, Var::from_vr)?;
        if targets.iter().any(|&v| v != Var::TrainName) {
            return Err("internal type error".into());
        }
        if let Some(last) = values.get(..targets.len()).and_then(|v| v.last()) {
            self.train_name = last.to_string();
        }
        Ok(())
    }

    fn exit_initialization(&mut self, budget: &Budget) -> Result<(), String> {
        check_params(&self.params, &PARAMS)?;
        ParamId::VehicleSpeed
            .check(self.params.get(ParamId::VehicleSpeed))
            .map_err(|e| speed_name(e.to_string()))?;
        let train = self.lookup()?;
        let sim = initial_simulation(&self.params, train, self.start_time, budget)?;
        let setup = CheckSetup::new(&self.params, sim.train())?;
        self.out = sim.outputs();
        // Sizes the buffers of the section outputs.
        sim.modal_outputs_into(&mut self.modal);
        setup.sections.evaluate(&self.modal, &mut self.sections);
        self.sections_at = Some(sim.time());
        self.quasi_static = None;
        self.check = Some(setup);
        self.sim = Some(sim);
        self.init = None;
        self.view = None;
        Ok(())
    }

    fn me_initialize(&mut self) -> Result<(), String> {
        let sim = self
            .sim
            .as_ref()
            .ok_or("internal error: Model Exchange without a simulation")?;
        self.me = Some(MeRun::new(sim.params(), sim.train(), LAYOUT, sim)?);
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
        me::check_directional::<Var>(unknowns, knowns)?;
        // Before the run exists (initialization mode) that is the error, as in VehicleBridge.
        let run = me::run(&mut self.me)?;
        let setup = self
            .check
            .as_ref()
            .ok_or("internal error: a simulation without sections")?;
        let sections = &mut self.linear_sections;
        let mut evaluated = false;
        let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        run.directional(unknowns, knowns, seed, out, |v, lin, modal| {
            if matches!(
                v,
                Var::SectionW(_) | Var::SectionABand(_) | Var::SectionM(_) | Var::SectionV(_)
            ) && !evaluated
            {
                setup.sections.evaluate(modal, sections);
                evaluated = true;
            }
            match v {
                Var::WMid => lin.w_mid,
                Var::WMidRate => lin.w_mid_rate,
                Var::AMid => lin.a_mid,
                Var::MMid => lin.m_mid,
                Var::VMid => lin.shear_mid,
                Var::AxleForce(i) => at(&lin.forces, i),
                Var::VehicleAcceleration(j) => at(&lin.body_acc, j),
                Var::SectionW(k) => at(&sections.w, k),
                Var::SectionABand(k) => at(&sections.a_band, k),
                Var::SectionM(k) => at(&sections.moment, k),
                Var::SectionV(k) => at(&sections.shear, k),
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
        self.sections_at = None;
        sim.advance_to(to)
            .map_err(|e| StepError::Failed(e.to_string()))
    }

    fn save(&self) -> TrainBridgeState {
        TrainBridgeState {
            params: self.params.clone(),
            train_name: self.train_name.clone(),
            train: self.sim.as_ref().map(|s| SavedTrain::of(s.train())),
            sim: self.sim.as_ref().map(|s| s.state()),
        }
    }

    fn check_state(
        state: &TrainBridgeState,
        expected: PhysicsExpected,
        time: f64,
    ) -> Result<(), String> {
        let has = state.sim.is_some();
        if !expected.admits(has) || state.train.is_some() != has {
            return Err(format!(
                "its mode does not fit: it {} a simulation state",
                if has { "holds" } else { "lacks" }
            ));
        }
        if let (Some(sim), Some(train)) = (&state.sim, &state.train) {
            // Restoring rebuilds the simulation from the parameters and the train, so both
            // must be valid.
            check_params(&state.params, &PARAMS)?;
            ParamId::VehicleSpeed
                .check(state.params.get(ParamId::VehicleSpeed))
                .map_err(|e| speed_name(e.to_string()))?;
            train.train()?;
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
                        .chain(&g.y)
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

    fn restore(&mut self, state: &TrainBridgeState) -> Result<(), String> {
        // A fresh simulation each time: a failed restore leaves the model untouched.
        let sim = match (&state.sim, &state.train) {
            (Some(s), Some(t)) => {
                let mut sim = TrainSimulation::new(state.params.clone(), t.train()?)
                    .map_err(|e| e.to_string())?;
                sim.restore(s).map_err(|e| e.to_string())?;
                Some(sim)
            }
            _ => None,
        };
        let setup = match &sim {
            Some(sim) => Some(CheckSetup::new(sim.params(), sim.train())?),
            None => None,
        };
        if let Some(sim) = &sim {
            self.out = sim.outputs();
        }
        self.params = state.params.clone();
        self.train_name = state.train_name.clone();
        self.sim = sim;
        self.check = setup;
        self.sections_at = None;
        self.quasi_static = None;
        self.init = None;
        self.me = None;
        self.view = None;
        Ok(())
    }
}

const DOCUMENTATION: &str =
    "<p>The train's vehicles, in order, run at one speed v = <code>train.speed</code>; \
vehicle j's front axle is at x = v&nbsp;t &minus; offset_j, and the leading axle enters the beam \
at t = 0. Vehicle models: <code>force</code> (constant axle loads), <code>two-dof</code> (the \
thesis' car) and <code>bogie</code> (body on two two-axle bogies, primary and secondary \
suspension; the wheelsets' weight acts on the rail, their inertia is neglected). Every vehicle \
starts in static equilibrium on rigid rails, the beam at rest; off the beam the rail is rigid \
and an axle does not load the beam. The beam is expanded in the modes sin(n&pi;x/L), \
n = 1..beam.modes; beam and train are one coupled system stepped by generalized-&alpha;, with \
steps ending at every axle's entry and exit.</p>\n\
<p><b>Sign conventions.</b> Deflections w, vehicle displacements and accelerations are \
positive downward; axle forces are compressive-positive (a negative force means the wheel \
would lift off); axle positions x run from the left support (x = 0) to the right one (x = L) \
and are negative before an axle enters.</p>\n\
<p><b>The train.</b> <code>train.name</code> is a built-in name (case ignored), or the file \
name of a train file in the FMU's <code>resources/</code> directory (the shipped train files \
are there, e.g. <code>ice3-velaro-e.toml</code>), or the path of a train file: TOML \
(<code>name</code> and <code>[[vehicle]]</code> tables with <code>model</code>, \
<code>offset</code> and the model's keys) or CSV with the header <code>position,load</code>. \
Files must be regular files of at most 16 MiB. A train with more than 64 axles or 32 \
vehicles is refused by fmi2ExitInitializationMode. <code>train.axles</code> and \
<code>train.vehicles</code> give the counts; the slots <code>axle[i].*</code> and \
<code>vehicle[j].acceleration</code> above them read 0 and carry no meaning.</p>\n\
<p><b>Outputs.</b> The same quantities as the columns of <code>vbi simulate --train</code>: \
axle i = 1 is the leading axle, vehicles in file order; <code>vehicle[j].acceleration</code> is \
the body's vertical acceleration at its centre of gravity (0 for force vehicles).</p>\n\
<p><b>Contact rate.</b> With <code>contact.totalDerivative = true</code> (default) the dashpots \
see the total derivative &part;w/&part;t + v&nbsp;&part;w/&part;x under each axle; \
<code>false</code> the partial derivative &part;w/&part;t.</p>\n";
