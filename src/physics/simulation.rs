//! The coupled vehicle–beam system and its generalized-α stepper.
//!
//! # Equations (thesis ch. 2, SI units, u and w positive downward)
//!
//! Axle a ∈ {1 = rear, 2 = front} sits at x₁ = vt − W, x₂ = vt; its spring end moves with
//! zₐ = u + σₐ(W/2)θ, σ₁ = +1, σ₂ = −1. The relative displacement and the contact force are
//!
//!   sₐ = zₐ − w(xₐ, t),   Qₐ = k·sₐ + c·ṡₐ                                     (eqs. 2.3–2.4)
//!
//! with ṡₐ = żₐ − ∂w/∂t − χ·v·∂w/∂x: χ = 1 (`contact.totalDerivative`, the rate of sₐ itself)
//! or χ = 0 (the thesis' partial derivative). Off the beam (xₐ ∉ [0, L]) the ground is rigid:
//! w = 0 under that axle and the axle does not load the beam. The vehicle obeys
//!
//!   M·ü = M·g − Q₁ − Q₂,   J·θ̈ = (W/2)(Q₂ − Q₁)                                 (eqs. 2.1–2.2)
//!
//! and the beam, with w = Σ φₙ(x) qₙ (see [`super::modes`]),
//!
//!   m_b (q̈ₙ + 2ζωₙ q̇ₙ + ωₙ² qₙ) = Σₐ Qₐ φₙ(xₐ),   m_b = ρAL/2                  (eq. 2.17)
//!
//! Stacking y = (q₁…q_N, u, θ) gives M ÿ + C(t) ẏ + K(t) y = F with a diagonal mass M, diagonal
//! modal C_b, K_b, and per axle a rank-one contact term: with gₐ = (−φ(xₐ), 1, σₐW/2) and
//! eₐ = (−χ·v·φ′(xₐ), 0, 0), Qₐ = k gₐ·y + c (gₐ·ẏ + eₐ·y) and the generalized contact force
//! is −Σₐ gₐ Qₐ.
//!
//! # Integrator
//!
//! This is the one-vehicle case of [`super::train`]: a [`Simulation`] is a
//! [`TrainSimulation`] of [`Train::two_dof`] (the front axle is the train's leading axle, Q2),
//! so one generalized-α stepper (Chung & Hulbert 1993) serves the thesis' car and every train.
//! The coefficients are taken at t_{n+1−α_f}; each step solves S·a_{n+1} = r with
//! S = D + Σₐ gₐ rₐᵀ (D the beam's diagonal and the vehicle's block), which
//! Sherman–Morrison–Woodbury reduces to a 2×2 solve and O(N) work. The scheme is second order
//! for every ρ∞ ∈ [0, 1]; for ρ∞ < 1 modes with ωh ≫ 1 are driven to their quasi-static
//! response (their homogeneous part is multiplied by −ρ∞ each step) instead of ringing, so the
//! step only has to resolve the vehicle, the lowest modes and the load's travel. Steps end
//! exactly at the times an axle enters or leaves the beam; there the acceleration is made
//! consistent again because the contact configuration changes. Between grid points outputs are
//! cubic Hermite interpolants, so they do not depend on the times at which they are asked for.

use super::params::{ParamError, Params};
use super::train::{automatic_step, Train, TrainSetupError, TrainSimulation, TrainState};
use serde::Serialize;
use std::fmt;

/// Automatic step of the halves (Bridge, Vehicle2DOF) and of the coupled stepper below ρ∞ = 0.8:
/// this many steps per period of the fastest resolved motion (the coupled stepper's at ρ∞ ≥ 0.8:
/// [`super::train::TUNED_STEPS_PER_PERIOD`]).
pub const STEPS_PER_PERIOD: f64 = 200.0;

/// Modes resolved in time by the automatic step (the rest respond quasi-statically).
pub const RESOLVED_MODES: usize = 3;

