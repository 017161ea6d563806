//! Call-sequence fuzzing of the C API through the loaded shared library, for each of the
//! models the library serves (`VehicleBridge`, `Bridge`, `Vehicle2DOF`, `TrainBridge`, chosen
//! by the GUID).
//!
//! A seeded random driver (no nightly, no extra dependency) picks a model per sequence (case
//! number modulo the number of models), instantiates it with its GUID and calls every fmi2 function in random
//! order with random arguments drawn from that model's variable table: parameters, inputs
//! (the halves), outputs, unknown value references; null pointers, `nvr` 0 and `usize::MAX`
//! (the latter always with null pointers: a huge length with a small buffer would be undefined
//! behaviour of the caller, not a bug of the FMU), NaN/±inf/negative values, input and output
//! derivatives of orders 0, 1, 2 and −1, zero/negative/NaN/huge step sizes, wrong
//! communication points, calls out of sequence, and serialized FMU states that are truncated,
//! bit-flipped, padded, random, decoded, mutated and re-encoded with a valid checksum
//! (structure-aware), or serialized by another of the models (in memory or as bytes); Strings
//! (TrainBridge's `train.name`): built-in names, train files in its resources and by path,
//! files that are not train files (`/dev/zero`, a directory), unknown names, empty, null and
//! non-UTF-8 strings, and the strings `fmi2GetString` returned read back before the next call.
//! Invariants checked after every call:
//!
//! - no crash, no hang (a watchdog aborts with the call trace if one call takes > 60 s), no
//!   `fmi2Fatal` (that would be a caught panic);
//! - every call that does not return `fmi2OK` on a live instance has logged a message with that
//!   status, naming the function;
//! - an `fmi2OK` `fmi2GetReal` of outputs (and of the halves' inputs) and an `fmi2OK`
//!   `fmi2GetRealOutputDerivatives` give finite numbers; an `fmi2OK` `fmi2DoStep(t, h)` leaves
//!   `fmi2LastSuccessfulTime` exactly `t + h`;
//! - a state serialized by another model is refused (`fmi2DeSerializeFMUstate`,
//!   `fmi2SetFMUstate`) with a logged error; an unmodified state serialized by this model is
//!   accepted (unless the call is out of sequence);
//! - at the end of each sequence `fmi2Reset` succeeds and a normal run of that model afterwards
//!   (Bridge: three loads, two of them set and moved along the beam each step, one with its
//!   derivative, the other's speed inferred; Vehicle2DOF: rail inputs set each step) gives outputs bit-identical to those
//!   of a fresh instance of the model.
//!
//! Budget: `VBI_FUZZ_SECONDS` (default 10; `make test` 5, `make soak` 60; `CI` does not change
//! it) for all models together (they take turns: case `n` fuzzes `ModelKind::ALL[n % 4]`),
//! but at least `VBI_FUZZ_MIN_CASES` cases (default 0; `make test` 900, `make soak` 0), so
//! that a short run covers the same cases `0..VBI_FUZZ_MIN_CASES` on any machine: with a fixed
//! `VBI_FUZZ_SEED` that prefix is deterministic, and the same cases open the longer runs with
//! that seed. `VBI_FUZZ_SEED` fixes
//! the base seed (printed at the start), `VBI_FUZZ_CASE` replays one sequence with its trace
//! printed, `VBI_FUZZ_KIND` (`VehicleBridge`, `Bridge`, `Vehicle2DOF`, `TrainBridge`) runs only that
//! model's cases. Run by hand with e.g.
//! `VBI_FUZZ_SECONDS=600 cargo test --test fuzz_api -- --nocapture`.

mod common;

use common::rng::Rng;

use common::{api, guid_of, output_vrs, Api, Fmi2CallbackFunctions, Fmi2Component};
use common::{Fmi2FmuState, Fmi2Status, Log, ModelKind};
use std::ffi::{c_char, c_int, CString};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, Once, OnceLock};
use std::time::{Duration, Instant};
use vbi::fmi2::instance::MAX_WORK_ENV;
use vbi::fmi2::machine::Mode;
use vbi::fmi2::model::Causality;
use vbi::fmi2::state::{self, SavedState};
use vbi::models::bridge::{BridgeState, PreviousPoint, Var as BridgeVar};
use vbi::models::train_bridge::{SavedVehicle, TrainBridgeState};
use vbi::models::vehicle2dof::{Var as VehicleVar, Vehicle2DofState};
use vbi::models::vehicle_bridge::VehicleBridgeState;
use vbi::physics::beam::{BeamState, LoadInput};
use vbi::physics::vehicle::{RailInput, VehicleState};
use vbi::physics::{ParamId, ParamKind, Params};

/// Work limit per call for this test binary (internal steps × (modes + 2)): every call returns
/// within a fraction of a second even in a debug build, yet ordinary steps are accepted.
const FUZZ_MAX_WORK: &str = "3e5";

fn setup_env() -> &'static Api {
    static ONCE: Once = Once::new();
    // Set before the library is loaded and before any thread of ours reads the environment.
    ONCE.call_once(|| std::env::set_var(MAX_WORK_ENV, FUZZ_MAX_WORK));
    api()
}

const EDGE_REALS: &[f64] = &[
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -1.0,
    -0.0,
    0.0,
    5e-324,
    1e-300,
    1e-9,
    1e-3,
    0.5,
    1.0,
    2.0,
    1e3,
    1e300,
    f64::MAX,
    f64::MIN,
];
const EDGE_INTS: &[c_int] = &[c_int::MIN, -1, 0, 1, 2, 5, 50, 1000, 1001, c_int::MAX];
const EDGE_BOOLS: &[c_int] = &[0, 1, 2, -1, c_int::MAX];
const STATUS_KINDS: &[c_int] = &[0, 1, 2, 3, 4, -1, 99, c_int::MIN];
/// Derivative orders: the supported one (1) most often.
const ORDERS: &[c_int] = &[1, 1, 1, 1, 1, 0, 2, -1];

// ----- the models -----

/// The driver's name for a variable's FMI type.
fn param_kind(t: vbi::fmi2::model::VarType) -> ParamKind {
    use vbi::fmi2::model::VarType;
    match t {
        VarType::Real => ParamKind::Real,
        VarType::Integer => ParamKind::Integer,
        VarType::Boolean => ParamKind::Boolean,
        VarType::String => unreachable!("Strings are kept apart (Model::strings)"),
    }
}

fn kind_index(kind: ModelKind) -> usize {
    ModelKind::ALL.iter().position(|&k| k == kind).unwrap()
}

/// What the driver knows about one model: its value references by role, from its table.
struct Model {
    kind: ModelKind,
    guid: CString,
    /// `(vr, type, parameter)`; the parameter is `None` for `loads.count`.
    params: Vec<(u32, ParamKind, Option<ParamId>)>,
    inputs: Vec<u32>,
    outputs: Vec<u32>,
    /// String parameters.
    strings: Vec<u32>,
    /// Model Exchange: the continuous states and their derivatives (empty for the halves).
    states: Vec<u32>,
    derivatives: Vec<u32>,
    /// Value references that are not in the table.
    unknown: Vec<u32>,
}

impl Model {
    fn build(kind: ModelKind) -> Model {
        let (mut params, mut inputs, mut outputs) = (Vec::new(), Vec::new(), Vec::new());
        let mut strings = Vec::new();
        let (mut states, mut derivatives) = (Vec::new(), Vec::new());
        for v in kind.table() {
            match v.causality {
                _ if v.kind == vbi::fmi2::model::VarType::String => strings.push(v.vr),
                Causality::Parameter | Causality::CalculatedParameter => {
                    params.push((v.vr, param_kind(v.kind), ParamId::from_name(&v.name).ok()))
                }
                Causality::Input => inputs.push(v.vr),
                Causality::Output => outputs.push(v.vr),
                Causality::Local if v.derivative.is_some() => derivatives.push(v.vr),
                Causality::Local => states.push(v.vr),
            }
        }
        let known: Vec<u32> = params
            .iter()
            .map(|p| p.0)
            .chain(inputs.iter().copied())
            .chain(outputs.iter().copied())
            .chain(strings.iter().copied())
            .chain(states.iter().copied())
            .chain(derivatives.iter().copied())
            .collect();
        let n = ParamId::ALL.len() as u32;
        let o = 1000 + output_vrs().len() as u32;
        let unknown: Vec<u32> = (0..n + 2)
            .chain([
                99, 100, 101, 102, 103, 999, 1005, 1007, 1008, 1023, 1024, 1099, 1100, 1102, 1103,
                2063, 2064, 2127, 2128, 3000, 3023, 3024, 3063, 3064, 3191, 3192, 4000, 4031, 4032,
            ])
            .chain([
                o,
                o + 1,
                1999,
                2003,
                2004,
                2015,
                2016,
                5000,
                u32::MAX,
                u32::MAX - 1,
            ])
            .filter(|vr| !known.contains(vr))
            .collect();
        Model {
            kind,
            guid: guid_of(kind),
            params,
            inputs,
            outputs,
            strings,
            states,
            derivatives,
            unknown,
        }
    }

    /// `numberOfContinuousStates` (0: Co-Simulation only).
    fn nx(&self) -> usize {
        self.states.len()
    }

    fn param(&self, vr: u32) -> Option<ParamId> {
        self.params.iter().find(|p| p.0 == vr).and_then(|p| p.2)
    }

    fn is_part(&self) -> bool {
        self.kind.has_inputs()
    }
}

/// The parameters inside a decoded state of any of the models.
fn params_mut(snap: &mut SavedState) -> Option<&mut Params> {
    let m = &mut snap.model;
    if m.is::<VehicleBridgeState>() {
        return m
            .downcast_mut::<VehicleBridgeState>()
            .map(|s| &mut s.params);
    }
    if m.is::<BridgeState>() {
        return m.downcast_mut::<BridgeState>().map(|s| &mut s.params);
    }
    if m.is::<TrainBridgeState>() {
        return m.downcast_mut::<TrainBridgeState>().map(|s| &mut s.params);
    }
    m.downcast_mut::<Vehicle2DofState>().map(|s| &mut s.params)
}

fn models() -> &'static [Model] {
    static M: OnceLock<Vec<Model>> = OnceLock::new();
    M.get_or_init(|| ModelKind::ALL.into_iter().map(Model::build).collect())
}

fn model(kind: ModelKind) -> &'static Model {
    &models()[kind_index(kind)]
}

// ----- the watchdog -----

static CALL_STARTED_MS: AtomicU64 = AtomicU64::new(0);
static CURRENT: Mutex<String> = Mutex::new(String::new());
const HANG_SECONDS: u64 = 60;

fn now_ms() -> u64 {
    static T0: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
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
                let _ = writeln!(
                    std::io::stderr(),
                    "HANG: one call took more than {HANG_SECONDS} s. Trace:\n{trace}"
                );
                std::process::abort();
            }
        });
    });
}

// ----- the normal run and the references -----

/// Bridge's normal run: load speed and spacing [m/s, m]; the loads' forces [N].
const RUN_SPEED: f64 = 55.6;
const RUN_GAP: f64 = 12.6;
const RUN_FORCES: [f64; 2] = [1.5e5, 1.2e5];
const RUN_STEPS: usize = 20;
const RUN_H: f64 = 0.005;

/// The inputs of the normal run at time `t`: `(vrs, values, derivative vrs, derivatives)`.
/// Bridge: `loads.count` is 3 and load 3 keeps its start values (off the beam), so a reset
/// that forgot an input would show. Vehicle2DOF: `rail[2].velocity` keeps its start value.
fn run_inputs(kind: ModelKind, t: f64) -> (Vec<u32>, Vec<f64>, Vec<u32>, Vec<f64>) {
    match kind {
        ModelKind::Bridge => {
            let x1 = 10.0 + RUN_SPEED * t;
            (
                vec![
                    BridgeVar::LoadPosition(0).vr(),
                    BridgeVar::LoadForce(0).vr(),
                    BridgeVar::LoadPosition(1).vr(),
                    BridgeVar::LoadForce(1).vr(),
                ],
                // Load 2 enters the span at t ≈ 0.047 s, within the run. Only load 1's
                // derivative is passed: load 2's speed is inferred, so a reset that kept a
                // derivative flag or the previous point would show.
                vec![x1, RUN_FORCES[0], x1 - RUN_GAP, RUN_FORCES[1]],
                vec![BridgeVar::LoadPosition(0).vr()],
                vec![RUN_SPEED],
            )
        }
        ModelKind::Vehicle2DOF => {
            let w = 2.0 * std::f64::consts::PI * 5.0;
            let (r1, r1_dot) = (1e-3 * (w * t).sin(), 1e-3 * w * (w * t).cos());
            let (r2, r2_dot) = (5e-4 * (w * t + 1.0).sin(), 5e-4 * w * (w * t + 1.0).cos());
            (
                vec![
                    VehicleVar::RailDeflection(0).vr(),
                    VehicleVar::RailVelocity(0).vr(),
                    VehicleVar::RailDeflection(1).vr(),
                ],
                vec![r1, r1_dot, r2],
                vec![
                    VehicleVar::RailDeflection(0).vr(),
                    VehicleVar::RailDeflection(1).vr(),
                ],
                vec![r1_dot, r2_dot],
            )
        }
        ModelKind::VehicleBridge | ModelKind::TrainBridge => (vec![], vec![], vec![], vec![]),
    }
}

fn set_run_inputs(api: &Api, c: Fmi2Component, kind: ModelKind, t: f64) -> Result<(), String> {
    let (vrs, vals, dvrs, ders) = run_inputs(kind, t);
    if vrs.is_empty() {
        return Ok(());
    }
    let s = unsafe { (api.fmi2SetReal)(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) };
    if s != Fmi2Status::Ok {
        return Err(format!("SetReal inputs at {t} {s:?}"));
    }
    let orders = vec![1 as c_int; dvrs.len()];
    let s = unsafe {
        (api.fmi2SetRealInputDerivatives)(
            c,
            dvrs.as_ptr(),
            dvrs.len(),
            orders.as_ptr(),
            ders.as_ptr(),
        )
    };
    if s != Fmi2Status::Ok {
        return Err(format!("SetRealInputDerivatives at {t} {s:?}"));
    }
    Ok(())
}

