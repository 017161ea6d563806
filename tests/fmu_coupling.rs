//! `Bridge.fmu` + `Vehicle2DOF.fmu` coupled through the raw C API by a Gauss–Seidel master
//! (the order of `scripts/cosimulate.py` without extrapolation), against `VehicleBridge.fmu`
//! at the same communication points, train-bridge start values.
//!
//! A master that passes no input derivatives (FMPy's SSP runner, libcosim, most tools) gets
//! the loads' speed inferred from their positions at the last two communication points, so it
//! reproduces VehicleBridge's default (`contact.totalDerivative=true`), not the thesis' partial
//! derivative; a master that passes dx/dt gets what it passes (unchanged).
//!
//! All three FMUs integrate with `solver.step` = 2.5e-5 s (it divides every H below), so what
//! remains is the splitting error of the co-simulation: inputs held over a step, first order
//! in H.

mod common;

use common::{vr_of, Fmi2Status, ModelKind, Raw};

const OK: Fmi2Status = Fmi2Status::Ok;
const INTERNAL_STEP: f64 = 2.5e-5;
/// VehicleBridge's DefaultExperiment stop time for train-bridge: the crossing plus two periods
/// of the first mode.
const STOP: f64 = 3.518;

/// Peaks and histories of one run, at every communication point.
struct Run {
    q1: Vec<f64>,
    q2: Vec<f64>,
    w_mid: Vec<f64>,
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::MIN, f64::max)
}

fn set_boolean(raw: &Raw, vr: u32, value: bool) {
    let v = [value as std::ffi::c_int];
    assert_eq!(
        unsafe { (raw.api.fmi2SetBoolean)(raw.c, &vr, 1, v.as_ptr()) },
        OK
    );
}

fn set_step(raw: &Raw, kind: ModelKind) {
    assert_eq!(
        raw.set_real(&[vr_of(kind, "solver.step")], &[INTERNAL_STEP]),
        OK
    );
}

/// VehicleBridge.fmu with `contact.totalDerivative` = `total`, sampled every `h`.
fn reference(h: f64, total: bool) -> Run {
    let k = ModelKind::VehicleBridge;
    let mut raw = Raw::new_model("vb", k);
    set_step(&raw, k);
    set_boolean(&raw, vr_of(k, "contact.totalDerivative"), total);
    raw.init(None);
    let outs = [vr_of(k, "Q1"), vr_of(k, "Q2"), vr_of(k, "w_mid")];
    let n = (STOP / h).round() as usize;
    let mut run = Run {
        q1: Vec::new(),
        q2: Vec::new(),
        w_mid: Vec::new(),
    };
    for step in 0..=n {
        let o = raw.get_real(&outs).unwrap();
        run.q1.push(o[0]);
        run.q2.push(o[1]);
        run.w_mid.push(o[2]);
        if step < n {
            assert_eq!(raw.do_step(step as f64 * h, h), OK);
        }
    }
    run
}

/// Bridge + Vehicle2DOF, Gauss–Seidel with held inputs. With `derivatives` the master passes
/// the positions' derivatives (the vehicle's output derivatives dx/dt = v); without, it only
/// sets values.
fn cosimulate(h: f64, derivatives: bool) -> Run {
    let (bk, vk) = (ModelKind::Bridge, ModelKind::Vehicle2DOF);
    let bridge = Raw::new_model("bridge", bk);
    let vehicle = Raw::new_model("vehicle", vk);
    set_step(&bridge, bk);
    set_step(&vehicle, vk);
    let b = |n: &str| vr_of(bk, n);
    let v = |n: &str| vr_of(vk, n);
    let x = [v("x_rear"), v("x_front")];
    let q = [v("Q1"), v("Q2")];
    let pos = [b("load[1].position"), b("load[2].position")];
    let force = [b("load[1].force"), b("load[2].force")];
    let rail_out = [
        b("load[1].deflection"),
        b("load[1].velocity"),
        b("load[2].deflection"),
        b("load[2].velocity"),
    ];
    let rail_in = [
        v("rail[1].deflection"),
        v("rail[1].velocity"),
        v("rail[2].deflection"),
        v("rail[2].velocity"),
    ];
    let w_mid = b("w_mid");
    // Values at t_k in the order of the direct feed-through: x -> positions -> rails -> Q.
    let exchange = |initial: bool| -> Vec<f64> {
        let xs = vehicle.get_real(&x).unwrap();
        assert_eq!(bridge.set_real(&pos, &xs), OK);
        if derivatives && !initial {
            let dx = vehicle.output_derivatives(&x, &[1, 1]).unwrap();
            assert_eq!(bridge.set_input_derivatives(&pos, &[1, 1], &dx), OK);
        }
        let r = bridge.get_real(&rail_out).unwrap();
        assert_eq!(vehicle.set_real(&rail_in, &r), OK);
        let qs = vehicle.get_real(&q).unwrap();
        assert_eq!(bridge.set_real(&force, &qs), OK);
        qs
    };
    for raw in [&bridge, &vehicle] {
        unsafe {
            assert_eq!(
                (raw.api.fmi2SetupExperiment)(raw.c, 0, 0.0, 0.0, 0, 0.0),
                OK
            );
            assert_eq!((raw.api.fmi2EnterInitializationMode)(raw.c), OK);
        }
    }
    exchange(true);
    for raw in [&bridge, &vehicle] {
        assert_eq!(unsafe { (raw.api.fmi2ExitInitializationMode)(raw.c) }, OK);
    }
    let n = (STOP / h).round() as usize;
    let mut run = Run {
        q1: Vec::new(),
        q2: Vec::new(),
        w_mid: Vec::new(),
    };
    for k in 0..=n {
        let qs = exchange(false);
        run.q1.push(qs[0]);
        run.q2.push(qs[1]);
        run.w_mid.push(bridge.get_real(&[w_mid]).unwrap()[0]);
        if k < n {
            let t = k as f64 * h;
            assert_eq!(vehicle.do_step(t, h), OK);
            let q1 = vehicle.get_real(&q).unwrap();
            assert_eq!(bridge.set_real(&force, &q1), OK);
            assert_eq!(bridge.do_step(t, h), OK);
        }
    }
    run
}

