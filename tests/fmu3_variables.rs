//! The FMI 3.0 variables derived from each model's table: which families become arrays,
//! their value references and dependencies, and the instantiation tokens.

use vbi::fmi3::variables::*;
use vbi::models::REGISTRY;

#[test]
fn families_become_arrays_and_everything_else_stays() {
    for m in &REGISTRY {
        let table = (m.variables)().unwrap();
        let vars = fmi3_variables(&table).unwrap();
        assert_eq!(vars[0].name, "time");
        // Every FMI 2.0 variable is an element of exactly one FMI 3.0 variable.
        let mut elements: Vec<u32> = vars.iter().flat_map(|v| v.elements.clone()).collect();
        elements.sort_unstable();
        let mut vrs: Vec<u32> = table.iter().map(|v| v.vr).collect();
        vrs.sort_unstable();
        assert_eq!(elements, vrs, "{}", m.identifier);
        VarIndex3::new(vars.clone()).unwrap();
        for v in &vars {
            let expected = if v.name == "time" { 0 } else { v.len() };
            assert_eq!(v.elements.len(), expected, "{}", v.name);
            if let Some(n) = v.dimension {
                assert!(!v.name.contains('['), "{}", v.name);
                assert_eq!(v.elements.len(), n);
                assert!(v.description.contains(" k"), "{}", v.description);
                if n <= 4 {
                    // Short families list each element's own description.
                    for &e in &v.elements {
                        let d = &table.iter().find(|t| t.vr == e).unwrap().description;
                        assert!(v.description.contains(d.as_str()), "{}", v.description);
                    }
                }
            }
        }
    }
    let tb = vbi::models::by_identifier("TrainBridge").unwrap();
    let vars = fmi3_variables(&(tb.variables)().unwrap()).unwrap();
    let dim = |name: &str| vars.iter().find(|v| v.name == name).unwrap().dimension;
    assert_eq!(dim("axle.force"), Some(64));
    assert_eq!(dim("axle.position"), Some(64));
    assert_eq!(dim("vehicle.acceleration"), Some(32));
    assert_eq!(dim("section.w"), Some(21));
    assert_eq!(dim("state.q[1]"), None);
    let force = vars.iter().find(|v| v.name == "axle.force").unwrap();
    assert!(
        force.description.starts_with("Element k = 1..64 (axle[k].force in FMI 2.0): Contact force of axle k (1 = the leading axle"),
        "{}",
        force.description
    );
    let br = vbi::models::by_identifier("Bridge").unwrap();
    let vars = fmi3_variables(&(br.variables)().unwrap()).unwrap();
    for name in [
        "load.position",
        "load.force",
        "load.deflection",
        "load.velocity",
        "load.velocityPartial",
    ] {
        let v = vars.iter().find(|v| v.name == name).unwrap();
        assert_eq!(v.dimension, Some(64), "{name}");
    }
    // Outputs that depend on the loads depend on the arrays.
    let w = vars.iter().find(|v| v.name == "load.deflection").unwrap();
    let position = vars.iter().find(|v| v.name == "load.position").unwrap();
    assert!(w.dependencies.contains(&position.vr));
}

#[test]
fn a_family_with_unlike_elements_is_refused() {
    let tb = vbi::models::by_identifier("TrainBridge").unwrap();
    let mut table = (tb.variables)().unwrap();
    let i = table
        .iter()
        .position(|v| v.name == "axle[3].force")
        .unwrap();
    table[i].unit = "m";
    let e = fmi3_variables(&table).unwrap_err();
    assert!(
        e.contains("axle[3].force") && e.contains("axle.force"),
        "{e}"
    );
}

#[test]
fn tokens_differ_between_models_and_from_the_fmi2_guids() {
    let mut tokens = Vec::new();
    for m in &REGISTRY {
        let t =
            instantiation_token(m.identifier, m.model_exchange, &(m.variables)().unwrap()).unwrap();
        assert_ne!(t, m.guid().unwrap());
        assert!(!tokens.contains(&t));
        tokens.push(t);
    }
}

/// An instance's variables (built without the dependencies) are the model description's
/// but for them.
#[test]
fn the_instances_variables_differ_only_in_the_dependencies() {
    for m in &REGISTRY {
        let table = (m.variables)().unwrap();
        let mut full = fmi3_variables(&table).unwrap();
        assert!(full.iter().any(|v| !v.dependencies.is_empty()) || !m.model_exchange);
        for v in &mut full {
            v.dependencies.clear();
        }
        assert_eq!(
            fmi3_variables_without_dependencies(&table).unwrap(),
            full,
            "{}",
            m.identifier
        );
    }
}
