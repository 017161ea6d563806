//! The exact modal response of the beam to a train of constant moving forces, in closed form:
//! no time step, no step error.
//!
//! # Equations (SI units; x along the span, w and qₙ positive downward)
//!
//! Axle k (constant load Pₖ [N], offsetₖ [m] behind the leading axle, every vehicle a
//! [`VehicleModel::Force`]) is at xₖ(t) = v·t − offsetₖ and loads the span for
//! tₖ ≤ t ≤ tₖ + L/v, tₖ = offsetₖ/v (the leading axle enters at t = 0). With φₙ = sin(kₙx),
//! kₙ = nπ/L, m_b = ρAL/2, ωₙ from [`natural_frequencies`] and one damping ratio ζ for every
//! mode, each modal coordinate obeys, from rest at t = 0,
//!
//!   m_b (q̈ₙ + 2ζωₙ q̇ₙ + ωₙ² qₙ) = fₙ(t) = Σ_{k on the span} Pₖ sin(kₙ xₖ(t)).
//!
//! Between two consecutive events (all entries tₖ and exits tₖ + L/v, sorted and
//! deduplicated: the boundaries T₀ = 0 < T₁ < …) the axles on the span do not change, so in
//! segment s, with the local time τ = t − T_s and Ωₙ = kₙ·v,
//!
//!   fₙ = aₙ sin Ωₙτ + bₙ cos Ωₙτ = Re[Fₙ e^{iΩₙτ}],   Fₙ = bₙ − i·aₙ,
//!   aₙ = Σ Pₖ cos ψₖ,  bₙ = Σ Pₖ sin ψₖ,  ψₖ = kₙ xₖ(T_s) = Ωₙ(T_s − tₖ)
//!
//! (the phases −Ωₙtₖ rotated to the segment start, where they lie in [0, nπ]). Dropping n,
//! q = particular + homogeneous in the segment:
//!
//! - particular, the steady-state harmonic: qₚ = C sin Ωτ + D cos Ωτ = Re[F e^{iΩτ}/Z]/m_b,
//!   Z = p + i·r, p = ω² − Ω², r = 2ζωΩ, Δ = |Z|² = p² + r²,
//!   C = (p·a + r·b)/(m_b Δ), D = (p·b − r·a)/(m_b Δ);
//! - homogeneous, the damped free oscillation fitted to (q − qₚ, q̇ − q̇ₚ) at τ = 0:
//!   (h, ḣ)(τ) = Φ(τ)·(h, ḣ)(0), with the exact 2×2 propagator
//!
//!   Φ(τ) = e^{−ζωτ} [[c + ζω·S, S], [−ω²·S, c − ζω·S]],
//!
//!   c = cos ω_dτ, S = sin(ω_dτ)/ω_d, ω_d = ω√(1 − ζ²) (under-damped, ζ < 1);
//!   c = 1, S = τ (critically damped, ζ = 1, the top of `beam.dampingRatio`'s range 0 … 1);
//!   c = cosh μτ, S = sinh(μτ)/μ, μ = ω√(ζ² − 1) (over-damped, ζ > 1: outside the parameter
//!   table, handled all the same).
//!
//! Together q(τ) = Φ₁₁q₀ + Φ₁₂q̇₀ + Re[F·W(τ)]/m_b and q̇(τ) = Φ₂₁q₀ + Φ₂₂q̇₀ + Re[F·W′(τ)]/m_b,
//! where W(τ) = (e^{iΩτ} − Φ₁₁(τ) − iΩΦ₁₂(τ))/Z is the response from rest to e^{iΩτ}
//! (W′ = (iΩe^{iΩτ} − Φ₂₁ − iΩΦ₂₂)/Z), and q̈ comes from the equation of motion. After the
//! last exit F = 0 and the mode is free. The state at each segment start is the previous
//! segment's formula at its end; q and q̇ are continuous, and so is q̈, since every axle enters
//! and leaves at a node (sin 0 = sin nπ = 0).
//!
//! # Resonance
//!
//! The split amplifies rounding by ω²/|Z|, without bound as ζ → 0 and Ω → ω; Z = 0 exactly
//! for ζ = 0 at the resonance speed v = ωₙL/(nπ), which a user may well type (rounding then
//! leaves Z a few ulps away from 0, and the split would lose every digit). Where |Z| < ½ω²
//! (only for ζ < 0.36 and 0.70ω < Ω < 1.23ω) the same particular + homogeneous sum is taken
//! per root instead (partial fractions of 1/Z, i.e. the convolution with the impulse response
//! e^{−ζωt} sin(ω_d t)/ω_d = (e^{λ₁t} − e^{λ₂t})/(λ₁ − λ₂), λ₁,₂ = −ζω ± iω_d):
//!
//!   W = (E(λ₁) − E(λ₂))/(λ₁ − λ₂),   W′ = (λ₁E(λ₁) − λ₂E(λ₂))/(λ₁ − λ₂),
//!   E(λ) = (e^{iΩτ} − e^{λτ})/(iΩ − λ) = τ·e^{λτ}·φ₁((iΩ − λ)τ),   φ₁(z) = (e^z − 1)/z,
//!
//! φ₁ by its series where |z| < ½. Nothing divides by Z, so the exact resonance is the same
//! formula (for ζ = 0 it gives the secular q = [a(sin ωτ − ωτ cos ωτ)/ω + bτ sin ωτ]/(2ωm_b)
//! from rest); λ₁ − λ₂ = 2iω_d ≥ 1.87iω stays clear of critical damping; and both forms agree
//! to rounding on either side of the switch (tested). The split is left with an amplification
//! of at most 2, which matters for [`MovingForceResponse::sample_each`]: its one-step W(h)
//! carries that rounding into every step.
//!
//! # Evaluation
//!
//! [`MovingForceResponse::new`] chains the segments once (O(segments·N), plus the phases of
//! every axle on the span). [`MovingForceResponse::modal_at`] evaluates the closed form at any
//! t. The local time τ = t − T_s is kept as an exact two-double sum and every phase ωτ, Ωτ is
//! formed with a fused multiply-add, so a phase is good to ~1e-16 rad even when ωτ is 10⁵ rad
//! (rounding τ alone would cost ω·ulp(t), 4e-12 of the highest mode's amplitude after 40 s).
//!
//! [`MovingForceResponse::sample_each`] advances a regular grid by the exact one-step
//! propagator: (q, q̇) ← Φ(h)(q, q̇) + Re[F·(W(h), W′(h))]/m_b and F ← F·e^{iΩh}. This is Φ(h)
//! on the homogeneous part and the rotation of (sin Ωt, cos Ωt) by Ωh on the particular one,
//! with their sum pre-combined into W(h) (so the near-resonant form needs no second code
//! path): O(1) per mode and sample, no transcendental function. The grid times i·h are
//! rounded, so a step is h + e with e a few ulps of t; the state is moved on by e to first
//! order. It starts again from the closed form at every segment start and every [`REANCHOR`]
//! samples, so rounding cannot accumulate.

