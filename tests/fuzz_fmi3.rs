//! Call-sequence fuzzing of the FMI 3.0 API of the shared library, in the manner of
//! tests/fuzz_api.rs (FMI 2.0).
//!
//! Case `n` fuzzes `ModelKind::ALL[n % 4]`: it instantiates the model (Co-Simulation, or Model
//! Exchange for the models that have it; sometimes with bad names, tokens, resource paths,
//! `eventModeUsed`, no logger) and calls the fmi3 functions in random order with random
//! arguments drawn from the model's FMI 3.0 variables: arrays with the right and wrong
//! `nValues`, scalars, `time`, unknown value references (array elements other than the
//! first among them), getters and setters of the wrong type, null pointers with non-zero
//! lengths, NaN/±inf, bad communication points and step sizes, calls out of sequence,
//! configuration mode and the other refused features, FMU states (saved, restored, freed,
//! serialized, deserialized from own, mutated and other models' bytes), the Model Exchange
//! functions (states of every length, non-finite states, directional derivatives of arrays),
//! Reset and Terminate. Invariants after every call:
//!
//! - no crash, no hang (a watchdog aborts if one call takes > 60 s), never `fmi3Fatal`;
//! - a call that does not return `fmi3OK` on a live instance with a logger logged a message
//!   with that status naming the function; no message contains "fmi2";
//! - an `fmi3OK` `fmi3GetFloat64` (but of parameters, which echo what was set until
//!   `fmi3ExitInitializationMode` checks them), state, derivative or directional derivative
//!   is finite;
//!   an `fmi3OK` `fmi3DoStep(t, h)` gives `lastSuccessfulTime == t + h` and false flags;
//! - no Model Exchange function succeeds on a Co-Simulation instance and vice versa; an
//!   unmodified state serialized by the model deserializes, another model's is refused;
//! - at the end `fmi3Reset` succeeds and a normal run gives outputs bit-identical to a fresh
//!   instance's.
//!
//! Budget: `VBI_FUZZ_SECONDS` (default 10), at least `VBI_FUZZ_MIN_CASES` cases (default
//! 300); `VBI_FUZZ_SEED` fixes the base seed, `VBI_FUZZ_CASE` replays one case with its trace.

#![allow(non_snake_case)]

mod common;

use common::rng::Rng;

use common::{packed, Entry, Log, ModelKind};
use std::collections::BTreeMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, Once, OnceLock};
use std::time::{Duration, Instant};
use vbi::fmi2::instance::MAX_WORK_ENV;
use vbi::fmi2::model::{Causality, Value, VarType};
use vbi::fmi3::types::Fmi3Status;
use vbi::fmi3::variables::{fmi3_variables, instantiation_token, Causality3, Variable3, TIME_VR};

type I = *mut c_void;
type S = Fmi3Status;
type Vr = u32;
type LogFn = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);
type GetAny = unsafe extern "C" fn(I, *const Vr, usize, *mut c_void, usize) -> S;
type SetAny = unsafe extern "C" fn(I, *const Vr, usize, *const c_void, usize) -> S;
type NoArg = unsafe extern "C" fn(I) -> S;
type Arr = unsafe extern "C" fn(I, *mut f64, usize) -> S;
type P = *const Vr;
type Deriv = unsafe extern "C" fn(I, P, usize, P, usize, *const f64, usize, *mut f64, usize) -> S;
type Opt = Option<unsafe extern "C" fn()>;

macro_rules! api3 {
    ($( $name:ident : $ty:ty; )*) => {
        struct Api3 { _lib: libloading::Library, $( $name: $ty, )* }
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
    fmi3InstantiateCoSimulation: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, u8, u8, *const Vr, usize, *mut c_void, Option<LogFn>, Opt) -> I;
    fmi3InstantiateModelExchange: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, *mut c_void, Option<LogFn>) -> I;
    fmi3InstantiateScheduledExecution: unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, u8, u8, *mut c_void, Option<LogFn>, Opt, Opt, Opt) -> I;
    fmi3FreeInstance: unsafe extern "C" fn(I);
    fmi3SetDebugLogging: unsafe extern "C" fn(I, u8, usize, *const *const c_char) -> S;
    fmi3EnterInitializationMode: unsafe extern "C" fn(I, u8, f64, f64, u8, f64) -> S;
    fmi3ExitInitializationMode: NoArg;
    fmi3Terminate: NoArg;
    fmi3Reset: NoArg;
    fmi3EnterEventMode: NoArg;
    fmi3EnterContinuousTimeMode: NoArg;
    fmi3EnterConfigurationMode: NoArg;
    fmi3ExitConfigurationMode: NoArg;
    fmi3EnterStepMode: NoArg;
    fmi3EvaluateDiscreteStates: NoArg;
    fmi3GetFloat64: unsafe extern "C" fn(I, *const Vr, usize, *mut f64, usize) -> S;
    fmi3SetFloat64: unsafe extern "C" fn(I, *const Vr, usize, *const f64, usize) -> S;
    fmi3GetInt32: GetAny;
    fmi3SetInt32: SetAny;
    fmi3GetBoolean: GetAny;
    fmi3SetBoolean: SetAny;
    fmi3GetString: unsafe extern "C" fn(I, *const Vr, usize, *mut *const c_char, usize) -> S;
    fmi3SetString: unsafe extern "C" fn(I, *const Vr, usize, *const *const c_char, usize) -> S;
    fmi3GetFloat32: GetAny; fmi3SetFloat32: SetAny;
    fmi3GetInt8: GetAny; fmi3SetInt8: SetAny;
    fmi3GetUInt8: GetAny; fmi3SetUInt8: SetAny;
    fmi3GetInt16: GetAny; fmi3SetInt16: SetAny;
    fmi3GetUInt16: GetAny; fmi3SetUInt16: SetAny;
    fmi3GetUInt32: GetAny; fmi3SetUInt32: SetAny;
    fmi3GetInt64: GetAny; fmi3SetInt64: SetAny;
    fmi3GetUInt64: GetAny; fmi3SetUInt64: SetAny;
    fmi3GetBinary: unsafe extern "C" fn(I, *const Vr, usize, *mut usize, *mut *const u8, usize) -> S;
    fmi3GetClock: unsafe extern "C" fn(I, *const Vr, usize, *mut u8) -> S;
    fmi3DoStep: unsafe extern "C" fn(I, f64, f64, u8, *mut u8, *mut u8, *mut u8, *mut f64) -> S;
    fmi3GetOutputDerivatives: unsafe extern "C" fn(I, *const Vr, usize, *const i32, *mut f64, usize) -> S;
    fmi3GetFMUState: unsafe extern "C" fn(I, *mut I) -> S;
    fmi3SetFMUState: unsafe extern "C" fn(I, I) -> S;
    fmi3FreeFMUState: unsafe extern "C" fn(I, *mut I) -> S;
    fmi3SerializedFMUStateSize: unsafe extern "C" fn(I, I, *mut usize) -> S;
    fmi3SerializeFMUState: unsafe extern "C" fn(I, I, *mut u8, usize) -> S;
    fmi3DeserializeFMUState: unsafe extern "C" fn(I, *const u8, usize, *mut I) -> S;
    fmi3UpdateDiscreteStates: unsafe extern "C" fn(I, *mut u8, *mut u8, *mut u8, *mut u8, *mut u8, *mut f64) -> S;
    fmi3SetTime: unsafe extern "C" fn(I, f64) -> S;
    fmi3SetContinuousStates: unsafe extern "C" fn(I, *const f64, usize) -> S;
    fmi3GetContinuousStates: Arr;
    fmi3GetContinuousStateDerivatives: Arr;
    fmi3GetNominalsOfContinuousStates: Arr;
    fmi3GetEventIndicators: Arr;
    fmi3GetNumberOfContinuousStates: unsafe extern "C" fn(I, *mut usize) -> S;
    fmi3GetNumberOfEventIndicators: unsafe extern "C" fn(I, *mut usize) -> S;
    fmi3CompletedIntegratorStep: unsafe extern "C" fn(I, u8, *mut u8, *mut u8) -> S;
    fmi3GetDirectionalDerivative: Deriv;
    fmi3GetAdjointDerivative: Deriv;
    fmi3GetNumberOfVariableDependencies: unsafe extern "C" fn(I, Vr, *mut usize) -> S;
}

/// Work limit per call (internal steps × (modes + 2)), as in tests/fuzz_api.rs: every call
/// returns quickly in a debug build, ordinary steps are accepted.
const FUZZ_MAX_WORK: &str = "3e5";

fn api3() -> &'static Api3 {
    static ONCE: Once = Once::new();
    // Before the library is loaded and before any thread of ours reads the environment.
    ONCE.call_once(|| std::env::set_var(MAX_WORK_ENV, FUZZ_MAX_WORK));
    static API: OnceLock<Api3> = OnceLock::new();
    API.get_or_init(|| Api3::load(&packed().so))
}

