//! Worst-case peak gains (l1 norms of impulse responses) of a stable discrete system, with a rigorous tail bound.

use nalgebra::{DMatrix, DVector};

/// Floating-point safety factor applied to every computed bound (the sums are of positive terms,
/// so the relative rounding error is far below this).
const FLOAT_MARGIN: f64 = 1.0 + 1e-9;

/// Impulse-response data of x[k+1] = A x[k] + B v[k], x[0] = 0, with |v_j| <= bound_j.
pub struct PeakGain {
    /// For every step t < K: A^t B scaled column-wise by the input bounds.
    responses: Vec<DMatrix<f64>>,
    /// c_K / (1 - c_K) with c_K = ||A^K||_inf: the tail factor.
    tail_factor: f64,
    /// sum_{t<K} sum_j ||A^t b_j||_inf bound_j
    head_mass: f64,
}

impl PeakGain {
    /// Iterates until ||A^K||_inf <= 1e-12 (or fails when A is not stable enough to bound in
    /// `max_steps`).
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        bounds: &[f64],
        max_steps: usize,
    ) -> Option<PeakGain> {
        let scale = DMatrix::from_diagonal(&DVector::from_column_slice(bounds));
        let mut g = b * scale;
        let mut power = DMatrix::<f64>::identity(a.nrows(), a.nrows());
        let mut responses = Vec::new();
        let mut head_mass = 0.0;
        for _ in 0..max_steps {
            head_mass += (0..g.ncols()).map(|j| g.column(j).amax()).sum::<f64>();
            responses.push(g.clone());
            g = a * &g;
            power = a * &power;
            let ck = inf_norm(&power);
            if !ck.is_finite() || power.iter().any(|v| !v.is_finite()) {
                return None;
            }
            if ck <= 1e-12 {
                return Some(PeakGain {
                    responses,
                    tail_factor: ck / (1.0 - ck),
                    head_mass,
                });
            }
        }
        None
    }

    /// Proven bound on |c^T x[k]| for every k and every admissible input sequence.
    pub fn bound(&self, c: &[f64]) -> f64 {
        let c = DVector::from_column_slice(c);
        let head: f64 = self
            .responses
            .iter()
            .map(|g| (c.transpose() * g).iter().map(|v| v.abs()).sum::<f64>())
            .sum();
        let tail = c.iter().map(|v| v.abs()).sum::<f64>() * self.tail_factor * self.head_mass;
        (head + tail) * FLOAT_MARGIN
    }

    /// Bound on each state.
    pub fn state_bounds(&self) -> Vec<f64> {
        let n = self.responses[0].nrows();
        (0..n)
            .map(|i| {
                let mut e = vec![0.0; n];
                e[i] = 1.0;
                self.bound(&e)
            })
            .collect()
    }

    pub fn steps(&self) -> usize {
        self.responses.len()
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

    #[test]
    fn first_order_matches_geometric_series() {
        // x+ = 0.5 x + v, |v| <= 2  =>  |x| <= 2 / (1 - 0.5) = 4
        let a = DMatrix::from_element(1, 1, 0.5);
        let b = DMatrix::from_element(1, 1, 1.0);
        let pg = PeakGain::new(&a, &b, &[2.0], 1000).unwrap();
        let bound = pg.bound(&[1.0]);
        assert!(bound >= 4.0 && bound < 4.0 + 1e-8, "{bound}");
    }

    #[test]
    fn alternating_sign_is_still_l1() {
        // x+ = -0.9 x + v: the worst input alternates, |x| <= 1 / 0.1 = 10
        let a = DMatrix::from_element(1, 1, -0.9);
        let b = DMatrix::from_element(1, 1, 1.0);
        let pg = PeakGain::new(&a, &b, &[1.0], 10000).unwrap();
        let bound = pg.bound(&[1.0]);
        assert!(bound >= 10.0 && bound < 10.0 + 1e-7, "{bound}");
    }

    #[test]
    fn unstable_has_no_bound() {
        let a = DMatrix::from_element(1, 1, 1.01);
        let b = DMatrix::from_element(1, 1, 1.0);
        assert!(PeakGain::new(&a, &b, &[1.0], 1000).is_none());
    }
}