use super::modes::natural_frequencies;
use super::params::Params;
use super::train::{Train, TrainError, VehicleModel};
use nalgebra::Complex;
use std::f64::consts::PI;

/// Samples [`MovingForceResponse::sample_each`] advances by the one-step propagator before it
/// evaluates the closed form again (each step adds a few ulps; 256 keep the drift near 1e-14).
pub const REANCHOR: u64 = 256;

/// |Z|/ω² below which W is the per-root (convolution) form (module documentation): the split
/// then amplifies rounding by at most ω²/|Z| ≤ 2. (At 10⁻² the 100-fold rounding of the
/// one-step W(h) summed to 2e-12 over 256 steps near resonance.)
const NEAR_RESONANCE: f64 = 0.5;

/// |z| below which φ₁(z) is summed as a series rather than (e^z − 1)/z.
const PHI1_SERIES: f64 = 0.5;

type C64 = Complex<f64>;

/// Damping regime of one mode's free oscillation.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Damping {
    /// ζ < 1: ω_d = ω√(1 − ζ²) [rad/s].
    Under { omega_d: f64 },
    /// ζ = 1.
    Critical,
    /// ζ > 1: μ = ω√(ζ² − 1) [1/s].
    Over { mu: f64 },
}

/// Constants of one mode.
#[derive(Clone, Debug)]
struct Mode {
    /// ωₙ [rad/s].
    omega: f64,
    /// Ωₙ = kₙ·v [rad/s].
    rate: f64,
    /// kₙ = nπ/L [1/m].
    wavenumber: f64,
    /// ζωₙ [1/s].
    decay: f64,
    damping: Damping,
    /// 1/Z [s²] for the split; `None` near resonance (the per-root form).
    inv_z: Option<C64>,
}

impl Mode {
    fn new(omega: f64, wavenumber: f64, speed: f64, zeta: f64) -> Mode {
        let rate = wavenumber * speed;
        // (1 − ζ)(1 + ζ) rather than 1 − ζ²: exact 0 at ζ = 1, accurate close to it.
        let damping = if zeta < 1.0 {
            Damping::Under {
                omega_d: omega * ((1.0 - zeta) * (1.0 + zeta)).sqrt(),
            }
        } else if zeta == 1.0 {
            Damping::Critical
        } else {
            Damping::Over {
                mu: omega * ((zeta - 1.0) * (zeta + 1.0)).sqrt(),
            }
        };
        let z = C64::new((omega - rate) * (omega + rate), 2.0 * zeta * omega * rate);
        let near =
            matches!(damping, Damping::Under { .. }) && z.norm() < NEAR_RESONANCE * omega * omega;
        Mode {
            omega,
            rate,
            wavenumber,
            decay: zeta * omega,
            damping,
            inv_z: (!near).then(|| z.inv()),
        }
    }

    /// Φ(τ), e^{iΩτ} and e^{λ₁τ} at the local time τ = hi + lo [s].
    fn kernel(&self, tau: (f64, f64)) -> Kernel {
        let t = tau.0 + tau.1;
        let mut decay_rot = C64::new(0.0, 0.0);
        // g·c and g·S, g = e^{−ζωτ}.
        let (gc, gs) = match self.damping {
            Damping::Under { omega_d } => {
                let g = (-self.decay * t).exp();
                let (s, c) = sin_cos(omega_d, tau);
                decay_rot = C64::new(g * c, g * s);
                (g * c, g * s / omega_d)
            }
            Damping::Critical => {
                let g = (-self.decay * t).exp();
                (g, g * t)
            }
            Damping::Over { mu } => {
                if mu * t < 20.0 {
                    let g = (-self.decay * t).exp();
                    (g * (mu * t).cosh(), g * (mu * t).sinh() / mu)
                } else {
                    // e^{−(μ+ζω)τ} < e^{−40} of the other term; g·cosh would overflow first.
                    let e = 0.5 * ((mu - self.decay) * t).exp();
                    (e, e / mu)
                }
            }
        };
        let d = self.decay * gs;
        let (s, c) = sin_cos(self.rate, tau);
        Kernel {
            phi: [gc + d, gs, -self.omega * self.omega * gs, gc - d],
            rot: C64::new(c, s),
            decay_rot,
        }
    }

    /// W(τ) and W′(τ), the response from rest to the unit forcing e^{iΩτ} per unit mass.
    fn forced(&self, tau: f64, k: &Kernel) -> (C64, C64) {
        let (phi, rot) = (&k.phi, k.rot);
        let i_rate = C64::new(0.0, self.rate);
        match (self.inv_z, self.damping) {
            (Some(inv_z), _) => (
                (rot - phi[0] - i_rate * phi[1]) * inv_z,
                (i_rate * rot - phi[2] - i_rate * phi[3]) * inv_z,
            ),
            (None, Damping::Under { omega_d }) => {
                let l1 = C64::new(-self.decay, omega_d);
                let l2 = l1.conj();
                let (e1, e2) = (
                    convolution(l1, self.rate, rot, k.decay_rot, tau),
                    convolution(l2, self.rate, rot, k.decay_rot.conj(), tau),
                );
                let inv = C64::new(0.0, 2.0 * omega_d).inv();
                ((e1 - e2) * inv, (l1 * e1 - l2 * e2) * inv)
            }
            // `new` only drops 1/Z for an under-damped mode.
            (None, _) => unreachable!("near-resonant form without an under-damped mode"),
        }
    }
}

/// One mode's free propagator and phasors at one local time.
struct Kernel {
    /// Φ(τ) row-major: [Φ₁₁, Φ₁₂, Φ₂₁, Φ₂₂].
    phi: [f64; 4],
    /// e^{iΩτ}.
    rot: C64,
    /// e^{λ₁τ} = e^{−ζωτ}e^{iω_dτ} (under-damped; 0 otherwise).
    decay_rot: C64,
}

/// τ = t − t₀ as the exact sum hi + lo (Fast2Sum, t ≥ t₀ ≥ 0): rounding τ to one double would
/// shift every phase ωτ by up to ω·ulp(τ)/2, 4e-12 rad for ω₅ of the tests after 40 s.
fn elapsed(t: f64, t0: f64) -> (f64, f64) {
    let hi = t - t0;
    (hi, (t - hi) - t0)
}

/// sin and cos of ω·(hi + lo): the product exact by FMA, its remainder applied to first order
/// (it is below an ulp of the phase), so the phase is good to ~1e-16 rad, not to ulp(ωτ).
fn sin_cos(omega: f64, (hi, lo): (f64, f64)) -> (f64, f64) {
    let p = omega * hi;
    let rest = omega.mul_add(hi, -p) + omega * lo;
    let (s, c) = p.sin_cos();
    (s + rest * c, c - rest * s)
}

