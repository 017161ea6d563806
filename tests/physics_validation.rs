//! The coupled solver against closed forms and limits.
//!
//! Closed form used throughout (Frýba, *Vibration of solids and structures under moving
//! loads*, ch. 1): a constant force P entering an undamped simply supported beam at t = 0 and
//! moving at speed v gives, while 0 ≤ t ≤ L/v,
//!
//!   qₙ(t) = 2P / (ρAL (ωₙ² − Ωₙ²)) · [sin Ωₙt − (Ωₙ/ωₙ) sin ωₙt],   Ωₙ = nπv/L,
//!
//! and free vibration afterwards. Several forces superpose with their entry delays.

#[path = "common/fryba.rs"]
mod fryba;

use fryba::fryba_mid;
use std::f64::consts::PI;
use vbi::physics::{Params, Simulation};

/// A vehicle that acts as two constant forces Mg/2: very soft springs on a very heavy body.
/// The force then deviates from Mg/2 by k·w ≈ 1e-3 N·m⁻¹ × 1e-3 m, about 1e-11 relative.
fn constant_force_vehicle(mut p: Params, force_per_axle: f64) -> Params {
    p.vehicle.stiffness = 1e-3;
    p.vehicle.damping = 0.0;
    p.vehicle.mass = 2.0 * force_per_axle / p.gravity;
    p.vehicle.inertia = 1e10;
    p.beam.damping_ratio = 0.0;
    p
}

/// Largest |w_mid − closed form| over the run, relative to the largest |closed form|.
fn fryba_error(p: &Params, forces: &[(f64, f64)], t_end: f64, samples: usize) -> f64 {
    let mut sim = Simulation::new(p.clone()).unwrap();
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for i in 1..=samples {
        let t = t_end * i as f64 / samples as f64;
        sim.advance_to(t).unwrap();
        let exact = fryba_mid(p, forces, t);
        err = err.max((sim.outputs().w_mid - exact).abs());
        scale = scale.max(exact.abs());
    }
    err / scale
}

fn train() -> Params {
    Params::preset("train-bridge").unwrap()
}

#[test]
fn one_moving_force_matches_fryba() {
    // The rear axle stays off the beam (W far larger than the run), so one force acts.
    let mut p = constant_force_vehicle(train(), 1.0e5);
    p.vehicle.wheelbase = 1e4;
    p.solver.step = 2e-5;
    let t_end = p.beam.length / p.vehicle.speed + 1.0;
    let err = fryba_error(&p, &[(1.0e5, 0.0)], t_end, 500);
    eprintln!("one force vs Frýba: {err:e}");
    // Second order: about 2e-5 at the automatic step (2.2e-4 s), so below 1e-6 at 2e-5 s.
    assert!(err < 1e-6, "relative error {err:e}");
}

#[test]
fn two_moving_forces_match_fryba() {
    let p0 = train();
    let mut p = constant_force_vehicle(p0.clone(), 1.4e5);
    p.solver.step = 2e-5;
    let delay = p.vehicle.wheelbase / p.vehicle.speed;
    let t_end = p.crossing_time() + 1.0;
    let err = fryba_error(&p, &[(1.4e5, 0.0), (1.4e5, delay)], t_end, 500);
    eprintln!("two forces vs Frýba: {err:e}");
    assert!(err < 1e-6, "relative error {err:e}");
}

#[test]
fn convergence_order_is_two() {
    let mut p = constant_force_vehicle(train(), 1.4e5);
    p.vehicle.speed = 80.0;
    let delay = p.vehicle.wheelbase / p.vehicle.speed;
    let t_end = p.crossing_time() + 0.5;
    let forces = [(1.4e5, 0.0), (1.4e5, delay)];
    // Asymptotic range: ω₅h ≤ 0.11 for the highest mode (at h = 1e-3 the order is 1.8,
    // still pre-asymptotic for mode 5).
    let errors: Vec<f64> = [5e-4, 2.5e-4, 1.25e-4, 6.25e-5]
        .iter()
        .map(|&h| {
            p.solver.step = h;
            fryba_error(&p, &forces, t_end, 400)
        })
        .collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        eprintln!("errors {errors:?}: order {order:.3}");
        assert!(
            order > 1.9,
            "observed order {order:.3} from errors {errors:?}"
        );
    }
}

