//! Parameters of the vehicle–beam system, their names, units and valid ranges.
//!
//! One table ([`ParamId::ALL`]) names every parameter exactly as the CLI (`--set NAME=VALUE`),
//! the TOML files and the FMU's modelDescription spell it; the FMI layer builds its parameter
//! variables from this table, so the names cannot drift.
//!
//! Thesis notation (chapter 2): vehicle mass M, pitch inertia J, per-axle spring k and dashpot c,
//! wheelbase W, speed v; beam span L, bending stiffness EI, mass per length ρA = ρ·A, N modes.

use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;

/// The accepted spellings of a boolean parameter in `--set` and as a TOML string.
pub const BOOLEAN_SPELLINGS: &str = "true or false (any letter case; not 1 or 0)";

/// `true`/`false` in any letter case; anything else, 1 and 0 included, is `None`.
pub fn parse_boolean(text: &str) -> Option<bool> {
    let text = text.trim();
    if text.eq_ignore_ascii_case("true") {
        Some(true)
    } else if text.eq_ignore_ascii_case("false") {
        Some(false)
    } else {
        None
    }
}

/// A TOML boolean, or a string [`parse_boolean`] accepts; in binary formats a bool.
fn boolean_or_word<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    struct Spelled;
    impl serde::de::Visitor<'_> for Spelled {
        type Value = bool;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str(BOOLEAN_SPELLINGS)
        }
        fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<bool, E> {
            Ok(b)
        }
        fn visit_str<E: serde::de::Error>(self, w: &str) -> Result<bool, E> {
            parse_boolean(w).ok_or_else(|| E::invalid_value(serde::de::Unexpected::Str(w), &self))
        }
    }
    // Binary formats (postcard, for the FMU state) are not self-describing: plain bool there.
    if d.is_human_readable() {
        d.deserialize_any(Spelled)
    } else {
        bool::deserialize(d)
    }
}

/// Largest number of beam modes accepted (`beam.modes`).
pub const MAX_MODES: i64 = 1000;

/// The 2-DOF vehicle (thesis Figure 2.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Body mass M [kg].
    pub mass: f64,
    /// Pitch inertia J about the centre of gravity [kg·m²].
    pub inertia: f64,
    /// Spring stiffness k of one axle [N/m].
    pub stiffness: f64,
    /// Dashpot coefficient c of one axle [N·s/m].
    pub damping: f64,
    /// Wheelbase W, distance between the axles [m].
    pub wheelbase: f64,
    /// Constant forward speed v [m/s].
    pub speed: f64,
}

/// The simply supported Euler–Bernoulli beam (thesis Figure 2.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamParams {
    /// Span L [m].
    pub length: f64,
    /// Cross-sectional area A [m²].
    pub area: f64,
    /// Density ρ [kg/m³].
    pub density: f64,
    /// Bending stiffness EI [N·m²].
    #[serde(rename = "EI")]
    pub ei: f64,
    /// Number of modes N retained in the modal sum [-].
    pub modes: i64,
    /// Modal damping ratio ζ, the same for every mode [-].
    #[serde(rename = "dampingRatio", default)]
    pub damping_ratio: f64,
}

/// Which rate of the spring's relative displacement the dashpot sees.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// `true`: the total derivative d/dt w(x_a(t), t) = ∂w/∂t + v·∂w/∂x (physical);
    /// `false`: the partial derivative ∂w/∂t of the thesis' eqs. 2.3–2.4.
    #[serde(
        rename = "totalDerivative",
        default = "default_true",
        deserialize_with = "boolean_or_word"
    )]
    pub total_derivative: bool,
}

/// Integrator settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    /// Internal time step [s]; 0 selects the automatic step.
    #[serde(default)]
    pub step: f64,
    /// Generalized-α spectral radius at infinite frequency ρ∞ [-]; 1 is Newmark's average
    /// acceleration (no numerical damping), smaller values damp unresolved modes harder.
    #[serde(rename = "rhoInfinity", default = "default_rho_infinity")]
    pub rho_infinity: f64,
    /// Relative local error allowed per step of the error-controlled automatic step
    /// (`step = 0`) [-]; 0 takes the fixed rule-based automatic step instead. Not used with a
    /// fixed `step` (see docs/integrator.md).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
}

