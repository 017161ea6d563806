//! The FMI 3.0 functions of the shared library, called raw: every function is exported, FMI
//! 3.0 Co-Simulation and Model Exchange give the FMI 2.0 numbers bit for bit (the same
//! physics behind arrays of the same scalars), and bad calls are refused with a message.

#![allow(non_snake_case)]

mod common;

use common::{packed, Entry, Log, ModelKind, Raw};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;
use vbi::fmi2::model::{Causality, Value, VarType};
use vbi::fmi3::machine::Func3;
use vbi::fmi3::types::Fmi3Status;
use vbi::fmi3::variables::{fmi3_variables, instantiation_token, Causality3, Variable3, TIME_VR};

type I = *mut c_void;
type S = Fmi3Status;
type Vr = u32;
type LogFn = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

macro_rules! api3 {
    ($( $name:ident : $ty:ty; )*) => {
        #[allow(non_snake_case)]
        struct Api3 {
            _lib: libloading::Library,
            $( $name: $ty, )*
        }
        impl Api3 {
            fn load(path: &Path) -> Api3 {
                // SAFETY: loading our own cdylib; its initializers are Rust's.
                unsafe {
                    let lib = libloading::Library::new(path).expect("dlopen");
                    $( let $name: $ty = *lib
                        .get::<$ty>(concat!(stringify!($name), "\0").as_bytes())
                        .expect(stringify!($name)); )*
                    Api3 { _lib: lib, $( $name, )* }
                }
            }
        }
    };
}

api3! {
    fmi3GetVersion: unsafe extern "C" fn() -> *const c_char;
    fmi3InstantiateCoSimulation: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, u8, u8, *const Vr, usize, *mut c_void, Option<LogFn>, *const c_void) -> I;
    fmi3InstantiateModelExchange: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, *mut c_void, Option<LogFn>) -> I;
    fmi3FreeInstance: unsafe extern "C" fn(I);
    fmi3EnterInitializationMode: unsafe extern "C" fn(I, u8, f64, f64, u8, f64) -> S;
    fmi3ExitInitializationMode: unsafe extern "C" fn(I) -> S;
    fmi3GetFloat64: unsafe extern "C" fn(I, *const Vr, usize, *mut f64, usize) -> S;
    fmi3SetFloat64: unsafe extern "C" fn(I, *const Vr, usize, *const f64, usize) -> S;
    fmi3GetInt32: unsafe extern "C" fn(I, *const Vr, usize, *mut i32, usize) -> S;
    fmi3SetString: unsafe extern "C" fn(I, *const Vr, usize, *const *const c_char, usize) -> S;
    fmi3GetString: unsafe extern "C" fn(I, *const Vr, usize, *mut *const c_char, usize) -> S;
    fmi3GetFloat32: unsafe extern "C" fn(I, *const Vr, usize, *mut f32, usize) -> S;
    fmi3DoStep: unsafe extern "C" fn(I, f64, f64, u8, *mut u8, *mut u8, *mut u8, *mut f64) -> S;
    fmi3GetFMUState: unsafe extern "C" fn(I, *mut *mut c_void) -> S;
    fmi3SetFMUState: unsafe extern "C" fn(I, *mut c_void) -> S;
    fmi3FreeFMUState: unsafe extern "C" fn(I, *mut *mut c_void) -> S;
    fmi3SerializedFMUStateSize: unsafe extern "C" fn(I, *mut c_void, *mut usize) -> S;
    fmi3SerializeFMUState: unsafe extern "C" fn(I, *mut c_void, *mut u8, usize) -> S;
    fmi3DeserializeFMUState: unsafe extern "C" fn(I, *const u8, usize, *mut *mut c_void) -> S;
    fmi3UpdateDiscreteStates: unsafe extern "C" fn(I, *mut u8, *mut u8, *mut u8, *mut u8, *mut u8, *mut f64) -> S;
    fmi3EnterContinuousTimeMode: unsafe extern "C" fn(I) -> S;
    fmi3SetTime: unsafe extern "C" fn(I, f64) -> S;
    fmi3SetContinuousStates: unsafe extern "C" fn(I, *const f64, usize) -> S;
    fmi3GetContinuousStates: unsafe extern "C" fn(I, *mut f64, usize) -> S;
    fmi3GetContinuousStateDerivatives: unsafe extern "C" fn(I, *mut f64, usize) -> S;
    fmi3GetNominalsOfContinuousStates: unsafe extern "C" fn(I, *mut f64, usize) -> S;
    fmi3GetNumberOfContinuousStates: unsafe extern "C" fn(I, *mut usize) -> S;
    fmi3GetDirectionalDerivative: unsafe extern "C" fn(I, *const Vr, usize, *const Vr, usize, *const f64, usize, *mut f64, usize) -> S;
    fmi3EnterConfigurationMode: unsafe extern "C" fn(I) -> S;
}

