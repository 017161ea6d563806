//! Speed sweeps: the extreme response of one crossing, for many speeds.
//!
//! For every speed v one [`simulate`](crate::physics::simulate) run goes from t = 0 to
//! t_end = (L + W)/v + T_free (the rear axle leaves the beam at (L + W)/v, then the beam
//! vibrates freely for T_free, by default [`DEFAULT_FREE_VIBRATION`] = 2 s). The outputs are
//! evaluated at t_i = i·h (and at t_end), h being the internal integration step of that run
//! ([`crate::physics::Simulation::step_size`]), which is exactly what `vbi simulate
//! --t-end t_end` writes with its default output interval; so a sweep row equals the extremes
//! of that CSV. Between grid points the outputs are the stepper's Hermite interpolants, so the
//! sampled extremes are those of the integration grid up to the O(h²) interpolation.
//!
//! The dynamic amplification factor is DAF = max w_mid / w_static with
//! w_static = M·g·L³/(48·EI), the mid-span deflection under the whole vehicle weight as one
//! static point load at mid-span.

use crate::physics::params::{ParamId, ParamValue};
use crate::physics::simulation::{check_run_times, FRONT_AXLE, REAR_AXLE};
use crate::physics::train::MidSpanSampler;
use crate::physics::{Outputs, Params, Simulation};
use crate::util::{open_user_file, MAX_CSV_BYTES};
use rayon::prelude::*;
use std::fmt;
use std::io::{BufRead, Write};
use std::path::Path;
use std::str::FromStr;

/// Free-vibration time after the crossing [s].
pub const DEFAULT_FREE_VIBRATION: f64 = 2.0;

/// Header of the sweep CSV. The first ten columns are the public contract; `step` (the
/// internal step h [s] the row was evaluated with) and `t_end` [s] follow so that another
/// implementation (the FMU sweep) can sample the same times.
pub const SWEEP_CSV_HEADER: &str =
    "speed,max_w_mid,min_w_mid,max_Q1,min_Q1,max_Q2,min_Q2,max_abs_a_mid,max_M_mid,daf,step,t_end";

/// Relative tolerance with which `TO` is still included in `FROM:TO:STEP`.
pub const SPEED_RANGE_TOLERANCE: f64 = 1e-9;

/// Speeds `FROM:TO:STEP` [m/s]: FROM + i·STEP for i = 0, 1, … while ≤ TO (TO included within
/// [`SPEED_RANGE_TOLERANCE`]·STEP). Each speed is computed from i, never accumulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedRange {
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

impl SpeedRange {
    /// The speeds of the range, in increasing order.
    pub fn speeds(&self) -> Vec<f64> {
        let n = ((self.to - self.from) / self.step + SPEED_RANGE_TOLERANCE).floor() as usize;
        (0..=n).map(|i| self.from + i as f64 * self.step).collect()
    }
}

impl FromStr for SpeedRange {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() != 3 {
            return Err(format!("expected FROM:TO:STEP (m/s), got '{s}'"));
        }
        let num = |t: &str, what: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("{what} '{t}' in '{s}' is not a number"))
        };
        let (from, to, step) = (
            num(parts[0], "FROM")?,
            num(parts[1], "TO")?,
            num(parts[2], "STEP")?,
        );
        let (lo, hi) = ParamId::VehicleSpeed.range();
        if !(from.is_finite() && from >= lo && from <= hi) {
            return Err(format!("FROM = {from} m/s must lie in [{lo}, {hi}]"));
        }
        if !(to.is_finite() && to >= from && to <= hi) {
            return Err(format!("TO = {to} m/s must lie in [FROM, {hi}]"));
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(format!("STEP = {step} m/s must be positive"));
        }
        if (to - from) / step > 1e6 {
            return Err(format!("'{s}' gives more than a million speeds"));
        }
        Ok(SpeedRange { from, to, step })
    }
}

impl fmt::Display for SpeedRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.from, self.to, self.step)
    }
}

