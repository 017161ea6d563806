//! Free vibration in closed form: what the beam and the vehicles do once the last axle has
//! left the beam.
//!
//! # One degree of freedom
//!
//! m ẍ + c ẋ + k x = 0 (m > 0, c ≥ 0, k ≥ 0) with x(0) = x₀, ẋ(0) = v₀. With β = c/(2m),
//! ω₀² = k/m and D = β² − ω₀²:
//!
//!   x(τ) = E_c(τ) x₀ + E_s(τ) (v₀ + β x₀),   ẋ(τ) = E_c(τ) v₀ − E_s(τ) (β v₀ + ω₀² x₀),
//!
//! - underdamped (D < 0, s = √−D): E_c = e^{−βτ} cos sτ, E_s = e^{−βτ} sin(sτ)/s;
//! - critical (D = 0): E_c = e^{−βτ}, E_s = τ e^{−βτ};
//! - overdamped (D > 0, s = √D, roots r₁ = −ω₀²/(β + s), r₂ = −β − s):
//!   E_c = (e^{r₁τ} + e^{r₂τ})/2, E_s = (e^{r₁τ} − e^{r₂τ})/(2s) (with `expm1` where 2sτ ≤ 1,
//!   so that s → 0 loses nothing).
//!
//! Each form is the exact solution (both satisfy the equation, x(0) = x₀ and ẋ(0) = v₀), and
//! ẍ = −2β ẋ − ω₀² x.
//!
//! # A coupled vehicle on rigid rails
//!
//! M ÿ + C ẏ + K y = f (M diagonal, K and C symmetric, the contact springs and dashpots
//! included) with the static solution y_s (K y_s = f): z = (y − y_s, ẏ) obeys ż = A z,
//! A = [[0, I], [−M⁻¹K, −M⁻¹C]], so z(τ) = exp(Aτ) z(0) (nalgebra's Padé matrix exponential).
//! A vehicle whose K and C are diagonal (the two-dof car: bounce and pitch decouple over rigid
//! rails) is instead a set of one-DOF oscillators above.

use nalgebra::SMatrix;

/// Largest state of one coupled vehicle: 6 DOFs and their rates.
const MAX_STATE: usize = 12;

/// m ẍ + c ẋ + k x = 0 (m > 0, c ≥ 0, k ≥ 0) with its constants computed once, for many
/// evaluations of the same oscillator ([`oscillator`] gives the same bits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillator {
    /// β = c/(2m), ω₀² = k/m.
    beta: f64,
    w2: f64,
    form: Form,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Form {
    Under { s: f64 },
    Critical,
    Over { s: f64, r1: f64, r2: f64 },
}

impl Oscillator {
    pub fn new(m: f64, c: f64, k: f64) -> Oscillator {
        let beta = 0.5 * c / m;
        let w2 = k / m;
        let d = beta * beta - w2;
        let form = if d < 0.0 {
            Form::Under { s: (-d).sqrt() }
        } else if d == 0.0 {
            Form::Critical
        } else {
            let s = d.sqrt();
            Form::Over {
                s,
                r1: -w2 / (beta + s),
                r2: -beta - s,
            }
        };
        Oscillator { beta, w2, form }
    }

    /// (E_c, E_s) of the module documentation at time τ ≥ 0 [s].
    fn propagator(&self, tau: f64) -> (f64, f64) {
        match self.form {
            Form::Under { s } => {
                let decay = (-self.beta * tau).exp();
                let (sn, cs) = (s * tau).sin_cos();
                (decay * cs, decay * sn / s)
            }
            Form::Critical => {
                let decay = (-self.beta * tau).exp();
                (decay, tau * decay)
            }
            Form::Over { s, r1, r2 } => {
                let (e1, e2) = ((r1 * tau).exp(), (r2 * tau).exp());
                let es = if 2.0 * s * tau <= 1.0 {
                    e2 * (2.0 * s * tau).exp_m1() / (2.0 * s)
                } else {
                    (e1 - e2) / (2.0 * s)
                };
                (0.5 * (e1 + e2), es)
            }
        }
    }

