//! The FMU through raw `dlopen`ed symbols: every refused call returns `fmi2Error` (or null
//! from `fmi2Instantiate`) with a clear log message, and never crashes.

mod common;

use common::{api, guid, output_vrs, vr, Fmi2CallbackFunctions, Fmi2Status, Raw};
use std::ffi::{c_char, c_int, CStr, CString};
use std::ptr::{null, null_mut};

const ERROR: Fmi2Status = Fmi2Status::Error;
const OK: Fmi2Status = Fmi2Status::Ok;

fn assert_logged(raw: &Raw, needles: &[&str]) {
    let msgs = raw.messages();
    assert!(
        msgs.iter()
            .any(|e| needles.iter().all(|n| e.message.contains(n))),
        "no message containing {needles:?}; got {msgs:#?}"
    );
}

#[test]
fn exports_exactly_the_fmi2_and_fmi3_functions() {
    let out = match std::process::Command::new("nm")
        .args(["-D", "--defined-only"])
        .arg(&common::packed().so)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("nm not available ({e}); skipping the symbol check");
            return;
        }
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let mut names: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().nth(2))
        .collect();
    names.sort();
    let mut expected = vec![
        "fmi2GetTypesPlatform",
        "fmi2GetVersion",
        "fmi2SetDebugLogging",
        "fmi2Instantiate",
        "fmi2FreeInstance",
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2Reset",
        "fmi2GetReal",
        "fmi2GetInteger",
        "fmi2GetBoolean",
        "fmi2GetString",
        "fmi2SetReal",
        "fmi2SetInteger",
        "fmi2SetBoolean",
        "fmi2SetString",
        "fmi2GetFMUstate",
        "fmi2SetFMUstate",
        "fmi2FreeFMUstate",
        "fmi2SerializedFMUstateSize",
        "fmi2SerializeFMUstate",
        "fmi2DeSerializeFMUstate",
        "fmi2GetDirectionalDerivative",
        "fmi2SetRealInputDerivatives",
        "fmi2GetRealOutputDerivatives",
        "fmi2DoStep",
        "fmi2CancelStep",
        "fmi2GetStatus",
        "fmi2GetRealStatus",
        "fmi2GetIntegerStatus",
        "fmi2GetBooleanStatus",
        "fmi2GetStringStatus",
        "fmi2SetTime",
        "fmi2SetContinuousStates",
        "fmi2EnterEventMode",
        "fmi2NewDiscreteStates",
        "fmi2EnterContinuousTimeMode",
        "fmi2CompletedIntegratorStep",
        "fmi2GetDerivatives",
        "fmi2GetEventIndicators",
        "fmi2GetContinuousStates",
        "fmi2GetNominalsOfContinuousStates",
    ];
    // The FMI 3.0 functions of the same library (src/fmi3).
    expected.extend(vbi::fmi3::machine::Func3::ALL.iter().map(|f| f.name()));
    expected.extend([
        "fmi3GetVersion",
        "fmi3InstantiateModelExchange",
        "fmi3InstantiateCoSimulation",
        "fmi3InstantiateScheduledExecution",
        "fmi3FreeInstance",
    ]);
    expected.sort();
    assert_eq!(names, expected);
}

#[test]
fn version_and_platform() {
    let a = api();
    unsafe {
        assert_eq!(
            CStr::from_ptr((a.fmi2GetVersion)()).to_str().unwrap(),
            "2.0"
        );
        assert_eq!(
            CStr::from_ptr((a.fmi2GetTypesPlatform)()).to_str().unwrap(),
            "default"
        );
    }
}

