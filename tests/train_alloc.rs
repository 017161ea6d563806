//! Test 6b: no allocation per step, checked with a counting global allocator (this test binary
//! only): after construction, stepping a 3-car bogie train plus a force vehicle through
//! every contact configuration (entries, exits, the consistent accelerations there) and
//! reading the outputs into a reused `TrainOutputs` allocates nothing.

#[path = "common/counting.rs"]
mod counting;

use counting::{allocations, assert_counting, Counting};
use vbi::physics::train::{Train, TrainOutputs, TrainSimulation, VehicleModel, VehicleSpec};
use vbi::physics::Params;

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_allocates_nothing() {
    let p = Params::preset("train-bridge").unwrap();
    let bogie = VehicleModel::Bogie {
        body_mass: 40_000.0,
        body_inertia: 2.0e6,
        bogie_mass: 3_000.0,
        bogie_inertia: 3_000.0,
        wheelset_mass: 1_500.0,
        secondary_stiffness: 6.0e5,
        secondary_damping: 2.0e4,
        primary_stiffness: 1.2e6,
        primary_damping: 1.0e4,
        bogie_distance: 17.5,
        axle_distance: 2.5,
    };
    let mut vehicles: Vec<VehicleSpec> = (0..3)
        .map(|i| VehicleSpec {
            offset: i as f64 * 25.0,
            model: bogie.clone(),
        })
        .collect();
    vehicles.push(VehicleSpec {
        offset: 80.0,
        model: VehicleModel::Force {
            axles: vec![0.0, 3.0],
            loads: vec![1e5, 1e5],
        },
    });
    let train = Train {
        name: "mixed".into(),
        vehicles,
    };
    let t_end = (p.beam.length + train.length()) / p.vehicle.speed + 0.5;
    let mut sim = TrainSimulation::new(p, train).unwrap();
    let mut out = sim.outputs();
    let mut out2 = TrainOutputs::default();
    sim.outputs_into(&mut out2);
    assert_counting();
    let before = allocations();
    let mut peak = 0.0f64;
    for i in 1..=500 {
        sim.advance_to(t_end * i as f64 / 500.0).unwrap();
        sim.outputs_into(&mut out);
        peak = peak.max(out.w_mid);
    }
    let after = allocations();
    assert!(peak > 0.0);
    assert_eq!(after - before, 0, "allocations while stepping");
}
