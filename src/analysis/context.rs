//! Resonance and Eurocode context for a speed sweep.
//!
//! # Resonance from the axle spacing
//!
//! Two axles d = W apart pass a section d/v apart in time, so their loading repeats with
//! period d/v. Mode 1 (f₁ = ω₁/2π, ω₁ = (π/L)²·√(EI/ρA)) is excited in resonance when an
//! integer number i of its periods fits in that interval: d/v = i/f₁, i.e.
//!
//!   v_i = f₁·d / i,   i = 1, 2, 3, …
//!
//! With only two axles the build-up is weak (it is strong for a train of many equal
//! carriages); the peaks of a two-axle sweep also carry the vehicle's own bounce and pitch and
//! the moving-load speed parameter α = v/(2f₁L).
//!
//! # EN 1991-2 and EN 1990 Annex A2
//!
//! - Dynamic factor for carefully maintained track (EN 1991-2 6.4.5.2, eq. 6.4):
//!   Φ₂ = 1.44/(√Lφ − 0.2) + 0.82, 1.00 ≤ Φ₂ ≤ 1.67;
//!   for standard maintenance (eq. 6.5): Φ₃ = 2.16/(√Lφ − 0.2) + 0.73, 1.00 ≤ Φ₃ ≤ 2.00;
//!   Lφ = L for a simply supported main girder (Table 6.2, case 5.1).
//! - Peak deck acceleration (EN 1990 A2.4.4.2.1): 3.5 m/s² on ballasted track, 5 m/s² for
//!   direct fastening, for frequencies up to max(30 Hz, 1.5·f₁, f₃).
//!
//! The 2-DOF vehicle is not a Eurocode load model (LM71, SW/0, HSLM): the factors are given as
//! context for the DAF of this model, not as a design check.

use super::sweep::{static_midspan_deflection, SweepRow};
use crate::physics::modes::natural_frequencies;
use crate::physics::Params;
use crate::util::display_number;
use serde::Serialize;
use std::f64::consts::PI;

/// Deck-acceleration limit for ballasted track [m/s²] (EN 1990 A2.4.4.2.1).
pub const ACCEL_LIMIT_BALLASTED: f64 = 3.5;
/// Deck-acceleration limit for direct fastening [m/s²] (EN 1990 A2.4.4.2.1).
pub const ACCEL_LIMIT_DIRECT_FASTENING: f64 = 5.0;

/// The sentence every summary carries.
pub const NOT_A_LOAD_MODEL: &str = "The 2-DOF vehicle of this model is NOT a Eurocode load model \
(LM71, SW/0 or HSLM of EN 1991-2); the factors and limits below are context for reading its \
DAF and accelerations, not a design check.";

/// EN 1991-2 eq. 6.4: Φ₂ = 1.44/(√Lφ − 0.2) + 0.82 clamped to [1.00, 1.67] [-].
pub fn phi2(l_phi: f64) -> f64 {
    (1.44 / (l_phi.sqrt() - 0.2) + 0.82).clamp(1.0, 1.67)
}

/// EN 1991-2 eq. 6.5: Φ₃ = 2.16/(√Lφ − 0.2) + 0.73 clamped to [1.00, 2.00] [-].
pub fn phi3(l_phi: f64) -> f64 {
    (2.16 / (l_phi.sqrt() - 0.2) + 0.73).clamp(1.0, 2.0)
}

/// First beam frequency f₁ [Hz].
pub fn first_frequency_hz(p: &Params) -> f64 {
    p.first_beam_frequency() / (2.0 * PI)
}

/// One predicted resonance speed v_i = f₁·d/i.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ResonanceSpeed {
    /// Number i of mode-1 periods between the two axles' passages [-].
    pub i: u32,
    /// v_i [m/s].
    pub speed: f64,
}

/// The resonance speeds v_i = f₁·d/i that are ≥ `v_min` (at most 50, always i = 1).
pub fn resonance_speeds(p: &Params, v_min: f64) -> Vec<ResonanceSpeed> {
    let v1 = first_frequency_hz(p) * p.vehicle.wheelbase;
    (1..=50u32)
        .map(|i| ResonanceSpeed {
            i,
            speed: v1 / i as f64,
        })
        .take_while(|r| r.i == 1 || r.speed >= v_min)
        .collect()
}

