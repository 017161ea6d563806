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
//! Generalized-α (Chung & Hulbert 1993) on the whole coupled system, with the time-dependent
//! coefficients taken at t_{n+1−α_f}. Each step solves S·a_{n+1} = r with
//! S = D + Σₐ gₐ rₐᵀ, D diagonal, so Sherman–Morrison–Woodbury reduces it to a 2×2 solve and
//! O(N) work. The scheme is second order for every ρ∞ ∈ [0, 1]; for ρ∞ < 1 modes with ωh ≫ 1
//! are driven to their quasi-static response (their homogeneous part is multiplied by −ρ∞ each
//! step) instead of ringing, so the step only has to resolve the vehicle, the lowest modes and
//! the load's travel. Steps end exactly at the times an axle enters or leaves the beam; there
//! the acceleration is made consistent again because the contact configuration changes.
//! Between grid points outputs are cubic Hermite interpolants, so they do not depend on the
//! times at which they are asked for.

use super::integrator::GenAlpha;
use super::modes::{natural_frequencies, shapes_and_slopes, shapes_and_slopes_pair};
use super::params::{ParamError, Params};
use super::vehicle::suspension_frequencies;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

/// Automatic step: this many steps per period of the fastest resolved motion.
pub const STEPS_PER_PERIOD: f64 = 200.0;

/// Regular steps between two direct evaluations of the contact phase (see
/// `Simulation::regular_phase`).
const PHASE_BLOCK: u64 = 16;

/// Modes resolved in time by the automatic step (the rest respond quasi-statically).
pub const RESOLVED_MODES: usize = 3;

/// Rear axle index (force Q1, position vt − W).
pub const REAR: usize = 0;
/// Front axle index (force Q2, position vt).
pub const FRONT: usize = 1;
const SIGMA: [f64; 2] = [1.0, -1.0];

/// The state at one point of the integration grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// Time [s].
    pub t: f64,
    /// Modal coordinates qₙ [m], their rates [m/s] and (algorithmic) accelerations [m/s²].
    pub q: Vec<f64>,
    pub q_rate: Vec<f64>,
    pub q_acc: Vec<f64>,
    /// Vehicle (u [m], θ [rad]), rates and (algorithmic) accelerations.
    pub body: [f64; 2],
    pub body_rate: [f64; 2],
    pub body_acc: [f64; 2],
}

/// Everything that evolves in time; plain data, cloneable and serializable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Time at which outputs are reported [s]; `prev.t ≤ time ≤ next.t`.
    pub time: f64,
    /// Index of the contact segment `next` belongs to.
    pub segment: usize,
    /// Number of steps taken inside that segment to reach `next`.
    pub step_in_segment: u64,
    pub prev: GridPoint,
    pub next: GridPoint,
}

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

/// Constants derived once from the parameters.
#[derive(Clone, Debug)]
struct Model {
    n: usize,
    length: f64,
    ei: f64,
    speed: f64,
    wheelbase: f64,
    mass: f64,
    inertia: f64,
    stiffness: f64,
    damping: f64,
    gravity: f64,
    /// χ: 1 for the total derivative, 0 for the partial one.
    chi: f64,
    modal_mass: f64,
    omega: Vec<f64>,
    /// 2ζωₙ m_b [N·s/m].
    beam_damping: Vec<f64>,
    /// ωₙ² m_b [N/m].
    beam_stiffness: Vec<f64>,
    /// Internal step h [s].
    step: f64,
    /// (sin, cos) of πW/L.
    wheelbase_phase: (f64, f64),
    /// sin, cos of the front axle's phase advance over one nominal step, πv·h/L.
    step_phase: (f64, f64),
    /// Segment boundaries: 0, the entry/exit times in order, +∞.
    boundaries: Vec<f64>,
    /// Which axles are on the beam in each segment.
    on_beam: Vec<[bool; 2]>,
    alpha_m: f64,
    alpha_f: f64,
    gamma: f64,
    beta: f64,
}

