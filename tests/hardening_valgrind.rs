//! Memory: instantiate / simulate / free cycles under valgrind memcheck, with zero errors and
//! zero bytes definitely lost; and load / unload cycles of the library.
//!
//! The test re-runs this test binary under `valgrind --leak-check=full` with only the
//! ignored `cycles_child` test, which loads the FMU's shared library and does the cycles.
//! Cycle `i` instantiates model `ModelKind::ALL[i % 4]` (`VehicleBridge`, `Bridge`,
//! `Vehicle2DOF`, `TrainBridge`, chosen by the GUID); each: instantiate, set parameters (the
//! halves: and inputs with order-1 input derivatives, except every other Bridge cycle, which
//! has 64 loads and infers their speeds; TrainBridge: its train by `fmi2SetString`, a built-in
//! name, a file of its resources or a path, read back with `fmi2GetString`), initialize, 3
//! steps (the halves: inputs set at every step), read outputs (the halves: and order-1 output
//! derivatives; TrainBridge: and its axle and vehicle counts), save, serialize, deserialize,
//! restore and free an FMU state, refused calls, terminate, reset, free.
//!
//! Sizes, from the environment (the Makefile sets both; see its header):
//! - `VBI_VALGRIND_CYCLES`: cycles in total, default 120 (30 per model); `make test` 120,
//!   `make soak` 500 (125 per model).
//! - `VBI_VALGRIND_LOADS`: loads of the library in `load_unload_child`, each instantiating
//!   every model, default 2; `make test` 2, `make soak` 10.
//!
//! The same cycles also run FMI 3.0 instances (`cycles3_child`, its own valgrind process):
//! Co-Simulation of every model (parameters, the halves' inputs as whole arrays, outputs
//! and output derivatives as arrays, FMU states, refused calls), and every other cycle of
//! the closed models a Model Exchange instance (event updates, Euler steps, a directional
//! derivative of an array, refused calls).
//!
//! `CI` does not change the sizes. Without valgrind the test is skipped, except under CI
//! (`CI` set), where it fails: CI must install valgrind.

#![allow(non_snake_case)]

mod common;

use common::{output_vrs, vr, Fmi2FmuState, Fmi2Status, ModelKind, Raw};
use std::ffi::c_char;
use std::process::Command;
use vbi::models::bridge::Var as BridgeVar;
use vbi::models::vehicle2dof::Var as VehicleVar;
use vbi::physics::ParamId;

/// `VBI_VALGRIND_CYCLES`, default 120 (30 per model).
fn cycles() -> usize {
    std::env::var("VBI_VALGRIND_CYCLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(120)
}

/// FMI 3.0 cycles (`VBI_VALGRIND_CYCLES3`, default a quarter of [`cycles`]): the same instance
/// code through the FMI 3.0 layer, each about three FMI 2.0 cycles' time under valgrind.
fn cycles3() -> usize {
    std::env::var("VBI_VALGRIND_CYCLES3")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(cycles().div_ceil(4))
}

/// TrainBridge's part of cycle `i`: its train by name (read back), speed and modes.
fn set_train(raw: &Raw, i: usize) {
    let name_vr = [vbi::models::train_bridge::Var::TrainName.vr()];
    let path = std::ffi::CString::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/presets/trains/ice3-velaro-e.toml"
    ))
    .unwrap();
    let name = match i % 3 {
        0 => c"HSLM-A1".as_ptr(),
        1 => c"ice3-velaro-e.toml".as_ptr(),
        _ => path.as_ptr(),
    };
    unsafe {
        let s = (raw.api.fmi2SetString)(raw.c, name_vr.as_ptr(), 1, [name].as_ptr());
        assert_eq!(s, Fmi2Status::Ok);
        // A null string is refused (logs and allocates a message).
        let s = (raw.api.fmi2SetString)(raw.c, name_vr.as_ptr(), 1, [std::ptr::null()].as_ptr());
        assert_eq!(s, Fmi2Status::Error);
    }
    let speed = [vbi::models::train_bridge::Var::TrainSpeed.vr()];
    assert_eq!(
        raw.set_real(&speed, &[60.0 + (i % 10) as f64]),
        Fmi2Status::Ok
    );
}