/// What a normal run of `kind` gives: the outputs (and, for the halves, the inputs and the
/// order-1 output derivatives) after each of 20 steps of 5 ms, bit patterns.
fn normal_run(api: &Api, c: Fmi2Component, kind: ModelKind) -> Result<Vec<u64>, String> {
    let m = model(kind);
    unsafe {
        let s = (api.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0);
        if s != Fmi2Status::Ok {
            return Err(format!("SetupExperiment {s:?}"));
        }
        let s = (api.fmi2EnterInitializationMode)(c);
        if s != Fmi2Status::Ok {
            return Err(format!("EnterInitializationMode {s:?}"));
        }
        if kind == ModelKind::Bridge {
            let vrc = [BridgeVar::LoadsCount.vr()];
            let s = (api.fmi2SetInteger)(c, vrc.as_ptr(), 1, [3 as c_int].as_ptr());
            if s != Fmi2Status::Ok {
                return Err(format!("SetInteger loads.count {s:?}"));
            }
        }
        set_run_inputs(api, c, kind, 0.0)?;
        let s = (api.fmi2ExitInitializationMode)(c);
        if s != Fmi2Status::Ok {
            return Err(format!("ExitInitializationMode {s:?}"));
        }
        let vrs: Vec<u32> = m.outputs.iter().chain(&m.inputs).copied().collect();
        // Every output has an order-1 derivative except Bridge's a_mid.
        let dvrs: Vec<u32> = m
            .outputs
            .iter()
            .copied()
            .filter(|&v| !(kind == ModelKind::Bridge && v == BridgeVar::AMid.vr()))
            .collect();
        let mut out = Vec::new();
        for i in 0..RUN_STEPS {
            let t = i as f64 * RUN_H;
            if i > 0 {
                set_run_inputs(api, c, kind, t)?;
            }
            let s = (api.fmi2DoStep)(c, t, RUN_H, 1);
            if s != Fmi2Status::Ok {
                return Err(format!("DoStep {i} {s:?}"));
            }
            let mut v = vec![0.0; vrs.len()];
            let s = (api.fmi2GetReal)(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr());
            if s != Fmi2Status::Ok {
                return Err(format!("GetReal {s:?}"));
            }
            out.extend(v.iter().map(|x| x.to_bits()));
            if m.is_part() {
                let orders = vec![1 as c_int; dvrs.len()];
                let mut d = vec![0.0; dvrs.len()];
                let s = (api.fmi2GetRealOutputDerivatives)(
                    c,
                    dvrs.as_ptr(),
                    dvrs.len(),
                    orders.as_ptr(),
                    d.as_mut_ptr(),
                );
                if s != Fmi2Status::Ok {
                    return Err(format!("GetRealOutputDerivatives {s:?}"));
                }
                out.extend(d.iter().map(|x| x.to_bits()));
            }
        }
        Ok(out)
    }
}

/// A normal Model Exchange run (models with states): initialization, the event update,
/// explicit Euler steps through the ME calls with an event update at every time event, the
/// states, derivatives and outputs as bit patterns.
fn normal_me_run(api: &Api, c: Fmi2Component, kind: ModelKind) -> Result<Vec<u64>, String> {
    let m = model(kind);
    let nx = m.nx();
    let check = |what: &str, s: Fmi2Status| {
        if s == Fmi2Status::Ok {
            Ok(())
        } else {
            Err(format!("{what} {s:?}"))
        }
    };
    unsafe {
        check(
            "SetupExperiment",
            (api.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0),
        )?;
        check(
            "EnterInitializationMode",
            (api.fmi2EnterInitializationMode)(c),
        )?;
        check(
            "ExitInitializationMode",
            (api.fmi2ExitInitializationMode)(c),
        )?;
        let mut info = std::mem::zeroed::<vbi::fmi2::types::Fmi2EventInfo>();
        check(
            "NewDiscreteStates",
            (api.fmi2NewDiscreteStates)(c, &mut info),
        )?;
        check(
            "EnterContinuousTimeMode",
            (api.fmi2EnterContinuousTimeMode)(c),
        )?;
        let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
        let mut v = vec![0.0; m.outputs.len()];
        let mut out = Vec::new();
        let mut t = 0.0;
        let h = 2.0 * RUN_H;
        for _ in 0..RUN_STEPS {
            check(
                "GetContinuousStates",
                (api.fmi2GetContinuousStates)(c, x.as_mut_ptr(), nx),
            )?;
            check(
                "GetDerivatives",
                (api.fmi2GetDerivatives)(c, dx.as_mut_ptr(), nx),
            )?;
            let mut next = t + h;
            let event = info.next_event_time_defined != 0 && info.next_event_time <= next;
            if event {
                next = info.next_event_time;
            }
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += (next - t) * di;
            }
            t = next;
            check("SetTime", (api.fmi2SetTime)(c, t))?;
            check(
                "SetContinuousStates",
                (api.fmi2SetContinuousStates)(c, x.as_ptr(), nx),
            )?;
            if event {
                check("EnterEventMode", (api.fmi2EnterEventMode)(c))?;
                check(
                    "NewDiscreteStates",
                    (api.fmi2NewDiscreteStates)(c, &mut info),
                )?;
                check(
                    "EnterContinuousTimeMode",
                    (api.fmi2EnterContinuousTimeMode)(c),
                )?;
            }
            let s = (api.fmi2GetReal)(c, m.outputs.as_ptr(), m.outputs.len(), v.as_mut_ptr());
            check("GetReal", s)?;
            out.extend(v.iter().chain(&x).chain(&dx).map(|x| x.to_bits()));
        }
        Ok(out)
    }
}

/// The serialized current state of `c`.
fn serialized(api: &Api, c: Fmi2Component) -> Option<Vec<u8>> {
    unsafe {
        let mut st: Fmi2FmuState = null_mut();
        if (api.fmi2GetFMUstate)(c, &mut st) != Fmi2Status::Ok {
            return None;
        }
        let mut size = 0;
        let mut bytes = Vec::new();
        if (api.fmi2SerializedFMUstateSize)(c, st, &mut size) == Fmi2Status::Ok {
            bytes = vec![0u8; size];
            if (api.fmi2SerializeFMUstate)(c, st, bytes.as_mut_ptr() as *mut c_char, size)
                != Fmi2Status::Ok
            {
                bytes.clear();
            }
        }
        (api.fmi2FreeFMUstate)(c, &mut st);
        (!bytes.is_empty()).then_some(bytes)
    }
}

/// A fresh instance's normal run, and states it serialized (instantiated, after the run).
struct Reference {
    run: Vec<u64>,
    /// The normal Model Exchange run (models with states).
    me_run: Option<Vec<u64>>,
    blobs: Vec<Vec<u8>>,
}

fn reference_run(kind: ModelKind) -> Reference {
    let api = setup_env();
    let log = Box::new(Log::default());
    let cb = common::recording_callbacks(&log);
    let g = &model(kind).guid;
    let c = unsafe { (api.fmi2Instantiate)(c"ref".as_ptr(), 1, g.as_ptr(), null(), &cb, 0, 0) };
    assert!(!c.is_null());
    let mut blobs = vec![serialized(api, c).expect("serialize an instantiated state")];
    let run = normal_run(api, c, kind).expect("reference run");
    blobs.push(serialized(api, c).expect("serialize a stepComplete state"));
    unsafe { (api.fmi2FreeInstance)(c) };
    let me_run = (model(kind).nx() > 0).then(|| {
        let c = unsafe { (api.fmi2Instantiate)(c"ref".as_ptr(), 0, g.as_ptr(), null(), &cb, 0, 0) };
        assert!(!c.is_null());
        let run = normal_me_run(api, c, kind).expect("reference Model Exchange run");
        unsafe { (api.fmi2FreeInstance)(c) };
        run
    });
    Reference { run, me_run, blobs }
}

fn references() -> &'static [Reference] {
    static R: OnceLock<Vec<Reference>> = OnceLock::new();
    R.get_or_init(|| ModelKind::ALL.into_iter().map(reference_run).collect())
}

// ----- the driver -----

#[derive(Default)]
struct KindStats {
    sequences: u64,
    calls: u64,
    ok_by_fn: std::collections::BTreeMap<&'static str, u64>,
    foreign_refused: u64,
}

#[derive(Default)]
struct Stats {
    sequences: u64,
    calls: u64,
    by_status: [u64; 7],
    calls_by_fn: std::collections::BTreeMap<&'static str, u64>,
    deepest: std::collections::BTreeMap<&'static str, u64>,
    by_kind: [KindStats; ModelKind::ALL.len()],
}

struct Driver {
    api: &'static Api,
    model: &'static Model,
    log: Box<Log>,
    callbacks: Box<Fmi2CallbackFunctions>,
    no_logger: Box<Fmi2CallbackFunctions>,
    c: Fmi2Component,
    /// The instance was instantiated for Model Exchange.
    me: bool,
    states: Vec<Fmi2FmuState>,
    blobs: Vec<Vec<u8>>,
    rng: Rng,
    trace: Vec<String>,
    failures: Vec<String>,
    verbose: bool,
}

impl Driver {
    fn new(seed: u64, kind: ModelKind, verbose: bool) -> Driver {
        let api = setup_env();
        let log = Box::new(Log::default());
        let callbacks = Box::new(common::recording_callbacks(&log));
        let no_logger = Box::new(Fmi2CallbackFunctions {
            logger: None,
            ..*callbacks
        });
        Driver {
            api,
            model: model(kind),
            log,
            callbacks,
            no_logger,
            c: null_mut(),
            me: false,
            states: Vec::new(),
            blobs: Vec::new(),
            rng: Rng(seed),
            trace: Vec::new(),
            failures: Vec::new(),
            verbose,
        }
    }

    fn kind(&self) -> ModelKind {
        self.model.kind
    }

    fn log_len(&self) -> usize {
        self.log.0.lock().unwrap().len()
    }

    /// The messages logged since `before`.
    fn logged_since(&self, before: usize) -> Vec<String> {
        let entries = self.log.0.lock().unwrap();
        entries[before.min(entries.len())..]
            .iter()
            .map(|e| e.message.clone())
            .collect()
    }

    fn fail(&mut self, what: String) {
        let msg = format!(
            "[{:?}] {what}\n  trace:\n    {}",
            self.kind(),
            self.trace.join("\n    ")
        );
        self.failures.push(msg);
    }

    /// Records one call and checks the status/log invariant.
    fn after(
        &mut self,
        stats: &mut Stats,
        name: &'static str,
        args: String,
        s: Fmi2Status,
        before: usize,
        live: bool,
    ) {
        CALL_STARTED_MS.store(0, Ordering::SeqCst);
        stats.calls += 1;
        stats.by_status[s as usize] += 1;
        *stats.calls_by_fn.entry(name).or_default() += 1;
        let k = &mut stats.by_kind[kind_index(self.kind())];
        k.calls += 1;
        if s == Fmi2Status::Ok {
            *k.ok_by_fn.entry(name).or_default() += 1;
        }
        let line = format!("{name}({args}) -> {s:?}");
        if self.verbose {
            eprintln!("{line}");
        }
        self.trace.push(line);
        if s == Fmi2Status::Fatal {
            self.fail(format!("{name} returned fmi2Fatal (a caught panic)"));
        }
        if s != Fmi2Status::Ok && live {
            let entries = self.log.0.lock().unwrap();
            let logged = entries[before..]
                .iter()
                .any(|e| e.status == s as i32 && e.message.contains(name));
            if !logged {
                let got: Vec<String> = entries[before..]
                    .iter()
                    .map(|e| e.message.clone())
                    .collect();
                drop(entries);
                self.fail(format!(
                    "{name} returned {s:?} without logging why (log: {got:?})"
                ));
            }
        }
    }

    fn begin(&self, name: &str) -> usize {
        if let Ok(mut c) = CURRENT.lock() {
            *c = format!(
                "[{:?}]\n    {}\n    {name}(...)  <- running",
                self.kind(),
                self.trace.join("\n    ")
            );
        }
        CALL_STARTED_MS.store(now_ms(), Ordering::SeqCst);
        self.log_len()
    }

    /// A value of an input of the halves (`rate`: of its derivative), on the model's scale.
    fn input_value(&mut self, vr: u32, rate: bool) -> f64 {
        let second = vr % 2 == 1; // force / rail velocity
        match (self.kind(), second, rate) {
            (ModelKind::Bridge, false, false) => self.rng.in_range(-5.0, 110.0),
            (ModelKind::Bridge, false, true) => self.rng.in_range(-120.0, 120.0),
            (ModelKind::Bridge, true, false) => self.rng.in_range(-2e5, 2e6),
            (ModelKind::Bridge, true, true) => self.rng.in_range(-1e7, 1e7),
            (_, false, false) => self.rng.in_range(-1e-2, 1e-2),
            (_, false, true) | (_, true, false) => self.rng.in_range(-1.0, 1.0),
            (_, true, true) => self.rng.in_range(-100.0, 100.0),
        }
    }

    /// A value for Real parameter `p`: in its range mostly, else an edge case.
    fn param_real(&mut self, p: ParamId) -> f64 {
        if self.rng.chance(0.6) {
            let (lo, hi) = p.range();
            match p {
                // Keep the work per step bounded in ordinary picks.
                ParamId::SolverStep => self.rng.pick(&[0.0, 0.0, 1e-4, 1e-3, 1e-2]),
                _ => self.rng.in_range(lo, hi),
            }
        } else {
            self.rng.pick(EDGE_REALS)
        }
    }

    /// A value to set variable `vr` to: in range for parameters and inputs mostly, else an
    /// edge case.
    fn real_value(&mut self, vr: u32) -> f64 {
        if let Some(p) = self.model.param(vr) {
            return self.param_real(p);
        }
        if self.model.inputs.contains(&vr) && self.rng.chance(0.7) {
            return self.input_value(vr, false);
        }
        self.rng.pick(EDGE_REALS)
    }

    /// A derivative for input `vr`.
    fn rate_value(&mut self, vr: u32) -> f64 {
        if self.model.inputs.contains(&vr) && self.rng.chance(0.7) {
            self.input_value(vr, true)
        } else {
            self.rng.pick(EDGE_REALS)
        }
    }

    fn vrs(&mut self, kind: Option<ParamKind>) -> Vec<u32> {
        let m = self.model;
        let n = self.rng.pick(&[1usize, 1, 2, 3, 8, 40]);
        // Parameters (and inputs, which are Real) of the type; any variable for `None`.
        let of_kind: Vec<u32> = m
            .params
            .iter()
            .filter(|p| kind.is_none_or(|k| p.1 == k))
            .map(|p| p.0)
            .chain(
                m.inputs
                    .iter()
                    .copied()
                    .filter(|_| kind.is_none_or(|k| k == ParamKind::Real)),
            )
            .collect();
        let settable: Vec<u32> = m
            .params
            .iter()
            .map(|p| p.0)
            .chain(m.inputs.clone())
            .collect();
        (0..n)
            .map(|_| match self.rng.below(10) {
                0 => self.rng.pick(&m.unknown),
                1..=3 => self.rng.pick(&m.outputs),
                4 => self.rng.pick(&settable),
                _ => {
                    if of_kind.is_empty() {
                        self.rng.pick(&m.outputs)
                    } else {
                        self.rng.pick(&of_kind)
                    }
                }
            })
            .collect()
    }

