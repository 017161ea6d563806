//! `TrainBridge` through the raw C API of the shared library: its outputs equal
//! [`TrainSimulation`] run directly (bit for bit, at the same times), do not depend on the
//! communication step, and the String parameter `train.name` finds built-in trains, the train
//! files of the FMU's resources (also under a percent-encoded location) and paths; trains
//! beyond the slots, files that are not train files and unknown names are refused with a
//! message; the counts are Integer calculated parameters; FMU states restore and serialize.
//! The EN check's variables: the section outputs equal [`Sections::evaluate`] on the same
//! `TrainSimulation` bit for bit (whatever else is read, in whatever order), the calculated
//! parameters equal the Rust functions before and after initialization, and a crossing sampled
//! on `vbi check`'s grid gives the stepper's check row bit for bit, which is
//! [`check::check_crossing`]'s (to 1e-3 for moving-force trains, which it may compute in closed
//! form).

mod common;

use common::{resource_uri, vr_of, Fmi2FmuState, Fmi2Status, ModelKind, Raw};
use std::ffi::{c_char, CStr, CString};
use vbi::analysis::check::{self, CheckRow, SectionValues, Sections};
use vbi::analysis::en1991::acceleration_band;
use vbi::analysis::train_sweep::quasi_static_max_w_mid;
use vbi::physics::train::{ModalOutputs, Train, TrainSimulation};
use vbi::physics::Params;

const K: ModelKind = ModelKind::TrainBridge;

fn vr(name: &str) -> u32 {
    vr_of(K, name)
}

fn set_string(raw: &Raw, name: &str, value: *const c_char) -> Fmi2Status {
    unsafe { (raw.api.fmi2SetString)(raw.c, [vr(name)].as_ptr(), 1, [value].as_ptr()) }
}

fn set_train(raw: &Raw, train: &str) -> Fmi2Status {
    let c = CString::new(train).unwrap();
    set_string(raw, "train.name", c.as_ptr())
}

fn get_string(raw: &Raw, name: &str) -> Result<String, Fmi2Status> {
    let mut p = [std::ptr::null::<c_char>()];
    let s = unsafe { (raw.api.fmi2GetString)(raw.c, [vr(name)].as_ptr(), 1, p.as_mut_ptr()) };
    if s != Fmi2Status::Ok {
        return Err(s);
    }
    Ok(unsafe { CStr::from_ptr(p[0]) }
        .to_string_lossy()
        .into_owned())
}

