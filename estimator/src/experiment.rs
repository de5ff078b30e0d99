//! The closed-loop comparison: the fixed-point model self-tuned by each estimator against the simulated workpiece, and the figures of each run.
//!
//! Not part of the datapath: the workpiece, the noise and the figures are floating point; the
//! model, the estimators and the selector are the integer state machines of this crate. The
//! selector's active member is loaded into the model at the next sample boundary, as the
//! hardware's table bank will (the model keeps its state across the load).

use crate::error::Result;
use crate::family::Family;
use crate::phase::{PhaseEstimator, PhaseKind};
use crate::prefilter::Prefilter;
use crate::selector::{Selector, SelectorTable};
use crate::zero_crossing::ZeroCrossing;
use avc_design::workpiece::Workpiece;
use avc_design::Spec;
use avc_plan::{FamilyPlan, Plan};
use fixed_model::FixedModel;

/// An estimator and the signal it reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// (a) zero crossings of the exosystem estimate `xhat[n]`.
    ZeroCrossingXi,
    /// (a) zero crossings of the ADC code y.
    ZeroCrossingY,
    /// (b) cross and dot products of the exosystem pair.
    CrossDotXi,
    /// (c) the second difference of the exosystem pair.
    SecondDifferenceXi,
    /// (c) the second difference of y alone.
    SecondDifferenceY,
}

impl Kind {
    pub const ALL: [Kind; 5] = [
        Kind::ZeroCrossingXi,
        Kind::ZeroCrossingY,
        Kind::CrossDotXi,
        Kind::SecondDifferenceXi,
        Kind::SecondDifferenceY,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Kind::ZeroCrossingXi => "(a) zero crossings, xihat",
            Kind::ZeroCrossingY => "(a) zero crossings, y",
            Kind::CrossDotXi => "(b) cross/dot, xihat pair",
            Kind::SecondDifferenceXi => "(c) 2nd difference, xihat pair",
            Kind::SecondDifferenceY => "(c) 2nd difference, y",
        }
    }
}

/// The tuning constants of every estimator and the selector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    pub hysteresis_hz: f64,
    pub settle_samples: u32,
    /// Schmitt thresholds of (a), in input LSB: on the exosystem word and on y (ADC codes).
    pub schmitt_xi: i64,
    pub schmitt_y: i64,
    /// Half periods (a) sums.
    pub halves: usize,
    /// The least averaged power of (b) and (c).
    pub power_gate: i64,
    /// Whether the input goes through the [`Prefilter`].
    pub prefilter: bool,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            hysteresis_hz: 0.15,
            settle_samples: 60,
            schmitt_xi: 256,
            schmitt_y: 16,
            halves: 6,
            power_gate: 1 << 12,
            prefilter: true,
        }
    }
}

/// One estimator of [`Kind`] with its selector table.
pub struct Tracker {
    est: Estimator,
    filters: [Prefilter; 2],
    prefilter: bool,
}

enum Estimator {
    Zc { zc: ZeroCrossing, y: bool },
    Phase { p: PhaseEstimator, y: bool },
}

impl Tracker {
    pub fn new(kind: Kind, family: &Family, t: &Tuning) -> Result<(Tracker, SelectorTable)> {
        let fs = family.sample_rate_hz;
        let (tracker, table) = match kind {
            Kind::ZeroCrossingXi | Kind::ZeroCrossingY => {
                let y = kind == Kind::ZeroCrossingY;
                crate::zero_crossing::check_family(family)?;
                let zc = ZeroCrossing::new(if y { t.schmitt_y } else { t.schmitt_xi }, t.halves)?;
                let table = SelectorTable::new(family, t.hysteresis_hz, t.settle_samples, |g| {
                    zc.key_at(fs, g)
                })?;
                (Estimator::Zc { zc, y }, table)
            }
            _ => {
                let pk = if kind == Kind::CrossDotXi {
                    PhaseKind::CrossDot
                } else {
                    PhaseKind::SecondDifference
                };
                let p = PhaseEstimator::new(pk, family, t.power_gate)?;
                let grid = p.grid();
                let table = SelectorTable::new(family, t.hysteresis_hz, t.settle_samples, |g| {
                    grid.key_at(g)
                })?;
                let y = kind == Kind::SecondDifferenceY;
                (Estimator::Phase { p, y }, table)
            }
        };
        let tracker = Tracker {
            est: tracker,
            filters: [Prefilter::default(); 2],
            prefilter: t.prefilter,
        };
        Ok((tracker, table))
    }

