//! The committed model descriptions are exactly what the variable tables generate, for every
//! model of the registry; the FMI layer names no model.

mod common;

use vbi::fmi2::model_description::{model_description_xml, REGENERATE_COMMAND};
use vbi::models::REGISTRY;

#[test]
fn committed_model_descriptions_equal_generated() {
    for model in &REGISTRY {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(model.committed_path());
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        let generated = model_description_xml(model).expect("generate the model description");
        check_equal(&path, &committed, &generated);
    }
}

/// modelDescription/ holds exactly one file per model of the registry (the Python validators
/// take their list of FMUs from it); its fmi3/ folder is checked by fmu_model_description3.rs.
#[test]
fn the_committed_model_descriptions_are_the_registry() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name() != "fmi3")
        .map(|e| format!("modelDescription/{}", e.file_name().to_string_lossy()))
        .collect();
    files.sort();
    let mut registry: Vec<String> = REGISTRY.iter().map(|m| m.committed_path()).collect();
    registry.sort();
    assert_eq!(files, registry);
}

/// The tests' per-model knowledge ([`common::ModelKind`]) covers every model of the registry,
/// in registry order: a model added to the registry without it fails here.
#[test]
fn model_kinds_cover_the_registry() {
    let kinds: Vec<&str> = common::ModelKind::ALL
        .iter()
        .map(|k| k.identifier())
        .collect();
    let registry: Vec<&str> = REGISTRY.iter().map(|m| m.identifier).collect();
    assert_eq!(kinds, registry);
}

/// No file of the FMI layer names a model of the registry, or reaches into `crate::models` or
/// `crate::physics` outside a line marked as a test-only exception: the layer is generic over
/// the trait and has its own value types.
/// `unsafe` code lives in the FMI layer only: no `unsafe` block, function or impl anywhere
/// else in the library, the CLI or fmu-build (doc comments may name the word).
#[test]
fn unsafe_stays_in_the_fmi_layer() {
    fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                rust_files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    rust_files(&root.join("fmu-build/src"), &mut files);
    let fmi2 = root.join("src/fmi2");
    let fmi3 = root.join("src/fmi3");
    let mut found = Vec::new();
    for path in files
        .iter()
        .filter(|p| !p.starts_with(&fmi2) && !p.starts_with(&fmi3))
    {
        let text = std::fs::read_to_string(path).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            let words: Vec<&str> = code
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .collect();
            if words.contains(&"unsafe") {
                found.push(format!("{}:{}: {}", path.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "unsafe outside src/fmi2 and src/fmi3: {found:#?}"
    );
}

#[test]
fn the_fmi_layer_names_no_model() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    let entries = std::fs::read_dir(root.join("src/fmi2"))
        .unwrap()
        .chain(std::fs::read_dir(root.join("src/fmi3")).unwrap());
    for entry in entries {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        for (n, line) in text.lines().enumerate() {
            if line.contains("layer-check: allow (test only)") {
                continue;
            }
            let words: Vec<&str> = line
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .collect();
            for model in &REGISTRY {
                if words.contains(&model.identifier) {
                    found.push(format!(
                        "{}:{}: {}",
                        path.display(),
                        n + 1,
                        model.identifier
                    ));
                }
            }
            for module in ["models::", "physics::"] {
                if line.contains(module) {
                    found.push(format!("{}:{}: {module}", path.display(), n + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "the FMI layer names models: {found:#?}");
}

fn check_equal(path: &std::path::Path, committed: &str, generated: &str) {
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
    let x = common::ModelKind::VehicleBridge
        .model_description_xml()
        .unwrap();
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
        &format!(
            "guid=\"{}\"",
            common::ModelKind::VehicleBridge.guid().unwrap()
        ),
    ] {
        assert!(x.contains(needle), "missing {needle}");
    }
    // Model Exchange for the closed models only.
    for needle in [
        "<ModelExchange\n    modelIdentifier=\"VehicleBridge\"",
        "providesDirectionalDerivative=\"true\"/>\n  <CoSimulation",
        "completedIntegratorStepNotNeeded=\"true\"",
    ] {
        assert!(x.contains(needle), "missing {needle}");
    }
    for kind in [common::ModelKind::Bridge, common::ModelKind::Vehicle2DOF] {
        assert!(!kind
            .model_description_xml()
            .unwrap()
            .contains("<ModelExchange"));
    }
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

/// Every model's documentation page names each of its variables, states what startTime
/// means, and gives the sign conventions; the halves' pages carry the wiring table.
#[test]
fn documentation_pages_name_every_variable() {
    for model in &REGISTRY {
        let html = vbi::fmi2::documentation_html(model).unwrap();
        for v in (model.variables)().unwrap() {
            let name = format!("<code>{}</code>", v.name);
            assert!(
                html.contains(&name),
                "{}: {} missing",
                model.identifier,
                v.name
            );
        }
        let start = vbi::fmi2::model_description::escape(model.start_time);
        assert!(html.contains(&start), "{}", model.identifier);
        assert!(html.contains("Sign conventions"), "{}", model.identifier);
        // No entity stacked into nonsense (e.g. four combining dots for a second derivative).
        assert!(!html.contains("&#776;&#776;"), "{}", model.identifier);
        if model.can_interpolate_inputs {
            assert!(html.contains("Coupling Bridge and Vehicle2DOF"));
            assert!(html.contains("Load 1 is the rear axle"));
        }
    }
}

/// FMI 2.0 declares no time variable, so an output that depends on the time alone (an axle's
/// position) has no `dependencies` attribute: "depends on every known", not "on none".
#[test]
fn an_output_of_the_time_alone_is_not_declared_independent() {
    for (kind, name) in [
        (common::ModelKind::VehicleBridge, "x_front"),
        (common::ModelKind::TrainBridge, "axle[1].position"),
    ] {
        let x = kind.model_description_xml().unwrap();
        let at = x.find(&format!("name=\"{name}\"")).unwrap();
        let index = x[..at].matches("<ScalarVariable").count();
        let outputs = &x[x.find("<Outputs>").unwrap()..x.find("</Outputs>").unwrap()];
        let line = outputs
            .lines()
            .find(|l| l.contains(&format!("<Unknown index=\"{index}\"")))
            .unwrap_or_else(|| panic!("{name} (index {index}) is not among the outputs"));
        assert!(!line.contains("dependencies"), "{name}: {line}");
    }
}
