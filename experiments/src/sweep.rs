//! The frequency-deviation sweep: one design against disturbances at a range of frequencies, its attenuation per point and the deviation band that keeps a threshold (typed results; `simulate --sweep` and the report print them).
//!
//! Each point runs the spec's workpiece with the disturbance frequency replaced (the design,
//! its plan and the LQR stay those of the spec): with the controller off (the reference), the
//! float controller, optionally the fixed-point model and the RTL under Verilator, and the
//! designed plant-only LQR. Attenuation is `100 (1 - A_on / A_off)` of output 0 over the last
//! `window_s` of each run.

use crate::error::Result;
use avc_design::controller::Controller;
use avc_design::lqr_design::{design_lqr, DesignedLqr, LqrDesign};
use avc_design::spec::{num_text, MIN_FREQUENCY_HZ};
use avc_design::workpiece::{self, Run};
use avc_design::{Design, FloatController, Spec};
use avc_flow::Context;
use avc_plan::Plan;
use fixed_model::FixedController;
use serde::{Deserialize, Serialize};

/// At most this many points in one sweep.
pub const MAX_POINTS: usize = 1000;
/// At most this much simulated time per controller over the whole sweep (points x seconds):
/// about 28 hours, minutes of work for the float controller.
pub const MAX_TOTAL_S: f64 = 100_000.0;

/// `FROM:TO:STEP` in Hz, checked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepRange {
    pub from_hz: f64,
    pub to_hz: f64,
    pub step_hz: f64,
}

impl SweepRange {
    /// Parses `FROM:TO:STEP`; Err names what is wrong (a usage error).
    pub fn parse(text: &str) -> std::result::Result<SweepRange, String> {
        let parts: Vec<&str> = text.split(':').collect();
        let [from, to, step] = parts[..] else {
            return Err(format!(
                "--sweep: expected FROM:TO:STEP in Hz (e.g. 8:22:1), got {text:?}"
            ));
        };
        let num = |name: &str, s: &str| -> std::result::Result<f64, String> {
            match s.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(format!(
                    "--sweep: {name} must be a finite number of Hz, got {s:?}"
                )),
            }
        };
        let r = SweepRange {
            from_hz: num("FROM", from)?,
            to_hz: num("TO", to)?,
            step_hz: num("STEP", step)?,
        };
        if r.from_hz < MIN_FREQUENCY_HZ {
            return Err(format!(
                "--sweep: FROM must be a frequency of at least {MIN_FREQUENCY_HZ} Hz (the least a spec's disturbance may have), got {}",
                num_text(r.from_hz)
            ));
        }
        if r.from_hz > r.to_hz {
            return Err(format!(
                "--sweep: FROM ({}) is above TO ({})",
                num_text(r.from_hz),
                num_text(r.to_hz)
            ));
        }
        if r.step_hz <= 0.0 {
            return Err(format!(
                "--sweep: STEP must be above 0 Hz, got {}",
                num_text(r.step_hz)
            ));
        }
        let count = ((r.to_hz - r.from_hz) / r.step_hz + 1e-9).floor() + 1.0;
        if count.is_nan() || count > MAX_POINTS as f64 {
            return Err(format!(
                "--sweep: {} points from {} to {} Hz in steps of {} Hz, more than the limit of {MAX_POINTS}",
                num_text(count),
                num_text(r.from_hz),
                num_text(r.to_hz),
                num_text(r.step_hz)
            ));
        }
        Ok(r)
    }

    /// The frequencies FROM, FROM + STEP, ... up to TO (each computed from FROM, not summed).
    pub fn points(&self) -> Vec<f64> {
        let count = ((self.to_hz - self.from_hz) / self.step_hz + 1e-9).floor() as usize + 1;
        (0..count)
            .map(|i| {
                let f = self.from_hz + i as f64 * self.step_hz;
                (f * 1e9).round() / 1e9
            })
            .collect()
    }

    /// Every point below half the sample rate `rate_hz`; Err names the first that is not.
    pub fn check_nyquist(&self, rate_hz: f64) -> std::result::Result<(), String> {
        let nyquist = rate_hz / 2.0;
        match self.points().into_iter().find(|f| *f >= nyquist) {
            Some(f) => Err(format!(
                "--sweep: {} Hz is at or above half the sample rate ({} Hz of {} Hz): a sampled disturbance there aliases",
                num_text(f),
                num_text(nyquist),
                num_text(rate_hz)
            )),
            None => Ok(()),
        }
    }
}

