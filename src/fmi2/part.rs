//! The two halves of `VehicleBridge` as FMUs of their own, served by the same shared library:
//!
//! - `Bridge.fmu`: the modal beam alone ([`crate::physics::beam::LoadedBeam`]) under up to
//!   [`MAX_LOADS`] moving point loads whose positions and forces are inputs;
//! - `Vehicle2DOF.fmu`: the 2-DOF vehicle alone ([`crate::physics::vehicle::Vehicle`]) on two
//!   rails whose deflections and velocities are inputs.
//!
//! [`ModelKind`] names the three models of the binary. `fmi2Instantiate` picks one by the
//! GUID it is given (each model description has its own, a hash of its variable table); the
//! `VehicleBridge` instance is unchanged ([`Instance::part`] is `None`), the two halves keep
//! their inputs and physics in a [`Part`]. The state machine, logging, time checks and FMU
//! state framing are the same for all three.
//!
//! Value references (formulas, no table lookup at run time): a parameter keeps its
//! `VehicleBridge` value reference (its index in [`ParamId::ALL`]); `loads.count` is 100;
//! inputs start at 2000 (`load[i].position` = 2000 + 2(i−1), `load[i].force` = 2001 + 2(i−1);
//! `rail[a].deflection` = 2000 + 2(a−1), `rail[a].velocity` = 2001 + 2(a−1)); outputs at 1000
//! (`load[i].deflection`, `.velocity`, `.velocityPartial` = 1000 + 3(i−1) + 0, 1, 2; `w_mid`,
//! `a_mid`, `M_mid` = 1100, 1101, 1102; `Q1`, `Q2`, `x_rear`, `x_front`, `u`, `theta`,
//! `u_rate`, `theta_rate` = 1000…1007).
//!
//! Inputs. Setting an input sets its value at the current communication point and resets its
//! derivative to 0; `fmi2SetRealInputDerivatives` (order 1 only) then sets the derivative used
//! to extrapolate the input linearly within the following steps (it keeps being extrapolated
//! until the input is set again). Non-finite input values are refused.
//!
//! Output derivatives (`fmi2GetRealOutputDerivatives`, order 1 only): Bridge —
//! d/dt `load[i].deflection` = `load[i].velocity` (the total derivative); d/dt `load[i].velocity`
//! = ∂²w/∂t² + 2ẋ ∂²w/∂x∂t + ẋ² ∂²w/∂x² and d/dt `load[i].velocityPartial` = ∂²w/∂t² + ẋ ∂²w/∂x∂t
//! (from the modal coordinates, rates and accelerations; the extrapolated ẍ is 0); d/dt `w_mid`
//! and d/dt `M_mid` from the modal rates; d/dt `a_mid` is not available (`fmi2Error`).
//! Vehicle2DOF — every output: dQ/dt from the contact law, dx/dt = v, du/dt, dθ/dt, and the
//! accelerations for `u_rate`, `theta_rate`.

use super::instance::{CallResult, Failure, Instance, Logger, Mode};
use super::model_description::{escape, header_xml, scalar_variable_xml, units_used, Header};
use super::state::{decode, encode, frame, unframe, Snapshot};
use super::variables::{
    canonical_text, fnv1a128, format_guid, format_value, kind_name, param_bounds, ScalarVariableXml,
};
use crate::physics::beam::{BeamState, LoadInput, LoadedBeam, MAX_LOADS};
use crate::physics::modes::shapes_and_slopes;
use crate::physics::vehicle::{RailInput, Vehicle, VehicleState};
use crate::physics::{ParamId, ParamKind, ParamValue, Params};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::ffi::CString;
use std::sync::OnceLock;

/// The models served by the shared library.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ModelKind {
    VehicleBridge,
    Bridge,
    Vehicle2DOF,
}

/// Start value of `loads.count`.
pub const DEFAULT_LOADS: i64 = 2;
/// Start value of `load[i].position` [m]: off the beam.
pub const LOAD_POSITION_START: f64 = -1.0;

const BRIDGE_PARAMS: [ParamId; 8] = [
    ParamId::BeamLength,
    ParamId::BeamArea,
    ParamId::BeamDensity,
    ParamId::BeamEi,
    ParamId::BeamModes,
    ParamId::BeamDampingRatio,
    ParamId::SolverStep,
    ParamId::SolverRhoInfinity,
];
const VEHICLE_PARAMS: [ParamId; 9] = [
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

impl ModelKind {
    /// The three models.
    pub const ALL: [ModelKind; 3] = [
        ModelKind::VehicleBridge,
        ModelKind::Bridge,
        ModelKind::Vehicle2DOF,
    ];

    /// `modelName` and `modelIdentifier` (the shared library's file name in the FMU).
    pub fn identifier(self) -> &'static str {
        match self {
            ModelKind::VehicleBridge => super::variables::MODEL_IDENTIFIER,
            ModelKind::Bridge => "Bridge",
            ModelKind::Vehicle2DOF => "Vehicle2DOF",
        }
    }

    /// The committed model description, relative to the workspace root.
    pub fn committed_path(self) -> &'static str {
        match self {
            ModelKind::VehicleBridge => super::model_description::COMMITTED_PATH,
            ModelKind::Bridge => "modelDescription/Bridge.xml",
            ModelKind::Vehicle2DOF => "modelDescription/Vehicle2DOF.xml",
        }
    }

    /// The parameters taken from [`ParamId::ALL`] (`VehicleBridge`: all of them).
    pub fn params(self) -> &'static [ParamId] {
        match self {
            ModelKind::VehicleBridge => ParamId::ALL,
            ModelKind::Bridge => &BRIDGE_PARAMS,
            ModelKind::Vehicle2DOF => &VEHICLE_PARAMS,
        }
    }

    /// The instantiation token. Cached in fixed-size arrays (no process-lifetime heap
    /// allocation in the library, see [`super::variables::guid`]).
    pub fn guid(self) -> Result<&'static str, String> {
        static BRIDGE: OnceLock<Result<[u8; 38], String>> = OnceLock::new();
        static VEHICLE: OnceLock<Result<[u8; 38], String>> = OnceLock::new();
        let cell = match self {
            ModelKind::VehicleBridge => return super::variables::guid(),
            ModelKind::Bridge => &BRIDGE,
            ModelKind::Vehicle2DOF => &VEHICLE,
        };
        let cached = cell.get_or_init(|| {
            let g = format_guid(fnv1a128(table_text(self, &part_table(self)?).as_bytes()));
            <[u8; 38]>::try_from(g.as_bytes())
                .map_err(|_| format!("internal error: GUID {g} is not 38 bytes long"))
        });
        match cached {
            Ok(bytes) => std::str::from_utf8(bytes).map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        }
    }

    /// The model whose GUID is `g`.
    pub fn from_guid(g: &str) -> Option<ModelKind> {
        ModelKind::ALL
            .into_iter()
            .find(|k| k.guid().is_ok_and(|own| own == g))
    }

    /// `modelDescription.xml`.
    pub fn model_description_xml(self) -> Result<String, String> {
        match self {
            ModelKind::VehicleBridge => super::model_description::model_description_xml(),
            _ => part_model_description_xml(self),
        }
    }

    /// `documentation/index.html`.
    pub fn documentation_html(self) -> Result<String, String> {
        match self {
            ModelKind::VehicleBridge => super::model_description::documentation_html(),
            _ => part_documentation_html(self),
        }
    }
}

