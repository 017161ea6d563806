//! `Vehicle2DOF.fmu` through the C API of the shared library (instantiated with its GUID):
//! static equilibrium on rigid rails, a rail step, output and input derivatives, refused
//! calls, the FMU state, and the committed XML.

mod common;

use common::{vr_of, Fmi2Status, ModelKind, Raw};

const V: ModelKind = ModelKind::Vehicle2DOF;
const OK: Fmi2Status = Fmi2Status::Ok;
const ERROR: Fmi2Status = Fmi2Status::Error;

fn vr(name: &str) -> u32 {
    vr_of(V, name)
}

fn outputs(raw: &Raw) -> Vec<f64> {
    raw.get_real(&common::VEHICLE_OUTPUTS.map(vr)).unwrap()
}

/// On a rigid rail (inputs 0) the vehicle stays in static equilibrium: Q1 = Q2 = Mg/2 and
/// u = Mg/(2k) to rounding (1e-12 relative), θ = 0, x_front = v t, x_rear = v t − W.
#[test]
fn rigid_rail_keeps_static_equilibrium() {
    let p = vbi::physics::Params::preset("train-bridge").unwrap();
    let mut raw = Raw::new_model("vehicle", V);
    raw.init(None);
    let half = 0.5 * p.vehicle.mass * p.gravity;
    let h = 1e-3;
    for k in 0..2000 {
        assert_eq!(raw.do_step(k as f64 * h, h), OK);
    }
    let o = outputs(&raw);
    assert!((o[0] / half - 1.0).abs() < 1e-12, "{o:?}");
    assert!((o[1] / half - 1.0).abs() < 1e-12, "{o:?}");
    assert!((o[4] / (half / p.vehicle.stiffness) - 1.0).abs() < 1e-12);
    assert!(o[5].abs() < 1e-15 && o[6].abs() < 1e-12 && o[7].abs() < 1e-12);
    let t = 2000.0 * h;
    assert!((o[3] - p.vehicle.speed * t).abs() < 1e-9);
    assert!((o[2] - (p.vehicle.speed * t - p.vehicle.wheelbase)).abs() < 1e-9);
    // Derivatives: dx/dt = v, dQ/dt = du/dt = 0 at rest.
    let d = raw
        .output_derivatives(&[vr("x_front"), vr("x_rear"), vr("Q1"), vr("u")], &[1; 4])
        .unwrap();
    assert_eq!(&d[..2], &[p.vehicle.speed, p.vehicle.speed]);
    assert!(d[2].abs() < 1e-6 && d[3].abs() < 1e-12, "{d:?}");
}

/// Both rails lowered by 1 mm: u settles 1 mm lower and the forces return to Mg/2; a rear
/// rail lowered alone pitches the body (θ > 0 with the rear axle at z = u + (W/2)θ).
#[test]
fn rail_steps() {
    let p = vbi::physics::Params::preset("train-bridge").unwrap();
    let mut raw = Raw::new_model("vehicle", V);
    raw.init(None);
    let u0 = outputs(&raw)[4];
    let rails = [vr("rail[1].deflection"), vr("rail[2].deflection")];
    assert_eq!(raw.set_real(&rails, &[1e-3, 1e-3]), OK);
    for k in 0..30_000 {
        assert_eq!(raw.do_step(k as f64 * 1e-3, 1e-3), OK);
    }
    let o = outputs(&raw);
    assert!((o[4] - u0 - 1e-3).abs() < 1e-9, "{}", o[4] - u0);
    assert!((o[0] / (0.5 * p.vehicle.mass * p.gravity) - 1.0).abs() < 1e-9);
    assert_eq!(raw.set_real(&rails, &[2e-3, 1e-3]), OK);
    for k in 30_000..60_000 {
        assert_eq!(raw.do_step(k as f64 * 1e-3, 1e-3), OK);
    }
    assert!(outputs(&raw)[5] > 0.0);
}

