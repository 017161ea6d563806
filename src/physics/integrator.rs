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
}
