//! The saturated output-regulation design of the paper: regulator equations, Psi, Riccati, Kalman, SI, discretisation.

use crate::discrete::DiscreteObserver;
use crate::error::{DesignError, Result};
use crate::linalg::{
    self, block, care, care_terms, complex_rank_margin, eigenvalues, exosystem_discretise,
    lyapunov, relative_residual, solve_square, spectral_abscissa, spectral_radius, sylvester, term,
    to_complex, zoh, Mat,
};
use crate::spec::{matrix, LawSpec, ObserverKind, Plant, Spec};
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

mod steps;
use steps::{observer, psi, regulator, state_feedback, Log};

/// One equation's residual, relative to the size of its terms.
#[derive(Debug, Clone, Serialize)]
pub struct Residual {
    pub equation: String,
    pub relative: f64,
}

/// Everything the later layers need, in the conventions of BRIEF sections 3 and 4.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct Design {
    pub name: String,
    pub plant: Plant,
    pub Omega: Mat,
    pub Phi: Mat,
    pub Lambda: Mat,
    pub Psi: Mat,
    pub Pi: Mat,
    pub F: Mat,
    pub X_I: Mat,
    /// The observer's design (`design.observer`): Ao, Bo_u, Bo_y below come from it.
    pub observer: Observer,
    pub Ao: Mat,
    pub Bo_u: Mat,
    pub Bo_y: Mat,
    pub Ad: Mat,
    pub Bd: Mat,
    pub Pd: Mat,
    pub S: Mat,
    /// exp(-gamma Ts): the factor phi decays by on one sample.
    pub rho: f64,
    /// Samples with phi1 = phi2 = 1 after the controller is enabled.
    pub t0_samples: u64,
    pub law: LawSpec,
    pub residuals: Vec<Residual>,
    pub warnings: Vec<String>,
}

/// How the observer was designed; either way xhat[k+1] = Ao xhat[k] + Bo_u u[k] + Bo_y y[k].
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub enum Observer {
    /// The paper's: continuous Kalman gain L (xhat' = Abar xhat + Bbar u + L (Cbar xhat - y)),
    /// error dynamics Abar + L Cbar, discretised by a zero-order hold of u and y.
    Continuous { L: Mat, error_dynamics: Mat },
    /// The DARE of the sampled plant, in predictor form: Ao = Ad - K Cbar, Bo_u = Bd, Bo_y = K.
    Discrete(DiscreteObserver),
}

impl Design {
    /// The spec's `design.observer` this design was made with.
    pub fn observer_kind(&self) -> ObserverKind {
        match self.observer {
            Observer::Continuous { .. } => ObserverKind::Continuous,
            Observer::Discrete(_) => ObserverKind::Discrete,
        }
    }

    /// The continuous observer gain L (continuous observer only).
    #[allow(non_snake_case)]
    pub fn L(&self) -> Option<&Mat> {
        match &self.observer {
            Observer::Continuous { L, .. } => Some(L),
            Observer::Discrete(_) => None,
        }
    }

    /// Spectral radius of Ao, the sampled observer's error dynamics.
    pub fn observer_radius(&self) -> f64 {
        spectral_radius(&self.Ao)
    }

    /// The relative residual of the observer's Riccati equation (None with a given L).
    pub fn observer_riccati_residual(&self) -> Option<f64> {
        self.residuals
            .iter()
            .find(|r| r.equation.starts_with("Kalman") || r.equation.starts_with("discrete Kalman"))
            .map(|r| r.relative)
    }

    pub fn n(&self) -> usize {
        self.plant.n()
    }
    pub fn m(&self) -> usize {
        self.plant.m()
    }
    pub fn r(&self) -> usize {
        self.plant.r()
    }
}

/// Omega: one [[0, -w], [w, 0]] block per frequency, then a zero block for the bias.
pub fn exosystem(spec: &Spec) -> Mat {
    let r = spec.r();
    let mut omega = Mat::zeros(r, r);
    for (k, f) in spec.disturbance.frequencies_hz.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * f * spec.plant.time_unit_s;
        omega[(2 * k, 2 * k + 1)] = -w;
        omega[(2 * k + 1, 2 * k)] = w;
    }
    omega
}