    /// Value references for the String functions: mostly the model's Strings, else anything.
    fn string_vrs(&mut self) -> Vec<u32> {
        let m = self.model;
        if m.strings.is_empty() || self.rng.chance(0.3) {
            return self.vrs(None);
        }
        let n = self.rng.pick(&[1usize, 1, 1, 2, 3]);
        (0..n).map(|_| self.rng.pick(&m.strings)).collect()
    }

    /// Value references for the derivative functions: mostly the halves' inputs (`inputs`)
    /// or outputs, else anything.
    fn derivative_vrs(&mut self, inputs: bool) -> Vec<u32> {
        let m = self.model;
        let pool = if inputs { &m.inputs } else { &m.outputs };
        if pool.is_empty() || self.rng.chance(0.3) {
            return self.vrs(None);
        }
        let n = self.rng.pick(&[1usize, 1, 2, 4, pool.len()]);
        (0..n).map(|_| self.rng.pick(pool)).collect()
    }

    /// `(vr_ptr_kind, nvr)` variants: 0 honest, 1 nvr 0 with nulls, 2 huge nvr with nulls,
    /// 3 null vr with honest nvr, 4 null value with honest nvr.
    fn shape(&mut self) -> u8 {
        self.rng.pick(&[0, 0, 0, 0, 0, 1, 2, 3, 4])
    }

    fn instantiate(&mut self, stats: &mut Stats) {
        if !self.c.is_null() {
            self.free_instance(stats);
        }
        let names = [Some(c"fuzz"), Some(c""), Some(c"   "), None];
        let bad_utf8 = CString::new(vec![0xffu8, 0xfe, b'a']).unwrap();
        let wrong_guid = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
        // This model's GUID with its last hex digit changed.
        let mut near = self.model.guid.as_bytes().to_vec();
        let i = near.len() - 2;
        near[i] = if near[i] == b'0' { b'1' } else { b'0' };
        let near_guid = CString::new(near).unwrap();
        let right = self.model.guid.clone();
        let normal = self.rng.chance(0.8);
        let name: *const c_char = if normal {
            c"fuzz".as_ptr()
        } else if self.rng.chance(0.2) {
            bad_utf8.as_ptr()
        } else {
            self.rng.pick(&names).map_or(null(), |s| s.as_ptr())
        };
        let ty = if normal {
            // Model Exchange for the models that have it, as often as not.
            if self.model.nx() > 0 && self.rng.chance(0.5) {
                0
            } else {
                1
            }
        } else {
            self.rng.pick(&[0, 1, 2, -1])
        };
        let g: *const c_char = if normal {
            right.as_ptr()
        } else {
            self.rng.pick(&[
                right.as_ptr(),
                wrong_guid.as_ptr(),
                near_guid.as_ptr(),
                null(),
                c"".as_ptr(),
            ])
        };
        let resources = common::resource_uri();
        let res: *const c_char = if normal && self.rng.chance(0.7) {
            resources.as_ptr()
        } else {
            self.rng.pick(&[
                null(),
                c"file:///tmp".as_ptr(),
                c"".as_ptr(),
                c"http://example.com/resources".as_ptr(),
                c"file://remote/x".as_ptr(),
                c"file:///bad%zzescape".as_ptr(),
                c"file:relative".as_ptr(),
                bad_utf8.as_ptr(),
                resources.as_ptr(),
            ])
        };
        let which = if normal { 0 } else { self.rng.below(3) };
        let cb: *const Fmi2CallbackFunctions = match which {
            0 => &*self.callbacks,
            1 => &*self.no_logger,
            _ => null(),
        };
        let logging_on = self.rng.pick(&[0, 1, 2]);
        let before = self.begin("fmi2Instantiate");
        let c = unsafe { (self.api.fmi2Instantiate)(name, ty, g, res, cb, 0, logging_on) };
        let s = if c.is_null() {
            Fmi2Status::Error
        } else {
            Fmi2Status::Ok
        };
        let args = format!("normal={normal}, type={ty}, callbacks={which}, loggingOn={logging_on}");
        // A refusal is logged when there is a logger to log to.
        self.after(stats, "fmi2Instantiate", args, s, before, which == 0);
        if normal && c.is_null() {
            self.fail("fmi2Instantiate refused normal arguments".into());
        }
        if !c.is_null() && g != right.as_ptr() {
            self.fail("fmi2Instantiate accepted a wrong GUID".into());
        }
        if !c.is_null() && ty == 0 && self.model.nx() == 0 {
            self.fail(
                "fmi2Instantiate accepted fmi2ModelExchange for a Co-Simulation-only model".into(),
            );
        }
        self.me = !c.is_null() && ty == 0;
        self.c = c;
    }

    fn free_instance(&mut self, stats: &mut Stats) {
        let before = self.begin("fmi2FreeInstance");
        unsafe { (self.api.fmi2FreeInstance)(self.c) };
        self.after(
            stats,
            "fmi2FreeInstance",
            String::new(),
            Fmi2Status::Ok,
            before,
            false,
        );
        self.c = null_mut();
    }

    fn ensure_instance(&mut self, stats: &mut Stats) {
        if self.c.is_null() {
            let before = self.begin("fmi2Instantiate");
            self.c = unsafe {
                (self.api.fmi2Instantiate)(
                    c"fuzz".as_ptr(),
                    1,
                    self.model.guid.as_ptr(),
                    null(),
                    &*self.callbacks,
                    0,
                    0,
                )
            };
            let s = if self.c.is_null() {
                Fmi2Status::Error
            } else {
                Fmi2Status::Ok
            };
            self.after(stats, "fmi2Instantiate", "normal".into(), s, before, true);
            assert!(!self.c.is_null(), "normal fmi2Instantiate failed");
            self.me = false;
        }
    }

    /// Checks an `fmi2OK` fmi2GetReal: outputs and inputs are finite.
    fn check_finite(&mut self, what: &str, vrs: &[u32], values: &[f64]) {
        for (vr, x) in vrs.iter().zip(values) {
            let role = if self.model.outputs.contains(vr) {
                "output"
            } else if self.model.inputs.contains(vr) {
                "input"
            } else {
                continue;
            };
            if !x.is_finite() {
                self.fail(format!("{what} OK but {role} {vr} = {x}"));
                return;
            }
        }
    }

