//! Renders the checked-in report (docs/report/paper-10hz/report) from its stored report.json, without measuring, and compares every text file with the checked-in rendering.

use avc_report::data::Report;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn stored() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs/report/paper-10hz/report")
}

fn read(name: &str) -> String {
    let p = stored().join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

fn report() -> Report {
    serde_json::from_str(&read("report.json")).expect("report.json deserialises into Report")
}

/// The closed loop the plots show: 10 s of the default spec (paper-10hz) at its sample rate.
fn samples() -> usize {
    let spec = avc_design::Spec::default_spec();
    (report().accuracy.seconds * avc_design::workpiece::sample_rate_hz(&spec)).round() as usize
}

#[test]
fn report_json_reads_back_to_the_same_bytes() {
    let r = report();
    assert_eq!(avc_report::files::json(&r).unwrap(), read("report.json"));
}

/// The JSON paths of every null in `v` (a figure is either a number or absent, never null).
fn nulls(v: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null => out.push(path.to_string()),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                nulls(x, &format!("{path}[{i}]"), out);
            }
        }
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                nulls(x, &format!("{path}.{k}"), out);
            }
        }
        _ => {}
    }
}

#[test]
fn report_json_holds_no_null() {
    let v: serde_json::Value = serde_json::from_str(&read("report.json")).unwrap();
    let mut found = Vec::new();
    nulls(&v, "report", &mut found);
    assert!(
        found.is_empty(),
        "null fields in the stored report.json: {found:?}"
    );
    // The same for a result rendered from it: serialising a Report never writes null.
    let again: serde_json::Value =
        serde_json::from_str(&avc_report::files::json(&report()).unwrap()).unwrap();
    nulls(&again, "report", &mut found);
    assert!(
        found.is_empty(),
        "null fields after a round trip: {found:?}"
    );
}

#[test]
fn markdown_and_html_render_from_the_stored_result_as_checked_in() {
    let r = report();
    let svgs: BTreeMap<String, String> = r
        .plots
        .iter()
        .map(|p| (p.file.clone(), read(&p.file)))
        .collect();
    assert_eq!(
        svgs.len(),
        11,
        "the stored report's eleven plots (two of them self-tuning), each read from its file"
    );
    let (md, html) = avc_report::files::pages(&r, samples(), &svgs);
    assert_eq!(md, read("report.md"));
    assert_eq!(html, read("report.html"));
}

#[test]
fn a_measured_result_round_trips_through_json_and_renders_the_same_files() {
    // A small stored result: the checked-in figures with short curves (what `measure` keeps
    // for the plots), serialised and read back: rendering it twice gives the same bytes.
    let mut off = avc_experiments::workpiece_rows::Trace::default();
    let mut fixed = off.clone();
    for k in 0..200 {
        let t = k as f64 * 1e-3;
        let y = (2.0 * std::f64::consts::PI * 10.0 * t).sin();
        off.y.push(vec![y]);
        fixed.y.push(vec![0.3 * y]);
        for tr in [&mut off, &mut fixed] {
            tr.u.push(vec![0.1 * y]);
            tr.phi1.push(1.0);
            tr.phi2.push(1.0);
            tr.h_sat.push(false);
            tr.f_sat.push(k % 50 == 0);
            tr.in_si.push(true);
        }
    }
    let r = report();
    let spectra = vec![Default::default(); r.robustness.spectra.len()];
    let data = avc_report::ReportData {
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
            self_tuning: Vec::new(),
        },
    };
    let files = avc_report::render(&data).expect("renders");
    let stored = serde_json::to_string(&data).unwrap();
    let back: avc_report::ReportData = serde_json::from_str(&stored).unwrap();
    assert_eq!(avc_report::render(&back).expect("renders"), files);
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(&names[..3], ["report.md", "report.html", "report.json"]);
    assert_eq!(files.len(), 3 + data.report.plots.len());
    assert_eq!(String::from_utf8_lossy(&files[2].1), read("report.json"));
}
