//! What the models share: parameter rows from the one parameter table
//! ([`crate::physics::ParamId::ALL`]), the start values, the default experiment.

use crate::fmi2::model::{Causality, DefaultExperiment, Value, VarType, Variability, Variable};
use crate::physics::{ParamId, ParamKind, ParamValue, Params};

/// The preset whose values are the parameters' start values.
pub const START_PRESET: &str = "train-bridge";
/// `DefaultExperiment/@stepSize` [s].
pub const DEFAULT_STEP_SIZE: f64 = 1e-3;

/// What t = 0 and `startTime` mean for the two halves.
pub const HALF_START_TIME: &str = "startTime only sets the clock: nothing is integrated before it. The beam starts at rest and the vehicle in static equilibrium on level rails at startTime; the inputs then drive them from there.";

/// Why the halves are Co-Simulation only (both documentation pages).
pub const HALF_CO_SIMULATION_ONLY_HTML: &str = "<p><b>Co-Simulation only.</b> The loads (Bridge) \
and the rails (Vehicle2DOF) are inputs, so when an axle enters or leaves the beam depends on \
inputs the FMU cannot foresee; VehicleBridge and TrainBridge, whose axles move at a known \
speed, are also Model Exchange FMUs. fmi2Instantiate refuses fmi2ModelExchange.</p>\n";

/// How the halves are connected to reproduce `VehicleBridge` (both documentation pages).
pub const WIRING_HTML: &str = "<h2>Coupling Bridge and Vehicle2DOF</h2>\n\
<p>Load 1 is the rear axle (Q1, at x_rear = v&nbsp;t &minus; W), load 2 the front axle \
(Q2, at x_front = v&nbsp;t). Wired as below, the pair reproduces VehicleBridge with \
<code>contact.totalDerivative = true</code>, whether the master passes the positions' \
derivatives dx/dt = v by fmi2SetRealInputDerivatives or passes no input derivatives (Bridge then \
infers each load's speed from its positions at the last two communication points); wiring \
<code>load[i].velocityPartial</code> instead reproduces <code>false</code>.</p>\n\
<table>\n<tr><th>from</th><th>to</th></tr>\n\
<tr><td>Vehicle2DOF <code>x_rear</code>, <code>x_front</code></td><td>Bridge <code>load[1].position</code>, <code>load[2].position</code></td></tr>\n\
<tr><td>Vehicle2DOF <code>Q1</code>, <code>Q2</code></td><td>Bridge <code>load[1].force</code>, <code>load[2].force</code></td></tr>\n\
<tr><td>Bridge <code>load[1].deflection</code>, <code>load[1].velocity</code></td><td>Vehicle2DOF <code>rail[1].deflection</code>, <code>rail[1].velocity</code> (rear)</td></tr>\n\
<tr><td>Bridge <code>load[2].deflection</code>, <code>load[2].velocity</code></td><td>Vehicle2DOF <code>rail[2].deflection</code>, <code>rail[2].velocity</code> (front)</td></tr>\n\
</table>\n";

/// The start values: the [`START_PRESET`] preset.
pub fn start_params() -> Result<Params, String> {
    Params::preset(START_PRESET).map_err(|e| format!("start values: {e}"))
}

/// The FMI type of a parameter kind.
pub fn var_type(kind: ParamKind) -> VarType {
    match kind {
        ParamKind::Real => VarType::Real,
        ParamKind::Integer => VarType::Integer,
        ParamKind::Boolean => VarType::Boolean,
    }
}

/// A parameter value as the FMI layer holds it.
pub fn to_value(v: ParamValue) -> Value {
    match v {
        ParamValue::Real(x) => Value::Real(x),
        ParamValue::Integer(n) => Value::Integer(n),
        ParamValue::Boolean(b) => Value::Boolean(b),
    }
}

/// An FMI value as a parameter value (no parameter of the table is a String).
pub fn to_param_value(v: Value) -> Result<ParamValue, String> {
    match v {
        Value::Real(x) => Ok(ParamValue::Real(x)),
        Value::Integer(n) => Ok(ParamValue::Integer(n)),
        Value::Boolean(b) => Ok(ParamValue::Boolean(b)),
        Value::String(_) => Err("internal error: a String value for a parameter".into()),
    }
}

/// A parameter's value reference: its index in [`ParamId::ALL`], the same in every model.
pub fn param_vr(p: ParamId) -> u32 {
    ParamId::ALL.iter().position(|&q| q == p).unwrap_or(0) as u32
}

/// The parameter with value reference `vr`, if it is one of `params`.
pub fn param_of_vr(vr: u32, params: &[ParamId]) -> Option<ParamId> {
    let p = *ParamId::ALL.get(usize::try_from(vr).ok()?)?;
    params.contains(&p).then_some(p)
}