/// How a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    pub seconds: f64,
    pub amplitude: f64,
    /// Also run the fixed-point model (the spec's analysed plan).
    pub fixed: bool,
    /// Points (Hz) at which the RTL runs under Verilator too (needs `rtl`).
    pub rtl_points: Vec<f64>,
    pub keep_pct: f64,
}

/// One frequency of the sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepPoint {
    pub frequency_hz: f64,
    /// 100 (f - f_design) / f_design.
    pub deviation_pct: f64,
    pub amplitude_off_mm: f64,
    /// |C (j w I - A)^-1 B| of output 0 from input 0 at this frequency (mm/V): what the actuator can do.
    pub plant_gain_mm_per_v: f64,
    pub float_pct: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtl_pct: Option<f64>,
    /// The RTL's y and u traces equal the fixed-point model's at every sample.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtl_equals_fixed: Option<bool>,
    pub lqr_pct: f64,
}

/// The band of frequencies around the design frequency that keeps the threshold.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Band {
    pub controller: String,
    pub keep_pct: f64,
    /// The contiguous run of points that keep the threshold around the design frequency
    /// (None: the point nearest the design frequency does not keep it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lowest_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub highest_hz: Option<f64>,
    /// The largest symmetric deviation |f - f0| / f0 (in %) whose points all keep it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kept_deviation_pct: Option<f64>,
    /// The nearest points outside the band on each side: (Hz, attenuation %).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_below: Option<(f64, f64)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_above: Option<(f64, f64)>,
    /// The paper's measure: the deviation of the nearest failing point, |f - f0| / f0 (in %);
    /// None when no swept point fails.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failing_deviation_pct: Option<f64>,
    /// Every contiguous run of swept points that keeps the threshold, [lowest, highest] Hz.
    pub keeping_hz: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepResult {
    pub spec: String,
    pub design_hz: f64,
    pub range: SweepRange,
    pub seconds: f64,
    pub window_s: f64,
    pub amplitude_v: f64,
    pub points: Vec<SweepPoint>,
    pub bands: Vec<Band>,
    /// What the LQR column is (its weights and method).
    pub lqr: String,
}

/// The attenuation window: the last 2 s of each run.
pub const WINDOW_S: f64 = 2.0;

/// The band of one column: `pct` per point, in sweep order.
pub fn band(controller: &str, points: &[f64], pct: &[f64], f0: f64, keep: f64) -> Band {
    let mut b = Band {
        controller: controller.into(),
        keep_pct: keep,
        lowest_hz: None,
        highest_hz: None,
        kept_deviation_pct: None,
        first_below: None,
        first_above: None,
        failing_deviation_pct: None,
        keeping_hz: Vec::new(),
    };
    let mut i = 0;
    while i < points.len() {
        if pct[i] >= keep {
            let j = (i..points.len())
                .take_while(|&j| pct[j] >= keep)
                .last()
                .unwrap_or(i);
            b.keeping_hz.push([points[i], points[j]]);
            i = j + 1;
        } else {
            i += 1;
        }
    }
    let Some(centre) = (0..points.len())
        .min_by(|&i, &j| (points[i] - f0).abs().total_cmp(&(points[j] - f0).abs()))
    else {
        return b;
    };
    let keeps = |i: usize| pct[i] >= keep;
    let fail_dev = |i: usize| 100.0 * (points[i] - f0).abs() / f0;
    if !keeps(centre) {
        b.first_below = Some((points[centre], pct[centre]));
        b.failing_deviation_pct = Some(fail_dev(centre));
        return b;
    }
    let mut lo = centre;
    while lo > 0 && keeps(lo - 1) {
        lo -= 1;
    }
    let mut hi = centre;
    while hi + 1 < points.len() && keeps(hi + 1) {
        hi += 1;
    }
    b.lowest_hz = Some(points[lo]);
    b.highest_hz = Some(points[hi]);
    b.first_below = lo.checked_sub(1).map(|i| (points[i], pct[i]));
    b.first_above = (hi + 1 < points.len()).then(|| (points[hi + 1], pct[hi + 1]));
    let below = lo.checked_sub(1).map(fail_dev);
    let above = (hi + 1 < points.len()).then(|| fail_dev(hi + 1));
    b.failing_deviation_pct = match (below, above) {
        (Some(a), Some(c)) => Some(a.min(c)),
        (a, c) => a.or(c),
    };
    // All points within +-d keep: d up to the nearest failing point, and (so as not to claim
    // beyond what was swept) up to the band's nearer edge.
    let edge = (f0 - points[lo]).min(points[hi] - f0).max(0.0);
    b.kept_deviation_pct = Some(100.0 * edge / f0);
    b
}

