//! One `fmi2DoStep` through the C API (the exported functions, called in-process so the bench
//! is compiled with the same optimisation as the released `.so`), N = 5 and 50, at the default
//! experiment's communication step of 1 ms.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use std::ffi::CString;
use std::hint::black_box;
use vbi::fmi2::api::*;
use vbi::fmi2::types::{Fmi2CallbackFunctions, Fmi2Status};
use vbi::fmi2Instantiate;

fn dostep(c: &mut Criterion) {
    let mut group = c.benchmark_group("fmi2DoStep");
    for modes in [5i32, 50] {
        let log = Box::new(common::Log::default());
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(common::recording_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const common::Log as *mut _,
        });
        let name = CString::new("bench").unwrap();
        let guid = common::guid();
        let loc = CString::new("file:///tmp").unwrap();
        let h = 1e-3;
        // SAFETY: valid strings and callbacks that outlive the instance.
        unsafe {
            let inst = fmi2Instantiate(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                loc.as_ptr(),
                &*callbacks,
                0,
                0,
            );
            assert!(!inst.is_null());
            let vr = common::vr("beam.modes");
            let n = modes;
            assert_eq!(fmi2SetInteger(inst, &vr, 1, &n), Fmi2Status::Ok);
            assert_eq!(
                fmi2SetupExperiment(inst, 0, 0.0, 0.0, 0, 0.0),
                Fmi2Status::Ok
            );
            assert_eq!(fmi2EnterInitializationMode(inst), Fmi2Status::Ok);
            assert_eq!(fmi2ExitInitializationMode(inst), Fmi2Status::Ok);
            let out = common::output_vrs();
            let mut values = vec![0.0; out.len()];
            let mut i: u64 = 0;
            group.bench_function(format!("N={modes} h=1ms + GetReal"), |b| {
                b.iter(|| {
                    // Communication points as i·h, as a master computes them.
                    let t = i as f64 * h;
                    i += 1;
                    let s = fmi2DoStep(inst, t, (i as f64) * h - t, 1);
                    let g = fmi2GetReal(inst, out.as_ptr(), out.len(), values.as_mut_ptr());
                    black_box((s, g, values[0]))
                })
            });
            fmi2FreeInstance(inst);
        }
        drop(callbacks);
        drop(log);
    }
    group.finish();
}

criterion_group!(benches, dostep);
criterion_main!(benches);
