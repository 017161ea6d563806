//! `Bridge.fmu` through the C API of the shared library (the same `.so` as `VehicleBridge`,
//! instantiated with Bridge's GUID): Frýba's closed form for constant moving forces (1, 2 and
//! 64 of them), the speed inferred without input derivatives, off-beam loads, output and input
//! derivatives, refused calls, the FMU state, and the committed XML.

mod common;
#[path = "common/fryba.rs"]
mod fryba;

use common::{vr_of, Fmi2Status, ModelKind, Raw};
use std::f64::consts::PI;

const B: ModelKind = ModelKind::Bridge;
const OK: Fmi2Status = Fmi2Status::Ok;
const ERROR: Fmi2Status = Fmi2Status::Error;

fn vr(name: &str) -> u32 {
    vr_of(B, name)
}

/// Frýba's closed form at mid-span for one undamped constant force `force` entering at
/// t = `t0` with speed `v`, valid while it is on the span (modal sum over `modes` modes of
/// the train-bridge beam): w = Σ sin(nπ/2)·2F/(ρAL(ωₙ²−Ωₙ²))·(sin Ωₙτ − Ωₙ/ωₙ sin ωₙτ),
/// Ωₙ = nπv/L, τ = t − t0.
fn fryba_mid(force: f64, v: f64, tau: f64) -> f64 {
    let p = vbi::physics::Params::preset("train-bridge").unwrap();
    let (l, rho_a) = (p.beam.length, p.mass_per_length());
    if tau <= 0.0 {
        return 0.0;
    }
    (1..=p.beam.modes as usize)
        .map(|n| {
            let omega = (n as f64 * PI / l).powi(2) * (p.beam.ei / rho_a).sqrt();
            let big = n as f64 * PI * v / l;
            let amp = 2.0 * force / (rho_a * l * (omega * omega - big * big));
            (n as f64 * PI / 2.0).sin()
                * amp
                * ((big * tau).sin() - big / omega * (omega * tau).sin())
        })
        .sum()
}

/// Value references of load[1].position, load[1].force, load[2].position, load[2].force.
fn two_loads() -> [u32; 4] {
    [
        vr("load[1].position"),
        vr("load[1].force"),
        vr("load[2].position"),
        vr("load[2].force"),
    ]
}

fn setup(loads: i32, step: f64) -> Raw {
    let raw = Raw::new_model("bridge", B);
    unsafe {
        let vrc = [vr("loads.count")];
        assert_eq!(
            (raw.api.fmi2SetInteger)(raw.c, vrc.as_ptr(), 1, [loads].as_ptr()),
            OK
        );
    }
    assert_eq!(raw.set_real(&[vr("solver.step")], &[step]), OK);
    raw
}

/// One constant force set once, with the position's derivative v: the FMU extrapolates the
/// position itself. Tolerance 1e-6 relative: the internal step is 20 µs (second order).
#[test]
fn one_constant_moving_force_matches_fryba_by_extrapolation() {
    let mut raw = setup(1, 2e-5);
    raw.init(None);
    let (force, v) = (1.0e5, 55.6);
    let (x1, f1) = (vr("load[1].position"), vr("load[1].force"));
    assert_eq!(raw.set_real(&[x1, f1], &[0.0, force]), OK);
    assert_eq!(raw.set_input_derivatives(&[x1], &[1], &[v]), OK);
    let h = 1e-3;
    let steps = (105.0 / v / h) as usize;
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for k in 0..steps {
        assert_eq!(raw.do_step(k as f64 * h, h), OK);
        let w = raw.get_real(&[vr("w_mid")]).unwrap()[0];
        let exact = fryba_mid(force, v, (k + 1) as f64 * h);
        err = err.max((w - exact).abs());
        scale = scale.max(exact.abs());
    }
    assert!(scale > 1e-4, "{scale}");
    assert!(err / scale < 1e-6, "relative error {:e}", err / scale);
    // The position input has been extrapolated.
    let x = raw.get_real(&[x1]).unwrap()[0];
    assert!((x - v * steps as f64 * h).abs() < 1e-9, "{x}");
}