/// TrainBridge after initialization: the name read back, the counts.
fn check_train(raw: &Raw) {
    use vbi::models::train_bridge::Var;
    unsafe {
        let mut p = [std::ptr::null::<c_char>()];
        let s = (raw.api.fmi2GetString)(raw.c, [Var::TrainName.vr()].as_ptr(), 1, p.as_mut_ptr());
        assert_eq!(s, Fmi2Status::Ok);
        assert!(!std::ffi::CStr::from_ptr(p[0]).to_bytes().is_empty());
        let mut n = [0, 0];
        let vrs = [Var::TrainAxles.vr(), Var::TrainVehicles.vr()];
        let s = (raw.api.fmi2GetInteger)(raw.c, vrs.as_ptr(), 2, n.as_mut_ptr());
        assert_eq!(s, Fmi2Status::Ok);
        assert!(n[0] >= 1 && n[1] >= 1);
    }
}

/// `VBI_VALGRIND_LOADS`, default 2 (a second load catches what survives an unload).
fn loads() -> usize {
    std::env::var("VBI_VALGRIND_LOADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2)
}

/// The halves' inputs at time `t` of cycle `i`: `(vrs, values, derivatives)`; the derivatives
/// are those of the values (order 1). (Value references by formula: the table is not built
/// in every cycle, which would be most of the time under valgrind.)
fn inputs(kind: ModelKind, i: usize, t: f64) -> (Vec<u32>, Vec<f64>, Vec<f64>) {
    match kind {
        ModelKind::Bridge => {
            let v = 40.0 + (i % 10) as f64;
            (
                vec![
                    BridgeVar::LoadPosition(0).vr(),
                    BridgeVar::LoadForce(0).vr(),
                    BridgeVar::LoadPosition(1).vr(),
                    BridgeVar::LoadForce(1).vr(),
                ],
                vec![20.0 + v * t, 1.5e5, 8.0 + v * t, 1.2e5],
                vec![v, 0.0, v, 0.0],
            )
        }
        _ => {
            let w = 2.0 * std::f64::consts::PI * (2 + i % 10) as f64;
            let (s, c) = ((w * t).sin(), (w * t).cos());
            (
                vec![
                    VehicleVar::RailDeflection(0).vr(),
                    VehicleVar::RailVelocity(0).vr(),
                    VehicleVar::RailDeflection(1).vr(),
                    VehicleVar::RailVelocity(1).vr(),
                ],
                vec![1e-3 * s, 1e-3 * w * c, 5e-4 * s, 5e-4 * w * c],
                vec![
                    1e-3 * w * c,
                    -1e-3 * w * w * s,
                    5e-4 * w * c,
                    -5e-4 * w * w * s,
                ],
            )
        }
    }
}

/// Every other Bridge cycle has 64 loads and passes no input derivatives (the loads' speed is
/// then inferred from their positions).
fn inferring_bridge(kind: ModelKind, i: usize) -> bool {
    kind == ModelKind::Bridge && (i / 3) % 2 == 1
}

fn set_inputs(raw: &Raw, kind: ModelKind, i: usize, t: f64) {
    let (vrs, values, rates) = inputs(kind, i, t);
    assert_eq!(raw.set_real(&vrs, &values), Fmi2Status::Ok);
    if inferring_bridge(kind, i) {
        return;
    }
    assert_eq!(
        raw.set_input_derivatives(&vrs, &vec![1; vrs.len()], &rates),
        Fmi2Status::Ok
    );
}

fn one_cycle(i: usize) {
    let kind = ModelKind::ALL[i % ModelKind::ALL.len()];
    let part = kind.has_inputs();
    let mut raw = Raw::new_model(&format!("cycle-{i}"), kind);
    if kind == ModelKind::TrainBridge {
        set_train(&raw, i / ModelKind::ALL.len());
    } else if part {
        if kind == ModelKind::Bridge {
            let s = unsafe {
                (raw.api.fmi2SetInteger)(
                    raw.c,
                    [BridgeVar::LoadsCount.vr()].as_ptr(),
                    1,
                    [if inferring_bridge(kind, i) { 64 } else { 2 }].as_ptr(),
                )
            };
            assert_eq!(s, Fmi2Status::Ok);
        } else {
            assert_eq!(
                raw.set_real(
                    &[vbi::models::common::param_vr(ParamId::VehicleSpeed)],
                    &[40.0 + (i % 10) as f64]
                ),
                Fmi2Status::Ok
            );
        }
        set_inputs(&raw, kind, i, 0.0);
    } else {
        assert_eq!(
            raw.set_real(&[vr("vehicle.speed")], &[40.0 + (i % 10) as f64]),
            Fmi2Status::Ok
        );
    }
    raw.init(Some(1.0));
    if kind == ModelKind::TrainBridge {
        check_train(&raw);
    }
    for k in 0..3 {
        if part && k > 0 {
            set_inputs(&raw, kind, i, k as f64 * 0.01);
        }
        assert_eq!(raw.do_step(k as f64 * 0.01, 0.01), Fmi2Status::Ok);
    }
    let outs: Vec<u32> = if kind != ModelKind::VehicleBridge {
        kind.table()
            .into_iter()
            .filter(|v| v.causality == vbi::fmi2::model::Causality::Output)
            .map(|v| v.vr)
            .collect()
    } else {
        output_vrs()
    };
    let values = raw.get_real(&outs).expect("fmi2GetReal outputs");
    assert!(values.iter().all(|x| x.is_finite()));
    if part {
        // Order-1 output derivatives (Bridge's a_mid has none: a refused call).
        let a_mid = (kind == ModelKind::Bridge).then(|| BridgeVar::AMid.vr());
        let d: Vec<u32> = outs.iter().copied().filter(|&v| Some(v) != a_mid).collect();
        let der = raw.output_derivatives(&d, &vec![1; d.len()]).unwrap();
        assert!(der.iter().all(|x| x.is_finite()));
        if let Some(a) = a_mid {
            assert_eq!(raw.output_derivatives(&[a], &[1]), Err(Fmi2Status::Error));
        }
        // Order 2 is refused (logs and allocates a message).
        let (vrs, _, rates) = inputs(kind, i, 0.03);
        assert_eq!(
            raw.set_input_derivatives(&vrs[..1], &[2], &rates[..1]),
            Fmi2Status::Error
        );
    }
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
        // The restored state steps on like the saved one.
        if part {
            set_inputs(&raw, kind, i, 0.03);
        }
        assert_eq!(raw.do_step(0.03, 0.01), Fmi2Status::Ok);
        // A refused call (logs and allocates a message).
        assert_eq!(raw.do_step(5.0, 0.01), Fmi2Status::Error);
        assert_eq!((api.fmi2Terminate)(raw.c), Fmi2Status::Ok);
        assert_eq!((api.fmi2Reset)(raw.c), Fmi2Status::Ok);
    }
    // Drop frees the instance.
    if !part && (i / ModelKind::ALL.len()).is_multiple_of(2) {
        me_cycle(i, kind);
    }
}