/// Indices of the interior local maxima of `values` (strictly above the left neighbour and
/// not below the right one).
pub fn local_maxima(values: &[f64]) -> Vec<usize> {
    (1..values.len().saturating_sub(1))
        .filter(|&k| values[k] > values[k - 1] && values[k] >= values[k + 1])
        .collect()
}

/// A peak of max_w_mid in the sweep and the axle-spacing resonance speed v_i = f₁·d/i
/// nearest to it (which may be far from it: v_1 is the fastest of them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Peak {
    pub speed: f64,
    pub max_w_mid: f64,
    pub daf: f64,
    /// The nearest v_i = f₁·d/i [m/s] and its i (None if there is no prediction).
    pub nearest_i: Option<u32>,
    pub nearest_speed: Option<f64>,
}

/// An acceleration limit against the sweep's largest |a_mid|.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AccelCheck {
    pub limit: f64,
    /// true if max |a_mid| over the sweep stays within the limit.
    pub within: bool,
    /// The lowest swept speed whose |a_mid| exceeds the limit [m/s].
    pub first_exceeded_at: Option<f64>,
}

/// Everything the sweep summary reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub note: &'static str,
    pub span: f64,
    pub wheelbase: f64,
    pub modes: i64,
    /// f₁ [Hz].
    pub f1: f64,
    /// Natural frequencies of all N modes [Hz].
    pub frequencies: Vec<f64>,
    /// M·g·L³/(48EI) [m].
    pub static_deflection: f64,
    /// Critical speed of a single moving load on mode 1, 2·f₁·L [m/s] (α = 1).
    pub critical_speed: f64,
    pub resonance_speeds: Vec<ResonanceSpeed>,
    pub peaks: Vec<Peak>,
    pub free_vibration: f64,
    pub speed_min: f64,
    pub speed_max: f64,
    pub max_daf: f64,
    pub max_daf_speed: f64,
    pub l_phi: f64,
    pub phi2: f64,
    pub phi3: f64,
    pub max_abs_a_mid: f64,
    pub max_abs_a_mid_speed: f64,
    pub accel_ballasted: AccelCheck,
    pub accel_direct_fastening: AccelCheck,
    /// max(30 Hz, 1.5·f₁, f₃) [Hz]: the frequency range of the EN acceleration check.
    pub accel_frequency_cutoff: f64,
    pub accel_note: String,
}

fn accel_check(rows: &[SweepRow], limit: f64) -> AccelCheck {
    let first = rows
        .iter()
        .find(|r| r.max_abs_a_mid > limit)
        .map(|r| r.speed);
    AccelCheck {
        limit,
        within: first.is_none(),
        first_exceeded_at: first,
    }
}

/// The summary of a sweep of `p` (its speed is ignored) over `rows`.
pub fn summarize(p: &Params, rows: &[SweepRow], free_vibration: f64) -> Summary {
    let speeds: Vec<f64> = rows.iter().map(|r| r.speed).collect();
    let speed_min = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    let speed_max = speeds.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let f1 = first_frequency_hz(p);
    let frequencies: Vec<f64> = natural_frequencies(
        p.beam.modes as usize,
        p.beam.length,
        p.beam.ei,
        p.mass_per_length(),
    )
    .iter()
    .map(|w| w / (2.0 * PI))
    .collect();
    let resonance = resonance_speeds(p, speed_min.min(f64::MAX));
    let w: Vec<f64> = rows.iter().map(|r| r.max_w_mid).collect();
    let peaks = local_maxima(&w)
        .into_iter()
        .map(|k| {
            let near = resonance.iter().min_by(|a, b| {
                (a.speed - rows[k].speed)
                    .abs()
                    .total_cmp(&(b.speed - rows[k].speed).abs())
            });
            Peak {
                speed: rows[k].speed,
                max_w_mid: rows[k].max_w_mid,
                daf: rows[k].daf,
                nearest_i: near.map(|r| r.i),
                nearest_speed: near.map(|r| r.speed),
            }
        })
        .collect();
    let arg_max = |f: &dyn Fn(&SweepRow) -> f64| {
        rows.iter()
            .max_by(|a, b| f(a).total_cmp(&f(b)))
            .map_or((f64::NAN, f64::NAN), |r| (f(r), r.speed))
    };
    let (max_daf, max_daf_speed) = arg_max(&|r| r.daf);
    let (max_a, max_a_speed) = arg_max(&|r| r.max_abs_a_mid);
    let f3 = 9.0 * f1;
    let cutoff = 30f64.max(1.5 * f1).max(f3);
    let f_n = frequencies.last().copied().unwrap_or(f1);
    let accel_note = format!(
        "EN 1990 A2.4.4.2.1 limits the deck acceleration for frequencies up to \
         max(30 Hz, 1.5*f1, f3) = {cutoff:.2} Hz. The computed a_mid contains all N = {} modes \
         (f_N = {f_n:.2} Hz){}; it is not filtered.",
        p.beam.modes,
        if f_n > cutoff {
            ", i.e. also modes above that range"
        } else {
            ", all within that range"
        }
    );
    let l_phi = p.beam.length;
    Summary {
        note: NOT_A_LOAD_MODEL,
        span: p.beam.length,
        wheelbase: p.vehicle.wheelbase,
        modes: p.beam.modes,
        f1,
        frequencies,
        static_deflection: static_midspan_deflection(p),
        critical_speed: 2.0 * f1 * p.beam.length,
        resonance_speeds: resonance,
        peaks,
        free_vibration,
        speed_min,
        speed_max,
        max_daf,
        max_daf_speed,
        l_phi,
        phi2: phi2(l_phi),
        phi3: phi3(l_phi),
        max_abs_a_mid: max_a,
        max_abs_a_mid_speed: max_a_speed,
        accel_ballasted: accel_check(rows, ACCEL_LIMIT_BALLASTED),
        accel_direct_fastening: accel_check(rows, ACCEL_LIMIT_DIRECT_FASTENING),
        accel_frequency_cutoff: cutoff,
        accel_note,
    }
}

