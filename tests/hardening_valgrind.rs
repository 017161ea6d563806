//! Memory: 1000 instantiate / simulate / free cycles under valgrind memcheck, with zero
//! errors and zero bytes definitely lost.
//!
//! The test re-runs this test binary under `valgrind --leak-check=full` with only the
//! ignored `cycles_child` test, which loads the FMU's shared library and does the cycles
//! (each: instantiate, set parameters, initialize, 3 steps, read outputs, save, serialize,
//! deserialize, restore and free an FMU state, a refused call, terminate, reset, free).
//! `VBI_VALGRIND_CYCLES` changes the count. Without valgrind the test is skipped, except
//! under CI (`CI` set), where it fails: CI must install valgrind.

mod common;

use common::{output_vrs, vr, Fmi2FmuState, Fmi2Status, Raw};
use std::ffi::c_char;
use std::process::Command;

fn cycles() -> usize {
    std::env::var("VBI_VALGRIND_CYCLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000)
}

fn one_cycle(i: usize) {
    let mut raw = Raw::new(&format!("cycle-{i}"));
    assert_eq!(
        raw.set_real(&[vr("vehicle.speed")], &[40.0 + (i % 10) as f64]),
        Fmi2Status::Ok
    );
    raw.init(Some(1.0));
    for k in 0..3 {
        assert_eq!(raw.do_step(k as f64 * 0.01, 0.01), Fmi2Status::Ok);
    }
    let outs = raw.outputs();
    assert!(outs.iter().all(|x| x.is_finite()));
    unsafe {
        let api = raw.api;
        let mut st: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!((api.fmi2GetFMUstate)(raw.c, &mut st), Fmi2Status::Ok);
        let mut size = 0;
        assert_eq!(
            (api.fmi2SerializedFMUstateSize)(raw.c, st, &mut size),
            Fmi2Status::Ok
        );
        let mut buf = vec![0u8; size];
        assert_eq!(
            (api.fmi2SerializeFMUstate)(raw.c, st, buf.as_mut_ptr() as *mut c_char, size),
            Fmi2Status::Ok
        );
        let mut st2: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(
            (api.fmi2DeSerializeFMUstate)(raw.c, buf.as_ptr() as *const c_char, size, &mut st2),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2SetFMUstate)(raw.c, st2), Fmi2Status::Ok);
        assert_eq!((api.fmi2FreeFMUstate)(raw.c, &mut st), Fmi2Status::Ok);
        assert_eq!((api.fmi2FreeFMUstate)(raw.c, &mut st2), Fmi2Status::Ok);
        // A refused call (logs and allocates a message).
        assert_eq!(raw.do_step(5.0, 0.01), Fmi2Status::Error);
        assert_eq!((api.fmi2Terminate)(raw.c), Fmi2Status::Ok);
        assert_eq!((api.fmi2Reset)(raw.c), Fmi2Status::Ok);
    }
    let _ = output_vrs();
    // Drop frees the instance.
}

#[test]
#[ignore = "run by valgrind_memcheck_of_instantiate_simulate_free_cycles"]
fn cycles_child() {
    for i in 0..cycles() {
        one_cycle(i);
    }
    println!("cycles_child: {} cycles done", cycles());
}

/// Loads and unloads the library (as FMPy does for every run) with one instance per load,
/// `VBI_VALGRIND_CYCLES / 100` times (a debug .so is slow to load under valgrind).
/// Regression: the variable table cached in a static leaked 4 KiB per load.
#[test]
#[ignore = "run by valgrind_memcheck_of_load_unload_cycles"]
fn load_unload_child() {
    use common::{recording_logger, Fmi2CallbackFunctions, Fmi2Component, Log};
    type Instantiate = unsafe extern "C" fn(
        *const c_char,
        i32,
        *const c_char,
        *const c_char,
        *const Fmi2CallbackFunctions,
        i32,
        i32,
    ) -> Fmi2Component;
    type Free = unsafe extern "C" fn(Fmi2Component);
    let so = common::packed().so.clone();
    let log = Box::new(Log::default());
    let cb = Fmi2CallbackFunctions {
        logger: Some(recording_logger()),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: &*log as *const Log as *mut std::ffi::c_void,
    };
    let guid = common::guid();
    let n = (cycles() / 100).max(1);
    for _ in 0..n {
        unsafe {
            let lib = libloading::Library::new(&so).unwrap();
            let inst: libloading::Symbol<Instantiate> = lib.get(b"fmi2Instantiate\0").unwrap();
            let free: libloading::Symbol<Free> = lib.get(b"fmi2FreeInstance\0").unwrap();
            let c = inst(
                c"load".as_ptr(),
                1,
                guid.as_ptr(),
                std::ptr::null(),
                &cb,
                0,
                0,
            );
            assert!(!c.is_null());
            free(c);
        }
    }
    println!("load_unload_child: {n} cycles done");
}

fn memcheck(child: &str) {
    if Command::new("valgrind").arg("--version").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "valgrind is not installed (apt-get install valgrind)"
        );
        eprintln!("valgrind not installed: skipped");
        return;
    }
    common::packed(); // build the .so outside valgrind
    let exe = std::env::current_exe().unwrap();
    let t0 = std::time::Instant::now();
    let out = Command::new("valgrind")
        .args([
            "--tool=memcheck",
            "--leak-check=full",
            "--show-leak-kinds=definite",
            "--errors-for-leak-kinds=definite",
            "--error-exitcode=99",
            "--num-callers=30",
        ])
        .arg(&exe)
        .args([
            "--ignored",
            "--exact",
            child,
            "--test-threads=1",
            "--nocapture",
        ])
        .output()
        .expect("run valgrind");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary: Vec<&str> = stderr
        .lines()
        .filter(|l| {
            l.contains("ERROR SUMMARY")
                || l.contains("definitely lost")
                || l.contains("in use at exit")
                || l.contains("All heap blocks")
        })
        .collect();
    println!(
        "valgrind {child}, {} cycles in {:.0} s:\n{}",
        cycles(),
        t0.elapsed().as_secs_f64(),
        summary.join("\n")
    );
    assert!(
        stdout.contains("cycles done"),
        "the child did not finish:\n{stdout}\n{stderr}"
    );
    assert!(
        out.status.success(),
        "valgrind reported errors (exit {:?}):\n{stderr}",
        out.status.code()
    );
    assert!(stderr.contains("ERROR SUMMARY: 0 errors"), "{stderr}");
    let lost_ok = stderr.contains("definitely lost: 0 bytes")
        || stderr.contains("All heap blocks were freed");
    assert!(lost_ok, "{stderr}");
}

#[test]
fn valgrind_memcheck_of_load_unload_cycles() {
    memcheck("load_unload_child");
}

#[test]
fn valgrind_memcheck_of_instantiate_simulate_free_cycles() {
    memcheck("cycles_child");
}