impl Model {
    fn new(p: &Params) -> Model {
        let n = p.beam.modes as usize;
        let rho_a = p.mass_per_length();
        let length = p.beam.length;
        let modal_mass = 0.5 * rho_a * length;
        let omega = natural_frequencies(n, length, p.beam.ei, rho_a);
        let zeta = p.beam.damping_ratio;
        let beam_damping = omega.iter().map(|w| 2.0 * zeta * w * modal_mass).collect();
        let beam_stiffness = omega.iter().map(|w| w * w * modal_mass).collect();
        let v = p.vehicle.speed;
        let wb = p.vehicle.wheelbase;

        let mut events = vec![wb / v, length / v, (length + wb) / v];
        events.sort_by(f64::total_cmp);
        let mut boundaries = vec![0.0];
        for e in events {
            if e > *boundaries.last().unwrap_or(&0.0) {
                boundaries.push(e);
            }
        }
        boundaries.push(f64::INFINITY);
        let on_beam = boundaries
            .windows(2)
            .map(|seg| {
                let mid = if seg[1].is_finite() {
                    0.5 * (seg[0] + seg[1])
                } else {
                    seg[0] + 1.0
                };
                let x = [v * mid - wb, v * mid];
                [0.0 < x[0] && x[0] < length, 0.0 < x[1] && x[1] < length]
            })
            .collect();

        let GenAlpha {
            alpha_m,
            alpha_f,
            gamma,
            beta,
        } = GenAlpha::new(p.solver.rho_infinity);

        let step = if p.solver.step > 0.0 {
            p.solver.step
        } else {
            automatic_step(p, &omega)
        };

        Model {
            n,
            length,
            ei: p.beam.ei,
            speed: v,
            wheelbase: wb,
            mass: p.vehicle.mass,
            inertia: p.vehicle.inertia,
            stiffness: p.vehicle.stiffness,
            damping: p.vehicle.damping,
            gravity: p.gravity,
            chi: if p.contact.total_derivative { 1.0 } else { 0.0 },
            modal_mass,
            omega,
            beam_damping,
            beam_stiffness,
            step,
            wheelbase_phase: (PI * wb / length).sin_cos(),
            step_phase: (PI / length * v * step).sin_cos(),
            boundaries,
            on_beam,
            alpha_m,
            alpha_f,
            gamma,
            beta,
        }
    }

    /// Axle positions (rear, front) at time t [m].
    fn axle_positions(&self, t: f64) -> [f64; 2] {
        [self.speed * t - self.wheelbase, self.speed * t]
    }

    /// zₐ = u + σₐ(W/2)θ for both axles.
    fn spring_tops(&self, body: [f64; 2]) -> [f64; 2] {
        let half = 0.5 * self.wheelbase;
        [body[0] + half * body[1], body[0] - half * body[1]]
    }
}

/// The step that resolves what varies: the vehicle's bounce and pitch on its suspension over
/// rigid rails (the stiffest the contact gets: at the supports and off the beam; a stiff
/// suspension rings there after the kink of the entry and exit), the beam modes up to
/// [`RESOLVED_FREQUENCY`] (and at least the first [`RESOLVED_MODES`]), and the load's travel
/// over their half-waves. Higher modes respond quasi-statically and do not limit it, except
/// that the load may not pass more than a quarter wave of the highest mode in one step.
pub fn automatic_step_for(p: &Params) -> f64 {
    let rho_a = p.mass_per_length();
    let omega = natural_frequencies(
        p.beam.modes.max(1) as usize,
        p.beam.length,
        p.beam.ei,
        rho_a,
    );
    automatic_step(p, &omega)
}

/// Modes up to this frequency are resolved in time (the EN 1990 A2 band for deck
/// accelerations is max(30 Hz, 1.5·f1, f3)) [Hz].
pub const RESOLVED_FREQUENCY: f64 = 30.0;

fn automatic_step(p: &Params, omega: &[f64]) -> f64 {
    let (bounce, pitch) = suspension_frequencies(p);
    let first = RESOLVED_MODES.min(omega.len());
    let band = (2.0 * PI * RESOLVED_FREQUENCY).max(omega[first - 1]);
    let resolved = omega.iter().take_while(|&&w| w <= band).count().max(first);
    let beam = omega[resolved - 1];
    let travel = resolved as f64 * PI * p.vehicle.speed / p.beam.length;
    let fastest = bounce.max(pitch).max(beam).max(travel);
    // Per step the load passes at most a quarter wave of the highest mode, L/(2N): its modal
    // force then stays below half the step's Nyquist frequency π/h, to which the discrete
    // frequency of an unresolved mode tends. Otherwise that mode is driven at resonance
    // (measured with ρ∞ = 1, N = 645, v = 799 m/s: energy error growing as t², 1.5e-2 of E*).
    let quarter_wave = p.beam.length / (2.0 * omega.len() as f64 * p.vehicle.speed);
    (2.0 * PI / (STEPS_PER_PERIOD * fastest)).min(quarter_wave)
}

/// Scratch space reused by every step (not part of the state).
#[derive(Clone, Debug)]
struct Workspace {
    phi: [Vec<f64>; 2],
    dphi: [Vec<f64>; 2],
    rhs: Vec<f64>,
    /// 1/Dᵢ for the step `dinv_step`.
    dinv: Vec<f64>,
    dinv_step: f64,
    /// The front axle's phase (sin, cos) at regular step `j` of `segment`, last computed.
    phase: Option<(usize, u64, f64, f64)>,
}

