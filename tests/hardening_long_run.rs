//! Long runs: `VBI_LONG_STEPS` communication steps of the FMU (N = 5, h = 1 ms: the crossing
//! takes 2.1 s, then free vibration), the communication points computed as `start + i·h`.
//! `make soak` runs 10⁶ steps (1000 s) in a release build
//! (`VBI_LONG_STEPS=1000000 cargo test --release --test hardening_long_run`); `make test` runs
//! 10⁵ (100 s) in the debug build. Unset: 10⁶ in a release build, 10⁵ in a debug one (see
//! [`steps`]); `CI` does not change it.
//!
//! - Time: every `fmi2DoStep(start + i·h, h)` is accepted (its point matches the FMU's time
//!   within the 1e-9 relative tolerance although `start + i·h + h` and `start + (i+1)·h` may
//!   differ by an ulp), and the final `fmi2LastSuccessfulTime` is exactly `start + n·h`.
//! - Energy: the FMU's outputs at the end are bit-identical to a library `Simulation` driven
//!   to the same communication points, whose energy is then checked after the crossing. With
//!   c = ζ = 0 the free system is linear and undamped, and after the last exit it is
//!   evaluated in closed form (each mode and the car's bounce and pitch an exact undamped
//!   oscillation from the exit state), whatever ρ∞: E may only change by rounding, tolerance
//!   1e-9·E* (E* = the energy after the crossing; each value is one evaluation from the exit,
//!   nothing accumulates).
//! - The halves, the same way: Bridge.fmu (a load crosses, then free vibration; the modal
//!   energy from the FMU state) and Vehicle2DOF.fmu (a rail step, then rigid rails; the energy
//!   from the outputs).

mod common;

use common::{output_vrs, vr, Fmi2Status, Raw};
use vbi::physics::{Params, Simulation};

/// `VBI_LONG_STEPS` (`make test`: 100000 in debug, `make soak`: 1000000 in release); unset, 10⁶
/// in a release test build and 10⁵ in a debug one (~1 min for 10⁶ steps in debug).
fn steps() -> u64 {
    std::env::var("VBI_LONG_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(if cfg!(debug_assertions) {
            100_000
        } else {
            1_000_000
        })
}
const H: f64 = 1e-3;
const START: f64 = 0.0;

fn undamped(rho: f64) -> Params {
    let mut p = Params::preset("train-bridge").unwrap();
    p.vehicle.damping = 0.0;
    p.beam.damping_ratio = 0.0;
    p.solver.rho_infinity = rho;
    p
}

/// Energy samples after the crossing every 1000 steps, from the library simulation driven
/// through the same communication points; and its final outputs.
fn library_run(p: &Params) -> (Vec<f64>, Vec<f64>) {
    let mut sim = Simulation::new(p.clone()).unwrap();
    let exit = p.crossing_time();
    let mut energies = Vec::new();
    for i in 1..=steps() {
        sim.advance_to(START + i as f64 * H).unwrap();
        if i % 1000 == 0 && sim.time() > exit + 0.01 {
            energies.push(sim.energy());
        }
    }
    let o = sim.outputs();
    let outs = vbi::models::vehicle_bridge::OutputId::ALL
        .iter()
        .map(|id| id.value(&o))
        .collect();
    (energies, outs)
}

fn fmu_run(rho: f64) -> Vec<f64> {
    let mut raw = Raw::new("long");
    assert_eq!(
        raw.set_real(
            &[
                vr("vehicle.damping"),
                vr("beam.dampingRatio"),
                vr("solver.rhoInfinity")
            ],
            &[0.0, 0.0, rho]
        ),
        Fmi2Status::Ok
    );
    let n = steps();
    let stop = START + n as f64 * H;
    raw.init(Some(stop));
    for i in 0..n {
        let s = raw.do_step(START + i as f64 * H, H);
        assert_eq!(s, Fmi2Status::Ok, "step {i}: {}", raw.last_message());
    }
    let mut t = f64::NAN;
    assert_eq!(
        unsafe { (raw.api.fmi2GetRealStatus)(raw.c, 2, &mut t) },
        Fmi2Status::Ok
    );
    // The FMU's time is the last target, start + (n-1)·h + h, which must be the exact value
    // start + n·h within one ulp (with 10⁶ steps both are exactly 1000.0).
    assert_eq!(t, START + (n - 1) as f64 * H + H);
    assert_eq!(t, stop, "final time {t} differs from start + n·h = {stop}");
    // One more step would pass stopTime: refused.
    assert_eq!(raw.do_step(t, H), Fmi2Status::Error);
    raw.get_real(&output_vrs()).unwrap()
}