/// Rear axle index (force Q1, position vt − W).
pub const REAR: usize = 0;
/// Front axle index (force Q2, position vt).
pub const FRONT: usize = 1;

/// Everything that evolves in time: the train stepper's state (vehicle DOFs u, θ);
/// serializable, and a restored state continues bit for bit.
pub type State = TrainState;

/// Outputs at the current time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Outputs {
    /// Time [s].
    pub time: f64,
    /// Rear axle contact force Q1 [N] (compression positive).
    pub q1: f64,
    /// Front axle contact force Q2 [N].
    pub q2: f64,
    /// Mid-span deflection w(L/2) [m], positive downward.
    pub w_mid: f64,
    /// ∂w/∂t at mid-span [m/s].
    pub w_mid_rate: f64,
    /// ∂²w/∂t² at mid-span [m/s²].
    pub a_mid: f64,
    /// Mid-span bending moment −EI·∂²w/∂x² [N·m] (sagging positive).
    pub m_mid: f64,
    /// Mid-span shear force −EI·∂³w/∂x³ [N].
    pub shear_mid: f64,
    /// Vehicle vertical displacement u [m], positive downward.
    pub u: f64,
    /// du/dt [m/s].
    pub u_rate: f64,
    /// Vehicle pitch θ [rad].
    pub theta: f64,
    /// dθ/dt [rad/s].
    pub theta_rate: f64,
    /// Front axle position vt [m].
    pub x_front: f64,
    /// Rear axle position vt − W [m].
    pub x_rear: f64,
}

/// Beam response at one section.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Section {
    /// w [m].
    pub w: f64,
    /// ∂w/∂t [m/s].
    pub w_rate: f64,
    /// ∂²w/∂t² [m/s²].
    pub w_acc: f64,
    /// Bending moment −EI·∂²w/∂x² [N·m].
    pub moment: f64,
    /// Shear force −EI·∂³w/∂x³ [N].
    pub shear: f64,
}

/// Why a simulation could not proceed.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// The requested time lies before the current time.
    Backwards { time: f64, target: f64 },
    /// The requested time is not finite.
    BadTime { target: f64 },
    /// The solution became non-finite (should not happen for valid parameters).
    NonFinite { time: f64 },
    /// A state that does not belong to this model (wrong number of modes, bad segment).
    StateMismatch(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Backwards { time, target } => {
                write!(
                    f,
                    "cannot go back in time from t = {time} s to t = {target} s"
                )
            }
            SimError::BadTime { target } => write!(f, "requested time {target} is not finite"),
            SimError::NonFinite { time } => {
                write!(f, "the solution became non-finite at t = {time} s")
            }
            SimError::StateMismatch(m) => write!(f, "state does not fit this model: {m}"),
        }
    }
}

impl std::error::Error for SimError {}

/// The step that resolves what varies: the vehicle's bounce and pitch on its suspension over
/// rigid rails (the stiffest the contact gets: at the supports and off the beam; a stiff
/// suspension rings there after the kink of the entry and exit), the beam modes up to
/// [`RESOLVED_FREQUENCY`] (and at least the first [`RESOLVED_MODES`]), and the load's travel
/// over their half-waves. Higher modes respond quasi-statically and do not limit it, except
/// that the load may not pass more than a quarter wave of the highest mode in one step.
pub fn automatic_step_for(p: &Params) -> f64 {
    automatic_step(p, &Train::two_dof(p))
}

/// Modes up to this frequency are resolved in time (the EN 1990 A2 band for deck
/// accelerations is max(30 Hz, 1.5·f1, f3)) [Hz].
pub const RESOLVED_FREQUENCY: f64 = 30.0;

/// A running simulation of the coupled system: the train stepper with the parameters' car.
#[derive(Clone, Debug)]
pub struct Simulation {
    inner: TrainSimulation,
}

/// Index of the rear axle (Q1, at vt − W) in the train's axle order (front first).
pub(crate) const REAR_AXLE: usize = 1;
/// Index of the front axle (Q2, at vt).
pub(crate) const FRONT_AXLE: usize = 0;

