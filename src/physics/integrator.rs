//! Generalized-α coefficients (Chung & Hulbert 1993), shared by every stepper.
//!
//! For M ÿ + C ẏ + K y = F(t), one step of size h enforces equilibrium at the weighted point
//!
//!   M a_{n+1−αm} + C v_{n+1−αf} + K y_{n+1−αf} = F(t_{n+1−αf}),   x_{n+1−α} = (1−α)x_{n+1} + α xₙ
//!
//! with Newmark's updates y_{n+1} = yₙ + h vₙ + h²[(½−β) aₙ + β a_{n+1}],
//! v_{n+1} = vₙ + h[(1−γ) aₙ + γ a_{n+1}], and
//! αm = (2ρ∞−1)/(ρ∞+1), αf = ρ∞/(ρ∞+1), γ = ½ − αm + αf, β = ¼(1 − αm + αf)².
//! Second order and unconditionally stable for linear systems for every ρ∞ ∈ [0, 1].
//!
//! A diagonal degree of freedom m q̈ + c q̇ + k q = 0 advances by the amplification matrix of
//! (q, h·q̇, h²·q̈), whose principal roots λ, λ̄ approximate e^{sh}, s = −ζω ± iω√(1−ζ²), with a
//! phase error of O((ωh)²). [`GenAlpha::tuned_mass_damping`] gives the m̃, c̃ (same k) for which
//! they are exact.

/// Largest ω_d·h for which [`GenAlpha::tuned_mass_damping`] tunes a degree of freedom (about
/// four steps per period); faster ones keep their mass and damping.
pub const TUNED_PHASE_LIMIT: f64 = 1.5;

/// The four generalized-α parameters for a chosen spectral radius ρ∞.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenAlpha {
    pub alpha_m: f64,
    pub alpha_f: f64,
    pub gamma: f64,
    pub beta: f64,
}

impl GenAlpha {
    /// Coefficients for spectral radius at infinite frequency `rho_infinity` ∈ [0, 1].
    pub fn new(rho_infinity: f64) -> GenAlpha {
        let rho = rho_infinity;
        let alpha_m = (2.0 * rho - 1.0) / (rho + 1.0);
        let alpha_f = rho / (rho + 1.0);
        GenAlpha {
            alpha_m,
            alpha_f,
            gamma: 0.5 - alpha_m + alpha_f,
            beta: 0.25 * (1.0 - alpha_m + alpha_f).powi(2),
        }
    }

    /// One step of an uncoupled (diagonal) degree of freedom with mass m, damping c,
    /// stiffness k under force `force` evaluated at t_{n+1−αf}: returns (y, v, a) at t_{n+1}.
    pub fn step_diagonal(
        &self,
        h: f64,
        (m, c, k): (f64, f64, f64),
        (y, v, a): (f64, f64, f64),
        force: f64,
    ) -> (f64, f64, f64) {
        let (am, af, gamma, beta) = (self.alpha_m, self.alpha_f, self.gamma, self.beta);
        let y_pred = y + h * v + h * h * (0.5 - beta) * a;
        let v_pred = v + h * (1.0 - gamma) * a;
        let y_known = (1.0 - af) * y_pred + af * y;
        let v_known = (1.0 - af) * v_pred + af * v;
        let d = (1.0 - am) * m + (1.0 - af) * (h * gamma * c + h * h * beta * k);
        let a_new = (force - am * m * a - c * v_known - k * y_known) / d;
        (
            y_pred + h * h * beta * a_new,
            v_pred + h * gamma * a_new,
            a_new,
        )
    }