fn eig_text(e: Complex<f64>) -> String {
    if e.im == 0.0 {
        format!("{:.6}", e.re)
    } else {
        format!("{:.6}{:+.6}i", e.re, e.im)
    }
}

/// Distinct eigenvalues of a block-diagonal Omega (w and -w both, 0 once).
fn omega_eigenvalues(omega: &Mat) -> Vec<Complex<f64>> {
    let mut out = Vec::new();
    let r = omega.nrows();
    let mut i = 0;
    while i < r {
        if i + 1 < r && omega[(i + 1, i)] != 0.0 {
            let w = omega[(i + 1, i)];
            out.push(Complex::new(0.0, w));
            out.push(Complex::new(0.0, -w));
            i += 2;
        } else {
            out.push(Complex::new(0.0, 0.0));
            i += 1;
        }
    }
    out
}

/// PBH test of (A, B): every eigenvalue with Re >= 0 must keep [A - sI, B] full row rank.
fn check_stabilisable(a: &Mat, b: &Mat) -> Result<()> {
    let n = a.nrows();
    for s in eigenvalues(a) {
        if s.re < -1e-12 {
            continue;
        }
        let mut m = DMatrix::<Complex<f64>>::zeros(n, n + b.ncols());
        m.view_mut((0, 0), (n, n))
            .copy_from(&(to_complex(a) - DMatrix::identity(n, n) * s));
        m.view_mut((0, n), (n, b.ncols())).copy_from(&to_complex(b));
        let margin = complex_rank_margin(&m.transpose());
        if margin < 1e-10 {
            return Err(DesignError::NotStabilisable {
                eigenvalue: eig_text(s),
                margin,
            });
        }
    }
    Ok(())
}

/// PBH test of (Abar, Cbar): [Abar - sI; Cbar] full column rank at every eigenvalue.
fn check_observable(abar: &Mat, cbar: &Mat) -> Result<()> {
    let n = abar.nrows();
    for s in eigenvalues(abar) {
        let mut m = DMatrix::<Complex<f64>>::zeros(n + cbar.nrows(), n);
        m.view_mut((0, 0), (n, n))
            .copy_from(&(to_complex(abar) - DMatrix::identity(n, n) * s));
        m.view_mut((n, 0), (cbar.nrows(), n))
            .copy_from(&to_complex(cbar));
        let margin = complex_rank_margin(&m);
        if margin < 1e-10 {
            return Err(DesignError::NotObservable {
                eigenvalue: eig_text(s),
                margin,
            });
        }
    }
    Ok(())
}

/// Regulator equations (3): Phi Omega = A Phi + B Lambda + P, C Phi + Q = 0, by the Kronecker form.
#[allow(non_snake_case)]
pub fn regulator_equations(plant: &Plant, omega: &Mat) -> Result<(Mat, Mat)> {
    let (n, m, r) = (plant.n(), plant.m(), plant.r());
    for s in omega_eigenvalues(omega) {
        let mut rosen = DMatrix::<Complex<f64>>::zeros(n + m, n + m);
        rosen
            .view_mut((0, 0), (n, n))
            .copy_from(&(to_complex(&plant.A) - DMatrix::identity(n, n) * s));
        rosen
            .view_mut((0, n), (n, m))
            .copy_from(&to_complex(&plant.B));
        rosen
            .view_mut((n, 0), (m, n))
            .copy_from(&to_complex(&plant.C));
        let margin = complex_rank_margin(&rosen);
        if margin < 1e-10 {
            return Err(DesignError::TransmissionZero {
                eigenvalue: eig_text(s),
                margin,
            });
        }
    }
    let ir = Mat::identity(r, r);
    let k11 = linalg::kron(&omega.transpose(), &Mat::identity(n, n)) - linalg::kron(&ir, &plant.A);
    let k12 = -linalg::kron(&ir, &plant.B);
    let k21 = linalg::kron(&ir, &plant.C);
    let k22 = Mat::zeros(m * r, m * r);
    let k = block(&[&[&k11, &k12], &[&k21, &k22]]);
    let mut rhs = DVector::zeros(r * (n + m));
    rhs.rows_mut(0, n * r).copy_from_slice(plant.P.as_slice());
    rhs.rows_mut(n * r, m * r)
        .copy_from(&(-DVector::from_column_slice(plant.Q.as_slice())));
    let sol = solve_square(&k, &rhs, "the regulator equations (3)")?;
    let phi = Mat::from_column_slice(n, r, &sol.as_slice()[..n * r]);
    let lambda = Mat::from_column_slice(m, r, &sol.as_slice()[n * r..]);
    Ok((phi, lambda))
}