impl Workspace {
    fn new(n: usize) -> Workspace {
        Workspace {
            phi: [vec![0.0; n], vec![0.0; n]],
            dphi: [vec![0.0; n], vec![0.0; n]],
            rhs: vec![0.0; n],
            dinv: vec![0.0; n],
            dinv_step: f64::NAN,
            phase: None,
        }
    }
}

/// A running simulation of the coupled system.
#[derive(Clone, Debug)]
pub struct Simulation {
    params: Params,
    model: Model,
    state: State,
    work: Workspace,
}

impl Simulation {
    /// Validates the parameters and sets up t = 0: the front axle at x = 0, the vehicle in
    /// static equilibrium on rigid ground (u = Mg/(2k), θ = 0), the beam at rest.
    pub fn new(params: Params) -> Result<Simulation, ParamError> {
        params.validate()?;
        let model = Model::new(&params);
        let work = Workspace::new(model.n);
        let mut sim = Simulation {
            state: initial_state(&model),
            params,
            model,
            work,
        };
        sim.make_acceleration_consistent();
        sim.state.prev = sim.state.next.clone();
        Ok(sim)
    }

    /// The parameters this simulation runs with.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Current output time [s].
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Internal integration step h [s].
    pub fn step_size(&self) -> f64 {
        self.model.step
    }

    /// Integrates so that the outputs refer to time `target` [s] (≥ the current time).
    pub fn advance_to(&mut self, target: f64) -> Result<(), SimError> {
        if !target.is_finite() {
            return Err(SimError::BadTime { target });
        }
        if target < self.state.time {
            return Err(SimError::Backwards {
                time: self.state.time,
                target,
            });
        }
        while self.state.next.t < target {
            self.take_step()?;
        }
        self.state.time = target;
        Ok(())
    }

    /// Back to t = 0 with the same parameters.
    pub fn reset(&mut self) {
        self.state = initial_state(&self.model);
        self.make_acceleration_consistent();
        self.state.prev = self.state.next.clone();
    }

    /// A copy of the current state.
    pub fn state(&self) -> State {
        self.state.clone()
    }

    /// Continues from a state obtained from [`Simulation::state`] of a simulation with the
    /// same parameters.
    pub fn restore(&mut self, state: &State) -> Result<(), SimError> {
        let n = self.model.n;
        let ok_len = |g: &GridPoint| g.q.len() == n && g.q_rate.len() == n && g.q_acc.len() == n;
        if !ok_len(&state.prev) || !ok_len(&state.next) {
            return Err(SimError::StateMismatch(format!(
                "expected {n} modes, got {}",
                state.next.q.len()
            )));
        }
        // (`segment + 1` could overflow for a corrupted state.)
        if state.segment >= self.model.on_beam.len() {
            return Err(SimError::StateMismatch(format!(
                "segment {} out of range",
                state.segment
            )));
        }
        let times_ok = state.prev.t.is_finite()
            && state.next.t.is_finite()
            && state.prev.t <= state.time
            && state.time <= state.next.t;
        if !times_ok {
            return Err(SimError::StateMismatch(format!(
                "inconsistent times: prev {} time {} next {}",
                state.prev.t, state.time, state.next.t
            )));
        }
        let (start, end) = (
            self.model.boundaries[state.segment],
            self.model.boundaries[state.segment + 1],
        );
        let j = state.step_in_segment;
        let expected = if j == 0 {
            start
        } else {
            self.grid_time(start, end, j)
        };
        // States come from `state()`, which stores grid times computed exactly this way.
        if !(expected == state.next.t && state.prev.t <= state.next.t) {
            return Err(SimError::StateMismatch(format!(
                "grid point {j} of segment {} should be at t = {expected}, not {}",
                state.segment, state.next.t
            )));
        }
        self.state = state.clone();
        Ok(())
    }

    /// Time of grid point `j ≥ 1` of the segment [start, end]: start + j·h (no accumulated
    /// rounding), or the segment's end, which also absorbs a sliver shorter than 1e-6·h.
    fn grid_time(&self, start: f64, end: f64, j: u64) -> f64 {
        let h = self.model.step;
        let t = start + j as f64 * h;
        if t >= end - 1e-6 * h {
            end
        } else {
            t
        }
    }

