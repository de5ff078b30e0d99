//! The simulated workpiece: the plant integrated exactly per sample, and the closed-loop runner.

use crate::controller::Controller;
use crate::design::exosystem;
use crate::error::Result;
use crate::linalg::{exosystem_discretise, zoh, Mat};
use crate::spec::{matrix, Spec, MAX_VOLTS};
use nalgebra::DVector;
use serde::Serialize;

/// Truth model: x[k+1] = Ad x + Bd u + Pd xi, xi[k+1] = S xi, y = C x + Q xi (+ offsets).
///
/// With `workpiece.frequency_schedule`, (Pd, S) are those of the segment's frequency from the
/// segment's first sample on; xi is kept across a step (its coordinates are the same for every
/// frequency), so the disturbance stays continuous in amplitude and phase.
pub struct Workpiece {
    ad: Mat,
    bd: Mat,
    pd: Mat,
    s: Mat,
    /// The schedule's segments: (first sample, frequency in Hz, Pd, S); empty without a schedule.
    segments: Vec<Segment>,
    /// The index in `segments` of the segment whose (Pd, S) are loaded.
    segment: Option<usize>,
    c: Mat,
    q: Mat,
    x: DVector<f64>,
    xi: DVector<f64>,
    clicks: Vec<(u64, DVector<f64>)>,
    offsets: Vec<(u64, DVector<f64>)>,
    offset: DVector<f64>,
    k: u64,
}

impl Workpiece {
    /// Builds the truth model from the spec (its own A, B if the spec gives a mismatch).
    pub fn new(spec: &Spec, amplitude: f64) -> Result<Workpiece> {
        let plant = spec.plant()?;
        let (a, b) = match &spec.workpiece.mismatch {
            Some(mm) => (
                matrix(
                    "workpiece.mismatch.A",
                    &mm.A,
                    Some(plant.n()),
                    Some(plant.n()),
                )?,
                matrix(
                    "workpiece.mismatch.B",
                    &mm.B,
                    Some(plant.n()),
                    Some(plant.m()),
                )?,
            ),
            None => (plant.A.clone(), plant.B.clone()),
        };
        let ts = spec.law.sample_period;
        let omega = exosystem(spec);
        let (ad, bd) = zoh(&a, &b, ts);
        let (_, pd, s) = exosystem_discretise(&a, &plant.P, &omega, ts);
        let sample_s = ts * spec.plant.time_unit_s;
        let at = |t: f64| (t / sample_s).round().max(0.0) as u64;
        let segments: Vec<Segment> = spec
            .workpiece
            .frequency_schedule
            .iter()
            .map(|&[t, hz]| {
                let omega = exosystem(&spec.with_frequencies(&[hz]));
                let (_, pd, s) = exosystem_discretise(&a, &plant.P, &omega, ts);
                Segment {
                    start: at(t),
                    hz,
                    pd,
                    s,
                }
            })
            .collect();
        let (pd, s, segment) = match segments.first() {
            Some(first) if first.start == 0 => (first.pd.clone(), first.s.clone(), Some(0)),
            _ => (pd, s, None),
        };
        let mut xi = DVector::zeros(spec.r());
        xi[0] = amplitude;
        Ok(Workpiece {
            ad,
            bd,
            pd,
            s,
            segments,
            segment,
            c: plant.C.clone(),
            q: plant.Q.clone(),
            x: DVector::zeros(plant.n()),
            xi,
            clicks: spec
                .workpiece
                .clicks
                .iter()
                .map(|c| (at(c.at_s), DVector::from_vec(c.state.clone())))
                .collect(),
            offsets: spec
                .workpiece
                .offsets
                .iter()
                .map(|o| (at(o.at_s), DVector::from_vec(o.mm.clone())))
                .collect(),
            offset: DVector::zeros(plant.m()),
            k: 0,
        })
    }

    /// The measured displacement now (mm).
    pub fn output(&mut self) -> Vec<f64> {
        for (k, kick) in &self.clicks {
            if *k == self.k {
                self.x += kick;
            }
        }
        for (k, o) in &self.offsets {
            if *k == self.k {
                self.offset += o;
            }
        }
        let y = &self.c * &self.x + &self.q * &self.xi + &self.offset;
        y.iter().copied().collect()
    }

    /// The schedule's segment active at sample `k`: its index and frequency (Hz); None without
    /// a schedule.
    pub fn segment_at(&self, k: u64) -> Option<(usize, f64)> {
        let i = self
            .segments
            .partition_point(|s| s.start <= k)
            .checked_sub(1)?;
        Some((i, self.segments[i].hz))
    }

    /// The schedule's segments as (first sample, frequency in Hz); empty without a schedule.
    pub fn segment_starts(&self) -> Vec<(u64, f64)> {
        self.segments.iter().map(|s| (s.start, s.hz)).collect()
    }

    /// Advances one sample with u held (ZOH).
    pub fn advance(&mut self, u: &[f64]) {
        if let Some((i, _)) = self.segment_at(self.k) {
            if self.segment != Some(i) {
                self.segment = Some(i);
                self.pd = self.segments[i].pd.clone();
                self.s = self.segments[i].s.clone();
            }
        }
        let u = DVector::from_column_slice(u);
        self.x = &self.ad * &self.x + &self.bd * u + &self.pd * &self.xi;
        self.xi = &self.s * &self.xi;
        self.k += 1;
    }
}