/// Every parameter of one simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub vehicle: VehicleParams,
    pub beam: BeamParams,
    /// Gravitational acceleration g [m/s²].
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    #[serde(default)]
    pub contact: ContactParams,
    #[serde(default)]
    pub solver: SolverParams,
}

fn default_true() -> bool {
    true
}
fn default_gravity() -> f64 {
    9.81
}
/// Default ρ∞: with the tuned modes, 0.8 meets the accuracy targets at 100 steps per period
/// (docs/integrator.md#tuned-modes) and still damps unresolved modes (to a tenth in 10 steps).
fn default_rho_infinity() -> f64 {
    0.8
}
/// Default of `solver.tolerance`, chosen so that the presets and an HSLM-A1 crossing meet the
/// accuracy targets of docs/integrator.md.
pub const DEFAULT_TOLERANCE: f64 = 0.0;
fn default_tolerance() -> f64 {
    DEFAULT_TOLERANCE
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            total_derivative: true,
        }
    }
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            step: 0.0,
            rho_infinity: default_rho_infinity(),
            tolerance: default_tolerance(),
        }
    }
}

/// The type of a parameter's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    Real,
    Integer,
    Boolean,
}

/// A parameter value of any kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    Real(f64),
    Integer(i64),
    Boolean(bool),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Real(x) => write!(f, "{x}"),
            ParamValue::Integer(n) => write!(f, "{n}"),
            ParamValue::Boolean(b) => write!(f, "{b}"),
        }
    }
}

/// A rejected parameter: its name, the offending value and what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamError {
    /// The value lies outside the documented range (or is not finite).
    OutOfRange {
        name: &'static str,
        value: String,
        allowed: String,
    },
    /// No parameter has this name.
    UnknownName(String),
    /// The text could not be read as the parameter's type.
    Unparsable {
        name: &'static str,
        text: String,
        expected: &'static str,
    },
    /// A preset name that does not exist.
    UnknownPreset(String),
    /// A configuration file that could not be read or parsed.
    Config(String),
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::OutOfRange {
                name,
                value,
                allowed,
            } => write!(
                f,
                "parameter {name} = {value} is invalid: allowed {allowed}"
            ),
            ParamError::UnknownName(n) => {
                let names: Vec<&str> = ParamId::ALL.iter().map(|p| p.name()).collect();
                write!(
                    f,
                    "unknown parameter '{n}'; known parameters: {}",
                    names.join(", ")
                )
            }
            ParamError::Unparsable {
                name,
                text,
                expected,
            } => write!(f, "parameter {name}: cannot read '{text}' as {expected}"),
            ParamError::UnknownPreset(n) => write!(
                f,
                "unknown preset '{n}'; presets: {}",
                PRESET_NAMES.join(", ")
            ),
            ParamError::Config(msg) => write!(f, "configuration: {msg}"),
        }
    }
}

impl std::error::Error for ParamError {}

macro_rules! param_table {
    ($( $id:ident => $name:literal, $kind:ident, $unit:literal, $min:expr, $max:expr, $desc:literal; )*) => {
        /// Identifies one parameter; the single source of the parameter names.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum ParamId { $( $id, )* }

        impl ParamId {
            /// Every parameter, in the order they are listed everywhere.
            pub const ALL: &'static [ParamId] = &[ $( ParamId::$id, )* ];

            /// Dotted name as used in the CLI, TOML files and the FMU.
            pub fn name(self) -> &'static str {
                match self { $( ParamId::$id => $name, )* }
            }
            /// Value type.
            pub fn kind(self) -> ParamKind {
                match self { $( ParamId::$id => ParamKind::$kind, )* }
            }
            /// SI unit ("" for dimensionless, integers and booleans).
            pub fn unit(self) -> &'static str {
                match self { $( ParamId::$id => $unit, )* }
            }
            /// Inclusive valid range (ignored for booleans).
            pub fn range(self) -> (f64, f64) {
                match self { $( ParamId::$id => ($min, $max), )* }
            }
            /// One-line description.
            pub fn description(self) -> &'static str {
                match self { $( ParamId::$id => $desc, )* }
            }
        }
    };
}