    /// All outputs at the current time.
    pub fn outputs(&self) -> Outputs {
        let (snap, mid) = self.evaluate(0.5 * self.model.length);
        let x = self.model.axle_positions(self.state.time);
        Outputs {
            time: self.state.time,
            q1: snap.forces[REAR],
            q2: snap.forces[FRONT],
            w_mid: mid.w,
            w_mid_rate: mid.w_rate,
            a_mid: mid.w_acc,
            m_mid: mid.moment,
            shear_mid: mid.shear,
            u: snap.body[0],
            u_rate: snap.body_rate[0],
            theta: snap.body[1],
            theta_rate: snap.body_rate[1],
            x_front: x[FRONT],
            x_rear: x[REAR],
        }
    }

    /// Beam response at section x ∈ [0, L] [m] at the current time.
    pub fn section(&self, x: f64) -> Section {
        self.evaluate(x).1
    }

    /// Mechanical energy at the current time [J]: beam kinetic + strain energy, vehicle
    /// kinetic energy, gravity potential −M·g·u and the springs' energy ½k·Σsₐ².
    pub fn energy(&self) -> f64 {
        self.evaluate(0.0).0.energy
    }

    /// Power fed into the system by whatever keeps v constant, −v·Σₐ Qₐ·∂w/∂x(xₐ) [W]; with
    /// c = ζ = 0 and the total derivative, dE/dt equals it exactly (docs/model.md).
    pub fn power_input(&self) -> f64 {
        self.evaluate(0.0).0.power_input
    }

    fn segment_status(&self, segment: usize) -> [bool; 2] {
        self.model.on_beam[segment]
    }

    /// Replaces `next`'s accelerations by the ones the equations of motion give for its
    /// displacements and rates in the current segment (start, and after entry/exit).
    fn make_acceleration_consistent(&mut self) {
        let m = &self.model;
        let on = m.on_beam[self.state.segment];
        let g = &mut self.state.next;
        let x = m.axle_positions(g.t);
        let tops = m.spring_tops(g.body);
        let tops_rate = m.spring_tops(g.body_rate);
        let mut forces = [0.0; 2];
        for a in 0..2 {
            let (mut w, mut w_rate) = (0.0, 0.0);
            if on[a] {
                shapes_and_slopes(
                    x[a],
                    m.length,
                    &mut self.work.phi[a],
                    &mut self.work.dphi[a],
                );
                let (phi, dphi) = (&self.work.phi[a], &self.work.dphi[a]);
                w = dot(phi, &g.q);
                w_rate = dot(phi, &g.q_rate) + m.chi * m.speed * dot(dphi, &g.q);
            }
            forces[a] = m.stiffness * (tops[a] - w) + m.damping * (tops_rate[a] - w_rate);
        }
        for i in 0..m.n {
            let mut load = 0.0;
            for a in 0..2 {
                if on[a] {
                    load += forces[a] * self.work.phi[a][i];
                }
            }
            g.q_acc[i] = (load - m.beam_damping[i] * g.q_rate[i] - m.beam_stiffness[i] * g.q[i])
                / m.modal_mass;
        }
        g.body_acc = [
            (m.mass * m.gravity - forces[REAR] - forces[FRONT]) / m.mass,
            0.5 * m.wheelbase * (forces[FRONT] - forces[REAR]) / m.inertia,
        ];
    }

    /// Advances `next` by one grid step, ending exactly at segment boundaries.
    fn take_step(&mut self) -> Result<(), SimError> {
        let seg_end = self.model.boundaries[self.state.segment + 1];
        if self.state.next.t >= seg_end {
            self.state.segment += 1;
            self.state.step_in_segment = 0;
            self.make_acceleration_consistent();
        }
        let seg_start = self.model.boundaries[self.state.segment];
        let seg_end = self.model.boundaries[self.state.segment + 1];
        let j = self
            .state
            .step_in_segment
            .checked_add(1)
            .ok_or_else(|| SimError::StateMismatch("step counter overflow".to_string()))?;
        // Regular steps use the nominal h, so the step matrices are computed once per segment;
        // the last one of a segment ends exactly on its boundary.
        let t_new = self.grid_time(seg_start, seg_end, j);
        let h = if t_new == seg_end {
            seg_end - self.state.next.t
        } else {
            self.model.step
        };
        let on = self.segment_status(self.state.segment);
        let phase = if h == self.model.step {
            self.regular_phase(seg_start, j)
        } else {
            self.phase_at(self.state.next.t, h)
        };
        // The old `prev` is overwritten by the new `next`: no allocation per step.
        std::mem::swap(&mut self.state.prev, &mut self.state.next);
        let State { prev, next, .. } = &mut self.state;
        step(&self.model, &mut self.work, prev, next, t_new, h, on, phase)?;
        self.state.step_in_segment = j;
        Ok(())
    }

