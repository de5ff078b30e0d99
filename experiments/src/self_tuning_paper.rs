//! The issue 23 experiment set on examples/paper-self-tuning.toml: the frequency steps at 0.05 V and 0.2 V (never, host-retuned, self-tuned), the noisy steps, the chirps (0.05 V, 0.2 V, 0.05 V with the noise), the 0.05 V steps again on the RTL, and the targets checked on the figures.

use crate::error::Result;
use crate::self_tuning::{run, Controller, EngineKind, Inputs, ScenarioResult, TableDesign};
use avc_design::Spec;
use avc_estimator::experiment::{chirp, frequency_steps, spec_noise_mm, Scenario};
use serde::{Deserialize, Serialize};

pub const SPEC: &str = include_str!("../../examples/paper-self-tuning.toml");
/// The host's delay after each step (ms), as in the frequency-step experiment.
pub const DELAY_MS: f64 = 200.0;
/// The amplitudes the steps run at (V).
pub const AMPLITUDES_V: [f64; 2] = [0.05, 0.2];
/// The noise's seed.
pub const SEED: u64 = 1;
/// The chirps 8 -> 20 -> 8 Hz run at: (amplitude V, with the spec's measurement noise).
pub const CHIRPS: [(f64, bool); 3] = [(0.05, false), (0.2, false), (0.05, true)];

/// One of the targets on the measured figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    pub target: String,
    pub met: bool,
    /// The figures it was judged on.
    pub measured: String,
}

/// The whole set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelfTuning {
    pub spec: String,
    /// Shortened runs (`--quick`): 3 s segments, a 10 s chirp, no RTL run.
    pub quick: bool,
    pub steps: Vec<ScenarioResult>,
    pub noisy: Vec<ScenarioResult>,
    /// The chirps of [`CHIRPS`], self-tuned.
    pub chirp: Vec<ScenarioResult>,
    /// The 0.05 V steps on the RTL under Verilator compared with the reference on every clock
    /// (None in `--quick`); its figures equal the model's run (checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtl: Option<ScenarioResult>,
    pub targets: Vec<Target>,
}

/// The steps 18 -> 17 -> 16 -> 15 -> 14 Hz with `segment_s` per segment.
pub fn steps(amplitude: f64, noise_mm: f64, segment_s: f64) -> Scenario {
    let mut s = frequency_steps(amplitude, noise_mm);
    let scale = segment_s / 10.0;
    for e in &mut s.schedule {
        e[0] *= scale;
    }
    for t in &mut s.steps_s {
        *t *= scale;
    }
    s.seconds *= scale;
    s
}

/// Runs the set (the RTL run when `rtl`); `progress` hears what runs.
pub fn measure(quick: bool, rtl: bool, progress: &mut dyn FnMut(&str)) -> Result<SelfTuning> {
    let spec = Spec::from_toml(SPEC)?;
    let design = TableDesign::new(&spec, rtl)?;
    let segment_s = if quick { 3.0 } else { 10.0 };
    let chirp_s = if quick { 10.0 } else { 60.0 };
    let noise = spec_noise_mm(&spec);
    let all = &Controller::ALL;
    let tuned = &[Controller::SelfTuned];
    let mut go = |sc: &Scenario, controllers: &[Controller], engine: EngineKind| {
        progress(&format!("self-tuning: {} ({:?})", sc.name, engine));
        run(
            &design,
            &Inputs {
                spec: &spec,
                scenario: sc,
                controllers,
                delay_ms: DELAY_MS,
                engine,
                seed: SEED,
            },
        )
    };
    let mut steps_r = Vec::new();
    let mut noisy = Vec::new();
    for a in AMPLITUDES_V {
        steps_r.push(go(&steps(a, 0.0, segment_s), all, EngineKind::Model)?);
    }
    for a in AMPLITUDES_V {
        noisy.push(go(&steps(a, noise, segment_s), all, EngineKind::Model)?);
    }
    let mut chirp_r = Vec::new();
    for (a, with_noise) in CHIRPS {
        let n = if with_noise { noise } else { 0.0 };
        chirp_r.push(go(
            &chirp(8.0, 20.0, chirp_s, a, n),
            tuned,
            EngineKind::Model,
        )?);
    }
    let rtl = if !rtl {
        None
    } else {
        let r = go(
            &steps(AMPLITUDES_V[0], 0.0, segment_s),
            all,
            EngineKind::RtlAndModel,
        )?;
        let model = &steps_r[0];
        if (&r.segments, &r.switching, &r.trace)
            != (&model.segments, &model.switching, &model.trace)
        {
            avc_flow::bail!(
                "the RTL's self-tuning run compared equal on every clock but its figures differ from the model's run"
            );
        }
        Some(r)
    };
    let mut st = SelfTuning {
        spec: spec.name.clone(),
        quick,
        steps: steps_r,
        noisy,
        chirp: chirp_r,
        rtl,
        targets: Vec::new(),
    };
    st.targets = targets(&st);
    Ok(st)
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.1}"))
}