fn text(p: *const c_char) -> String {
    match p.is_null() {
        true => "<null>".into(),
        false => unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned(),
    }
}

unsafe extern "C" fn record3(env: *mut c_void, status: c_int, cat: P8, msg: P8) {
    let log = unsafe { &*(env as *const Log) };
    let (instance, category, message) = (String::new(), text(cat), text(msg));
    let e = Entry {
        instance,
        status,
        category,
        message,
    };
    if let Ok(mut entries) = log.0.lock() {
        entries.push(e);
    }
}
type P8 = *const c_char;

fn resource_path() -> CString {
    let dir = packed()
        .so
        .parent()
        .and_then(Path::parent)
        .and_then(Path::parent);
    CString::new(format!("{}/", dir.unwrap().join("resources").display())).unwrap()
}

// ----- a small deterministic RNG (SplitMix64) -----

#[rustfmt::skip]
const EDGE_REALS: &[f64] = &[
    f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, -0.0, 0.0, 5e-324, 1e-9, 1e-3, 0.5, 1.0,
    2.0, 1e3, 1e300, f64::MAX, f64::MIN,
];
const EDGE_INTS: &[i32] = &[i32::MIN, -1, 0, 1, 2, 3, 5, 50, 1000, 1001, i32::MAX];

// ----- the models -----

/// What the driver knows about one model, from its FMI 3.0 variables.
struct Model3 {
    kind: ModelKind,
    token: CString,
    nx: usize,
    vars: Vec<Variable3>,
    /// Value references by type (Float64, Int32, Boolean, String).
    by_type: [Vec<u32>; 4],
    /// Float64 parameters and inputs, outputs, states, state derivatives.
    settable: Vec<u32>,
    outputs: Vec<u32>,
    states: Vec<u32>,
    derivatives: Vec<u32>,
    /// Value references that are no FMI 3.0 variable (array elements past the first too).
    unknown: Vec<u32>,
}

impl Model3 {
    fn build(kind: ModelKind) -> Model3 {
        let (m, table) = (kind.model_type(), kind.table());
        let token = instantiation_token(m.identifier, m.model_exchange, &table).unwrap();
        let vars = fmi3_variables(&table).unwrap();
        let mut by_type: [Vec<u32>; 4] = Default::default();
        let (mut settable, mut outputs, mut states, mut derivatives) = Default::default();
        for v in &vars {
            let t = [
                VarType::Real,
                VarType::Integer,
                VarType::Boolean,
                VarType::String,
            ];
            by_type[t.iter().position(|&t| t == v.kind).unwrap()].push(v.vr);
            let list: &mut Vec<u32> = match v.causality {
                _ if v.kind != VarType::Real => continue,
                Causality3::Of(Causality::Parameter | Causality::Input) => &mut settable,
                Causality3::Of(Causality::Output) => &mut outputs,
                Causality3::Of(Causality::Local) if v.derivative.is_some() => &mut derivatives,
                Causality3::Of(Causality::Local) => &mut states,
                _ => continue,
            };
            list.push(v.vr);
        }
        let known: Vec<u32> = vars.iter().map(|v| v.vr).collect();
        let strays = [1, 99, 999, 1024, 5000, 999_998, 1_000_000, u32::MAX];
        let unknown = table.iter().map(|v| v.vr).chain(strays);
        let unknown = unknown.filter(|vr| !known.contains(vr)).collect();
        let (token, nx) = (CString::new(token).unwrap(), m.continuous_states);
        #[rustfmt::skip]
        return Model3 { kind, token, nx, vars, by_type, settable, outputs, states, derivatives, unknown };
    }

    fn var(&self, vr: u32) -> Option<&Variable3> {
        self.vars.iter().find(|v| v.vr == vr)
    }

    /// Values a call of `vrs` takes (an unknown value reference counts 1).
    fn count(&self, vrs: &[u32]) -> usize {
        vrs.iter()
            .map(|&vr| self.var(vr).map_or(1, |v| v.len()))
            .sum()
    }

    /// Float64 variables a normal run reads: all but `time` and the states.
    fn readable(&self) -> Vec<u32> {
        let skip = [Causality3::Independent, Causality3::Of(Causality::Local)];
        let read = |v: &&Variable3| v.kind == VarType::Real && !skip.contains(&v.causality);
        self.vars.iter().filter(read).map(|v| v.vr).collect()
    }
}

fn models() -> &'static [Model3] {
    static M: OnceLock<Vec<Model3>> = OnceLock::new();
    M.get_or_init(|| ModelKind::ALL.into_iter().map(Model3::build).collect())
}

fn real_of(v: &Value) -> f64 {
    match *v {
        Value::Real(x) => x,
        Value::Integer(i) => i as f64,
        _ => 0.0,
    }
}

// ----- the watchdog -----

static CALL_STARTED_MS: AtomicU64 = AtomicU64::new(0);
static CURRENT: Mutex<String> = Mutex::new(String::new());
const HANG_SECONDS: u64 = 60;

fn now_ms() -> u64 {
    static T0: OnceLock<Instant> = OnceLock::new();
    T0.get_or_init(Instant::now).elapsed().as_millis() as u64 + 1
}

fn start_watchdog() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        std::thread::spawn(|| loop {
            std::thread::sleep(Duration::from_secs(1));
            let started = CALL_STARTED_MS.load(Ordering::SeqCst);
            if started != 0 && now_ms() - started > HANG_SECONDS * 1000 {
                let trace = CURRENT.lock().map(|s| s.clone()).unwrap_or_default();
                // Straight to the file descriptor: the test harness captures eprintln!.
                use std::io::Write;
                let msg = format!("HANG: one call took > {HANG_SECONDS} s:\n{trace}\n");
                let _ = std::io::stderr().write_all(msg.as_bytes());
                std::process::abort();
            }
        });
    });
}

// ----- the normal runs and the references -----

const RUN_STEPS: usize = 20;
const RUN_H: f64 = 0.005;

/// The halves' inputs at time `t` as whole arrays: two loads crossing the Bridge, oscillating
/// rails under Vehicle2DOF; every other element keeps its start value.
fn run_inputs(m: &Model3, t: f64) -> (Vec<u32>, Vec<f64>) {
    let (mut vrs, mut vals) = (Vec::new(), Vec::new());
    let w = 2.0 * std::f64::consts::PI * 5.0;
    let (x1, r1, r2) = (
        10.0 + 55.6 * t,
        1e-3 * (w * t).sin(),
        5e-4 * (w * t + 1.0).sin(),
    );
    for v in m
        .vars
        .iter()
        .filter(|v| v.causality == Causality3::Of(Causality::Input))
    {
        let mut x: Vec<f64> = v.start.iter().map(real_of).collect();
        x.resize(v.len(), 0.0);
        match v.name.as_str() {
            "load.position" => (x[0], x[1]) = (x1, x1 - 12.6),
            "load.force" => (x[0], x[1]) = (1.5e5, 1.2e5),
            "rail.deflection" => (x[0], x[1]) = (r1, r2),
            "rail.velocity" => x[0] = 1e-3 * w * (w * t).cos(),
            _ => {}
        }
        vrs.push(v.vr);
        vals.extend(x);
    }
    (vrs, vals)
}

fn ok(what: &str, s: S) -> Result<(), String> {
    match s {
        S::Ok => Ok(()),
        _ => Err(format!("{what} {s:?}")),
    }
}