#[allow(non_snake_case)]
fn regulator_residual(plant: &Plant, omega: &Mat, phi: &Mat, lambda: &Mat) -> f64 {
    let r1 = relative_residual(&[
        term(1.0, &[phi, omega]),
        term(-1.0, &[&plant.A, phi]),
        term(-1.0, &[&plant.B, lambda]),
        term(-1.0, &[&plant.P]),
    ]);
    let r2 = relative_residual(&[term(1.0, &[&plant.C, phi]), term(1.0, &[&plant.Q])]);
    r1.max(r2)
}

#[allow(non_snake_case)]
fn psi_residual(plant: &Plant, omega: &Mat, psi: &Mat, lambda: &Mat) -> f64 {
    relative_residual(&[
        term(-1.0, &[&plant.A, psi]),
        term(1.0, &[psi, omega]),
        term(1.0, &[&plant.B, lambda]),
    ])
}

/// X_I = X / c*, with (A + B F)^T X + X (A + B F) = -I and c* = min_i f_i^2 / (F_i X^-1 F_i^T).
#[allow(non_snake_case)]
pub fn invariant_set(acl: &Mat, f: &Mat, f_limit: &[f64]) -> Result<Mat> {
    let n = acl.nrows();
    let x = lyapunov(acl, &Mat::identity(n, n), "the Lyapunov equation of SI")?;
    let xinv = x
        .clone()
        .try_inverse()
        .ok_or_else(|| DesignError::Singular {
            what: "the Lyapunov solution X of SI".into(),
            detail: "not invertible".into(),
        })?;
    let mut cstar = f64::INFINITY;
    for (i, fl) in f_limit.iter().enumerate() {
        let fi = f.row(i);
        let q = (fi * &xinv * fi.transpose())[(0, 0)];
        if q > 0.0 {
            cstar = cstar.min(fl * fl / q);
        }
    }
    if !cstar.is_finite() {
        return Err(DesignError::Singular {
            what: "the invariant set SI".into(),
            detail: "F is zero, so no level set touches the saturation".into(),
        });
    }
    Ok(x / cstar)
}

fn given(name: &str, rows: &Option<Vec<Vec<f64>>>) -> Result<Option<Mat>> {
    rows.as_ref()
        .map(|r| matrix(&format!("design.given.{name}"), r, None, None))
        .transpose()
}

/// What to change when the sampled closed loop is unstable (the one text `design` and `plan`
/// print): the spec fields and the direction.
pub fn sampled_loop_remedy(spec: &Spec) -> String {
    format!(
        "the observer is too fast for the sample period; {}slow it down (a larger design.observer_measurement_noise, or a smaller design.observer_process_noise) or sample faster (a smaller law.sample_period, now {} time units)",
        if spec.design.observer == ObserverKind::Continuous {
            "design.observer = \"discrete\" designs the observer for the sample period, or "
        } else {
            ""
        },
        crate::spec::num_text(spec.law.sample_period)
    )
}

/// A plant mode within this relative distance of a disturbance eigenvalue is refused: equation
/// (4) for Psi divides by the distance, so Psi grows past 1e4 times its natural scale.
pub const RESONANCE_REFUSED: f64 = 1e-4;
/// Within this distance `design` warns (Psi grows past 100 times its natural scale).
pub const RESONANCE_WARNED: f64 = 1e-2;