/// Two constant forces 12.6 m apart, positions set by the master at every communication
/// point (with their derivative, as a master with extrapolation does), superposed Frýba.
#[test]
fn two_constant_moving_forces_set_every_step_match_fryba() {
    let mut raw = setup(2, 2e-5);
    raw.init(None);
    let (force, v, gap) = (2.0e5, 55.6, 12.6);
    let vrs = two_loads();
    let h = 1e-3;
    let steps = (105.0 / v / h) as usize;
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * h;
        assert_eq!(raw.set_real(&vrs, &[v * t - gap, force, v * t, force]), OK);
        assert_eq!(
            raw.set_input_derivatives(&[vrs[0], vrs[2]], &[1, 1], &[v, v]),
            OK
        );
        assert_eq!(raw.do_step(t, h), OK);
        let w = raw.get_real(&[vr("w_mid")]).unwrap()[0];
        let t1 = t + h;
        let exact = fryba_mid(force, v, t1) + fryba_mid(force, v, t1 - gap / v);
        err = err.max((w - exact).abs());
        scale = scale.max(exact.abs());
    }
    assert!(err / scale < 1e-6, "relative error {:e}", err / scale);
}

/// Without input derivatives the speed is inferred from the positions at the last two
/// communication points: 0 over the first step (the load stands at x = 0), exact after it.
/// So the result is Frýba's up to the first step's error, an impulse of order H² (measured
/// 3.7e-5 and 9.2e-6 of the peak at H = 2e-3 and 1e-3 s), where a load held over each step
/// would be off at first order.
#[test]
fn positions_set_without_derivatives_move_at_the_inferred_speed() {
    let (force, v) = (1.0e5, 55.6);
    let mut errs = Vec::new();
    for h in [2e-3f64, 1e-3] {
        let mut raw = setup(1, 2e-5);
        raw.init(None);
        let (x1, f1) = (vr("load[1].position"), vr("load[1].force"));
        let rates = [vr("load[1].velocity"), vr("load[1].velocityPartial")];
        let steps = (1.5 / h).round() as usize;
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        for k in 0..steps {
            let t = k as f64 * h;
            assert_eq!(raw.set_real(&[x1, f1], &[v * t, force]), OK);
            let r = raw.get_real(&rates).unwrap();
            if k == 0 {
                // No previous point: speed 0, the total derivative is the partial one.
                assert_eq!(r[0], r[1]);
            }
            assert_eq!(raw.do_step(t, h), OK);
            // The load moved with the inferred speed: its position is extrapolated.
            let x = raw.get_real(&[x1]).unwrap()[0];
            let expected = if k == 0 { 0.0 } else { v * (t + h) };
            assert!(
                (x - expected).abs() < 1e-9,
                "k = {k}: {x} against {expected}"
            );
            let w = raw.get_real(&[vr("w_mid")]).unwrap()[0];
            let exact = fryba_mid(force, v, t + h);
            err = err.max((w - exact).abs());
            scale = scale.max(exact.abs());
        }
        errs.push(err / scale);
    }
    eprintln!("relative errors at H = 2e-3, 1e-3 s: {errs:?}");
    assert!(errs[0] < 1e-4 && errs[1] < 0.6 * errs[0], "{errs:?}");
}

/// The inferred speed enters the total derivative: load[1].velocity equals that of a master
/// that passes dx/dt = v from the second communication point on.
#[test]
fn the_inferred_speed_gives_the_total_derivative() {
    let (force, v, h) = (1.0e6, 55.6, 1e-3);
    let runs: Vec<Vec<[f64; 2]>> = [false, true]
        .into_iter()
        .map(|derivative| {
            let mut raw = setup(1, 1e-4);
            raw.init(None);
            let (x1, f1) = (vr("load[1].position"), vr("load[1].force"));
            let rates = [vr("load[1].velocity"), vr("load[1].velocityPartial")];
            (0..1000)
                .map(|k| {
                    let t = k as f64 * h;
                    assert_eq!(raw.set_real(&[x1, f1], &[v * t, force]), OK);
                    if derivative {
                        assert_eq!(raw.set_input_derivatives(&[x1], &[1], &[v]), OK);
                    }
                    let r = raw.get_real(&rates).unwrap();
                    assert_eq!(raw.do_step(t, h), OK);
                    [r[0], r[1]]
                })
                .collect()
        })
        .collect();
    let (inferred, given) = (&runs[0], &runs[1]);
    let scale = given.iter().map(|r| r[0].abs()).fold(0.0, f64::max);
    // Total and partial differ by v ∂w/∂x, a large part of the rate.
    let part = given
        .iter()
        .map(|r| (r[0] - r[1]).abs())
        .fold(0.0, f64::max);
    assert!(part > 0.3 * scale, "{part} {scale}");
    // Only the first step (speed 0 instead of v) separates the two runs.
    let diff = inferred
        .iter()
        .zip(given)
        .skip(1)
        .map(|(a, b)| (a[0] - b[0]).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "inferred against given: {:e} of the rate's maximum",
        diff / scale
    );
    assert!(diff < 1e-3 * scale, "{diff:e} of {scale:e}");
}

