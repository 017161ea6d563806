//! Speed sweeps of a train: the extreme response of one crossing per speed.
//!
//! For every speed v one train run ([`simulate_train_each`]) goes from t = 0 to
//! t_end = (L + ℓ)/v + T_free (ℓ the train's length: the last axle leaves at (L + ℓ)/v), sampled
//! at the internal step, as `vbi simulate --train --t-end t_end` writes it by default.
//!
//! DAF = max w_mid / w_qs, where w_qs is the train's quasi-static maximum of w_mid: the largest
//! mid-span deflection of the beam under the train's static axle loads Pₖ placed at every
//! position, from the Euler–Bernoulli influence line of a simply supported span,
//! w(L/2; a) = P·a·(3L² − 4a²)/(48·EI) for a load at a ≤ L/2 (symmetric for a > L/2). The
//! positions are the train's leading-axle positions from 0 to L + ℓ in steps of at most L/2000,
//! refined at every position where an axle is at mid-span (where the maxima of a sum of
//! influence lines lie).

use crate::analysis::sweep::params_at_speed;
use crate::physics::train::{automatic_step, simulate_train_each, Train};
use crate::physics::Params;
use rayon::prelude::*;

/// Header of a train sweep CSV.
pub const TRAIN_SWEEP_CSV_HEADER: &str =
    "speed,max_w_mid,min_w_mid,max_abs_a_mid,max_M_mid,max_axle_force,min_axle_force,daf,step,t_end";

/// One row of a train sweep (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct TrainSweepRow {
    pub speed: f64,
    pub max_w_mid: f64,
    pub min_w_mid: f64,
    pub max_abs_a_mid: f64,
    pub max_m_mid: f64,
    pub max_axle_force: f64,
    pub min_axle_force: f64,
    pub daf: f64,
    pub step: f64,
    pub t_end: f64,
}

impl TrainSweepRow {
    /// The CSV line (full precision).
    pub fn csv_line(&self) -> String {
        [
            self.speed,
            self.max_w_mid,
            self.min_w_mid,
            self.max_abs_a_mid,
            self.max_m_mid,
            self.max_axle_force,
            self.min_axle_force,
            self.daf,
            self.step,
            self.t_end,
        ]
        .iter()
        .map(|x| format!("{x:e}"))
        .collect::<Vec<_>>()
        .join(",")
    }
}

/// Mid-span deflection of a simply supported span under a static load `p` [N] at `a` [m]
/// (0 off the span) [m].
fn midspan_influence(p: f64, a: f64, length: f64, ei: f64) -> f64 {
    if !(0.0..=length).contains(&a) {
        return 0.0;
    }
    let a = a.min(length - a);
    p * a * (3.0 * length * length - 4.0 * a * a) / (48.0 * ei)
}

/// The train's quasi-static maximum of w_mid [m] (module documentation).
pub fn quasi_static_max_w_mid(p: &Params, train: &Train) -> f64 {
    let distances = train.axle_offsets();
    let loads = train.static_loads(p.gravity);
    let (length, ei) = (p.beam.length, p.beam.ei);
    let w_at = |lead: f64| -> f64 {
        distances
            .iter()
            .zip(&loads)
            .map(|(d, &load)| midspan_influence(load, lead - d, length, ei))
            .sum()
    };
    let end = length + train.length();
    let n = ((end / (length / 2000.0)).ceil() as usize).max(1);
    let coarse = (0..=n).map(|i| end * i as f64 / n as f64);
    let at_midspan = distances.iter().map(|d| d + length / 2.0);
    coarse.chain(at_midspan).map(w_at).fold(0.0, f64::max)
}

/// The extremes of one crossing of `train` at the speed of `p` plus `free_vibration` [s].
pub fn evaluate_train(
    p: &Params,
    train: &Train,
    free_vibration: f64,
) -> Result<TrainSweepRow, String> {
    let v = p.vehicle.speed;
    let t_end = (p.beam.length + train.length()) / v + free_vibration;
    let step = if p.solver.step > 0.0 {
        p.solver.step
    } else {
        automatic_step(p, train)
    };
    let mut row = TrainSweepRow {
        speed: v,
        max_w_mid: f64::NEG_INFINITY,
        min_w_mid: f64::INFINITY,
        max_abs_a_mid: 0.0,
        max_m_mid: f64::NEG_INFINITY,
        max_axle_force: f64::NEG_INFINITY,
        min_axle_force: f64::INFINITY,
        daf: 0.0,
        step,
        t_end,
    };
    simulate_train_each(p, train, t_end, step, |o| {
        row.max_w_mid = row.max_w_mid.max(o.w_mid);
        row.min_w_mid = row.min_w_mid.min(o.w_mid);
        row.max_abs_a_mid = row.max_abs_a_mid.max(o.a_mid.abs());
        row.max_m_mid = row.max_m_mid.max(o.m_mid);
        for &f in &o.forces {
            row.max_axle_force = row.max_axle_force.max(f);
            row.min_axle_force = row.min_axle_force.min(f);
        }
        Ok(())
    })?;
    row.daf = row.max_w_mid / quasi_static_max_w_mid(p, train);
    Ok(row)
}

/// One [`evaluate_train`] per speed, in parallel, rows in the order of `speeds`.
pub fn run_train_sweep(
    base: &Params,
    train: &Train,
    speeds: &[f64],
    free_vibration: f64,
    on_done: &(dyn Fn() + Sync),
) -> Result<Vec<TrainSweepRow>, String> {
    speeds
        .par_iter()
        .map(|&v| {
            let r = params_at_speed(base, v)
                .and_then(|p| evaluate_train(&p, train, free_vibration))
                .map_err(|e| format!("speed {v} m/s: {e}"));
            on_done();
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One load: the influence line's maximum is P·L³/(48·EI), at mid-span.
    #[test]
    fn quasi_static_maximum_of_one_load_is_the_closed_form() {
        let p = Params::preset("train-bridge").unwrap();
        let train = Train::builtin("HSLM-A1").unwrap();
        let one = Train {
            name: "one".into(),
            vehicles: vec![crate::physics::train::VehicleSpec {
                offset: 0.0,
                model: crate::physics::train::VehicleModel::Force {
                    axles: vec![0.0],
                    loads: vec![1e5],
                },
            }],
        };
        let w = quasi_static_max_w_mid(&p, &one);
        let exact = 1e5 * p.beam.length.powi(3) / (48.0 * p.beam.ei);
        assert!((w - exact).abs() <= 1e-12 * exact, "{w} vs {exact}");
        // A train is heavier than any one of its axles.
        assert!(quasi_static_max_w_mid(&p, &train) > 170e3 / 1e5 * exact);
    }
}
