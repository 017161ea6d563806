//! A train — an ordered list of vehicles at one speed — crossing the modal beam, as one
//! coupled system advanced by generalized-α.
//!
//! # Geometry (SI units; z, w, s positive downward, pitch θ rear-down positive)
//!
//! Vehicle j's front axle is at x = v·t − offset_j [m], offset_j ≥ 0 its distance behind the
//! train's leading axle (offset_1 = 0); t = 0 when the leading axle enters the beam. A point
//! at distance e behind a centre moves z + e·θ, a point ahead z − e·θ. Off the beam
//! (x ∉ [0, L]) the rail is rigid (w = 0) and the axle does not load the beam.
//!
//! # Vehicles
//!
//! - `force`: axles at distances dₖ behind the vehicle's front axle (d₁ = 0) [m], each a
//!   constant load Pₖ [N]: Qₖ = Pₖ, no degrees of freedom.
//! - `two-dof` (the thesis' car, [`super::simulation`]): body bounce u [m] and pitch θ [rad],
//!   mass M [kg], inertia J [kg·m²], one spring k [N/m] and dashpot c [N·s/m] per axle,
//!   wheelbase W [m]. Front axle at the vehicle's x (VehicleBridge's Q2), rear at x − W (Q1):
//!   s_front = u − (W/2)θ − w, s_rear = u + (W/2)θ − w, Q = k·s + c·ṡ,
//!   M ü = M g − Q_front − Q_rear, J θ̈ = (W/2)(Q_front − Q_rear).
//! - `bogie`: body (z_c, θ_c; body_mass M_c, body_inertia J_c), two bogies i = 1 (front),
//!   2 (rear) (z_bi, θ_bi; bogie_mass m_b, bogie_inertia J_b), centres a = bogie_distance/2
//!   ahead of / behind the body centre, wheelsets b = axle_distance/2 ahead of / behind each
//!   bogie centre; the body centre is b + a behind the vehicle's front axle. Secondary
//!   suspension (k_s, c_s): s_s1 = z_c − a θ_c − z_b1, s_s2 = z_c + a θ_c − z_b2,
//!   F_si = k_s s_si + c_s ṡ_si. Primary (k_p, c_p) per wheelset: s = z_bi ∓ b θ_bi − w(x),
//!   Q = m_w g + k_p s + c_p ṡ (wheelset inertia neglected; its weight m_w g acts on the rail).
//!   M_c z̈_c = M_c g − F_s1 − F_s2,  J_c θ̈_c = a (F_s1 − F_s2),
//!   m_b z̈_bi = m_b g + F_si − Q_i,front − Q_i,rear,  J_b θ̈_bi = b (Q_i,front − Q_i,rear).
//!   The static contact force is (M_c/4 + m_b/2 + m_w)·g.
//!
//! In every sprung case ṡ = (rate of the suspension point) − ∂w/∂t − χ·v·∂w/∂x, χ = 1 for
//! `contact.totalDerivative` (the rate of s itself), χ = 0 for the thesis' partial derivative.
//!
//! # The coupled system
//!
//! With y = (q₁…q_N, all vehicle DOFs) the system is M ÿ + C(t) ẏ + K(t) y = F(t): the beam
//! block is diagonal (m_b, 2ζωₙm_b, ωₙ²m_b, see [`super::modes`]), each vehicle a small
//! constant block (its suspension between its own DOFs), and every sprung axle k on the beam
//! adds one rank-one term: with gₖ = (−φ(xₖ), ĝₖ) (ĝₖ the suspension point's participation in
//! the vehicle DOFs) and eₖ = (−χ·v·φ′(xₖ), 0), Qₖ = Q₀ₖ + kₖ gₖ·y + cₖ(gₖ·ẏ + eₖ·y); the
//! generalized force is −Σₖ gₖ Qₖ. Axles off the beam couple only their own vehicle (ĝₖ ĝₖᵀ
//! terms, constant), so they belong to the vehicle block. Generalized-α with the coefficients
//! at t_{n+1−αf} (exactly as [`super::simulation`]) solves per step
//!
//!   S a_{n+1} = r,   S = D + Σ_{k on beam} gₖ rₖᵀ,   rₖ = μₖ gₖ + νₖ eₖ,
//!   μₖ = (1−αf)(hγ cₖ + h²β kₖ),   νₖ = (1−αf) h²β cₖ,
//!
//! D = beam diagonal ⊕ per-vehicle blocks (factored once per segment and step size), and
//! Woodbury reduces it to an A×A dense solve (A = sprung axles on the beam) plus passes over
//! the modes: O(N·A²) for the capacitance matrix, O(A³) for its LU, O(vehicle DOFs) for the
//! blocks. When more sprung axles than modes are on the beam (A > N, long trains on short
//! spans) the vehicle DOFs are eliminated instead and the N×N Schur complement on the modes is
//! solved, O(N²·A + N³) (see `schur_solve`; [`DenseSolver`] forces either). No allocation
//! per step. Steps end exactly at every axle's entry (offsetₖ/v) and
//! exit ((offsetₖ + L)/v); there the acceleration is made consistent again.
//!
//! In D each mode takes the mass m̃ₙ and damping c̃ₙ tuned to the regular step h
//! ([`GenAlpha::tuned_mass_damping`]: the step then advances the mode's free vibration
//! exactly, with no phase drift); the stiffness, the contact and every output keep the
//! physical values.

// The small dense loops index several arrays with the same (mode, DOF) indices, as the
// equations do; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

use super::free_vibration::{oscillator, BeamModes, FreeVehicle, StateMatrix};
use super::integrator::GenAlpha;
use super::modes::{natural_frequencies, shapes_and_slopes_from};
use super::params::{ParamError, Params};
use super::simulation::{
    Hermite, Section, SimError, RESOLVED_FREQUENCY, RESOLVED_MODES, STEPS_PER_PERIOD,
};
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

mod mid_span;
pub mod ode;

pub use mid_span::{MidSpanSample, MidSpanSampler};

/// Largest number of DOFs of one vehicle (bogie: body + two bogies, bounce and pitch each).
const MAX_DOF: usize = 6;

/// Regular steps between two direct evaluations of the contact phases (see
/// `TrainSimulation::regular_phases`).
pub(super) const PHASE_BLOCK: u64 = 16;

/// A train: vehicles in order, the first one leading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Train {
    pub name: String,
    pub vehicles: Vec<VehicleSpec>,
}

/// One vehicle of a train.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Distance of this vehicle's front axle behind the train's leading axle [m] (≥ 0; 0 for
    /// the first vehicle).
    pub offset: f64,
    pub model: VehicleModel,
}

/// The vehicle models (see the module documentation for their equations).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VehicleModel {
    /// Moving constant forces.
    Force {
        /// Distances behind the vehicle's front axle [m], strictly increasing, first 0.
        axles: Vec<f64>,
        /// Load of each axle [N].
        loads: Vec<f64>,
    },
    /// The thesis' 2-DOF car.
    TwoDof {
        /// Body mass M [kg].
        mass: f64,
        /// Pitch inertia J [kg·m²].
        inertia: f64,
        /// Spring k per axle [N/m].
        stiffness: f64,
        /// Dashpot c per axle [N·s/m].
        damping: f64,
        /// Wheelbase W [m].
        wheelbase: f64,
    },
    /// Car body on two two-axle bogies with primary and secondary suspension.
    Bogie {
        /// M_c [kg].
        body_mass: f64,
        /// J_c [kg·m²].
        body_inertia: f64,
        /// m_b, each bogie [kg].
        bogie_mass: f64,
        /// J_b, each bogie [kg·m²].
        bogie_inertia: f64,
        /// m_w, each wheelset [kg] (weight only).
        wheelset_mass: f64,
        /// k_s per bogie [N/m].
        secondary_stiffness: f64,
        /// c_s per bogie [N·s/m].
        secondary_damping: f64,
        /// k_p per wheelset [N/m].
        primary_stiffness: f64,
        /// c_p per wheelset [N·s/m].
        primary_damping: f64,
        /// 2a, distance between the bogie centres [m].
        bogie_distance: f64,
        /// 2b, distance between the wheelsets of one bogie [m].
        axle_distance: f64,
    },
}

impl VehicleModel {
    /// Axle distances behind the vehicle's front axle [m], front to rear.
    pub fn axle_distances(&self) -> Vec<f64> {
        match self {
            VehicleModel::Force { axles, .. } => axles.clone(),
            VehicleModel::TwoDof { wheelbase, .. } => vec![0.0, *wheelbase],
            VehicleModel::Bogie {
                bogie_distance,
                axle_distance,
                ..
            } => vec![
                0.0,
                *axle_distance,
                *bogie_distance,
                bogie_distance + axle_distance,
            ],
        }
    }

    /// Static axle loads on rigid rails [N], front to rear.
    pub fn static_loads(&self, gravity: f64) -> Vec<f64> {
        match self {
            VehicleModel::Force { loads, .. } => loads.clone(),
            VehicleModel::TwoDof { mass, .. } => vec![0.5 * mass * gravity; 2],
            VehicleModel::Bogie {
                body_mass,
                bogie_mass,
                wheelset_mass,
                ..
            } => vec![(0.25 * body_mass + 0.5 * bogie_mass + wheelset_mass) * gravity; 4],
        }
    }

    /// The model's name as in the train files: `force`, `two-dof` or `bogie`.
    pub fn kind(&self) -> &'static str {
        match self {
            VehicleModel::Force { .. } => "force",
            VehicleModel::TwoDof { .. } => "two-dof",
            VehicleModel::Bogie { .. } => "bogie",
        }
    }
}

/// How each step's coupled system is reduced to a dense solve. Both are exact; they differ in
/// rounding and cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DenseSolver {
    /// Woodbury while the sprung axles on the beam are at most the modes, Schur beyond.
    #[default]
    Auto,
    /// Woodbury: an A×A capacitance matrix, O(N·A² + A³).
    Woodbury,
    /// Schur complement on the modes: an N×N matrix, O(N²·A + N³).
    Schur,
}

/// A train that cannot be simulated: which vehicle (1-based), which key, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainError {
    /// 1-based vehicle index (0: the train as a whole).
    pub vehicle: usize,
    pub key: &'static str,
    pub message: String,
}

impl fmt::Display for TrainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.vehicle == 0 {
            write!(f, "train: {}: {}", self.key, self.message)
        } else {
            write!(
                f,
                "vehicle {}: {}: {}",
                self.vehicle, self.key, self.message
            )
        }
    }
}

impl std::error::Error for TrainError {}

/// Why a [`TrainSimulation`] could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum TrainSetupError {
    Params(ParamError),
    Train(TrainError),
}

impl fmt::Display for TrainSetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrainSetupError::Params(e) => e.fmt(f),
            TrainSetupError::Train(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for TrainSetupError {}

impl Train {
    /// A one-vehicle train of the thesis' car with the parameters' vehicle.
    pub fn two_dof(p: &Params) -> Train {
        let v = &p.vehicle;
        Train {
            name: "two-dof".to_string(),
            vehicles: vec![VehicleSpec {
                offset: 0.0,
                model: VehicleModel::TwoDof {
                    mass: v.mass,
                    inertia: v.inertia,
                    stiffness: v.stiffness,
                    damping: v.damping,
                    wheelbase: v.wheelbase,
                },
            }],
        }
    }

    /// Checks every value; errors name the vehicle (1-based) and the key.
    pub fn validate(&self) -> Result<(), TrainError> {
        let err = |vehicle: usize, key: &'static str, message: String| {
            Err(TrainError {
                vehicle,
                key,
                message,
            })
        };
        if self.vehicles.is_empty() {
            return err(0, "vehicles", "a train needs at least one vehicle".into());
        }
        let mut rear_of_previous = f64::NEG_INFINITY;
        for (i, spec) in self.vehicles.iter().enumerate() {
            let j = i + 1;
            if !(spec.offset.is_finite() && spec.offset >= 0.0) {
                return err(
                    j,
                    "offset",
                    format!("must be finite and ≥ 0, got {}", spec.offset),
                );
            }
            if i == 0 && spec.offset != 0.0 {
                return err(
                    j,
                    "offset",
                    format!(
                        "the first vehicle leads the train: must be 0, got {}",
                        spec.offset
                    ),
                );
            }
            let positive = |key: &'static str, x: f64| {
                if x.is_finite() && x > 0.0 {
                    Ok(())
                } else {
                    err(j, key, format!("must be positive and finite, got {x}"))
                }
            };
            let non_negative = |key: &'static str, x: f64| {
                if x.is_finite() && x >= 0.0 {
                    Ok(())
                } else {
                    err(j, key, format!("must be finite and ≥ 0, got {x}"))
                }
            };
            match &spec.model {
                VehicleModel::Force { axles, loads } => {
                    if axles.is_empty() {
                        return err(j, "axles", "a force vehicle needs at least one axle".into());
                    }
                    if axles.len() != loads.len() {
                        return err(
                            j,
                            "loads",
                            format!("{} loads for {} axles", loads.len(), axles.len()),
                        );
                    }
                    if axles[0] != 0.0 {
                        return err(j, "axles", format!("the first must be 0, got {}", axles[0]));
                    }
                    for (k, w) in axles.windows(2).enumerate() {
                        if !(w[1].is_finite() && w[1] > w[0]) {
                            return err(
                                j,
                                "axles",
                                format!(
                                    "must be finite and strictly increasing: axle {} at {} after {}",
                                    k + 2,
                                    w[1],
                                    w[0]
                                ),
                            );
                        }
                    }
                    for &p in loads {
                        non_negative("loads", p)?;
                    }
                }
                VehicleModel::TwoDof {
                    mass,
                    inertia,
                    stiffness,
                    damping,
                    wheelbase,
                } => {
                    positive("mass", *mass)?;
                    positive("inertia", *inertia)?;
                    positive("stiffness", *stiffness)?;
                    non_negative("damping", *damping)?;
                    positive("wheelbase", *wheelbase)?;
                }
                VehicleModel::Bogie {
                    body_mass,
                    body_inertia,
                    bogie_mass,
                    bogie_inertia,
                    wheelset_mass,
                    secondary_stiffness,
                    secondary_damping,
                    primary_stiffness,
                    primary_damping,
                    bogie_distance,
                    axle_distance,
                } => {
                    positive("body_mass", *body_mass)?;
                    positive("body_inertia", *body_inertia)?;
                    positive("bogie_mass", *bogie_mass)?;
                    positive("bogie_inertia", *bogie_inertia)?;
                    non_negative("wheelset_mass", *wheelset_mass)?;
                    positive("secondary_stiffness", *secondary_stiffness)?;
                    non_negative("secondary_damping", *secondary_damping)?;
                    positive("primary_stiffness", *primary_stiffness)?;
                    non_negative("primary_damping", *primary_damping)?;
                    positive("bogie_distance", *bogie_distance)?;
                    positive("axle_distance", *axle_distance)?;
                    if axle_distance >= bogie_distance {
                        return err(
                            j,
                            "axle_distance",
                            format!(
                                "the bogies' wheelsets overlap: axle_distance {axle_distance} ≥ \
                                 bogie_distance {bogie_distance}"
                            ),
                        );
                    }
                }
            }
            if spec.offset <= rear_of_previous {
                return err(
                    j,
                    "offset",
                    format!(
                        "overlaps the vehicle ahead: front axle at {} m behind the leading \
                         axle, the vehicle ahead's last axle at {} m",
                        spec.offset, rear_of_previous
                    ),
                );
            }
            let d = spec.model.axle_distances();
            rear_of_previous = spec.offset + d[d.len() - 1];
        }
        Ok(())
    }

    /// Total number of axles.
    pub fn axle_count(&self) -> usize {
        self.vehicles
            .iter()
            .map(|v| v.model.axle_distances().len())
            .sum()
    }

    /// Distance of every axle behind the leading one, train order [m].
    pub fn axle_offsets(&self) -> Vec<f64> {
        self.vehicles
            .iter()
            .flat_map(|v| {
                v.model
                    .axle_distances()
                    .into_iter()
                    .map(move |d| v.offset + d)
            })
            .collect()
    }

    /// Static contact force of every axle on rigid rails, train order [N].
    pub fn static_loads(&self, gravity: f64) -> Vec<f64> {
        self.vehicles
            .iter()
            .flat_map(|v| v.model.static_loads(gravity))
            .collect()
    }

    /// Distance of the last axle behind the leading one [m].
    pub fn length(&self) -> f64 {
        self.vehicles
            .last()
            .map(|v| v.offset + v.model.axle_distances().last().copied().unwrap_or(0.0))
            .unwrap_or(0.0)
    }
}

/// The state at one grid point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainGridPoint {
    /// Time [s].
    pub t: f64,
    /// Modal coordinates [m], rates [m/s], (algorithmic) accelerations [m/s²].
    pub q: Vec<f64>,
    pub q_rate: Vec<f64>,
    pub q_acc: Vec<f64>,
    /// All vehicle DOFs in train order (two-dof: u, θ; bogie: z_c, θ_c, z_b1, θ_b1, z_b2,
    /// θ_b2), their rates and accelerations.
    pub y: Vec<f64>,
    pub y_rate: Vec<f64>,
    pub y_acc: Vec<f64>,
}

impl TrainGridPoint {
    /// Copies `other` into `self` without allocating (`derive(Clone)`'s `clone_from` would
    /// reallocate); the lengths must match.
    fn copy_from(&mut self, other: &TrainGridPoint) {
        self.t = other.t;
        self.q.copy_from_slice(&other.q);
        self.q_rate.copy_from_slice(&other.q_rate);
        self.q_acc.copy_from_slice(&other.q_acc);
        self.y.copy_from_slice(&other.y);
        self.y_rate.copy_from_slice(&other.y_rate);
        self.y_acc.copy_from_slice(&other.y_acc);
    }
}