/// The extremes of one crossing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SweepRow {
    /// Vehicle speed v [m/s].
    pub speed: f64,
    /// Largest and smallest mid-span deflection [m] (positive downward).
    pub max_w_mid: f64,
    pub min_w_mid: f64,
    /// Largest and smallest rear-axle contact force [N].
    pub max_q1: f64,
    pub min_q1: f64,
    /// Largest and smallest front-axle contact force [N].
    pub max_q2: f64,
    pub min_q2: f64,
    /// Largest |∂²w/∂t²| at mid-span [m/s²].
    pub max_abs_a_mid: f64,
    /// Largest mid-span bending moment [N·m] (sagging positive).
    pub max_m_mid: f64,
    /// max_w_mid / (M·g·L³/(48EI)) [-].
    pub daf: f64,
    /// Internal step h the outputs were sampled at [s].
    pub step: f64,
    /// End of the evaluated interval, (L + W)/v + free vibration [s].
    pub t_end: f64,
}

impl SweepRow {
    /// The ten contract values plus step and t_end, in [`SWEEP_CSV_HEADER`] order.
    pub fn values(&self) -> [f64; 12] {
        [
            self.speed,
            self.max_w_mid,
            self.min_w_mid,
            self.max_q1,
            self.min_q1,
            self.max_q2,
            self.min_q2,
            self.max_abs_a_mid,
            self.max_m_mid,
            self.daf,
            self.step,
            self.t_end,
        ]
    }

    /// One CSV line: speed, step and t_end round-trip exactly (shortest representation), the
    /// extremes with 13 significant digits.
    pub fn csv_line(&self) -> String {
        let v = self.values();
        let mut s = format!("{}", v[0]);
        for x in &v[1..10] {
            s.push_str(&format!(",{x:.12e}"));
        }
        s.push_str(&format!(",{},{}", v[10], v[11]));
        s
    }
}

/// Mid-span deflection under the vehicle weight M·g as a static point load at mid-span,
/// M·g·L³/(48·EI) [m].
pub fn static_midspan_deflection(p: &Params) -> f64 {
    p.vehicle.mass * p.gravity * p.beam.length.powi(3) / (48.0 * p.beam.ei)
}

/// End of the evaluated interval: the crossing (L + W)/v plus `free_vibration` [s].
pub fn evaluation_end_time(p: &Params, free_vibration: f64) -> f64 {
    p.crossing_time() + free_vibration
}

/// `base` with `vehicle.speed = speed`, range-checked.
pub fn params_at_speed(base: &Params, speed: f64) -> Result<Params, String> {
    let mut p = base.clone();
    ParamId::VehicleSpeed
        .check(ParamValue::Real(speed))
        .map_err(|e| e.to_string())?;
    p.vehicle.speed = speed;
    Ok(p)
}

/// The extremes of a time history (`rows` from [`simulate`](crate::physics::simulate)) of
/// parameters `p`.
pub fn extremes(p: &Params, rows: &[Outputs], step: f64, t_end: f64) -> SweepRow {
    let mut r = Extremes::new(p, step, t_end);
    for o in rows {
        r.add(o);
    }
    r.finish(p)
}

/// Running extremes, one output row at a time (so a crossing needs no stored history).
struct Extremes(SweepRow);

impl Extremes {
    fn new(p: &Params, step: f64, t_end: f64) -> Extremes {
        Extremes(SweepRow {
            speed: p.vehicle.speed,
            max_w_mid: f64::NEG_INFINITY,
            min_w_mid: f64::INFINITY,
            max_q1: f64::NEG_INFINITY,
            min_q1: f64::INFINITY,
            max_q2: f64::NEG_INFINITY,
            min_q2: f64::INFINITY,
            max_abs_a_mid: 0.0,
            max_m_mid: f64::NEG_INFINITY,
            daf: f64::NAN,
            step,
            t_end,
        })
    }

    fn add(&mut self, o: &Outputs) {
        self.add_values(o.w_mid, o.q1, o.q2, o.a_mid, o.m_mid);
    }

    fn add_values(&mut self, w_mid: f64, q1: f64, q2: f64, a_mid: f64, m_mid: f64) {
        let r = &mut self.0;
        r.max_w_mid = r.max_w_mid.max(w_mid);
        r.min_w_mid = r.min_w_mid.min(w_mid);
        r.max_q1 = r.max_q1.max(q1);
        r.min_q1 = r.min_q1.min(q1);
        r.max_q2 = r.max_q2.max(q2);
        r.min_q2 = r.min_q2.min(q2);
        r.max_abs_a_mid = r.max_abs_a_mid.max(a_mid.abs());
        r.max_m_mid = r.max_m_mid.max(m_mid);
    }

