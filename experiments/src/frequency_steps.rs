//! The frequency-step experiment (`workpiece.frequency_schedule`): the spec's design, the host-retuned family member and the paper's LQR on one stepped disturbance, with the attenuation per segment.
//!
//! Three controllers run against the same scheduled workpiece (and one run with the controller
//! off gives the reference amplitude):
//!
//! - **fixed**: the spec's own design, never retuned;
//! - **retuned**: starts from the reset member (the spec's own `[disturbance]`, as the hardware
//!   does) and, `--retune-delay-ms` after each step of the schedule, the host loads the family
//!   member nearest the new frequency (`FloatController::retune` for `--controller float`,
//!   `FixedController::retune` with the family plan's member plans for `--controller fixed`);
//! - **LQR**: the paper's baseline with its printed gains (float only).
//!
//! The attenuation of a segment is `100 (1 - A_on / A_off)` of output 0 over the last 2 s of the
//! segment, or over its second half when the segment is shorter than 4 s.

use crate::error::Result;
use crate::ControllerKind;
use avc_design::controller::{Controller, Status};
use avc_design::family::{member_label, Member};
use avc_design::lqr::LqrController;
use avc_design::lqr_design::{design_lqr, DesignedLqr};
use avc_design::spec::{hertz_text, MAX_SCENARIO_S};
use avc_design::workpiece::{self, Run, Workpiece};
use avc_design::{Design, FloatController, Spec};
use avc_flow::Context;
use avc_plan::Plan;
use fixed_model::FixedController;

/// The paper's Fig. 9 schedule and its ranges over it (not per segment).
pub const PAPER_FREQUENCIES_HZ: [f64; 5] = [18.0, 17.0, 16.0, 15.0, 14.0];
pub const PAPER_AVC_PCT: [f64; 2] = [65.0, 83.0];
pub const PAPER_LQR_PCT: [f64; 2] = [36.0, 66.0];
/// The longest retune delay (an hour, the longest simulation).
pub const MAX_DELAY_MS: f64 = MAX_SCENARIO_S * 1e3;
/// The attenuation window: the last 2 s of a segment (its second half when shorter than 4 s).
pub const WINDOW_S: f64 = 2.0;

pub const LQR_NOTE: &str = "the paper's LQR gains as printed are used (float only); as the report says, they do not reproduce the paper's LQR: with the textbook observer sign A - L C is unstable, with the other sign (used here, A + L C stable) u = -K xhat barely moves y";
pub const DESIGNED_NOTE: &str = "the LQR designed the paper's way on the plant alone (no exosystem): discrete Riccati gain and Kalman predictor on the ZOH-sampled plant, weights from [design.lqr] or its defaults (float only)";
pub const WINDOW_NOTE: &str =
    "output 0 over the last 2 s of each segment, or over its second half when the segment is shorter than 4 s";

/// A controller the host retunes: the float controller or the fixed-point model.
enum Tunable {
    Float {
        c: FloatController,
        /// The designs of the members the schedule needs, by member index.
        designs: Vec<Option<Design>>,
    },
    Fixed {
        c: FixedController,
        /// The family plan's member plans (one set of formats), by member index.
        plans: Vec<Plan>,
    },
    /// The generated RTL under Verilator, retuned through its bank's host port.
    Rtl {
        c: Box<testbench::rtl::RtlController>,
        /// Host images and coef_ids of the members, by member index.
        images: Vec<(Vec<u32>, u32)>,
        /// The coef_id the last load must show.
        expect: Option<u32>,
    },
}

impl Tunable {
    fn controller(&self) -> &dyn Controller {
        match self {
            Tunable::Float { c, .. } => c,
            Tunable::Fixed { c, .. } => c,
            Tunable::Rtl { c, .. } => c.as_ref(),
        }
    }

    fn controller_mut(&mut self) -> &mut dyn Controller {
        match self {
            Tunable::Float { c, .. } => c,
            Tunable::Fixed { c, .. } => c,
            Tunable::Rtl { c, .. } => c.as_mut(),
        }
    }

    /// The state guard's `state_clamps` of the retuned fixed-point model or RTL (None: the
    /// float controller, which has no guard).
    fn state_clamps(&self) -> Option<u32> {
        match self {
            Tunable::Float { .. } => None,
            Tunable::Fixed { c, .. } => Some(c.model.state_clamps()),
            Tunable::Rtl { c, .. } => c.state_clamps(),
        }
    }