#[test]
fn slow_vehicle_gives_static_deflection() {
    // One sprung mass (tiny wheelbase) creeping over the beam: max w_mid → P·L³/(48EI).
    // Large steps are fine here: modes with ωh ≫ 1 respond quasi-statically.
    let mut p = Params::preset("thesis-appendix").unwrap();
    p.vehicle.wheelbase = 1e-4;
    p.beam.modes = 99;
    p.solver.step = 1e-2;
    let weight = p.vehicle.mass * p.gravity;
    let w_static = weight * p.beam.length.powi(3) / (48.0 * p.beam.ei);
    let mut deviations = Vec::new();
    for v in [0.4, 0.2, 0.1] {
        p.vehicle.speed = v;
        let mut sim = Simulation::new(p.clone()).unwrap();
        let t_end = p.crossing_time();
        let mut w_max = 0.0f64;
        let samples = 4000;
        for i in 1..=samples {
            sim.advance_to(t_end * i as f64 / samples as f64).unwrap();
            w_max = w_max.max(sim.outputs().w_mid);
        }
        // Frýba's speed parameter α = Ω₁/ω₁ bounds the dynamic part of the response.
        let alpha = PI * v / p.beam.length / p.first_beam_frequency();
        let dev = (w_max / w_static - 1.0).abs();
        eprintln!("quasi-static v = {v}: |DAF - 1| = {dev:e}, alpha = {alpha:e}");
        assert!(
            dev < 2.0 * alpha + 1e-4,
            "v = {v}: deviation {dev:e}, α = {alpha:e}"
        );
        deviations.push(dev);
    }
    assert!(
        deviations[2] < deviations[0],
        "deviation must shrink with speed: {deviations:?}"
    );
}

/// Deviation of w_mid from two moving forces Mg/2 (relative to the peak) and of Q1, Q2 from
/// Mg/2 (relative to Mg/2), for the thesis-appendix beam with k = 1e12 and body mass `mass`.
fn stiff_spring_deviation(mass: f64) -> (f64, f64) {
    let mut p = Params::preset("thesis-appendix").unwrap();
    p.vehicle.stiffness = 1e12;
    p.vehicle.inertia *= mass / p.vehicle.mass;
    p.vehicle.mass = mass;
    p.beam.modes = 20;
    // k → ∞ is a constraint: a step far longer than the contact period (1.2e6 rad/s for
    // 1.4 kg) with ρ∞ = 0.5 integrates the contact as that constraint, which is the limit
    // checked here (the automatic step would resolve the ringing: 4e8 steps).
    p.solver.step = 5e-5;
    let half_weight = 0.5 * p.vehicle.mass * p.gravity;
    let delay = p.vehicle.wheelbase / p.vehicle.speed;
    let events = [delay, p.beam.length / p.vehicle.speed];
    let mut sim = Simulation::new(p.clone()).unwrap();
    let t_end = p.crossing_time();
    let (mut err, mut scale, mut force_dev) = (0.0f64, 0.0f64, 0.0f64);
    for i in 1..=2000 {
        let t = t_end * i as f64 / 2000.0;
        sim.advance_to(t).unwrap();
        let o = sim.outputs();
        let exact = fryba_mid(&p, &[(half_weight, 0.0), (half_weight, delay)], t);
        err = err.max((o.w_mid - exact).abs());
        scale = scale.max(exact.abs());
        // An axle entering or leaving meets a kink (the beam's slope at the support): with a
        // stiff spring that is a short impact, of order v·∂w/∂x·√(k·M/2); skip 20 ms of it.
        let near_event = events.iter().any(|&e| t >= e && t < e + 0.02);
        if !near_event {
            force_dev = force_dev
                .max((o.q1 - half_weight).abs())
                .max((o.q2 - half_weight).abs());
        }
    }
    (err / scale, force_dev / half_weight)
}