    /// sin, cos of the front axle's phase πv·t/L at t = from + (1 − αf)·h, where a step of
    /// size h from time `from` takes its contact geometry.
    fn phase_at(&self, from: f64, h: f64) -> (f64, f64) {
        let m = &self.model;
        (PI / m.length * m.speed * (from + (1.0 - m.alpha_f) * h)).sin_cos()
    }

    /// [`Self::phase_at`] for regular step `j ≥ 1` of the segment starting at `seg_start`.
    /// `sin_cos` is evaluated at j = 1 and every multiple of [`PHASE_BLOCK`]; the steps in
    /// between rotate the previous step's phase by the step's advance (four products).
    /// The result depends on (segment, j) only, never on the history, so a restored state
    /// continues bit for bit.
    fn regular_phase(&mut self, seg_start: f64, j: u64) -> (f64, f64) {
        let h = self.model.step;
        let seed = |sim: &Self, k: u64| sim.phase_at(seg_start + (k - 1) as f64 * h, h);
        let segment = self.state.segment;
        let (ds, dc) = self.model.step_phase;
        let rotate = |(s, c): (f64, f64)| (s * dc + c * ds, c * dc - s * ds);
        let first = if j < PHASE_BLOCK {
            1
        } else {
            j - j % PHASE_BLOCK
        };
        let phase = match self.work.phase {
            _ if j == first => seed(self, j),
            Some((seg, k, s, c)) if seg == segment && k + 1 == j => rotate((s, c)),
            _ => {
                let mut p = seed(self, first);
                for _ in first..j {
                    p = rotate(p);
                }
                p
            }
        };
        self.work.phase = Some((segment, j, phase.0, phase.1));
        phase
    }

    /// Interpolates the state at the current time and evaluates the contact forces, the
    /// energy and the beam response at section `x`, in one pass over the modes.
    fn evaluate(&self, x: f64) -> (Snapshot, Section) {
        let m = &self.model;
        let (g0, g1) = (&self.state.prev, &self.state.next);
        let t = self.state.time;
        let span = g1.t - g0.t;
        let tau = if span > 0.0 { (t - g0.t) / span } else { 1.0 };
        let hermite = Hermite::new(tau, span);
        let on = self.status_at_time();
        let xa = m.axle_positions(t);
        let kx = PI / m.length;
        let mut rot_x = Rotation::new(kx * x);
        let mut rot_a = [Rotation::new(kx * xa[0]), Rotation::new(kx * xa[1])];

        let mut w = [0.0; 2];
        let mut w_rate = [0.0; 2];
        let mut w_slope = [0.0; 2];
        let mut sec = Section::default();
        let mut sec_load = [0.0; 2];
        let mut sec_internal = 0.0;
        let mut curvature = 0.0;
        let mut third = 0.0;
        let mut beam_energy = 0.0;
        for i in 0..m.n {
            let kn = (i as f64 + 1.0) * kx;
            let q = hermite.value(g0.q[i], g0.q_rate[i], g1.q[i], g1.q_rate[i]);
            let qd = hermite.rate(g0.q[i], g0.q_rate[i], g1.q[i], g1.q_rate[i]);
            let (s_x, c_x) = rot_x.next();
            for a in 0..2 {
                let (s, c) = rot_a[a].next();
                if on[a] {
                    w[a] += s * q;
                    w_rate[a] += s * qd;
                    w_slope[a] += kn * c * q;
                    sec_load[a] += s_x * s;
                }
            }
            sec.w += s_x * q;
            sec.w_rate += s_x * qd;
            sec_internal += s_x * (m.beam_damping[i] * qd + m.beam_stiffness[i] * q);
            curvature -= kn * kn * s_x * q;
            third -= kn * kn * kn * c_x * q;
            beam_energy += 0.5 * m.modal_mass * (qd * qd + m.omega[i] * m.omega[i] * q * q);
        }
        let body: [f64; 2] = std::array::from_fn(|k| {
            hermite.value(g0.body[k], g0.body_rate[k], g1.body[k], g1.body_rate[k])
        });
        let body_rate: [f64; 2] = std::array::from_fn(|k| {
            hermite.rate(g0.body[k], g0.body_rate[k], g1.body[k], g1.body_rate[k])
        });
        let tops = m.spring_tops(body);
        let tops_rate = m.spring_tops(body_rate);
        let mut forces = [0.0; 2];
        let mut spring_energy = 0.0;
        let mut power_input = 0.0;
        for a in 0..2 {
            let s = tops[a] - w[a];
            let s_rate = tops_rate[a] - w_rate[a] - m.chi * m.speed * w_slope[a];
            forces[a] = m.stiffness * s + m.damping * s_rate;
            spring_energy += 0.5 * m.stiffness * s * s;
            power_input -= m.speed * forces[a] * w_slope[a];
        }
        sec.w_acc =
            (forces[0] * sec_load[0] + forces[1] * sec_load[1] - sec_internal) / m.modal_mass;
        sec.moment = -m.ei * curvature;
        sec.shear = -m.ei * third;
        let energy = beam_energy
            + 0.5 * m.mass * body_rate[0] * body_rate[0]
            + 0.5 * m.inertia * body_rate[1] * body_rate[1]
            - m.mass * m.gravity * body[0]
            + spring_energy;
        (
            Snapshot {
                forces,
                body,
                body_rate,
                energy,
                power_input,
            },
            sec,
        )
    }