/// The `min` and `max` attributes of a parameter: its valid range (none for Booleans).
pub fn param_bounds(p: ParamId) -> (Option<Value>, Option<Value>) {
    let (lo, hi) = p.range();
    match p.kind() {
        ParamKind::Real => (Some(Value::Real(lo)), Some(Value::Real(hi))),
        ParamKind::Integer => (
            Some(Value::Integer(lo as i64)),
            Some(Value::Integer(hi as i64)),
        ),
        ParamKind::Boolean => (None, None),
    }
}

/// The table row of parameter `p` (fixed, exact, start value from `start`).
pub fn param_variable(p: ParamId, start: &Params) -> Variable {
    let (min, max) = param_bounds(p);
    Variable {
        name: p.name().to_string(),
        vr: param_vr(p),
        kind: var_type(p.kind()),
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Some("exact"),
        start: Some(to_value(start.get(p))),
        unit: p.unit(),
        min,
        max,
        description: p.description().to_string(),
        dependencies: Vec::new(),
        derivative: None,
    }
}

/// A continuous Real input with start value `start`.
pub fn input_variable(
    name: String,
    vr: u32,
    unit: &'static str,
    description: String,
    start: f64,
) -> Variable {
    Variable {
        causality: Causality::Input,
        start: Some(Value::Real(start)),
        ..output_variable(name, vr, unit, description)
    }
}

/// A continuous Real output.
pub fn output_variable(name: String, vr: u32, unit: &'static str, description: String) -> Variable {
    Variable {
        name,
        vr,
        kind: VarType::Real,
        causality: Causality::Output,
        variability: Variability::Continuous,
        initial: None,
        start: None,
        unit,
        min: None,
        max: None,
        description,
        dependencies: Vec::new(),
        derivative: None,
    }
}

/// Every model's default experiment: the start preset's crossing plus two periods of its
/// first beam mode (6 significant digits), at 1 ms communication steps.
pub fn default_experiment() -> Result<DefaultExperiment, String> {
    Ok(DefaultExperiment {
        start_time: 0.0,
        stop_time: round_significant(start_params()?.default_end_time(), 6),
        step_size: DEFAULT_STEP_SIZE,
    })
}

/// Rounds to `digits` significant digits.
pub fn round_significant(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// Reads parameter `p` as a Real.
pub fn real_param(params: &Params, p: ParamId) -> Result<f64, String> {
    match params.get(p) {
        ParamValue::Real(x) => Ok(x),
        _ => Err(format!("internal error: {} is not a Real", p.name())),
    }
}

/// Reads parameter `p` as an Integer.
pub fn int_param(params: &Params, p: ParamId) -> Result<i64, String> {
    match params.get(p) {
        ParamValue::Integer(n) => Ok(n),
        _ => Err(format!("internal error: {} is not an Integer", p.name())),
    }
}

/// The variable with value reference `vr` (checked by the layer, so a miss is internal).
pub fn resolve<V>(vr: u32, from_vr: impl Fn(u32) -> Option<V>) -> Result<V, String> {
    from_vr(vr).ok_or_else(|| format!("internal error: unknown value reference {vr}"))
}

/// [`resolve`] for every value reference, before anything is written.
pub fn resolve_all<V>(vrs: &[u32], from_vr: impl Fn(u32) -> Option<V>) -> Result<Vec<V>, String> {
    vrs.iter().map(|&vr| resolve(vr, &from_vr)).collect()
}

/// Sets parameter `p`; an out-of-range value is kept with a warning (refused at
/// `fmi2ExitInitializationMode` unless corrected).
pub fn set_param(
    params: &mut Params,
    p: ParamId,
    value: Value,
    warnings: &mut Vec<String>,
) -> Result<(), String> {
    let value = to_param_value(value)?;
    if let Err(e) = p.check(value) {
        warnings.push(e.to_string());
    }
    params.set(p, value).map_err(|e| e.to_string())
}

/// Checks every parameter of `ids` in `params`.
pub fn check_params(params: &Params, ids: &[ParamId]) -> Result<(), String> {
    for &p in ids {
        p.check(params.get(p)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding() {
        assert_eq!(round_significant(2.123456789, 6), 2.12346);
        assert_eq!(round_significant(123456789.0, 3), 123000000.0);
    }

    #[test]
    fn parameter_value_references_round_trip() {
        for &p in ParamId::ALL {
            assert_eq!(param_of_vr(param_vr(p), ParamId::ALL), Some(p));
        }
        assert_eq!(param_of_vr(ParamId::ALL.len() as u32, ParamId::ALL), None);
    }
}