#[test]
fn very_stiff_springs_act_as_two_moving_forces() {
    // With k = 1e12 the body rides rigidly on the beam: what is left of the vehicle is its
    // inertia (a moving mass, not a moving force), whose effect is proportional to the mass
    // ratio M/(ρAL). The thesis' 140 kg body on a 19 200 kg beam deviates by about 1 %
    // (its Figure 3.4 shows the same gap); a 100 times lighter body by 100 times less.
    let heavy = stiff_spring_deviation(140.0);
    let light = stiff_spring_deviation(1.4);
    eprintln!("stiff springs: 140 kg {heavy:?}, 1.4 kg {light:?}");
    // The force still differs from Mg/2 by the body following the beam: Q − Mg/2 ≈ −M·ẅ/2,
    // ẅ/g ≈ 6e-4 here whatever the mass (free-vibration amplitude ~1e-4 m at ω₁ = 7.6 rad/s).
    assert!(
        light.0 < 2e-4 && light.1 < 1e-3,
        "light body deviates {light:?}"
    );
    assert!(
        heavy.0 / light.0 > 50.0,
        "deviation must scale with the mass: {heavy:?} {light:?}"
    );
}

/// Reference for the tiny-wheelbase limit: one sprung mass with 2k, 2c on the modal beam,
/// integrated independently by classical RK4 with a small step.
fn sdof_reference(p: &Params, t_end: f64, h: f64) -> Vec<(f64, f64, f64)> {
    let n = p.beam.modes as usize;
    let (l, v) = (p.beam.length, p.vehicle.speed);
    let rho_a = p.mass_per_length();
    let modal_mass = 0.5 * rho_a * l;
    let omega: Vec<f64> = (1..=n)
        .map(|i| (i as f64 * PI / l).powi(2) * (p.beam.ei / rho_a).sqrt())
        .collect();
    let (k2, c2, m, g) = (
        2.0 * p.vehicle.stiffness,
        2.0 * p.vehicle.damping,
        p.vehicle.mass,
        p.gravity,
    );
    // y = (q₁…q_N, q̇₁…q̇_N, u, u̇)
    // The single mass sits at the vehicle's centre, W/2 behind the front axle.
    let rhs = |t: f64, y: &[f64]| -> Vec<f64> {
        let x = v * t - 0.5 * p.vehicle.wheelbase;
        let on = x > 0.0 && x < l;
        let (mut w, mut wd) = (0.0, 0.0);
        if on {
            for i in 0..n {
                let kn = (i + 1) as f64 * PI / l;
                w += (kn * x).sin() * y[i];
                wd += (kn * x).sin() * y[n + i] + v * kn * (kn * x).cos() * y[i];
            }
        }
        let q = k2 * (y[2 * n] - w) + c2 * (y[2 * n + 1] - wd);
        let mut d = vec![0.0; 2 * n + 2];
        for i in 0..n {
            let kn = (i + 1) as f64 * PI / l;
            d[i] = y[n + i];
            let load = if on { q * (kn * x).sin() } else { 0.0 };
            d[n + i] = load / modal_mass - omega[i] * omega[i] * y[i];
        }
        d[2 * n] = y[2 * n + 1];
        d[2 * n + 1] = g - q / m;
        d
    };
    let mut y = vec![0.0; 2 * n + 2];
    y[2 * n] = m * g / k2;
    let steps = (t_end / h).round() as usize;
    let mut out = Vec::new();
    for s in 0..steps {
        let t = s as f64 * h;
        let k1 = rhs(t, &y);
        let y2: Vec<f64> = y.iter().zip(&k1).map(|(a, b)| a + 0.5 * h * b).collect();
        let k2v = rhs(t + 0.5 * h, &y2);
        let y3: Vec<f64> = y.iter().zip(&k2v).map(|(a, b)| a + 0.5 * h * b).collect();
        let k3 = rhs(t + 0.5 * h, &y3);
        let y4: Vec<f64> = y.iter().zip(&k3).map(|(a, b)| a + h * b).collect();
        let k4 = rhs(t + h, &y4);
        for i in 0..y.len() {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2v[i] + 2.0 * k3[i] + k4[i]);
        }
        let w_mid: f64 = (0..n)
            .map(|i| ((i + 1) as f64 * PI / 2.0).sin() * y[i])
            .sum();
        out.push(((s + 1) as f64 * h, w_mid, y[2 * n]));
    }
    out
}