/// A normal Co-Simulation run: every readable Float64 after each step, as bit patterns.
fn normal_run(a: &Api3, c: I, m: &Model3) -> Result<Vec<u64>, String> {
    let vrs = m.readable();
    let (n, mut out) = (m.count(&vrs), Vec::new());
    unsafe {
        ok(
            "EnterInitializationMode",
            (a.fmi3EnterInitializationMode)(c, 0, 0.0, 0.0, 0, 0.0),
        )?;
        for i in 0..RUN_STEPS {
            let t = i as f64 * RUN_H;
            let (iv, x) = run_inputs(m, t);
            if !iv.is_empty() {
                let s = (a.fmi3SetFloat64)(c, iv.as_ptr(), iv.len(), x.as_ptr(), x.len());
                ok("SetFloat64 inputs", s)?;
            }
            if i == 0 {
                ok("ExitInitializationMode", (a.fmi3ExitInitializationMode)(c))?;
            }
            let (mut f, mut last) = ([9u8; 3], f64::NAN);
            let p = f.as_mut_ptr();
            let s = (a.fmi3DoStep)(c, t, RUN_H, 0, p, p.add(1), p.add(2), &mut last);
            ok("DoStep", s)?;
            if last != t + RUN_H || f != [0; 3] {
                return Err(format!("DoStep: lastSuccessfulTime {last}, flags {f:?}"));
            }
            let mut v = vec![0.0; n];
            ok(
                "GetFloat64",
                (a.fmi3GetFloat64)(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr(), n),
            )?;
            out.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    Ok(out)
}

/// `fmi3UpdateDiscreteStates` with every flag in `f` and the next event time in `next`.
unsafe fn update(a: &Api3, c: I, f: &mut [u8; 5], next: &mut f64) -> S {
    let p = f.as_mut_ptr();
    unsafe { (a.fmi3UpdateDiscreteStates)(c, p, p.add(1), p.add(2), p.add(3), p.add(4), next) }
}

/// A normal Model Exchange run: explicit Euler steps with an event update at every time
/// event; outputs, states and derivatives as bit patterns.
fn normal_me_run(a: &Api3, c: I, m: &Model3) -> Result<Vec<u64>, String> {
    let (nx, outs) = (m.nx, &m.outputs);
    let (n, mut out, mut f, mut next_t) = (m.count(outs), Vec::new(), [0u8; 5], 0.0);
    unsafe {
        ok(
            "EnterInitializationMode",
            (a.fmi3EnterInitializationMode)(c, 0, 0.0, 0.0, 0, 0.0),
        )?;
        ok("ExitInitializationMode", (a.fmi3ExitInitializationMode)(c))?;
        ok("UpdateDiscreteStates", update(a, c, &mut f, &mut next_t))?;
        ok(
            "EnterContinuousTimeMode",
            (a.fmi3EnterContinuousTimeMode)(c),
        )?;
        let (mut x, mut dx, mut v, mut t) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; n], 0.0);
        for _ in 0..RUN_STEPS {
            ok(
                "GetContinuousStates",
                (a.fmi3GetContinuousStates)(c, x.as_mut_ptr(), nx),
            )?;
            let s = (a.fmi3GetContinuousStateDerivatives)(c, dx.as_mut_ptr(), nx);
            ok("GetContinuousStateDerivatives", s)?;
            let event = f[4] != 0 && next_t <= t + 2.0 * RUN_H;
            let next = if event { next_t } else { t + 2.0 * RUN_H };
            x.iter_mut()
                .zip(&dx)
                .for_each(|(xi, di)| *xi += (next - t) * di);
            t = next;
            ok("SetTime", (a.fmi3SetTime)(c, t))?;
            ok(
                "SetContinuousStates",
                (a.fmi3SetContinuousStates)(c, x.as_ptr(), nx),
            )?;
            if event {
                ok("EnterEventMode", (a.fmi3EnterEventMode)(c))?;
                ok("UpdateDiscreteStates", update(a, c, &mut f, &mut next_t))?;
                ok(
                    "EnterContinuousTimeMode",
                    (a.fmi3EnterContinuousTimeMode)(c),
                )?;
            }
            let s = (a.fmi3GetFloat64)(c, outs.as_ptr(), outs.len(), v.as_mut_ptr(), n);
            ok("GetFloat64", s)?;
            out.extend(v.iter().chain(&x).chain(&dx).map(|x| x.to_bits()));
        }
    }
    Ok(out)
}

/// The serialized current state of `c`.
fn serialized(a: &Api3, c: I) -> Option<Vec<u8>> {
    let (mut st, mut size, mut bytes) = (null_mut(), 0, Vec::new());
    unsafe {
        if (a.fmi3GetFMUState)(c, &mut st) != S::Ok {
            return None;
        }
        if (a.fmi3SerializedFMUStateSize)(c, st, &mut size) == S::Ok {
            bytes = vec![0u8; size];
            if (a.fmi3SerializeFMUState)(c, st, bytes.as_mut_ptr(), size) != S::Ok {
                bytes.clear();
            }
        }
        (a.fmi3FreeFMUState)(c, &mut st);
    }
    (!bytes.is_empty()).then_some(bytes)
}

/// A normal instantiation, logging into `log`.
fn instantiate_normal(a: &Api3, m: &Model3, me: bool, log: &Log) -> I {
    let env = log as *const Log as *mut c_void;
    let (name, token, path) = (c"fuzz3".as_ptr(), m.token.as_ptr(), resource_path());
    let (p, cb) = (path.as_ptr(), Some(record3 as LogFn));
    unsafe {
        match me {
            true => (a.fmi3InstantiateModelExchange)(name, token, p, 0, 0, env, cb),
            false => (a.fmi3InstantiateCoSimulation)(
                name,
                token,
                p,
                0,
                0,
                0,
                0,
                null(),
                0,
                env,
                cb,
                None,
            ),
        }
    }
}

/// A fresh instance's normal runs and the states it serialized (instantiated, after the run).
struct Reference {
    run: Vec<u64>,
    me_run: Option<Vec<u64>>,
    blobs: Vec<Vec<u8>>,
}

fn references() -> &'static [Reference] {
    static R: OnceLock<Vec<Reference>> = OnceLock::new();
    R.get_or_init(|| {
        let (a, log) = (api3(), Log::default());
        let reference = |m: &Model3| {
            let c = instantiate_normal(a, m, false, &log);
            assert!(!c.is_null(), "{:?}: {:?}", m.kind, log.0.lock().unwrap());
            let mut blobs = vec![serialized(a, c).expect("serialize an instantiated state")];
            let run = normal_run(a, c, m).unwrap_or_else(|e| panic!("{:?}: {e}", m.kind));
            blobs.push(serialized(a, c).expect("serialize a Step Mode state"));
            unsafe { (a.fmi3FreeInstance)(c) };
            let me_run = (m.nx > 0).then(|| {
                let c = instantiate_normal(a, m, true, &log);
                let run = normal_me_run(a, c, m).unwrap_or_else(|e| panic!("{:?}: {e}", m.kind));
                unsafe { (a.fmi3FreeInstance)(c) };
                run
            });
            Reference { run, me_run, blobs }
        };
        models().iter().map(reference).collect()
    })
}

// ----- the driver -----

/// One log per model, shared by the instances that outlive a sequence.
fn model_log(k: usize) -> &'static Log {
    static LOGS: OnceLock<Vec<Log>> = OnceLock::new();
    &LOGS.get_or_init(|| (0..4).map(|_| Log::default()).collect())[k]
}

/// Instances that passed the end-of-sequence check and were reset again, as `(model index,
/// Model Exchange, instance)`: a normal instantiation takes one of these instead (fmi3Reset
/// makes it a fresh instance, which that check tested; instantiating is slow in a debug build).
static POOL: Mutex<Vec<(usize, bool, usize)>> = Mutex::new(Vec::new());

#[rustfmt::skip]
const ME_ONLY: &[&str] = &[
    "fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStates",
    "fmi3GetContinuousStateDerivatives", "fmi3GetNominalsOfContinuousStates",
    "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode", "fmi3EnterEventMode",
    "fmi3CompletedIntegratorStep", "fmi3GetNumberOfContinuousStates",
    "fmi3GetDirectionalDerivative",
];
const PARAM: Causality3 = Causality3::Of(Causality::Parameter);
const CS_ONLY: &[&str] = &["fmi3DoStep", "fmi3GetOutputDerivatives", "fmi3GetFMUState"];

struct Stats {
    sequences: [u64; 4],
    by_status: [u64; 5],
    calls: BTreeMap<&'static str, u64>,
    /// `(model index, function)` → number of fmi3OK returns.
    ok: BTreeMap<(usize, &'static str), u64>,
}

static STATS: Mutex<Stats> = Mutex::new(Stats {
    sequences: [0; 4],
    by_status: [0; 5],
    calls: BTreeMap::new(),
    ok: BTreeMap::new(),
});

struct Driver {
    a: &'static Api3,
    m: &'static Model3,
    /// The model's index in `ModelKind::ALL`.
    k: usize,
    log: &'static Log,
    c: I,
    me: bool,
    /// The instance has a logger (else refusals cannot be checked).
    logged: bool,
    /// Its log categories as the FMU should have them: logStatusError, logStatusWarning,
    /// logEvents, logAll (all from loggingOn, then as fmi3SetDebugLogging set them).
    cats: [bool; 4],
    /// The instance was instantiated with normal arguments (it may go to the pool).
    normal: bool,
    states: Vec<I>,
    /// Bytes this model serialized.
    blobs: Vec<Vec<u8>>,
    /// The last states read (Model Exchange).
    x: Vec<f64>,
    rng: Rng,
    trace: Vec<String>,
    failures: Vec<String>,
    verbose: bool,
}

impl Driver {
    fn new(seed: u64, k: usize, verbose: bool) -> Driver {
        let m = &models()[k];
        #[rustfmt::skip]
        return Driver {
            a: api3(), m, k, log: model_log(k), c: null_mut(), me: false, logged: true, cats: [true; 4],
            normal: false, states: Vec::new(), blobs: Vec::new(), x: vec![0.0; m.nx],
            rng: Rng(seed), trace: Vec::new(), failures: Vec::new(), verbose,
        };
    }

