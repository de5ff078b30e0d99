//! Section 4.4 (self-tuning) renders from a stored result: a small typed result stored as JSON and read back renders the same Markdown, HTML and plots, with every table and target in it.

use avc_experiments::self_tuning::{
    Controller, EngineKind, ScenarioResult, SegmentRow, Switching, TunedTrace,
};
use avc_experiments::self_tuning_paper::{targets, SelfTuning};
use avc_report::data::Report;
use avc_report::self_tuning::{DesignResources, SelfTuningSection, PLOTS};

fn stored_report() -> Report {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../docs/report/paper-10hz/report/report.json"
    );
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn trace(hz: &[f64]) -> TunedTrace {
    TunedTrace {
        every: 10,
        sample_rate_hz: 1000.0,
        disturbance_hz: hz.to_vec(),
        member_hz: hz.iter().map(|h| h.max(15.0)).collect(),
        estimate_hz: hz
            .iter()
            .enumerate()
            .map(|(k, h)| (k > 2).then_some(*h))
            .collect(),
    }
}

fn scenario(amplitude: f64, noise_mm: f64, engine: EngineKind) -> ScenarioResult {
    let seg = |hz: f64, start: f64, host: f64| SegmentRow {
        hz,
        start_s: start,
        end_s: start + 3.0,
        window_s: 1.5,
        amplitude_off_mm: 0.0221,
        never_pct: Some(82.5),
        host_pct: Some(host),
        self_tuned_pct: Some(host - 0.4),
        self_tuned_member_hz: Some(hz),
    };
    ScenarioResult {
        scenario: format!("steps 18->17 Hz, {amplitude} V"),
        amplitude_v: amplitude,
        noise_mm,
        engine,
        samples: 6000,
        clocks_compared: if engine == EngineKind::Model {
            0
        } else {
            3 * 6000 * 1200
        },
        delay_ms: 200.0,
        controllers: Controller::ALL.to_vec(),
        segments: vec![seg(18.0, 0.0, 94.5), seg(17.0, 3.0, 95.0)],
        switching: Some(Switching {
            to_right_ms: vec![Some(288.0), Some(273.0)],
            changes_per_step: vec![1, 2],
            changes: 3,
            steady_changes: 0,
            error_mean_hz: Some(0.021),
            error_max_hz: 0.063,
            invalid_settled: 0,
            tracking_pct: 98.6,
        }),
        state_clamped: Some(0),
        trace: None,
    }
}

fn section() -> SelfTuningSection {
    let r = stored_report();
    let mut st = SelfTuning {
        spec: "paper-self-tuning".into(),
        quick: true,
        steps: vec![
            scenario(0.05, 0.0, EngineKind::Model),
            scenario(0.2, 0.0, EngineKind::Model),
        ],
        noisy: vec![scenario(0.05, 0.01, EngineKind::Model)],
        chirp: vec![ScenarioResult {
            segments: Vec::new(),
            ..scenario(0.05, 0.0, EngineKind::Model)
        }],
        rtl: Some(scenario(0.05, 0.0, EngineKind::RtlAndModel)),
        targets: Vec::new(),
    };
    st.targets = targets(&st);
    let design = |what: &str, spec: &str| DesignResources {
        design: what.into(),
        spec: spec.into(),
        xc5v: r.resources.xc5v.clone(),
        ecp5: None,
        clocks_per_sample: 1000,
        sample_period_clocks: 40_000,
    };
    SelfTuningSection {
        results: st,
        resources: vec![
            design("coefficient bank (host-written)", "paper-frequency-steps"),
            design("coefficient table", "paper-self-tuning"),
        ],
    }
}

fn data() -> avc_report::ReportData {
    let mut r = stored_report();
    r.self_tuning = Some(section());
    for (f, t) in PLOTS {
        r.plots.push(avc_report::data::PlotRef {
            file: f.into(),
            title: t.into(),
        });
    }
    let spectra = vec![Default::default(); r.robustness.spectra.len()];
    let steps: Vec<f64> = (0..600)
        .map(|k| if k < 300 { 18.0 } else { 17.0 })
        .collect();
    let chirp: Vec<f64> = (0..600).map(|k| 14.0 + k as f64 / 300.0).collect();
    // Short closed-loop curves for the main plots, as render_stored.rs keeps them.
    let mut off = avc_experiments::workpiece_rows::Trace::default();
    let mut fixed = off.clone();
    for k in 0..200 {
        let y = (2.0 * std::f64::consts::PI * 10.0 * k as f64 * 1e-3).sin();
        off.y.push(vec![y]);
        fixed.y.push(vec![0.3 * y]);
        for tr in [&mut off, &mut fixed] {
            tr.u.push(vec![0.1 * y]);
            tr.phi1.push(1.0);
            tr.phi2.push(1.0);
            tr.h_sat.push(false);
            tr.f_sat.push(false);
            tr.in_si.push(true);
        }
    }
    avc_report::ReportData {
        report: r,
        samples: 200,
        curves: avc_report::data::Curves {
            sample_rate_hz: 1000.0,
            off,
            fixed,
            h_limit: 0.15,
            f_limit: 0.05,
            inner: false,
            spectra,
            self_tuning: vec![
                (PLOTS[0].0.into(), trace(&steps)),
                (PLOTS[1].0.into(), trace(&chirp)),
            ],
        },
    }
}

#[test]
fn the_section_renders_from_a_stored_result_with_its_tables_targets_and_plots() {
    let data = data();
    let files = avc_report::render(&data).expect("renders");
    let stored = serde_json::to_string(&data).unwrap();
    let back: avc_report::ReportData = serde_json::from_str(&stored).unwrap();
    assert_eq!(avc_report::render(&back).expect("renders"), files);
    let file =
        |n: &str| String::from_utf8(files.iter().find(|f| f.0 == n).unwrap().1.clone()).unwrap();
    let md = file("report.md");
    for want in [
        "### 4.4 Self-tuning on the chip (issue 23)",
        "| 0.05 V | 18 Hz | 0.02210 | 82.5 | 94.5 | 94.1 | -0.4 | 18 Hz |",
        "| 0.2 V | 17 Hz |",
        "| steps 18->17 Hz, 0.05 V | 288, 273 | 1, 2 | 0 | 0.021 / 0.063 | 98.6 % | 0 |",
        "every output port equal to the clock-level reference's on all 21600000 clocks",
        "| self-tuned attenuation at most 2 points below host-retuned per segment (0.05 V and 0.2 V) | met |",
        "| state_clamped never set | met | 0 in all runs |",
        "![self-tuned: active member and estimate",
        "| coefficient table | `paper-self-tuning` |",
    ] {
        assert!(md.contains(want), "report.md lacks {want:?}");
    }
    let html = file("report.html");
    assert!(html.contains("<h3>4.4 Self-tuning on the chip (issue 23)</h3>"));
    assert!(html.contains("<svg id=\"plot-self-tuning-steps\""));
    assert!(file(PLOTS[1].0).contains("active member"));
    // report.json holds the section and reads back to the same bytes.
    let json = file("report.json");
    let r: Report = serde_json::from_str(&json).unwrap();
    assert_eq!(avc_report::files::json(&r).unwrap(), json);
    assert!(r.self_tuning.is_some());
}