#[test]
fn tiny_wheelbase_is_one_sprung_mass_with_double_spring() {
    let mut p = Params::preset("thesis-appendix").unwrap();
    p.vehicle.wheelbase = 0.01;
    p.vehicle.speed = 10.0;
    let t_end = p.crossing_time() + 0.5;
    let reference = sdof_reference(&p, t_end, 1e-4);
    p.solver.step = 1e-4;
    let mut sim = Simulation::new(p.clone()).unwrap();
    let (mut err_w, mut err_u, mut scale_w) = (0.0f64, 0.0f64, 0.0f64);
    let u_scale = p.vehicle.mass * p.gravity / (2.0 * p.vehicle.stiffness);
    for (t, w_ref, u_ref) in reference.iter().step_by(50) {
        sim.advance_to(*t).unwrap();
        let o = sim.outputs();
        err_w = err_w.max((o.w_mid - w_ref).abs());
        err_u = err_u.max((o.u - u_ref).abs());
        scale_w = scale_w.max(w_ref.abs());
    }
    // With the single mass at the vehicle's centre the two loads differ by O((W/L)²) = 2.5e-7;
    // the RK4 reference and the step (1e-4 s, second order) add about 4e-6.
    eprintln!(
        "tiny wheelbase: w {:e}, u {:e}",
        err_w / scale_w,
        err_u / u_scale
    );
    assert!(
        err_w / scale_w < 2e-5,
        "w_mid deviation {:e}",
        err_w / scale_w
    );
    assert!(err_u / u_scale < 2e-5, "u deviation {:e}", err_u / u_scale);
}

/// Largest |E(t) − E(0) − ∫power| over the run, relative to the largest |E(t) − E(0)|.
/// The power jumps when an axle enters or leaves, so both sides of those instants are sample
/// points and the trapezoidal rule stays second order.
fn energy_balance_error(p: &Params, t_end: f64, samples: usize) -> f64 {
    let mut times: Vec<f64> = (1..=samples)
        .map(|i| t_end * i as f64 / samples as f64)
        .collect();
    let (v, l, wb) = (p.vehicle.speed, p.beam.length, p.vehicle.wheelbase);
    // Both one-sided limits at each event: the instant itself (left) and just after it.
    for e in [wb / v, l / v, (l + wb) / v] {
        if e < t_end {
            times.extend([e, e + 1e-12 * e.max(1.0)]);
        }
    }
    times.sort_by(f64::total_cmp);
    let mut sim = Simulation::new(p.clone()).unwrap();
    let e0 = sim.energy();
    let (mut work, mut last_power, mut last_t) = (0.0, sim.power_input(), 0.0);
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for t in times {
        sim.advance_to(t).unwrap();
        let power = sim.power_input();
        work += 0.5 * (power + last_power) * (t - last_t);
        last_power = power;
        last_t = t;
        let change = sim.energy() - e0;
        err = err.max((change - work).abs());
        scale = scale.max(change.abs());
    }
    err / scale
}