/// E(λ) = ∫₀^τ e^{λ(τ−σ)} e^{iΩσ} dσ, given rot = e^{iΩτ} and e^{λτ} (Re λ ≤ 0).
fn convolution(lambda: C64, rate: f64, rot: C64, exp_lambda: C64, tau: f64) -> C64 {
    let w = C64::new(0.0, rate) - lambda;
    let z = w * tau;
    if z.norm() < PHI1_SERIES {
        // τ·e^{λτ}·φ₁(z), φ₁(z) = Σ zʲ/(j+1)!: |z| < ½ converges below 1e-17 in 14 terms.
        let mut term = C64::new(1.0, 0.0);
        let mut sum = term;
        for j in 2..=24 {
            term = term * z / j as f64;
            sum += term;
            if term.norm() <= 1e-17 * sum.norm() {
                break;
            }
        }
        exp_lambda * sum * tau
    } else {
        // |e^{iΩτ} − e^{λτ}| ≥ 0.39 here (|z| ≥ ½, Re z ≥ 0): no cancellation, no overflow.
        (rot - exp_lambda) / w
    }
}

/// What [`MovingForceResponse::sample_each`] advances one mode by per step h.
#[derive(Clone, Copy, Debug)]
struct Step {
    phi: [f64; 4],
    /// W(h)/m_b and W′(h)/m_b.
    w: C64,
    w_rate: C64,
    /// e^{iΩh}.
    rot: C64,
}

/// The closed-form response of the modal beam of `params` to `train` (all vehicles `force`)
/// at speed `params.vehicle.speed`.
#[derive(Clone, Debug)]
pub struct MovingForceResponse {
    n: usize,
    /// 1/m_b [1/kg].
    inv_mass: f64,
    modes: Vec<Mode>,
    /// ωₙ [rad/s].
    omega: Vec<f64>,
    /// Event times: 0, then every distinct entry and exit [s].
    boundaries: Vec<f64>,
    /// Per segment (the last one after the final exit, unbounded) and mode, index
    /// segment·N + mode: q [m] and q̇ [m/s] at the segment start, and F [N].
    start_q: Vec<f64>,
    start_rate: Vec<f64>,
    start_force: Vec<C64>,
}

impl MovingForceResponse {
    /// Err (message naming the vehicle) if any vehicle is not a `force` vehicle or the train is
    /// invalid; Params validated by caller.
    pub fn new(params: &Params, train: &Train) -> Result<MovingForceResponse, String> {
        train.validate().map_err(|e| e.to_string())?;
        for (i, spec) in train.vehicles.iter().enumerate() {
            if !matches!(spec.model, VehicleModel::Force { .. }) {
                return Err(TrainError {
                    vehicle: i + 1,
                    key: "type",
                    message: format!(
                        "the closed-form moving-force response needs every vehicle to be \
                         `force` (constant loads), got `{}`",
                        spec.model.kind()
                    ),
                }
                .to_string());
            }
        }
        let n = params.beam.modes.max(0) as usize;
        let length = params.beam.length;
        let v = params.vehicle.speed;
        let rho_a = params.mass_per_length();
        let omega = natural_frequencies(n, length, params.beam.ei, rho_a);
        let zeta = params.beam.damping_ratio;
        let modes: Vec<Mode> = omega
            .iter()
            .enumerate()
            .map(|(i, &w)| Mode::new(w, (i + 1) as f64 * PI / length, v, zeta))
            .collect();
        let offsets = train.axle_offsets();
        let loads = train.static_loads(0.0);

        // As `TrainSimulation`: every entry and exit, sorted, equal times collapsed.
        let mut events: Vec<f64> = offsets
            .iter()
            .flat_map(|&d| [d / v, (d + length) / v])
            .collect();
        events.sort_by(f64::total_cmp);
        let mut boundaries = vec![0.0];
        for e in events {
            if e > *boundaries.last().unwrap_or(&0.0) {
                boundaries.push(e);
            }
        }

        let segments = boundaries.len();
        let mut r = MovingForceResponse {
            n,
            inv_mass: 1.0 / (0.5 * rho_a * length),
            modes,
            omega,
            start_q: vec![0.0; segments * n],
            start_rate: vec![0.0; segments * n],
            start_force: vec![C64::new(0.0, 0.0); segments * n],
            boundaries,
        };
        for s in 0..segments {
            let t0 = r.boundaries[s];
            // On the span in this segment: the same mid-segment test as `TrainSimulation`.
            let probe = match r.boundaries.get(s + 1) {
                Some(&t1) => 0.5 * (t0 + t1),
                None => t0 + 1.0,
            };
            for (&d, &p) in offsets.iter().zip(&loads) {
                let x_probe = v * probe - d;
                if !(0.0 < x_probe && x_probe < length) {
                    continue;
                }
                let x = v * t0 - d;
                for (j, m) in r.modes.iter().enumerate() {
                    let (sin, cos) = (m.wavenumber * x).sin_cos();
                    r.start_force[s * n + j] += C64::new(p * sin, -p * cos);
                }
            }
            if let Some(&t1) = r.boundaries.get(s + 1) {
                for j in 0..n {
                    let (q, rate, _) = r.eval(s, j, elapsed(t1, t0));
                    r.start_q[(s + 1) * n + j] = q;
                    r.start_rate[(s + 1) * n + j] = rate;
                }
            }
        }
        Ok(r)
    }

    /// Number of modes N.
    pub fn modes(&self) -> usize {
        self.n
    }

    /// Event times (0, entries and exits sorted, deduplicated) [s].
    pub fn boundaries(&self) -> &[f64] {
        &self.boundaries
    }

    /// Natural circular frequencies ωₙ [rad/s].
    pub fn frequencies(&self) -> &[f64] {
        &self.omega
    }

    /// Modal mass m_b = ρAL/2 [kg].
    pub fn modal_mass(&self) -> f64 {
        1.0 / self.inv_mass
    }

    /// Mode `j` (0-based) of segment `s` at local time τ: q [m], q̇ [m/s] and the forcing
    /// phasor F·e^{iΩτ} [N] (its real part is fₙ).
    fn eval(&self, s: usize, j: usize, tau: (f64, f64)) -> (f64, f64, C64) {
        let m = &self.modes[j];
        let k = s * self.n + j;
        let (q0, rate0, f) = (self.start_q[k], self.start_rate[k], self.start_force[k]);
        let kernel = m.kernel(tau);
        let phi = &kernel.phi;
        let mut q = phi[0] * q0 + phi[1] * rate0;
        let mut rate = phi[2] * q0 + phi[3] * rate0;
        let mut phasor = C64::new(0.0, 0.0);
        if f != phasor {
            let (w, w_rate) = m.forced(tau.0 + tau.1, &kernel);
            q += (f * w).re * self.inv_mass;
            rate += (f * w_rate).re * self.inv_mass;
            phasor = f * kernel.rot;
        }
        (q, rate, phasor)
    }