/// The two attenuation targets: self-tuned within 2 points of host-retuned, and above never
/// retuned wherever host-retuned is.
fn attenuation_targets(st: &SelfTuning) -> Vec<Target> {
    let mut t = Vec::new();
    // Attenuation: self-tuned >= host - 2 per segment; above never wherever host is.
    let mut worst = f64::INFINITY;
    let mut worst_at = String::new();
    let mut below_never = Vec::new();
    for r in &st.steps {
        for s in &r.segments {
            let (Some(h), Some(a), Some(n)) = (s.host_pct, s.self_tuned_pct, s.never_pct) else {
                continue;
            };
            if a - h < worst {
                worst = a - h;
                worst_at = format!("{} Hz at {} V", s.hz, r.amplitude_v);
            }
            if h > n && a <= n {
                below_never.push(format!(
                    "{} Hz at {} V: self {} <= never {} (host {})",
                    s.hz,
                    r.amplitude_v,
                    pct(Some(a)),
                    pct(Some(n)),
                    pct(Some(h))
                ));
            }
        }
    }
    t.push(Target {
        target: "self-tuned attenuation at most 2 points below host-retuned per segment (0.05 V and 0.2 V)".into(),
        met: worst >= -2.0,
        measured: format!(
            "worst self - host = {} points ({worst_at})",
            avc_flow::numbers::fixed(worst, 2)
        ),
    });
    t.push(Target {
        target: "self-tuned above never-retuned wherever host-retuned is".into(),
        met: below_never.is_empty(),
        measured: if below_never.is_empty() {
            "in every segment where host > never, self > never".into()
        } else {
            below_never.join("; ")
        },
    });
    t
}

/// The targets judged on the figures (met / not met with the numbers).
pub fn targets(st: &SelfTuning) -> Vec<Target> {
    let mut t = attenuation_targets(st);
    let sw: Vec<(&ScenarioResult, &crate::self_tuning::Switching)> = st
        .steps
        .iter()
        .chain(&st.noisy)
        .filter_map(|r| r.switching.as_ref().map(|s| (r, s)))
        .collect();
    let mut slow = Vec::new();
    let mut slowest = 0.0f64;
    let mut extra = Vec::new();
    for (r, s) in &sw {
        for (i, ms) in s.to_right_ms.iter().enumerate() {
            match ms {
                Some(v) if *v <= 300.0 => slowest = slowest.max(*v),
                Some(v) => {
                    slowest = slowest.max(*v);
                    slow.push(format!("{}: step {} {v:.0} ms", r.scenario, i + 1));
                }
                None => slow.push(format!("{}: step {} never", r.scenario, i + 1)),
            }
        }
        for (i, c) in s.changes_per_step.iter().enumerate() {
            if *c > 2 {
                extra.push(format!("{}: step {} {c} changes", r.scenario, i + 1));
            }
        }
    }
    t.push(Target {
        target: "the right member within 300 ms of each step".into(),
        met: slow.is_empty(),
        measured: format!(
            "slowest {slowest:.0} ms{}",
            if slow.is_empty() {
                String::new()
            } else {
                format!("; over 300 ms: {}", slow.join(", "))
            }
        ),
    });
    t.push(Target {
        target: "at most one extra member change per step (2 changes: a 1 Hz step passes the 0.5 Hz member between)".into(),
        met: extra.is_empty(),
        measured: if extra.is_empty() {
            format!("at most {} changes in any step", sw.iter().flat_map(|(_, s)| s.changes_per_step.iter()).max().copied().unwrap_or(0))
        } else {
            extra.join(", ")
        },
    });
    let steady: Vec<String> = st
        .noisy
        .iter()
        .filter_map(|r| {
            r.switching
                .as_ref()
                .map(|s| format!("{} V: {}", r.amplitude_v, s.steady_changes))
        })
        .collect();
    t.push(Target {
        target: "no member change in the noisy run's steady segments".into(),
        met: st
            .noisy
            .iter()
            .all(|r| r.switching.as_ref().is_some_and(|s| s.steady_changes == 0)),
        measured: format!("steady changes {}", steady.join(", ")),
    });
    let tracking: Vec<(&str, f64)> = st
        .chirp
        .iter()
        .filter_map(|r| {
            r.switching
                .as_ref()
                .map(|s| (r.scenario.as_str(), s.tracking_pct))
        })
        .collect();
    t.push(Target {
        target: "chirp: active member within one family step for >= 90 % of the run after the first second".into(),
        met: !tracking.is_empty() && tracking.iter().all(|&(_, v)| v >= 90.0),
        measured: tracking
            .iter()
            .map(|(name, v)| format!("{name}: {v:.1} %"))
            .collect::<Vec<_>>()
            .join("; "),
    });
    t.push(Target {
        target: "RTL = model on every clock".into(),
        met: st.rtl.is_some(),
        measured: match &st.rtl {
            Some(r) => format!(
                "{} clocks compared equal ({} at {} V, {} controllers, {} samples each)",
                r.clocks_compared,
                r.scenario,
                r.amplitude_v,
                r.controllers.len(),
                r.samples
            ),
            None => "not run (--quick, or the RTL run left out)".into(),
        },
    });
    let all: Vec<&ScenarioResult> = st
        .steps
        .iter()
        .chain(&st.noisy)
        .chain(&st.chirp)
        .chain(&st.rtl)
        .collect();
    let clamped: Vec<u64> = all.iter().filter_map(|r| r.state_clamped).collect();
    t.push(Target {
        target: "state_clamped never set".into(),
        met: clamped.len() == all.len() && clamped.iter().all(|&c| c == 0),
        measured: if clamped.len() == all.len() {
            format!("{} in all runs", clamped.iter().sum::<u64>())
        } else {
            "not measured in every run".into()
        },
    });
    t
}
