//! Model Exchange for the closed models (`VehicleBridge`, `TrainBridge`): the fixed layout of
//! the continuous states and a run of [`TrainOde`] behind it.
//!
//! FMI 2.0 fixes `numberOfContinuousStates` in the model description, while the number of
//! modes and the train are parameters. The state vector therefore has room for
//! [`ME_MAX_MODES`] modes and a model's vehicle-DOF slots ([`Layout::dofs`]):
//! x = (q₁…q₆₄, q̇₁…q̇₆₄, y₁…y_D, ẏ₁…ẏ_D). Slots beyond `beam.modes` and beyond the train's
//! DOFs are unused: they read 0, their derivatives are 0, values set into them are ignored,
//! and their nominal is 1. `beam.modes` above [`ME_MAX_MODES`] is refused at
//! `fmi2ExitInitializationMode` in Model Exchange (Co-Simulation takes up to 1000).
//!
//! The discrete state is the segment of [`TrainOde`] (which axles are on the beam): set by
//! `fmi2NewDiscreteStates` from the time (a boundary within [`EVENT_TIME_TOL`]·max(1, |t|)
//! counts as reached), kept while the importer integrates, and the next boundary is the next
//! time event. The continuous states do not jump at events.

use crate::fmi2::model::TIME;
use crate::physics::train::ode::TrainOde;
use crate::physics::train::{ModalOutputs, Train, TrainOutputs, TrainSimulation};
use crate::physics::Params;

/// The Model Exchange paragraph of the closed models' documentation pages.
pub fn documentation_html(states: &str) -> String {
    format!(
        "<p><b>Model Exchange.</b> Instantiated with fmi2ModelExchange the FMU gives the coupled \
equations as an ODE for the importer's integrator. Continuous states: {states}; slots beyond \
beam.modes and beyond the train's DOFs read 0 and have derivative 0; beam.modes above \
{ME_MAX_MODES} is refused at fmi2ExitInitializationMode (Co-Simulation takes up to 1000). \
After initialization the states are the static equilibrium (or the stepper's solution at \
startTime &gt; 0). The time events are the axle entries and exits (nextEventTime of \
fmi2NewDiscreteStates); which axles are on the beam changes there, the states do not. \
fmi2GetDirectionalDerivative is exact (the system is affine in the states). FMU states are \
not available in Model Exchange (canGetAndSetFMUstate=\"false\").</p>\n"
    )
}

/// Modes the Model Exchange state vector has room for.
pub const ME_MAX_MODES: usize = 64;
/// Relative tolerance within which `fmi2NewDiscreteStates` takes an axle entry or exit as
/// reached.
pub const EVENT_TIME_TOL: f64 = 1e-12;

/// Where each quantity sits in the FMI state vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Vehicle-DOF slots.
    pub dofs: usize,
}

/// What one entry of the FMI state vector holds (0-based indices).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    Q(usize),
    QRate(usize),
    Y(usize),
    YRate(usize),
}

impl Layout {
    /// `numberOfContinuousStates`.
    pub const fn states(self) -> usize {
        2 * (ME_MAX_MODES + self.dofs)
    }

    /// The quantity at index `i` (< [`Self::states`]).
    pub fn slot(self, i: usize) -> Slot {
        let m = ME_MAX_MODES;
        if i < m {
            Slot::Q(i)
        } else if i < 2 * m {
            Slot::QRate(i - m)
        } else if i < 2 * m + self.dofs {
            Slot::Y(i - 2 * m)
        } else {
            Slot::YRate(i - 2 * m - self.dofs)
        }
    }

    /// The index of a quantity.
    pub fn index(self, s: Slot) -> usize {
        let m = ME_MAX_MODES;
        match s {
            Slot::Q(i) => i,
            Slot::QRate(i) => m + i,
            Slot::Y(k) => 2 * m + k,
            Slot::YRate(k) => 2 * m + self.dofs + k,
        }
    }

    /// Every index of one kind of quantity.
    pub fn all(self, kind: fn(usize) -> Slot) -> Vec<usize> {
        let n = match kind(0) {
            Slot::Q(_) | Slot::QRate(_) => ME_MAX_MODES,
            Slot::Y(_) | Slot::YRate(_) => self.dofs,
        };
        (0..n).map(|i| self.index(kind(i))).collect()
    }