#[test]
fn undamped_energy_balance() {
    // c = ζ = 0: dE/dt = −v·Σ Qₐ ∂w/∂x(xₐ), the work of the force that keeps v constant.
    let mut p = train();
    p.vehicle.damping = 0.0;
    p.vehicle.speed = 80.0;
    let t_end = p.default_end_time();
    let step = vbi::physics::simulation::automatic_step_for(&p);
    let mut errors = Vec::new();
    for h in [step, step / 2.0] {
        p.solver.step = h;
        errors.push(energy_balance_error(&p, t_end, 200_000));
    }
    eprintln!("energy balance errors {errors:?}");
    assert!(errors[0] < 1e-3, "energy balance error {:e}", errors[0]);
    assert!(errors[1] < errors[0] / 3.0, "must converge: {errors:?}");
}

#[test]
fn modal_damping_decays_at_zeta_omega() {
    let mut p = train();
    p.beam.modes = 1;
    p.beam.damping_ratio = 0.02;
    let omega = p.first_beam_frequency();
    let zeta = p.beam.damping_ratio;
    let period = 2.0 * PI / (omega * (1.0 - zeta * zeta).sqrt());
    let mut sim = Simulation::new(p.clone()).unwrap();
    // After the crossing the beam vibrates freely: w(t + T_d) = e^{−ζωT_d}·w(t).
    let start = p.crossing_time() + 0.1;
    let (mut t_peak, mut w_peak) = (start, 0.0f64);
    for i in 0..2000 {
        let t = start + period * i as f64 / 2000.0;
        sim.advance_to(t).unwrap();
        if sim.outputs().w_mid.abs() > w_peak.abs() {
            (t_peak, w_peak) = (t, sim.outputs().w_mid);
        }
    }
    let mut sim = Simulation::new(p.clone()).unwrap();
    sim.advance_to(t_peak).unwrap();
    let w0 = sim.outputs().w_mid;
    sim.advance_to(t_peak + 3.0 * period).unwrap();
    let ratio = sim.outputs().w_mid / w0;
    let expected = (-zeta * omega * 3.0 * period).exp();
    eprintln!("decay over 3 periods: {ratio} vs {expected}");
    assert!(
        (ratio / expected - 1.0).abs() < 1e-4,
        "ratio {ratio} vs {expected}"
    );
    assert!(
        (w0 - w_peak).abs() <= 1e-15 * w0.abs(),
        "restart must reproduce the run"
    );
}

/// Largest mechanical energy over the time window [from, to] (200 samples).
fn max_energy(sim: &mut Simulation, from: f64, to: f64) -> f64 {
    let mut e = f64::MIN;
    for i in 0..=200 {
        sim.advance_to(from + (to - from) * i as f64 / 200.0)
            .unwrap();
        let o = sim.outputs();
        assert!(o.q1.is_finite() && o.q2.is_finite() && o.w_mid.is_finite() && o.a_mid.is_finite());
        e = e.max(sim.energy());
    }
    e
}

#[test]
fn stiff_fast_heavily_damped_vehicle_is_stable_at_any_step() {
    // k = 1e13, c = 1e9 at 1000 m/s: an explicit or lagged scheme explodes here. Stability:
    // every output finite and, once the vehicle has left, the energy does not grow.
    let mut p = train();
    p.vehicle.stiffness = 1e13;
    p.vehicle.damping = 1e9;
    p.vehicle.speed = 1000.0;
    let crossing = p.crossing_time();
    for step in [1.0, 5e-3, 0.0] {
        p.solver.step = step;
        let mut sim = Simulation::new(p.clone()).unwrap();
        max_energy(&mut sim, 0.0, crossing);
        // The automatic step resolves the contact (h = 2.7e-7 s): watch 0.2 s instead of 20 s.
        let span = if step == 0.0 { 0.01 } else { 1.0 };
        let early = max_energy(&mut sim, crossing, crossing + 5.0 * span);
        let late = max_energy(&mut sim, crossing + 15.0 * span, crossing + 20.0 * span);
        let scale = early.abs().max(1.0);
        assert!(
            late <= early + 1e-9 * scale,
            "step {step}: energy grew {early} -> {late}"
        );
    }
}