fn api3() -> &'static Api3 {
    static API: std::sync::OnceLock<Api3> = std::sync::OnceLock::new();
    API.get_or_init(|| Api3::load(&packed().so))
}

unsafe extern "C" fn record3(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    let text = |p: *const c_char| {
        if p.is_null() {
            "<null>".to_string()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    if let Ok(mut entries) = log.0.lock() {
        entries.push(Entry {
            instance: String::new(),
            status,
            category: text(category),
            message: text(message),
        });
    }
}

fn resource_path() -> CString {
    let dir = packed()
        .so
        .parent()
        .and_then(Path::parent)
        .and_then(Path::parent)
        .unwrap()
        .join("resources");
    CString::new(format!("{}/", dir.display())).unwrap()
}

fn token(kind: ModelKind) -> CString {
    let m = kind.model_type();
    CString::new(instantiation_token(m.identifier, m.model_exchange, &kind.table()).unwrap())
        .unwrap()
}

fn vars3(kind: ModelKind) -> Vec<Variable3> {
    fmi3_variables(&kind.table()).unwrap()
}

fn var3(kind: ModelKind, name: &str) -> Variable3 {
    vars3(kind).into_iter().find(|v| v.name == name).unwrap()
}

/// One FMI 3.0 instance with its own log.
struct Inst3 {
    api: &'static Api3,
    c: I,
    log: Box<Log>,
}

impl Inst3 {
    fn try_new(kind: ModelKind, me: bool, event_mode_used: bool) -> Result<Inst3, Vec<Entry>> {
        Inst3::with_token(&token(kind), me, event_mode_used)
    }

    fn with_token(token: &CStr, me: bool, event_mode_used: bool) -> Result<Inst3, Vec<Entry>> {
        let api = api3();
        let log = Box::new(Log::default());
        let env = &*log as *const Log as *mut c_void;
        let name = c"fmi3-test";
        let path = resource_path();
        let c = unsafe {
            if me {
                (api.fmi3InstantiateModelExchange)(
                    name.as_ptr(),
                    token.as_ptr(),
                    path.as_ptr(),
                    0,
                    1,
                    env,
                    Some(record3),
                )
            } else {
                (api.fmi3InstantiateCoSimulation)(
                    name.as_ptr(),
                    token.as_ptr(),
                    path.as_ptr(),
                    0,
                    1,
                    u8::from(event_mode_used),
                    0,
                    std::ptr::null(),
                    0,
                    env,
                    Some(record3),
                    std::ptr::null(),
                )
            }
        };
        if c.is_null() {
            Err(log.0.lock().unwrap().clone())
        } else {
            Ok(Inst3 { api, c, log })
        }
    }

    fn new(kind: ModelKind, me: bool) -> Inst3 {
        Inst3::try_new(kind, me, false).expect("fmi3Instantiate* returned null")
    }

    fn init(&self) {
        unsafe {
            assert_eq!(
                (self.api.fmi3EnterInitializationMode)(self.c, 0, 0.0, 0.0, 0, 0.0),
                S::Ok,
                "{}",
                self.last()
            );
            assert_eq!(
                (self.api.fmi3ExitInitializationMode)(self.c),
                S::Ok,
                "{}",
                self.last()
            );
        }
    }

    fn get(&self, vrs: &[u32], n: usize) -> Result<Vec<f64>, S> {
        let mut v = vec![0.0; n];
        let s = unsafe {
            (self.api.fmi3GetFloat64)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr(), n)
        };
        if s == S::Ok {
            Ok(v)
        } else {
            Err(s)
        }
    }

    fn set(&self, vrs: &[u32], values: &[f64]) -> S {
        unsafe {
            (self.api.fmi3SetFloat64)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        }
    }

    fn do_step(&self, t: f64, h: f64) -> (S, f64) {
        let (mut a, mut b, mut c) = (7u8, 7u8, 7u8);
        let mut last = f64::NAN;
        let s =
            unsafe { (self.api.fmi3DoStep)(self.c, t, h, 0, &mut a, &mut b, &mut c, &mut last) };
        if s == S::Ok {
            assert_eq!((a, b, c), (0, 0, 0));
        }
        (s, last)
    }

    fn last(&self) -> String {
        self.log
            .0
            .lock()
            .unwrap()
            .last()
            .map(|e| e.message.clone())
            .unwrap_or_default()
    }
}

impl Drop for Inst3 {
    fn drop(&mut self) {
        unsafe { (self.api.fmi3FreeInstance)(self.c) };
    }
}

/// Every FMI 3.0 Float64 variable that is not a state, `time` or an input: its FMI 3.0 value
/// reference, its value count and its FMI 2.0 elements.
fn readable(kind: ModelKind) -> (Vec<u32>, usize, Vec<u32>) {
    let vars: Vec<Variable3> = vars3(kind)
        .into_iter()
        .filter(|v| {
            v.kind == VarType::Real
                && !matches!(
                    v.causality,
                    Causality3::Independent | Causality3::Of(Causality::Local)
                )
        })
        .collect();
    let vrs = vars.iter().map(|v| v.vr).collect();
    let elements: Vec<u32> = vars.iter().flat_map(|v| v.elements.clone()).collect();
    (vrs, elements.len(), elements)
}

#[test]
fn every_fmi3_function_is_exported_and_the_version_is_3_0() {
    let lib = unsafe { libloading::Library::new(&packed().so) }.unwrap();
    let mut names: Vec<&str> = Func3::ALL.iter().map(|f| f.name()).collect();
    names.extend([
        "fmi3GetVersion",
        "fmi3InstantiateModelExchange",
        "fmi3InstantiateCoSimulation",
        "fmi3InstantiateScheduledExecution",
        "fmi3FreeInstance",
    ]);
    for name in names {
        let sym = format!("{name}\0");
        assert!(
            unsafe { lib.get::<unsafe extern "C" fn()>(sym.as_bytes()) }.is_ok(),
            "{name} is not exported"
        );
    }
    let v = unsafe { CStr::from_ptr((api3().fmi3GetVersion)()) };
    assert_eq!(v.to_str().unwrap(), "3.0");
}

/// FMI 3.0 Co-Simulation gives the FMI 2.0 values bit for bit, every output at every
/// communication point, for the closed models and for Bridge with array inputs.
#[test]
fn co_simulation_equals_fmi2_bit_for_bit() {
    for kind in [
        ModelKind::VehicleBridge,
        ModelKind::TrainBridge,
        ModelKind::Bridge,
    ] {
        let two = {
            let mut r = Raw::new_model("fmi2", kind);
            r.init(None);
            r
        };
        let three = Inst3::new(kind, false);
        three.init();
        if kind == ModelKind::Bridge {
            let pos = var3(kind, "load.position");
            let force = var3(kind, "load.force");
            let mut p = vec![-1.0; 64];
            let mut f = vec![0.0; 64];
            (p[0], p[1], f[0], f[1]) = (10.0, 20.0, 1e5, 2e5);
            assert_eq!(
                three.set(&[pos.vr, force.vr], &[p.clone(), f.clone()].concat()),
                S::Ok
            );
            let mut vrs = pos.elements.clone();
            vrs.extend(&force.elements);
            assert_eq!(two.set_real(&vrs, &[p, f].concat()), Fmi2Status::Ok);
        }
        let (vrs3, n, elements) = readable(kind);
        let h = 2e-3;
        for k in 0..150 {
            let t = k as f64 * h;
            let a = two.get_real(&elements).unwrap();
            let b = three.get(&vrs3, n).unwrap();
            assert_eq!(a.len(), b.len());
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "{kind:?} t = {t}: element {i}: {x} vs {y}"
                );
            }
            assert_eq!(two.do_step(t, h), Fmi2Status::Ok);
            let (s, last) = three.do_step(t, h);
            assert_eq!(s, S::Ok, "{}", three.last());
            assert_eq!(last, t + h);
        }
        // time reads as the communication time, between other variables too.
        let w = vrs3[0];
        let got = three
            .get(&[w, TIME_VR, w], 2 * three_len(kind, w) + 1)
            .unwrap();
        assert_eq!(got[three_len(kind, w)], 150.0 * h);
    }
}