    fn finish(self, p: &Params) -> SweepRow {
        let mut r = self.0;
        let w_static = static_midspan_deflection(p);
        if w_static > 0.0 {
            r.daf = r.max_w_mid / w_static;
        }
        r
    }
}

/// The internal step and end time one crossing is evaluated with.
pub fn evaluation_grid(p: &Params, free_vibration: f64) -> Result<(f64, f64), String> {
    if !(free_vibration.is_finite() && free_vibration >= 0.0) {
        return Err(format!(
            "free-vibration time must be finite and >= 0, got {free_vibration}"
        ));
    }
    let sim = Simulation::new(p.clone()).map_err(|e| e.to_string())?;
    Ok((sim.step_size(), evaluation_end_time(p, free_vibration)))
}

/// One crossing of `p` at its own speed: simulate to (L + W)/v + `free_vibration`, sampling
/// at every internal step, and take the extremes (as [`extremes`] of the
/// [`simulate`](crate::physics::simulate) rows, the same bits, without storing them and
/// computing only the mid-span values and the contact forces).
pub fn evaluate(p: &Params, free_vibration: f64) -> Result<SweepRow, String> {
    if !(free_vibration.is_finite() && free_vibration >= 0.0) {
        return Err(format!(
            "free-vibration time must be finite and >= 0, got {free_vibration}"
        ));
    }
    let sim = Simulation::new(p.clone()).map_err(|e| e.to_string())?;
    let (step, t_end) = (sim.step_size(), evaluation_end_time(p, free_vibration));
    check_run_times(t_end, step)?;
    let mut r = Extremes::new(p, step, t_end);
    let mut s = MidSpanSampler::new(sim.into_train_simulation());
    let mut add = |s: &mut MidSpanSampler, t: f64| -> Result<(), String> {
        let o = s.sample(t).map_err(|e| e.to_string())?;
        let f = s.forces();
        r.add_values(o.w_mid, f[REAR_AXLE], f[FRONT_AXLE], o.a_mid, o.m_mid);
        Ok(())
    };
    // The times of `simulate_each`.
    add(&mut s, 0.0)?;
    let count = (t_end / step * (1.0 + 1e-12)).floor() as u64;
    let mut time = 0.0;
    for i in 1..=count {
        time = (i as f64 * step).min(t_end);
        add(&mut s, time)?;
    }
    if time < t_end {
        add(&mut s, t_end)?;
    }
    Ok(r.finish(p))
}

/// One [`evaluate`] per speed, in parallel on rayon's current pool, rows in the order of
/// `speeds`; `on_done` is called once per finished speed (for a progress bar).
pub fn run_sweep(
    base: &Params,
    speeds: &[f64],
    free_vibration: f64,
    on_done: &(dyn Fn() + Sync),
) -> Result<Vec<SweepRow>, String> {
    speeds
        .par_iter()
        .map(|&v| {
            let r = params_at_speed(base, v)
                .and_then(|p| evaluate(&p, free_vibration))
                .map_err(|e| format!("speed {v} m/s: {e}"));
            on_done();
            r
        })
        .collect()
}

