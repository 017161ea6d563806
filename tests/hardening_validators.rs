//! The model description as the `fmi` crate (rust-fmi 0.8) reads it.
//!
//! fmi-schema 0.8 has no `ModelDescription::validate()`; what it offers is a strict typed
//! parse (`hard_xml`, `FmiModelDescription::deserialize`): unknown or malformed attributes of
//! the known elements and wrong value types are errors. These tests parse the committed XML of
//! all three models with it and cross-check each parsed model against its variable table; the
//! XSD validation (xmllint), `fmpy validate` and `fmutool -check` are in
//! scripts/tests/test_validators.py.

use fmi::schema::fmi2::Fmi2ModelDescription;
use fmi::schema::traits::FmiModelDescription;

mod common;

use common::ModelKind;

#[test]
fn the_fmi_crate_parses_the_model_description_and_agrees_with_the_table() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(ModelKind::VehicleBridge.committed_path());
    let xml = std::fs::read_to_string(path).unwrap();
    let md = Fmi2ModelDescription::deserialize(&xml).expect("fmi-schema parse");
    assert_eq!(md.version_string(), "2.0");
    assert_eq!(md.model_name(), "VehicleBridge");
    assert!(matches!(
        md.major_version().unwrap(),
        fmi::schema::MajorVersion::FMI2
    ));
    let table = ModelKind::VehicleBridge.table();
    assert_eq!(md.num_variables(), table.len());
    for v in &table {
        let sv = md.model_variable_by_name(&v.name).expect(&v.name);
        assert_eq!(sv.value_reference, v.vr, "{}", v.name);
    }
    // The Model Exchange states, as the fmi crate counts them (the <Derivatives>).
    assert_eq!(md.num_states(), vbi::models::vehicle_bridge::STATES);
    assert_eq!(md.guid, ModelKind::VehicleBridge.guid().unwrap());
}

#[test]
fn the_fmi_crate_parses_every_model_and_agrees_with_its_table() {
    for kind in ModelKind::ALL {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(kind.committed_path());
        let xml = std::fs::read_to_string(path).unwrap();
        let md = Fmi2ModelDescription::deserialize(&xml).expect("fmi-schema parse");
        assert_eq!(md.model_name(), kind.identifier());
        let table = kind.table();
        assert_eq!(md.num_variables(), table.len(), "{kind:?}");
        for v in &table {
            let sv = md.model_variable_by_name(&v.name).expect(&v.name);
            assert_eq!(sv.value_reference, v.vr, "{}", v.name);
        }
        assert_eq!(
            md.num_states(),
            kind.model_type().continuous_states,
            "{kind:?}"
        );
        assert_eq!(md.guid, kind.guid().unwrap());
    }
}