fn three_len(kind: ModelKind, vr: u32) -> usize {
    vars3(kind).iter().find(|v| v.vr == vr).unwrap().len()
}

use common::Fmi2Status;

#[test]
fn an_array_reads_as_its_fmi2_elements() {
    let kind = ModelKind::TrainBridge;
    let three = Inst3::new(kind, false);
    // A train of bogie vehicles (the default HSLM-A1 is of force vehicles, without
    // accelerations), through fmi3SetString.
    let name = var3(kind, "train.name").vr;
    let ice = c"ICE3-Velaro-E";
    let s = unsafe { (three.api.fmi3SetString)(three.c, &name, 1, &ice.as_ptr(), 1) };
    assert_eq!(s, S::Ok, "{}", three.last());
    three.init();
    let mut p = std::ptr::null();
    let s = unsafe { (three.api.fmi3GetString)(three.c, &name, 1, &mut p, 1) };
    assert_eq!(s, S::Ok);
    assert_eq!(unsafe { CStr::from_ptr(p) }, ice);
    for k in 0..100 {
        assert_eq!(three.do_step(k as f64 * 5e-3, 5e-3).0, S::Ok);
    }
    for name in [
        "axle.force",
        "axle.position",
        "vehicle.acceleration",
        "section.w",
    ] {
        let v = var3(kind, name);
        let all = three.get(&[v.vr], v.len()).unwrap();
        assert!(all.iter().any(|&x| x != 0.0), "{name} is all zero");
        assert_eq!(v.elements[0], v.vr);
    }
    assert_eq!(var3(kind, "axle.force").len(), 64);
    assert_eq!(var3(kind, "vehicle.acceleration").len(), 32);
}

