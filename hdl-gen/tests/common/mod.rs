//! Hand-built plausible plans for the tests (until and besides `avc_plan::plan`).
#![allow(dead_code)]

use avc_design::spec::{AllKeyword, HardwareSpec, LawForm, Multipliers};
use avc_plan::format::Format;
use avc_plan::{Coef, CoefficientReport, Plan, PlanKind, SignalPlan};

/// Deterministic pseudo-random numbers in [-1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    pub fn int(&mut self, lo: i128, hi: i128) -> i128 {
        let span = (hi - lo + 1) as f64;
        (lo + ((self.next_f64() + 1.0) / 2.0 * span) as i128).min(hi)
    }
}

/// An 18-bit signed coefficient with as many fraction bits as its value allows.
pub fn coef(value: f64) -> Coef {
    let bits = 18u32;
    let mut il = 1i32;
    while value.abs() >= (2f64).powi(il - 1) * 0.999 {
        il += 1;
    }
    while il > -20 && value.abs() < (2f64).powi(il - 2) {
        il -= 1;
    }
    let format = Format::signed(bits, il);
    let raw = avc_plan::format::quantise(value, format) as i64;
    Coef { value, format, raw }
}

fn sig(format: Format) -> SignalPlan {
    SignalPlan {
        format,
        bound: format.max_value(),
        error: 0.0,
    }
}

fn matrix(rng: &mut Lcg, rows: usize, cols: usize, scale: f64) -> Vec<Vec<Coef>> {
    (0..rows)
        .map(|_| (0..cols).map(|_| coef(rng.next_f64() * scale)).collect())
        .collect()
}

/// A small plan with plausible formats: states and law signals <+/-24,16> (frac 8), phi <+17,1>.
pub fn small_plan(name: &str, n: usize, m: usize, r: usize, form: LawForm, seed: u64) -> Plan {
    let mut rng = Lcg(seed);
    let nx = n + r;
    let word = Format::signed(24, 16);
    let phi = Format::unsigned(17, 1);
    let mut ao = matrix(&mut rng, nx, nx, 0.3);
    // A structural zero: its product is left out.
    ao[0][nx - 1] = coef(0.0);
    Plan {
        name: name.to_string(),
        kind: PlanKind::Analysed,
        n,
        m,
        r,
        form,
        ao,
        bo_u: matrix(&mut rng, nx, m, 0.002),
        bo_y: matrix(&mut rng, nx, m, 0.01),
        coordinates: avc_plan::Coordinates::Design,
        map: Vec::new(),
        realization: None,
        lambda: matrix(&mut rng, m, r, 1.5),
        psi: matrix(&mut rng, n, r, 1.0),
        f: matrix(&mut rng, m, n, 3.0),
        x_i: matrix(&mut rng, n, n, 0.5),
        rho: coef((-0.0043f64).exp()),
        f_limit: (0..m).map(|_| coef(655.0)).collect(),
        h_limit_raw: (0..m).map(|_| 655 << 8).collect(),
        alpha_raw: (0.1 * 65536.0f64).round() as i64,
        t0_samples: 3,
        dac_offset_code: 2621,
        dac_min: -32768,
        dac_max: 32767,
        adc_min: -32768,
        adc_max: 32767,
        y: Format::signed(16, 16),
        u_applied: Format::signed(17, 17),
        xhat: (0..nx).map(|_| sig(word)).collect(),
        xphys: Vec::new(),
        phi: sig(phi),
        lx: (0..m).map(|_| sig(word)).collect(),
        psi_xi: (0..n).map(|_| sig(word)).collect(),
        phi_psi_xi: (0..n).map(|_| sig(word)).collect(),
        w: (0..n).map(|_| sig(word)).collect(),
        fw: (0..m).map(|_| sig(word)).collect(),
        one_minus_phi1: sig(Format::unsigned(17, 1)),
        h_term: (0..m).map(|_| sig(word)).collect(),
        u: (0..m).map(|_| sig(word)).collect(),
        xw: (0..n).map(|_| sig(word)).collect(),
        quad: sig(Format::signed(32, 24)),
        output_error_bound: 0.3,
        output_error_budget: 0.5,
        coefficient_report: CoefficientReport {
            observer_radius_ideal: 0.9,
            observer_radius_quantised: 0.9,
            observer_eig_shift: 0.0,
            closed_loop_radius_quantised: [0.9, 0.9],
            closed_loop_radius_ideal: [0.9, 0.9],
            coefficient_bits: 18,
            coefficient_words: 0,
        },
        notes: vec![],
        state_guard: false,
    }
}

