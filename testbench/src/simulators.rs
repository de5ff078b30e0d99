//! Three simulators, one reference: the emitted VHDL natively under GHDL, the Verilog 4-state under Icarus, and the Verilog under Verilator, each driven by the same clock-level vectors.
//!
//! GHDL (`ghdl -a/-e/-r --std=93`) and Icarus (`iverilog`, `vvp`) run a generated testbench
//! that reads [`Vectors`] from a file: it applies each clock's inputs while `clk` is low, raises
//! `clk`, and 1 ns later compares every output with the expected bits, from power-up on (no
//! reset is driven first: power-up is the reset state). A difference, an `x`/`z` (Icarus) or a
//! `U`/`X` (GHDL) on any output stops the run with the clock and the port; a GHDL metavalue
//! warning (numeric_std's "metavalue detected") anywhere after time 0 is a failure too (at time
//! 0 the concurrent assignments run once before their inputs settle). Verilator
//! takes the same inputs in-process through [`crate::rtl::RtlPorts`].

use crate::error::{Result, TbError};
use crate::rtl::RtlDesign;
use crate::vectors::{VectorPort, Vectors};
use avc_design::spec::IoSpec;
use avc_plan::Plan;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Which simulator runs the design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Simulator {
    /// The Verilog, 2-state, compiled (the fast default).
    Verilator,
    /// The VHDL, natively (the language LabVIEW imports), with metavalue checks.
    Ghdl,
    /// The Verilog, 4-state: `x` and `z` show.
    Icarus,
}

impl Simulator {
    pub fn name(self) -> &'static str {
        match self {
            Simulator::Verilator => "verilator",
            Simulator::Ghdl => "ghdl",
            Simulator::Icarus => "icarus",
        }
    }
}

/// What a run compared.
#[derive(Debug, Clone)]
pub struct SimReport {
    pub simulator: Simulator,
    /// Clocks whose outputs all matched (the power-up outputs are checked too).
    pub clocks: u64,
    /// Wall time of the simulator's own run (compile and elaboration included).
    pub seconds: f64,
    /// The first difference: clock, port, simulator value and expected value, in one line.
    pub mismatch: Option<String>,
}

/// The file names a run writes in its work directory.
const VECTORS: &str = "vectors.txt";

/// One clock-level run: the design, its reference's inputs and the run's knobs.
pub struct SimRun<'a> {
    pub generated: &'a hdl_gen::Generated,
    pub plan: &'a Plan,
    pub io: &'a IoSpec,
    pub seed: u64,
    pub clocks: u64,
    /// Host images of proven coefficient sets, loaded through a bank design's port.
    pub images: Vec<Vec<u32>>,
    /// HDL text run instead of the generated one in the simulator's language (a mutant in
    /// the tests); None runs what the generator printed.
    pub hdl: Option<String>,
}

/// Runs `clocks` clocks of the seeded stimulus (without a first reset) through `simulator` and
/// compares every output on every clock with the reference; `work` is a scratch directory.
pub fn run(simulator: Simulator, r: &SimRun, work: &Path) -> Result<SimReport> {
    let g = r.generated;
    let vectors = Vectors::record(g, r.plan, r.io, r.seed, r.clocks, r.images.clone())?;
    let top = g.ir().interface.module.clone();
    match simulator {
        Simulator::Verilator => {
            let text = r.hdl.as_deref().unwrap_or(g.verilog());
            let mut design = RtlDesign::new(text, crate::rtl::interface_of(g), r.plan, r.io)?;
            design.set_table(crate::rtl::table_of(g));
            verilator(&design, &vectors)
        }
        Simulator::Ghdl => {
            prepare(work, &vectors)?;
            write(
                work,
                &format!("{top}.vhd"),
                r.hdl.as_deref().unwrap_or(g.vhdl()),
            )?;
            write(work, "tb.vhd", &crate::hdl_testbench::vhdl(&top, &vectors))?;
            ghdl(&top, work, &vectors)
        }
        Simulator::Icarus => {
            prepare(work, &vectors)?;
            write(
                work,
                &format!("{top}.v"),
                r.hdl.as_deref().unwrap_or(g.verilog()),
            )?;
            write(work, "tb.v", &crate::hdl_testbench::verilog(&top, &vectors))?;
            icarus(&top, work, &vectors)
        }
    }
}

fn write(work: &Path, name: &str, text: &str) -> Result<()> {
    let p = work.join(name);
    std::fs::write(&p, text).map_err(|source| TbError::Io {
        context: format!("writing {}", p.display()),
        source,
    })
}

fn prepare(work: &Path, v: &Vectors) -> Result<()> {
    std::fs::create_dir_all(work).map_err(|source| TbError::Io {
        context: format!("creating {}", work.display()),
        source,
    })?;
    write(work, VECTORS, &v.text())
}

/// Runs a tool in `work`; a missing tool says how to install it.
fn tool(program: &str, args: &[&str], work: &Path, package: &str) -> Result<(bool, String)> {
    let out = Command::new(program)
        .args(args)
        .current_dir(work)
        .output()
        .map_err(|source| TbError::ToolMissing {
            tool: program.into(),
            hint: format!(
                "install it with `.ci/install-tools` (Debian package `{package}`: `apt-get install {package}`)"
            ),
            source,
        })?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Ok((out.status.success(), text))
}