    /// One random call.
    fn step(&mut self, stats: &mut Stats) {
        let op = self.rng.below(50);
        if op == 0 || (self.c.is_null() && self.rng.chance(0.9)) {
            return self.instantiate(stats);
        }
        // With a small probability call anything with a null instance.
        let c = if self.rng.chance(0.03) {
            null_mut()
        } else {
            self.c
        };
        let live = !c.is_null();
        let api = self.api;
        macro_rules! call {
            ($name:literal, $args:expr, $e:expr) => {{
                let before = self.begin($name);
                let s: Fmi2Status = unsafe { $e };
                self.after(stats, $name, $args, s, before, live);
                if !live && s != Fmi2Status::Error {
                    self.fail(format!("{} with a null instance returned {s:?}", $name));
                }
                s
            }};
        }
        match op {
            1 => {
                let on = self.rng.pick(EDGE_BOOLS);
                let names = [
                    c"logStatusError",
                    c"logStatusWarning",
                    c"logEvents",
                    c"logAll",
                    c"nope",
                    c"",
                ];
                let n = self.rng.pick(&[0usize, 1, 2, 4]);
                let mut ptrs: Vec<*const c_char> =
                    (0..n).map(|_| self.rng.pick(&names).as_ptr()).collect();
                if n > 0 && self.rng.chance(0.1) {
                    ptrs[0] = null();
                }
                let (p, nn) = match self.shape() {
                    1 => (null(), 0),
                    2 => (null(), usize::MAX),
                    3 if n > 0 => (null(), n),
                    _ => (if n == 0 { null() } else { ptrs.as_ptr() }, n),
                };
                call!(
                    "fmi2SetDebugLogging",
                    format!("on={on}, n={nn}"),
                    (api.fmi2SetDebugLogging)(c, on, nn, p)
                );
            }
            2 => {
                let normal = self.rng.chance(0.6);
                let start = if normal {
                    self.rng.pick(&[0.0, 0.0, 0.1, 1.0])
                } else {
                    self.rng.pick(EDGE_REALS)
                };
                let stop_def = self.rng.pick(&[0, 1, 2]);
                let stop = if normal {
                    start + self.rng.pick(&[0.0, 0.05, 1.0, 10.0])
                } else {
                    self.rng.pick(EDGE_REALS)
                };
                let tol = self.rng.pick(EDGE_REALS);
                call!(
                    "fmi2SetupExperiment",
                    format!("tol={tol}, start={start}, stopDefined={stop_def}, stop={stop}"),
                    (api.fmi2SetupExperiment)(
                        c,
                        self.rng.pick(EDGE_BOOLS),
                        tol,
                        start,
                        stop_def,
                        stop
                    )
                );
            }
            3 | 4 => {
                call!(
                    "fmi2EnterInitializationMode",
                    String::new(),
                    (api.fmi2EnterInitializationMode)(c)
                );
            }
            5 | 6 => {
                call!(
                    "fmi2ExitInitializationMode",
                    String::new(),
                    (api.fmi2ExitInitializationMode)(c)
                );
            }
            7 => {
                call!("fmi2Terminate", String::new(), (api.fmi2Terminate)(c));
            }
            8 => {
                call!("fmi2Reset", String::new(), (api.fmi2Reset)(c));
            }
            9 | 10 => {
                let vrs = self.vrs(Some(ParamKind::Real));
                let mut buf = vec![f64::from_bits(0x7ff4_dead_beef_0000); vrs.len()];
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null_mut(), 0),
                    2 => (null(), null_mut(), usize::MAX),
                    3 => (null(), buf.as_mut_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null_mut(), vrs.len()),
                    _ => (vrs.as_ptr(), buf.as_mut_ptr(), vrs.len()),
                };
                let s = call!(
                    "fmi2GetReal",
                    format!("vr={vrs:?}, shape={shape}"),
                    (api.fmi2GetReal)(c, vp, n, vv)
                );
                if s == Fmi2Status::Ok && shape == 0 {
                    self.check_finite("fmi2GetReal", &vrs, &buf);
                }
            }
            11 => {
                let vrs = self.vrs(Some(ParamKind::Integer));
                let mut buf = vec![0 as c_int; vrs.len()];
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null_mut(), 0),
                    2 => (null(), null_mut(), usize::MAX),
                    3 => (null(), buf.as_mut_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null_mut(), vrs.len()),
                    _ => (vrs.as_ptr(), buf.as_mut_ptr(), vrs.len()),
                };
                call!(
                    "fmi2GetInteger",
                    format!("vr={vrs:?}, shape={shape}"),
                    (api.fmi2GetInteger)(c, vp, n, vv)
                );
            }
            12 => {
                let vrs = self.vrs(Some(ParamKind::Boolean));
                let mut buf = vec![0 as c_int; vrs.len()];
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null_mut(), 0),
                    2 => (null(), null_mut(), usize::MAX),
                    3 => (null(), buf.as_mut_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null_mut(), vrs.len()),
                    _ => (vrs.as_ptr(), buf.as_mut_ptr(), vrs.len()),
                };
                call!(
                    "fmi2GetBoolean",
                    format!("vr={vrs:?}, shape={shape}"),
                    (api.fmi2GetBoolean)(c, vp, n, vv)
                );
            }
            13 => {
                let vrs = self.string_vrs();
                let mut buf = vec![null::<c_char>(); vrs.len()];
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null_mut(), 0),
                    2 => (null(), null_mut(), usize::MAX),
                    3 => (null(), buf.as_mut_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null_mut(), vrs.len()),
                    _ => (vrs.as_ptr(), buf.as_mut_ptr(), vrs.len()),
                };
                let s = call!(
                    "fmi2GetString",
                    format!("vr={vrs:?}, shape={shape}"),
                    (api.fmi2GetString)(c, vp, n, vv)
                );
                if s == Fmi2Status::Ok && shape == 0 {
                    // Every pointer is a valid string until the next call on the instance.
                    for (vr, &p) in vrs.iter().zip(&buf) {
                        if p.is_null() {
                            self.fail(format!("fmi2GetString OK but a null string for {vr}"));
                        } else {
                            let text = unsafe { std::ffi::CStr::from_ptr(p) };
                            if text.to_str().is_err() {
                                self.fail(format!("fmi2GetString: {vr} is not UTF-8"));
                            }
                        }
                    }
                }
            }
            14..=16 => {
                let vrs = self.vrs(Some(ParamKind::Real));
                let vals: Vec<f64> = vrs.iter().map(|&v| self.real_value(v)).collect();
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null(), 0),
                    2 => (null(), null(), usize::MAX),
                    3 => (null(), vals.as_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null(), vrs.len()),
                    _ => (vrs.as_ptr(), vals.as_ptr(), vrs.len()),
                };
                call!(
                    "fmi2SetReal",
                    format!("vr={vrs:?}, values={vals:?}, shape={shape}"),
                    (api.fmi2SetReal)(c, vp, n, vv)
                );
            }
            17 => {
                let vrs = self.vrs(Some(ParamKind::Integer));
                let vals: Vec<c_int> = vrs
                    .iter()
                    .map(|_| {
                        if self.rng.chance(0.5) {
                            // loads.count is valid in 1..=64.
                            self.rng.pick(&[1, 2, 3, 5, 8, 9, 10, 64, 65])
                        } else {
                            self.rng.pick(EDGE_INTS)
                        }
                    })
                    .collect();
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null(), 0),
                    2 => (null(), null(), usize::MAX),
                    3 => (null(), vals.as_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null(), vrs.len()),
                    _ => (vrs.as_ptr(), vals.as_ptr(), vrs.len()),
                };
                call!(
                    "fmi2SetInteger",
                    format!("vr={vrs:?}, values={vals:?}, shape={shape}"),
                    (api.fmi2SetInteger)(c, vp, n, vv)
                );
            }
            18 => {
                let vrs = self.vrs(Some(ParamKind::Boolean));
                let vals: Vec<c_int> = vrs.iter().map(|_| self.rng.pick(EDGE_BOOLS)).collect();
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null(), 0),
                    2 => (null(), null(), usize::MAX),
                    3 => (null(), vals.as_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null(), vrs.len()),
                    _ => (vrs.as_ptr(), vals.as_ptr(), vrs.len()),
                };
                call!(
                    "fmi2SetBoolean",
                    format!("vr={vrs:?}, values={vals:?}, shape={shape}"),
                    (api.fmi2SetBoolean)(c, vp, n, vv)
                );
            }
            19 => {
                let vrs = self.string_vrs();
                let bad_utf8 = CString::new(vec![0xffu8, 0xfe, b'a']).unwrap();
                let dir = CString::new(env!("CARGO_MANIFEST_DIR")).unwrap();
                let path = CString::new(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/presets/trains/ice3-velaro-e.toml"
                ))
                .unwrap();
                let choices = [
                    c"HSLM-A1".as_ptr(),
                    c"hslm-a7".as_ptr(),
                    c"HSLM-A10".as_ptr(),
                    c"ICE3-Velaro-E".as_ptr(),
                    c"ice3-velaro-e.toml".as_ptr(),
                    path.as_ptr(),
                    c"HSLM-A11".as_ptr(),
                    c"HSLM-A01".as_ptr(),
                    c"x".as_ptr(),
                    c"".as_ptr(),
                    c"/dev/zero".as_ptr(),
                    c"/nonexistent/train.toml".as_ptr(),
                    c"Cargo.toml".as_ptr(),
                    c"../trains/ice3-velaro-e.toml".as_ptr(),
                    dir.as_ptr(),
                    bad_utf8.as_ptr(),
                    null(),
                ];
                let vals: Vec<*const c_char> =
                    vrs.iter().map(|_| self.rng.pick(&choices)).collect();
                let shape = self.shape();
                let (vp, vv, n) = match shape {
                    1 => (null(), null(), 0),
                    2 => (null(), null(), usize::MAX),
                    3 => (null(), vals.as_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null(), vrs.len()),
                    _ => (vrs.as_ptr(), vals.as_ptr(), vrs.len()),
                };
                call!(
                    "fmi2SetString",
                    format!("vr={vrs:?}, shape={shape}"),
                    (api.fmi2SetString)(c, vp, n, vv)
                );
            }
            20 | 21 => {
                // GetFMUstate: new, overwrite an existing one, or a null out-pointer.
                match self.rng.below(4) {
                    0 => {
                        call!(
                            "fmi2GetFMUstate",
                            "FMUstate=NULL".into(),
                            (api.fmi2GetFMUstate)(c, null_mut())
                        );
                    }
                    1 if !self.states.is_empty() => {
                        let i = self.rng.below(self.states.len());
                        let mut slot = self.states[i];
                        call!(
                            "fmi2GetFMUstate",
                            format!("*FMUstate=state[{i}]"),
                            (api.fmi2GetFMUstate)(c, &mut slot)
                        );
                        self.states[i] = slot;
                    }
                    _ => {
                        let mut slot: Fmi2FmuState = null_mut();
                        let s = call!(
                            "fmi2GetFMUstate",
                            "*FMUstate=NULL".into(),
                            (api.fmi2GetFMUstate)(c, &mut slot)
                        );
                        if s == Fmi2Status::Ok {
                            self.states.push(slot);
                        } else if !slot.is_null() {
                            self.fail("fmi2GetFMUstate failed but wrote a state".into());
                        }
                    }
                }
            }
            22 if self.rng.chance(0.15) => self.set_foreign_state(stats, c),
            22 => {
                let (st, which) = if self.states.is_empty() || self.rng.chance(0.1) {
                    (null_mut(), "NULL".to_string())
                } else {
                    let i = self.rng.below(self.states.len());
                    (self.states[i], format!("state[{i}]"))
                };
                call!("fmi2SetFMUstate", which, (api.fmi2SetFMUstate)(c, st));
            }
            23 => match self.rng.below(3) {
                0 => {
                    call!(
                        "fmi2FreeFMUstate",
                        "FMUstate=NULL".into(),
                        (api.fmi2FreeFMUstate)(c, null_mut())
                    );
                }
                1 => {
                    let mut slot: Fmi2FmuState = null_mut();
                    call!(
                        "fmi2FreeFMUstate",
                        "*FMUstate=NULL".into(),
                        (api.fmi2FreeFMUstate)(c, &mut slot)
                    );
                }
                _ if !self.states.is_empty() => {
                    let i = self.rng.below(self.states.len());
                    let mut slot = self.states[i];
                    let s = call!(
                        "fmi2FreeFMUstate",
                        format!("state[{i}]"),
                        (api.fmi2FreeFMUstate)(c, &mut slot)
                    );
                    if s == Fmi2Status::Ok {
                        if !slot.is_null() {
                            self.fail("fmi2FreeFMUstate did not clear the pointer".into());
                        }
                        self.states.swap_remove(i);
                    }
                }
                _ => {}
            },
            24 => {
                let st = if self.states.is_empty() || self.rng.chance(0.1) {
                    null_mut()
                } else {
                    self.rng.pick(&self.states)
                };
                let mut size = 0usize;
                let sp: *mut usize = if self.rng.chance(0.1) {
                    null_mut()
                } else {
                    &mut size
                };
                call!(
                    "fmi2SerializedFMUstateSize",
                    format!("state null={}", st.is_null()),
                    (api.fmi2SerializedFMUstateSize)(c, st, sp)
                );
            }
            25 | 26 => self.serialize(stats, c),
            27 | 28 => self.deserialize(stats, c),
            29 => {
                let vrs = self.vrs(None);
                let mut buf = vec![0.0; vrs.len()];
                let (a, b) = if self.rng.chance(0.5) {
                    (vrs.as_ptr(), buf.as_mut_ptr())
                } else {
                    (null(), null_mut())
                };
                let n = if a.is_null() {
                    self.rng.pick(&[0, usize::MAX])
                } else {
                    vrs.len()
                };
                call!(
                    "fmi2GetDirectionalDerivative",
                    format!("n={n}"),
                    (api.fmi2GetDirectionalDerivative)(c, a, n, a, n, buf.as_ptr(), b)
                );
            }
            30 | 31 => self.do_step(stats, c),
            32 => {
                let k = self.rng.pick(STATUS_KINDS);
                let null_out = self.rng.chance(0.1);
                match self.rng.below(6) {
                    0 => {
                        let mut v = Fmi2Status::Ok;
                        let p: *mut Fmi2Status = if null_out { null_mut() } else { &mut v };
                        call!(
                            "fmi2GetStatus",
                            format!("kind={k}"),
                            (api.fmi2GetStatus)(c, k, p)
                        );
                    }
                    1 => {
                        let mut v = 0.0;
                        let p: *mut f64 = if null_out { null_mut() } else { &mut v };
                        call!(
                            "fmi2GetRealStatus",
                            format!("kind={k}"),
                            (api.fmi2GetRealStatus)(c, k, p)
                        );
                    }
                    2 => {
                        let mut v = 0;
                        let p: *mut c_int = if null_out { null_mut() } else { &mut v };
                        call!(
                            "fmi2GetIntegerStatus",
                            format!("kind={k}"),
                            (api.fmi2GetIntegerStatus)(c, k, p)
                        );
                    }
                    3 => {
                        let mut v = 0;
                        let p: *mut c_int = if null_out { null_mut() } else { &mut v };
                        call!(
                            "fmi2GetBooleanStatus",
                            format!("kind={k}"),
                            (api.fmi2GetBooleanStatus)(c, k, p)
                        );
                    }
                    4 => {
                        let mut v: *const c_char = null();
                        let p: *mut *const c_char = if null_out { null_mut() } else { &mut v };
                        call!(
                            "fmi2GetStringStatus",
                            format!("kind={k}"),
                            (api.fmi2GetStringStatus)(c, k, p)
                        );
                    }
                    _ => {
                        call!("fmi2CancelStep", String::new(), (api.fmi2CancelStep)(c));
                    }
                }
            }
            33 | 34 => {
                // fmi2SetRealInputDerivatives: orders 0, 1, 2, -1; in-scale or edge values.
                let vrs = self.derivative_vrs(true);
                let orders: Vec<c_int> = vrs.iter().map(|_| self.rng.pick(ORDERS)).collect();
                let vals: Vec<f64> = vrs.iter().map(|&v| self.rate_value(v)).collect();
                let shape = self.rng.pick(&[0u8, 0, 0, 0, 0, 1, 2, 3, 4, 5]);
                let (vp, op, dp, n) = match shape {
                    1 => (null(), null(), null(), 0),
                    2 => (null(), null(), null(), usize::MAX),
                    3 => (null(), orders.as_ptr(), vals.as_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null(), vals.as_ptr(), vrs.len()),
                    5 => (vrs.as_ptr(), orders.as_ptr(), null(), vrs.len()),
                    _ => (vrs.as_ptr(), orders.as_ptr(), vals.as_ptr(), vrs.len()),
                };
                call!(
                    "fmi2SetRealInputDerivatives",
                    format!("vr={vrs:?}, order={orders:?}, values={vals:?}, shape={shape}"),
                    (api.fmi2SetRealInputDerivatives)(c, vp, n, op, dp)
                );
            }
            35 | 36 => {
                // fmi2GetRealOutputDerivatives: orders 0, 1, 2, -1.
                let vrs = self.derivative_vrs(false);
                let orders: Vec<c_int> = vrs.iter().map(|_| self.rng.pick(ORDERS)).collect();
                let mut buf = vec![f64::from_bits(0x7ff4_dead_beef_0000); vrs.len()];
                let shape = self.rng.pick(&[0u8, 0, 0, 0, 0, 1, 2, 3, 4, 5]);
                let (vp, op, dp, n) = match shape {
                    1 => (null(), null(), null_mut(), 0),
                    2 => (null(), null(), null_mut(), usize::MAX),
                    3 => (null(), orders.as_ptr(), buf.as_mut_ptr(), vrs.len()),
                    4 => (vrs.as_ptr(), null(), buf.as_mut_ptr(), vrs.len()),
                    5 => (vrs.as_ptr(), orders.as_ptr(), null_mut(), vrs.len()),
                    _ => (vrs.as_ptr(), orders.as_ptr(), buf.as_mut_ptr(), vrs.len()),
                };
                let s = call!(
                    "fmi2GetRealOutputDerivatives",
                    format!("vr={vrs:?}, order={orders:?}, shape={shape}"),
                    (api.fmi2GetRealOutputDerivatives)(c, vp, n, op, dp)
                );
                if s == Fmi2Status::Ok && shape == 0 {
                    if let Some((vr, x)) = vrs.iter().zip(&buf).find(|(_, x)| !x.is_finite()) {
                        self.fail(format!(
                            "fmi2GetRealOutputDerivatives OK but d/dt of {vr} = {x}"
                        ));
                    }
                }
            }
            37 if self.model.is_part() => self.normal_inputs(stats, c),
            42..=49 => self.model_exchange_call(stats, c, op),
            _ => {
                // Type platform and version need no instance.
                let p = unsafe { std::ffi::CStr::from_ptr((api.fmi2GetTypesPlatform)()) };
                let v = unsafe { std::ffi::CStr::from_ptr((api.fmi2GetVersion)()) };
                if p.to_bytes() != b"default" || v.to_bytes() != b"2.0" {
                    self.fail(format!("types platform {p:?}, version {v:?}"));
                }
                // And a normal initialization, so deeper states are reached often.
                if !c.is_null() && self.rng.chance(0.7) {
                    let stop_def = self.rng.pick(&[0, 1]);
                    call!(
                        "fmi2SetupExperiment",
                        "normal".into(),
                        (api.fmi2SetupExperiment)(c, 0, 0.0, 0.0, stop_def, 0.5)
                    );
                    call!(
                        "fmi2EnterInitializationMode",
                        String::new(),
                        (api.fmi2EnterInitializationMode)(c)
                    );
                    if self.model.is_part() && self.rng.chance(0.5) {
                        self.normal_inputs(stats, c);
                    }
                    call!(
                        "fmi2ExitInitializationMode",
                        String::new(),
                        (api.fmi2ExitInitializationMode)(c)
                    );
                }
            }
        }
    }

    /// A state-vector length: the right one mostly, else 0, one off, or huge with a null
    /// pointer (the caller's flag).
    fn me_length(&mut self) -> (usize, bool) {
        let nx = self.model.nx();
        match self.rng.below(12) {
            0 => (0, false),
            1 => (nx.saturating_sub(1), false),
            2 => (nx + 1, false),
            3 => (usize::MAX, true),
            4 => (nx, true),
            _ => (nx, false),
        }
    }

    /// One Model Exchange call with random arguments (any instance: the Co-Simulation ones and
    /// the halves must refuse them).
    fn model_exchange_call(&mut self, stats: &mut Stats, c: Fmi2Component, op: usize) {
        let api = self.api;
        let live = !c.is_null();
        macro_rules! call {
            ($name:literal, $args:expr, $e:expr) => {{
                let before = self.begin($name);
                let s: Fmi2Status = unsafe { $e };
                self.after(stats, $name, $args, s, before, live);
                if !live && s != Fmi2Status::Error {
                    self.fail(format!("{} with a null instance returned {s:?}", $name));
                }
                if s == Fmi2Status::Ok && !self.me {
                    self.fail(format!(
                        "{} returned fmi2OK on a Co-Simulation instance",
                        $name
                    ));
                }
                s
            }};
        }
        let (n, null_ptr) = self.me_length();
        // The buffers are at least as long as n claims (unless the pointer is null).
        let len = if null_ptr { 0 } else { n };
        let mut buf = vec![f64::from_bits(0x7ff4_dead_beef_0000); len];
        let p = if null_ptr {
            null_mut()
        } else {
            buf.as_mut_ptr()
        };
        match op {
            42 => {
                let t = if self.rng.chance(0.7) {
                    self.rng.in_range(0.0, 3.0)
                } else {
                    self.rng.pick(EDGE_REALS)
                };
                call!("fmi2SetTime", format!("t={t}"), (api.fmi2SetTime)(c, t));
            }
            43 => {
                // Plausible states (the current ones, perturbed) or edge values.
                let mut x = vec![0.0; len];
                let got = !null_ptr
                    && len == self.model.nx()
                    && unsafe { (api.fmi2GetContinuousStates)(c, x.as_mut_ptr(), len) }
                        == Fmi2Status::Ok;
                for xi in x.iter_mut() {
                    if !got || self.rng.chance(0.05) {
                        *xi = if self.rng.chance(0.5) {
                            self.rng.pick(EDGE_REALS)
                        } else {
                            self.rng.in_range(-1e-2, 1e-2)
                        };
                    } else {
                        *xi += 1e-4 * (self.rng.unit() - 0.5);
                    }
                }
                let xp = if null_ptr { null() } else { x.as_ptr() };
                call!(
                    "fmi2SetContinuousStates",
                    format!("nx={n}, null={null_ptr}"),
                    (api.fmi2SetContinuousStates)(c, xp, n)
                );
            }
            44 => {
                call!(
                    "fmi2EnterEventMode",
                    String::new(),
                    (api.fmi2EnterEventMode)(c)
                );
            }
            45 => {
                let mut info = unsafe { std::mem::zeroed::<vbi::fmi2::types::Fmi2EventInfo>() };
                let null_info = self.rng.chance(0.1);
                let ip = if null_info { null_mut() } else { &mut info };
                let s = call!(
                    "fmi2NewDiscreteStates",
                    format!("null={null_info}"),
                    (api.fmi2NewDiscreteStates)(c, ip)
                );
                if s == Fmi2Status::Ok
                    && info.next_event_time_defined != 0
                    && !info.next_event_time.is_finite()
                {
                    self.fail(format!("next event time {}", info.next_event_time));
                }
            }
            46 if self.me && self.rng.chance(0.5) => {
                // A normal stretch, so the continuous-time calls are reached often: the event
                // update, then explicit Euler steps through the ME calls.
                let nx = self.model.nx();
                let mut info = unsafe { std::mem::zeroed::<vbi::fmi2::types::Fmi2EventInfo>() };
                call!(
                    "fmi2EnterEventMode",
                    "normal".into(),
                    (api.fmi2EnterEventMode)(c)
                );
                call!(
                    "fmi2NewDiscreteStates",
                    "normal".into(),
                    (api.fmi2NewDiscreteStates)(c, &mut info)
                );
                call!(
                    "fmi2EnterContinuousTimeMode",
                    "normal".into(),
                    (api.fmi2EnterContinuousTimeMode)(c)
                );
                let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
                let mut t = self.rng.in_range(0.0, 2.0);
                for _ in 0..1 + self.rng.below(4) {
                    let sx = call!(
                        "fmi2GetContinuousStates",
                        "normal".into(),
                        (api.fmi2GetContinuousStates)(c, x.as_mut_ptr(), nx)
                    );
                    let sd = call!(
                        "fmi2GetDerivatives",
                        "normal".into(),
                        (api.fmi2GetDerivatives)(c, dx.as_mut_ptr(), nx)
                    );
                    if sx != Fmi2Status::Ok || sd != Fmi2Status::Ok {
                        break;
                    }
                    let h = self.rng.pick(&[1e-4, 1e-3, 1e-2]);
                    for (a, d) in x.iter_mut().zip(&dx) {
                        *a += h * d;
                    }
                    t += h;
                    call!(
                        "fmi2SetTime",
                        format!("normal t={t}"),
                        (api.fmi2SetTime)(c, t)
                    );
                    call!(
                        "fmi2SetContinuousStates",
                        "normal".into(),
                        (api.fmi2SetContinuousStates)(c, x.as_ptr(), nx)
                    );
                }
            }
            46 => {
                if self.rng.chance(0.5) {
                    call!(
                        "fmi2EnterContinuousTimeMode",
                        String::new(),
                        (api.fmi2EnterContinuousTimeMode)(c)
                    );
                } else {
                    let (mut e, mut t) = (7, 7);
                    let nulls = self.rng.below(4);
                    let ep: *mut c_int = if nulls == 1 { null_mut() } else { &mut e };
                    let tp: *mut c_int = if nulls == 2 { null_mut() } else { &mut t };
                    call!(
                        "fmi2CompletedIntegratorStep",
                        format!("nulls={nulls}"),
                        (api.fmi2CompletedIntegratorStep)(c, 1, ep, tp)
                    );
                }
            }
            47 => {
                let s = call!(
                    "fmi2GetDerivatives",
                    format!("nx={n}, null={null_ptr}"),
                    (api.fmi2GetDerivatives)(c, p, n)
                );
                if s == Fmi2Status::Ok {
                    if let Some(x) = buf.iter().find(|x| !x.is_finite()) {
                        self.fail(format!("fmi2GetDerivatives OK but a derivative is {x}"));
                    }
                }
            }
            48 => {
                let which = self.rng.below(3);
                let s = match which {
                    0 => call!(
                        "fmi2GetContinuousStates",
                        format!("nx={n}, null={null_ptr}"),
                        (api.fmi2GetContinuousStates)(c, p, n)
                    ),
                    1 => call!(
                        "fmi2GetNominalsOfContinuousStates",
                        format!("nx={n}, null={null_ptr}"),
                        (api.fmi2GetNominalsOfContinuousStates)(c, p, n)
                    ),
                    _ => {
                        let ni = self.rng.pick(&[0usize, 0, 1, usize::MAX]);
                        let mut z = [0.0f64; 1];
                        let zp = if ni == usize::MAX {
                            null_mut()
                        } else {
                            z.as_mut_ptr()
                        };
                        call!(
                            "fmi2GetEventIndicators",
                            format!("ni={ni}"),
                            (api.fmi2GetEventIndicators)(c, zp, ni)
                        )
                    }
                };
                if s == Fmi2Status::Ok && which < 2 {
                    if let Some(x) = buf
                        .iter()
                        .find(|x| !x.is_finite() || (which == 1 && **x <= 0.0))
                    {
                        self.fail(format!("a state or nominal came back as {x} with fmi2OK"));
                    }
                }
            }
            _ => {
                // Directional derivatives: derivatives and outputs by states, with strays.
                let m = self.model;
                let pick = |rng: &mut Rng, from: &[u32]| -> u32 {
                    if from.is_empty() || rng.chance(0.1) {
                        let all: Vec<u32> = m
                            .unknown
                            .iter()
                            .chain(&m.outputs)
                            .chain(m.params.iter().map(|p| &p.0))
                            .copied()
                            .collect();
                        rng.pick(&all)
                    } else {
                        rng.pick(from)
                    }
                };
                let nu = self.rng.below(5);
                let nk = self.rng.below(5);
                let unknown_pool: Vec<u32> =
                    m.derivatives.iter().chain(&m.outputs).copied().collect();
                let unknowns: Vec<u32> = (0..nu)
                    .map(|_| pick(&mut self.rng, &unknown_pool))
                    .collect();
                let knowns: Vec<u32> = (0..nk).map(|_| pick(&mut self.rng, &m.states)).collect();
                let seed: Vec<f64> = (0..nk)
                    .map(|_| {
                        if self.rng.chance(0.1) {
                            self.rng.pick(EDGE_REALS)
                        } else {
                            self.rng.in_range(-1.0, 1.0)
                        }
                    })
                    .collect();
                let mut out = vec![f64::from_bits(0x7ff4_dead_beef_0000); nu];
                let s = call!(
                    "fmi2GetDirectionalDerivative",
                    format!("unknowns={unknowns:?}, knowns={knowns:?}, seed={seed:?}"),
                    (api.fmi2GetDirectionalDerivative)(
                        c,
                        unknowns.as_ptr(),
                        nu,
                        knowns.as_ptr(),
                        nk,
                        seed.as_ptr(),
                        out.as_mut_ptr()
                    )
                );
                if s == Fmi2Status::Ok {
                    if let Some(x) = out.iter().find(|x| !x.is_finite()) {
                        self.fail(format!("fmi2GetDirectionalDerivative OK but gave {x}"));
                    }
                }
            }
        }
    }

    /// The halves: every input (or the first few) set to an in-scale value, with in-scale
    /// order-1 derivatives for some, as a co-simulation master does.
    fn normal_inputs(&mut self, stats: &mut Stats, c: Fmi2Component) {
        let m = self.model;
        let inputs = &m.inputs;
        let n = self.rng.pick(&[2usize, 4, inputs.len()]).min(inputs.len());
        let vrs: Vec<u32> = inputs[..n].to_vec();
        let vals: Vec<f64> = vrs.iter().map(|&v| self.input_value(v, false)).collect();
        let before = self.begin("fmi2SetReal");
        let s = unsafe { (self.api.fmi2SetReal)(c, vrs.as_ptr(), n, vals.as_ptr()) };
        self.after(
            stats,
            "fmi2SetReal",
            format!("inputs vr={vrs:?}, values={vals:?}"),
            s,
            before,
            !c.is_null(),
        );
        let dvrs: Vec<u32> = vrs
            .iter()
            .copied()
            .filter(|_| self.rng.chance(0.6))
            .collect();
        let rates: Vec<f64> = dvrs.iter().map(|&v| self.input_value(v, true)).collect();
        let orders = vec![1 as c_int; dvrs.len()];
        let before = self.begin("fmi2SetRealInputDerivatives");
        let s = unsafe {
            (self.api.fmi2SetRealInputDerivatives)(
                c,
                dvrs.as_ptr(),
                dvrs.len(),
                orders.as_ptr(),
                rates.as_ptr(),
            )
        };
        self.after(
            stats,
            "fmi2SetRealInputDerivatives",
            format!("inputs vr={dvrs:?}, order 1, values={rates:?}"),
            s,
            before,
            !c.is_null(),
        );
    }

    fn current_time(&mut self, stats: &mut Stats, c: Fmi2Component) -> Option<f64> {
        let mut t = f64::NAN;
        let before = self.begin("fmi2GetRealStatus");
        let s = unsafe { (self.api.fmi2GetRealStatus)(c, 2, &mut t) };
        self.after(
            stats,
            "fmi2GetRealStatus",
            "kind=fmi2LastSuccessfulTime".into(),
            s,
            before,
            !c.is_null(),
        );
        (s == Fmi2Status::Ok).then_some(t)
    }

    fn do_step(&mut self, stats: &mut Stats, c: Fmi2Component) {
        let now = if c.is_null() {
            None
        } else {
            self.current_time(stats, c)
        };
        let t = match now {
            Some(t) if self.rng.chance(0.85) => t,
            Some(t) if self.rng.chance(0.5) => {
                t + self.rng.pick(&[1e-12, -1e-12, 1e-6, -1e-3, 1e-15])
            }
            _ => self.rng.pick(EDGE_REALS),
        };
        let h = if self.rng.chance(0.6) {
            self.rng.in_range(1e-5, 0.05)
        } else {
            self.rng.pick(EDGE_REALS)
        };
        let no_prior = self.rng.pick(EDGE_BOOLS);
        let before = self.begin("fmi2DoStep");
        let s = unsafe { (self.api.fmi2DoStep)(c, t, h, no_prior) };
        self.after(
            stats,
            "fmi2DoStep",
            format!("t={t:e}, h={h:e}"),
            s,
            before,
            !c.is_null(),
        );
        if c.is_null() {
            if s != Fmi2Status::Error {
                self.fail(format!("fmi2DoStep with a null instance returned {s:?}"));
            }
            return;
        }
        if s == Fmi2Status::Ok {
            *stats.deepest.entry("fmi2DoStep OK").or_default() += 1;
            if let Some(t_after) = self.current_time(stats, c) {
                if t_after != t + h {
                    self.fail(format!(
                        "after fmi2DoStep({t}, {h}) the time is {t_after}, not {}",
                        t + h
                    ));
                }
            }
            // Read everything back now and then: finite after a successful step.
            if self.rng.chance(0.3) {
                let vrs: Vec<u32> = self
                    .model
                    .outputs
                    .iter()
                    .chain(&self.model.inputs)
                    .copied()
                    .collect();
                let mut buf = vec![0.0; vrs.len()];
                let before = self.begin("fmi2GetReal");
                let s =
                    unsafe { (self.api.fmi2GetReal)(c, vrs.as_ptr(), vrs.len(), buf.as_mut_ptr()) };
                self.after(stats, "fmi2GetReal", "all".into(), s, before, true);
                if s == Fmi2Status::Ok {
                    self.check_finite("fmi2GetReal after fmi2DoStep", &vrs, &buf);
                }
            }
        }
    }

    fn serialize(&mut self, stats: &mut Stats, c: Fmi2Component) {
        if self.states.is_empty() {
            return;
        }
        let st = self.rng.pick(&self.states);
        let mut size = 0usize;
        let before = self.begin("fmi2SerializedFMUstateSize");
        let s = unsafe { (self.api.fmi2SerializedFMUstateSize)(c, st, &mut size) };
        self.after(
            stats,
            "fmi2SerializedFMUstateSize",
            String::new(),
            s,
            before,
            !c.is_null(),
        );
        if s != Fmi2Status::Ok {
            return;
        }
        let n = match self.rng.below(6) {
            0 => size.saturating_sub(1),
            1 => size + 1,
            2 => 0,
            _ => size,
        };
        let mut buf = vec![0u8; n];
        let p: *mut c_char = if self.rng.chance(0.1) {
            null_mut()
        } else {
            buf.as_mut_ptr() as *mut c_char
        };
        let before = self.begin("fmi2SerializeFMUstate");
        let s = unsafe { (self.api.fmi2SerializeFMUstate)(c, st, p, n) };
        self.after(
            stats,
            "fmi2SerializeFMUstate",
            format!("size={n} of {size}, null={}", p.is_null()),
            s,
            before,
            !c.is_null(),
        );
        if s == Fmi2Status::Ok {
            if self.blobs.len() > 16 {
                self.blobs.swap_remove(0);
            }
            self.blobs.push(buf);
        }
    }

    /// Another model than this one.
    fn other_kind(&mut self) -> ModelKind {
        let others: Vec<ModelKind> = ModelKind::ALL
            .into_iter()
            .filter(|&k| k != self.kind())
            .collect();
        self.rng.pick(&others)
    }

    /// fmi2SetFMUstate with an in-memory state of another model (made by a temporary
    /// instance of that model from one of its serialized states): must be refused.
    fn set_foreign_state(&mut self, stats: &mut Stats, c: Fmi2Component) {
        let other = self.other_kind();
        let blobs = &references()[kind_index(other)].blobs;
        let blob = &blobs[self.rng.below(blobs.len())];
        let api = self.api;
        let g = &model(other).guid;
        let f = unsafe {
            (api.fmi2Instantiate)(
                c"foreign".as_ptr(),
                1,
                g.as_ptr(),
                null(),
                &*self.callbacks,
                0,
                0,
            )
        };
        if f.is_null() {
            self.fail(format!("a {other:?} instance could not be instantiated"));
            return;
        }
        let mut st: Fmi2FmuState = null_mut();
        let s = unsafe {
            (api.fmi2DeSerializeFMUstate)(f, blob.as_ptr() as *const c_char, blob.len(), &mut st)
        };
        if s != Fmi2Status::Ok {
            self.fail(format!(
                "a {other:?} instance refused its own serialized state"
            ));
        } else {
            let before = self.begin("fmi2SetFMUstate");
            let s = unsafe { (api.fmi2SetFMUstate)(c, st) };
            self.after(
                stats,
                "fmi2SetFMUstate",
                format!("a state of {other:?}"),
                s,
                before,
                !c.is_null(),
            );
            if s == Fmi2Status::Ok {
                self.fail(format!("fmi2SetFMUstate accepted a state of {other:?}"));
            } else {
                stats.by_kind[kind_index(self.kind())].foreign_refused += 1;
            }
            unsafe { (api.fmi2FreeFMUstate)(f, &mut st) };
        }
        unsafe { (api.fmi2FreeInstance)(f) };
    }

    /// Mutated serialized states, and whether the bytes are an unmodified state of this model.
    fn mutated_blob(&mut self) -> (Vec<u8>, String, bool) {
        if self.blobs.is_empty() || self.rng.chance(0.05) {
            let n = self.rng.below(200);
            return (
                (0..n).map(|_| self.rng.next() as u8).collect(),
                format!("random {n} bytes"),
                false,
            );
        }
        let mut b = self
            .rng
            .pick(&self.blobs.iter().collect::<Vec<_>>())
            .clone();
        match self.rng.below(7) {
            0 => (b, "valid".into(), true),
            1 => {
                let n = self.rng.below(b.len());
                b.truncate(n);
                (b, format!("truncated to {n}"), false)
            }
            2 => {
                let i = self.rng.below(b.len());
                b[i] ^= 1 << self.rng.below(8);
                (b, format!("bit flip at {i}"), false)
            }
            3 => {
                b.push(self.rng.next() as u8);
                (b, "one byte appended".into(), false)
            }
            _ => self.structured_mutation(b),
        }
    }

    /// Decodes with the library's own code, changes one field, re-encodes with a valid header
    /// and checksum: the FMU must still refuse inconsistent states or run them correctly.
    fn structured_mutation(&mut self, b: Vec<u8>) -> (Vec<u8>, String, bool) {
        let Ok(mut snap) = SavedState::deserialize(self.kind().model_type(), &b) else {
            return (b, "valid (undecodable)".into(), true);
        };
        let what;
        let r = self.rng.pick(EDGE_REALS);
        match self.rng.below(10) {
            0 => {
                snap.header.mode = self.rng.pick(&[
                    Mode::Instantiated,
                    Mode::InitializationMode,
                    Mode::StepComplete,
                    Mode::StepInProgress,
                    Mode::StepFailed,
                    Mode::StepCanceled,
                    Mode::Terminated,
                    Mode::Error,
                    Mode::Fatal,
                ]);
                what = format!("mode {:?}", snap.header.mode);
            }
            1 => {
                snap.header.time = r;
                what = format!("time {r}");
            }
            2 => {
                snap.header.stop_time = if self.rng.chance(0.5) { None } else { Some(r) };
                what = format!("stop {:?}", snap.header.stop_time);
            }
            3 => {
                // Mostly a parameter of this model.
                let p = match self
                    .model
                    .params
                    .iter()
                    .filter_map(|p| p.2)
                    .collect::<Vec<_>>()
                {
                    own if self.rng.chance(0.8) => self.rng.pick(&own),
                    _ => self.rng.pick(ParamId::ALL),
                };
                let v = match p.kind() {
                    ParamKind::Real => vbi::physics::ParamValue::Real(self.param_real(p)),
                    ParamKind::Integer => {
                        vbi::physics::ParamValue::Integer(self.rng.pick(EDGE_INTS) as i64)
                    }
                    ParamKind::Boolean => vbi::physics::ParamValue::Boolean(self.rng.chance(0.5)),
                };
                if let Some(params) = params_mut(&mut snap) {
                    let _ = params.set(p, v);
                }
                what = format!("{} = {v}", p.name());
            }
            4 if self.model.is_part() => match self.part_mutation(&mut snap) {
                Ok(w) => what = w,
                Err(reframed) => return reframed,
            },
            4 | 6 | 7 if self.kind() == ModelKind::TrainBridge => {
                let Some(s) = snap.model.downcast_mut::<TrainBridgeState>() else {
                    return (b, "valid (not a TrainBridge state)".into(), true);
                };
                what = self.train_mutation(s, r);
            }
            4 => {
                if let Some(s) = snap.model.downcast_mut::<VehicleBridgeState>() {
                    s.sim = None;
                }
                what = "no simulation".into();
            }
            5 => {
                snap.header.start_time = r;
                what = format!("start {r}");
            }
            _ if self.model.is_part() => match self.part_mutation(&mut snap) {
                Ok(w) => what = w,
                Err(reframed) => return reframed,
            },
            _ => {
                let Some(sim) = snap
                    .model
                    .downcast_mut::<VehicleBridgeState>()
                    .and_then(|s| s.sim.as_mut())
                else {
                    return (b, "valid (no sim)".into(), true);
                };
                match self.rng.below(7) {
                    0 => {
                        sim.time = r;
                        what = format!("sim.time {r}");
                    }
                    1 => {
                        sim.segment = self.rng.pick(&[0, 1, 2, 3, 4, 5, usize::MAX]);
                        what = format!("segment {}", sim.segment);
                    }
                    2 => {
                        sim.step_in_segment = self.rng.pick(&[0, 1, u64::MAX / 2, u64::MAX]);
                        what = format!("step_in_segment {}", sim.step_in_segment);
                    }
                    3 => {
                        sim.next.q.push(0.0);
                        what = "one mode too many".into();
                    }
                    4 if !sim.next.q.is_empty() => {
                        let i = self.rng.below(sim.next.q.len());
                        sim.next.q[i] = r;
                        what = format!("q[{i}] = {r}");
                    }
                    5 => {
                        sim.prev.t = r;
                        what = format!("prev.t {r}");
                    }
                    _ => {
                        sim.next.y_rate[0] = r;
                        what = format!("y_rate[0] {r}");
                    }
                }
            }
        }
        match snap.serialize() {
            Ok(bytes) => (bytes, format!("re-encoded with {what}"), false),
            Err(_) => (b, "valid".into(), true),
        }
    }

    /// One change to the state of a TrainBridge: its train, its simulation, its name.
    fn train_mutation(&mut self, s: &mut TrainBridgeState, r: f64) -> String {
        match self.rng.below(9) {
            0 => {
                s.sim = None;
                "no simulation".into()
            }
            1 => {
                s.train = None;
                "no train".into()
            }
            2 => {
                s.train_name = self.rng.pick(&["HSLM-A2", "", "/dev/zero"]).into();
                format!("train_name {:?}", s.train_name)
            }
            3 => match s.train.as_mut().and_then(|t| t.vehicles.first_mut()) {
                Some(
                    SavedVehicle::Force { offset, .. }
                    | SavedVehicle::TwoDof { offset, .. }
                    | SavedVehicle::Bogie { offset, .. },
                ) => {
                    *offset = r;
                    format!("first vehicle's offset {r}")
                }
                None => "no train (unchanged)".into(),
            },
            4 => match s.train.as_mut() {
                Some(t) => {
                    // 70 axles: more than the FMU's slots.
                    t.vehicles = vec![SavedVehicle::Force {
                        offset: 0.0,
                        axles: (0..70).map(|i| i as f64 * 3.0).collect(),
                        loads: vec![1e5; 70],
                    }];
                    "a train of 70 axles".into()
                }
                None => "no train (unchanged)".into(),
            },
            5 => match s.train.as_mut().and_then(|t| t.vehicles.first_mut()) {
                Some(SavedVehicle::Force { loads, .. }) if !loads.is_empty() => {
                    loads[0] = r;
                    format!("first load {r}")
                }
                Some(SavedVehicle::Force { axles, .. }) => {
                    axles.reverse();
                    "axles reversed".into()
                }
                Some(SavedVehicle::TwoDof { values, .. }) => {
                    values[0] = r;
                    format!("mass {r}")
                }
                Some(SavedVehicle::Bogie { values, .. }) => {
                    values[9] = r;
                    format!("bogie_distance {r}")
                }
                None => "no train (unchanged)".into(),
            },
            6 => match s.sim.as_mut() {
                Some(sim) => {
                    sim.time = r;
                    format!("sim.time {r}")
                }
                None => "no sim (unchanged)".into(),
            },
            7 => match s.sim.as_mut() {
                Some(sim) => {
                    sim.segment = self.rng.pick(&[1, 2, 99, usize::MAX]);
                    format!("segment {}", sim.segment)
                }
                None => "no sim (unchanged)".into(),
            },
            _ => match s.sim.as_mut() {
                Some(sim) if !sim.next.q.is_empty() => {
                    let i = self.rng.below(sim.next.q.len());
                    sim.next.q[i] = r;
                    if self.rng.chance(0.5) {
                        sim.next.q_acc.pop();
                    }
                    format!("q[{i}] = {r} (maybe one acceleration too few)")
                }
                _ => "no sim (unchanged)".into(),
            },
        }
    }

    /// One change to the state of a Bridge or Vehicle2DOF; `Err` carries the state re-framed
    /// under another model's GUID (valid header and checksum, foreign payload).
    fn part_mutation(&mut self, snap: &mut SavedState) -> Result<String, (Vec<u8>, String, bool)> {
        let r = self.rng.pick(EDGE_REALS);
        let other = self.other_kind();
        let time = snap.header.time;
        let m = self.rng.below(17);
        if m == 4 || m == 5 {
            let Ok(bytes) = snap.serialize() else {
                return Ok("unserializable (unchanged)".into());
            };
            let framed = state::frame(other.guid().unwrap(), &bytes[state::HEADER_LEN..]).unwrap();
            return Err((framed, format!("re-framed as a state of {other:?}"), false));
        }
        if let Some(p) = snap.model.downcast_mut::<BridgeState>() {
            return Ok(match m {
                0 => {
                    p.loads_count =
                        self.rng
                            .pick(&[0, 1, 2, 3, 8, 9, 63, 64, 65, -1, i64::MAX, i64::MIN]);
                    format!("loads_count {}", p.loads_count)
                }
                1 if self.rng.chance(0.5) => {
                    p.loads.push(LoadInput::default());
                    "one load input too many".into()
                }
                1 => {
                    p.loads.pop();
                    "one load input too few".into()
                }
                2 | 3 if !p.loads.is_empty() => {
                    let i = self.rng.below(p.loads.len());
                    let l = &mut p.loads[i];
                    match self.rng.below(4) {
                        0 => l.position = r,
                        1 => l.position_rate = r,
                        2 => l.force = r,
                        _ => l.force_rate = r,
                    }
                    format!("load input {i} field = {r}")
                }
                6 | 10 => match p.beam.as_mut() {
                    Some(b) if !b.q.is_empty() => {
                        let i = self.rng.below(b.q.len());
                        match self.rng.below(3) {
                            0 => b.q[i] = r,
                            1 => b.q_rate[i] = r,
                            _ => b.q_acc[i] = r,
                        }
                        format!("beam mode {i} = {r}")
                    }
                    _ => "no beam (unchanged)".into(),
                },
                7 => match p.beam.as_mut() {
                    Some(b) => {
                        if self.rng.chance(0.5) {
                            b.q.push(0.0);
                            b.q_rate.push(0.0);
                            b.q_acc.push(0.0);
                            "one beam mode too many".into()
                        } else {
                            b.q_acc.pop();
                            "one modal acceleration too few".into()
                        }
                    }
                    None => "no beam (unchanged)".into(),
                },
                8 => match p.beam.as_mut() {
                    Some(b) => {
                        if self.rng.chance(0.5) {
                            b.loads.push(LoadInput::default());
                            "one beam load too many".into()
                        } else {
                            b.loads.pop();
                            "one beam load too few".into()
                        }
                    }
                    None => "no beam (unchanged)".into(),
                },
                9 => {
                    if let Some(b) = p.beam.as_mut() {
                        b.t = r;
                    }
                    format!("physics time {r}")
                }
                11 => {
                    // A beam of another shape than the parameters say.
                    p.beam = Some(BeamState {
                        t: time,
                        q: vec![0.0; 5],
                        q_rate: vec![0.0; 5],
                        q_acc: vec![0.0; 5],
                        loads: vec![LoadInput::default(); 2],
                    });
                    "a beam of 5 modes and 2 loads".into()
                }
                12 => {
                    p.beam = None;
                    "no physics".into()
                }
                14 => {
                    // The per-load flags of the inferred speeds.
                    if self.rng.chance(0.5) {
                        p.derivative_given.push(true);
                        "one derivative flag too many".into()
                    } else {
                        p.derivative_given.pop();
                        "one derivative flag too few".into()
                    }
                }
                15 => {
                    // The previous communication point of the inferred speeds.
                    let prev = p.previous.get_or_insert(PreviousPoint {
                        time: time - 1e-3,
                        positions: vec![0.0; 64],
                    });
                    match self.rng.below(4) {
                        0 => {
                            prev.time = r;
                            format!("previous time {r}")
                        }
                        1 if !prev.positions.is_empty() => {
                            let i = self.rng.below(prev.positions.len());
                            prev.positions[i] = r;
                            format!("previous position {i} = {r}")
                        }
                        2 => {
                            prev.positions.pop();
                            "one previous position too few".into()
                        }
                        _ => {
                            prev.time = time;
                            "previous time = the communication time".into()
                        }
                    }
                }
                16 => {
                    p.version = self.rng.pick(&[0, 1, 3, u32::MAX]);
                    format!("state version {}", p.version)
                }
                _ => {
                    for l in p.loads.iter_mut() {
                        l.position = r;
                    }
                    format!("every load at {r}")
                }
            });
        }
        let Some(p) = snap.model.downcast_mut::<Vehicle2DofState>() else {
            return Ok("not a Bridge or Vehicle2DOF state (unchanged)".into());
        };
        Ok(match m {
            0..=3 | 6 | 7 => {
                let a = self.rng.below(2);
                let x = &mut p.rails[a];
                match self.rng.below(4) {
                    0 => x.deflection = r,
                    1 => x.deflection_rate = r,
                    2 => x.velocity = r,
                    _ => x.velocity_rate = r,
                }
                format!("rail input {a} field = {r}")
            }
            9 => {
                if let Some(v) = p.vehicle.as_mut() {
                    v.t = r;
                }
                format!("physics time {r}")
            }
            8 | 10 => match p.vehicle.as_mut() {
                Some(v) => {
                    let i = self.rng.below(2);
                    match self.rng.below(4) {
                        0 => v.body[i] = r,
                        1 => v.body_rate[i] = r,
                        2 => v.body_acc[i] = r,
                        _ => v.rails[i].velocity = r,
                    }
                    format!("vehicle dof {i} = {r}")
                }
                None => "no vehicle (unchanged)".into(),
            },
            11 => {
                p.vehicle = Some(VehicleState {
                    t: time,
                    body: [0.0; 2],
                    body_rate: [0.0; 2],
                    body_acc: [0.0; 2],
                    rails: p.rails,
                });
                "a vehicle at rest".into()
            }
            12 => {
                p.vehicle = None;
                "no physics".into()
            }
            _ => {
                p.rails = [RailInput {
                    deflection: r,
                    ..RailInput::default()
                }; 2];
                format!("rails {r}")
            }
        })
    }

    fn deserialize(&mut self, stats: &mut Stats, c: Fmi2Component) {
        let foreign = self.rng.chance(0.08);
        let (bytes, what, pristine) = if foreign {
            let other = self.other_kind();
            let blobs = &references()[kind_index(other)].blobs;
            let b = blobs[self.rng.below(blobs.len())].clone();
            (b, format!("a valid state of {other:?}"), false)
        } else {
            self.mutated_blob()
        };
        let (p, n) = match self.rng.below(12) {
            0 => (null(), 0),
            1 => (null(), bytes.len().max(1)),
            _ => (bytes.as_ptr() as *const c_char, bytes.len()),
        };
        let overwrite = !self.states.is_empty() && self.rng.chance(0.3);
        let null_out = self.rng.chance(0.05);
        let mut slot: Fmi2FmuState = if overwrite {
            self.rng.pick(&self.states)
        } else {
            null_mut()
        };
        let out: *mut Fmi2FmuState = if null_out { null_mut() } else { &mut slot };
        let before = self.begin("fmi2DeSerializeFMUstate");
        let s = unsafe { (self.api.fmi2DeSerializeFMUstate)(c, p, n, out) };
        self.after(
            stats,
            "fmi2DeSerializeFMUstate",
            format!("{what}, overwrite={overwrite}"),
            s,
            before,
            !c.is_null(),
        );
        let honest = !c.is_null() && !p.is_null() && n == bytes.len() && !null_out;
        if foreign && honest {
            if s == Fmi2Status::Ok {
                self.fail(format!("fmi2DeSerializeFMUstate accepted {what}"));
            } else {
                stats.by_kind[kind_index(self.kind())].foreign_refused += 1;
            }
        }
        if pristine && honest && s != Fmi2Status::Ok {
            let log = self.logged_since(before);
            if !log
                .iter()
                .any(|m| m.contains("illegal call sequence") || m.contains("in Model Exchange"))
            {
                self.fail(format!(
                    "fmi2DeSerializeFMUstate refused an unmodified state this model serialized: {log:?}"
                ));
            }
        }
        if s == Fmi2Status::Ok && !overwrite && !null_out {
            self.states.push(slot);
        }
    }

    /// One sequence, then the reset check.
    fn sequence(&mut self, stats: &mut Stats) {
        self.trace.clear();
        self.log.0.lock().unwrap().clear();
        let len = 5 + self.rng.below(80);
        for _ in 0..len {
            self.step(stats);
        }
        // After fmi2Reset the instance works like a fresh one.
        self.ensure_instance(stats);
        let before = self.begin("fmi2Reset");
        let s = unsafe { (self.api.fmi2Reset)(self.c) };
        self.after(stats, "fmi2Reset", "final".into(), s, before, true);
        if s != Fmi2Status::Ok {
            self.fail(format!("final fmi2Reset returned {s:?}"));
        } else {
            CALL_STARTED_MS.store(now_ms(), Ordering::SeqCst);
            let r = &references()[kind_index(self.kind())];
            let (run, reference) = if self.me {
                let run = normal_me_run(self.api, self.c, self.kind());
                (run, r.me_run.as_ref().unwrap_or(&r.run))
            } else {
                (normal_run(self.api, self.c, self.kind()), &r.run)
            };
            match run {
                Ok(out) if out == *reference => {}
                Ok(_) => self.fail(
                    "after fmi2Reset a normal run gives other outputs than a fresh instance".into(),
                ),
                Err(e) => self.fail(format!("after fmi2Reset a normal run failed: {e}")),
            }
            CALL_STARTED_MS.store(0, Ordering::SeqCst);
        }
        for mut st in std::mem::take(&mut self.states) {
            let s = unsafe { (self.api.fmi2FreeFMUstate)(self.c, &mut st) };
            if s != Fmi2Status::Ok {
                self.fail(format!("freeing a live FMU state returned {s:?}"));
            }
        }
        self.free_instance(stats);
        stats.sequences += 1;
        stats.by_kind[kind_index(self.kind())].sequences += 1;
    }
}