    /// Whether a refusal must be logged: errors' category (or logAll) is on.
    fn errors_on(&self) -> bool {
        self.cats[0] || self.cats[3]
    }

    fn fail(&mut self, what: String) {
        let trace = self.trace.join("\n    ");
        self.failures
            .push(format!("[{:?}] {what}\n  trace:\n    {trace}", self.m.kind));
    }

    /// Calls `f` (on `c`: the instance, or null now and then), checks the invariants.
    fn call(&mut self, c: I, name: &'static str, args: String, f: impl FnOnce() -> S) -> S {
        if let Ok(mut cur) = CURRENT.lock() {
            *cur = format!(
                "{}\n    {name}({args})  <- running",
                self.trace.join("\n    ")
            );
        }
        let before = self.log.0.lock().unwrap().len();
        CALL_STARTED_MS.store(now_ms(), Ordering::SeqCst);
        let s = f();
        CALL_STARTED_MS.store(0, Ordering::SeqCst);
        let new: Vec<Entry> = self.log.0.lock().unwrap()[before..].to_vec();
        let why = new
            .iter()
            .rev()
            .find(|e| e.status == s as c_int && s != S::Ok);
        let why = why.map_or(String::new(), |e| format!(" [{}]", e.message));
        let null = if c.is_null() { "null instance: " } else { "" };
        let line = format!(
            "{name}({null}{args}) -> {s:?}{}",
            why.chars().take(160).collect::<String>()
        );
        if self.verbose {
            eprintln!("{line}");
        }
        self.trace.push(line);
        {
            let mut st = STATS.lock().unwrap();
            st.by_status[s as usize] += 1;
            *st.calls.entry(name).or_default() += 1;
            if s == S::Ok {
                *st.ok.entry((self.k, name)).or_default() += 1;
            }
        }
        if let Some(e) = new.iter().find(|e| e.message.contains("fmi2")) {
            self.fail(format!("{name} logged an FMI 2.0 name: {:?}", e.message));
        }
        if s == S::Fatal {
            self.fail(format!("{name} returned fmi3Fatal (a caught panic)"));
        }
        let logged = new
            .iter()
            .any(|e| e.status == s as c_int && e.message.contains(name));
        // With every category off (loggingOn = false) the FMU must not call logMessage.
        if !c.is_null() && self.logged && !self.cats.iter().any(|&on| on) && !new.is_empty() {
            let got: Vec<&String> = new.iter().map(|e| &e.message).collect();
            self.fail(format!("{name} logged with logging off: {got:?}"));
        }
        if s != S::Ok && !c.is_null() && self.logged && self.errors_on() && !logged {
            let got: Vec<&String> = new.iter().map(|e| &e.message).collect();
            self.fail(format!(
                "{name} returned {s:?} without logging why (log: {got:?})"
            ));
        }
        if c.is_null() && s != S::Error && !name.starts_with("fmi3Instantiate") {
            self.fail(format!("{name} with a null instance returned {s:?}"));
        }
        let wrong = if self.me { CS_ONLY } else { ME_ONLY };
        if s == S::Ok && !c.is_null() && wrong.contains(&name) {
            self.fail(format!(
                "{name} returned fmi3OK on an instance of the other interface"
            ));
        }
        s
    }

    fn free_states(&mut self) {
        for mut s in std::mem::take(&mut self.states) {
            let r = unsafe { (self.a.fmi3FreeFMUState)(self.c, &mut s) };
            if r != S::Ok {
                self.fail(format!("freeing a live FMU state returned {r:?}"));
            }
        }
    }

    fn free_instance(&mut self) {
        self.free_states();
        if !self.c.is_null() {
            let (f, c) = (self.a.fmi3FreeInstance, self.c);
            self.call(c, "fmi3FreeInstance", String::new(), || {
                unsafe { f(c) };
                S::Ok
            });
            self.c = null_mut();
        }
    }

    fn instantiate(&mut self, normal: bool) {
        self.free_instance();
        let (a, m) = (self.a, self.m);
        let bad_utf8 = CString::new(vec![0xffu8, 0xfe, b'a']).unwrap();
        let fmi2_guid = common::guid_of(m.kind);
        // This model's token with its last hex digit changed.
        let mut near = m.token.as_bytes().to_vec();
        let d = near.len() - 2;
        near[d] = if near[d] == b'0' { b'1' } else { b'0' };
        let near = CString::new(near).unwrap();
        let (res, wrong_res) = (resource_path(), c"/nonexistent/resources/");
        let mut pick = |good: P8, bad: &[P8]| match normal || self.rng.chance(0.6) {
            true => good,
            false => self.rng.pick(bad),
        };
        let name = pick(
            c"fuzz3".as_ptr(),
            &[null(), c"".as_ptr(), c"  ".as_ptr(), bad_utf8.as_ptr()],
        );
        let zero = c"{00000000-0000-0000-0000-000000000000}".as_ptr();
        let token = pick(
            m.token.as_ptr(),
            &[
                null(),
                c"".as_ptr(),
                zero,
                fmi2_guid.as_ptr(),
                near.as_ptr(),
            ],
        );
        let path = pick(res.as_ptr(), &[null(), c"".as_ptr(), wrong_res.as_ptr()]);
        let r = &mut self.rng;
        let logger = normal || r.chance(0.8);
        let cb: Option<LogFn> = if logger { Some(record3) } else { None };
        let (visible, logging_on) = (r.pick(&[0u8, 1, 7]), r.pick(&[0u8, 1, 255]));
        let me = if normal {
            m.nx > 0 && r.chance(0.5)
        } else {
            r.chance(0.3)
        };
        let event_mode = if normal { 0 } else { r.pick(&[0u8, 0, 0, 1]) };
        let vrs = [m.vars[1].vr, TIME_VR];
        let (req, nreq) = r.pick(&[(null(), 0), (vrs.as_ptr(), 2), (null(), 2)]);
        let scheduled = !normal && r.chance(0.1);
        let early = r.pick(&[0u8, 1]);
        let fname = match (scheduled, me) {
            (true, _) => "fmi3InstantiateScheduledExecution",
            (_, true) => "fmi3InstantiateModelExchange",
            _ => "fmi3InstantiateCoSimulation",
        };
        let pooled = POOL
            .lock()
            .unwrap()
            .iter()
            .position(|p| (p.0, p.1) == (self.k, me));
        if let (true, false, Some(i)) = (normal, scheduled, pooled) {
            self.c = POOL.lock().unwrap().swap_remove(i).2 as I;
            (self.me, self.logged, self.normal) = (me, true, true);
            // Pooled instances were given every category before they were reset.
            self.cats = [true; 4];
            self.trace
                .push(format!("{fname}: a pooled instance, fresh after fmi3Reset"));
            return;
        }
        let env = self.log as *const Log as *mut c_void;
        let mut inst = null_mut();
        let token_ok = token == m.token.as_ptr();
        let args = format!(
            "normal={normal}, token ok={token_ok}, logger={logger}, eventModeUsed={event_mode}"
        );
        let before = self.log.0.lock().unwrap().len();
        let (v, l) = (visible, logging_on);
        self.call(null_mut(), fname, args, || unsafe {
            inst = match (scheduled, me) {
                (true, _) => (a.fmi3InstantiateScheduledExecution)(
                    name, token, path, v, l, env, cb, None, None, None,
                ),
                (_, true) => (a.fmi3InstantiateModelExchange)(name, token, path, v, l, env, cb),
                _ => (a.fmi3InstantiateCoSimulation)(
                    name, token, path, v, l, event_mode, early, req, nreq, env, cb, None,
                ),
            };
            if inst.is_null() {
                S::Error
            } else {
                S::Ok
            }
        });
        (self.c, self.logged, self.me, self.normal) = (inst, logger, me, normal);
        self.cats = [logging_on != 0; 4];
        let log = self.log.0.lock().unwrap()[before..].to_vec();
        let said = log
            .iter()
            .any(|e| e.status == S::Error as c_int && e.message.contains(fname));
        if inst.is_null() && logger && logging_on != 0 && !said {
            self.fail(format!("{fname} returned null without logging why"));
        }
        if logger && logging_on == 0 && !log.is_empty() {
            let got: Vec<&String> = log.iter().map(|e| &e.message).collect();
            self.fail(format!("{fname} logged with loggingOn = false: {got:?}"));
        }
        let bad = scheduled || !token_ok || (me && m.nx == 0) || (event_mode != 0 && !me);
        if !inst.is_null() && bad {
            self.fail(format!("{fname} accepted bad arguments"));
        }
        if normal && inst.is_null() {
            self.fail(format!("{fname} refused normal arguments"));
        }
    }