fn checked(program: &str, args: &[&str], work: &Path, package: &str) -> Result<String> {
    let (ok, text) = tool(program, args, work, package)?;
    if !ok {
        return Err(TbError::Behaviour(format!(
            "`{program} {}` failed:\n{text}",
            args.join(" ")
        )));
    }
    Ok(text)
}

/// Reads the testbench's verdict: `DONE <clocks>` or `MISMATCH ...` lines.
fn verdict(simulator: Simulator, text: &str, seconds: f64, v: &Vectors) -> Result<SimReport> {
    if let Some(line) = text.lines().find(|l| l.contains("MISMATCH")) {
        let msg = line[line.find("MISMATCH").unwrap_or(0) + "MISMATCH".len()..].trim();
        let clocks = msg
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse::<u64>().ok())
            .unwrap_or(0);
        return Ok(SimReport {
            simulator,
            clocks,
            seconds,
            mismatch: Some(format!("{}: {msg}", simulator.name())),
        });
    }
    if simulator == Simulator::Ghdl {
        if let Some(line) = text
            .lines()
            .find(|l| l.contains("metavalue") || l.contains("(assertion warning)"))
        {
            return Ok(SimReport {
                simulator,
                clocks: 0,
                seconds,
                mismatch: Some(format!("ghdl reported a metavalue: {}", line.trim())),
            });
        }
    }
    let done = text
        .lines()
        .find_map(|l| l.split("DONE ").nth(1))
        .and_then(|c| c.split_whitespace().next()?.parse::<u64>().ok());
    match done {
        Some(n) if n == v.clocks.len() as u64 => Ok(SimReport {
            simulator,
            clocks: n,
            seconds,
            mismatch: None,
        }),
        _ => Err(TbError::Behaviour(format!(
            "{}: the testbench did not finish its {} clocks:\n{text}",
            simulator.name(),
            v.clocks.len()
        ))),
    }
}

fn ghdl(top: &str, work: &Path, v: &Vectors) -> Result<SimReport> {
    let t = Instant::now();
    let std = ["--std=93"];
    for file in [format!("{top}.vhd"), "tb.vhd".to_string()] {
        checked("ghdl", &["-a", std[0], &file], work, "ghdl")?;
    }
    checked("ghdl", &["-e", std[0], "tb"], work, "ghdl")?;
    // numeric_std's asserts are off at time 0 only: there every concurrent assignment is
    // evaluated once before its inputs have settled (a comparison of a combinational word then
    // reads 'U'); a register without an initial value still shows as 'U' on the power-up check
    // at 1 ns, and a metavalue at any later time still fails the run.
    let (_, text) = tool(
        "ghdl",
        &["-r", std[0], "tb", "--ieee-asserts=disable-at-0"],
        work,
        "ghdl",
    )?;
    verdict(Simulator::Ghdl, &text, t.elapsed().as_secs_f64(), v)
}

fn icarus(top: &str, work: &Path, v: &Vectors) -> Result<SimReport> {
    let t = Instant::now();
    let file = format!("{top}.v");
    checked(
        "iverilog",
        &["-g2005", "-o", "tb.vvp", "-s", "tb", &file, "tb.v"],
        work,
        "iverilog",
    )?;
    let (_, text) = tool("vvp", &["-n", "tb.vvp"], work, "iverilog")?;
    verdict(Simulator::Icarus, &text, t.elapsed().as_secs_f64(), v)
}

fn mismatch_at(clock: String, port: &VectorPort, got: i64, want: i64) -> String {
    format!(
        "verilator: clock {clock} port {} rtl {} expected {}",
        port.name,
        Vectors::bits(got, port.width),
        Vectors::bits(want, port.width)
    )
}

/// The same vectors through the Verilator build, no reset first: the stimulus's inputs applied
/// in-process, every output of the vector file compared by name.
fn verilator(design: &RtlDesign, v: &Vectors) -> Result<SimReport> {
    let t = Instant::now();
    let mut rtl = design.instantiate()?;
    let mut seen = rtl.clock_outputs()?;
    // each vector output's position in the Verilator build's list
    let names: Vec<String> = seen.ports().into_iter().map(|(n, _)| n).collect();
    let at = v
        .outputs
        .iter()
        .map(|p| {
            names.iter().position(|n| *n == p.name).ok_or_else(|| {
                TbError::Behaviour(format!(
                    "verilator: the build does not read output port `{}`",
                    p.name
                ))
            })
        })
        .collect::<Result<Vec<usize>>>()?;
    let compare = |clock: String, seen: &crate::protocol::ClockOutputs, want: &[i64]| {
        let got: Vec<i64> = seen.ports().into_iter().map(|(_, x)| x).collect();
        (0..want.len())
            .find(|&k| got[at[k]] != want[k])
            .map(|k| mismatch_at(clock, &v.outputs[k], got[at[k]], want[k]))
    };
    let report = |clocks: u64, mismatch| SimReport {
        simulator: Simulator::Verilator,
        clocks,
        seconds: t.elapsed().as_secs_f64(),
        mismatch,
    };
    if let Some(m) = compare("power-up".into(), &seen, &v.power_up) {
        return Ok(report(0, Some(m)));
    }
    for (k, (inputs, (_, want))) in v.applied.iter().zip(&v.clocks).enumerate() {
        rtl.clock(inputs)?;
        rtl.clock_outputs_into(&mut seen)?;
        if let Some(m) = compare(k.to_string(), &seen, want) {
            return Ok(report(k as u64, Some(m)));
        }
    }
    Ok(report(v.clocks.len() as u64, None))
}
