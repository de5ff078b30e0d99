//! The datapath IR: one sample's computation as a dataflow graph of exact fixed-point operations.
//!
//! Every value carries its [`Ty`] (signedness, width, fraction bits). Products and sums are exact
//! (their widths follow from the operand types), the only rounding is [`Op::Narrow`] (round half
//! up, as `avc_plan::format::round_half_up`), and the only saturation is [`Op::Clamp`]. The graph
//! is built ([`crate::lower_plan`]) in the order of the plan crate's documentation, so evaluating
//! it ([`Graph::evaluate`]) is the plan's arithmetic on raw integers.

use crate::error::{HdlError, Result};
use avc_plan::format::{round_half_up, Format};
use serde::Serialize;

/// Index of a node (and of the value it produces) in [`Graph::nodes`].
pub type ValueId = usize;

/// The type of a value: a two's complement (or unsigned) word and its fraction bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct Ty {
    pub signed: bool,
    pub width: u32,
    pub frac: i32,
}

impl Ty {
    pub fn of(format: Format) -> Ty {
        Ty {
            signed: format.signed,
            width: format.word_length,
            frac: format.frac(),
        }
    }

    /// A one-bit condition.
    pub fn bit() -> Ty {
        Ty {
            signed: false,
            width: 1,
            frac: 0,
        }
    }

    pub fn signed(width: u32, frac: i32) -> Ty {
        Ty {
            signed: true,
            width,
            frac,
        }
    }

    pub fn format(&self) -> Format {
        Format {
            signed: self.signed,
            word_length: self.width,
            integer_length: self.width as i32 - self.frac,
        }
    }

    /// Width of the value as a signed word (an unsigned word gets a zero sign bit).
    pub fn signed_width(&self) -> u32 {
        self.width + u32::from(!self.signed)
    }

    pub fn min_raw(&self) -> i128 {
        if self.signed {
            -(1i128 << (self.width - 1))
        } else {
            0
        }
    }

    pub fn max_raw(&self) -> i128 {
        if self.signed {
            (1i128 << (self.width - 1)) - 1
        } else {
            (1i128 << self.width) - 1
        }
    }

    pub fn contains(&self, raw: i128) -> bool {
        raw >= self.min_raw() && raw <= self.max_raw()
    }
}

impl std::fmt::Display for Ty {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (frac {})", self.format(), self.frac)
    }
}

/// A value the datapath reads but does not compute: controller state (stable while computing) or
/// a sample input latched at the strobe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Source {
    /// Observer state xhat_i before this sample's update.
    Xhat(usize),
    Phi1,
    Phi2,
    /// in_si decided by the previous sample's law.
    InSiPending,
    /// `counter >= t0_samples`, taken before the counter advances.
    T0Reached,
    /// The enable input as latched at the strobe.
    Enable,
    /// ADC code of output c, latched at the strobe.
    AdcCode(usize),
    /// `dac - dac_offset_code` of input c as presented at the strobe.
    UApplied(usize),
    /// Word k of the active coefficient bank ([`avc_plan::Plan::coefficients`] order).
    Coef(usize),
}

/// A comparison of two aligned words.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

impl Cmp {
    pub fn holds(self, a: i128, b: i128) -> bool {
        match self {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Gt => a > b,
            Cmp::Ge => a >= b,
        }
    }
}