/// `VBI_FUZZ_SECONDS`, default 10 s (the same with or without `CI`).
fn budget() -> Duration {
    let secs = std::env::var("VBI_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(10.0);
    Duration::from_secs_f64(secs.max(0.0))
}

/// `VBI_FUZZ_MIN_CASES`, default 0: the cases run even when the budget is spent.
fn min_cases() -> u64 {
    std::env::var("VBI_FUZZ_MIN_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

/// The model fuzzed by case `case`: they take turns.
fn kind_of_case(case: u64) -> ModelKind {
    ModelKind::ALL[(case % ModelKind::ALL.len() as u64) as usize]
}

#[test]
fn random_call_sequences_keep_every_invariant() {
    start_watchdog();
    // The references of the models (fresh instances), before the clock starts.
    let refs = references();
    for (k, r) in ModelKind::ALL.iter().zip(refs) {
        assert!(!r.run.is_empty() && r.blobs.len() == 2, "{k:?}");
    }
    let base = std::env::var("VBI_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(1)
        });
    let only: Option<u64> = std::env::var("VBI_FUZZ_CASE")
        .ok()
        .and_then(|s| s.parse().ok());
    let only_kind: Option<ModelKind> = std::env::var("VBI_FUZZ_KIND").ok().map(|name| {
        ModelKind::ALL
            .into_iter()
            .find(|k| k.identifier() == name)
            .unwrap_or_else(|| panic!("VBI_FUZZ_KIND={name}: not a model of this library"))
    });
    let budget = budget();
    let min_cases = min_cases();
    println!("fuzz: base seed {base}, budget {budget:?}, at least {min_cases} cases (VBI_FUZZ_SEED={base} reproduces)");
    let mut stats = Stats::default();
    let t0 = Instant::now();
    let mut case = only.unwrap_or(0);
    let mut failures = Vec::new();
    loop {
        let kind = kind_of_case(case);
        if only.is_none() && only_kind.is_some_and(|k| k != kind) {
            case += 1;
            continue;
        }
        let seed = base ^ case.wrapping_mul(0x2545_f491_4f6c_dd1d);
        let mut d = Driver::new(seed, kind, only.is_some());
        d.sequence(&mut stats);
        for f in d.failures.drain(..) {
            failures.push(format!(
                "case {case} (VBI_FUZZ_SEED={base} VBI_FUZZ_CASE={case}): {f}"
            ));
        }
        if only.is_some()
            || failures.len() >= 3
            || (t0.elapsed() >= budget && case + 1 >= min_cases)
        {
            break;
        }
        case += 1;
    }
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "fuzz: {} sequences, {} calls in {secs:.1} s ({:.0} calls/s); statuses ok {} warning {} discard {} error {} fatal {}; DoStep OK {}",
        stats.sequences,
        stats.calls,
        stats.calls as f64 / secs,
        stats.by_status[0],
        stats.by_status[1],
        stats.by_status[2],
        stats.by_status[3],
        stats.by_status[4],
        stats.deepest.get("fmi2DoStep OK").copied().unwrap_or(0)
    );
    let ok = |k: &KindStats, f: &str| k.ok_by_fn.get(f).copied().unwrap_or(0);
    for (kind, k) in ModelKind::ALL.iter().zip(&stats.by_kind) {
        println!(
            "fuzz: {:<13} {} sequences, {} calls; OK: DoStep {}, SetRealInputDerivatives {}, GetRealOutputDerivatives {}, DeSerializeFMUstate {}, SetFMUstate {}, SetString {}, GetString {}, Model Exchange: SetContinuousStates {}, GetDerivatives {}, NewDiscreteStates {}, GetDirectionalDerivative {}; states of other models refused {}",
            kind.identifier(),
            k.sequences,
            k.calls,
            ok(k, "fmi2DoStep"),
            ok(k, "fmi2SetRealInputDerivatives"),
            ok(k, "fmi2GetRealOutputDerivatives"),
            ok(k, "fmi2DeSerializeFMUstate"),
            ok(k, "fmi2SetFMUstate"),
            ok(k, "fmi2SetString"),
            ok(k, "fmi2GetString"),
            ok(k, "fmi2SetContinuousStates"),
            ok(k, "fmi2GetDerivatives"),
            ok(k, "fmi2NewDiscreteStates"),
            ok(k, "fmi2GetDirectionalDerivative"),
            k.foreign_refused
        );
    }
    println!("fuzz: calls per function: {:?}", stats.calls_by_fn);
    assert!(
        failures.is_empty(),
        "{} failure(s):\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    if stats.sequences >= 200 {
        assert!(
            stats.calls_by_fn.len() >= 42,
            "not every function was called: {:?}",
            stats.calls_by_fn
        );
    }
    // Each model's deep paths were reached (the invariants were not checked vacuously).
    for (kind, k) in ModelKind::ALL.iter().zip(&stats.by_kind) {
        if k.sequences < 150 {
            continue;
        }
        let mut needed = vec!["fmi2DoStep", "fmi2DeSerializeFMUstate", "fmi2SetFMUstate"];
        if *kind == ModelKind::TrainBridge {
            needed.extend(["fmi2SetString", "fmi2GetString"]);
        }
        if model(*kind).nx() > 0 {
            needed.extend([
                "fmi2SetContinuousStates",
                "fmi2GetDerivatives",
                "fmi2NewDiscreteStates",
                "fmi2GetDirectionalDerivative",
            ]);
        }
        if kind.has_inputs() {
            needed.extend([
                "fmi2SetRealInputDerivatives",
                "fmi2GetRealOutputDerivatives",
            ]);
        }
        for f in needed {
            assert!(
                ok(k, f) > 0,
                "{kind:?}: no fmi2OK {f} in {} sequences",
                k.sequences
            );
        }
        assert!(
            k.foreign_refused > 0,
            "{kind:?}: no state of another model tried"
        );
    }
}

// ----- regression tests for the bugs the fuzzer found -----

use common::{guid, Raw};

/// Runs `f` on another thread and fails if it does not finish in `secs` seconds (a hang).
fn within<T: Send + 'static>(secs: u64, what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    // Build and load the library before the clock starts: on a loaded machine the first
    // `cargo build --lib` alone can take longer than the hang timeout.
    let _ = setup_env();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .unwrap_or_else(|_| panic!("{what} did not return within {secs} s (hang)"))
}

