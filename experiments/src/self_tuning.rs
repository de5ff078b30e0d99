//! The self-tuning experiment (issue 23): a table design never retuned, host-retuned and self-tuned (its on-chip estimator and selector) on one disturbance scenario, on the clock-level reference or the RTL compared with it on every clock; the attenuation per segment and the self-tuned run's switching figures.
//!
//! The scenarios (frequency steps, a chirp, the spec's measurement noise) and the switching
//! figures are `avc_estimator`'s ([`avc_estimator::experiment::Scenario`],
//! [`avc_estimator::metrics::figures`]); this module runs them on the hardware's own
//! implementation (`testbench::self_tuned`) instead of the estimator crate's model of it.

use crate::error::Result;
use crate::frequency_steps::WINDOW_S;
use avc_design::workpiece;
use avc_design::Spec;
pub use avc_estimator::experiment::Scenario;
use avc_estimator::experiment::{Noise, Trace};
use avc_estimator::Family;
use avc_flow::{Context, Flow, Hdl};
use serde::{Deserialize, Serialize};
use testbench::protocol::Timing;
use testbench::self_tuned::{self, Control, Engine, SelfTunedRun, SelfTunedSample};

/// Who picks the member in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Controller {
    /// The reset member (the spec's own design) throughout.
    Never,
    /// The host loads the member nearest the scheduled frequency `delay_ms` after each step.
    Host,
    /// `auto_tune` high: the hardware's estimator and selector.
    SelfTuned,
}

impl Controller {
    pub const ALL: [Controller; 3] = [Controller::Never, Controller::Host, Controller::SelfTuned];

    pub fn label(self) -> &'static str {
        match self {
            Controller::Never => "never retuned",
            Controller::Host => "host-retuned",
            Controller::SelfTuned => "self-tuned",
        }
    }
}

/// Which implementation runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EngineKind {
    /// The clock-level reference (the fixed-point model with the port timing).
    Model,
    /// The generated Verilog under Verilator and the reference, every output compared on every
    /// clock (a difference is an error).
    RtlAndModel,
}

/// What one run of the experiment needs.
pub struct Inputs<'a> {
    /// A spec with `hardware.coefficient_bank = "table"` and a `[family]`.
    pub spec: &'a Spec,
    pub scenario: &'a Scenario,
    pub controllers: &'a [Controller],
    /// The host's delay after each step (ms).
    pub delay_ms: f64,
    pub engine: EngineKind,
    /// The measurement noise's seed (the same for every controller).
    pub seed: u64,
}

/// One segment of a stepped scenario: the attenuation of each controller that ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentRow {
    pub hz: f64,
    pub start_s: f64,
    pub end_s: f64,
    /// The attenuation window (the segment's last 2 s, its second half when shorter than 4 s).
    pub window_s: f64,
    pub amplitude_off_mm: f64,
    /// `100 (1 - A_on / A_off)` of output 0 over the window, per controller (None: not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub never_pct: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host_pct: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_tuned_pct: Option<f64>,
    /// The self-tuned run's member at the segment's end (Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_tuned_member_hz: Option<f64>,
}

/// The self-tuned run's switching figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Switching {
    /// Per step (the first being the start-up from the reset member): ms from the step to the
    /// first sample with the member nearest the new frequency active (None: not within the
    /// segment: "never" in JSON). Empty for a chirp.
    #[serde(with = "ms_or_never")]
    pub to_right_ms: Vec<Option<f64>>,
    /// Member changes within each step's segment.
    pub changes_per_step: Vec<usize>,
    pub changes: usize,
    /// Changes later than 1 s after a step (0 for a chirp: not measured).
    pub steady_changes: usize,
    /// |estimate - disturbance frequency| from 1 s after each step (a chirp: after its first
    /// second), mean and max (Hz); None without any estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_mean_hz: Option<f64>,
    pub error_max_hz: f64,
    /// Settled samples without an estimate.
    pub invalid_settled: usize,
    /// Share (%) of the samples after the first second with the active member within one family
    /// step of the disturbance frequency.
    pub tracking_pct: f64,
}

/// Decimated traces of the self-tuned run for the plots (one point per `every` samples).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TunedTrace {
    pub every: usize,
    pub sample_rate_hz: f64,
    pub disturbance_hz: Vec<f64>,
    /// The active member's frequency (Hz).
    pub member_hz: Vec<f64>,
    /// The estimate (Hz); None before the first.
    pub estimate_hz: Vec<Option<f64>>,
}