// ----- variables -----

/// One variable of `Bridge` or `Vehicle2DOF`. Load and rail indices are 0-based here and
/// 1-based in the names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PartVar {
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

const INPUT_BASE: u32 = 2000;
const OUTPUT_BASE: u32 = 1000;
const LOADS_COUNT_VR: u32 = 100;
const VEHICLE_OUTPUTS: [PartVar; 8] = [
    PartVar::Q1,
    PartVar::Q2,
    PartVar::XRear,
    PartVar::XFront,
    PartVar::U,
    PartVar::Theta,
    PartVar::URate,
    PartVar::ThetaRate,
];

/// `causality` of a part variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartCausality {
    Parameter,
    Input,
    Output,
}

impl PartCausality {
    pub fn name(self) -> &'static str {
        match self {
            PartCausality::Parameter => "parameter",
            PartCausality::Input => "input",
            PartCausality::Output => "output",
        }
    }
}

impl PartVar {
    /// Every variable of `kind` in `ModelVariables` order (parameters, inputs, outputs).
    pub fn all(kind: ModelKind) -> Vec<PartVar> {
        let mut v: Vec<PartVar> = kind.params().iter().map(|&p| PartVar::Param(p)).collect();
        match kind {
            ModelKind::Bridge => {
                v.push(PartVar::LoadsCount);
                for i in 0..MAX_LOADS {
                    v.extend([PartVar::LoadPosition(i), PartVar::LoadForce(i)]);
                }
                for i in 0..MAX_LOADS {
                    v.extend([
                        PartVar::LoadDeflection(i),
                        PartVar::LoadVelocity(i),
                        PartVar::LoadVelocityPartial(i),
                    ]);
                }
                v.extend([PartVar::WMid, PartVar::AMid, PartVar::MMid]);
            }
            ModelKind::Vehicle2DOF => {
                for a in 0..2 {
                    v.extend([PartVar::RailDeflection(a), PartVar::RailVelocity(a)]);
                }
                v.extend(VEHICLE_OUTPUTS);
            }
            ModelKind::VehicleBridge => v.clear(),
        }
        v
    }

    /// The value reference.
    pub fn vr(self) -> u32 {
        let i = |n: usize| n as u32;
        match self {
            PartVar::Param(p) => i(ParamId::ALL.iter().position(|&q| q == p).unwrap_or(0)),
            PartVar::LoadsCount => LOADS_COUNT_VR,
            PartVar::LoadPosition(n) | PartVar::RailDeflection(n) => INPUT_BASE + 2 * i(n),
            PartVar::LoadForce(n) | PartVar::RailVelocity(n) => INPUT_BASE + 2 * i(n) + 1,
            PartVar::LoadDeflection(n) => OUTPUT_BASE + 3 * i(n),
            PartVar::LoadVelocity(n) => OUTPUT_BASE + 3 * i(n) + 1,
            PartVar::LoadVelocityPartial(n) => OUTPUT_BASE + 3 * i(n) + 2,
            PartVar::WMid => OUTPUT_BASE + 100,
            PartVar::AMid => OUTPUT_BASE + 101,
            PartVar::MMid => OUTPUT_BASE + 102,
            other => {
                OUTPUT_BASE
                    + i(VEHICLE_OUTPUTS
                        .iter()
                        .position(|&o| o == other)
                        .unwrap_or(0))
            }
        }
    }

    /// The variable of `kind` with value reference `vr`, if any.
    pub fn from_vr(kind: ModelKind, vr: u32) -> Option<PartVar> {
        let v = match (kind, vr) {
            (ModelKind::VehicleBridge, _) => return None,
            (_, 0..=99) => {
                let p = *ParamId::ALL.get(vr as usize)?;
                kind.params().contains(&p).then_some(PartVar::Param(p))?
            }
            (ModelKind::Bridge, LOADS_COUNT_VR) => PartVar::LoadsCount,
            (ModelKind::Bridge, 2000..=2015) => {
                let n = (vr - INPUT_BASE) as usize;
                if n.is_multiple_of(2) {
                    PartVar::LoadPosition(n / 2)
                } else {
                    PartVar::LoadForce(n / 2)
                }
            }
            (ModelKind::Bridge, 1000..=1023) => {
                let n = (vr - OUTPUT_BASE) as usize;
                match n % 3 {
                    0 => PartVar::LoadDeflection(n / 3),
                    1 => PartVar::LoadVelocity(n / 3),
                    _ => PartVar::LoadVelocityPartial(n / 3),
                }
            }
            (ModelKind::Bridge, 1100) => PartVar::WMid,
            (ModelKind::Bridge, 1101) => PartVar::AMid,
            (ModelKind::Bridge, 1102) => PartVar::MMid,
            (ModelKind::Vehicle2DOF, 2000..=2003) => {
                let n = (vr - INPUT_BASE) as usize;
                if n.is_multiple_of(2) {
                    PartVar::RailDeflection(n / 2)
                } else {
                    PartVar::RailVelocity(n / 2)
                }
            }
            (ModelKind::Vehicle2DOF, 1000..=1007) => VEHICLE_OUTPUTS[(vr - OUTPUT_BASE) as usize],
            _ => return None,
        };
        Some(v)
    }

    /// The variable's name.
    pub fn name(self) -> String {
        match self {
            PartVar::Param(p) => p.name().to_string(),
            PartVar::LoadsCount => "loads.count".into(),
            PartVar::LoadPosition(n) => format!("load[{}].position", n + 1),
            PartVar::LoadForce(n) => format!("load[{}].force", n + 1),
            PartVar::LoadDeflection(n) => format!("load[{}].deflection", n + 1),
            PartVar::LoadVelocity(n) => format!("load[{}].velocity", n + 1),
            PartVar::LoadVelocityPartial(n) => format!("load[{}].velocityPartial", n + 1),
            PartVar::WMid => "w_mid".into(),
            PartVar::AMid => "a_mid".into(),
            PartVar::MMid => "M_mid".into(),
            PartVar::RailDeflection(n) => format!("rail[{}].deflection", n + 1),
            PartVar::RailVelocity(n) => format!("rail[{}].velocity", n + 1),
            PartVar::Q1 => "Q1".into(),
            PartVar::Q2 => "Q2".into(),
            PartVar::XRear => "x_rear".into(),
            PartVar::XFront => "x_front".into(),
            PartVar::U => "u".into(),
            PartVar::Theta => "theta".into(),
            PartVar::URate => "u_rate".into(),
            PartVar::ThetaRate => "theta_rate".into(),
        }
    }

    /// The FMI type.
    pub fn kind(self) -> ParamKind {
        match self {
            PartVar::Param(p) => p.kind(),
            PartVar::LoadsCount => ParamKind::Integer,
            _ => ParamKind::Real,
        }
    }