fn check(rho: f64) {
    let p = undamped(rho);
    let t0 = std::time::Instant::now();
    let outs = fmu_run(rho);
    let t_fmu = t0.elapsed();
    let (energies, lib_outs) = library_run(&p);
    assert!(
        outs.iter()
            .zip(&lib_outs)
            .all(|(a, b)| a.to_bits() == b.to_bits()),
        "FMU {outs:?} vs library {lib_outs:?}"
    );
    let e_exit = energies[0];
    let scale = e_exit.abs();
    let drift = energies
        .iter()
        .map(|e| (e - e_exit) / scale)
        .fold(0.0f64, |m, d| if d.abs() > m.abs() { d } else { m });
    let growth = energies
        .iter()
        .map(|e| (e - e_exit) / scale)
        .fold(f64::NEG_INFINITY, f64::max);
    println!(
        "rhoInfinity = {rho}: {} DoSteps in {:.1} s; energy after the crossing {e_exit:.6e} J, largest relative change {drift:.3e}, largest growth {growth:.3e}",
        steps(),
        t_fmu.as_secs_f64()
    );
    assert!(drift.abs() < 1e-9, "energy drift {drift:e}");
    assert!(growth < 1e-12, "energy grew by {growth:e}");
}

#[test]
fn a_million_steps_conserving() {
    check(1.0);
}

#[test]
fn a_million_steps_dissipative_default() {
    check(0.5);
}

// ----- the halves: Bridge.fmu and Vehicle2DOF.fmu -----

use common::{vr_of, ModelKind};

/// Runs `steps()` communication steps of `kind` (undamped, ρ∞ = `rho`) with `inputs(raw, t)`
/// called before each, checks the time contract, and returns `energy(raw)` sampled every 1000
/// steps once `t > settle` (after the excitation).
fn part_run(
    kind: ModelKind,
    rho: f64,
    settle: f64,
    params: &[(&str, f64)],
    inputs: impl Fn(&Raw, f64),
    energy: impl Fn(&Raw) -> f64,
) -> Vec<f64> {
    let mut raw = Raw::new_model("long", kind);
    let (names, values): (Vec<u32>, Vec<f64>) = params
        .iter()
        .chain(&[("solver.rhoInfinity", rho)])
        .map(|&(n, x)| (vr_of(kind, n), x))
        .unzip();
    assert_eq!(raw.set_real(&names, &values), Fmi2Status::Ok);
    let n = steps();
    let stop = START + n as f64 * H;
    raw.init(Some(stop));
    let mut energies = Vec::new();
    for i in 0..n {
        let t = START + i as f64 * H;
        inputs(&raw, t);
        let s = raw.do_step(t, H);
        assert_eq!(s, Fmi2Status::Ok, "step {i}: {}", raw.last_message());
        if (i + 1) % 1000 == 0 && t > settle {
            energies.push(energy(&raw));
        }
    }
    let mut t = f64::NAN;
    assert_eq!(
        unsafe { (raw.api.fmi2GetRealStatus)(raw.c, 2, &mut t) },
        Fmi2Status::Ok
    );
    assert_eq!(t, stop, "final time {t} differs from start + n·h = {stop}");
    assert_eq!(raw.do_step(t, H), Fmi2Status::Error);
    energies
}

/// Largest relative change and largest relative growth of the energy from its first sample.
fn changes(kind: ModelKind, rho: f64, energies: &[f64]) -> (f64, f64) {
    let e0 = energies[0];
    let rel: Vec<f64> = energies.iter().map(|e| (e - e0) / e0.abs()).collect();
    let drift = rel
        .iter()
        .fold(0.0f64, |m, &d| if d.abs() > m.abs() { d } else { m });
    let growth = rel.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "{kind:?}, rhoInfinity = {rho}: {} DoSteps; free-vibration energy {e0:.6e} J, largest relative change {drift:.3e}, largest growth {growth:.3e}",
        steps()
    );
    (drift, growth)
}