/// Model Exchange of the closed models (every other of their cycles): initialization, the
/// event update, explicit Euler steps through the ME calls with the events, outputs, a
/// directional derivative, refused calls.
fn me_cycle(i: usize, kind: ModelKind) {
    let raw = common::Raw::try_new(&format!("me-{i}"), 0, &common::guid_of(kind), true)
        .expect("fmi2Instantiate for Model Exchange");
    if kind == ModelKind::TrainBridge {
        set_train(&raw, i / ModelKind::ALL.len());
    }
    let table = kind.table();
    let states: Vec<u32> = table
        .iter()
        .filter(|v| v.causality == vbi::fmi2::model::Causality::Local && v.derivative.is_none())
        .map(|v| v.vr)
        .collect();
    let ders: Vec<u32> = table
        .iter()
        .filter(|v| v.derivative.is_some())
        .map(|v| v.vr)
        .collect();
    let outs: Vec<u32> = table
        .iter()
        .filter(|v| v.causality == vbi::fmi2::model::Causality::Output)
        .map(|v| v.vr)
        .collect();
    let nx = states.len();
    unsafe {
        let api = raw.api;
        assert_eq!(
            (api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2EnterInitializationMode)(raw.c), Fmi2Status::Ok);
        assert_eq!((api.fmi2ExitInitializationMode)(raw.c), Fmi2Status::Ok);
        let mut info: vbi::fmi2::types::Fmi2EventInfo = std::mem::zeroed();
        assert_eq!(
            (api.fmi2NewDiscreteStates)(raw.c, &mut info),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2EnterContinuousTimeMode)(raw.c), Fmi2Status::Ok);
        let (mut x, mut dx, mut nominal) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
        assert_eq!(
            (api.fmi2GetNominalsOfContinuousStates)(raw.c, nominal.as_mut_ptr(), nx),
            Fmi2Status::Ok
        );
        let mut t = 0.0;
        for _ in 0..10 {
            assert_eq!(
                (api.fmi2GetContinuousStates)(raw.c, x.as_mut_ptr(), nx),
                Fmi2Status::Ok
            );
            assert_eq!(
                (api.fmi2GetDerivatives)(raw.c, dx.as_mut_ptr(), nx),
                Fmi2Status::Ok
            );
            let mut next = t + 0.02;
            let event = info.next_event_time_defined != 0 && info.next_event_time <= next;
            if event {
                next = info.next_event_time;
            }
            for (a, d) in x.iter_mut().zip(&dx) {
                *a += (next - t) * d;
            }
            t = next;
            assert_eq!((api.fmi2SetTime)(raw.c, t), Fmi2Status::Ok);
            assert_eq!(
                (api.fmi2SetContinuousStates)(raw.c, x.as_ptr(), nx),
                Fmi2Status::Ok
            );
            let (mut enter, mut stop) = (1, 1);
            assert_eq!(
                (api.fmi2CompletedIntegratorStep)(raw.c, 1, &mut enter, &mut stop),
                Fmi2Status::Ok
            );
            if event {
                assert_eq!((api.fmi2EnterEventMode)(raw.c), Fmi2Status::Ok);
                assert_eq!(
                    (api.fmi2NewDiscreteStates)(raw.c, &mut info),
                    Fmi2Status::Ok
                );
                assert_eq!((api.fmi2EnterContinuousTimeMode)(raw.c), Fmi2Status::Ok);
            }
        }
        let values = raw.get_real(&outs).expect("fmi2GetReal outputs");
        assert!(values.iter().all(|v| v.is_finite()));
        let unknowns: Vec<u32> = ders[..4].iter().chain(&outs[..3]).copied().collect();
        let mut out = vec![0.0; unknowns.len()];
        assert_eq!(
            (api.fmi2GetDirectionalDerivative)(
                raw.c,
                unknowns.as_ptr(),
                unknowns.len(),
                states[..2].as_ptr(),
                2,
                [1.0, -1.0].as_ptr(),
                out.as_mut_ptr()
            ),
            Fmi2Status::Ok
        );
        // Refused calls (log and allocate messages).
        assert_eq!((api.fmi2DoStep)(raw.c, t, 0.01, 0), Fmi2Status::Error);
        let mut st: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!((api.fmi2GetFMUstate)(raw.c, &mut st), Fmi2Status::Error);
        assert_eq!((api.fmi2Terminate)(raw.c), Fmi2Status::Ok);
        assert_eq!((api.fmi2Reset)(raw.c), Fmi2Status::Ok);
    }
}