/// Once a derivative was given for a load's position, given derivatives are used: setting the
/// position again without one leaves the speed 0 (the FMI default), total = partial; a load
/// without one keeps inferring.
#[test]
fn a_given_derivative_turns_inference_off_for_that_load() {
    let mut raw = setup(2, 1e-4);
    raw.init(None);
    let vrs = two_loads();
    let rates = [
        vr("load[1].velocity"),
        vr("load[1].velocityPartial"),
        vr("load[2].velocity"),
        vr("load[2].velocityPartial"),
    ];
    let (v, h) = (55.6, 1e-3);
    for k in 0..300 {
        let t = k as f64 * h;
        assert_eq!(raw.set_real(&vrs, &[v * t + 20.0, 1e6, v * t, 1e6]), OK);
        if k == 0 {
            // A derivative for load 1 only, once.
            assert_eq!(raw.set_input_derivatives(&[vrs[0]], &[1], &[v]), OK);
        }
        let r = raw.get_real(&rates).unwrap();
        if k > 1 {
            assert_eq!(r[0], r[1], "load 1 at k = {k}: speed 0");
            assert!(
                (r[2] - r[3]).abs() > 1e-6 * r[2].abs(),
                "load 2 at k = {k}: {r:?}"
            );
        }
        assert_eq!(raw.do_step(t, h), OK);
    }
}

/// 64 constant forces 3 m apart set at every communication point without derivatives (a
/// 189 m train; loads enter and leave during the run) against superposed Frýba with free
/// vibration after each exit. Error: the first step (speed 0 until the second point) and
/// generalized-α at 20 µs (measured 4.7e-7 of the peak; bound 1e-5).
#[test]
fn sixty_four_loads_match_superposed_fryba() {
    let p = vbi::physics::Params::preset("train-bridge").unwrap();
    let (force, v, gap, n) = (5.0e4, p.vehicle.speed, 3.0, 64);
    let mut raw = setup(n as i32, 2e-5);
    raw.init(None);
    let mut vrs = Vec::new();
    for i in 1..=n {
        vrs.push(vr(&format!("load[{i}].position")));
        vrs.push(vr(&format!("load[{i}].force")));
    }
    let delays: Vec<(f64, f64)> = (0..n).map(|i| (force, gap * i as f64 / v)).collect();
    let last = vr(&format!("load[{n}].deflection"));
    let h = 1e-3;
    let steps = 3000;
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    let mut values = vec![0.0; 2 * n];
    for k in 0..steps {
        let t = k as f64 * h;
        for i in 0..n {
            values[2 * i] = v * t - gap * i as f64;
            values[2 * i + 1] = force;
        }
        assert_eq!(raw.set_real(&vrs, &values), OK);
        assert_eq!(raw.do_step(t, h), OK);
        let w = raw.get_real(&[vr("w_mid")]).unwrap()[0];
        let exact = fryba::fryba_mid(&p, &delays, t + h);
        err = err.max((w - exact).abs());
        scale = scale.max(exact.abs());
    }
    // The last load entered at 3.39 s > 3 s: still off the beam, reads 0.
    assert_eq!(raw.get_real(&[last]).unwrap()[0], 0.0);
    assert!(scale > 1e-3, "{scale}");
    eprintln!("64 loads: relative error {:e}", err / scale);
    assert!(err / scale < 1e-5, "relative error {:e}", err / scale);
}