/// Bridge: one undamped 100 kN load crossing at 55.6 m/s (position set each step, with its
/// derivative; load 2 stays off the beam), then free vibration, `steps()` in total; the modal energy
/// Σ ½ m_b (q̇ₙ² + ωₙ² qₙ²) from the FMU state.
fn bridge(rho: f64) -> (f64, f64) {
    let p = Params::preset("train-bridge").unwrap();
    let (l, v) = (p.beam.length, 55.6);
    let omega = vbi::physics::modes::natural_frequencies(
        p.beam.modes as usize,
        l,
        p.beam.ei,
        p.mass_per_length(),
    );
    let modal_mass = 0.5 * p.mass_per_length() * l;
    let pos = vr_of(ModelKind::Bridge, "load[1].position");
    let force = vr_of(ModelKind::Bridge, "load[1].force");
    let energies = part_run(
        ModelKind::Bridge,
        rho,
        l / v + 0.01,
        &[("beam.dampingRatio", 0.0)],
        |raw, t| {
            if t <= l / v + 0.01 {
                assert_eq!(raw.set_real(&[pos, force], &[v * t, 1e5]), Fmi2Status::Ok);
                assert_eq!(
                    raw.set_input_derivatives(&[pos], &[1], &[v]),
                    Fmi2Status::Ok
                );
            }
        },
        |raw| {
            let snap = vbi::fmi2::state::SavedState::deserialize(
                ModelKind::Bridge.model_type(),
                &raw.serialized_state(),
            )
            .unwrap();
            let beam = snap
                .model
                .downcast_ref::<vbi::models::bridge::BridgeState>()
                .unwrap()
                .beam
                .clone()
                .unwrap();
            beam.q
                .iter()
                .zip(&beam.q_rate)
                .zip(&omega)
                .map(|((q, r), w)| 0.5 * modal_mass * (r * r + w * w * q * q))
                .sum()
        },
    );
    changes(ModelKind::Bridge, rho, &energies)
}

/// Vehicle2DOF: undamped, a 1 mm rail step under the front axle for 50 ms, then rigid rails;
/// energy ½Mu̇² + ½Jθ̇² + k(u − u₀)² + k(W/2)²θ² from the outputs.
fn vehicle(rho: f64) -> (f64, f64) {
    let p = Params::preset("train-bridge").unwrap();
    let veh = p.vehicle;
    let u0 = veh.mass * p.gravity / (2.0 * veh.stiffness);
    let half = 0.5 * veh.wheelbase;
    let rail = vr_of(ModelKind::Vehicle2DOF, "rail[2].deflection");
    let outs = ["u", "theta", "u_rate", "theta_rate"].map(|n| vr_of(ModelKind::Vehicle2DOF, n));
    let energies = part_run(
        ModelKind::Vehicle2DOF,
        rho,
        0.06,
        &[("vehicle.damping", 0.0)],
        |raw, t| {
            if t == START || (t - 0.05).abs() < 0.5 * H {
                let d = if t < 0.05 { 1e-3 } else { 0.0 };
                assert_eq!(raw.set_real(&[rail], &[d]), Fmi2Status::Ok);
            }
        },
        |raw| {
            let o = raw.get_real(&outs).unwrap();
            let (u, th, ur, thr) = (o[0], o[1], o[2], o[3]);
            0.5 * veh.mass * ur * ur
                + 0.5 * veh.inertia * thr * thr
                + veh.stiffness * (u - u0) * (u - u0)
                + veh.stiffness * half * half * th * th
        },
    );
    changes(ModelKind::Vehicle2DOF, rho, &energies)
}

#[test]
fn a_million_bridge_steps() {
    let (drift, _) = bridge(1.0);
    assert!(drift.abs() < 1e-9, "energy drift {drift:e}");
    let (_, growth) = bridge(0.5);
    assert!(growth < 1e-12, "energy grew by {growth:e}");
}

#[test]
fn a_million_vehicle_steps() {
    let (drift, _) = vehicle(1.0);
    assert!(drift.abs() < 1e-9, "energy drift {drift:e}");
    let (_, growth) = vehicle(0.5);
    assert!(growth < 1e-12, "energy grew by {growth:e}");
}