    /// What the derivative of state `i` may depend on, for any parameters, as a dependency
    /// list ([`dependency_list`]): der(q) and der(y) their rate; der(q̇) every state (every
    /// axle couples every mode and its vehicle); der(ẏ_k) every modal state and the vehicle
    /// DOFs that can share a vehicle with DOF k (those within `block − 1` slots: a vehicle has
    /// at most `block` DOFs). The rates' derivatives also depend on the time itself (the axles
    /// move along the mode shapes).
    pub fn derivative_dependencies(
        self,
        i: usize,
        block: usize,
        state_vr: impl Fn(usize) -> u32,
    ) -> Vec<u32> {
        let (states, time) = match self.slot(i) {
            Slot::Q(n) => (vec![self.index(Slot::QRate(n))], false),
            Slot::Y(k) => (vec![self.index(Slot::YRate(k))], false),
            Slot::QRate(_) => ((0..self.states()).collect(), true),
            Slot::YRate(k) => {
                let mut d = self.all(Slot::Q);
                d.extend(self.all(Slot::QRate));
                let near = k.saturating_sub(block - 1)..(k + block).min(self.dofs);
                d.extend(near.clone().map(|j| self.index(Slot::Y(j))));
                d.extend(near.map(|j| self.index(Slot::YRate(j))));
                (d, true)
            }
        };
        dependency_list(states, time, state_vr)
    }
}

/// A `ModelStructure` dependency list: the value references of the states at `indices` (by
/// `state_vr`), then [`TIME`] if the unknown depends on the time itself.
pub fn dependency_list(
    indices: Vec<usize>,
    time: bool,
    state_vr: impl Fn(usize) -> u32,
) -> Vec<u32> {
    indices
        .into_iter()
        .map(state_vr)
        .chain(time.then_some(TIME))
        .collect()
}

/// The continuous states, the time and the discrete state of one Model Exchange run.
#[derive(Clone, Debug)]
pub struct MeRun {
    ode: TrainOde,
    layout: Layout,
    time: f64,
    segment: usize,
    /// The ODE's state (2(N + D), no unused slots).
    x: Vec<f64>,
    /// The states before the last `set_states` (kept to undo a refused one).
    previous: Vec<f64>,
    scratch: Vec<f64>,
    modal: ModalOutputs,
    out: TrainOutputs,
    /// Whether `modal` and `out` are for the current time, states and segment.
    fresh: bool,
    /// The derivatives, valid while `dx_fresh` (set_states checks them, and an importer then
    /// asks for them at the same states).
    dx: Vec<f64>,
    dx_fresh: bool,
    /// A directional derivative's seed in the ODE's layout and its outputs, kept so that
    /// repeated calls do not allocate.
    seed: Vec<f64>,
    lin_modal: ModalOutputs,
    lin_out: TrainOutputs,
}

impl MeRun {
    /// A run of `train` on the beam of `params` starting from the stepper's state `sim` (at
    /// t = 0 the static equilibrium; after a `startTime` > 0 the stepper's solution there).
    pub fn new(
        params: &Params,
        train: &Train,
        layout: Layout,
        sim: &TrainSimulation,
    ) -> Result<MeRun, String> {
        let modes = params.beam.modes;
        if modes < 1 || modes as usize > ME_MAX_MODES {
            return Err(format!(
                "beam.modes = {modes} is out of range for Model Exchange: its state vector has room for at most {ME_MAX_MODES} modes (state.q[1] ... state.q[{ME_MAX_MODES}]); use beam.modes <= {ME_MAX_MODES}, or Co-Simulation (up to 1000 modes)"
            ));
        }
        let ode = TrainOde::new(params, train).map_err(|e| e.to_string())?;
        if ode.vehicle_dofs() > layout.dofs {
            return Err(format!(
                "the train has {} vehicle DOFs; the Model Exchange state vector has room for {}",
                ode.vehicle_dofs(),
                layout.dofs
            ));
        }
        let len = ode.len();
        let mut run = MeRun {
            layout,
            time: sim.time(),
            segment: ode.segment_at(sim.time()),
            x: vec![0.0; len],
            previous: vec![0.0; len],
            scratch: vec![0.0; len],
            dx: vec![0.0; len],
            dx_fresh: false,
            modal: ModalOutputs::default(),
            out: TrainOutputs::default(),
            fresh: false,
            seed: vec![0.0; len],
            lin_modal: ModalOutputs::default(),
            lin_out: TrainOutputs::default(),
            ode,
        };
        run.sync(sim);
        Ok(run)
    }

    /// Takes the stepper's state at its current time (states, time and segment).
    pub fn sync(&mut self, sim: &TrainSimulation) {
        let (n, d) = (self.ode.modes(), self.ode.vehicle_dofs());
        sim.modal_outputs_into(&mut self.modal);
        self.x[..n].copy_from_slice(&self.modal.q);
        self.x[n..2 * n].copy_from_slice(&self.modal.q_rate);
        for k in 0..d {
            let (y, yr) = sim.vehicle_dof(k);
            self.x[2 * n + k] = y;
            self.x[2 * n + d + k] = yr;
        }
        self.time = sim.time();
        self.segment = self.ode.segment_at(self.time);
        self.invalidate();
    }

