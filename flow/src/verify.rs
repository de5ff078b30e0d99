//! The design under test built (the generated Verilog, the VHDL through GHDL, a given file, a Yosys netlist) and what `testbench::check::verify_design` runs on it.

use crate::error::{Context, FlowError, Result};
use crate::flow::{Flow, Hdl};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Instant;
use testbench::check::{self, Prepared, VerifyConfig, VerifyReport};

/// The longest clock-level lock-step `--clocks` allows (about as long as the longest
/// sample-level run).
pub const MAX_VERIFY_CLOCKS: u64 = 100_000_000_000;

/// Random coefficient sets (accepted by the built formats, not family members) the clock-level
/// run loads besides the family's members.
const RANDOM_IMAGES: usize = 4;

/// A scratch directory of this process, removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(what: &str) -> Result<Scratch> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let p = std::env::temp_dir().join(format!("avc-hdl-{what}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&p)
            .with_context(|| format!("cannot create the scratch directory {}", p.display()))?;
        Ok(Scratch(p))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The design under test: the generated Verilog, the generated VHDL through GHDL's netlist,
/// or a given Verilog file; GHDL and Verilator's front end work in a scratch directory.
pub fn prepare(flow: &Flow, hdl: Hdl, rtl_file: Option<&Path>) -> Result<Prepared> {
    let (g, plan, io) = (&flow.generated, &flow.plan, &flow.spec.io);
    let scratch = Scratch::new("verify")?;
    let inspect = scratch.0.join("inspect");
    match (rtl_file, hdl) {
        (Some(f), _) => {
            let shown = f.display();
            let verilog =
                avc_safe_io::read_rtl_file(f).with_context(|| format!("--rtl {shown}"))?;
            let options = testbench::BuildOptions::tool_netlist();
            check::prepare(&verilog, g, plan, io, &options, &inspect).map_err(|e| match e {
                testbench::TbError::NotTheDesign(why) => crate::err!("--rtl {shown}: {why}"),
                other => FlowError::Context {
                    message: format!("--rtl {shown}: cannot build it under Verilator"),
                    source: Box::new(other),
                },
            })
        }
        (None, Hdl::Verilog) => check::prepare(
            g.verilog(),
            g,
            plan,
            io,
            &testbench::BuildOptions::default(),
            &inspect,
        )
        .context("cannot build the generated Verilog under Verilator"),
        (None, Hdl::Vhdl) => {
            let top = &g.summary.module;
            let netlist = testbench::vhdl::vhdl_to_verilog(g.vhdl(), top, &scratch.0.join("ghdl"))
                .context("cannot build the VHDL (GHDL's netlist of it, under Verilator)")?;
            check::prepare(
                &netlist,
                g,
                plan,
                io,
                &testbench::BuildOptions::tool_netlist(),
                &inspect,
            )
            .context("cannot build GHDL's netlist of the VHDL under Verilator")
        }
    }
}

/// A Yosys netlist `verify --netlist` runs instead of the RTL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Netlist {
    /// Yosys' generic gate library
    Generic,
    /// the Virtex-5 mapping (multipliers and ROMs in the fabric: no DSP48E/RAMB model exists)
    Xc5v,
    /// the ECP5 mapping (multipliers and ROMs in the fabric)
    Ecp5,
}

impl Netlist {
    /// The Yosys mapping it names.
    pub fn target(self) -> avc_synth::NetlistTarget {
        match self {
            Netlist::Generic => avc_synth::NetlistTarget::Generic,
            Netlist::Xc5v => avc_synth::NetlistTarget::Xc5v,
            Netlist::Ecp5 => avc_synth::NetlistTarget::Ecp5,
        }
    }
}