param_table! {
    VehicleMass => "vehicle.mass", Real, "kg", 1e-3, 1e8, "Vehicle body mass M";
    VehicleInertia => "vehicle.inertia", Real, "kg.m2", 1e-3, 1e10, "Vehicle pitch inertia J about its centre of gravity";
    VehicleStiffness => "vehicle.stiffness", Real, "N/m", 1e-3, 1e14, "Suspension spring stiffness k per axle";
    VehicleDamping => "vehicle.damping", Real, "N.s/m", 0.0, 1e10, "Suspension dashpot coefficient c per axle";
    VehicleWheelbase => "vehicle.wheelbase", Real, "m", 1e-4, 1e4, "Wheelbase W between rear and front axle";
    VehicleSpeed => "vehicle.speed", Real, "m/s", 1e-2, 1e4, "Constant vehicle speed v";
    BeamLength => "beam.length", Real, "m", 1e-2, 1e5, "Span L of the simply supported beam";
    BeamArea => "beam.area", Real, "m2", 1e-6, 1e4, "Cross-sectional area A";
    BeamDensity => "beam.density", Real, "kg/m3", 1e-3, 1e6, "Density rho (mass per length rho*A)";
    BeamEi => "beam.EI", Real, "N.m2", 1e-3, 1e16, "Bending stiffness EI";
    BeamModes => "beam.modes", Integer, "", 1.0, MAX_MODES as f64, "Number of modes sin(n*pi*x/L) in the modal sum";
    BeamDampingRatio => "beam.dampingRatio", Real, "1", 0.0, 1.0, "Modal damping ratio zeta, the same for every mode";
    Gravity => "gravity", Real, "m/s2", 0.0, 1e3, "Gravitational acceleration g";
    ContactTotalDerivative => "contact.totalDerivative", Boolean, "", 0.0, 1.0, "true: dashpot rate is the total derivative dw/dt + v*dw/dx under the axle; false: the thesis' partial derivative";
    SolverStep => "solver.step", Real, "s", 0.0, 1.0, "Internal integration step; 0 selects the automatic step";
    SolverRhoInfinity => "solver.rhoInfinity", Real, "1", 0.0, 1.0, "Generalized-alpha spectral radius at infinite frequency (1 = Newmark average acceleration)";
    SolverTolerance => "solver.tolerance", Real, "1", 0.0, 1e-1, "Relative local error per step of the error-controlled automatic step (solver.step = 0); 0 selects the fixed rule-based automatic step";
}

impl ParamId {
    /// Looks a parameter up by its dotted name.
    pub fn from_name(name: &str) -> Result<ParamId, ParamError> {
        ParamId::ALL
            .iter()
            .copied()
            .find(|p| p.name() == name)
            .ok_or_else(|| ParamError::UnknownName(name.to_string()))
    }

    /// A TOML value as this parameter's type: integers are accepted for reals and
    /// [`parse_boolean`] strings for booleans; nothing is converted otherwise.
    fn value_from_toml(self, value: &toml::Value) -> Result<ParamValue, ParamError> {
        use toml::Value as T;
        let (parsed, expected) = match (self.kind(), value) {
            (ParamKind::Real, T::Float(x)) => (Some(ParamValue::Real(*x)), ""),
            (ParamKind::Real, T::Integer(n)) => (Some(ParamValue::Real(*n as f64)), ""),
            (ParamKind::Real, _) => (None, "a number"),
            (ParamKind::Integer, T::Integer(n)) => (Some(ParamValue::Integer(*n)), ""),
            (ParamKind::Integer, _) => (None, "an integer"),
            (ParamKind::Boolean, T::Boolean(b)) => (Some(ParamValue::Boolean(*b)), ""),
            (ParamKind::Boolean, T::String(w)) => {
                (parse_boolean(w).map(ParamValue::Boolean), BOOLEAN_SPELLINGS)
            }
            (ParamKind::Boolean, _) => (None, BOOLEAN_SPELLINGS),
        };
        parsed.ok_or_else(|| ParamError::Unparsable {
            name: self.name(),
            text: match value {
                T::String(w) => w.clone(),
                other => other.to_string(),
            },
            expected,
        })
    }

