//! The FMU through the `fmi` crate (rust-fmi importer) as master: life cycle, variable
//! communication steps, FMU state save/restore and serialization, two instances in two threads;
//! and TrainBridge (String parameter, resources, Integer counts) against the train solver.

mod common;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::{FmiImport, FmiStatus};

fn import() -> Fmi2Import {
    fmi::import::from_path(&common::packed().fmu).expect("import the FMU")
}

fn vr(import: &Fmi2Import, name: &str) -> u32 {
    import
        .model_description()
        .model_variable_by_name(name)
        .unwrap_or_else(|_| panic!("variable {name} in the model description"))
        .value_reference
}

const OUTPUTS: [&str; 13] = [
    "Q1",
    "Q2",
    "w_mid",
    "u",
    "theta",
    "a_mid",
    "M_mid",
    "x_front",
    "x_rear",
    "w_mid_rate",
    "u_rate",
    "theta_rate",
    "V_mid",
];

fn output_vrs(import: &Fmi2Import) -> Vec<u32> {
    OUTPUTS.iter().map(|n| vr(import, n)).collect()
}

fn outputs(inst: &mut InstanceCS, vrs: &[u32]) -> Vec<f64> {
    let mut v = vec![0.0; vrs.len()];
    inst.get_real(vrs, &mut v).expect("get outputs");
    v
}

fn initialized(import: &Fmi2Import, name: &str, stop: Option<f64>) -> InstanceCS {
    let mut inst = import
        .instantiate_cs(name, false, false)
        .expect("instantiate");
    Common::setup_experiment(&mut inst, None, 0.0, stop).unwrap();
    Common::enter_initialization_mode(&mut inst).unwrap();
    Common::exit_initialization_mode(&mut inst).unwrap();
    inst
}

/// Steps of `h` from 0 to `n·h`, with t = k·h computed exactly (no accumulation).
fn run(inst: &mut InstanceCS, h: f64, n: usize, vrs: &[u32]) -> Vec<Vec<f64>> {
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * h;
        inst.do_step(t, h, true).expect("do_step");
        rows.push(outputs(inst, vrs));
    }
    rows
}

#[test]
fn model_description_parses_and_matches_the_contract() {
    let import = import();
    let md = import.model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "VehicleBridge");
    assert_eq!(md.guid, common::ModelKind::VehicleBridge.guid().unwrap());
    assert_eq!(md.variable_naming_convention.as_deref(), Some("structured"));
    let cs = md.co_simulation.as_ref().expect("CoSimulation element");
    assert_eq!(cs.model_identifier, "VehicleBridge");
    let me = md.model_exchange.as_ref().expect("ModelExchange element");
    assert_eq!(me.model_identifier, "VehicleBridge");
    assert_eq!(
        md.model_structure.derivatives.unknowns.len(),
        vbi::models::vehicle_bridge::STATES
    );
    for &p in vbi::physics::ParamId::ALL {
        vr(&import, p.name());
    }
    for name in OUTPUTS {
        vr(&import, name);
    }
    for name in ["solver.step", "solver.rhoInfinity"] {
        vr(&import, name);
    }
    assert_eq!(md.model_structure.outputs.unknowns.len(), OUTPUTS.len());
    let stop = md
        .default_experiment
        .as_ref()
        .and_then(|d| d.stop_time)
        .expect("stopTime");
    let expected = vbi::physics::Params::preset("train-bridge")
        .unwrap()
        .default_end_time();
    assert!(
        (stop - expected).abs() < 1e-5 * expected,
        "{stop} vs {expected}"
    );
}

