//! Extreme but valid parameters, and invalid ones.
//!
//! - Property tests (proptest) over wide ranges: k ∈ [1e2, 1e13] N/m, c ∈ [0, 1e9] N·s/m,
//!   v ∈ [0.1, 1000] m/s, N ∈ [1, 1000], ζ ∈ [0, 0.5], W ∈ [1e-3, L]; every output stays
//!   finite, and in undamped runs (c = ζ = 0, total derivative) the energy balance
//!   E(t) − E(0) − ∫₀ᵗ P dt (P = `power_input`, the power of whatever keeps v constant) stays
//!   small against the energy scale E* = (Mg)²/(4k) + (Mg)²L³/(48·EI) (the spring's and the
//!   beam's static energies under the vehicle's weight), and never grows for ρ∞ < 1.
//! - Every out-of-range value is rejected with the parameter's name, by `Params::validate`
//!   and by the FMU at fmi2ExitInitializationMode; the model description's min/max are
//!   `ParamId::range`.
//!
//! Runtime is bounded: each case integrates at most `MAX_WORK` internal steps × (N + 2), so
//! slow speeds get a short end time (a part of the crossing).

mod common;

use proptest::prelude::*;
use vbi::physics::{ParamId, ParamKind, ParamValue, Params, Simulation};

/// Internal steps × (modes + 2) per case (≈ 0.1 s in a debug build).
const MAX_WORK: f64 = 3e5;

/// Largest relative energy-balance deviation seen, for the report (printed at the end of the
/// energy properties with --nocapture).
static LARGEST: std::sync::Mutex<(f64, String)> = std::sync::Mutex::new((0.0, String::new()));

#[derive(Debug, Clone)]
struct Case {
    k: f64,
    c: f64,
    v: f64,
    n: i64,
    zeta: f64,
    w_frac: f64,
}

fn params(case: &Case, rho: f64) -> Params {
    let mut p = Params::preset("train-bridge").unwrap();
    p.vehicle.stiffness = case.k;
    p.vehicle.damping = case.c;
    p.vehicle.speed = case.v;
    p.beam.modes = case.n;
    p.beam.damping_ratio = case.zeta;
    // W from 1e-3 m to L, log-uniform.
    let l = p.beam.length;
    p.vehicle.wheelbase = (1e-3f64.ln() + case.w_frac * (l.ln() - 1e-3f64.ln()))
        .exp()
        .min(l);
    p.solver.rho_infinity = rho;
    p
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..=hi.ln()).prop_map(|x: f64| x.exp())
}

fn cases(undamped: bool) -> impl Strategy<Value = Case> {
    let c = if undamped {
        Just(0.0).boxed()
    } else {
        prop_oneof![Just(0.0), log_uniform(1e-3, 1e9)].boxed()
    };
    let zeta = if undamped {
        Just(0.0).boxed()
    } else {
        (0.0..=0.5f64).boxed()
    };
    (
        log_uniform(1e2, 1e13),
        c,
        log_uniform(0.1, 1000.0),
        prop_oneof![1i64..=10, 1i64..=1000],
        zeta,
        0.0..=1.0f64,
    )
        .prop_map(|(k, c, v, n, zeta, w_frac)| Case {
            k,
            c,
            v,
            n,
            zeta,
            w_frac,
        })
}

/// Integrates on the internal grid up to a bounded end time; returns (max |balance| / E*,
/// max balance / E*) and checks every output for finiteness.
fn run(p: &Params) -> Result<(f64, f64), TestCaseError> {
    let mut sim = Simulation::new(p.clone())
        .map_err(|e| TestCaseError::fail(format!("valid parameters refused: {e}")))?;
    let h = sim.step_size();
    let steps_cap = (MAX_WORK / (p.beam.modes as f64 + 2.0)).floor();
    let t_end = (1.2 * p.crossing_time()).min(steps_cap * h);
    let n_out = ((t_end / h).floor() as usize).max(1);
    let mg = p.vehicle.mass * p.gravity;
    let scale = mg * mg / (4.0 * p.vehicle.stiffness)
        + mg * mg * p.beam.length.powi(3) / (48.0 * p.beam.ei);
    let e0 = sim.energy();
    let mut p_prev = sim.power_input();
    let mut work = 0.0;
    let (mut worst_abs, mut worst_growth) = (0.0f64, f64::NEG_INFINITY);
    let mut t_prev = 0.0;
    for i in 1..=n_out {
        let t = (i as f64 * h).min(t_end);
        sim.advance_to(t)
            .map_err(|e| TestCaseError::fail(format!("step to {t} failed: {e}")))?;
        let o = sim.outputs();
        let all = [
            o.q1,
            o.q2,
            o.w_mid,
            o.u,
            o.theta,
            o.a_mid,
            o.m_mid,
            o.x_front,
            o.x_rear,
            o.w_mid_rate,
            o.u_rate,
            o.theta_rate,
            o.shear_mid,
        ];
        prop_assert!(
            all.iter().all(|x| x.is_finite()),
            "non-finite output at t = {t}: {o:?}"
        );
        let pw = sim.power_input();
        let e = sim.energy();
        prop_assert!(e.is_finite() && pw.is_finite());
        work += 0.5 * (pw + p_prev) * (t - t_prev);
        p_prev = pw;
        t_prev = t;
        let balance = (e - e0 - work) / scale;
        worst_abs = worst_abs.max(balance.abs());
        worst_growth = worst_growth.max(balance);
    }
    Ok((worst_abs, worst_growth))
}