/// Everything that evolves in time; serializable, and a restored state continues bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Output time [s], `prev.t ≤ time ≤ next.t`.
    pub time: f64,
    /// Contact segment `next` belongs to.
    pub segment: usize,
    /// Steps taken inside that segment to reach `next`.
    pub step_in_segment: u64,
    pub prev: TrainGridPoint,
    pub next: TrainGridPoint,
    /// Error-controlled step only: the level of the next step's size on the ladder
    /// h₀·2^(level/4). Then the steps taken so far, and those rejected by the error control.
    pub level: i32,
    pub accepted: u64,
    pub rejected: u64,
}

/// Outputs at the current time.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TrainOutputs {
    /// Time [s].
    pub time: f64,
    /// Mid-span deflection [m], its rate [m/s] and acceleration [m/s²] (a_mid from the
    /// modal equations at the interpolated state, as in `Simulation`).
    pub w_mid: f64,
    pub w_mid_rate: f64,
    pub a_mid: f64,
    /// Mid-span bending moment −EI ∂²w/∂x² [N·m] and shear −EI ∂³w/∂x³ [N].
    pub m_mid: f64,
    pub shear_mid: f64,
    /// Contact force of every axle, train order, front to rear [N].
    pub forces: Vec<f64>,
    /// Position of every axle [m].
    pub positions: Vec<f64>,
    /// Body vertical acceleration at the centre of gravity per vehicle [m/s²] (0 for force).
    pub body_acc: Vec<f64>,
}

/// The modal state at the current time, for post-processing at any section (the EN check).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModalOutputs {
    /// Time [s].
    pub time: f64,
    /// Modal coordinates qₙ [m] and rates q̇ₙ [m/s], interpolated as the other outputs.
    pub q: Vec<f64>,
    pub q_rate: Vec<f64>,
    /// q̈ₙ = (fₙ − cₙq̇ₙ − kₙqₙ)/m_b from the modal equations [m/s²] (as a_mid).
    pub q_acc: Vec<f64>,
    /// Modal forces fₙ = Σₖ Qₖ φₙ(xₖ) over the axles on the beam [N].
    pub modal_force: Vec<f64>,
    /// Contact force of every axle [N], its position [m] and every vehicle's body
    /// acceleration [m/s²], as in [`TrainOutputs`].
    pub forces: Vec<f64>,
    pub positions: Vec<f64>,
    pub body_acc: Vec<f64>,
}

#[derive(Clone, Debug)]
struct VehicleDyn {
    /// First DOF in the vehicle vector and number of DOFs (0, 2 or 6).
    start: usize,
    ndof: usize,
    mass: [f64; MAX_DOF],
    /// Internal (suspension between own DOFs) stiffness and damping.
    k: [[f64; MAX_DOF]; MAX_DOF],
    c: [[f64; MAX_DOF]; MAX_DOF],
    /// Gravity on each DOF [N].
    f: [f64; MAX_DOF],
    axles: std::ops::Range<usize>,
}

#[derive(Clone, Debug)]
struct AxleDyn {
    vehicle: usize,
    /// Distance behind the leading axle [m].
    offset: f64,
    k: f64,
    c: f64,
    /// Constant part of the contact force [N] (force: P; bogie: m_w g).
    q0: f64,
    /// Participation of the suspension point in the vehicle's DOFs.
    g: [f64; MAX_DOF],
    sprung: bool,
}

#[derive(Clone, Debug)]
struct Model {
    n: usize,
    length: f64,
    ei: f64,
    speed: f64,
    chi: f64,
    modal_mass: f64,
    beam_damping: Vec<f64>,
    beam_stiffness: Vec<f64>,
    step: f64,
    /// Each mode's mass and damping as the stepper uses them: [`GenAlpha::tuned_mass_damping`]
    /// for the regular step `step` (`tuned`: every step of that size and the consistent
    /// accelerations), else the physical ones (`plain`: the one shorter step that ends a
    /// segment, whose error does not accumulate like a phase error; with the error control
    /// `tuned` holds the physical ones too).
    tuned_mass: Vec<f64>,
    tuned_damping: Vec<f64>,
    plain_mass: Vec<f64>,
    /// sin, cos of the phase πv·h/L every axle advances in one regular step.
    step_phase: (f64, f64),
    vehicles: Vec<VehicleDyn>,
    axles: Vec<AxleDyn>,
    ndof: usize,
    boundaries: Vec<f64>,
    /// Axles on the beam per segment (increasing index) and the same as flags.
    on_beam: Vec<Vec<usize>>,
    on_flag: Vec<Vec<bool>>,
    /// Per segment: the positions in `on_beam` of the sprung axles on the beam (the Woodbury
    /// set), and the sprung axles off the beam (on rigid rails).
    sprung_on: Vec<Vec<usize>>,
    sprung_off: Vec<Vec<usize>>,
    max_on: usize,
    initial_y: Vec<f64>,
    ga: GenAlpha,
    dense: DenseSolver,
    /// Whether one to four sprung axles on the beam take the fused step (`step_few`; off
    /// only in a test that compares it with the general path).
    fused: bool,
    /// The error control (`solver.step = 0` with `solver.tolerance > 0`), else `None`.
    control: Option<StepControl>,
    /// Every vehicle over rigid rails, for the free vibration after the last exit, and the
    /// first identical vehicle before it (whose exp(Aτ) it shares).
    free_vehicles: Vec<FreeVehicle>,
    free_same_as: Vec<Option<usize>>,
    /// Whether the last segment (no axle on the beam) is evaluated in closed form.
    closed_form_free: bool,
    /// The beam's modes as free oscillators (`None` for ζ = 1: one [`oscillator`] per mode).
    free_modes: Option<BeamModes>,
    /// The mode shapes' factors at L/2 ([`section_shape`], as for any other section).
    mid_shape: Vec<[f64; 4]>,
}

/// The error-controlled step: h = h₀·2^(level/4) on a ladder of quarter octaves from the
/// rule-based step h₀ (`Model::step`), so that the factored blocks are reused while the level
/// holds.
#[derive(Clone, Copy, Debug)]
struct StepControl {
    tolerance: f64,
    /// Highest level (h ≤ L/(2Nv), the quarter-wave bound of the automatic step, and ≤ 1 s).
    max_level: i32,
    /// |β − 1/6|: the local displacement error of a step is about |β − 1/6|·h²·|a_{n+1} − a_n|.
    error_coefficient: f64,
    /// The force the errors are measured against: the largest total static axle load on the
    /// beam in any segment [N] (1 N for an unloaded beam).
    force_scale: f64,
}

/// Lowest level of the step ladder: h₀·2⁻²⁰.
const MIN_LEVEL: i32 = -80;

impl StepControl {
    /// The step of `level` [s].
    fn step(h0: f64, level: i32) -> f64 {
        h0 * (f64::from(level) / 4.0).exp2()
    }

    /// Level change proposed by an error of `error` relative to the tolerance: the local
    /// error is O(h³), so h may change by 0.9·(tol/error)^(1/3); rounded down to the ladder.
    fn level_change(&self, error: f64) -> i32 {
        let factor = 0.9 * (self.tolerance / error.max(1e-300)).cbrt();
        (4.0 * factor.log2()).floor().clamp(-12.0, 2.0) as i32
    }
}

fn build_vehicles(train: &Train, gravity: f64) -> (Vec<VehicleDyn>, Vec<AxleDyn>, Vec<f64>) {
    let mut vehicles = Vec::new();
    let mut axles = Vec::new();
    let mut y0 = Vec::new();
    let zero = [[0.0; MAX_DOF]; MAX_DOF];
    for (vi, spec) in train.vehicles.iter().enumerate() {
        let start = y0.len();
        let first_axle = axles.len();
        let d = spec.model.axle_distances();
        let mut axle = |g: [f64; MAX_DOF], k: f64, c: f64, q0: f64, dist: f64, sprung: bool| {
            axles.push(AxleDyn {
                vehicle: vi,
                offset: spec.offset + dist,
                k,
                c,
                q0,
                g,
                sprung,
            })
        };
        let (ndof, mass, k, c, f) = match &spec.model {
            VehicleModel::Force { axles: ax, loads } => {
                for (&dist, &p) in ax.iter().zip(loads) {
                    axle([0.0; MAX_DOF], 0.0, 0.0, p, dist, false);
                }
                (0, [0.0; MAX_DOF], zero, zero, [0.0; MAX_DOF])
            }
            VehicleModel::TwoDof {
                mass,
                inertia,
                stiffness,
                damping,
                wheelbase,
            } => {
                let half = 0.5 * wheelbase;
                axle(
                    [1.0, -half, 0.0, 0.0, 0.0, 0.0],
                    *stiffness,
                    *damping,
                    0.0,
                    0.0,
                    true,
                );
                axle(
                    [1.0, half, 0.0, 0.0, 0.0, 0.0],
                    *stiffness,
                    *damping,
                    0.0,
                    d[1],
                    true,
                );
                y0.extend([mass * gravity / (2.0 * stiffness), 0.0]);
                let mut m = [0.0; MAX_DOF];
                m[0] = *mass;
                m[1] = *inertia;
                let mut f = [0.0; MAX_DOF];
                f[0] = mass * gravity;
                (2, m, zero, zero, f)
            }
            VehicleModel::Bogie {
                body_mass,
                body_inertia,
                bogie_mass,
                bogie_inertia,
                wheelset_mass,
                secondary_stiffness,
                secondary_damping,
                primary_stiffness,
                primary_damping,
                bogie_distance,
                axle_distance,
            } => {
                let (a, b) = (0.5 * bogie_distance, 0.5 * axle_distance);
                let (kp, cp) = (*primary_stiffness, *primary_damping);
                let qw = wheelset_mass * gravity;
                axle([0.0, 0.0, 1.0, -b, 0.0, 0.0], kp, cp, qw, d[0], true);
                axle([0.0, 0.0, 1.0, b, 0.0, 0.0], kp, cp, qw, d[1], true);
                axle([0.0, 0.0, 0.0, 0.0, 1.0, -b], kp, cp, qw, d[2], true);
                axle([0.0, 0.0, 0.0, 0.0, 1.0, b], kp, cp, qw, d[3], true);
                // Secondary: s₁ = z_c − aθ_c − z_b1, s₂ = z_c + aθ_c − z_b2.
                let h = [
                    [1.0, -a, -1.0, 0.0, 0.0, 0.0],
                    [1.0, a, 0.0, 0.0, -1.0, 0.0],
                ];
                let mut k = zero;
                let mut c = zero;
                for hv in &h {
                    for r in 0..MAX_DOF {
                        for s in 0..MAX_DOF {
                            k[r][s] += secondary_stiffness * hv[r] * hv[s];
                            c[r][s] += secondary_damping * hv[r] * hv[s];
                        }
                    }
                }
                let zb = (0.5 * body_mass + bogie_mass) * gravity / (2.0 * kp);
                let zc = zb + body_mass * gravity / (2.0 * secondary_stiffness);
                y0.extend([zc, 0.0, zb, 0.0, zb, 0.0]);
                let m = [
                    *body_mass,
                    *body_inertia,
                    *bogie_mass,
                    *bogie_inertia,
                    *bogie_mass,
                    *bogie_inertia,
                ];
                let f = [
                    body_mass * gravity,
                    0.0,
                    bogie_mass * gravity,
                    0.0,
                    bogie_mass * gravity,
                    0.0,
                ];
                (6, m, k, c, f)
            }
        };
        vehicles.push(VehicleDyn {
            start,
            ndof,
            mass,
            k,
            c,
            f,
            axles: first_axle..axles.len(),
        });
    }
    (vehicles, axles, y0)
}

/// Circular frequencies of one vehicle's suspension over rigid rails [rad/s]: two-dof
/// √(2k/M) and √(2k(W/2)²/J) exactly as [`super::vehicle::suspension_frequencies`]; bogie
/// the square roots of the eigenvalues of M⁻¹K (body and bogie bounce and pitch); none for
/// force vehicles.
pub fn suspension_frequencies(model: &VehicleModel) -> Vec<f64> {
    match model {
        VehicleModel::Force { .. } => Vec::new(),
        VehicleModel::TwoDof {
            mass,
            inertia,
            stiffness,
            wheelbase,
            ..
        } => {
            let half = 0.5 * wheelbase;
            vec![
                (2.0 * stiffness / mass).sqrt(),
                (2.0 * stiffness * half * half / inertia).sqrt(),
            ]
        }
        VehicleModel::Bogie { .. } => {
            let spec = Train {
                name: String::new(),
                vehicles: vec![VehicleSpec {
                    offset: 0.0,
                    model: model.clone(),
                }],
            };
            let (veh, axles, _) = build_vehicles(&spec, 0.0);
            let v = &veh[0];
            let n = v.ndof;
            let mut k = DMatrix::<f64>::zeros(n, n);
            for r in 0..n {
                for s in 0..n {
                    let mut x = v.k[r][s];
                    for a in &axles {
                        x += a.k * a.g[r] * a.g[s];
                    }
                    // M^{-1/2} K M^{-1/2}: symmetric, same eigenvalues as M⁻¹K.
                    k[(r, s)] = x / (v.mass[r] * v.mass[s]).sqrt();
                }
            }
            SymmetricEigen::new(k)
                .eigenvalues
                .iter()
                .map(|&l| l.max(0.0).sqrt())
                .collect()
        }
    }
}

/// The automatic step of the coupled stepper: [`tuned_steps_per_period`] steps per period of
/// the fastest of every vehicle's suspension modes over rigid rails, the beam modes up to
/// 30 Hz (at least 3) and the load's travel over their half-waves, and at most L/(2Nv).
pub fn automatic_step(p: &Params, train: &Train) -> f64 {
    let omega = natural_frequencies(
        p.beam.modes.max(1) as usize,
        p.beam.length,
        p.beam.ei,
        p.mass_per_length(),
    );
    automatic_step_with(p, train, &omega)
}

fn automatic_step_with(p: &Params, train: &Train, omega: &[f64]) -> f64 {
    let suspension = train
        .vehicles
        .iter()
        .flat_map(|v| suspension_frequencies(&v.model))
        .fold(0.0f64, f64::max);
    let first = RESOLVED_MODES.min(omega.len());
    let band = (2.0 * PI * RESOLVED_FREQUENCY).max(omega[first - 1]);
    let resolved = omega.iter().take_while(|&&w| w <= band).count().max(first);
    let beam = omega[resolved - 1];
    let travel = resolved as f64 * PI * p.vehicle.speed / p.beam.length;
    let fastest = suspension.max(beam).max(travel);
    let quarter_wave = p.beam.length / (2.0 * omega.len() as f64 * p.vehicle.speed);
    (2.0 * PI / (tuned_steps_per_period(p.solver.rho_infinity) * fastest)).min(quarter_wave)
}

/// Steps per period of the automatic step: with the modes tuned (their free vibration exact)
/// and ρ∞ ≥ 0.8, [`TUNED_STEPS_PER_PERIOD`] meet the accuracy targets of docs/integrator.md;
/// below, the scheme's own dissipation of the undamped upper modes spoils a_mid at that step,
/// and the halves' [`STEPS_PER_PERIOD`] are kept.
pub fn tuned_steps_per_period(rho_infinity: f64) -> f64 {
    if rho_infinity >= TUNED_RHO_INFINITY {
        TUNED_STEPS_PER_PERIOD
    } else {
        STEPS_PER_PERIOD
    }
}

/// Steps per period of the fastest resolved motion for the coupled stepper at ρ∞ ≥
/// [`TUNED_RHO_INFINITY`].
pub const TUNED_STEPS_PER_PERIOD: f64 = 100.0;

/// The smallest ρ∞ at which [`TUNED_STEPS_PER_PERIOD`] meet the accuracy targets.
pub const TUNED_RHO_INFINITY: f64 = 0.8;

