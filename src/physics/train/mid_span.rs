//! The mid-span values a speed sweep keeps (w, ∂²w/∂t², the bending moment and the contact
//! forces), sampled without the other outputs: the same bits as
//! [`TrainSimulation::outputs_into`] at the same times.

use super::*;

/// The mid-span values at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MidSpanSample {
    /// w(L/2) [m], ∂²w/∂t² at L/2 [m/s²] and the bending moment there [N·m], as in
    /// [`TrainOutputs`].
    pub w_mid: f64,
    pub a_mid: f64,
    pub m_mid: f64,
}

/// A simulation sampled at increasing times for its mid-span values and contact forces.
/// Once the free vibration has begun the samples are evaluated from its first grid point
/// directly, without writing the state.
#[derive(Clone, Debug)]
pub struct MidSpanSampler {
    sim: TrainSimulation,
    /// The state at the sample: modal coordinates, rates, vehicle DOFs, rates (and, in the
    /// free vibration, the vehicles' accelerations, unused).
    q: Vec<f64>,
    q_rate: Vec<f64>,
    y: Vec<f64>,
    y_rate: Vec<f64>,
    y_acc: Vec<f64>,
    /// Free vibration: exp(Aτ) per coupled vehicle.
    free_exp: Vec<StateMatrix>,
    forces: Vec<f64>,
    /// Time of the last sample [s].
    time: f64,
}

impl MidSpanSampler {
    pub fn new(sim: TrainSimulation) -> MidSpanSampler {
        let (n, nv) = (sim.model.n, sim.model.ndof);
        MidSpanSampler {
            q: vec![0.0; n],
            q_rate: vec![0.0; n],
            y: vec![0.0; nv],
            y_rate: vec![0.0; nv],
            y_acc: vec![0.0; nv],
            free_exp: vec![StateMatrix::zeros(); sim.work.free_exp.len()],
            forces: vec![0.0; sim.model.axles.len()],
            time: sim.state.time,
            sim,
        }
    }

    /// The simulation's internal step [s].
    pub fn step_size(&self) -> f64 {
        self.sim.step_size()
    }

    /// Contact force of every axle at the last sample, train order [N].
    pub fn forces(&self) -> &[f64] {
        &self.forces
    }

    /// The values at `target` [s], not before the last sample's time.
    pub fn sample(&mut self, target: f64) -> Result<MidSpanSample, SimError> {
        let last = self.sim.model.boundaries.len() - 2;
        let free = self.sim.model.closed_form_free
            && self.sim.state.segment == last
            && target > self.sim.state.next.t;
        if free {
            if !target.is_finite() {
                return Err(SimError::BadTime { target });
            }
            if target < self.time {
                return Err(SimError::Backwards {
                    time: self.time,
                    target,
                });
            }
            self.free_state(target);
        } else {
            self.sim.advance_to(target)?;
            self.interpolated_state();
        }
        self.time = target;
        Ok(self.evaluate(target))
    }

    /// The state at the simulation's time, interpolated as `evaluate_with` does.
    fn interpolated_state(&mut self) {
        let (g0, g1) = (&self.sim.state.prev, &self.sim.state.next);
        let (he, at_grid) = self.sim.interpolant();
        if at_grid {
            self.q.copy_from_slice(&g1.q);
            self.q_rate.copy_from_slice(&g1.q_rate);
            self.y.copy_from_slice(&g1.y);
            self.y_rate.copy_from_slice(&g1.y_rate);
            return;
        }
        interpolate(
            &he,
            (&g0.q, &g0.q_rate),
            (&g1.q, &g1.q_rate),
            (&mut self.q, &mut self.q_rate),
        );
        interpolate(
            &he,
            (&g0.y, &g0.y_rate),
            (&g1.y, &g1.y_rate),
            (&mut self.y, &mut self.y_rate),
        );
    }

    /// The free vibration at `target` from the last exit (`free_to`'s function), into the
    /// buffers (the simulation's state is left as it is).
    fn free_state(&mut self, target: f64) {
        let anchor = &self.sim.state.prev;
        self.sim.model.free_vibration_into(
            anchor,
            target - anchor.t,
            &mut self.free_exp,
            (&mut self.q, &mut self.q_rate, None),
            (&mut self.y, &mut self.y_rate, &mut self.y_acc),
        );
    }

