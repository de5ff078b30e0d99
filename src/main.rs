//! `avc-hdl`: the command line over design, plan, generate, simulate and verify.

/// `println!` that returns an error instead of panicking when stdout cannot be written
/// (a closed pipe, a full disk): `avc-hdl design --json > /dev/full` exits 1 with a message.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
            .map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))?
    }};
}

/// `print!` with the same error handling as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut o = std::io::stdout().lock();
        write!(o, $($arg)*)
            .and_then(|_| o.flush())
            .map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))?
    }};
}

mod coefficients;
mod commands;
mod flags;
mod frequency_steps;
mod report;
mod simulate;
mod sweep_command;
mod verify;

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
    /// Let an output replace an existing file of another kind (never a file this run reads).
    #[arg(long, global = true)]
    force: bool,
}

/// Exit code of a verification mismatch (the RTL departed from a reference), so scripts tell
/// it from a refused input (1).
pub const EXIT_MISMATCH: u8 = 3;

/// A bad flag value found after parsing (a range, a combination): exit code 2, as clap's own.
#[derive(Debug)]
pub struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl std::error::Error for Usage {}

/// Exit code of a usage error (clap's, and [`Usage`]).
pub const EXIT_USAGE: u8 = 2;

/// Returns early with a [`Usage`] error (exit 2): `usage!("--seconds: ...")`.
#[macro_export]
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err(anyhow::Error::new($crate::Usage(format!($($arg)*))))
    };
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    Float,
    Fixed,
    Rtl,
    /// the LQR designed on the plant alone ([design.lqr]; float)
    Lqr,
}

impl ControllerKind {
    /// The experiments' name of the same form.
    pub fn kind(self) -> avc_experiments::ControllerKind {
        match self {
            ControllerKind::Float => avc_experiments::ControllerKind::Float,
            ControllerKind::Fixed => avc_experiments::ControllerKind::Fixed,
            ControllerKind::Rtl => avc_experiments::ControllerKind::Rtl,
            ControllerKind::Lqr => avc_experiments::ControllerKind::Lqr,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Formats {
    /// word lengths chosen by the range proof and the error budget
    Analysed,
    /// every signal <+/-32,16>, every coefficient <+/-32,8> (NI's default)
    Uniform,
    /// one word length for every signal and coefficient, the smallest the proof passes
    OneWord,
}

/// Which printed HDL `verify` runs (`avc_flow::Hdl`).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HdlArg {
    Verilog,
    Vhdl,
}

impl HdlArg {
    pub fn hdl(self) -> avc_flow::Hdl {
        match self {
            HdlArg::Verilog => avc_flow::Hdl::Verilog,
            HdlArg::Vhdl => avc_flow::Hdl::Vhdl,
        }
    }
}

/// `verify --simulator`.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimulatorChoice {
    Verilator,
    Ghdl,
    Icarus,
}

/// A Yosys netlist `verify --netlist` runs instead of the RTL (`avc_flow::verify::Netlist`).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NetlistArg {
    /// Yosys' generic gate library
    Generic,
    /// the Virtex-5 mapping (multipliers and ROMs in the fabric: no DSP48E/RAMB model exists)
    Xc5v,
    /// the ECP5 mapping (multipliers and ROMs in the fabric)
    Ecp5,
}

impl NetlistArg {
    pub fn netlist(self) -> avc_flow::verify::Netlist {
        match self {
            NetlistArg::Generic => avc_flow::verify::Netlist::Generic,
            NetlistArg::Xc5v => avc_flow::verify::Netlist::Xc5v,
            NetlistArg::Ecp5 => avc_flow::verify::Netlist::Ecp5,
        }
    }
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
        options: flags::SimulateOptions,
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
        /// Clock-level lock-step clocks (default: every busy offset strobed twice, from the timing).
        #[arg(long)]
        clocks: Option<u64>,
        /// Where a mismatch's VCD trace goes (default: a new temporary directory, named in the
        /// message); `--out` is the same.
        #[arg(long, alias = "out")]
        vcd: Option<PathBuf>,
        /// Which generated HDL runs: the Verilog, or the VHDL through GHDL's netlist.
        #[arg(long, value_enum, default_value = "verilog")]
        hdl: HdlArg,
        /// Check this Verilog file (hand-edited, or from another tool) instead of the generated one.
        #[arg(long)]
        rtl: Option<PathBuf>,
        /// Which simulator runs the design: Verilator (the Verilog, 2-state), GHDL (the VHDL,
        /// natively) or Icarus (the Verilog, 4-state), clock by clock from power-up.
        #[arg(long, value_enum, default_value = "verilator")]
        simulator: SimulatorChoice,
        /// Check Yosys' netlist of the generated Verilog (cached) instead of the RTL.
        #[arg(long, value_enum)]
        netlist: Option<NetlistArg>,
    },
    /// Resources, timing, accuracy and the paper's experiments, measured now: DIR/<name>/report/.
    Report(report::ReportArgs),
    /// The coefficient image of SPEC for hardware already built (its manifest): proven in that
    /// hardware's formats or refused with the reason; prints the coef_id the hardware will show.
    Coefficients {
        spec: PathBuf,
        /// The manifest (`<module>.json`) of the hardware, written by generate or run.
        #[arg(long = "for")]
        manifest: PathBuf,
        /// Also write the image to FILE.json or FILE.csv.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Rewrite generated/ (every example with 1 multiplier, the paper's 10 Hz design also with all).
    Regenerate {
        #[arg(long, default_value = "generated")]
        dir: PathBuf,
        #[arg(long, default_value = "examples")]
        examples: PathBuf,
    },
}

fn main() -> ExitCode {
    // First, before any thread: Ctrl-C / SIGTERM stop the children and remove the scratch.
    avc_safe_io::interrupt::install(avc_safe_io::interrupt::ScratchRoots {
        verilator_cache: testbench::default_cache_root(),
        tool_cache: avc_report::tools::cache_root(),
    });
    let cli = Cli::parse();
    avc_safe_io::set_force(cli.force);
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
        Command::Simulate { spec, options } => simulate::simulate(spec, options),
        Command::Verify {
            spec,
            samples,
            clocks,
            seed,
            multipliers,
            vcd,
            hdl,
            rtl,
            simulator,
            netlist,
        } => commands::verify(
            spec,
            commands::VerifyOptions {
                samples,
                clocks,
                seed,
                multipliers,
                vcd,
                hdl,
                rtl,
                simulator,
                netlist,
            },
        ),
        Command::Report(o) => report::report(o),
        Command::Coefficients {
            spec,
            manifest,
            out,
            json,
        } => coefficients::run(spec, manifest, out, json),
        Command::Regenerate { dir, examples } => commands::regenerate(dir, examples),
    };
    avc_safe_io::interrupt::wait_if_interrupted();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if is_mismatch(&e) {
                ExitCode::from(EXIT_MISMATCH)
            } else if e.downcast_ref::<Usage>().is_some() {
                eprintln!("\nFor more information, try '--help'.");
                ExitCode::from(EXIT_USAGE)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// Whether the RTL departed from a reference somewhere in `e`'s chain (exit code 3).
fn is_mismatch(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<avc_flow::FlowError>()
            .is_some_and(avc_flow::FlowError::is_mismatch)
            || c.downcast_ref::<avc_experiments::ExperimentError>()
                .is_some_and(avc_experiments::ExperimentError::is_mismatch)
            || c.downcast_ref::<avc_report::ReportError>()
                .is_some_and(avc_report::ReportError::is_mismatch)
    })
}