impl Model {
    fn new(p: &Params, train: &Train) -> Model {
        let n = p.beam.modes as usize;
        let rho_a = p.mass_per_length();
        let length = p.beam.length;
        let modal_mass = 0.5 * rho_a * length;
        let omega = natural_frequencies(n, length, p.beam.ei, rho_a);
        let zeta = p.beam.damping_ratio;
        let beam_damping: Vec<f64> = omega.iter().map(|w| 2.0 * zeta * w * modal_mass).collect();
        let beam_stiffness: Vec<f64> = omega.iter().map(|w| w * w * modal_mass).collect();
        let v = p.vehicle.speed;
        let (vehicles, axles, initial_y) = build_vehicles(train, p.gravity);
        let static_loads = train.static_loads(p.gravity);

        // Every axle's entry and exit, in order; equal times collapse into one boundary.
        let mut events: Vec<f64> = axles
            .iter()
            .flat_map(|a| [a.offset / v, (a.offset + length) / v])
            .collect();
        events.sort_by(f64::total_cmp);
        let mut boundaries = vec![0.0];
        for e in events {
            if e > *boundaries.last().unwrap_or(&0.0) {
                boundaries.push(e);
            }
        }
        boundaries.push(f64::INFINITY);
        let on_flag: Vec<Vec<bool>> = boundaries
            .windows(2)
            .map(|seg| {
                let mid = if seg[1].is_finite() {
                    0.5 * (seg[0] + seg[1])
                } else {
                    seg[0] + 1.0
                };
                axles
                    .iter()
                    .map(|a| {
                        let x = v * mid - a.offset;
                        0.0 < x && x < length
                    })
                    .collect()
            })
            .collect();
        let on_beam: Vec<Vec<usize>> = on_flag
            .iter()
            .map(|f| (0..f.len()).filter(|&i| f[i]).collect())
            .collect();
        let max_on = on_beam.iter().map(Vec::len).max().unwrap_or(0);
        let sprung_on = on_beam
            .iter()
            .map(|on| (0..on.len()).filter(|&j| axles[on[j]].sprung).collect())
            .collect();
        let sprung_off = on_flag
            .iter()
            .map(|f| {
                (0..axles.len())
                    .filter(|&ai| axles[ai].sprung && !f[ai])
                    .collect()
            })
            .collect();
        let step = if p.solver.step > 0.0 {
            p.solver.step
        } else {
            automatic_step_with(p, train, &omega)
        };
        let control = (p.solver.step == 0.0 && p.solver.tolerance > 0.0).then(|| {
            let quarter_wave = length / (2.0 * n as f64 * v);
            let h_max = quarter_wave.min(1.0);
            let ga = GenAlpha::new(p.solver.rho_infinity);
            let force_scale = on_beam
                .iter()
                .map(|on| on.iter().map(|&ai| static_loads[ai]).sum::<f64>())
                .fold(0.0f64, f64::max);
            StepControl {
                tolerance: p.solver.tolerance,
                max_level: ((4.0 * (h_max / step).log2()).floor() as i32).clamp(0, 400),
                error_coefficient: (ga.beta - 1.0 / 6.0).abs(),
                force_scale: if force_scale > 0.0 { force_scale } else { 1.0 },
            }
        });
        // The error control's steps change all the time; it keeps the physical values.
        let ga = GenAlpha::new(p.solver.rho_infinity);
        let (tuned_mass, tuned_damping): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| {
                let physical = (modal_mass, beam_damping[i]);
                if control.is_some() {
                    physical
                } else {
                    ga.tuned_mass_damping(step, (modal_mass, beam_damping[i], beam_stiffness[i]))
                }
            })
            .unzip();
        let free_vehicles = vehicles
            .iter()
            .map(|v| {
                let (mut k, mut c) = (v.k, v.c);
                for a in axles[v.axles.clone()].iter().filter(|a| a.sprung) {
                    for r in 0..v.ndof {
                        for s in 0..v.ndof {
                            k[r][s] += a.k * a.g[r] * a.g[s];
                            c[r][s] += a.c * a.g[r] * a.g[s];
                        }
                    }
                }
                FreeVehicle::new(v.ndof, &v.mass, &k, &c)
            })
            .collect();
        let free_same_as = (0..train.vehicles.len())
            .map(|i| (0..i).find(|&j| train.vehicles[j].model == train.vehicles[i].model))
            .collect();
        Model {
            n,
            length,
            ei: p.beam.ei,
            speed: v,
            chi: if p.contact.total_derivative { 1.0 } else { 0.0 },
            modal_mass,
            beam_damping,
            beam_stiffness,
            step,
            tuned_mass,
            tuned_damping,
            plain_mass: vec![modal_mass; n],
            step_phase: (PI / length * v * step).sin_cos(),
            ndof: initial_y.len(),
            vehicles,
            axles,
            boundaries,
            on_beam,
            on_flag,
            sprung_on,
            sprung_off,
            max_on,
            initial_y,
            ga: GenAlpha::new(p.solver.rho_infinity),
            dense: DenseSolver::Auto,
            fused: true,
            control,
            free_vehicles,
            free_same_as,
            closed_form_free: true,
            free_modes: BeamModes::new(omega[0], zeta, n),
            mid_shape: section_shape(PI / length, 0.5 * length, n),
        }
    }

    /// The modes' mass and damping for a step (see [`Model::tuned_mass`]).
    fn step_mass_damping(&self, tuned: bool) -> (&[f64], &[f64]) {
        if tuned {
            (&self.tuned_mass, &self.tuned_damping)
        } else {
            (&self.plain_mass, &self.beam_damping)
        }
    }

    fn initial_point(&self) -> TrainGridPoint {
        TrainGridPoint {
            t: 0.0,
            q: vec![0.0; self.n],
            q_rate: vec![0.0; self.n],
            q_acc: vec![0.0; self.n],
            y: self.initial_y.clone(),
            y_rate: vec![0.0; self.ndof],
            y_acc: vec![0.0; self.ndof],
        }
    }
}

/// Step coefficients: (αm, αf, γ, β); α = 0 with h = 0 gives the consistent acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Coefs {
    am: f64,
    af: f64,
    gamma: f64,
    beta: f64,
    h: f64,
    /// Whether the modes take their tuned mass and damping ([`Model::tuned_mass`]).
    tuned: bool,
}

/// Scratch space, sized at construction; nothing is allocated per step.
#[derive(Clone, Debug)]
struct Workspace {
    /// Mode shapes and slopes of the axles on the beam, one row of N per axle.
    phi: Vec<f64>,
    dphi: Vec<f64>,
    q_known: Vec<f64>,
    r_known: Vec<f64>,
    rhs: Vec<f64>,
    dinv: Vec<f64>,
    dinv_key: Option<(u64, u64, u64, bool)>,
    y_pred: Vec<f64>,
    v_pred: Vec<f64>,
    y_known: Vec<f64>,
    v_known: Vec<f64>,
    vrhs: Vec<f64>,
    vx0: Vec<f64>,
    /// Inverse of each vehicle's block (row-major MAX_DOF × MAX_DOF).
    block_inv: Vec<[[f64; MAX_DOF]; MAX_DOF]>,
    block_key: Option<(usize, u64, u64, u64)>,
    /// D_v⁻¹ ĝ per axle, valid with `block_key`.
    dinv_g: Vec<[f64; MAX_DOF]>,
    /// Per sprung axle on the beam (Woodbury index): φ·x0, φ′·x0.
    phi_x0: Vec<f64>,
    dphi_x0: Vec<f64>,
    /// D_b⁻¹φ per sprung axle on the beam (Woodbury index), one row of N each.
    phid: Vec<f64>,
    cap: DMatrix<f64>,
    lambda: Vec<f64>,
    pivot: Vec<usize>,
    scratch: TrainGridPoint,
    /// sin, cos of πx/L at the step's contact time for each axle on the beam (segment order),
    /// and the (segment, step) they belong to when they came from a regular step.
    phase: Vec<(f64, f64)>,
    phase_key: Option<(usize, u64)>,
    /// The Schur path: vehicle blocks with every axle's contact spring, S_vv⁻¹ĝ per axle, the
    /// N×N matrix Z (0×0 unless some segment has more sprung axles on the beam than modes),
    /// ψ and the pivots.
    all_inv: Vec<[[f64; MAX_DOF]; MAX_DOF]>,
    all_g: Vec<[f64; MAX_DOF]>,
    all_key: Option<(u64, u64, u64, u64)>,
    z: DMatrix<f64>,
    psi: Vec<f64>,
    zpivot: Vec<usize>,
    /// exp(Aτ) per coupled vehicle in the free vibration (empty without coupled vehicles).
    free_exp: Vec<StateMatrix>,
}

impl Workspace {
    fn new(m: &Model) -> Workspace {
        let (n, a, nv) = (m.n, m.max_on, m.ndof);
        Workspace {
            phi: vec![0.0; n * a],
            dphi: vec![0.0; n * a],
            q_known: vec![0.0; n],
            r_known: vec![0.0; n],
            rhs: vec![0.0; n],
            dinv: vec![0.0; n],
            dinv_key: None,
            y_pred: vec![0.0; nv],
            v_pred: vec![0.0; nv],
            y_known: vec![0.0; nv],
            v_known: vec![0.0; nv],
            vrhs: vec![0.0; nv],
            vx0: vec![0.0; nv],
            block_inv: vec![[[0.0; MAX_DOF]; MAX_DOF]; m.vehicles.len()],
            block_key: None,
            dinv_g: vec![[0.0; MAX_DOF]; m.axles.len()],
            phi_x0: vec![0.0; a],
            dphi_x0: vec![0.0; a],
            phid: vec![0.0; n * a],
            cap: DMatrix::zeros(a, a),
            lambda: vec![0.0; a],
            pivot: vec![0; a],
            scratch: m.initial_point(),
            phase: vec![(0.0, 0.0); a],
            phase_key: None,
            all_inv: vec![[[0.0; MAX_DOF]; MAX_DOF]; m.vehicles.len()],
            all_g: vec![[0.0; MAX_DOF]; m.axles.len()],
            all_key: None,
            z: if m.max_on > n || m.dense == DenseSolver::Schur {
                DMatrix::zeros(n, n)
            } else {
                DMatrix::zeros(0, 0)
            },
            psi: vec![0.0; n],
            zpivot: vec![0; n],
            free_exp: if m
                .free_vehicles
                .iter()
                .any(|v| matches!(v, FreeVehicle::Coupled { .. }))
            {
                vec![StateMatrix::zeros(); m.vehicles.len()]
            } else {
                Vec::new()
            },
        }
    }
}

/// Inverts the symmetric positive definite leading `n × n` block of `a` by Gauss–Jordan
/// elimination with partial pivoting (no allocation).
fn invert_small(a: &[[f64; MAX_DOF]; MAX_DOF], n: usize) -> [[f64; MAX_DOF]; MAX_DOF] {
    let mut m = *a;
    let mut inv = [[0.0; MAX_DOF]; MAX_DOF];
    for (i, row) in inv.iter_mut().enumerate().take(n) {
        row[i] = 1.0;
    }
    for col in 0..n {
        let p = (col..n)
            .max_by(|&x, &y| m[x][col].abs().total_cmp(&m[y][col].abs()))
            .unwrap_or(col);
        m.swap(col, p);
        inv.swap(col, p);
        let d = 1.0 / m[col][col];
        for k in 0..n {
            m[col][k] *= d;
            inv[col][k] *= d;
        }
        for r in 0..n {
            if r != col {
                let f = m[r][col];
                if f != 0.0 {
                    for k in 0..n {
                        m[r][k] -= f * m[col][k];
                        inv[r][k] -= f * inv[col][k];
                    }
                }
            }
        }
    }
    inv
}

