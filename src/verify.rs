//! `avc-hdl verify` (and the verify step of `run`): the checks of `avc_flow::verify` run with a progress bar, and what they compared printed.

use anyhow::Result;
use avc_flow::verify::{Netlist, Run};
use avc_flow::Flow;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use testbench::check::{self, Constants, Prepared, VerifyConfig, VerifyReport};

/// The design under test for `--netlist`: Yosys' netlist of the generated Verilog (cached),
/// its time printed, then built under Verilator.
pub fn prepare_netlist(flow: &Flow, which: Netlist) -> Result<Prepared> {
    let (text, secs, hit) = avc_flow::verify::netlist_of(flow, which)?;
    outln!(
        "  Yosys {} netlist: {:.1} s{}",
        which.target().name(),
        secs,
        if hit { " (cached)" } else { "" }
    );
    Ok(avc_flow::verify::prepare_netlist(flow, &text)?)
}

/// Runs every check on `dut`; prints what was compared. A difference is a
/// [`avc_flow::FlowError::Mismatch`].
pub fn run_checks(flow: &Flow, dut: &Prepared, r: &Run) -> Result<VerifyReport> {
    let t = Instant::now();
    let done = Arc::new(AtomicU64::new(0));
    let cfg = avc_flow::verify::config(flow, r, done.clone())?;
    let report = with_progress(r.samples, &done, || check::verify_design(dut, &cfg))?;
    print_report(flow, &report, &cfg, t.elapsed().as_secs_f64())?;
    avc_flow::verify::verdict(&report)?;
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
        if flow.generated.ir().table.is_some() {
            outln!(
                "  clock-level table: {} member loads ({} while busy, {} restarting a load, {} beyond the table), {} clocks with auto_tune high, {} loads the selector started, {} member changes",
                v.member_loads,
                v.member_loads_while_busy,
                v.member_load_restarts,
                v.invalid_selects,
                v.auto_tune_clocks,
                v.auto_loads,
                v.member_changes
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

/// `verify --simulator ghdl|icarus`: the clock-level run of the generated design on GHDL (the
/// VHDL) or Icarus (the Verilog), printed.
pub fn verify_on(
    flow: &Flow,
    simulator: testbench::simulators::Simulator,
    seed: u64,
    clocks: Option<u64>,
) -> Result<()> {
    let r = avc_flow::verify_sim::run_on(
        flow,
        simulator,
        seed,
        clocks.unwrap_or_else(|| avc_flow::verify_sim::simulator_clocks(flow)),
    )?;
    let what = match simulator {
        testbench::simulators::Simulator::Ghdl => "generated VHDL, natively",
        _ => "generated Verilog, 4-state",
    };
    outln!(
        "verify {} [{what}] under {} ({} multiplier(s), {} clocks per sample): {} clocks compared from power-up without a reset, every output on every clock, in {:.1} s",
        flow.spec.name,
        simulator.name(),
        flow.generated.summary.multipliers,
        flow.generated.summary.clocks_per_sample,
        r.clocks,
        r.seconds
    );
    if let Some(m) = r.mismatch {
        return Err(avc_flow::FlowError::Mismatch(m).into());
    }
    Ok(())
}
