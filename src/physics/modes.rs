//! Mode shapes of the simply supported Euler–Bernoulli beam.
//!
//! φₙ(x) = sin(nπx/L), n = 1…N, with natural frequencies ωₙ = (nπ/L)²·√(EI/ρA)
//! (thesis eqs. 2.14–2.15). With w(x,t) = Σ φₙ(x) qₙ(t) and ∫₀ᴸ φₙφₘ dx = δₙₘ·L/2 (eq. 2.16),
//! each modal coordinate obeys
//!
//!   m_b (q̈ₙ + 2ζωₙ q̇ₙ + ωₙ² qₙ) = Σₐ Qₐ φₙ(xₐ),   m_b = ρAL/2          (eq. 2.17)
//!
//! so qₙ is in metres and the modal mass m_b is the same for every mode.

use std::f64::consts::PI;

/// Fills `phi[n-1] = sin(nπx/L)` and `dphi[n-1] = (nπ/L)·cos(nπx/L)` for n = 1…N.
///
/// Uses the angle-addition recurrence, so it costs one `sin_cos` and O(N) multiplications;
/// the rounding error grows like n·ε (below 1e-12 for N = 1000).
pub fn shapes_and_slopes(x: f64, length: f64, phi: &mut [f64], dphi: &mut [f64]) {
    let k1 = PI / length;
    let (s1, c1) = (k1 * x).sin_cos();
    shapes_and_slopes_from(s1, c1, k1, phi, dphi);
}

/// As [`shapes_and_slopes`], from sin and cos of the first mode's phase πx/L and k1 = π/L.
pub fn shapes_and_slopes_from(s1: f64, c1: f64, k1: f64, phi: &mut [f64], dphi: &mut [f64]) {
    let (mut s, mut c) = (s1, c1);
    for (n, (p, dp)) in phi.iter_mut().zip(dphi.iter_mut()).enumerate() {
        *p = s;
        *dp = (n as f64 + 1.0) * k1 * c;
        let s_next = s * c1 + c * s1;
        c = c * c1 - s * s1;
        s = s_next;
    }
}

/// Natural circular frequencies ωₙ = (nπ/L)²·√(EI/ρA) [rad/s], n = 1…N.
pub fn natural_frequencies(n_modes: usize, length: f64, ei: f64, mass_per_length: f64) -> Vec<f64> {
    let root = (ei / mass_per_length).sqrt();
    (1..=n_modes)
        .map(|n| (n as f64 * PI / length).powi(2) * root)
        .collect()
}

/// Mode shapes and slopes at two sections at once, from (sin, cos) of their first-mode phases;
/// the two independent recurrences interleave, which roughly halves their latency.
pub fn shapes_and_slopes_pair(
    first: (f64, f64),
    second: (f64, f64),
    k1: f64,
    phi: &mut [Vec<f64>; 2],
    dphi: &mut [Vec<f64>; 2],
) {
    let [phi_a, phi_b] = phi;
    let [dphi_a, dphi_b] = dphi;
    let n = phi_a
        .len()
        .min(phi_b.len())
        .min(dphi_a.len())
        .min(dphi_b.len());
    let ((sa1, ca1), (sb1, cb1)) = (first, second);
    let (mut sa, mut ca, mut sb, mut cb) = (sa1, ca1, sb1, cb1);
    for i in 0..n {
        let kn = (i as f64 + 1.0) * k1;
        phi_a[i] = sa;
        dphi_a[i] = kn * ca;
        phi_b[i] = sb;
        dphi_b[i] = kn * cb;
        (sa, ca) = (sa * ca1 + ca * sa1, ca * ca1 - sa * sa1);
        (sb, cb) = (sb * cb1 + cb * sb1, cb * cb1 - sb * sb1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recurrence_matches_direct_evaluation() {
        let (l, x) = (105.0, 37.3);
        let n = 1000;
        let mut phi = vec![0.0; n];
        let mut dphi = vec![0.0; n];
        shapes_and_slopes(x, l, &mut phi, &mut dphi);
        for i in 0..n {
            let kn = (i as f64 + 1.0) * PI / l;
            assert!((phi[i] - (kn * x).sin()).abs() < 1e-12, "mode {}", i + 1);
            assert!(
                (dphi[i] - kn * (kn * x).cos()).abs() < 1e-12 * kn,
                "mode {}",
                i + 1
            );
        }
    }
}
