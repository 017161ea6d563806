//! No allocation per `fmi2DoStep`, for every model of the registry, checked with a counting
//! global allocator (this test binary only): after initialization and one warm-up step,
//! 200 communication steps (the halves with moving, changing inputs extrapolated by their
//! derivatives, so loads enter the beam and sub-steps are cut there) allocate nothing; nor do
//! 300 steps of a Bridge with 64 loads whose speeds are inferred; for TrainBridge neither does
//! reading every output after each step, nor reading its section outputs (the EN check's,
//! computed when first read at a new time) alone. In Model Exchange, repeated
//! fmi2GetDirectionalDerivative calls of VehicleBridge and TrainBridge allocate nothing, nor
//! does an integrator's evaluation (fmi2SetTime, fmi2SetContinuousStates, fmi2GetDerivatives).

#[path = "common/mod.rs"]
mod common;

#[path = "common/counting.rs"]
mod counting;

use counting::{allocations, assert_counting, Counting};
use std::ffi::CString;
use vbi::fmi2::api::*;
use vbi::fmi2::types::{Fmi2CallbackFunctions, Fmi2Status};
use vbi::fmi2Instantiate;

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn do_step_allocates_nothing() {
    use common::{vr_of, ModelKind};
    assert_counting();
    for kind in ModelKind::ALL {
        let log = Box::new(common::Log::default());
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(common::recording_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const common::Log as *mut _,
        });
        let name = CString::new("alloc").unwrap();
        let guid = CString::new(kind.guid().unwrap()).unwrap();
        let loc = CString::new("file:///tmp").unwrap();
        let h = 1e-3;
        // SAFETY: valid strings and callbacks that outlive the instance.
        unsafe {
            let c = fmi2Instantiate(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                loc.as_ptr(),
                &*callbacks,
                0,
                0,
            );
            assert!(!c.is_null());
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::Ok);
            assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::Ok);
            let inputs: Vec<(u32, f64, f64)> = match kind {
                // Two loads entering the beam at 55.6 m/s with growing forces.
                ModelKind::Bridge => vec![
                    (vr_of(kind, "load[1].position"), -0.05, 55.6),
                    (vr_of(kind, "load[1].force"), 1.4e5, 1e3),
                    (vr_of(kind, "load[2].position"), -0.01, 55.6),
                    (vr_of(kind, "load[2].force"), 1.4e5, 1e3),
                ],
                ModelKind::Vehicle2DOF => vec![
                    (vr_of(kind, "rail[1].deflection"), 0.0, 1e-3),
                    (vr_of(kind, "rail[2].velocity"), 0.0, 1e-2),
                ],
                ModelKind::VehicleBridge | ModelKind::TrainBridge => vec![],
            };
            for &(vr, x, _) in &inputs {
                assert_eq!(fmi2SetReal(c, &vr, 1, &x), Fmi2Status::Ok);
            }
            assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Ok);
            for &(vr, _, d) in &inputs {
                assert_eq!(
                    fmi2SetRealInputDerivatives(c, &vr, 1, &1, &d),
                    Fmi2Status::Ok
                );
            }
            // TrainBridge: every output read after each step (HSLM-A1's axles enter the beam
            // during the 200 steps, so its grid is cut at every entry).
            let outputs: Vec<u32> = if kind == ModelKind::TrainBridge {
                kind.table()
                    .iter()
                    .filter(|v| v.causality == vbi::fmi2::model::Causality::Output)
                    .map(|v| v.vr)
                    .collect()
            } else {
                Vec::new()
            };
            // TrainBridge's section outputs alone (computed on first read at a new time).
            let sections: Vec<u32> = if kind == ModelKind::TrainBridge {
                kind.table()
                    .iter()
                    .filter(|v| v.name.starts_with("section[") && !v.name.ends_with(".x"))
                    .map(|v| v.vr)
                    .collect()
            } else {
                Vec::new()
            };
            if kind == ModelKind::TrainBridge {
                assert_eq!(sections.len(), 4 * 21);
                assert!(sections.iter().all(|vr| outputs.contains(vr)));
            }
            let mut values = vec![0.0; outputs.len()];
            let mut section_values = vec![0.0; sections.len()];
            assert_eq!(fmi2DoStep(c, 0.0, h, 1), Fmi2Status::Ok);
            assert_eq!(
                fmi2GetReal(c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr()),
                Fmi2Status::Ok
            );
            let before = allocations();
            for i in 1..=200 {
                assert_eq!(
                    fmi2DoStep(c, i as f64 * h, h, 1),
                    Fmi2Status::Ok,
                    "{kind:?}"
                );
                // Odd steps: the sections first, alone; every step: everything.
                if i % 2 == 1 {
                    assert_eq!(
                        fmi2GetReal(
                            c,
                            sections.as_ptr(),
                            sections.len(),
                            section_values.as_mut_ptr()
                        ),
                        Fmi2Status::Ok
                    );
                }
                assert_eq!(
                    fmi2GetReal(c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr()),
                    Fmi2Status::Ok
                );
            }
            let allocated = allocations() - before;
            if kind == ModelKind::TrainBridge {
                // Not vacuous: the axles on the beam bend it (section 11 is mid-span).
                assert!(section_values[10] > 0.0, "{section_values:?}");
            }
            assert_eq!(
                allocated, 0,
                "{kind:?}: {allocated} allocations in 200 fmi2DoStep"
            );
            fmi2FreeInstance(c);
        }
    }
    bridge_with_64_inferred_loads_steps_without_allocating();
    directional_derivatives_allocate_nothing();
}

