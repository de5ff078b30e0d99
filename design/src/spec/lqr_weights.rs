//! `[design.lqr]`: the weights of the LQR and Kalman design, as the spec gives them.

use super::{num_text, WEIGHT_RANGE};
use crate::error::{DesignError, Result};
use serde::{Deserialize, Serialize};

/// `[design.lqr]`: the LQR's weights (see the module docs for where each enters).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqrWeights {
    /// Output weight: Q = q C^T C (per mm^2).
    #[serde(default = "default_q")]
    pub q: f64,
    /// Input weight: R = r I (per V^2).
    #[serde(default = "default_r")]
    pub r: f64,
    /// Kalman process noise intensity on the plant state: W = w I.
    #[serde(default = "default_w")]
    pub w: f64,
    /// Kalman measurement noise intensity: V = v I.
    #[serde(default = "default_v")]
    pub v: f64,
}

fn default_q() -> f64 {
    1.0
}
fn default_r() -> f64 {
    1.0
}
fn default_w() -> f64 {
    1e-4
}
fn default_v() -> f64 {
    1e-4
}

impl Default for LqrWeights {
    fn default() -> Self {
        LqrWeights {
            q: default_q(),
            r: default_r(),
            w: default_w(),
            v: default_v(),
        }
    }
}

impl LqrWeights {
    /// q and w may be 0 (no output weight, no process noise); r and v must be positive.
    pub fn validate(&self) -> Result<()> {
        let (lo, hi) = WEIGHT_RANGE;
        for (name, v, zero_ok) in [
            ("design.lqr.q", self.q, true),
            ("design.lqr.r", self.r, false),
            ("design.lqr.w", self.w, true),
            ("design.lqr.v", self.v, false),
        ] {
            let ok = v.is_finite() && ((zero_ok && v == 0.0) || (lo..=hi).contains(&v));
            if !ok {
                return Err(DesignError::Field {
                    field: name.into(),
                    reason: format!(
                        "must be a finite number in [{}, {}]{}, got {}",
                        num_text(lo),
                        num_text(hi),
                        if zero_ok { " or 0" } else { "" },
                        num_text(v)
                    ),
                });
            }
        }
        Ok(())
    }
}
