//! The train solver (`vbi::physics::train`) against a dense reference of the thesis' car,
//! closed forms and limits. Every test prints its measured figure (`cargo test --release --test
//! train_validation -- --nocapture`).
//!
//! Closed form (Frýba, *Vibration of solids and structures under moving loads*, ch. 1): a
//! constant force P entering an undamped simply supported beam at t = 0 at speed v gives,
//! while 0 ≤ t ≤ L/v,
//!
//!   qₙ(t) = 2P / (ρAL (ωₙ² − Ωₙ²)) · [sin Ωₙt − (Ωₙ/ωₙ) sin ωₙt],   Ωₙ = nπv/L,
//!
//! and free vibration afterwards; several forces superpose with their entry delays.

#[path = "common/fryba.rs"]
mod fryba;

use fryba::fryba_mid;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use vbi::physics::integrator::GenAlpha;
use vbi::physics::train::{Train, TrainSimulation, VehicleModel, VehicleSpec};
use vbi::physics::Params;

fn force_train(axles: &[f64], loads: &[f64]) -> Train {
    Train {
        name: "forces".into(),
        vehicles: vec![VehicleSpec {
            offset: 0.0,
            model: VehicleModel::Force {
                axles: axles.to_vec(),
                loads: loads.to_vec(),
            },
        }],
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// The thesis' car on the beam assembled as dense matrices straight from the equations of
/// `vbi::physics::simulation` (y = (q₁…q_N, u, θ), M ÿ + C(t) ẏ + K(t) y = F) and stepped by
/// generalized-α with one dense LU per step (the modes' mass and damping tuned as the stepper
/// tunes them, `GenAlpha::tuned_mass_damping`): an independent check of the stepper's Woodbury
/// reduction, its vehicle blocks, its phase rotation and its grid.
struct DenseCar {
    p: Params,
    n: usize,
    chi: f64,
    modal_mass: f64,
    omega: Vec<f64>,
}

impl DenseCar {
    fn new(p: &Params) -> DenseCar {
        let n = p.beam.modes as usize;
        let rho_a = p.mass_per_length();
        let l = p.beam.length;
        DenseCar {
            p: p.clone(),
            n,
            chi: if p.contact.total_derivative { 1.0 } else { 0.0 },
            modal_mass: 0.5 * rho_a * l,
            omega: (1..=n)
                .map(|k| (k as f64 * PI / l).powi(2) * (p.beam.ei / rho_a).sqrt())
                .collect(),
        }
    }

    /// Axle a (0 rear at vt − W, σ = +1; 1 front at vt, σ = −1): gₐ and eₐ at time t.
    fn contact_vectors(&self, t: f64, a: usize, on: bool) -> (DVector<f64>, DVector<f64>) {
        let (n, v, wb, l) = (
            self.n,
            self.p.vehicle.speed,
            self.p.vehicle.wheelbase,
            self.p.beam.length,
        );
        let sigma = if a == 0 { 1.0 } else { -1.0 };
        let x = v * t - if a == 0 { wb } else { 0.0 };
        let mut g = DVector::zeros(n + 2);
        let mut e = DVector::zeros(n + 2);
        if on {
            for k in 0..n {
                let kn = (k + 1) as f64 * PI / l;
                g[k] = -(kn * x).sin();
                e[k] = -self.chi * v * kn * (kn * x).cos();
            }
        }
        g[n] = 1.0;
        g[n + 1] = sigma * 0.5 * wb;
        (g, e)
    }

    /// M, C(t), K(t), F with the axles' contact status `on`.
    fn matrices(&self, t: f64, on: [bool; 2]) -> [DMatrix<f64>; 3] {
        let (n, pv) = (self.n, &self.p.vehicle);
        let zeta = self.p.beam.damping_ratio;
        let mut m = DMatrix::zeros(n + 2, n + 2);
        let mut c = DMatrix::zeros(n + 2, n + 2);
        let mut k = DMatrix::zeros(n + 2, n + 2);
        for i in 0..n {
            m[(i, i)] = self.modal_mass;
            c[(i, i)] = 2.0 * zeta * self.omega[i] * self.modal_mass;
            k[(i, i)] = self.omega[i].powi(2) * self.modal_mass;
        }
        m[(n, n)] = pv.mass;
        m[(n + 1, n + 1)] = pv.inertia;
        // Generalized force −Σ gₐ Qₐ with Qₐ = k gₐ·y + c (gₐ·ẏ + eₐ·y).
        for (a, &on_beam) in on.iter().enumerate() {
            let (g, e) = self.contact_vectors(t, a, on_beam);
            c += &g * g.transpose() * pv.damping;
            k += &g * g.transpose() * pv.stiffness + &g * e.transpose() * pv.damping;
        }
        [m, c, k]
    }

    fn gravity(&self) -> DVector<f64> {
        let mut f = DVector::zeros(self.n + 2);
        f[self.n] = self.p.vehicle.mass * self.p.gravity;
        f
    }

    /// Grid points (t, y) from 0 to `t_end`: steps of h, each segment between axle entries
    /// and exits ending exactly on its boundary, the acceleration made consistent at the start
    /// of every segment.
    fn run(&self, h: f64, t_end: f64) -> Vec<(f64, DVector<f64>)> {
        let (v, wb, l) = (
            self.p.vehicle.speed,
            self.p.vehicle.wheelbase,
            self.p.beam.length,
        );
        let mut bounds = vec![0.0, wb / v, l / v, (l + wb) / v];
        bounds.sort_by(f64::total_cmp);
        bounds.push(f64::INFINITY);
        let ga = GenAlpha::new(self.p.solver.rho_infinity);
        let (am, af, gamma, beta) = (ga.alpha_m, ga.alpha_f, ga.gamma, ga.beta);
        // The steps of size h (and the consistent accelerations) take each mode's tuned mass
        // and damping; the shorter steps that end a segment the physical ones.
        let zeta = self.p.beam.damping_ratio;
        let tuned: Vec<(f64, f64, f64)> = self
            .omega
            .iter()
            .map(|w| {
                let (m, c, k) = (
                    self.modal_mass,
                    2.0 * zeta * w * self.modal_mass,
                    w * w * self.modal_mass,
                );
                let (mt, ct) = ga.tuned_mass_damping(h, (m, c, k));
                (mt, ct, c)
            })
            .collect();
        // The diagonal of C also holds the contact dashpots: only the modal part changes.
        let tune = |[mut m, mut c, k]: [DMatrix<f64>; 3]| {
            for (i, &(mt, ct, physical)) in tuned.iter().enumerate() {
                m[(i, i)] = mt;
                c[(i, i)] += ct - physical;
            }
            [m, c, k]
        };
        let mut y = DVector::zeros(self.n + 2);
        y[self.n] = self.p.vehicle.mass * self.p.gravity / (2.0 * self.p.vehicle.stiffness);
        let mut yd = DVector::zeros(self.n + 2);
        let mut out = vec![(0.0, y.clone())];
        let mut t = 0.0;
        for seg in bounds.windows(2) {
            let (start, end) = (seg[0], seg[1]);
            let mid = if end.is_finite() {
                0.5 * (start + end)
            } else {
                start + 1.0
            };
            let on = [v * mid - wb, v * mid].map(|x| 0.0 < x && x < l);
            let [m, c, k] = tune(self.matrices(t, on));
            let mut ydd = m
                .lu()
                .solve(&(self.gravity() - &c * &yd - &k * &y))
                .unwrap();
            for j in 1u64.. {
                let grid = start + j as f64 * h;
                let t_new = if grid >= end - 1e-6 * h { end } else { grid };
                let hs = t_new - t;
                let physical = self.matrices(t + (1.0 - af) * hs, on);
                // As the stepper: a grid step has size h (here hs up to rounding).
                let regular = t_new != end || hs == h;
                let [m, c, k] = if regular { tune(physical) } else { physical };
                let y_pred = &y + &yd * hs + &ydd * (hs * hs * (0.5 - beta));
                let v_pred = &yd + &ydd * (hs * (1.0 - gamma));
                let lhs = &m * (1.0 - am)
                    + &c * ((1.0 - af) * hs * gamma)
                    + &k * ((1.0 - af) * hs * hs * beta);
                let rhs = self.gravity()
                    - &m * &ydd * am
                    - &c * (&v_pred * (1.0 - af) + &yd * af)
                    - &k * (&y_pred * (1.0 - af) + &y * af);
                let acc = lhs.lu().solve(&rhs).unwrap();
                y = y_pred + &acc * (hs * hs * beta);
                yd = v_pred + &acc * (hs * gamma);
                ydd = acc;
                t = t_new;
                out.push((t, y.clone()));
                if t >= t_end {
                    return out;
                }
                if t == end {
                    break;
                }
            }
        }
        out
    }
}

/// Test 1: the stepper's one-car case against the dense reference at every grid point of a
/// whole run and its free vibration (stepped here too: the closed form is test 1b), three
/// presets, both contact formulations: modal coordinates relative to their peak, u and
/// (W/2)·θ relative to the static u₀, within 1e-12 (rounding only: same grid, same scheme,
/// another linear solve).
#[test]
fn one_two_dof_car_equals_the_dense_reference() {
    for (name, total) in ["thesis-appendix", "train-bridge", "hyperloop-tube"]
        .into_iter()
        .flat_map(|n| [(n, true), (n, false)])
    {
        let mut p = Params::preset(name).unwrap();
        p.contact.total_derivative = total;
        let mut sim = TrainSimulation::new(p.clone(), Train::two_dof(&p)).unwrap();
        sim.set_closed_form_free_vibration(false);
        let dense = DenseCar::new(&p);
        let n = dense.n;
        let points = dense.run(sim.step_size(), p.default_end_time());
        let q_peak = points
            .iter()
            .flat_map(|(_, y)| y.rows(0, n).iter().map(|v| v.abs()).collect::<Vec<_>>())
            .fold(0.0f64, f64::max);
        let u0 = points[0].1[n];
        let half = 0.5 * p.vehicle.wheelbase;
        let (mut worst_q, mut worst_body) = (0.0f64, 0.0f64);
        for (t, y) in &points {
            sim.advance_to(*t).unwrap();
            let s = sim.state();
            assert_eq!(s.next.t, *t, "{name}: grid");
            for k in 0..n {
                worst_q = worst_q.max((s.next.q[k] - y[k]).abs() / q_peak);
            }
            worst_body = worst_body
                .max((s.next.y[0] - y[n]).abs() / u0)
                .max(half * (s.next.y[1] - y[n + 1]).abs() / u0);
        }
        eprintln!(
            "{name} (total derivative {total}): {} grid points, modal coordinates {worst_q:.1e}, \
             body {worst_body:.1e}",
            points.len()
        );
        assert!(worst_q <= 1e-12 && worst_body <= 1e-12, "{name}");
    }
}

/// Test 1b: after the last exit the free vibration is evaluated in closed form; against the
/// exact solution of the dense system (constant matrices once both axles are off: y − y_s
/// with K y_s = F, then exp(Aτ) of the first-order system, nalgebra's Padé exponential)
/// from the stepper's own state at the exit, for 3 s: modal coordinates relative to their peak,
/// u and (W/2)·θ relative to u₀, within 1e-11 (two exact evaluations, rounding only), for the
/// three presets with the beam undamped and damped (ζ = 2 %).
#[test]
fn the_free_vibration_is_the_exact_solution_from_the_exit() {
    for (name, zeta) in ["thesis-appendix", "train-bridge", "hyperloop-tube"]
        .into_iter()
        .flat_map(|n| [(n, 0.0), (n, 0.02)])
    {
        let mut p = Params::preset(name).unwrap();
        p.beam.damping_ratio = zeta;
        let mut sim = TrainSimulation::new(p.clone(), Train::two_dof(&p)).unwrap();
        let exit = sim.boundaries()[sim.boundaries().len() - 2];
        sim.advance_to(exit).unwrap();
        let s = sim.state();
        assert_eq!(s.next.t, exit, "{name}");
        let dense = DenseCar::new(&p);
        let n = dense.n;
        let [m, c, k] = dense.matrices(exit, [false, false]);
        let y_static = k.clone().lu().solve(&dense.gravity()).unwrap();
        let d = n + 2;
        let minv = m.try_inverse().unwrap();
        let mut a = DMatrix::zeros(2 * d, 2 * d);
        a.view_mut((0, d), (d, d)).fill_with_identity();
        a.view_mut((d, 0), (d, d)).copy_from(&(-&minv * &k));
        a.view_mut((d, d), (d, d)).copy_from(&(-&minv * &c));
        let mut z0 = DVector::zeros(2 * d);
        for i in 0..n {
            z0[i] = s.next.q[i];
            z0[d + i] = s.next.q_rate[i];
        }
        for i in 0..2 {
            z0[n + i] = s.next.y[i] - y_static[n + i];
            z0[d + n + i] = s.next.y_rate[i];
        }
        let u0 = y_static[n];
        let half = 0.5 * p.vehicle.wheelbase;
        let (mut worst_q, mut worst_body, mut q_peak) = (0.0f64, 0.0f64, 0.0f64);
        let mut rows = Vec::new();
        for j in 1..=300 {
            let tau = 0.01 * f64::from(j);
            let z = (&a * tau).exp() * &z0;
            sim.advance_to(exit + tau).unwrap();
            let st = sim.state();
            for i in 0..n {
                q_peak = q_peak.max(z[i].abs());
            }
            rows.push((z, st));
        }
        for (z, st) in &rows {
            for i in 0..n {
                worst_q = worst_q.max((st.next.q[i] - z[i]).abs() / q_peak);
            }
            worst_body = worst_body
                .max((st.next.y[0] - y_static[n] - z[n]).abs() / u0)
                .max(half * (st.next.y[1] - y_static[n + 1] - z[n + 1]).abs() / u0);
        }
        eprintln!("{name} (zeta {zeta}): modal coordinates {worst_q:.1e}, body {worst_body:.1e}");
        assert!(
            q_peak > 0.0 && worst_q <= 1e-11 && worst_body <= 1e-11,
            "{name} {zeta}"
        );
    }
}

/// Largest |w_mid − Frýba| over the run relative to the largest |Frýba|.
fn force_train_error(p: &Params, train: &Train, t_end: f64, samples: usize) -> f64 {
    let mut sim = TrainSimulation::new(p.clone(), train.clone()).unwrap();
    let VehicleModel::Force { axles, loads } = &train.vehicles[0].model else {
        unreachable!()
    };
    let forces: Vec<(f64, f64)> = axles
        .iter()
        .zip(loads)
        .map(|(&d, &f)| (f, d / p.vehicle.speed))
        .collect();
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for i in 1..=samples {
        let t = t_end * i as f64 / samples as f64;
        sim.advance_to(t).unwrap();
        let exact = fryba_mid(p, &forces, t);
        err = err.max((sim.outputs().w_mid - exact).abs());
        scale = scale.max(exact.abs());
    }
    err / scale
}

fn undamped_train_bridge(speed: f64) -> Params {
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.damping_ratio = 0.0;
    p.vehicle.speed = speed;
    p
}

/// Test 2: Moving constant forces against the superposed Frýba closed form (exact for the N-mode
/// model): the error is the integrator's alone, so it must fall as h² (observed order > 1.9
/// over h = 5e-4 … 6.25e-5 s, the asymptotic range for mode 5 as in physics_validation.rs),
/// for 4 axles of varied loads and spacing, and for the first 7 axles of HSLM-A1 (EN 1991-2
/// Annex E, P = 170 kN) on a 15 m span.
#[test]
fn force_trains_match_fryba_at_second_order() {
    let four = force_train(&[0.0, 2.5, 19.0, 21.5], &[1.2e5, 1.6e5, 0.9e5, 1.4e5]);
    let hslm = force_train(
        &[0.0, 3.0, 14.0, 17.0, 20.525, 22.525, 35.7625],
        &[1.7e5; 7],
    );
    let mut short = undamped_train_bridge(80.0);
    short.beam.length = 15.0;
    short.beam.area = 8.0;
    short.beam.ei = 2.0e10;
    for (label, p, train, hs) in [
        (
            "4 axles, 105 m",
            undamped_train_bridge(80.0),
            four,
            [5e-4, 2.5e-4, 1.25e-4, 6.25e-5],
        ),
        // ω₅ = 1120 rad/s: ω₅h ≤ 0.11 from h = 1e-4 s.
        (
            "HSLM-A1 head, 15 m",
            short,
            hslm,
            [1e-4, 5e-5, 2.5e-5, 1.25e-5],
        ),
    ] {
        let mut p = p;
        let t_end = (p.beam.length + train.length()) / p.vehicle.speed + 0.3;
        let errors: Vec<f64> = hs
            .iter()
            .map(|&h| {
                p.solver.step = h;
                force_train_error(&p, &train, t_end, 600)
            })
            .collect();
        let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!("{label}: errors {errors:?}, orders {orders:.3?}");
        for o in &orders {
            assert!(*o > 1.9, "{label}: orders {orders:?} errors {errors:?}");
        }
        assert!(errors[3] < 1e-5, "{label}: {errors:?}");
    }
}

fn stiff_bogie(scale: f64) -> VehicleModel {
    VehicleModel::Bogie {
        body_mass: 40_000.0,
        body_inertia: 2.0e6,
        bogie_mass: 300.0 / scale,
        bogie_inertia: 300.0 / scale,
        wheelset_mass: 1_500.0,
        secondary_stiffness: 1.0e9 * scale,
        secondary_damping: 1.0e5,
        primary_stiffness: 2.0e9 * scale,
        primary_damping: 1.0e5,
        bogie_distance: 17.5,
        axle_distance: 2.5,
    }
}

/// Test 3: A bogie car with very stiff suspensions (k_p = 2e9, k_s = 1e9 N/m) and light bogies
/// (300 kg) on a very heavy, stiff beam is four moving forces of its static axle loads. What
/// remains is the vehicle's inertia riding on the vibrating beam, first order in the mass
/// ratio (car ÷ span): with the beam 10× heavier and 10× stiffer (same frequencies, 1/10 the
/// deflection) the deviation must fall about tenfold. Compared on w_mid (relative to its peak)
/// against the force train at the same step h = 2e-5 s (ω_bogie·h = 0.07); tolerance 2e-4 for
/// the heavier beam (mass ratio 3.3e-4), and a ratio > 5 between the two.
#[test]
fn stiff_bogie_on_heavy_beam_is_four_moving_forces() {
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.length = 30.0;
    p.beam.modes = 10;
    p.beam.damping_ratio = 0.02;
    p.vehicle.speed = 60.0;
    p.solver.step = 2e-5;
    let car = stiff_bogie(1.0);
    let loads = car.static_loads(p.gravity);
    let axles = car.axle_distances();
    let bogie = Train {
        name: "bogie".into(),
        vehicles: vec![VehicleSpec {
            offset: 0.0,
            model: car,
        }],
    };
    let forces = force_train(&axles, &loads);
    let mut devs = Vec::new();
    for heavy in [1.0, 10.0] {
        // ρA = 4.8e5 or 4.8e6 kg/m: the car is 1/300 or 1/3000 of the span's mass.
        p.beam.area = 200.0 * heavy;
        p.beam.ei = 1.0e13 * heavy;
        let mut a = TrainSimulation::new(p.clone(), bogie.clone()).unwrap();
        let mut b = TrainSimulation::new(p.clone(), forces.clone()).unwrap();
        let t_end = (p.beam.length + bogie.length()) / p.vehicle.speed + 0.2;
        let (mut err, mut scale_w, mut force_dev) = (0.0f64, 0.0f64, 0.0f64);
        for i in 1..=2000 {
            let t = t_end * i as f64 / 2000.0;
            a.advance_to(t).unwrap();
            b.advance_to(t).unwrap();
            let (oa, ob) = (a.outputs(), b.outputs());
            err = err.max((oa.w_mid - ob.w_mid).abs());
            scale_w = scale_w.max(ob.w_mid.abs());
            for (fa, fb) in oa.forces.iter().zip(&ob.forces) {
                force_dev = force_dev.max((fa - fb).abs() / fb);
            }
        }
        let dev = err / scale_w;
        eprintln!(
            "bogie vs 4 forces, beam mass ×{heavy}: w_mid {dev:.2e}, max |Q − P|/P {force_dev:.2e}"
        );
        devs.push(dev);
    }
    assert!(devs[1] < 2e-4, "{devs:?}");
    assert!(devs[0] / devs[1] > 5.0, "{devs:?}");
}

fn car(mass: f64) -> VehicleModel {
    let p = Params::preset("train-bridge").unwrap();
    VehicleModel::TwoDof {
        mass,
        inertia: p.vehicle.inertia * mass / p.vehicle.mass,
        stiffness: p.vehicle.stiffness,
        damping: p.vehicle.damping,
        wheelbase: p.vehicle.wheelbase,
    }
}

/// Test 4: Two cars far apart (gap 3000 m ≫ L = 105 m, so one car on the beam at a time, ζ = 0.05
/// so the first car's free vibration decays by e^{−ζω₁t} ≈ 1e-12 before the second enters).
/// (a) Until the second car enters, the train run equals a one-car run of the first car bit
/// for bit: the waiting car sits in the vehicle block on rigid rails, outside the Woodbury
/// set, the grid is the same. (b) The second car's crossing equals a one-car run of it shifted
/// by its entry time; the difference is the leftover free vibration and the rounding of the
/// shifted grid times; tolerance 1e-9 of the peak.
#[test]
fn far_apart_cars_superpose_in_time() {
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.damping_ratio = 0.05;
    p.solver.step = 2.0e-4;
    let gap = 3000.0;
    let train = Train {
        name: "two".into(),
        vehicles: vec![
            VehicleSpec {
                offset: 0.0,
                model: car(28_950.0),
            },
            VehicleSpec {
                offset: gap,
                model: car(45_000.0),
            },
        ],
    };
    let one = |m: VehicleModel| Train {
        name: "one".into(),
        vehicles: vec![VehicleSpec {
            offset: 0.0,
            model: m,
        }],
    };
    let mut both = TrainSimulation::new(p.clone(), train).unwrap();
    let mut first = TrainSimulation::new(p.clone(), one(car(28_950.0))).unwrap();
    // The first car's exit is the one-car run's last: stepped on, as in the train.
    first.set_closed_form_free_vibration(false);
    let mut second = TrainSimulation::new(p.clone(), one(car(45_000.0))).unwrap();
    let v = p.vehicle.speed;
    let t2 = gap / v;
    let window = (p.beam.length + 12.6) / v + 1.0;
    for i in 1..=1000 {
        let t = window * i as f64 / 1000.0;
        both.advance_to(t).unwrap();
        first.advance_to(t).unwrap();
        let (a, b) = (both.outputs(), first.outputs());
        assert_eq!(a.w_mid, b.w_mid, "t = {t}");
        assert_eq!(a.forces[..2], b.forces[..], "t = {t}");
    }
    // Second window: outputs at t2 + τ against the single run at τ.
    let (mut err, mut peak, mut ferr) = (0.0f64, 0.0f64, 0.0f64);
    for i in 1..=1000 {
        let tau = window * i as f64 / 1000.0;
        both.advance_to(t2 + tau).unwrap();
        second.advance_to(tau).unwrap();
        let (a, b) = (both.outputs(), second.outputs());
        err = err.max((a.w_mid - b.w_mid).abs());
        peak = peak.max(b.w_mid.abs());
        ferr = ferr
            .max((a.forces[2] - b.forces[0]).abs() / b.forces[0])
            .max((a.forces[3] - b.forces[1]).abs() / b.forces[1]);
    }
    eprintln!(
        "second car vs its own run: w_mid {:.2e} of peak, forces {ferr:.2e}",
        err / peak
    );
    assert!(
        err / peak < 1e-9 && ferr < 1e-9,
        "{:e} {ferr:e}",
        err / peak
    );
}

/// Test 5: Quasi-static crossing (v = 0.1 m/s over 20 m, ζ = 0.05): with the bogie car's centre at
/// mid-span every contact force equals its static axle load (to 1e-6; the dynamic part is of
/// order (Ω₁/ω₁)² plus the slope-rate term c·v·∂w/∂x) and w_mid equals the static deflection
/// under the four loads, Σ P·b(3L² − 4b²)/(48EI), b = min(x, L − x), to the modal truncation
/// of N = 40 modes (static series error ∝ N⁻³, below 1e-5) plus the same dynamic term.
#[test]
fn quasi_static_crossing_gives_static_loads_and_deflection() {
    let mut p = Params::preset("thesis-appendix").unwrap();
    p.vehicle.speed = 0.1;
    p.beam.modes = 40;
    p.beam.damping_ratio = 0.05;
    p.beam.ei = 2.0e10;
    p.beam.area = 3.0;
    p.solver.step = 2e-3;
    let model = VehicleModel::Bogie {
        body_mass: 20_000.0,
        body_inertia: 5.0e5,
        bogie_mass: 2_000.0,
        bogie_inertia: 1_500.0,
        wheelset_mass: 1_000.0,
        secondary_stiffness: 4.0e5,
        secondary_damping: 3.0e4,
        primary_stiffness: 1.0e6,
        primary_damping: 2.0e4,
        bogie_distance: 10.0,
        axle_distance: 2.0,
    };
    let loads = model.static_loads(p.gravity);
    let d = model.axle_distances();
    let train = Train {
        name: "slow".into(),
        vehicles: vec![VehicleSpec { offset: 0.0, model }],
    };
    let mut sim = TrainSimulation::new(p.clone(), train).unwrap();
    let (l, ei) = (p.beam.length, p.beam.ei);
    // Body centre (6 m behind the front axle) at mid-span.
    let t = (0.5 * l + 6.0) / p.vehicle.speed;
    sim.advance_to(t).unwrap();
    let o = sim.outputs();
    let mut w_static = 0.0;
    let mut force_dev = 0.0f64;
    for k in 0..4 {
        let x = p.vehicle.speed * t - d[k];
        let b = x.min(l - x);
        w_static += loads[k] * b * (3.0 * l * l - 4.0 * b * b) / (48.0 * ei);
        force_dev = force_dev.max(rel(o.forces[k], loads[k]));
    }
    let w_dev = rel(o.w_mid, w_static);
    eprintln!("quasi-static: |Q − P|/P {force_dev:.2e}, w_mid vs static {w_dev:.2e}");
    assert!(force_dev < 1e-6, "{force_dev:e}");
    assert!(w_dev < 2e-5, "{w_dev:e}");
}

/// Test 7: energy balance of an undamped mixed train (ζ = 0, c = 0, total derivative): the
/// system is conservative but for the work of whatever keeps v constant, so
/// E(t) − E(0) = ∫ −v Σ Qₖ ∂w/∂x(xₖ) dt exactly (docs/model.md for the two-dof car). This
/// checks every term of the bogie equations (secondary and primary springs, pitch arms, the
/// wheelset weight on the rail) and the force axles against each other. Integral by the
/// trapezoidal rule on 20 000 samples plus every entry/exit time. Tolerance 1e-6 of the largest
/// |E − E(0)| at h = 1e-4 and 5e-5 s: measured 2.4e-8 and 2.3e-8, i.e. the quadrature's
/// error, not the integrator's (a suspension term inconsistent between two equations, e.g. a
/// wrong sign or arm in one of them, would break the balance).
#[test]
fn undamped_mixed_train_keeps_the_energy_balance() {
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.damping_ratio = 0.0;
    p.solver.step = 5e-5;
    let bogie = VehicleModel::Bogie {
        body_mass: 40_000.0,
        body_inertia: 2.0e6,
        bogie_mass: 3_000.0,
        bogie_inertia: 3_000.0,
        wheelset_mass: 1_500.0,
        secondary_stiffness: 6.0e5,
        secondary_damping: 0.0,
        primary_stiffness: 1.2e6,
        primary_damping: 0.0,
        bogie_distance: 17.5,
        axle_distance: 2.5,
    };
    let mut two = car(30_000.0);
    if let VehicleModel::TwoDof { damping, .. } = &mut two {
        *damping = 0.0;
    }
    let train = Train {
        name: "mixed".into(),
        vehicles: vec![
            VehicleSpec {
                offset: 0.0,
                model: bogie.clone(),
            },
            VehicleSpec {
                offset: 25.0,
                model: two,
            },
            VehicleSpec {
                offset: 40.0,
                model: VehicleModel::Force {
                    axles: vec![0.0, 3.0],
                    loads: vec![1.2e5, 0.8e5],
                },
            },
            VehicleSpec {
                offset: 50.0,
                model: bogie,
            },
        ],
    };
    let t_end = (p.beam.length + train.length()) / p.vehicle.speed + 0.5;
    let balance = |h: f64| {
        let mut p = p.clone();
        p.solver.step = h;
        let mut sim = TrainSimulation::new(p, train.clone()).unwrap();
        let e0 = sim.energy();
        let (mut work, mut last_power, mut last_t) = (0.0, sim.power_input(), 0.0);
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        // The power jumps where an axle enters or leaves (Q·∂w/∂x at a support): sample
        // exactly there and restart the trapezoid from the right limit (1 ns later).
        let boundaries: Vec<f64> = sim.boundaries()[1..]
            .iter()
            .copied()
            .filter(|&b| b < t_end)
            .collect();
        let samples = 20_000;
        let mut times: Vec<(f64, bool)> = (1..=samples)
            .map(|i| (t_end * i as f64 / samples as f64, false))
            .chain(boundaries.iter().map(|&b| (b, true)))
            .collect();
        times.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (t, jump) in times {
            sim.advance_to(t).unwrap();
            let power = sim.power_input();
            work += 0.5 * (power + last_power) * (t - last_t);
            (last_power, last_t) = (power, t);
            let de = sim.energy() - e0;
            err = err.max((de - work).abs());
            scale = scale.max(de.abs());
            if jump {
                sim.advance_to(t + 1e-9).unwrap();
                last_power = sim.power_input();
            }
        }
        err / scale
    };
    let (coarse, fine) = (balance(1e-4), balance(5e-5));
    eprintln!("mixed train energy balance: {coarse:.2e} (h = 1e-4 s), {fine:.2e} (5e-5 s)");
    assert!(coarse < 1e-6 && fine < 1e-6, "{coarse:e} {fine:e}");
}

/// Peaks of one run sampled every `interval` [s] to `t_end`: (max |w_mid|, max and min of every
/// contact force, max |a_mid|).
fn peaks(p: &Params, train: &Train, t_end: f64, interval: f64) -> (f64, Vec<(f64, f64)>, f64) {
    let (mut w, mut a) = (0.0f64, 0.0f64);
    let mut q = vec![(f64::NEG_INFINITY, f64::INFINITY); train.axle_count()];
    vbi::physics::train::simulate_train_each(p, train, t_end, interval, |out| {
        w = w.max(out.w_mid.abs());
        a = a.max(out.a_mid.abs());
        for (e, &f) in q.iter_mut().zip(&out.forces) {
            *e = (e.0.max(f), e.1.min(f));
        }
        Ok(())
    })
    .unwrap();
    (w, q, a)
}

/// Item 1's limits at the default (automatic) step, against a fixed step eight times smaller
/// (its own error is 1/64 of the default's, the scheme being second order), both sampled at
/// the automatic step over the default run: peak w_mid within 1e-5, the extremes of every
/// sprung contact force within 1e-3 of max |Q − static Q|, max |a_mid| within 1e-3. The three
/// presets' cars and HSLM-A1 at 80 m/s over a 15 m span (EI 2e10 N·m², A = 8 m², N = 5,
/// ζ = 1 %). With the modes untuned (plain generalized-α) thesis-appendix's a_mid misses by
/// 4.4e-3 and hyperloop-tube's w_mid and a_mid by 1.2e-5 and 1.6e-2.
#[test]
fn the_automatic_step_meets_the_accuracy_targets() {
    use vbi::physics::train::{automatic_step, default_end_time};
    use vbi::physics::train_file::hslm;
    let mut cases: Vec<(String, Params, Train)> =
        ["train-bridge", "thesis-appendix", "hyperloop-tube"]
            .iter()
            .map(|name| {
                let p = Params::preset(name).unwrap();
                let t = Train::two_dof(&p);
                (name.to_string(), p, t)
            })
            .collect();
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.length = 15.0;
    p.beam.ei = 2e10;
    p.beam.area = 8.0;
    p.beam.modes = 5;
    p.beam.damping_ratio = 0.01;
    p.vehicle.speed = 80.0;
    p.validate().unwrap();
    cases.push(("HSLM-A1, 15 m".into(), p, hslm(1).unwrap()));
    for (name, p, train) in cases {
        let h0 = automatic_step(&p, &train);
        let t_end = default_end_time(&p, &train);
        let (w, q, a) = peaks(&p, &train, t_end, h0);
        let mut fine = p.clone();
        fine.solver.step = h0 / 8.0;
        let (w_ref, q_ref, a_ref) = peaks(&fine, &train, t_end, h0);
        let static_loads = train.static_loads(p.gravity);
        let mut q_err = 0.0f64;
        for ((e, r), s) in q.iter().zip(&q_ref).zip(&static_loads) {
            let scale = (r.0 - s).abs().max((r.1 - s).abs());
            if scale > 1e-9 * s.abs() {
                q_err = q_err
                    .max((e.0 - r.0).abs() / scale)
                    .max((e.1 - r.1).abs() / scale);
            }
        }
        let (w_err, a_err) = (rel(w, w_ref), rel(a, a_ref));
        println!("{name}: h = {h0:.3e} s, w_mid {w_err:.1e}, Q {q_err:.1e}, a_mid {a_err:.1e}");
        assert!(w_err < 1e-5, "{name}: peak w_mid off by {w_err:e}");
        assert!(
            q_err < 1e-3,
            "{name}: contact-force extremes off by {q_err:e}"
        );
        assert!(a_err < 1e-3, "{name}: max |a_mid| off by {a_err:e}");
    }
}