/// One operation. Operands of Add, Sub, Clamp, Compare and Select are aligned to the largest
/// fraction count among them (exact left shifts) before the operation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Op {
    Input(Source),
    /// A raw word in the node's type.
    Const(i128),
    /// Exact product.
    Mul(ValueId, ValueId),
    /// Exact sum.
    Add(ValueId, ValueId),
    /// Exact difference.
    Sub(ValueId, ValueId),
    /// Round half up (or exact left shift) to the node's type.
    Narrow(ValueId),
    /// clamp(x, lo, hi); the node's fraction count equals the aligned one.
    Clamp {
        x: ValueId,
        lo: ValueId,
        hi: ValueId,
    },
    /// x < lo or x > hi: the clamp with the same operands is active.
    OutOfRange {
        x: ValueId,
        lo: ValueId,
        hi: ValueId,
    },
    Compare(Cmp, ValueId, ValueId),
    /// cond ? then : otherwise.
    Select {
        cond: ValueId,
        then: ValueId,
        otherwise: ValueId,
    },
    And(ValueId, ValueId),
    Or(ValueId, ValueId),
    Not(ValueId),
    /// Exact sum of products, each aligned to the node's fraction count: an adder tree of
    /// products fused so one multiplier accumulates it ([`crate::passes::fuse_products`]), or a
    /// sum or difference made as `x * 1 +- y * 1` ([`crate::passes::sums_on_multiplier`]).
    /// With fewer fraction bits than its terms' largest count F, the exact sum at F is then
    /// narrowed once to the node's type, round half up ([`crate::passes::fuse_narrowing`]): the
    /// same value as a Narrow of the exact sum.
    MulSum(Vec<(ValueId, ValueId)>),
}

impl Op {
    /// The (a, b) operand pairs of a product or a sum of products.
    pub fn terms(&self) -> Vec<(ValueId, ValueId)> {
        match self {
            Op::Mul(a, b) => vec![(*a, *b)],
            Op::MulSum(terms) => terms.clone(),
            _ => vec![],
        }
    }

    pub fn operands(&self) -> Vec<ValueId> {
        match *self {
            Op::Input(_) | Op::Const(_) => vec![],
            Op::Mul(a, b)
            | Op::Add(a, b)
            | Op::Sub(a, b)
            | Op::Compare(_, a, b)
            | Op::And(a, b)
            | Op::Or(a, b) => {
                vec![a, b]
            }
            Op::Narrow(a) | Op::Not(a) => vec![a],
            Op::Clamp { x, lo, hi } | Op::OutOfRange { x, lo, hi } => vec![x, lo, hi],
            Op::Select {
                cond,
                then,
                otherwise,
            } => vec![cond, then, otherwise],
            Op::MulSum(ref terms) => terms.iter().flat_map(|&(a, b)| [a, b]).collect(),
        }
    }

    /// The same operation with every operand renamed by `f` (for passes that renumber nodes).
    pub fn map_operands(&self, f: &dyn Fn(ValueId) -> ValueId) -> Op {
        match *self {
            Op::Input(s) => Op::Input(s),
            Op::Const(k) => Op::Const(k),
            Op::Mul(a, b) => Op::Mul(f(a), f(b)),
            Op::Add(a, b) => Op::Add(f(a), f(b)),
            Op::Sub(a, b) => Op::Sub(f(a), f(b)),
            Op::Narrow(a) => Op::Narrow(f(a)),
            Op::Clamp { x, lo, hi } => Op::Clamp {
                x: f(x),
                lo: f(lo),
                hi: f(hi),
            },
            Op::OutOfRange { x, lo, hi } => Op::OutOfRange {
                x: f(x),
                lo: f(lo),
                hi: f(hi),
            },
            Op::Compare(c, a, b) => Op::Compare(c, f(a), f(b)),
            Op::Select {
                cond,
                then,
                otherwise,
            } => Op::Select {
                cond: f(cond),
                then: f(then),
                otherwise: f(otherwise),
            },
            Op::And(a, b) => Op::And(f(a), f(b)),
            Op::Or(a, b) => Op::Or(f(a), f(b)),
            Op::Not(a) => Op::Not(f(a)),
            Op::MulSum(ref terms) => Op::MulSum(terms.iter().map(|&(a, b)| (f(a), f(b))).collect()),
        }
    }

    /// Inputs and constants are always available and occupy no datapath register.
    pub fn is_free(&self) -> bool {
        matches!(self, Op::Input(_) | Op::Const(_))
    }

    /// A product or a sum of products: runs on a multiplier.
    pub fn is_mul(&self) -> bool {
        matches!(self, Op::Mul(..) | Op::MulSum(_))
    }