    /// The mass and damping that make one step of size h advance the free motion of
    /// m q̈ + c q̇ + k q = 0 (underdamped, ζ < 1) exactly: the scheme's principal roots become
    /// e^{sh}, s = −ζω ± iω√(1−ζ²), so a resolved mode keeps its phase and amplitude over any
    /// number of steps instead of drifting by O((ωh)²) per period. The stiffness stays, so the
    /// static response is unchanged, and the damping never becomes negative (for ρ∞ < 1 the
    /// scheme's own dissipation is compensated only as far as c ≥ 0 allows), so the step stays
    /// unconditionally stable. For ρ∞ = 1 (the trapezoidal rule) in closed form: with
    /// s̃ = (2/h)·tanh(sh/2), m̃ = k/|s̃|², c̃ = −2m̃·Re s̃. Returns (m, c) unchanged for
    /// ζ ≥ 1, k ≤ 0, h ≤ 0 or ω_d·h > [`TUNED_PHASE_LIMIT`].
    pub fn tuned_mass_damping(&self, h: f64, (m, c, k): (f64, f64, f64)) -> (f64, f64) {
        if !(h > 0.0 && m > 0.0 && k > 0.0 && c >= 0.0) {
            return (m, c);
        }
        let omega = (k / m).sqrt();
        let zeta = c / (2.0 * omega * m);
        if zeta >= 1.0 {
            return (m, c);
        }
        let angle = omega * (1.0 - zeta * zeta).sqrt() * h;
        if angle > TUNED_PHASE_LIMIT {
            return (m, c);
        }
        let decay = -zeta * omega * h;
        // The trapezoidal rule's tuned values: s̃h/2 = tanh(sh/2) = (sinh 2x + i sin 2y)/(cosh 2x + cos 2y).
        let den = decay.cosh() + angle.cos();
        let (re, im) = (decay.sinh() / den * 2.0 / h, angle.sin() / den * 2.0 / h);
        let m_trap = k / (re * re + im * im);
        let c_trap = -2.0 * m_trap * re;
        if self.alpha_m == 0.5 && self.alpha_f == 0.5 {
            return (m_trap, c_trap);
        }
        // The roots' angle is known to about 1e-16/angle² relative (a nearly double root at 1),
        // too coarse for small steps: there the mass correction (m̃/m − 1)/θ² (for the damping
        // c, which is left, its correction being of higher order), a smooth function of θ with
        // odd terms from the decay, is extrapolated by the parabola through its values at θ =
        // 1, 2 and 3 × SERIES_ANGLE.
        const SERIES_ANGLE: f64 = 1e-2;
        if angle < SERIES_ANGLE {
            let mut d = [0.0; 3];
            for (j, dj) in d.iter_mut().enumerate() {
                let theta = (j + 1) as f64 * SERIES_ANGLE;
                let Some(m_ref) = self.mass_for_phase(h * theta / angle, (m, c, k), theta) else {
                    return (m, c);
                };
                *dj = (m_ref / m - 1.0) / (theta * theta);
            }
            // Newton's form on the nodes u = 1, 2, 3 at u = angle/SERIES_ANGLE.
            let u = angle / SERIES_ANGLE;
            let (d1, d2) = (d[1] - d[0], 0.5 * (d[2] - 2.0 * d[1] + d[0]));
            let per_square = d[0] + (u - 1.0) * (d1 + (u - 2.0) * d2);
            return (m * (1.0 + per_square * angle * angle), c);
        }
        // Newton on the characteristic cubic P(λ) of one step's amplification matrix: the
        // target root λ* = e^{sh} must satisfy P(λ*) = 0 (two real equations).
        let root = (decay.exp() * angle.cos(), decay.exp() * angle.sin());
        if c > 0.0 {
            // Mass and damping, x = (ln m̃, c̃/(m̃ω)).
            let unpack = |x: [f64; 2]| (x[0].exp(), x[1] * x[0].exp() * omega);
            let residual = |x: [f64; 2]| {
                let (mt, ct) = unpack(x);
                poly_at(self.characteristic(h, (mt, ct, k)), root)
            };
            // Not converged: leave the mode as it is rather than drop its damping below.
            let Some(x) = newton2(residual, [m_trap.ln(), c_trap / (m_trap * omega)]) else {
                return (m, c);
            };
            let (mt, ct) = unpack(x);
            if ct >= 0.0 {
                return (mt, ct);
            }
        }
        // The decay cannot be matched with c ≥ 0 (the scheme dissipates more than the mode):
        // c̃ = 0 and the phase alone.
        match self.mass_for_phase(h, (m_trap, 0.0, k), angle) {
            Some(mt) => (mt, 0.0),
            None => (m, c),
        }
    }

    /// The mass for which one step with damping c and stiffness k has principal roots of
    /// angle `angle`, by Newton on P(r·e^{i·angle}) = 0 in x = (ln m̃, ln r), from mass m.
    fn mass_for_phase(&self, h: f64, (m, c, k): (f64, f64, f64), angle: f64) -> Option<f64> {
        let residual = |x: [f64; 2]| {
            let r = x[1].exp();
            let at = (r * angle.cos(), r * angle.sin());
            poly_at(self.characteristic(h, (x[0].exp(), c, k)), at)
        };
        newton2(residual, [m.ln(), 0.0]).map(|x| x[0].exp())
    }

    /// The characteristic cubic λ³ + c₂λ² + c₁λ + c₀ of one step's amplification matrix for
    /// mass, damping and stiffness (m, c, k), in the scaled state (y, h·v, h²·a): [c₂, c₁, c₀].
    fn characteristic(&self, h: f64, mck: (f64, f64, f64)) -> [f64; 3] {
        let mut a = [[0.0; 3]; 3];
        for col in 0..3 {
            let mut e = [0.0; 3];
            e[col] = 1.0;
            let (y, v, acc) = self.step_diagonal(h, mck, (e[0], e[1] / h, e[2] / (h * h)), 0.0);
            a[0][col] = y;
            a[1][col] = h * v;
            a[2][col] = h * h * acc;
        }
        let minor = |i: usize, j: usize| a[i][i] * a[j][j] - a[i][j] * a[j][i];
        let det = a[0][0] * minor(1, 2) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
        [
            -(a[0][0] + a[1][1] + a[2][2]),
            minor(0, 1) + minor(0, 2) + minor(1, 2),
            -det,
        ]
    }