/// The designs a sweep runs: the spec's, its plan and its LQR.
pub struct Subject<'a> {
    pub spec: &'a Spec,
    pub design: &'a Design,
    pub plan: Option<&'a Plan>,
    pub lqr: LqrDesign,
    pub rtl: Option<&'a testbench::rtl::RtlDesign>,
}

impl<'a> Subject<'a> {
    pub fn new(spec: &'a Spec, design: &'a Design, plan: Option<&'a Plan>) -> Result<Self> {
        let lqr = design_lqr(spec).with_context(|| format!("the LQR of {}", spec.name))?;
        Ok(Subject {
            spec,
            design,
            plan,
            lqr,
            rtl: None,
        })
    }
}

/// The sweep of a user's spec with the AVC of `kind` (float; `Fixed` adds the fixed-point model
/// at every point, `Rtl` also the generated RTL under Verilator, checked equal to the model:
/// a difference is a mismatch), beside the designed LQR.
pub fn on_spec(
    spec: &Spec,
    kind: crate::ControllerKind,
    range: SweepRange,
    seconds: f64,
    amplitude: f64,
    keep_pct: f64,
) -> Result<SweepResult> {
    use crate::ControllerKind;
    let flow = match kind {
        ControllerKind::Rtl => Some(avc_flow::Flow::new(spec.clone())?),
        _ => None,
    };
    let design = match &flow {
        Some(f) => f.design.clone(),
        None => avc_flow::design_of(spec)?,
    };
    let plan = match (&flow, kind) {
        (Some(f), _) => Some(f.plan.clone()),
        (None, ControllerKind::Fixed) => Some(avc_flow::plan_of(
            spec,
            &design,
            avc_plan::PlanKind::Analysed,
        )?),
        _ => None,
    };
    let scratch = std::env::temp_dir().join(format!("avc-hdl-sweep-{}", std::process::id()));
    let rtl = match &flow {
        Some(f) => Some(f.rtl(avc_flow::Hdl::Verilog, None, &scratch)?),
        None => None,
    };
    let mut subject = Subject::new(spec, &design, plan.as_ref())?;
    subject.rtl = rtl.as_ref();
    let options = SweepOptions {
        seconds,
        amplitude,
        fixed: plan.is_some(),
        rtl_points: if rtl.is_some() {
            range.points()
        } else {
            Vec::new()
        },
        keep_pct,
    };
    let result = run(&subject, range, &options, &mut |_| {});
    let _ = std::fs::remove_dir_all(&scratch);
    let result = result?;
    if let Some(p) = result
        .points
        .iter()
        .find(|p| p.rtl_equals_fixed == Some(false))
    {
        return Err(avc_flow::FlowError::Mismatch(format!(
            "the RTL's closed loop departs from the fixed-point model's at {} Hz",
            avc_design::spec::num_text(p.frequency_hz)
        ))
        .into());
    }
    Ok(result)
}

/// |C (j w I - A)^-1 B| (output 0, input 0) at `hz`, with w in radians per time unit.
pub fn plant_gain(spec: &Spec, hz: f64) -> Result<f64> {
    use nalgebra::{Complex, DMatrix};
    let p = spec.plant()?;
    let n = p.n();
    let w = 2.0 * std::f64::consts::PI * hz * spec.plant.time_unit_s;
    let cx = |m: &avc_design::linalg::Mat| m.map(|v| Complex::new(v, 0.0));
    let m = DMatrix::<Complex<f64>>::identity(n, n) * Complex::new(0.0, w) - cx(&p.A);
    let x = m
        .lu()
        .solve(&cx(&p.B.columns(0, 1).into_owned()))
        .context("the plant has a pole at the sweep frequency")?;
    Ok((cx(&p.C.rows(0, 1).into_owned()) * x)[(0, 0)].norm())
}

fn percent(off: &Run, on: &Run, window: usize) -> f64 {
    100.0 * workpiece::attenuation(off, on, 0, window)
}

