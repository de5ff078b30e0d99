//! The paper's frequency-deviation experiment: the 15 Hz design against 8-22 Hz (float, fixed point, RTL at a few points, the designed LQR) and its rows of the experiment table.

use crate::error::Result;
use crate::sweep::{self, SweepOptions, SweepRange, SweepResult};
use crate::workpiece_rows::Row;
use avc_design::spec::num_text;
use avc_design::Spec;
use avc_flow::Context;

/// The paper's points of its deviation experiment (the 15 Hz design): (Hz, attenuation %).
/// 15 Hz is its nominal result; 10 and 20 Hz the nearest points below 50 %.
pub const PAPER_POINTS: [(f64, f64); 3] = [(10.0, 43.0), (15.0, 83.0), (20.0, 47.0)];
/// The paper's allowable deviation for 50 %: |dOmega| / Omega = 33.3 %.
pub const PAPER_BAND_PCT: f64 = 33.3;
/// The sweep points that get a row of the experiment table (at least these).
pub const TABLE_HZ: [f64; 8] = [8.0, 10.0, 13.0, 15.0, 17.0, 19.0, 20.0, 22.0];
/// Where the RTL runs under Verilator in the full report.
pub const RTL_HZ: [f64; 3] = [10.0, 15.0, 20.0];
/// Seconds per sweep point: the quick report's runs are shorter (the attenuation window stays 2 s).
pub fn seconds_per_point(quick: bool) -> f64 {
    if quick {
        4.0
    } else {
        10.0
    }
}

const PAPER_15: &str = include_str!("../../examples/paper-15hz.toml");

/// Runs the report's sweep: 8:22:1 on examples/paper-15hz.toml; the RTL at [`RTL_HZ`] when
/// `rtl` is given (the full report).
pub fn measure(quick: bool, rtl: bool, tick: &mut dyn FnMut(f64)) -> Result<SweepResult> {
    let spec = Spec::from_toml(PAPER_15)?;
    let design = avc_design::design(&spec).context("cannot design paper-15hz")?;
    let plan = avc_plan::plan(&spec, &design, avc_plan::PlanKind::Analysed)
        .context("cannot plan paper-15hz")?;
    let range = SweepRange::parse("8:22:1").map_err(avc_flow::FlowError::Message)?;
    let mut subject = sweep::Subject::new(&spec, &design, Some(&plan))?;
    let scratch = std::env::temp_dir().join(format!("avc-hdl-report-sweep-{}", std::process::id()));
    let built = if rtl {
        let flow = avc_flow::Flow::new(spec.clone())?;
        Some(flow.rtl(avc_flow::Hdl::Verilog, None, &scratch)?)
    } else {
        None
    };
    subject.rtl = built.as_ref();
    let o = SweepOptions {
        seconds: seconds_per_point(quick),
        amplitude: spec.workpiece.amplitude,
        fixed: true,
        rtl_points: RTL_HZ.to_vec(),
        keep_pct: 50.0,
    };
    let r = sweep::run(&subject, range, &o, tick);
    let _ = std::fs::remove_dir_all(&scratch);
    r
}

/// The point at the design frequency.
pub fn nominal(r: &SweepResult) -> Option<&sweep::SweepPoint> {
    r.points
        .iter()
        .find(|p| (p.frequency_hz - r.design_hz).abs() < 1e-9)
}

/// Why our attenuation at point `p` differs from the paper's `paper` (the reason column, one line).
pub fn model_note(r: &SweepResult, p: &sweep::SweepPoint, paper: f64) -> String {
    let ours = p.fixed_pct.unwrap_or(p.float_pct);
    let (at, gain0) = nominal(r).map_or(("n/a".to_string(), f64::NAN), |q| {
        (
            format!("{:.1} %", q.fixed_pct.unwrap_or(q.float_pct)),
            q.plant_gain_mm_per_v,
        )
    });
    if (p.frequency_hz - r.design_hz).abs() < 1e-9 {
        format!("in our model (17) the actuator limit binds at the design's own frequency (the row \"attenuation, w = 0.2 V\" at {} Hz measures it); the paper used a model per frequency that it did not print", num_text(r.design_hz))
    } else if ours > paper {
        format!("ours is higher: in (17) the plant's gain at {} Hz is {:.3} mm/V against {:.3} mm/V at {} Hz, so the 0.2 V actuator reaches further, and the fast observer still follows part of an off-frequency disturbance; the paper's workpiece at {} Hz was not (17)", num_text(p.frequency_hz), p.plant_gain_mm_per_v, gain0, num_text(r.design_hz), num_text(p.frequency_hz))
    } else {
        format!("ours is lower: in (17) the actuator limit binds near the design frequency (at {} Hz itself {at} against the paper's 83 %) and the internal model is off by {:+.1} %; the paper used a model per frequency that it did not print", num_text(r.design_hz), p.deviation_pct)
    }
}

