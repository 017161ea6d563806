//! 16 instances simulated concurrently in 8 threads give results bit-identical to the same
//! runs done one after the other: instances share no mutable state (the variable table and
//! the GUID are built once and immutable; everything else lives in the instance).

mod common;

use common::{vr, Fmi2Status, Raw};

const INSTANCES: usize = 16;
const THREADS: usize = 8;
const STEPS: usize = 300;
const H: f64 = 0.005;

/// One run: instance `i` gets its own speed and mode count, so runs differ from each other.
fn run(i: usize) -> Vec<u64> {
    let mut raw = Raw::new(&format!("thread-{i}"));
    let speed = 20.0 + 5.0 * i as f64;
    let modes = 1 + (i % 6) as i32 * 3;
    assert_eq!(
        raw.set_real(&[vr("vehicle.speed")], &[speed]),
        Fmi2Status::Ok
    );
    let s = unsafe {
        (raw.api.fmi2SetInteger)(raw.c, [vr("beam.modes")].as_ptr(), 1, [modes].as_ptr())
    };
    assert_eq!(s, Fmi2Status::Ok);
    raw.init(None);
    let mut bits = Vec::with_capacity(STEPS * 13);
    for k in 0..STEPS {
        assert_eq!(raw.do_step(k as f64 * H, H), Fmi2Status::Ok);
        bits.extend(raw.outputs().iter().map(|x| x.to_bits()));
    }
    bits
}

#[test]
fn concurrent_runs_are_bit_identical_to_serial_runs() {
    common::packed();
    let serial: Vec<Vec<u64>> = (0..INSTANCES).map(run).collect();
    // Eight threads, two instances each, interleaving their steps.
    let concurrent: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                s.spawn(move || {
                    let mine: Vec<usize> = (0..INSTANCES).filter(|i| i % THREADS == t).collect();
                    mine.into_iter().map(|i| (i, run(i))).collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<(usize, Vec<u64>)> = handles
            .into_iter()
            .flat_map(|h| h.join().expect("thread"))
            .collect();
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, b)| b).collect()
    });
    for i in 0..INSTANCES {
        assert_eq!(serial[i].len(), concurrent[i].len());
        assert!(
            serial[i] == concurrent[i],
            "instance {i} differs between serial and concurrent runs"
        );
    }
    // The runs really differ from each other (the comparison is not vacuous).
    assert_ne!(serial[0], serial[1]);
}

/// Also with the instances' steps interleaved inside one thread pool: each of 8 threads owns
/// two live instances at the same time and alternates between them.
#[test]
fn interleaved_instances_in_threads_match_serial() {
    common::packed();
    let serial: Vec<Vec<u64>> = (0..INSTANCES).map(run).collect();
    let results: Vec<(usize, Vec<u64>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                s.spawn(move || {
                    let ids = [t, t + THREADS];
                    let mut raws: Vec<Raw> = ids
                        .iter()
                        .map(|&i| {
                            let mut raw = Raw::new(&format!("inter-{i}"));
                            let speed = 20.0 + 5.0 * i as f64;
                            let modes = 1 + (i % 6) as i32 * 3;
                            raw.set_real(&[vr("vehicle.speed")], &[speed]);
                            unsafe {
                                (raw.api.fmi2SetInteger)(
                                    raw.c,
                                    [vr("beam.modes")].as_ptr(),
                                    1,
                                    [modes].as_ptr(),
                                )
                            };
                            raw.init(None);
                            raw
                        })
                        .collect();
                    let mut bits = vec![Vec::new(), Vec::new()];
                    for k in 0..STEPS {
                        for (j, raw) in raws.iter_mut().enumerate() {
                            assert_eq!(raw.do_step(k as f64 * H, H), Fmi2Status::Ok);
                            bits[j].extend(raw.outputs().iter().map(|x| x.to_bits()));
                        }
                    }
                    ids.into_iter().zip(bits).collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("thread"))
            .collect()
    });
    for (i, bits) in results {
        assert!(bits == serial[i], "instance {i} differs");
    }
}
