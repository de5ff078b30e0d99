//! Worst-case peak gains (l1 norms of impulse responses) of a stable discrete system, with a rigorous tail bound.

use nalgebra::{DMatrix, DVector};

/// Floating-point safety factor applied to every computed bound (the sums are of positive terms,
/// so the relative rounding error is far below this).
const FLOAT_MARGIN: f64 = 1.0 + 1e-9;

/// Steps between two checks of ||A^k|| in [`PeakGain::new`].
const STRIDE: usize = 16;

/// Impulse-response data of x[k+1] = A x[k] + B v[k], x[0] = 0, with |v_j| <= bound_j.
///
/// Nothing is stored per step: the horizon K is found first (and refused up front when the
/// spectral radius says it would exceed `max_steps`), and [`PeakGain::bounds`] replays the K
/// steps for all wanted output rows at once. Memory is O(n^2) whatever the horizon.
pub struct PeakGain {
    a: DMatrix<f64>,
    /// B scaled column-wise by the input bounds.
    g0: DMatrix<f64>,
    /// K: the responses A^t B for t < K are summed exactly.
    steps: usize,
    /// c_K / (1 - c_K) with c_K = ||A^K||_inf: the tail factor.
    tail_factor: f64,
    /// sum_{t<K} sum_j ||A^t b_j||_inf bound_j
    head_mass: f64,
}

/// Why no peak gain could be bounded.
#[derive(Debug, Clone, PartialEq)]
pub enum PeakGainError {
    /// A or B or a bound is NaN or infinite.
    NonFinite,
    /// Spectral radius >= 1.
    Unstable { radius: f64 },
    /// The horizon needed exceeds the step limit (known before iterating, or found while iterating).
    TooManySteps {
        needed: Option<f64>,
        limit: usize,
        radius: f64,
    },
    /// A power of A overflowed.
    Overflow { step: usize },
}

impl std::fmt::Display for PeakGainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PeakGainError::NonFinite => write!(f, "its matrices hold a NaN or infinite entry"),
            PeakGainError::Unstable { radius } => {
                write!(f, "its spectral radius {radius:.9} is not below 1")
            }
            PeakGainError::TooManySteps {
                needed: Some(needed),
                limit,
                radius,
            } => write!(
                f,
                "its spectral radius {radius:.9} needs at least {needed:.0} steps for ||A^K|| to fall below 1e-12, more than the limit of {limit} (the observer is slow against the sample period)"
            ),
            PeakGainError::TooManySteps {
                needed: None,
                limit,
                radius,
            } => write!(
                f,
                "||A^K|| is still above 1e-12 after the limit of {limit} steps (spectral radius {radius:.9}; the observer is slow against the sample period or strongly non-normal)"
            ),
            PeakGainError::Overflow { step } => {
                write!(
                    f,
                    "a power of A or the impulse-response sum overflowed at step {step}"
                )
            }
        }
    }
}

/// Spectral radius, from the eigenvalues.
fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max)
}