fn note(dev: f64, case: &Case, rho: f64) {
    let mut l = LARGEST.lock().unwrap();
    if dev > l.0 {
        *l = (dev, format!("{case:?}, rhoInfinity = {rho}"));
        println!(
            "largest energy-balance deviation so far: {dev:.3e} of E* for {}",
            l.1
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(32), failure_persistence: None, ..ProptestConfig::default() })]

    /// Any damping: all outputs finite.
    #[test]
    fn extreme_valid_parameters_give_finite_outputs(case in cases(false), rho in prop_oneof![Just(0.5), 0.0..=1.0f64]) {
        run(&params(&case, rho))?;
    }

    /// Undamped, ρ∞ = 1 (no numerical damping): the energy balance closes.
    #[test]
    fn undamped_energy_balance_closes(case in cases(true)) {
        let (dev, _) = run(&params(&case, 1.0))?;
        note(dev, &case, 1.0);
        prop_assert!(dev < 2e-2, "energy balance off by {dev:e} of E* for {case:?}");
    }

    /// Undamped, ρ∞ < 1 (numerically dissipative): the energy never grows beyond the balance.
    #[test]
    fn undamped_energy_does_not_grow(case in cases(true), rho in 0.0..0.99f64) {
        let (_, growth) = run(&params(&case, rho))?;
        note(growth.max(0.0), &case, rho);
        prop_assert!(growth < 2e-2, "energy grew by {growth:e} of E* for {case:?}, rho = {rho}");
    }
}

/// Values just outside each parameter's range, and non-finite ones.
fn bad_values(p: ParamId) -> Vec<ParamValue> {
    let (lo, hi) = p.range();
    match p.kind() {
        ParamKind::Real => {
            let mut v = vec![
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                hi * (1.0 + 1e-9) + 1e-300,
            ];
            v.push(if lo > 0.0 { lo * (1.0 - 1e-9) } else { -1e-300 });
            if p == ParamId::SolverStep {
                v.push(1e-10); // between 0 (automatic) and the smallest explicit step 1e-9
            }
            v.into_iter().map(ParamValue::Real).collect()
        }
        ParamKind::Integer => vec![
            ParamValue::Integer(lo as i64 - 1),
            ParamValue::Integer(hi as i64 + 1),
        ],
        ParamKind::Boolean => vec![],
    }
}

#[test]
fn out_of_range_values_are_rejected_with_the_name_by_validate() {
    let mut tried = 0;
    for &id in ParamId::ALL {
        for v in bad_values(id) {
            let mut p = Params::preset("train-bridge").unwrap();
            p.set(id, v).unwrap();
            let err = p
                .validate()
                .expect_err(&format!("{} = {v} accepted", id.name()))
                .to_string();
            assert!(err.contains(id.name()), "{err}");
            assert!(Simulation::new(p).is_err());
            tried += 1;
        }
        // And the bounds themselves are valid.
        let (lo, hi) = id.range();
        for b in [lo, hi] {
            let mut p = Params::preset("train-bridge").unwrap();
            let v = match id.kind() {
                ParamKind::Real => ParamValue::Real(b),
                ParamKind::Integer => ParamValue::Integer(b as i64),
                ParamKind::Boolean => ParamValue::Boolean(b != 0.0),
            };
            p.set(id, v).unwrap();
            assert!(
                p.validate().is_ok(),
                "{} = {v} (a bound) refused",
                id.name()
            );
        }
    }
    println!("{tried} out-of-range values rejected by Params::validate");
}

#[test]
fn out_of_range_values_are_rejected_with_the_name_by_the_fmu() {
    use common::{Fmi2Status, Raw};
    for &id in ParamId::ALL {
        for v in bad_values(id) {
            let raw = Raw::try_new("ranges", 1, &common::guid(), false).expect("instantiate");
            let vr = [common::vr(id.name())];
            let s = match v {
                ParamValue::Real(x) => raw.set_real(&vr, &[x]),
                ParamValue::Integer(n) => {
                    let n = n as i32;
                    unsafe { (raw.api.fmi2SetInteger)(raw.c, vr.as_ptr(), 1, &n) }
                }
                ParamValue::Boolean(_) => unreachable!(),
            };
            // Setting succeeds with a warning in the log; initialization refuses.
            assert_eq!(s, Fmi2Status::Ok);
            assert_eq!(
                raw.exit_init_status(),
                Fmi2Status::Error,
                "{} = {v}",
                id.name()
            );
            let msg = raw.last_message();
            assert!(
                msg.contains("fmi2ExitInitializationMode") && msg.contains(id.name()),
                "{msg}"
            );
        }
    }
}

/// The model description's min/max attributes are exactly `ParamId::range`.
#[test]
fn model_description_ranges_match_the_parameter_table() {
    let model = vbi::models::by_identifier("VehicleBridge").unwrap();
    let xml = vbi::fmi2::model_description_xml(model).unwrap();
    let committed = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(model.committed_path()),
    )
    .unwrap();
    assert_eq!(xml, committed);
    let attr = |var: &str, name: &str| -> Option<f64> {
        let at = var.find(&format!(" {name}=\""))? + name.len() + 3;
        var[at..at + var[at..].find('"')?].parse().ok()
    };
    for &id in ParamId::ALL {
        let at = xml.find(&format!("name=\"{}\"", id.name())).unwrap();
        let var = &xml[at..at + xml[at..].find("</ScalarVariable>").unwrap()];
        let (lo, hi) = id.range();
        match id.kind() {
            ParamKind::Boolean => assert!(attr(var, "min").is_none() && attr(var, "max").is_none()),
            _ => {
                assert_eq!(attr(var, "min"), Some(lo), "{} min", id.name());
                assert_eq!(attr(var, "max"), Some(hi), "{} max", id.name());
            }
        }
    }
}
