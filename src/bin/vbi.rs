//! `vbi`: command line for the vehicle–bridge interaction model.

use clap::{Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use vbi::physics::params::{ParamId, PRESET_NAMES};
use vbi::physics::{simulate, Outputs, Params};

#[derive(Parser)]
#[command(
    name = "vbi",
    version,
    about = "Vehicle-bridge interaction: a 2-DOF vehicle crossing a simply supported modal beam"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct ModelArgs {
    /// Built-in preset: thesis-appendix, train-bridge (default), hyperloop-tube.
    #[arg(long, conflicts_with = "config")]
    preset: Option<String>,
    /// TOML configuration file (same layout as the presets).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one parameter, e.g. --set vehicle.speed=80 (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

impl ModelArgs {
    fn params(&self) -> Result<Params, String> {
        let mut p = match (&self.preset, &self.config) {
            (_, Some(path)) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                Params::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?
            }
            (Some(name), None) => Params::preset(name).map_err(|e| e.to_string())?,
            (None, None) => Params::preset("train-bridge").map_err(|e| e.to_string())?,
        };
        for s in &self.set {
            p.set_from_text(s).map_err(|e| e.to_string())?;
        }
        p.validate().map_err(|e| e.to_string())?;
        Ok(p)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one crossing and write a CSV time history.
    Simulate {
        #[command(flatten)]
        model: ModelArgs,
        /// End time [s]; default: the crossing plus two periods of the first beam mode.
        #[arg(long)]
        t_end: Option<f64>,
        /// Output interval [s]; default: the internal step.
        #[arg(long)]
        output_interval: Option<f64>,
        /// Output CSV file.
        #[arg(long)]
        out: PathBuf,
    },
    /// List the presets and their parameter values.
    Presets,
}

/// CSV header; the first six columns are the public contract.
pub const CSV_HEADER: &str =
    "time,Q1,Q2,w_mid,u,theta,u_rate,theta_rate,w_mid_rate,a_mid,M_mid,V_mid,x_rear,x_front";

fn csv_row(o: &Outputs) -> String {
    format!(
        "{:.9e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.9e},{:.9e}",
        o.time, o.q1, o.q2, o.w_mid, o.u, o.theta, o.u_rate, o.theta_rate, o.w_mid_rate, o.a_mid,
        o.m_mid, o.shear_mid, o.x_rear, o.x_front
    )
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Simulate {
            model,
            t_end,
            output_interval,
            out,
        } => {
            let p = model.params()?;
            let t_end = t_end.unwrap_or_else(|| p.default_end_time());
            let sim = vbi::physics::Simulation::new(p.clone()).map_err(|e| e.to_string())?;
            let interval = output_interval.unwrap_or_else(|| sim.step_size());
            let rows = simulate(&p, t_end, interval)?;
            let file = std::fs::File::create(&out)
                .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
            let mut w = std::io::BufWriter::new(file);
            let io = |e: std::io::Error| format!("writing {}: {e}", out.display());
            writeln!(w, "{CSV_HEADER}").map_err(io)?;
            for o in &rows {
                writeln!(w, "{}", csv_row(o)).map_err(io)?;
            }
            w.flush().map_err(io)?;
            eprintln!(
                "wrote {} rows to {} (t_end {t_end} s, internal step {:e} s)",
                rows.len(),
                out.display(),
                sim.step_size()
            );
            Ok(())
        }
        Command::Presets => {
            for name in PRESET_NAMES {
                let p = Params::preset(name).map_err(|e| e.to_string())?;
                println!("{name}:");
                for &id in ParamId::ALL {
                    let unit = id.unit();
                    let unit = if unit.is_empty() || unit == "1" {
                        String::new()
                    } else {
                        format!(" {unit}")
                    };
                    println!("  {} = {}{}", id.name(), p.get(id), unit);
                }
                println!(
                    "  (default end time {:.4} s, first beam frequency {:.4} Hz)",
                    p.default_end_time(),
                    p.first_beam_frequency() / (2.0 * std::f64::consts::PI)
                );
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