fn get_integer(raw: &Raw, names: &[&str]) -> Result<Vec<i32>, Fmi2Status> {
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    let mut v = vec![0; vrs.len()];
    let s = unsafe { (raw.api.fmi2GetInteger)(raw.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
    if s == Fmi2Status::Ok {
        Ok(v)
    } else {
        Err(s)
    }
}

/// Every output, in table order.
fn outputs() -> Vec<(String, u32)> {
    K.table()
        .into_iter()
        .filter(|v| v.causality == vbi::fmi2::model::Causality::Output)
        .map(|v| (v.name, v.vr))
        .collect()
}

/// `vbi check`'s sections of the beam of `p` for `train` (run_mass_case's construction).
fn check_sections(p: &Params, train: &Train) -> Sections {
    let f = check::frequencies_hz(p, 3);
    let band = acceleration_band(f[0], f[2]);
    Sections::new(p, train, check::DEFAULT_POINTS, band, true).unwrap()
}

/// [`Sections::evaluate`] on the modal state of `sim` now: w, a_band, M, V of every section.
fn section_values(sections: &Sections, sim: &TrainSimulation) -> SectionValues {
    let mut m = ModalOutputs::default();
    sim.modal_outputs_into(&mut m);
    let mut v = SectionValues::default();
    sections.evaluate(&m, &mut v);
    v
}

/// The section outputs' names in table order.
fn section_output_names() -> Vec<String> {
    ["w", "a_band", "M", "V"]
        .iter()
        .flat_map(|q| (1..=check::DEFAULT_POINTS).map(move |k| format!("section[{k}].{q}")))
        .collect()
}

/// The FMU's outputs as `TrainSimulation` gives them: the five mid-span values, then 64
/// forces, 64 positions and 32 accelerations, 0 above the train's counts, then w, a_band, M
/// and V of the sections.
fn expected(sim: &TrainSimulation) -> Vec<f64> {
    fn pad(v: &[f64], n: usize) -> impl Iterator<Item = f64> + '_ {
        (0..n).map(move |i| v.get(i).copied().unwrap_or(0.0))
    }
    let o = sim.outputs();
    let s = section_values(&check_sections(sim.params(), sim.train()), sim);
    [o.w_mid, o.w_mid_rate, o.a_mid, o.m_mid, o.shear_mid]
        .into_iter()
        .chain(pad(&o.forces, 64))
        .chain(pad(&o.positions, 64))
        .chain(pad(&o.body_acc, 32))
        .chain(
            s.w.iter()
                .chain(&s.a_band)
                .chain(&s.moment)
                .chain(&s.shear)
                .copied(),
        )
        .collect()
}

/// The FMU's start values: the train-bridge beam at 83.33 m/s.
fn start_params(speed: f64) -> Params {
    let mut p = Params::preset("train-bridge").unwrap();
    p.vehicle.speed = speed;
    p
}

/// A train file in a fresh directory named `dir` under the test's temporary directory.
fn train_file(dir: &str, name: &str, text: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(dir);
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join(name);
    std::fs::write(&f, text).unwrap();
    f
}

/// Runs the FMU (train `name`, speed `v`) and `TrainSimulation` (train `train`) side by side
/// for `steps` communication steps of `h` and checks every output bit for bit.
fn fmu_equals_physics(name: &str, train: Train, v: f64, steps: usize, h: f64) {
    let mut raw = Raw::new_model("equal", K);
    assert_eq!(set_train(&raw, name), Fmi2Status::Ok);
    assert_eq!(raw.set_real(&[vr("train.speed")], &[v]), Fmi2Status::Ok);
    raw.init(None);
    let (axles, vehicles) = (train.axle_count(), train.vehicles.len());
    assert_eq!(
        get_integer(&raw, &["train.axles", "train.vehicles"]).unwrap(),
        vec![axles as i32, vehicles as i32]
    );
    let mut sim = TrainSimulation::new(start_params(v), train).unwrap();
    let vrs: Vec<u32> = outputs().into_iter().map(|(_, v)| v).collect();
    let mut o = sim.outputs();
    let mut t = 0.0;
    let mut max_force: f64 = 0.0;
    for k in 0..=steps {
        if k > 0 {
            assert_eq!(raw.do_step(t, h), Fmi2Status::Ok);
            t += h;
            sim.advance_to(t).unwrap();
            sim.outputs_into(&mut o);
        }
        let got = raw.get_real(&vrs).unwrap();
        let want = expected(&sim);
        assert_eq!(got.len(), want.len());
        for (i, (a, b)) in got.iter().zip(&want).enumerate() {
            assert!(
                a.to_bits() == b.to_bits(),
                "{name}: {} at t = {t}: FMU {a}, TrainSimulation {b}",
                outputs()[i].0
            );
        }
        max_force = max_force.max(o.forces.iter().fold(0.0, |m, f| m.max(f.abs())));
    }
    // Not vacuous: the train loaded the beam.
    assert!(max_force > 1e4, "{name}: forces {max_force}");
    let w = raw.get_real(&[vr("w_mid")]).unwrap()[0];
    assert!(w.abs() > 0.0, "{name}: w_mid = {w}");
}

#[test]
fn hslm_a1_equals_train_simulation_bit_for_bit() {
    // 3 s at 83.33 m/s: the first 250 m of the train cross the 105 m span.
    fmu_equals_physics(
        "HSLM-A1",
        Train::builtin("HSLM-A1").unwrap(),
        83.33,
        3000,
        1e-3,
    );
}

#[test]
fn the_bogie_train_of_the_resources_equals_train_simulation() {
    let ice = Train::builtin("ICE3-Velaro-E").unwrap();
    fmu_equals_physics("ice3-velaro-e.toml", ice.clone(), 70.0, 400, 5e-3);
    // The built-in name gives the same train.
    fmu_equals_physics("ice3-velaro-e", ice, 70.0, 50, 5e-3);
}

#[test]
fn a_train_file_by_path_equals_train_simulation() {
    let f = train_file(
        "train-by-path",
        "three.csv",
        "position,load\n0,150000\n2.5,150000\n20,120000\n",
    );
    let train = Train::from_file(&f).unwrap();
    fmu_equals_physics(&f.display().to_string(), train, 50.0, 200, 1e-2);
}

/// Outputs at t = 1.2 s after steps of `h` (the last one shortened to land on 1.2 s), with
/// `solver.tolerance` set.
fn outputs_at_after_steps_with(h: f64, tolerance: f64) -> Vec<f64> {
    let mut raw = Raw::new_model("steps", K);
    assert_eq!(set_train(&raw, "ice3-velaro-e.toml"), Fmi2Status::Ok);
    assert_eq!(
        raw.set_real(&[vr("solver.tolerance")], &[tolerance]),
        Fmi2Status::Ok
    );
    raw.init(None);
    let end = 1.2;
    let mut t = 0.0;
    while t < end {
        let step = if t + h > end * (1.0 - 1e-12) {
            end - t
        } else {
            h
        };
        assert_eq!(raw.do_step(t, step), Fmi2Status::Ok);
        t += step;
    }
    let vrs: Vec<u32> = outputs().into_iter().map(|(_, v)| v).collect();
    raw.get_real(&vrs).unwrap()
}

#[test]
fn outputs_do_not_depend_on_the_communication_step() {
    outputs_do_not_depend_on_the_communication_step_with(0.0);
}

#[test]
fn error_controlled_outputs_do_not_depend_on_the_communication_step() {
    outputs_do_not_depend_on_the_communication_step_with(1e-6);
    // And the tolerance is used: the outputs differ from the rule-based step's.
    let (a, b) = (
        outputs_at_after_steps_with(1e-2, 0.0),
        outputs_at_after_steps_with(1e-2, 1e-6),
    );
    assert_ne!(a, b);
}

fn outputs_do_not_depend_on_the_communication_step_with(tolerance: f64) {
    let a = outputs_at_after_steps_with(1e-2, tolerance);
    let names = outputs();
    for h in [1e-3, 3.7e-3, 0.3] {
        let b = outputs_at_after_steps_with(h, tolerance);
        for ((x, y), (name, _)) in a.iter().zip(&b).zip(&names) {
            let scale = x.abs().max(y.abs()).max(1e-300);
            assert!(
                (x - y).abs() <= 1e-9 * scale,
                "{name} at step {h}: {y} vs {x} at 1e-2"
            );
        }
    }
}

#[test]
fn train_name_is_a_fixed_string_parameter() {
    let mut raw = Raw::new_model("names", K);
    assert_eq!(get_string(&raw, "train.name"), Err(Fmi2Status::Error)); // instantiated
    unsafe {
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), Fmi2Status::Ok);
    }
    assert_eq!(get_string(&raw, "train.name").unwrap(), "HSLM-A1");
    assert_eq!(
        get_integer(&raw, &["train.axles", "train.vehicles"]).unwrap(),
        vec![50, 1]
    );
    // Two strings in one call stay valid together (the instance owns them).
    let vrs = [vr("train.name"), vr("train.name")];
    let mut p = [std::ptr::null::<c_char>(); 2];
    assert_eq!(set_train(&raw, "hslm-a3"), Fmi2Status::Ok);
    let s = unsafe { (raw.api.fmi2GetString)(raw.c, vrs.as_ptr(), 2, p.as_mut_ptr()) };
    assert_eq!(s, Fmi2Status::Ok);
    let first = unsafe { CStr::from_ptr(p[0]) }
        .to_str()
        .unwrap()
        .to_string();
    let second = unsafe { CStr::from_ptr(p[1]) }
        .to_str()
        .unwrap()
        .to_string();
    assert_eq!((first.as_str(), second.as_str()), ("hslm-a3", "hslm-a3"));
    assert_eq!(
        get_integer(&raw, &["train.axles", "train.vehicles"]).unwrap(),
        vec![46, 1]
    );
    // Null pointers and a non-UTF-8 string are refused, the name unchanged.
    assert_eq!(
        set_string(&raw, "train.name", std::ptr::null()),
        Fmi2Status::Error
    );
    assert!(raw.last_message().contains("value[0] is a null pointer"));
    let bad = CString::new(vec![0xffu8, b'x']).unwrap();
    assert_eq!(
        set_string(&raw, "train.name", bad.as_ptr()),
        Fmi2Status::Error
    );
    assert!(raw.last_message().contains("not valid UTF-8"));
    let s =
        unsafe { (raw.api.fmi2SetString)(raw.c, std::ptr::null(), 1, [c"x".as_ptr()].as_ptr()) };
    assert_eq!(s, Fmi2Status::Error);
    // Another type's value reference.
    let s = unsafe {
        (raw.api.fmi2SetString)(
            raw.c,
            [vr("train.speed")].as_ptr(),
            1,
            [c"x".as_ptr()].as_ptr(),
        )
    };
    assert_eq!(s, Fmi2Status::Error);
    assert!(raw.last_message().contains("is of type Real, not String"));
    // A String through another type's function.
    assert_eq!(raw.get_real(&[vr("train.name")]), Err(Fmi2Status::Error));
    assert_eq!(get_string(&raw, "train.name").unwrap(), "hslm-a3");
    // Calculated parameters cannot be set.
    let s =
        unsafe { (raw.api.fmi2SetInteger)(raw.c, [vr("train.axles")].as_ptr(), 1, [3].as_ptr()) };
    assert_eq!(s, Fmi2Status::Error);
    assert!(raw.last_message().contains("calculated parameter"));
    unsafe {
        assert_eq!((raw.api.fmi2ExitInitializationMode)(raw.c), Fmi2Status::Ok);
    }
    // Fixed: not settable after initialization.
    assert_eq!(set_train(&raw, "HSLM-A1"), Fmi2Status::Error);
    assert!(raw.last_message().contains("variability fixed"));
    assert_eq!(get_string(&raw, "train.name").unwrap(), "hslm-a3");
    // Slots above the counts read 0.
    let v = raw
        .get_real(&[
            vr("axle[46].force"),
            vr("axle[47].force"),
            vr("axle[64].position"),
        ])
        .unwrap();
    assert!(v[0] > 1e5 && v[1] == 0.0 && v[2] == 0.0, "{v:?}");
    // fmi2Reset: the start values again.
    unsafe { assert_eq!((raw.api.fmi2Reset)(raw.c), Fmi2Status::Ok) };
    raw.init(None);
    assert_eq!(get_string(&raw, "train.name").unwrap(), "HSLM-A1");
}