// ----- FMI 3.0 -----

type I3 = *mut std::ffi::c_void;
type S3 = vbi::fmi3::types::Fmi3Status;
type LogFn3 = unsafe extern "C" fn(I3, i32, *const c_char, *const c_char);

macro_rules! api3 {
    ($( $name:ident : $ty:ty; )*) => {
        struct Api3 { _lib: libloading::Library, $( $name: $ty, )* }
        fn api3() -> &'static Api3 {
            static API: std::sync::OnceLock<Api3> = std::sync::OnceLock::new();
            // SAFETY: loading our own cdylib; its initializers are Rust's.
            API.get_or_init(|| unsafe {
                let lib = libloading::Library::new(&common::packed().so).expect("dlopen");
                $( let $name: $ty = *lib
                    .get::<$ty>(concat!(stringify!($name), "\0").as_bytes())
                    .expect(stringify!($name)); )*
                Api3 { _lib: lib, $( $name, )* }
            })
        }
    };
}

api3! {
    fmi3InstantiateCoSimulation: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, u8, u8, *const u32, usize, I3, Option<LogFn3>, Option<unsafe extern "C" fn()>) -> I3;
    fmi3InstantiateModelExchange: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, I3, Option<LogFn3>) -> I3;
    fmi3FreeInstance: unsafe extern "C" fn(I3);
    fmi3EnterInitializationMode: unsafe extern "C" fn(I3, u8, f64, f64, u8, f64) -> S3;
    fmi3ExitInitializationMode: unsafe extern "C" fn(I3) -> S3;
    fmi3Terminate: unsafe extern "C" fn(I3) -> S3;
    fmi3Reset: unsafe extern "C" fn(I3) -> S3;
    fmi3GetFloat64: unsafe extern "C" fn(I3, *const u32, usize, *mut f64, usize) -> S3;
    fmi3SetFloat64: unsafe extern "C" fn(I3, *const u32, usize, *const f64, usize) -> S3;
    fmi3GetInt32: unsafe extern "C" fn(I3, *const u32, usize, *mut i32, usize) -> S3;
    fmi3SetInt32: unsafe extern "C" fn(I3, *const u32, usize, *const i32, usize) -> S3;
    fmi3GetString: unsafe extern "C" fn(I3, *const u32, usize, *mut *const c_char, usize) -> S3;
    fmi3SetString: unsafe extern "C" fn(I3, *const u32, usize, *const *const c_char, usize) -> S3;
    fmi3DoStep: unsafe extern "C" fn(I3, f64, f64, u8, *mut u8, *mut u8, *mut u8, *mut f64) -> S3;
    fmi3GetOutputDerivatives: unsafe extern "C" fn(I3, *const u32, usize, *const i32, *mut f64, usize) -> S3;
    fmi3GetFMUState: unsafe extern "C" fn(I3, *mut I3) -> S3;
    fmi3SetFMUState: unsafe extern "C" fn(I3, I3) -> S3;
    fmi3FreeFMUState: unsafe extern "C" fn(I3, *mut I3) -> S3;
    fmi3SerializedFMUStateSize: unsafe extern "C" fn(I3, I3, *mut usize) -> S3;
    fmi3SerializeFMUState: unsafe extern "C" fn(I3, I3, *mut u8, usize) -> S3;
    fmi3DeserializeFMUState: unsafe extern "C" fn(I3, *const u8, usize, *mut I3) -> S3;
    fmi3UpdateDiscreteStates: unsafe extern "C" fn(I3, *mut u8, *mut u8, *mut u8, *mut u8, *mut u8, *mut f64) -> S3;
    fmi3EnterEventMode: unsafe extern "C" fn(I3) -> S3;
    fmi3EnterContinuousTimeMode: unsafe extern "C" fn(I3) -> S3;
    fmi3SetTime: unsafe extern "C" fn(I3, f64) -> S3;
    fmi3SetContinuousStates: unsafe extern "C" fn(I3, *const f64, usize) -> S3;
    fmi3GetContinuousStates: unsafe extern "C" fn(I3, *mut f64, usize) -> S3;
    fmi3GetContinuousStateDerivatives: unsafe extern "C" fn(I3, *mut f64, usize) -> S3;
    fmi3GetNominalsOfContinuousStates: unsafe extern "C" fn(I3, *mut f64, usize) -> S3;
    fmi3CompletedIntegratorStep: unsafe extern "C" fn(I3, u8, *mut u8, *mut u8) -> S3;
    fmi3GetDirectionalDerivative: unsafe extern "C" fn(I3, *const u32, usize, *const u32, usize, *const f64, usize, *mut f64, usize) -> S3;
}