#[test]
fn instantiate_refuses_bad_arguments() {
    // Wrong GUID.
    let wrong = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    let log = Raw::try_new("wrong-guid", 1, &wrong, false)
        .err()
        .expect("null");
    assert!(
        log.iter()
            .any(|e| e.message.contains("GUID") && e.status == 3),
        "{log:?}"
    );
    // Model Exchange for the halves, which implement Co-Simulation only.
    for kind in [common::ModelKind::Bridge, common::ModelKind::Vehicle2DOF] {
        let log = Raw::try_new("me", 0, &common::guid_of(kind), false)
            .err()
            .expect("null");
        assert!(
            log.iter().any(|e| e.message.contains("fmi2ModelExchange")
                && e.message.contains("Co-Simulation only")
                && e.message.contains(kind.identifier())),
            "{log:?}"
        );
    }
    // Not an fmi2Type.
    let log = Raw::try_new("seven", 7, &guid(), false)
        .err()
        .expect("null");
    assert!(
        log.iter().any(|e| e.message.contains("fmuType 7")),
        "{log:?}"
    );
    // Blank name.
    let log = Raw::try_new("  ", 1, &guid(), false).err().expect("null");
    assert!(
        log.iter().any(|e| e.message.contains("instanceName")),
        "{log:?}"
    );

    let a = api();
    let name = CString::new("x").unwrap();
    let g = guid();
    unsafe {
        // No callbacks at all, and callbacks without a logger: null, no crash.
        assert!((a.fmi2Instantiate)(name.as_ptr(), 1, g.as_ptr(), null(), null(), 0, 0).is_null());
        let no_logger = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: null_mut(),
        };
        assert!(
            (a.fmi2Instantiate)(name.as_ptr(), 1, g.as_ptr(), null(), &no_logger, 0, 0).is_null()
        );
        // Null name or GUID with a logger: null, logged.
        let log = Box::new(common::Log::default());
        let cb = common::recording_callbacks(&log);
        assert!((a.fmi2Instantiate)(null(), 1, g.as_ptr(), null(), &cb, 0, 0).is_null());
        assert!((a.fmi2Instantiate)(name.as_ptr(), 1, null(), null(), &cb, 0, 0).is_null());
        let msgs = log.0.lock().unwrap().clone();
        assert!(msgs
            .iter()
            .any(|e| e.message.contains("instanceName is a null pointer")));
        assert!(msgs
            .iter()
            .any(|e| e.message.contains("fmuGUID is a null pointer")));
    }
}

#[test]
fn null_instance_is_an_error_everywhere() {
    let a = api();
    let c = null_mut();
    let vr = [0u32];
    let mut r = [0.0];
    let mut i = [0 as c_int];
    let mut s: [*const c_char; 1] = [null()];
    let mut st = null_mut();
    let mut size = 0usize;
    let mut status = OK;
    unsafe {
        (a.fmi2FreeInstance)(c);
        let results = [
            (a.fmi2SetDebugLogging)(c, 1, 0, null()),
            (a.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0),
            (a.fmi2EnterInitializationMode)(c),
            (a.fmi2ExitInitializationMode)(c),
            (a.fmi2Terminate)(c),
            (a.fmi2Reset)(c),
            (a.fmi2GetReal)(c, vr.as_ptr(), 1, r.as_mut_ptr()),
            (a.fmi2GetInteger)(c, vr.as_ptr(), 1, i.as_mut_ptr()),
            (a.fmi2GetBoolean)(c, vr.as_ptr(), 1, i.as_mut_ptr()),
            (a.fmi2GetString)(c, vr.as_ptr(), 1, s.as_mut_ptr()),
            (a.fmi2SetReal)(c, vr.as_ptr(), 1, r.as_ptr()),
            (a.fmi2SetInteger)(c, vr.as_ptr(), 1, i.as_ptr()),
            (a.fmi2SetBoolean)(c, vr.as_ptr(), 1, i.as_ptr()),
            (a.fmi2SetString)(c, vr.as_ptr(), 1, s.as_ptr()),
            (a.fmi2GetFMUstate)(c, &mut st),
            (a.fmi2SetFMUstate)(c, st),
            (a.fmi2FreeFMUstate)(c, &mut st),
            (a.fmi2SerializedFMUstateSize)(c, st, &mut size),
            (a.fmi2SerializeFMUstate)(c, st, null_mut(), 0),
            (a.fmi2DeSerializeFMUstate)(c, null(), 0, &mut st),
            (a.fmi2GetDirectionalDerivative)(c, null(), 0, null(), 0, null(), null_mut()),
            (a.fmi2SetRealInputDerivatives)(c, null(), 0, null(), null()),
            (a.fmi2GetRealOutputDerivatives)(c, null(), 0, null(), null_mut()),
            (a.fmi2DoStep)(c, 0.0, 1e-3, 0),
            (a.fmi2CancelStep)(c),
            (a.fmi2GetStatus)(c, 0, &mut status),
            (a.fmi2GetRealStatus)(c, 2, r.as_mut_ptr()),
            (a.fmi2GetIntegerStatus)(c, 0, i.as_mut_ptr()),
            (a.fmi2GetBooleanStatus)(c, 3, i.as_mut_ptr()),
            (a.fmi2GetStringStatus)(c, 1, s.as_mut_ptr()),
        ];
        for (k, r) in results.iter().enumerate() {
            assert_eq!(*r, ERROR, "function #{k}");
        }
    }
}