/// Solves the leading `s × s` system of `cap` in place (LU with partial pivoting, eliminated
/// column by column so the inner loops run down nalgebra's column-major storage), the right
/// side in `x[..s]` overwritten by the solution. Returns false if singular.
fn solve_dense(cap: &mut DMatrix<f64>, s: usize, x: &mut [f64], pivot: &mut [usize]) -> bool {
    let ld = cap.nrows();
    let a = cap.as_mut_slice();
    // One car's two axles (the thesis' case) and a single axle: Cramer's rule, the same
    // solution without the elimination's bookkeeping.
    if s == 1 {
        x[0] /= a[0];
        return a[0] != 0.0 && a[0].is_finite();
    }
    if s == 2 {
        let (a00, a10, a01, a11) = (a[0], a[1], a[ld], a[ld + 1]);
        let det = a00 * a11 - a01 * a10;
        if det == 0.0 || !det.is_finite() {
            return false;
        }
        let (b0, b1) = (x[0], x[1]);
        x[0] = (b0 * a11 - a01 * b1) / det;
        x[1] = (a00 * b1 - a10 * b0) / det;
        return true;
    }
    for k in 0..s {
        let col_k = k * ld;
        let mut p = k;
        let mut best = a[col_k + k].abs();
        for r in k + 1..s {
            let v = a[col_k + r].abs();
            if v > best {
                best = v;
                p = r;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        pivot[k] = p;
        if p != k {
            for c in 0..s {
                a.swap(c * ld + k, c * ld + p);
            }
            x.swap(k, p);
        }
        let d = 1.0 / a[col_k + k];
        for r in k + 1..s {
            a[col_k + r] *= d;
        }
        let (head, tail) = a.split_at_mut((k + 1) * ld);
        let l = &head[col_k + k + 1..col_k + s];
        for c in 0..s - k - 1 {
            let col = &mut tail[c * ld..c * ld + s];
            let u = col[k];
            if u != 0.0 {
                for (dst, &lr) in col[k + 1..s].iter_mut().zip(l) {
                    *dst -= lr * u;
                }
            }
        }
        let xk = x[k];
        for (xr, &lr) in x[k + 1..s].iter_mut().zip(l) {
            *xr -= lr * xk;
        }
    }
    for k in (0..s).rev() {
        let xk = x[k] / a[k * ld + k];
        x[k] = xk;
        let col = &a[k * ld..k * ld + k];
        for (xr, &u) in x[..k].iter_mut().zip(col) {
            *xr -= u * xk;
        }
    }
    true
}

/// One generalized-α step (or, with h = 0 and α = 0, the consistent acceleration) from
/// `from` to `to` at time `t_new`, in contact segment `seg`.
fn step(
    m: &Model,
    w: &mut Workspace,
    from: &TrainGridPoint,
    to: &mut TrainGridPoint,
    t_new: f64,
    seg: usize,
    co: Coefs,
) -> Result<(), SimError> {
    let Coefs {
        am,
        af,
        gamma,
        beta,
        h,
        tuned,
    } = co;
    let hh_beta = h * h * beta;
    let h_gamma = h * gamma;
    let pred_acc = h * h * (0.5 - beta);
    let pred_rate = h * (1.0 - gamma);
    let n = m.n;
    let on = &m.on_beam[seg];
    let flags = &m.on_flag[seg];
    let vchi = m.chi * m.speed;

    let (mass, damping) = m.step_mass_damping(tuned);
    let key = (h.to_bits(), am.to_bits(), af.to_bits(), tuned);
    if w.dinv_key != Some(key) {
        for i in 0..n {
            let d = (1.0 - am) * mass[i]
                + (1.0 - af) * (h_gamma * damping[i] + hh_beta * m.beam_stiffness[i]);
            w.dinv[i] = 1.0 / d;
        }
        w.dinv_key = Some(key);
    }
    let bkey = (seg, key.0, key.1, key.2);
    if w.block_key != Some(bkey) {
        for (vi, v) in m.vehicles.iter().enumerate() {
            if v.ndof == 0 {
                continue;
            }
            let mut b = [[0.0; MAX_DOF]; MAX_DOF];
            for r in 0..v.ndof {
                for s in 0..v.ndof {
                    b[r][s] = (1.0 - af) * (h_gamma * v.c[r][s] + hh_beta * v.k[r][s]);
                }
                b[r][r] += (1.0 - am) * v.mass[r];
            }
            for ai in v.axles.clone() {
                let a = &m.axles[ai];
                if !flags[ai] {
                    let mu = (1.0 - af) * (h_gamma * a.c + hh_beta * a.k);
                    for r in 0..v.ndof {
                        for s in 0..v.ndof {
                            b[r][s] += mu * a.g[r] * a.g[s];
                        }
                    }
                }
            }
            let inv = invert_small(&b, v.ndof);
            w.block_inv[vi] = inv;
            for ai in v.axles.clone() {
                let g = &m.axles[ai].g;
                let mut out = [0.0; MAX_DOF];
                for r in 0..v.ndof {
                    out[r] = (0..v.ndof).map(|s| inv[r][s] * g[s]).sum();
                }
                w.dinv_g[ai] = out;
            }
        }
        w.block_key = Some(bkey);
    }

    let ns = m.sprung_on[seg].len();
    let use_schur = match m.dense {
        DenseSolver::Auto => ns > n && w.z.nrows() == n,
        DenseSolver::Woodbury => false,
        DenseSolver::Schur => true,
    };
    let k = StepConstants {
        am,
        af,
        h,
        hh_beta,
        h_gamma,
        pred_acc,
        pred_rate,
        vchi,
        tuned,
    };
    // One to four axles on the beam, all sprung (one car, one bogie vehicle): every pass
    // over the modes fused, the per-axle sums in registers.
    // A one-vehicle train keeps its vehicle's vectors in registers.
    if m.fused && !use_schur && ns == on.len() {
        let one = match m.vehicles.as_slice() {
            [v] => v.ndof,
            _ => 0,
        };
        let args = (m, &mut *w, from, &mut *to, t_new, seg, &k);
        match (ns, one) {
            (1, 2) => return step_few::<1, OneVehicle<2>>(args),
            (2, 2) => return step_few::<2, OneVehicle<2>>(args),
            (1, 6) => return step_few::<1, OneVehicle<6>>(args),
            (2, 6) => return step_few::<2, OneVehicle<6>>(args),
            (3, 6) => return step_few::<3, OneVehicle<6>>(args),
            (4, 6) => return step_few::<4, OneVehicle<6>>(args),
            (1, _) => return step_few::<1, AllVehicles>(args),
            (2, _) => return step_few::<2, AllVehicles>(args),
            (3, _) => return step_few::<3, AllVehicles>(args),
            (4, _) => return step_few::<4, AllVehicles>(args),
            _ => {}
        }
    }

    // Contact geometry at t_{n+1−αf}, from the phases the caller put in `w.phase`.
    let k1 = PI / m.length;
    for j in 0..on.len() {
        let (s1, c1) = w.phase[j];
        shapes_and_slopes_from(
            s1,
            c1,
            k1,
            &mut w.phi[j * n..(j + 1) * n],
            &mut w.dphi[j * n..(j + 1) * n],
        );
    }

    // Beam: known parts and the residual without contact. (Every array is cut to length n
    // first, so the loops over the modes carry no bounds checks.)
    let (fq, fr, fa) = (&from.q[..n], &from.q_rate[..n], &from.q_acc[..n]);
    let (beam_mass, beam_damping) = (&mass[..n], &damping[..n]);
    let beam_stiffness = &m.beam_stiffness[..n];
    {
        let (q_known, r_known, rhs) = (&mut w.q_known[..n], &mut w.r_known[..n], &mut w.rhs[..n]);
        for i in 0..n {
            let q_pred = fq[i] + h * fr[i] + pred_acc * fa[i];
            let r_pred = fr[i] + pred_rate * fa[i];
            let qk = (1.0 - af) * q_pred + af * fq[i];
            let rk = (1.0 - af) * r_pred + af * fr[i];
            q_known[i] = qk;
            r_known[i] = rk;
            rhs[i] = -beam_mass[i] * am * fa[i] - beam_damping[i] * rk - beam_stiffness[i] * qk;
        }
    }
    vehicles_known(m, w, from, seg, &k);
    let sprung = &m.sprung_on[seg];
    for (j, &ai) in on.iter().enumerate() {
        let a = &m.axles[ai];
        let f = if a.sprung {
            let (phi, dphi) = (&w.phi[j * n..(j + 1) * n], &w.dphi[j * n..(j + 1) * n]);
            let (mut pq, mut pr, mut dq) = (0.0, 0.0, 0.0);
            let (q_known, r_known) = (&w.q_known[..n], &w.r_known[..n]);
            for i in 0..n {
                pq += phi[i] * q_known[i];
                pr += phi[i] * r_known[i];
                dq += dphi[i] * q_known[i];
            }
            a.q0 + contact_spring(m, w, a, (pq, pr, dq), vchi)
        } else {
            a.q0
        };
        let phi = &w.phi[j * n..(j + 1) * n];
        for (r, &ph) in w.rhs[..n].iter_mut().zip(phi) {
            *r += f * ph;
        }
    }
    if use_schur {
        schur_solve(m, w, on, sprung, (af, am, h_gamma, hh_beta), from.t)?;
    } else {
        // x0 = D⁻¹ r.
        for (r, &d) in w.rhs[..n].iter_mut().zip(&w.dinv[..n]) {
            *r *= d;
        }
        vehicles_x0(m, w);
        // Woodbury: capacitance C_pq = δ + r_p·D⁻¹g_q, right side r_p·x0.
        for p in 0..ns {
            let j = sprung[p];
            let (phi, dphi) = (&w.phi[j * n..(j + 1) * n], &w.dphi[j * n..(j + 1) * n]);
            let phid = &mut w.phid[p * n..(p + 1) * n];
            let (x0, dinv) = (&w.rhs[..n], &w.dinv[..n]);
            let (mut px, mut dx) = (0.0, 0.0);
            for i in 0..n {
                px += phi[i] * x0[i];
                dx += dphi[i] * x0[i];
                phid[i] = phi[i] * dinv[i];
            }
            w.phi_x0[p] = px;
            w.dphi_x0[p] = dx;
        }
        for p in 0..ns {
            let jp = sprung[p];
            let ap = &m.axles[on[jp]];
            let vp = &m.vehicles[ap.vehicle];
            let mu = (1.0 - af) * (h_gamma * ap.c + hh_beta * ap.k);
            let nu = (1.0 - af) * hh_beta * ap.c;
            let mut g_x0 = -w.phi_x0[p];
            for r in 0..vp.ndof {
                g_x0 += ap.g[r] * w.vx0[vp.start + r];
            }
            w.lambda[p] = mu * g_x0 + nu * (-vchi * w.dphi_x0[p]);
            let (phi_p, dphi_p) = (&w.phi[jp * n..(jp + 1) * n], &w.dphi[jp * n..(jp + 1) * n]);
            for qq in 0..ns {
                let aq_i = on[sprung[qq]];
                let phid_q = &w.phid[qq * n..(qq + 1) * n];
                let (mut pp, mut dp) = (0.0, 0.0);
                for i in 0..n {
                    pp += phi_p[i] * phid_q[i];
                    dp += dphi_p[i] * phid_q[i];
                }
                let mut g_g = pp;
                if m.axles[aq_i].vehicle == ap.vehicle {
                    let dg = &w.dinv_g[aq_i];
                    for r in 0..vp.ndof {
                        g_g += ap.g[r] * dg[r];
                    }
                }
                let identity = if p == qq { 1.0 } else { 0.0 };
                w.cap[(p, qq)] = identity + mu * g_g + nu * vchi * dp;
            }
        }
        if ns > 0 && !solve_dense(&mut w.cap, ns, &mut w.lambda[..ns], &mut w.pivot) {
            return Err(SimError::NonFinite { time: from.t });
        }
        if !w.lambda[..ns].iter().all(|l| l.is_finite()) {
            return Err(SimError::NonFinite { time: from.t });
        }
        // a = x0 − D⁻¹ G λ (the beam part of g is −φ).
        for p in 0..ns {
            let j = sprung[p];
            let l = w.lambda[p];
            let phid = &w.phid[p * n..(p + 1) * n];
            for (r, &pd) in w.rhs[..n].iter_mut().zip(phid) {
                *r += l * pd;
            }
            let ai = on[j];
            let v = &m.vehicles[m.axles[ai].vehicle];
            let dg = &w.dinv_g[ai];
            for r in 0..v.ndof {
                w.vx0[v.start + r] -= l * dg[r];
            }
        }
    }
    let mut sum = 0.0;
    let (tq, tr, ta, acc) = (
        &mut to.q[..n],
        &mut to.q_rate[..n],
        &mut to.q_acc[..n],
        &w.rhs[..n],
    );
    for i in 0..n {
        ta[i] = acc[i];
        tq[i] = fq[i] + h * fr[i] + pred_acc * fa[i] + hh_beta * acc[i];
        tr[i] = fr[i] + pred_rate * fa[i] + h_gamma * acc[i];
        sum += tq[i];
    }
    vehicles_update(m, w, to, t_new, sum, &k)
}

/// The coefficients of one step, derived once from [`Coefs`].
struct StepConstants {
    am: f64,
    af: f64,
    h: f64,
    hh_beta: f64,
    h_gamma: f64,
    pred_acc: f64,
    pred_rate: f64,
    /// χ·v.
    vchi: f64,
    tuned: bool,
}

/// Vehicles: predictors, known parts, the residual of the suspension and gravity, and the
/// known contact forces of the sprung axles off the beam (on rigid rails).
#[inline]
fn vehicles_known(
    m: &Model,
    w: &mut Workspace,
    from: &TrainGridPoint,
    seg: usize,
    k: &StepConstants,
) {
    for v in &m.vehicles {
        let r = v.start..v.start + v.ndof;
        vehicle_known(
            v,
            k,
            (
                &from.y[r.clone()],
                &from.y_rate[r.clone()],
                &from.y_acc[r.clone()],
            ),
            w,
        );
    }
    for &ai in &m.sprung_off[seg] {
        let a = &m.axles[ai];
        let v = &m.vehicles[a.vehicle];
        let r = v.start..v.start + v.ndof;
        off_beam_into(
            a,
            &w.y_known[r.clone()],
            &w.v_known[r.clone()],
            &mut w.vrhs[r],
        );
    }
}

/// A sprung axle off the beam, on rigid rails: its known contact force k·s + c·ṡ (the
/// vehicle side alone) subtracted from its vehicle's residual (`y_known`, `v_known`, `rhs`:
/// that vehicle's parts). The wheelset's weight q0 loads the rail, not the vehicle's DOFs.
#[inline(always)]
fn off_beam_into(a: &AxleDyn, y_known: &[f64], v_known: &[f64], rhs: &mut [f64]) {
    let z = g_dot(0.0, &a.g, y_known);
    let zr = g_dot(0.0, &a.g, v_known);
    let f = a.k * z + a.c * zr;
    g_sub(&a.g, f, rhs);
}

/// `init + Σ_r g[r]·x[r]` over one vehicle's DOFs (`x` its part of a vehicle vector), summed
/// in order; unrolled for the two-dof (2) and bogie (6) vehicles.
#[inline(always)]
fn g_dot(init: f64, g: &[f64; MAX_DOF], x: &[f64]) -> f64 {
    #[inline(always)]
    fn fixed<const D: usize>(init: f64, g: &[f64; MAX_DOF], x: &[f64]) -> f64 {
        let x: &[f64; D] = x.try_into().unwrap();
        let mut sum = init;
        for r in 0..D {
            sum += g[r] * x[r];
        }
        sum
    }
    match x.len() {
        2 => fixed::<2>(init, g, x),
        6 => fixed::<6>(init, g, x),
        _ => {
            let mut sum = init;
            for (g, x) in g.iter().zip(x) {
                sum += g * x;
            }
            sum
        }
    }
}

/// `x[r] −= g[r]·f` over one vehicle's DOFs; unrolled as [`g_dot`].
#[inline(always)]
fn g_sub(g: &[f64; MAX_DOF], f: f64, x: &mut [f64]) {
    #[inline(always)]
    fn fixed<const D: usize>(g: &[f64; MAX_DOF], f: f64, x: &mut [f64]) {
        let x: &mut [f64; D] = x.try_into().unwrap();
        for r in 0..D {
            x[r] -= g[r] * f;
        }
    }
    match x.len() {
        2 => fixed::<2>(g, f, x),
        6 => fixed::<6>(g, f, x),
        _ => {
            for (x, g) in x.iter_mut().zip(g) {
                *x -= g * f;
            }
        }
    }
}

/// One vehicle's `(y_pred, v_pred, y_known, v_known, rhs)`, each of its DOF count.
type KnownParts<'a> = (
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
);

/// One vehicle's predictors, known parts and residual of gravity, inertia (αm) and its
/// suspension at the known state, f − M·αm·a − C·v_known − K·y_known, from its part of the
/// old state into `(y_pred, v_pred, y_known, v_known, rhs)`, each of its DOF count (where the
/// callers pass arrays the lengths are constants and the loops unroll).
#[inline(always)]
fn vehicle_known_into(
    v: &VehicleDyn,
    k: &StepConstants,
    (y, y_rate, y_acc): (&[f64], &[f64], &[f64]),
    (y_pred, v_pred, y_known, v_known, rhs): KnownParts,
) {
    let (am, af, h, pred_acc, pred_rate) = (k.am, k.af, k.h, k.pred_acc, k.pred_rate);
    let n = rhs.len();
    for d in 0..n {
        y_pred[d] = y[d] + h * y_rate[d] + pred_acc * y_acc[d];
        v_pred[d] = y_rate[d] + pred_rate * y_acc[d];
        y_known[d] = (1.0 - af) * y_pred[d] + af * y[d];
        v_known[d] = (1.0 - af) * v_pred[d] + af * y_rate[d];
    }
    for r in 0..n {
        let mut x = v.f[r] - v.mass[r] * am * y_acc[r];
        for s in 0..n {
            x -= v.c[r][s] * v_known[s] + v.k[r][s] * y_known[s];
        }
        rhs[r] = x;
    }
}

/// [`vehicle_known_into`] into the workspace (`w.y_pred`, `w.v_pred`, `w.y_known`,
/// `w.v_known`, `w.vrhs`); unrolled as [`g_dot`].
#[inline(always)]
fn vehicle_known(
    v: &VehicleDyn,
    k: &StepConstants,
    (y, y_rate, y_acc): (&[f64], &[f64], &[f64]),
    w: &mut Workspace,
) {
    #[inline(always)]
    fn fixed<const D: usize>(
        v: &VehicleDyn,
        k: &StepConstants,
        (y, y_rate, y_acc): (&[f64], &[f64], &[f64]),
        w: &mut Workspace,
    ) {
        let r = v.start..v.start + D;
        let y: &[f64; D] = y.try_into().unwrap();
        let y_rate: &[f64; D] = y_rate.try_into().unwrap();
        let y_acc: &[f64; D] = y_acc.try_into().unwrap();
        let y_pred: &mut [f64; D] = (&mut w.y_pred[r.clone()]).try_into().unwrap();
        let v_pred: &mut [f64; D] = (&mut w.v_pred[r.clone()]).try_into().unwrap();
        let y_known: &mut [f64; D] = (&mut w.y_known[r.clone()]).try_into().unwrap();
        let v_known: &mut [f64; D] = (&mut w.v_known[r.clone()]).try_into().unwrap();
        let rhs: &mut [f64; D] = (&mut w.vrhs[r]).try_into().unwrap();
        vehicle_known_into(
            v,
            k,
            (y, y_rate, y_acc),
            (y_pred, v_pred, y_known, v_known, rhs),
        );
    }
    match v.ndof {
        0 => {}
        2 => fixed::<2>(v, k, (y, y_rate, y_acc), w),
        6 => fixed::<6>(v, k, (y, y_rate, y_acc), w),
        n => {
            let r = v.start..v.start + n;
            vehicle_known_into(
                v,
                k,
                (y, y_rate, y_acc),
                (
                    &mut w.y_pred[r.clone()],
                    &mut w.v_pred[r.clone()],
                    &mut w.y_known[r.clone()],
                    &mut w.v_known[r.clone()],
                    &mut w.vrhs[r],
                ),
            );
        }
    }
}

/// `out = inv · x` for one vehicle's block; unrolled as [`g_dot`].
#[inline(always)]
fn block_mul(inv: &[[f64; MAX_DOF]; MAX_DOF], x: &[f64], out: &mut [f64]) {
    #[inline(always)]
    fn fixed<const D: usize>(inv: &[[f64; MAX_DOF]; MAX_DOF], x: &[f64], out: &mut [f64]) {
        let x: &[f64; D] = x.try_into().unwrap();
        let out: &mut [f64; D] = out.try_into().unwrap();
        for r in 0..D {
            out[r] = (0..D).map(|s| inv[r][s] * x[s]).sum();
        }
    }
    match out.len() {
        0 => {}
        2 => fixed::<2>(inv, x, out),
        6 => fixed::<6>(inv, x, out),
        _ => {
            let n = out.len();
            for r in 0..n {
                out[r] = (0..n).map(|s| inv[r][s] * x[s]).sum();
            }
        }
    }
}

/// The known part of a sprung axle's contact force on the beam, k·s + c·ṡ with the beam's
/// known φ·q, φ·q̇ and φ′·q in `(pq, pr, dq)`; also subtracts it from its vehicle's residual.
#[inline]
fn contact_spring(
    m: &Model,
    w: &mut Workspace,
    a: &AxleDyn,
    (pq, pr, dq): (f64, f64, f64),
    vchi: f64,
) -> f64 {
    let v = &m.vehicles[a.vehicle];
    let r = v.start..v.start + v.ndof;
    spring_into(
        a,
        (&w.y_known[r.clone()], &w.v_known[r.clone()], &mut w.vrhs[r]),
        (pq, pr, dq),
        vchi,
    )
}

/// [`contact_spring`] on the vehicle's parts `(y_known, v_known, rhs)`.
#[inline(always)]
fn spring_into(
    a: &AxleDyn,
    (y_known, v_known, rhs): (&[f64], &[f64], &mut [f64]),
    (pq, pr, dq): (f64, f64, f64),
    vchi: f64,
) -> f64 {
    let z = g_dot(0.0, &a.g, y_known);
    let zr = g_dot(0.0, &a.g, v_known);
    let spring = a.k * (z - pq) + a.c * (zr - pr - vchi * dq);
    g_sub(&a.g, spring, rhs);
    spring
}

/// The vehicles' x0 = D_v⁻¹ r_v, block by block.
#[inline]
fn vehicles_x0(m: &Model, w: &mut Workspace) {
    for (vi, v) in m.vehicles.iter().enumerate() {
        let r = v.start..v.start + v.ndof;
        block_mul(&w.block_inv[vi], &w.vrhs[r.clone()], &mut w.vx0[r]);
    }
}

/// The vehicles' Newmark updates from the accelerations in `w.vx0`, the time, and the
/// finiteness check of the new state (`sum` carries the beam's part).
#[inline]
fn vehicles_update(
    m: &Model,
    w: &Workspace,
    to: &mut TrainGridPoint,
    t_new: f64,
    sum: f64,
    k: &StepConstants,
) -> Result<(), SimError> {
    let nv = m.ndof;
    vehicle_update_into(
        (&w.vx0[..nv], &w.y_pred[..nv], &w.v_pred[..nv]),
        to,
        t_new,
        sum,
        k,
    )
}

/// The Newmark updates of the vehicle DOFs `0..acc.len()` of `to` from their accelerations
/// and predictors, the time, and the finiteness check of the new state (`sum` carries the
/// beam's part).
#[inline(always)]
fn vehicle_update_into(
    (acc, y_pred, v_pred): (&[f64], &[f64], &[f64]),
    to: &mut TrainGridPoint,
    t_new: f64,
    mut sum: f64,
    k: &StepConstants,
) -> Result<(), SimError> {
    let nv = acc.len();
    let (ty, tr, ta) = (&mut to.y[..nv], &mut to.y_rate[..nv], &mut to.y_acc[..nv]);
    for i in 0..nv {
        ta[i] = acc[i];
        ty[i] = y_pred[i] + k.hh_beta * acc[i];
        tr[i] = v_pred[i] + k.h_gamma * acc[i];
        sum += ty[i] + tr[i];
    }
    to.t = t_new;
    if !sum.is_finite() {
        return Err(SimError::NonFinite { time: t_new });
    }
    Ok(())
}

/// [`step`]'s arguments, as [`step_few`] takes them.
type StepArgs<'a> = (
    &'a Model,
    &'a mut Workspace,
    &'a TrainGridPoint,
    &'a mut TrainGridPoint,
    f64,
    usize,
    &'a StepConstants,
);

