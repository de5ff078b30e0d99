//! The closed-loop self-tuned run for experiments: the table design against the simulated workpiece, on the clock-level reference (the fixed-point model), the RTL under Verilator, or both compared on every clock; one typed record per sample.
//!
//! Each sample is one accepted strobe followed by enough enabled clocks for everything the
//! strobe starts to finish (the sample's `busy`, a member load, the `coef_id` walk); the
//! hardware then idles until the next strobe, and idle clocks change nothing, so the run is
//! exactly the hardware's at any sample period of at least that many clocks (at 1 kHz and
//! 40 MHz: 40,000). The host controls the table as [`Control`] says.

use crate::error::{Result, TbError};
use crate::protocol::{ClockInputs, ClockOutputs, CoefPort, ProtocolRef, Timing};
use crate::rtl::RtlDesign;
use avc_design::workpiece::Workpiece;
use avc_design::Spec;

/// Who picks the member.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Control {
    /// The reset member throughout.
    Never,
    /// The host: `member_load` of member `m` before sample `k`, for each `(k, m)`.
    Host(Vec<(u64, u32)>),
    /// `auto_tune` high from the first sample on.
    SelfTuned,
}

/// Which implementation runs.
#[derive(Clone, Copy)]
pub enum Engine<'a> {
    /// The clock-level reference (the fixed-point model with the port timing).
    Model,
    /// The RTL under Verilator.
    Rtl(&'a RtlDesign),
    /// Both, every output port compared on every clock (a difference is an error).
    Both(&'a RtlDesign),
}

/// One sample of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SelfTunedSample {
    /// Displacement of the workpiece before the sample (mm, noise-free), per channel.
    pub y_mm: Vec<f64>,
    pub adc_codes: Vec<i64>,
    /// The DAC codes shown at the sample's strobe (the controller's output applied to it).
    pub dac_codes: Vec<i64>,
    /// The disturbance frequency of the schedule at this sample (None without a schedule).
    pub disturbance_hz: Option<f64>,
    /// `member_active` after the sample's clocks (the member count: a host-written set).
    pub member_active: u32,
    /// `frequency_estimate` (0: none yet) and the frequency it stands for.
    pub frequency_estimate: u16,
    pub estimate_hz: Option<f64>,
    /// `state_clamps` after the sample's clocks: samples since the run's reset in which the
    /// state guard clamped an observer state write.
    pub state_clamps: u32,
}

/// What a run needs besides the engine.
pub struct SelfTunedRun<'a> {
    pub spec: &'a Spec,
    pub timing: Timing,
    /// Disturbance amplitude (V) and length (samples).
    pub amplitude: f64,
    pub samples: usize,
    pub control: Control,
    /// Measurement noise added to y before the ADC (mm), one value per sample.
    pub noise_mm: &'a mut dyn FnMut() -> f64,
}

fn table_outputs(o: &ClockOutputs) -> Result<(u32, u16)> {
    let t = o
        .bank
        .and_then(|b| b.table)
        .ok_or_else(|| TbError::Behaviour("the design has no coefficient table".into()))?;
    Ok((t.member_active, t.frequency_estimate.unwrap_or(0)))
}

/// Runs the closed loop; `design` is the built table design (its plan, io and table).
pub fn run(design: &RtlDesign, engine: Engine, run: SelfTunedRun) -> Result<Vec<SelfTunedSample>> {
    let table = design
        .table()
        .ok_or_else(|| TbError::Behaviour("the design has no coefficient table".into()))?;
    run_on(design.plan(), table, engine, run)
}

/// As [`run`] on the clock-level reference alone, from the hardware's plan and table (no
/// Verilator build needed).
pub fn run_model(
    plan: &avc_plan::Plan,
    table: &avc_plan::table::TablePlan,
    run: SelfTunedRun,
) -> Result<Vec<SelfTunedSample>> {
    run_on(plan, table, Engine::Model, run)
}