#[test]
fn full_life_cycle() {
    let import = import();
    let vrs = output_vrs(&import);
    let mut inst = import
        .instantiate_cs("life", false, true)
        .expect("instantiate");
    assert_eq!(Common::get_version(&inst), "2.0");
    assert_eq!(Common::get_types_platform(&inst), "default");
    let stop = 0.5;
    Common::setup_experiment(&mut inst, None, 0.0, Some(stop)).unwrap();
    Common::enter_initialization_mode(&mut inst).unwrap();

    // Start values are the train-bridge preset; outputs exist before initialization ends.
    let mut mass = [0.0];
    inst.get_real(&[vr(&import, "vehicle.mass")], &mut mass)
        .unwrap();
    assert_eq!(mass[0], 28950.0);
    let mut modes = [0];
    inst.get_integer(&[vr(&import, "beam.modes")], &mut modes)
        .unwrap();
    assert_eq!(modes[0], 5);
    let mut total = [0];
    inst.get_boolean(&[vr(&import, "contact.totalDerivative")], &mut total)
        .unwrap();
    assert_eq!(total[0], 1);
    let initial = outputs(&mut inst, &vrs);
    assert!(initial.iter().all(|x| x.is_finite()), "{initial:?}");

    // A parameter set in initialization mode takes effect.
    let speed = 40.0;
    inst.set_real(&[vr(&import, "vehicle.speed")], &[speed])
        .unwrap();
    inst.set_integer(&[vr(&import, "beam.modes")], &[3])
        .unwrap();
    Common::exit_initialization_mode(&mut inst).unwrap();

    let h = 1e-3;
    let n = (stop / h).round() as usize;
    let rows = run(&mut inst, h, n, &vrs);
    let last = rows.last().unwrap();
    assert!(rows.iter().flatten().all(|x| x.is_finite()));
    let x_front = last[7];
    let x_rear = last[8];
    assert!(
        (x_front - speed * stop).abs() < 1e-9 * speed * stop,
        "x_front {x_front}"
    );
    assert!((x_front - x_rear - 12.6).abs() < 1e-9, "x_rear {x_rear}");
    assert_eq!(inst.last_successful_time().unwrap(), n as f64 * h);

    Common::terminate(&mut inst).unwrap();
    let after = outputs(&mut inst, &vrs);
    assert_eq!(&after, last, "outputs stay readable after fmi2Terminate");

    // Reset: back to instantiated with start values; a second run reproduces the first.
    Common::reset(&mut inst).unwrap();
    Common::setup_experiment(&mut inst, None, 0.0, Some(stop)).unwrap();
    Common::enter_initialization_mode(&mut inst).unwrap();
    inst.get_real(&[vr(&import, "vehicle.speed")], &mut mass)
        .unwrap();
    assert_eq!(mass[0], 55.6, "fmi2Reset restores the start values");
    inst.set_real(&[vr(&import, "vehicle.speed")], &[speed])
        .unwrap();
    inst.set_integer(&[vr(&import, "beam.modes")], &[3])
        .unwrap();
    Common::exit_initialization_mode(&mut inst).unwrap();
    let again = run(&mut inst, h, n, &vrs);
    assert_eq!(again, rows, "same parameters, same trajectory");
}

#[test]
fn variable_communication_steps_give_the_same_outputs() {
    let import = import();
    let vrs = output_vrs(&import);
    let t_end = 0.6;

    // Reference: fixed steps of 1 ms, sampled every 0.1 s.
    let mut a = initialized(&import, "fixed", Some(t_end));
    let mut reference = Vec::new();
    for k in 0..600 {
        let t = k as f64 * 1e-3;
        a.do_step(t, 1e-3, true).unwrap();
        if (k + 1) % 100 == 0 {
            reference.push(((k + 1) as f64 * 1e-3, outputs(&mut a, &vrs)));
        }
    }

    // Irregular steps that land on the same sample times.
    let mut b = initialized(&import, "variable", Some(t_end));
    let pattern: [f64; 5] = [0.0137, 0.0003, 0.021, 0.0071, 0.0429];
    let mut t = 0.0;
    let mut k = 0;
    for (sample_t, expected) in &reference {
        while *sample_t - t > 1e-12 {
            let h = pattern[k % pattern.len()].min(*sample_t - t);
            b.do_step(t, h, true).unwrap();
            t += h;
            k += 1;
        }
        let got = outputs(&mut b, &vrs);
        for (i, (g, e)) in got.iter().zip(expected).enumerate() {
            let scale = e.abs().max(1e-12);
            assert!(
                (g - e).abs() <= 1e-6 * scale,
                "{} at t = {sample_t}: {g} vs {e}",
                OUTPUTS[i]
            );
        }
    }
}

#[test]
fn saved_state_reproduces_the_trajectory_bit_for_bit() {
    let import = import();
    let vrs = output_vrs(&import);
    let mut inst = initialized(&import, "state", None);
    let h = 2.5e-3;
    run(&mut inst, h, 100, &vrs);
    let state = inst.get_fmu_state().unwrap();

    let continue_from = |inst: &mut InstanceCS| -> Vec<Vec<f64>> {
        let mut rows = Vec::new();
        for k in 100..300 {
            inst.do_step(k as f64 * h, h, true).unwrap();
            rows.push(outputs(inst, &vrs));
        }
        rows
    };
    let first = continue_from(&mut inst);
    inst.set_fmu_state(&state).ok().unwrap();
    let second = continue_from(&mut inst);
    let bits =
        |rows: &Vec<Vec<f64>>| -> Vec<u64> { rows.iter().flatten().map(|x| x.to_bits()).collect() };
    assert_eq!(bits(&first), bits(&second));

    // Serialized and deserialized (in another instance), the state continues identically.
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    let mut other = initialized(&import, "other", None);
    let restored = other.deserialize_fmu_state(&bytes).unwrap();
    other.set_fmu_state(&restored).ok().unwrap();
    let third = continue_from(&mut other);
    assert_eq!(bits(&first), bits(&third));
    // Serializing the restored state gives the same bytes.
    assert_eq!(other.serialize_fmu_state(&restored).unwrap(), bytes);
}