/// Everything one scenario measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioResult {
    pub scenario: String,
    pub amplitude_v: f64,
    /// The measurement noise's standard deviation (mm; 0: none).
    pub noise_mm: f64,
    pub engine: EngineKind,
    pub samples: usize,
    /// Clocks the RTL and the reference were compared on (0 on the model alone).
    pub clocks_compared: u64,
    pub delay_ms: f64,
    pub controllers: Vec<Controller>,
    /// Per step segment (empty for a chirp).
    pub segments: Vec<SegmentRow>,
    /// None when the self-tuned controller did not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switching: Option<Switching>,
    /// Samples in which the state guard clamped an observer state write (`state_clamps`),
    /// summed over the scenario's runs, one per controller (None: the hardware has no guard).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_clamped: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace: Option<TunedTrace>,
}

/// The built table design: the flow, its timing, and the RTL when the engine needs it.
pub struct TableDesign {
    pub flow: Flow,
    pub timing: Timing,
    pub table: avc_plan::table::TablePlan,
    pub rtl: Option<testbench::rtl::RtlDesign>,
}

impl TableDesign {
    /// Designs, plans and generates `spec` (a table design); builds the Verilog under Verilator
    /// when `rtl`.
    pub fn new(spec: &Spec, rtl: bool) -> Result<TableDesign> {
        let flow = Flow::new(spec.clone())?;
        let table = testbench::rtl::table_of(&flow.generated).with_context(|| {
            format!(
                "spec {}: the self-tuning experiment needs hardware.coefficient_bank = \"table\" with a [family]",
                spec.name
            )
        })?;
        if table.tuning.is_none() {
            avc_flow::bail!(
                "spec {}: the table has no estimator (a family of one member, or of several frequencies per member): nothing self-tunes",
                spec.name
            );
        }
        let timing = Timing::of_generated(&flow.generated, &flow.plan);
        let rtl = if rtl {
            let scratch =
                std::env::temp_dir().join(format!("avc-hdl-self-tuning-{}", std::process::id()));
            Some(flow.rtl(Hdl::Verilog, None, &scratch)?)
        } else {
            None
        };
        Ok(TableDesign {
            flow,
            timing,
            table,
            rtl,
        })
    }

    fn member_of(&self, hz: f64) -> u32 {
        let mut best = 0;
        for (i, m) in self.table.members.iter().enumerate() {
            let d = |m: &avc_plan::table::TableMember| (m.frequencies_hz[0] - hz).abs();
            if d(m) < d(&self.table.members[best]) {
                best = i;
            }
        }
        best as u32
    }

    fn member_hz(&self, member: u32) -> Option<f64> {
        self.table
            .members
            .get(member as usize)
            .map(|m| m.frequencies_hz[0])
    }
}

/// The scenario's spec: `spec` with the scenario's schedule.
fn scheduled(spec: &Spec, scenario: &Scenario) -> Spec {
    let mut s = spec.clone();
    s.workpiece.frequency_schedule = scenario.schedule.clone();
    s
}

fn run_one(
    design: &TableDesign,
    inputs: &Inputs,
    spec: &Spec,
    controller: Controller,
    samples: usize,
) -> Result<Vec<SelfTunedSample>> {
    let sc = inputs.scenario;
    let rate = workpiece::sample_rate_hz(spec);
    let delay = (inputs.delay_ms * 1e-3 * rate).round() as u64;
    let control = match controller {
        Controller::Never => Control::Never,
        Controller::SelfTuned => Control::SelfTuned,
        Controller::Host => Control::Host(
            sc.schedule
                .iter()
                .map(|&[t, hz]| ((t * rate).round() as u64 + delay, design.member_of(hz)))
                .collect(),
        ),
    };
    let mut noise = Noise::new(inputs.seed);
    let sigma = sc.noise_mm;
    let mut noise_mm = || {
        if sigma > 0.0 {
            sigma * noise.gaussian()
        } else {
            0.0
        }
    };
    let run = SelfTunedRun {
        spec,
        timing: design.timing,
        amplitude: sc.amplitude,
        samples,
        control,
        noise_mm: &mut noise_mm,
    };
    let what = format!("the {} run of {}", controller.label(), sc.name);
    Ok(match (inputs.engine, &design.rtl) {
        (EngineKind::Model, _) => {
            self_tuned::run_model(&design.flow.plan, &design.table, run).context(what)?
        }
        (EngineKind::RtlAndModel, Some(rtl)) => {
            match self_tuned::run(rtl, Engine::Both(rtl), run) {
                // A port that differs between the RTL and the reference (exit code 3).
                Err(testbench::TbError::Behaviour(m)) => {
                    return Err(avc_flow::FlowError::Mismatch(format!("{what}: {m}")).into())
                }
                r => r.context(what)?,
            }
        }
        (EngineKind::RtlAndModel, None) => {
            avc_flow::bail!("{what}: the RTL was not built")
        }
    })
}