/// The vehicles' part of [`step_few`]: [`AllVehicles`] keeps their vectors in the workspace,
/// [`OneVehicle`] (a one-vehicle train of `D` DOFs) in arrays of `D`. Both do the same
/// arithmetic in the same order.
trait VehicleSide: Sized {
    /// Predictors, known parts and the residual with the contact forces off the beam.
    fn known(
        m: &Model,
        w: &mut Workspace,
        from: &TrainGridPoint,
        seg: usize,
        k: &StepConstants,
    ) -> Self;
    /// [`contact_spring`].
    fn spring(
        &mut self,
        m: &Model,
        w: &mut Workspace,
        a: &AxleDyn,
        sums: (f64, f64, f64),
        vchi: f64,
    ) -> f64;
    /// x0 = D_v⁻¹ r_v.
    fn x0(&mut self, m: &Model, w: &mut Workspace);
    /// The DOF count of `v`.
    fn dofs(v: &VehicleDyn) -> usize;
    /// `init + ĝ·x0` over the DOFs of `a`'s vehicle `v`.
    fn g_dot_x0(&self, w: &Workspace, v: &VehicleDyn, a: &AxleDyn, init: f64) -> f64;
    /// x0 −= λ·D_v⁻¹ĝ of axle `ai` (`a`).
    fn sub_dinv_g(&mut self, m: &Model, w: &mut Workspace, a: &AxleDyn, ai: usize, lambda: f64);
    /// [`vehicles_update`].
    fn update(
        &self,
        m: &Model,
        w: &Workspace,
        to: &mut TrainGridPoint,
        t_new: f64,
        sum: f64,
        k: &StepConstants,
    ) -> Result<(), SimError>;
}

/// Any train: the vehicle vectors in the workspace.
struct AllVehicles;

impl VehicleSide for AllVehicles {
    #[inline(always)]
    fn known(
        m: &Model,
        w: &mut Workspace,
        from: &TrainGridPoint,
        seg: usize,
        k: &StepConstants,
    ) -> Self {
        vehicles_known(m, w, from, seg, k);
        AllVehicles
    }
    #[inline(always)]
    fn spring(
        &mut self,
        m: &Model,
        w: &mut Workspace,
        a: &AxleDyn,
        sums: (f64, f64, f64),
        vchi: f64,
    ) -> f64 {
        contact_spring(m, w, a, sums, vchi)
    }
    #[inline(always)]
    fn x0(&mut self, m: &Model, w: &mut Workspace) {
        vehicles_x0(m, w)
    }
    #[inline(always)]
    fn dofs(v: &VehicleDyn) -> usize {
        v.ndof
    }
    #[inline(always)]
    fn g_dot_x0(&self, w: &Workspace, v: &VehicleDyn, a: &AxleDyn, init: f64) -> f64 {
        g_dot(init, &a.g, &w.vx0[v.start..v.start + v.ndof])
    }
    #[inline(always)]
    fn sub_dinv_g(&mut self, m: &Model, w: &mut Workspace, a: &AxleDyn, ai: usize, lambda: f64) {
        let v = &m.vehicles[a.vehicle];
        g_sub(&w.dinv_g[ai], lambda, &mut w.vx0[v.start..v.start + v.ndof]);
    }
    #[inline(always)]
    fn update(
        &self,
        m: &Model,
        w: &Workspace,
        to: &mut TrainGridPoint,
        t_new: f64,
        sum: f64,
        k: &StepConstants,
    ) -> Result<(), SimError> {
        vehicles_update(m, w, to, t_new, sum, k)
    }
}

/// A one-vehicle train of `D` DOFs: its predictors, known parts, residual and x0 in arrays.
struct OneVehicle<const D: usize> {
    y_pred: [f64; D],
    v_pred: [f64; D],
    y_known: [f64; D],
    v_known: [f64; D],
    rhs: [f64; D],
    x0: [f64; D],
}

impl<const D: usize> VehicleSide for OneVehicle<D> {
    #[inline(always)]
    fn known(
        m: &Model,
        _w: &mut Workspace,
        from: &TrainGridPoint,
        seg: usize,
        k: &StepConstants,
    ) -> Self {
        let v = &m.vehicles[0];
        let mut o = OneVehicle {
            y_pred: [0.0; D],
            v_pred: [0.0; D],
            y_known: [0.0; D],
            v_known: [0.0; D],
            rhs: [0.0; D],
            x0: [0.0; D],
        };
        vehicle_known_into(
            v,
            k,
            (&from.y[..D], &from.y_rate[..D], &from.y_acc[..D]),
            (
                &mut o.y_pred,
                &mut o.v_pred,
                &mut o.y_known,
                &mut o.v_known,
                &mut o.rhs,
            ),
        );
        for &ai in &m.sprung_off[seg] {
            off_beam_into(&m.axles[ai], &o.y_known, &o.v_known, &mut o.rhs);
        }
        o
    }
    #[inline(always)]
    fn spring(
        &mut self,
        _m: &Model,
        _w: &mut Workspace,
        a: &AxleDyn,
        sums: (f64, f64, f64),
        vchi: f64,
    ) -> f64 {
        spring_into(a, (&self.y_known, &self.v_known, &mut self.rhs), sums, vchi)
    }
    #[inline(always)]
    fn x0(&mut self, _m: &Model, w: &mut Workspace) {
        block_mul(&w.block_inv[0], &self.rhs, &mut self.x0);
    }
    #[inline(always)]
    fn dofs(_v: &VehicleDyn) -> usize {
        D
    }
    #[inline(always)]
    fn g_dot_x0(&self, _w: &Workspace, _v: &VehicleDyn, a: &AxleDyn, init: f64) -> f64 {
        g_dot(init, &a.g, &self.x0)
    }
    #[inline(always)]
    fn sub_dinv_g(&mut self, _m: &Model, w: &mut Workspace, _a: &AxleDyn, ai: usize, lambda: f64) {
        g_sub(&w.dinv_g[ai], lambda, &mut self.x0);
    }
    #[inline(always)]
    fn update(
        &self,
        _m: &Model,
        _w: &Workspace,
        to: &mut TrainGridPoint,
        t_new: f64,
        sum: f64,
        k: &StepConstants,
    ) -> Result<(), SimError> {
        vehicle_update_into((&self.x0, &self.y_pred, &self.v_pred), to, t_new, sum, k)
    }
}

/// [`step`]'s Woodbury path for `S` axles on the beam, all of them sprung: the mode shapes,
/// the known parts, the contact sums, x0, D⁻¹φ, the capacitance sums and the update each in
/// one of three passes over the modes, the per-axle sums in arrays of `S`. Every sum
/// accumulates in the same order as the general path, so the results are the same bits.
fn step_few<const S: usize, V: VehicleSide>(
    (m, w, from, to, t_new, seg, k): StepArgs,
) -> Result<(), SimError> {
    let StepConstants {
        am,
        af,
        h,
        hh_beta,
        h_gamma,
        pred_acc,
        pred_rate,
        vchi,
        tuned,
    } = *k;
    let n = m.n;
    let on = &m.on_beam[seg][..S];
    let axle: [&AxleDyn; S] = std::array::from_fn(|p| &m.axles[on[p]]);

    // Pass 1: the mode shapes (angle-addition recurrences, one per axle, interleaved), the
    // known parts, the residual without contact and the contact sums φ·q, φ·q̇, φ′·q.
    let k1 = PI / m.length;
    let first: [(f64, f64); S] = std::array::from_fn(|p| w.phase[p]);
    let mut s: [f64; S] = std::array::from_fn(|p| first[p].0);
    let mut c: [f64; S] = std::array::from_fn(|p| first[p].1);
    let (fq, fr, fa) = (&from.q[..n], &from.q_rate[..n], &from.q_acc[..n]);
    let (mass, damping) = m.step_mass_damping(tuned);
    let (beam_mass, beam_damping) = (&mass[..n], &damping[..n]);
    let beam_stiffness = &m.beam_stiffness[..n];
    let (phi, _) = w.phi[..n * S].as_chunks_mut::<S>();
    let (dphi, _) = w.dphi[..n * S].as_chunks_mut::<S>();
    let (phi, dphi) = (&mut phi[..n], &mut dphi[..n]);
    let (q_pred, r_pred, rhs) = (&mut w.q_known[..n], &mut w.r_known[..n], &mut w.rhs[..n]);
    let (mut pq, mut pr, mut dq) = ([0.0; S], [0.0; S], [0.0; S]);
    for i in 0..n {
        let qp = fq[i] + h * fr[i] + pred_acc * fa[i];
        let rp = fr[i] + pred_rate * fa[i];
        let qk = (1.0 - af) * qp + af * fq[i];
        let rk = (1.0 - af) * rp + af * fr[i];
        q_pred[i] = qp;
        r_pred[i] = rp;
        rhs[i] = -beam_mass[i] * am * fa[i] - beam_damping[i] * rk - beam_stiffness[i] * qk;
        let kn = (i as f64 + 1.0) * k1;
        for p in 0..S {
            let (sp, cp) = (s[p], c[p]);
            let dp = kn * cp;
            phi[i][p] = sp;
            dphi[i][p] = dp;
            pq[p] += sp * qk;
            pr[p] += sp * rk;
            dq[p] += dp * qk;
            let (s1, c1) = first[p];
            s[p] = sp * c1 + cp * s1;
            c[p] = cp * c1 - sp * s1;
        }
    }

    let mut veh = V::known(m, w, from, seg, k);
    let mut f = [0.0; S];
    for p in 0..S {
        f[p] = axle[p].q0 + veh.spring(m, w, axle[p], (pq[p], pr[p], dq[p]), vchi);
    }

    // Pass 2: the contact loads, x0 = D⁻¹r, D⁻¹φ and the Woodbury sums φ·x0, φ′·x0,
    // φ_p·D⁻¹φ_q, φ′_p·D⁻¹φ_q.
    let (phi, _) = w.phi[..n * S].as_chunks::<S>();
    let (dphi, _) = w.dphi[..n * S].as_chunks::<S>();
    let (phid, _) = w.phid[..n * S].as_chunks_mut::<S>();
    let (phi, dphi, phid) = (&phi[..n], &dphi[..n], &mut phid[..n]);
    let (rhs, dinv) = (&mut w.rhs[..n], &w.dinv[..n]);
    let (mut px, mut dx) = ([0.0; S], [0.0; S]);
    let (mut pp, mut dp) = ([[0.0; S]; S], [[0.0; S]; S]);
    for i in 0..n {
        let (ph, dph) = (&phi[i], &dphi[i]);
        let mut r = rhs[i];
        for p in 0..S {
            r += f[p] * ph[p];
        }
        let d = dinv[i];
        let x0 = r * d;
        rhs[i] = x0;
        let pd: [f64; S] = std::array::from_fn(|p| ph[p] * d);
        phid[i] = pd;
        for p in 0..S {
            px[p] += ph[p] * x0;
            dx[p] += dph[p] * x0;
            for q in 0..S {
                pp[p][q] += ph[p] * pd[q];
                dp[p][q] += dph[p] * pd[q];
            }
        }
    }
    veh.x0(m, w);

    // The S×S capacitance C_pq = δ + r_p·D⁻¹g_q and its right side r_p·x0.
    let mut cap = [[0.0; S]; S];
    let mut lambda = [0.0; S];
    for p in 0..S {
        let ap = axle[p];
        let vp = &m.vehicles[ap.vehicle];
        let mu = (1.0 - af) * (h_gamma * ap.c + hh_beta * ap.k);
        let nu = (1.0 - af) * hh_beta * ap.c;
        let g_x0 = veh.g_dot_x0(w, vp, ap, -px[p]);
        lambda[p] = mu * g_x0 + nu * (-vchi * dx[p]);
        for q in 0..S {
            let mut g_g = pp[p][q];
            if axle[q].vehicle == ap.vehicle {
                g_g = g_dot(g_g, &ap.g, &w.dinv_g[on[q]][..V::dofs(vp)]);
            }
            let identity = if p == q { 1.0 } else { 0.0 };
            cap[p][q] = identity + mu * g_g + nu * vchi * dp[p][q];
        }
    }
    let solved = match S {
        1 => {
            lambda[0] /= cap[0][0];
            cap[0][0] != 0.0 && cap[0][0].is_finite()
        }
        2 => {
            // As `solve_dense`.
            let (a00, a10, a01, a11) = (cap[0][0], cap[1][0], cap[0][1], cap[1][1]);
            let det = a00 * a11 - a01 * a10;
            if det == 0.0 || !det.is_finite() {
                false
            } else {
                let (b0, b1) = (lambda[0], lambda[1]);
                lambda[0] = (b0 * a11 - a01 * b1) / det;
                lambda[1] = (a00 * b1 - a10 * b0) / det;
                true
            }
        }
        _ => {
            for p in 0..S {
                for q in 0..S {
                    w.cap[(p, q)] = cap[p][q];
                }
            }
            solve_dense(&mut w.cap, S, &mut lambda, &mut w.pivot)
        }
    };
    if !solved || !lambda.iter().all(|l| l.is_finite()) {
        return Err(SimError::NonFinite { time: from.t });
    }
    for p in 0..S {
        veh.sub_dinv_g(m, w, axle[p], on[p], lambda[p]);
    }

    // Pass 3: a = x0 − D⁻¹Gλ (the beam part of g is −φ) and the Newmark updates.
    let (phid, _) = w.phid[..n * S].as_chunks::<S>();
    let phid = &phid[..n];
    let (q_pred, r_pred, x0) = (&w.q_known[..n], &w.r_known[..n], &w.rhs[..n]);
    let (tq, tr, ta) = (&mut to.q[..n], &mut to.q_rate[..n], &mut to.q_acc[..n]);
    let mut sum = 0.0;
    for i in 0..n {
        let mut acc = x0[i];
        for p in 0..S {
            acc += lambda[p] * phid[i][p];
        }
        ta[i] = acc;
        tq[i] = q_pred[i] + hh_beta * acc;
        tr[i] = r_pred[i] + h_gamma * acc;
        sum += tq[i];
    }
    veh.update(m, w, to, t_new, sum, k)
}

/// The other reduction, cheaper when the sprung axles on the beam outnumber the modes
/// (A > N): eliminate the vehicle DOFs (their blocks with every axle's contact spring, S_vv)
/// and solve the N×N Schur complement for the modal accelerations,
///
///   Z = D_b + Σ_q ψ_q ρ_qᵀ,  ρ_q = μ_q φ_q + ν_q χ v φ′_q,  ψ_q = φ_q − Σ_p μ_p (ĝ_p·S_vv⁻¹ĝ_q) φ_p
///
/// (p over the axles on the beam of q's vehicle), right side r_b + Σ_p μ_p φ_p (ĝ_p·S_vv⁻¹r_v);
/// then a_v = S_vv⁻¹r_v + Σ_p (ρ_p·a_b) S_vv⁻¹ĝ_p. Cost O(N²·A + N³ + vehicle DOFs). On entry
/// `w.rhs` and `w.vrhs` hold the residuals; on exit `w.rhs` and `w.vx0` the accelerations.
fn schur_solve(
    m: &Model,
    w: &mut Workspace,
    on: &[usize],
    sprung: &[usize],
    (af, am, h_gamma, hh_beta): (f64, f64, f64, f64),
    t: f64,
) -> Result<(), SimError> {
    let n = m.n;
    let vchi = m.chi * m.speed;
    let key = (
        h_gamma.to_bits(),
        hh_beta.to_bits(),
        am.to_bits(),
        af.to_bits(),
    );
    if w.all_key != Some(key) {
        for (vi, v) in m.vehicles.iter().enumerate() {
            if v.ndof == 0 {
                continue;
            }
            let mut b = [[0.0; MAX_DOF]; MAX_DOF];
            for r in 0..v.ndof {
                for s in 0..v.ndof {
                    b[r][s] = (1.0 - af) * (h_gamma * v.c[r][s] + hh_beta * v.k[r][s]);
                }
                b[r][r] += (1.0 - am) * v.mass[r];
            }
            for ai in v.axles.clone() {
                let a = &m.axles[ai];
                let mu = (1.0 - af) * (h_gamma * a.c + hh_beta * a.k);
                for r in 0..v.ndof {
                    for s in 0..v.ndof {
                        b[r][s] += mu * a.g[r] * a.g[s];
                    }
                }
            }
            let inv = invert_small(&b, v.ndof);
            w.all_inv[vi] = inv;
            for ai in v.axles.clone() {
                let g = &m.axles[ai].g;
                let mut out = [0.0; MAX_DOF];
                for r in 0..v.ndof {
                    out[r] = (0..v.ndof).map(|s| inv[r][s] * g[s]).sum();
                }
                w.all_g[ai] = out;
            }
        }
        w.all_key = Some(key);
    }
    // S_vv⁻¹ r_v.
    for (vi, v) in m.vehicles.iter().enumerate() {
        let inv = &w.all_inv[vi];
        for r in 0..v.ndof {
            w.vx0[v.start + r] = (0..v.ndof).map(|s| inv[r][s] * w.vrhs[v.start + s]).sum();
        }
    }
    let ns = sprung.len();
    let mu_of = |a: &AxleDyn| (1.0 - af) * (h_gamma * a.c + hh_beta * a.k);
    let nu_of = |a: &AxleDyn| (1.0 - af) * hh_beta * a.c;
    // Right side and Z's diagonal part.
    let ld = w.z.nrows();
    {
        let z = w.z.as_mut_slice();
        for col in 0..n {
            for r in 0..n {
                z[col * ld + r] = 0.0;
            }
            z[col * ld + col] = 1.0 / w.dinv[col];
        }
    }
    for p in 0..ns {
        let j = sprung[p];
        let a = &m.axles[on[j]];
        let v = &m.vehicles[a.vehicle];
        let mut g_x = 0.0;
        for r in 0..v.ndof {
            g_x += a.g[r] * w.vx0[v.start + r];
        }
        let c = mu_of(a) * g_x;
        let phi = &w.phi[j * n..(j + 1) * n];
        for i in 0..n {
            w.rhs[i] += c * phi[i];
        }
    }
    for q in 0..ns {
        let jq = sprung[q];
        let aq = &m.axles[on[jq]];
        let (mu_q, nu_q) = (mu_of(aq), nu_of(aq));
        // ψ_q.
        w.psi[..n].copy_from_slice(&w.phi[jq * n..(jq + 1) * n]);
        for p in 0..ns {
            let jp = sprung[p];
            let ap = &m.axles[on[jp]];
            if ap.vehicle != aq.vehicle {
                continue;
            }
            let v = &m.vehicles[ap.vehicle];
            let dg = &w.all_g[on[jq]];
            let mut gpq = 0.0;
            for r in 0..v.ndof {
                gpq += ap.g[r] * dg[r];
            }
            let c = mu_of(ap) * gpq;
            for i in 0..n {
                w.psi[i] -= c * w.phi[jp * n + i];
            }
        }
        let (phi_q, dphi_q) = (&w.phi[jq * n..(jq + 1) * n], &w.dphi[jq * n..(jq + 1) * n]);
        let z = w.z.as_mut_slice();
        for col in 0..n {
            let rho = mu_q * phi_q[col] + nu_q * vchi * dphi_q[col];
            if rho != 0.0 {
                for (zr, &ps) in z[col * ld..col * ld + n].iter_mut().zip(&w.psi[..n]) {
                    *zr += ps * rho;
                }
            }
        }
    }
    if !solve_dense(&mut w.z, n, &mut w.rhs[..n], &mut w.zpivot) {
        return Err(SimError::NonFinite { time: t });
    }
    // a_v = S_vv⁻¹ r_v + Σ_p (ρ_p·a_b) S_vv⁻¹ ĝ_p.
    for p in 0..ns {
        let j = sprung[p];
        let ai = on[j];
        let a = &m.axles[ai];
        let (mu, nu) = (mu_of(a), nu_of(a));
        let (phi, dphi) = (&w.phi[j * n..(j + 1) * n], &w.dphi[j * n..(j + 1) * n]);
        let mut rho_a = 0.0;
        for i in 0..n {
            rho_a += (mu * phi[i] + nu * vchi * dphi[i]) * w.rhs[i];
        }
        let v = &m.vehicles[a.vehicle];
        let dg = &w.all_g[ai];
        for r in 0..v.ndof {
            w.vx0[v.start + r] += rho_a * dg[r];
        }
    }
    Ok(())
}