    /// The free motion from (x₀, v₀) after τ ≥ 0 [s]: (x, ẋ, ẍ).
    pub fn at(&self, (x0, v0): (f64, f64), tau: f64) -> (f64, f64, f64) {
        let (beta, w2) = (self.beta, self.w2);
        let (ec, es) = self.propagator(tau);
        let x = ec * x0 + es * (v0 + beta * x0);
        let v = ec * v0 - es * (beta * v0 + w2 * x0);
        (x, v, -2.0 * beta * v - w2 * x)
    }
}

/// The free motion of m ẍ + c ẋ + k x = 0 from (x₀, v₀) after τ ≥ 0 [s]: (x, ẋ, ẍ).
pub fn oscillator(m: f64, c: f64, k: f64, start: (f64, f64), tau: f64) -> (f64, f64, f64) {
    Oscillator::new(m, c, k).at(start, tau)
}

/// The beam's modes n = 1 … N as free oscillators, each m ẍ + 2ζωₙm ẋ + ωₙ²m x = 0 with
/// ωₙ = n²ω₁ (the simply supported Euler–Bernoulli beam) and one ζ < 1 for all: the closed
/// form of [`oscillator`], with sin, cos of n²ω_dτ and e^{−ζn²ω₁τ} from one `sin_cos` and one
/// `exp` by the recurrences n² = (n−1)² + (2n−1) (angle addition; the rounding grows like n·ε,
/// well below that of the angle n²ω_dτ itself).
#[derive(Clone, Debug)]
pub struct BeamModes {
    omega1: f64,
    zeta: f64,
    root: f64,
    /// Per mode: ζωₙ, ωₙ², 1/ω_d,n.
    constants: Vec<[f64; 3]>,
}

impl BeamModes {
    /// `modes` modes of ω₁ [rad/s] and 0 ≤ ζ < 1 (`None` otherwise: use [`oscillator`]).
    pub fn new(omega1: f64, zeta: f64, modes: usize) -> Option<BeamModes> {
        if !((0.0..1.0).contains(&zeta) && omega1 > 0.0) {
            return None;
        }
        let root = (1.0 - zeta * zeta).sqrt();
        let constants = (1..=modes)
            .map(|n| {
                let w = (n * n) as f64 * omega1;
                [zeta * w, w * w, 1.0 / (w * root)]
            })
            .collect();
        Some(BeamModes {
            omega1,
            zeta,
            root,
            constants,
        })
    }

    /// The motion after τ ≥ 0 [s] from `x0`, `v0` (one entry per mode): writes displacements,
    /// rates and accelerations.
    pub fn evaluate(&self, start: (&[f64], &[f64]), tau: f64, (x, v, acc): FreeOut<'_>) {
        self.evaluate_states(start, tau, (&mut *x, &mut *v));
        let n = self.constants.len();
        let (x, v, acc) = (&x[..n], &v[..n], &mut acc[..n]);
        for (i, &[beta, w2, _]) in self.constants.iter().enumerate() {
            acc[i] = -2.0 * beta * v[i] - w2 * x[i];
        }
    }

    /// [`Self::evaluate`] without the accelerations.
    pub fn evaluate_states(
        &self,
        (x0, v0): (&[f64], &[f64]),
        tau: f64,
        (x, v): (&mut [f64], &mut [f64]),
    ) {
        let (s1, c1) = (self.omega1 * self.root * tau).sin_cos();
        let (s2, c2) = (2.0 * s1 * c1, c1 * c1 - s1 * s1);
        // n²θ for n = 1 and the increment (2n + 1)θ to the next, as (sin, cos).
        let (mut sn, mut cn) = (s1, c1);
        let (mut sd, mut cd) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
        // exp(−0) is exactly 1: the undamped beam needs no exp.
        let r = if self.zeta == 0.0 {
            1.0
        } else {
            (-self.zeta * self.omega1 * tau).exp()
        };
        let r2 = r * r;
        let (mut decay, mut step) = (r, r * r2);
        let n = self.constants.len();
        let (x0, v0, x, v) = (&x0[..n], &v0[..n], &mut x[..n], &mut v[..n]);
        for (i, &[beta, w2, inv_s]) in self.constants.iter().enumerate() {
            let (ec, es) = (decay * cn, decay * sn * inv_s);
            x[i] = ec * x0[i] + es * (v0[i] + beta * x0[i]);
            v[i] = ec * v0[i] - es * (beta * v0[i] + w2 * x0[i]);
            (sn, cn) = (sn * cd + cn * sd, cn * cd - sn * sd);
            (sd, cd) = (sd * c2 + cd * s2, cd * c2 - sd * s2);
            decay *= step;
            step *= r2;
        }
    }
}