    /// Value references for a call of type `t` (0 Float64, 1 Int32, 2 Boolean, 3 String),
    /// with strays.
    fn vrs(&mut self, t: usize) -> Vec<u32> {
        let (m, r) = (self.m, &mut self.rng);
        let n = r.pick(&[1usize, 1, 1, 2, 3, 6]);
        let mut one = || match r.below(12) {
            0 => r.pick(&m.unknown),
            1 => TIME_VR,
            2 => m.vars[r.below(m.vars.len())].vr,
            3..=5 if t == 0 => r.pick(&m.settable),
            _ if m.by_type[t].is_empty() => r.pick(&m.unknown),
            _ => r.pick(&m.by_type[t]),
        };
        (0..n).map(|_| one()).collect()
    }

    /// `nValues` for `vrs`: mostly right, else off.
    fn n_values(&mut self, vrs: &[u32]) -> usize {
        let right = self.m.count(vrs);
        match self.rng.below(10) {
            0 => 0,
            1 => right + 1,
            2 => right.saturating_sub(1),
            3 => 1,
            _ => right,
        }
    }

    /// `n` values for the elements of `vrs` (Float64): mostly around their start values,
    /// the halves' inputs on their scale, else edge values.
    fn reals_for(&mut self, vrs: &[u32], n: usize) -> Vec<f64> {
        let (mut out, r) = (Vec::with_capacity(n), &mut self.rng);
        for v in vrs.iter().map(|&vr| self.m.var(vr)) {
            for k in 0..v.map_or(1, |v| v.len()) {
                let start = v.and_then(|v| v.start.get(k)).map_or(0.0, real_of);
                out.push(match (r.below(10), v.map_or("", |v| v.name.as_str())) {
                    (0..=1, _) => r.pick(EDGE_REALS),
                    (_, "load.position") => r.uniform(-5.0, 110.0),
                    (_, "load.force") => r.uniform(-2e5, 2e6),
                    (_, n) if n.starts_with("rail.") => r.uniform(-1e-2, 1e-2),
                    (2..=4, _) => start * r.uniform(0.5, 2.0),
                    _ => start,
                });
            }
        }
        out.resize(n, 1.0);
        out
    }

    fn finite(&mut self, what: &str, s: S, xs: &[f64]) {
        if let (S::Ok, Some(x)) = (s, xs.iter().find(|x| !x.is_finite())) {
            self.fail(format!(
                "{what} returned fmi3OK with a non-finite value {x}"
            ));
        }
    }

    /// Pointer to `buf`, or (5 %) null although its length is not zero.
    fn ptr<T>(&mut self, buf: &mut [T]) -> *mut T {
        if self.rng.chance(0.05) {
            return null_mut();
        }
        buf.as_mut_ptr()
    }

    /// One random call.
    fn step(&mut self) {
        let op = self.rng.below(46);
        self.op(op);
    }

