//! `avc-hdl`: the command line over design, plan, generate, simulate and verify.

mod commands;
mod plot;
mod report;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "avc-hdl",
    version,
    about = "Saturated output-regulation vibration controller -> verified fixed-point FPGA hardware"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    Float,
    Fixed,
    Rtl,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Formats {
    /// word lengths chosen by the range proof and the error budget
    Analysed,
    /// every signal <+/-32,16>, every coefficient <+/-32,8> (NI's default)
    Uniform,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: design, plan, generate, verify and simulate (default: the embedded paper 10 Hz spec).
    Run {
        spec: Option<PathBuf>,
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Lock-step samples.
        #[arg(long, default_value_t = 200_000)]
        samples: u64,
    },
    /// Design the controller from the spec (default: the embedded paper 10 Hz spec).
    Design {
        spec: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Plan the fixed-point implementation: formats, proven ranges, output error bound.
    Plan {
        spec: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        #[arg(long, value_enum, default_value = "analysed")]
        formats: Formats,
    },
    /// Generate the Verilog and its manifest.
    Generate {
        spec: Option<PathBuf>,
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override hardware.multipliers ("all" or a count).
        #[arg(long)]
        multipliers: Option<String>,
    },
    /// Run the disturbance with the controller off and on and report the attenuation.
    Simulate {
        spec: Option<PathBuf>,
        #[command(flatten)]
        options: commands::SimulateOptions,
    },
    /// Lock-step the RTL against the fixed-point model.
    Verify {
        spec: Option<PathBuf>,
        #[arg(long, default_value_t = 100_000)]
        samples: u64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        multipliers: Option<String>,
        /// Where a mismatch's VCD trace goes.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Rewrite generated/ (the paper's 10 Hz design, 1 and all multipliers).
    Regenerate {
        #[arg(long, default_value = "generated")]
        dir: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run { spec, out, samples } => commands::run(spec, out, samples),
        Command::Design { spec, json } => commands::design(spec, json),
        Command::Plan {
            spec,
            json,
            formats,
        } => commands::plan(spec, json, formats),
        Command::Generate {
            spec,
            out,
            multipliers,
        } => commands::generate(spec, out, multipliers),
        Command::Simulate { spec, options } => commands::simulate(spec, options),
        Command::Verify {
            spec,
            samples,
            seed,
            multipliers,
            out,
        } => commands::verify(spec, samples, seed, multipliers, out),
        Command::Regenerate { dir } => commands::regenerate(dir),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