/// One vehicle over rigid rails, ready to be evaluated at any time.
#[derive(Clone, Debug)]
pub enum FreeVehicle {
    /// No degrees of freedom (moving forces).
    None,
    /// K and C diagonal: one oscillator per DOF.
    Diagonal(Vec<Oscillator>),
    /// Coupled: the state matrix A (leading 2n × 2n block used) and the DOF count n.
    Coupled {
        a: Box<StateMatrix>,
        ndof: usize,
        /// M⁻¹K and M⁻¹C rows for the accelerations.
        mk: Vec<[f64; 6]>,
        mc: Vec<[f64; 6]>,
    },
}

impl FreeVehicle {
    /// The vehicle with diagonal masses `mass`, total stiffness `k` and damping `c` over rigid
    /// rails (n × n leading blocks, n ≤ 6).
    pub fn new(ndof: usize, mass: &[f64; 6], k: &[[f64; 6]; 6], c: &[[f64; 6]; 6]) -> Self {
        if ndof == 0 {
            return FreeVehicle::None;
        }
        let diagonal =
            (0..ndof).all(|r| (0..ndof).all(|s| r == s || (k[r][s] == 0.0 && c[r][s] == 0.0)));
        if diagonal {
            return FreeVehicle::Diagonal(
                (0..ndof)
                    .map(|r| Oscillator::new(mass[r], c[r][r], k[r][r]))
                    .collect(),
            );
        }
        let mut a = SMatrix::<f64, MAX_STATE, MAX_STATE>::zeros();
        let (mut mk, mut mc) = (vec![[0.0; 6]; ndof], vec![[0.0; 6]; ndof]);
        for r in 0..ndof {
            a[(r, ndof + r)] = 1.0;
            for s in 0..ndof {
                mk[r][s] = k[r][s] / mass[r];
                mc[r][s] = c[r][s] / mass[r];
                a[(ndof + r, s)] = -mk[r][s];
                a[(ndof + r, ndof + s)] = -mc[r][s];
            }
        }
        FreeVehicle::Coupled {
            a: Box::new(a),
            ndof,
            mk,
            mc,
        }
    }

    /// exp(Aτ) of a coupled vehicle (`None` for the others, which need none).
    pub fn exponential(&self, tau: f64) -> Option<StateMatrix> {
        match self {
            // Zero rows and columns beyond 2n exponentiate to the identity, so the leading
            // block is the exponential of the vehicle's own A.
            FreeVehicle::Coupled { a, .. } => Some((**a * tau).exp()),
            _ => None,
        }
    }

    /// The motion after τ ≥ 0 [s] from displacements `x0` (from the static position) and rates
    /// `v0`: writes displacements, rates and accelerations.
    pub fn evaluate(&self, start: (&[f64], &[f64]), tau: f64, out: FreeOut<'_>) {
        let e = self.exponential(tau);
        self.evaluate_with(e.as_ref(), start, tau, out);
    }