    /// The RTL's coef_id against the last load's (samples after it, the walk is done).
    fn check_id(&self) -> std::result::Result<(), String> {
        if let Tunable::Rtl {
            c,
            expect: Some(id),
            ..
        } = self
        {
            let shown = c.coef_id();
            if shown != Some(*id) {
                return Err(format!(
                    "the RTL shows coef_id {shown:x?} after the load, the image's is {id:#010x}"
                ));
            }
        }
        Ok(())
    }

    fn retune(&mut self, member: usize) -> std::result::Result<(), String> {
        match self {
            Tunable::Float { c, designs } => match designs.get(member).and_then(Option::as_ref) {
                Some(d) => {
                    c.retune(d);
                    Ok(())
                }
                None => Err(format!("member {member} was not designed")),
            },
            Tunable::Fixed { c, plans } => match plans.get(member) {
                Some(p) => c.retune(p).map_err(|e| e.to_string()),
                None => Err(format!("member {member} has no plan")),
            },
            Tunable::Rtl { .. } => {
                self.check_id()?;
                let Tunable::Rtl { c, images, expect } = self else {
                    unreachable!()
                };
                let (image, id) = images
                    .get(member)
                    .ok_or_else(|| format!("member {member} has no image"))?;
                c.load_coefficients(image).map_err(|e| e.to_string())?;
                *expect = Some(*id);
                Ok(())
            }
        }
    }
}

/// The kick a retune gives u (input 0): the change from the last output of the old set to the
/// first of the new, against the largest sample-to-sample change of the same run in the second
/// before, and of the never-retuned controller at the same instant (same disturbance, no switch).
#[derive(Debug, Clone, Copy)]
pub struct Kick {
    pub jump: f64,
    pub before_max: f64,
    pub fixed_same_instant: f64,
}

fn du(u: &[Vec<f64>], k: usize) -> f64 {
    match (u.get(k), k.checked_sub(1).and_then(|j| u.get(j))) {
        (Some(a), Some(b)) => (a[0] - b[0]).abs(),
        _ => 0.0,
    }
}

/// The kick of a retune at sample `at` (its first output with the new set is u[at + 1]).
pub fn kick(tuned: &Run, fixed: &Run, at: usize, rate: f64) -> Kick {
    let first = at + 1;
    let span = rate.round() as usize;
    let before_max = (first.saturating_sub(span)..first)
        .map(|k| du(&tuned.u, k))
        .fold(0.0, f64::max);
    Kick {
        jump: du(&tuned.u, first),
        before_max,
        fixed_same_instant: du(&fixed.u, first),
    }
}

/// One retune the host made: the sample it took effect at and the member loaded.
#[derive(Debug, Clone)]
pub struct Retune {
    pub sample: u64,
    pub member: usize,
}

/// The host and its controller: before the strobe of sample k it loads the member planned for k.
struct Retuned {
    inner: Tunable,
    /// (first sample, member) in increasing sample order.
    plan: Vec<(u64, usize)>,
    next: usize,
    current: usize,
    k: u64,
    labels: Vec<String>,
    log: Vec<Retune>,
    fault: Option<String>,
    label: String,
}

impl Controller for Retuned {
    fn step(&mut self, y_mm: &[f64]) -> Vec<f64> {
        while let Some(&(at, member)) = self.plan.get(self.next) {
            if at > self.k {
                break;
            }
            self.next += 1;
            if member == self.current || self.fault.is_some() {
                continue;
            }
            match self.inner.retune(member) {
                Ok(()) => {
                    self.current = member;
                    self.log.push(Retune {
                        sample: self.k,
                        member,
                    });
                }
                Err(e) => {
                    self.fault = Some(format!(
                        "retune to the {} member: {e}",
                        self.labels.get(member).map_or("?", |s| s.as_str())
                    ));
                }
            }
        }
        self.k += 1;
        self.inner.controller_mut().step(y_mm)
    }

    fn status(&self) -> Status {
        self.inner.controller().status()
    }

    fn set_enabled(&mut self, on: bool) {
        self.inner.controller_mut().set_enabled(on);
    }

    fn label(&self) -> String {
        self.label.clone()
    }

    fn fault(&self) -> Option<String> {
        self.fault
            .clone()
            .or_else(|| self.inner.controller().fault())
    }
}

/// The index of the member whose (single) frequency is nearest `hz` (the first on a tie).
fn nearest(members: &[Member], hz: f64) -> usize {
    let mut best = 0;
    for (i, m) in members.iter().enumerate() {
        let d = |m: &Member| (m.frequencies_hz[0] - hz).abs();
        if d(m) < d(&members[best]) {
            best = i;
        }
    }
    best
}

