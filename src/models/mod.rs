//! The FMUs of the shared library, one file each, and their registry.
//!
//! Each model implements [`crate::fmi2::model::Model`] over [`crate::physics`]: its variable
//! table, its values and its physics. [`REGISTRY`] lists them; the crate hands it to the FMI
//! layer (`fmi2Instantiate` picks the model by GUID), and `fmu-build`, the committed model
//! descriptions and the tests iterate over it. A new FMU is one new file here and one line in
//! [`REGISTRY`].

pub mod bridge;
pub mod common;
pub mod me;
pub mod train_bridge;
pub mod vehicle2dof;
pub mod vehicle_bridge;

use crate::fmi2::ModelType;

/// Every FMU of the binary.
pub static REGISTRY: [ModelType; 4] = [
    ModelType::of::<vehicle_bridge::VehicleBridge>(),
    ModelType::of::<bridge::Bridge>(),
    ModelType::of::<vehicle2dof::Vehicle2Dof>(),
    ModelType::of::<train_bridge::TrainBridge>(),
];

/// The registry entry with `modelIdentifier` `identifier`.
pub fn by_identifier(identifier: &str) -> Option<&'static ModelType> {
    REGISTRY.iter().find(|m| m.identifier == identifier)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::erased::find_by_guid;
    use crate::fmi2::machine::Mode;
    use crate::fmi2::state::{SavedState, StateHeader};
    use crate::fmi2::variables::{VarIndex, GUID_LEN};

    #[test]
    fn every_table_has_unique_names_and_value_references() {
        for m in &REGISTRY {
            let table = (m.variables)().unwrap();
            let mut names: Vec<_> = table.iter().map(|v| v.name.as_str()).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), table.len(), "{}", m.identifier);
            VarIndex::new(&table).unwrap();
        }
    }

    #[test]
    fn value_references_round_trip() {
        for id in vehicle_bridge::VarId::all() {
            assert_eq!(vehicle_bridge::VarId::from_vr(id.vr()), Some(id));
        }
        for v in bridge::Var::all() {
            assert_eq!(bridge::Var::from_vr(v.vr()), Some(v), "{}", v.name());
        }
        for v in vehicle2dof::Var::all() {
            assert_eq!(vehicle2dof::Var::from_vr(v.vr()), Some(v), "{}", v.name());
        }
        for v in train_bridge::Var::all() {
            assert_eq!(train_bridge::Var::from_vr(v.vr()), Some(v), "{}", v.name());
        }
        // And nothing else decodes.
        let bridge_vars = bridge::Var::all();
        let vehicle_vars = vehicle2dof::Var::all();
        let train_vars = train_bridge::Var::all();
        for vr in 0..6000 {
            if let Some(v) = train_bridge::Var::from_vr(vr) {
                assert!(train_vars.contains(&v), "{vr}");
            }
            if let Some(v) = bridge::Var::from_vr(vr) {
                assert!(bridge_vars.contains(&v), "{vr}");
            }
            if let Some(v) = vehicle2dof::Var::from_vr(vr) {
                assert!(vehicle_vars.contains(&v), "{vr}");
            }
        }
    }

    #[test]
    fn guids_are_well_formed_distinct_and_found() {
        let guids: Vec<&str> = REGISTRY.iter().map(|m| m.guid().unwrap()).collect();
        for (i, g) in guids.iter().enumerate() {
            assert_eq!(g.len(), GUID_LEN);
            assert!(g.starts_with('{') && g.ends_with('}'));
            assert!(std::ptr::eq(
                find_by_guid(&REGISTRY, g).unwrap(),
                &REGISTRY[i]
            ));
            for h in &guids[i + 1..] {
                assert_ne!(g, h);
            }
        }
        assert!(find_by_guid(&REGISTRY, "{00000000-0000-0000-0000-000000000000}").is_none());
    }

    fn fresh_state(m: &'static crate::fmi2::ModelType) -> SavedState {
        SavedState {
            model_type: m,
            header: StateHeader {
                mode: Mode::Instantiated,
                start_time: 0.0,
                stop_time: Some(2.5),
                time: 0.0,
            },
            model: m.new_model().unwrap().save(),
        }
    }

    #[test]
    fn serialized_states_round_trip_and_every_bit_flip_and_truncation_is_refused() {
        for m in &REGISTRY {
            let bytes = fresh_state(m).serialize().unwrap();
            let back = SavedState::deserialize(m, &bytes).unwrap();
            assert_eq!(back.serialize().unwrap(), bytes, "{}", m.identifier);
            for i in 0..bytes.len() {
                for bit in 0..8 {
                    let mut b = bytes.clone();
                    b[i] ^= 1 << bit;
                    assert!(
                        SavedState::deserialize(m, &b).is_err(),
                        "{}: flip at byte {i} bit {bit}",
                        m.identifier
                    );
                }
                assert!(SavedState::deserialize(m, &bytes[..i]).is_err());
            }
            let mut longer = bytes.clone();
            longer.push(0);
            assert!(SavedState::deserialize(m, &longer).is_err());
            // Another model's GUID in the header is refused.
            for other in REGISTRY.iter().filter(|o| !std::ptr::eq(*o, m)) {
                assert!(SavedState::deserialize(other, &bytes).is_err());
            }
        }
    }
}