    /// Short name of the operation kind (manifest, report).
    pub fn kind(&self) -> &'static str {
        match self {
            Op::Input(_) => "input",
            Op::Const(_) => "const",
            Op::Mul(..) => "mul",
            Op::MulSum(_) => "mul_sum",
            Op::Add(..) => "add",
            Op::Sub(..) => "sub",
            Op::Narrow(_) => "narrow",
            Op::Clamp { .. } => "clamp",
            Op::OutOfRange { .. } => "out_of_range",
            Op::Compare(..) => "compare",
            Op::Select { .. } => "select",
            Op::And(..) => "and",
            Op::Or(..) => "or",
            Op::Not(_) => "not",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Node {
    /// A Verilog-safe identifier saying what the value is (`xhat0_new`, `fw0_sum`).
    pub name: String,
    pub op: Op,
    pub ty: Ty,
}

/// Where a computed value goes when the sample's computation commits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Sink {
    Xhat(usize),
    Phi1,
    Phi2,
    InSiPending,
    DacPending(usize),
    HSaturated(usize),
    FSaturated(usize),
    /// The state guard's "a state write clamped in this sample" bit: sets the sticky
    /// `state_clamped` and counts in `state_clamps` at the commit (no state register of its own).
    StateClamp,
}

impl Sink {
    /// The source that reads this sink's state in the next sample (the state a new value
    /// replaces), for the sinks whose state register the computation may overwrite in place.
    pub fn replaces(self) -> Option<Source> {
        match self {
            Sink::Xhat(i) => Some(Source::Xhat(i)),
            Sink::Phi1 => Some(Source::Phi1),
            Sink::Phi2 => Some(Source::Phi2),
            _ => None,
        }
    }
}

/// The dataflow graph of one sample; nodes are in topological order.
#[derive(Debug, Clone, Serialize)]
pub struct Graph {
    pub nodes: Vec<Node>,
    pub sinks: Vec<(Sink, ValueId)>,
}

impl Graph {
    pub fn consumers(&self) -> Vec<Vec<ValueId>> {
        let mut c = vec![Vec::new(); self.nodes.len()];
        for (v, node) in self.nodes.iter().enumerate() {
            for a in node.op.operands() {
                if !c[a].contains(&v) {
                    c[a].push(v);
                }
            }
        }
        c
    }

    /// Products, counting every term of a sum of products.
    pub fn products(&self) -> usize {
        self.nodes.iter().map(|n| n.op.terms().len()).sum()
    }

    pub fn sink(&self, sink: Sink) -> Option<ValueId> {
        self.sinks.iter().find(|(s, _)| *s == sink).map(|(_, v)| *v)
    }