/// Counts the messages (the logger is called, and allocates, like an importer's).
unsafe extern "C" fn count3(env: I3, _: i32, _: *const c_char, msg: *const c_char) {
    let n = unsafe { &*(env as *const std::sync::atomic::AtomicUsize) };
    if !msg.is_null() {
        n.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

/// A model's FMI 3.0 token and variables (computed once: the child runs under valgrind).
fn model3(kind: ModelKind) -> &'static (std::ffi::CString, Vec<vbi::fmi3::variables::Variable3>) {
    static M: std::sync::OnceLock<Vec<(std::ffi::CString, Vec<vbi::fmi3::variables::Variable3>)>> =
        std::sync::OnceLock::new();
    let all = M.get_or_init(|| {
        ModelKind::ALL
            .into_iter()
            .map(|k| {
                let (m, table) = (k.model_type(), k.table());
                let token = vbi::fmi3::variables::instantiation_token(
                    m.identifier,
                    m.model_exchange,
                    &table,
                )
                .unwrap();
                let vars = vbi::fmi3::variables::fmi3_variables(&table).unwrap();
                (std::ffi::CString::new(token).unwrap(), vars)
            })
            .collect()
    });
    &all[ModelKind::ALL.iter().position(|&k| k == kind).unwrap()]
}

fn var3(kind: ModelKind, name: &str) -> &'static vbi::fmi3::variables::Variable3 {
    model3(kind).1.iter().find(|v| v.name == name).unwrap()
}

/// `(value references, number of values)` of the FMI 3.0 variables of `kind` with causality `c`.
fn of_causality3(kind: ModelKind, c: vbi::fmi2::model::Causality) -> (Vec<u32>, usize) {
    let vars: Vec<_> = model3(kind)
        .1
        .iter()
        .filter(|v| v.causality == vbi::fmi3::variables::Causality3::Of(c))
        .filter(|v| v.kind == vbi::fmi2::model::VarType::Real)
        .collect();
    (
        vars.iter().map(|v| v.vr).collect(),
        vars.iter().map(|v| v.len()).sum(),
    )
}

/// The halves' inputs at time `t` of cycle `i` as whole arrays (the other elements at their
/// start values): two loads on the Bridge, oscillating rails under Vehicle2DOF.
fn inputs3(kind: ModelKind, i: usize, t: f64) -> (Vec<u32>, Vec<f64>) {
    let (vrs, values, _) = inputs(kind, i, t);
    let (mut avrs, mut all) = (Vec::new(), Vec::new());
    for v in model3(kind).1.iter() {
        if v.causality != vbi::fmi3::variables::Causality3::Of(vbi::fmi2::model::Causality::Input) {
            continue;
        }
        let start = v.start.iter().map(|x| match x {
            vbi::fmi2::model::Value::Real(x) => *x,
            _ => 0.0,
        });
        let mut x: Vec<f64> = start.collect();
        x.resize(v.len(), 0.0);
        for (k, e) in v.elements.iter().enumerate() {
            if let Some(j) = vrs.iter().position(|vr| vr == e) {
                x[k] = values[j];
            }
        }
        avrs.push(v.vr);
        all.extend(x);
    }
    (avrs, all)
}