/// Peak w_mid and peak contact force over the crossing, sampled 1000 times.
fn crossing_peaks(p: &Params) -> (f64, f64) {
    let mut sim = Simulation::new(p.clone()).unwrap();
    let t_end = p.crossing_time();
    let (mut w, mut q) = (0.0f64, 0.0f64);
    for i in 1..=1000 {
        sim.advance_to(t_end * i as f64 / 1000.0).unwrap();
        let o = sim.outputs();
        w = w.max(o.w_mid);
        q = q.max(o.q1).max(o.q2);
    }
    (w, q)
}

#[test]
fn stiff_vehicle_is_accurate_at_five_milliseconds() {
    // The case where an exact modal propagator with an implicit contact solve went
    // unstable: train-bridge with k × 1e4 at h = 5 ms. Reference: h = 1e-6 s.
    let mut p = train();
    p.vehicle.stiffness *= 1e4;
    p.solver.step = 1e-6;
    let (w_ref, q_ref) = crossing_peaks(&p);
    p.solver.step = 5e-3;
    let mut errors = vec![];
    for rho in [0.5, p.solver.rho_infinity] {
        p.solver.rho_infinity = rho;
        let (w, q) = crossing_peaks(&p);
        eprintln!(
            "k x 1e4 at 5 ms, rho_inf = {rho}: w_mid peak {:.2e}, Q peak {:.2e} relative error",
            w / w_ref - 1.0,
            q / q_ref - 1.0
        );
        errors.push(((w / w_ref - 1.0).abs(), (q / q_ref - 1.0).abs()));
    }
    // Measured (2026-12-22) at ρ∞ = 0.5 w_mid −1.6e-4 and Q −2.7e-4: a 5 ms step is ten steps
    // per period of mode 4 and two of the stiff suspension (88 Hz). The peak Q of that
    // unresolved, ringing contact is not monotone in h: at 2.5, 1.25 and 0.625 ms it is off by
    // −4.6e-3, −2.4e-4 and −1.2e-3 (with the modes untuned +7.8e-5, −4.7e-3, −2.0e-4, −1.3e-3),
    // so the bound on Q is the 5 ms figure with room, not a convergence claim. The ringing is
    // filtered by ρ∞: at the default 0.8 Q is off by 7.9e-3 (w −4.4e-5), which docs/integrator.md
    // reports; the bound there is that figure with room.
    let ((w_half, q_half), (w_default, q_default)) = (errors[0], errors[1]);
    assert!(w_half < 1e-3 && q_half < 5e-4, "{errors:?}");
    assert!(w_default < 1e-3 && q_default < 1.5e-2, "{errors:?}");
}

#[test]
fn the_automatic_step_resolves_a_stiff_suspension_but_not_high_modes() {
    use vbi::physics::simulation::automatic_step_for;
    let mut p = train();
    let soft = automatic_step_for(&p);
    p.vehicle.stiffness = 1e13;
    let stiff = automatic_step_for(&p);
    // 100 steps per period (the default ρ∞ = 0.8) of the pitch over rigid rails, √(2k(W/2)²/J).
    let half = 0.5 * p.vehicle.wheelbase;
    let pitch = (2.0 * p.vehicle.stiffness * half * half / p.vehicle.inertia).sqrt();
    assert_eq!(p.solver.rho_infinity, 0.8);
    let expected = 2.0 * std::f64::consts::PI / (100.0 * pitch);
    assert!(
        (stiff / expected - 1.0).abs() < 1e-12,
        "stiff {stiff} vs {expected} (soft {soft})"
    );
    p.beam.modes = 1000;
    assert_eq!(
        automatic_step_for(&p),
        stiff,
        "N beyond the resolved band must not change the step"
    );
    // Below ρ∞ = 0.8 the rule takes 200 steps per period (docs/integrator.md).
    p.solver.rho_infinity = 0.5;
    let at_half = automatic_step_for(&p);
    assert!(
        (at_half / (0.5 * stiff) - 1.0).abs() < 1e-12,
        "{at_half} vs {stiff}"
    );
}