impl Summary {
    /// Human-readable text (also printed by `vbi sweep`); numbers rounded for reading
    /// ([`display_number`]), the JSON keeps them in full.
    pub fn to_text(&self) -> String {
        let n = display_number;
        let mut s = String::new();
        let mut line = |t: String| {
            s.push_str(&t);
            s.push('\n');
        };
        line(format!("NOTE: {}", self.note));
        line(String::new());
        line(format!(
            "Sweep {}..{} m/s, extremes over the crossing (L+W)/v plus {} s of free vibration",
            n(self.speed_min),
            n(self.speed_max),
            n(self.free_vibration)
        ));
        line(format!(
            "Beam: L = {} m, N = {} modes, f1 = {:.4} Hz (f_n = {} Hz)",
            n(self.span),
            self.modes,
            self.f1,
            self.frequencies
                .iter()
                .map(|f| format!("{f:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        line(format!(
            "Static mid-span deflection M*g*L^3/(48EI) = {:.6e} m; max DAF = {:.4} at v = {} m/s",
            self.static_deflection,
            self.max_daf,
            n(self.max_daf_speed)
        ));
        line(format!(
            "Critical speed of one moving load on mode 1, 2*f1*L = {:.2} m/s (speed parameter alpha = v/(2*f1*L) = 1)",
            self.critical_speed
        ));
        line(format!(
            "Axle-spacing resonance speeds of mode 1, v_i = f1*d/i: the two axles, d = wheelbase = {} m apart, pass a section i periods of mode 1 apart (i = 1 is the fastest): {}",
            n(self.wheelbase),
            self.resonance_speeds
                .iter()
                .map(|r| format!("v_{} = {:.3} m/s", r.i, r.speed))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        line(
            "Local peaks of max_w_mid in the sweep, with the nearest of those v_i and alpha:"
                .to_string(),
        );
        if self.peaks.is_empty() {
            line("  none inside the swept range".to_string());
        }
        for p in &self.peaks {
            line(format!(
                "  v = {} m/s: max_w_mid = {:.6e} m, DAF = {:.4}, alpha = {:.3}{}",
                n(p.speed),
                p.max_w_mid,
                p.daf,
                p.speed / self.critical_speed,
                match (p.nearest_i, p.nearest_speed) {
                    (Some(i), Some(v)) => format!(
                        "; nearest axle-spacing resonance speed v_{i} = f1*d/{i} = {v:.3} m/s (v/v_{i} = {:.3})",
                        p.speed / v
                    ),
                    _ => String::new(),
                }
            ));
        }
        line(String::new());
        line(format!(
            "EN 1991-2 6.4.5.2 dynamic factors, L_phi = L = {} m (simply supported):",
            n(self.l_phi)
        ));
        line(format!(
            "  Phi2 = 1.44/(sqrt(L_phi)-0.2)+0.82 in [1.00, 1.67] = {:.4} (carefully maintained track)",
            self.phi2
        ));
        line(format!(
            "  Phi3 = 2.16/(sqrt(L_phi)-0.2)+0.73 in [1.00, 2.00] = {:.4} (standard maintenance)",
            self.phi3
        ));
        line(format!(
            "  this model's max DAF = {:.4} (v = {} m/s)",
            self.max_daf,
            n(self.max_daf_speed)
        ));
        line(format!(
            "Deck acceleration: max |a_mid| = {:.4} m/s^2 at v = {} m/s",
            self.max_abs_a_mid,
            n(self.max_abs_a_mid_speed)
        ));
        for (name, c) in [
            ("ballasted track", &self.accel_ballasted),
            ("direct fastening", &self.accel_direct_fastening),
        ] {
            line(format!(
                "  limit {} m/s^2 ({name}, EN 1990 A2.4.4.2.1): {}",
                n(c.limit),
                match c.first_exceeded_at {
                    None => "within the limit at every swept speed".to_string(),
                    Some(v) => format!("EXCEEDED, first at v = {} m/s", n(v)),
                }
            ));
        }
        line(format!("  {}", self.accel_note));
        s
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dynamic_factors_follow_en1991_2() {
        // L = 4 m: 1.44/(2 - 0.2) + 0.82 = 1.62; 2.16/1.8 + 0.73 = 1.93.
        assert!((phi2(4.0) - 1.62).abs() < 1e-12);
        assert!((phi3(4.0) - 1.93).abs() < 1e-12);
        // Short spans clamp at the upper bounds, long spans at 1.
        assert_eq!(phi2(1.0), 1.67);
        assert_eq!(phi3(1.0), 2.0);
        assert_eq!(phi2(105.0), 1.0);
        assert_eq!(phi3(105.0), 1.0);
    }

    #[test]
    fn resonance_speeds_are_f1_d_over_i() {
        let p = Params::preset("train-bridge").unwrap();
        let r = resonance_speeds(&p, 5.0);
        let v1 = first_frequency_hz(&p) * 12.6;
        assert_eq!(r[0].i, 1);
        assert!((r[0].speed - v1).abs() < 1e-12);
        assert!((r[2].speed - v1 / 3.0).abs() < 1e-12);
        assert!(r.iter().all(|x| x.speed >= 5.0));
    }

    /// The summary says what v_i is and prints speeds rounded: speed 36 of 1:20:0.3,
    /// 1 + 36·0.3, is 11.799999999999999 in binary, "11.8" in the text; the JSON keeps it.
    #[test]
    fn the_summary_names_the_axle_spacing_resonance_and_rounds_numbers() {
        let p = Params::preset("train-bridge").unwrap();
        let row = |speed: f64, w: f64| SweepRow {
            speed,
            max_w_mid: w,
            daf: w / static_midspan_deflection(&p),
            ..SweepRow::default()
        };
        let peak = 1.0 + 36.0 * 0.3;
        let rows = [row(peak - 0.1, 1e-3), row(peak, 2e-3), row(184.0, 1e-3)];
        let summary = summarize(&p, &rows[..], 2.0);
        let text = summary.to_text();
        assert!(!text.contains("11.799999999999999"), "{text}");
        assert!(text.contains("v = 11.8 m/s: max_w_mid"), "{text}");
        assert!(text.contains("mode 1, v_i = f1*d/i"), "{text}");
        let v1 = first_frequency_hz(&p) * p.vehicle.wheelbase;
        assert!(
            text.contains(&format!(
                "nearest axle-spacing resonance speed v_1 = f1*d/1 = {v1:.3} m/s (v/v_1 = {:.3})",
                peak / v1
            )),
            "{text}"
        );
        assert!(!text.contains("(nearest v_"), "{text}");
        assert!(summary.to_json().contains("11.799999999999999"));
    }

    #[test]
    fn local_maxima_are_interior() {
        assert_eq!(local_maxima(&[3.0, 1.0, 2.0, 2.0, 1.0, 5.0]), vec![2]);
        assert!(local_maxima(&[1.0, 2.0]).is_empty());
    }
}
