//! The observer update of the lowering: the state writes, rounded as the plan says, and in hardware with a run-time bank saturated to their formats with the sample's "a state clamp acted" bit.

use super::{Builder, Sources};
use crate::ir::{Op, Ty, ValueId};
use avc_plan::Plan;

impl Builder {
    /// The largest |sum of the products `terms`| their operand formats allow, at the sum's
    /// fraction count (None: a term is not a product, or the bound overflows i128).
    fn products_bound(&self, terms: &[ValueId]) -> Option<i128> {
        let magnitude = |t: Ty| -> Option<i128> {
            let w = if t.signed { t.width - 1 } else { t.width };
            1i128.checked_shl(w)
        };
        let mut parts = Vec::new();
        for &t in terms {
            let Op::Mul(a, b) = self.nodes[t].op else {
                return None;
            };
            let (ta, tb) = (self.ty(a), self.ty(b));
            parts.push((
                magnitude(ta)?.checked_mul(magnitude(tb)?)?,
                ta.frac + tb.frac,
            ));
        }
        let frac = parts.iter().map(|p| p.1).max()?;
        parts.iter().try_fold(0i128, |acc, &(m, f)| {
            acc.checked_add(m.checked_mul(1i128.checked_shl((frac - f) as u32)?)?)
        })
    }

    /// The guarded state write: the exact sum rounded half up to `to`'s fraction bits in a
    /// word that holds the whole rounded range of the sum (so the rounding cannot wrap), then
    /// clamped to `to`'s range. Returns the word and its "a clamp acted" bit (None: no terms).
    fn sum_saturate(
        &mut self,
        name: &str,
        terms: Vec<ValueId>,
        to: Ty,
        range: (i128, i128),
    ) -> (ValueId, Option<ValueId>) {
        if terms.is_empty() {
            return (self.constant(format!("{name}_zero"), 0, to), None);
        }
        let bound = self.products_bound(&terms);
        let sum = self.sum_tree(name, terms);
        let s = self.ty(sum);
        let dropped = s.frac - to.frac;
        // The word every rounded value of the sum fits: from the operand formats' largest
        // products (any bank words may be loaded), else from the adder tree's exact type.
        let width = match bound.and_then(|m| m.checked_shr(dropped.max(0) as u32)) {
            Some(r) if dropped >= 0 => super::signed_width_holding(-r - 1, r + 1),
            _ if dropped > 0 => s.width - dropped as u32 + 1,
            _ => s.width + dropped.unsigned_abs(),
        };
        let rounded = self.narrow(
            format!("{name}_rounded"),
            sum,
            Ty::signed(width.max(to.width + 1), to.frac),
        );
        let lo = self.constant(format!("{name}_min"), range.0, to);
        let hi = self.constant(format!("{name}_max"), range.1, to);
        // One fabric clamp and its range test on the rounded word's register: a compare feeding
        // a mux select in one clock (a few ns of the 25 at 40 MHz), not the law's registered
        // stages, whose extra register writes cost more fabric than the guard itself.
        let word = self.push(name, Op::Clamp { x: rounded, lo, hi }, to);
        let active = self.push(
            format!("{name}_out_of_range"),
            Op::OutOfRange { x: rounded, lo, hi },
            Ty::bit(),
        );
        (word, Some(active))
    }
}

/// 2. The observer update: xhat_new = Ao xhat + Bo_u u_applied + Bo_y y; with `guard` (a
///    run-time bank, which can switch sets between samples) each write saturates to its format
///    and the second result is the sample's "a state clamp acted" bit.
pub(super) fn observer_update(
    b: &mut Builder,
    plan: &Plan,
    src: &Sources,
    guard: bool,
) -> (Vec<ValueId>, Option<ValueId>) {
    let nx = plan.n + plan.r;
    let (xhat, u_applied, y) = (&src.xhat, &src.u_applied, &src.y);
    let mut xhat_new = Vec::with_capacity(nx);
    let mut clamped: Option<ValueId> = None;
    for i in 0..nx {
        let mut terms = Vec::new();
        for (j, &x) in xhat.iter().enumerate() {
            if let Some(k) = b.coef(format!("ao_{i}_{j}"), &plan.ao[i][j]) {
                terms.push(b.mul(format!("xhat{i}_ao{j}_prod"), k, x));
            }
        }
        for (c, &u) in u_applied.iter().enumerate() {
            if let Some(k) = b.coef(format!("bo_u_{i}_{c}"), &plan.bo_u[i][c]) {
                terms.push(b.mul(format!("xhat{i}_bou{c}_prod"), k, u));
            }
        }
        for (c, &yc) in y.iter().enumerate() {
            if let Some(k) = b.coef(format!("bo_y_{i}_{c}"), &plan.bo_y[i][c]) {
                terms.push(b.mul(format!("xhat{i}_boy{c}_prod"), k, yc));
            }
        }
        let (name, f) = (format!("xhat{i}_new"), plan.xhat[i].format);
        if !guard {
            xhat_new.push(b.sum_narrow(&name, terms, Ty::of(f)));
            continue;
        }
        let (word, active) = b.sum_saturate(&name, terms, Ty::of(f), (f.min_raw(), f.max_raw()));
        xhat_new.push(word);
        clamped = match (clamped, active) {
            (Some(c), Some(a)) => Some(b.push(format!("state_clamp{i}"), Op::Or(c, a), Ty::bit())),
            (c, a) => c.or(a),
        };
    }
    (xhat_new, clamped)
}