    /// The angle and ln|λ| of the principal root λ (Im λ > 0) of one step's amplification
    /// matrix for (m, c, k), or `None` if its roots are real: the cubic's one real root (the
    /// spurious one) by bisection, the quadratic left over for the pair.
    #[cfg(test)]
    fn principal_root(&self, h: f64, mck: (f64, f64, f64)) -> Option<(f64, f64)> {
        let [c2, c1, c0] = self.characteristic(h, mck);
        let f = |x: f64| ((x + c2) * x + c1) * x + c0;
        let bound = 1.0 + c2.abs().max(c1.abs()).max(c0.abs());
        let (mut lo, mut hi) = (-bound, bound);
        loop {
            let mid = 0.5 * (lo + hi);
            if mid == lo || mid == hi {
                break;
            }
            if f(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let r = 0.5 * (lo + hi);
        // (λ − r)(λ² + pλ + q).
        let p = c2 + r;
        let q = c1 + r * p;
        let disc = 4.0 * q - p * p;
        (disc > 0.0 && q > 0.0).then(|| (disc.sqrt().atan2(-p), 0.5 * q.ln()))
    }
}

/// The cubic λ³ + c₂λ² + c₁λ + c₀, `c` = [c₂, c₁, c₀], at the complex λ = (re, im), as
/// [re, im].
fn poly_at(c: [f64; 3], (x, y): (f64, f64)) -> [f64; 2] {
    let (mut re, mut im) = (x + c[0], y);
    (re, im) = (re * x - im * y + c[1], re * y + im * x);
    [re * x - im * y + c[2], re * y + im * x]
}

/// Newton's method with a difference Jacobian for two equations in two unknowns, from `x`;
/// `None` unless the step falls below 1e-9 of max(|x|, 1) within 40 iterations (the residual
/// itself is only known to rounding, about 1e-16/angle² of the root, so the last steps jitter).
fn newton2(f: impl Fn([f64; 2]) -> [f64; 2], mut x: [f64; 2]) -> Option<[f64; 2]> {
    for _ in 0..40 {
        let r = f(x);
        let d = [1e-7 * x[0].abs().max(1.0), 1e-7 * x[1].abs().max(1.0)];
        let r0 = f([x[0] + d[0], x[1]]);
        let r1 = f([x[0], x[1] + d[1]]);
        let j = [
            [(r0[0] - r[0]) / d[0], (r1[0] - r[0]) / d[1]],
            [(r0[1] - r[1]) / d[0], (r1[1] - r[1]) / d[1]],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let dx = [
            (r[0] * j[1][1] - r[1] * j[0][1]) / det,
            (j[0][0] * r[1] - j[1][0] * r[0]) / det,
        ];
        x = [x[0] - dx[0], x[1] - dx[1]];
        if !(x[0].is_finite() && x[1].is_finite()) {
            return None;
        }
        // Quadratic convergence: after a step of 1e-9 the error is at the rounding noise.
        if dx[0].abs() <= 1e-9 * x[0].abs().max(1.0) && dx[1].abs() <= 1e-9 * x[1].abs().max(1.0) {
            return Some(x);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_oscillator_is_second_order_and_stable() {
        // ÿ + y = 0, y(0) = 1: exact y = cos t.
        let error = |h: f64, rho: f64| {
            let ga = GenAlpha::new(rho);
            let (mut y, mut v, mut a) = (1.0, 0.0, -1.0);
            let steps = (10.0 / h).round() as usize;
            for _ in 0..steps {
                (y, v, a) = ga.step_diagonal(h, (1.0, 0.0, 1.0), (y, v, a), 0.0);
            }
            (y - (steps as f64 * h).cos()).abs()
        };
        for rho in [0.0, 0.5, 1.0] {
            let order = (error(0.02, rho) / error(0.01, rho)).log2();
            assert!(order > 1.9, "rho {rho}: order {order}");
        }
        // ωh = 1000: bounded, and damped for ρ∞ < 1.
        let ga = GenAlpha::new(0.5);
        let (mut y, mut v, mut a) = (1.0, 0.0, -1e6);
        for _ in 0..100 {
            (y, v, a) = ga.step_diagonal(1.0, (1.0, 0.0, 1e6), (y, v, a), 0.0);
        }
        assert!(y.abs() < 1e-20 && v.is_finite() && a.is_finite(), "y = {y}");
    }

    #[test]
    fn tuned_steps_have_the_exact_principal_roots() {
        let h = 1e-3;
        let m: f64 = 2.0;
        for rho in [0.0, 0.5, 1.0] {
            let ga = GenAlpha::new(rho);
            for zeta in [0.0, 0.02, 0.3] {
                for wh in [1e-3, 5e-3, 0.02, 0.1, 0.5, 1.0, 1.45] {
                    let k = m * (wh / h) * (wh / h);
                    let c = 2.0 * zeta * (k * m).sqrt();
                    let (mt, ct) = ga.tuned_mass_damping(h, (m, c, k));
                    let (angle, ln_modulus) = ga.principal_root(h, (mt, ct, k)).unwrap();
                    let (plain_angle, plain_ln) = ga.principal_root(h, (m, c, k)).unwrap();
                    let exact = wh * (1.0 - zeta * zeta).sqrt();
                    let (error, plain_error) = (
                        (angle / exact - 1.0).abs(),
                        (plain_angle / exact - 1.0).abs(),
                    );
                    let case = format!("ρ∞ {rho}, ζ {zeta}, ωh {wh}");
                    println!("{case}: m̃/m {:.9}, c̃/c {:.6}, angle error {error:.1e} (plain {plain_error:.1e}), ln|λ| {ln_modulus:.3e} (exact {:.3e})", mt / m, ct / c, -zeta * wh);
                    assert!(ct >= 0.0, "{case}: c̃ = {ct}");
                    // The measured angle itself is only known to about 1e-16/(ωh)².
                    let noise = 4e-16 / (wh * wh);
                    assert!(
                        error < 1e-9 && error < 1e-3 * plain_error + noise,
                        "{case}: {error:e} against {plain_error:e}"
                    );
                    let decay_error = (ln_modulus + zeta * wh).abs();
                    if wh < 1e-2 {
                        // Below the series angle the damping is left: the plain step's decay.
                        let plain_decay_error = (plain_ln + zeta * wh).abs();
                        assert!(
                            decay_error <= 1.001 * plain_decay_error + 1e-15,
                            "{case}: ln|λ| {ln_modulus:e}, plain {plain_ln:e}"
                        );
                    } else if ct > 0.0 {
                        // The decay is matched too.
                        assert!(decay_error < 1e-9 * wh, "{case}: ln|λ| {ln_modulus:e}");
                    } else {
                        // c̃ = 0: never less dissipative than the mode itself.
                        assert!(
                            ln_modulus <= -zeta * wh + 1e-12 * wh,
                            "{case}: ln|λ| {ln_modulus:e}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn tuning_leaves_what_it_cannot_tune() {
        let ga = GenAlpha::new(0.5);
        let h = 1e-3;
        for (mck, why) in [
            ((1.0, 2e3 * 1.0, 1e6), "critically damped"),
            ((1.0, 0.0, (2.0f64 / h).powi(2)), "ωh = 2 beyond the limit"),
            ((1.0, 0.0, 0.0), "no stiffness"),
        ] {
            assert_eq!(ga.tuned_mass_damping(h, mck), (mck.0, mck.1), "{why}");
        }
        assert_eq!(
            ga.tuned_mass_damping(0.0, (1.0, 0.1, 1.0)),
            (1.0, 0.1),
            "h = 0"
        );
    }

    #[test]
    fn a_tuned_oscillator_does_not_drift() {
        // ÿ + y = 0 (ρ∞ = 1, ωh = 0.5, 10⁴ steps ≈ 800 periods): the tuned step's error stays
        // what it is after one period; the plain step's phase error grows to O(1).
        let ga = GenAlpha::new(1.0);
        let h = 0.5;
        let run = |m: f64| {
            let (mut y, mut v, mut a) = (1.0, 0.0, -1.0 / m);
            let mut errors = Vec::new();
            for n in 1..=10_000 {
                (y, v, a) = ga.step_diagonal(h, (m, 0.0, 1.0), (y, v, a), 0.0);
                errors.push((y - (n as f64 * h).cos()).abs());
            }
            let period = (2.0 * std::f64::consts::PI / h).ceil() as usize;
            let first = errors[..period].iter().fold(0.0f64, |x, &e| x.max(e));
            let last = errors[errors.len() - period..]
                .iter()
                .fold(0.0f64, |x, &e| x.max(e));
            (first, last)
        };
        let (mt, _) = ga.tuned_mass_damping(h, (1.0, 0.0, 1.0));
        let (first, last) = run(mt);
        let (_, plain_last) = run(1.0);
        println!("tuned: {first:.2e} in the first period, {last:.2e} in the last; plain: {plain_last:.2e}");
        assert!(
            last < 1.01 * first + 1e-12 && last < 0.05,
            "{first:e} → {last:e}"
        );
        assert!(plain_last > 0.1, "{plain_last:e}");
    }
}