fn ok3(s: S3) {
    assert_eq!(s, S3::Ok);
}

/// FMI 3.0 Co-Simulation of cycle `i`, then (every other cycle of the closed models) Model
/// Exchange.
fn cycle3(i: usize) {
    let kind = ModelKind::ALL[i % ModelKind::ALL.len()];
    let a = api3();
    let (token, _) = model3(kind);
    let messages = Box::new(std::sync::atomic::AtomicUsize::new(0));
    let env = &*messages as *const _ as I3;
    let path = std::ffi::CString::new(format!(
        "{}/",
        common::packed()
            .so
            .parent()
            .unwrap()
            .parent()
            .unwrap()
            .parent()
            .unwrap()
            .join("resources")
            .display()
    ))
    .unwrap();
    let name = std::ffi::CString::new(format!("cycle3-{i}")).unwrap();
    unsafe {
        // loggingOn: with it off an FMI 3.0 FMU must not log at all.
        let c = (a.fmi3InstantiateCoSimulation)(
            name.as_ptr(),
            token.as_ptr(),
            path.as_ptr(),
            0,
            1,
            0,
            0,
            std::ptr::null(),
            0,
            env,
            Some(count3),
            None,
        );
        assert!(!c.is_null(), "fmi3InstantiateCoSimulation {kind:?}");
        let speed = 40.0 + (i % 10) as f64;
        match kind {
            ModelKind::TrainBridge => {
                let vr = var3(kind, "train.name").vr;
                let names = [c"HSLM-A1", c"ice3-velaro-e.toml", c"ICE3-Velaro-E"];
                ok3((a.fmi3SetString)(
                    c,
                    &vr,
                    1,
                    &names[(i / 4) % 3].as_ptr(),
                    1,
                ));
                // A null string is refused (logs and allocates a message).
                assert_eq!(
                    (a.fmi3SetString)(c, &vr, 1, &std::ptr::null(), 1),
                    S3::Error
                );
                ok3((a.fmi3SetFloat64)(
                    c,
                    &var3(kind, "train.speed").vr,
                    1,
                    &speed,
                    1,
                ));
            }
            ModelKind::Bridge => {
                let n = if inferring_bridge(kind, i) { 64 } else { 2 };
                ok3((a.fmi3SetInt32)(c, &var3(kind, "loads.count").vr, 1, &n, 1));
            }
            _ => ok3((a.fmi3SetFloat64)(
                c,
                &var3(kind, "vehicle.speed").vr,
                1,
                &speed,
                1,
            )),
        }
        ok3((a.fmi3EnterInitializationMode)(c, 0, 0.0, 0.0, 1, 1.0));
        let set_inputs = |t: f64| {
            let (vrs, values) = inputs3(kind, i, t);
            if !vrs.is_empty() {
                ok3((a.fmi3SetFloat64)(
                    c,
                    vrs.as_ptr(),
                    vrs.len(),
                    values.as_ptr(),
                    values.len(),
                ));
            }
        };
        set_inputs(0.0);
        ok3((a.fmi3ExitInitializationMode)(c));
        let step = |t: f64| {
            let (mut e, mut term, mut early, mut last) = (1, 1, 1, 0.0);
            let s = (a.fmi3DoStep)(c, t, 0.01, 0, &mut e, &mut term, &mut early, &mut last);
            (s, last)
        };
        for k in 0..3 {
            if k > 0 {
                set_inputs(k as f64 * 0.01);
            }
            assert_eq!(step(k as f64 * 0.01), (S3::Ok, (k + 1) as f64 * 0.01));
        }
        let (outs, n) = of_causality3(kind, vbi::fmi2::model::Causality::Output);
        let mut values = vec![0.0; n];
        ok3((a.fmi3GetFloat64)(
            c,
            outs.as_ptr(),
            outs.len(),
            values.as_mut_ptr(),
            n,
        ));
        assert!(values.iter().all(|x| x.is_finite()));
        // nValues one short is refused (logs and allocates a message).
        assert_eq!(
            (a.fmi3GetFloat64)(c, outs.as_ptr(), outs.len(), values.as_mut_ptr(), n - 1),
            S3::Error
        );
        if kind.has_inputs() {
            let a_mid = model3(kind)
                .1
                .iter()
                .find(|v| v.name == "a_mid")
                .map(|v| v.vr);
            let d: Vec<u32> = outs.iter().copied().filter(|&v| Some(v) != a_mid).collect();
            let nd: usize = d
                .iter()
                .map(|vr| model3(kind).1.iter().find(|v| v.vr == *vr).unwrap().len())
                .sum();
            let mut der = vec![0.0; nd];
            ok3((a.fmi3GetOutputDerivatives)(
                c,
                d.as_ptr(),
                d.len(),
                vec![1; d.len()].as_ptr(),
                der.as_mut_ptr(),
                nd,
            ));
            assert!(der.iter().all(|x| x.is_finite()));
        }
        if kind == ModelKind::TrainBridge {
            let mut p = std::ptr::null();
            ok3((a.fmi3GetString)(
                c,
                &var3(kind, "train.name").vr,
                1,
                &mut p,
                1,
            ));
            assert!(!std::ffi::CStr::from_ptr(p).to_bytes().is_empty());
            let mut axles = 0;
            ok3((a.fmi3GetInt32)(
                c,
                &var3(kind, "train.axles").vr,
                1,
                &mut axles,
                1,
            ));
            assert!(axles >= 1);
        }
        let mut st: I3 = std::ptr::null_mut();
        ok3((a.fmi3GetFMUState)(c, &mut st));
        let mut size = 0;
        ok3((a.fmi3SerializedFMUStateSize)(c, st, &mut size));
        let mut buf = vec![0u8; size];
        ok3((a.fmi3SerializeFMUState)(c, st, buf.as_mut_ptr(), size));
        let mut st2: I3 = std::ptr::null_mut();
        ok3((a.fmi3DeserializeFMUState)(c, buf.as_ptr(), size, &mut st2));
        ok3((a.fmi3SetFMUState)(c, st2));
        ok3((a.fmi3FreeFMUState)(c, &mut st));
        ok3((a.fmi3FreeFMUState)(c, &mut st2));
        // A corrupted state is refused.
        buf[size / 2] ^= 0x10;
        assert_eq!(
            (a.fmi3DeserializeFMUState)(c, buf.as_ptr(), size, &mut st2),
            S3::Error
        );
        set_inputs(0.03);
        assert_eq!(step(0.03).0, S3::Ok);
        assert_eq!(step(5.0).0, S3::Error);
        ok3((a.fmi3Terminate)(c));
        ok3((a.fmi3Reset)(c));
        (a.fmi3FreeInstance)(c);
    }
    if !kind.has_inputs() && (i / ModelKind::ALL.len()).is_multiple_of(2) {
        me_cycle3(i, kind, &path, env);
    }
    assert!(messages.load(std::sync::atomic::Ordering::Relaxed) >= 3);
}