fn initialized(logging_on: bool, stop: Option<f64>) -> Raw {
    setup_env();
    let mut raw = Raw::try_new("regression", 1, &guid(), logging_on).expect("instantiate");
    raw.init(stop);
    raw
}

/// Bug 1: with logging off, a call refused with fmi2Discard (fmi2GetIntegerStatus,
/// fmi2GetBooleanStatus, fmi2GetStatus, ...) logged nothing: `log` only forced messages for
/// fmi2Error and worse. Found by the fuzzer (case "GetIntegerStatus returned Discard without
/// logging why"). Fixed in `Instance::log`.
#[test]
fn discard_is_logged_even_with_logging_off() {
    let raw = initialized(false, None);
    let mut v: c_int = 7;
    raw.clear_log();
    let s = unsafe { (raw.api.fmi2GetIntegerStatus)(raw.c, 0, &mut v) };
    assert_eq!(s, Fmi2Status::Discard);
    let msgs = raw.messages();
    assert!(
        msgs.iter().any(|e| e.status == Fmi2Status::Discard as i32
            && e.message.contains("fmi2GetIntegerStatus")),
        "{msgs:?}"
    );
    let mut b: c_int = 0;
    raw.clear_log();
    let s = unsafe { (raw.api.fmi2GetBooleanStatus)(raw.c, 0, &mut b) };
    assert_eq!(s, Fmi2Status::Discard);
    assert!(raw.last_message().contains("fmi2GetBooleanStatus"));
}