/// One segment of the schedule as measured.
pub struct SegmentResult {
    pub start: usize,
    pub end: usize,
    pub hz: f64,
    pub window: usize,
    pub amplitude_off_mm: f64,
    pub fixed: f64,
    pub retuned: f64,
    pub lqr: Option<f64>,
    /// The designed plant-only LQR.
    pub designed: Option<f64>,
    /// The member the retuned controller ran at the segment's end.
    pub member: usize,
}

/// Everything one scheduled run measured (the report's Fig. 9 rows and `simulate`'s output).
pub struct Steps {
    pub what: &'static str,
    pub labels: Vec<String>,
    pub members: Vec<Member>,
    pub samples: usize,
    pub wp: Workpiece,
    pub off: Run,
    pub fixed: Run,
    pub tuned: Run,
    /// The paper's printed LQR and the designed one (an error text when it cannot run).
    pub lqr: std::result::Result<Run, String>,
    pub designed: std::result::Result<Run, String>,
    pub segments: Vec<SegmentResult>,
    pub log: Vec<Retune>,
    /// Each retune's kick on u, in `log`'s order.
    pub kicks: Vec<Kick>,
    /// Samples in which the retuned hardware's state guard clamped a state write (None: a
    /// float run, no guard).
    pub state_clamps: Option<u32>,
    /// Outputs of the plant.
    pub m: usize,
    pub sample_rate_hz: f64,
}

/// The never-retuned controller and the one the host retunes, of `kind`: the float
/// controller with the designs of the members the host plan needs, the fixed-point model with
/// the family plan's member plans, or the generated RTL with its members' host images.
fn controllers(
    spec: &Spec,
    kind: ControllerKind,
    own: &Design,
    members: &[Member],
    host: &[(u64, usize)],
    labels: &[String],
) -> Result<(Box<dyn Controller>, Tunable)> {
    Ok(match kind {
        ControllerKind::Float => {
            let mut designs: Vec<Option<Design>> = vec![None; members.len()];
            designs[0] = Some(own.clone());
            for &(_, i) in host {
                if designs[i].is_none() {
                    designs[i] = Some(avc_design::design(&members[i].spec).with_context(|| {
                        format!("cannot design the family member {}", labels[i])
                    })?);
                }
            }
            (
                Box::new(FloatController::new(own)),
                Tunable::Float {
                    c: FloatController::new(own),
                    designs,
                },
            )
        }
        ControllerKind::Rtl => {
            // The generated hardware (with its bank) under Verilator: one instance never
            // retuned, one the host retunes through coef_we / coef_addr / coef_data / coef_commit.
            let flow = avc_flow::Flow::new(spec.clone())?;
            let scratch =
                std::env::temp_dir().join(format!("avc-hdl-steps-{}", std::process::id()));
            let rtl = flow.rtl(avc_flow::Hdl::Verilog, None, &scratch)?;
            let images = flow
                .member_sets()
                .context("the hardware has no coefficient bank")?
                .into_iter()
                .map(|s| (s.image, s.coef_id))
                .collect();
            (
                Box::new(testbench::rtl::RtlController::new(&rtl)?),
                Tunable::Rtl {
                    c: Box::new(testbench::rtl::RtlController::new(&rtl)?),
                    images,
                    expect: None,
                },
            )
        }
        ControllerKind::Lqr => avc_flow::bail!("--controller lqr: not an AVC form"),
        ControllerKind::Fixed => {
            let family = avc_flow::family_plan(spec)?.context("the spec has no [family]")?;
            let plans: Vec<Plan> = family.members.into_iter().map(|m| m.plan).collect();
            (
                Box::new(FixedController::new(&plans[0], &spec.io, "fixed")),
                Tunable::Fixed {
                    c: FixedController::new(&plans[0], &spec.io, "fixed"),
                    plans,
                },
            )
        }
    })
}