/// Differences of `co` from `reference`, relative to the reference's dynamic range
/// (max |y − y(0)|; y(0) = Mg/2 for Q, 0 for w_mid): the peaks' difference and the history's
/// largest difference, for Q1, Q2, w_mid.
fn differences(co: &Run, r: &Run) -> [(f64, f64); 3] {
    let one = |a: &[f64], b: &[f64]| {
        let range = b.iter().map(|y| (y - b[0]).abs()).fold(0.0, f64::max);
        let peak = (max(a) - max(b)).abs() / range;
        let hist = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / range;
        (peak, hist)
    };
    [
        one(&co.q1, &r.q1),
        one(&co.q2, &r.q2),
        one(&co.w_mid, &r.w_mid),
    ]
}

/// A master that passes no input derivatives reproduces VehicleBridge's default: the
/// differences from `contact.totalDerivative=true` shrink with H at first order and are far
/// below those from `contact.totalDerivative=false` (which do not shrink: they are the
/// difference of the formulations).
#[test]
fn a_master_without_input_derivatives_gets_the_default_formulation() {
    let steps = [1e-3, 5e-4, 2.5e-4];
    let mut to_total = Vec::new();
    for &h in &steps {
        let co = cosimulate(h, false);
        let total = differences(&co, &reference(h, true));
        let partial = differences(&co, &reference(h, false));
        eprintln!("H = {h:e}: against total (peak, history) Q1 Q2 w_mid {total:?}; against partial {partial:?}");
        for j in 0..3 {
            // The splitting error of held inputs, c·H: measured c = 7.2 /s (Q1), 6.6 /s (Q2),
            // 0.022 /s (w_mid) for the history, a tenth of that for the peaks; bounded here
            // by 10 /s and 0.05 /s.
            let c = if j < 2 { 10.0 } else { 0.05 };
            assert!(total[j].1 < c * h, "H = {h}, column {j}: {:e}", total[j].1);
            assert!(total[j].0 < total[j].1, "H = {h}, column {j}");
            // The formulations differ by far more (measured: Q1 12 % of its range, w_mid
            // 4.2e-4 of its peak, whatever H).
            assert!(total[j].1 < 0.2 * partial[j].1, "H = {h}, column {j}");
            assert!(total[j].0 < 0.2 * partial[j].0, "H = {h}, column {j}");
        }
        assert!(partial[0].1 > 0.1, "{partial:?}");
        to_total.push(total);
    }
    for pair in to_total.windows(2) {
        for (j, (coarse, fine)) in pair[0].iter().zip(&pair[1]).enumerate() {
            // First order: halving H about halves the history's difference (measured
            // 0.44 to 0.50).
            let ratio = fine.1 / coarse.1;
            assert!(0.35 < ratio && ratio < 0.65, "column {j}: ratio {ratio}");
        }
    }
}

/// A master that passes dx/dt: the same coupling as before the speed was inferred (the
/// given derivatives are used), also reproducing the default.
#[test]
fn a_master_with_input_derivatives_gets_the_default_formulation() {
    let h = 5e-4;
    let co = cosimulate(h, true);
    let total = differences(&co, &reference(h, true));
    let partial = differences(&co, &reference(h, false));
    eprintln!("with derivatives, H = {h:e}: against total {total:?}; against partial {partial:?}");
    for j in 0..3 {
        assert!(total[j].1 < 0.2 * partial[j].1, "column {j}");
    }
    // Without derivatives only the first step differs (the speed is 0 until the second
    // communication point, exact after it): below the splitting error (measured: 0.7 % of
    // it for Q1, 0.9 % for Q2, 15 % for w_mid).
    let inferred = differences(&cosimulate(h, false), &co);
    eprintln!("without against with derivatives: {inferred:?}");
    for j in 0..3 {
        assert!(inferred[j].1 < 0.3 * total[j].1, "column {j}: {inferred:?}");
    }
}
