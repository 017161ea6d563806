//! The coupled train–beam system of [`super`] as a first-order ODE, for integrators of the
//! importer's choice (FMI Model Exchange).
//!
//! # State and right-hand side
//!
//! x = (q₁…q_N, q̇₁…q̇_N, y₁…y_D, ẏ₁…ẏ_D): the modal coordinates, their rates, every vehicle
//! DOF in train order (as [`super::TrainGridPoint::y`]) and their rates. The mass matrix is
//! diagonal and the wheelsets are massless, so the system M ÿ + C(t) ẏ + K(t) y = F(t) of the
//! module documentation is explicit:
//!
//! - contact force of axle k: sprung on the beam Qₖ = Q₀ₖ + kₖ sₖ + cₖ ṡₖ with
//!   sₖ = ĝₖ·y − Σₙ φₙ(xₖ) qₙ and ṡₖ = ĝₖ·ẏ − Σₙ φₙ(xₖ) q̇ₙ − χ v Σₙ φₙ′(xₖ) qₙ; sprung off the
//!   beam (rigid rail) Qₖ = Q₀ₖ + kₖ ĝₖ·y + cₖ ĝₖ·ẏ; force axles Qₖ = Q₀ₖ;
//! - beam: m_b q̈ₙ = −cₙ q̇ₙ − kₙ qₙ + Σ_{k on the beam} Qₖ φₙ(xₖ);
//! - vehicle DOF r: M_r ÿ_r = f_r − Σ_s (C_rs ẏ_s + K_rs y_s) − Σ_{k of the vehicle} ĝₖ[r] (Qₖ − Q₀ₖ)
//!   (the constant part Q₀ₖ, a wheelset's weight, loads the rail, not the vehicle).
//!
//! xₖ = v t − offsetₖ. Which axles are on the beam (0 < xₖ < L) is the discrete state: it is
//! fixed inside a *segment* between two consecutive [`TrainOde::boundaries`] (every axle's
//! entry and exit time) and passed explicitly, so that the right-hand side is smooth (in t and
//! x) inside a segment and an integrator evaluating it slightly past a boundary sees the smooth
//! continuation. The system is affine in x: ẋ = A(s, t) x + b(s, t); [`TrainOde::jacobian_times`]
//! is the exact A·v.

use super::{ModalOutputs, Model, Train, TrainOutputs, TrainSetupError, MAX_DOF};
use crate::physics::modes::shapes_and_slopes;
use crate::physics::params::Params;

/// The ODE of one train on one beam, with scratch space (nothing allocated per call).
#[derive(Clone, Debug)]
pub struct TrainOde {
    model: Model,
    /// φₙ(xₖ), φₙ′(xₖ) of every axle (one row of N per axle), for the current call.
    phi: Vec<f64>,
    dphi: Vec<f64>,
    /// Contact forces (or their linear part) of every axle.
    forces: Vec<f64>,
}

impl TrainOde {
    /// Validates both (as [`super::TrainSimulation::new`]) and sets up the system. `params`
    /// gives the beam, g, the contact formulation and the speed (`vehicle.speed`).
    pub fn new(params: &Params, train: &Train) -> Result<TrainOde, TrainSetupError> {
        params.validate().map_err(TrainSetupError::Params)?;
        train.validate().map_err(TrainSetupError::Train)?;
        let model = Model::new(params, train);
        let (n, na) = (model.n, model.axles.len());
        Ok(TrainOde {
            phi: vec![0.0; n * na],
            dphi: vec![0.0; n * na],
            forces: vec![0.0; na],
            model,
        })
    }

    /// Number of modes N.
    pub fn modes(&self) -> usize {
        self.model.n
    }

    /// Number of vehicle DOFs D.
    pub fn vehicle_dofs(&self) -> usize {
        self.model.ndof
    }

    /// Length of the state, 2(N + D).
    pub fn len(&self) -> usize {
        2 * (self.model.n + self.model.ndof)
    }

    /// Whether the state is empty (never: N ≥ 1).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of axles.
    pub fn axle_count(&self) -> usize {
        self.model.axles.len()
    }