#[test]
fn illegal_call_sequences_are_refused_and_leave_the_state_unchanged() {
    let mut raw = Raw::new("sequence");
    let a = raw.api;
    let c = raw.c;
    unsafe {
        // instantiated: no stepping, no getters, no exit, no terminate.
        assert_eq!(raw.do_step(0.0, 1e-3), ERROR);
        assert_logged(
            &raw,
            &["illegal call sequence", "fmi2DoStep", "instantiated"],
        );
        assert_eq!(raw.get_real(&output_vrs()), Err(ERROR));
        assert_logged(
            &raw,
            &["illegal call sequence", "fmi2GetReal", "instantiated"],
        );
        assert_eq!((a.fmi2ExitInitializationMode)(c), ERROR);
        assert_eq!((a.fmi2Terminate)(c), ERROR);
        assert_eq!((a.fmi2CancelStep)(c), ERROR);
        assert_logged(&raw, &["illegal call sequence", "fmi2CancelStep"]);
        let mut t = 0.0;
        assert_eq!((a.fmi2GetRealStatus)(c, 2, &mut t), ERROR);

        // initializationMode: no setup, no step.
        assert_eq!((a.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((a.fmi2EnterInitializationMode)(c), OK);
        assert_eq!((a.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0), ERROR);
        assert_logged(&raw, &["fmi2SetupExperiment", "initializationMode"]);
        assert_eq!((a.fmi2EnterInitializationMode)(c), ERROR);
        assert_eq!(raw.do_step(0.0, 1e-3), ERROR);
        assert_eq!((a.fmi2ExitInitializationMode)(c), OK);

        // stepComplete: works after all the refused calls.
        assert_eq!(raw.do_step(0.0, 1e-3), OK);
        assert_eq!((a.fmi2EnterInitializationMode)(c), ERROR);
        assert_eq!((a.fmi2GetRealStatus)(c, 2, &mut t), OK);
        assert_eq!(t, 1e-3);
        assert_eq!((a.fmi2Terminate)(c), OK);

        // terminated: no step, no second terminate; getters and reset work.
        assert_eq!(raw.do_step(1e-3, 1e-3), ERROR);
        assert_logged(&raw, &["illegal call sequence", "fmi2DoStep", "terminated"]);
        assert_eq!((a.fmi2Terminate)(c), ERROR);
        assert!(raw.get_real(&output_vrs()).is_ok());
        assert_eq!((a.fmi2Reset)(c), OK);
        raw.init(None);
        assert_eq!(raw.do_step(0.0, 1e-3), OK);
    }
    assert!(raw
        .messages()
        .iter()
        .all(|e| !e.message.contains("BAD FORMAT")));
}

#[test]
fn null_arrays_and_zero_lengths() {
    let mut raw = Raw::new("arrays");
    raw.init(None);
    let a = raw.api;
    let c = raw.c;
    let vrs = [vr("Q1"), vr("Q2")];
    let mut r = [0.0; 2];
    unsafe {
        assert_eq!((a.fmi2GetReal)(c, null(), 2, r.as_mut_ptr()), ERROR);
        assert_logged(&raw, &["fmi2GetReal", "vr[] is a null pointer"]);
        assert_eq!((a.fmi2GetReal)(c, vrs.as_ptr(), 2, null_mut()), ERROR);
        assert_logged(&raw, &["fmi2GetReal", "value[] is a null pointer"]);
        assert_eq!((a.fmi2GetInteger)(c, vrs.as_ptr(), 1, null_mut()), ERROR);
        assert_eq!((a.fmi2GetBoolean)(c, null(), 1, null_mut()), ERROR);
        assert_eq!((a.fmi2GetString)(c, vrs.as_ptr(), 1, null_mut()), ERROR);
        assert_eq!((a.fmi2SetReal)(c, vrs.as_ptr(), 1, null()), ERROR);
        assert_eq!((a.fmi2SetInteger)(c, null(), 1, null()), ERROR);
        assert_eq!((a.fmi2SetBoolean)(c, null(), 1, null()), ERROR);
        assert_eq!((a.fmi2SetString)(c, null(), 1, null()), ERROR);
        assert_eq!((a.fmi2SetDebugLogging)(c, 1, 2, null()), ERROR);
        assert_logged(&raw, &["categories[] is a null pointer"]);
        let cats = [null::<c_char>()];
        assert_eq!((a.fmi2SetDebugLogging)(c, 1, 1, cats.as_ptr()), ERROR);
        assert_logged(&raw, &["categories[0] is a null pointer"]);

        // nvr = 0: a valid no-op, whatever the pointers.
        assert_eq!((a.fmi2GetReal)(c, null(), 0, null_mut()), OK);
        assert_eq!((a.fmi2GetInteger)(c, null(), 0, null_mut()), OK);
        assert_eq!((a.fmi2GetBoolean)(c, null(), 0, null_mut()), OK);
        assert_eq!((a.fmi2GetString)(c, null(), 0, null_mut()), OK);
        assert_eq!((a.fmi2SetReal)(c, null(), 0, null()), OK);
        assert_eq!((a.fmi2SetInteger)(c, null(), 0, null()), OK);
        assert_eq!((a.fmi2SetBoolean)(c, null(), 0, null()), OK);
        assert_eq!((a.fmi2SetString)(c, null(), 0, null()), OK);
        assert_eq!((a.fmi2SetDebugLogging)(c, 0, 0, null()), OK);

        // Out-parameters of the status functions.
        assert_eq!((a.fmi2GetRealStatus)(c, 2, null_mut()), ERROR);
        assert_eq!((a.fmi2GetBooleanStatus)(c, 3, null_mut()), ERROR);
        assert_eq!((a.fmi2GetStatus)(c, 0, null_mut()), ERROR);
    }
    assert!(raw.get_real(&vrs).is_ok());
}

#[test]
fn unknown_value_references_and_wrong_types() {
    let mut raw = Raw::new("vrs");
    let a = raw.api;
    let c = raw.c;
    unsafe {
        assert_eq!(raw.set_real(&[9999], &[1.0]), ERROR);
        assert_logged(&raw, &["fmi2SetReal", "unknown value reference 9999"]);
        // Integer parameter through SetReal.
        assert_eq!(raw.set_real(&[vr("beam.modes")], &[3.0]), ERROR);
        assert_logged(&raw, &["beam.modes", "Integer", "not Real"]);
        // Output set: refused.
        assert_eq!(raw.set_real(&[vr("Q1")], &[3.0]), ERROR);
        assert_logged(&raw, &["Q1", "output"]);
        raw.init(None);
        assert_eq!(raw.get_real(&[vr("Q1"), 123_456]), Err(ERROR));
        assert_logged(&raw, &["fmi2GetReal", "unknown value reference 123456"]);
        let mut n = [0 as c_int];
        let bad = [vr("vehicle.mass")];
        assert_eq!(
            (a.fmi2GetInteger)(c, bad.as_ptr(), 1, n.as_mut_ptr()),
            ERROR
        );
        assert_logged(&raw, &["vehicle.mass", "not Integer"]);
        let mut s = [null::<c_char>()];
        assert_eq!((a.fmi2GetString)(c, bad.as_ptr(), 1, s.as_mut_ptr()), ERROR);
        assert_logged(&raw, &["not String"]);
        let unknown = [77_777u32];
        assert_eq!(
            (a.fmi2GetBoolean)(c, unknown.as_ptr(), 1, n.as_mut_ptr()),
            ERROR
        );
        // Still fine afterwards.
        assert!(raw.get_real(&[vr("Q1")]).is_ok());
    }
}

#[test]
fn fixed_parameters_cannot_be_set_after_initialization() {
    let mut raw = Raw::new("fixed");
    assert_eq!(raw.set_real(&[vr("vehicle.mass")], &[30000.0]), OK);
    raw.init(None);
    assert_eq!(raw.get_real(&[vr("vehicle.mass")]), Ok(vec![30000.0]));
    assert_eq!(raw.set_real(&[vr("vehicle.mass")], &[1.0]), ERROR);
    assert_logged(&raw, &["vehicle.mass", "fixed", "after initialization"]);
    let modes = [vr("beam.modes")];
    let three = [3 as c_int];
    let s = unsafe { (raw.api.fmi2SetInteger)(raw.c, modes.as_ptr(), 1, three.as_ptr()) };
    assert_eq!(s, ERROR);
    assert_eq!(raw.get_real(&[vr("vehicle.mass")]), Ok(vec![30000.0]));
    assert_eq!(raw.do_step(0.0, 1e-3), OK);
}

#[test]
fn invalid_parameter_fails_exit_initialization_naming_it() {
    let raw = Raw::new("invalid");
    let a = raw.api;
    let c = raw.c;
    unsafe {
        assert_eq!(raw.set_real(&[vr("vehicle.mass")], &[-5.0]), OK);
        assert_eq!((a.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!((a.fmi2EnterInitializationMode)(c), OK);
        // Outputs cannot be computed before initialization either.
        assert_eq!(raw.get_real(&[vr("Q1")]), Err(ERROR));
        assert_logged(&raw, &["outputs are not available", "vehicle.mass"]);
        assert_eq!((a.fmi2ExitInitializationMode)(c), ERROR);
        assert_logged(&raw, &["fmi2ExitInitializationMode", "vehicle.mass", "-5"]);
        // error state: no stepping; reset recovers.
        assert_eq!(raw.do_step(0.0, 1e-3), ERROR);
        assert_logged(&raw, &["illegal call sequence", "error"]);
        assert_eq!((a.fmi2Reset)(c), OK);
        assert_eq!(raw.get_real(&[vr("vehicle.mass")]).err(), Some(ERROR)); // instantiated
    }
    // An integer out of range and a NaN are named too.
    for (name, set) in [
        (
            "beam.modes",
            Box::new(|r: &Raw| unsafe {
                let v = [vr("beam.modes")];
                (r.api.fmi2SetInteger)(r.c, v.as_ptr(), 1, [0 as c_int].as_ptr())
            }) as Box<dyn Fn(&Raw) -> Fmi2Status>,
        ),
        (
            "beam.EI",
            Box::new(|r: &Raw| r.set_real(&[vr("beam.EI")], &[f64::NAN])),
        ),
    ] {
        let raw = Raw::new(name);
        assert_eq!(set(&raw), OK);
        unsafe {
            assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), OK);
            assert_eq!((raw.api.fmi2ExitInitializationMode)(raw.c), ERROR);
        }
        assert_logged(&raw, &[name]);
    }
}

#[test]
fn do_step_checks_time_step_size_and_stop_time() {
    let mut raw = Raw::new("steps");
    raw.init(Some(0.01));
    assert_eq!(raw.do_step(0.5, 1e-3), ERROR);
    assert_logged(&raw, &["currentCommunicationPoint = 0.5", "does not match"]);
    assert_eq!(raw.do_step(0.0, 0.0), ERROR);
    assert_logged(&raw, &["communicationStepSize = 0"]);
    assert_eq!(raw.do_step(0.0, -1e-3), ERROR);
    assert_eq!(raw.do_step(0.0, f64::NAN), ERROR);
    assert_eq!(raw.do_step(0.0, f64::INFINITY), ERROR);
    assert_eq!(raw.do_step(f64::NAN, 1e-3), ERROR);
    assert_eq!(raw.do_step(0.0, 0.02), ERROR);
    assert_logged(&raw, &["past stopTime = 0.01"]);
    // Within the tolerance of the FMU's time: accepted.
    assert_eq!(raw.do_step(1e-13, 1e-3), OK);
    // Ten steps of 1 ms, the last one lands on stopTime up to rounding.
    let mut t = 1e-13 + 1e-3;
    for _ in 1..10 {
        assert_eq!(raw.do_step(t, 1e-3), OK, "{}", raw.last_message());
        t += 1e-3;
    }
    assert_eq!(raw.do_step(t, 1e-3), ERROR, "past the stop time");
    assert!(raw.outputs().iter().all(|x| x.is_finite()));
}

#[test]
fn setup_experiment_checks_its_times() {
    let raw = Raw::new("setup");
    unsafe {
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, -1.0, 0, 0.0),
            ERROR
        );
        assert_logged(&raw, &["startTime = -1"]);
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 1.0, 1, 0.5),
            ERROR
        );
        assert_logged(&raw, &["stopTime = 0.5"]);
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 1, 1e-6, 0.0, 1, 1.0),
            OK
        );
    }
}

