//! The simply supported modal beam alone, loaded by prescribed moving point forces: the
//! physics of `Bridge.fmu`.
//!
//! With w(x,t) = Σ φₙ(x) qₙ(t), φₙ = sin(nπx/L) (see [`super::modes`]), each mode obeys
//!
//!   m_b (q̈ₙ + 2ζωₙ q̇ₙ + ωₙ² qₙ) = Σᵢ Fᵢ(t) φₙ(xᵢ(t)),   m_b = ρAL/2            (eq. 2.17)
//!
//! where load i acts only while 0 ≤ xᵢ ≤ L (off the beam it rests on rigid ground). Between two
//! communication points the inputs are extrapolated to first order from their values and
//! derivatives at the step's start: xᵢ(t) = xᵢ + ẋᵢ(t − t₀), Fᵢ(t) = Fᵢ + Ḟᵢ(t − t₀). Each mode is
//! advanced by generalized-α ([`super::integrator`]); sub-steps end exactly where a load enters
//! or leaves the span, where the modal force has a kink.
//!
//! The rate a wheel at the moving point xᵢ(t) sees is the total derivative
//! d/dt w(xᵢ(t), t) = ∂w/∂t + ẋᵢ·∂w/∂x (`load[i].velocity`); the partial ∂w/∂t is also given.

use super::integrator::GenAlpha;
use super::modes::{natural_frequencies, shapes_and_slopes};
use super::params::{BeamParams, ParamError, SolverParams};
use super::simulation::{SimError, RESOLVED_FREQUENCY, RESOLVED_MODES, STEPS_PER_PERIOD};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest number of moving loads (a train of up to 64 axles; `Bridge.fmu`'s `loads.count`).
pub const MAX_LOADS: usize = 64;

/// One moving load's inputs at the current time and their time derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LoadInput {
    /// Position x [m] along the span (outside [0, L]: on rigid ground).
    pub position: f64,
    /// dx/dt [m/s].
    pub position_rate: f64,
    /// Force F [N], positive downward.
    pub force: f64,
    /// dF/dt [N/s].
    pub force_rate: f64,
}

impl LoadInput {
    /// Whether all four values are finite.
    pub fn is_finite(&self) -> bool {
        [
            self.position,
            self.position_rate,
            self.force,
            self.force_rate,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

impl BeamState {
    /// Makes `self` a copy of `other`, reusing the allocations of `self`.
    pub fn copy_from(&mut self, other: &BeamState) {
        self.t = other.t;
        self.q.clone_from(&other.q);
        self.q_rate.clone_from(&other.q_rate);
        self.q_acc.clone_from(&other.q_acc);
        self.loads.clone_from(&other.loads);
    }

    /// Whether the modal coordinates, rates and accelerations are finite.
    pub fn coordinates_finite(&self) -> bool {
        self.q
            .iter()
            .chain(&self.q_rate)
            .chain(&self.q_acc)
            .all(|v| v.is_finite())
    }
}

/// The beam's response under one load.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadResponse {
    /// w(xᵢ, t) [m] (0 off the beam).
    pub deflection: f64,
    /// d/dt w(xᵢ(t), t) = ∂w/∂t + ẋᵢ ∂w/∂x [m/s] (0 off the beam).
    pub velocity: f64,
    /// ∂w/∂t at xᵢ [m/s].
    pub velocity_partial: f64,
}

/// Everything that evolves in time; plain data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BeamState {
    /// Time [s].
    pub t: f64,
    /// Modal coordinates [m], rates [m/s], (algorithmic) accelerations [m/s²].
    pub q: Vec<f64>,
    pub q_rate: Vec<f64>,
    pub q_acc: Vec<f64>,
    /// The inputs, valid at `t`.
    pub loads: Vec<LoadInput>,
}

/// A modal beam under prescribed moving loads.
#[derive(Clone, Debug)]
pub struct LoadedBeam {
    length: f64,
    ei: f64,
    modal_mass: f64,
    beam_damping: Vec<f64>,
    beam_stiffness: Vec<f64>,
    integrator: GenAlpha,
    max_step: f64,
    state: BeamState,
    phi: Vec<f64>,
    dphi: Vec<f64>,
    /// Modal forces (two buffers, reused: no allocation per step or input change).
    force: Vec<f64>,
    force_before: Vec<f64>,
}

impl LoadedBeam {
    /// A beam at rest with `loads` loads (1…[`MAX_LOADS`]) of zero force.
    pub fn new(
        beam: &BeamParams,
        solver: &SolverParams,
        loads: usize,
    ) -> Result<LoadedBeam, ParamError> {
        if !(1..=MAX_LOADS).contains(&loads) {
            return Err(ParamError::OutOfRange {
                name: "loads.count",
                value: loads.to_string(),
                allowed: format!("[1, {MAX_LOADS}]"),
            });
        }
        let n = beam.modes.max(1) as usize;
        let rho_a = beam.density * beam.area;
        let modal_mass = 0.5 * rho_a * beam.length;
        let omega = natural_frequencies(n, beam.length, beam.ei, rho_a);
        let first = RESOLVED_MODES.min(n);
        let band = (2.0 * PI * RESOLVED_FREQUENCY).max(omega[first - 1]);
        let fastest = omega
            .iter()
            .copied()
            .take_while(|&w| w <= band)
            .last()
            .unwrap_or(omega[0])
            .max(omega[first - 1]);
        let max_step = if solver.step > 0.0 {
            solver.step
        } else {
            2.0 * PI / (STEPS_PER_PERIOD * fastest)
        };
        Ok(LoadedBeam {
            length: beam.length,
            ei: beam.ei,
            modal_mass,
            beam_damping: omega
                .iter()
                .map(|w| 2.0 * beam.damping_ratio * w * modal_mass)
                .collect(),
            beam_stiffness: omega.iter().map(|w| w * w * modal_mass).collect(),
            integrator: GenAlpha::new(solver.rho_infinity),
            max_step,
            state: BeamState {
                t: 0.0,
                q: vec![0.0; n],
                q_rate: vec![0.0; n],
                q_acc: vec![0.0; n],
                loads: vec![LoadInput::default(); loads],
            },
            phi: vec![0.0; n],
            dphi: vec![0.0; n],
            force: vec![0.0; n],
            force_before: vec![0.0; n],
        })
    }