/// fmi2ExitInitializationMode with train `name` (instantiated with `location`): its status
/// and the last message.
fn exit_with(name: &str, location: Option<&CStr>) -> (Fmi2Status, String) {
    let api = common::api();
    let log = Box::new(common::Log::default());
    let cb = Box::new(common::recording_callbacks(&log));
    let guid = common::guid_of(K);
    let c = unsafe {
        (api.fmi2Instantiate)(
            c"exit".as_ptr(),
            1,
            guid.as_ptr(),
            location.map_or(std::ptr::null(), |l| l.as_ptr()),
            &*cb,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    let raw = Raw {
        api,
        c,
        log,
        callbacks: cb,
    };
    assert_eq!(set_train(&raw, name), Fmi2Status::Ok);
    let s = raw.exit_init_status();
    (s, raw.last_message())
}

#[test]
fn trains_are_found_in_the_resources_and_refused_with_a_message() {
    let res = resource_uri();
    let ok = |name: &str, loc: Option<&CStr>| {
        let (s, m) = exit_with(name, loc);
        assert_eq!(s, Fmi2Status::Ok, "{name}: {m}");
    };
    let refused = |name: &str, loc: Option<&CStr>, needles: &[&str]| {
        let (s, m) = exit_with(name, loc);
        assert_eq!(s, Fmi2Status::Error, "{name}");
        for n in needles {
            assert!(m.contains(n), "{name}: {m:?} lacks {n:?}");
        }
    };
    ok("ice3-velaro-e.toml", Some(&res));
    ok("HSLM-A10", None);
    // Without a usable location the resources are not searched, and the message says why.
    refused(
        "ice3-velaro-e.toml",
        None,
        &[
            "not a built-in train",
            "resources were not searched",
            "no fmuResourceLocation",
        ],
    );
    refused(
        "ice3-velaro-e.toml",
        Some(c"http://example.com/resources"),
        &["is not a file: URI"],
    );
    refused(
        "ice3-velaro-e.toml",
        Some(c"file://far/away"),
        &["remote host"],
    );
    refused(
        "HSLM-A11",
        Some(&res),
        &["HSLM-A11", "HSLM-A1 ... HSLM-A10", "no file"],
    );
    refused("", Some(&res), &["train.name is empty"]);
    // The safe reader: devices, directories, other extensions.
    refused("/dev/zero", Some(&res), &["/dev/zero: not a train file"]);
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("train-special");
    std::fs::create_dir_all(tmp.join("dir.toml")).unwrap();
    let zero = tmp.join("zero.toml");
    if std::fs::symlink_metadata(&zero).is_err() {
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    }
    refused(
        &zero.display().to_string(),
        Some(&res),
        &["zero.toml is a device"],
    );
    let dir = tmp.join("dir.toml").display().to_string();
    refused(&dir, Some(&res), &["dir.toml is a directory"]);
    refused(
        concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"),
        Some(&res),
        &["not a train file"],
    );
    // A file with an error names itself and the key.
    let bad = train_file("train-bad", "bad.toml", "name = \"b\"\n[[vehicle]]\nmodel = \"force\"\noffset = 0\naxles = [0, 3]\nloads = [1e5, 1e5]\nspeed = 3\n");
    refused(&bad.display().to_string(), None, &["bad.toml", "speed"]);
    // 65 axles, or 33 vehicles: refused naming the counts.
    let mut csv = String::from("position,load\n");
    for i in 0..65 {
        csv.push_str(&format!("{},1e5\n", i as f64 * 2.0));
    }
    let long = train_file("train-long", "long.csv", &csv);
    refused(
        &long.display().to_string(),
        None,
        &[
            "65 axles and 1 vehicles",
            "at most 64 axles and 32 vehicles",
        ],
    );
    let mut toml = String::from("name = \"many\"\n");
    for j in 0..33 {
        toml.push_str(&format!(
            "[[vehicle]]\nmodel = \"force\"\noffset = {}\naxles = [0]\nloads = [1e5]\n",
            j as f64 * 10.0
        ));
    }
    let many = train_file("train-many", "many.toml", &toml);
    refused(
        &many.display().to_string(),
        None,
        &[
            "33 axles and 33 vehicles",
            "at most 64 axles and 32 vehicles",
        ],
    );
    // A percent-encoded location (a space and a non-ASCII letter in the directory name).
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("res dir é");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/presets/trains/ice3-velaro-e.toml"
        ),
        dir.join("mine.toml"),
    )
    .unwrap();
    let encoded: String = dir
        .display()
        .to_string()
        .bytes()
        .map(|b| match b {
            b'/' | b'-' | b'_' | b'.' | b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect();
    assert!(encoded.contains("%20") && encoded.contains("%C3%A9"));
    let uri = CString::new(format!("file://{encoded}")).unwrap();
    ok("mine.toml", Some(&uri));
    let localhost = CString::new(format!("file://localhost{encoded}")).unwrap();
    ok("mine.toml", Some(&localhost));
}

#[test]
fn a_bad_speed_is_refused_naming_train_speed() {
    let raw = Raw::new_model("speed", K);
    assert_eq!(raw.set_real(&[vr("train.speed")], &[0.0]), Fmi2Status::Ok);
    assert!(
        raw.last_message().contains("train.speed"),
        "{}",
        raw.last_message()
    );
    assert_eq!(raw.exit_init_status(), Fmi2Status::Error);
    let m = raw.last_message();
    assert!(
        m.contains("train.speed = 0") && !m.contains("vehicle"),
        "{m}"
    );
}

#[test]
fn a_start_time_integrates_from_zero() {
    let raw = Raw::new_model("start", K);
    unsafe {
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.7, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), Fmi2Status::Ok);
        assert_eq!((raw.api.fmi2ExitInitializationMode)(raw.c), Fmi2Status::Ok);
    }
    let mut sim =
        TrainSimulation::new(start_params(83.33), Train::builtin("HSLM-A1").unwrap()).unwrap();
    sim.advance_to(0.7).unwrap();
    let vrs: Vec<u32> = outputs().into_iter().map(|(_, v)| v).collect();
    let got = raw.get_real(&vrs).unwrap();
    assert_eq!(got, expected(&sim));
}