/// Bridge with 64 loads, a 3 m-spaced train entering the beam, positions set at every
/// communication point without derivatives (the speeds inferred): the fmi2DoStep calls
/// allocate nothing (the fmi2SetReal calls between them are not counted). Part of the one
/// test above: the counter is process-wide, so a second test running beside it (or libtest
/// reporting its end) would count.
fn bridge_with_64_inferred_loads_steps_without_allocating() {
    use common::{vr_of, ModelKind};
    let kind = ModelKind::Bridge;
    let log = Box::new(common::Log::default());
    let callbacks = Box::new(Fmi2CallbackFunctions {
        logger: Some(common::recording_logger()),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: &*log as *const common::Log as *mut _,
    });
    let name = CString::new("alloc64").unwrap();
    let guid = CString::new(kind.guid().unwrap()).unwrap();
    let loc = CString::new("file:///tmp").unwrap();
    let (h, v, n) = (1e-3, 55.6, 64);
    let mut vrs = Vec::new();
    for i in 1..=n {
        vrs.push(vr_of(kind, &format!("load[{i}].position")));
        vrs.push(vr_of(kind, &format!("load[{i}].force")));
    }
    let count = vr_of(kind, "loads.count");
    let inputs = |t: f64| -> Vec<f64> {
        (0..n)
            .flat_map(|i| [v * t - 0.5 - 3.0 * i as f64, 1e5])
            .collect()
    };
    // SAFETY: valid strings, arrays and callbacks that outlive the instance.
    unsafe {
        let c = fmi2Instantiate(
            name.as_ptr(),
            1,
            guid.as_ptr(),
            loc.as_ptr(),
            &*callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(fmi2SetInteger(c, &count, 1, &64), Fmi2Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Ok);
        let mut allocated = 0;
        for k in 0..=300 {
            let t = k as f64 * h;
            let x = inputs(t);
            assert_eq!(
                fmi2SetReal(c, vrs.as_ptr(), vrs.len(), x.as_ptr()),
                Fmi2Status::Ok
            );
            let before = allocations();
            assert_eq!(fmi2DoStep(c, t, h, 1), Fmi2Status::Ok);
            if k > 0 {
                allocated += allocations() - before;
            }
        }
        // The train is on the beam (17 loads after 0.3 s).
        let w = vr_of(kind, "w_mid");
        let mut out = 0.0;
        assert_eq!(fmi2GetReal(c, &w, 1, &mut out), Fmi2Status::Ok);
        assert!(out > 0.0, "{out}");
        assert_eq!(allocated, 0, "{allocated} allocations in 300 fmi2DoStep");
        fmi2FreeInstance(c);
    }
}

/// Model Exchange, continuous-time mode at t = 0.3 s (axles on the beam): after one warm-up
/// call, 100 fmi2GetDirectionalDerivative calls of every state derivative and output (seeded
/// by every state, then by one state, alternately) allocate nothing. Part of the one test
/// above, for the reason given there.
fn directional_derivatives_allocate_nothing() {
    use common::ModelKind;
    use vbi::fmi2::model::Causality;
    use vbi::fmi2::types::Fmi2EventInfo;
    for kind in [ModelKind::VehicleBridge, ModelKind::TrainBridge] {
        let log = Box::new(common::Log::default());
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(common::recording_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const common::Log as *mut _,
        });
        let name = CString::new("alloc-me").unwrap();
        let guid = CString::new(kind.guid().unwrap()).unwrap();
        let loc = CString::new("file:///tmp").unwrap();
        let table = kind.table();
        let states: Vec<u32> = table
            .iter()
            .filter(|v| v.name.starts_with("state."))
            .map(|v| v.vr)
            .collect();
        let unknowns: Vec<u32> = table
            .iter()
            .filter(|v| {
                v.name.starts_with("der(")
                    || (v.causality == Causality::Output
                        && !(v.name.starts_with("section[") && v.name.ends_with(".x")))
            })
            .map(|v| v.vr)
            .collect();
        assert!(states.len() > 100, "{kind:?}: {} states", states.len());
        assert!(unknowns.len() > states.len(), "{kind:?}");
        let all_seeds = vec![1.0; states.len()];
        let mut out = vec![0.0; unknowns.len()];
        // SAFETY: valid strings, arrays and callbacks that outlive the instance.
        unsafe {
            let c = fmi2Instantiate(
                name.as_ptr(),
                0,
                guid.as_ptr(),
                loc.as_ptr(),
                &*callbacks,
                0,
                0,
            );
            assert!(!c.is_null());
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::Ok);
            assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::Ok);
            assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Ok);
            let mut info: Fmi2EventInfo = std::mem::zeroed();
            assert_eq!(fmi2NewDiscreteStates(c, &mut info), Fmi2Status::Ok);
            assert_eq!(fmi2EnterContinuousTimeMode(c), Fmi2Status::Ok);
            assert_eq!(fmi2SetTime(c, 0.3), Fmi2Status::Ok);
            let call = |knowns: &[u32], seeds: &[f64], out: &mut [f64]| {
                fmi2GetDirectionalDerivative(
                    c,
                    unknowns.as_ptr(),
                    unknowns.len(),
                    knowns.as_ptr(),
                    knowns.len(),
                    seeds.as_ptr(),
                    out.as_mut_ptr(),
                )
            };
            assert_eq!(call(&states, &all_seeds, &mut out), Fmi2Status::Ok);
            let before = allocations();
            for i in 0..100 {
                let s = if i % 2 == 0 {
                    call(&states, &all_seeds, &mut out)
                } else {
                    call(&states[..1], &all_seeds[..1], &mut out)
                };
                assert_eq!(s, Fmi2Status::Ok, "{kind:?}");
            }
            let allocated = allocations() - before;
            // Not vacuous: q_1 moves the contact forces.
            assert!(out.iter().any(|&v| v != 0.0), "{kind:?}");
            assert_eq!(
                allocated, 0,
                "{kind:?}: {allocated} allocations in 100 fmi2GetDirectionalDerivative"
            );
            // An integrator's evaluation: time, states, derivatives (after one warm-up).
            let nx = kind.model_type().continuous_states;
            let mut x = vec![0.0; nx];
            let mut dx = vec![0.0; nx];
            assert_eq!(
                fmi2GetContinuousStates(c, x.as_mut_ptr(), nx),
                Fmi2Status::Ok
            );
            let evaluate = |i: usize, x: &mut [f64], dx: &mut [f64]| {
                x[i % nx] *= 1.0 + 1e-6;
                assert_eq!(fmi2SetTime(c, 0.3 + 1e-5 * i as f64), Fmi2Status::Ok);
                assert_eq!(fmi2SetContinuousStates(c, x.as_ptr(), nx), Fmi2Status::Ok);
                assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), nx), Fmi2Status::Ok);
            };
            evaluate(0, &mut x, &mut dx);
            let before = allocations();
            for i in 1..=100 {
                evaluate(i, &mut x, &mut dx);
            }
            let allocated = allocations() - before;
            assert!(dx.iter().any(|&v| v != 0.0), "{kind:?}");
            assert_eq!(
                allocated, 0,
                "{kind:?}: {allocated} allocations in 100 fmi2SetTime + fmi2SetContinuousStates + fmi2GetDerivatives"
            );
            fmi2FreeInstance(c);
        }
    }
}