    /// The segment holding t ≥ 0.
    fn segment(&self, t: f64) -> usize {
        self.boundaries.partition_point(|&b| b <= t).max(1) - 1
    }

    /// q̈ from the equation of motion: fₙ/m_b − 2ζωₙq̇ − ωₙ²q [m/s²].
    fn acceleration(&self, j: usize, q: f64, rate: f64, force: f64) -> f64 {
        let m = &self.modes[j];
        force * self.inv_mass - 2.0 * m.decay * rate - m.omega * m.omega * q
    }

    /// Exact modal coordinates [m], rates [m/s] and accelerations [m/s²] (from the equation of
    /// motion) at time t ≥ 0 [s] into the slices (length modes()); also returns the modal
    /// forces fₙ(t) = Σₖ Pₖ sin(kₙxₖ) [N] into `force` (length modes()). Before t = 0 the beam
    /// is at rest (all zero); a NaN time gives NaN.
    ///
    /// # Panics
    /// If a slice is not of length [`Self::modes`].
    pub fn modal_at(
        &self,
        t: f64,
        q: &mut [f64],
        q_rate: &mut [f64],
        q_acc: &mut [f64],
        force: &mut [f64],
    ) {
        let n = self.n;
        assert!(
            q.len() == n && q_rate.len() == n && q_acc.len() == n && force.len() == n,
            "modal_at: slices must have length modes() = {n}"
        );
        if t.is_nan() || t < 0.0 {
            let fill = if t.is_nan() { f64::NAN } else { 0.0 };
            for out in [q, q_rate, q_acc, force] {
                out.fill(fill);
            }
            return;
        }
        let s = self.segment(t);
        let tau = elapsed(t, self.boundaries[s]);
        for j in 0..n {
            let (qj, rj, phasor) = self.eval(s, j, tau);
            q[j] = qj;
            q_rate[j] = rj;
            force[j] = phasor.re;
            q_acc[j] = self.acceleration(j, qj, rj, phasor.re);
        }
    }