#[test]
fn corrupted_serialized_states_are_refused() {
    let import = import();
    let vrs = output_vrs(&import);
    let mut inst = initialized(&import, "corrupt", None);
    run(&mut inst, 1e-2, 10, &vrs);
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    let before = outputs(&mut inst, &vrs);

    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), vec![]),
        (
            "garbage".into(),
            (0..200u32).map(|i| (i * 37 % 251) as u8).collect(),
        ),
        ("header only".into(), bytes[..66].to_vec()),
        ("truncated".into(), bytes[..bytes.len() - 1].to_vec()),
        ("padded".into(), [bytes.clone(), vec![0]].concat()),
    ];
    for (name, at) in [
        ("magic", 0),
        ("version", 8),
        ("guid", 20),
        ("length", 50),
        ("checksum", 60),
        ("payload", 70),
        ("last byte", bytes.len() - 1),
    ] {
        let mut b = bytes.clone();
        b[at] ^= 0x10;
        cases.push((format!("flipped {name}"), b));
    }
    for (name, b) in cases {
        assert!(
            matches!(
                inst.deserialize_fmu_state(&b),
                Err(fmi::fmi2::Fmi2Error::Error)
            ),
            "{name}"
        );
    }
    // The instance is unharmed.
    assert_eq!(outputs(&mut inst, &vrs), before);
    inst.do_step(0.1, 1e-2, true).unwrap();
}

#[test]
fn two_instances_in_two_threads_equal_serial_runs() {
    let import = std::sync::Arc::new(import());
    let vrs = output_vrs(&import);
    let speeds = [30.0, 70.0];
    let simulate = |import: &Fmi2Import, name: &str, speed: f64| -> Vec<Vec<f64>> {
        let mut inst = import.instantiate_cs(name, false, false).unwrap();
        Common::setup_experiment(&mut inst, None, 0.0, None).unwrap();
        Common::enter_initialization_mode(&mut inst).unwrap();
        inst.set_real(&[vr(import, "vehicle.speed")], &[speed])
            .unwrap();
        Common::exit_initialization_mode(&mut inst).unwrap();
        run(&mut inst, 2e-3, 400, &output_vrs(import))
    };
    let serial: Vec<_> = speeds
        .iter()
        .map(|&v| simulate(&import, "serial", v))
        .collect();
    let parallel: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = speeds
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let import = import.clone();
                s.spawn(move || simulate(&import, &format!("thread{i}"), v))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(serial, parallel);
    assert_ne!(serial[0], serial[1], "different speeds differ");
    assert_eq!(vrs.len(), OUTPUTS.len());
}

/// TrainBridge through the `fmi` crate: the train named by `fmi2SetString` is found in the
/// FMU's `resources/` (the importer's unpacked copy), `fmi2GetString` reads the name back, the
/// counts are Integer calculated parameters, and variable communication steps give, at every
/// communication point, the outputs of `TrainSimulation` run directly, bit for bit.
#[test]
fn train_bridge_through_the_fmi_crate_equals_the_train_simulation() {
    use vbi::physics::train::{Train, TrainSimulation};
    use vbi::physics::Params;

    let import: Fmi2Import =
        fmi::import::from_path(common::packed_model(common::ModelKind::TrainBridge))
            .expect("import TrainBridge.fmu");
    let name = "ice3-velaro-e.toml";
    let speed = 70.0;
    let mut inst = import
        .instantiate_cs("train", false, false)
        .expect("instantiate");
    Common::setup_experiment(&mut inst, None, 0.0, None).unwrap();
    Common::enter_initialization_mode(&mut inst).unwrap();
    let name_vr = vr(&import, "train.name");
    inst.set_string(&[name_vr], &[std::ffi::CString::new(name).unwrap()])
        .unwrap();
    inst.set_real(&[vr(&import, "train.speed")], &[speed])
        .unwrap();
    Common::exit_initialization_mode(&mut inst).unwrap();
    let mut back = vec![std::ffi::CString::default()];
    inst.get_string(&[name_vr], &mut back).unwrap();
    assert_eq!(back[0].to_str().unwrap(), name);

    let resources = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/trains");
    let train = Train::from_file(&resources.join(name)).unwrap();
    let mut counts = [0i32; 2];
    inst.get_integer(
        &[vr(&import, "train.axles"), vr(&import, "train.vehicles")],
        &mut counts,
    )
    .unwrap();
    assert_eq!(
        (counts[0] as usize, counts[1] as usize),
        (train.axle_count(), train.vehicles.len())
    );

    let mut p = Params::preset("train-bridge").unwrap();
    p.vehicle.speed = speed;
    let mut sim = TrainSimulation::new(p, train.clone()).unwrap();
    let names: Vec<String> = [
        "w_mid",
        "a_mid",
        "M_mid",
        "axle[1].force",
        "vehicle[8].acceleration",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain((1..=train.axle_count()).map(|i| format!("axle[{i}].force")))
    .collect();
    let vrs: Vec<u32> = names.iter().map(|n| vr(&import, n)).collect();
    // Communication steps of 1, 3.7 and 10 ms in turn.
    let mut t = 0.0;
    for k in 0..600 {
        let h = [1e-3, 3.7e-3, 1e-2][k % 3];
        inst.do_step(t, h, true).expect("do_step");
        t += h;
        sim.advance_to(t).unwrap();
        let o = sim.outputs();
        let expected: Vec<f64> = [o.w_mid, o.a_mid, o.m_mid, o.forces[0], o.body_acc[7]]
            .into_iter()
            .chain(o.forces.iter().copied())
            .collect();
        assert_eq!(outputs(&mut inst, &vrs), expected, "t = {t}");
    }
}