/// Runs the sweep. `tick` is called with each frequency before it runs.
pub fn run(
    s: &Subject,
    range: SweepRange,
    o: &SweepOptions,
    tick: &mut dyn FnMut(f64),
) -> Result<SweepResult> {
    let spec = s.spec;
    let rate = workpiece::sample_rate_hz(spec);
    range
        .check_nyquist(rate)
        .map_err(|e| avc_flow::err!("{e}"))?;
    let samples = (o.seconds * rate).round() as usize;
    let window = (WINDOW_S * rate).round() as usize;
    let f0 = spec
        .disturbance
        .frequencies_hz
        .first()
        .copied()
        .unwrap_or(0.0);
    let mut points = Vec::new();
    for f in range.points() {
        tick(f);
        let mut truth = spec.clone();
        truth.disturbance.frequencies_hz = truth
            .disturbance
            .frequencies_hz
            .iter()
            .enumerate()
            .map(|(i, g)| if i == 0 { f } else { *g })
            .collect();
        let at = |what: &str| format!("{what} at {} Hz", num_text(f));
        let off =
            workpiece::run(&truth, o.amplitude, samples, None).context(at("controller off"))?;
        let mut fl = FloatController::new(s.design);
        let float = workpiece::run(&truth, o.amplitude, samples, Some(&mut fl))
            .context(at("float controller"))?;
        let fixed = match (o.fixed, s.plan) {
            (true, Some(p)) => {
                let mut c = FixedController::new(p, &spec.io, "fixed");
                Some(
                    workpiece::run(&truth, o.amplitude, samples, Some(&mut c))
                        .context(at("fixed-point model"))?,
                )
            }
            _ => None,
        };
        let rtl = match s.rtl {
            Some(d) if o.rtl_points.iter().any(|p| (p - f).abs() < 1e-9) => {
                let mut c = testbench::rtl::RtlController::new(d)?;
                Some(
                    workpiece::run(
                        &truth,
                        o.amplitude,
                        samples,
                        Some(&mut c as &mut dyn Controller),
                    )
                    .context(at("RTL under Verilator"))?,
                )
            }
            _ => None,
        };
        let mut lqr = DesignedLqr::new(&s.lqr);
        let lq = workpiece::run(&truth, o.amplitude, samples, Some(&mut lqr))
            .context(at("designed LQR"))?;
        let rtl_equals_fixed = match (&rtl, &fixed) {
            (Some(r), Some(x)) => Some(r.u == x.u && r.y == x.y),
            _ => None,
        };
        let p = SweepPoint {
            frequency_hz: f,
            deviation_pct: if f0 > 0.0 { 100.0 * (f - f0) / f0 } else { 0.0 },
            amplitude_off_mm: workpiece::amplitude(&off.y, 0, window),
            plant_gain_mm_per_v: plant_gain(spec, f)?,
            float_pct: percent(&off, &float, window),
            fixed_pct: fixed.as_ref().map(|x| percent(&off, x, window)),
            rtl_pct: rtl.as_ref().map(|x| percent(&off, x, window)),
            rtl_equals_fixed,
            lqr_pct: percent(&off, &lq, window),
        };
        let all = [Some(p.float_pct), p.fixed_pct, p.rtl_pct, Some(p.lqr_pct)];
        if all.iter().flatten().any(|v| !v.is_finite()) {
            avc_flow::bail!("{}: an attenuation is not finite", at("the sweep"));
        }
        points.push(p);
    }
    let hz: Vec<f64> = points.iter().map(|p| p.frequency_hz).collect();
    let mut bands = vec![band(
        "AVC float",
        &hz,
        &points.iter().map(|p| p.float_pct).collect::<Vec<_>>(),
        f0,
        o.keep_pct,
    )];
    if let Some(fx) = points
        .iter()
        .map(|p| p.fixed_pct)
        .collect::<Option<Vec<f64>>>()
    {
        bands.push(band("AVC fixed point", &hz, &fx, f0, o.keep_pct));
    }
    bands.push(band(
        "designed LQR",
        &hz,
        &points.iter().map(|p| p.lqr_pct).collect::<Vec<_>>(),
        f0,
        o.keep_pct,
    ));
    let w = s.lqr.weights;
    Ok(SweepResult {
        spec: spec.name.clone(),
        design_hz: f0,
        range,
        seconds: o.seconds,
        window_s: WINDOW_S,
        amplitude_v: o.amplitude,
        points,
        bands,
        lqr: format!(
            "plant-only discrete LQR + Kalman predictor, q = {}, r = {}, w = {}, v = {}{}",
            num_text(w.q),
            num_text(w.r),
            num_text(w.w),
            num_text(w.v),
            if s.lqr.from_spec {
                " ([design.lqr])"
            } else {
                " (defaults)"
            }
        ),
    })
}

