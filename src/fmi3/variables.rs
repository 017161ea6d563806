//! The FMI 3.0 variables of a model, derived from its one variable table
//! ([`crate::fmi2::model::Model::variables`]): the model description, the instantiation token
//! and the run-time value-reference checks of the FMI 3.0 layer all take them from here.
//!
//! Rules (the FMI 2.0 names are the table's):
//! - a family `p[k].s`, k = 1…n (n ≥ 2, every element alike: type, causality, variability,
//!   initial, unit, min, max), becomes one array `p.s` with `<Dimension start="n"/>`; its value
//!   reference is that of `p[1].s`, and element k of the array is `p[k].s` (`axle[k].force` is
//!   `axle.force[k]`, `load[k].position` is `load.position[k]`);
//! - everything else stays a scalar with its FMI 2.0 name and value reference, the Model
//!   Exchange states `state.q[k]` included (FMI 3.0 masters count states per variable;
//!   scalars keep `numberOfContinuousStates` the same in both versions);
//! - the independent variable `time` is added with value reference [`TIME_VR`].
//!
//! Types map Real → Float64, Integer → Int32, Boolean → Boolean, String → String.

use crate::fmi2::model::{Causality, Value, VarType, Variability, Variable};
use crate::fmi2::variables::{fnv1a128, format_guid};
use std::collections::HashMap;

/// Value reference of the independent variable `time` (unused by every table; checked).
pub const TIME_VR: u32 = crate::fmi2::model::TIME;

/// `causality` of an FMI 3.0 variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality3 {
    Independent,
    Of(Causality),
}

impl Causality3 {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Causality3::Independent => "independent",
            Causality3::Of(c) => c.name(),
        }
    }
}

/// One FMI 3.0 variable: a scalar or an array of FMI 2.0 scalars.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable3 {
    pub name: String,
    pub vr: u32,
    pub kind: VarType,
    pub causality: Causality3,
    pub variability: Variability,
    pub initial: Option<&'static str>,
    /// Start values, one per element (empty: no `start`).
    pub start: Vec<Value>,
    pub unit: &'static str,
    pub min: Option<Value>,
    pub max: Option<Value>,
    pub description: String,
    /// `Some(n)`: an array of n elements (`<Dimension start="n"/>`).
    pub dimension: Option<usize>,
    /// The FMI 2.0 value references of the elements, in order (one for a scalar; none for
    /// `time`).
    pub elements: Vec<u32>,
    /// FMI 3.0 value references this variable depends on (`ModelStructure`), sorted.
    pub dependencies: Vec<u32>,
    /// A state derivative: the FMI 3.0 value reference of its state.
    pub derivative: Option<u32>,
}

impl Variable3 {
    /// Number of values the variable takes in a get or set call.
    pub fn len(&self) -> usize {
        self.dimension.unwrap_or(1)
    }

    /// Never true: every variable has at least one value.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The FMI 3.0 type name (`Float64`, `Int32`, `Boolean`, `String`).
pub fn type_name(kind: VarType) -> &'static str {
    match kind {
        VarType::Real => "Float64",
        VarType::Integer => "Int32",
        VarType::Boolean => "Boolean",
        VarType::String => "String",
    }
}

/// `p[k].s` as `(p, k, s)`.
fn split_family(name: &str) -> Option<(&str, usize, &str)> {
    let open = name.find('[')?;
    let close = open + name[open..].find(']')?;
    let suffix = name[close + 1..].strip_prefix('.')?;
    let prefix = &name[..open];
    if prefix.is_empty() || suffix.is_empty() || suffix.contains('[') {
        return None;
    }
    let k: usize = name[open + 1..close].parse().ok()?;
    Some((prefix, k, suffix))
}

/// Families up to this size list every element's description; longer ones describe
/// element k by element 2's description with its index written as k.
const LISTED_ELEMENTS: usize = 4;