#[test]
fn states_restore_and_serialize_bit_for_bit() {
    let mut raw = Raw::new_model("state", K);
    let f = train_file(
        "train-state",
        "mixed.toml",
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/presets/trains/ice3-velaro-e.toml"
        ))
        .unwrap(),
    );
    assert_eq!(set_train(&raw, &f.display().to_string()), Fmi2Status::Ok);
    raw.init(None);
    let vrs: Vec<u32> = outputs().into_iter().map(|(_, v)| v).collect();
    let h = 2e-3;
    for k in 0..100 {
        assert_eq!(raw.do_step(k as f64 * h, h), Fmi2Status::Ok);
    }
    let bytes = raw.serialized_state();
    let mut st: Fmi2FmuState = std::ptr::null_mut();
    unsafe { assert_eq!((raw.api.fmi2GetFMUstate)(raw.c, &mut st), Fmi2Status::Ok) };
    let run = |raw: &Raw| -> Vec<u64> {
        (100..300)
            .flat_map(|k| {
                assert_eq!(raw.do_step(k as f64 * h, h), Fmi2Status::Ok);
                raw.get_real(&vrs).unwrap()
            })
            .map(f64::to_bits)
            .collect()
    };
    let first = run(&raw);
    unsafe { assert_eq!((raw.api.fmi2SetFMUstate)(raw.c, st), Fmi2Status::Ok) };
    assert_eq!(run(&raw), first, "after fmi2SetFMUstate");
    unsafe { assert_eq!((raw.api.fmi2FreeFMUstate)(raw.c, &mut st), Fmi2Status::Ok) };
    // The train file is gone: a serialized state holds the train itself.
    std::fs::remove_file(&f).unwrap();
    let mut other = Raw::new_model("restored", K);
    other.init(None);
    assert_eq!(other.restore_serialized(&bytes), Fmi2Status::Ok);
    assert_eq!(
        run(&other),
        first,
        "after deserializing in another instance"
    );
    assert_eq!(
        get_integer(&other, &["train.axles", "train.vehicles"]).unwrap(),
        vec![32, 8]
    );
    assert_eq!(
        get_string(&other, "train.name").unwrap(),
        f.display().to_string()
    );
}