    /// [`Self::evaluate`] with exp(Aτ) given (from [`Self::exponential`] of this vehicle or
    /// of an identical one at the same τ).
    pub fn evaluate_with(
        &self,
        e: Option<&StateMatrix>,
        (x0, v0): (&[f64], &[f64]),
        tau: f64,
        (x, v, acc): FreeOut<'_>,
    ) {
        match self {
            FreeVehicle::None => {}
            FreeVehicle::Diagonal(dofs) => {
                for (r, o) in dofs.iter().enumerate() {
                    (x[r], v[r], acc[r]) = o.at((x0[r], v0[r]), tau);
                }
            }
            FreeVehicle::Coupled { ndof, mk, mc, .. } => {
                let n = *ndof;
                let computed;
                let e = match e {
                    Some(e) => e,
                    None => {
                        computed = self.exponential(tau).unwrap_or_default();
                        &computed
                    }
                };
                for r in 0..2 * n {
                    let mut sum = 0.0;
                    for s in 0..n {
                        sum += e[(r, s)] * x0[s] + e[(r, n + s)] * v0[s];
                    }
                    if r < n {
                        x[r] = sum;
                    } else {
                        v[r - n] = sum;
                    }
                }
                for r in 0..n {
                    acc[r] = -(0..n)
                        .map(|s| mk[r][s] * x[s] + mc[r][s] * v[s])
                        .sum::<f64>();
                }
            }
        }
    }
}

/// The state matrix of one coupled vehicle (and its exponential).
pub type StateMatrix = SMatrix<f64, MAX_STATE, MAX_STATE>;

/// Displacements, rates and accelerations written by [`FreeVehicle::evaluate`].
pub type FreeOut<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [f64]);

#[cfg(test)]
mod tests {
    use super::*;

    /// Residual of the equation and the initial conditions, by central differences of the
    /// closed form (step 1e-6 s: truncation ~1e-12 relative for these frequencies).
    fn check(m: f64, c: f64, k: f64) {
        let (x0, v0) = (0.3, -1.7);
        let (x, v, _) = oscillator(m, c, k, (x0, v0), 0.0);
        assert!(
            (x - x0).abs() < 1e-15 && (v - v0).abs() < 1e-14,
            "{m} {c} {k}"
        );
        let d = 1e-6;
        for tau in [0.01, 0.37, 2.9] {
            let (xm, vm, _) = oscillator(m, c, k, (x0, v0), tau - d);
            let (xp, vp, _) = oscillator(m, c, k, (x0, v0), tau + d);
            let (x, v, a) = oscillator(m, c, k, (x0, v0), tau);
            let scale = x0.abs() + v0.abs();
            assert!(
                ((xp - xm) / (2.0 * d) - v).abs() < 1e-7 * scale,
                "{m} {c} {k} {tau}"
            );
            assert!(((vp - vm) / (2.0 * d) - a).abs() < 1e-6 * scale * (1.0 + k / m));
            assert!((m * a + c * v + k * x).abs() < 1e-12 * (m + c + k) * scale);
        }
    }

    #[test]
    fn oscillator_solves_the_equation_in_every_damping_regime() {
        check(2.0, 0.0, 50.0); // undamped
        check(2.0, 1.0, 50.0); // underdamped
        check(2.0, 20.0, 50.0); // critical: c² = 4km
        check(2.0, 20.0 * (1.0 + 1e-9), 50.0); // just overdamped (expm1 branch)
        check(140.0, 2e4, 1e4); // the thesis car's bounce, ζ = 8.45
        check(1.0, 0.5, 0.0); // no spring
    }

    #[test]
    fn the_regimes_meet_continuously_at_critical_damping() {
        let at = |c: f64| oscillator(2.0, c, 50.0, (0.3, -1.7), 0.8);
        let (x, v, _) = at(20.0);
        for c in [20.0 * (1.0 - 1e-9), 20.0 * (1.0 + 1e-9)] {
            let (y, w, _) = at(c);
            assert!((x - y).abs() < 1e-9 && (v - w).abs() < 1e-9, "{c}");
        }
    }

    #[test]
    fn overdamped_long_times_neither_overflow_nor_lose_the_slow_root() {
        // ζ = 8.45: the slow root −ω₀²/(β + s) ≈ −0.25 s⁻¹ dominates after the fast one died.
        let (m, c, k) = (140.0, 2e4, 1e4);
        let (x, v, a) = oscillator(m, c, k, (1.0, 0.0), 1e3);
        assert!(x.is_finite() && v.is_finite() && a.is_finite());
        let (x1, _, _) = oscillator(m, c, k, (1.0, 0.0), 1.0);
        let (x2, _, _) = oscillator(m, c, k, (1.0, 0.0), 2.0);
        let beta = 0.5 * c / m;
        let slow = -(k / m) / (beta + (beta * beta - k / m).sqrt());
        assert!(
            ((x2 / x1).ln() - slow).abs() < 1e-12,
            "{} {slow}",
            (x2 / x1).ln()
        );
    }