/// The description of array `p.s` from its elements' descriptions: each one listed for a
/// short family (`[1] rear …; [2] front …`), else element 2's with its index written as k
/// (`axle 2` → `axle k`, `section[2].x` → `section[k].x`).
fn array_description(p: &str, s: &str, descriptions: &[&str]) -> String {
    let n = descriptions.len();
    let head = format!("Element k = 1..{n} ({p}[k].{s} in FMI 2.0)");
    if n <= LISTED_ELEMENTS {
        let each: Vec<String> = descriptions
            .iter()
            .enumerate()
            .map(|(i, d)| format!("[{}] {d}", i + 1))
            .collect();
        return format!("{head}: {}", each.join("; "));
    }
    let chars: Vec<char> = descriptions[1].chars().collect();
    // A lone "2": not part of a word or a number (digits, '.', letters around it).
    let part_of_word = |c: Option<&char>| c.is_some_and(|c| c.is_alphanumeric() || *c == '.');
    let text: String = chars
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let before = if i == 0 { None } else { chars.get(i - 1) };
            if c == '2' && !part_of_word(before) && !part_of_word(chars.get(i + 1)) {
                'k'
            } else {
                c
            }
        })
        .collect();
    format!("{head}: {text}")
}

/// The FMI 3.0 variables of `table`, in `ModelVariables` order (`time` first).
pub fn fmi3_variables(table: &[Variable]) -> Result<Vec<Variable3>, String> {
    variables3(table, true)
}

/// [`fmi3_variables`] with empty `dependencies`: an instance checks value references and
/// needs none, and mapping them costs most of the conversion (a state derivative may depend
/// on hundreds of states).
pub fn fmi3_variables_without_dependencies(table: &[Variable]) -> Result<Vec<Variable3>, String> {
    variables3(table, false)
}

fn variables3(table: &[Variable], with_dependencies: bool) -> Result<Vec<Variable3>, String> {
    if let Some(v) = table.iter().find(|v| v.vr == TIME_VR) {
        return Err(format!(
            "internal error: {} uses value reference {TIME_VR}, reserved for time in FMI 3.0",
            v.name
        ));
    }
    // Families by (prefix, suffix), with their elements by index.
    let mut families: HashMap<(&str, &str), Vec<(usize, usize)>> = HashMap::new();
    for (i, v) in table.iter().enumerate() {
        if let Some((p, k, s)) = split_family(&v.name) {
            families.entry((p, s)).or_default().push((k, i));
        }
    }
    let alike = |a: &Variable, b: &Variable| {
        a.kind == b.kind
            && a.causality == b.causality
            && a.variability == b.variability
            && a.initial == b.initial
            && a.unit == b.unit
            && a.min == b.min
            && a.max == b.max
            && a.derivative.is_none()
            && b.derivative.is_none()
    };
    // Table index of an array's first element → its elements' table indices.
    let mut arrays: HashMap<usize, Vec<usize>> = HashMap::new();
    let mut in_array = vec![false; table.len()];
    for ((p, s), mut members) in families {
        members.sort_unstable();
        let n = members.len();
        let indices_ok = members.iter().enumerate().all(|(j, &(k, _))| k == j + 1);
        if n < 2 || !indices_ok {
            continue;
        }
        let first = &table[members[0].1];
        if let Some(&(k, i)) = members.iter().find(|&&(_, i)| !alike(first, &table[i])) {
            return Err(format!(
                "internal error: {p}[{k}].{s} ({}) differs from {p}[1].{s} in type, causality, variability, initial, unit or range, so {p}.{s} cannot be an FMI 3.0 array",
                table[i].name
            ));
        }
        for &(_, i) in &members {
            in_array[i] = true;
        }
        arrays.insert(members[0].1, members.iter().map(|&(_, i)| i).collect());
    }
    // FMI 2.0 value reference → FMI 3.0 value reference (`time` is itself in both).
    let mut to_vr3: HashMap<u32, u32> = HashMap::from([(TIME_VR, TIME_VR)]);
    for (i, v) in table.iter().enumerate() {
        if !in_array[i] {
            to_vr3.insert(v.vr, v.vr);
        }
    }
    for members in arrays.values() {
        let vr3 = table[members[0]].vr;
        for &i in members {
            to_vr3.insert(table[i].vr, vr3);
        }
    }
    let map_vr = |vr: u32, of: &str| {
        to_vr3.get(&vr).copied().ok_or_else(|| {
            format!(
                "internal error: {of} refers to value reference {vr}, which is not in the table"
            )
        })
    };
    let mut out = vec![Variable3 {
        name: "time".into(),
        vr: TIME_VR,
        kind: VarType::Real,
        causality: Causality3::Independent,
        variability: Variability::Continuous,
        initial: None,
        start: Vec::new(),
        unit: "s",
        min: None,
        max: None,
        description: "Simulation time".into(),
        dimension: None,
        elements: Vec::new(),
        dependencies: Vec::new(),
        derivative: None,
    }];
    for (i, v) in table.iter().enumerate() {
        let members: Vec<usize> = match arrays.get(&i) {
            Some(m) => m.clone(),
            None if in_array[i] => continue,
            None => vec![i],
        };
        let mut dependencies = Vec::new();
        if with_dependencies {
            for &j in &members {
                for &d in &table[j].dependencies {
                    dependencies.push(map_vr(d, &table[j].name)?);
                }
            }
        }
        dependencies.sort_unstable();
        dependencies.dedup();
        let (name, description, dimension) = if members.len() > 1 {
            let (p, _, s) = split_family(&v.name).expect("an array's first element is p[1].s");
            let descriptions: Vec<&str> = members
                .iter()
                .map(|&j| table[j].description.as_str())
                .collect();
            (
                format!("{p}.{s}"),
                array_description(p, s, &descriptions),
                Some(members.len()),
            )
        } else {
            (v.name.clone(), v.description.clone(), None)
        };
        let start: Vec<Value> = members.iter().filter_map(|&j| table[j].start).collect();
        if !start.is_empty() && start.len() != members.len() {
            return Err(format!(
                "internal error: some elements of {name} have a start value and some have not"
            ));
        }
        out.push(Variable3 {
            name,
            vr: v.vr,
            kind: v.kind,
            causality: Causality3::Of(v.causality),
            variability: v.variability,
            initial: v.initial,
            start,
            unit: v.unit,
            min: v.min,
            max: v.max,
            description,
            dimension,
            elements: members.iter().map(|&j| table[j].vr).collect(),
            dependencies,
            derivative: match v.derivative {
                Some(d) => Some(map_vr(d, &v.name)?),
                None => None,
            },
        });
    }
    Ok(out)
}