// ----- the EN check's variables -----

/// The 15 m span of docs/trains.md (f1 = 7.125 Hz, f3 = 64.13 Hz: the band is f3, 3 modes in
/// it) with `modes` modes and 1 % damping, as FMU settings and as parameters at speed `v`.
fn short_span(modes: i64, v: f64) -> Params {
    let mut p = start_params(v);
    p.beam.length = 15.0;
    p.beam.area = 8.0;
    p.beam.ei = 2e10;
    p.beam.modes = modes;
    p.beam.damping_ratio = 0.01;
    p
}

fn set_short_span(raw: &Raw, modes: i64) {
    let names = ["beam.length", "beam.area", "beam.EI", "beam.dampingRatio"];
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    assert_eq!(raw.set_real(&vrs, &[15.0, 8.0, 2e10, 0.01]), Fmi2Status::Ok);
    let s = unsafe {
        (raw.api.fmi2SetInteger)(
            raw.c,
            [vr("beam.modes")].as_ptr(),
            1,
            [modes as i32].as_ptr(),
        )
    };
    assert_eq!(s, Fmi2Status::Ok);
}

/// An instance with train `name` at speed `v` (on the short span with `modes` modes if
/// given), in initialization mode.
fn in_initialization(name: &str, v: f64, modes: Option<i64>) -> Raw {
    let raw = Raw::new_model("check", K);
    assert_eq!(set_train(&raw, name), Fmi2Status::Ok);
    assert_eq!(raw.set_real(&[vr("train.speed")], &[v]), Fmi2Status::Ok);
    if let Some(n) = modes {
        set_short_span(&raw, n);
    }
    unsafe {
        assert_eq!(
            (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), Fmi2Status::Ok);
    }
    raw
}

fn exit_initialization(raw: &Raw) {
    let s = unsafe { (raw.api.fmi2ExitInitializationMode)(raw.c) };
    assert_eq!(s, Fmi2Status::Ok, "{}", raw.last_message());
}

