//! The fine frequency grid the phase estimators bisect: 256 points 2^-F Hz apart, and the estimate's format.
//!
//! An estimate is an unsigned integer `e` standing for `e 2^-F` Hz ([`Grid::frac_bits`] = F
//! fraction bits); it is always one of the grid's points `origin + j` (j in 0..256, found by
//! an 8-step bisection of per-point compares), so it is the largest grid frequency at or
//! below the input's, clamped to the grid's ends. F is the finest of 0..=6 whose 256 points
//! span the family with 1.5 Hz to spare on each side (8-20 Hz: F = 4, 1/16 Hz, grid 6.5 to
//! 22.4375 Hz, the estimate 9 bits unsigned).

use crate::error::{field, Result};
use crate::family::Family;

/// Grid points (an 8-bit index).
pub const GRID_POINTS: usize = 256;
/// Bisection steps: log2 of [`GRID_POINTS`].
pub const GRID_INDEX_BITS: u32 = 8;
/// Margin of the grid beyond the family's ends.
const MARGIN_HZ: f64 = 1.5;
/// The finest resolution tried: 2^-6 Hz.
const MAX_FRAC_BITS: u32 = 6;

/// The grid: its first point and its resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    /// The first point, in units of 2^-F Hz.
    pub origin: i64,
    pub frac_bits: u32,
}

impl Grid {
    pub fn of_family(family: &Family) -> Result<Grid> {
        let lo = family.frequencies_hz[0] - MARGIN_HZ;
        let hi = family.frequencies_hz[family.len() - 1] + MARGIN_HZ;
        for f in (0..=MAX_FRAC_BITS).rev() {
            let lsb = (-(f as f64)).exp2();
            let origin = (lo.max(lsb) / lsb).floor() as i64;
            if (origin + GRID_POINTS as i64 - 1) as f64 * lsb >= hi {
                return Ok(Grid {
                    origin,
                    frac_bits: f,
                });
            }
        }
        Err(field(
            "family.frequencies_hz",
            format!("{lo} to {hi} Hz does not fit {GRID_POINTS} points of 1 Hz: the family is too wide for one estimator"),
        ))
    }

    pub fn lsb_hz(&self) -> f64 {
        (-(self.frac_bits as f64)).exp2()
    }

    /// Frequency of grid point j (design time).
    pub fn hz(&self, j: usize) -> f64 {
        (self.origin + j as i64) as f64 * self.lsb_hz()
    }

    /// The phase step of grid point j at the sample rate (design time).
    pub fn theta(&self, j: usize, sample_rate_hz: f64) -> f64 {
        2.0 * std::f64::consts::PI * self.hz(j) / sample_rate_hz
    }

    /// The least estimate an input of at least `hz` gives: the grid point at or above `hz`.
    pub fn key_at(&self, hz: f64) -> i64 {
        ((hz / self.lsb_hz()) - 1e-9).ceil() as i64
    }

    /// The frequency of an estimate (for reports).
    pub fn estimate_hz(&self, e: i64) -> f64 {
        e as f64 * self.lsb_hz()
    }

    /// The estimate: `origin + j` for the largest j in 0..256 whose compare `at_or_above(j)`
    /// holds (j = 0 when none does). `at_or_above` must be monotone (true up to some j).
    pub fn bisect(&self, mut at_or_above: impl FnMut(usize) -> bool) -> i64 {
        let mut j = 0usize;
        for bit in (0..GRID_INDEX_BITS).rev() {
            let t = j | (1 << bit);
            if at_or_above(t) {
                j = t;
            }
        }
        self.origin + j as i64
    }
}

/// A leaky integrator `a <- a + x - (a >> shift)` (arithmetic shift): with |x| <= M it keeps
/// |a| <= (M + 1) 2^shift, so its width is that of M plus `shift` + 1 bits.
pub fn leak(a: i64, x: i64, shift: u32) -> i64 {
    a + x - (a >> shift)
}