    /// Current time [s].
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// Largest internal step [s].
    pub fn max_step(&self) -> f64 {
        self.max_step
    }

    /// Sets the time origin (before the first step).
    pub fn set_time(&mut self, t: f64) {
        self.state.t = t;
    }

    /// Number of loads.
    pub fn load_count(&self) -> usize {
        self.state.loads.len()
    }

    /// The inputs of load `i`.
    pub fn load(&self, i: usize) -> LoadInput {
        self.state.loads[i]
    }

    /// Sets the inputs of load `i` at the current time. The modal accelerations change by
    /// what the change of the modal force implies, Δa = ΔF·φ/m_b: replacing them by the
    /// consistent ones instead would discard generalized-α's algorithmic acceleration at every
    /// communication point, an error that accumulates as 1/H.
    pub fn set_load(&mut self, i: usize, input: LoadInput) {
        self.change_loads(|loads| loads[i] = input);
    }

    /// Sets the inputs of the first `inputs.len()` loads at once (extra inputs beyond
    /// [`LoadedBeam::load_count`] are ignored), with the same change of the accelerations as
    /// [`LoadedBeam::set_load`] for each: O(N·A) for N modes and A loads, where one
    /// `set_load` per load would be O(N·A²).
    pub fn set_loads(&mut self, inputs: &[LoadInput]) {
        self.change_loads(|loads| {
            for (slot, input) in loads.iter_mut().zip(inputs) {
                *slot = *input;
            }
        });
    }

    /// Applies `change` to the loads' inputs and moves the modal accelerations by the change
    /// of the modal force, Δa = ΔF·φ/m_b (two modal sums, no allocation).
    fn change_loads(&mut self, change: impl FnOnce(&mut [LoadInput])) {
        let (mut before, mut after) = (
            std::mem::take(&mut self.force_before),
            std::mem::take(&mut self.force),
        );
        self.modal_force(0.0, &mut before);
        change(&mut self.state.loads);
        self.modal_force(0.0, &mut after);
        for ((a, f1), f0) in self.state.q_acc.iter_mut().zip(&after).zip(&before) {
            *a += (f1 - f0) / self.modal_mass;
        }
        (self.force_before, self.force) = (before, after);
    }

    /// Whether the state and the loads' inputs are finite (without copying the state).
    pub fn is_finite(&self) -> bool {
        self.state.coordinates_finite() && self.state.loads.iter().all(LoadInput::is_finite)
    }

    /// A copy of the state.
    pub fn state(&self) -> BeamState {
        self.state.clone()
    }

    /// Copies the state into `dst`, reusing its buffers (no allocation once `dst` has the
    /// beam's sizes): the rollback copy a caller keeps across a step.
    pub fn save_into(&self, dst: &mut BeamState) {
        dst.copy_from(&self.state);
    }

    /// Returns to a state saved by [`LoadedBeam::save_into`] of this same beam.
    pub fn restore_saved(&mut self, saved: &BeamState) {
        self.state.copy_from(saved);
    }

