//! The train-bridge speed sweep 10..300 m/s in 2 m/s steps (146 speeds, N = 5 modes, 2 s of
//! free vibration), with rayon on all cores and on a 1-thread pool.
//!
//! `cargo bench --bench sweep`; the speed-up is the ratio of the two medians.

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use vbi::analysis::sweep::{run_sweep, SpeedRange, DEFAULT_FREE_VIBRATION};
use vbi::physics::Params;

fn sweep(c: &mut Criterion) {
    let p = Params::preset("train-bridge").unwrap();
    assert_eq!(p.beam.modes, 5);
    let speeds = "10:300:2".parse::<SpeedRange>().unwrap().speeds();
    assert_eq!(speeds.len(), 146);
    let run = || run_sweep(&p, &speeds, DEFAULT_FREE_VIBRATION, &|| {}).unwrap();

    let mut g = c.benchmark_group("train_bridge_sweep_146_speeds");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));
    let all = rayon::current_num_threads();
    g.bench_function(format!("rayon_{all}_threads"), |b| b.iter(run));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("rayon_1_thread", |b| b.iter(|| one.install(run)));
    g.finish();
}

criterion_group!(benches, sweep);
criterion_main!(benches);
