//! The one table of the FMU's variables.
//!
//! Parameters come from [`ParamId::ALL`], outputs from [`OutputId::ALL`]; [`VarId`] joins the
//! two and owns the value-reference numbering. From [`variables`] come the model description
//! ([`super::model_description`]), the documentation page and the instantiation token
//! ([`guid`]); the getters and setters dispatch on [`VarId`] with exhaustive `match`es, so a
//! variable added to either enum cannot be forgotten by the C API.
//!
//! Value references: parameter `i` of [`ParamId::ALL`] has `vr = i`; output `j` of
//! [`OutputId::ALL`] has `vr = OUTPUT_VR_BASE + j`.

use crate::physics::{Outputs, ParamId, ParamKind, ParamValue, Params};
use std::sync::OnceLock;

/// The model's name and `modelIdentifier` (also the shared library's file name).
pub const MODEL_IDENTIFIER: &str = "VehicleBridge";
/// The preset whose values are the parameters' start values.
pub const START_PRESET: &str = "train-bridge";
/// Value reference of the first output.
pub const OUTPUT_VR_BASE: u32 = 1000;
/// `DefaultExperiment/@stepSize` [s].
pub const DEFAULT_STEP_SIZE: f64 = 1e-3;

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
            VarId::Param(p) => ParamId::ALL.iter().position(|&q| q == p).unwrap_or(0) as u32,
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
            ParamId::ALL.get(vr as usize).map(|&p| VarId::Param(p))
        }
    }

    /// The variable's name.
    pub fn name(self) -> &'static str {
        match self {
            VarId::Param(p) => p.name(),
            VarId::Output(o) => o.name(),
        }
    }

    /// The variable's FMI type.
    pub fn kind(self) -> ParamKind {
        match self {
            VarId::Param(p) => p.kind(),
            VarId::Output(_) => ParamKind::Real,
        }
    }
}

/// The FMI name of a type (`Real`, `Integer`, `Boolean`).
pub fn kind_name(kind: ParamKind) -> &'static str {
    match kind {
        ParamKind::Real => "Real",
        ParamKind::Integer => "Integer",
        ParamKind::Boolean => "Boolean",
    }
}

/// `causality` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Output,
}

impl Causality {
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Output => "output",
        }
    }
}

/// `variability` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Continuous,
}

impl Variability {
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Continuous => "continuous",
        }
    }
}

/// One row of the variable table.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub id: VarId,
    pub name: &'static str,
    pub vr: u32,
    pub kind: ParamKind,
    pub causality: Causality,
    pub variability: Variability,
    /// `initial` attribute; `None` means the default (`calculated` for outputs).
    pub initial: Option<&'static str>,
    pub start: Option<ParamValue>,
    /// Unit name; empty for none.
    pub unit: &'static str,
    pub min: Option<ParamValue>,
    pub max: Option<ParamValue>,
    pub description: &'static str,
}

/// The start values: the [`START_PRESET`] preset.
pub fn start_params() -> Result<Params, String> {
    Params::preset(START_PRESET).map_err(|e| format!("start values: {e}"))
}

/// The `min` and `max` attributes of a parameter: its valid range (none for Booleans).
pub(crate) fn param_bounds(p: ParamId) -> (Option<ParamValue>, Option<ParamValue>) {
    let (lo, hi) = p.range();
    match p.kind() {
        ParamKind::Real => (Some(ParamValue::Real(lo)), Some(ParamValue::Real(hi))),
        ParamKind::Integer => (
            Some(ParamValue::Integer(lo as i64)),
            Some(ParamValue::Integer(hi as i64)),
        ),
        ParamKind::Boolean => (None, None),
    }
}

fn build_table() -> Result<Vec<Variable>, String> {
    let start = start_params()?;
    let mut table = Vec::new();
    for id in VarId::all() {
        let row = match id {
            VarId::Param(p) => {
                let (min, max) = param_bounds(p);
                Variable {
                    id,
                    name: p.name(),
                    vr: id.vr(),
                    kind: p.kind(),
                    causality: Causality::Parameter,
                    variability: Variability::Fixed,
                    initial: Some("exact"),
                    start: Some(start.get(p)),
                    unit: p.unit(),
                    min,
                    max,
                    description: p.description(),
                }
            }
            VarId::Output(o) => Variable {
                id,
                name: o.name(),
                vr: id.vr(),
                kind: ParamKind::Real,
                causality: Causality::Output,
                variability: Variability::Continuous,
                initial: None,
                start: None,
                unit: o.unit(),
                min: None,
                max: None,
                description: o.description(),
            },
        };
        table.push(row);
    }
    Ok(table)
}

/// The variable table (built once per process; immutable afterwards).
pub fn variables() -> Result<&'static [Variable], String> {
    static TABLE: OnceLock<Result<Vec<Variable>, String>> = OnceLock::new();
    match TABLE.get_or_init(build_table) {
        Ok(v) => Ok(v.as_slice()),
        Err(e) => Err(e.clone()),
    }
}