    /// Number of vehicles.
    pub fn vehicle_count(&self) -> usize {
        self.model.vehicles.len()
    }

    /// Segment boundaries: 0, every distinct entry/exit time, +∞ [s].
    pub fn boundaries(&self) -> &[f64] {
        &self.model.boundaries
    }

    /// The segment of time t: the last one starting at or before t (0 for t < 0).
    pub fn segment_at(&self, t: f64) -> usize {
        let b = &self.model.boundaries;
        // b[0] = 0, b[last] = ∞: the segments are 0 … b.len() − 2.
        b.partition_point(|&x| x <= t).clamp(1, b.len() - 1) - 1
    }

    /// The end of segment `segment`, if finite (the next time event).
    pub fn segment_end(&self, segment: usize) -> Option<f64> {
        self.model
            .boundaries
            .get(segment + 1)
            .copied()
            .filter(|t| t.is_finite())
    }

    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.model.on_flag.len()
    }

    /// Axles on the beam in segment `segment`.
    pub fn axles_on_beam(&self, segment: usize) -> usize {
        self.model.on_beam[segment].len()
    }

    /// The state at t = 0: the beam at rest, every vehicle in static equilibrium on rigid
    /// rails (as [`super::TrainSimulation::new`]).
    pub fn initial_state(&self) -> Vec<f64> {
        let (n, d) = (self.model.n, self.model.ndof);
        let mut x = vec![0.0; 2 * (n + d)];
        x[2 * n..2 * n + d].copy_from_slice(&self.model.initial_y);
        x
    }

    /// Scales of the states for an integrator's absolute tolerances: mode n's coordinate the
    /// static deflection of that mode under the whole train's weight, W/kₙ (kₙ = ωₙ² m_b: the
    /// scales fall as n⁻⁴ like the modes' responses), its rate that times the faster of ωₙ and
    /// the crossing of one of its half-waves nπv/L; a vehicle DOF its static value (at least
    /// 1 mm or 1 mrad), its rate that times the fastest suspension frequency over rigid rails
    /// (at least the first mode's rate).
    pub fn nominals(&self, out: &mut [f64]) {
        let m = &self.model;
        let (n, d) = (m.n, m.ndof);
        let weight: f64 = m
            .axles
            .iter()
            .map(|a| {
                let v = &m.vehicles[a.vehicle];
                // A sprung axle carries its share of the vehicle's weight as well as q0.
                let sprung: f64 = if a.sprung {
                    v.f.iter().sum::<f64>() / v.axles.len().max(1) as f64
                } else {
                    0.0
                };
                (a.q0 + sprung).abs()
            })
            .sum();
        let travel = std::f64::consts::PI * m.speed / m.length;
        let mut first_rate = 0.0;
        for i in 0..n {
            let k = m.beam_stiffness[i];
            let omega = (k / m.modal_mass).sqrt();
            let q = positive_or_one(weight / k);
            let rate = omega.max((i as f64 + 1.0) * travel);
            out[i] = q;
            out[n + i] = positive_or_one(q * rate);
            if i == 0 {
                first_rate = rate;
            }
        }
        let mut fastest = first_rate;
        for v in &m.vehicles {
            for r in 0..v.ndof {
                let mut k = v.k[r][r];
                for ai in v.axles.clone() {
                    let a = &m.axles[ai];
                    k += a.k * a.g[r] * a.g[r];
                }
                if v.mass[r] > 0.0 {
                    fastest = fastest.max((k / v.mass[r]).sqrt());
                }
            }
        }
        for k in 0..d {
            let y = m.initial_y[k].abs().max(1e-3);
            out[2 * n + k] = y;
            out[2 * n + d + k] = positive_or_one(y * fastest);
        }
    }

    /// Fills `self.phi`, `self.dphi` for the axles on the beam in `segment` at time t.
    fn shapes(&mut self, segment: usize, t: f64) {
        let m = &self.model;
        let n = m.n;
        for &ai in &m.on_beam[segment] {
            let x = m.speed * t - m.axles[ai].offset;
            shapes_and_slopes(
                x,
                m.length,
                &mut self.phi[ai * n..(ai + 1) * n],
                &mut self.dphi[ai * n..(ai + 1) * n],
            );
        }
    }

    /// The contact forces for state x into `self.forces` (the shapes must be current);
    /// `affine = false` gives their linear part (no Q₀).
    fn contact_forces(&mut self, segment: usize, x: &[f64], affine: bool) {
        let m = &self.model;
        let (n, d) = (m.n, m.ndof);
        let (q, qd, y, yd) = split(x, n, d);
        let flags = &m.on_flag[segment];
        for (ai, a) in m.axles.iter().enumerate() {
            let q0 = if affine { a.q0 } else { 0.0 };
            self.forces[ai] = if a.sprung {
                let v = &m.vehicles[a.vehicle];
                let (mut z, mut zr) = (0.0, 0.0);
                for r in 0..v.ndof {
                    z += a.g[r] * y[v.start + r];
                    zr += a.g[r] * yd[v.start + r];
                }
                if flags[ai] {
                    let (phi, dphi) = (
                        &self.phi[ai * n..(ai + 1) * n],
                        &self.dphi[ai * n..(ai + 1) * n],
                    );
                    let (mut w, mut wr, mut ws) = (0.0, 0.0, 0.0);
                    for i in 0..n {
                        w += phi[i] * q[i];
                        wr += phi[i] * qd[i];
                        ws += dphi[i] * q[i];
                    }
                    q0 + a.k * (z - w) + a.c * (zr - wr - m.chi * m.speed * ws)
                } else {
                    q0 + a.k * z + a.c * zr
                }
            } else {
                q0
            };
        }
    }

    /// ẋ = f(t, x) into `dx` (both of length [`Self::len`]) in segment `segment`;
    /// `affine = false` gives the linear part A(s, t)·x.
    fn rhs(&mut self, segment: usize, t: f64, x: &[f64], dx: &mut [f64], affine: bool) {
        self.shapes(segment, t);
        self.contact_forces(segment, x, affine);
        let m = &self.model;
        let (n, d) = (m.n, m.ndof);
        let (q, qd, y, yd) = split(x, n, d);
        let (dq, rest) = dx.split_at_mut(n);
        let (dqd, rest) = rest.split_at_mut(n);
        let (dy, dyd) = rest.split_at_mut(d);
        dq.copy_from_slice(qd);
        dy.copy_from_slice(yd);
        for i in 0..n {
            dqd[i] = -m.beam_damping[i] * qd[i] - m.beam_stiffness[i] * q[i];
        }
        for &ai in &m.on_beam[segment] {
            let f = self.forces[ai];
            let phi = &self.phi[ai * n..(ai + 1) * n];
            for i in 0..n {
                dqd[i] += f * phi[i];
            }
        }
        for v in dqd.iter_mut() {
            *v /= m.modal_mass;
        }
        for v in &m.vehicles {
            let s0 = v.start;
            let mut acc = [0.0; MAX_DOF];
            for r in 0..v.ndof {
                let mut f = if affine { v.f[r] } else { 0.0 };
                for s in 0..v.ndof {
                    f -= v.c[r][s] * yd[s0 + s] + v.k[r][s] * y[s0 + s];
                }
                acc[r] = f;
            }
            for ai in v.axles.clone() {
                let a = &m.axles[ai];
                let spring = self.forces[ai] - if affine { a.q0 } else { 0.0 };
                for r in 0..v.ndof {
                    acc[r] -= a.g[r] * spring;
                }
            }
            for r in 0..v.ndof {
                dyd[s0 + r] = acc[r] / v.mass[r];
            }
        }
    }

    /// The derivatives ẋ = f(t, x) in segment `segment` into `dx`.
    pub fn derivatives(&mut self, segment: usize, t: f64, x: &[f64], dx: &mut [f64]) {
        self.rhs(segment, t, x, dx, true);
    }

    /// The exact Jacobian ∂f/∂x times `v` (the system is affine in x: the linear part of f at
    /// v) into `out`.
    pub fn jacobian_times(&mut self, segment: usize, t: f64, v: &[f64], out: &mut [f64]) {
        self.rhs(segment, t, v, out, false);
    }

    /// The modal state and the forces at (t, x) in `segment`, as
    /// [`super::TrainSimulation::modal_outputs_into`] gives them for the stepper's state;
    /// `affine = false` gives the linear part in x (positions unchanged).
    pub fn modal_outputs(
        &mut self,
        segment: usize,
        t: f64,
        x: &[f64],
        affine: bool,
        out: &mut ModalOutputs,
    ) {
        let (n, d) = (self.model.n, self.model.ndof);
        let (na, nv) = (self.model.axles.len(), self.model.vehicles.len());
        for v in [
            &mut out.q,
            &mut out.q_rate,
            &mut out.q_acc,
            &mut out.modal_force,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        out.forces.resize(na, 0.0);
        out.positions.resize(na, 0.0);
        out.body_acc.resize(nv, 0.0);
        // The derivatives (shapes and forces with them) into the q_acc / scratch slots.
        let mut dx = std::mem::take(&mut out.q_acc);
        dx.resize(2 * (n + d), 0.0);
        self.rhs(segment, t, x, &mut dx, affine);
        let m = &self.model;
        out.time = t;
        out.q.copy_from_slice(&x[..n]);
        out.q_rate.copy_from_slice(&x[n..2 * n]);
        for (ai, a) in m.axles.iter().enumerate() {
            out.positions[ai] = m.speed * t - a.offset;
            out.forces[ai] = self.forces[ai];
        }
        for &ai in &m.on_beam[segment] {
            let phi = &self.phi[ai * n..(ai + 1) * n];
            for i in 0..n {
                out.modal_force[i] += self.forces[ai] * phi[i];
            }
        }
        for (vi, v) in m.vehicles.iter().enumerate() {
            out.body_acc[vi] = if v.ndof == 0 {
                0.0
            } else {
                dx[2 * n + d + v.start]
            };
        }
        dx.copy_within(n..2 * n, 0);
        dx.truncate(n);
        out.q_acc = dx;
    }

    /// The outputs of [`TrainOutputs`] at (t, x) in `segment`, reusing `modal`'s vectors;
    /// `affine = false` gives their linear part in x (positions unchanged).
    pub fn outputs(
        &mut self,
        segment: usize,
        t: f64,
        x: &[f64],
        affine: bool,
        modal: &mut ModalOutputs,
        out: &mut TrainOutputs,
    ) {
        self.modal_outputs(segment, t, x, affine, modal);
        let m = &self.model;
        let kx = std::f64::consts::PI / m.length;
        let (s1, c1) = (0.5 * m.length * kx).sin_cos();
        let (mut s, mut c) = (s1, c1);
        let (mut w, mut wr, mut wa, mut curv, mut third) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..m.n {
            let kn = (i as f64 + 1.0) * kx;
            w += s * modal.q[i];
            wr += s * modal.q_rate[i];
            wa += s * modal.q_acc[i];
            curv -= kn * kn * s * modal.q[i];
            third -= kn * kn * kn * c * modal.q[i];
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
        out.time = t;
        out.w_mid = w;
        out.w_mid_rate = wr;
        out.a_mid = wa;
        out.m_mid = -m.ei * curv;
        out.shear_mid = -m.ei * third;
        out.forces.clone_from(&modal.forces);
        out.positions.clone_from(&modal.positions);
        out.body_acc.clone_from(&modal.body_acc);
    }
}

fn positive_or_one(x: f64) -> f64 {
    if x.is_finite() && x > 0.0 {
        x
    } else {
        1.0
    }
}

/// (q, q̇, y, ẏ) of a state.
fn split(x: &[f64], n: usize, d: usize) -> (&[f64], &[f64], &[f64], &[f64]) {
    let (q, rest) = x.split_at(n);
    let (qd, rest) = rest.split_at(n);
    let (y, yd) = rest.split_at(d);
    (q, qd, &y[..d], &yd[..d])
}

#[cfg(test)]
mod tests;