#[test]
fn off_beam_loads_do_nothing_and_read_zero() {
    let mut raw = setup(2, 0.0);
    raw.init(None);
    let vrs = two_loads();
    assert_eq!(raw.set_real(&vrs, &[-3.0, 1e6, 106.0, 1e6]), OK);
    assert_eq!(raw.do_step(0.0, 0.1), OK);
    let out = raw
        .get_real(&[
            vr("w_mid"),
            vr("a_mid"),
            vr("M_mid"),
            vr("load[1].deflection"),
            vr("load[1].velocity"),
            vr("load[2].deflection"),
        ])
        .unwrap();
    assert!(out.iter().all(|&x| x == 0.0), "{out:?}");
    // Loads above loads.count are ignored: a force on load 3 does nothing, reads 0.
    let l3 = [vr("load[3].position"), vr("load[3].force")];
    assert_eq!(raw.set_real(&l3, &[52.5, 1e6]), OK);
    assert_eq!(raw.do_step(0.1, 0.1), OK);
    let out = raw
        .get_real(&[vr("w_mid"), vr("load[3].deflection")])
        .unwrap();
    assert_eq!(out, vec![0.0, 0.0]);
}

/// d/dt load[1].deflection = load[1].velocity (the total derivative, checked against a
/// central difference of the deflection along the moving load); the order-1 derivatives of
/// the velocities and of w_mid agree with differences too; a_mid has none.
#[test]
fn output_derivatives() {
    let mut raw = setup(1, 1e-5);
    raw.init(None);
    let (x1, f1) = (vr("load[1].position"), vr("load[1].force"));
    let v = 55.6;
    assert_eq!(raw.set_real(&[x1, f1], &[0.0, 1e6]), OK);
    assert_eq!(raw.set_input_derivatives(&[x1], &[1], &[v]), OK);
    let h = 1e-4;
    let names = [
        "load[1].deflection",
        "load[1].velocity",
        "load[1].velocityPartial",
        "w_mid",
        "M_mid",
    ];
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    let mut hist = Vec::new();
    let mut ders = Vec::new();
    for k in 0..6000 {
        assert_eq!(raw.do_step(k as f64 * h, h), OK);
        hist.push(raw.get_real(&vrs).unwrap());
        ders.push(raw.output_derivatives(&vrs, &[1; 5]).unwrap());
    }
    let velocity = raw.get_real(&[vr("load[1].velocity")]).unwrap()[0];
    assert_eq!(ders[5999][0], velocity);
    for (j, name) in names.iter().enumerate() {
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        for k in 1..5999 {
            let fd = (hist[k + 1][j] - hist[k - 1][j]) / (2.0 * h);
            err = err.max((fd - ders[k][j]).abs());
            scale = scale.max(ders[k][j].abs());
        }
        assert!(
            scale > 0.0 && err / scale < 2e-3,
            "{name}: {:e}",
            err / scale
        );
    }
    // The partial and the total derivative differ (by v dw/dx).
    let last = &hist[5999];
    assert!((last[1] - last[2]).abs() > 1e-3 * last[1].abs());
    raw.clear_log();
    assert_eq!(raw.output_derivatives(&[vr("a_mid")], &[1]), Err(ERROR));
    assert!(
        raw.last_message().contains("a_mid"),
        "{}",
        raw.last_message()
    );
    assert_eq!(raw.output_derivatives(&[vr("w_mid")], &[2]), Err(ERROR));
    assert!(
        raw.last_message().contains("order 2"),
        "{}",
        raw.last_message()
    );
    assert_eq!(raw.output_derivatives(&[x1], &[1]), Err(ERROR));
    assert!(raw.last_message().contains("not an output"));
}