#[test]
fn bad_calls_are_refused_with_a_message() {
    let kind = ModelKind::TrainBridge;
    let i = Inst3::new(kind, false);
    // Before initialization: no step.
    assert_eq!(i.do_step(0.0, 1e-3).0, S::Error);
    assert!(
        i.last().contains("fmi3DoStep") && i.last().contains("Instantiated"),
        "{}",
        i.last()
    );
    i.init();
    let force = var3(kind, "axle.force");
    // nValues must count every element of an array.
    assert_eq!(i.get(&[force.vr], 1), Err(S::Error));
    assert!(
        i.last().contains("nValues = 1") && i.last().contains("64"),
        "{}",
        i.last()
    );
    assert_eq!(i.get(&[123_456_789], 1), Err(S::Error));
    assert!(
        i.last().contains("unknown value reference 123456789"),
        "{}",
        i.last()
    );
    // The independent variable cannot be set; outputs cannot be set.
    assert_eq!(i.set(&[TIME_VR], &[1.0]), S::Error);
    assert!(i.last().contains("independent"), "{}", i.last());
    assert_eq!(i.set(&[force.vr], &[0.0; 64]), S::Error);
    assert!(i.last().contains("output"), "{}", i.last());
    // The wrong type names the variable's type.
    let mut x = 0i32;
    let s = unsafe { (i.api.fmi3GetInt32)(i.c, &force.vr, 1, &mut x, 1) };
    assert_eq!(s, S::Error);
    assert!(i.last().contains("Float64, not Int32"), "{}", i.last());
    let mut f = 0f32;
    let s = unsafe { (i.api.fmi3GetFloat32)(i.c, &force.vr, 1, &mut f, 1) };
    assert_eq!(s, S::Error);
    assert!(i.last().contains("not Float32"), "{}", i.last());
    // Null pointers.
    let s = unsafe { (i.api.fmi3GetFloat64)(i.c, &force.vr, 1, std::ptr::null_mut(), 64) };
    assert_eq!(s, S::Error);
    assert!(i.last().contains("null pointer"), "{}", i.last());
    // A Model Exchange function on a Co-Simulation instance.
    let mut n = 0usize;
    let s = unsafe { (i.api.fmi3GetNumberOfContinuousStates)(i.c, &mut n) };
    assert_eq!(s, S::Error);
    assert!(i.last().contains("Model Exchange function"), "{}", i.last());
    let s = unsafe { (i.api.fmi3EnterConfigurationMode)(i.c) };
    assert_eq!(s, S::Error);
    assert!(i.last().contains("structural parameters"), "{}", i.last());
    // The messages use FMI 3.0 names.
    let msgs = i.log.0.lock().unwrap().clone();
    assert!(
        msgs.iter().all(|e| !e.message.contains("fmi2")),
        "{msgs:#?}"
    );
    // Instantiation: a wrong token, event mode in Co-Simulation, Model Exchange of a half.
    let e = Inst3::with_token(c"{00000000-0000-0000-0000-000000000000}", false, false)
        .err()
        .unwrap();
    assert!(
        e.iter().any(|e| e.message.contains("instantiationToken")),
        "{e:#?}"
    );
    let e = Inst3::try_new(kind, false, true).err().unwrap();
    assert!(
        e.iter().any(|e| e.message.contains("hasEventMode")),
        "{e:#?}"
    );
    let e = Inst3::try_new(ModelKind::Bridge, true, false)
        .err()
        .unwrap();
    assert!(
        e.iter().any(|e| e.message.contains("Co-Simulation only")),
        "{e:#?}"
    );
    // The FMI 2.0 GUID is not an FMI 3.0 token.
    let guid = common::guid_of(kind);
    assert!(Inst3::with_token(&guid, false, false).is_err());
}