/// What [`TrainSimulation::evaluate`] returns besides the per-axle values.
pub(super) struct Evaluation {
    pub(super) section: Section,
    /// [J]
    pub(super) energy: f64,
    /// [W]
    pub(super) power_input: f64,
}

/// A running simulation of a train crossing the beam.
#[derive(Clone, Debug)]
pub struct TrainSimulation {
    params: Params,
    train: Train,
    model: Model,
    state: TrainState,
    work: Workspace,
}

impl TrainSimulation {
    /// Validates both and sets up t = 0: the leading axle at x = 0, every vehicle in static
    /// equilibrium on rigid rails, the beam at rest. `params` gives the beam, g, the contact
    /// formulation, the solver and the speed (`vehicle.speed`); its other vehicle values are
    /// not used.
    pub fn new(params: Params, train: Train) -> Result<TrainSimulation, TrainSetupError> {
        params.validate().map_err(TrainSetupError::Params)?;
        train.validate().map_err(TrainSetupError::Train)?;
        let model = Model::new(&params, &train);
        let work = Workspace::new(&model);
        let g = model.initial_point();
        let mut sim = TrainSimulation {
            state: TrainState {
                time: 0.0,
                segment: 0,
                step_in_segment: 0,
                prev: g.clone(),
                next: g,
                level: 0,
                accepted: 0,
                rejected: 0,
            },
            params,
            train,
            model,
            work,
        };
        sim.make_acceleration_consistent().map_err(|e| {
            TrainSetupError::Train(TrainError {
                vehicle: 0,
                key: "vehicles",
                message: e.to_string(),
            })
        })?;
        sim.state.prev = sim.state.next.clone();
        Ok(sim)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn train(&self) -> &Train {
        &self.train
    }

    /// Current output time [s].
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Internal step h [s].
    pub fn step_size(&self) -> f64 {
        self.model.step
    }

    /// Whether the step is error-controlled (`solver.step = 0`, `solver.tolerance > 0`).
    pub fn is_error_controlled(&self) -> bool {
        self.model.control.is_some()
    }

    /// The steps taken so far and, with the error control, the steps rejected (repeated at a
    /// smaller size).
    pub fn step_counts(&self) -> (u64, u64) {
        (self.state.accepted, self.state.rejected)
    }

    /// Number of axles.
    pub fn axle_count(&self) -> usize {
        self.model.axles.len()
    }

    /// Segment boundaries: 0, every distinct entry/exit time, +∞ [s].
    pub fn boundaries(&self) -> &[f64] {
        &self.model.boundaries
    }

    /// Chooses the dense reduction (for tests and benchmarks; the default picks the cheaper).
    pub fn set_dense_solver(&mut self, dense: DenseSolver) {
        self.model.dense = dense;
        if dense != DenseSolver::Woodbury && self.work.z.nrows() != self.model.n {
            let n = self.model.n;
            self.work.z = DMatrix::zeros(n, n);
        }
    }

    /// Number of axles on the beam in the current segment.
    pub fn axles_on_beam(&self) -> usize {
        self.model.on_beam[self.state.segment].len()
    }

    /// Integrates so that the outputs refer to `target` [s] (≥ the current time).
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
        let last = self.model.boundaries.len() - 2;
        while self.state.next.t < target {
            if self.model.closed_form_free {
                if self.state.segment == last {
                    self.free_to(target);
                    break;
                }
                if self.state.segment + 1 == last
                    && self.state.next.t >= self.model.boundaries[last]
                {
                    // The last axle has left: from here on the exact free vibration, from
                    // this grid point (kept in `prev`) to the requested time (in `next`).
                    self.state.segment = last;
                    self.state.step_in_segment = 0;
                    self.make_acceleration_consistent()?;
                    let TrainState { prev, next, .. } = &mut self.state;
                    prev.copy_from(next);
                    continue;
                }
            }
            self.take_step()?;
        }
        self.state.time = target;
        Ok(())
    }

    /// Chooses whether the free vibration after the last exit is evaluated in closed form
    /// (the default) or stepped like the crossing (for tests and benchmarks; call it before
    /// advancing).
    pub fn set_closed_form_free_vibration(&mut self, on: bool) {
        self.model.closed_form_free = on;
    }

    /// The exact free vibration at `target` [s] from the grid point at the last exit
    /// (`prev`) into `next`: every mode a damped oscillator, every vehicle its own linear
    /// system over rigid rails about its static position ([`super::free_vibration`]). A
    /// function of that grid point and `target` only.
    fn free_to(&mut self, target: f64) {
        let TrainState {
            prev: anchor, next, ..
        } = &mut self.state;
        next.t = target;
        self.model.free_vibration_into(
            anchor,
            target - anchor.t,
            &mut self.work.free_exp,
            (&mut next.q, &mut next.q_rate, Some(&mut next.q_acc)),
            (&mut next.y, &mut next.y_rate, &mut next.y_acc),
        );
    }

    /// Back to t = 0.
    pub fn reset(&mut self) {
        let g = self.model.initial_point();
        self.state = TrainState {
            time: 0.0,
            segment: 0,
            step_in_segment: 0,
            prev: g.clone(),
            next: g,
            level: 0,
            accepted: 0,
            rejected: 0,
        };
        // Succeeded at construction with the same data.
        let _ = self.make_acceleration_consistent();
        self.state.prev = self.state.next.clone();
    }

    /// A copy of the current state.
    pub fn state(&self) -> TrainState {
        self.state.clone()
    }

    /// Continues from a state of a simulation with the same parameters and train.
    pub fn restore(&mut self, state: &TrainState) -> Result<(), SimError> {
        let (n, nv) = (self.model.n, self.model.ndof);
        let ok = |g: &TrainGridPoint| {
            g.q.len() == n
                && g.q_rate.len() == n
                && g.q_acc.len() == n
                && g.y.len() == nv
                && g.y_rate.len() == nv
                && g.y_acc.len() == nv
        };
        if !ok(&state.prev) || !ok(&state.next) {
            return Err(SimError::StateMismatch(format!(
                "expected {n} modes and {nv} vehicle DOFs"
            )));
        }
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
        if self.model.closed_form_free && state.segment == self.model.boundaries.len() - 2 {
            if state.prev.t != start {
                return Err(SimError::StateMismatch(format!(
                    "the free vibration starts at the last exit t = {start}, not {}",
                    state.prev.t
                )));
            }
            self.state.clone_from(state);
            return Ok(());
        }
        if let Some(control) = &self.model.control {
            if !(start <= state.next.t && state.next.t <= end) {
                return Err(SimError::StateMismatch(format!(
                    "grid point at t = {} is outside segment {} [{start}, {end}]",
                    state.next.t, state.segment
                )));
            }
            if !(MIN_LEVEL..=control.max_level).contains(&state.level) {
                return Err(SimError::StateMismatch(format!(
                    "step level {} outside [{MIN_LEVEL}, {}]",
                    state.level, control.max_level
                )));
            }
            self.state.clone_from(state);
            return Ok(());
        }
        let expected = if j == 0 {
            start
        } else {
            self.grid_time(start, end, j)
        };
        if expected != state.next.t {
            return Err(SimError::StateMismatch(format!(
                "grid point {j} of segment {} should be at t = {expected}, not {}",
                state.segment, state.next.t
            )));
        }
        self.state.clone_from(state);
        Ok(())
    }

    /// As `Simulation::grid_time`: start + j·h, or the segment's end (absorbing a sliver
    /// shorter than 1e-6·h).
    fn grid_time(&self, start: f64, end: f64, j: u64) -> f64 {
        let h = self.model.step;
        let t = start + j as f64 * h;
        if t >= end - 1e-6 * h {
            end
        } else {
            t
        }
    }

    fn make_acceleration_consistent(&mut self) -> Result<(), SimError> {
        self.direct_phases(self.state.next.t, 0.0);
        let TrainState { next, segment, .. } = &mut self.state;
        let mut from = std::mem::replace(&mut self.work.scratch, self.model.initial_point_empty());
        from.copy_from(next);
        let co = Coefs {
            am: 0.0,
            af: 0.0,
            gamma: 0.5,
            beta: 0.25,
            h: 0.0,
            tuned: true,
        };
        let r = step(
            &self.model,
            &mut self.work,
            &from,
            next,
            from.t,
            *segment,
            co,
        );
        self.work.scratch = from;
        r
    }

    fn take_step(&mut self) -> Result<(), SimError> {
        let seg_end = self.model.boundaries[self.state.segment + 1];
        if self.state.next.t >= seg_end {
            self.state.segment += 1;
            self.state.step_in_segment = 0;
            self.make_acceleration_consistent()?;
        }
        if let Some(control) = self.model.control {
            return self.take_controlled_step(control);
        }
        let seg_start = self.model.boundaries[self.state.segment];
        let seg_end = self.model.boundaries[self.state.segment + 1];
        let j = self
            .state
            .step_in_segment
            .checked_add(1)
            .ok_or_else(|| SimError::StateMismatch("step counter overflow".to_string()))?;
        let t_new = self.grid_time(seg_start, seg_end, j);
        let h = if t_new == seg_end {
            seg_end - self.state.next.t
        } else {
            self.model.step
        };
        if h == self.model.step {
            self.regular_phases(seg_start, j);
        } else {
            self.direct_phases(self.state.next.t, h);
        }
        let ga = self.model.ga;
        let co = Coefs {
            am: ga.alpha_m,
            af: ga.alpha_f,
            gamma: ga.gamma,
            beta: ga.beta,
            h,
            tuned: h == self.model.step,
        };
        std::mem::swap(&mut self.state.prev, &mut self.state.next);
        let TrainState {
            prev,
            next,
            segment,
            ..
        } = &mut self.state;
        step(&self.model, &mut self.work, prev, next, t_new, *segment, co)?;
        self.state.step_in_segment = j;
        self.state.accepted += 1;
        Ok(())
    }

    /// One step of the error-controlled size: the step of the current level (or the rest of
    /// the segment, if shorter), repeated at lower levels while its error estimate exceeds
    /// the tolerance; the level of the next step follows from the accepted error. Depends on
    /// the state only, so restored states continue bit for bit and the grid does not depend on
    /// the output times.
    fn take_controlled_step(&mut self, control: StepControl) -> Result<(), SimError> {
        let seg_end = self.model.boundaries[self.state.segment + 1];
        let j = self
            .state
            .step_in_segment
            .checked_add(1)
            .ok_or_else(|| SimError::StateMismatch("step counter overflow".to_string()))?;
        let ga = self.model.ga;
        std::mem::swap(&mut self.state.prev, &mut self.state.next);
        loop {
            let level = self.state.level;
            let h_level = StepControl::step(self.model.step, level);
            let from = self.state.prev.t;
            let (h, t_new) = if seg_end - from <= h_level * (1.0 + 1e-6) {
                (seg_end - from, seg_end)
            } else {
                (h_level, from + h_level)
            };
            self.direct_phases(from, h);
            let co = Coefs {
                am: ga.alpha_m,
                af: ga.alpha_f,
                gamma: ga.gamma,
                beta: ga.beta,
                h,
                tuned: h == self.model.step,
            };
            let TrainState {
                prev,
                next,
                segment,
                ..
            } = &mut self.state;
            step(&self.model, &mut self.work, prev, next, t_new, *segment, co)?;
            let error = self.error_estimate(&control, h);
            let change = control.level_change(error);
            if error <= control.tolerance || level <= MIN_LEVEL {
                // A step cut short by the segment's end says nothing about a longer one.
                let change = if h < h_level { change.min(0) } else { change };
                self.state.level = (level + change).clamp(MIN_LEVEL, control.max_level);
                self.state.accepted += 1;
                break;
            }
            self.state.rejected += 1;
            self.state.level = (level + change.min(-1)).max(MIN_LEVEL);
        }
        self.state.step_in_segment = j;
        Ok(())
    }

    /// The local error of the step from `prev` to `next` of size h, relative to the tolerance's
    /// scale: each DOF's displacement error |β − 1/6|·h²·|Δa| times the stiffness it acts
    /// through (the modal stiffness for a mode; the contact spring, through the suspension
    /// point's participation, for a vehicle DOF), summed and divided by the force scale.
    fn error_estimate(&self, control: &StepControl, h: f64) -> f64 {
        let m = &self.model;
        let (g0, g1) = (&self.state.prev, &self.state.next);
        let n = m.n;
        let (a0, a1, k) = (&g0.q_acc[..n], &g1.q_acc[..n], &m.beam_stiffness[..n]);
        let mut force = 0.0;
        for i in 0..n {
            force += k[i] * (a1[i] - a0[i]).abs();
        }
        for a in m.axles.iter().filter(|a| a.sprung) {
            let v = &m.vehicles[a.vehicle];
            let mut d = 0.0;
            for r in 0..v.ndof {
                d += (a.g[r] * (g1.y_acc[v.start + r] - g0.y_acc[v.start + r])).abs();
            }
            force += a.k * d;
        }
        control.error_coefficient * h * h * force / control.force_scale
    }

    /// Fills `work.phase` with sin, cos of πx/L for each axle on the beam in the current
    /// segment, at the contact time from + (1 − αf)·h of a step of size h from `from`.
    fn direct_phases(&mut self, from: f64, h: f64) {
        let m = &self.model;
        let t_c = from + (1.0 - m.ga.alpha_f) * h;
        for (j, &ai) in m.on_beam[self.state.segment].iter().enumerate() {
            self.work.phase[j] = (PI / m.length * (m.speed * t_c - m.axles[ai].offset)).sin_cos();
        }
        self.work.phase_key = None;
    }

    /// [`Self::direct_phases`] for regular step `j ≥ 1` of the current segment (starting at
    /// `seg_start`): `sin_cos` at j = 1 and at every multiple of [`PHASE_BLOCK`], in between
    /// the previous step's phases rotated by πv·h/L (four products per axle). The result
    /// depends on (segment, j) only, never on the history, so a restored state continues bit
    /// for bit.
    fn regular_phases(&mut self, seg_start: f64, j: u64) {
        let h = self.model.step;
        let segment = self.state.segment;
        let first = if j < PHASE_BLOCK {
            1
        } else {
            j - j % PHASE_BLOCK
        };
        let (ds, dc) = self.model.step_phase;
        let count = self.model.on_beam[segment].len();
        let rotate = |phase: &mut [(f64, f64)]| {
            for p in phase.iter_mut() {
                let (s, c) = *p;
                *p = (s * dc + c * ds, c * dc - s * ds);
            }
        };
        if j != first && self.work.phase_key == Some((segment, j - 1)) {
            rotate(&mut self.work.phase[..count]);
        } else {
            self.direct_phases(seg_start + (first - 1) as f64 * h, h);
            for _ in first..j {
                rotate(&mut self.work.phase[..count]);
            }
        }
        self.work.phase_key = Some((segment, j));
    }

    /// All outputs at the current time (allocates the vectors; see [`Self::outputs_into`]).
    pub fn outputs(&self) -> TrainOutputs {
        let mut out = TrainOutputs::default();
        self.outputs_into(&mut out);
        out
    }