impl PeakGain {
    /// Iterates until ||A^K||_inf <= 1e-12; refuses (before any work) when the spectral radius
    /// shows that more than `max_steps` steps would be needed.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        bounds: &[f64],
        max_steps: usize,
    ) -> Result<PeakGain, PeakGainError> {
        if a.iter()
            .chain(b.iter())
            .chain(bounds)
            .any(|v| !v.is_finite())
        {
            return Err(PeakGainError::NonFinite);
        }
        let radius = spectral_radius(a);
        if radius.is_nan() || radius >= 1.0 {
            return Err(PeakGainError::Unstable { radius });
        }
        // ||A^K|| >= radius^K: K >= ln(1e-12) / ln(radius) steps are needed at least.
        if radius > 0.0 {
            let needed = (1e-12f64).ln() / radius.ln();
            if needed > max_steps as f64 {
                return Err(PeakGainError::TooManySteps {
                    needed: Some(needed),
                    limit: max_steps,
                    radius,
                });
            }
        }
        let scale = DMatrix::from_diagonal(&DVector::from_column_slice(bounds));
        let g0 = b * scale;
        let n = a.nrows();
        // ||A^k|| is checked every STRIDE steps by one product with A^STRIDE (the n x n power
        // dominates the cost, the n x m responses are cheap); once it is small enough, the
        // steps since the last check are walked one by one for the first k of that stride where
        // it holds. Any K with ||A^K|| <= 1e-12 proves the bound; ||A^k|| of a lightly damped
        // mode oscillates, so K can be a little later than the very first such k.
        let mut stride_power = DMatrix::<f64>::identity(n, n);
        for _ in 0..STRIDE {
            stride_power = a * &stride_power;
        }
        let mut g = g0.clone();
        let mut checked = DMatrix::<f64>::identity(n, n);
        let mut checked_step = 0;
        // head_mass after t steps, for t in checked_step..=step
        let mut masses = Vec::with_capacity(STRIDE + 1);
        let mut head_mass = 0.0;
        masses.push(head_mass);
        for step in 0..max_steps {
            head_mass += (0..g.ncols()).map(|j| g.column(j).amax()).sum::<f64>();
            g = a * &g;
            masses.push(head_mass);
            if !head_mass.is_finite() {
                return Err(PeakGainError::Overflow { step });
            }
            if step + 1 - checked_step < STRIDE && step + 1 < max_steps {
                continue;
            }
            let power = if step + 1 - checked_step == STRIDE {
                &stride_power * &checked
            } else {
                (checked_step..=step).fold(checked.clone(), |p, _| a * p)
            };
            let ck = inf_norm(&power);
            if !ck.is_finite() || power.iter().any(|v| !v.is_finite()) {
                return Err(PeakGainError::Overflow { step });
            }
            if ck <= 1e-12 {
                // The first k in (checked_step, step + 1] with ||A^k|| <= 1e-12.
                let mut p = checked.clone();
                for k in checked_step + 1..=step + 1 {
                    p = a * p;
                    let c = inf_norm(&p);
                    if c <= 1e-12 {
                        return Ok(PeakGain {
                            a: a.clone(),
                            g0,
                            steps: k,
                            tail_factor: c / (1.0 - c),
                            head_mass: masses[k - checked_step],
                        });
                    }
                }
            }
            checked = power;
            checked_step = step + 1;
            masses.clear();
            masses.push(head_mass);
        }
        Err(PeakGainError::TooManySteps {
            needed: None,
            limit: max_steps,
            radius,
        })
    }

    /// Proven bound on |c_i^T x[k]| for every row c_i of `rows`, every k and every admissible
    /// input sequence (one replay of the horizon for all rows).
    pub fn bounds(&self, rows: &DMatrix<f64>) -> Vec<f64> {
        let mut head = vec![0.0; rows.nrows()];
        let mut g = self.g0.clone();
        for _ in 0..self.steps {
            let cg = rows * &g;
            for (i, h) in head.iter_mut().enumerate() {
                *h += cg.row(i).iter().map(|v| v.abs()).sum::<f64>();
            }
            g = &self.a * &g;
        }
        head.iter()
            .enumerate()
            .map(|(i, h)| {
                let c1 = rows.row(i).iter().map(|v| v.abs()).sum::<f64>();
                (h + c1 * self.tail_factor * self.head_mass) * FLOAT_MARGIN
            })
            .collect()
    }

    /// Proven bound on |c^T x[k]| for every k and every admissible input sequence.
    pub fn bound(&self, c: &[f64]) -> f64 {
        self.bounds(&DMatrix::from_row_slice(1, c.len(), c))[0]
    }

    /// Bound on each state.
    pub fn state_bounds(&self) -> Vec<f64> {
        let n = self.a.nrows();
        self.bounds(&DMatrix::identity(n, n))
    }

    pub fn steps(&self) -> usize {
        self.steps
    }
}