impl Simulation {
    /// Validates the parameters and sets up t = 0: the front axle at x = 0, the vehicle in
    /// static equilibrium on rigid ground (u = Mg/(2k), θ = 0), the beam at rest.
    pub fn new(params: Params) -> Result<Simulation, ParamError> {
        // TrainSimulation validates the parameters first, then the car built from them.
        let train = Train::two_dof(&params);
        let inner = TrainSimulation::new(params, train).map_err(|e| match e {
            TrainSetupError::Params(e) => e,
            // The car's values are the parameters' own, valid once the parameters are.
            TrainSetupError::Train(e) => ParamError::OutOfRange {
                name: e.key,
                value: String::new(),
                allowed: e.message,
            },
        })?;
        Ok(Simulation { inner })
    }

    /// The parameters this simulation runs with.
    pub fn params(&self) -> &Params {
        self.inner.params()
    }

    /// The train stepper underneath (the one-vehicle train of [`Train::two_dof`]).
    pub fn train_simulation(&self) -> &TrainSimulation {
        &self.inner
    }

    /// The train stepper underneath, taken out.
    pub fn into_train_simulation(self) -> TrainSimulation {
        self.inner
    }

    /// Current output time [s].
    pub fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Internal integration step h [s].
    pub fn step_size(&self) -> f64 {
        self.inner.step_size()
    }

    /// Integrates so that the outputs refer to time `target` [s] (≥ the current time).
    pub fn advance_to(&mut self, target: f64) -> Result<(), SimError> {
        self.inner.advance_to(target)
    }

    /// Back to t = 0 with the same parameters.
    pub fn reset(&mut self) {
        self.inner.reset()
    }

    /// A copy of the current state.
    pub fn state(&self) -> State {
        self.inner.state()
    }

    /// Continues from a state obtained from [`Simulation::state`] of a simulation with the
    /// same parameters.
    pub fn restore(&mut self, state: &State) -> Result<(), SimError> {
        self.inner.restore(state)
    }

    /// All outputs at the current time (no allocation).
    pub fn outputs(&self) -> Outputs {
        let (mut forces, mut x, mut body_acc) = ([0.0; 2], [0.0; 2], [0.0; 1]);
        let e = self.inner.evaluate_outputs(
            0.5 * self.params().beam.length,
            &mut forces,
            &mut x,
            &mut body_acc,
        );
        let (u, u_rate) = self.inner.vehicle_dof(0);
        let (theta, theta_rate) = self.inner.vehicle_dof(1);
        Outputs {
            time: self.time(),
            q1: forces[REAR_AXLE],
            q2: forces[FRONT_AXLE],
            w_mid: e.section.w,
            w_mid_rate: e.section.w_rate,
            a_mid: e.section.w_acc,
            m_mid: e.section.moment,
            shear_mid: e.section.shear,
            u,
            u_rate,
            theta,
            theta_rate,
            x_front: x[FRONT_AXLE],
            x_rear: x[REAR_AXLE],
        }
    }

    /// Beam response at section x ∈ [0, L] [m] at the current time.
    pub fn section(&self, x: f64) -> Section {
        self.evaluate(x).section
    }

    /// Mechanical energy at the current time [J]: beam kinetic + strain energy, vehicle
    /// kinetic energy, gravity potential −M·g·u and the springs' energy ½k·Σsₐ².
    pub fn energy(&self) -> f64 {
        self.evaluate(0.0).energy
    }

    /// Power fed into the system by whatever keeps v constant, −v·Σₐ Qₐ·∂w/∂x(xₐ) [W]; with
    /// c = ζ = 0 and the total derivative, dE/dt equals it exactly (docs/model.md).
    pub fn power_input(&self) -> f64 {
        self.evaluate(0.0).power_input
    }

    fn evaluate(&self, x: f64) -> super::train::Evaluation {
        let (mut forces, mut positions, mut body_acc) = ([0.0; 2], [0.0; 2], [0.0; 1]);
        self.inner
            .evaluate(x, &mut forces, &mut positions, &mut body_acc)
    }
}