    #[test]
    fn beam_modes_equal_the_oscillator_of_each_mode() {
        // Mode n of the series against the one-DOF closed form with ωₙ = n²ω₁, for 200 modes
        // and times up to 3 s (angles up to 3·10⁶ rad): 1e-9 of each mode's scale |x₀| + |v₀|/ωₙ.
        let (m, omega1) = (3.3e6, 8.95);
        let n = 200;
        let x0: Vec<f64> = (0..n).map(|i| 1e-3 / (1.0 + i as f64).powi(2)).collect();
        let v0: Vec<f64> = (0..n).map(|i| 2e-3 * (-1f64).powi(i as i32)).collect();
        for zeta in [0.0, 0.02, 0.7] {
            for tau in [0.0, 1e-3, 0.37, 3.0] {
                let (mut x, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let modes = BeamModes::new(omega1, zeta, n).unwrap();
                modes.evaluate((&x0, &v0), tau, (&mut x, &mut v, &mut a));
                for i in 0..n {
                    let w = ((i + 1) * (i + 1)) as f64 * omega1;
                    let (y, u, b) =
                        oscillator(m, 2.0 * zeta * w * m, w * w * m, (x0[i], v0[i]), tau);
                    let scale = x0[i].abs() + v0[i].abs() / w;
                    assert!(
                        (x[i] - y).abs() <= 1e-9 * scale,
                        "{zeta} {tau} {i}: {} {y}",
                        x[i]
                    );
                    assert!((v[i] - u).abs() <= 1e-9 * scale * w, "{zeta} {tau} {i}");
                    assert!((a[i] - b).abs() <= 1e-9 * scale * w * w, "{zeta} {tau} {i}");
                }
            }
        }
    }

    #[test]
    fn a_coupled_vehicle_equals_its_uncoupled_oscillators_when_it_is_diagonal() {
        // The exponential path on a diagonal system must give the one-DOF closed forms.
        let mass = [3.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        let mut k = [[0.0; 6]; 6];
        let mut c = [[0.0; 6]; 6];
        (k[0][0], k[1][1], c[0][0], c[1][1]) = (300.0, 50.0, 2.0, 40.0);
        let mut a = SMatrix::<f64, MAX_STATE, MAX_STATE>::zeros();
        for r in 0..2 {
            a[(r, 2 + r)] = 1.0;
            a[(2 + r, r)] = -k[r][r] / mass[r];
            a[(2 + r, 2 + r)] = -c[r][r] / mass[r];
        }
        let coupled = FreeVehicle::Coupled {
            a: Box::new(a),
            ndof: 2,
            mk: vec![
                [100.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, 25.0, 0.0, 0.0, 0.0, 0.0],
            ],
            mc: vec![
                [2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, 20.0, 0.0, 0.0, 0.0, 0.0],
            ],
        };
        let diagonal = FreeVehicle::new(2, &mass, &k, &c);
        assert!(matches!(diagonal, FreeVehicle::Diagonal(_)));
        let (x0, v0) = ([0.1, -0.2], [1.0, 0.5]);
        for tau in [0.0, 0.3, 1.7] {
            let (mut x, mut v, mut acc) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let (mut y, mut w, mut bcc) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            coupled.evaluate((&x0, &v0), tau, (&mut x, &mut v, &mut acc));
            diagonal.evaluate((&x0, &v0), tau, (&mut y, &mut w, &mut bcc));
            for r in 0..2 {
                assert!((x[r] - y[r]).abs() < 1e-13, "{tau} {x:?} {y:?}");
                assert!((v[r] - w[r]).abs() < 1e-12, "{tau} {v:?} {w:?}");
                assert!((acc[r] - bcc[r]).abs() < 1e-10, "{tau} {acc:?} {bcc:?}");
            }
        }
    }
}
