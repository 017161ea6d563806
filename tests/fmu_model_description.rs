//! The committed model description is exactly what the variable table generates.

use vbi::fmi2::model_description::{model_description_xml, REGENERATE_COMMAND};
use vbi::fmi2::COMMITTED_PATH;

#[test]
fn committed_model_description_equals_generated() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(COMMITTED_PATH);
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let generated = model_description_xml().expect("generate the model description");
    if committed != generated {
        let line = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or("(length differs)".to_string(), |i| {
                format!("first difference at line {}", i + 1)
            });
        panic!(
            "{} is out of date with the variable table: {line}.\nRegenerate it with:\n    {REGENERATE_COMMAND}",
            path.display()
        );
    }
}

#[test]
fn contract_attributes() {
    let x = model_description_xml().unwrap();
    for needle in [
        "fmiVersion=\"2.0\"",
        "modelName=\"VehicleBridge\"",
        "modelIdentifier=\"VehicleBridge\"",
        "variableNamingConvention=\"structured\"",
        "canHandleVariableCommunicationStepSize=\"true\"",
        "canGetAndSetFMUstate=\"true\"",
        "canSerializeFMUstate=\"true\"",
        "canNotUseMemoryManagementFunctions=\"true\"",
        "canInterpolateInputs=\"false\"",
        "maxOutputDerivativeOrder=\"0\"",
        "canRunAsynchronuously=\"false\"",
        "needsExecutionTool=\"false\"",
        "<DefaultExperiment startTime=\"0\"",
        "stepSize=\"0.001\"",
        "<Category name=\"logStatusError\"",
        "<Category name=\"logStatusWarning\"",
        "<Category name=\"logAll\"",
        &format!("guid=\"{}\"", vbi::fmi2::guid().unwrap()),
    ] {
        assert!(x.contains(needle), "missing {needle}");
    }
    assert!(!x.contains("<ModelExchange"));
    // Every parameter: fixed, exact, with a start value.
    for &p in vbi::physics::ParamId::ALL {
        let at = x
            .find(&format!("name=\"{}\"", p.name()))
            .unwrap_or_else(|| panic!("{}", p.name()));
        let var = &x[at..at + x[at..].find("</ScalarVariable>").unwrap()];
        assert!(var.contains("causality=\"parameter\" variability=\"fixed\" initial=\"exact\""));
        assert!(var.contains("start=\""), "{var}");
    }
    // XML comments must not contain "--".
    let mut rest = x.as_str();
    while let Some(i) = rest.find("<!--") {
        let end = rest[i + 4..].find("-->").unwrap();
        assert!(!rest[i + 4..i + 4 + end].contains("--"));
        rest = &rest[i + 4 + end + 3..];
    }
}