    /// One line per node and per sink (`v12 xhat0_new <+/-33,27> = narrow v11`): the golden
    /// form passes are compared in.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        for (v, n) in self.nodes.iter().enumerate() {
            let ops: Vec<String> = n.op.operands().iter().map(|a| format!("v{a}")).collect();
            let detail = match &n.op {
                Op::Input(s) => format!(" {s:?}"),
                Op::Const(k) => format!(" {k}"),
                Op::Compare(c, ..) => format!(" {c:?}"),
                _ => String::new(),
            };
            let line = format!(
                "v{v} {} {} = {}{detail} {}",
                n.name,
                n.ty.format(),
                n.op.kind(),
                ops.join(" ")
            );
            out.push_str(line.trim_end());
            out.push('\n');
        }
        for (sink, v) in &self.sinks {
            out.push_str(&format!("{sink:?} <- v{v}\n"));
        }
        out
    }

    /// Checks the structural invariants: topological order, operand types, exact widths.
    pub fn check(&self) -> Result<()> {
        let bad = |v: usize, why: String| {
            Err(HdlError::Ir(format!(
                "node {v} `{}`: {why}",
                self.nodes[v].name
            )))
        };
        for (v, node) in self.nodes.iter().enumerate() {
            for a in node.op.operands() {
                if a >= v {
                    return bad(v, format!("operand {a} is not computed before it"));
                }
            }
            let ty = node.ty;
            if ty.width == 0 || ty.width > 120 {
                return bad(v, format!("width {} is out of range", ty.width));
            }
            let t = |a: ValueId| self.nodes[a].ty;
            match node.op {
                Op::Mul(a, b) => {
                    if ty != mul_ty(t(a), t(b)) {
                        return bad(v, "product type is not the exact one".into());
                    }
                }
                Op::MulSum(ref terms) => {
                    let f = terms.iter().map(|&(a, b)| mul_ty(t(a), t(b)).frac).max();
                    // An unsigned word is a slice of the exact sum (a narrowing folded in: the
                    // range proof keeps the sum inside it), signed or not.
                    if terms.is_empty() || f.is_none_or(|f| ty.frac > f) {
                        return bad(
                            v,
                            "a sum of products is at most at its terms' largest fraction count"
                                .into(),
                        );
                    }
                }
                Op::Add(a, b) | Op::Sub(a, b) => {
                    if ty != sum_ty(t(a), t(b)) {
                        return bad(v, "sum type is not the exact one".into());
                    }
                }
                Op::Clamp { x, lo, hi } => {
                    if ty.frac != common_ty(&[t(x), t(lo), t(hi)]).frac {
                        return bad(
                            v,
                            "clamp result has another fraction count than its operands".into(),
                        );
                    }
                }
                Op::Select {
                    cond,
                    then,
                    otherwise,
                } => {
                    if t(cond) != Ty::bit() || ty != common_ty(&[t(then), t(otherwise)]) {
                        return bad(v, "select types do not match".into());
                    }
                }
                Op::OutOfRange { .. } | Op::Compare(..) => {
                    if ty != Ty::bit() {
                        return bad(v, "a condition must be one bit".into());
                    }
                }
                Op::And(a, b) | Op::Or(a, b) => {
                    if ty != Ty::bit() || t(a) != Ty::bit() || t(b) != Ty::bit() {
                        return bad(v, "logic on non-bits".into());
                    }
                }
                Op::Not(a) => {
                    if ty != Ty::bit() || t(a) != Ty::bit() {
                        return bad(v, "logic on non-bits".into());
                    }
                }
                Op::Const(raw) => {
                    if !ty.contains(raw) {
                        return bad(v, format!("constant {raw} does not fit {ty}"));
                    }
                }
                Op::Input(_) | Op::Narrow(_) => {}
            }
        }
        Ok(())
    }

    /// The fraction count a product or a sum of products is accumulated at: its terms' largest
    /// (the node's own when it is not narrowed; 0 for other nodes).
    pub fn sum_frac(&self, v: ValueId) -> i32 {
        let n = &self.nodes;
        n[v].op
            .terms()
            .iter()
            .map(|&(a, b)| n[a].ty.frac + n[b].ty.frac)
            .max()
            .unwrap_or(0)
            .max(n[v].ty.frac)
    }

    /// Bits a sum of products needs at [`Graph::sum_frac`]: the node's word with the fraction
    /// bits the narrowing drops, and one for the rounding half (the node's width otherwise), but
    /// no more than the exact sum can occupy: its widest aligned product, one bit per doubling
    /// of the term count, one for the half. A wider word above that is the sign, replicated.
    pub fn sum_width(&self, v: ValueId) -> u32 {
        let ty = self.nodes[v].ty;
        let sum_frac = self.sum_frac(v);
        let d = (sum_frac - ty.frac) as u32;
        let word = if d == 0 { ty.width } else { ty.width + d + 1 };
        let terms = self.nodes[v].op.terms();
        if terms.is_empty() {
            return word;
        }
        let widest = terms
            .iter()
            .map(|&(a, b)| {
                let (ta, tb) = (self.nodes[a].ty, self.nodes[b].ty);
                ta.signed_width() + tb.signed_width() + (sum_frac - ta.frac - tb.frac) as u32
            })
            .max()
            .unwrap_or(0);
        let growth = usize::BITS - (terms.len() - 1).leading_zeros();
        word.min(widest + growth + u32::from(d > 0))
    }

    /// Evaluates the graph on raw integers; `read` gives the raw word of every [`Source`].
    /// Fails if a value leaves its type (the plan's range proof would be wrong).
    pub fn evaluate(&self, read: &dyn Fn(Source) -> i128) -> Result<Vec<i128>> {
        let mut val: Vec<i128> = Vec::with_capacity(self.nodes.len());
        for (v, node) in self.nodes.iter().enumerate() {
            let ty = node.ty;
            let at = |a: ValueId, frac: i32| val[a] << (frac - self.nodes[a].ty.frac);
            let raw = match node.op {
                Op::Input(s) => read(s),
                Op::Const(k) => k,
                Op::Mul(a, b) => val[a] * val[b],
                Op::MulSum(ref terms) => {
                    let sum_frac = self.sum_frac(v);
                    let exact: i128 = terms
                        .iter()
                        .map(|&(a, b)| {
                            let f = self.nodes[a].ty.frac + self.nodes[b].ty.frac;
                            (val[a] * val[b]) << (sum_frac - f)
                        })
                        .sum();
                    round_half_up(exact, sum_frac, ty.frac)
                }
                Op::Add(a, b) => at(a, ty.frac) + at(b, ty.frac),
                Op::Sub(a, b) => at(a, ty.frac) - at(b, ty.frac),
                Op::Narrow(a) => round_half_up(val[a], self.nodes[a].ty.frac, ty.frac),
                Op::Clamp { x, lo, hi } => {
                    let f = ty.frac;
                    let (xv, l, h) = (at(x, f), at(lo, f), at(hi, f));
                    if xv < l {
                        l
                    } else if xv > h {
                        h
                    } else {
                        xv
                    }
                }
                Op::OutOfRange { x, lo, hi } => {
                    let f =
                        common_ty(&[self.nodes[x].ty, self.nodes[lo].ty, self.nodes[hi].ty]).frac;
                    i128::from(at(x, f) < at(lo, f) || at(x, f) > at(hi, f))
                }
                Op::Compare(c, a, b) => {
                    let f = common_ty(&[self.nodes[a].ty, self.nodes[b].ty]).frac;
                    i128::from(c.holds(at(a, f), at(b, f)))
                }
                Op::Select {
                    cond,
                    then,
                    otherwise,
                } => {
                    if val[cond] != 0 {
                        at(then, ty.frac)
                    } else {
                        at(otherwise, ty.frac)
                    }
                }
                Op::And(a, b) => val[a] & val[b],
                Op::Or(a, b) => val[a] | val[b],
                Op::Not(a) => 1 - val[a],
            };
            if !ty.contains(raw) {
                return Err(HdlError::Overflow {
                    node: node.name.clone(),
                    raw,
                    format: ty.to_string(),
                });
            }
            val.push(raw);
        }
        Ok(val)
    }
}