#[test]
fn start_time_after_zero_continues_the_same_trajectory() {
    let h = 1e-3;
    let mut from_zero = Raw::new("zero");
    from_zero.init(None);
    for k in 0..200 {
        assert_eq!(from_zero.do_step(k as f64 * h, h), OK);
    }
    let raw = Raw::new("later");
    unsafe {
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.2, 0, 0.0),
            OK
        );
        assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), OK);
        assert_eq!((raw.api.fmi2ExitInitializationMode)(raw.c), OK);
    }
    assert_eq!(raw.do_step(0.0, h), ERROR, "time starts at startTime");
    let a = from_zero.outputs();
    let b = raw.outputs();
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1e-9), "{x} vs {y}");
    }
}

#[test]
fn logging_categories() {
    let raw = Raw::try_new("quiet", 1, &guid(), false).unwrap();
    let a = raw.api;
    let c = raw.c;
    unsafe {
        assert_eq!((a.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert!(raw.messages().is_empty(), "logging off: no event messages");
        // Errors are logged even with logging off.
        assert_eq!(raw.do_step(0.0, 1.0), ERROR);
        assert_eq!(raw.messages().len(), 1);
        assert_eq!(raw.messages()[0].status, 3);
        assert_eq!(raw.messages()[0].category, "logStatusError");
        assert_eq!(raw.messages()[0].instance, "quiet");

        let unknown = CString::new("logNonsense").unwrap();
        let cats = [unknown.as_ptr()];
        assert_eq!((a.fmi2SetDebugLogging)(c, 1, 1, cats.as_ptr()), ERROR);
        assert_logged(&raw, &["unknown log category 'logNonsense'"]);

        let events = CString::new("logEvents").unwrap();
        let cats = [events.as_ptr()];
        assert_eq!((a.fmi2SetDebugLogging)(c, 1, 1, cats.as_ptr()), OK);
        raw.clear_log();
        assert_eq!((a.fmi2EnterInitializationMode)(c), OK);
        let msgs = raw.messages();
        assert!(
            msgs.iter()
                .any(|e| e.category == "logEvents" && e.status == 0),
            "{msgs:?}"
        );

        // Warnings are a separate category: off, so a range warning is not logged...
        raw.clear_log();
        assert_eq!(raw.set_real(&[vr("gravity")], &[-1.0]), OK);
        assert!(raw.messages().is_empty(), "{:?}", raw.messages());
        // ...until logAll is on.
        let all = CString::new("logAll").unwrap();
        let cats = [all.as_ptr()];
        assert_eq!((a.fmi2SetDebugLogging)(c, 1, 1, cats.as_ptr()), OK);
        assert_eq!(raw.set_real(&[vr("gravity")], &[-2.0]), OK);
        assert_logged(&raw, &["gravity"]);
        assert_eq!(raw.messages().last().unwrap().category, "logStatusWarning");
        // Interior NULs cannot reach the logger (CString), and the format is always "%s".
        assert!(raw
            .messages()
            .iter()
            .all(|e| !e.message.contains("BAD FORMAT")));
    }
}

#[test]
fn fmu_state_functions_check_their_pointers() {
    let mut raw = Raw::new("states");
    raw.init(None);
    let a = raw.api;
    let c = raw.c;
    unsafe {
        assert_eq!((a.fmi2GetFMUstate)(c, null_mut()), ERROR);
        assert_eq!((a.fmi2SetFMUstate)(c, null_mut()), ERROR);
        assert_logged(&raw, &["fmi2SetFMUstate", "FMUstate is a null pointer"]);
        assert_eq!((a.fmi2FreeFMUstate)(c, null_mut()), ERROR);
        let mut none = null_mut();
        assert_eq!(
            (a.fmi2FreeFMUstate)(c, &mut none),
            OK,
            "freeing a null state is a no-op"
        );
        let mut size = 0;
        assert_eq!(
            (a.fmi2SerializedFMUstateSize)(c, null_mut(), &mut size),
            ERROR
        );
        let mut st = null_mut();
        assert_eq!((a.fmi2DeSerializeFMUstate)(c, null(), 10, &mut st), ERROR);
        assert_eq!((a.fmi2DeSerializeFMUstate)(c, null(), 0, &mut st), ERROR);
        assert_logged(&raw, &["shorter than"]);
        assert!(st.is_null());

        // A real state: size, wrong-size serialization, update in place, free.
        assert_eq!(raw.do_step(0.0, 1e-2), OK);
        assert_eq!((a.fmi2GetFMUstate)(c, &mut st), OK);
        assert!(!st.is_null());
        assert_eq!((a.fmi2SerializedFMUstateSize)(c, st, &mut size), OK);
        assert!(size > 66);
        assert_eq!((a.fmi2SerializedFMUstateSize)(c, st, null_mut()), ERROR);
        let mut buf = vec![0 as c_char; size + 1];
        assert_eq!(
            (a.fmi2SerializeFMUstate)(c, st, buf.as_mut_ptr(), size + 1),
            ERROR
        );
        assert_eq!((a.fmi2SerializeFMUstate)(c, st, null_mut(), size), ERROR);
        assert_eq!((a.fmi2SerializeFMUstate)(c, st, buf.as_mut_ptr(), size), OK);
        let at_001 = raw.outputs();
        assert_eq!(raw.do_step(1e-2, 1e-2), OK);
        let same = st;
        assert_eq!((a.fmi2GetFMUstate)(c, &mut st), OK, "update in place");
        assert_eq!(st, same);
        assert_eq!(raw.do_step(2e-2, 1e-2), OK);
        // Deserialize into the existing state (overwrite) and restore: back at t = 0.01.
        assert_eq!(
            (a.fmi2DeSerializeFMUstate)(c, buf.as_ptr(), size, &mut st),
            OK
        );
        assert_eq!(st, same);
        assert_eq!((a.fmi2SetFMUstate)(c, st), OK);
        assert_eq!(raw.outputs(), at_001);
        assert_eq!(raw.do_step(1e-2, 1e-2), OK);
        assert_eq!((a.fmi2FreeFMUstate)(c, &mut st), OK);
        assert!(st.is_null());
    }
}

#[test]
fn state_saved_before_initialization_restores_instantiated_mode() {
    let mut raw = Raw::new("early");
    let a = raw.api;
    let c = raw.c;
    let mut st = null_mut();
    unsafe {
        assert_eq!(raw.set_real(&[vr("vehicle.speed")], &[33.0]), OK);
        assert_eq!((a.fmi2GetFMUstate)(c, &mut st), OK);
        raw.init(None);
        assert_eq!(raw.do_step(0.0, 1e-2), OK);
        assert_eq!((a.fmi2SetFMUstate)(c, st), OK);
        // Back in instantiated, with the parameter value of the snapshot.
        assert_eq!(raw.do_step(1e-2, 1e-2), ERROR);
        raw.init(None);
        assert_eq!(raw.get_real(&[vr("vehicle.speed")]), Ok(vec![33.0]));
        assert_eq!((a.fmi2FreeFMUstate)(c, &mut st), OK);
    }
}

/// The state variables read in Co-Simulation come from a view of the stepper's states; a
/// restored FMU state of other parameters (here 5 modes, restored into a run of 7) must give
/// its own states, not the view's old sizes.
#[test]
fn restoring_a_state_of_other_parameters_reads_its_own_states() {
    let mut raw = Raw::new("restore-modes");
    let a = raw.api;
    let c = raw.c;
    let mut st = null_mut();
    let q1 = [vr("state.q[1]")];
    unsafe {
        raw.init(None);
        assert_eq!(raw.do_step(0.0, 0.5), OK);
        let saved = raw.get_real(&q1).unwrap();
        assert_eq!((a.fmi2GetFMUstate)(c, &mut st), OK);
        assert_eq!((a.fmi2Reset)(c), OK);
        let modes = [vr("beam.modes")];
        let seven = [7 as c_int];
        assert_eq!((a.fmi2SetInteger)(c, modes.as_ptr(), 1, seven.as_ptr()), OK);
        raw.init(None);
        assert_eq!(raw.do_step(0.0, 0.25), OK);
        assert!(raw.get_real(&q1).is_ok());
        assert_eq!((a.fmi2SetFMUstate)(c, st), OK);
        assert_eq!(raw.get_real(&q1), Ok(saved));
        assert_eq!((a.fmi2FreeFMUstate)(c, &mut st), OK);
    }
}

#[test]
fn unsupported_and_status_functions() {
    let mut raw = Raw::new("unsupported");
    raw.init(None);
    let a = raw.api;
    let c = raw.c;
    let mut r = [0.0; 1];
    let mut i = [0 as c_int];
    let mut s = [null::<c_char>()];
    let mut status = OK;
    let v = [vr("Q1")];
    unsafe {
        assert_eq!(
            (a.fmi2GetDirectionalDerivative)(
                c,
                v.as_ptr(),
                1,
                v.as_ptr(),
                1,
                r.as_ptr(),
                r.as_mut_ptr()
            ),
            ERROR
        );
        assert_logged(&raw, &["fmi2GetDirectionalDerivative", "not supported"]);
        assert_eq!(
            (a.fmi2SetRealInputDerivatives)(c, v.as_ptr(), 1, i.as_ptr(), r.as_ptr()),
            ERROR
        );
        assert_logged(&raw, &["fmi2SetRealInputDerivatives", "not supported"]);
        assert_eq!(raw.do_step(0.0, 0.25), OK);
        assert_eq!(
            (a.fmi2GetRealOutputDerivatives)(c, v.as_ptr(), 1, i.as_ptr(), r.as_mut_ptr()),
            ERROR
        );
        assert_logged(&raw, &["fmi2GetRealOutputDerivatives", "not supported"]);
        assert_eq!((a.fmi2GetStatus)(c, 0, &mut status), Fmi2Status::Discard);
        assert_eq!(
            (a.fmi2GetIntegerStatus)(c, 0, i.as_mut_ptr()),
            Fmi2Status::Discard
        );
        assert_eq!(
            (a.fmi2GetStringStatus)(c, 1, s.as_mut_ptr()),
            Fmi2Status::Discard
        );
        assert_eq!((a.fmi2GetRealStatus)(c, 2, r.as_mut_ptr()), OK);
        assert_eq!(r[0], 0.25);
        assert_eq!(
            (a.fmi2GetRealStatus)(c, 0, r.as_mut_ptr()),
            Fmi2Status::Discard
        );
        i[0] = 7;
        assert_eq!((a.fmi2GetBooleanStatus)(c, 3, i.as_mut_ptr()), OK);
        assert_eq!(i[0], 0);
    }
}

#[test]
fn many_instances_are_independent() {
    let mut a = Raw::new("a");
    let mut b = Raw::new("b");
    assert_eq!(b.set_real(&[vr("vehicle.speed")], &[20.0]), OK);
    a.init(None);
    b.init(None);
    for k in 0..50 {
        assert_eq!(a.do_step(k as f64 * 1e-3, 1e-3), OK);
    }
    assert_eq!(b.do_step(0.0, 5e-2), OK);
    let xa = a.get_real(&[vr("x_front")]).unwrap()[0];
    let xb = b.get_real(&[vr("x_front")]).unwrap()[0];
    assert!((xa - 55.6 * 0.05).abs() < 1e-9);
    assert!((xb - 20.0 * 0.05).abs() < 1e-9);
    assert!(a.messages().iter().all(|e| e.instance == "a"));
}