/// The canonical text of the FMI 3.0 variables, one line per variable (the token's input).
pub fn canonical_text3(identifier: &str, model_exchange: bool, vars: &[Variable3]) -> String {
    use crate::fmi2::variables::format_value;
    let mut text = format!("{identifier};fmi3;CoSimulation");
    if model_exchange {
        text.push_str(";ModelExchange");
    }
    text.push('\n');
    for v in vars {
        let start: Vec<String> = v.start.iter().map(|&x| format_value(x)).collect();
        let opt = |x: Option<Value>| x.map(format_value).unwrap_or_default();
        text.push_str(&format!(
            "{};{};{};{};{};{};{};{};{};{};{};{:?};{:?};{}\n",
            v.name,
            v.vr,
            type_name(v.kind),
            v.causality.name(),
            v.variability.name(),
            v.initial.unwrap_or(""),
            start.join(" "),
            v.unit,
            opt(v.min),
            opt(v.max),
            v.dimension.unwrap_or(0),
            v.elements,
            v.derivative,
            v.description
        ));
    }
    text
}

/// The `instantiationToken`: FNV-1a 128 of [`canonical_text3`], formatted as a GUID.
pub fn instantiation_token(
    identifier: &str,
    model_exchange: bool,
    table: &[Variable],
) -> Result<String, String> {
    let vars = fmi3_variables(table)?;
    Ok(format_guid(fnv1a128(
        canonical_text3(identifier, model_exchange, &vars).as_bytes(),
    )))
}

/// A model's FMI 3.0 variables by value reference (one per instance, freed with it).
#[derive(Clone, Debug, Default)]
pub struct VarIndex3 {
    vars: Vec<Variable3>,
    /// Indices into `vars`, sorted by value reference.
    by_vr: Vec<(u32, usize)>,
}

impl VarIndex3 {
    pub fn new(vars: Vec<Variable3>) -> Result<VarIndex3, String> {
        let mut by_vr: Vec<(u32, usize)> =
            vars.iter().enumerate().map(|(i, v)| (v.vr, i)).collect();
        by_vr.sort_unstable();
        if let Some(w) = by_vr.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(format!(
                "internal error: {} and {} share value reference {}",
                vars[w[0].1].name, vars[w[1].1].name, w[0].0
            ));
        }
        Ok(VarIndex3 { vars, by_vr })
    }

    /// The variable with value reference `vr`.
    pub fn get(&self, vr: u32) -> Option<&Variable3> {
        self.by_vr
            .binary_search_by_key(&vr, |&(v, _)| v)
            .ok()
            .map(|i| &self.vars[self.by_vr[i].1])
    }

    /// Every variable, in `ModelVariables` order.
    pub fn all(&self) -> &[Variable3] {
        &self.vars
    }
}