    pub fn causality(self) -> PartCausality {
        match self {
            PartVar::Param(_) | PartVar::LoadsCount => PartCausality::Parameter,
            PartVar::LoadPosition(_)
            | PartVar::LoadForce(_)
            | PartVar::RailDeflection(_)
            | PartVar::RailVelocity(_) => PartCausality::Input,
            _ => PartCausality::Output,
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            PartVar::Param(p) => p.unit(),
            PartVar::LoadsCount => "",
            PartVar::LoadPosition(_)
            | PartVar::LoadDeflection(_)
            | PartVar::RailDeflection(_)
            | PartVar::WMid
            | PartVar::XRear
            | PartVar::XFront
            | PartVar::U => "m",
            PartVar::LoadForce(_) | PartVar::Q1 | PartVar::Q2 => "N",
            PartVar::LoadVelocity(_)
            | PartVar::LoadVelocityPartial(_)
            | PartVar::RailVelocity(_)
            | PartVar::URate => "m/s",
            PartVar::AMid => "m/s2",
            PartVar::MMid => "N.m",
            PartVar::Theta => "rad",
            PartVar::ThetaRate => "rad/s",
        }
    }

    pub fn description(self) -> String {
        let i = |n: usize| n + 1;
        match self {
            PartVar::Param(p) => p.description().to_string(),
            PartVar::LoadsCount => format!("Number of moving loads that act (1 to {MAX_LOADS}); loads above it are ignored"),
            PartVar::LoadPosition(n) => format!("Position x of load {} along the beam; outside [0, L] it is off the beam (no force on the beam, deflection 0)", i(n)),
            PartVar::LoadForce(n) => format!("Force of load {} on the beam, positive downward", i(n)),
            PartVar::LoadDeflection(n) => format!("Beam deflection w(x, t) under load {} (0 off the beam), positive downward", i(n)),
            PartVar::LoadVelocity(n) => format!("Total derivative d/dt w(x(t), t) = dw/dt + (dx/dt) dw/dx under the moving load {} (the rate a wheel rolling with it sees; dx/dt is the position input's derivative)", i(n)),
            PartVar::LoadVelocityPartial(n) => format!("Partial derivative dw/dt (x fixed) at the position of load {}", i(n)),
            PartVar::WMid => "Beam deflection at mid-span w(L/2, t)".into(),
            PartVar::AMid => "Beam acceleration at mid-span d2w/dt2(L/2, t)".into(),
            PartVar::MMid => "Bending moment at mid-span M(L/2, t) = -EI d2w/dx2".into(),
            PartVar::RailDeflection(n) => format!("Rail (beam) deflection under the {} axle, positive downward", axle(n)),
            PartVar::RailVelocity(n) => format!("Rail velocity under the {} axle, seen by its dashpot (connect the bridge's total derivative load[i].velocity)", axle(n)),
            PartVar::Q1 => "Contact force Q1 of the rear axle (at x_rear), compressive positive".into(),
            PartVar::Q2 => "Contact force Q2 of the front axle (at x_front), compressive positive".into(),
            PartVar::XRear => "Position of the rear axle, v*t - W".into(),
            PartVar::XFront => "Position of the front axle, v*t".into(),
            PartVar::U => "Vertical displacement u of the vehicle's centre of gravity, positive downward".into(),
            PartVar::Theta => "Pitch rotation theta of the vehicle body".into(),
            PartVar::URate => "Vertical velocity du/dt of the vehicle's centre of gravity".into(),
            PartVar::ThetaRate => "Pitch rate dtheta/dt of the vehicle body".into(),
        }
    }
}

fn axle(n: usize) -> &'static str {
    if n == 0 {
        "rear (1)"
    } else {
        "front (2)"
    }
}

/// One row of a part's variable table (for the XML, the documentation and the GUID).
#[derive(Clone, Debug, PartialEq)]
pub struct PartVariable {
    pub var: PartVar,
    pub name: String,
    pub vr: u32,
    pub kind: ParamKind,
    pub causality: PartCausality,
    pub variability: &'static str,
    pub initial: Option<&'static str>,
    pub start: Option<ParamValue>,
    pub unit: &'static str,
    pub min: Option<ParamValue>,
    pub max: Option<ParamValue>,
    pub description: String,
}

/// The variable table of `kind` (built on each call; it is small).
pub fn part_table(kind: ModelKind) -> Result<Vec<PartVariable>, String> {
    let start = super::variables::start_params()?;
    let part = Part::new(kind);
    Ok(PartVar::all(kind)
        .into_iter()
        .map(|var| {
            let causality = var.causality();
            let (variability, initial, start, min, max) = match var {
                PartVar::Param(p) => {
                    let (min, max) = param_bounds(p);
                    ("fixed", Some("exact"), Some(start.get(p)), min, max)
                }
                PartVar::LoadsCount => (
                    "fixed",
                    Some("exact"),
                    Some(ParamValue::Integer(DEFAULT_LOADS)),
                    Some(ParamValue::Integer(1)),
                    Some(ParamValue::Integer(MAX_LOADS as i64)),
                ),
                _ if causality == PartCausality::Input => (
                    "continuous",
                    None,
                    Some(ParamValue::Real(part.input(var).unwrap_or(0.0))),
                    None,
                    None,
                ),
                _ => ("continuous", None, None, None, None),
            };
            PartVariable {
                var,
                name: var.name(),
                vr: var.vr(),
                kind: var.kind(),
                causality,
                variability,
                initial,
                start,
                unit: var.unit(),
                min,
                max,
                description: var.description(),
            }
        })
        .collect())
}

impl PartVariable {
    /// Its attributes, as the model description and the GUID's canonical text take them.
    fn attrs(&self) -> ScalarVariableXml<'_> {
        ScalarVariableXml {
            name: &self.name,
            vr: self.vr,
            description: &self.description,
            causality: self.causality.name(),
            variability: self.variability,
            initial: self.initial,
            kind: self.kind,
            unit: self.unit,
            min: self.min,
            max: self.max,
            start: self.start,
        }
    }
}

/// A canonical text of the table; the GUID is its hash.
pub fn table_text(kind: ModelKind, table: &[PartVariable]) -> String {
    canonical_text(kind.identifier(), table.iter().map(PartVariable::attrs))
}

fn model_text(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Bridge => "A simply supported Euler-Bernoulli beam (modal superposition, generalized-alpha time stepping) loaded by up to 8 moving point forces whose positions and magnitudes are inputs; outputs the deflection and its rate under each load and the mid-span response. The bridge half of VehicleBridge",
        _ => "A two-degree-of-freedom vehicle (mass, pitch inertia, two spring-dashpot axles) moving at constant speed on two rails whose deflections and velocities are inputs; outputs the contact forces and the axle positions. The vehicle half of VehicleBridge",
    }
}