/// Cubic Hermite basis on one grid interval (shared with [`super::train`]).
pub(super) struct Hermite {
    h00: f64,
    h10: f64,
    h01: f64,
    h11: f64,
    d00: f64,
    d10: f64,
    d01: f64,
    d11: f64,
}

impl Hermite {
    pub(super) fn new(tau: f64, span: f64) -> Hermite {
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let inv = if span > 0.0 { 1.0 / span } else { 0.0 };
        Hermite {
            h00: 2.0 * t3 - 3.0 * t2 + 1.0,
            h10: (t3 - 2.0 * t2 + tau) * span,
            h01: -2.0 * t3 + 3.0 * t2,
            h11: (t3 - t2) * span,
            d00: (6.0 * t2 - 6.0 * tau) * inv,
            d10: 3.0 * t2 - 4.0 * tau + 1.0,
            d01: (-6.0 * t2 + 6.0 * tau) * inv,
            d11: 3.0 * t2 - 2.0 * tau,
        }
    }
    pub(super) fn value(&self, y0: f64, v0: f64, y1: f64, v1: f64) -> f64 {
        self.h00 * y0 + self.h10 * v0 + self.h01 * y1 + self.h11 * v1
    }
    pub(super) fn rate(&self, y0: f64, v0: f64, y1: f64, v1: f64) -> f64 {
        self.d00 * y0 + self.d10 * v0 + self.d01 * y1 + self.d11 * v1
    }
}

/// The size of a run, estimated before it starts (see [`Simulation::run_size`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSize {
    /// Internal steps of h [s] each (an upper bound: +4 for the steps split where an axle
    /// enters or leaves the beam).
    pub steps: f64,
    /// Output rows, one per output interval plus the first and the last [-].
    pub rows: f64,
    /// Work units: internal steps × (modes + 2), the cost measure the FMU's per-call limit
    /// uses (each step is O(N + 2)) [-].
    pub work: f64,
}

impl Simulation {
    /// What integrating from the current time to `target` [s] and sampling it every
    /// `interval` [s] costs. Computed in f64, so absurd times give large numbers, not overflow.
    pub fn run_size(&self, target: f64, interval: f64) -> RunSize {
        let span = (target - self.time()).max(0.0);
        let steps = (span / self.step_size()).ceil() + 4.0;
        let rows = (span / interval * (1.0 + 1e-12)).floor() + 2.0;
        RunSize {
            steps,
            rows,
            work: steps * (self.params().beam.modes as f64 + 2.0),
        }
    }
}

pub(crate) fn check_run_times(t_end: f64, interval: f64) -> Result<(), String> {
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(format!("end time must be positive and finite, got {t_end}"));
    }
    if !(interval.is_finite() && interval > 0.0) {
        return Err(format!(
            "output interval must be positive and finite, got {interval}"
        ));
    }
    Ok(())
}

/// Runs a simulation from 0 to `t_end` [s] and hands the outputs every `interval` [s] (times
/// i·interval, computed without accumulating rounding, plus `t_end` itself) to `sink` as soon
/// as they are computed, so memory does not depend on the run length. Returns the number of
/// rows; stops at the first error of the simulation or of `sink`.
pub fn simulate_each(
    params: &Params,
    t_end: f64,
    interval: f64,
    mut sink: impl FnMut(&Outputs) -> Result<(), String>,
) -> Result<u64, String> {
    check_run_times(t_end, interval)?;
    let mut sim = Simulation::new(params.clone()).map_err(|e| e.to_string())?;
    let count = (t_end / interval * (1.0 + 1e-12)).floor() as u64;
    sink(&sim.outputs())?;
    let mut rows = 1;
    for i in 1..=count {
        let t = (i as f64 * interval).min(t_end);
        sim.advance_to(t).map_err(|e| e.to_string())?;
        sink(&sim.outputs())?;
        rows += 1;
    }
    if sim.time() < t_end {
        sim.advance_to(t_end).map_err(|e| e.to_string())?;
        sink(&sim.outputs())?;
        rows += 1;
    }
    Ok(rows)
}