    /// Contact status for the interval that holds the current time. At an entry or exit
    /// instant this is the left limit: the step onto a boundary belongs to the segment before.
    fn status_at_time(&self) -> [bool; 2] {
        self.segment_status(self.state.segment)
    }
}

/// One generalized-α step of size `h` from grid point `from` to time `t_new` (equal to
/// `from.t + h` up to rounding), written into `to`. Axles off the beam get zero mode shapes,
/// so every loop runs over both axles.
#[allow(clippy::too_many_arguments)]
fn step(
    m: &Model,
    w: &mut Workspace,
    from: &GridPoint,
    to: &mut GridPoint,
    t_new: f64,
    h: f64,
    on: [bool; 2],
    (s_front, c_front): (f64, f64),
) -> Result<(), SimError> {
    let (am, af, gamma, beta) = (m.alpha_m, m.alpha_f, m.gamma, m.beta);
    let hh_beta = h * h * beta;
    let h_gamma = h * gamma;
    let pred_acc = h * h * (0.5 - beta);
    let pred_rate = h * (1.0 - gamma);
    let n = m.n;

    if w.dinv_step != h {
        for i in 0..n {
            let d = (1.0 - am) * m.modal_mass
                + (1.0 - af) * (h_gamma * m.beam_damping[i] + hh_beta * m.beam_stiffness[i]);
            w.dinv[i] = 1.0 / d;
        }
        w.dinv_step = h;
    }

    // Contact geometry at t_{n+1-αf} (the front axle's phase is given); the rear axle's
    // phase is the front's minus πW/L.
    let k1 = PI / m.length;
    let (s_w, c_w) = m.wheelbase_phase;
    // An axle off the beam starts its recurrence from (0, 0), which gives zero shapes.
    let first = |a: usize, s: f64, c: f64| if on[a] { (s, c) } else { (0.0, 0.0) };
    let rear = first(
        REAR,
        s_front * c_w - c_front * s_w,
        c_front * c_w + s_front * s_w,
    );
    let front = first(FRONT, s_front, c_front);
    shapes_and_slopes_pair(rear, front, k1, &mut w.phi, &mut w.dphi);
    // Every array cut to length n up front, so the loops below carry no bounds checks.
    let (phi_r, phi_f) = (&w.phi[0][..n], &w.phi[1][..n]);
    let (dphi_r, dphi_f) = (&w.dphi[0][..n], &w.dphi[1][..n]);
    let (rhs, dinv) = (&mut w.rhs[..n], &w.dinv[..n]);
    let (fq, fr, fa) = (&from.q[..n], &from.q_rate[..n], &from.q_acc[..n]);
    let (beam_damping, beam_stiffness) = (&m.beam_damping[..n], &m.beam_stiffness[..n]);

    // Known parts of the α-weighted displacement, rate and acceleration, the residual
    // without contact, and the dot products the contact needs.
    let mut phi_q = [0.0; 2];
    let mut phi_rate = [0.0; 2];
    let mut dphi_q = [0.0; 2];
    for i in 0..n {
        let q_pred = fq[i] + h * fr[i] + pred_acc * fa[i];
        let r_pred = fr[i] + pred_rate * fa[i];
        let qk = (1.0 - af) * q_pred + af * fq[i];
        let rk = (1.0 - af) * r_pred + af * fr[i];
        rhs[i] = -m.modal_mass * am * fa[i] - beam_damping[i] * rk - beam_stiffness[i] * qk;
        phi_q[0] += phi_r[i] * qk;
        phi_q[1] += phi_f[i] * qk;
        phi_rate[0] += phi_r[i] * rk;
        phi_rate[1] += phi_f[i] * rk;
        dphi_q[0] += dphi_r[i] * qk;
        dphi_q[1] += dphi_f[i] * qk;
    }
    let body_pred: [f64; 2] =
        std::array::from_fn(|k| from.body[k] + h * from.body_rate[k] + pred_acc * from.body_acc[k]);
    let body_rate_pred: [f64; 2] =
        std::array::from_fn(|k| from.body_rate[k] + pred_rate * from.body_acc[k]);
    let body_known: [f64; 2] =
        std::array::from_fn(|k| (1.0 - af) * body_pred[k] + af * from.body[k]);
    let body_rate_known: [f64; 2] =
        std::array::from_fn(|k| (1.0 - af) * body_rate_pred[k] + af * from.body_rate[k]);
    let tops = m.spring_tops(body_known);
    let tops_rate = m.spring_tops(body_rate_known);
    let vchi = m.chi * m.speed;
    let forces_known: [f64; 2] = std::array::from_fn(|a| {
        m.stiffness * (tops[a] - phi_q[a])
            + m.damping * (tops_rate[a] - phi_rate[a] - vchi * dphi_q[a])
    });
    let half = 0.5 * m.wheelbase;
    let body_rhs = [
        m.mass * m.gravity - m.mass * am * from.body_acc[0] - forces_known[0] - forces_known[1],
        -m.inertia * am * from.body_acc[1] - half * (forces_known[0] - forces_known[1]),
    ];
    let body_dinv = [1.0 / ((1.0 - am) * m.mass), 1.0 / ((1.0 - am) * m.inertia)];

    // x0 = D⁻¹r and the Woodbury products, in one pass.
    let mut phi_x0 = [0.0; 2];
    let mut dphi_x0 = [0.0; 2];
    let mut phi_phi = [[0.0; 2]; 2];
    let mut dphi_phi = [[0.0; 2]; 2];
    for i in 0..n {
        let x0 = (rhs[i] + forces_known[0] * phi_r[i] + forces_known[1] * phi_f[i]) * dinv[i];
        rhs[i] = x0;
        let (pr, pf) = (phi_r[i] * dinv[i], phi_f[i] * dinv[i]);
        phi_x0[0] += phi_r[i] * x0;
        phi_x0[1] += phi_f[i] * x0;
        dphi_x0[0] += dphi_r[i] * x0;
        dphi_x0[1] += dphi_f[i] * x0;
        phi_phi[0][0] += phi_r[i] * pr;
        phi_phi[0][1] += phi_r[i] * pf;
        phi_phi[1][1] += phi_f[i] * pf;
        dphi_phi[0][0] += dphi_r[i] * pr;
        dphi_phi[0][1] += dphi_r[i] * pf;
        dphi_phi[1][0] += dphi_f[i] * pr;
        dphi_phi[1][1] += dphi_f[i] * pf;
    }
    phi_phi[1][0] = phi_phi[0][1];
    let body_x0 = [body_rhs[0] * body_dinv[0], body_rhs[1] * body_dinv[1]];

    // rₐ = μ gₐ + ν eₐ; capacitance Cₐᵦ = δₐᵦ + rₐ·D⁻¹gᵦ, right side rₐ·x0.
    let mu = (1.0 - af) * (h_gamma * m.damping + hh_beta * m.stiffness);
    let nu = (1.0 - af) * hh_beta * m.damping;
    let mut cap = [[0.0; 2]; 2];
    let mut rhs2 = [0.0; 2];
    for a in 0..2 {
        let g_dot_x0 = -phi_x0[a] + body_x0[0] + SIGMA[a] * half * body_x0[1];
        let e_dot_x0 = -vchi * dphi_x0[a];
        rhs2[a] = mu * g_dot_x0 + nu * e_dot_x0;
        for b in 0..2 {
            let g_dot_pb =
                phi_phi[a][b] + body_dinv[0] + SIGMA[a] * SIGMA[b] * half * half * body_dinv[1];
            let e_dot_pb = vchi * dphi_phi[a][b];
            let identity = if a == b { 1.0 } else { 0.0 };
            cap[a][b] = identity + mu * g_dot_pb + nu * e_dot_pb;
        }
    }
    let inv_det = 1.0 / (cap[0][0] * cap[1][1] - cap[0][1] * cap[1][0]);
    let lambda = [
        (rhs2[0] * cap[1][1] - rhs2[1] * cap[0][1]) * inv_det,
        (cap[0][0] * rhs2[1] - cap[1][0] * rhs2[0]) * inv_det,
    ];
    if !(lambda[0].is_finite() && lambda[1].is_finite()) {
        return Err(SimError::NonFinite { time: from.t });
    }

    // a_{n+1} = x0 − Σᵦ λᵦ D⁻¹gᵦ (gᵦ's beam part is −φᵦ), then the Newmark updates.
    let mut sum = 0.0;
    let (tq, tr, ta) = (&mut to.q[..n], &mut to.q_rate[..n], &mut to.q_acc[..n]);
    for i in 0..n {
        let acc = rhs[i] + (lambda[0] * phi_r[i] + lambda[1] * phi_f[i]) * dinv[i];
        ta[i] = acc;
        tq[i] = fq[i] + h * fr[i] + pred_acc * fa[i] + hh_beta * acc;
        tr[i] = fr[i] + pred_rate * fa[i] + h_gamma * acc;
        sum += tq[i];
    }
    let body_acc = [
        body_x0[0] - (lambda[0] + lambda[1]) * body_dinv[0],
        body_x0[1] - (SIGMA[0] * lambda[0] + SIGMA[1] * lambda[1]) * half * body_dinv[1],
    ];
    for k in 0..2 {
        to.body_acc[k] = body_acc[k];
        to.body[k] = body_pred[k] + hh_beta * body_acc[k];
        to.body_rate[k] = body_rate_pred[k] + h_gamma * body_acc[k];
    }
    to.t = t_new;
    if !(sum.is_finite() && to.body.iter().chain(&to.body_rate).all(|v| v.is_finite())) {
        return Err(SimError::NonFinite { time: t_new });
    }
    Ok(())
}

