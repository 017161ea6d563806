//! The thesis' 2-DOF vehicle alone, on prescribed rail motion: the physics of
//! `Vehicle2DOF.fmu`.
//!
//! With rail deflection rₐ(t) and rate ṙₐ(t) under axle a (1 = rear, 2 = front; inputs,
//! extrapolated to first order within a communication step), the contact forces are
//! Qₐ = k(zₐ − rₐ) + c(żₐ − ṙₐ), zₐ = u ± (W/2)θ (eqs. 2.3–2.4 with w replaced by the rail), and
//!
//!   M ü + 2c u̇ + 2k u = M g + k(r₁ + r₂) + c(ṙ₁ + ṙ₂)                              (eq. 2.1)
//!   J θ̈ + (cW²/2) θ̇ + (kW²/2) θ = (W/2)[k(r₁ − r₂) + c(ṙ₁ − ṙ₂)]                (eq. 2.2)
//!
//! — bounce and pitch decouple because the two axles are symmetric about the centre. Each is
//! advanced by generalized-α ([`super::integrator`]). The vehicle starts in static equilibrium
//! u = Mg/(2k), θ = 0; t = 0 is when the front axle is at x = 0, so x₂ = vt, x₁ = vt − W.

use super::integrator::GenAlpha;
use super::params::{ParamError, Params};
use super::simulation::{SimError, STEPS_PER_PERIOD};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Bounce and pitch angular frequencies of the vehicle on its suspension over rigid rails,
/// √(2k/M) and √(2k(W/2)²/J) [rad/s]. On a beam the contact is at most this stiff (at the
/// supports, and on the rigid approach), so these bound the vehicle's motion that a step must
/// resolve.
pub fn suspension_frequencies(p: &Params) -> (f64, f64) {
    let v = &p.vehicle;
    let half = 0.5 * v.wheelbase;
    let bounce = (2.0 * v.stiffness / v.mass).sqrt();
    let pitch = (2.0 * v.stiffness * half * half / v.inertia).sqrt();
    (bounce, pitch)
}

/// Internal step of the vehicle alone: `solver.step`, or 200 steps per period of the faster
/// of its bounce and pitch [s].
pub fn vehicle_step(p: &Params) -> f64 {
    if p.solver.step > 0.0 {
        return p.solver.step;
    }
    let (bounce, pitch) = suspension_frequencies(p);
    2.0 * PI / (STEPS_PER_PERIOD * bounce.max(pitch))
}

/// Rail motion under one axle, at the current time, and its time derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RailInput {
    /// Rail deflection r [m], positive downward.
    pub deflection: f64,
    /// Time derivative of the deflection input [m/s] (for extrapolation).
    pub deflection_rate: f64,
    /// Rail velocity ṙ [m/s] seen by the dashpot.
    pub velocity: f64,
    /// Time derivative of the velocity input [m/s²].
    pub velocity_rate: f64,
}