#[test]
fn bad_calls_are_refused() {
    let mut raw = setup(1, 0.0);
    let x1 = vr("load[1].position");
    // Input derivatives of order 2, of an output, of an unknown VR.
    for (vrs, order, needle) in [
        (x1, 2, "order 2"),
        (x1, 0, "order 0"),
        (vr("w_mid"), 1, "not an input"),
        (9999, 1, "unknown value reference 9999"),
    ] {
        raw.clear_log();
        assert_eq!(raw.set_input_derivatives(&[vrs], &[order], &[1.0]), ERROR);
        assert!(
            raw.last_message().contains(needle),
            "{}",
            raw.last_message()
        );
    }
    // Unknown VR, a VehicleBridge-only VR, an output, a non-finite input.
    raw.clear_log();
    assert_eq!(raw.set_real(&[9999], &[0.0]), ERROR);
    assert!(raw.last_message().contains("unknown value reference"));
    assert_eq!(raw.set_real(&[vr("w_mid")], &[0.0]), ERROR);
    assert!(raw.last_message().contains("output"));
    assert_eq!(raw.set_real(&[x1], &[f64::NAN]), ERROR);
    assert!(raw.last_message().contains("not finite"));
    // Type mismatch.
    unsafe {
        let mut n = 0;
        assert_eq!((raw.api.fmi2GetInteger)(raw.c, &x1, 1, &mut n), ERROR);
    }
    // Illegal call sequence: output derivatives before initialization.
    assert_eq!(raw.output_derivatives(&[vr("w_mid")], &[1]), Err(ERROR));
    assert!(raw.last_message().contains("illegal call sequence"));
    // Inputs may be set in instantiated mode; parameters not after initialization.
    assert_eq!(raw.set_real(&[x1], &[1.0]), OK);
    raw.init(None);
    assert_eq!(raw.get_real(&[x1]).unwrap(), vec![1.0]);
    assert_eq!(raw.get_real(&[9999]), Err(ERROR));
    assert_eq!(raw.get_real(&[vr_vehicle_mass()]), Err(ERROR));
    assert!(raw.last_message().contains("unknown value reference"));
    assert_eq!(raw.set_real(&[vr("beam.EI")], &[1e12]), ERROR);
    assert!(raw.last_message().contains("fixed"));
    assert_eq!(raw.set_real(&[x1], &[2.0]), OK);
    assert_eq!(raw.set_input_derivatives(&[x1], &[1], &[1.0]), OK);
}

fn vr_vehicle_mass() -> u32 {
    // vehicle.mass exists in VehicleBridge (value reference 0) but not in Bridge.
    vbi::models::vehicle_bridge::VarId::Param(vbi::physics::ParamId::VehicleMass).vr()
}

#[test]
fn invalid_loads_count_is_refused_at_initialization() {
    for n in [0, 65] {
        let raw = setup(n, 0.0);
        assert_eq!(raw.exit_init_status(), ERROR);
        assert!(
            raw.last_message().contains(&format!("loads.count = {n}")),
            "{}",
            raw.last_message()
        );
    }
    let mut raw = setup(64, 0.0);
    raw.init(None);
}

/// The value references of loads 1…8 are those of the first Bridge (1000 + 3(i−1) for the
/// outputs, 2000 + 2(i−1) for the inputs); loads 9…64 read from 3000 + 3(i−1).
#[test]
fn value_references_of_the_loads() {
    for i in 1..=64u32 {
        let base = if i <= 8 { 1000 } else { 3000 };
        assert_eq!(vr(&format!("load[{i}].position")), 2000 + 2 * (i - 1));
        assert_eq!(vr(&format!("load[{i}].force")), 2001 + 2 * (i - 1));
        assert_eq!(vr(&format!("load[{i}].deflection")), base + 3 * (i - 1));
        assert_eq!(vr(&format!("load[{i}].velocity")), base + 3 * (i - 1) + 1);
        assert_eq!(
            vr(&format!("load[{i}].velocityPartial")),
            base + 3 * (i - 1) + 2
        );
    }
    assert_eq!(
        [vr("w_mid"), vr("a_mid"), vr("M_mid"), vr("loads.count")],
        [1100, 1101, 1102, 100]
    );
}