/// Exact product type: signed, widths (as signed words) add, fraction bits add.
pub fn mul_ty(a: Ty, b: Ty) -> Ty {
    Ty::signed(a.signed_width() + b.signed_width(), a.frac + b.frac)
}

/// Exact sum or difference type: aligned to the larger fraction count, one carry bit.
pub fn sum_ty(a: Ty, b: Ty) -> Ty {
    let f = a.frac.max(b.frac);
    let wa = a.signed_width() + (f - a.frac) as u32;
    let wb = b.signed_width() + (f - b.frac) as u32;
    Ty::signed(wa.max(wb) + 1, f)
}

/// The type several operands are compared or selected in: their own type when they all agree,
/// else the signed word holding every one of them aligned to the largest fraction count.
pub fn common_ty(tys: &[Ty]) -> Ty {
    if tys.windows(2).all(|w| w[0] == w[1]) {
        return tys[0];
    }
    let f = tys.iter().map(|t| t.frac).max().unwrap_or(0);
    let w = tys
        .iter()
        .map(|t| t.signed_width() + (f - t.frac) as u32)
        .max()
        .unwrap_or(1);
    Ty::signed(w, f)
}

/// One entry of the coefficient table (manifest, report).
#[derive(Debug, Clone, Serialize)]
pub struct CoefEntry {
    pub name: String,
    pub value: f64,
    pub quantised: f64,
    pub raw: i64,
    pub format: Format,
    /// Whether a multiplier uses it (zero words are left out of the datapath: exact).
    pub used: bool,
}