/// Row-sum norm.
pub fn inf_norm(m: &DMatrix<f64>) -> f64 {
    (0..m.nrows())
        .map(|i| m.row(i).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound on x with ||A^k|| checked at every step (the first k with ||A^k|| <= 1e-12).
    fn every_step_bound(a: &DMatrix<f64>, g0: &DMatrix<f64>) -> (usize, f64) {
        let (mut g, mut power, mut mass) =
            (g0.clone(), DMatrix::identity(a.nrows(), a.nrows()), 0.0);
        let mut head = vec![0.0; a.nrows()];
        for step in 0.. {
            mass += (0..g.ncols()).map(|j| g.column(j).amax()).sum::<f64>();
            for (i, h) in head.iter_mut().enumerate() {
                *h += g.row(i).iter().map(|v| v.abs()).sum::<f64>();
            }
            g = a * &g;
            power = a * &power;
            let ck = inf_norm(&power);
            if ck <= 1e-12 {
                let tail = ck / (1.0 - ck) * mass;
                return (
                    step + 1,
                    head.iter().fold(0.0, |m, h| f64::max(m, h + tail)),
                );
            }
        }
        unreachable!()
    }

    #[test]
    fn strided_horizon_bounds_as_every_step_does() {
        // ||A^k||_inf of a rotation oscillates: the strided check may take a later k than the
        // first, never an earlier one, and the bound is the same to far below a format's step.
        for (r, w) in [(0.995, 0.3), (0.02, 1.0), (0.9999, 0.01)] {
            let (c, s) = (r * f64::cos(w), r * f64::sin(w));
            let a = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
            let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.5]);
            let pg = PeakGain::new(&a, &b, &[1.0], 1_000_000).unwrap();
            let (first, bound) = every_step_bound(&a, &b);
            assert!(
                pg.steps >= first && pg.steps < first + first / 50 + STRIDE,
                "{} vs {first}",
                pg.steps
            );
            let mut p = DMatrix::identity(2, 2);
            for _ in 0..pg.steps {
                p = &a * p;
            }
            assert!(inf_norm(&p) <= 1e-12);
            let got = pg.state_bounds().into_iter().fold(0.0, f64::max);
            let bound = bound * FLOAT_MARGIN;
            assert!((got - bound).abs() <= 1e-11 * bound, "{got} vs {bound}");
        }
    }

    #[test]
    fn first_order_matches_geometric_series() {
        // x+ = 0.5 x + v, |v| <= 2  =>  |x| <= 2 / (1 - 0.5) = 4
        let a = DMatrix::from_element(1, 1, 0.5);
        let b = DMatrix::from_element(1, 1, 1.0);
        let pg = PeakGain::new(&a, &b, &[2.0], 1000).unwrap();
        let bound = pg.bound(&[1.0]);
        assert!((4.0..4.0 + 1e-8).contains(&bound), "{bound}");
    }

    #[test]
    fn alternating_sign_is_still_l1() {
        // x+ = -0.9 x + v: the worst input alternates, |x| <= 1 / 0.1 = 10
        let a = DMatrix::from_element(1, 1, -0.9);
        let b = DMatrix::from_element(1, 1, 1.0);
        let pg = PeakGain::new(&a, &b, &[1.0], 10000).unwrap();
        let bound = pg.bound(&[1.0]);
        assert!((10.0..10.0 + 1e-7).contains(&bound), "{bound}");
    }

    #[test]
    fn unstable_has_no_bound() {
        let a = DMatrix::from_element(1, 1, 1.01);
        let b = DMatrix::from_element(1, 1, 1.0);
        assert!(matches!(
            PeakGain::new(&a, &b, &[1.0], 1000),
            Err(PeakGainError::Unstable { .. })
        ));
    }

    #[test]
    fn slow_system_is_refused_before_iterating() {
        // radius 1 - 1e-9 needs ~2.8e10 steps: refused from the spectral radius alone.
        let a = DMatrix::from_element(1, 1, 1.0 - 1e-9);
        let b = DMatrix::from_element(1, 1, 1.0);
        match PeakGain::new(&a, &b, &[1.0], 200_000) {
            Err(PeakGainError::TooManySteps {
                needed: Some(k), ..
            }) => assert!(k > 2e10, "{k}"),
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("expected a refusal"),
        }
    }

    #[test]
    fn non_finite_input_is_refused() {
        let a = DMatrix::from_element(1, 1, 0.5);
        let b = DMatrix::from_element(1, 1, f64::NAN);
        assert!(matches!(
            PeakGain::new(&a, &b, &[1.0], 1000),
            Err(PeakGainError::NonFinite)
        ));
    }
}