fn run_on(
    plan: &avc_plan::Plan,
    table: &avc_plan::table::TablePlan,
    engine: Engine,
    run: SelfTunedRun,
) -> Result<Vec<SelfTunedSample>> {
    let half_periods = table.tuning.as_ref().map(|t| t.half_periods);
    let fs = avc_design::workpiece::sample_rate_hz(run.spec);
    let addresses = fixed_model::bank::layout(plan)
        .iter()
        .map(|w| w.parts)
        .sum::<u32>() as u64;
    let clocks = run.timing.clocks_per_sample + 2 * addresses + 8;
    let mut reference = match engine {
        Engine::Model | Engine::Both(_) => Some(ProtocolRef::with_table(
            fixed_model::FixedModel::new(plan, &run.spec.io),
            run.timing,
            Some(table),
        )?),
        Engine::Rtl(_) => None,
    };
    let mut rtl = match engine {
        Engine::Rtl(d) | Engine::Both(d) => Some(d.instantiate()?),
        Engine::Model => None,
    };
    let mut wp =
        Workpiece::new(run.spec, run.amplitude).map_err(|e| TbError::Model(e.to_string()))?;
    let io = &run.spec.io;
    let m = plan.m;
    let mut seen = ClockOutputs {
        busy: false,
        dac_valid: false,
        dac: vec![0; m],
        phi1: 0,
        phi2: 0,
        in_si: false,
        h_saturated: vec![false; m],
        f_saturated: vec![false; m],
        overrun: false,
        bank: None,
    };
    let auto = run.control == Control::SelfTuned;
    let host: &[(u64, u32)] = match &run.control {
        Control::Host(v) => v,
        _ => &[],
    };
    let mut out = Vec::with_capacity(run.samples);
    let mut k_clock = 0u64;
    for k in 0..run.samples as u64 {
        let y = wp.output();
        let noisy: Vec<f64> = y.iter().map(|v| v + (run.noise_mm)()).collect();
        let adc = io.adc_codes_of_mm(&noisy);
        let load = host
            .iter()
            .find(|(at, _)| *at == k)
            .map(|&(_, member)| member);
        let mut dac = vec![run.timing.dac_offset_code; m];
        for c in 0..clocks {
            let first = c == 0;
            let inp = ClockInputs {
                rst: k == 0 && first,
                ce: true,
                sample: c == 1,
                enable: true,
                adc: adc.clone(),
                coef: CoefPort {
                    member_select: load.unwrap_or(0),
                    member_load: first && load.is_some() && k > 0,
                    auto_tune: auto,
                    ..CoefPort::default()
                },
            };
            if let Some(r) = &mut reference {
                r.clock(&inp)?;
            }
            if let Some(p) = &mut rtl {
                p.clock(&inp)?;
                p.clock_outputs_into(&mut seen)?;
                if let Some(r) = &reference {
                    if let Some((port, a, b)) =
                        crate::lockstep_clock::first_difference(&seen, r.outputs())
                    {
                        return Err(TbError::Behaviour(format!(
                            "self-tuned run, sample {k}, clock {k_clock}: port `{port}` is {a} in the RTL, {b} in the reference"
                        )));
                    }
                }
            }
            k_clock += 1;
            let o = reference.as_ref().map_or(&seen, |r| r.outputs());
            if o.dac_valid {
                dac.clone_from(&o.dac);
            }
        }
        let o = reference.as_ref().map_or(&seen, |r| r.outputs());
        let (member, est) = table_outputs(o)?;
        let state_clamps = o.bank.map_or(0, |b| b.state_clamps);
        out.push(SelfTunedSample {
            y_mm: y.clone(),
            adc_codes: adc,
            disturbance_hz: wp.segment_at(k).map(|s| s.1),
            member_active: member,
            frequency_estimate: est,
            state_clamps,
            dac_codes: dac.clone(),
            estimate_hz: half_periods
                .filter(|_| est > 0)
                .map(|h| h as f64 * fs / (2.0 * est as f64)),
        });
        let u: Vec<f64> = dac.iter().map(|&d| io.u_of_dac_code(d)).collect();
        wp.advance(&u);
    }
    Ok(out)
}