/// The plant mode nearest a disturbance eigenvalue, when it is near enough to make equation (4)
/// for Psi ill-conditioned (the Sylvester operator's smallest singular value is the distance):
/// an error naming `plant.A`, the mode and the frequency below RESONANCE_REFUSED, a warning below
/// RESONANCE_WARNED.
fn resonance(spec: &Spec, a: &Mat, omega: &Mat) -> Result<Option<String>> {
    let plant = linalg::eigenvalues(a);
    let exo = omega_eigenvalues(omega);
    let scale = plant
        .iter()
        .chain(&exo)
        .map(|e| e.norm())
        .fold(f64::MIN_POSITIVE, f64::max);
    let Some((gap, p, x)) = plant
        .iter()
        .flat_map(|p| exo.iter().map(move |x| ((p - x).norm() / scale, *p, *x)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
    else {
        return Ok(None);
    };
    if gap >= RESONANCE_WARNED {
        return Ok(None);
    }
    let tu = spec.plant.time_unit_s;
    let hz = |e: Complex<f64>| e.im.abs() / (2.0 * std::f64::consts::PI * tu);
    let damping = if p.norm() > 0.0 {
        -p.re / p.norm()
    } else {
        0.0
    };
    let what = format!(
        "the plant mode {} {} {}j per time unit ({}, damping ratio {}) sits at the disturbance's {} (relative distance {}): equation (4) for Psi divides by that distance, so Psi, the law and the observer ranges grow by about {}",
        crate::spec::num_text(p.re),
        if p.im < 0.0 { "-" } else { "+" },
        crate::spec::num_text(p.im.abs()),
        crate::spec::hertz_text(hz(p)),
        crate::spec::num_text(damping),
        if x.im == 0.0 { "constant offset (bias)".to_string() } else { crate::spec::hertz_text(hz(x)) },
        crate::spec::num_text(gap),
        if gap > 0.0 {
            format!("{}x", crate::spec::num_text((1.0 / gap).round()))
        } else {
            "without bound".to_string()
        },
    );
    if gap < RESONANCE_REFUSED {
        return Err(DesignError::Field {
            field: "plant.A".into(),
            reason: format!("{what}; an undamped resonance at the disturbance frequency cannot be regulated with a usable Psi: damp the mode or measure it again (or move the disturbance frequency)"),
        });
    }
    Ok(Some(what))
}

/// Designs the controller from a validated spec, in the paper's order: the regulator
/// equations (3), Psi (4), the state feedback F, the observer, the invariant set X_I; then
/// the sampled loop's checks.
#[allow(non_snake_case)]
pub fn design(spec: &Spec) -> Result<Design> {
    spec.validate()?;
    let plant = spec.plant()?;
    let omega = exosystem(spec);
    let g = &spec.design.given;
    let mut log = Log {
        residuals: Vec::new(),
        warnings: Vec::new(),
    };
    let (Phi, Lambda) = regulator(spec, &plant, &omega, &mut log)?;
    let Psi = psi(spec, &plant, &omega, &Lambda, &mut log)?;
    let (Pi, F, acl) = state_feedback(spec, &plant, &mut log)?;
    let (observer, Ao, Bo_u, Bo_y) = observer(spec, &plant, &omega, &Lambda, &mut log)?;
    let X_I = match given("X_I", &g.X_I)? {
        Some(x) => x,
        None => invariant_set(&acl, &F, &spec.law.f_limit)?,
    };
    let ts = spec.law.sample_period;
    let radius = spectral_radius(&Ao);
    if radius >= 1.0 {
        if g.L.is_some() {
            log.warnings.push(format!(
                "the given observer discretises to an unstable Ao: spectral radius {radius:.6} >= 1"
            ));
        } else {
            return Err(DesignError::UnstableObserver { radius });
        }
    }
    let (Ad, Bd) = zoh(&plant.A, &plant.B, ts);
    let (_, Pd, S) = exosystem_discretise(&plant.A, &plant.P, &omega, ts);
    let radii = SampledLoop {
        ad: &Ad,
        bd: &Bd,
        c: &plant.C,
        ao: &Ao,
        bo_u: &Bo_u,
        bo_y: &Bo_y,
        f: &F,
        lambda: &Lambda,
        psi: &Psi,
    }
    .radii();
    for (r, phi1) in radii.iter().zip(["1", "0"]) {
        if *r >= 1.0 {
            log.warnings.push(format!(
                "the sampled closed loop (plant, discretised observer, linear law with phi1 = {phi1}) is unstable at this sample period: spectral radius {r:.6} >= 1; it cannot be implemented as designed: {}",
                sampled_loop_remedy(spec)
            ));
        }
    }
    let rho = (-spec.law.gamma * ts).exp();
    let t0_samples = (spec.law.t0 / ts).round() as u64;

    let design = Design {
        name: spec.name.clone(),
        plant,
        Omega: omega,
        Phi,
        Lambda,
        Psi,
        Pi,
        F,
        observer,
        X_I,
        Ao,
        Bo_u,
        Bo_y,
        Ad,
        Bd,
        Pd,
        S,
        rho,
        t0_samples,
        law: spec.law.clone(),
        residuals: log.residuals,
        warnings: log.warnings,
    };
    design.check_finite()?;
    Ok(design)
}

/// The sampled closed loop: x+ = Ad x + Bd u, xhat+ = Ao xhat + Bo_u u + Bo_y C x, u = K(phi1) xhat,
/// with the disturbance as an external input. The continuous design is stable by separation; the
/// sampled one (y and u held over a sample) need not be when the observer is fast against Ts.
pub struct SampledLoop<'a> {
    pub ad: &'a Mat,
    pub bd: &'a Mat,
    pub c: &'a Mat,
    pub ao: &'a Mat,
    pub bo_u: &'a Mat,
    pub bo_y: &'a Mat,
    pub f: &'a Mat,
    pub lambda: &'a Mat,
    pub psi: &'a Mat,
}

impl SampledLoop<'_> {
    /// Spectral radius under the unsaturated law for phi1 = 1 and phi1 = 0 (phi2 cancels).
    pub fn radii(&self) -> [f64; 2] {
        let (n, m) = (self.ad.nrows(), self.bd.ncols());
        let r = self.ao.nrows() - n;
        let mut out = [0.0; 2];
        for (k, phi1) in [1.0, 0.0].iter().enumerate() {
            // u = (1 - phi1) Lambda xihat + F (zhat - phi1 Psi xihat)
            let mut gain = Mat::zeros(m, n + r);
            gain.view_mut((0, 0), (m, n)).copy_from(self.f);
            gain.view_mut((0, n), (m, r))
                .copy_from(&(self.lambda * (1.0 - phi1) - self.f * self.psi * *phi1));
            let top = block(&[&[self.ad, &(self.bd * &gain)]]);
            let bottom = block(&[&[&(self.bo_y * self.c), &(self.ao + self.bo_u * &gain)]]);
            out[k] = spectral_radius(&block(&[&[&top], &[&bottom]]));
        }
        out
    }
}