/// Undamped energy balance max |E(t) − E(0) − ∫P dt| / E* over 1.2 crossings, sampled 16 times
/// per internal step (E* = the spring's and the beam's static energies under Mg).
fn energy_balance(p: &Params) -> f64 {
    let mut sim = Simulation::new(p.clone()).unwrap();
    let dt = sim.step_size() / 16.0;
    let t_end = 1.2 * p.crossing_time();
    let mg = p.vehicle.mass * p.gravity;
    let scale = mg * mg / (4.0 * p.vehicle.stiffness)
        + mg * mg * p.beam.length.powi(3) / (48.0 * p.beam.ei);
    let e0 = sim.energy();
    let (mut work, mut p_prev, mut worst) = (0.0, sim.power_input(), 0.0f64);
    let n = (t_end / dt).ceil() as usize;
    for i in 1..=n {
        sim.advance_to(i as f64 * dt).unwrap();
        let pw = sim.power_input();
        work += 0.5 * (pw + p_prev) * dt;
        p_prev = pw;
        worst = worst.max(((sim.energy() - e0 - work) / scale).abs());
    }
    worst
}

#[test]
fn the_moving_load_does_not_drive_an_unresolved_mode_at_resonance() {
    // Found by the property test: N = 645, v = 799 m/s, ρ∞ = 1. At h = 2.19e-4 s the load's
    // passage over mode n ≈ L/(v·h) ≈ 600, nπv/L, met that mode's discrete frequency, which
    // tends to π/h: the energy error grew as t² to 1.5e-2 of E* within 0.1 s (at h/2: 8.7e-7).
    // The automatic step now lets the load pass at most a quarter wave of mode N per step.
    let mut p = train();
    p.vehicle.stiffness = 3.58e7;
    p.vehicle.damping = 0.0;
    p.vehicle.speed = 799.0;
    p.vehicle.wheelbase = 2.02;
    p.beam.modes = 645;
    p.solver.rho_infinity = 1.0;
    let h = vbi::physics::simulation::automatic_step_for(&p);
    assert!(h * p.vehicle.speed <= p.beam.length / (2.0 * 645.0) * (1.0 + 1e-12));
    let dev = energy_balance(&p);
    eprintln!("energy balance: {dev:.2e} of E*");
    assert!(dev < 1e-4, "energy balance off by {dev:e} of E*");
}

#[test]
fn a_stiff_suspension_keeps_the_energy_balance_at_the_automatic_step() {
    // Found by the property test: k = 4.8e12, v = 411 m/s, N = 1, W = 1 mm, ρ∞ = 1. With the
    // suspension taken in series with 48EI/L³ the step was 2.3e-4 s and the balance was off by
    // 4.9e-2 of E* (converging at order 1.8 with h): the body rings on the stiff contact at
    // √(2k/M) = 1.8e4 rad/s near the supports and after the exit. Resolved: measured 5.0e-6.
    let mut p = train();
    p.vehicle.stiffness = 4.8e12;
    p.vehicle.damping = 0.0;
    p.vehicle.speed = 411.0;
    p.vehicle.wheelbase = 1e-3;
    p.beam.modes = 1;
    p.beam.damping_ratio = 0.0;
    p.solver.rho_infinity = 1.0;
    let dev = energy_balance(&p);
    eprintln!("energy balance: {dev:.2e} of E*");
    assert!(dev < 1e-4, "energy balance off by {dev:e} of E*");
}

#[test]
fn outputs_do_not_depend_on_where_they_are_asked() {
    let p = Params::preset("hyperloop-tube").unwrap();
    let t_end = p.default_end_time();
    let mut coarse = Simulation::new(p.clone()).unwrap();
    coarse.advance_to(t_end).unwrap();
    let mut fine = Simulation::new(p).unwrap();
    for i in 1..=997 {
        fine.advance_to(t_end * i as f64 / 997.0).unwrap();
    }
    fine.advance_to(t_end).unwrap();
    assert_eq!(coarse.outputs(), fine.outputs());
}
