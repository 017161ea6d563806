//! Generates `modelDescription.xml` and the documentation page from the variable table.
//!
//! The output is deterministic (no date, no absolute path), so the committed copy at
//! [`COMMITTED_PATH`] can be compared byte for byte with a fresh generation.

use super::instance::LogCategory;
use super::variables::{
    format_value, guid, kind_name, variables, Causality, Variable, DEFAULT_STEP_SIZE,
    MODEL_IDENTIFIER,
};
use crate::physics::{ParamKind, ParamValue};

/// Path of the committed model description, relative to the workspace root.
pub const COMMITTED_PATH: &str = "modelDescription/VehicleBridge.xml";

/// How to regenerate the committed file.
pub const REGENERATE_COMMAND: &str = "cargo run -p fmu-build -- --write-model-description";

const MODEL_DESCRIPTION: &str = "A two-degree-of-freedom vehicle (mass, pitch inertia, two spring-dashpot axles) crossing a simply supported Euler-Bernoulli beam at constant speed; modal beam, generalized-alpha time stepping";

/// Escapes text for an XML attribute or element.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

/// SI base-unit exponents `(kg, m, s, rad)` of each unit name used in the table.
pub fn base_unit(unit: &str) -> Option<[i32; 4]> {
    Some(match unit {
        "1" => [0, 0, 0, 0],
        "kg" => [1, 0, 0, 0],
        "kg.m2" => [1, 2, 0, 0],
        "kg/m3" => [1, -3, 0, 0],
        "m" => [0, 1, 0, 0],
        "m2" => [0, 2, 0, 0],
        "s" => [0, 0, 1, 0],
        "m/s" => [0, 1, -1, 0],
        "m/s2" => [0, 1, -2, 0],
        "N" => [1, 1, -2, 0],
        "N/m" => [1, 0, -2, 0],
        "N.s/m" => [1, 0, -1, 0],
        "N.m" => [1, 2, -2, 0],
        "N.m2" => [1, 3, -2, 0],
        "rad" => [0, 0, 0, 1],
        "rad/s" => [0, 0, -1, 1],
        _ => return None,
    })
}

fn base_unit_xml(e: [i32; 4]) -> String {
    let mut attrs = String::new();
    for (name, x) in ["kg", "m", "s", "rad"].iter().zip(e) {
        if x != 0 {
            attrs.push_str(&format!(" {name}=\"{x}\""));
        }
    }
    format!("<BaseUnit{attrs}/>")
}