/// Rows of a matrix, for JSON.
pub fn rows(m: &Mat) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

impl Design {
    /// Refuses a design with a NaN or infinite entry anywhere (a matrix, rho, a residual).
    pub fn check_finite(&self) -> Result<()> {
        for (name, m) in self.matrices() {
            if let Some(k) = m.iter().position(|v| !v.is_finite()) {
                let (i, j) = (k % m.nrows(), k / m.nrows());
                return Err(DesignError::NonFinite {
                    what: format!("matrix {name}"),
                    detail: format!("entry [{i}][{j}] = {}", m[(i, j)]),
                });
            }
        }
        if !(self.rho.is_finite() && self.rho < 1.0) {
            return Err(DesignError::NonFinite {
                what: "phi decay factor rho = exp(-gamma Ts)".into(),
                detail: format!("rho = {}", self.rho),
            });
        }
        if let Some(r) = self.residuals.iter().find(|r| !r.relative.is_finite()) {
            return Err(DesignError::NonFinite {
                what: format!("residual of {}", r.equation),
                detail: format!("{}", r.relative),
            });
        }
        Ok(())
    }

    /// One line on the observer: which, the spectral radius of Ao, the sampled loop's radius and
    /// the Riccati equation's residual.
    pub fn observer_summary(&self) -> String {
        let [a, b] = self.sampled_closed_loop_radii();
        let kind = match self.observer_kind() {
            ObserverKind::Continuous => {
                "continuous (Kalman gain L, discretised by a zero-order hold)"
            }
            ObserverKind::Discrete => "discrete (DARE of the sampled plant, predictor form)",
        };
        let residual = self.observer_riccati_residual().map_or_else(
            || "given L".to_string(),
            |r| format!("Riccati residual {r:.3e}"),
        );
        format!(
            "observer: {kind}; spectral radius of Ao {:.6}; sampled loop radius {:.6}; {residual}",
            self.observer_radius(),
            a.max(b)
        )
    }

