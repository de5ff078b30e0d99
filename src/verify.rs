//! `avc-hdl verify` (and the verify step of `run`): builds the design under test, runs `testbench::check::verify_design` on it and prints what it compared.

use crate::commands::{Flow, Hdl};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use testbench::check::{self, Constants, Prepared, VerifyConfig, VerifyReport};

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
                crate::safe_io::read_rtl_file(f).with_context(|| format!("--rtl {shown}"))?;
            let options = testbench::BuildOptions::tool_netlist();
            check::prepare(&verilog, g, plan, io, &options, &inspect).map_err(|e| match e {
                testbench::TbError::NotTheDesign(why) => anyhow::anyhow!("--rtl {shown}: {why}"),
                other => anyhow::Error::new(other)
                    .context(format!("--rtl {shown}: cannot build it under Verilator")),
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
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Netlist {
    /// Yosys' generic gate library
    Generic,
    /// the Virtex-5 mapping (multipliers and ROMs in the fabric: no DSP48E/RAMB model exists)
    Xc5v,
    /// the ECP5 mapping (multipliers and ROMs in the fabric)
    Ecp5,
}

impl Netlist {
    fn target(self) -> avc_synth::NetlistTarget {
        match self {
            Netlist::Generic => avc_synth::NetlistTarget::Generic,
            Netlist::Xc5v => avc_synth::NetlistTarget::Xc5v,
            Netlist::Ecp5 => avc_synth::NetlistTarget::Ecp5,
        }
    }
}

/// The Yosys netlist of the generated Verilog for `which`, cached by content (the Verilog, the
/// script, Yosys' version) next to the Verilator cache; returns (text, seconds, cache hit).
fn netlist_of(flow: &Flow, which: Netlist) -> Result<(String, f64, bool)> {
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

/// The design under test for `--netlist`: Yosys' netlist of the generated Verilog.
pub fn prepare_netlist(flow: &Flow, which: Netlist) -> Result<Prepared> {
    let (text, secs, hit) = netlist_of(flow, which)?;
    outln!(
        "  Yosys {} netlist: {:.1} s{}",
        which.target().name(),
        secs,
        if hit { " (cached)" } else { "" }
    );
    let scratch = Scratch::new("verify")?;
    let mut options = testbench::BuildOptions::tool_netlist();
    // bit-level feedback through wide word wires: a simulation-speed note, not an error
    options.extra_flags.push("-Wno-UNOPTFLAT".into());
    let g = &flow.generated;
    check::prepare(
        &text,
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
            bail!("--clocks: must be between 1 and {MAX_VERIFY_CLOCKS}, got {c}")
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

/// Runs every check on `dut`; prints what was compared. A difference is a [`crate::Mismatch`].
pub fn run_checks(flow: &Flow, dut: &Prepared, r: &Run) -> Result<VerifyReport> {
    let timing = testbench::protocol::Timing::of_generated(&flow.generated, &flow.plan);
    check_clocks(r.clocks)?;
    let clocks = r.clocks.unwrap_or_else(|| check::default_clocks(&timing));
    // A mismatch's VCD goes where asked, else into a new temporary directory (named then).
    let vcd_dir = match r.vcd {
        Some(d) => d.to_path_buf(),
        None => std::env::temp_dir().join(format!("avc-hdl-vcd-{}", std::process::id())),
    };
    let t = Instant::now();
    let images = bank_images(flow, r.seed);
    let done = Arc::new(AtomicU64::new(0));
    let cfg = VerifyConfig {
        timing,
        seed: r.seed,
        clocks,
        samples: r.samples,
        closed_loop: crate::commands::closed_loop_codes(&flow.spec, &flow.design)?,
        images: images.clone(),
        reloads: flow.reloads(crate::commands::RELOAD_EVERY),
        vcd_dir: Some(vcd_dir),
        progress: Some(done.clone()),
    };
    let report = with_progress(r.samples, &done, || check::verify_design(dut, &cfg))?;
    print_report(flow, &report, &cfg, t.elapsed().as_secs_f64())?;
    if let Some(m) = report.failure_message() {
        return Err(crate::Mismatch(m).into());
    }
    Ok(report)
}

fn print_report(flow: &Flow, rep: &VerifyReport, cfg: &VerifyConfig, seconds: f64) -> Result<()> {
    match &rep.constants {
        Constants::Equal { words } => outln!(
            "  constant storage: {words} words (microcode and coefficient ROMs{}) equal the manifest's",
            if flow.generated.ir().bank.is_some() {
                ", the bank's shadow and active words after reset"
            } else {
                ""
            }
        ),
        Constants::Differs(m) => outln!("  constant storage: DIFFERS: {m}"),
        Constants::Skipped(why) => outln!(
            "  constant storage: skipped (the RTL does not keep the generated names: {why})"
        ),
    }
    if let Some(c) = &rep.clock {
        let v = &c.coverage;
        outln!(
            "  clock-level: {} clocks compared{}, every output port on every clock, {} ({} accepted, {} ignored strobes over {} busy offsets, {} ce-low clocks, {} resets ({} mid-computation))",
            c.clocks,
            if c.mismatch.is_some() { " up to the difference" } else { "" },
            rate(c.clocks as f64 / c.seconds.max(1e-9)),
            v.accepted,
            v.ignored,
            v.busy_offsets.iter().filter(|&&n| n > 0).count(),
            v.ce_low_clocks,
            v.resets,
            v.resets_while_busy
        );
        if !cfg.images.is_empty() {
            outln!(
                "  clock-level bank: {} sets loaded from {} images (family members and random accepted sets), {} host writes ({} with ce low), {} commits ({} while busy, {} on the strobe clock), {} resets while pending{}",
                v.sets_applied,
                cfg.images.len(),
                v.coef_writes,
                v.frozen_writes,
                v.commits,
                v.commits_while_busy,
                v.commits_on_strobe,
                v.resets_while_pending,
                if matches!(rep.constants, Constants::Equal { .. }) {
                    "; shadow and active words compared every clock"
                } else {
                    ""
                }
            );
        }
    }
    if let Some(s) = &rep.sample {
        outln!(
            "  sample-level: {} samples compared, {} mismatches, {:.0} samples/s ({} with ce stalls, {} strobes while busy, {} resets)",
            s.samples, s.mismatches, s.samples_per_second, s.stalled_samples, s.overrun_strobes, s.resets
        );
        if let Some(r) = &cfg.reloads {
            outln!(
                "  sample-level bank: {} sets of the family's {} members loaded through the host port and committed (one every {} samples), coef_id checked after each",
                s.samples / r.every,
                r.images.len(),
                r.every
            );
        }
    }
    outln!("  checks took {seconds:.1} s");
    Ok(())
}

/// A clock rate as Mclk/s, or kclk/s when slow (a gate netlist).
fn rate(per_second: f64) -> String {
    if per_second >= 1e5 {
        format!("{:.2} Mclk/s", per_second / 1e6)
    } else {
        format!("{:.1} kclk/s", per_second / 1e3)
    }
}

/// Runs `f` with a progress bar (samples, rate, ETA) on a terminal for long runs.
fn with_progress<T>(samples: u64, done: &Arc<AtomicU64>, f: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    let show = std::io::stderr().is_terminal() && samples >= 1_000_000;
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        if show {
            let finished = &finished;
            scope.spawn(move || {
                let bar = indicatif::ProgressBar::new(samples);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "  lock-step {bar:40} {pos}/{len} samples, {per_sec}, ETA {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                while !finished.load(Ordering::Relaxed) {
                    bar.set_position(done.load(Ordering::Relaxed));
                    std::thread::sleep(std::time::Duration::from_millis(200));
                }
                bar.finish_and_clear();
            });
        }
        let r = f();
        finished.store(true, Ordering::Relaxed);
        r
    })
}