/// Runs the schedule of `spec` with the four controllers (and once with the controller off).
pub fn measure(
    spec: &Spec,
    kind: ControllerKind,
    amplitude: f64,
    seconds: f64,
    delay_ms: f64,
) -> Result<Steps> {
    let Some(&[last_t, _]) = spec.workpiece.frequency_schedule.last() else {
        avc_flow::bail!("spec {}: workpiece.frequency_schedule is empty", spec.name);
    };
    let rate = workpiece::sample_rate_hz(spec);
    let total_s = last_t + seconds;
    if spec.family.is_none() {
        avc_flow::bail!(
            "spec {}: the retuned controller needs a [family] of designs to retune among (e.g. [family] frequencies_hz = {{ from = 8.0, to = 20.0, step = 0.5 }}); the spec has none",
            spec.name
        );
    }
    let members = spec
        .family_members()
        .with_context(|| format!("spec {}: the family", spec.name))?;
    let labels: Vec<String> = members
        .iter()
        .map(|m| member_label(&m.frequencies_hz))
        .collect();
    let samples = (total_s * rate).round() as usize;
    let delay = (delay_ms * 1e-3 * rate).round() as u64;
    let wp = Workpiece::new(spec, amplitude)?;
    let starts = wp.segment_starts();
    // The host's plan: each step's nearest member, `delay` samples after the step.
    let host: Vec<(u64, usize)> = starts
        .iter()
        .map(|&(k, hz)| (k.saturating_add(delay), nearest(&members, hz)))
        .collect();

    let own = avc_design::design(spec).with_context(|| format!("cannot design {}", spec.name))?;
    let (mut fixed_ctrl, tunable) = controllers(spec, kind, &own, &members, &host, &labels)?;
    let what = match kind {
        ControllerKind::Float | ControllerKind::Lqr => "float",
        ControllerKind::Fixed => "fixed-point model",
        ControllerKind::Rtl => "RTL under Verilator, retuned through the bank's host port",
    };
    let mut retuned = Retuned {
        inner: tunable,
        plan: host,
        next: 0,
        current: 0,
        k: 0,
        labels: labels.clone(),
        log: Vec::new(),
        fault: None,
        label: format!("retuned ({what})"),
    };

    let off = workpiece::run(spec, amplitude, samples, None)?;
    let fixed = workpiece::run(spec, amplitude, samples, Some(fixed_ctrl.as_mut()))
        .context("the fixed (never retuned) controller")?;
    let tuned = workpiece::run(spec, amplitude, samples, Some(&mut retuned))
        .context("the retuned controller")?;
    retuned
        .inner
        .check_id()
        .map_err(|e| avc_flow::err!("the retuned RTL: {e}"))?;
    let lqr: std::result::Result<Run, String> = LqrController::paper(spec)
        .map_err(|e| e.to_string())
        .and_then(|mut c| {
            workpiece::run(spec, amplitude, samples, Some(&mut c)).map_err(|e| e.to_string())
        });
    let designed: std::result::Result<Run, String> =
        design_lqr(spec).map_err(|e| e.to_string()).and_then(|d| {
            let mut c = DesignedLqr::new(&d);
            workpiece::run(spec, amplitude, samples, Some(&mut c)).map_err(|e| e.to_string())
        });

    let window_max = (WINDOW_S * rate).round() as usize;
    let pct = |on: &Run, end: usize, window: usize| {
        100.0 * workpiece::attenuation_of(&off.y[..end], &on.y[..end], 0, window)
    };
    let mut segments = Vec::new();
    for (i, &(start, hz)) in starts.iter().enumerate() {
        let start = start as usize;
        if start >= samples {
            break;
        }
        let end = starts
            .get(i + 1)
            .map_or(samples, |&(k, _)| (k as usize).min(samples));
        let window = window_max.min((end - start) / 2).max(1);
        let member = retuned
            .log
            .iter()
            .take_while(|r| (r.sample as usize) < end)
            .last()
            .map_or(0, |r| r.member);
        let seg = SegmentResult {
            start,
            end,
            hz,
            window,
            amplitude_off_mm: workpiece::amplitude(&off.y[..end], 0, window),
            fixed: pct(&fixed, end, window),
            retuned: pct(&tuned, end, window),
            lqr: lqr.as_ref().ok().map(|r| pct(r, end, window)),
            designed: designed.as_ref().ok().map(|r| pct(r, end, window)),
            member,
        };
        let figures = [
            Some(seg.amplitude_off_mm),
            Some(seg.fixed),
            Some(seg.retuned),
            seg.lqr,
            seg.designed,
        ];
        if figures.iter().flatten().any(|v| !v.is_finite()) {
            avc_flow::bail!(
                "segment {} ({}): an attenuation is not finite (the simulated traces hold no usable amplitude)",
                i + 1,
                hertz_text(hz)
            );
        }
        segments.push(seg);
    }

    let kicks = retuned
        .log
        .iter()
        .map(|r| kick(&tuned, &fixed, r.sample as usize, rate))
        .collect();
    Ok(Steps {
        what,
        labels,
        members,
        samples,
        wp,
        off,
        fixed,
        tuned,
        lqr,
        designed,
        segments,
        log: retuned.log,
        kicks,
        state_clamps: retuned.inner.state_clamps(),
        m: own.m(),
        sample_rate_hz: rate,
    })
}
