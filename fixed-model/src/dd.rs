//! Double-double arithmetic (about 106 bits) for the audit's own recomputations: numbers and dense matrices.

use avc_design::linalg::Mat;

/// A double-double number hi + lo (|lo| <= ulp(hi) / 2): about 106 significant bits, so the
/// recomputed zero-order hold carries no float error worth counting against a 25-bit word.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dd {
    pub(crate) hi: f64,
    pub(crate) lo: f64,
}

impl Dd {
    pub(crate) const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    pub(crate) fn of(v: f64) -> Dd {
        Dd { hi: v, lo: 0.0 }
    }
    pub(crate) fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd {
            hi: s,
            lo: (a - (s - bb)) + (b - bb),
        }
    }
    pub(crate) fn quick(a: f64, b: f64) -> Dd {
        let s = a + b;
        Dd {
            hi: s,
            lo: b - (s - a),
        }
    }
    pub(crate) fn two_prod(a: f64, b: f64) -> Dd {
        let p = a * b;
        Dd {
            hi: p,
            lo: a.mul_add(b, -p),
        }
    }
    pub(crate) fn add(self, o: Dd) -> Dd {
        let s = Dd::two_sum(self.hi, o.hi);
        let t = Dd::two_sum(self.lo, o.lo);
        let u = Dd::quick(s.hi, s.lo + t.hi);
        Dd::quick(u.hi, u.lo + t.lo)
    }
    pub(crate) fn mul(self, o: Dd) -> Dd {
        let p = Dd::two_prod(self.hi, o.hi);
        Dd::quick(p.hi, p.lo + (self.hi * o.lo + self.lo * o.hi))
    }
    pub(crate) fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
    pub(crate) fn div_f64(self, b: f64) -> Dd {
        let q1 = self.hi / b;
        let r = self.add(Dd::two_prod(q1, b).neg());
        let q2 = r.hi / b;
        let r2 = r.add(Dd::two_prod(q2, b).neg());
        let q3 = r2.hi / b;
        Dd::quick(q1, q2).add(Dd::of(q3))
    }
    /// Exact scaling by a power of two.
    pub(crate) fn scale(self, p2: f64) -> Dd {
        Dd {
            hi: self.hi * p2,
            lo: self.lo * p2,
        }
    }
}

/// A square or rectangular double-double matrix, row-major.
#[derive(Debug, Clone)]
pub(crate) struct DdMat {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) v: Vec<Dd>,
}

impl DdMat {
    pub(crate) fn zeros(rows: usize, cols: usize) -> DdMat {
        DdMat {
            rows,
            cols,
            v: vec![Dd::ZERO; rows * cols],
        }
    }
    pub(crate) fn identity(n: usize) -> DdMat {
        let mut m = DdMat::zeros(n, n);
        for i in 0..n {
            m.v[i * n + i] = Dd::of(1.0);
        }
        m
    }
    pub(crate) fn at(&self, i: usize, j: usize) -> Dd {
        self.v[i * self.cols + j]
    }
    pub(crate) fn set(&mut self, i: usize, j: usize, x: Dd) {
        self.v[i * self.cols + j] = x;
    }
    pub(crate) fn mul(&self, o: &DdMat) -> DdMat {
        let mut out = DdMat::zeros(self.rows, o.cols);
        for i in 0..self.rows {
            for j in 0..o.cols {
                let mut acc = Dd::ZERO;
                for k in 0..self.cols {
                    acc = acc.add(self.at(i, k).mul(o.at(k, j)));
                }
                out.set(i, j, acc);
            }
        }
        out
    }
    pub(crate) fn to_f64(&self, i: usize, j: usize) -> f64 {
        let x = self.at(i, j);
        x.hi + x.lo
    }
}

impl DdMat {
    /// An f64 matrix, exactly.
    pub(crate) fn of(m: &Mat) -> DdMat {
        let mut out = DdMat::zeros(m.nrows(), m.ncols());
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                out.set(i, j, Dd::of(m[(i, j)]));
            }
        }
        out
    }
    pub(crate) fn transpose(&self) -> DdMat {
        let mut out = DdMat::zeros(self.cols, self.rows);
        for i in 0..self.rows {
            for j in 0..self.cols {
                out.set(j, i, self.at(i, j));
            }
        }
        out
    }
    /// self + sign * o
    pub(crate) fn add(&self, o: &DdMat, sign: f64) -> DdMat {
        let mut out = self.clone();
        for (x, y) in out.v.iter_mut().zip(&o.v) {
            *x = x.add(if sign < 0.0 { y.neg() } else { *y });
        }
        out
    }
    /// The rows x cols block at (r0, c0).
    pub(crate) fn block(&self, r0: usize, c0: usize, rows: usize, cols: usize) -> DdMat {
        let mut out = DdMat::zeros(rows, cols);
        for i in 0..rows {
            for j in 0..cols {
                out.set(i, j, self.at(r0 + i, c0 + j));
            }
        }
        out
    }
    /// Rounded to f64.
    pub(crate) fn to_mat(&self) -> Mat {
        Mat::from_fn(self.rows, self.cols, |i, j| self.to_f64(i, j))
    }
}
