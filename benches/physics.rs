//! Cost of the coupled stepper: ns per internal step for N = 5, 50, 500, and a full converged
//! `train-bridge` crossing (automatic step) for the same N.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;
use vbi::physics::{Params, Simulation};

/// Steps timed per iteration in the per-step benchmark.
const STEPS: usize = 1000;

fn train(modes: i64) -> Params {
    let mut p = Params::preset("train-bridge").unwrap();
    p.beam.modes = modes;
    p
}

fn per_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    for modes in [5, 50, 500] {
        let p = train(modes);
        let mut start = Simulation::new(p.clone()).unwrap();
        // Both axles on the beam: the most expensive configuration.
        let t0 = 0.5 * p.beam.length / p.vehicle.speed;
        start.advance_to(t0).unwrap();
        let h = start.step_size();
        group.bench_function(format!("N={modes} x{STEPS}"), |b| {
            b.iter_batched_ref(
                || start.clone(),
                |sim| {
                    sim.advance_to(t0 + STEPS as f64 * h).unwrap();
                    black_box(sim.outputs().w_mid)
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

fn crossing(c: &mut Criterion) {
    let mut group = c.benchmark_group("crossing");
    group.sample_size(20);
    for modes in [5, 50, 500] {
        let p = train(modes);
        let t_end = p.crossing_time();
        group.bench_function(format!("train-bridge N={modes}"), |b| {
            b.iter(|| {
                let mut sim = Simulation::new(p.clone()).unwrap();
                sim.advance_to(t_end).unwrap();
                black_box(sim.outputs().w_mid)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, per_step, crossing);
criterion_main!(benches);