#[test]
fn serialized_fmu_states_restore_bit_for_bit() {
    let kind = ModelKind::TrainBridge;
    let i = Inst3::new(kind, false);
    i.init();
    let h = 4e-3;
    for k in 0..50 {
        assert_eq!(i.do_step(k as f64 * h, h).0, S::Ok);
    }
    let bytes = unsafe {
        let mut st = std::ptr::null_mut();
        assert_eq!((i.api.fmi3GetFMUState)(i.c, &mut st), S::Ok);
        let mut size = 0;
        assert_eq!(
            (i.api.fmi3SerializedFMUStateSize)(i.c, st, &mut size),
            S::Ok
        );
        let mut b = vec![0u8; size];
        assert_eq!(
            (i.api.fmi3SerializeFMUState)(i.c, st, b.as_mut_ptr(), size),
            S::Ok
        );
        assert_eq!((i.api.fmi3FreeFMUState)(i.c, &mut st), S::Ok);
        assert!(st.is_null());
        b
    };
    let (vrs, n, _) = readable(kind);
    let run = |from: usize| {
        for k in from..from + 40 {
            assert_eq!(i.do_step(k as f64 * h, h).0, S::Ok);
        }
        i.get(&vrs, n).unwrap()
    };
    let first = run(50);
    unsafe {
        let mut st = std::ptr::null_mut();
        assert_eq!(
            (i.api.fmi3DeserializeFMUState)(i.c, bytes.as_ptr(), bytes.len(), &mut st),
            S::Ok,
            "{}",
            i.last()
        );
        assert_eq!((i.api.fmi3SetFMUState)(i.c, st), S::Ok);
        assert_eq!((i.api.fmi3FreeFMUState)(i.c, &mut st), S::Ok);
    }
    let again = run(50);
    assert_eq!(
        first.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        again.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
}

/// FMI 3.0 Model Exchange: the same states, derivatives, time events and directional
/// derivatives as FMI 2.0 Model Exchange.
#[test]
fn model_exchange_equals_fmi2_model_exchange() {
    use vbi::fmi2::types::Fmi2EventInfo;
    for kind in [ModelKind::VehicleBridge, ModelKind::TrainBridge] {
        let nx = kind.model_type().continuous_states;
        let two = Raw::try_new("fmi2-me", 0, &common::guid_of(kind), true).unwrap();
        let api2 = two.api;
        let three = Inst3::new(kind, true);
        let mut n = 0usize;
        unsafe {
            assert_eq!(
                (three.api.fmi3GetNumberOfContinuousStates)(three.c, &mut n),
                S::Ok
            );
            assert_eq!(n, nx);
            assert_eq!(
                (api2.fmi2SetupExperiment)(two.c, 0, 0.0, 0.0, 0, 0.0),
                Fmi2Status::Ok
            );
            assert_eq!((api2.fmi2EnterInitializationMode)(two.c), Fmi2Status::Ok);
            assert_eq!((api2.fmi2ExitInitializationMode)(two.c), Fmi2Status::Ok);
        }
        three.init();
        let mut info = Fmi2EventInfo {
            new_discrete_states_needed: 9,
            terminate_simulation: 9,
            nominals_of_continuous_states_changed: 9,
            values_of_continuous_states_changed: 9,
            next_event_time_defined: 9,
            next_event_time: f64::NAN,
        };
        let (mut need, mut term, mut nom, mut val, mut def, mut next) = (9, 9, 9, 9, 9, 0.0);
        unsafe {
            assert_eq!(
                (api2.fmi2NewDiscreteStates)(two.c, &mut info),
                Fmi2Status::Ok
            );
            assert_eq!(
                (three.api.fmi3UpdateDiscreteStates)(
                    three.c, &mut need, &mut term, &mut nom, &mut val, &mut def, &mut next
                ),
                S::Ok
            );
        }
        assert_eq!((need, term, nom, val), (0, 0, 0, 0));
        assert_eq!(def != 0, info.next_event_time_defined != 0);
        assert_eq!(next, info.next_event_time);
        unsafe {
            assert_eq!((api2.fmi2EnterContinuousTimeMode)(two.c), Fmi2Status::Ok);
            assert_eq!((three.api.fmi3EnterContinuousTimeMode)(three.c), S::Ok);
        }
        let mut x2 = vec![0.0; nx];
        let mut x3 = vec![0.0; nx];
        unsafe {
            assert_eq!(
                (api2.fmi2GetContinuousStates)(two.c, x2.as_mut_ptr(), nx),
                Fmi2Status::Ok
            );
            assert_eq!(
                (three.api.fmi3GetContinuousStates)(three.c, x3.as_mut_ptr(), nx),
                S::Ok
            );
        }
        assert_eq!(x2, x3);
        // A state away from equilibrium, at a time with axles on the beam.
        let t = 0.5 * next.min(1.0);
        for (i, x) in x2.iter_mut().enumerate() {
            *x += 1e-4 * ((i % 7) as f64 - 3.0) * x.abs().max(1e-3);
        }
        let mut d2 = vec![0.0; nx];
        let mut d3 = vec![0.0; nx];
        unsafe {
            assert_eq!((api2.fmi2SetTime)(two.c, t), Fmi2Status::Ok);
            assert_eq!((three.api.fmi3SetTime)(three.c, t), S::Ok);
            assert_eq!(
                (api2.fmi2SetContinuousStates)(two.c, x2.as_ptr(), nx),
                Fmi2Status::Ok
            );
            assert_eq!(
                (three.api.fmi3SetContinuousStates)(three.c, x2.as_ptr(), nx),
                S::Ok
            );
            assert_eq!(
                (api2.fmi2GetDerivatives)(two.c, d2.as_mut_ptr(), nx),
                Fmi2Status::Ok
            );
            assert_eq!(
                (three.api.fmi3GetContinuousStateDerivatives)(three.c, d3.as_mut_ptr(), nx),
                S::Ok
            );
        }
        assert!(d2.iter().any(|&d| d != 0.0));
        assert_eq!(d2, d3, "{kind:?}");
        let (vrs3, n, elements) = readable(kind);
        assert_eq!(
            two.get_real(&elements).unwrap(),
            three.get(&vrs3, n).unwrap()
        );
        // Directional derivative of an array output with respect to the first state.
        let table = kind.table();
        let state = table.iter().find(|v| v.name == "state.q[1]").unwrap().vr;
        let unknown = vars3(kind)
            .into_iter()
            .find(|v| v.causality == Causality3::Of(Causality::Output))
            .unwrap();
        let seed = [1.0];
        let mut s3 = vec![0.0; unknown.len()];
        let mut s2 = vec![0.0; unknown.len()];
        unsafe {
            assert_eq!(
                (three.api.fmi3GetDirectionalDerivative)(
                    three.c,
                    &unknown.vr,
                    1,
                    &state,
                    1,
                    seed.as_ptr(),
                    1,
                    s3.as_mut_ptr(),
                    s3.len()
                ),
                S::Ok,
                "{}",
                three.last()
            );
            assert_eq!(
                (api2.fmi2GetDirectionalDerivative)(
                    two.c,
                    unknown.elements.as_ptr(),
                    unknown.elements.len(),
                    &state,
                    1,
                    seed.as_ptr(),
                    s2.as_mut_ptr()
                ),
                Fmi2Status::Ok
            );
        }
        assert_eq!(s2, s3);
        // FMU states are Co-Simulation only.
        let mut st = std::ptr::null_mut();
        assert_eq!(
            unsafe { (three.api.fmi3GetFMUState)(three.c, &mut st) },
            S::Error
        );
        assert!(three.last().contains("Model Exchange"), "{}", three.last());
    }
}

/// FMI 3.0, 2.3.1: with loggingOn = false the FMU must not call logMessage, not even for a
/// refused call or a failed instantiation (FMI 2.0 always says why a call was refused).
#[test]
fn with_logging_off_nothing_is_logged() {
    let api = api3();
    let log = Box::new(Log::default());
    let env = &*log as *const Log as *mut c_void;
    let path = resource_path();
    let kind = ModelKind::TrainBridge;
    let bad = c"{00000000-0000-0000-0000-000000000000}";
    for (token, logging_on) in [(bad, 0u8), (token(kind).as_c_str(), 0)] {
        let c = unsafe {
            (api.fmi3InstantiateCoSimulation)(
                c"quiet".as_ptr(),
                token.as_ptr(),
                path.as_ptr(),
                0,
                logging_on,
                0,
                0,
                std::ptr::null(),
                0,
                env,
                Some(record3),
                std::ptr::null(),
            )
        };
        if c.is_null() {
            continue;
        }
        let (mut a, mut b, mut d, mut last) = (0u8, 0u8, 0u8, 0.0);
        let s = unsafe { (api.fmi3DoStep)(c, 0.0, 1e-3, 0, &mut a, &mut b, &mut d, &mut last) };
        assert_eq!(s, S::Error);
        unsafe { (api.fmi3FreeInstance)(c) };
    }
    let msgs = log.0.lock().unwrap().clone();
    assert!(msgs.is_empty(), "{msgs:#?}");
    // With logging on, the same refusals say why.
    let on = Inst3::new(kind, false);
    assert_eq!(on.do_step(0.0, 1e-3).0, S::Error);
    assert!(on.last().contains("fmi3DoStep"), "{}", on.last());
}

/// What FMI 3.0 allows before and during initialization: values in Instantiated (start values
/// and the outputs the parameters start from), the state derivatives and nominals in
/// Initialization Mode (the numbers Event Mode then starts with, bit for bit); a directional
/// derivative only once initialization has begun.
#[test]
fn calls_before_the_end_of_initialization_follow_fmi3() {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for kind in [ModelKind::VehicleBridge, ModelKind::TrainBridge] {
        let nx = kind.model_type().continuous_states;
        let i = Inst3::new(kind, true);
        let (api, c) = (i.api, i.c);
        // A Float64 parameter reads its start value; an output reads as at the start.
        let param = vars3(kind)
            .into_iter()
            .find(|v| {
                v.kind == VarType::Real
                    && v.causality == Causality3::Of(Causality::Parameter)
                    && matches!(v.start.first(), Some(Value::Real(_)))
            })
            .unwrap();
        let Some(&Value::Real(start)) = param.start.first() else {
            unreachable!()
        };
        assert_eq!(i.get(&[param.vr], 1), Ok(vec![start]), "{}", i.last());
        let w = var3(kind, "w_mid");
        let w_instantiated = i.get(&[w.vr], 1).unwrap_or_else(|_| panic!("{}", i.last()));
        let mut nominals = vec![0.0; nx];
        let s = unsafe { (api.fmi3GetNominalsOfContinuousStates)(c, nominals.as_mut_ptr(), nx) };
        assert_eq!(s, S::Ok, "{}", i.last());
        assert!(nominals.iter().all(|&x| x == 1.0));
        let (unknown, known) = (3000u32, 2000u32);
        let (seed, mut out) = (1.0, 0.0);
        let s = unsafe {
            (api.fmi3GetDirectionalDerivative)(c, &unknown, 1, &known, 1, &seed, 1, &mut out, 1)
        };
        assert_eq!(s, S::Error);
        assert!(i.last().contains("Instantiated"), "{}", i.last());

        // Initialization Mode: states, derivatives and nominals of the starting point.
        let s = unsafe { (api.fmi3EnterInitializationMode)(c, 0, 0.0, 0.0, 0, 0.0) };
        assert_eq!(s, S::Ok, "{}", i.last());
        assert_eq!(i.get(&[w.vr], 1).unwrap(), w_instantiated);
        let read = |what: &str| {
            let mut v = vec![f64::NAN; nx];
            let s = unsafe {
                match what {
                    "x" => (api.fmi3GetContinuousStates)(c, v.as_mut_ptr(), nx),
                    "dx" => (api.fmi3GetContinuousStateDerivatives)(c, v.as_mut_ptr(), nx),
                    _ => (api.fmi3GetNominalsOfContinuousStates)(c, v.as_mut_ptr(), nx),
                }
            };
            assert_eq!(s, S::Ok, "{what}: {}", i.last());
            v
        };
        let before = [read("x"), read("dx"), read("nominal")];
        assert!(before[1].iter().all(|v| v.is_finite()));
        assert!(before[2].iter().all(|&v| v > 0.0) && before[2].iter().any(|&v| v != 1.0));
        assert_eq!(unsafe { (api.fmi3ExitInitializationMode)(c) }, S::Ok);
        let after = [read("x"), read("dx"), read("nominal")];
        for (b, a) in before.iter().zip(&after) {
            assert_eq!(bits(b), bits(a), "{kind:?}");
        }
    }
}

#[test]
fn freeing_a_null_fmu_state_is_ignored_and_a_negative_start_time_is_a_model_limit() {
    let i = Inst3::new(ModelKind::VehicleBridge, false);
    let s = unsafe { (i.api.fmi3FreeFMUState)(i.c, std::ptr::null_mut()) };
    assert_eq!(s, S::Ok, "{}", i.last());
    let mut none = std::ptr::null_mut();
    assert_eq!(unsafe { (i.api.fmi3FreeFMUState)(i.c, &mut none) }, S::Ok);
    let s = unsafe { (i.api.fmi3EnterInitializationMode)(i.c, 0, 0.0, -1.0, 0, 0.0) };
    assert_eq!(s, S::Error);
    assert!(
        i.last().contains("startTime = -1") && i.last().contains("time starts at 0"),
        "{}",
        i.last()
    );
}

/// The `ModelStructure` says which outputs and state derivatives depend on the time itself
/// (`time`, value reference 999999, among their dependencies): at the same states and
/// discrete state, moving the time changes those that list it and none of the others.
#[test]
fn dependencies_on_time_are_declared_as_they_are() {
    for kind in [ModelKind::VehicleBridge, ModelKind::TrainBridge] {
        let nx = kind.model_type().continuous_states;
        let i = Inst3::new(kind, true);
        let (api, c) = (i.api, i.c);
        i.init();
        let (mut need, mut term, mut nom, mut val, mut def, mut next) = (0, 0, 0, 0, 0, 0.0);
        unsafe {
            assert_eq!(
                (api.fmi3UpdateDiscreteStates)(
                    c, &mut need, &mut term, &mut nom, &mut val, &mut def, &mut next
                ),
                S::Ok
            );
            assert_eq!((api.fmi3EnterContinuousTimeMode)(c), S::Ok);
        }
        let mut x = vec![0.0; nx];
        assert_eq!(
            unsafe { (api.fmi3GetContinuousStates)(c, x.as_mut_ptr(), nx) },
            S::Ok
        );
        // Away from equilibrium, so that every coupling shows.
        for (k, v) in x.iter_mut().enumerate() {
            *v += 1e-4 * ((k % 7) as f64 - 3.0) * v.abs().max(1e-3);
        }
        let vars = vars3(kind);
        let outputs: Vec<&Variable3> = vars
            .iter()
            .filter(|v| v.causality == Causality3::Of(Causality::Output))
            .collect();
        let derivatives: Vec<&Variable3> = vars.iter().filter(|v| v.derivative.is_some()).collect();
        assert_eq!(derivatives.len(), nx);
        let at = |t: f64| {
            unsafe {
                assert_eq!((api.fmi3SetTime)(c, t), S::Ok);
                assert_eq!((api.fmi3SetContinuousStates)(c, x.as_ptr(), nx), S::Ok);
            }
            let mut dx = vec![0.0; nx];
            assert_eq!(
                unsafe { (api.fmi3GetContinuousStateDerivatives)(c, dx.as_mut_ptr(), nx) },
                S::Ok
            );
            let outs: Vec<Vec<f64>> = outputs
                .iter()
                .map(|v| i.get(&[v.vr], v.len()).unwrap())
                .collect();
            (outs, dx)
        };
        let (t1, t2) = (0.3 * next, 0.6 * next);
        let ((o1, d1), (o2, d2)) = (at(t1), at(t2));
        let mut moved = 0;
        for (k, v) in outputs.iter().enumerate() {
            let changed = o1[k] != o2[k];
            if v.dependencies.contains(&TIME_VR) {
                moved += usize::from(changed);
            } else {
                assert!(!changed, "{kind:?}: {} moves with the time", v.name);
            }
        }
        for (k, v) in derivatives.iter().enumerate() {
            if !v.dependencies.contains(&TIME_VR) {
                assert_eq!(d1[k], d2[k], "{kind:?}: {} moves with the time", v.name);
            }
        }
        // The axle positions move; so do the contact forces.
        assert!(moved >= 2, "{kind:?}: {moved}");
        let position = outputs
            .iter()
            .position(|v| v.name.contains("position") || v.name == "x_front")
            .unwrap();
        assert_eq!(outputs[position].dependencies, vec![TIME_VR]);
        assert_ne!(o1[position], o2[position]);
    }
}