/// Runs the scenario with each of `inputs.controllers` on `design`.
pub fn run(design: &TableDesign, inputs: &Inputs) -> Result<ScenarioResult> {
    let sc = inputs.scenario;
    let spec = scheduled(inputs.spec, sc);
    let rate = workpiece::sample_rate_hz(&spec);
    let samples = (sc.seconds * rate).round() as usize;
    if samples < 2 || sc.schedule.first().map(|s| s[0]) != Some(0.0) {
        avc_flow::bail!(
            "scenario {}: needs a schedule from 0 s and at least 2 samples",
            sc.name
        );
    }
    let mut runs = Vec::new();
    for &c in inputs.controllers {
        runs.push((c, run_one(design, inputs, &spec, c, samples)?));
    }
    // The open loop for the attenuation (a chirp has no segments to measure).
    let segments = if sc.steps_s.is_empty() {
        Vec::new()
    } else {
        let off = workpiece::run(&spec, sc.amplitude, samples, None)?;
        segments(design, sc, rate, samples, &off.y, &runs)?
    };
    let family = Family::of_spec(inputs.spec).map_err(|e| avc_flow::err!("{e}"))?;
    let tuned = runs.iter().find(|(c, _)| *c == Controller::SelfTuned);
    let switching = tuned.map(|(_, r)| switching(&trace_of(r), sc, &family));
    let trace = tuned.map(|(_, r)| decimated(design, r, rate));
    let clocks_per = design.timing.clocks_per_sample
        + 2 * fixed_model::bank::layout(&design.flow.plan)
            .iter()
            .map(|w| w.parts as u64)
            .sum::<u64>()
        + 8;
    Ok(ScenarioResult {
        scenario: sc.name.clone(),
        amplitude_v: sc.amplitude,
        noise_mm: sc.noise_mm,
        engine: inputs.engine,
        samples,
        clocks_compared: match inputs.engine {
            EngineKind::Model => 0,
            EngineKind::RtlAndModel => clocks_per * samples as u64 * runs.len() as u64,
        },
        delay_ms: inputs.delay_ms,
        controllers: inputs.controllers.to_vec(),
        segments,
        switching,
        state_clamped: Some(
            runs.iter()
                .map(|(_, r)| r.last().map_or(0, |s| u64::from(s.state_clamps)))
                .sum(),
        ),
        trace,
    })
}

/// The attenuation window of a segment `[start, end)`: the last 2 s, or its second half when
/// shorter than 4 s (as the frequency-step experiment measures).
pub fn window_of(start: usize, end: usize, rate: f64) -> usize {
    ((WINDOW_S * rate).round() as usize)
        .min((end - start) / 2)
        .max(1)
}