fn part_model_description_xml(kind: ModelKind) -> Result<String, String> {
    let table = part_table(kind)?;
    let guid = kind.guid()?;
    let id = kind.identifier();
    let mut x = header_xml(&Header {
        identifier: id,
        guid,
        description: model_text(kind),
        source: "src/fmi2/part.rs",
        can_interpolate_inputs: true,
        max_output_derivative_order: 1,
        units: units_used(table.iter().map(|v| v.unit)),
    })?;
    x.push_str("  <ModelVariables>\n");
    for (i, v) in table.iter().enumerate() {
        x.push_str(&scalar_variable_xml(i + 1, &v.attrs()));
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    let index = |pred: &dyn Fn(&PartVariable) -> bool| -> Vec<usize> {
        table
            .iter()
            .enumerate()
            .filter(|(_, v)| pred(v))
            .map(|(i, _)| i + 1)
            .collect()
    };
    let outputs = index(&|v| v.causality == PartCausality::Output);
    // Direct feed-through (an output that changes when an input is set, without a step):
    // the deflection and its rates under load i depend on its position; a_mid on every load
    // (the accelerations are made consistent with the inputs); Q_a on the rail inputs of
    // axle a. Everything else depends on the inputs only through the state.
    let position_of = |var: &PartVar| -> Vec<PartVar> {
        match *var {
            PartVar::LoadDeflection(i)
            | PartVar::LoadVelocity(i)
            | PartVar::LoadVelocityPartial(i) => vec![PartVar::LoadPosition(i)],
            PartVar::AMid => (0..MAX_LOADS)
                .flat_map(|i| [PartVar::LoadPosition(i), PartVar::LoadForce(i)])
                .collect(),
            PartVar::Q1 => vec![PartVar::RailDeflection(0), PartVar::RailVelocity(0)],
            PartVar::Q2 => vec![PartVar::RailDeflection(1), PartVar::RailVelocity(1)],
            _ => vec![],
        }
    };
    for i in &outputs {
        let deps: Vec<String> = position_of(&table[i - 1].var)
            .iter()
            .filter_map(|d| table.iter().position(|v| v.var == *d))
            .map(|j| (j + 1).to_string())
            .collect();
        x.push_str(&format!(
            "      <Unknown index=\"{i}\" dependencies=\"{}\"/>\n",
            deps.join(" ")
        ));
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &outputs {
        x.push_str(&format!("      <Unknown index=\"{i}\"/>\n"));
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    Ok(x)
}

fn part_documentation_html(kind: ModelKind) -> Result<String, String> {
    let table = part_table(kind)?;
    let id = kind.identifier();
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str(&format!("<title>{id}</title>\n"));
    h.push_str("<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}</style>\n</head>\n<body>\n");
    h.push_str(&format!(
        "<h1>{id}</h1>\n<p>{}.</p>\n",
        escape(model_text(kind))
    ));
    match kind {
        ModelKind::Bridge => h.push_str(
            "<p>Per mode n: m_b (q&#776;n + 2&zeta;&omega;n q&#775;n + &omega;n&sup2; qn) = \
&Sigma;i Fi &phi;n(xi), &phi;n = sin(n&pi;x/L), m_b = &rho;AL/2. Load i acts only while \
0 &le; xi &le; L; off the beam it exerts no force on the beam and reads deflection 0. \
Loads above <code>loads.count</code> are ignored (their outputs are 0).</p>\n\
<p><b><code>load[i].velocity</code> is the total derivative</b> d/dt w(xi(t), t) = \
&part;w/&part;t + &xdot;i &part;w/&part;x, the rate a wheel moving with the load sees, where \
&xdot;i is the derivative of the position input set by fmi2SetRealInputDerivatives (0 if none \
was set). The partial derivative &part;w/&part;t at xi is <code>load[i].velocityPartial</code>. \
Connect <code>load[i].deflection</code> and <code>load[i].velocity</code> to a vehicle's rail \
inputs.</p>\n",
        ),
        _ => h.push_str(
            "<p>M u'' + 2c u' + 2k u = M g + k(r1 + r2) + c(r1' + r2'); \
J &theta;'' + (cW&sup2;/2) &theta;' + (kW&sup2;/2) &theta; = (W/2)[k(r1 &minus; r2) + c(r1' &minus; r2')], \
Qa = k(za &minus; ra) + c(za' &minus; ra'), z1 = u + (W/2)&theta; (rear), z2 = u &minus; (W/2)&theta; \
(front). ra is <code>rail[a].deflection</code>, ra' is <code>rail[a].velocity</code> (connect \
the bridge's total derivative). The vehicle starts in static equilibrium on level rails \
(u = Mg/(2k)); x_front = v t, x_rear = v t &minus; W.</p>\n",
        ),
    }
    h.push_str(&format!(
        "<p>FMI 2.0 Co-Simulation. Instantiation token <code>{}</code>. Any communication step \
size may be used. The FMU state can be saved, restored and serialized. \
<code>startTime</code> &gt; 0 only sets the clock (no integration before it).</p>\n\
<p>Inputs: <code>canInterpolateInputs=\"true\"</code>. fmi2SetReal sets an input's value at the \
current communication point and <b>resets its derivative to 0</b>; fmi2SetRealInputDerivatives \
(order 1; any other order is an fmi2Error) then sets the derivative with which the input is \
extrapolated linearly over the following steps, until it is set again. Inputs may be set in \
the states instantiated, initializationMode and stepComplete.</p>\n\
<p>Output derivatives: <code>maxOutputDerivativeOrder=\"1\"</code>. {}</p>\n",
        kind.guid()?,
        match kind {
            ModelKind::Bridge => "d/dt load[i].deflection = load[i].velocity; d/dt load[i].velocity = &part;&sup2;w/&part;t&sup2; + 2&xdot; &part;&sup2;w/&part;x&part;t + &xdot;&sup2; &part;&sup2;w/&part;x&sup2; and d/dt load[i].velocityPartial = &part;&sup2;w/&part;t&sup2; + &xdot; &part;&sup2;w/&part;x&part;t from the modal sums; d/dt w_mid and d/dt M_mid from the modal rates. d/dt a_mid is not available (fmi2Error).",
            _ => "every output: dQa/dt = k(za' &minus; ra') + c(za'' &minus; ra''), dx/dt = v, du/dt, d&theta;/dt, and the accelerations for u_rate and theta_rate.",
        }
    ));
    h.push_str("<h2>Variables</h2>\n<table>\n<tr><th>Name</th><th>VR</th><th>Type</th><th>Causality</th><th>Variability</th><th>Start</th><th>Unit</th><th>Min</th><th>Max</th><th>Description</th></tr>\n");
    let opt = |v: Option<ParamValue>| v.map(format_value).unwrap_or_default();
    for v in &table {
        h.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&v.name),
            v.vr,
            kind_name(v.kind),
            v.causality.name(),
            v.variability,
            opt(v.start),
            escape(v.unit),
            opt(v.min),
            opt(v.max),
            escape(&v.description)
        ));
    }
    h.push_str("</table>\n</body>\n</html>\n");
    Ok(h)
}

// ----- run-time state -----

/// The physics object of a part.
#[derive(Clone, Debug)]
pub enum PartPhysics {
    Beam(LoadedBeam),
    Vehicle(Vehicle),
}

/// What a `Bridge` or `Vehicle2DOF` instance holds besides the common fields of [`Instance`]
/// (whose `params` are the parameters).
#[derive(Clone, Debug)]
pub struct Part {
    pub kind: ModelKind,
    pub loads_count: i64,
    /// Bridge inputs (value and derivative at the current communication point).
    pub loads: [LoadInput; MAX_LOADS],
    /// Vehicle inputs (rear, front).
    pub rails: [RailInput; 2],
    pub physics: Option<PartPhysics>,
}

/// The part of an FMU state that belongs to a [`Part`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartSnapshot {
    pub kind: ModelKind,
    pub loads_count: i64,
    pub loads: Vec<LoadInput>,
    pub rails: [RailInput; 2],
    pub beam: Option<BeamState>,
    pub vehicle: Option<VehicleState>,
}