/// Bug 2: without a stop time, `fmi2DoStep(t, 1e300)` (or any step needing ~1e300 internal
/// steps) never returned: the simulation tried to integrate to the target. Now a call that
/// needs more than `max_work_per_call()` is refused at once with fmi2Error, the instance
/// unchanged.
#[test]
fn a_huge_step_is_refused_at_once_and_the_instance_goes_on() {
    let (status, msg, next) = within(30, "fmi2DoStep(0, 1e300)", || {
        let raw = initialized(false, None);
        let s = raw.do_step(0.0, 1e300);
        let msg = raw.last_message();
        let next = raw.do_step(0.0, 0.01);
        (s, msg, next)
    });
    assert_eq!(status, Fmi2Status::Error);
    assert!(msg.contains("fmi2DoStep") && msg.contains("split"), "{msg}");
    assert_eq!(
        next,
        Fmi2Status::Ok,
        "the refused step changed the instance"
    );
    for h in [f64::MAX, 1e20, 1e9] {
        let s = within(30, "a huge fmi2DoStep", move || {
            initialized(false, None).do_step(0.0, h)
        });
        assert_eq!(s, Fmi2Status::Error, "h = {h}");
    }
}

/// Bug 3: `startTime = 1e300` hung in fmi2ExitInitializationMode (and in an fmi2GetReal of
/// an output in initialization mode), which integrate from 0 to startTime.
#[test]
fn a_huge_start_time_is_refused_at_once() {
    let (get, exit, msg) = within(30, "startTime = 1e300", || {
        setup_env();
        let raw = Raw::try_new("regression", 1, &guid(), false).expect("instantiate");
        unsafe {
            assert_eq!(
                (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 1e300, 0, 0.0),
                Fmi2Status::Ok
            );
            assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), Fmi2Status::Ok);
        }
        let get = raw.get_real(&output_vrs()).err();
        let exit = unsafe { (raw.api.fmi2ExitInitializationMode)(raw.c) };
        (get, exit, raw.last_message())
    });
    assert_eq!(get, Some(Fmi2Status::Error));
    assert_eq!(exit, Fmi2Status::Error);
    assert!(msg.contains("startTime") && msg.contains("split"), "{msg}");
}