    /// The sampled closed loop's spectral radii with this design's own matrices.
    pub fn sampled_closed_loop_radii(&self) -> [f64; 2] {
        SampledLoop {
            ad: &self.Ad,
            bd: &self.Bd,
            c: &self.plant.C,
            ao: &self.Ao,
            bo_u: &self.Bo_u,
            bo_y: &self.Bo_y,
            f: &self.F,
            lambda: &self.Lambda,
            psi: &self.Psi,
        }
        .radii()
    }

    /// The `design --json` object: exactly the agreed matrix keys plus residuals, warnings and the
    /// observer (kind, spectral radius of Ao, Riccati residual, sampled loop radius).
    pub fn to_json(&self) -> serde_json::Value {
        let mut obj = serde_json::Map::new();
        for (k, m) in self.matrices() {
            obj.insert(k.to_string(), serde_json::json!(rows(m)));
        }
        obj.insert(
            "residuals".into(),
            serde_json::to_value(&self.residuals).unwrap_or_default(),
        );
        obj.insert("warnings".into(), serde_json::json!(self.warnings));
        let [loop1, loop0] = self.sampled_closed_loop_radii();
        obj.insert(
            "observer".into(),
            serde_json::json!({
                "kind": self.observer_kind().name(),
                "spectral_radius": self.observer_radius(),
                "riccati_residual": self.observer_riccati_residual(),
                "sampled_loop_radius": loop1.max(loop0),
            }),
        );
        serde_json::Value::Object(obj)
    }

    /// The named matrices in the agreed order; the observer's gain is L (continuous) or K with
    /// the DARE's solution `S_dare` (discrete).
    pub fn matrices(&self) -> Vec<(&'static str, &Mat)> {
        let mut out = vec![
            ("Omega", &self.Omega),
            ("Phi", &self.Phi),
            ("Lambda", &self.Lambda),
            ("Psi", &self.Psi),
            ("Pi", &self.Pi),
            ("F", &self.F),
        ];
        match &self.observer {
            Observer::Continuous { L, .. } => out.push(("L", L)),
            Observer::Discrete(o) => {
                out.push(("K", &o.K));
                out.push(("S_dare", &o.S));
            }
        }
        out.extend([
            ("X_I", &self.X_I),
            ("Ao", &self.Ao),
            ("Bo_u", &self.Bo_u),
            ("Bo_y", &self.Bo_y),
            ("Ad", &self.Ad),
            ("Bd", &self.Bd),
            ("Pd", &self.Pd),
            ("S", &self.S),
        ]);
        out
    }

    /// Eigenvalues of the closed loops a user wants to see.
    pub fn closed_loop_eigenvalues(&self) -> Vec<(&'static str, Vec<Complex<f64>>)> {
        let mut out = vec![(
            "A + B F (state feedback)",
            eigenvalues(&(&self.plant.A + &self.plant.B * &self.F)),
        )];
        if let Observer::Continuous { error_dynamics, .. } = &self.observer {
            out.push((
                "Abar + L Cbar (observer error)",
                eigenvalues(error_dynamics),
            ));
        }
        out.push(("Ao (discrete observer)", eigenvalues(&self.Ao)));
        out
    }
}
