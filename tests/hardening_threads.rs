//! 16 instances simulated concurrently in 8 threads give results bit-identical to the same
//! runs done one after the other: instances share no mutable state (the variable tables and
//! the GUIDs are built once and immutable; everything else lives in the instance). For each
//! of the models of the library: `VehicleBridge`, `Bridge` (1, 2 or 64 loads, moving loads set
//! at every step, in even runs with their derivatives, in odd runs without: their speeds
//! inferred), `Vehicle2DOF` (rail inputs set at every step) and `TrainBridge` (HSLM trains and
//! the bogie train of its resources, by `fmi2SetString`).

mod common;

use common::{vr, vr_of, Fmi2Status, ModelKind, Raw};

const INSTANCES: usize = 16;
const THREADS: usize = 8;
const STEPS: usize = 300;
const H: f64 = 0.005;

/// One instance of `kind` with its own parameters and inputs (instance `i`), stepped by the
/// caller: runs differ from each other.
struct Run {
    kind: ModelKind,
    i: usize,
    raw: Raw,
    /// Bridge: the number of loads.
    loads: usize,
}

fn set_integer(raw: &Raw, vr: u32, value: i32) {
    let s = unsafe { (raw.api.fmi2SetInteger)(raw.c, [vr].as_ptr(), 1, [value].as_ptr()) };
    assert_eq!(s, Fmi2Status::Ok);
}

impl Run {
    fn new(kind: ModelKind, i: usize) -> Run {
        let name = format!("thread-{kind:?}-{i}");
        let mut loads = 0;
        let mut raw = match kind {
            ModelKind::VehicleBridge => {
                let raw = Raw::new(&name);
                let speed = 20.0 + 5.0 * i as f64;
                assert_eq!(
                    raw.set_real(&[vr("vehicle.speed")], &[speed]),
                    Fmi2Status::Ok
                );
                set_integer(&raw, vr("beam.modes"), 1 + (i % 6) as i32 * 3);
                raw
            }
            ModelKind::Bridge => {
                let raw = Raw::new_model(&name, kind);
                // 1, 2 or 64 loads (only the first three move).
                loads = [1, 2, 64][i % 3];
                set_integer(&raw, vr_of(kind, "loads.count"), loads as i32);
                set_integer(&raw, vr_of(kind, "beam.modes"), 1 + (i % 6) as i32 * 3);
                raw
            }
            ModelKind::Vehicle2DOF => {
                let raw = Raw::new_model(&name, kind);
                let speed = 20.0 + 5.0 * i as f64;
                assert_eq!(
                    raw.set_real(&[vr_of(kind, "vehicle.speed")], &[speed]),
                    Fmi2Status::Ok
                );
                raw
            }
            ModelKind::TrainBridge => {
                let raw = Raw::new_model(&name, kind);
                let train = match i % 8 {
                    3 => c"ice3-velaro-e.toml",
                    1 | 5 => c"HSLM-A4",
                    2 | 6 => c"hslm-a9",
                    _ => c"HSLM-A1",
                };
                let s = unsafe {
                    (raw.api.fmi2SetString)(
                        raw.c,
                        [vr_of(kind, "train.name")].as_ptr(),
                        1,
                        [train.as_ptr()].as_ptr(),
                    )
                };
                assert_eq!(s, Fmi2Status::Ok);
                let speed = 60.0 + 5.0 * i as f64;
                assert_eq!(
                    raw.set_real(&[vr_of(kind, "train.speed")], &[speed]),
                    Fmi2Status::Ok
                );
                set_integer(&raw, vr_of(kind, "beam.modes"), 1 + (i % 3) as i32 * 2);
                raw
            }
        };
        raw.init(None);
        Run {
            kind,
            i,
            raw,
            loads,
        }
    }