/// The section outputs through the C API equal [`Sections::evaluate`] on a `TrainSimulation`
/// at the same times, bit for bit: both evaluate the same interpolated modal state with the
/// same sections. Read alone, after all other outputs, a single one first and then all again
/// (the cache of one time), and in initialization mode.
fn sections_equal_evaluate(
    name: &str,
    train: Train,
    p: Params,
    modes: Option<i64>,
    steps: usize,
    h: f64,
) {
    let raw = in_initialization(name, p.vehicle.speed, modes);
    let names = section_output_names();
    let section_vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    let all: Vec<u32> = outputs().into_iter().map(|(_, v)| v).collect();
    let mut sim = TrainSimulation::new(p, train).unwrap();
    let sections = check_sections(sim.params(), sim.train());
    let check = |got: &[f64], sim: &TrainSimulation, what: &str| {
        let v = section_values(&sections, sim);
        let want: Vec<f64> =
            v.w.iter()
                .chain(&v.a_band)
                .chain(&v.moment)
                .chain(&v.shear)
                .copied()
                .collect();
        assert_eq!(got.len(), want.len());
        for (i, (a, b)) in got.iter().zip(&want).enumerate() {
            assert!(
                a.to_bits() == b.to_bits(),
                "{name} ({what}): {} at t = {}: FMU {a}, Sections::evaluate {b}",
                names[i],
                sim.time()
            );
        }
    };
    // Initialization mode: the initial state.
    check(
        &raw.get_real(&section_vrs).unwrap(),
        &sim,
        "initialization mode",
    );
    exit_initialization(&raw);
    let mut t = 0.0;
    let (mut max_m, mut max_a): (f64, f64) = (0.0, 0.0);
    for k in 0..=steps {
        if k > 0 {
            assert_eq!(raw.do_step(t, h), Fmi2Status::Ok);
            t += h;
            sim.advance_to(t).unwrap();
        }
        let got = match k % 3 {
            0 => raw.get_real(&section_vrs).unwrap(),
            1 => raw.get_real(&all).unwrap()[all.len() - section_vrs.len()..].to_vec(),
            _ => {
                let one = raw.get_real(&[vr("section[11].M")]).unwrap();
                let again = raw.get_real(&section_vrs).unwrap();
                assert_eq!(one[0].to_bits(), again[2 * 21 + 10].to_bits());
                again
            }
        };
        check(
            &got,
            &sim,
            ["sections alone", "after the other outputs", "cached"][k % 3],
        );
        max_m = max_m.max(got[42..63].iter().fold(0.0, |m: f64, x| m.max(*x)));
        max_a = max_a.max(got[21..42].iter().fold(0.0, |m: f64, x| m.max(x.abs())));
    }
    // Not vacuous: the train bent and shook the beam.
    assert!(
        max_m > 1e5 && max_a > 1e-3,
        "{name}: max M {max_m}, max |a_band| {max_a}"
    );
}

#[test]
fn section_outputs_equal_sections_evaluate_bit_for_bit() {
    sections_equal_evaluate(
        "HSLM-A1",
        Train::builtin("HSLM-A1").unwrap(),
        start_params(83.33),
        None,
        1500,
        2e-3,
    );
    // The bogie train on the short span with 5 modes (mode 4 and 5 above the band).
    sections_equal_evaluate(
        "ice3-velaro-e.toml",
        Train::builtin("ICE3-Velaro-E").unwrap(),
        short_span(5, 70.0),
        Some(5),
        150,
        1e-2,
    );
}

/// The calculated parameters equal the Rust functions, in initialization mode (from the
/// parameters and the train then) and after it (from the simulation).
fn calculated_parameters_equal(name: &str, train: Train, p: Params, modes: Option<i64>) {
    let raw = in_initialization(name, p.vehicle.speed, modes);
    let sections = check_sections(&p, &train);
    let f = check::frequencies_hz(&p, 3);
    let mut want: Vec<(String, f64)> = vec![
        ("band.frequency".into(), acceleration_band(f[0], f[2])),
        (
            "quasiStatic.w_mid".into(),
            quasi_static_max_w_mid(&p, &train),
        ),
        ("train.length".into(), train.length()),
        (
            "solver.internalStep".into(),
            vbi::physics::train::automatic_step(&p, &train),
        ),
        (
            "check.samplingStep".into(),
            check::sampling_step(&p, &train),
        ),
    ];
    for (k, x) in sections.x.iter().enumerate() {
        want.push((format!("section[{}].x", k + 1), *x));
    }
    let compare = |what: &str| {
        for (n, w) in &want {
            let got = raw.get_real(&[vr(n)]).unwrap()[0];
            assert!(
                got.to_bits() == w.to_bits(),
                "{name} ({what}): {n} = {got}, expected {w}"
            );
        }
        let modes = get_integer(&raw, &["band.modes"]).unwrap()[0];
        assert_eq!(modes as usize, sections.band_modes(), "{name} ({what})");
        assert_eq!(
            get_string(&raw, "train.label").unwrap(),
            train.name,
            "{name} ({what})"
        );
    };
    compare("initialization mode");
    exit_initialization(&raw);
    compare("after initialization");
    assert_eq!(
        TrainSimulation::new(p.clone(), train.clone())
            .unwrap()
            .step_size(),
        want[3].1,
        "the sampling step is the simulation's"
    );
    // The sections are those of check::DEFAULT_POINTS: x_k = (k-1) L/20, mid-span at k = 11.
    assert_eq!(sections.x.len(), 21);
    assert_eq!(sections.x[10], 0.5 * p.beam.length);
    // Not vacuous.
    assert!(want[1].1 > 0.0 && want[2].1 > 0.0, "{want:?}");
}

#[test]
fn calculated_parameters_equal_the_rust_functions() {
    // 105 m: f1 = 1.43 Hz, f3 = 12.8 Hz, so the band is 30 Hz; it holds modes 1 to 4 of the
    // 5 (f4 = 22.8 Hz, f5 = 35.6 Hz).
    calculated_parameters_equal(
        "HSLM-A1",
        Train::builtin("HSLM-A1").unwrap(),
        start_params(83.33),
        None,
    );
    // The short span with 5 modes: the band f3 = 64.1 Hz holds 3 of them; the label is the
    // name in the train file, not the file name given.
    calculated_parameters_equal(
        "ice3-velaro-e.toml",
        Train::builtin("ICE3-Velaro-E").unwrap(),
        short_span(5, 61.0),
        Some(5),
    );
    let raw = in_initialization("HSLM-A1", 83.33, None);
    exit_initialization(&raw);
    assert_eq!(get_integer(&raw, &["band.modes"]).unwrap(), vec![4]);
    assert_eq!(raw.get_real(&[vr("band.frequency")]).unwrap(), vec![30.0]);
    let raw = in_initialization("ice3-velaro-e.toml", 61.0, Some(5));
    assert_eq!(get_integer(&raw, &["band.modes"]).unwrap(), vec![3]);
    assert_eq!(
        get_string(&raw, "train.name").unwrap(),
        "ice3-velaro-e.toml"
    );
    assert_eq!(get_string(&raw, "train.label").unwrap(), "ICE3-Velaro-E");
}