impl Part {
    /// Start values.
    pub fn new(kind: ModelKind) -> Part {
        Part {
            kind,
            loads_count: DEFAULT_LOADS,
            loads: [LoadInput {
                position: LOAD_POSITION_START,
                ..LoadInput::default()
            }; MAX_LOADS],
            rails: [RailInput::default(); 2],
            physics: None,
        }
    }

    /// The current value of input `var`.
    fn input(&self, var: PartVar) -> Option<f64> {
        Some(match var {
            PartVar::LoadPosition(i) => self.loads[i].position,
            PartVar::LoadForce(i) => self.loads[i].force,
            PartVar::RailDeflection(a) => self.rails[a].deflection,
            PartVar::RailVelocity(a) => self.rails[a].velocity,
            _ => return None,
        })
    }

    fn active_loads(&self) -> usize {
        self.loads_count.clamp(1, MAX_LOADS as i64) as usize
    }

    /// Whether the inputs and the physics state (accelerations included) are finite: what
    /// [`check_part_snapshot`] requires of a state to restore.
    fn is_finite(&self) -> bool {
        inputs_finite(&self.loads, &self.rails)
            && match &self.physics {
                Some(PartPhysics::Beam(b)) => b.is_finite(),
                Some(PartPhysics::Vehicle(v)) => v.is_finite(),
                None => true,
            }
    }

    /// Pushes the inputs into the physics object. `set_load`/`set_rails` change the
    /// generalized-α accelerations by the change of the forcing only (replacing them by the
    /// consistent ones at every communication point would be an error that accumulates as
    /// 1/H).
    fn apply_inputs(&mut self) {
        let n = self.active_loads();
        match &mut self.physics {
            Some(PartPhysics::Beam(b)) => {
                for i in 0..n {
                    b.set_load(i, self.loads[i]);
                }
            }
            Some(PartPhysics::Vehicle(v)) => v.set_rails(self.rails),
            None => {}
        }
    }

    /// Reads the (extrapolated) inputs back after a step.
    fn sync_inputs(&mut self) {
        match &self.physics {
            Some(PartPhysics::Beam(b)) => {
                for i in 0..b.load_count() {
                    self.loads[i] = b.load(i);
                }
            }
            Some(PartPhysics::Vehicle(v)) => self.rails = v.rails(),
            None => {}
        }
    }

    fn build(&self, params: &Params, start: f64) -> Result<PartPhysics, String> {
        for &p in self.kind.params() {
            p.check(params.get(p)).map_err(|e| e.to_string())?;
        }
        let physics = match self.kind {
            ModelKind::Bridge => {
                if !(1..=MAX_LOADS as i64).contains(&self.loads_count) {
                    return Err(format!(
                        "parameter loads.count = {} is invalid: allowed [1, {MAX_LOADS}]",
                        self.loads_count
                    ));
                }
                let mut b = LoadedBeam::new(&params.beam, &params.solver, self.active_loads())
                    .map_err(|e| e.to_string())?;
                b.set_time(start);
                PartPhysics::Beam(b)
            }
            _ => {
                let mut v = Vehicle::new(params).map_err(|e| e.to_string())?;
                v.set_time(start);
                PartPhysics::Vehicle(v)
            }
        };
        let mut tmp = Part {
            physics: Some(physics),
            ..self.clone()
        };
        tmp.apply_inputs();
        if !tmp.is_finite() {
            return Err(
                "the inputs overflow the model (its accelerations would not be finite)".into(),
            );
        }
        tmp.physics
            .take()
            .ok_or_else(|| "internal error: no physics".to_string())
    }