/// One segment of the frequency schedule, discretised.
struct Segment {
    start: u64,
    hz: f64,
    pd: Mat,
    s: Mat,
}

/// Traces and figures of one closed-loop run.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    pub y: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
    pub phi1: f64,
    pub phi2: f64,
    pub max_abs_u: f64,
}

/// The most samples one run records (3600 s at 1 kHz fit; the traces take about 112 bytes a
/// sample at m = 1, so this caps a run near 450 MB). Checked before anything is allocated.
pub const MAX_RUN_SAMPLES: usize = 4_000_000;

/// Runs `samples` samples; with `controller` None the loop is open (u = 0).
pub fn run(
    spec: &Spec,
    amplitude: f64,
    samples: usize,
    mut controller: Option<&mut dyn Controller>,
) -> Result<Run> {
    if samples > MAX_RUN_SAMPLES {
        let rate = sample_rate_hz(spec);
        return Err(crate::DesignError::TooMuchWork {
            what: "the simulation".into(),
            need: format!(
                "{samples} samples ({} s at {})",
                crate::spec::num_text(samples as f64 / rate),
                crate::spec::hertz_text(rate)
            ),
            limit: format!("{MAX_RUN_SAMPLES} samples"),
            hint: "simulate fewer seconds or sample slower (law.sample_period is in units of plant.time_unit_s)".into(),
        });
    }
    if !(amplitude.is_finite() && (0.0..=MAX_VOLTS).contains(&amplitude)) {
        return Err(crate::DesignError::Field {
            field: "workpiece.amplitude".into(),
            reason: format!("the disturbance amplitude must be a finite number in [0, {MAX_VOLTS:e}] V, got {amplitude}"),
        });
    }
    let mut wp = Workpiece::new(spec, amplitude)?;
    let m = spec.plant()?.m();
    let mut ys = Vec::with_capacity(samples);
    let mut us = Vec::with_capacity(samples);
    let (mut phi1, mut phi2, mut max_abs_u) = (1.0, 1.0, 0.0f64);
    // Far outside what the ADC can see: the simulated plant has diverged.
    let full_scale_mm = spec.io.adc_lsb_mm() * 2f64.powi(spec.io.adc_bits as i32 - 1);
    let diverged_mm = 1e3 * full_scale_mm;
    for _ in 0..samples {
        let y = wp.output();
        if let Some(v) = y
            .iter()
            .find(|v| !(v.is_finite() && v.abs() <= diverged_mm))
        {
            let who = match controller.as_deref() {
                Some(c) => format!("with the {} controller", c.label()),
                None => "with the controller off".into(),
            };
            return Err(crate::DesignError::Simulation(format!(
                "the simulated workpiece diverges {who}: y = {v:e} mm at sample {} (1000 x the ADC's full scale of {full_scale_mm} mm); the plant (with workpiece.mismatch, if given) is unstable in this loop, so no attenuation or comparison can be made",
                ys.len()
            )));
        }
        let u = match controller.as_deref_mut() {
            Some(c) => {
                let u = c.step(&y);
                if let Some(fault) = c.fault() {
                    return Err(crate::DesignError::Simulation(format!(
                        "{} controller at sample {}: {fault}",
                        c.label(),
                        ys.len()
                    )));
                }
                let st = c.status();
                phi1 = st.phi1;
                phi2 = st.phi2;
                u
            }
            None => vec![0.0; m],
        };
        max_abs_u = u.iter().fold(max_abs_u, |a, v| a.max(v.abs()));
        wp.advance(&u);
        ys.push(y);
        us.push(u);
    }
    Ok(Run {
        y: ys,
        u: us,
        phi1,
        phi2,
        max_abs_u,
    })
}

/// sqrt(2) times the standard deviation of output `channel` over the last `window` samples.
pub fn amplitude(y: &[Vec<f64>], channel: usize, window: usize) -> f64 {
    let tail = &y[y.len().saturating_sub(window)..];
    let n = tail.len() as f64;
    let mean = tail.iter().map(|v| v[channel]).sum::<f64>() / n;
    let var = tail
        .iter()
        .map(|v| (v[channel] - mean).powi(2))
        .sum::<f64>()
        / n;
    (2.0 * var).sqrt()
}

/// Attenuation rate 1 - A_on / A_off over the window.
/// 0 when there is nothing to attenuate (no disturbance), so no NaN reaches a report.
pub fn attenuation(off: &Run, on: &Run, channel: usize, window: usize) -> f64 {
    attenuation_of(&off.y, &on.y, channel, window)
}

/// [`attenuation`] over the last `window` samples of two output traces (e.g. the same prefix
/// `y[..end]` of both runs, for one segment of a schedule).
pub fn attenuation_of(off: &[Vec<f64>], on: &[Vec<f64>], channel: usize, window: usize) -> f64 {
    let a_off = amplitude(off, channel, window);
    if a_off.is_nan() || a_off <= 0.0 {
        return 0.0;
    }
    1.0 - amplitude(on, channel, window) / a_off
}

/// Samples per second of simulated time.
pub fn sample_rate_hz(spec: &Spec) -> f64 {
    1.0 / (spec.law.sample_period * spec.plant.time_unit_s)
}
