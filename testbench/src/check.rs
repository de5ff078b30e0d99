//! The whole check `avc-hdl verify` runs, as one library call the command and the mutation suite share: constant storage, clock-level lock-step, then sample-level lock-step.
//!
//! [`prepare`] reads a Verilog text with Verilator's front end (its ports must be the design's,
//! else one sentence says which), and builds it, with the constant storage readable when the
//! text keeps the generated names. [`verify_design`] then compares
//!
//! 1. every stored constant word (ROM rows, the bank's reset words) with the manifest;
//! 2. every output port on every clock with the protocol reference (every [`Mode`], the bank
//!    port driven and its registers compared every clock);
//! 3. every output after every sample with the fixed-point model (closed-loop and random ADC
//!    codes, stalls, strobes while busy, resets, coefficient reloads).
//!
//! It stops at the first failing step.

use crate::build::BuildOptions;
use crate::constants::{ConstantMismatch, ConstantStorage};
use crate::error::{Result, TbError};
use crate::inspect::inspect;
use crate::lockstep::{self, LockstepOptions, LockstepReport, Reloads, Stimulus};
use crate::lockstep_clock::{self, ClockOptions, ClockReport};
use crate::protocol::{ClockInputs, Timing};
use crate::rtl::{interface_of, RtlDesign};
use avc_design::spec::IoSpec;
use avc_plan::Plan;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Instant;

pub use crate::lockstep_clock::Mode;

/// A design under test, built.
pub struct Prepared {
    pub rtl: RtlDesign,
    /// The constant storage the build reads (None: the check is skipped, for `skipped`).
    pub storage: Option<ConstantStorage>,
    pub skipped: Option<String>,
    pub build_seconds: f64,
}

/// Reads `verilog` (which must hold the module of `g` with its ports) and builds it under
/// Verilator with `options`. A text the design cannot be checked against is
/// [`TbError::NotTheDesign`] with one sentence; `scratch` is a directory for Verilator's front
/// end, removed afterwards.
pub fn prepare(
    verilog: &str,
    g: &hdl_gen::Generated,
    plan: &Plan,
    io: &IoSpec,
    options: &BuildOptions,
    scratch: &Path,
) -> Result<Prepared> {
    let t = Instant::now();
    let iface = interface_of(g);
    let info = inspect(verilog, &iface.top, scratch);
    let _ = std::fs::remove_dir_all(scratch);
    let info = info?.map_err(|r| TbError::NotTheDesign(r.to_string()))?;
    if let Some(d) = info.port_difference(&iface) {
        return Err(TbError::NotTheDesign(format!(
            "module `{}`: {d}",
            iface.top
        )));
    }
    let storage = ConstantStorage::of_generated(g)?;
    let skipped = storage.missing_in(&info);
    let (storage, options) = match &skipped {
        None => {
            let o = BuildOptions {
                internal_signals: storage.signals(),
                ..options.clone()
            };
            (Some(storage), o)
        }
        Some(_) => (None, options.clone()),
    };
    let mut rtl = RtlDesign::with_options(verilog, iface, plan, io, &options)?;
    rtl.set_table(crate::rtl::table_of(g));
    Ok(Prepared {
        rtl,
        storage,
        skipped,
        build_seconds: t.elapsed().as_secs_f64(),
    })
}

/// How long and with what the checks run.
#[derive(Debug, Clone)]
pub struct VerifyConfig {
    pub timing: Timing,
    pub seed: u64,
    /// Clocks of the clock-level lock-step ([`default_clocks`] covers every busy offset twice).
    pub clocks: u64,
    /// Samples of the sample-level lock-step.
    pub samples: u64,
    /// Closed-loop ADC codes the sample-level stimulus replays in its segments.
    pub closed_loop: Vec<Vec<i64>>,
    /// Host images the clock-level run loads through the bank port (empty without a bank).
    pub images: Vec<Vec<u32>>,
    /// Coefficient sets the sample-level run loads (None without a bank).
    pub reloads: Option<Reloads>,
    /// Where a mismatch's VCD goes (None: no VCD).
    pub vcd_dir: Option<PathBuf>,
    /// Samples done, for a progress display.
    pub progress: Option<Arc<AtomicU64>>,
}

/// The default clock-level length for `timing`.
pub fn default_clocks(timing: &Timing) -> u64 {
    lockstep_clock::default_clocks(timing)
}

/// What the constant-storage check found.
#[derive(Debug, Clone)]
pub enum Constants {
    Equal { words: usize },
    Differs(ConstantMismatch),
    Skipped(String),
}