/// `plan` kept in another basis: a random map back to the physical estimates (the generator
/// and the reference take any map; the plan's own are modal).
pub fn with_map(mut plan: Plan, seed: u64) -> Plan {
    let mut rng = Lcg(seed);
    let nx = plan.n + plan.r;
    plan.map = matrix(&mut rng, nx, nx, 1.0 / nx as f64);
    plan.xphys = (0..nx).map(|_| sig(Format::signed(24, 16))).collect();
    plan.coordinates = avc_plan::Coordinates::Modal;
    plan
}

pub fn plan_m1() -> Plan {
    small_plan("small-m1", 2, 1, 2, LawForm::Inner, 7)
}

pub fn plan_m2() -> Plan {
    small_plan("small-m2", 2, 2, 4, LawForm::Outer, 11)
}

pub fn hw(multipliers: Option<u32>, latency: u32) -> HardwareSpec {
    HardwareSpec {
        multipliers: match multipliers {
            Some(k) => Multipliers::Count(k),
            None => Multipliers::All(AllKeyword::All),
        },
        multiplier_latency: latency,
        // The latency is a property of the pipelined ("space") multiplier; latency 3 takes the
        // default, products in pieces.
        multiplier_split: if latency == 3 {
            avc_design::spec::MultiplierSplit::Time
        } else {
            avc_design::spec::MultiplierSplit::Space
        },
        ..HardwareSpec::default()
    }
}

/// The default spec and its plan.
pub fn default_plan() -> (avc_design::Spec, Plan) {
    let spec = avc_design::Spec::default_spec();
    let d = avc_design::design(&spec).expect("the default spec designs");
    let p = avc_plan::plan(&spec, &d, PlanKind::Analysed).expect("the default spec plans");
    (spec, p)
}

/// The controller of the plan crate's documentation, transcribed step by step on raw integers:
/// the reference the IR and the RTL are held against in these tests.
#[derive(Debug, Clone)]
pub struct Reference {
    pub xhat: Vec<i128>,
    pub phi1: i128,
    pub phi2: i128,
    pub counter: u64,
    pub in_si: bool,
    pub dac: Vec<i128>,
    pub h_sat: Vec<bool>,
    pub f_sat: Vec<bool>,
}

/// What the controller shows at a strobe.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shown {
    pub dac: Vec<i128>,
    pub phi1: i128,
    pub phi2: i128,
    pub in_si: bool,
    pub h_sat: Vec<bool>,
    pub f_sat: Vec<bool>,
}

use avc_plan::format::round_half_up as rnd;

/// Exact sum of (raw, frac) terms aligned to the largest frac.
fn exact_sum(terms: &[(i128, i32)]) -> (i128, i32) {
    let f = terms.iter().map(|t| t.1).max().unwrap_or(0);
    (terms.iter().map(|&(r, tf)| r << (f - tf)).sum(), f)
}

fn fr(s: &SignalPlan) -> i32 {
    s.format.frac()
}

fn check(s: &SignalPlan, raw: i128, what: &str) -> i128 {
    assert!(
        s.format.contains(raw),
        "{what} = {raw} overflows {}",
        s.format
    );
    raw
}

impl Reference {
    pub fn reset(p: &Plan) -> Self {
        Reference {
            xhat: vec![0; p.n + p.r],
            phi1: p.phi_one() as i128,
            phi2: p.phi_one() as i128,
            counter: 0,
            in_si: true,
            dac: vec![p.dac_offset_code as i128; p.m],
            h_sat: vec![false; p.m],
            f_sat: vec![false; p.m],
        }
    }

    /// One strobe: returns what is shown, then updates the state (steps 1 to 4).
    pub fn step(&mut self, p: &Plan, enable: bool, adc: &[i128]) -> Shown {
        let shown = Shown {
            dac: if enable {
                self.dac.clone()
            } else {
                vec![p.dac_offset_code as i128; p.m]
            },
            phi1: self.phi1,
            phi2: self.phi2,
            in_si: self.in_si,
            h_sat: self.h_sat.clone(),
            f_sat: self.f_sat.clone(),
        };
        let u_applied: Vec<i128> = shown
            .dac
            .iter()
            .map(|d| d - p.dac_offset_code as i128)
            .collect();
        self.update(p, enable, adc, &u_applied);
        shown
    }