/// Before initialization a calculated parameter that needs the train names what is wrong.
#[test]
fn calculated_parameters_of_an_unknown_train_say_why() {
    let raw = in_initialization("no-such-train", 60.0, None);
    // The band and the sections need only the beam.
    assert!(raw.get_real(&[vr("band.frequency")]).is_ok());
    assert_eq!(raw.get_real(&[vr("section[21].x")]).unwrap(), vec![105.0]);
    assert_eq!(
        raw.get_real(&[vr("quasiStatic.w_mid")]),
        Err(Fmi2Status::Error)
    );
    let m = raw.last_message();
    assert!(
        m.contains("quasiStatic.w_mid is not available") && m.contains("no-such-train"),
        "{m}"
    );
    assert_eq!(get_string(&raw, "train.label"), Err(Fmi2Status::Error));
    assert!(raw.last_message().contains("train.label is not available"));
    // A bad beam: named.
    assert_eq!(raw.set_real(&[vr("beam.length")], &[-1.0]), Fmi2Status::Ok);
    assert_eq!(
        raw.get_real(&[vr("band.frequency")]),
        Err(Fmi2Status::Error)
    );
    let m = raw.last_message();
    assert!(
        m.contains("band.frequency is not available") && m.contains("beam.length"),
        "{m}"
    );
}

/// The maxima of one crossing over the sections and the samples, as check_crossing takes them.
struct Maxima {
    max_w: [f64; 21],
    max_a: [f64; 21],
    max_m: [f64; 21],
    max_v: [f64; 21],
    max_w_mid: f64,
    min_w_mid: f64,
    body: f64,
}

impl Maxima {
    fn new() -> Maxima {
        Maxima {
            max_w: [f64::NEG_INFINITY; 21],
            max_a: [0.0; 21],
            max_m: [f64::NEG_INFINITY; 21],
            max_v: [0.0; 21],
            max_w_mid: f64::NEG_INFINITY,
            min_w_mid: f64::INFINITY,
            body: 0.0,
        }
    }

    /// One sample: w, a_band, M, V of the 21 sections, then the body accelerations.
    fn add(&mut self, v: &[f64]) {
        for k in 0..21 {
            self.max_w[k] = self.max_w[k].max(v[k]);
            self.max_a[k] = self.max_a[k].max(v[21 + k].abs());
            self.max_m[k] = self.max_m[k].max(v[42 + k]);
            self.max_v[k] = self.max_v[k].max(v[63 + k].abs());
        }
        self.max_w_mid = self.max_w_mid.max(v[10]);
        self.min_w_mid = self.min_w_mid.min(v[10]);
        for a in &v[84..] {
            self.body = self.body.max(a.abs());
        }
    }