/// Runs a simulation from 0 to `t_end` and returns the outputs every `interval` seconds
/// (times i·interval, computed without accumulating rounding, plus `t_end` itself); the rows
/// of [`simulate_each`], collected.
pub fn simulate(params: &Params, t_end: f64, interval: f64) -> Result<Vec<Outputs>, String> {
    check_run_times(t_end, interval)?;
    let count = (t_end / interval * (1.0 + 1e-12)).floor() as usize;
    // Capped: the rows are pushed anyway, and a huge count must not be one allocation.
    let mut out = Vec::with_capacity(count.saturating_add(2).min(1 << 20));
    simulate_each(params, t_end, interval, |o| {
        out.push(*o);
        Ok(())
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_size_bounds_what_simulate_does() {
        let p = Params::preset("train-bridge").unwrap();
        let sim = Simulation::new(p.clone()).unwrap();
        let size = sim.run_size(0.5, 0.01);
        let rows = simulate(&p, 0.5, 0.01).unwrap();
        assert_eq!(rows.len(), 51);
        assert_eq!(size.rows, 52.0);
        assert_eq!(size.steps, (0.5 / sim.step_size()).ceil() + 4.0);
        assert_eq!(size.work, size.steps * 7.0);
        let mut streamed = Vec::new();
        let n = simulate_each(&p, 0.5, 0.01, |o| {
            streamed.push(*o);
            Ok(())
        })
        .unwrap();
        assert_eq!((n, streamed), (51, rows));
        // Absurd requests give huge numbers, not a panic.
        assert!(sim.run_size(1e300, 1e-300).rows > 1e300);
    }

    #[test]
    fn restore_refuses_a_state_off_the_grid() {
        let p = Params::preset("train-bridge").unwrap();
        let mut sim = Simulation::new(p).unwrap();
        sim.advance_to(0.5).unwrap();
        let good = sim.state();
        let mut bad = good.clone();
        bad.step_in_segment = u64::MAX;
        assert!(matches!(sim.restore(&bad), Err(SimError::StateMismatch(_))));
        bad = good.clone();
        bad.next.t += 1e-9;
        assert!(sim.restore(&bad).is_err());
        for segment in [99, usize::MAX] {
            bad = good.clone();
            bad.segment = segment;
            assert!(sim.restore(&bad).is_err());
        }
        sim.restore(&good).unwrap();
        sim.advance_to(1.0).unwrap();
        assert!(sim.outputs().w_mid.is_finite());
    }

    #[test]
    fn restored_state_continues_bit_for_bit() {
        let p = Params::preset("hyperloop-tube").unwrap();
        let mut a = Simulation::new(p.clone()).unwrap();
        a.advance_to(0.07).unwrap();
        let saved = a.state();
        a.advance_to(0.3).unwrap();
        let mut b = Simulation::new(p).unwrap();
        b.restore(&saved).unwrap();
        b.advance_to(0.3).unwrap();
        assert_eq!(a.outputs(), b.outputs());
    }

    #[test]
    fn restored_state_continues_bit_for_bit_from_inside_a_phase_block() {
        let p = Params::preset("train-bridge").unwrap();
        let mut a = Simulation::new(p.clone()).unwrap();
        let h = a.step_size();
        a.advance_to(37.5 * h).unwrap();
        let saved = a.state();
        assert_ne!(saved.step_in_segment % super::super::train::PHASE_BLOCK, 0);
        a.advance_to(0.5).unwrap();
        // b has run elsewhere first, so its cache holds another step.
        let mut b = Simulation::new(p).unwrap();
        b.advance_to(0.9).unwrap();
        b.restore(&saved).unwrap();
        b.advance_to(0.5).unwrap();
        assert_eq!(a.outputs(), b.outputs());
    }
}