    /// The current time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The current segment (the discrete state).
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// The ODE's index of FMI state `i`, if it is used.
    fn compact(&self, i: usize) -> Option<usize> {
        let (n, d) = (self.ode.modes(), self.ode.vehicle_dofs());
        match self.layout.slot(i) {
            Slot::Q(j) => (j < n).then_some(j),
            Slot::QRate(j) => (j < n).then_some(n + j),
            Slot::Y(k) => (k < d).then_some(2 * n + k),
            Slot::YRate(k) => (k < d).then_some(2 * n + d + k),
        }
    }

    /// Scatters an ODE vector into the FMI layout (unused slots `fill`).
    fn scatter(&self, from: &[f64], to: &mut [f64], fill: f64) {
        for (i, slot) in to.iter_mut().enumerate() {
            *slot = self.compact(i).map_or(fill, |j| from[j]);
        }
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
        self.invalidate();
    }

    /// Forgets the outputs and derivatives computed for the previous time, states or segment.
    fn invalidate(&mut self) {
        self.fresh = false;
        self.dx_fresh = false;
    }

    /// The derivatives at the current time, states and segment (computed once).
    fn computed_derivatives(&mut self) -> &[f64] {
        if !self.dx_fresh {
            self.ode
                .derivatives(self.segment, self.time, &self.x, &mut self.dx);
            self.dx_fresh = true;
        }
        &self.dx
    }

    /// `fmi2SetContinuousStates` (unused slots are ignored). Finite states can still be so
    /// large that the derivatives or the outputs overflow; those are refused and the states
    /// stay as they were.
    pub fn set_states(&mut self, x: &[f64]) -> Result<(), String> {
        self.previous.clone_from(&self.x);
        for (i, &v) in x.iter().enumerate() {
            if let Some(j) = self.compact(i) {
                self.x[j] = v;
            }
        }
        self.invalidate();
        if let Err(e) = self.check_finite() {
            std::mem::swap(&mut self.x, &mut self.previous);
            self.invalidate();
            return Err(format!("{e}; the continuous states are unchanged"));
        }
        Ok(())
    }

    /// Whether the derivatives and the outputs at the current time and states are finite.
    fn check_finite(&mut self) -> Result<(), String> {
        let derivatives_ok = self.computed_derivatives().iter().all(|v| v.is_finite());
        if !derivatives_ok {
            return Err(format!(
                "the states overflow the derivatives at t = {} s (states too large)",
                self.time
            ));
        }
        self.outputs().map(|_| ())
    }

    /// `fmi2GetContinuousStates`.
    pub fn states(&self, out: &mut [f64]) {
        self.scatter(&self.x, out, 0.0);
    }

    /// The FMI state vector's value `i`.
    pub fn state(&self, i: usize) -> f64 {
        self.compact(i).map_or(0.0, |j| self.x[j])
    }

    /// `fmi2GetNominalsOfContinuousStates`.
    pub fn nominals(&mut self, out: &mut [f64]) {
        let mut nom = std::mem::take(&mut self.scratch);
        self.ode.nominals(&mut nom);
        self.scatter(&nom, out, 1.0);
        self.scratch = nom;
    }

    /// `fmi2GetDerivatives`; non-finite derivatives (states accepted at another time that
    /// overflow at this one) are an error.
    pub fn derivatives(&mut self, out: &mut [f64]) -> Result<(), String> {
        let finite = self.computed_derivatives().iter().all(|v| v.is_finite());
        self.scatter(&self.dx, out, 0.0);
        if finite {
            Ok(())
        } else {
            Err(format!(
                "the derivatives overflow at t = {} s (states too large)",
                self.time
            ))
        }
    }

    /// `fmi2NewDiscreteStates`: the segment of the current time; the next time event.
    pub fn event_update(&mut self) -> Option<f64> {
        let tol = EVENT_TIME_TOL * self.time.abs().max(1.0);
        self.segment = self.ode.segment_at(self.time + tol);
        self.invalidate();
        self.ode.segment_end(self.segment)
    }

    /// The outputs and the modal state at the current time and states; non-finite ones (states
    /// so large that they overflow) are an error.
    pub fn outputs(&mut self) -> Result<(&TrainOutputs, &ModalOutputs), String> {
        let (o, m) = self.computed_outputs();
        let finite = [o.w_mid, o.w_mid_rate, o.a_mid, o.m_mid, o.shear_mid]
            .iter()
            .chain(&o.forces)
            .chain(&o.positions)
            .chain(&o.body_acc)
            .chain(&m.q_acc)
            .chain(&m.modal_force)
            .all(|v| v.is_finite());
        if !finite {
            return Err(format!(
                "the outputs at t = {} s are not finite (the states or the time are too large)",
                self.time
            ));
        }
        Ok(self.computed_outputs())
    }