    /// Call number `op` of `step` (100: a normal fmi3EnterInitializationMode).
    fn op(&mut self, op: usize) {
        // A new instance now and then (instantiating is slow in a debug build).
        let new = op == 0 && self.rng.chance(0.3);
        if new || (self.c.is_null() && self.rng.chance(0.9)) {
            let normal = self.rng.chance(0.8);
            return self.instantiate(normal);
        }
        let c = if self.rng.chance(0.02) {
            null_mut()
        } else {
            self.c
        };
        let (a, m) = (self.a, self.m);
        match op {
            1 => {
                let names =
                    [c"logStatusError", c"logEvents", c"logAll", c"nope"].map(|s| s.as_ptr());
                let n = self.rng.pick(&[0usize, 1, 2]);
                let mut cats: Vec<P8> = (0..n).map(|_| self.rng.pick(&names)).collect();
                let (on, p) = (self.rng.pick(&[0u8, 1, 2]), self.ptr(&mut cats));
                let null_list = p.is_null() && n > 0;
                let f = a.fmi3SetDebugLogging;
                let s = self.call(
                    c,
                    "fmi3SetDebugLogging",
                    format!("on={on}, n={n}"),
                    || unsafe { f(c, on, n, p) },
                );
                if s == S::Ok && !c.is_null() && !null_list {
                    if n == 0 {
                        self.cats = [on != 0; 4];
                    }
                    for &cat in cats.iter().take(n) {
                        // names: logStatusError, logEvents, logAll (a "nope" fails the call)
                        let i = match names.iter().position(|&q| q == cat) {
                            Some(0) => Some(0),
                            Some(1) => Some(2),
                            Some(2) => Some(3),
                            _ => None,
                        };
                        if let Some(i) = i {
                            self.cats[i] = on != 0;
                        }
                    }
                }
            }
            2 | 3 | 100 => {
                let normal = op == 100 || self.rng.chance(0.7);
                let r = &mut self.rng;
                let start = if normal {
                    r.pick(&[0.0, 0.0, 0.1])
                } else {
                    r.pick(EDGE_REALS)
                };
                let stop_def = r.pick(&[0u8, 0, 0, 1, 3]);
                let stop = match normal {
                    true => start + r.pick(&[0.05, 1.0, 10.0]),
                    false => r.pick(EDGE_REALS),
                };
                let tol = if normal { 1e-6 } else { r.pick(EDGE_REALS) };
                let args = format!("tol={tol}, start={start}, stopDefined={stop_def}, stop={stop}");
                let f = a.fmi3EnterInitializationMode;
                self.call(c, "fmi3EnterInitializationMode", args, || unsafe {
                    f(c, 1, tol, start, stop_def, stop)
                });
            }
            4 | 5 => {
                _ = self.no_arg(
                    c,
                    "fmi3ExitInitializationMode",
                    a.fmi3ExitInitializationMode,
                )
            }
            6 => _ = self.no_arg(c, "fmi3Terminate", a.fmi3Terminate),
            7 => _ = self.no_arg(c, "fmi3Reset", a.fmi3Reset),
            8..=10 => {
                let vrs = self.vrs(0);
                let n = self.n_values(&vrs);
                let mut buf = vec![f64::from_bits(0x7ff4_dead_beef_0000); n];
                let (p, vp, nv, f) = (
                    self.ptr(&mut buf),
                    vrs.as_ptr(),
                    vrs.len(),
                    a.fmi3GetFloat64,
                );
                let args = format!("{vrs:?}, nValues={n}");
                let s = self.call(c, "fmi3GetFloat64", args, || unsafe { f(c, vp, nv, p, n) });
                // Parameters echo what was set (checked at fmi3ExitInitializationMode).
                let (mut rest, mut at) = (Vec::new(), 0);
                for v in vrs.iter().map(|&vr| m.var(vr)) {
                    let (len, param) = v.map_or((1, false), |v| (v.len(), v.causality == PARAM));
                    let end = (at + len).min(buf.len());
                    rest.extend(buf[at.min(end)..end].iter().filter(|_| !param));
                    at = end;
                }
                self.finite("fmi3GetFloat64", s, &rest);
            }
            11 | 12 => {
                let vrs = self.vrs(0);
                let n = self.n_values(&vrs);
                let mut vals = self.reals_for(&vrs, n);
                let args = format!("{vrs:?}, {vals:?}");
                let (p, vp, nv, f) = (
                    self.ptr(&mut vals),
                    vrs.as_ptr(),
                    vrs.len(),
                    a.fmi3SetFloat64,
                );
                self.call(c, "fmi3SetFloat64", args, || unsafe { f(c, vp, nv, p, n) });
            }
            13 | 14 => {
                // Int32 or Boolean: one buffer of 8-byte slots serves both.
                let int = op == 13;
                let vrs = self.vrs(if int { 1 } else { 2 });
                let n = self.n_values(&vrs);
                let mut buf: Vec<i32> = match int {
                    true => (0..n).map(|_| self.rng.pick(EDGE_INTS)).collect(),
                    false => (0..n).map(|_| self.rng.pick(&[0, 1, 0x0201, -1])).collect(),
                };
                let (p, vp, nv) = (self.ptr(&mut buf) as *mut c_void, vrs.as_ptr(), vrs.len());
                #[rustfmt::skip]
                let (name, get, set): (_, GetAny, SetAny) = match int {
                    true => ("fmi3GetInt32", a.fmi3GetInt32, a.fmi3SetInt32),
                    false => ("fmi3GetBoolean", a.fmi3GetBoolean, a.fmi3SetBoolean),
                };
                let args = format!("{vrs:?}, {buf:?}");
                if self.rng.chance(0.5) {
                    self.call(c, name, args, || unsafe { get(c, vp, nv, p, n) });
                } else {
                    let name = if int {
                        "fmi3SetInt32"
                    } else {
                        "fmi3SetBoolean"
                    };
                    self.call(c, name, args, || unsafe { set(c, vp, nv, p, n) });
                }
            }
            15 | 16 => self.strings(c),
            17 | 18 => self.wrong_type(c),
            19 => {
                let t = self.rng.below(4);
                let vrs = self.vrs(t);
                let (vp, n) = (vrs.as_ptr(), vrs.len());
                let (mut sizes, mut vals, mut clocks) = (vec![0; n], vec![null(); n], vec![0; n]);
                let (p, sp, cp) = (self.ptr(&mut vals), sizes.as_mut_ptr(), clocks.as_mut_ptr());
                let (gb, gc, args) = (a.fmi3GetBinary, a.fmi3GetClock, format!("{vrs:?}"));
                if self.rng.chance(0.5) {
                    self.call(c, "fmi3GetBinary", args, || unsafe {
                        gb(c, vp, n, sp, p, n)
                    });
                } else {
                    self.call(c, "fmi3GetClock", args, || unsafe { gc(c, vp, n, cp) });
                }
            }
            // Mostly the functions of the instance's interface.
            20..=24 if self.me && self.rng.chance(0.8) => self.model_exchange(c, None),
            36..=44 if !self.me && self.rng.chance(0.8) => self.do_step(c),
            20..=24 => self.do_step(c),
            25 => {
                let vrs = self.vrs(0);
                let orders: Vec<i32> = vrs
                    .iter()
                    .map(|_| self.rng.pick(&[1, 1, 1, 0, 2, -1]))
                    .collect();
                let n = self.n_values(&vrs);
                let mut buf = vec![0.0; n];
                let (p, vp, nv, op) =
                    (self.ptr(&mut buf), vrs.as_ptr(), vrs.len(), orders.as_ptr());
                let (f, args) = (
                    a.fmi3GetOutputDerivatives,
                    format!("{vrs:?}, {orders:?}, n={n}"),
                );
                let s = self.call(c, "fmi3GetOutputDerivatives", args, || unsafe {
                    f(c, vp, nv, op, p, n)
                });
                self.finite("fmi3GetOutputDerivatives", s, &buf);
            }
            26..=30 => self.fmu_states(c, op),
            31 | 32 => self.serialize(c),
            33..=35 => self.deserialize(c),
            36..=44 => self.model_exchange(c, None),
            _ => {
                #[rustfmt::skip]
                let fs: [(&'static str, NoArg); 6] = [
                    ("fmi3EnterConfigurationMode", a.fmi3EnterConfigurationMode),
                    ("fmi3ExitConfigurationMode", a.fmi3ExitConfigurationMode),
                    ("fmi3EnterStepMode", a.fmi3EnterStepMode),
                    ("fmi3EvaluateDiscreteStates", a.fmi3EvaluateDiscreteStates),
                    ("fmi3EnterEventMode", a.fmi3EnterEventMode),
                    ("fmi3EnterContinuousTimeMode", a.fmi3EnterContinuousTimeMode),
                ];
                let (name, f) = fs[self.rng.below(6)];
                if self.no_arg(c, name, f) == S::Ok && fs[..4].iter().any(|g| g.0 == name) {
                    self.fail(format!(
                        "{name} returned fmi3OK: the FMU has no such feature"
                    ));
                }
                let (vr, mut n) = (self.rng.pick(&[m.vars[1].vr, TIME_VR, 7]), 0usize);
                let f = a.fmi3GetNumberOfVariableDependencies;
                let name = "fmi3GetNumberOfVariableDependencies";
                self.call(c, name, format!("{vr}"), || unsafe { f(c, vr, &mut n) });
            }
        }
    }

    fn no_arg(&mut self, c: I, name: &'static str, f: NoArg) -> S {
        self.call(c, name, String::new(), || unsafe { f(c) })
    }

    /// fmi3GetString / fmi3SetString: train names, files, bad strings, nulls.
    fn strings(&mut self, c: I) {
        let (a, vrs) = (self.a, self.vrs(3));
        let (n, vp, nv) = (self.n_values(&vrs), vrs.as_ptr(), vrs.len());
        let bad = CString::new(vec![0xffu8, b'x']).unwrap();
        #[rustfmt::skip]
        let trains = [
            c"HSLM-A1".as_ptr(), c"ICE3-Velaro-E".as_ptr(), c"ice3-velaro-e.toml".as_ptr(),
            c"HSLM-A10".as_ptr(), c"nope".as_ptr(), c"".as_ptr(), c"/dev/zero".as_ptr(),
            bad.as_ptr(), null(),
        ];
        let mut vals: Vec<P8> = (0..n).map(|_| self.rng.pick(&trains)).collect();
        if self.rng.chance(0.5) {
            (0..n).for_each(|i| vals[i] = trains[self.rng.below(4)]);
        }
        let p = self.ptr(&mut vals);
        if self.rng.chance(0.5) {
            let f = a.fmi3GetString;
            let s = self.call(c, "fmi3GetString", format!("{vrs:?}, n={n}"), || unsafe {
                f(c, vp, nv, p, n)
            });
            if s == S::Ok && vals.iter().any(|p| p.is_null()) {
                self.fail("fmi3GetString returned fmi3OK and a null string".into());
            }
            // Every string returned is readable until the next call.
            let total: usize = vals
                .iter()
                .filter(|p| !p.is_null())
                .map(|&p| text(p).len())
                .sum();
            std::hint::black_box(total);
        } else {
            let f = a.fmi3SetString;
            self.call(c, "fmi3SetString", format!("{vrs:?}, n={n}"), || unsafe {
                f(c, vp, nv, p, n)
            });
        }
    }

    /// Getters and setters of the types no model has, on variables of every type.
    fn wrong_type(&mut self, c: I) {
        let a = self.a;
        #[rustfmt::skip]
        let fs: [(&'static str, GetAny, &'static str, SetAny); 8] = [
            ("fmi3GetFloat32", a.fmi3GetFloat32, "fmi3SetFloat32", a.fmi3SetFloat32),
            ("fmi3GetInt8", a.fmi3GetInt8, "fmi3SetInt8", a.fmi3SetInt8),
            ("fmi3GetUInt8", a.fmi3GetUInt8, "fmi3SetUInt8", a.fmi3SetUInt8),
            ("fmi3GetInt16", a.fmi3GetInt16, "fmi3SetInt16", a.fmi3SetInt16),
            ("fmi3GetUInt16", a.fmi3GetUInt16, "fmi3SetUInt16", a.fmi3SetUInt16),
            ("fmi3GetUInt32", a.fmi3GetUInt32, "fmi3SetUInt32", a.fmi3SetUInt32),
            ("fmi3GetInt64", a.fmi3GetInt64, "fmi3SetInt64", a.fmi3SetInt64),
            ("fmi3GetUInt64", a.fmi3GetUInt64, "fmi3SetUInt64", a.fmi3SetUInt64),
        ];
        let t = self.rng.below(4);
        let mut vrs = self.vrs(t);
        if self.rng.chance(0.1) {
            vrs.clear();
        }
        let n = self.n_values(&vrs);
        let mut buf = vec![0u64; n.max(vrs.len())];
        let (g, get, s, set) = fs[self.rng.below(8)];
        let (p, vp, nv) = (self.ptr(&mut buf) as *mut c_void, vrs.as_ptr(), vrs.len());
        let args = format!("{vrs:?}, n={n}");
        let (name, s) = match self.rng.chance(0.5) {
            true => (g, self.call(c, g, args, || unsafe { get(c, vp, nv, p, n) })),
            false => (s, self.call(c, s, args, || unsafe { set(c, vp, nv, p, n) })),
        };
        if s == S::Ok && !vrs.is_empty() {
            self.fail(format!(
                "{name} of {vrs:?} returned fmi3OK: no model has such variables"
            ));
        }
    }

    /// The instance's `time`, through fmi3GetFloat64 (0 if refused).
    fn time(&mut self, c: I) -> f64 {
        let (f, mut t) = (self.a.fmi3GetFloat64, 0.0);
        let s = self.call(c, "fmi3GetFloat64", "[time]".into(), || unsafe {
            f(c, &TIME_VR, 1, &mut t, 1)
        });
        if s == S::Ok {
            t
        } else {
            0.0
        }
    }

    fn do_step(&mut self, c: I) {
        let normal = self.rng.chance(0.75);
        let now = self.time(c);
        let r = &mut self.rng;
        let t = match normal {
            true => now,
            false => r.pick(&[now + 1e-3, now - 1e-3, -1.0, f64::NAN, 1e300, 0.0, now]),
        };
        let h = if normal {
            r.pick(&[1e-3, 5e-3, 0.01, 0.05])
        } else {
            r.pick(EDGE_REALS)
        };
        let (mut fl, mut last, nulls, no_set) =
            ([7u8; 3], f64::NAN, r.chance(0.05), r.pick(&[0, 1]));
        let p = fl.as_mut_ptr();
        let (pe, f) = (if nulls { null_mut() } else { p }, self.a.fmi3DoStep);
        let s = self.call(
            c,
            "fmi3DoStep",
            format!("t={t}, h={h}, null flag={nulls}"),
            || unsafe { f(c, t, h, no_set, pe, p.add(1), p.add(2), &mut last) },
        );
        if s == S::Ok && (last != t + h || fl != [0; 3]) {
            self.fail(format!(
                "fmi3DoStep({t}, {h}) OK: lastSuccessfulTime {last}, flags {fl:?}"
            ));
        }
    }

    /// A live FMU state, or null (also when there is none).
    fn some_state(&mut self) -> I {
        match self.states.is_empty() || self.rng.chance(0.05) {
            true => null_mut(),
            false => self.states[self.rng.below(self.states.len())],
        }
    }

    /// fmi3GetFMUState (new or overwriting), fmi3SetFMUState, fmi3FreeFMUState.
    fn fmu_states(&mut self, c: I, op: usize) {
        let a = self.a;
        let mut slot = self.some_state();
        let orig = slot;
        let (live, null_slot) = (!slot.is_null(), self.rng.chance(0.05));
        let p: *mut I = if null_slot { null_mut() } else { &mut slot };
        let args = format!("live={live}, null slot={null_slot}");
        match op {
            26 | 27 => {
                let f = a.fmi3GetFMUState;
                let s = self.call(c, "fmi3GetFMUState", args, || unsafe { f(c, p) });
                if s == S::Ok && !live && !null_slot {
                    self.states.push(slot);
                }
            }
            28 | 29 => {
                let f = a.fmi3SetFMUState;
                self.call(c, "fmi3SetFMUState", args, || unsafe { f(c, slot) });
            }
            _ => {
                let f = a.fmi3FreeFMUState;
                let s = self.call(c, "fmi3FreeFMUState", args, || unsafe { f(c, p) });
                if s == S::Ok && live && !null_slot {
                    self.states.retain(|&x| x != orig);
                    if !slot.is_null() {
                        self.fail("fmi3FreeFMUState left *FMUState non-null".into());
                    }
                }
            }
        }
    }

    fn serialize(&mut self, c: I) {
        let (a, st, mut size) = (self.a, self.some_state(), 0usize);
        let f = a.fmi3SerializedFMUStateSize;
        let args = format!("null={}", st.is_null());
        let s = self.call(c, "fmi3SerializedFMUStateSize", args, || unsafe {
            f(c, st, &mut size)
        });
        if s != S::Ok {
            return;
        }
        let n = self
            .rng
            .pick(&[size, size, size, size.saturating_sub(1), size + 1]);
        let mut buf = vec![0u8; n];
        let (p, f) = (self.ptr(&mut buf), a.fmi3SerializeFMUState);
        let args = format!("size={n} of {size}");
        if self.call(c, "fmi3SerializeFMUState", args, || unsafe {
            f(c, st, p, n)
        }) == S::Ok
        {
            self.blobs.push(buf);
        }
    }

    /// fmi3DeserializeFMUState of this model's bytes (unmodified or mutated) or another's.
    fn deserialize(&mut self, c: I) {
        let (refs, k, r) = (references(), self.k, &mut self.rng);
        let (mut bytes, mut pristine, mut foreign) = match r.below(4) {
            0 if !self.blobs.is_empty() => {
                (self.blobs[r.below(self.blobs.len())].clone(), true, false)
            }
            1 => (
                refs[(k + 1 + r.below(3)) % 4].blobs[r.below(2)].clone(),
                false,
                true,
            ),
            _ => (refs[k].blobs[r.below(2)].clone(), true, false),
        };
        let what = match r.below(8) {
            0 if !bytes.is_empty() => {
                bytes.truncate(r.below(bytes.len()));
                "truncated"
            }
            1 if !bytes.is_empty() => {
                let i = r.below(bytes.len());
                bytes[i] ^= 1 << r.below(8);
                "bit-flipped"
            }
            2 => {
                bytes.extend([0u8, 1, 2]);
                "padded"
            }
            3 => {
                bytes = (0..r.below(300)).map(|_| r.next() as u8).collect();
                "random"
            }
            _ => "unmodified",
        };
        if what != "unmodified" {
            (pristine, foreign) = (false, false);
        }
        let (mut slot, n) = (null_mut(), bytes.len());
        let p = if r.chance(0.05) {
            null()
        } else {
            bytes.as_ptr()
        };
        let (f, args) = (
            self.a.fmi3DeserializeFMUState,
            format!("{what}, foreign={foreign}, {n} bytes"),
        );
        let s = self.call(c, "fmi3DeserializeFMUState", args, || unsafe {
            f(c, p, n, &mut slot)
        });
        let honest = !c.is_null() && !p.is_null() && !self.me;
        if honest && foreign && s == S::Ok {
            self.fail("fmi3DeserializeFMUState accepted another model's state".into());
        }
        if honest && pristine && s != S::Ok {
            self.fail("fmi3DeserializeFMUState refused an unmodified state of this model".into());
        }
        if s == S::Ok {
            self.states.push(slot);
        }
    }

    /// A Model Exchange call (`sub`: which one, else random): 7 is an event update, 11
    /// entering Continuous-Time Mode.
    fn model_exchange(&mut self, c: I, sub: Option<usize>) {
        let (a, m, r) = (self.a, self.m, &mut self.rng);
        let nx = m.nx;
        let n = r.pick(&[nx, nx, nx, nx, nx, nx + 1, nx.saturating_sub(1), 0]);
        let mut buf = vec![0.0; n];
        let sub = sub.unwrap_or_else(|| r.below(13));
        let p = self.ptr(&mut buf);
        let args = format!("n={n} of {nx}");
        match sub {
            0 => {
                let r = &mut self.rng;
                let t = if r.chance(0.6) {
                    r.uniform(0.0, 2.0)
                } else {
                    r.pick(EDGE_REALS)
                };
                let f = a.fmi3SetTime;
                self.call(c, "fmi3SetTime", format!("{t}"), || unsafe { f(c, t) });
            }
            1 | 2 => {
                for (i, slot) in buf.iter_mut().enumerate() {
                    *slot = self.x.get(i).unwrap_or(&0.0) + 1e-4 * self.rng.uniform(-1.0, 1.0);
                }
                // Now and then one edge value among them.
                if n > 0 && self.rng.chance(0.3) {
                    buf[self.rng.below(n)] = self.rng.pick(EDGE_REALS);
                }
                let f = a.fmi3SetContinuousStates;
                self.call(c, "fmi3SetContinuousStates", args, || unsafe { f(c, p, n) });
            }
            3..=6 => {
                #[rustfmt::skip]
                let fs: [(&'static str, Arr); 4] = [
                    ("fmi3GetContinuousStates", a.fmi3GetContinuousStates),
                    ("fmi3GetContinuousStateDerivatives", a.fmi3GetContinuousStateDerivatives),
                    ("fmi3GetNominalsOfContinuousStates", a.fmi3GetNominalsOfContinuousStates),
                    ("fmi3GetEventIndicators", a.fmi3GetEventIndicators),
                ];
                let (name, f) = fs[sub - 3];
                let s = self.call(c, name, args, || unsafe { f(c, p, n) });
                self.finite(name, s, &buf);
                if s == S::Ok && sub == 3 {
                    self.x = buf.clone();
                }
                if s == S::Ok && sub == 5 && buf.iter().any(|&x| x <= 0.0) {
                    self.fail("fmi3GetNominalsOfContinuousStates gave a nominal <= 0".into());
                }
            }
            7 => {
                let (mut f, mut next, nulls) = ([9u8; 5], f64::NAN, self.rng.chance(0.1));
                let args = format!("nulls={nulls}");
                let s = match nulls {
                    true => self.call(c, "fmi3UpdateDiscreteStates", args, || unsafe {
                        let p = f.as_mut_ptr();
                        (a.fmi3UpdateDiscreteStates)(c, null_mut(), p, p, p, p, &mut next)
                    }),
                    false => self.call(c, "fmi3UpdateDiscreteStates", args, || unsafe {
                        update(a, c, &mut f, &mut next)
                    }),
                };
                if s == S::Ok && f[4] != 0 && !next.is_finite() {
                    self.fail(format!(
                        "fmi3UpdateDiscreteStates OK with nextEventTime {next}"
                    ));
                }
            }
            8 => {
                let (mut e, mut t, null_e) = (9u8, 9u8, self.rng.chance(0.1));
                let pe: *mut u8 = if null_e { null_mut() } else { &mut e };
                let f = a.fmi3CompletedIntegratorStep;
                let args = format!("null={null_e}");
                self.call(c, "fmi3CompletedIntegratorStep", args, || unsafe {
                    f(c, 1, pe, &mut t)
                });
            }
            9 => {
                let (f, g, mut k) = (
                    a.fmi3GetNumberOfContinuousStates,
                    a.fmi3GetNumberOfEventIndicators,
                    0,
                );
                let s = self.call(
                    c,
                    "fmi3GetNumberOfContinuousStates",
                    String::new(),
                    || unsafe { f(c, &mut k) },
                );
                if s == S::Ok && k != nx {
                    self.fail(format!(
                        "fmi3GetNumberOfContinuousStates gave {k}, not {nx}"
                    ));
                }
                let name = "fmi3GetNumberOfEventIndicators";
                self.call(c, name, String::new(), || unsafe { g(c, &mut k) });
            }
            10 => self.directional_derivative(c),
            11 => {
                _ = self.no_arg(
                    c,
                    "fmi3EnterContinuousTimeMode",
                    a.fmi3EnterContinuousTimeMode,
                )
            }
            _ => _ = self.no_arg(c, "fmi3EnterEventMode", a.fmi3EnterEventMode),
        };
    }

    /// Directional (or, now and then, adjoint) derivatives of derivatives and (array) outputs
    /// by states, with seeds and sensitivities of every length.
    fn directional_derivative(&mut self, c: I) {
        let (a, m, r) = (self.a, self.m, &mut self.rng);
        let pool_u: Vec<u32> = m.derivatives.iter().chain(&m.outputs).copied().collect();
        let pick = |r: &mut Rng, pool: &[u32], k: &[usize]| -> Vec<u32> {
            let stray = [TIME_VR, m.vars[1].vr, u32::MAX];
            let mut one = || {
                if pool.is_empty() || r.chance(0.1) {
                    r.pick(&stray)
                } else {
                    r.pick(pool)
                }
            };
            (0..k[0]).map(|_| one()).collect()
        };
        let k = [r.pick(&[1, 2, 3]), r.pick(&[1, 1, 2])];
        let (unknowns, knowns) = (pick(r, &pool_u, &k[..1]), pick(r, &m.states, &k[1..]));
        let ns = self.n_values(&knowns);
        let r = &mut self.rng;
        let edge = |r: &mut Rng| {
            if r.chance(0.1) {
                r.pick(EDGE_REALS)
            } else {
                r.uniform(-1.0, 1.0)
            }
        };
        let seed: Vec<f64> = (0..ns).map(|_| edge(r)).collect();
        let nsens = self.n_values(&unknowns);
        let mut sens = vec![0.0; nsens];
        let (ps, adjoint) = (self.ptr(&mut sens), self.rng.chance(0.1));
        #[rustfmt::skip]
        let (name, f) = match adjoint {
            true => ("fmi3GetAdjointDerivative", a.fmi3GetAdjointDerivative),
            false => ("fmi3GetDirectionalDerivative", a.fmi3GetDirectionalDerivative),
        };
        let (up, nu, kp, nk, sp) = (
            unknowns.as_ptr(),
            unknowns.len(),
            knowns.as_ptr(),
            knowns.len(),
            seed.as_ptr(),
        );
        let args = format!("{unknowns:?} by {knowns:?}, seed {seed:?}, n={nsens}");
        let s = self.call(c, name, args, || unsafe {
            f(c, up, nu, kp, nk, sp, ns, ps, nsens)
        });
        self.finite(name, s, &sens);
    }

    /// One sequence, then the reset check.
    fn sequence(&mut self) {
        self.log.0.lock().unwrap().clear();
        self.instantiate(true);
        // Most sequences start initialized, so that the deep paths are reached.
        if self.rng.chance(0.8) {
            self.op(100);
            self.op(4);
            if self.me {
                self.model_exchange(self.c, Some(7));
                self.model_exchange(self.c, Some(11));
            }
        }
        for _ in 0..5 + self.rng.below(60) {
            self.step();
        }
        if self.c.is_null() {
            self.instantiate(true);
        }
        let s = self.no_arg(self.c, "fmi3Reset", self.a.fmi3Reset);
        if s != S::Ok {
            self.fail(format!("final fmi3Reset returned {s:?}"));
        } else {
            CALL_STARTED_MS.store(now_ms(), Ordering::SeqCst);
            let r = &references()[self.k];
            let (run, reference) = match self.me {
                true => (
                    normal_me_run(self.a, self.c, self.m),
                    r.me_run.as_ref().unwrap(),
                ),
                false => (normal_run(self.a, self.c, self.m), &r.run),
            };
            CALL_STARTED_MS.store(0, Ordering::SeqCst);
            match run {
                Ok(out) if out == *reference => {
                    let s = unsafe { (self.a.fmi3Reset)(self.c) };
                    // The pool keeps instances with every category on (reset keeps them).
                    let all =
                        unsafe { (self.a.fmi3SetDebugLogging)(self.c, 1, 0, std::ptr::null()) };
                    if all == S::Ok {
                        self.cats = [true; 4];
                    }
                    if self.normal && s == S::Ok && all == S::Ok {
                        self.free_states();
                        POOL.lock()
                            .unwrap()
                            .push((self.k, self.me, self.c as usize));
                        self.c = null_mut();
                    }
                }
                Ok(_) => {
                    self.fail("after fmi3Reset a normal run differs from a fresh instance's".into())
                }
                Err(e) => self.fail(format!("after fmi3Reset a normal run failed: {e}")),
            }
        }
        self.free_instance();
        STATS.lock().unwrap().sequences[self.k] += 1;
    }
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn random_fmi3_call_sequences_keep_every_invariant() {
    start_watchdog();
    for (m, r) in models().iter().zip(references()) {
        assert!(
            !r.run.is_empty() && r.me_run.is_some() == (m.nx > 0),
            "{:?}",
            m.kind
        );
    }
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    let base = env_or("VBI_FUZZ_SEED", now.map_or(1, |d| d.as_nanos() as u64));
    let only: Option<u64> = std::env::var("VBI_FUZZ_CASE")
        .ok()
        .and_then(|s| s.parse().ok());
    let budget = Duration::from_secs_f64(env_or("VBI_FUZZ_SECONDS", 10.0f64).max(0.0));
    let min_cases: u64 = env_or("VBI_FUZZ_MIN_CASES", 300);
    println!("fuzz3: base seed {base}, budget {budget:?}, at least {min_cases} cases (VBI_FUZZ_SEED={base} reproduces)");
    let (t0, mut case, mut failures) = (Instant::now(), only.unwrap_or(0), Vec::new());
    loop {
        let seed = base ^ case.wrapping_mul(0x2545_f491_4f6c_dd1d);
        let mut d = Driver::new(seed, (case % 4) as usize, only.is_some());
        d.sequence();
        let replay = format!("case {case} (VBI_FUZZ_SEED={base} VBI_FUZZ_CASE={case})");
        failures.extend(d.failures.drain(..).map(|f| format!("{replay}: {f}")));
        let done = t0.elapsed() >= budget && case + 1 >= min_cases;
        if only.is_some() || failures.len() >= 3 || done {
            break;
        }
        case += 1;
    }
    let (secs, st) = (t0.elapsed().as_secs_f64(), STATS.lock().unwrap());
    let (b, n) = (st.by_status, st.sequences.iter().sum::<u64>());
    let calls: u64 = st.calls.values().sum();
    println!("fuzz3: {n} sequences ({:?} per model), {calls} calls in {secs:.1} s; ok {} warning {} discard {} error {} fatal {}", st.sequences, b[0], b[1], b[2], b[3], b[4]);
    println!("fuzz3: calls per function: {:?}", st.calls);
    let ok = |k: usize, f: &'static str| st.ok.get(&(k, f)).copied().unwrap_or(0);
    #[rustfmt::skip]
    let deep = [
        "fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64", "fmi3SetFMUState", "fmi3Terminate",
        "fmi3DeserializeFMUState", "fmi3SetString", "fmi3GetString", "fmi3GetInt32",
        "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives", "fmi3UpdateDiscreteStates",
        "fmi3GetDirectionalDerivative", "fmi3CompletedIntegratorStep",
    ];
    for (k, m) in models().iter().enumerate() {
        let counts: Vec<String> = deep
            .iter()
            .map(|f| format!("{} {}", &f[4..], ok(k, f)))
            .collect();
        println!(
            "fuzz3: {:<13} fmi3OK: {}",
            m.kind.identifier(),
            counts.join(", ")
        );
    }
    assert!(
        failures.is_empty(),
        "{} failure(s):\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    // The deep paths were reached: the invariants were not checked vacuously.
    for (k, m) in models()
        .iter()
        .enumerate()
        .filter(|(k, _)| st.sequences[*k] >= 100)
    {
        let train = m.kind == ModelKind::TrainBridge;
        for f in deep
            .iter()
            .enumerate()
            .filter(|(i, _)| *i < 6 || (*i < 9 && train) || (*i >= 9 && m.nx > 0))
        {
            assert!(
                ok(k, f.1) > 0,
                "{:?}: no fmi3OK {} in {} sequences",
                m.kind,
                f.1,
                st.sequences[k]
            );
        }
    }
}