/// Rounds to `digits` significant digits.
pub fn round_significant(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// `DefaultExperiment/@stopTime`: the start preset's default end time, 6 significant digits.
pub fn default_stop_time() -> Result<f64, String> {
    Ok(round_significant(
        super::variables::start_params()?.default_end_time(),
        6,
    ))
}

fn units_used(table: &[Variable]) -> Vec<&'static str> {
    let mut units: Vec<&'static str> = Vec::new();
    for v in table {
        if !v.unit.is_empty() && !units.contains(&v.unit) {
            units.push(v.unit);
        }
    }
    units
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

/// One `<ScalarVariable>` element, numbered `index` (1-based) in a comment.
pub(crate) fn scalar_variable_xml(index: usize, v: &ScalarVariableXml) -> String {
    let mut s = format!(
        "    <!-- {index} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        escape(v.name),
        v.vr,
        escape(v.description),
        v.causality,
        v.variability
    );
    if let Some(init) = v.initial {
        s.push_str(&format!(" initial=\"{init}\""));
    }
    s.push_str(">\n      <");
    s.push_str(kind_name(v.kind));
    if !v.unit.is_empty() && v.kind == ParamKind::Real {
        s.push_str(&format!(" unit=\"{}\"", escape(v.unit)));
    }
    for (attr, value) in [("min", v.min), ("max", v.max), ("start", v.start)] {
        if let Some(x) = value {
            s.push_str(&format!(" {attr}=\"{}\"", format_value(x)));
        }
    }
    s.push_str("/>\n    </ScalarVariable>\n");
    s
}

fn variable_xml(index: usize, v: &Variable) -> String {
    scalar_variable_xml(
        index,
        &ScalarVariableXml {
            name: v.name,
            vr: v.vr,
            description: v.description,
            causality: v.causality.name(),
            variability: v.variability.name(),
            initial: v.initial,
            kind: v.kind,
            unit: v.unit,
            min: v.min,
            max: v.max,
            start: v.start,
        },
    )
}

/// The complete `modelDescription.xml`.
pub fn model_description_xml() -> Result<String, String> {
    let table = variables()?;
    let guid = guid()?;
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    // No command line in the comment: "--" is not allowed inside an XML comment.
    x.push_str(
        "<!-- Generated by fmu-build from the variable table in src/fmi2/variables.rs; do not edit. -->\n",
    );
    x.push_str(&format!(
        "<fmiModelDescription\n  fmiVersion=\"2.0\"\n  modelName=\"{MODEL_IDENTIFIER}\"\n  guid=\"{guid}\"\n  description=\"{}\"\n  version=\"{}\"\n  generationTool=\"vbi fmu-build\"\n  variableNamingConvention=\"structured\"\n  numberOfEventIndicators=\"0\">\n",
        escape(MODEL_DESCRIPTION),
        env!("CARGO_PKG_VERSION")
    ));
    x.push_str(&format!(
        "  <CoSimulation\n    modelIdentifier=\"{MODEL_IDENTIFIER}\"\n    needsExecutionTool=\"false\"\n    canHandleVariableCommunicationStepSize=\"true\"\n    canInterpolateInputs=\"false\"\n    maxOutputDerivativeOrder=\"0\"\n    canRunAsynchronuously=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    canGetAndSetFMUstate=\"true\"\n    canSerializeFMUstate=\"true\"\n    providesDirectionalDerivative=\"false\"/>\n"
    ));
    x.push_str("  <UnitDefinitions>\n");
    for unit in units_used(table) {
        let e = base_unit(unit).ok_or_else(|| {
            format!("unit '{unit}' has no BaseUnit definition in model_description.rs")
        })?;
        x.push_str(&format!(
            "    <Unit name=\"{}\">{}</Unit>\n",
            escape(unit),
            base_unit_xml(e)
        ));
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str("  <LogCategories>\n");
    for c in LogCategory::ALL {
        x.push_str(&format!(
            "    <Category name=\"{}\" description=\"{}\"/>\n",
            c.name(),
            escape(c.description())
        ));
    }
    x.push_str("  </LogCategories>\n");
    x.push_str(&format!(
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{:?}\" stepSize=\"{DEFAULT_STEP_SIZE:?}\"/>\n",
        default_stop_time()?
    ));
    x.push_str("  <ModelVariables>\n");
    for (i, v) in table.iter().enumerate() {
        x.push_str(&variable_xml(i + 1, v));
    }
    x.push_str("  </ModelVariables>\n");
    x.push_str("  <ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<usize> = table
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for i in &outputs {
        x.push_str(&format!(
            "      <Unknown index=\"{i}\" dependencies=\"\"/>\n"
        ));
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &outputs {
        x.push_str(&format!("      <Unknown index=\"{i}\"/>\n"));
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    Ok(x)
}

/// `documentation/index.html`: the model and its variables.
pub fn documentation_html() -> Result<String, String> {
    let table = variables()?;
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str(&format!("<title>{MODEL_IDENTIFIER}</title>\n"));
    h.push_str("<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}</style>\n</head>\n<body>\n");
    h.push_str(&format!("<h1>{MODEL_IDENTIFIER}</h1>\n"));
    h.push_str(&format!("<p>{}.</p>\n", escape(MODEL_DESCRIPTION)));
    h.push_str(
        "<p>Equations of motion (thesis chapter 2): M&nbsp;u'' = M&nbsp;g &minus; Q1 &minus; Q2; \
J&nbsp;&theta;'' = &minus;(W/2)&nbsp;Q1 + (W/2)&nbsp;Q2; \
EI&nbsp;w'''' + &rho;A&nbsp;w&#776;&#776; = f(x,&nbsp;t), with the contact forces \
Q1, Q2 of the spring-dashpot axles acting on the beam at x_rear = v&nbsp;t &minus; W and \
x_front = v&nbsp;t. The beam is expanded in the modes sin(n&pi;x/L), n = 1..beam.modes.</p>\n",
    );
    h.push_str(&format!(
        "<p>FMI 2.0 Co-Simulation. Instantiation token <code>{}</code>. Default experiment: \
0 to {:?} s (the <code>train-bridge</code> crossing plus two periods of the first beam \
mode), communication step {DEFAULT_STEP_SIZE:?} s. The internal integration grid does not \
depend on the communication points; any communication step size may be used. \
The FMU state can be saved, restored and serialized.</p>\n",
        guid()?,
        default_stop_time()?
    ));
    h.push_str(
        "<p>Time is absolute: the vehicle's front axle enters the beam at t = 0. A \
<code>startTime</code> &gt; 0 integrates from 0 to <code>startTime</code> during \
initialization.</p>\n",
    );
    h.push_str("<h2>Variables</h2>\n<table>\n<tr><th>Name</th><th>VR</th><th>Type</th><th>Causality</th><th>Variability</th><th>Start</th><th>Unit</th><th>Min</th><th>Max</th><th>Description</th></tr>\n");
    let opt = |v: Option<crate::physics::ParamValue>| v.map(format_value).unwrap_or_default();
    for v in table {
        h.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            v.vr,
            kind_name(v.kind),
            v.causality.name(),
            v.variability.name(),
            opt(v.start),
            escape(v.unit),
            opt(v.min),
            opt(v.max),
            escape(v.description)
        ));
    }
    h.push_str("</table>\n<h2>Log categories</h2>\n<ul>\n");
    for c in LogCategory::ALL {
        h.push_str(&format!(
            "<li><code>{}</code>: {}</li>\n",
            c.name(),
            escape(c.description())
        ));
    }
    h.push_str(
        "</ul>\n<p>Messages with status fmi2Error or fmi2Fatal are always passed to the \
logger, whatever the debug-logging settings.</p>\n</body>\n</html>\n",
    );
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_unit_has_a_definition() {
        for v in variables().unwrap() {
            if !v.unit.is_empty() {
                assert!(base_unit(v.unit).is_some(), "{}", v.unit);
            }
        }
    }

    #[test]
    fn rounding() {
        assert_eq!(round_significant(2.123456789, 6), 2.12346);
        assert_eq!(round_significant(123456789.0, 3), 123000000.0);
    }

    #[test]
    fn xml_is_generated() {
        let x = model_description_xml().unwrap();
        assert!(x.contains("modelIdentifier=\"VehicleBridge\""));
        assert!(x.contains("name=\"beam.EI\""));
    }
}