    fn computed_outputs(&mut self) -> (&TrainOutputs, &ModalOutputs) {
        if !self.fresh {
            self.ode.outputs(
                self.segment,
                self.time,
                &self.x,
                true,
                &mut self.modal,
                &mut self.out,
            );
            self.fresh = true;
        }
        (&self.out, &self.modal)
    }

    /// `fmi2GetDirectionalDerivative` for unknowns and knowns accepted by
    /// [`check_directional`]: a state derivative's part from the Jacobian, an output's from
    /// `output` given the outputs' linear part (axle positions, which depend on t only, 0).
    pub fn directional<V: MeVar>(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
        mut output: impl FnMut(V, &TrainOutputs, &ModalOutputs) -> f64,
    ) {
        let mut v = std::mem::take(&mut self.seed);
        v.fill(0.0);
        for (&vr, &s) in knowns.iter().zip(seed) {
            if let Some(Role::State(i)) = V::from_vr(vr).map(V::role) {
                if let Some(j) = self.compact(i) {
                    v[j] += s;
                }
            }
        }
        let mut jv = std::mem::take(&mut self.scratch);
        jv.fill(0.0);
        self.ode
            .jacobian_times(self.segment, self.time, &v, &mut jv);
        self.ode.outputs(
            self.segment,
            self.time,
            &v,
            false,
            &mut self.lin_modal,
            &mut self.lin_out,
        );
        self.lin_out.positions.fill(0.0);
        for (&vr, slot) in unknowns.iter().zip(out.iter_mut()) {
            *slot = match V::from_vr(vr) {
                Some(var) => match var.role() {
                    Role::Derivative(i) => self.compact(i).map_or(0.0, |j| jv[j]),
                    Role::Output => output(var, &self.lin_out, &self.lin_modal),
                    Role::State(_) | Role::Other => 0.0,
                },
                None => 0.0,
            };
        }
        self.seed = v;
        self.scratch = jv;
        self.invalidate();
    }
}

/// What a closed model's variable is to the Model Exchange functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Continuous state i (index in the FMI state vector).
    State(usize),
    /// The derivative of continuous state i.
    Derivative(usize),
    /// An output with a directional derivative.
    Output,
    Other,
}

/// A closed model's variables, as the Model Exchange functions see them.
pub trait MeVar: Copy {
    fn from_vr(vr: u32) -> Option<Self>;
    fn name(self) -> String;
    fn role(self) -> Role;
}

/// Refuses a directional derivative whose knowns are not all states or whose unknowns are not
/// all state derivatives or outputs (the knowns checked first).
pub fn check_directional<V: MeVar>(unknowns: &[u32], knowns: &[u32]) -> Result<(), String> {
    let name = |v: Option<V>| v.map_or("unknown".to_string(), V::name);
    for &vr in knowns {
        let v = V::from_vr(vr);
        if !matches!(v.map(V::role), Some(Role::State(_))) {
            return Err(format!(
                "value reference {vr} ({}) is not a continuous state: the knowns of a directional derivative are states",
                name(v)
            ));
        }
    }
    for &vr in unknowns {
        let v = V::from_vr(vr);
        if !matches!(v.map(V::role), Some(Role::Derivative(_) | Role::Output)) {
            return Err(format!(
                "value reference {vr} ({}) is neither a state derivative nor an output",
                name(v)
            ));
        }
    }
    Ok(())
}

/// The Model Exchange run, once `fmi2ExitInitializationMode` has completed.
pub fn run(me: &mut Option<MeRun>) -> Result<&mut MeRun, String> {
    me.as_mut().ok_or_else(|| {
        "the continuous states are not available: fmi2ExitInitializationMode has not completed"
            .to_string()
    })
}

/// `fmi2SetTime` (before the run exists there is nothing to set).
pub fn set_time(me: &mut Option<MeRun>, time: f64) {
    if let Some(run) = me.as_mut() {
        run.set_time(time);
    }
}

/// `fmi2SetContinuousStates`.
pub fn set_states(me: &mut Option<MeRun>, x: &[f64]) -> Result<(), String> {
    run(me)?.set_states(x)
}

/// `fmi2NewDiscreteStates`: the next time event.
pub fn event_update(me: &mut Option<MeRun>) -> Result<Option<f64>, String> {
    Ok(run(me)?.event_update())
}