impl RailInput {
    /// Whether all four values are finite.
    pub fn is_finite(&self) -> bool {
        [
            self.deflection,
            self.deflection_rate,
            self.velocity,
            self.velocity_rate,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Everything that evolves in time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleState {
    /// Time [s].
    pub t: f64,
    /// (u [m], θ [rad]), rates and (algorithmic) accelerations.
    pub body: [f64; 2],
    pub body_rate: [f64; 2],
    pub body_acc: [f64; 2],
    /// Inputs (rear, front), valid at `t`.
    pub rails: [RailInput; 2],
}

impl VehicleState {
    /// Whether the body's displacements, rates and accelerations are finite.
    pub fn body_finite(&self) -> bool {
        self.body
            .iter()
            .chain(&self.body_rate)
            .chain(&self.body_acc)
            .all(|x| x.is_finite())
    }
}

/// Outputs of the vehicle alone.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleOutputs {
    /// Rear and front contact forces [N].
    pub q1: f64,
    pub q2: f64,
    /// Their time derivatives [N/s].
    pub q1_rate: f64,
    pub q2_rate: f64,
    /// Axle positions [m].
    pub x_rear: f64,
    pub x_front: f64,
    /// u [m], θ [rad] and their rates.
    pub u: f64,
    pub theta: f64,
    pub u_rate: f64,
    pub theta_rate: f64,
}

/// The 2-DOF vehicle on prescribed rails.
#[derive(Clone, Debug)]
pub struct Vehicle {
    mass: f64,
    inertia: f64,
    stiffness: f64,
    damping: f64,
    wheelbase: f64,
    speed: f64,
    gravity: f64,
    integrator: GenAlpha,
    max_step: f64,
    state: VehicleState,
}

impl Vehicle {
    /// The vehicle of `p` (its `vehicle.*`, `gravity` and `solver.*` parameters) in static
    /// equilibrium on level rails.
    pub fn new(p: &Params) -> Result<Vehicle, ParamError> {
        p.validate()?;
        let v = &p.vehicle;
        let max_step = vehicle_step(p);
        Ok(Vehicle {
            mass: v.mass,
            inertia: v.inertia,
            stiffness: v.stiffness,
            damping: v.damping,
            wheelbase: v.wheelbase,
            speed: v.speed,
            gravity: p.gravity,
            integrator: GenAlpha::new(p.solver.rho_infinity),
            max_step,
            state: VehicleState {
                t: 0.0,
                body: [v.mass * p.gravity / (2.0 * v.stiffness), 0.0],
                body_rate: [0.0; 2],
                body_acc: [0.0; 2],
                rails: [RailInput::default(); 2],
            },
        })
    }

    /// Current time [s].
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// Sets the time origin (before the first step).
    pub fn set_time(&mut self, t: f64) {
        self.state.t = t;
    }

    /// The rail inputs (rear, front).
    pub fn rails(&self) -> [RailInput; 2] {
        self.state.rails
    }

    /// Sets the rail inputs at the current time. The accelerations change by what the change
    /// of the forcing implies (Δa = ΔF/M, ΔM_θ/J), keeping generalized-α's algorithmic
    /// acceleration: resetting it at every communication point would cost an error that
    /// accumulates as 1/H.
    pub fn set_rails(&mut self, rails: [RailInput; 2]) {
        let (fu0, ft0) = self.forcing(0.0);
        self.state.rails = rails;
        let (fu1, ft1) = self.forcing(0.0);
        self.state.body_acc[0] += (fu1 - fu0) / self.mass;
        self.state.body_acc[1] += (ft1 - ft0) / self.inertia;
    }

    /// Whether the body's state is finite (without copying the state).
    pub fn is_finite(&self) -> bool {
        self.state.body_finite()
    }

    /// A copy of the state.
    pub fn state(&self) -> VehicleState {
        self.state.clone()
    }

    /// Restores a state.
    pub fn restore(&mut self, s: &VehicleState) -> Result<(), SimError> {
        if !s.t.is_finite() {
            return Err(SimError::StateMismatch("time is not finite".into()));
        }
        self.state = s.clone();
        Ok(())
    }

    fn bounce_coefficients(&self) -> (f64, f64, f64) {
        (self.mass, 2.0 * self.damping, 2.0 * self.stiffness)
    }

    fn pitch_coefficients(&self) -> (f64, f64, f64) {
        let w2 = 0.5 * self.wheelbase * self.wheelbase;
        (self.inertia, self.damping * w2, self.stiffness * w2)
    }

    /// Right-hand sides of bounce and pitch for the rails extrapolated by `dt`.
    fn forcing(&self, dt: f64) -> (f64, f64) {
        let r = self.state.rails.map(|r| {
            (
                r.deflection + r.deflection_rate * dt,
                r.velocity + r.velocity_rate * dt,
            )
        });
        let (k, c) = (self.stiffness, self.damping);
        let push = |a: usize| k * r[a].0 + c * r[a].1;
        (
            self.mass * self.gravity + push(0) + push(1),
            0.5 * self.wheelbase * (push(0) - push(1)),
        )
    }

    /// Advances by `h` [s] with the rail inputs extrapolated linearly.
    pub fn advance(&mut self, h: f64) -> Result<(), SimError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::BadTime { target: h });
        }
        // A step that is the maximum step up to rounding is one sub-step, not two.
        let count = (h / self.max_step * (1.0 - 1e-9)).ceil().max(1.0) as usize;
        let sub = h / count as f64;
        let bounce = self.bounce_coefficients();
        let pitch = self.pitch_coefficients();
        for j in 0..count {
            let (fu, ft) = self.forcing((j as f64 + 1.0 - self.integrator.alpha_f) * sub);
            let s = &mut self.state;
            for (dof, coefficients, force) in [(0, bounce, fu), (1, pitch, ft)] {
                (s.body[dof], s.body_rate[dof], s.body_acc[dof]) = self.integrator.step_diagonal(
                    sub,
                    coefficients,
                    (s.body[dof], s.body_rate[dof], s.body_acc[dof]),
                    force,
                );
            }
        }
        let s = &mut self.state;
        s.t += h;
        for r in &mut s.rails {
            r.deflection += r.deflection_rate * h;
            r.velocity += r.velocity_rate * h;
        }
        if !s.body.iter().chain(&s.body_rate).all(|v| v.is_finite()) {
            return Err(SimError::NonFinite { time: s.t });
        }
        Ok(())
    }

    /// Outputs at the current time.
    pub fn outputs(&self) -> VehicleOutputs {
        let s = &self.state;
        let half = 0.5 * self.wheelbase;
        let (k, c) = (self.stiffness, self.damping);
        let force = |a: usize, sigma: f64| {
            let r = s.rails[a];
            let z = s.body[0] + sigma * half * s.body[1];
            let z_rate = s.body_rate[0] + sigma * half * s.body_rate[1];
            let z_acc = s.body_acc[0] + sigma * half * s.body_acc[1];
            (
                k * (z - r.deflection) + c * (z_rate - r.velocity),
                k * (z_rate - r.deflection_rate) + c * (z_acc - r.velocity_rate),
            )
        };
        let (q1, q1_rate) = force(0, 1.0);
        let (q2, q2_rate) = force(1, -1.0);
        VehicleOutputs {
            q1,
            q2,
            q1_rate,
            q2_rate,
            x_rear: self.speed * s.t - self.wheelbase,
            x_front: self.speed * s.t,
            u: s.body[0],
            theta: s.body[1],
            u_rate: s.body_rate[0],
            theta_rate: s.body_rate[1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_rails_keep_static_equilibrium() {
        for name in ["train-bridge", "hyperloop-tube", "thesis-appendix"] {
            let p = Params::preset(name).unwrap();
            let mut v = Vehicle::new(&p).unwrap();
            let half_weight = 0.5 * p.vehicle.mass * p.gravity;
            for _ in 0..1000 {
                v.advance(1e-3).unwrap();
            }
            let o = v.outputs();
            assert!((o.q1 / half_weight - 1.0).abs() < 1e-12, "{name}: {o:?}");
            assert!((o.q2 / half_weight - 1.0).abs() < 1e-12, "{name}: {o:?}");
            assert!(
                o.theta.abs() < 1e-15 && o.u_rate.abs() < 1e-12,
                "{name}: {o:?}"
            );
            assert!((o.x_front - p.vehicle.speed).abs() < 1e-9);
        }
    }

    #[test]
    fn setting_the_same_rails_again_changes_nothing() {
        let p = Params::preset("train-bridge").unwrap();
        let mut once = Vehicle::new(&p).unwrap();
        let rails = [RailInput {
            deflection: 1e-3,
            deflection_rate: 1e-3,
            velocity: 1e-3,
            velocity_rate: 0.0,
        }; 2];
        once.set_rails(rails);
        let mut again = once.clone();
        for _ in 0..100 {
            once.advance(1e-3).unwrap();
            again.advance(1e-3).unwrap();
            let same = again.rails();
            again.set_rails(same);
        }
        assert_eq!(once.state(), again.state());
    }

    #[test]
    fn a_step_in_the_rail_settles_to_the_new_equilibrium() {
        // Rails lowered by 1 mm under both axles: u settles 1 mm lower, forces back to Mg/2,
        // bounce decaying at the damping rate c/M.
        let p = Params::preset("train-bridge").unwrap();
        let mut v = Vehicle::new(&p).unwrap();
        let u0 = v.outputs().u;
        let low = RailInput {
            deflection: 1e-3,
            ..RailInput::default()
        };
        v.set_rails([low, low]);
        for _ in 0..30_000 {
            v.advance(1e-3).unwrap();
        }
        let o = v.outputs();
        assert!((o.u - u0 - 1e-3).abs() < 1e-9, "u moved by {}", o.u - u0);
        assert!((o.q1 / (0.5 * p.vehicle.mass * p.gravity) - 1.0).abs() < 1e-9);
    }
}
