//! What the layer derives from a variable table: the canonical text whose hash is the
//! instantiation token, the value formatting of the XML, and the run-time lookup of a value
//! reference.

use super::model::{Causality, Variability, Variable};
use super::model::{Value, VarType};

/// Length of a formatted GUID, `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`.
pub const GUID_LEN: usize = 38;

/// The FMI name of a type (`Real`, `Integer`, `Boolean`, `String`).
pub fn kind_name(kind: VarType) -> &'static str {
    match kind {
        VarType::Real => "Real",
        VarType::Integer => "Integer",
        VarType::Boolean => "Boolean",
        VarType::String => "String",
    }
}

/// Formats a value as it appears in the XML (`xs:double`, `xs:int`, `xs:boolean`, the text of
/// a `xs:normalizedString`, before XML escaping).
pub fn format_value(v: Value) -> String {
    match v {
        Value::Real(x) => format!("{x:?}"),
        Value::Integer(n) => n.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => s.to_string(),
    }
}

/// The canonical text of a model's table, one line per variable; its GUID is its hash. A model
/// with Model Exchange adds `;ModelExchange` to the first line and `;der=<vr>` to the lines of
/// its state derivatives (so the text of the Co-Simulation-only models is what it always was).
pub fn canonical_text(identifier: &str, model_exchange: bool, table: &[Variable]) -> String {
    let opt = |v: Option<Value>| v.map(format_value).unwrap_or_default();
    let mut text = format!("{identifier};fmi2;CoSimulation");
    if model_exchange {
        text.push_str(";ModelExchange");
    }
    text.push('\n');
    for v in table {
        let der = v
            .derivative
            .map(|d| format!(";der={d}"))
            .unwrap_or_default();
        text.push_str(&format!(
            "{};{};{};{};{};{};{};{};{};{};{}{der}\n",
            v.name,
            v.vr,
            kind_name(v.kind),
            v.causality.name(),
            v.variability.name(),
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

/// What the layer checks of one variable at run time.
#[derive(Clone, Debug, PartialEq)]
pub struct VarInfo {
    pub vr: u32,
    pub name: String,
    pub kind: VarType,
    pub causality: Causality,
    pub variability: Variability,
}

/// A model's variables by value reference (one per instance, freed with it).
#[derive(Clone, Debug, Default)]
pub struct VarIndex {
    by_vr: Vec<VarInfo>,
}

impl VarIndex {
    /// The index of `table`; an error if two variables share a value reference.
    pub fn new(table: &[Variable]) -> Result<VarIndex, String> {
        let mut by_vr: Vec<VarInfo> = table
            .iter()
            .map(|v| VarInfo {
                vr: v.vr,
                name: v.name.clone(),
                kind: v.kind,
                causality: v.causality,
                variability: v.variability,
            })
            .collect();
        by_vr.sort_by_key(|v| v.vr);
        if let Some(w) = by_vr.windows(2).find(|w| w[0].vr == w[1].vr) {
            return Err(format!(
                "internal error: {} and {} share value reference {}",
                w[0].name, w[1].name, w[0].vr
            ));
        }
        Ok(VarIndex { by_vr })
    }

    /// The variable with value reference `vr`.
    pub fn get(&self, vr: u32) -> Option<&VarInfo> {
        self.by_vr
            .binary_search_by_key(&vr, |v| v.vr)
            .ok()
            .map(|i| &self.by_vr[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_known_values() {
        // Published FNV-1a test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a128(b""), 0x6c62272e07bb014262b821756295c58d);
    }

    #[test]
    fn guid_format() {
        let g = format_guid(0x0123_4567_89ab_cdef_0123_4567_89ab_cdef);
        assert_eq!(g, "{01234567-89ab-cdef-0123-456789abcdef}");
        assert_eq!(g.len(), GUID_LEN);
    }
}