/// What [`Simulation::evaluate`] returns besides the section.
struct Snapshot {
    forces: [f64; 2],
    body: [f64; 2],
    body_rate: [f64; 2],
    energy: f64,
    power_input: f64,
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

/// Yields (sin nθ, cos nθ) for n = 1, 2, … by angle addition.
struct Rotation {
    s1: f64,
    c1: f64,
    s: f64,
    c: f64,
}

impl Rotation {
    fn new(theta: f64) -> Rotation {
        let (s1, c1) = theta.sin_cos();
        Rotation {
            s1,
            c1,
            s: 0.0,
            c: 1.0,
        }
    }
    fn next(&mut self) -> (f64, f64) {
        let s = self.s * self.c1 + self.c * self.s1;
        let c = self.c * self.c1 - self.s * self.s1;
        self.s = s;
        self.c = c;
        (s, c)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn initial_state(m: &Model) -> State {
    let u0 = m.mass * m.gravity / (2.0 * m.stiffness);
    let g = GridPoint {
        t: 0.0,
        q: vec![0.0; m.n],
        q_rate: vec![0.0; m.n],
        q_acc: vec![0.0; m.n],
        body: [u0, 0.0],
        body_rate: [0.0; 2],
        body_acc: [0.0; 2],
    };
    State {
        time: 0.0,
        segment: 0,
        step_in_segment: 0,
        prev: g.clone(),
        next: g,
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
            work: steps * (self.params.beam.modes as f64 + 2.0),
        }
    }
}

fn check_run_times(t_end: f64, interval: f64) -> Result<(), String> {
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
    fn the_rotated_phase_matches_sin_cos_and_does_not_depend_on_history() {
        let p = Params::preset("train-bridge").unwrap();
        let mut sim = Simulation::new(p).unwrap();
        let h = sim.model.step;
        let start = sim.model.boundaries[0];
        let mut worst = 0.0f64;
        for j in 1..=200 {
            let (s, c) = sim.regular_phase(start, j);
            let (se, ce) = sim.phase_at(start + (j - 1) as f64 * h, h);
            worst = worst.max((s - se).abs()).max((c - ce).abs());
        }
        assert!(worst < 1e-14, "rotation drifted by {worst:e}");
        // A cold cache (as after a restore) gives the same bits as the chain.
        let chained = sim.regular_phase(start, 201);
        sim.work.phase = None;
        assert_eq!(sim.regular_phase(start, 201), chained);
    }

    #[test]
    fn restored_state_continues_bit_for_bit_from_inside_a_phase_block() {
        let p = Params::preset("train-bridge").unwrap();
        let mut a = Simulation::new(p.clone()).unwrap();
        let h = a.step_size();
        a.advance_to(37.5 * h).unwrap();
        let saved = a.state();
        assert_ne!(saved.step_in_segment % PHASE_BLOCK, 0);
        a.advance_to(0.5).unwrap();
        // b has run elsewhere first, so its cache holds another step.
        let mut b = Simulation::new(p).unwrap();
        b.advance_to(0.9).unwrap();
        b.restore(&saved).unwrap();
        b.advance_to(0.5).unwrap();
        assert_eq!(a.outputs(), b.outputs());
    }
}