    /// One sample: the selector key and the estimate in Hz (for the figures).
    pub fn step(&mut self, xi: (i64, i64), adc: i64, fs: f64) -> Option<(i64, f64)> {
        let (xi, adc) = if self.prefilter {
            let f = &mut self.filters;
            let y = matches!(
                self.est,
                Estimator::Zc { y: true, .. } | Estimator::Phase { y: true, .. }
            );
            if y {
                (xi, f[0].step(adc))
            } else {
                ((f[0].step(xi.0), f[1].step(xi.1)), adc)
            }
        } else {
            (xi, adc)
        };
        match &mut self.est {
            Estimator::Zc { zc, y } => {
                let x = if *y { adc } else { xi.0 };
                zc.step(x).map(|s| (ZeroCrossing::key(s), zc.hz(fs, s)))
            }
            Estimator::Phase { p, y } => {
                let x = if *y { (adc, 0) } else { xi };
                let grid = p.grid();
                p.step(x).map(|e| (e, grid.estimate_hz(e)))
            }
        }
    }
}

/// One experiment: a frequency schedule (steps, or a chirp as fine steps), an amplitude, noise.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    /// `[time_s, hz]`, first at 0.
    pub schedule: Vec<[f64; 2]>,
    pub seconds: f64,
    pub amplitude: f64,
    /// White measurement noise on y, standard deviation in mm (0: none).
    pub noise_mm: f64,
    /// The schedule's steps that are measured as steps (their start times); a chirp has none.
    pub steps_s: Vec<f64>,
}

/// The steps 18 -> 17 -> 16 -> 15 -> 14 Hz, 10 s each.
pub fn frequency_steps(amplitude: f64, noise_mm: f64) -> Scenario {
    let schedule: Vec<[f64; 2]> = [18.0, 17.0, 16.0, 15.0, 14.0]
        .iter()
        .enumerate()
        .map(|(i, &f)| [10.0 * i as f64, f])
        .collect();
    Scenario {
        name: format!(
            "steps 18->14 Hz, {amplitude} V{}",
            if noise_mm > 0.0 { ", noise" } else { "" }
        ),
        steps_s: schedule.iter().map(|s| s[0]).collect(),
        schedule,
        seconds: 50.0,
        amplitude,
        noise_mm,
    }
}

/// A linear chirp from `from` to `to` Hz over `seconds` and back, as steps every 10 ms.
pub fn chirp(from: f64, to: f64, seconds: f64, amplitude: f64, noise_mm: f64) -> Scenario {
    let dt = 0.01;
    let n = (seconds / dt).round() as usize;
    let mut schedule = Vec::with_capacity(2 * n);
    for k in 0..2 * n {
        let t = k as f64 * dt;
        let x = if k < n {
            t / seconds
        } else {
            2.0 - t / seconds
        };
        schedule.push([t, from + (to - from) * x]);
    }
    Scenario {
        name: format!(
            "chirp {from}->{to}->{from} Hz, {amplitude} V{}",
            if noise_mm > 0.0 { ", noise" } else { "" }
        ),
        schedule,
        seconds: 2.0 * seconds,
        amplitude,
        noise_mm,
        steps_s: Vec::new(),
    }
}

/// The spec's measurement noise: `design.observer_measurement_noise` (the Kalman filter's
/// intensity V, default 1e-4) as white samples of variance V / Ts, in mm.
pub fn spec_noise_mm(spec: &Spec) -> f64 {
    let v = spec
        .design
        .observer_measurement_noise
        .as_ref()
        .and_then(|v| v.first().copied())
        .unwrap_or(1e-4);
    (v / spec.law.sample_period).sqrt()
}