/// Bug 4: a serialized state with a valid header and checksum but inconsistent content was
/// accepted: a non-finite modal coordinate made every later output NaN with fmi2OK (a silent
/// wrong number); a communication time different from the simulation's time made fmi2GetReal
/// answer for another instant; a NaN stop time disabled the stop-time check. Found by the
/// structure-aware mutations (decode, change one field, re-encode). Fixed in
/// `Snapshot::check`.
#[test]
fn inconsistent_serialized_states_are_refused() {
    let raw = initialized(false, None);
    assert_eq!(raw.do_step(0.0, 0.05), Fmi2Status::Ok);
    let mut st: Fmi2FmuState = null_mut();
    assert_eq!(
        unsafe { (raw.api.fmi2GetFMUstate)(raw.c, &mut st) },
        Fmi2Status::Ok
    );
    let mut size = 0;
    assert_eq!(
        unsafe { (raw.api.fmi2SerializedFMUstateSize)(raw.c, st, &mut size) },
        Fmi2Status::Ok
    );
    let mut bytes = vec![0u8; size];
    assert_eq!(
        unsafe {
            (raw.api.fmi2SerializeFMUstate)(raw.c, st, bytes.as_mut_ptr() as *mut c_char, size)
        },
        Fmi2Status::Ok
    );
    let decode = || SavedState::deserialize(ModelKind::VehicleBridge.model_type(), &bytes).unwrap();
    let sim_of = |s: &mut SavedState| {
        s.model
            .downcast_mut::<VehicleBridgeState>()
            .unwrap()
            .sim
            .as_mut()
            .unwrap()
            .next
            .q[0] = f64::NAN
    };
    let mut nan_q = decode();
    sim_of(&mut nan_q);
    let mut other_time = decode();
    other_time.header.time += 0.01;
    let mut nan_stop = decode();
    nan_stop.header.stop_time = Some(f64::NAN);
    for (what, snap) in [
        ("NaN q", nan_q),
        ("time mismatch", other_time),
        ("NaN stop", nan_stop),
    ] {
        let b = snap.serialize().unwrap();
        let mut out: Fmi2FmuState = null_mut();
        raw.clear_log();
        let s = unsafe {
            (raw.api.fmi2DeSerializeFMUstate)(raw.c, b.as_ptr() as *const c_char, b.len(), &mut out)
        };
        assert_eq!(s, Fmi2Status::Error, "{what} was accepted");
        assert!(out.is_null());
        assert!(
            raw.last_message().contains("inconsistent")
                || raw.last_message().contains("non-finite"),
            "{what}: {}",
            raw.last_message()
        );
    }
    // The untouched state still round-trips.
    let mut out: Fmi2FmuState = null_mut();
    let s = unsafe {
        (raw.api.fmi2DeSerializeFMUstate)(
            raw.c,
            bytes.as_ptr() as *const c_char,
            bytes.len(),
            &mut out,
        )
    };
    assert_eq!(s, Fmi2Status::Ok);
    unsafe {
        assert_eq!((raw.api.fmi2SetFMUstate)(raw.c, out), Fmi2Status::Ok);
        assert_eq!((raw.api.fmi2FreeFMUstate)(raw.c, &mut out), Fmi2Status::Ok);
        assert_eq!((raw.api.fmi2FreeFMUstate)(raw.c, &mut st), Fmi2Status::Ok);
    }
    assert!(raw.outputs().iter().all(|x| x.is_finite()));
}

// ----- Bridge and Vehicle2DOF -----

use common::{vr_of, Fmi2Status as S};

fn initialized_part(kind: ModelKind) -> Raw {
    setup_env();
    let mut raw = Raw::try_new("regression", 1, &guid_of(kind), false).expect("instantiate");
    raw.init(None);
    raw
}

/// The serialized state of `raw` deserializes and restores (`fmi2OK`).
fn round_trips(raw: &Raw) -> bool {
    raw.restore_serialized(&raw.serialized_state()) == S::Ok
}

/// Bug 5: a Bridge state re-encoded with `beam.modes = 2^31 − 1` (valid header and checksum)
/// was accepted by fmi2DeSerializeFMUstate, and fmi2SetFMUstate then hung building a beam of
/// 2^31 modes (the fuzzer's watchdog: seed 20261213, "re-encoded with beam.modes =
/// 2147483647"). A state with a physics state is now refused at once unless every parameter
/// of the model is valid (`check_part_snapshot`). Vehicle2DOF likewise.
#[test]
fn a_part_state_with_invalid_parameters_is_refused_at_once() {
    for (kind, p, v) in [
        (
            ModelKind::Bridge,
            ParamId::BeamModes,
            vbi::physics::ParamValue::Integer(i32::MAX as i64),
        ),
        (
            ModelKind::Vehicle2DOF,
            ParamId::VehicleMass,
            vbi::physics::ParamValue::Real(-1.0),
        ),
    ] {
        let (status, msg) = within(30, "restoring a state with invalid parameters", move || {
            let raw = initialized_part(kind);
            assert_eq!(raw.do_step(0.0, 0.01), S::Ok);
            let bytes = raw.serialized_state();
            let mut snap = SavedState::deserialize(kind.model_type(), &bytes).unwrap();
            params_mut(&mut snap).unwrap().set(p, v).unwrap();
            let bad = snap.serialize().unwrap();
            raw.clear_log();
            let s = raw.restore_serialized(&bad);
            let msg = raw.last_message();
            // The instance goes on, and its own state still round-trips.
            assert_eq!(raw.do_step(0.01, 0.01), S::Ok);
            assert!(round_trips(&raw));
            (s, msg)
        });
        assert_eq!(status, S::Error, "{kind:?}");
        assert!(
            msg.contains("fmi2DeSerializeFMUstate") && msg.contains(p.name()),
            "{kind:?}: {msg}"
        );
    }
}

/// Bug 6: finite inputs that overflow the model gave non-finite numbers with fmi2OK:
/// `rail[1].velocity = −1.8e308` made `Q1` = c·(ż − ṙ) = inf (fuzzer, seed 20261213 case
/// 7379: "fmi2GetReal OK but output 1000 = inf"), and the infinite accelerations made the
/// FMU's own serialized state undeserializable (seed 1797139683986550660 cases 22139, 22802:
/// "refused an unmodified state this model serialized"). Now such an input is refused and
/// undone, an output that is not finite is refused, and an initialization with such inputs
/// fails.
#[test]
fn overflowing_inputs_are_refused_and_give_no_non_finite_number() {
    // Vehicle2DOF after initialization: refused, the inputs unchanged.
    let raw = initialized_part(ModelKind::Vehicle2DOF);
    let v1 = vr_of(ModelKind::Vehicle2DOF, "rail[1].velocity");
    let q1 = vr_of(ModelKind::Vehicle2DOF, "Q1");
    raw.clear_log();
    assert_eq!(raw.set_real(&[v1], &[f64::MAX]), S::Error);
    let msg = raw.last_message();
    assert!(
        msg.contains("fmi2SetReal") && msg.contains("overflow"),
        "{msg}"
    );
    assert_eq!(raw.get_real(&[v1]).unwrap(), vec![0.0]);
    assert!(raw.get_real(&[q1]).unwrap()[0].is_finite());
    assert_eq!(raw.do_step(0.0, 0.01), S::Ok);
    assert!(round_trips(&raw));

    // Bridge: a force of 1.8e308 then −1.8e308 overflows the modal accelerations.
    let raw = initialized_part(ModelKind::Bridge);
    let b = |n: &str| vr_of(ModelKind::Bridge, n);
    let (x1, f1) = (b("load[1].position"), b("load[1].force"));
    let first = raw.set_real(&[x1, f1], &[52.5, f64::MAX]);
    let second = raw.set_real(&[f1], &[f64::MIN]);
    assert!(
        first == S::Error || second == S::Error,
        "{first:?} {second:?}"
    );
    assert!(raw.last_message().contains("overflow"));
    let a_mid = raw.get_real(&[b("a_mid")]);
    assert!(a_mid.is_err() || a_mid.unwrap()[0].is_finite());
    assert!(round_trips(&raw));

    // Vehicle2DOF in initialization mode (no physics yet: accepted), then refused where it
    // is used: the outputs and fmi2ExitInitializationMode.
    setup_env();
    let raw = Raw::try_new("regression", 1, &guid_of(ModelKind::Vehicle2DOF), false).unwrap();
    unsafe {
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.0, 0, 0.0),
            S::Ok
        );
        assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), S::Ok);
    }
    assert_eq!(raw.set_real(&[v1], &[f64::MIN]), S::Ok);
    raw.clear_log();
    assert_eq!(raw.get_real(&[q1]), Err(S::Error));
    assert!(
        raw.last_message().contains("overflow"),
        "{}",
        raw.last_message()
    );
    assert_eq!(
        unsafe { (raw.api.fmi2ExitInitializationMode)(raw.c) },
        S::Error
    );
    assert!(
        raw.last_message().contains("overflow"),
        "{}",
        raw.last_message()
    );
}

/// Bug 7: a step that overflowed (finite inputs with a huge derivative: the extrapolated
/// rail deflection or load position becomes infinite) left non-finite numbers in the
/// instance: in state `error` fmi2GetReal returned them with fmi2OK and the FMU state
/// fmi2GetFMUstate saved could not be deserialized; an off-beam load whose position overflowed
/// even stepped on with fmi2OK and an infinite `load[1].position`. Now such a step fails and
/// the instance keeps the state of its last successful communication point.
#[test]
fn an_overflowing_step_fails_and_keeps_the_last_good_state() {
    // Vehicle2DOF: rail[1].deflection rising at 1.8e308 m/s.
    let raw = initialized_part(ModelKind::Vehicle2DOF);
    let v = |n: &str| vr_of(ModelKind::Vehicle2DOF, n);
    let d1 = v("rail[1].deflection");
    assert_eq!(raw.set_input_derivatives(&[d1], &[1], &[f64::MAX]), S::Ok);
    assert_eq!(raw.do_step(0.0, 0.01), S::Error);
    assert!(raw.last_message().contains("fmi2DoStep"));
    // (fmi2GetRealStatus is not allowed in state error: the FMU state tells the time.)
    let time = |raw: &Raw, kind: ModelKind| {
        SavedState::deserialize(kind.model_type(), &raw.serialized_state()).unwrap()
    };
    assert_eq!(time(&raw, ModelKind::Vehicle2DOF).header.time, 0.0);
    let outs: Vec<u32> = [
        "Q1",
        "Q2",
        "u",
        "theta",
        "u_rate",
        "theta_rate",
        "rail[1].deflection",
    ]
    .iter()
    .map(|n| v(n))
    .collect();
    let values = raw.get_real(&outs).unwrap();
    assert!(values.iter().all(|x| x.is_finite()), "{values:?}");
    assert!(round_trips(&raw));

    // Bridge: an off-beam load moving at 1.8e308 m/s; its position overflows within 2 s.
    let raw = initialized_part(ModelKind::Bridge);
    let b = |n: &str| vr_of(ModelKind::Bridge, n);
    let x1 = b("load[1].position");
    assert_eq!(raw.set_real(&[x1], &[200.0]), S::Ok);
    assert_eq!(raw.set_input_derivatives(&[x1], &[1], &[f64::MAX]), S::Ok);
    let mut failed = None;
    for k in 0..40 {
        let s = raw.do_step(k as f64 * 0.05, 0.05);
        assert!(raw.get_real(&[x1]).unwrap()[0].is_finite(), "step {k}");
        if s != S::Ok {
            failed = Some((k, s, raw.last_message()));
            break;
        }
    }
    let (k, s, msg) = failed.expect("the position never overflowed");
    assert_eq!(s, S::Error);
    assert!(
        msg.contains("fmi2DoStep") && msg.contains("overflow"),
        "{msg}"
    );
    let snap = time(&raw, ModelKind::Bridge);
    assert_eq!(snap.header.time, k as f64 * 0.05);
    let beam_t = snap
        .model
        .downcast_ref::<BridgeState>()
        .unwrap()
        .beam
        .as_ref()
        .unwrap()
        .t;
    assert_eq!(beam_t, k as f64 * 0.05);
    assert!(round_trips(&raw));
}

/// A Bridge state whose inferred-speed part does not fit (valid header and checksum) is
/// refused by fmi2DeSerializeFMUstate with its reason, and the instance goes on: the previous
/// communication point at or after the state's time, non-finite, with a position missing, or
/// a derivative flag missing, or another state version.
#[test]
fn a_bridge_state_with_an_inconsistent_inferred_speed_is_refused() {
    type Change = fn(&mut BridgeState, f64);
    let changes: [(Change, &str); 5] = [
        (
            |s, t| s.previous.as_mut().unwrap().time = t,
            "previous communication point",
        ),
        (
            |s, _| s.previous.as_mut().unwrap().time = f64::NAN,
            "previous communication point",
        ),
        (
            |s, _| {
                s.previous.as_mut().unwrap().positions.pop();
            },
            "previous communication point",
        ),
        (
            |s, _| {
                s.derivative_given.pop();
            },
            "wrong number of loads",
        ),
        (|s, _| s.version += 1, "Bridge state version"),
    ];
    for (change, needle) in changes {
        let kind = ModelKind::Bridge;
        let raw = initialized_part(kind);
        let x = BridgeVar::LoadPosition(0).vr();
        for k in 0..3 {
            assert_eq!(raw.set_real(&[x], &[10.0 + k as f64]), S::Ok);
            assert_eq!(raw.do_step(k as f64 * 0.01, 0.01), S::Ok);
        }
        let bytes = raw.serialized_state();
        let mut snap = SavedState::deserialize(kind.model_type(), &bytes).unwrap();
        let time = snap.header.time;
        let state = snap.model.downcast_mut::<BridgeState>().unwrap();
        assert!(state.previous.is_some());
        change(state, time);
        let bad = snap.serialize().unwrap();
        raw.clear_log();
        assert_eq!(raw.restore_serialized(&bad), S::Error, "{needle}");
        let msg = raw.last_message();
        assert!(msg.contains(needle), "{msg}");
        assert_eq!(raw.do_step(0.03, 0.01), S::Ok);
        assert!(round_trips(&raw));
    }
}
