//! Frýba's closed form for constant forces crossing a simply supported beam (undamped, modal
//! sum), shared by the physics and train validation tests.

use std::f64::consts::PI;
use vbi::physics::Params;

/// Modal amplitude qₙ(t) of one force P entering at t = 0 (undamped, Frýba).
pub fn fryba_mode(p: &Params, force: f64, n: usize, t: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    let (l, v) = (p.beam.length, p.vehicle.speed);
    let rho_a = p.mass_per_length();
    let omega = (n as f64 * PI / l).powi(2) * (p.beam.ei / rho_a).sqrt();
    let big_omega = n as f64 * PI * v / l;
    let amp = 2.0 * force / (rho_a * l * (omega * omega - big_omega * big_omega));
    let forced = |t: f64| amp * ((big_omega * t).sin() - big_omega / omega * (omega * t).sin());
    let forced_rate = |t: f64| amp * big_omega * ((big_omega * t).cos() - (omega * t).cos());
    let t_exit = l / v;
    if t <= t_exit {
        forced(t)
    } else {
        let (q, qd) = (forced(t_exit), forced_rate(t_exit));
        let dt = t - t_exit;
        q * (omega * dt).cos() + qd / omega * (omega * dt).sin()
    }
}

/// Mid-span deflection of forces `force` entering at the given delays (Frýba, N modes).
pub fn fryba_mid(p: &Params, forces: &[(f64, f64)], t: f64) -> f64 {
    let mut w = 0.0;
    for n in 1..=p.beam.modes as usize {
        let shape = (n as f64 * PI / 2.0).sin();
        for &(force, delay) in forces {
            w += shape * fryba_mode(p, force, n, t - delay);
        }
    }
    w
}
