//! The steps of the continuous design, each an equation of the paper or a gain: the regulator equations, Psi, the state feedback and the observer.

use super::*;

/// The residuals of the equations solved or given, and the warnings, in the order found.
pub(super) struct Log {
    pub(super) residuals: Vec<Residual>,
    pub(super) warnings: Vec<String>,
}

impl Log {
    /// Records an equation's relative residual; a given matrix that misses it is a warning.
    pub(super) fn record(&mut self, equation: &str, relative: f64, given: bool) {
        if given && relative > 1e-6 {
            self.warnings.push(format!(
                "the given matrices do not satisfy {equation}: relative residual {relative:.3e}"
            ));
        }
        self.residuals.push(Residual {
            equation: equation.to_string(),
            relative,
        });
    }
}

/// What the observer design gives: the observer, and its sampled Ao, Bo_u, Bo_y.
pub(super) type ObserverParts = (Observer, Mat, Mat, Mat);

/// The regulator equations (3): Phi and Lambda, solved unless both are given.
#[allow(non_snake_case)]
pub(super) fn regulator(
    spec: &Spec,
    plant: &Plant,
    omega: &Mat,
    log: &mut Log,
) -> Result<(Mat, Mat)> {
    let g = &spec.design.given;
    let given_phi = given("Phi", &g.Phi)?;
    let given_lambda = given("Lambda", &g.Lambda)?;
    let (Phi, Lambda) = match (given_phi, given_lambda) {
        (Some(p), Some(l)) => (p, l),
        (gp, gl) => {
            let (p, l) = regulator_equations(plant, omega)?;
            (gp.unwrap_or(p), gl.unwrap_or(l))
        }
    };
    let reg_given = g.Phi.is_some() || g.Lambda.is_some();
    log.record(
        "(3) Phi Omega = A Phi + B Lambda + P, C Phi + Q = 0",
        regulator_residual(plant, omega, &Phi, &Lambda),
        reg_given,
    );
    if !reg_given {
        linalg::check_residual(
            "the regulator equations (3)",
            regulator_residual(plant, omega, &Phi, &Lambda),
        )?;
    }

    Ok((Phi, Lambda))
}

/// Equation (4): Psi, solved unless given.
#[allow(non_snake_case)]
pub(super) fn psi(
    spec: &Spec,
    plant: &Plant,
    omega: &Mat,
    Lambda: &Mat,
    log: &mut Log,
) -> Result<Mat> {
    let g = &spec.design.given;
    let reg_given = g.Phi.is_some() || g.Lambda.is_some();
    let Psi = match given("Psi", &g.Psi)? {
        Some(p) => p,
        None => {
            if let Some(w) = resonance(spec, &plant.A, omega)? {
                log.warnings.push(w);
            }
            let p = sylvester(
                &(-&plant.A),
                omega,
                &(-(&plant.B * Lambda)),
                "equation (4) for Psi",
            )?;
            linalg::check_residual(
                "equation (4) for Psi",
                psi_residual(plant, omega, &p, Lambda),
            )?;
            p
        }
    };
    log.record(
        "(4) -A Psi + Psi Omega = -B Lambda",
        psi_residual(plant, omega, &Psi, Lambda),
        g.Psi.is_some() || reg_given,
    );

    Ok(Psi)
}

/// The state feedback: the Riccati solution Pi, F = -sigma B^T Pi (or the given F), and the
/// closed loop A + B F, which must be stable.
#[allow(non_snake_case)]
pub(super) fn state_feedback(spec: &Spec, plant: &Plant, log: &mut Log) -> Result<(Mat, Mat, Mat)> {
    let g = &spec.design.given;
    let n = plant.n();
    check_stabilisable(&plant.A, &plant.B)?;
    let eps = spec.design.epsilon;
    let gb = &plant.B * plant.B.transpose();
    let Pi = care(
        &plant.A,
        &gb,
        &(Mat::identity(n, n) * eps),
        "the state-feedback Riccati equation",
    )?;
    log.record(
        "Riccati A^T Pi + Pi A - Pi B B^T Pi + eps I = 0",
        relative_residual(&care_terms(
            &plant.A,
            &gb,
            &(Mat::identity(n, n) * eps),
            &Pi,
        )),
        false,
    );
    let F_designed = -(plant.B.transpose() * &Pi) * spec.design.sigma;
    let F = given("F", &g.F)?.unwrap_or_else(|| F_designed.clone());
    if g.F.is_some() {
        log.record(
            "F = -sigma B^T Pi",
            relative_residual(&[term(1.0, &[&F]), term(-1.0, &[&F_designed])]),
            true,
        );
    }
    let acl = &plant.A + &plant.B * &F;
    let abscissa = spectral_abscissa(&acl);
    if abscissa >= 0.0 {
        return Err(DesignError::UnstableFeedback { abscissa });
    }

    Ok((Pi, F, acl))
}