    /// All outputs at the current time into `out`, reusing its vectors (no allocation once
    /// they have the right length).
    pub fn outputs_into(&self, out: &mut TrainOutputs) {
        out.forces.resize(self.model.axles.len(), 0.0);
        out.positions.resize(self.model.axles.len(), 0.0);
        out.body_acc.resize(self.model.vehicles.len(), 0.0);
        let e = self.evaluate_with::<false>(
            0.5 * self.model.length,
            &mut out.forces,
            &mut out.positions,
            &mut out.body_acc,
        );
        out.time = self.state.time;
        out.w_mid = e.section.w;
        out.w_mid_rate = e.section.w_rate;
        out.a_mid = e.section.w_acc;
        out.m_mid = e.section.moment;
        out.shear_mid = e.section.shear;
    }

    /// The modal state at the current time into `out`, reusing its vectors.
    pub fn modal_outputs_into(&self, out: &mut ModalOutputs) {
        let m = &self.model;
        let (na, nv) = (m.axles.len(), m.vehicles.len());
        out.forces.resize(na, 0.0);
        out.positions.resize(na, 0.0);
        out.body_acc.resize(nv, 0.0);
        for v in [
            &mut out.q,
            &mut out.q_rate,
            &mut out.q_acc,
            &mut out.modal_force,
        ] {
            v.clear();
            v.resize(m.n, 0.0);
        }
        self.evaluate_with::<false>(
            0.5 * m.length,
            &mut out.forces,
            &mut out.positions,
            &mut out.body_acc,
        );
        out.time = self.state.time;
        let (g0, g1) = (&self.state.prev, &self.state.next);
        let (he, _) = self.interpolant();
        let kx = PI / m.length;
        for (ai, &on) in m.on_flag[self.state.segment].iter().enumerate() {
            if !on {
                continue;
            }
            let (s1, c1) = (kx * out.positions[ai]).sin_cos();
            let (mut s, mut c) = (s1, c1);
            for f in out.modal_force.iter_mut() {
                *f += out.forces[ai] * s;
                (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
            }
        }
        for i in 0..m.n {
            let q = he.value(g0.q[i], g0.q_rate[i], g1.q[i], g1.q_rate[i]);
            let qd = he.rate(g0.q[i], g0.q_rate[i], g1.q[i], g1.q_rate[i]);
            out.q[i] = q;
            out.q_rate[i] = qd;
            out.q_acc[i] = (out.modal_force[i] - m.beam_damping[i] * qd - m.beam_stiffness[i] * q)
                / m.modal_mass;
        }
    }

    /// Beam response at section x ∈ [0, L] [m] at the current time.
    pub fn section(&self, x: f64) -> Section {
        self.evaluate_alloc(x).section
    }

    /// Mechanical energy at the current time [J]: beam kinetic + strain energy, the vehicles'
    /// kinetic energy ½ẏᵀMẏ, gravity −fᵀy, suspension springs ½yᵀK_v y + Σ ½k·s², and the
    /// potential −Q₀·w(x) of each constant axle load on the beam (force axles, wheelset weight).
    pub fn energy(&self) -> f64 {
        self.evaluate_alloc(0.0).energy
    }

    /// Power fed in by whatever keeps v constant, −v·Σ Qₖ·∂w/∂x(xₖ) over the axles on the
    /// beam [W]; with no damping and the total derivative dE/dt equals it exactly.
    pub fn power_input(&self) -> f64 {
        self.evaluate_alloc(0.0).power_input
    }

    /// [`Self::evaluate`] into scratch vectors.
    fn evaluate_alloc(&self, x: f64) -> Evaluation {
        let (na, nv) = (self.model.axles.len(), self.model.vehicles.len());
        let (mut forces, mut positions, mut body_acc) =
            (vec![0.0; na], vec![0.0; na], vec![0.0; nv]);
        self.evaluate(x, &mut forces, &mut positions, &mut body_acc)
    }

    /// Interpolates the state at the current time: the section at `x_sec` [m], the energy and
    /// the power input, and into the slices (one entry per axle, per axle, per vehicle) the
    /// contact forces, the axle positions and the body accelerations.
    pub(super) fn evaluate(
        &self,
        x_sec: f64,
        forces: &mut [f64],
        positions: &mut [f64],
        body_acc: &mut [f64],
    ) -> Evaluation {
        self.evaluate_with::<true>(x_sec, forces, positions, body_acc)
    }

    /// [`Self::evaluate`] without the energy and the power (left 0): the outputs' path.
    pub(super) fn evaluate_outputs(
        &self,
        x_sec: f64,
        forces: &mut [f64],
        positions: &mut [f64],
        body_acc: &mut [f64],
    ) -> Evaluation {
        self.evaluate_with::<false>(x_sec, forces, positions, body_acc)
    }

    /// [`Self::evaluate`]; without `ENERGY` the energy and power are left 0 (the outputs' path:
    /// the other values are the same bits).
    fn evaluate_with<const ENERGY: bool>(
        &self,
        x_sec: f64,
        forces: &mut [f64],
        positions: &mut [f64],
        body_acc: &mut [f64],
    ) -> Evaluation {
        let (g0, g1) = (&self.state.prev, &self.state.next);
        let t = self.state.time;
        let (he, at_grid) = self.interpolant();
        let interpolated = |(y0, v0, y1, v1): (&[f64], &[f64], &[f64], &[f64]), i: usize| {
            if at_grid {
                (y1[i], v1[i])
            } else {
                (
                    he.value(y0[i], v0[i], y1[i], v1[i]),
                    he.rate(y0[i], v0[i], y1[i], v1[i]),
                )
            }
        };
        let modal = |i| interpolated((&g0.q, &g0.q_rate, &g1.q, &g1.q_rate), i);
        let vehicle = |k| interpolated((&g0.y, &g0.y_rate, &g1.y, &g1.y_rate), k);
        self.model.evaluate_state::<ENERGY, true>(
            (self.state.segment, t, x_sec),
            (modal, vehicle),
            (forces, positions, body_acc),
        )
    }

    /// The cubic Hermite basis at the current time on the grid interval (prev, next), and
    /// whether the time is the grid point `next` itself (the basis is then exactly 0, 0, 1, 0,
    /// and the values are read directly).
    pub(super) fn interpolant(&self) -> (Hermite, bool) {
        let (g0, g1) = (&self.state.prev, &self.state.next);
        let span = g1.t - g0.t;
        let tau = if span > 0.0 {
            (self.state.time - g0.t) / span
        } else {
            1.0
        };
        (Hermite::new(tau, span), tau == 1.0)
    }

    /// Vehicle DOF `k` (train order, see [`Self::vehicle_dofs`]) and its rate, interpolated at
    /// the current time [m or rad, m/s or rad/s].
    pub fn vehicle_dof(&self, k: usize) -> (f64, f64) {
        let (g0, g1) = (&self.state.prev, &self.state.next);
        let (he, _) = self.interpolant();
        (
            he.value(g0.y[k], g0.y_rate[k], g1.y[k], g1.y_rate[k]),
            he.rate(g0.y[k], g0.y_rate[k], g1.y[k], g1.y_rate[k]),
        )
    }

    /// Vehicle DOFs and their rates interpolated at the current time, train order (two-dof:
    /// u, θ; bogie: z_c, θ_c, z_b1, θ_b1, z_b2, θ_b2) [m, rad] and [m/s, rad/s].
    pub fn vehicle_dofs(&self) -> (Vec<f64>, Vec<f64>) {
        (0..self.model.ndof).map(|k| self.vehicle_dof(k)).unzip()
    }
}

impl Model {
    /// The outputs' arithmetic, the one body behind every output: at time `t` [s] of
    /// `segment`, on the state given by `modal(i)` = (q_i, q̇_i) and `vehicle(k)` = (y_k, ẏ_k),
    /// the section at `x_sec` [m] (w, ẇ, ∂²w/∂t² from the modal balance, M, V), the contact
    /// force of every axle into `forces` [N], and with `ALL` the axle positions [m] and body
    /// accelerations [m/s²] into their slices (left untouched, and ẇ and V left 0, without
    /// it: a sweep's samples); with `ENERGY` the energy and the power input.
    #[inline(always)]
    pub(super) fn evaluate_state<const ENERGY: bool, const ALL: bool>(
        &self,
        (segment, t, x_sec): (usize, f64, f64),
        (modal, vehicle): (impl Fn(usize) -> (f64, f64), impl Fn(usize) -> (f64, f64)),
        (forces, positions, body_acc): (&mut [f64], &mut [f64], &mut [f64]),
    ) -> Evaluation {
        let m = self;
        let kx = PI / m.length;
        let flags = &m.on_flag[segment];
        let mut energy = 0.0;
        let mut power = 0.0;

        // The section.
        let (mut w, mut w_rate, mut internal, mut curvature, mut third) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let n = m.n;
        let other;
        let shape = if x_sec == 0.5 * m.length {
            &m.mid_shape[..n]
        } else {
            other = section_shape(kx, x_sec, n);
            &other[..n]
        };
        let (bd, bk) = (&m.beam_damping[..n], &m.beam_stiffness[..n]);
        for i in 0..n {
            let [s, _, kn2s, kn3c] = shape[i];
            let (q, qd) = modal(i);
            w += s * q;
            internal += s * (bd[i] * qd + bk[i] * q);
            curvature -= kn2s * q;
            if ALL {
                w_rate += s * qd;
                third -= kn3c * q;
            }
            if ENERGY {
                energy += 0.5 * (m.modal_mass * qd * qd + bk[i] * q * q);
            }
        }
        let mut load = 0.0;
        for (ai, a) in m.axles.iter().enumerate() {
            let x = m.speed * t - a.offset;
            if ALL {
                positions[ai] = x;
            }
            let (mut wa, mut wr, mut ws, mut kern) = (0.0, 0.0, 0.0, 0.0);
            if flags[ai] {
                let (sa1, ca1) = (kx * x).sin_cos();
                let (mut sa, mut ca) = (sa1, ca1);
                for i in 0..n {
                    let [sx, kn, _, _] = shape[i];
                    let (q, qd) = modal(i);
                    wa += sa * q;
                    wr += sa * qd;
                    ws += kn * ca * q;
                    kern += sx * sa;
                    (sa, ca) = (sa * ca1 + ca * sa1, ca * ca1 - sa * sa1);
                }
            }
            let f = if a.sprung {
                let v = &m.vehicles[a.vehicle];
                let (mut z, mut zr) = (0.0, 0.0);
                for r in 0..v.ndof {
                    let (y, yr) = vehicle(v.start + r);
                    z += a.g[r] * y;
                    zr += a.g[r] * yr;
                }
                if ENERGY {
                    energy += 0.5 * a.k * (z - wa) * (z - wa);
                }
                a.q0 + a.k * (z - wa) + a.c * (zr - wr - m.chi * m.speed * ws)
            } else {
                a.q0
            };
            forces[ai] = f;
            load += f * kern;
            if ENERGY {
                energy -= a.q0 * wa;
                power -= m.speed * f * ws;
            }
        }
        for (vi, v) in m.vehicles.iter().enumerate() {
            if ALL {
                body_acc[vi] = if v.ndof == 0 {
                    0.0
                } else {
                    let mut f = v.f[0];
                    for s in 0..v.ndof {
                        let (y, yr) = vehicle(v.start + s);
                        f -= v.c[0][s] * yr + v.k[0][s] * y;
                    }
                    for ai in v.axles.clone() {
                        f -= m.axles[ai].g[0] * (forces[ai] - m.axles[ai].q0);
                    }
                    f / v.mass[0]
                };
            }
            if ENERGY {
                for r in 0..v.ndof {
                    let (y, yr) = vehicle(v.start + r);
                    energy += 0.5 * v.mass[r] * yr * yr - v.f[r] * y;
                    for c in 0..v.ndof {
                        energy += 0.5 * y * v.k[r][c] * vehicle(v.start + c).0;
                    }
                }
            }
        }
        Evaluation {
            section: Section {
                w,
                w_rate,
                w_acc: (load - internal) / m.modal_mass,
                moment: -m.ei * curvature,
                shear: -m.ei * third,
            },
            energy,
            power_input: power,
        }
    }

    /// The exact free vibration τ [s] after the grid point `anchor` of the last exit: the
    /// modes (and, given a slice, their accelerations) and every vehicle's DOFs, rates and
    /// accelerations. `free_exp` holds exp(Aτ) of the coupled vehicles (one per vehicle,
    /// written for those that compute it; empty when none is coupled).
    #[inline]
    pub(super) fn free_vibration_into(
        &self,
        anchor: &TrainGridPoint,
        tau: f64,
        free_exp: &mut [StateMatrix],
        (q, q_rate, q_acc): (&mut [f64], &mut [f64], Option<&mut [f64]>),
        (y, y_rate, y_acc): (&mut [f64], &mut [f64], &mut [f64]),
    ) {
        let m = self;
        match (&m.free_modes, q_acc) {
            (Some(modes), Some(acc)) => {
                modes.evaluate((&anchor.q, &anchor.q_rate), tau, (q, q_rate, acc))
            }
            (Some(modes), None) => {
                modes.evaluate_states((&anchor.q, &anchor.q_rate), tau, (q, q_rate))
            }
            (None, mut acc) => {
                for i in 0..m.n {
                    let a;
                    (q[i], q_rate[i], a) = oscillator(
                        m.modal_mass,
                        m.beam_damping[i],
                        m.beam_stiffness[i],
                        (anchor.q[i], anchor.q_rate[i]),
                        tau,
                    );
                    if let Some(acc) = acc.as_deref_mut() {
                        acc[i] = a;
                    }
                }
            }
        }
        for (vi, v) in m.vehicles.iter().enumerate() {
            if v.ndof == 0 {
                continue;
            }
            let r = v.start..v.start + v.ndof;
            let mut x0 = [0.0; MAX_DOF];
            for (k, x) in x0[..v.ndof].iter_mut().enumerate() {
                *x = anchor.y[v.start + k] - m.initial_y[v.start + k];
            }
            let free = &m.free_vehicles[vi];
            let e = if free_exp.is_empty() {
                None
            } else {
                let source = m.free_same_as[vi].unwrap_or(vi);
                if source == vi {
                    if let Some(e) = free.exponential(tau) {
                        free_exp[vi] = e;
                    }
                }
                Some(&free_exp[source])
            };
            free.evaluate_with(
                e,
                (&x0[..v.ndof], &anchor.y_rate[r.clone()]),
                tau,
                (
                    &mut y[r.clone()],
                    &mut y_rate[r.clone()],
                    &mut y_acc[r.clone()],
                ),
            );
            for k in r {
                y[k] += m.initial_y[k];
            }
        }
    }

    /// A grid point with empty vectors (a placeholder while the scratch one is borrowed).
    fn initial_point_empty(&self) -> TrainGridPoint {
        TrainGridPoint {
            t: 0.0,
            q: Vec::new(),
            q_rate: Vec::new(),
            q_acc: Vec::new(),
            y: Vec::new(),
            y_rate: Vec::new(),
            y_acc: Vec::new(),
        }
    }
}

/// Per mode n = 1 … `n` at the section x [m] (`kx` = π/L [1/m]): sin(nπx/L) (cos alongside, by
/// the angle-addition recurrence), kₙ = nπ/L, kₙ²·sin and kₙ³·cos (the products in this order,
/// so that every output has the same bits wherever it is computed).
fn section_shape(kx: f64, x: f64, n: usize) -> Vec<[f64; 4]> {
    let (s1, c1) = (kx * x).sin_cos();
    let (mut s, mut c) = (s1, c1);
    (0..n)
        .map(|i| {
            let kn = (i as f64 + 1.0) * kx;
            let shape = [s, kn, kn * kn * s, kn * kn * kn * c];
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
            shape
        })
        .collect()
}

/// Default end time of a train run [s]: the last axle's exit, (L + length)/v, plus two periods
/// of the first beam mode.
pub fn default_end_time(params: &Params, train: &Train) -> f64 {
    let f1 = params.first_beam_frequency() / (2.0 * std::f64::consts::PI);
    (params.beam.length + train.length()) / params.vehicle.speed + 2.0 / f1
}

/// Runs `train` over the beam of `params` (speed `vehicle.speed`) from 0 to `t_end` [s] and
/// hands the outputs every `interval` [s] (times i·interval without accumulated rounding,
/// plus `t_end`) to `sink` as they are computed: memory does not depend on the run length.
/// Returns the number of rows.
pub fn simulate_train_each(
    params: &Params,
    train: &Train,
    t_end: f64,
    interval: f64,
    mut sink: impl FnMut(&TrainOutputs) -> Result<(), String>,
) -> Result<u64, String> {
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(format!("end time must be positive and finite, got {t_end}"));
    }
    if !(interval.is_finite() && interval > 0.0) {
        return Err(format!(
            "output interval must be positive and finite, got {interval}"
        ));
    }
    let mut sim = TrainSimulation::new(params.clone(), train.clone()).map_err(|e| e.to_string())?;
    let mut out = sim.outputs();
    sink(&out)?;
    let mut rows = 1;
    for t in output_times(t_end, interval) {
        sim.advance_to(t).map_err(|e| e.to_string())?;
        sim.outputs_into(&mut out);
        sink(&out)?;
        rows += 1;
    }
    Ok(rows)
}