/// FMI 3.0 Model Exchange of a closed model: event updates, explicit Euler steps, outputs,
/// a directional derivative of an array output, refused calls.
fn me_cycle3(i: usize, kind: ModelKind, path: &std::ffi::CStr, env: I3) {
    let a = api3();
    let (token, vars) = model3(kind);
    let nx = kind.model_type().continuous_states;
    let name = std::ffi::CString::new(format!("me3-{i}")).unwrap();
    unsafe {
        let c = (a.fmi3InstantiateModelExchange)(
            name.as_ptr(),
            token.as_ptr(),
            path.as_ptr(),
            0,
            1,
            env,
            Some(count3),
        );
        assert!(!c.is_null(), "fmi3InstantiateModelExchange {kind:?}");
        ok3((a.fmi3EnterInitializationMode)(c, 0, 0.0, 0.0, 0, 0.0));
        ok3((a.fmi3ExitInitializationMode)(c));
        let (mut need, mut term, mut nom, mut val, mut def, mut next_t) = (0, 0, 0, 0, 0, 0.0);
        ok3((a.fmi3UpdateDiscreteStates)(
            c,
            &mut need,
            &mut term,
            &mut nom,
            &mut val,
            &mut def,
            &mut next_t,
        ));
        ok3((a.fmi3EnterContinuousTimeMode)(c));
        let (mut x, mut dx, mut nominal) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
        ok3((a.fmi3GetNominalsOfContinuousStates)(
            c,
            nominal.as_mut_ptr(),
            nx,
        ));
        let mut t = 0.0;
        for _ in 0..5 {
            ok3((a.fmi3GetContinuousStates)(c, x.as_mut_ptr(), nx));
            ok3((a.fmi3GetContinuousStateDerivatives)(
                c,
                dx.as_mut_ptr(),
                nx,
            ));
            let event = def != 0 && next_t <= t + 0.02;
            let next = if event { next_t } else { t + 0.02 };
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += (next - t) * di;
            }
            t = next;
            ok3((a.fmi3SetTime)(c, t));
            ok3((a.fmi3SetContinuousStates)(c, x.as_ptr(), nx));
            let (mut enter, mut stop) = (1, 1);
            ok3((a.fmi3CompletedIntegratorStep)(c, 1, &mut enter, &mut stop));
            if event {
                ok3((a.fmi3EnterEventMode)(c));
                ok3((a.fmi3UpdateDiscreteStates)(
                    c,
                    &mut need,
                    &mut term,
                    &mut nom,
                    &mut val,
                    &mut def,
                    &mut next_t,
                ));
                ok3((a.fmi3EnterContinuousTimeMode)(c));
            }
        }
        let (outs, n) = of_causality3(kind, vbi::fmi2::model::Causality::Output);
        let mut values = vec![0.0; n];
        ok3((a.fmi3GetFloat64)(
            c,
            outs.as_ptr(),
            outs.len(),
            values.as_mut_ptr(),
            n,
        ));
        assert!(values.iter().all(|v| v.is_finite()));
        let state = vars.iter().find(|v| v.name == "state.q[1]").unwrap().vr;
        let unknown = vars.iter().find(|v| v.vr == outs[0]).unwrap();
        let mut sens = vec![0.0; unknown.len()];
        ok3((a.fmi3GetDirectionalDerivative)(
            c,
            &unknown.vr,
            1,
            &state,
            1,
            &1.0,
            1,
            sens.as_mut_ptr(),
            sens.len(),
        ));
        // Refused calls (log and allocate messages).
        let (mut e, mut te, mut er, mut last) = (0, 0, 0, 0.0);
        assert_eq!(
            (a.fmi3DoStep)(c, t, 0.01, 0, &mut e, &mut te, &mut er, &mut last),
            S3::Error
        );
        let mut st: I3 = std::ptr::null_mut();
        assert_eq!((a.fmi3GetFMUState)(c, &mut st), S3::Error);
        ok3((a.fmi3Terminate)(c));
        ok3((a.fmi3Reset)(c));
        (a.fmi3FreeInstance)(c);
    }
}

