//! The independent audit of every plan constant, its mutation tests, and the fixed-vs-float closed-loop bounds.

mod common;

use avc_design::{design, Design, Spec};
use avc_plan::{plan, Coef, Plan, PlanKind};
use common::{example, planned};
use fixed_model::audit::{audit, end_to_end, AuditReport};

/// Every example that designs and plans. paper-as-printed is left out on purpose: its printed
/// observer discretises to an unstable Ao (spectral radius about 1.48), which the planner refuses
/// (no range can be proven), so there is no plan to audit; `examples_plan_or_are_known_refusals`
/// pins that.
const PLANNED: [&str; 13] = [
    "fast-observer-4state",
    "fast-observer-6state",
    "paper-10hz",
    "paper-10hz-mismatch",
    "paper-10hz-offset",
    "paper-14hz",
    "paper-15hz",
    "paper-17hz",
    "paper-frequency-steps",
    "paper-self-tuning",
    "random-3state-2freq",
    "structure-12state",
    "two-channel",
];

fn audited(name: &str) -> (Spec, Design, Plan, AuditReport) {
    let spec = example(name);
    let (d, p) = planned(&spec);
    let report = audit(&spec, &d, &p).expect("audit runs");
    (spec, d, p, report)
}

/// Asserts that the audit of the mutated plan fails, and names exactly `names`.
fn assert_fails_naming(spec: &Spec, d: &Design, p: &Plan, names: &[&str], what: &str) {
    let report = audit(spec, d, p).expect("audit runs");
    let failed = report.failed_names();
    assert!(!report.passed(), "{what}: the audit passed\n{report}");
    let want: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    assert_eq!(failed, want, "{what}: wrong constants named\n{report}");
}