/// The observer of the plant and the exosystem, continuous (then sampled) or discrete.
#[allow(non_snake_case)]
pub(super) fn observer(
    spec: &Spec,
    plant: &Plant,
    omega: &Mat,
    Lambda: &Mat,
    log: &mut Log,
) -> Result<ObserverParts> {
    let (n, m, r) = (plant.n(), plant.m(), plant.r());
    let g = &spec.design.given;
    let abar = block(&[
        &[&plant.A, &(-(&plant.B * Lambda))],
        &[&Mat::zeros(r, n), omega],
    ]);
    let cbar = block(&[&[&plant.C, &Mat::zeros(m, r)]]);
    let noise = || {
        let wdiag = spec
            .design
            .observer_process_noise
            .clone()
            .unwrap_or_else(|| [vec![1e-4; n], vec![1e-2; r]].concat());
        let vdiag = spec
            .design
            .observer_measurement_noise
            .clone()
            .unwrap_or_else(|| vec![1e-4; m]);
        (
            Mat::from_diagonal(&DVector::from_vec(wdiag)),
            Mat::from_diagonal(&DVector::from_vec(vdiag)),
        )
    };

    let ts = spec.law.sample_period;
    let bu = block(&[&[&plant.B], &[&Mat::zeros(r, m)]]);
    match spec.design.observer {
        ObserverKind::Continuous => {
            let L = match given("L", &g.L)? {
                Some(l) => l,
                None => {
                    check_observable(&abar, &cbar)?;
                    let (w, v) = noise();
                    let vinv = v.map(|x| if x == 0.0 { 0.0 } else { 1.0 / x });
                    let gk = cbar.transpose() * &vinv * &cbar;
                    let s = care(
                        &abar.transpose(),
                        &gk,
                        &w,
                        "the Kalman filter Riccati equation",
                    )?;
                    log.record(
                        "Kalman Abar S + S Abar^T - S Cbar^T V^-1 Cbar S + W = 0",
                        relative_residual(&care_terms(&abar.transpose(), &gk, &w, &s)),
                        false,
                    );
                    -(s * cbar.transpose() * vinv)
                }
            };
            let error_dynamics = &abar + &L * &cbar;
            let obs_abscissa = spectral_abscissa(&error_dynamics);
            if g.L.is_some() && obs_abscissa >= 0.0 {
                log.warnings.push(format!(
                    "the given observer gain L is unstable: the error dynamics Abar + L Cbar has an eigenvalue with real part {obs_abscissa:+.4} (per time unit); it cannot be implemented"
                ));
            }
            let binputs = block(&[&[&bu, &(-&L)]]);
            let (ao, bo) = zoh(&error_dynamics, &binputs, ts);
            let bo_u = bo.columns(0, m).into_owned();
            let bo_y = bo.columns(m, m).into_owned();
            Ok((Observer::Continuous { L, error_dynamics }, ao, bo_u, bo_y))
        }
        ObserverKind::Discrete => {
            let (w, v) = noise();
            let obs = crate::discrete::design_observer(
                &abar,
                &bu,
                &cbar,
                (&w, &v),
                ts,
                spec.plant.time_unit_s,
            )?;
            log.record(
                "discrete Kalman Ad S Ad^T - S - Ad S Cbar^T (Cbar S Cbar^T + Vd)^-1 Cbar S Ad^T + Wd = 0",
                obs.residual,
                                false,
            );
            let ao = obs.ao(&cbar);
            let (bo_u, bo_y) = (obs.Bd.clone(), obs.K.clone());
            Ok((Observer::Discrete(obs), ao, bo_u, bo_y))
        }
    }
}