    fn row(&self, train: String, speed: f64, xs: &[f64], w_qs: f64) -> CheckRow {
        let argmax = |v: &[f64]| (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
        let (iw, ia) = (argmax(&self.max_w), argmax(&self.max_a));
        let top = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        CheckRow {
            train,
            speed,
            max_w_mid: self.max_w_mid,
            min_w_mid: self.min_w_mid,
            max_w: self.max_w[iw],
            argmax_w_x: xs[iw],
            max_abs_a_band: self.max_a[ia],
            argmax_a_x: xs[ia],
            max_m: top(&self.max_m),
            max_v: top(&self.max_v),
            max_body_acc: self.body,
            daf: self.max_w_mid / w_qs,
        }
    }
}

/// vbi check's grid of one crossing: t_i = i·h while below t_end, then t_end
/// (check::sample_crossing).
fn check_grid(t_end: f64, h: f64) -> Vec<f64> {
    let count = (t_end / h * (1.0 + 1e-12)).floor() as u64;
    let mut t: Vec<f64> = (1..=count).map(|i| (i as f64 * h).min(t_end)).collect();
    if t.last().is_none_or(|&last| last < t_end) {
        t.push(t_end);
    }
    t
}

/// The check's row of one crossing from the FMU: communication points on the check's grid
/// (h = check.samplingStep, t_end = (L + train.length)/v + `free`), the section outputs and
/// body accelerations read at each.
fn check_row_through_fmu(name: &str, p: &Params, modes: Option<i64>, free: f64) -> CheckRow {
    let raw = in_initialization(name, p.vehicle.speed, modes);
    exit_initialization(&raw);
    let get = |n: &str| raw.get_real(&[vr(n)]).unwrap()[0];
    let (h, length, w_qs) = (
        get("check.samplingStep"),
        get("train.length"),
        get("quasiStatic.w_mid"),
    );
    let xs: Vec<f64> = (1..=21).map(|k| get(&format!("section[{k}].x"))).collect();
    let vehicles = get_integer(&raw, &["train.vehicles"]).unwrap()[0] as usize;
    let mut vrs: Vec<u32> = section_output_names().iter().map(|n| vr(n)).collect();
    vrs.extend((1..=vehicles).map(|j| vr(&format!("vehicle[{j}].acceleration"))));
    let t_end = (p.beam.length + length) / p.vehicle.speed + free;
    let mut m = Maxima::new();
    m.add(&raw.get_real(&vrs).unwrap());
    let mut t = 0.0;
    for target in check_grid(t_end, h) {
        assert_eq!(raw.do_step(t, target - t), Fmi2Status::Ok);
        t += target - t;
        assert_eq!(t, target, "the FMU's time is the grid's");
        m.add(&raw.get_real(&vrs).unwrap());
    }
    m.row(
        get_string(&raw, "train.label").unwrap(),
        p.vehicle.speed,
        &xs,
        w_qs,
    )
}

/// The same row from `TrainSimulation` and `Sections::evaluate` directly (the stepper's
/// check of trains with suspensions, on the same grid).
fn check_row_of_the_stepper(train: &Train, p: &Params, free: f64) -> CheckRow {
    let sections = check_sections(p, train);
    let mut sim = TrainSimulation::new(p.clone(), train.clone()).unwrap();
    let t_end = check::crossing_end(p, train, free);
    let mut m = Maxima::new();
    let sample = |sim: &TrainSimulation, m: &mut Maxima| {
        let mut modal = ModalOutputs::default();
        sim.modal_outputs_into(&mut modal);
        let mut v = SectionValues::default();
        sections.evaluate(&modal, &mut v);
        let all: Vec<f64> = [&v.w, &v.a_band, &v.moment, &v.shear, &modal.body_acc]
            .into_iter()
            .flatten()
            .copied()
            .collect();
        m.add(&all);
    };
    sample(&sim, &mut m);
    for t in check_grid(t_end, check::sampling_step(p, train)) {
        sim.advance_to(t).unwrap();
        sample(&sim, &mut m);
    }
    m.row(
        train.name.clone(),
        p.vehicle.speed,
        &sections.x,
        quasi_static_max_w_mid(p, train),
    )
}

/// What scripts/sweep_fmu.py --check does, in Rust: the FMU's row on the check's grid equals
/// the stepper's bit for bit, for a moving-force train and two bogie cars on the short span;
/// and it is check_crossing's row: identical for the bogie train; for the force train within
/// 1e-3 of each value (argmax x within a section spacing), as vbi check computes force trains
/// by their closed-form response (physics::moving_forces), which differs from the stepper by
/// its step error.
#[test]
fn a_crossing_on_the_check_grid_gives_the_check_row() {
    let f = train_file(
        "train-check",
        "four.csv",
        "position,load\n0,170000\n2.5,170000\n11,170000\n13.5,170000\n",
    );
    // The first two cars of ICE3-Velaro-E (bogie cars; the whole train takes 5× longer).
    let ice = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/presets/trains/ice3-velaro-e.toml"
    ))
    .unwrap();
    let third = ice.match_indices("[[vehicle]]").nth(2).unwrap().0;
    let two = train_file(
        "train-check",
        "two-cars.toml",
        &ice[..third].replace("name = \"ICE3-Velaro-E\"", "name = \"ICE3 two cars\""),
    );
    let cases = [
        (f.display().to_string(), Train::from_file(&f).unwrap(), 64.0),
        (
            two.display().to_string(),
            Train::from_file(&two).unwrap(),
            75.0,
        ),
    ];
    for (name, train, v) in cases {
        let p = short_span(3, v);
        let free = 0.25;
        let got = check_row_through_fmu(&name, &p, Some(3), free);
        let stepper = check_row_of_the_stepper(&train, &p, free);
        assert_eq!(got.csv_line(), stepper.csv_line(), "{name}");
        assert_eq!(format!("{got:?}"), format!("{stepper:?}"), "{name}");
        let want = check::check_crossing(&p, &train, &check_sections(&p, &train), free)
            .unwrap()
            .row;
        let sprung = check::has_suspension(&train);
        if sprung {
            assert_eq!(got.csv_line(), want.csv_line(), "{name}");
        } else {
            let pairs = [
                (got.max_w_mid, want.max_w_mid),
                (got.min_w_mid, want.min_w_mid),
                (got.max_w, want.max_w),
                (got.max_abs_a_band, want.max_abs_a_band),
                (got.max_m, want.max_m),
                (got.max_v, want.max_v),
                (got.daf, want.daf),
            ];
            for (a, b) in pairs {
                assert!(
                    (a - b).abs() <= 1e-3 * b.abs(),
                    "{name}: {got:?}\nvs {want:?}"
                );
            }
            let spacing = p.beam.length / 20.0 * (1.0 + 1e-12);
            assert!((got.argmax_w_x - want.argmax_w_x).abs() <= spacing);
            assert!((got.argmax_a_x - want.argmax_a_x).abs() <= spacing);
            assert_eq!((got.max_body_acc, want.max_body_acc), (0.0, 0.0));
        }
        assert!(want.max_abs_a_band > 0.0 && want.daf > 0.5, "{want:?}");
        assert_eq!(want.max_body_acc > 0.0, sprung, "{want:?}");
    }
}