/// The band's reason: our nominal figure against the paper's.
pub fn band_note(r: &SweepResult) -> String {
    let at = nominal(r).map_or("n/a".to_string(), |q| {
        format!("{:.1} %", q.fixed_pct.unwrap_or(q.float_pct))
    });
    format!("our 15 Hz design attenuates {at} at its own frequency in (17) against the paper's 83 % (one model for every frequency; the paper used a model per frequency it did not print), so the band around it differs")
}

/// The LQR's reason, from the figures of the point at the design frequency.
pub fn lqr_note(r: &SweepResult) -> String {
    match nominal(r) {
        Some(p) => format!("plant-only LQR, float only: at {} Hz the plant's gain is {:.3} mm/V while the disturbance gives {:.3} mm at {} V, so feedback through the limited actuator without an internal model of the disturbance can do little", num_text(p.frequency_hz), p.plant_gain_mm_per_v, p.amplitude_off_mm, num_text(r.amplitude_v)),
        None => "plant-only LQR, float only: no internal model of the disturbance".into(),
    }
}

/// Rows for the experiment table: a row per [`TABLE_HZ`] point, the band row, the LQR's rows.
pub fn rows(r: &SweepResult) -> Vec<Row> {
    let exp = "designed at 15 Hz, disturbance at f (frequency deviation)";
    let mut rows = Vec::new();
    for p in r
        .points
        .iter()
        .filter(|p| TABLE_HZ.contains(&p.frequency_hz))
    {
        let paper = PAPER_POINTS
            .iter()
            .find(|q| q.0 == p.frequency_hz)
            .map(|q| q.1);
        let ours = p.fixed_pct.unwrap_or(p.float_pct);
        let note = match paper {
            Some(v) if (v - ours).abs() <= 5.0 => {
                format!("within 5 points of the paper ({:+.1})", ours - v)
            }
            Some(v) => format!("{:+.1} points: {}", ours - v, model_note(r, p, v)),
            None => {
                "the paper measured [8, 13] and [19, 22] Hz but printed only 10 and 20 Hz".into()
            }
        };
        let rtl = match (p.rtl_pct, p.rtl_equals_fixed) {
            (Some(x), Some(true)) => {
                format!("; RTL under Verilator {x:.1} %, traces equal the fixed-point model's")
            }
            (Some(x), _) => format!(
                "; RTL under Verilator {x:.1} %, TRACES DIFFER from the fixed-point model's"
            ),
            _ => String::new(),
        };
        rows.push(Row {
            experiment: exp.into(),
            case: format!(
                "AVC at {} Hz ({:+.1} %)",
                num_text(p.frequency_hz),
                p.deviation_pct
            ),
            metric: "attenuation %".into(),
            paper: paper.map_or("not printed".into(), |v| format!("{v} %")),
            paper_value: paper,
            float: Some(p.float_pct),
            fixed: p.fixed_pct,
            note: format!("{note}{rtl}"),
        });
    }
    let band_of = |name: &str| r.bands.iter().find(|b| b.controller == name);
    if let Some(fl) = band_of("AVC float") {
        let fx = band_of("AVC fixed point");
        rows.push(Row {
            experiment: exp.into(),
            case: "largest deviation keeping 50 %, AVC".into(),
            metric: "|df| / f % (to the nearest point below 50 %)".into(),
            paper: format!("{PAPER_BAND_PCT} % (10 Hz: 43 %, 20 Hz: 47 %)"),
            paper_value: Some(PAPER_BAND_PCT),
            float: fl.failing_deviation_pct,
            fixed: fx.and_then(|b| b.failing_deviation_pct),
            note: format!(
                "{}; {}",
                sweep::band_text(fx.unwrap_or(fl), r.design_hz),
                band_note(r)
            ),
        });
    }
    if let Some(b) = band_of("designed LQR") {
        rows.push(Row {
            experiment: exp.into(),
            case: "largest deviation keeping 50 %, designed LQR".into(),
            metric: "|df| / f % (to the nearest point below 50 %)".into(),
            paper: "not measured".into(),
            paper_value: None,
            float: b.failing_deviation_pct,
            fixed: None,
            note: format!("{}; {}", sweep::band_text(b, r.design_hz), lqr_note(r)),
        });
    }
    for p in r
        .points
        .iter()
        .filter(|p| TABLE_HZ.contains(&p.frequency_hz))
    {
        rows.push(Row {
            experiment: exp.into(),
            case: format!("designed LQR at {} Hz", num_text(p.frequency_hz)),
            metric: "attenuation %".into(),
            paper: "not measured".into(),
            paper_value: None,
            float: Some(p.lqr_pct),
            fixed: None,
            note: lqr_note(r),
        });
    }
    rows
}