/// Formats a value as it appears in the XML (`xs:double`, `xs:int`, `xs:boolean`).
pub fn format_value(v: ParamValue) -> String {
    match v {
        ParamValue::Real(x) => format!("{x:?}"),
        ParamValue::Integer(n) => n.to_string(),
        ParamValue::Boolean(b) => b.to_string(),
    }
}

/// The attributes of one `<ScalarVariable>`, whichever model's table it comes from.
pub(crate) struct ScalarVariableXml<'a> {
    pub name: &'a str,
    pub vr: u32,
    pub description: &'a str,
    pub causality: &'a str,
    pub variability: &'a str,
    pub initial: Option<&'a str>,
    pub kind: ParamKind,
    pub unit: &'a str,
    pub min: Option<ParamValue>,
    pub max: Option<ParamValue>,
    pub start: Option<ParamValue>,
}

impl Variable {
    /// Its attributes, as the model description and the GUID's canonical text take them.
    pub(crate) fn attrs(&self) -> ScalarVariableXml<'_> {
        ScalarVariableXml {
            name: self.name,
            vr: self.vr,
            description: self.description,
            causality: self.causality.name(),
            variability: self.variability.name(),
            initial: self.initial,
            kind: self.kind,
            unit: self.unit,
            min: self.min,
            max: self.max,
            start: self.start,
        }
    }
}

/// The canonical text of a model's table, one line per variable; its GUID is its hash.
pub(crate) fn canonical_text<'a>(
    identifier: &str,
    rows: impl Iterator<Item = ScalarVariableXml<'a>>,
) -> String {
    let opt = |v: Option<ParamValue>| v.map(format_value).unwrap_or_default();
    let mut text = format!("{identifier};fmi2;CoSimulation\n");
    for v in rows {
        text.push_str(&format!(
            "{};{};{};{};{};{};{};{};{};{};{}\n",
            v.name,
            v.vr,
            kind_name(v.kind),
            v.causality,
            v.variability,
            v.initial.unwrap_or(""),
            opt(v.start),
            v.unit,
            opt(v.min),
            opt(v.max),
            v.description
        ));
    }
    text
}

/// A canonical text of the table, one line per variable; the GUID is its hash.
pub fn table_text(table: &[Variable]) -> String {
    canonical_text(MODEL_IDENTIFIER, table.iter().map(Variable::attrs))
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a, 128 bit.
pub fn fnv1a128(bytes: &[u8]) -> u128 {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for &b in bytes {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
    h
}

/// Formats 128 bits as `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`.
pub fn format_guid(h: u128) -> String {
    let s = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &s[0..8],
        &s[8..12],
        &s[12..16],
        &s[16..20],
        &s[20..32]
    )
}

/// The instantiation token: FNV-1a 128 of [`table_text`], formatted as a GUID.
///
/// Cached in a fixed-size array, not on the heap: a process-lifetime heap allocation inside
/// the shared library is never freed, so an importer that loads and unloads the FMU for each
/// run (FMPy's `FMU2Slave.freeInstance` unloads it) would leak it on every load. For the same
/// reason the table is built, hashed and dropped here rather than taken from [`variables`].
pub fn guid() -> Result<&'static str, String> {
    static GUID: OnceLock<Result<[u8; 38], String>> = OnceLock::new();
    let cached = GUID.get_or_init(|| {
        let table = build_table()?;
        let g = format_guid(fnv1a128(table_text(&table).as_bytes()));
        <[u8; 38]>::try_from(g.as_bytes())
            .map_err(|_| format!("internal error: GUID {g} is not 38 bytes long"))
    });
    match cached {
        Ok(bytes) => std::str::from_utf8(bytes).map_err(|e| e.to_string()),
        Err(e) => Err(e.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_round_trip() {
        for id in VarId::all() {
            assert_eq!(VarId::from_vr(id.vr()), Some(id), "{}", id.name());
        }
        assert_eq!(VarId::from_vr(ParamId::ALL.len() as u32), None);
        assert_eq!(
            VarId::from_vr(OUTPUT_VR_BASE + OutputId::ALL.len() as u32),
            None
        );
    }

    #[test]
    fn names_are_unique() {
        let t = variables().unwrap();
        let mut names: Vec<_> = t.iter().map(|v| v.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), t.len());
    }

    #[test]
    fn guid_is_well_formed_and_stable() {
        let g = guid().unwrap();
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}'));
        assert_eq!(
            g,
            format_guid(fnv1a128(table_text(variables().unwrap()).as_bytes()))
        );
    }

    #[test]
    fn fnv_known_values() {
        // Published FNV-1a test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a128(b""), 0x6c62272e07bb014262b821756295c58d);
    }
}