/// One line per band: "AVC float keeps 50 % from 11 to 19 Hz (+-26.7 %); ...".
pub fn band_text(b: &Band, f0: f64) -> String {
    let side = |p: Option<(f64, f64)>| {
        p.map_or("none swept".to_string(), |(f, a)| {
            format!("{} Hz ({:.1} %)", num_text(f), a)
        })
    };
    match (b.lowest_hz, b.highest_hz, b.kept_deviation_pct) {
        (Some(lo), Some(hi), Some(d)) => format!(
            "{} keeps {} % from {} to {} Hz: every point within +-{:.1} % of {} Hz keeps it; the first points that do not: below {}, above {}{}",
            b.controller,
            num_text(b.keep_pct),
            num_text(lo),
            num_text(hi),
            d,
            num_text(f0),
            side(b.first_below),
            side(b.first_above),
            b.failing_deviation_pct
                .map_or(String::new(), |d| format!(" (|df|/f = {d:.1} % to the nearer, the paper's measure)"))
        ),
        _ => format!(
            "{} does not keep {} % at the design frequency itself ({}): no deviation band; it keeps it at {}",
            b.controller,
            num_text(b.keep_pct),
            side(b.first_below),
            if b.keeping_hz.is_empty() {
                "no swept frequency".to_string()
            } else {
                b.keeping_hz
                    .iter()
                    .map(|[a, c]| if a == c { format!("{} Hz", num_text(*a)) } else { format!("{}-{} Hz", num_text(*a), num_text(*c)) })
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_and_refuse() {
        let r = SweepRange::parse("8:22:1").unwrap();
        assert_eq!(r.points().len(), 15);
        assert_eq!(r.points()[14], 22.0);
        assert_eq!(SweepRange::parse("8:8.35:0.05").unwrap().points().len(), 8);
        for (bad, why) in [
            ("22:8:1", "above TO"),
            ("8:22:0", "STEP must be above 0"),
            ("8:22:-1", "STEP must be above 0"),
            ("1:2000:1", "more than the limit of 1000"),
            ("8:22", "FROM:TO:STEP"),
            ("8:x:1", "TO must be a finite number"),
            ("0:2:1", "FROM must be a frequency of at least"),
        ] {
            let e = SweepRange::parse(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        assert!(SweepRange::parse("1:1000:1").is_ok());
        let e = SweepRange::parse("400:500:10")
            .unwrap()
            .check_nyquist(1000.0)
            .unwrap_err();
        assert!(
            e.contains("500 Hz is at or above half the sample rate"),
            "{e}"
        );
    }

    #[test]
    fn band_walks_out_from_the_design_frequency() {
        let hz: Vec<f64> = (8..=22).map(f64::from).collect();
        //          8   9  10  11  12  13  14  15  16  17  18  19  20  21  22
        let pct = [
            60., 40., 43., 55., 60., 70., 80., 90., 80., 70., 60., 55., 47., 30., 20.,
        ];
        let b = band("x", &hz, &pct, 15.0, 50.0);
        assert_eq!((b.lowest_hz, b.highest_hz), (Some(11.0), Some(19.0)));
        assert_eq!(b.first_below, Some((10.0, 43.0)));
        assert_eq!(b.first_above, Some((20.0, 47.0)));
        assert!((b.failing_deviation_pct.unwrap() - 100.0 / 3.0).abs() < 1e-9);
        assert!((b.kept_deviation_pct.unwrap() - 400.0 / 15.0).abs() < 1e-9);
        assert_eq!(b.keeping_hz, vec![[8.0, 8.0], [11.0, 19.0]]);
        let none = band("x", &hz, &[10.0; 15], 15.0, 50.0);
        assert_eq!(none.lowest_hz, None);
        assert!(none.keeping_hz.is_empty());
        assert_eq!(none.first_below, Some((15.0, 10.0)));
        let all = band("x", &hz, &[90.0; 15], 15.0, 50.0);
        assert_eq!((all.lowest_hz, all.highest_hz), (Some(8.0), Some(22.0)));
        assert_eq!(all.failing_deviation_pct, None);
    }
}