    /// Restores a state of a beam with the same parameters.
    pub fn restore(&mut self, s: &BeamState) -> Result<(), SimError> {
        let n = self.phi.len();
        if s.q.len() != n || s.q_rate.len() != n || s.q_acc.len() != n {
            return Err(SimError::StateMismatch(format!("expected {n} modes")));
        }
        if s.loads.len() != self.state.loads.len() || !s.t.is_finite() {
            return Err(SimError::StateMismatch("wrong load count or time".into()));
        }
        self.state = s.clone();
        Ok(())
    }

    fn on_beam(&self, x: f64) -> bool {
        (0.0..=self.length).contains(&x)
    }

    /// Modal force Σᵢ Fᵢ φₙ(xᵢ) into `out`, for the inputs extrapolated by `dt`.
    fn modal_force(&mut self, dt: f64, out: &mut [f64]) {
        out.fill(0.0);
        for load in &self.state.loads {
            let x = load.position + load.position_rate * dt;
            if !self.on_beam(x) {
                continue;
            }
            let f = load.force + load.force_rate * dt;
            shapes_and_slopes(x, self.length, &mut self.phi, &mut self.dphi);
            for (o, p) in out.iter_mut().zip(&self.phi) {
                *o += f * p;
            }
        }
    }

    /// Advances by one communication step `h` [s] with the inputs extrapolated linearly; at
    /// the end the inputs hold their extrapolated values.
    #[allow(clippy::needless_range_loop)]
    pub fn advance(&mut self, h: f64) -> Result<(), SimError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::BadTime { target: h });
        }
        // Pieces end where a load crosses x = 0 or x = L (a fixed array: no allocation).
        let mut cut_buf = [0.0; 2 + 2 * MAX_LOADS];
        cut_buf[1] = h;
        let mut len = 2;
        for load in &self.state.loads {
            if load.position_rate != 0.0 {
                for edge in [0.0, self.length] {
                    let dt = (edge - load.position) / load.position_rate;
                    if dt > 0.0 && dt < h {
                        cut_buf[len] = dt;
                        len += 1;
                    }
                }
            }
        }
        let cuts = &mut cut_buf[..len];
        cuts.sort_by(f64::total_cmp);
        let mut unique = 1;
        for k in 1..cuts.len() {
            if cuts[k] != cuts[unique - 1] {
                cuts[unique] = cuts[k];
                unique += 1;
            }
        }
        let cuts = &cuts[..unique];
        let n = self.phi.len();
        let mut force = std::mem::take(&mut self.force);
        let mut elapsed = 0.0;
        for piece in cuts.windows(2) {
            let length = piece[1] - piece[0];
            // A piece that is the maximum step up to rounding is one sub-step, not two.
            let count = (length / self.max_step * (1.0 - 1e-9)).ceil().max(1.0);
            let sub = length / count;
            for j in 0..count as usize {
                let start = piece[0] + j as f64 * sub;
                let end = if j + 1 == count as usize {
                    piece[1]
                } else {
                    start + sub
                };
                let hs = end - start;
                self.modal_force(start + (1.0 - self.integrator.alpha_f) * hs, &mut force);
                let s = &mut self.state;
                for i in 0..n {
                    (s.q[i], s.q_rate[i], s.q_acc[i]) = self.integrator.step_diagonal(
                        hs,
                        (
                            self.modal_mass,
                            self.beam_damping[i],
                            self.beam_stiffness[i],
                        ),
                        (s.q[i], s.q_rate[i], s.q_acc[i]),
                        force[i],
                    );
                }
                elapsed = end;
            }
        }
        self.force = force;
        let s = &mut self.state;
        s.t += elapsed;
        for load in &mut s.loads {
            load.position += load.position_rate * elapsed;
            load.force += load.force_rate * elapsed;
        }
        if !s.q.iter().chain(&s.q_rate).all(|v| v.is_finite()) {
            return Err(SimError::NonFinite { time: s.t });
        }
        Ok(())
    }

    /// w, ∂w/∂t and ∂w/∂x at x [m].
    pub fn field(&mut self, x: f64) -> (f64, f64, f64) {
        if !self.on_beam(x) {
            return (0.0, 0.0, 0.0);
        }
        shapes_and_slopes(x, self.length, &mut self.phi, &mut self.dphi);
        let s = &self.state;
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        (
            dot(&self.phi, &s.q),
            dot(&self.phi, &s.q_rate),
            dot(&self.dphi, &s.q),
        )
    }

    /// The response under load `i`.
    pub fn load_response(&mut self, i: usize) -> LoadResponse {
        let load = self.state.loads[i];
        let (w, w_t, w_x) = self.field(load.position);
        LoadResponse {
            deflection: w,
            velocity: w_t + load.position_rate * w_x,
            velocity_partial: w_t,
        }
    }

    /// Mid-span deflection [m], acceleration [m/s²] and bending moment −EI·∂²w/∂x² [N·m].
    pub fn mid_span(&self) -> (f64, f64, f64) {
        let s = &self.state;
        let (mut w, mut a, mut m) = (0.0, 0.0, 0.0);
        for i in 0..s.q.len() {
            let n = i as f64 + 1.0;
            let shape = (n * PI / 2.0).sin();
            let kn = n * PI / self.length;
            w += shape * s.q[i];
            a += shape * s.q_acc[i];
            m += self.ei * kn * kn * shape * s.q[i];
        }
        (w, a, m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::Params;

    /// Frýba's closed form for one undamped constant force P at speed v, 0 ≤ t ≤ L/v.
    fn fryba_mid(p: &Params, force: f64, v: f64, t: f64) -> f64 {
        let (l, rho_a) = (p.beam.length, p.mass_per_length());
        (1..=p.beam.modes as usize)
            .map(|n| {
                let omega = (n as f64 * PI / l).powi(2) * (p.beam.ei / rho_a).sqrt();
                let big = n as f64 * PI * v / l;
                let amp = 2.0 * force / (rho_a * l * (omega * omega - big * big));
                (n as f64 * PI / 2.0).sin()
                    * amp
                    * ((big * t).sin() - big / omega * (omega * t).sin())
            })
            .sum()
    }

    #[test]
    fn constant_moving_force_matches_fryba() {
        let p = Params::preset("train-bridge").unwrap();
        let mut solver = p.solver.clone();
        solver.step = 2e-5;
        let mut beam = LoadedBeam::new(&p.beam, &solver, 1).unwrap();
        let (force, v) = (1.0e5, 55.6);
        beam.set_load(
            0,
            LoadInput {
                position: 0.0,
                position_rate: v,
                force,
                force_rate: 0.0,
            },
        );
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        // Communication steps of 1 ms; the load's input is only set once (extrapolated).
        let steps = (p.beam.length / v / 1e-3) as usize;
        for k in 1..=steps {
            beam.advance(1e-3).unwrap();
            let exact = fryba_mid(&p, force, v, k as f64 * 1e-3);
            err = err.max((beam.mid_span().0 - exact).abs());
            scale = scale.max(exact.abs());
        }
        assert!(err / scale < 1e-6, "relative error {:e}", err / scale);
    }

    #[test]
    fn setting_the_same_inputs_again_changes_nothing() {
        let p = Params::preset("hyperloop-tube").unwrap();
        let input = LoadInput {
            position: 0.0,
            position_rate: 277.8,
            force: 4e4,
            force_rate: 0.0,
        };
        let mut once = LoadedBeam::new(&p.beam, &p.solver, 1).unwrap();
        once.set_load(0, input);
        let mut again = once.clone();
        for _ in 0..100 {
            once.advance(1e-3).unwrap();
            again.advance(1e-3).unwrap();
            let same = again.load(0);
            again.set_load(0, same);
        }
        assert_eq!(once.state(), again.state());
    }

    /// Setting 64 loads at once moves the accelerations as setting them one by one does
    /// (the differences of the modal force telescope), up to rounding.
    #[test]
    fn setting_all_loads_at_once_equals_setting_them_one_by_one() {
        let p = Params::preset("train-bridge").unwrap();
        let inputs: Vec<LoadInput> = (0..MAX_LOADS)
            .map(|i| LoadInput {
                position: 1.5 * i as f64 - 3.0,
                position_rate: 55.6,
                force: 1e5 + 1e3 * i as f64,
                force_rate: 0.0,
            })
            .collect();
        let mut once = LoadedBeam::new(&p.beam, &p.solver, MAX_LOADS).unwrap();
        let mut each = once.clone();
        once.set_loads(&inputs);
        for (i, &l) in inputs.iter().enumerate() {
            each.set_load(i, l);
        }
        let (a, b) = (once.state(), each.state());
        assert_eq!(a.loads, b.loads);
        let scale = b.q_acc.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in a.q_acc.iter().zip(&b.q_acc) {
            assert!((x - y).abs() <= 1e-12 * scale, "{x} {y}");
        }
    }

    #[test]
    fn a_load_off_the_beam_does_nothing() {
        let p = Params::preset("train-bridge").unwrap();
        let mut beam = LoadedBeam::new(&p.beam, &p.solver, 2).unwrap();
        let input = LoadInput {
            position: -5.0,
            position_rate: 0.0,
            force: 1e6,
            force_rate: 0.0,
        };
        beam.set_load(0, input);
        beam.set_load(
            1,
            LoadInput {
                position: 200.0,
                ..input
            },
        );
        beam.advance(0.1).unwrap();
        assert_eq!(beam.mid_span(), (0.0, 0.0, 0.0));
        assert_eq!(beam.load_response(0), LoadResponse::default());
    }
}