/// Everything [`verify_design`] found.
#[derive(Debug, Clone)]
pub struct VerifyReport {
    pub constants: Constants,
    /// None when the constants already differ.
    pub clock: Option<ClockReport>,
    pub clock_vcd: Option<PathBuf>,
    /// None when an earlier step failed.
    pub sample: Option<LockstepReport>,
}

/// Which check failed first, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Failure {
    Constants,
    Clock { clock: u64, port: String },
    Sample { sample: u64, field: String },
}

impl VerifyReport {
    /// The first failure (None: the design passed every check).
    pub fn failure(&self) -> Option<Failure> {
        if let Constants::Differs(_) = self.constants {
            return Some(Failure::Constants);
        }
        if let Some(m) = self.clock.as_ref().and_then(|c| c.mismatch.as_ref()) {
            return Some(Failure::Clock {
                clock: m.clock,
                port: m.port.clone(),
            });
        }
        let m = self.sample.as_ref()?.first_mismatch.as_ref()?;
        Some(Failure::Sample {
            sample: m.sample,
            field: m.field.clone(),
        })
    }

    /// The failure as the command reports it (None: passed).
    pub fn failure_message(&self) -> Option<String> {
        if let Constants::Differs(m) = &self.constants {
            return Some(format!("constant storage: {m}"));
        }
        if let Some(m) = self.clock.as_ref().and_then(|c| c.mismatch.as_ref()) {
            let vcd = match &self.clock_vcd {
                Some(p) => format!("  VCD of the clocks before it: {}\n", p.display()),
                None => String::new(),
            };
            return Some(format!("clock-level lock-step: {m}{vcd}"));
        }
        let m = self.sample.as_ref()?.first_mismatch.as_ref()?;
        Some(format!("sample-level lock-step: {m}"))
    }
}

/// Reads every constant word right after a reset clock.
fn check_constants(p: &Prepared) -> Result<Constants> {
    let Some(storage) = &p.storage else {
        return Ok(Constants::Skipped(
            p.skipped.clone().unwrap_or_else(|| "not readable".into()),
        ));
    };
    let mut rtl = p.rtl.instantiate()?;
    rtl.clock(&ClockInputs {
        rst: true,
        ce: true,
        sample: false,
        enable: true,
        adc: vec![0; p.rtl.plan().m],
        coef: Default::default(),
    })?;
    let mut values = vec![0i64; storage.signals().len()];
    rtl.internals_into(&mut values)?;
    Ok(match storage.compare(&values) {
        Some(m) => Constants::Differs(m),
        None => Constants::Equal {
            words: storage.words(),
        },
    })
}

/// Runs the three checks in order on a prepared design, stopping at the first that fails.
pub fn verify_design(p: &Prepared, cfg: &VerifyConfig) -> Result<VerifyReport> {
    let constants = check_constants(p)?;
    let mut report = VerifyReport {
        constants,
        clock: None,
        clock_vcd: None,
        sample: None,
    };
    if report.failure().is_some() {
        return Ok(report);
    }
    let opts = ClockOptions {
        seed: cfg.seed,
        clocks: cfg.clocks,
        images: cfg.images.clone(),
        bank_watch: p.storage.as_ref().and_then(ConstantStorage::bank_watch),
    };
    let clock = lockstep_clock::run_with(&p.rtl, cfg.timing, &opts)?;
    if let (Some(m), Some(dir)) = (&clock.mismatch, &cfg.vcd_dir) {
        report.clock_vcd = Some(lockstep_clock::write_vcd(
            &p.rtl, cfg.timing, &opts, m.clock, dir,
        )?);
    }
    report.clock = Some(clock);
    if report.failure().is_some() {
        return Ok(report);
    }
    let plan = p.rtl.plan();
    let stim = Stimulus {
        seed: cfg.seed,
        m: plan.m,
        adc_min: plan.adc_min,
        adc_max: plan.adc_max,
        closed_loop: cfg.closed_loop.clone(),
    };
    let mut model = p.rtl.model_for_replay();
    let lopts = LockstepOptions {
        vcd_dir: cfg.vcd_dir.clone(),
        progress: cfg.progress.clone(),
        reloads: cfg.reloads.clone(),
        ..Default::default()
    };
    report.sample = Some(lockstep::run_with(
        &p.rtl,
        &mut model,
        &stim,
        cfg.samples,
        &lopts,
    )?);
    Ok(report)
}
