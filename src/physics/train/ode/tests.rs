use super::super::{TrainSimulation, VehicleModel, VehicleSpec};
use super::*;

/// A short span so that entries, exits and free vibration fit in a fraction of a second.
fn short_span(modes: i64, rho_infinity: f64, step: f64) -> Params {
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.length = 30.0;
    p.beam.modes = modes;
    p.beam.damping_ratio = 0.02;
    p.vehicle.speed = 50.0;
    p.solver.step = step;
    p.solver.rho_infinity = rho_infinity;
    p
}

fn bogie(offset: f64) -> VehicleSpec {
    VehicleSpec {
        offset,
        model: VehicleModel::Bogie {
            body_mass: 40e3,
            body_inertia: 2.0e6,
            bogie_mass: 3.0e3,
            bogie_inertia: 3.0e3,
            wheelset_mass: 1.5e3,
            secondary_stiffness: 0.6e6,
            secondary_damping: 20e3,
            primary_stiffness: 2.0e6,
            primary_damping: 40e3,
            bogie_distance: 17.5,
            axle_distance: 2.5,
        },
    }
}

/// A locomotive of moving forces, a bogie car and a two-dof car: every vehicle model and
/// every kind of axle.
fn mixed_train() -> Train {
    Train {
        name: "mixed".into(),
        vehicles: vec![
            VehicleSpec {
                offset: 0.0,
                model: VehicleModel::Force {
                    axles: vec![0.0, 3.0],
                    loads: vec![150e3, 150e3],
                },
            },
            bogie(6.0),
            VehicleSpec {
                offset: 30.0,
                model: VehicleModel::TwoDof {
                    mass: 28950.0,
                    inertia: 60312.5,
                    stiffness: 880e3,
                    damping: 60e3,
                    wheelbase: 12.6,
                },
            },
        ],
    }
}