    fn allowed_text(self) -> String {
        let (lo, hi) = self.range();
        match self {
            ParamId::SolverStep => format!("0 (automatic) or [1e-9, {hi}]"),
            ParamId::SolverTolerance => format!("0 (rule-based step) or [1e-12, {hi}]"),
            ParamId::ContactTotalDerivative => BOOLEAN_SPELLINGS.to_string(),
            _ => format!("[{lo}, {hi}]"),
        }
    }

    /// Checks one value against this parameter's range.
    pub fn check(self, value: ParamValue) -> Result<(), ParamError> {
        let (lo, hi) = self.range();
        let x = match (self.kind(), value) {
            (ParamKind::Real, ParamValue::Real(x)) => x,
            (ParamKind::Integer, ParamValue::Integer(n)) => n as f64,
            (ParamKind::Boolean, ParamValue::Boolean(_)) => return Ok(()),
            _ => {
                return Err(ParamError::OutOfRange {
                    name: self.name(),
                    value: value.to_string(),
                    allowed: format!("a value of type {:?}", self.kind()),
                })
            }
        };
        let in_range = x.is_finite() && x >= lo && x <= hi;
        let ok = match self {
            ParamId::SolverStep => x == 0.0 || (in_range && x >= 1e-9),
            ParamId::SolverTolerance => x == 0.0 || (in_range && x >= 1e-12),
            _ => in_range,
        };
        if ok {
            Ok(())
        } else {
            Err(ParamError::OutOfRange {
                name: self.name(),
                value: value.to_string(),
                allowed: self.allowed_text(),
            })
        }
    }
}

/// Names of the built-in presets.
pub const PRESET_NAMES: &[&str] = &["thesis-appendix", "train-bridge", "hyperloop-tube"];

const PRESET_THESIS_APPENDIX: &str = include_str!("../../presets/thesis-appendix.toml");
const PRESET_TRAIN_BRIDGE: &str = include_str!("../../presets/train-bridge.toml");
const PRESET_HYPERLOOP_TUBE: &str = include_str!("../../presets/hyperloop-tube.toml");

impl Params {
    /// A built-in preset by name (`thesis-appendix`, `train-bridge`, `hyperloop-tube`).
    pub fn preset(name: &str) -> Result<Params, ParamError> {
        let text = match name {
            "thesis-appendix" => PRESET_THESIS_APPENDIX,
            "train-bridge" => PRESET_TRAIN_BRIDGE,
            "hyperloop-tube" => PRESET_HYPERLOOP_TUBE,
            _ => return Err(ParamError::UnknownPreset(name.to_string())),
        };
        Params::from_toml(text)
    }