/// A rail deflection rising linearly, given once as value + derivative, is the same (to
/// 1e-6 relative: setting an input makes the generalized-α accelerations consistent again,
/// which perturbs the solution at the level of the integration error) as the master setting
/// it at each point with the derivative; dQ/dt agrees with a difference.
#[test]
fn input_extrapolation_and_output_derivatives() {
    let (rate, h, n) = (1e-3, 1e-3, 500);
    let d1 = vr("rail[1].deflection");
    let v1 = vr("rail[1].velocity");
    let mut once = Raw::new_model("once", V);
    once.init(None);
    assert_eq!(once.set_real(&[d1, v1], &[0.0, rate]), OK);
    assert_eq!(once.set_input_derivatives(&[d1], &[1], &[rate]), OK);
    let mut each = Raw::new_model("each", V);
    each.init(None);
    let mut q = Vec::new();
    let mut dq = Vec::new();
    for k in 0..n {
        let t = k as f64 * h;
        assert_eq!(each.set_real(&[d1, v1], &[rate * t, rate]), OK);
        assert_eq!(each.set_input_derivatives(&[d1], &[1], &[rate]), OK);
        assert_eq!(each.do_step(t, h), OK);
        assert_eq!(once.do_step(t, h), OK);
        q.push(each.get_real(&[vr("Q1")]).unwrap()[0]);
        dq.push(each.output_derivatives(&[vr("Q1")], &[1]).unwrap()[0]);
    }
    let (a, b) = (outputs(&once), outputs(&each));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-6 * x.abs().max(1e-9), "{a:?} {b:?}");
    }
    assert!((once.get_real(&[d1]).unwrap()[0] - rate * n as f64 * h).abs() < 1e-15);
    let scale = dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // (From k = 20: the ramp starts abruptly at t = 0, a kink the difference cannot follow.)
    for k in 20..n - 1 {
        let fd = (q[k + 1] - q[k - 1]) / (2.0 * h);
        assert!((fd - dq[k]).abs() < 1e-2 * scale, "{k}: {fd} {}", dq[k]);
    }
}

#[test]
fn bad_calls_are_refused() {
    let mut raw = Raw::new_model("vehicle", V);
    let d1 = vr("rail[1].deflection");
    raw.clear_log();
    assert_eq!(raw.set_input_derivatives(&[d1], &[2], &[1.0]), ERROR);
    assert!(
        raw.last_message().contains("order 2"),
        "{}",
        raw.last_message()
    );
    assert_eq!(raw.set_input_derivatives(&[vr("Q1")], &[1], &[1.0]), ERROR);
    assert_eq!(raw.set_input_derivatives(&[4321], &[1], &[1.0]), ERROR);
    assert!(raw.last_message().contains("unknown value reference 4321"));
    assert_eq!(raw.set_real(&[vr("Q1")], &[1.0]), ERROR);
    assert_eq!(raw.set_real(&[d1], &[f64::INFINITY]), ERROR);
    assert_eq!(raw.set_real(&[vr("vehicle.mass")], &[-1.0]), OK); // refused at init
    assert_eq!(raw.exit_init_status(), ERROR);
    assert!(
        raw.last_message().contains("vehicle.mass"),
        "{}",
        raw.last_message()
    );
    unsafe { assert_eq!((raw.api.fmi2Reset)(raw.c), OK) };
    raw.init(Some(0.01));
    assert_eq!(raw.output_derivatives(&[vr("Q1")], &[2]), Err(ERROR));
    assert_eq!(raw.output_derivatives(&[d1], &[1]), Err(ERROR));
    assert!(raw.last_message().contains("not an output"));
    assert_eq!(raw.set_real(&[vr("vehicle.speed")], &[1.0]), ERROR);
    assert_eq!(raw.do_step(0.0, 0.02), ERROR);
    assert!(raw.last_message().contains("stopTime"));
    assert_eq!(raw.do_step(0.5, 0.001), ERROR);
    assert_eq!(raw.do_step(0.0, 0.01), OK);
}

#[test]
fn state_round_trip() {
    let mut raw = Raw::new_model("vehicle", V);
    raw.init(None);
    let d = [vr("rail[1].deflection"), vr("rail[2].deflection")];
    let run = |raw: &Raw, from: usize, to: usize| {
        for k in from..to {
            let t = k as f64 * 1e-3;
            let r = 1e-3 * (10.0 * t).sin();
            assert_eq!(raw.set_real(&d, &[r, -r]), OK);
            assert_eq!(raw.do_step(t, 1e-3), OK);
        }
        outputs(raw)
    };
    run(&raw, 0, 200);
    let bytes = raw.serialized_state();
    let first = run(&raw, 200, 400);
    assert_eq!(raw.restore_serialized(&bytes), OK);
    assert_eq!(run(&raw, 200, 400), first);
    let mut short = bytes.clone();
    short.pop();
    assert_eq!(raw.restore_serialized(&short), ERROR);
}

#[test]
fn committed_model_description_equals_generated() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(V.committed_path());
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let generated = V.model_description_xml().unwrap();
    assert!(
        committed == generated,
        "{} is out of date; regenerate it with: cargo run -p fmu-build -- --write-model-description",
        path.display()
    );
    for needle in [
        "modelIdentifier=\"Vehicle2DOF\"",
        "canInterpolateInputs=\"true\"",
        "maxOutputDerivativeOrder=\"1\"",
        "name=\"rail[2].velocity\"",
        "name=\"x_rear\"",
        "name=\"gravity\"",
    ] {
        assert!(generated.contains(needle), "{needle}");
    }
    assert!(!generated.contains("beam.EI"));
}