fn segments(
    design: &TableDesign,
    sc: &Scenario,
    rate: f64,
    samples: usize,
    off: &[Vec<f64>],
    runs: &[(Controller, Vec<SelfTunedSample>)],
) -> Result<Vec<SegmentRow>> {
    let starts: Vec<usize> = sc
        .steps_s
        .iter()
        .map(|t| (t * rate).round() as usize)
        .collect();
    let ys: Vec<(Controller, Vec<Vec<f64>>)> = runs
        .iter()
        .map(|(c, r)| (*c, r.iter().map(|s| s.y_mm.clone()).collect()))
        .collect();
    let mut rows = Vec::new();
    for (i, &start) in starts.iter().enumerate() {
        if start >= samples {
            break;
        }
        let end = starts.get(i + 1).map_or(samples, |&k| k.min(samples));
        let window = window_of(start, end, rate);
        let pct = |c: Controller| {
            ys.iter()
                .find(|(k, _)| *k == c)
                .map(|(_, y)| 100.0 * workpiece::attenuation_of(&off[..end], &y[..end], 0, window))
        };
        let row = SegmentRow {
            hz: sc
                .schedule
                .iter()
                .rev()
                .find(|s| (s[0] * rate).round() as usize <= start)
                .map_or(0.0, |s| s[1]),
            start_s: start as f64 / rate,
            end_s: end as f64 / rate,
            window_s: window as f64 / rate,
            amplitude_off_mm: workpiece::amplitude(&off[..end], 0, window),
            never_pct: pct(Controller::Never),
            host_pct: pct(Controller::Host),
            self_tuned_pct: pct(Controller::SelfTuned),
            self_tuned_member_hz: runs
                .iter()
                .find(|(c, _)| *c == Controller::SelfTuned)
                .and_then(|(_, r)| design.member_hz(r[end - 1].member_active)),
        };
        let figures = [
            Some(row.amplitude_off_mm),
            row.never_pct,
            row.host_pct,
            row.self_tuned_pct,
        ];
        if figures.iter().flatten().any(|v| !v.is_finite()) {
            avc_flow::bail!(
                "scenario {}, segment {}: an attenuation is not finite",
                sc.name,
                i + 1
            );
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The run as the estimator crate's trace (member indices are the table's, ascending as the
/// family's).
fn trace_of(r: &[SelfTunedSample]) -> Trace {
    Trace {
        true_hz: r.iter().map(|s| s.disturbance_hz.unwrap_or(0.0)).collect(),
        estimate_hz: r.iter().map(|s| s.estimate_hz).collect(),
        active: r.iter().map(|s| s.member_active as usize).collect(),
        max_input: 0,
        y: r.iter().map(|s| s.y_mm.clone()).collect(),
    }
}

fn switching(trace: &Trace, sc: &Scenario, family: &Family) -> Switching {
    let f = avc_estimator::metrics::figures(trace, sc, family);
    Switching {
        to_right_ms: f.to_right_ms,
        changes_per_step: f.changes_per_step,
        changes: f.changes,
        steady_changes: f.steady_changes,
        error_mean_hz: Some(f.error_mean_hz).filter(|v| v.is_finite()),
        error_max_hz: f.error_max_hz,
        invalid_settled: f.invalid_settled,
        tracking_pct: 100.0 * f.tracking,
    }
}

/// One point per 10 ms.
fn decimated(design: &TableDesign, r: &[SelfTunedSample], rate: f64) -> TunedTrace {
    let every = ((rate / 100.0).round() as usize).max(1);
    let pick = r.iter().step_by(every);
    TunedTrace {
        every,
        sample_rate_hz: rate,
        disturbance_hz: pick
            .clone()
            .map(|s| s.disturbance_hz.unwrap_or(0.0))
            .collect(),
        member_hz: pick
            .clone()
            .map(|s| design.member_hz(s.member_active).unwrap_or(f64::NAN))
            .map(|v| if v.is_finite() { v } else { 0.0 })
            .collect(),
        estimate_hz: pick.map(|s| s.estimate_hz).collect(),
    }
}

/// The longest chirp (s, each way): its schedule holds a step every 10 ms.
pub const MAX_CHIRP_S: f64 = 600.0;

/// The spec's own `workpiece.frequency_schedule` as a stepped scenario, the last segment
/// `last_s` long; `noise`: the spec's measurement noise added.
pub fn schedule_scenario(spec: &Spec, amplitude: f64, noise: bool, last_s: f64) -> Scenario {
    let schedule = spec.workpiece.frequency_schedule.clone();
    let last = schedule.last().map_or(0.0, |s| s[0]);
    Scenario {
        name: format!(
            "the spec's schedule, {amplitude} V{}",
            if noise { ", noise" } else { "" }
        ),
        steps_s: schedule.iter().map(|s| s[0]).collect(),
        schedule,
        seconds: last + last_s,
        amplitude,
        noise_mm: if noise { noise_mm(spec) } else { 0.0 },
    }
}

/// A linear chirp from `from` to `to` Hz over `seconds` and back (a step every 10 ms).
pub fn chirp_scenario(
    spec: &Spec,
    [from, to, seconds]: [f64; 3],
    amplitude: f64,
    noise: bool,
) -> Scenario {
    let noise_mm = if noise { noise_mm(spec) } else { 0.0 };
    avc_estimator::experiment::chirp(from, to, seconds, amplitude, noise_mm)
}

/// The spec's measurement noise (mm rms): `design.observer_measurement_noise` V as white
/// samples of variance V / Ts.
pub fn noise_mm(spec: &Spec) -> f64 {
    avc_estimator::experiment::spec_noise_mm(spec)
}

/// `Vec<Option<f64>>` as numbers and the word "never" (JSON holds no null).
mod ms_or_never {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    enum Word {
        #[serde(rename = "never")]
        Never,
    }

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Entry {
        Ms(f64),
        Never(Word),
    }

    pub fn serialize<S: Serializer>(v: &[Option<f64>], s: S) -> Result<S::Ok, S::Error> {
        let e: Vec<Entry> = v
            .iter()
            .map(|m| m.map_or(Entry::Never(Word::Never), Entry::Ms))
            .collect();
        e.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Option<f64>>, D::Error> {
        let e: Vec<Entry> = Vec::deserialize(d)?;
        Ok(e.into_iter()
            .map(|x| match x {
                Entry::Ms(v) => Some(v),
                Entry::Never(_) => None,
            })
            .collect())
    }
}