    /// The outputs' arithmetic (`Model::evaluate_state`) for w, a and M at mid-span and the
    /// contact forces, on the state in the buffers at time `t`.
    fn evaluate(&mut self, t: f64) -> MidSpanSample {
        let m = &self.sim.model;
        let (q, qd, y, yr) = (&self.q, &self.q_rate, &self.y, &self.y_rate);
        let e = m.evaluate_state::<false, false>(
            (self.sim.state.segment, t, 0.5 * m.length),
            (|i| (q[i], qd[i]), |k| (y[k], yr[k])),
            (&mut self.forces, &mut [], &mut []),
        );
        MidSpanSample {
            w_mid: e.section.w,
            a_mid: e.section.w_acc,
            m_mid: e.section.moment,
        }
    }
}

/// Values and rates of the Hermite interpolant between (y0, v0) and (y1, v1).
fn interpolate(
    he: &Hermite,
    (y0, v0): (&[f64], &[f64]),
    (y1, v1): (&[f64], &[f64]),
    (y, v): (&mut [f64], &mut [f64]),
) {
    let n = y.len();
    let (y0, v0, y1, v1, v) = (&y0[..n], &v0[..n], &y1[..n], &v1[..n], &mut v[..n]);
    for i in 0..n {
        y[i] = he.value(y0[i], v0[i], y1[i], v1[i]);
        v[i] = he.rate(y0[i], v0[i], y1[i], v1[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sample of the sampler against `outputs_into` at the same times, bit for bit.
    fn same_bits_as_the_outputs(p: &Params, train: &Train, t_end: f64) {
        let sim = TrainSimulation::new(p.clone(), train.clone()).unwrap();
        let h = sim.step_size();
        let mut reference = sim.clone();
        let mut sampler = MidSpanSampler::new(sim);
        let mut out = TrainOutputs::default();
        let mut free = 0;
        for t in std::iter::once(0.0).chain(output_times(t_end, h)) {
            reference.advance_to(t).unwrap();
            reference.outputs_into(&mut out);
            let s = sampler.sample(t).unwrap();
            let bits = |x: f64| x.to_bits();
            assert_eq!(bits(s.w_mid), bits(out.w_mid), "{t}");
            assert_eq!(bits(s.a_mid), bits(out.a_mid), "{t}");
            assert_eq!(bits(s.m_mid), bits(out.m_mid), "{t}");
            let f: Vec<u64> = sampler.forces().iter().map(|&x| bits(x)).collect();
            let g: Vec<u64> = out.forces.iter().map(|&x| bits(x)).collect();
            assert_eq!(f, g, "{t}");
            free += usize::from(reference.state.segment == reference.model.boundaries.len() - 2);
        }
        assert!(free > 10, "the run must reach the free vibration");
    }

    #[test]
    fn samples_are_the_outputs_bits() {
        for preset in ["train-bridge", "thesis-appendix", "hyperloop-tube"] {
            let mut p = Params::preset(preset).unwrap();
            let car = Train::two_dof(&p);
            let t = p.crossing_time() + 0.2;
            same_bits_as_the_outputs(&p, &car, t);
            p.beam.damping_ratio = 0.02;
            p.contact.total_derivative = !p.contact.total_derivative;
            same_bits_as_the_outputs(&p, &car, t);
        }
        // Bogie cars (coupled free vibration, shared exponentials) and moving forces.
        let mut p = Params::preset("train-bridge").unwrap();
        p.beam.length = 20.0;
        p.vehicle.speed = 60.0;
        let ice = Train::builtin("ICE3-Velaro-E").unwrap();
        let t = (p.beam.length + ice.length()) / p.vehicle.speed + 0.1;
        same_bits_as_the_outputs(&p, &ice, t);
        let hslm = crate::physics::train_file::hslm(1).unwrap();
        let t = (p.beam.length + hslm.length()) / p.vehicle.speed + 0.1;
        same_bits_as_the_outputs(&p, &hslm, t);
    }
}