    /// Samples t_i = i·h for i = 0.. while t_i ≤ t_end (plus t_end itself if not on the grid),
    /// calling sink(t, q, q_rate, q_acc, force) with slices valid for the call; the grid is
    /// that of [`super::train::simulate_train_each`] (i up to ⌊t_end/h·(1 + 10⁻¹²)⌋, the last
    /// clamped to t_end), so both give the same rows. O(modes) per sample, no allocation per
    /// sample (module documentation, Evaluation); t_end ≥ 0 [s] and h > 0 [s] finite. Returns the number of samples, or the first
    /// error of `sink`, or why (t_end, h) is refused.
    pub fn sample_each(
        &self,
        t_end: f64,
        h: f64,
        mut sink: impl FnMut(f64, &[f64], &[f64], &[f64], &[f64]) -> Result<(), String>,
    ) -> Result<u64, String> {
        if !(t_end.is_finite() && t_end >= 0.0) {
            return Err(format!("end time must be finite and ≥ 0, got {t_end}"));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "sample interval must be positive and finite, got {h}"
            ));
        }
        let count = (t_end / h * (1.0 + 1e-12)).floor();
        if count > 1e15 {
            return Err(format!(
                "{count:e} samples of {h} s up to {t_end} s: too many"
            ));
        }
        let count = count as u64;
        let n = self.n;
        let steps: Vec<Step> = self
            .modes
            .iter()
            .map(|m| {
                let kernel = m.kernel((h, 0.0));
                let (w, w_rate) = m.forced(h, &kernel);
                Step {
                    phi: kernel.phi,
                    w: w * self.inv_mass,
                    w_rate: w_rate * self.inv_mass,
                    rot: kernel.rot,
                }
            })
            .collect();
        let (mut q, mut rate, mut acc, mut force) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut phasor = vec![C64::new(0.0, 0.0); n];
        let mut segment = 0;
        // Steps since the last closed-form evaluation; REANCHOR forces one at the first sample.
        let mut since_anchor = REANCHOR;
        let mut rows = 0;
        let mut last_t = f64::NEG_INFINITY;
        for i in 0..=count + 1 {
            let grid = i as f64 * h;
            let (t, on_grid) = if i <= count {
                (grid.min(t_end), grid <= t_end)
            } else if last_t < t_end {
                (t_end, false)
            } else {
                break;
            };
            let mut moved = false;
            while segment + 1 < self.boundaries.len() && self.boundaries[segment + 1] <= t {
                segment += 1;
                moved = true;
            }
            if moved || !on_grid || since_anchor >= REANCHOR {
                let tau = elapsed(t, self.boundaries[segment]);
                for j in 0..n {
                    (q[j], rate[j], phasor[j]) = self.eval(segment, j, tau);
                }
                since_anchor = 0;
            } else {
                // The grid times i·h are rounded: t − t_prev differs from h by e, a few ulps
                // of t (both differences are exact, Sterbenz). Moving the state on by e to
                // first order keeps it at the reported t; the neglected terms are
                // (e·ω)² ~ (1e-16·ωt)².
                let e = (t - last_t) - h;
                for (j, st) in steps.iter().enumerate() {
                    let (qj, rj, f) = (q[j], rate[j], phasor[j]);
                    let (mut qn, mut rn) = (
                        st.phi[0] * qj + st.phi[1] * rj + (f * st.w).re,
                        st.phi[2] * qj + st.phi[3] * rj + (f * st.w_rate).re,
                    );
                    let mut fnew = f * st.rot;
                    if e != 0.0 {
                        let a = self.acceleration(j, qn, rn, fnew.re);
                        (qn, rn) = (qn + e * rn, rn + e * a);
                        fnew *= C64::new(1.0, e * self.modes[j].rate);
                    }
                    (q[j], rate[j], phasor[j]) = (qn, rn, fnew);
                }
                since_anchor += 1;
            }
            for j in 0..n {
                force[j] = phasor[j].re;
                acc[j] = self.acceleration(j, q[j], rate[j], force[j]);
            }
            sink(t, &q, &rate, &acc, &force)?;
            rows += 1;
            last_t = t;
        }
        Ok(rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::train::{TrainSimulation, VehicleSpec};

    /// Params::preset("train-bridge") with the 15 m span of the brief: L = 15 m, A = 8 m²,
    /// EI = 2e10 N·m², 5 modes, ζ as given (v = 55.6 m/s from the preset).
    fn short_span(zeta: f64) -> Params {
        let mut p = Params::preset("train-bridge").unwrap();
        p.beam.length = 15.0;
        p.beam.area = 8.0;
        p.beam.ei = 2e10;
        p.beam.modes = 5;
        p.beam.damping_ratio = zeta;
        p.validate().unwrap();
        p
    }

    fn force_train(axles: Vec<f64>, loads: Vec<f64>) -> Train {
        Train {
            name: "forces".into(),
            vehicles: vec![VehicleSpec {
                offset: 0.0,
                model: VehicleModel::Force { axles, loads },
            }],
        }
    }

    fn hslm() -> Train {
        Train::builtin("HSLM-A1").unwrap()
    }

    /// Modal state at t, allocating.
    fn at(r: &MovingForceResponse, t: f64) -> [Vec<f64>; 4] {
        let n = r.modes();
        let mut o = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let [q, qr, qa, f] = &mut o;
        r.modal_at(t, q, qr, qa, f);
        o
    }

    fn max_abs<'a>(it: impl IntoIterator<Item = &'a f64>) -> f64 {
        it.into_iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    /// Frýba (Vibration of Solids and Structures under Moving Loads, 1972, §1.2), one force P
    /// entering at t = 0, derived here from the modal equation on its own: with K = 2P/(ρAL)
    /// = P/m_b, driving frequency Ω = nπv/L, ω_b = ζω, ω′ = √(ω² − ω_b²) and
    /// D = (ω² − Ω²)² + 4Ω²ω_b², while the force is on the span (0 ≤ t ≤ L/v)
    ///
    ///   q(t) = K/D·{(ω² − Ω²) sin Ωt − 2Ωω_b cos Ωt
    ///              + (Ω/ω′)e^{−ω_b t}[(Ω² − ω² + 2ω_b²) sin ω′t + 2ω_bω′ cos ω′t]}.
    ///
    /// At 55.6 m/s (Ω₁/ω₁ = 0.26, the split) and, for ζ > 0, at the resonance speed of mode 1
    /// and 0.8 of it (the per-root form; Frýba's D is ≥ (2ζω²)² there). Tolerance 1e-12 of
    /// each mode's peak on the span: both are closed forms of the same function, so only
    /// rounding (a few ulps, amplified by ω²/√D ≤ 25 in Frýba's formula) separates them.
    #[test]
    fn one_axle_matches_frybas_closed_form() {
        let load = 1.7e5;
        let v_res = {
            let p = short_span(0.0);
            p.first_beam_frequency() * p.beam.length / PI
        };
        for (zeta, speed) in [
            (0.0, 55.6),
            (0.02, 55.6),
            (0.3, 55.6),
            (0.02, v_res),
            (0.3, v_res),
            (0.02, 0.8 * v_res),
        ] {
            let mut p = short_span(zeta);
            p.vehicle.speed = speed;
            let r = MovingForceResponse::new(&p, &force_train(vec![0.0], vec![load])).unwrap();
            let (l, v) = (p.beam.length, p.vehicle.speed);
            let big_k = 2.0 * load / (p.mass_per_length() * l);
            let ei_mu = (p.beam.ei / p.mass_per_length()).sqrt();
            let mut worst = 0.0f64;
            for n in 1..=5 {
                let w = (n as f64 * PI / l).powi(2) * ei_mu;
                let big_w = n as f64 * PI * v / l;
                let wb = zeta * w;
                let wp = (w * w - wb * wb).sqrt();
                let d = (w * w - big_w * big_w).powi(2) + 4.0 * big_w * big_w * wb * wb;
                let fryba = |t: f64| {
                    big_k / d
                        * ((w * w - big_w * big_w) * (big_w * t).sin()
                            - 2.0 * big_w * wb * (big_w * t).cos()
                            + big_w / wp
                                * (-wb * t).exp()
                                * ((big_w * big_w - w * w + 2.0 * wb * wb) * (wp * t).sin()
                                    + 2.0 * wb * wp * (wp * t).cos()))
                };
                let times: Vec<f64> = (0..=1000).map(|i| l / v * i as f64 / 1000.0).collect();
                let peak = max_abs(&times.iter().map(|&t| fryba(t)).collect::<Vec<_>>());
                for &t in &times {
                    let e = (at(&r, t)[0][n - 1] - fryba(t)).abs() / peak;
                    worst = worst.max(e);
                }
            }
            println!("ζ = {zeta}, v = {speed:.2} m/s: max |q − Frýba| / peak = {worst:.2e}");
            assert!(worst < 1e-12, "ζ = {zeta}, v = {speed}: {worst:e}");
        }
    }

    /// ζ = 0 at and around the resonance speed v = ω₁L/π of mode 1, against the undamped
    /// closed form rewritten without cancellation:
    /// q = K(sin Ωt − (Ω/ω) sin ωt)/(ω² − Ω²)
    ///   = K[sin(ωt)/ω − t·cos((Ω+ω)t/2)·sinc((ω−Ω)t/2)]/(ω + Ω),
    /// which is exact also at Ω = ω (K(sin ωt − ωt cos ωt)/(2ω²)). The detunings straddle the
    /// switch between the split and the per-root form (|Z| = ½ω² at Ω/ω = √½ and √(3/2),
    /// detunings −0.293 and +0.225); every mode is checked (the others are far from
    /// resonance). sample_each (h = 0.1 ms) must follow modal_at over the crossing and 1 s of
    /// free vibration. Tolerance 1e-12 of the peak for both.
    #[test]
    fn resonance_without_damping_is_exact_and_finite() {
        let load = 1.0e5;
        let base = short_span(0.0);
        let (l, ei_mu) = (
            base.beam.length,
            (base.beam.ei / base.mass_per_length()).sqrt(),
        );
        let v_res = base.first_beam_frequency() * l / PI;
        let big_k = 2.0 * load / (base.mass_per_length() * l);
        for detune in [
            0.0, 1e-15, -1e-12, 1e-9, -1e-6, 1e-4, 5e-3, -0.1, 0.22, 0.23, -0.29, -0.30, 0.5,
        ] {
            let mut p = base.clone();
            p.vehicle.speed = v_res * (1.0 + detune);
            let r = MovingForceResponse::new(&p, &force_train(vec![0.0], vec![load])).unwrap();
            let v = p.vehicle.speed;
            let mut worst = 0.0f64;
            for n in 1..=5 {
                let w = (n as f64 * PI / l).powi(2) * ei_mu;
                let big_w = n as f64 * PI * v / l;
                let exact = |t: f64| {
                    let x = 0.5 * (w - big_w) * t;
                    let sinc = if x == 0.0 { 1.0 } else { x.sin() / x };
                    big_k * ((w * t).sin() / w - t * (0.5 * (big_w + w) * t).cos() * sinc)
                        / (w + big_w)
                };
                let times: Vec<f64> = (0..=500).map(|i| l / v * i as f64 / 500.0).collect();
                let peak = times.iter().map(|&t| exact(t).abs()).fold(0.0, f64::max);
                for &t in &times {
                    let q = at(&r, t)[0][n - 1];
                    assert!(q.is_finite(), "detune {detune}, mode {n}, t {t}: {q}");
                    worst = worst.max((q - exact(t)).abs() / peak);
                }
            }
            // The one-step propagator of the near-resonant form, over the crossing and 1 s.
            let t_end = l / v + 1.0;
            let (mut drift, mut peak_all) = (0.0f64, 0.0f64);
            r.sample_each(t_end, 1e-4, |t, q, _, _, _| {
                let exact = at(&r, t);
                for (a, b) in q.iter().zip(&exact[0]) {
                    drift = drift.max((a - b).abs());
                    peak_all = peak_all.max(b.abs());
                }
                Ok(())
            })
            .unwrap();
            let drift = drift / peak_all;
            println!(
                "detuning {detune:+e}: max error / peak = {worst:.2e}, sample_each − modal_at \
                 {drift:.1e}"
            );
            assert!(worst < 1e-12, "detuning {detune}: {worst:e}");
            assert!(drift < 1e-12, "detuning {detune}: sampling {drift:e}");
        }
    }

    /// A three-axle train, ζ = 0.3, just below critical, critical (1, the top of the table's
    /// range) and over-damped (1.5, outside it), against classical RK4 on the modal equations
    /// with 2·10⁵ steps per second, its steps ending on every boundary (the forcing is smooth
    /// in between): RK4's own error is (ωh)⁴-small, about 1e-13 of the peak for these modes.
    /// Tolerance 1e-10 of the peak.
    #[test]
    fn damping_regimes_match_rk4() {
        let (axles, loads) = (vec![0.0, 2.5, 9.0], vec![1.0e5, 1.4e5, 0.7e5]);
        for zeta in [0.3, 1.0 - 1e-9, 1.0, 1.5] {
            let p = short_span(0.0);
            let mut p = p;
            p.beam.damping_ratio = zeta;
            let r =
                MovingForceResponse::new(&p, &force_train(axles.clone(), loads.clone())).unwrap();
            let (l, v, n) = (p.beam.length, p.vehicle.speed, 5);
            let mb = 0.5 * p.mass_per_length() * l;
            let omega = natural_frequencies(n, l, p.beam.ei, p.mass_per_length());
            let f = |t: f64, j: usize| -> f64 {
                let k = (j + 1) as f64 * PI / l;
                axles
                    .iter()
                    .zip(&loads)
                    .map(|(d, pk)| {
                        let x = v * t - d;
                        if (0.0..=l).contains(&x) {
                            pk * (k * x).sin()
                        } else {
                            0.0
                        }
                    })
                    .sum()
            };
            let deriv = |t: f64, y: [f64; 2], j: usize| {
                [
                    y[1],
                    f(t, j) / mb - 2.0 * zeta * omega[j] * y[1] - omega[j].powi(2) * y[0],
                ]
            };
            let t_end = (l + 9.0) / v + 0.2;
            let mut knots: Vec<f64> = r.boundaries().to_vec();
            knots.push(t_end);
            let mut y = vec![[0.0f64; 2]; n];
            let (mut worst, mut peak) = (0.0f64, 0.0f64);
            for win in knots.windows(2) {
                let steps = ((win[1] - win[0]) * 2e5).ceil().max(1.0) as usize;
                let h = (win[1] - win[0]) / steps as f64;
                for i in 0..steps {
                    let t = win[0] + i as f64 * h;
                    for (j, yj) in y.iter_mut().enumerate() {
                        let add =
                            |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
                        let k1 = deriv(t, *yj, j);
                        let k2 = deriv(t + 0.5 * h, add(*yj, k1, 0.5 * h), j);
                        let k3 = deriv(t + 0.5 * h, add(*yj, k2, 0.5 * h), j);
                        let k4 = deriv(t + h, add(*yj, k3, h), j);
                        for c in 0..2 {
                            yj[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
                        }
                    }
                }
                let exact = at(&r, win[1]);
                for j in 0..n {
                    worst = worst.max((exact[0][j] - y[j][0]).abs());
                    peak = peak.max(exact[0][j].abs());
                }
            }
            println!("ζ = {zeta}: max |q − RK4| / peak = {:.2e}", worst / peak);
            assert!(worst < 1e-10 * peak, "ζ = {zeta}: {:e}", worst / peak);
        }
    }

    /// Per mode, the max over the samples of |q_stepper − q_exact| at the stepper's own grid
    /// points (no interpolation), over the peak of |q_exact| over all modes.
    fn stepper_errors(p: &Params, train: &Train, h: f64, t_end: f64) -> Vec<f64> {
        let mut p = p.clone();
        p.solver.step = h;
        let r = MovingForceResponse::new(&p, train).unwrap();
        let mut sim = TrainSimulation::new(p, train.clone()).unwrap();
        let mut worst = vec![0.0f64; r.modes()];
        let mut peak = 0.0f64;
        let samples = (t_end / 1e-3) as usize;
        for i in 1..=samples {
            sim.advance_to(i as f64 * 1e-3).unwrap();
            let g = sim.state().next;
            let exact = at(&r, g.t);
            for (j, (a, b)) in g.q.iter().zip(&exact[0]).enumerate() {
                worst[j] = worst[j].max((a - b).abs());
                peak = peak.max(b.abs());
            }
        }
        worst.iter().map(|w| w / peak).collect()
    }

    /// The check against the stepper: HSLM-A1 (50 axles of 170 kN) over the 15 m span at
    /// 55.6 m/s, the whole crossing plus 0.5 s of free vibration (7.92 s), against
    /// `TrainSimulation` (generalized-α, ρ∞ = 0.5, tuned modes) at halving steps. The closed
    /// form has no step error, so the difference is the stepper's error, and e(h) = max over
    /// modes and samples / peak must fall as h²: observed orders log₂(e(h)/e(h/2)) within
    /// 1.8 … 2.2.
    ///
    /// ζ = 0.01: h = 2e-4 … 1.25e-5 s, every halving. ζ = 0: the tuned modes keep their phase
    /// but ρ∞ = 0.5's own dissipation, O(h³) per unit time, is left (compensating it would
    /// need negative damping), and nothing else damps the free vibration each axle leaves in
    /// modes 4 and 5 over 7.9 s; until h ≤ 2.5e-5 s that decay outweighs the O(h²) forced
    /// error (the max falls as h^2.4…2.7 there), so the ladder goes on to 6.25e-6 s and the
    /// order is asserted on the last two halvings. Modes 1 and 2 alone: their two error parts
    /// partly cancel on some halvings (orders up to 2.3 seen), so every halving must fall at
    /// least as h^1.8 and the whole ladder on average as h^1.8 … h^2.2.
    #[test]
    fn hslm_a1_matches_the_stepper_at_second_order() {
        let train = hslm();
        for (zeta, steps, asserted) in [
            (0.01, vec![2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5], 0),
            (0.0, vec![2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6], 3),
        ] {
            let p = short_span(zeta);
            let t_end = (p.beam.length + train.length()) / p.vehicle.speed + 0.5;
            let per_mode: Vec<Vec<f64>> = steps
                .iter()
                .map(|&h| stepper_errors(&p, &train, h, t_end))
                .collect();
            let global: Vec<f64> = per_mode.iter().map(max_abs).collect();
            let order = |e: &[f64], k: usize| (e[k] / e[k + 1]).log2();
            let orders: Vec<f64> = (0..steps.len() - 1).map(|k| order(&global, k)).collect();
            println!("ζ = {zeta}:");
            for (k, h) in steps.iter().enumerate() {
                let modes: Vec<String> = per_mode[k].iter().map(|e| format!("{e:.2e}")).collect();
                println!(
                    "  h = {h:e} s: e = {:.3e} (modes: {}){}",
                    global[k],
                    modes.join(" "),
                    orders
                        .get(k)
                        .map_or(String::new(), |o| format!(", order to h/2 {o:.3}"))
                );
            }
            for (k, o) in orders.iter().enumerate().skip(asserted) {
                assert!(
                    (1.8..2.2).contains(o),
                    "ζ = {zeta}, halving {k}: {orders:?}"
                );
            }
            for j in 0..2 {
                let e: Vec<f64> = per_mode.iter().map(|m| m[j]).collect();
                for k in 0..steps.len() - 1 {
                    let o = order(&e, k);
                    assert!(o > 1.8, "ζ = {zeta}, mode {}, halving {k}: {o}", j + 1);
                }
                let last = steps.len() - 1;
                let mean = (e[0] / e[last]).log2() / last as f64;
                assert!(
                    (1.8..2.2).contains(&mean),
                    "ζ = {zeta}, mode {}: mean order {mean}",
                    j + 1
                );
            }
            assert!(global[steps.len() - 1] < 1e-4, "ζ = {zeta}: {global:?}");
        }
    }

    /// modal_at against sample_each at the automatic step over the HSLM-A1 crossing plus 40 s of
    /// free vibration (≈ 6·10⁵ samples, ζ = 0: nothing decays): the propagator is exact, so
    /// only rounding separates them, re-anchored every REANCHOR samples. Tolerance 1e-12 of
    /// each quantity's peak.
    #[test]
    fn sampling_agrees_with_the_closed_form_over_a_long_run() {
        let train = hslm();
        for zeta in [0.0, 0.01] {
            let p = short_span(zeta);
            let r = MovingForceResponse::new(&p, &train).unwrap();
            let h = crate::physics::train::automatic_step(&p, &train);
            let t_end = (p.beam.length + train.length()) / p.vehicle.speed + 40.0;
            let n = r.modes();
            let (mut q, mut qr, mut qa, mut f) =
                (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let mut worst = [0.0f64; 4];
            let mut peak = [0.0f64; 4];
            let mut last = 0.0;
            let rows = r
                .sample_each(t_end, h, |t, sq, sr, sa, sf| {
                    r.modal_at(t, &mut q, &mut qr, &mut qa, &mut f);
                    for (c, (s, e)) in [(sq, &q), (sr, &qr), (sa, &qa), (sf, &f)]
                        .into_iter()
                        .enumerate()
                    {
                        for (a, b) in s.iter().zip(e.iter()) {
                            worst[c] = worst[c].max((a - b).abs());
                            peak[c] = peak[c].max(b.abs());
                        }
                    }
                    last = t;
                    Ok(())
                })
                .unwrap();
            let rel: Vec<f64> = (0..4).map(|c| worst[c] / peak[c]).collect();
            println!(
                "ζ = {zeta}: {rows} samples of h = {h:.3e} s to {t_end:.2} s, drift / peak: \
                 q {:.1e}, q̇ {:.1e}, q̈ {:.1e}, f {:.1e}",
                rel[0], rel[1], rel[2], rel[3]
            );
            assert_eq!(last, t_end);
            assert_eq!(rows, (t_end / h * (1.0 + 1e-12)).floor() as u64 + 2);
            for (c, r) in rel.iter().enumerate() {
                assert!(*r < 1e-12, "ζ = {zeta}, quantity {c}: {r:e}");
            }
        }
    }

    /// At every boundary T: q and q̇ one ulp before T (the previous segment's formula) equal
    /// those at T (the next one's) to 1e-12 of their peaks (an ulp of time moves them by
    /// ~1e-16). q̈ is the equation of motion (f − c·q̇ − k·q)/m_b with c = 2ζωₙm_b,
    /// k = ωₙ²m_b from `natural_frequencies` (1e-12), f is Σₖ Pₖ sin(kₙxₖ) over the axles on
    /// the span (1e-12 of its peak), and q̈ matches the central difference of q̇ over ±1 µs
    /// (truncation (ωδ)²/6 ≤ 2e-7 for ω₅ ≈ 1.1e3 rad/s: tolerance 1e-6 of each mode's peak).
    #[test]
    fn continuity_equation_of_motion_and_finite_differences() {
        let train = hslm();
        let p = short_span(0.01);
        let r = MovingForceResponse::new(&p, &train).unwrap();
        let n = r.modes();
        let (l, v) = (p.beam.length, p.vehicle.speed);
        let mb = 0.5 * p.mass_per_length() * l;
        assert!((r.modal_mass() - mb).abs() <= 1e-15 * mb);
        let omega = natural_frequencies(n, l, p.beam.ei, p.mass_per_length());
        let t_end = (l + train.length()) / v + 1.0;
        let times: Vec<f64> = (0..20000).map(|i| t_end * i as f64 / 20000.0).collect();
        let states: Vec<[Vec<f64>; 4]> = times.iter().map(|&t| at(&r, t)).collect();
        let peak = |c: usize| max_abs(states.iter().flat_map(|s| s[c].iter()));
        let (pq, pr, pf) = (peak(0), peak(1), peak(3));

        assert_eq!(r.boundaries()[0], 0.0);
        assert!(r.boundaries().windows(2).all(|w| w[0] < w[1]));
        assert_eq!(r.boundaries().len(), 2 * train.axle_count());
        for &b in &r.boundaries()[1..] {
            let (before, after) = (at(&r, b.next_down()), at(&r, b));
            for j in 0..n {
                assert!((before[0][j] - after[0][j]).abs() < 1e-12 * pq, "q at {b}");
                assert!((before[1][j] - after[1][j]).abs() < 1e-12 * pr, "q̇ at {b}");
            }
        }

        let offsets = train.axle_offsets();
        let loads = train.static_loads(0.0);
        for (&t, s) in times.iter().zip(&states) {
            for j in 0..n {
                let k = (j + 1) as f64 * PI / l;
                let direct: f64 = offsets
                    .iter()
                    .zip(&loads)
                    .filter(|(d, _)| (0.0..=l).contains(&(v * t - **d)))
                    .map(|(d, pk)| pk * (k * (v * t - d)).sin())
                    .sum();
                assert!((s[3][j] - direct).abs() < 1e-12 * pf, "f at {t}");
                let c = 2.0 * p.beam.damping_ratio * omega[j] * mb;
                let stiff = omega[j] * omega[j] * mb;
                let terms = [s[3][j], -c * s[1][j], -stiff * s[0][j]];
                let eom = terms.iter().sum::<f64>() / mb;
                let scale = terms.iter().map(|x| x.abs()).sum::<f64>() / mb;
                assert!((s[2][j] - eom).abs() <= 1e-12 * scale, "q̈ at {t}");
            }
        }

        let delta = 1e-6;
        let mut worst = 0.0f64;
        let peak_acc: Vec<f64> = (0..n)
            .map(|j| states.iter().fold(0.0f64, |m, s| m.max(s[2][j].abs())))
            .collect();
        for &t in times.iter().skip(1) {
            let (tm, tp) = (t - delta, t + delta);
            if r.boundaries().iter().any(|&b| tm <= b && b <= tp) {
                continue;
            }
            let (a, b, mid) = (at(&r, tp), at(&r, tm), at(&r, t));
            for j in 0..n {
                let fd = (a[1][j] - b[1][j]) / (tp - tm);
                worst = worst.max((fd - mid[2][j]).abs() / peak_acc[j]);
            }
        }
        println!("central difference of q̇ against q̈: max error / peak = {worst:.2e}");
        assert!(worst < 1e-6, "{worst:e}");
    }

    /// Linearity and time invariance: the HSLM-A1 response equals the sum over its 50 axles of
    /// the response to one 1 N force entering at t = 0, scaled by Pₖ and delayed by tₖ
    /// (modal_at is the rest state before 0), to 1e-12 of the peak (ζ = 0.01 and 0).
    #[test]
    fn superposition_of_single_axles() {
        let train = hslm();
        for zeta in [0.01, 0.0] {
            let p = short_span(zeta);
            let whole = MovingForceResponse::new(&p, &train).unwrap();
            let one = MovingForceResponse::new(&p, &force_train(vec![0.0], vec![1.0])).unwrap();
            let v = p.vehicle.speed;
            let offsets = train.axle_offsets();
            let loads = train.static_loads(0.0);
            let t_end = (p.beam.length + train.length()) / v + 1.0;
            let (mut worst, mut peak) = ([0.0f64; 2], [0.0f64; 2]);
            for i in 0..=3000 {
                let t = t_end * i as f64 / 3000.0;
                let total = at(&whole, t);
                let mut sum = [vec![0.0; 5], vec![0.0; 5]];
                for (d, pk) in offsets.iter().zip(&loads) {
                    let s = at(&one, t - d / v);
                    for j in 0..5 {
                        sum[0][j] += pk * s[0][j];
                        sum[1][j] += pk * s[1][j];
                    }
                }
                for c in 0..2 {
                    for j in 0..5 {
                        worst[c] = worst[c].max((total[c][j] - sum[c][j]).abs());
                        peak[c] = peak[c].max(total[c][j].abs());
                    }
                }
            }
            println!(
                "ζ = {zeta}: |train − Σ axles| / peak: q {:.1e}, q̇ {:.1e}",
                worst[0] / peak[0],
                worst[1] / peak[1]
            );
            for c in 0..2 {
                assert!(
                    worst[c] < 1e-12 * peak[c],
                    "ζ = {zeta}: {c} {:e}",
                    worst[c] / peak[c]
                );
            }
        }
    }

    /// Sprung vehicles are refused with the vehicle and its model named; an invalid train with
    /// its own validation message.
    #[test]
    fn refuses_sprung_vehicles() {
        let p = short_span(0.0);
        let e = MovingForceResponse::new(&p, &Train::two_dof(&p)).unwrap_err();
        println!("{e}");
        assert!(e.contains("vehicle 1") && e.contains("two-dof"), "{e}");
        let e =
            MovingForceResponse::new(&p, &Train::builtin("ICE3-Velaro-E").unwrap()).unwrap_err();
        assert!(e.contains("vehicle 1") && e.contains("bogie"), "{e}");
        let mut mixed = force_train(vec![0.0, 3.0], vec![1e5, 1e5]);
        mixed.vehicles.push(VehicleSpec {
            offset: 10.0,
            model: Train::two_dof(&p).vehicles[0].model.clone(),
        });
        let e = MovingForceResponse::new(&p, &mixed).unwrap_err();
        assert!(e.contains("vehicle 2") && e.contains("two-dof"), "{e}");
        let e = MovingForceResponse::new(&p, &force_train(vec![0.0, 3.0], vec![1e5])).unwrap_err();
        assert!(e.contains("vehicle 1") && e.contains("loads"), "{e}");
    }

    /// Edge cases of the sampling grid and of modal_at's time argument.
    #[test]
    fn sampling_grid_and_time_arguments() {
        let p = short_span(0.01);
        let r = MovingForceResponse::new(&p, &force_train(vec![0.0], vec![1e5])).unwrap();
        let mut times = Vec::new();
        let rows = r
            .sample_each(0.0105, 1e-3, |t, _, _, _, _| {
                times.push(t);
                Ok(())
            })
            .unwrap();
        assert_eq!(rows, 12);
        assert_eq!(times[10], 10.0 * 1e-3);
        assert_eq!(times[11], 0.0105);
        assert_eq!(r.sample_each(0.0, 1e-3, |_, _, _, _, _| Ok(())).unwrap(), 1);
        assert!(r.sample_each(1.0, 0.0, |_, _, _, _, _| Ok(())).is_err());
        assert!(r
            .sample_each(f64::NAN, 1e-3, |_, _, _, _, _| Ok(()))
            .is_err());
        let e = r.sample_each(
            1.0,
            1e-3,
            |t, _, _, _, _| if t > 0.5 { Err("stop".into()) } else { Ok(()) },
        );
        assert_eq!(e.unwrap_err(), "stop");
        assert!(at(&r, -1.0).iter().all(|v| v.iter().all(|&x| x == 0.0)));
        assert!(at(&r, 0.0).iter().all(|v| v.iter().all(|&x| x == 0.0)));
        assert!(at(&r, f64::NAN)[0][0].is_nan());
    }
}