    fn snapshot(&self) -> PartSnapshot {
        PartSnapshot {
            kind: self.kind,
            loads_count: self.loads_count,
            loads: self.loads.to_vec(),
            rails: self.rails,
            beam: match &self.physics {
                Some(PartPhysics::Beam(b)) => Some(b.state()),
                _ => None,
            },
            vehicle: match &self.physics {
                Some(PartPhysics::Vehicle(v)) => Some(v.state()),
                _ => None,
            },
        }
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

/// Serialized part state (same header layout as [`super::state`], the part's GUID).
#[derive(Serialize, Deserialize)]
struct PartSerial {
    mode: Mode,
    params: Params,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    part: PartSnapshot,
}

/// Serializes a part's snapshot with header and checksum.
pub fn serialize_part(snap: &Snapshot, part: &PartSnapshot) -> CallResult<Vec<u8>> {
    let serial = PartSerial {
        mode: snap.mode,
        params: snap.params.clone(),
        start_time: snap.start_time,
        stop_time: snap.stop_time,
        time: snap.time,
        part: part.clone(),
    };
    frame(part.kind.guid().map_err(Failure::error)?, &encode(&serial)?)
}

/// Checks and decodes a serialized state of model `kind`.
pub fn deserialize_model(kind: ModelKind, bytes: &[u8]) -> CallResult<Snapshot> {
    if kind == ModelKind::VehicleBridge {
        return super::state::deserialize(bytes);
    }
    let guid = kind.guid().map_err(Failure::error)?;
    let s: PartSerial = decode(unframe(bytes, guid, kind.identifier())?)?;
    let snap = Snapshot {
        mode: s.mode,
        params: s.params,
        start_time: s.start_time,
        stop_time: s.stop_time,
        time: s.time,
        sim: None,
        part: Some(s.part),
    };
    check_part_snapshot(&snap, kind)?;
    Ok(snap)
}

/// Whether every load and rail input is finite.
fn inputs_finite(loads: &[LoadInput], rails: &[RailInput]) -> bool {
    loads.iter().all(LoadInput::is_finite) && rails.iter().all(RailInput::is_finite)
}

/// Checks that a part snapshot fits together.
pub fn check_part_snapshot(snap: &Snapshot, kind: ModelKind) -> CallResult {
    let p = snap
        .part
        .as_ref()
        .ok_or_else(|| Failure::error("the FMU state is not one of a Bridge or Vehicle2DOF"))?;
    if p.kind != kind {
        return Err(Failure::error(format!(
            "the FMU state belongs to {}, not to {}",
            p.kind.identifier(),
            kind.identifier()
        )));
    }
    let needs = check_mode_for_restore(snap.mode)?;
    let has = match kind {
        ModelKind::Bridge => p.beam.is_some(),
        _ => p.vehicle.is_some(),
    };
    if (p.beam.is_some() && p.vehicle.is_some()) || snap.sim.is_some() {
        return Err(Failure::error(
            "the FMU state is inconsistent: foreign physics",
        ));
    }
    if needs.is_some_and(|n| n != has) {
        return Err(Failure::error(format!(
            "the FMU state is inconsistent: mode {} {} a physics state",
            snap.mode.name(),
            if has { "with" } else { "without" }
        )));
    }
    // A physics state was made with valid parameters (fmi2ExitInitializationMode checks
    // them); restoring rebuilds the physics from them, so an invalid one (e.g. beam.modes =
    // 2^31 − 1, whose beam would never be built) is refused here.
    if has {
        for &q in kind.params() {
            q.check(snap.params.get(q))
                .map_err(|e| Failure::error(format!("the FMU state is inconsistent: {e}")))?;
        }
    }
    if !snap.time.is_finite() || !snap.start_time.is_finite() {
        return Err(Failure::error("the FMU state has a non-finite time"));
    }
    if let Some(stop) = snap.stop_time {
        if !(stop.is_finite() && stop >= snap.start_time) {
            return Err(Failure::error(format!(
                "the FMU state is inconsistent: stopTime = {stop}, startTime = {}",
                snap.start_time
            )));
        }
    }
    if p.loads.len() != MAX_LOADS || (has && !(1..=MAX_LOADS as i64).contains(&p.loads_count)) {
        return Err(Failure::error(
            "the FMU state is inconsistent: wrong number of loads",
        ));
    }
    let (t, finite) = match (&p.beam, &p.vehicle) {
        (Some(b), _) => (
            Some(b.t),
            b.coordinates_finite() && b.loads.len() as i64 == p.loads_count,
        ),
        (_, Some(v)) => (Some(v.t), v.body_finite()),
        _ => (None, true),
    };
    if !(finite && inputs_finite(&p.loads, &p.rails)) {
        return Err(Failure::error(
            "the FMU state holds non-finite or inconsistent physics values",
        ));
    }
    if let Some(t) = t {
        if t != snap.time {
            return Err(Failure::error(format!(
                "the FMU state is inconsistent: communication time {} but physics time {t}",
                snap.time
            )));
        }
    }
    Ok(())
}

/// Whether a snapshot in `mode` needs a physics state (`None`: either, in `error`).
fn check_mode_for_restore(mode: Mode) -> CallResult<Option<bool>> {
    match mode {
        Mode::Instantiated | Mode::InitializationMode => Ok(Some(false)),
        Mode::StepComplete | Mode::StepFailed | Mode::Terminated => Ok(Some(true)),
        Mode::Error => Ok(None),
        Mode::StepInProgress | Mode::StepCanceled | Mode::Fatal => Err(Failure::error(format!(
            "the FMU state has mode {}, which cannot be restored",
            mode.name()
        ))),
    }
}

// ----- the instance's part-specific methods -----

impl Instance {
    /// A new instance of `kind` in state `instantiated`.
    pub fn new_model(
        kind: ModelKind,
        name: CString,
        logger: Logger,
        logging_on: bool,
    ) -> CallResult<Instance> {
        let mut inst = Instance::new(name, logger, logging_on)?;
        if kind != ModelKind::VehicleBridge {
            inst.part = Some(Box::new(Part::new(kind)));
        }
        Ok(inst)
    }

    /// The model of this instance.
    pub fn model(&self) -> ModelKind {
        self.part
            .as_ref()
            .map_or(ModelKind::VehicleBridge, |p| p.kind)
    }

    fn part_mut(&mut self) -> CallResult<&mut Part> {
        self.part
            .as_deref_mut()
            .ok_or_else(|| Failure::error("internal error: not a Bridge or Vehicle2DOF"))
    }

    pub(crate) fn exit_initialization_mode_part(&mut self) -> CallResult {
        let (params, start) = (self.params.clone(), self.start_time);
        let part = self.part_mut()?;
        match part.build(&params, start) {
            Ok(ph) => {
                part.physics = Some(ph);
                self.time = self.start_time;
                self.mode = Mode::StepComplete;
                self.log_event("initialization complete");
                Ok(())
            }
            Err(e) => {
                self.mode = Mode::Error;
                Err(Failure::error(format!("cannot initialize: {e}")))
            }
        }
    }

    pub(crate) fn reset_part(&mut self) -> CallResult {
        let kind = self.model();
        self.params = super::variables::start_params().map_err(Failure::error)?;
        self.part = Some(Box::new(Part::new(kind)));
        self.mode = Mode::Instantiated;
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.log_event("reset to the start values");
        Ok(())
    }

    /// The step from the current time to `target` (already checked against the time and the
    /// stop time).
    pub(crate) fn do_step_part(&mut self, target: f64) -> CallResult {
        let (t, params) = (self.time, self.params.clone());
        let h = target - t;
        let limit = super::instance::max_work_per_call();
        let part = self.part_mut()?;
        let (sub, per) = match &part.physics {
            Some(PartPhysics::Beam(b)) => (b.max_step(), params.beam.modes as f64 + 2.0),
            Some(PartPhysics::Vehicle(_)) => (crate::physics::vehicle::vehicle_step(&params), 2.0),
            None => return Err(Failure::error("no physics (internal error)")),
        };
        let work = ((h / sub).ceil() + 2.0 * MAX_LOADS as f64 + 1.0) * per;
        if work.is_nan() || work > limit {
            return Err(Failure::error(format!(
                "the step from t = {t} s by {h} s needs about {:.3e} internal steps of {sub:e} s, more than one call may take (work {work:e} > {limit:e}); split it into shorter communication steps",
                (h / sub).ceil()
            )));
        }
        // One call: the physics divides it into equal sub-steps of at most `sub` (a step
        // that is `sub` up to rounding stays one sub-step); the clock then takes the exact
        // target, so communication points do not accumulate rounding.
        let saved = part.clone();
        let mut result = match part.physics.as_mut() {
            Some(PartPhysics::Beam(b)) => b.advance(h).map(|()| b.set_time(target)),
            Some(PartPhysics::Vehicle(v)) => v.advance(h).map(|()| v.set_time(target)),
            None => Ok(()),
        }
        .map_err(|e| e.to_string());
        if result.is_ok() {
            part.sync_inputs();
            if !part.is_finite() {
                result = Err(format!(
                    "the state or the extrapolated inputs overflow (not finite) at t = {target}"
                ));
            }
        }
        match result {
            Ok(()) => {
                self.time = target;
                Ok(())
            }
            Err(e) => {
                // The instance keeps the state of its last successful communication point
                // (finite, at fmi2LastSuccessfulTime: its outputs and FMU state stay usable).
                *part = saved;
                self.mode = Mode::Error;
                Err(Failure::error(format!(
                    "the step from {t} to {target} failed: {e}"
                )))
            }
        }
    }

    fn resolve_part(&self, vr: u32) -> CallResult<PartVar> {
        PartVar::from_vr(self.model(), vr).ok_or_else(|| {
            Failure::error(format!(
                "unknown value reference {vr} (model {})",
                self.model().identifier()
            ))
        })
    }

    fn resolve_part_kind(&self, vr: u32, kind: ParamKind) -> CallResult<PartVar> {
        let v = self.resolve_part(vr)?;
        if v.kind() != kind {
            return Err(Failure::error(format!(
                "variable {} (value reference {vr}) is of type {}, not {}",
                v.name(),
                kind_name(v.kind()),
                kind_name(kind)
            )));
        }
        Ok(v)
    }

    /// Runs `f` on the physics object, or on a temporary one built from the current
    /// parameters and inputs when none exists yet (initialization mode, error state).
    fn with_physics<T>(&mut self, f: impl FnOnce(&mut PartPhysics, &Part) -> T) -> CallResult<T> {
        let (params, start) = (self.params.clone(), self.start_time);
        let part = self.part_mut()?;
        if part.physics.is_none() {
            let mut tmp = part
                .build(&params, start)
                .map_err(|e| Failure::error(format!("outputs are not available: {e}")))?;
            return Ok(f(&mut tmp, part));
        }
        let mut ph = part
            .physics
            .take()
            .ok_or_else(|| Failure::error("no physics"))?;
        let r = f(&mut ph, part);
        part.physics = Some(ph);
        Ok(r)
    }

    /// The value of output `var` (order 0) or its first time derivative (order 1).
    fn part_output(&mut self, var: PartVar, order: i32) -> CallResult<f64> {
        let speed = self.params.vehicle.speed;
        let ei = self.params.beam.ei;
        let length = self.params.beam.length;
        let r = self.with_physics(|ph, part| -> Result<f64, String> {
            let active = part.active_loads();
            Ok(match ph {
                PartPhysics::Beam(b) => {
                    let load_outside = |i: usize| i >= active;
                    match (var, order) {
                        (
                            PartVar::LoadDeflection(i)
                            | PartVar::LoadVelocity(i)
                            | PartVar::LoadVelocityPartial(i),
                            _,
                        ) if load_outside(i) => 0.0,
                        (PartVar::LoadDeflection(i), 0) => b.load_response(i).deflection,
                        (PartVar::LoadVelocity(i), 0) | (PartVar::LoadDeflection(i), 1) => {
                            b.load_response(i).velocity
                        }
                        (PartVar::LoadVelocityPartial(i), 0) => b.load_response(i).velocity_partial,
                        (PartVar::LoadVelocity(i) | PartVar::LoadVelocityPartial(i), 1) => {
                            let l = b.load(i);
                            let (_, w_tt, w_xt, w_xx) =
                                beam_second_derivatives(&b.state(), length, l.position);
                            let v = l.position_rate;
                            if matches!(var, PartVar::LoadVelocity(_)) {
                                w_tt + 2.0 * v * w_xt + v * v * w_xx
                            } else {
                                w_tt + v * w_xt
                            }
                        }
                        (PartVar::WMid, 0) => b.mid_span().0,
                        (PartVar::AMid, 0) => b.mid_span().1,
                        (PartVar::MMid, 0) => b.mid_span().2,
                        (PartVar::WMid | PartVar::MMid, 1) => {
                            let s = b.state();
                            let (mut w, mut m) = (0.0, 0.0);
                            for (i, qd) in s.q_rate.iter().enumerate() {
                                let n = i as f64 + 1.0;
                                let shape = (n * PI / 2.0).sin();
                                let k = n * PI / length;
                                w += shape * qd;
                                m += ei * k * k * shape * qd;
                            }
                            if var == PartVar::WMid {
                                w
                            } else {
                                m
                            }
                        }
                        (PartVar::AMid, _) => {
                            return Err(
                                "the derivative of a_mid (the mid-span jerk) is not available"
                                    .into(),
                            )
                        }
                        _ => return Err(format!("{} is not an output", var.name())),
                    }
                }
                PartPhysics::Vehicle(v) => {
                    let o = v.outputs();
                    let acc = v.state().body_acc;
                    match (var, order) {
                        (PartVar::Q1, 0) => o.q1,
                        (PartVar::Q2, 0) => o.q2,
                        (PartVar::Q1, _) => o.q1_rate,
                        (PartVar::Q2, _) => o.q2_rate,
                        (PartVar::XRear, 0) => o.x_rear,
                        (PartVar::XFront, 0) => o.x_front,
                        (PartVar::XRear | PartVar::XFront, _) => speed,
                        (PartVar::U, 0) => o.u,
                        (PartVar::Theta, 0) => o.theta,
                        (PartVar::U, _) | (PartVar::URate, 0) => o.u_rate,
                        (PartVar::Theta, _) | (PartVar::ThetaRate, 0) => o.theta_rate,
                        (PartVar::URate, _) => acc[0],
                        (PartVar::ThetaRate, _) => acc[1],
                        _ => return Err(format!("{} is not an output", var.name())),
                    }
                }
            })
        })?;
        let x = r.map_err(Failure::error)?;
        // Finite inputs can still overflow an output (e.g. rail[1].velocity = -1.8e308 makes
        // Q1 = c·(ż − ṙ) infinite); a non-finite number is refused, never returned with fmi2OK.
        if !x.is_finite() {
            return Err(Failure::error(format!(
                "{}{} = {x} is not finite: the inputs or the state overflow",
                if order == 0 { "" } else { "the derivative of " },
                var.name()
            )));
        }
        Ok(x)
    }

    /// `fmi2GetReal` of a part.
    pub(crate) fn get_real_part(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let var = self.resolve_part_kind(vr, ParamKind::Real)?;
            *slot = match var.causality() {
                PartCausality::Parameter => match var {
                    PartVar::Param(p) => match self.params.get(p) {
                        ParamValue::Real(x) => x,
                        _ => return Err(Failure::error("internal type error")),
                    },
                    _ => return Err(Failure::error("internal type error")),
                },
                PartCausality::Input => self
                    .part_mut()?
                    .input(var)
                    .ok_or_else(|| Failure::error("internal error: not an input"))?,
                PartCausality::Output => self.part_output(var, 0)?,
            };
        }
        Ok(())
    }

    /// `fmi2GetInteger` of a part.
    pub(crate) fn get_integer_part(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let var = self.resolve_part_kind(vr, ParamKind::Integer)?;
            let n = match var {
                PartVar::LoadsCount => self.part_mut()?.loads_count,
                PartVar::Param(p) => match self.params.get(p) {
                    ParamValue::Integer(n) => n,
                    _ => return Err(Failure::error("internal type error")),
                },
                _ => return Err(Failure::error("internal type error")),
            };
            *slot = i32::try_from(n)
                .map_err(|_| Failure::error(format!("value {n} does not fit an fmi2Integer")))?;
        }
        Ok(())
    }