/// The Yosys netlist of the generated Verilog for `which`, cached by content (the Verilog, the
/// script, Yosys' version) next to the Verilator cache; returns (text, seconds, cache hit).
pub fn netlist_of(flow: &Flow, which: Netlist) -> Result<(String, f64, bool)> {
    use sha2::{Digest, Sha256};
    let t = Instant::now();
    let g = &flow.generated;
    let top = &g.summary.module;
    let target = which.target();
    let version = avc_synth::yosys_version().context("Yosys is needed for --netlist")?;
    let mut h = Sha256::new();
    for part in [g.verilog(), &target.script(top), &version] {
        h.update((part.len() as u64).to_le_bytes());
        h.update(part.as_bytes());
    }
    let key: String = h
        .finalize()
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect();
    let dir = testbench::default_cache_root()
        .join("netlists")
        .join(format!("{top}-{}-{key}", target.name()));
    let file = dir.join("netlist.v");
    if let Ok(text) = std::fs::read_to_string(&file) {
        return Ok((text, t.elapsed().as_secs_f64(), true));
    }
    let work = Scratch::new("yosys")?;
    let out = avc_synth::sim_netlist(g.verilog(), top, target, &work.0)
        .with_context(|| format!("Yosys {} netlist of {top}", target.name()))?;
    let text =
        std::fs::read_to_string(&out).with_context(|| format!("cannot read {}", out.display()))?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let tmp = dir.join(format!("netlist.v.tmp-{}", std::process::id()));
    std::fs::write(&tmp, &text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &file).with_context(|| format!("cannot write {}", file.display()))?;
    Ok((text, t.elapsed().as_secs_f64(), false))
}

/// The design under test for `--netlist`: `text`, Yosys' netlist of the generated Verilog
/// ([`netlist_of`]), built under Verilator.
pub fn prepare_netlist(flow: &Flow, text: &str) -> Result<Prepared> {
    let scratch = Scratch::new("verify")?;
    let mut options = testbench::BuildOptions::tool_netlist();
    // bit-level feedback through wide word wires: a simulation-speed note, not an error
    options.extra_flags.push("-Wno-UNOPTFLAT".into());
    let g = &flow.generated;
    check::prepare(
        text,
        g,
        &flow.plan,
        &flow.spec.io,
        &options,
        &scratch.0.join("inspect"),
    )
    .context("cannot build the Yosys netlist under Verilator")
}

/// Refuses a `--clocks` out of range (before anything is built).
pub fn check_clocks(clocks: Option<u64>) -> Result<()> {
    match clocks {
        Some(c) if c == 0 || c > MAX_VERIFY_CLOCKS => {
            crate::bail!("--clocks: must be between 1 and {MAX_VERIFY_CLOCKS}, got {c}")
        }
        _ => Ok(()),
    }
}

/// What to run.
pub struct Run<'a> {
    pub seed: u64,
    pub clocks: Option<u64>,
    pub samples: u64,
    pub vcd: Option<&'a Path>,
}

/// The clock-level images: every family member, then random accepted sets.
fn bank_images(flow: &Flow, seed: u64) -> Vec<Vec<u32>> {
    let Some(sets) = flow.member_sets() else {
        return Vec::new();
    };
    let random = testbench::images::random_accepted(&flow.spec, &flow.plan, seed, RANDOM_IMAGES);
    testbench::images::interleave(sets.into_iter().map(|s| s.image).collect(), &random)
}

/// Samples between two coefficient loads in `verify` of a design with a bank: far apart, as a
/// host retunes (the family's switch headroom assumes switches are not back to back).
pub const RELOAD_EVERY: u64 = 997;

/// What the checks run on `flow`'s design: the timing, the stimuli, the bank images and
/// reloads; `progress` counts the samples done.
pub fn config(flow: &Flow, r: &Run, progress: Arc<AtomicU64>) -> Result<VerifyConfig> {
    let timing = testbench::protocol::Timing::of_generated(&flow.generated, &flow.plan);
    check_clocks(r.clocks)?;
    let clocks = r.clocks.unwrap_or_else(|| check::default_clocks(&timing));
    // A mismatch's VCD goes where asked, else into a new temporary directory (named then).
    let vcd_dir = match r.vcd {
        Some(d) => d.to_path_buf(),
        None => std::env::temp_dir().join(format!("avc-hdl-vcd-{}", std::process::id())),
    };
    let images = bank_images(flow, r.seed);
    Ok(VerifyConfig {
        timing,
        seed: r.seed,
        clocks,
        samples: r.samples,
        closed_loop: crate::flow::closed_loop_codes(&flow.spec, &flow.design)?,
        images,
        reloads: flow.reloads(RELOAD_EVERY),
        vcd_dir: Some(vcd_dir),
        progress: Some(progress),
    })
}

/// The checks' verdict: a difference is a [`FlowError::Mismatch`].
pub fn verdict(report: &VerifyReport) -> Result<()> {
    match report.failure_message() {
        Some(m) => Err(FlowError::Mismatch(m)),
        None => Ok(()),
    }
}