#[test]
#[ignore = "run by valgrind_memcheck_of_fmi3_cycles"]
fn cycles3_child() {
    for i in 0..cycles3() {
        cycle3(i);
    }
    println!("cycles3_child: {} FMI 3.0 cycles done", cycles3());
}

#[test]
fn valgrind_memcheck_of_fmi3_cycles() {
    memcheck("cycles3_child");
}

#[test]
#[ignore = "run by valgrind_memcheck_of_instantiate_simulate_free_cycles"]
fn cycles_child() {
    let mut per_kind = [0usize; ModelKind::ALL.len()];
    for i in 0..cycles() {
        one_cycle(i);
        per_kind[i % ModelKind::ALL.len()] += 1;
    }
    let counts: Vec<String> = ModelKind::ALL
        .iter()
        .zip(per_kind)
        .map(|(k, n)| format!("{} {n}", k.identifier()))
        .collect();
    println!(
        "cycles_child: {} cycles done ({})",
        cycles(),
        counts.join(", ")
    );
}

/// Loads and unloads the library (as FMPy does for every run) with one instance of each
/// model per load, `VBI_VALGRIND_LOADS` times (about 1 s of CPU per load of the
/// debug .so under valgrind).
/// Regression: the variable table cached in a static leaked 4 KiB per load.
#[test]
#[ignore = "run by valgrind_memcheck_of_load_unload_cycles"]
fn load_unload_child() {
    use common::{Fmi2CallbackFunctions, Fmi2Component, Log};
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
    let cb = common::recording_callbacks(&log);
    let guids: Vec<_> = ModelKind::ALL.into_iter().map(common::guid_of).collect();
    let n = loads().max(1);
    for _ in 0..n {
        unsafe {
            let lib = libloading::Library::new(&so).unwrap();
            let inst: libloading::Symbol<Instantiate> = lib.get(b"fmi2Instantiate\0").unwrap();
            let free: libloading::Symbol<Free> = lib.get(b"fmi2FreeInstance\0").unwrap();
            for guid in &guids {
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
    // Build and pack the .so outside valgrind; the child takes it from PACKED_DIR_ENV.
    let packed_dir = common::packed().fmu.parent().unwrap().to_path_buf();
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
        .env(common::PACKED_DIR_ENV, &packed_dir)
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
    let done: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("cycles done"))
        .collect();
    println!(
        "valgrind {child} in {:.0} s: {}\n{}",
        t0.elapsed().as_secs_f64(),
        done.join(" "),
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