    /// Sets this step's inputs (the halves), does step `k` and returns the outputs (and the
    /// halves' order-1 output derivatives) as bit patterns.
    fn step(&mut self, k: usize) -> Vec<u64> {
        let (kind, i, raw) = (self.kind, self.i, &self.raw);
        let t = k as f64 * H;
        let vr = |name: &str| vr_of(kind, name);
        let names: &[&str] = match kind {
            ModelKind::VehicleBridge => &[],
            ModelKind::Bridge => {
                // Loads 12.6 m apart at 20 + 5i m/s, forces depending on i; positions set
                // at every point with their derivative.
                let v = 20.0 + 5.0 * i as f64;
                let (mut vrs, mut vals, mut pos) = (Vec::new(), Vec::new(), Vec::new());
                for j in 1..=self.loads.min(3) {
                    vrs.extend([
                        vr(&format!("load[{j}].position")),
                        vr(&format!("load[{j}].force")),
                    ]);
                    vals.extend([v * t - 12.6 * (j - 1) as f64, 1e5 + 1e4 * (i + j) as f64]);
                    pos.push(vr(&format!("load[{j}].position")));
                }
                assert_eq!(raw.set_real(&vrs, &vals), Fmi2Status::Ok);
                // Odd runs pass no derivatives: their loads' speeds are inferred.
                let n = pos.len();
                if i % 2 == 0 {
                    assert_eq!(
                        raw.set_input_derivatives(&pos, &vec![1; n], &vec![v; n]),
                        Fmi2Status::Ok
                    );
                }
                &[
                    "load[1].deflection",
                    "load[1].velocity",
                    "load[1].velocityPartial",
                    "load[2].deflection",
                    "load[3].velocity",
                    "w_mid",
                    "M_mid",
                ]
            }
            ModelKind::Vehicle2DOF => {
                // Rails oscillating with an amplitude and a frequency depending on i.
                let (a, w) = (
                    1e-3 * (1 + i) as f64,
                    2.0 * std::f64::consts::PI * (2 + i) as f64,
                );
                let rails = [
                    vr("rail[1].deflection"),
                    vr("rail[1].velocity"),
                    vr("rail[2].deflection"),
                    vr("rail[2].velocity"),
                ];
                let (r1, r2) = ((w * t).sin(), (w * t + 0.5).sin());
                let (d1, d2) = ((w * t).cos(), (w * t + 0.5).cos());
                assert_eq!(
                    raw.set_real(&rails, &[a * r1, a * w * d1, a * r2, a * w * d2]),
                    Fmi2Status::Ok
                );
                assert_eq!(
                    raw.set_input_derivatives(
                        &rails,
                        &[1; 4],
                        &[a * w * d1, -a * w * w * r1, a * w * d2, -a * w * w * r2]
                    ),
                    Fmi2Status::Ok
                );
                &common::VEHICLE_OUTPUTS
            }
            ModelKind::TrainBridge => &[
                "w_mid",
                "a_mid",
                "M_mid",
                "axle[1].force",
                "axle[5].force",
                "axle[5].position",
                "vehicle[1].acceleration",
                "vehicle[2].acceleration",
            ],
        };
        assert_eq!(raw.do_step(t, H), Fmi2Status::Ok);
        if kind == ModelKind::VehicleBridge {
            return raw.outputs().iter().map(|x| x.to_bits()).collect();
        }
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        let mut bits: Vec<u64> = raw
            .get_real(&vrs)
            .expect("fmi2GetReal")
            .iter()
            .map(|x| x.to_bits())
            .collect();
        if kind == ModelKind::TrainBridge {
            return bits;
        }
        let d = raw
            .output_derivatives(&vrs, &vec![1; vrs.len()])
            .expect("fmi2GetRealOutputDerivatives");
        bits.extend(d.iter().map(|x| x.to_bits()));
        bits
    }
}

/// One whole run of instance `i` of `kind`.
fn run(kind: ModelKind, i: usize) -> Vec<u64> {
    let mut r = Run::new(kind, i);
    (0..STEPS).flat_map(|k| r.step(k)).collect()
}

fn concurrent_runs_match_serial(kind: ModelKind) {
    common::packed();
    let serial: Vec<Vec<u64>> = (0..INSTANCES).map(|i| run(kind, i)).collect();
    // Eight threads, two instances each, one after the other.
    let concurrent: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                s.spawn(move || {
                    let mine: Vec<usize> = (0..INSTANCES).filter(|i| i % THREADS == t).collect();
                    mine.into_iter()
                        .map(|i| (i, run(kind, i)))
                        .collect::<Vec<_>>()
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
            "{kind:?} instance {i} differs between serial and concurrent runs"
        );
    }
    // The runs really differ from each other (the comparison is not vacuous).
    for i in 1..INSTANCES {
        assert_ne!(
            serial[0], serial[i],
            "{kind:?}: instances 0 and {i} ran alike"
        );
    }
}

/// With the instances' steps interleaved: each of 8 threads owns two live instances at the
/// same time and alternates between them.
fn interleaved_runs_match_serial(kind: ModelKind) {
    common::packed();
    let serial: Vec<Vec<u64>> = (0..INSTANCES).map(|i| run(kind, i)).collect();
    let results: Vec<(usize, Vec<u64>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                s.spawn(move || {
                    let ids = [t, t + THREADS];
                    let mut runs: Vec<Run> = ids.iter().map(|&i| Run::new(kind, i)).collect();
                    let mut bits = vec![Vec::new(), Vec::new()];
                    for k in 0..STEPS {
                        for (j, r) in runs.iter_mut().enumerate() {
                            bits[j].extend(r.step(k));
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
    assert_eq!(results.len(), INSTANCES);
    for (i, bits) in results {
        assert!(bits == serial[i], "{kind:?} instance {i} differs");
    }
}

#[test]
fn concurrent_runs_are_bit_identical_to_serial_runs() {
    concurrent_runs_match_serial(ModelKind::VehicleBridge);
}

#[test]
fn interleaved_instances_in_threads_match_serial() {
    interleaved_runs_match_serial(ModelKind::VehicleBridge);
}

#[test]
fn bridge_concurrent_runs_are_bit_identical_to_serial_runs() {
    concurrent_runs_match_serial(ModelKind::Bridge);
}

#[test]
fn bridge_interleaved_instances_in_threads_match_serial() {
    interleaved_runs_match_serial(ModelKind::Bridge);
}

#[test]
fn vehicle2dof_concurrent_runs_are_bit_identical_to_serial_runs() {
    concurrent_runs_match_serial(ModelKind::Vehicle2DOF);
}

#[test]
fn vehicle2dof_interleaved_instances_in_threads_match_serial() {
    interleaved_runs_match_serial(ModelKind::Vehicle2DOF);
}

#[test]
fn train_bridge_concurrent_runs_are_bit_identical_to_serial_runs() {
    concurrent_runs_match_serial(ModelKind::TrainBridge);
}

#[test]
fn train_bridge_interleaved_instances_in_threads_match_serial() {
    interleaved_runs_match_serial(ModelKind::TrainBridge);
}