/// A deterministic Gaussian source (splitmix64 and Box-Muller).
pub struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    pub fn new(seed: u64) -> Noise {
        Noise {
            state: seed,
            spare: None,
        }
    }

    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn gaussian(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let a = 2.0 * std::f64::consts::PI * v;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// Per-sample traces of one self-tuned run.
#[derive(Debug, Clone)]
pub struct Trace {
    /// The disturbance frequency of each sample.
    pub true_hz: Vec<f64>,
    /// The estimate (Hz) after each sample, None while invalid.
    pub estimate_hz: Vec<Option<f64>>,
    /// The active member after each sample (index in the family, ascending).
    pub active: Vec<usize>,
    /// The largest |exosystem word| the tap saw before saturation (input LSB).
    pub max_input: i64,
    /// The workpiece's output (mm, without the measurement noise), for the attenuation.
    pub y: Vec<Vec<f64>>,
}

/// The family's members as the self-tuned model loads them: by ascending frequency, each
/// member's plan in the family's formats, and the reset member's index.
pub struct Members {
    pub family: Family,
    pub plans: Vec<Plan>,
    pub reset: usize,
}

impl Members {
    /// Plans the spec's family (every member designed and proven in one set of formats).
    pub fn of_spec(spec: &Spec) -> Result<Members> {
        let family = Family::of_spec(spec)?;
        let fp = avc_plan::family::plan_spec(spec)?;
        Ok(Members::of_plan(&fp, family))
    }

    /// The family plan's member plans in the family's (ascending) order.
    pub fn of_plan(fp: &FamilyPlan, family: Family) -> Members {
        let mut plans = Vec::with_capacity(family.len());
        for f in &family.frequencies_hz {
            let m = fp
                .members
                .iter()
                .find(|m| (m.frequencies_hz[0] - f).abs() < 1e-9)
                .expect("every family frequency has a member plan");
            plans.push(m.plan.clone());
        }
        let reset = family.nearest(fp.members[0].frequencies_hz[0]);
        Members {
            family,
            plans,
            reset,
        }
    }
}

/// Attenuation (%) per step segment of a self-tuned run against the open loop: `100 (1 -
/// A_on / A_off)` of the output over each segment's last 2 s, as `simulate` measures it.
pub fn attenuation_per_segment(
    spec: &Spec,
    scenario: &Scenario,
    trace: &Trace,
) -> Result<Vec<f64>> {
    let mut spec = spec.clone();
    spec.workpiece.frequency_schedule = scenario.schedule.clone();
    let fs = avc_design::workpiece::sample_rate_hz(&spec);
    let off = avc_design::workpiece::run(&spec, scenario.amplitude, trace.y.len(), None)?;
    let window = (2.0 * fs).round() as usize;
    let starts: Vec<usize> = scenario
        .steps_s
        .iter()
        .map(|t| (t * fs).round() as usize)
        .collect();
    Ok((0..starts.len())
        .map(|i| {
            let end = starts.get(i + 1).copied().unwrap_or(trace.y.len());
            100.0 * avc_design::workpiece::attenuation_of(&off.y[..end], &trace.y[..end], 0, window)
        })
        .collect())
}

/// Runs the scenario closed loop: the model self-tuned by `kind`.
pub fn run(
    spec: &Spec,
    members: &Members,
    scenario: &Scenario,
    kind: Kind,
    tuning: &Tuning,
    seed: u64,
) -> Result<Trace> {
    let (plans, reset, family) = (&members.plans, members.reset, &members.family);
    let mut spec = spec.clone();
    spec.workpiece.frequency_schedule = scenario.schedule.clone();
    let fs = family.sample_rate_hz;
    let samples = (scenario.seconds * fs).round() as usize;
    let mut wp = Workpiece::new(&spec, scenario.amplitude)?;
    let mut model = FixedModel::new(&plans[reset], &spec.io);
    let hw = plans[reset].clone();
    let shift = crate::family_exosystem_shift(plans);
    let (mut tracker, table) = Tracker::new(kind, family, tuning)?;
    let mut selector = Selector::new(table, reset);
    let mut noise = Noise::new(seed);
    let io = spec.io.clone();
    let mut trace = Trace {
        true_hz: Vec::with_capacity(samples),
        estimate_hz: Vec::with_capacity(samples),
        active: Vec::with_capacity(samples),
        max_input: 0,
        y: Vec::with_capacity(samples),
    };
    let mut loaded = reset;
    for k in 0..samples {
        let y = wp.output();
        let y_meas = y[0] + scenario.noise_mm * noise.gaussian();
        let adc = io.adc_code_of_mm(y_meas);
        let out = model.step_codes(&[adc], true)?;
        let u = io.u_of_dac_code(out.dac[0]);
        let raw = model.xhat_raw();
        let n = hw.n;
        trace.max_input = trace.max_input.max(
            (raw[n] >> shift)
                .unsigned_abs()
                .max((raw[n + 1] >> shift).unsigned_abs()) as i64,
        );
        let xi = crate::exosystem_pair(&hw, raw, shift);
        let est = tracker.step(xi, adc, fs);
        let active = selector.step(est.map(|e| e.0));
        if active != loaded {
            model.retune(&plans[active])?;
            loaded = active;
        }
        trace
            .true_hz
            .push(wp.segment_at(k as u64).map_or(0.0, |s| s.1));
        trace.estimate_hz.push(est.map(|e| e.1));
        trace.active.push(active);
        trace.y.push(y);
        wp.advance(&[u]);
    }
    Ok(trace)
}