/// Writes the rows with [`SWEEP_CSV_HEADER`].
pub fn write_csv(path: &Path, rows: &[SweepRow]) -> Result<(), String> {
    let file = std::fs::File::create(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let io = |e: std::io::Error| format!("writing {}: {e}", path.display());
    writeln!(w, "{SWEEP_CSV_HEADER}").map_err(io)?;
    for r in rows {
        writeln!(w, "{}", r.csv_line()).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Reads a sweep CSV (columns found by name; `step` and `t_end` optional).
pub fn read_csv(path: &Path) -> Result<Vec<SweepRow>, String> {
    let table = read_numeric_csv(path)?;
    let col = |name: &str| table.column(name);
    let need =
        |name: &str| col(name).ok_or_else(|| format!("{}: no column '{name}'", path.display()));
    let idx = [
        need("speed")?,
        need("max_w_mid")?,
        need("min_w_mid")?,
        need("max_Q1")?,
        need("min_Q1")?,
        need("max_Q2")?,
        need("min_Q2")?,
        need("max_abs_a_mid")?,
        need("max_M_mid")?,
        need("daf")?,
    ];
    let (step, t_end) = (col("step"), col("t_end"));
    Ok(table
        .rows
        .iter()
        .map(|r| SweepRow {
            speed: r[idx[0]],
            max_w_mid: r[idx[1]],
            min_w_mid: r[idx[2]],
            max_q1: r[idx[3]],
            min_q1: r[idx[4]],
            max_q2: r[idx[5]],
            min_q2: r[idx[6]],
            max_abs_a_mid: r[idx[7]],
            max_m_mid: r[idx[8]],
            daf: r[idx[9]],
            step: step.map_or(f64::NAN, |i| r[i]),
            t_end: t_end.map_or(f64::NAN, |i| r[i]),
        })
        .collect())
}

/// A CSV file of numbers with a header line.
#[derive(Clone, Debug, Default)]
pub struct NumericCsv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl NumericCsv {
    /// Index of a column by name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// All values of a column by name.
    pub fn values(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// Reads a CSV of numbers (such as `vbi simulate`'s or `vbi sweep`'s output); anything but a
/// regular file of at most [`MAX_CSV_BYTES`] is refused before reading.
pub fn read_numeric_csv(path: &Path) -> Result<NumericCsv, String> {
    let file = open_user_file(path, MAX_CSV_BYTES)?;
    let mut lines = std::io::BufReader::new(file).lines();
    let header: Vec<String> = match lines.next() {
        Some(l) => l
            .map_err(|e| format!("reading {}: {e}", path.display()))?
            .split(',')
            .map(|s| s.trim().to_string())
            .collect(),
        None => return Err(format!("{} is empty", path.display())),
    };
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let line = line.map_err(|e| format!("reading {}: {e}", path.display()))?;
        if line.trim().is_empty() {
            continue;
        }
        let row: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{} line {}: {e}", path.display(), k + 2))?;
        if row.len() != header.len() {
            return Err(format!(
                "{} line {}: {} values for {} columns",
                path.display(),
                k + 2,
                row.len(),
                header.len()
            ));
        }
        rows.push(row);
    }
    Ok(NumericCsv { header, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_range_includes_the_end_without_accumulating() {
        let r: SpeedRange = "10:300:2".parse().unwrap();
        let v = r.speeds();
        assert_eq!(v.len(), 146);
        assert_eq!(v[0], 10.0);
        assert_eq!(*v.last().unwrap(), 300.0);
        // 0.1 is not representable: accumulation would miss 0.3 or overshoot.
        let v: Vec<f64> = "0.1:0.3:0.1".parse::<SpeedRange>().unwrap().speeds();
        assert_eq!(v.len(), 3);
        assert_eq!(v[2], 0.1 + 2.0 * 0.1);
        assert!("1:2".parse::<SpeedRange>().is_err());
        assert!("5:1:1".parse::<SpeedRange>().is_err());
        assert!("1:5:0".parse::<SpeedRange>().is_err());
        assert!("0:5:1".parse::<SpeedRange>().is_err());
    }

    #[test]
    fn evaluate_streams_the_extremes_of_simulate() {
        let bits = |r: SweepRow| r.values().map(f64::to_bits);
        for (preset, speed) in [
            ("hyperloop-tube", 300.0),
            ("train-bridge", 17.0),
            ("train-bridge", 290.0),
            ("thesis-appendix", 40.0),
        ] {
            let p = params_at_speed(&Params::preset(preset).unwrap(), speed).unwrap();
            let (step, t_end) = evaluation_grid(&p, 0.05).unwrap();
            let rows = crate::physics::simulate(&p, t_end, step).unwrap();
            assert_eq!(
                bits(evaluate(&p, 0.05).unwrap()),
                bits(extremes(&p, &rows, step, t_end)),
                "{preset} {speed}"
            );
        }
    }

    #[test]
    fn csv_round_trip() {
        let p = Params::preset("train-bridge").unwrap();
        let row = evaluate(&params_at_speed(&p, 150.0).unwrap(), 0.1).unwrap();
        let dir = std::env::temp_dir().join(format!("vbi-sweep-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.csv");
        write_csv(&path, &[row]).unwrap();
        let back = read_csv(&path).unwrap();
        assert_eq!(back[0].speed, row.speed);
        assert_eq!(back[0].step, row.step);
        assert_eq!(back[0].t_end, row.t_end);
        for (a, b) in back[0].values().iter().zip(row.values()) {
            assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