/// The output times after t = 0 of a run to `t_end` every `interval` [s]: i·interval for
/// i = 1 … ⌊t_end/interval·(1 + 10⁻¹²)⌋ (computed from i, never accumulated; the last clamped
/// to t_end), then t_end itself unless it was the last.
pub fn output_times(t_end: f64, interval: f64) -> impl Iterator<Item = f64> {
    let count = (t_end / interval * (1.0 + 1e-12)).floor() as u64;
    let last = (count as f64 * interval).min(t_end);
    let tail = (count == 0 || last < t_end).then_some(t_end);
    (1..=count)
        .map(move |i| (i as f64 * interval).min(t_end))
        .chain(tail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_phases_match_sin_cos_and_do_not_depend_on_history() {
        let p = Params::preset("train-bridge").unwrap();
        let mut train = Train::two_dof(&p);
        train.vehicles.push(VehicleSpec {
            offset: 14.0,
            model: bogie(),
        });
        let mut sim = TrainSimulation::new(p, train).unwrap();
        // A segment with all six axles on the beam.
        sim.advance_to(1.2).unwrap();
        assert_eq!(sim.axles_on_beam(), 6);
        let (segment, h) = (sim.state.segment, sim.model.step);
        let start = sim.model.boundaries[segment];
        let mut worst = 0.0f64;
        for j in 1..=200 {
            sim.regular_phases(start, j);
            let rotated = sim.work.phase.clone();
            sim.direct_phases(start + (j - 1) as f64 * h, h);
            for (a, b) in rotated.iter().zip(&sim.work.phase) {
                worst = worst.max((a.0 - b.0).abs()).max((a.1 - b.1).abs());
            }
        }
        assert!(worst < 1e-14, "rotation drifted by {worst:e}");
        // A cold cache (as after a restore) gives the same bits as the chain.
        for j in 1..=201 {
            sim.regular_phases(start, j);
        }
        let chained = sim.work.phase.clone();
        sim.work.phase_key = None;
        sim.regular_phases(start, 201);
        assert_eq!(sim.work.phase, chained);
    }

    fn bogie() -> VehicleModel {
        VehicleModel::Bogie {
            body_mass: 40_000.0,
            body_inertia: 2.0e6,
            bogie_mass: 3_000.0,
            bogie_inertia: 3_000.0,
            wheelset_mass: 1_500.0,
            secondary_stiffness: 6.0e5,
            secondary_damping: 2.0e4,
            primary_stiffness: 1.2e6,
            primary_damping: 1.0e4,
            bogie_distance: 17.5,
            axle_distance: 2.5,
        }
    }

    fn bogie_train(cars: usize) -> Train {
        Train {
            name: "bogies".into(),
            vehicles: (0..cars)
                .map(|i| VehicleSpec {
                    offset: i as f64 * 25.0,
                    model: bogie(),
                })
                .collect(),
        }
    }

    #[test]
    fn validation_names_the_vehicle_and_the_key() {
        let mut t = bogie_train(2);
        if let VehicleModel::Bogie {
            primary_stiffness, ..
        } = &mut t.vehicles[1].model
        {
            *primary_stiffness = -1.0;
        }
        let e = t.validate().unwrap_err();
        assert_eq!((e.vehicle, e.key), (2, "primary_stiffness"));
        assert!(
            e.to_string().contains("vehicle 2: primary_stiffness"),
            "{e}"
        );

        let mut t = bogie_train(2);
        t.vehicles[1].offset = 10.0;
        let e = t.validate().unwrap_err();
        assert_eq!((e.vehicle, e.key), (2, "offset"));

        let t = Train {
            name: "f".into(),
            vehicles: vec![VehicleSpec {
                offset: 0.0,
                model: VehicleModel::Force {
                    axles: vec![0.0, 3.0, 3.0],
                    loads: vec![1.0; 3],
                },
            }],
        };
        assert_eq!(t.validate().unwrap_err().key, "axles");
        let t = Train {
            name: "f".into(),
            vehicles: vec![VehicleSpec {
                offset: 0.0,
                model: VehicleModel::Force {
                    axles: vec![0.0, 3.0],
                    loads: vec![1.0, f64::NAN],
                },
            }],
        };
        assert_eq!(t.validate().unwrap_err().key, "loads");
        assert!(bogie_train(3).validate().is_ok());
    }

    #[test]
    fn bogie_static_equilibrium_has_zero_acceleration() {
        // On rigid rails the initial state is static equilibrium: the consistent
        // accelerations vanish to rounding, and the contact forces are the static loads.
        let p = Params::preset("train-bridge").unwrap();
        let t = bogie_train(1);
        let sim = TrainSimulation::new(p.clone(), t.clone()).unwrap();
        for a in &sim.state.next.y_acc {
            assert!(a.abs() < 1e-9, "acc {a}");
        }
        let out = sim.outputs();
        let expected = t.vehicles[0].model.static_loads(p.gravity);
        for (f, e) in out.forces.iter().zip(&expected) {
            assert!((f - e).abs() < 1e-9 * e, "{f} vs {e}");
        }
    }

    #[test]
    fn bogie_frequencies_are_the_rigid_rail_eigenvalues() {
        // Bounce of the bogie on its two primaries (body fixed by the much softer secondary
        // approximately): the largest frequency is near √((2k_p + k_s)/m_b).
        let f = suspension_frequencies(&bogie());
        assert_eq!(f.len(), 6);
        let max = f.iter().cloned().fold(0.0, f64::max);
        let approx = ((2.0f64 * 1.2e6 * 1.25 * 1.25) / 3000.0).sqrt();
        assert!((max / approx - 1.0).abs() < 0.05, "{max} vs {approx}");
    }

    #[test]
    fn trains_round_trip_through_toml_with_the_snake_case_keys() {
        let mut t = bogie_train(2);
        t.vehicles.push(VehicleSpec {
            offset: 60.0,
            model: VehicleModel::Force {
                axles: vec![0.0, 3.0],
                loads: vec![1.7e5, 1.7e5],
            },
        });
        let text = toml::to_string(&t).unwrap();
        assert!(text.contains("type = \"bogie\"") && text.contains("secondary_stiffness"));
        let back: Train = toml::from_str(&text).unwrap();
        assert_eq!(back, t);
        let bad = text.replace("axle_distance", "axle_distanse");
        assert!(toml::from_str::<Train>(&bad).is_err());
    }

    #[test]
    fn woodbury_and_schur_agree() {
        // The same steps reduced both ways: N = 5 with up to 16 sprung axles on the beam
        // (Auto picks Schur there), and N = 30 (Auto picks Woodbury), mixed vehicles, the
        // total derivative on. Exact algebra both: rounding only, 1e-9 of the peaks.
        for modes in [5, 30] {
            let mut p = Params::preset("train-bridge").unwrap();
            p.beam.modes = modes;
            p.beam.damping_ratio = 0.01;
            let mut t = bogie_train(4);
            t.vehicles.push(VehicleSpec {
                offset: 101.0,
                model: VehicleModel::TwoDof {
                    mass: 3.0e4,
                    inertia: 6.0e4,
                    stiffness: 9.0e5,
                    damping: 6.0e4,
                    wheelbase: 3.0,
                },
            });
            let mut a = TrainSimulation::new(p.clone(), t.clone()).unwrap();
            let mut b = TrainSimulation::new(p.clone(), t.clone()).unwrap();
            a.set_dense_solver(DenseSolver::Woodbury);
            b.set_dense_solver(DenseSolver::Schur);
            let t_end = (p.beam.length + t.length()) / p.vehicle.speed;
            let (mut dw, mut dq, mut pw) = (0.0f64, 0.0f64, 0.0f64);
            for i in 1..=400 {
                let time = t_end * i as f64 / 400.0;
                a.advance_to(time).unwrap();
                b.advance_to(time).unwrap();
                let (oa, ob) = (a.outputs(), b.outputs());
                dw = dw.max((oa.w_mid - ob.w_mid).abs());
                pw = pw.max(oa.w_mid.abs());
                for (x, y) in oa.forces.iter().zip(&ob.forces) {
                    dq = dq.max((x - y).abs() / x.abs());
                }
            }
            eprintln!(
                "N = {modes}: Woodbury vs Schur w_mid {:.1e}, forces {dq:.1e}",
                dw / pw
            );
            assert!(
                dw / pw < 1e-9 && dq < 1e-9,
                "N = {modes}: {:e} {dq:e}",
                dw / pw
            );
        }
    }

    #[test]
    fn the_fused_step_gives_the_general_steps_bits() {
        // One to four sprung axles on the beam, all of them sprung, take `step_few` (arrays of
        // the DOF count for a one-vehicle train); switched off, the same steps run through
        // the general Woodbury path: the same state and outputs at every time. The car, one
        // bogie vehicle (up to four axles on the beam) and three (the workspace's vectors).
        let p5 = Params::preset("train-bridge").unwrap();
        let mut p20 = p5.clone();
        p20.beam.modes = 20;
        p20.beam.damping_ratio = 0.01;
        for (p, t) in [
            (p5.clone(), Train::two_dof(&p5)),
            (p20.clone(), bogie_train(1)),
            (p20, bogie_train(3)),
        ] {
            let mut a = TrainSimulation::new(p.clone(), t.clone()).unwrap();
            let mut b = TrainSimulation::new(p.clone(), t.clone()).unwrap();
            b.model.fused = false;
            b.set_closed_form_free_vibration(false);
            a.set_closed_form_free_vibration(false);
            let t_end = (p.beam.length + t.length()) / p.vehicle.speed + 0.1;
            for i in 1..=300 {
                let time = t_end * i as f64 / 300.0;
                a.advance_to(time).unwrap();
                b.advance_to(time).unwrap();
                assert_eq!(a.state(), b.state(), "{} at t = {time}", t.name);
                assert_eq!(a.outputs(), b.outputs(), "{} at t = {time}", t.name);
            }
        }
    }

    #[test]
    fn dense_solve_matches_nalgebra_lu() {
        // A non-symmetric, pivoting-requiring system in a larger preallocated matrix (sizes 1
        // and 2 take Cramer's rule).
        for s in [1, 2, 3, 7] {
            dense_solve_case(s);
        }
    }

    fn dense_solve_case(s: usize) {
        let mut cap = DMatrix::<f64>::zeros(9, 9);
        let mut full = DMatrix::<f64>::zeros(s, s);
        for r in 0..s {
            for c in 0..s {
                let v = ((r * 7 + c * 3) % 11) as f64 - 5.0 + if r == c { 0.0 } else { 0.3 };
                cap[(r, c)] = v;
                full[(r, c)] = v;
            }
        }
        let rhs: Vec<f64> = (0..s).map(|i| i as f64 - 2.5).collect();
        let mut x = rhs.clone();
        let mut pivot = vec![0; 9];
        assert!(solve_dense(&mut cap, s, &mut x, &mut pivot));
        let reference = full.lu().solve(&nalgebra::DVector::from_vec(rhs)).unwrap();
        for i in 0..s {
            assert!(
                (x[i] - reference[i]).abs() < 1e-12 * reference.amax(),
                "size {s}: {i}"
            );
        }
    }

    /// Runs `p` with `t` to `save`, saves the state through postcard (which keeps the f64
    /// bits; serde_json's default parser may be 1 ulp off) and runs on to `end`; restores the
    /// state into a second run (first advanced to `elsewhere`, if given) and runs it to `end`
    /// too: both end with the same outputs and state. Returns the two runs.
    fn save_advance_restore(
        p: &Params,
        t: &Train,
        save: f64,
        elsewhere: Option<f64>,
        end: f64,
    ) -> (TrainSimulation, TrainSimulation) {
        let mut a = TrainSimulation::new(p.clone(), t.clone()).unwrap();
        a.advance_to(save).unwrap();
        let bytes = postcard::to_allocvec(&a.state()).unwrap();
        a.advance_to(end).unwrap();
        let mut b = TrainSimulation::new(p.clone(), t.clone()).unwrap();
        if let Some(time) = elsewhere {
            b.advance_to(time).unwrap();
        }
        let back: TrainState = postcard::from_bytes(&bytes).unwrap();
        b.restore(&back).unwrap();
        b.advance_to(end).unwrap();
        assert_eq!(a.outputs(), b.outputs());
        assert_eq!(a.state(), b.state());
        (a, b)
    }

    #[test]
    fn restored_state_continues_bit_for_bit() {
        let p = Params::preset("train-bridge").unwrap();
        save_advance_restore(&p, &bogie_train(3), 0.37, Some(0.9), 1.9);
    }

    fn controlled(tolerance: f64) -> Params {
        let mut p = Params::preset("train-bridge").unwrap();
        p.solver.tolerance = tolerance;
        p
    }

    #[test]
    fn controlled_state_continues_bit_for_bit_and_ignores_the_output_times() {
        let p = controlled(1e-5);
        let t = bogie_train(3);
        let (a, _) = save_advance_restore(&p, &t, 0.37, Some(0.9), 1.9);
        assert!(a.is_error_controlled());
        // The same end time reached through 997 output times: the same grid, the same bits.
        let mut c = TrainSimulation::new(p, t).unwrap();
        for i in 1..=997 {
            c.advance_to(1.9 * f64::from(i) / 997.0).unwrap();
        }
        c.advance_to(1.9).unwrap();
        assert_eq!(a.outputs(), c.outputs());
        let (accepted, _) = a.step_counts();
        assert!(accepted > 100, "{accepted}");
    }

    #[test]
    fn controlled_steps_end_at_every_entry_and_exit() {
        let p = controlled(1e-4);
        let t = bogie_train(2);
        let mut sim = TrainSimulation::new(p, t).unwrap();
        let boundaries: Vec<f64> = sim.boundaries()[1..sim.boundaries().len() - 1].to_vec();
        let mut hit = vec![false; boundaries.len()];
        while sim.state.next.t < boundaries[boundaries.len() - 1] + 0.1 {
            sim.take_step().unwrap();
            if let Some(i) = boundaries.iter().position(|&b| b == sim.state.next.t) {
                hit[i] = true;
            }
        }
        assert!(hit.iter().all(|&h| h), "{hit:?}");
    }

    #[test]
    fn a_tighter_tolerance_approaches_the_fine_fixed_step() {
        // Peak mid-span deflection on a common output grid against a 20 µs fixed step (itself
        // within about 1e-9 of the converged peak, second order): the error falls with the
        // tolerance, and so does the step.
        let peak = |p: &Params| {
            let mut sim = TrainSimulation::new(p.clone(), Train::two_dof(p)).unwrap();
            let mut w = 0.0f64;
            for i in 1..=2400 {
                sim.advance_to(f64::from(i) * 1e-3).unwrap();
                w = w.max(sim.outputs().w_mid);
            }
            (w, sim.step_counts().0)
        };
        let mut fine = controlled(0.0);
        fine.solver.step = 2e-5;
        let (reference, _) = peak(&fine);
        let (loose, loose_steps) = peak(&controlled(1e-4));
        let (tight, tight_steps) = peak(&controlled(1e-6));
        let (e_loose, e_tight) = (
            (loose - reference).abs() / reference,
            (tight - reference).abs() / reference,
        );
        assert!(
            e_tight < 1e-6 && e_tight < 0.1 * e_loose,
            "{e_loose:e} {e_tight:e}"
        );
        assert!(tight_steps > 3 * loose_steps, "{loose_steps} {tight_steps}");
    }

    #[test]
    fn the_closed_form_free_vibration_is_what_the_stepper_converges_to() {
        // Bogie cars (coupled over rigid rails: the matrix exponential) and a damped beam:
        // after the last exit the closed form against the stepper at 1e-5 s with the closed
        // form off, whose O(h²) error is below 1e-6 of the peaks here.
        let mut p = Params::preset("train-bridge").unwrap();
        p.beam.damping_ratio = 0.02;
        p.solver.step = 1e-5;
        let t = bogie_train(2);
        let mut exact = TrainSimulation::new(p.clone(), t.clone()).unwrap();
        assert!(exact
            .model
            .free_vehicles
            .iter()
            .all(|v| matches!(v, FreeVehicle::Coupled { .. })));
        let mut stepped = TrainSimulation::new(p, t).unwrap();
        stepped.set_closed_form_free_vibration(false);
        let exit = exact.boundaries()[exact.boundaries().len() - 2];
        let (mut dw, mut w_peak, mut dq, mut q_peak, mut da, mut a_peak) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in 0..=400 {
            let time = exit + 0.005 * f64::from(i);
            exact.advance_to(time).unwrap();
            stepped.advance_to(time).unwrap();
            let (a, b) = (exact.outputs(), stepped.outputs());
            dw = dw.max((a.w_mid - b.w_mid).abs());
            w_peak = w_peak.max(b.w_mid.abs());
            for (fa, fb) in a.forces.iter().zip(&b.forces) {
                dq = dq.max((fa - fb).abs());
            }
            q_peak = q_peak.max(b.forces.iter().fold(0.0, |m, f| m.max(f.abs())));
            for (x, y) in a.body_acc.iter().zip(&b.body_acc) {
                da = da.max((x - y).abs());
                a_peak = a_peak.max(y.abs());
            }
        }
        assert!(exact.state.segment == exact.boundaries().len() - 2);
        assert!(
            dw < 1e-6 * w_peak && dq < 1e-6 * q_peak && da < 1e-4 * a_peak,
            "w {dw:e}/{w_peak:e} Q {dq:e}/{q_peak:e} body {da:e}/{a_peak:e}"
        );
    }

    #[test]
    fn the_free_vibration_restores_bit_for_bit_and_ignores_the_output_times() {
        let p = Params::preset("train-bridge").unwrap();
        let t = bogie_train(1);
        let mut c = TrainSimulation::new(p.clone(), t.clone()).unwrap();
        let exit = c.boundaries()[c.boundaries().len() - 2];
        let (a, mut b) = save_advance_restore(&p, &t, exit + 0.3, None, exit + 1.7);
        c.advance_to(exit + 1.7).unwrap();
        assert_eq!(a.outputs(), c.outputs());
        // A state of the free vibration must start at the last exit.
        let mut bad = a.state();
        bad.prev.t += 1e-3;
        assert!(b.restore(&bad).is_err());
    }
}