/// The inferred speeds are part of the FMU state: a master that passes no derivatives,
/// saves at t1, runs to t2, restores (in memory and serialized, also into a fresh instance)
/// and runs to t2 again gets the same bits.
#[test]
fn state_round_trip_with_inferred_speeds() {
    let mut raw = setup(2, 0.0);
    raw.init(None);
    let vrs = two_loads();
    let outs = [
        vr("w_mid"),
        vr("load[1].velocity"),
        vr("load[2].velocity"),
        vr("load[1].position"),
    ];
    let v = 55.6;
    // Positions set only at even points: at odd ones the load moves on at its speed.
    let run = |raw: &Raw, from: usize, to: usize| {
        let mut out = Vec::new();
        for k in from..to {
            let t = k as f64 * 1e-3;
            if k % 2 == 0 {
                assert_eq!(raw.set_real(&vrs, &[v * t, 1e5, v * t - 5.0, 2e5]), OK);
            }
            out.push(raw.get_real(&outs).unwrap());
            assert_eq!(raw.do_step(t, 1e-3), OK);
        }
        out.push(raw.get_real(&outs).unwrap());
        out
    };
    run(&raw, 0, 301);
    let bytes = raw.serialized_state();
    let first = run(&raw, 301, 600);
    assert!(first[0][1] != 0.0 && first[0][3] > 10.0, "{:?}", first[0]);
    assert_eq!(raw.restore_serialized(&bytes), OK);
    assert_eq!(run(&raw, 301, 600), first);
    let mut fresh = setup(2, 0.0);
    fresh.init(None);
    assert_eq!(fresh.restore_serialized(&bytes), OK);
    assert_eq!(run(&fresh, 301, 600), first);
}

/// Save at t1, run to t2, restore (in memory and serialized), run to t2 again: the same
/// bits. A serialized Bridge state is refused by a Vehicle2DOF and a VehicleBridge instance.
#[test]
fn state_round_trip() {
    let mut raw = setup(2, 0.0);
    raw.init(None);
    let vrs = two_loads();
    let outs = [
        vr("w_mid"),
        vr("load[1].deflection"),
        vr("load[2].velocity"),
    ];
    let v = 55.6;
    let run = |raw: &Raw, from: usize, to: usize| {
        for k in from..to {
            let t = k as f64 * 1e-3;
            assert_eq!(raw.set_real(&vrs, &[v * t, 1e5, v * t - 5.0, 2e5]), OK);
            assert_eq!(
                raw.set_input_derivatives(&[vrs[0], vrs[2]], &[1, 1], &[v, v]),
                OK
            );
            assert_eq!(raw.do_step(t, 1e-3), OK);
        }
        raw.get_real(&outs).unwrap()
    };
    run(&raw, 0, 300);
    let bytes = raw.serialized_state();
    let first = run(&raw, 300, 600);
    assert_eq!(raw.restore_serialized(&bytes), OK);
    let second = run(&raw, 300, 600);
    assert_eq!(first, second);
    assert!(first[0] != 0.0);
    // Corrupted: refused.
    let mut bad = bytes.clone();
    bad[70] ^= 1;
    assert_eq!(raw.restore_serialized(&bad), ERROR);
    // Another model's instance refuses it.
    let mut veh = Raw::new_model("vehicle", ModelKind::Vehicle2DOF);
    veh.init(None);
    assert_eq!(veh.restore_serialized(&bytes), ERROR);
    assert!(
        veh.last_message().contains("different model"),
        "{}",
        veh.last_message()
    );
    let mut vb = Raw::new("vb");
    vb.init(None);
    assert_eq!(vb.restore_serialized(&bytes), ERROR);
    // And a VehicleBridge state is refused by the Bridge.
    let vb_bytes = vb.serialized_state();
    assert_eq!(raw.restore_serialized(&vb_bytes), ERROR);
    // Reset goes back to the start values.
    unsafe { assert_eq!((raw.api.fmi2Reset)(raw.c), OK) };
    raw.init(None);
    assert_eq!(raw.get_real(&[vrs[0]]).unwrap(), vec![-1.0]);
}

#[test]
fn committed_model_description_equals_generated() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(B.committed_path());
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let generated = B.model_description_xml().unwrap();
    assert!(
        committed == generated,
        "{} is out of date; regenerate it with: cargo run -p fmu-build -- --write-model-description",
        path.display()
    );
    for needle in [
        "modelName=\"Bridge\"",
        "modelIdentifier=\"Bridge\"",
        "canInterpolateInputs=\"true\"",
        "maxOutputDerivativeOrder=\"1\"",
        "canHandleVariableCommunicationStepSize=\"true\"",
        "name=\"load[8].position\"",
        "name=\"load[64].velocityPartial\"",
        "name=\"load[1].velocityPartial\"",
        "Total derivative d/dt w(x(t), t)",
        "name=\"loads.count\"",
        &format!("guid=\"{}\"", B.guid().unwrap()),
    ] {
        assert!(generated.contains(needle), "{needle}");
    }
    assert!(!generated.contains("vehicle.mass"));
}
