//! Estimators (b) and (c) on the exosystem pair: the phase step from cross and dot products, and the second-difference (three-sample) identity.
//!
//! Both read the quadrature pair `x = (x0, x1)` (18-bit signed words, [`crate::INPUT_BITS`]),
//! average two products over a leaky integrator of 2^[`LEAK_SHIFT`] samples, and bisect the
//! fine [`Grid`] with one compare of two products per step (8 steps; a constant ROM of 256
//! points). The estimate is in units of 2^-F Hz ([`Grid`]).
//!
//! (b) **Phase increment**: `c = x[k-1] x x[k]` (cross) and `d = x[k-1] . x[k]` (dot) are
//! `|x|^2 sin theta` and `|x|^2 cos theta` for a circle rotating by theta per sample; the
//! estimate is at or above grid point j iff `C cos theta_j - D sin theta_j >= 0`. On an ellipse
//! (an observer tuned away from the input) the cross product is constant but the dot is not,
//! so its average biases theta low by the ellipse's ratio 2 |a x b| / (|a|^2 + |b|^2).
//!
//! (c) **Second difference**: for any sinusoid, circle or ellipse, per component
//! `x[k] + x[k-2] = 2 cos theta x[k-1]`, so `n = -x[k-1] (x[k] - 2 x[k-1] + x[k-2])` equals
//! `kappa x[k-1]^2` with `kappa = 2 (1 - cos theta)`; the estimate is at or above grid point j
//! iff `N >= (kappa_j R) >> 24` (kappa_j in 24 fraction bits, R the averaged `x[k-1]^2`).
//!
//! Widths, with |x| < 2^17: (b) |c|, |d| < 2^35, so C, D < (2^35 + 1) 2^5 < 2^41 (42-bit
//! registers); the ROM holds cos, sin in 17 fraction bits (18 bits unsigned); a compare's
//! products are < 2^58, their difference < 2^59. (c) `|x[k] - 2 x[k-1] + x[k-2]| < 2^19`,
//! |n| < 2^37 (two components), N < 2^43 (44-bit register); R < 2^41; kappa_j < 2^19 (0.019 at
//! 22 Hz and 1 kHz, checked at design time), kappa_j R < 2^60. Everything fits i64 with room.

use crate::error::{field, Result};
use crate::family::Family;
use crate::grid::{leak, Grid, GRID_POINTS};

/// The averaging time constant: 2^5 = 32 samples.
pub const LEAK_SHIFT: u32 = 5;
/// Fraction bits of the cos/sin ROM of (b).
pub const TRIG_FRAC: u32 = 17;
/// Fraction bits of the kappa ROM of (c).
pub const KAPPA_FRAC: u32 = 24;
/// kappa_j must stay below 2^19 (the width bound above).
const KAPPA_MAX: i64 = 1 << 19;

/// Which identity the estimator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhaseKind {
    /// (b) cross and dot products of consecutive samples.
    CrossDot,
    /// (c) the second difference against the power.
    SecondDifference,
}

/// The registers and ROM of estimator (b) or (c).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhaseEstimator {
    kind: PhaseKind,
    grid: Grid,
    /// (b): (cos, sin) per grid point; (c): (kappa, 0).
    rom: Vec<(i64, i64)>,
    /// The least averaged power (D for (b), R for (c)) for a valid estimate.
    power_gate: i64,
    x1: (i64, i64),
    x2: (i64, i64),
    /// Samples seen since reset, saturating at 2^LEAK_SHIFT + 2 (the average's warm-up).
    seen: u8,
    /// (b): C, D; (c): N, R.
    num: i64,
    den: i64,
}

const WARM_UP: u8 = (1 << LEAK_SHIFT) + 2;

impl PhaseEstimator {
    /// `power_gate`: the least averaged power for an estimate, in input LSB^2 x 2^LEAK_SHIFT
    /// (an input of amplitude a gives about a^2 2^LEAK_SHIFT for (b), half that for (c)).
    pub fn new(kind: PhaseKind, family: &Family, power_gate: i64) -> Result<PhaseEstimator> {
        let grid = Grid::of_family(family)?;
        let fs = family.sample_rate_hz;
        let rom: Vec<(i64, i64)> = (0..GRID_POINTS)
            .map(|j| {
                let t = grid.theta(j, fs);
                match kind {
                    PhaseKind::CrossDot => (
                        (t.cos() * (1u64 << TRIG_FRAC) as f64).round() as i64,
                        (t.sin() * (1u64 << TRIG_FRAC) as f64).round() as i64,
                    ),
                    PhaseKind::SecondDifference => (
                        (2.0 * (1.0 - t.cos()) * (1u64 << KAPPA_FRAC) as f64).round() as i64,
                        0,
                    ),
                }
            })
            .collect();
        if rom
            .iter()
            .any(|r| r.0 >= KAPPA_MAX && kind == PhaseKind::SecondDifference)
        {
            return Err(field(
                "family.frequencies_hz",
                format!("the grid reaches {} Hz, where kappa exceeds 2^19 / 2^24: too near the sample rate", grid.hz(GRID_POINTS - 1)),
            ));
        }
        if !(1..1i64 << 40).contains(&power_gate) {
            return Err(field(
                "power_gate",
                format!("must be in [1, 2^40), got {power_gate}"),
            ));
        }
        Ok(PhaseEstimator {
            kind,
            grid,
            rom,
            power_gate,
            x1: (0, 0),
            x2: (0, 0),
            seen: 0,
            num: 0,
            den: 0,
        })
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }

    pub fn kind(&self) -> PhaseKind {
        self.kind
    }

    /// The constant ROM (for the hardware and its tests).
    pub fn rom(&self) -> &[(i64, i64)] {
        &self.rom
    }

    /// The averaged registers: (C, D) for (b), (N, R) for (c).
    pub fn registers(&self) -> (i64, i64) {
        (self.num, self.den)
    }

    /// One sample of the pair; the estimate in 2^-F Hz once the average is warm and the power
    /// is above the gate.
    pub fn step(&mut self, x: (i64, i64)) -> Option<i64> {
        let lim = 1i64 << (crate::INPUT_BITS - 1);
        debug_assert!(x.0.abs() < lim && x.1.abs() < lim);
        let (p, q) = match self.kind {
            PhaseKind::CrossDot => (
                self.x1.0 * x.1 - self.x1.1 * x.0,
                self.x1.0 * x.0 + self.x1.1 * x.1,
            ),
            PhaseKind::SecondDifference => {
                let d0 = x.0 - 2 * self.x1.0 + self.x2.0;
                let d1 = x.1 - 2 * self.x1.1 + self.x2.1;
                (
                    -(self.x1.0 * d0 + self.x1.1 * d1),
                    self.x1.0 * self.x1.0 + self.x1.1 * self.x1.1,
                )
            }
        };
        self.num = leak(self.num, p, LEAK_SHIFT);
        self.den = leak(self.den, q, LEAK_SHIFT);
        debug_assert!(self.num.abs() < 1 << 43 && self.den.abs() < 1 << 43);
        self.x2 = self.x1;
        self.x1 = x;
        self.seen = (self.seen + 1).min(WARM_UP);
        if self.seen < WARM_UP || self.den < self.power_gate {
            return None;
        }
        let (num, den) = (self.num, self.den);
        let rom = &self.rom;
        Some(match self.kind {
            PhaseKind::CrossDot => self.grid.bisect(|j| num * rom[j].0 - den * rom[j].1 >= 0),
            PhaseKind::SecondDifference => {
                self.grid.bisect(|j| num >= (rom[j].0 * den) >> KAPPA_FRAC)
            }
        })
    }
}