    /// Steps 2 to 4 of the documentation.
    #[allow(clippy::needless_range_loop)] // one index runs over several parallel per-signal arrays
    pub fn update(&mut self, p: &Plan, enable: bool, adc: &[i128], u_applied: &[i128]) {
        let (n, m, r) = (p.n, p.m, p.r);
        let nx = n + r;
        let xf: Vec<i32> = p.xhat.iter().map(fr).collect();
        let mut xn = vec![0i128; nx];
        for i in 0..nx {
            let mut t = Vec::new();
            for j in 0..nx {
                t.push((
                    p.ao[i][j].raw as i128 * self.xhat[j],
                    p.ao[i][j].format.frac() + xf[j],
                ));
            }
            for c in 0..m {
                t.push((
                    p.bo_u[i][c].raw as i128 * u_applied[c],
                    p.bo_u[i][c].format.frac() + p.u_applied.frac(),
                ));
                t.push((
                    p.bo_y[i][c].raw as i128 * adc[c],
                    p.bo_y[i][c].format.frac() + p.y.frac(),
                ));
            }
            let (s, f) = exact_sum(&t);
            xn[i] = check(&p.xhat[i], rnd(s, f, xf[i]), "xhat");
        }
        self.xhat = xn;
        let pf = fr(&p.phi);
        let one = p.phi_one() as i128;
        if !enable {
            self.phi1 = one;
            self.phi2 = one;
            self.counter = 0;
        } else {
            if self.counter >= p.t0_samples && self.in_si {
                let rf = p.rho.format.frac();
                let rho = p.rho.raw as i128;
                let old2 = self.phi2;
                self.phi1 = check(&p.phi, rnd(self.phi1 * rho, pf + rf, pf), "phi1");
                if old2 > p.alpha_raw as i128 {
                    self.phi2 = check(&p.phi, rnd(old2 * rho, pf + rf, pf), "phi2");
                }
            }
            self.counter = (self.counter + 1).min(p.t0_samples);
        }
        let (phi1, phi2) = (self.phi1, self.phi2);
        // The physical estimates: the state, or narrow(map xhat) in another realization.
        let (phys, pfr): (Vec<i128>, Vec<i32>) = if p.map.is_empty() {
            (self.xhat.clone(), xf.clone())
        } else {
            let v = (0..nx)
                .map(|i| {
                    let t: Vec<_> = (0..nx)
                        .map(|j| {
                            (
                                p.map[i][j].raw as i128 * self.xhat[j],
                                p.map[i][j].format.frac() + xf[j],
                            )
                        })
                        .collect();
                    let (s, f) = exact_sum(&t);
                    check(&p.xphys[i], rnd(s, f, fr(&p.xphys[i])), "xphys")
                })
                .collect();
            (v, p.xphys.iter().map(fr).collect())
        };
        let zhat = &phys[..n];
        let xihat = &phys[n..];
        let xf = &pfr;
        let xif = &pfr[n..];
        let mut lx = vec![0; m];
        for c in 0..m {
            let t: Vec<_> = (0..r)
                .map(|i| {
                    (
                        p.lambda[c][i].raw as i128 * xihat[i],
                        p.lambda[c][i].format.frac() + xif[i],
                    )
                })
                .collect();
            let (s, f) = exact_sum(&t);
            lx[c] = check(&p.lx[c], rnd(s, f, fr(&p.lx[c])), "lx");
        }
        let mut w = vec![0; n];
        for i in 0..n {
            let t: Vec<_> = (0..r)
                .map(|j| {
                    (
                        p.psi[i][j].raw as i128 * xihat[j],
                        p.psi[i][j].format.frac() + xif[j],
                    )
                })
                .collect();
            let (s, f) = exact_sum(&t);
            let psi_xi = check(&p.psi_xi[i], rnd(s, f, fr(&p.psi_xi[i])), "psi_xi");
            let pp = check(
                &p.phi_psi_xi[i],
                rnd(phi1 * psi_xi, pf + fr(&p.psi_xi[i]), fr(&p.phi_psi_xi[i])),
                "phi_psi_xi",
            );
            let (d, df) = exact_sum(&[(zhat[i], xf[i]), (-pp, fr(&p.phi_psi_xi[i]))]);
            w[i] = check(&p.w[i], rnd(d, df, fr(&p.w[i])), "w");
        }
        let omp = one - phi1; // exact, phi's frac
        let omp = rnd(omp, pf, fr(&p.one_minus_phi1));
        for c in 0..m {
            let t: Vec<_> = (0..n)
                .map(|i| {
                    (
                        p.f[c][i].raw as i128 * w[i],
                        p.f[c][i].format.frac() + fr(&p.w[i]),
                    )
                })
                .collect();
            let (s, f) = exact_sum(&t);
            let fwf = fr(&p.fw[c]);
            let fw = check(&p.fw[c], rnd(s, f, fwf), "fw");
            let f_lim = rnd(
                p.f_limit[c].raw as i128 * phi2,
                p.f_limit[c].format.frac() + pf,
                fwf,
            );
            let fsat = fw.clamp(-f_lim, f_lim);
            self.f_sat[c] = fw != fsat;
            let h = p.h_limit_raw[c] as i128;
            let hf = fr(&p.h_term[c]);
            let uf = fr(&p.u[c]);
            let u = match p.form {
                LawForm::Inner => {
                    let hsat = lx[c].clamp(-h, h);
                    self.h_sat[c] = hsat != lx[c];
                    let ht = check(
                        &p.h_term[c],
                        rnd(omp * hsat, fr(&p.one_minus_phi1) + fr(&p.lx[c]), hf),
                        "h_term",
                    );
                    let (s, f) = exact_sum(&[(ht, hf), (fsat, fwf)]);
                    check(&p.u[c], rnd(s, f, uf), "u")
                }
                LawForm::Outer => {
                    let ht = check(
                        &p.h_term[c],
                        rnd(omp * lx[c], fr(&p.one_minus_phi1) + fr(&p.lx[c]), hf),
                        "h_term",
                    );
                    let (s, f) = exact_sum(&[(ht, hf), (fsat, fwf)]);
                    let s = check(&p.u[c], rnd(s, f, uf), "s");
                    let u = s.clamp(-h, h);
                    self.h_sat[c] = u != s;
                    u
                }
            };
            self.dac[c] = (rnd(u, uf, 0) + p.dac_offset_code as i128)
                .clamp(p.dac_min as i128, p.dac_max as i128);
        }
        let mut q = Vec::new();
        for i in 0..n {
            let t: Vec<_> = (0..n)
                .map(|j| {
                    (
                        p.x_i[i][j].raw as i128 * w[j],
                        p.x_i[i][j].format.frac() + fr(&p.w[j]),
                    )
                })
                .collect();
            let (s, f) = exact_sum(&t);
            let xw = check(&p.xw[i], rnd(s, f, fr(&p.xw[i])), "xw");
            q.push((w[i] * xw, fr(&p.w[i]) + fr(&p.xw[i])));
        }
        let (s, f) = exact_sum(&q);
        let quad = check(&p.quad, rnd(s, f, fr(&p.quad)), "quad");
        let phi2_sq = rnd(phi2 * phi2, 2 * pf, fr(&p.quad));
        self.in_si = quad <= phi2_sq;
    }
}

/// Runs a required tool; a missing tool fails the test loudly, never skips it.
pub fn run_tool(cmd: &mut std::process::Command, what: &str) -> std::process::Output {
    match cmd.output() {
        Ok(o) => o,
        Err(e) => panic!(
            "{what} could not be run ({e}); it is required for this test (apt-get install {what})"
        ),
    }
}

/// `verilator --lint-only -Wall` on `path` must succeed and print nothing.
pub fn assert_lint_silent(tag: &str, path: &std::path::Path) {
    let out = run_tool(
        std::process::Command::new("verilator")
            .arg("--lint-only")
            .arg("-Wall")
            .arg(path),
        "verilator",
    );
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success() && text.trim().is_empty(),
        "verilator -Wall on {tag} ({}):\n{text}",
        path.display()
    );
}