    /// `fmi2GetBoolean`, `fmi2GetString`, `fmi2SetString` of a part: no such variables.
    pub(crate) fn no_variables_of_type_part(&self, vrs: &[u32], type_name: &str) -> CallResult {
        match vrs.first() {
            None => Ok(()),
            Some(&vr) => {
                let v = self.resolve_part(vr)?;
                Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is of type {}, not {type_name}",
                    v.name(),
                    kind_name(v.kind())
                )))
            }
        }
    }

    /// `fmi2SetReal`/`fmi2SetInteger`/`fmi2SetBoolean` of a part; every value reference is
    /// checked before any value is written.
    pub(crate) fn set_part(
        &mut self,
        vrs: &[u32],
        values: &[ParamValue],
        kind: ParamKind,
    ) -> CallResult {
        let mut targets = Vec::with_capacity(vrs.len());
        for (&vr, &value) in vrs.iter().zip(values) {
            let var = self.resolve_part_kind(vr, kind)?;
            match var.causality() {
                PartCausality::Parameter => {
                    if !matches!(self.mode, Mode::Instantiated | Mode::InitializationMode) {
                        return Err(Failure::error(format!(
                            "parameter {} (value reference {vr}) has variability fixed and cannot be set after initialization (state {})",
                            var.name(),
                            self.mode.name()
                        )));
                    }
                }
                PartCausality::Input => {
                    if let ParamValue::Real(x) = value {
                        if !x.is_finite() {
                            return Err(Failure::error(format!(
                                "input {} (value reference {vr}) = {x} is not finite",
                                var.name()
                            )));
                        }
                    }
                }
                PartCausality::Output => {
                    return Err(Failure::error(format!(
                        "variable {} (value reference {vr}) is an output and cannot be set",
                        var.name()
                    )))
                }
            }
            targets.push((var, value));
        }
        // Finite inputs can still overflow the accelerations (e.g. load[1].force = 1.8e308
        // after -1.8e308): such a call is refused and undone, or every later output and the
        // FMU state would be non-finite.
        let saved = targets
            .iter()
            .any(|(v, _)| v.causality() == PartCausality::Input)
            .then(|| self.part.clone());
        let mut inputs_changed = false;
        for (var, value) in targets {
            match (var, value) {
                (PartVar::Param(p), _) => {
                    if let Err(e) = p.check(value) {
                        self.log_warning(&format!(
                            "{e}; fmi2ExitInitializationMode will refuse it unless it is corrected"
                        ));
                    }
                    self.params
                        .set(p, value)
                        .map_err(|e| Failure::error(e.to_string()))?;
                }
                (PartVar::LoadsCount, ParamValue::Integer(n)) => {
                    if !(1..=MAX_LOADS as i64).contains(&n) {
                        self.log_warning(&format!(
                            "parameter loads.count = {n} is invalid: allowed [1, {MAX_LOADS}]; fmi2ExitInitializationMode will refuse it unless it is corrected"
                        ));
                    }
                    self.part_mut()?.loads_count = n;
                }
                (_, ParamValue::Real(x)) => {
                    let part = self.part_mut()?;
                    match var {
                        PartVar::LoadPosition(i) => {
                            part.loads[i].position = x;
                            part.loads[i].position_rate = 0.0;
                        }
                        PartVar::LoadForce(i) => {
                            part.loads[i].force = x;
                            part.loads[i].force_rate = 0.0;
                        }
                        PartVar::RailDeflection(a) => {
                            part.rails[a].deflection = x;
                            part.rails[a].deflection_rate = 0.0;
                        }
                        PartVar::RailVelocity(a) => {
                            part.rails[a].velocity = x;
                            part.rails[a].velocity_rate = 0.0;
                        }
                        _ => return Err(Failure::error("internal type error")),
                    }
                    inputs_changed = true;
                }
                _ => return Err(Failure::error("internal type error")),
            }
        }
        if inputs_changed {
            let part = self.part_mut()?;
            part.apply_inputs();
            if !part.is_finite() {
                if let Some(saved) = saved {
                    self.part = saved;
                }
                return Err(Failure::error(
                    "the inputs overflow the model (its accelerations would not be finite); refused, the inputs are unchanged",
                ));
            }
        }
        Ok(())
    }

    /// `fmi2SetRealInputDerivatives`.
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> CallResult {
        let mut targets = Vec::with_capacity(vrs.len());
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let var = self.resolve_part(vr)?;
            if var.causality() != PartCausality::Input {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is not an input",
                    var.name()
                )));
            }
            if order != 1 {
                return Err(Failure::error(format!(
                    "order {order} for {} is not supported: inputs are extrapolated linearly, only order 1 is accepted",
                    var.name()
                )));
            }
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "derivative of {} = {value} is not finite",
                    var.name()
                )));
            }
            targets.push((var, value));
        }
        let part = self.part_mut()?;
        for (var, d) in targets {
            match var {
                PartVar::LoadPosition(i) => part.loads[i].position_rate = d,
                PartVar::LoadForce(i) => part.loads[i].force_rate = d,
                PartVar::RailDeflection(a) => part.rails[a].deflection_rate = d,
                PartVar::RailVelocity(a) => part.rails[a].velocity_rate = d,
                _ => return Err(Failure::error("internal error: not an input")),
            }
        }
        part.apply_inputs();
        Ok(())
    }

    /// `fmi2GetRealOutputDerivatives`.
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> CallResult {
        for ((&vr, &order), slot) in vrs.iter().zip(orders).zip(out.iter_mut()) {
            let var = self.resolve_part(vr)?;
            if var.causality() != PartCausality::Output {
                return Err(Failure::error(format!(
                    "variable {} (value reference {vr}) is not an output",
                    var.name()
                )));
            }
            if order != 1 {
                return Err(Failure::error(format!(
                    "order {order} for {} is not supported (maxOutputDerivativeOrder=\"1\")",
                    var.name()
                )));
            }
            *slot = self.part_output(var, 1)?;
        }
        Ok(())
    }

    /// The part of a snapshot.
    pub(crate) fn part_snapshot(&self) -> Option<PartSnapshot> {
        self.part.as_ref().map(|p| p.snapshot())
    }

    /// Restores a part snapshot; on failure the instance is unchanged.
    pub(crate) fn restore_part(&mut self, snap: &Snapshot) -> CallResult {
        let kind = self.model();
        check_part_snapshot(snap, kind)?;
        let ps = snap
            .part
            .as_ref()
            .ok_or_else(|| Failure::error("internal error: no part"))?;
        let mut part = Part::new(kind);
        part.loads_count = ps.loads_count;
        for (slot, l) in part.loads.iter_mut().zip(&ps.loads) {
            *slot = *l;
        }
        part.rails = ps.rails;
        let fail = |e: String| Failure::error(format!("cannot restore the FMU state: {e}"));
        part.physics = match (&ps.beam, &ps.vehicle) {
            (Some(s), _) => {
                let n = usize::try_from(ps.loads_count).map_err(|e| fail(e.to_string()))?;
                let mut b = LoadedBeam::new(&snap.params.beam, &snap.params.solver, n)
                    .map_err(|e| fail(e.to_string()))?;
                b.restore(s).map_err(|e| fail(e.to_string()))?;
                Some(PartPhysics::Beam(b))
            }
            (_, Some(s)) => {
                let mut v = Vehicle::new(&snap.params).map_err(|e| fail(e.to_string()))?;
                v.restore(s).map_err(|e| fail(e.to_string()))?;
                Some(PartPhysics::Vehicle(v))
            }
            _ => None,
        };
        self.mode = snap.mode;
        self.params = snap.params.clone();
        self.start_time = snap.start_time;
        self.stop_time = snap.stop_time;
        self.time = snap.time;
        self.part = Some(Box::new(part));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_round_trip_and_names_are_unique() {
        for kind in [ModelKind::Bridge, ModelKind::Vehicle2DOF] {
            let all = PartVar::all(kind);
            for &v in &all {
                assert_eq!(PartVar::from_vr(kind, v.vr()), Some(v), "{}", v.name());
            }
            let mut names: Vec<_> = all.iter().map(|v| v.name()).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), all.len());
            let mut vrs: Vec<_> = all.iter().map(|v| v.vr()).collect();
            vrs.sort();
            vrs.dedup();
            assert_eq!(vrs.len(), all.len());
            for vr in 0..3000 {
                if let Some(v) = PartVar::from_vr(kind, vr) {
                    assert!(all.contains(&v), "{vr}");
                }
            }
        }
    }

    #[test]
    fn guids_differ() {
        let g: Vec<_> = ModelKind::ALL.iter().map(|k| k.guid().unwrap()).collect();
        assert_ne!(g[0], g[1]);
        assert_ne!(g[1], g[2]);
        assert_ne!(g[0], g[2]);
        for k in ModelKind::ALL {
            assert_eq!(ModelKind::from_guid(k.guid().unwrap()), Some(k));
        }
    }
}