/// A reproducible pseudo-random number in [−1, 1).
fn noise(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// A random state of the size of realistic ones: deflections of mm, rates of cm/s.
fn random_state(ode: &TrainOde, seed: &mut u64) -> Vec<f64> {
    let (n, d) = (ode.modes(), ode.vehicle_dofs());
    let mut x = ode.initial_state();
    for i in 0..n {
        x[i] = 1e-3 * noise(seed);
        x[n + i] = 1e-2 * noise(seed);
    }
    for k in 0..d {
        x[2 * n + k] += 1e-3 * noise(seed);
        x[2 * n + d + k] = 1e-2 * noise(seed);
    }
    x
}

/// Classical RK4 from t0 to t1, each segment in equal steps of at most h ending exactly at
/// its boundaries.
fn rk4(ode: &mut TrainOde, x: &mut [f64], t0: f64, t1: f64, h: f64) {
    let len = x.len();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
    );
    let mut t = t0;
    while t < t1 {
        let seg = ode.segment_at(t);
        let end = ode.segment_end(seg).map_or(t1, |e| e.min(t1));
        let steps = ((end - t) / h).ceil().max(1.0) as usize;
        let dt = (end - t) / steps as f64;
        let start = t;
        for j in 0..steps {
            let tj = start + j as f64 * dt;
            ode.derivatives(seg, tj, x, &mut k1);
            for i in 0..len {
                tmp[i] = x[i] + 0.5 * dt * k1[i];
            }
            ode.derivatives(seg, tj + 0.5 * dt, &tmp, &mut k2);
            for i in 0..len {
                tmp[i] = x[i] + 0.5 * dt * k2[i];
            }
            ode.derivatives(seg, tj + 0.5 * dt, &tmp, &mut k3);
            for i in 0..len {
                tmp[i] = x[i] + dt * k3[i];
            }
            ode.derivatives(seg, tj + dt, &tmp, &mut k4);
            for i in 0..len {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        t = end;
    }
}

/// The largest difference of each output (w_mid, w_mid_rate, a_mid, M_mid, V_mid, the
/// forces, the body accelerations, the vehicle DOFs) between RK4 on the ODE (step 1e-5) and
/// the generalized-α stepper (ρ∞ = 1, step `h`) at `times` (none on a boundary), relative to
/// the output's largest value there.
fn differences_to_the_stepper(train: &Train, modes: i64, times: &[f64], h: f64) -> Vec<f64> {
    let params = short_span(modes, 1.0, h);
    let mut sim = TrainSimulation::new(params.clone(), train.clone()).unwrap();
    let mut ode = TrainOde::new(&params, train).unwrap();
    let mut x = ode.initial_state();
    let (mut t, mut modal, mut out) = (0.0, ModalOutputs::default(), TrainOutputs::default());
    let (mut reference, mut ours) = (Vec::new(), Vec::new());
    for &target in times {
        rk4(&mut ode, &mut x, t, target, 1e-5);
        t = target;
        sim.advance_to(target).unwrap();
        let r = sim.outputs();
        let seg = ode.segment_at(t);
        ode.outputs(seg, t, &x, true, &mut modal, &mut out);
        let (y, _) = sim.vehicle_dofs();
        let d = ode.vehicle_dofs();
        let n = ode.modes();
        let row = |o: &TrainOutputs, y: &[f64]| {
            let mut v = vec![o.w_mid, o.w_mid_rate, o.a_mid, o.m_mid, o.shear_mid];
            v.extend(&o.forces);
            v.extend(&o.body_acc);
            v.extend(y);
            v
        };
        reference.push(row(&r, &y));
        ours.push(row(&out, &x[2 * n..2 * n + d]));
    }
    (0..reference[0].len())
        .map(|c| {
            let scale = reference.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
            let diff = reference
                .iter()
                .zip(&ours)
                .map(|(r, o)| (r[c] - o[c]).abs())
                .fold(0.0, f64::max);
            if scale > 0.0 {
                diff / scale
            } else {
                diff
            }
        })
        .collect()
}

/// The stepper converges to the ODE's solution at second order: halving its step divides
/// every output's difference by about four (at least three), and at the smaller step the
/// differences are below `tol` (a_mid, which lives in the highest mode, converges slowest:
/// 7e-4 for the two-dof car at h = 2e-5, the others 1e-5 and less).
fn agrees_with_the_stepper(train: Train, modes: i64, times: &[f64], tol: f64) {
    let coarse = differences_to_the_stepper(&train, modes, times, 4e-5);
    let fine = differences_to_the_stepper(&train, modes, times, 2e-5);
    eprintln!("{}: coarse {coarse:?}\n fine {fine:?}", train.name);
    for (c, (&a, &b)) in coarse.iter().zip(&fine).enumerate() {
        assert!(b <= tol, "column {c}: difference {b:e} at h = 2e-5");
        assert!(
            b <= a / 3.0 || b <= 1e-9,
            "column {c}: {a:e} at h = 4e-5, {b:e} at 2e-5"
        );
    }
}

#[test]
fn rk4_on_the_ode_matches_the_stepper_for_the_two_dof_car() {
    let params = short_span(5, 1.0, 0.0);
    // Entry, both axles on, the front axle gone, free vibration.
    agrees_with_the_stepper(
        Train::two_dof(&params),
        5,
        &[0.1, 0.3, 0.55, 0.7, 0.9],
        1e-3,
    );
}

#[test]
fn rk4_on_the_ode_matches_the_stepper_for_a_mixed_train() {
    agrees_with_the_stepper(mixed_train(), 4, &[0.15, 0.45, 0.8, 1.1, 1.5], 1e-3);
}

#[test]
fn the_jacobian_is_exact_against_central_differences() {
    for (train, modes) in [
        (Train::two_dof(&short_span(5, 1.0, 0.0)), 5),
        (mixed_train(), 7),
    ] {
        let params = short_span(modes, 1.0, 0.0);
        let mut ode = TrainOde::new(&params, &train).unwrap();
        let len = ode.len();
        let mut seed = 7;
        for seg in 0..ode.segments() {
            let b = ode.boundaries();
            let t = if b[seg + 1].is_finite() {
                b[seg] + 0.37 * (b[seg + 1] - b[seg])
            } else {
                b[seg] + 0.1
            };
            let x = random_state(&ode, &mut seed);
            let (mut plus, mut minus) = (vec![0.0; len], vec![0.0; len]);
            let (mut e, mut jv) = (vec![0.0; len], vec![0.0; len]);
            let mut scale = vec![0.0; len];
            ode.nominals(&mut scale);
            for j in 0..len {
                let eps = 1e-4 * scale[j];
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[j] += eps;
                xm[j] -= eps;
                ode.derivatives(seg, t, &xp, &mut plus);
                ode.derivatives(seg, t, &xm, &mut minus);
                e.fill(0.0);
                e[j] = 1.0;
                ode.jacobian_times(seg, t, &e, &mut jv);
                for i in 0..len {
                    let fd = (plus[i] - minus[i]) / (2.0 * eps);
                    let mag = plus[i].abs().max(minus[i].abs()) / eps;
                    assert!(
                        (fd - jv[i]).abs() <= 1e-7 * jv[i].abs() + 1e-9 * mag,
                        "segment {seg}: d f{i} / d x{j}: difference {fd}, exact {}",
                        jv[i]
                    );
                }
            }
            // Affine: f(x) = A x + f(0).
            let (mut fx, mut f0, mut ax) = (vec![0.0; len], vec![0.0; len], vec![0.0; len]);
            ode.derivatives(seg, t, &x, &mut fx);
            ode.derivatives(seg, t, &vec![0.0; len], &mut f0);
            ode.jacobian_times(seg, t, &x, &mut ax);
            for i in 0..len {
                let tol = 1e-12 * (fx[i].abs() + f0[i].abs() + ax[i].abs());
                assert!((fx[i] - f0[i] - ax[i]).abs() <= tol, "segment {seg}, f{i}");
            }
        }
    }
}

#[test]
fn static_equilibrium_at_t0_has_zero_derivatives() {
    for train in [Train::two_dof(&short_span(5, 1.0, 0.0)), mixed_train()] {
        let params = short_span(6, 1.0, 0.0);
        let mut ode = TrainOde::new(&params, &train).unwrap();
        let x = ode.initial_state();
        let mut dx = vec![1.0; ode.len()];
        ode.derivatives(0, 0.0, &x, &mut dx);
        let g = params.gravity;
        for (i, v) in dx.iter().enumerate() {
            // Accelerations are sums of terms of the order of g.
            assert!(v.abs() <= 1e-12 * g, "derivative {i} = {v}");
        }
    }
}

#[test]
fn segments_follow_the_boundaries() {
    let params = short_span(3, 1.0, 0.0);
    let ode = TrainOde::new(&params, &mixed_train()).unwrap();
    let b = ode.boundaries().to_vec();
    assert_eq!(ode.segment_at(-1.0), 0);
    assert_eq!(ode.segment_at(0.0), 0);
    for s in 1..b.len() - 1 {
        assert_eq!(ode.segment_at(b[s]), s);
        assert_eq!(ode.segment_at(b[s] * (1.0 - 1e-12)), s - 1);
        assert_eq!(ode.segment_end(s - 1), Some(b[s]));
    }
    assert_eq!(ode.segment_at(1e300), b.len() - 2);
    assert_eq!(ode.segment_end(b.len() - 2), None);
    // The axles on the beam in a segment are those at its middle.
    assert_eq!(ode.axles_on_beam(0), 1);
    assert_eq!(ode.axles_on_beam(b.len() - 2), 0);
}