    /// Parses and validates a TOML configuration.
    pub fn from_toml(text: &str) -> Result<Params, ParamError> {
        let p: Params = toml::from_str(text).map_err(|e| ParamError::Config(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// `self` with the parameters a TOML text sets laid over it: any subset of the keys of a
    /// full configuration, in partial tables or as dotted keys. Each key is looked up in
    /// [`ParamId::ALL`], so an unknown key is refused by name; values are range-checked.
    pub fn overlay_toml(&self, text: &str) -> Result<Params, ParamError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ParamError::Config(e.to_string()))?;
        let mut p = self.clone();
        p.overlay_table(&table, "")?;
        p.validate()?;
        Ok(p)
    }

    fn overlay_table(&mut self, table: &toml::Table, prefix: &str) -> Result<(), ParamError> {
        for (key, value) in table {
            let name = format!("{prefix}{key}");
            if let toml::Value::Table(inner) = value {
                self.overlay_table(inner, &format!("{name}."))?;
                continue;
            }
            let id = ParamId::from_name(&name)?;
            let value = id.value_from_toml(value)?;
            id.check(value)?;
            self.set(id, value)?;
        }
        Ok(())
    }

    /// Serializes to TOML (the format of the preset files).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every parameter against its range; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        for &id in ParamId::ALL {
            id.check(self.get(id))?;
        }
        Ok(())
    }

    /// Reads one parameter.
    pub fn get(&self, id: ParamId) -> ParamValue {
        use ParamValue::*;
        match id {
            ParamId::VehicleMass => Real(self.vehicle.mass),
            ParamId::VehicleInertia => Real(self.vehicle.inertia),
            ParamId::VehicleStiffness => Real(self.vehicle.stiffness),
            ParamId::VehicleDamping => Real(self.vehicle.damping),
            ParamId::VehicleWheelbase => Real(self.vehicle.wheelbase),
            ParamId::VehicleSpeed => Real(self.vehicle.speed),
            ParamId::BeamLength => Real(self.beam.length),
            ParamId::BeamArea => Real(self.beam.area),
            ParamId::BeamDensity => Real(self.beam.density),
            ParamId::BeamEi => Real(self.beam.ei),
            ParamId::BeamModes => Integer(self.beam.modes),
            ParamId::BeamDampingRatio => Real(self.beam.damping_ratio),
            ParamId::Gravity => Real(self.gravity),
            ParamId::ContactTotalDerivative => Boolean(self.contact.total_derivative),
            ParamId::SolverStep => Real(self.solver.step),
            ParamId::SolverRhoInfinity => Real(self.solver.rho_infinity),
            ParamId::SolverTolerance => Real(self.solver.tolerance),
        }
    }

    /// Writes one parameter without range checking (call [`Params::validate`] before use);
    /// a value of the wrong kind is refused.
    pub fn set(&mut self, id: ParamId, value: ParamValue) -> Result<(), ParamError> {
        use ParamValue::*;
        let wrong = || ParamError::OutOfRange {
            name: id.name(),
            value: value.to_string(),
            allowed: format!("a value of type {:?}", id.kind()),
        };
        match (id, value) {
            (ParamId::VehicleMass, Real(x)) => self.vehicle.mass = x,
            (ParamId::VehicleInertia, Real(x)) => self.vehicle.inertia = x,
            (ParamId::VehicleStiffness, Real(x)) => self.vehicle.stiffness = x,
            (ParamId::VehicleDamping, Real(x)) => self.vehicle.damping = x,
            (ParamId::VehicleWheelbase, Real(x)) => self.vehicle.wheelbase = x,
            (ParamId::VehicleSpeed, Real(x)) => self.vehicle.speed = x,
            (ParamId::BeamLength, Real(x)) => self.beam.length = x,
            (ParamId::BeamArea, Real(x)) => self.beam.area = x,
            (ParamId::BeamDensity, Real(x)) => self.beam.density = x,
            (ParamId::BeamEi, Real(x)) => self.beam.ei = x,
            (ParamId::BeamModes, Integer(n)) => self.beam.modes = n,
            (ParamId::BeamDampingRatio, Real(x)) => self.beam.damping_ratio = x,
            (ParamId::Gravity, Real(x)) => self.gravity = x,
            (ParamId::ContactTotalDerivative, Boolean(b)) => self.contact.total_derivative = b,
            (ParamId::SolverStep, Real(x)) => self.solver.step = x,
            (ParamId::SolverRhoInfinity, Real(x)) => self.solver.rho_infinity = x,
            (ParamId::SolverTolerance, Real(x)) => self.solver.tolerance = x,
            _ => return Err(wrong()),
        }
        Ok(())
    }

    /// Parses `NAME=VALUE` text (as given to `--set`) and applies it, checking the range.
    pub fn set_from_text(&mut self, assignment: &str) -> Result<(), ParamError> {
        let (name, text) = assignment.split_once('=').ok_or_else(|| {
            ParamError::Config(format!("expected NAME=VALUE, got '{assignment}'"))
        })?;
        let id = ParamId::from_name(name.trim())?;
        let text = text.trim();
        let value = match id.kind() {
            ParamKind::Real => text
                .parse::<f64>()
                .map(ParamValue::Real)
                .map_err(|_| "a number"),
            ParamKind::Integer => text
                .parse::<i64>()
                .map(ParamValue::Integer)
                .map_err(|_| "an integer"),
            ParamKind::Boolean => parse_boolean(text)
                .map(ParamValue::Boolean)
                .ok_or(BOOLEAN_SPELLINGS),
        }
        .map_err(|expected| ParamError::Unparsable {
            name: id.name(),
            text: text.to_string(),
            expected,
        })?;
        id.check(value)?;
        self.set(id, value)
    }

    /// Mass per unit length ρA [kg/m].
    pub fn mass_per_length(&self) -> f64 {
        self.beam.density * self.beam.area
    }

    /// Time at which the rear axle leaves the beam, (L + W)/v [s].
    pub fn crossing_time(&self) -> f64 {
        (self.beam.length + self.vehicle.wheelbase) / self.vehicle.speed
    }

    /// First natural circular frequency of the beam ω₁ = (π/L)²·√(EI/ρA) [rad/s].
    pub fn first_beam_frequency(&self) -> f64 {
        (std::f64::consts::PI / self.beam.length).powi(2)
            * (self.beam.ei / self.mass_per_length()).sqrt()
    }

    /// Default end time: the crossing plus two periods of the first beam mode [s].
    pub fn default_end_time(&self) -> f64 {
        self.crossing_time() + 2.0 * 2.0 * std::f64::consts::PI / self.first_beam_frequency()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_and_validate() {
        for name in PRESET_NAMES {
            let p = Params::preset(name).unwrap();
            assert_eq!(p.beam.modes, 5, "{name}");
            assert!(p.contact.total_derivative);
        }
        let train = Params::preset("train-bridge").unwrap();
        assert_eq!(train.vehicle.mass, 28950.0);
        assert_eq!(train.beam.ei, 6.28e12);
    }

    #[test]
    fn names_round_trip() {
        for &id in ParamId::ALL {
            assert_eq!(ParamId::from_name(id.name()).unwrap(), id);
        }
    }

    #[test]
    fn invalid_values_name_the_parameter() {
        let mut p = Params::preset("train-bridge").unwrap();
        for bad in [
            "vehicle.mass=-1",
            "vehicle.mass=nan",
            "beam.modes=1001",
            "beam.length=0",
        ] {
            let err = p.set_from_text(bad).unwrap_err().to_string();
            let name = bad.split('=').next().unwrap();
            assert!(err.contains(name), "{err}");
        }
        p.vehicle.stiffness = f64::INFINITY;
        let err = p.validate().unwrap_err().to_string();
        assert!(
            err.contains("vehicle.stiffness") && err.contains("inf"),
            "{err}"
        );
    }

    /// A config with only the required keys, the rest at their serde defaults.
    const MINIMAL_FULL: &str = "[vehicle]\nmass = 140.0\ninertia = 167\nstiffness = 5000.0\n\
        damping = 1e4\nwheelbase = 2.0\nspeed = 2.0\n[beam]\nlength = 20.0\narea = 0.4\n\
        density = 2400.0\nEI = 9e7\nmodes = 5\n";

    #[test]
    fn a_partial_config_overlays_the_preset() {
        let train = Params::preset("train-bridge").unwrap();
        let p = train.overlay_toml("[vehicle]\nspeed = 80").unwrap();
        let mut expected = train.clone();
        expected.vehicle.speed = 80.0;
        assert_eq!(p, expected);
        // Dotted keys, top-level keys and several tables at once.
        let p = train
            .overlay_toml("gravity = 9.8\nbeam.modes = 7\n[solver]\nrhoInfinity = 1")
            .unwrap();
        assert_eq!(
            (p.gravity, p.beam.modes, p.solver.rho_infinity),
            (9.8, 7, 1.0)
        );
        assert_eq!(train.overlay_toml("").unwrap(), train);
    }

    #[test]
    fn a_full_config_overlaid_on_the_default_preset_is_the_config_alone() {
        let train = Params::preset("train-bridge").unwrap();
        assert_eq!(
            train.overlay_toml(MINIMAL_FULL).unwrap(),
            Params::from_toml(MINIMAL_FULL).unwrap()
        );
        for text in [
            PRESET_THESIS_APPENDIX,
            PRESET_TRAIN_BRIDGE,
            PRESET_HYPERLOOP_TUBE,
        ] {
            assert_eq!(
                train.overlay_toml(text).unwrap(),
                Params::from_toml(text).unwrap()
            );
        }
    }

    #[test]
    fn overlay_refuses_unknown_keys_wrong_types_and_ranges_by_name() {
        let train = Params::preset("train-bridge").unwrap();
        for (text, needle) in [
            ("[vehicle]\nsped = 80", "unknown parameter 'vehicle.sped'"),
            ("[vehicel]\nspeed = 80", "unknown parameter 'vehicel.speed'"),
            ("vehicle = 3", "unknown parameter 'vehicle'"),
            ("[gravity]\nx = 1", "unknown parameter 'gravity.x'"),
            ("[vehicle]\nspeed = \"fast\"", "vehicle.speed"),
            (
                "[beam]\nmodes = 5.5",
                "beam.modes: cannot read '5.5' as an integer",
            ),
            (
                "[vehicle]\nmass = -1",
                "parameter vehicle.mass = -1 is invalid",
            ),
            ("[vehicle\nmass = 1", "configuration:"),
        ] {
            let err = train.overlay_toml(text).unwrap_err().to_string();
            assert!(err.contains(needle), "{text:?}: {err}");
        }
    }

    #[test]
    fn booleans_are_true_or_false_in_any_case_in_set_and_toml() {
        let train = Params::preset("train-bridge").unwrap();
        let mut p = train.clone();
        for (text, value) in [("TRUE", true), ("False", false), (" true ", true)] {
            p.set_from_text(&format!("contact.totalDerivative={text}"))
                .unwrap();
            assert_eq!(p.contact.total_derivative, value, "{text}");
            let toml = format!("[contact]\ntotalDerivative = \"{text}\"");
            let o = train.overlay_toml(&toml).unwrap();
            assert_eq!(o.contact.total_derivative, value, "{toml}");
            let full = Params::from_toml(&format!("{MINIMAL_FULL}{toml}")).unwrap();
            assert_eq!(full.contact.total_derivative, value, "{toml}");
        }
        let native = train
            .overlay_toml("contact.totalDerivative = false")
            .unwrap();
        assert!(!native.contact.total_derivative);
        for bad in ["1", "0", "yes", "t", ""] {
            let err = p
                .set_from_text(&format!("contact.totalDerivative={bad}"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("contact.totalDerivative") && err.contains(BOOLEAN_SPELLINGS),
                "{bad:?}: {err}"
            );
            let toml = format!("[contact]\ntotalDerivative = \"{bad}\"");
            let err = train.overlay_toml(&toml).unwrap_err().to_string();
            assert!(
                err.contains("contact.totalDerivative") && err.contains(BOOLEAN_SPELLINGS),
                "{toml}: {err}"
            );
            let err = Params::from_toml(&format!("{MINIMAL_FULL}{toml}"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("totalDerivative") && err.contains(BOOLEAN_SPELLINGS),
                "{toml}: {err}"
            );
        }
        // A TOML integer is not a boolean either.
        let err = train
            .overlay_toml("contact.totalDerivative = 1")
            .unwrap_err()
            .to_string();
        assert!(err.contains("contact.totalDerivative"), "{err}");
        let err = Params::from_toml(&format!("{MINIMAL_FULL}[contact]\ntotalDerivative = 1"))
            .unwrap_err()
            .to_string();
        assert!(err.contains(BOOLEAN_SPELLINGS), "{err}");
    }

    /// The FMU state stores Params with postcard, which cannot describe its own data.
    #[test]
    fn params_round_trip_through_a_binary_format() {
        let mut p = Params::preset("hyperloop-tube").unwrap();
        p.contact.total_derivative = false;
        let bytes = postcard::to_allocvec(&p).unwrap();
        assert_eq!(postcard::from_bytes::<Params>(&bytes).unwrap(), p);
    }

    #[test]
    fn small_wheelbase_and_zero_damping_are_valid() {
        let mut p = Params::preset("train-bridge").unwrap();
        p.set_from_text("vehicle.wheelbase=1e-4").unwrap();
        p.set_from_text("vehicle.damping=0").unwrap();
        p.set_from_text("contact.totalDerivative=false").unwrap();
        assert!(p.validate().is_ok());
        assert!(!p.contact.total_derivative);
    }
}