#[test]
fn examples_plan_or_are_known_refusals() {
    let dir = format!("{}/../examples", env!("CARGO_MANIFEST_DIR"));
    let mut found: Vec<String> = std::fs::read_dir(&dir)
        .expect("examples/")
        .filter_map(|e| {
            let path = e.ok()?.path();
            (path.extension()? == "toml").then(|| path.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    found.sort();
    for name in &found {
        let spec = example(name);
        let planned = design(&spec)
            .ok()
            .and_then(|d| plan(&spec, &d, PlanKind::Analysed).ok());
        if name == "paper-as-printed" {
            assert!(
                planned.is_none(),
                "paper-as-printed is expected to be refused"
            );
        } else {
            assert!(planned.is_some(), "{name} no longer plans");
            assert!(
                PLANNED.contains(&name.as_str()),
                "{name} plans but is not audited here: add it to PLANNED and END_TO_END"
            );
        }
    }
}

#[test]
fn every_planned_example_passes_the_audit() {
    for name in PLANNED {
        let (_, d, p, report) = audited(name);
        assert!(report.passed(), "{report}");
        let (n, m, r) = (d.n(), d.m(), d.r());
        let nx = n + r;
        // Every constant is audited: all matrix entries and every scalar.
        let count = |prefix: &str| {
            report
                .entries
                .iter()
                .filter(|e| e.name.starts_with(&format!("{prefix}[")))
                .count()
        };
        assert_eq!(count("ao"), nx * nx, "{name}");
        assert_eq!(count("bo_u"), nx * m, "{name}");
        assert_eq!(count("bo_y"), nx * m, "{name}");
        assert_eq!(count("lambda"), m * r, "{name}");
        assert_eq!(count("psi"), n * r, "{name}");
        assert_eq!(count("f"), m * n, "{name}");
        assert_eq!(count("x_i"), n * n, "{name}");
        assert_eq!(count("f_limit"), m, "{name}");
        assert_eq!(count("h_limit_raw"), m, "{name}");
        for scalar in [
            "adc_lsb_mm",
            "dac_lsb_v",
            "rho",
            "phi_one",
            "alpha_raw",
            "quad_one",
            "t0_samples",
            "dac_offset_code",
            "dac_min",
            "dac_max",
            "adc_min",
            "adc_max",
            "y_format",
            "u_applied_format",
        ] {
            assert!(
                report.entry(scalar).is_some(),
                "{name}: {scalar} not audited"
            );
        }
        // The tolerance is half an LSB plus a float allowance that stays small. In another
        // realization the observer's words also carry the recomputed basis's float error: a
        // mode's eigenvector is only as accurate as its residual over the gap to the next
        // mode, which near two close modes is tens of LSB of the smallest entries.
        let realized = !p.map.is_empty();
        if realized {
            assert_eq!(count("map"), nx * nx, "{name}");
        }
        for e in &report.entries {
            if e.format.is_some() {
                let observer = ["ao[", "bo_u[", "bo_y[", "map["]
                    .iter()
                    .any(|g| e.name.starts_with(g));
                let limit = if realized && observer { 32.0 } else { 0.51 };
                assert!(
                    e.allowed_lsb < limit,
                    "{name}: {} allows {} LSB",
                    e.name,
                    e.allowed_lsb
                );
            }
        }
    }
}

/// The plan's stored ideal values are not what the audit compares against: it recomputes them.
/// Corrupting `Coef::value` (which nothing in the datapath reads) must change nothing.
#[test]
fn the_audit_ignores_the_plans_ideal_values() {
    let spec = example("paper-10hz");
    let (d, mut p) = planned(&spec);
    p.ao[0][0].value *= 3.0;
    p.rho.value = 0.0;
    p.f_limit[0].value = -1.0;
    assert!(audit(&spec, &d, &p).unwrap().passed());
}

/// Flips the top bit (the sign bit) of a coefficient's word, staying inside its format.
fn flip_top_bit(c: &mut Coef) {
    let wl = c.format.word_length;
    let bit = 1i64 << (wl - 1);
    let u = (c.raw & ((bit << 1) - 1)) ^ bit;
    c.raw = if c.format.signed && u & bit != 0 {
        u - (bit << 1)
    } else {
        u
    };
    assert!(c.format.contains(c.raw as i128));
}

/// Every coefficient of the plan with its audit name.
fn coefficients(p: &mut Plan) -> Vec<(String, &mut Coef)> {
    let mut out: Vec<(String, &mut Coef)> = Vec::new();
    let groups: [(&str, &mut Vec<Vec<Coef>>); 8] = [
        ("ao", &mut p.ao),
        ("bo_u", &mut p.bo_u),
        ("bo_y", &mut p.bo_y),
        ("map", &mut p.map),
        ("lambda", &mut p.lambda),
        ("psi", &mut p.psi),
        ("f", &mut p.f),
        ("x_i", &mut p.x_i),
    ];
    for (name, m) in groups {
        for (i, row) in m.iter_mut().enumerate() {
            for (j, c) in row.iter_mut().enumerate() {
                out.push((format!("{name}[{i}][{j}]"), c));
            }
        }
    }
    out.push(("rho".into(), &mut p.rho));
    for (c, k) in p.f_limit.iter_mut().enumerate() {
        out.push((format!("f_limit[{c}]"), k));
    }
    out
}

#[test]
fn doubled_alpha_fails_naming_alpha() {
    // Issue 9: doubling alpha inside the plan gives zero lock-step mismatches (model and RTL read
    // the same word); the audit recomputes alpha from the spec.
    for name in PLANNED {
        let (spec, d, mut p, _) = audited(name);
        p.alpha_raw *= 2;
        assert_fails_naming(&spec, &d, &p, &["alpha_raw"], name);
    }
}

#[test]
fn a_flipped_top_bit_fails_naming_the_coefficient() {
    for name in ["paper-10hz", "two-channel"] {
        let (spec, d, p, _) = audited(name);
        let count = coefficients(&mut p.clone()).len();
        for k in 0..count {
            let mut q = p.clone();
            let label = {
                let mut cs = coefficients(&mut q);
                let (label, c) = &mut cs[k];
                flip_top_bit(c);
                label.clone()
            };
            assert_fails_naming(&spec, &d, &q, &[&label], &format!("{name}: {label}"));
        }
    }
}

/// Every coefficient moved just past its tolerance fails, naming it: one LSB in the design's
/// coordinates (the tolerance is half an LSB there); in a modal realization (two-channel plans
/// in scaled modal coordinates) the observer's words by one more LSB than their allowance.
#[test]
fn a_coefficient_one_lsb_off_fails_naming_it() {
    for name in ["paper-10hz", "two-channel"] {
        let (spec, d, p, report) = audited(name);
        let count = coefficients(&mut p.clone()).len();
        for k in 0..count {
            let mut q = p.clone();
            let label = {
                let mut cs = coefficients(&mut q);
                let (label, c) = &mut cs[k];
                // Away from the recomputed value by more than the allowance. (Towards it, a word
                // already 0.5 LSB off at a rounding tie would still be a correct one.)
                let e = report.entry(label).expect("audited");
                let steps = e.allowed_lsb.floor() as i64 + 1;
                if p.map.is_empty() {
                    assert_eq!(steps, 1, "{name}: {label} allows {} LSB", e.allowed_lsb);
                }
                c.raw += if e.used >= e.value { steps } else { -steps };
                if !c.format.contains(c.raw as i128) {
                    continue;
                }
                label.clone()
            };
            assert_fails_naming(&spec, &d, &q, &[&label], &format!("{name}: {label}"));
        }
    }
}

#[test]
fn scalar_mutations_fail_naming_the_constant() {
    type Mutation = (&'static str, fn(&mut Plan));
    let mutations: [Mutation; 10] = [
        ("t0_samples", |p| p.t0_samples += 1),
        ("t0_samples", |p| p.t0_samples -= 1),
        // paper-10hz: dac_offset_v / dac_lsb = 2621.44, code 2621: +1 is 0.56 off, -1 is 1.44 off.
        ("dac_offset_code", |p| p.dac_offset_code += 1),
        ("dac_offset_code", |p| p.dac_offset_code -= 1),
        ("h_limit_raw[0]", |p| p.h_limit_raw[0] += 1),
        ("dac_min", |p| p.dac_min += 1),
        ("dac_max", |p| p.dac_max -= 1),
        ("adc_max", |p| p.adc_max += 1),
        ("alpha_raw", |p| p.alpha_raw += 1),
        ("phi_one", |p| {
            // phi's format one bit narrower (frac one less) would change ONE: keep the word
            // length and move the binary point instead, so 1.0 no longer fits.
            p.phi.format.integer_length = 0;
            p.one_minus_phi1.format.integer_length = 0;
        }),
    ];
    let spec = example("paper-10hz");
    let (d, p) = planned(&spec);
    for (name, mutate) in mutations {
        let mut q = p.clone();
        mutate(&mut q);
        let report = audit(&spec, &d, &q).unwrap();
        assert!(
            report.failed_names().contains(&name.to_string()),
            "{name}: not named\n{report}"
        );
    }
}

#[test]
fn every_example_catches_t0_and_offset_off_by_one() {
    for name in PLANNED {
        let (spec, d, p, report) = audited(name);
        let mut q = p.clone();
        q.t0_samples += 1;
        assert_fails_naming(&spec, &d, &q, &["t0_samples"], name);
        // One code away from the exact offset: at least 1 code off afterwards.
        let e = report.entry("dac_offset_code").unwrap();
        let mut q = p.clone();
        q.dac_offset_code += if e.used >= e.value { 1 } else { -1 };
        assert_fails_naming(&spec, &d, &q, &["dac_offset_code"], name);
    }
}

#[test]
fn a_wrong_io_scaling_fails_on_the_folded_coefficients() {
    // A plan made for another DAC full scale: every coefficient folded with dac_lsb moves.
    let spec = example("paper-10hz");
    let (d, _) = planned(&spec);
    let mut other = spec.clone();
    other.io.dac_full_scale_v *= 1.001;
    let p = plan(&other, &d, PlanKind::Analysed).unwrap();
    let failed = audit(&spec, &d, &p).unwrap().failed_names();
    for name in [
        "bo_u[0][0]",
        "lambda[0][0]",
        "f[0][0]",
        "f_limit[0]",
        "h_limit_raw[0]",
    ] {
        assert!(
            failed.contains(&name.to_string()),
            "{name} not named: {failed:?}"
        );
    }
    assert!(!failed
        .iter()
        .any(|n| n.starts_with("psi") || n.starts_with("x_i")));
}

/// Per example: the largest |u_fixed - u_float| in DAC LSB and |attenuation_fixed - attenuation_float|
/// allowed over 10 s at the spec's amplitude (attenuation over the last 2 s). Not a derived bound:
/// the fixed and float loops run on their own trajectories, so the difference includes the loop's
/// response to the coefficient quantisation and the ADC/DAC rounding, which no bound here covers.
/// Measured on every planned example (commit of this test); each tolerance is today's figure plus
/// 50 % rounded up to a whole LSB, and twice today's attenuation difference rounded up to the
/// next 0.0005 (at least 0.0005, i.e. 0.05 percentage points).
const END_TO_END: [(&str, f64, f64); 11] = [
    // (name, u tolerance in DAC LSB, attenuation tolerance)   today: u LSB, attenuation diff
    ("fast-observer-4state", 2.0, 0.0005), // 0.89, 0.000037
    ("fast-observer-6state", 2.0, 0.0005), // 1.01, 0.000002
    ("paper-10hz", 19.0, 0.0005),          // 12.37, 0.000153
    ("paper-10hz-mismatch", 17.0, 0.0025), // 11.22, 0.001096
    ("paper-10hz-offset", 16.0, 0.0005),   // 10.21, 0.000132
    ("paper-14hz", 28.0, 0.002),           // 18.63, 0.000821
    ("paper-15hz", 28.0, 0.0025),          // 18.04, 0.001049
    ("paper-17hz", 28.0, 0.003),           // 18.47, 0.001289
    ("random-3state-2freq", 3.0, 0.0005),  // 1.45, 0.0000011
    ("structure-12state", 2.0, 0.001),     // 0.88, 0.000173
    // Scaled modal coordinates with 18-bit coefficients (the design's needed 25): the law's
    // 18-bit lambda moves lx by a few codes, so u strays further from the float loop's while
    // the attenuation stays as close.
    ("two-channel", 42.0, 0.0005), // 27.41, 0.000142 (worst of the two outputs)
];

#[test]
fn fixed_loop_stays_near_the_float_loop() {
    for (name, u_tol, att_tol) in END_TO_END {
        let spec = example(name);
        let (d, p) = planned(&spec);
        let e = end_to_end(&spec, &d, &p, 10.0).expect("closed-loop runs");
        println!(
            "{name}: max |u_fixed - u_float| = {:.2} DAC LSB (tolerance {u_tol}), attenuation float {:?} fixed {:?}, diff {:.6} (tolerance {att_tol})",
            e.max_u_diff_lsb,
            e.attenuation_float,
            e.attenuation_fixed,
            e.attenuation_diff()
        );
        assert!(
            e.max_u_diff_lsb <= u_tol,
            "{name}: |u_fixed - u_float| = {} DAC LSB > {u_tol}",
            e.max_u_diff_lsb
        );
        assert!(
            e.attenuation_diff() <= att_tol,
            "{name}: attenuation differs by {} > {att_tol}",
            e.attenuation_diff()
        );
    }
}

/// The discrete observer's words are checked against the audit's own DARE solve: a design made
/// with a measurement noise 0.1 % off (so its S, K and Ao are the solution of another equation)
/// fails on ao and bo_y, while the allowance for the design's float error stays near one LSB
/// (measured with the half LSB: 0.50 for both fast-observer plants; structure-12state ao 1.31,
/// bo_y 0.51: its 18 x 18 DARE is worse conditioned, radius 0.998).
#[test]
fn the_audit_solves_the_discrete_riccati_equation_itself() {
    for name in [
        "fast-observer-4state",
        "fast-observer-6state",
        "structure-12state",
    ] {
        let (spec, _, _, report) = audited(name);
        assert!(report.passed(), "{report}");
        // In the design's own coordinates, so the words are Ao and K themselves.
        let mut own = spec.clone();
        own.hardware.realization = avc_design::spec::Realization::Design;
        let (d, p) = planned(&own);
        let report = audit(&own, &d, &p).expect("audit runs");
        assert!(report.passed(), "{report}");
        let allowed = |prefix: &str| {
            report
                .entries
                .iter()
                .filter(|e| e.name.starts_with(prefix))
                .map(|e| e.allowed_lsb)
                .fold(0.0, f64::max)
        };
        let (ao, bo_u, bo_y) = (allowed("ao["), allowed("bo_u["), allowed("bo_y["));
        println!("{name}: allowed ao {ao:.4}, bo_u {bo_u:.4}, bo_y {bo_y:.4} LSB");
        assert!(bo_u < 0.51, "{name}: bo_u allowance {bo_u} LSB");
        assert!(ao < 2.0 && bo_y < 2.0, "{name}: ao {ao}, bo_y {bo_y} LSB");
        let mut other = own.clone();
        let v = other.design.observer_measurement_noise.as_mut().expect("V");
        v[0] *= 1.001;
        let report = audit(&other, &d, &p).expect("audit runs");
        let failed = report.failed_names();
        assert!(
            failed.iter().any(|n| n.starts_with("ao["))
                && failed.iter().any(|n| n.starts_with("bo_y["))
                && failed
                    .iter()
                    .all(|n| n.starts_with("ao[") || n.starts_with("bo_y[")),
            "{name}: {failed:?}"
        );
    }
}
