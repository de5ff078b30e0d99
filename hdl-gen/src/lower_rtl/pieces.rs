//! Multipliers that make each product in pieces fitting one DSP slice, one piece per clock, accumulated exactly.
//!
//! A product `A x B` of a `wa x wb` multiplier is cut into pieces of the slice's ports: unsigned
//! low pieces of `a_bits - 1` (`b_bits - 1`) bits and a signed top piece, so
//! `A x B = sum over (i, j) of A_i x B_j x 2^(shift_ij)` exactly. Pipeline per product started in
//! step `s` with `P` pieces: step `s + j` loads piece `j` into the slice's A/B registers straight
//! from the operands' own registers (the schedule keeps them until the last piece), step
//! `s + 1 + j` multiplies (the slice's M/P register) and selects the alignment of piece `j`,
//! step `s + 2 + j` aligns it (a register, so the shift mux and the accumulator's carry chain are
//! separate paths), step `s + 3 + j` adds it into the accumulator; the value's own register
//! takes the sum from the accumulator in step `s + P + 3` (readable in `s + P + 4`).

use super::{bits_for, boxed, Lowering};
use crate::error::{HdlError, Result};
use crate::ir::ValueId;
use crate::rtl::{Arm, Expr, Item, Role, SigId, Stmt};
use crate::schedule::operand_pieces;

/// The pieces of one product: (A piece, B piece, shift) in issue order.
fn piece_plan(wa: u32, wb: u32, a_bits: u32, b_bits: u32) -> Vec<(u32, u32, u32)> {
    let (pa, pb) = (operand_pieces(wa, a_bits), operand_pieces(wb, b_bits));
    let mut out = Vec::new();
    for i in 0..pa {
        for j in 0..pb {
            out.push((i, j, (a_bits - 1) * i + (b_bits - 1) * j));
        }
    }
    out
}

impl Lowering<'_> {
    /// A term's own operand widths on A and B (as the scheduler oriented them).
    fn own_widths(&self, a: ValueId, b: ValueId) -> (u32, u32) {
        let g = &self.ir.graph;
        (g.nodes[a].ty.signed_width(), g.nodes[b].ty.signed_width())
    }

    /// Left shift aligning term (a, b) of node `v` to the fraction count it is summed at.
    fn term_alignment(&self, v: ValueId, a: ValueId, b: ValueId) -> u32 {
        let g = &self.ir.graph;
        (g.sum_frac(v) - g.nodes[a].ty.frac - g.nodes[b].ty.frac).max(0) as u32
    }

    /// The accumulator's start value for node `v`: the rounding half of its narrowing (0 when
    /// it is not narrowed), so the narrowed word is a slice of the sum.
    fn rounding_half(&self, v: ValueId) -> i128 {
        let g = &self.ir.graph;
        let d = g.sum_frac(v) - g.nodes[v].ty.frac;
        if d > 0 {
            1i128 << (d - 1)
        } else {
            0
        }
    }

    /// The distinct start values of multiplier `u`'s accumulator, 0 first (codes of `half`).
    fn unit_halves(&self, u: usize) -> Vec<i128> {
        let mut h: Vec<i128> = self.ir.schedule.multipliers[u]
            .products
            .iter()
            .map(|&(v, _, _)| self.rounding_half(v))
            .collect();
        h.push(0);
        h.sort_unstable();
        h.dedup();
        h
    }

    /// Room to pre-shift piece `index` of `count` of an `own`-bit A operand left inside the
    /// `bits`-bit A register: the signed top piece's spare bits (0 for a low piece).
    fn a_room(own: u32, count: u32, index: u32, bits: u32) -> u32 {
        let lo = (bits - 1) * index;
        if index + 1 == count && own - lo < bits {
            bits - (own - lo)
        } else {
            0
        }
    }

    /// The largest alignment shift multiplier `u`'s shifter takes: the smallest all-ones
    /// number covering every piece's shift once each top A piece is pre-shifted as far as its
    /// room allows (so a 28 x 28 product's top x top piece, at 24 + 17 = 41, does not cost the
    /// shifter a sixth stage when every other shift is below 32).
    fn unit_shift_cap(&self, u: usize, a_bits: u32, b_bits: u32) -> u32 {
        let lowest = self.ir.schedule.multipliers[u]
            .products
            .iter()
            .flat_map(|&(v, a, b)| {
                let (wa, wb) = self.own_widths(a, b);
                let align = self.term_alignment(v, a, b);
                let na = operand_pieces(wa, a_bits);
                piece_plan(wa, wb, a_bits, b_bits)
                    .into_iter()
                    .map(move |(i, _, shift)| {
                        let s = shift + align;
                        s - s.min(Self::a_room(wa, na, i, a_bits))
                    })
            })
            .max()
            .unwrap_or(0);
        (1u32 << bits_for(lowest as usize + 1)) - 1
    }

    /// The accumulator's width: the widest sum (or lone product) on the unit at its
    /// [`crate::ir::Graph::sum_width`]. Pieces and terms are added modulo this width: only
    /// the finished sum must fit, and it does, so a partial sum may wrap.
    fn acc_width(&self, u: usize) -> u32 {
        let unit = &self.ir.schedule.multipliers[u];
        unit.products
            .iter()
            .map(|&(v, _, _)| self.ir.graph.sum_width(v))
            .max()
            .unwrap_or(0)
    }

    /// The width of multiplier `u`'s coefficient column: the widest constant A operand (None:
    /// none, or the schedule is too short for microcode and the constants stay in the mux).
    fn coefficient_width(&self, u: usize) -> Option<u32> {
        let g = &self.ir.graph;
        if !self.microcode_runs() {
            return None;
        }
        self.ir.schedule.multipliers[u]
            .products
            .iter()
            .filter(|&&(_, a, _)| matches!(g.nodes[a].op, crate::ir::Op::Const(_)))
            .map(|&(_, a, b)| self.own_widths(a, b).0)
            .max()
    }

    /// Piece `index` of `count` of an operand `own` bits wide, on a port of `bits` bits, from
    /// `bits_of(lo, len)` (bits `[lo, lo + len)` of the operand): low pieces are `bits - 1`
    /// bits, zero-extended; the top piece is the operand's own top bits, its sign extended,
    /// shifted left by `pre` zero bits inside the port (a top piece with room).
    fn piece(
        &self,
        bits_of: impl Fn(u32, u32) -> Result<Expr>,
        count: u32,
        index: u32,
        bits: u32,
        own: u32,
        pre: u32,
    ) -> Result<Expr> {
        let lo = (bits - 1) * index;
        Ok(if index + 1 < count {
            Expr::Concat(vec![Expr::bit(false), bits_of(lo, bits - 1)?])
        } else if own - lo < bits {
            let sign = bits - (own - lo) - pre;
            let mut parts = Vec::new();
            if sign > 0 {
                parts.push(Self::fill(sign, bits_of(own - 1, 1)?));
            }
            parts.push(bits_of(lo, own - lo)?);
            if pre > 0 {
                parts.push(Expr::konst(pre, 0));
            }
            Expr::Concat(parts)
        } else {
            bits_of(lo, bits)?
        })
    }

    /// Bits `[lo, lo + len)` of value `v` extended by its signedness, read from its register
    /// (a constant's own bits when it has none).
    fn operand_bits(&self, v: ValueId, lo: u32, len: u32) -> Result<Expr> {
        let node = &self.ir.graph.nodes[v];
        let w = node.ty.width;
        if let crate::ir::Op::Const(raw) = node.op {
            return Ok(Expr::konst(len, raw >> lo));
        }
        let Some(home) = self.home(v)? else {
            // T0Reached without a register: the constant 1 (see `value`).
            return Ok(Expr::konst(len, i128::from(lo == 0)));
        };
        let real = w.saturating_sub(lo).min(len);
        let fill = len - real;
        let bit = if node.ty.signed {
            self.slice(home, w - 1, 1)
        } else {
            Expr::bit(false)
        };
        Ok(match (real, fill) {
            (0, _) => Self::fill(len, bit),
            (_, 0) => self.slice(home, lo, real),
            _ => Expr::Concat(vec![Self::fill(fill, bit), self.slice(home, lo, real)]),
        })
    }

    pub(super) fn declare_piece_multipliers(&mut self, a_bits: u32, b_bits: u32) -> Result<()> {
        for u in 0..self.ir.schedule.multipliers.len() {
            if let Some(w) = self.coefficient_width(u) {
                // A microcode ROM column: the constant whose piece loads in this step, so the A
                // piece mux has one input for every constant instead of a decoded constant each.
                let group = std::mem::replace(&mut self.group, super::RegGroup::Microcode);
                self.reg(
                    &format!("mul{u}_coef"),
                    w,
                    &format!("multiplier {u} constant operand A whose piece loads this step (a ROM column, the ROM's output register)"),
                )?;
                self.group = group;
            }
            let pw = self.acc_width(u);
            let sel = bits_for(self.unit_shift_cap(u, a_bits, b_bits) as usize + 1);
            for (name, width, what) in [
                ("pa", a_bits, "piece of A (DSP A register)"),
                ("pb", b_bits, "piece of B (DSP B register)"),
                (
                    "stage1",
                    a_bits + b_bits,
                    "piece product (DSP M/P register)",
                ),
                ("sel", sel, "left shift aligning the piece in stage1"),
                ("first", 1, "stage1 holds a product's first piece"),
                ("aligned", pw, "the piece product, aligned"),
                ("first2", 1, "aligned holds a product's first piece"),
                ("acc", pw, "sum of the pieces so far"),
            ] {
                self.reg(
                    &format!("mul{u}_{name}"),
                    width,
                    &format!("multiplier {u} {what}"),
                )?;
            }
            let halves = self.unit_halves(u).len();
            if halves > 1 {
                let w = bits_for(halves);
                self.reg(
                    &format!("mul{u}_half"),
                    w,
                    &format!("multiplier {u} start of the sum with stage1's first piece (rounding half code)"),
                )?;
                self.reg(
                    &format!("mul{u}_half2"),
                    w,
                    &format!("multiplier {u} start of the sum with aligned's first piece"),
                )?;
            }
            // Read by the datapath before its definition is printed.
            let placeholder = Role::Wire(Expr::konst(pw, 0));
            self.add(&format!("mul{u}_acc_next"), pw, placeholder, "")?;
        }
        Ok(())
    }

    /// Every multiplier's datapath (module docs): its piece loads and alignment selects per
    /// step, the slice's pipeline, the shifter and the accumulator.
    pub(super) fn piece_multipliers(&mut self, a_bits: u32, b_bits: u32) -> Result<()> {
        for u in 0..self.ir.schedule.multipliers.len() {
            self.piece_multiplier(u, a_bits, b_bits)?;
        }
        Ok(())
    }

    fn piece_multiplier(&mut self, u: usize, a_bits: u32, b_bits: u32) -> Result<()> {
        let unit = &self.ir.schedule.multipliers[u];
        let (wa, wb) = (unit.a_width, unit.b_width);
        self.body.push(Item::Blank);
        self.comment(format!(
            "---- multiplier {u}: {wa} x {wb} bit signed in pieces of {a_bits} x {b_bits} (one DSP slice), {} product(s)",
            unit.products.len()
        ));
        let m = self.multiplier_signals(u, a_bits, b_bits)?;
        self.piece_loads(u, &m, a_bits, b_bits)?;
        let shifted = self.alignment_shifter(u, &m)?;
        let mut stages = vec![
            Self::assign(
                self.target(m.stage1),
                Expr::Mul(boxed(self.full(m.pa)), boxed(self.full(m.pb))),
                None,
            ),
            Self::assign(self.target(m.aligned), shifted, None),
            Self::assign(self.target(m.first2), self.full(m.first), None),
            Self::assign(
                self.target(m.acc),
                self.full(self.sig(&format!("mul{u}_acc_next"))?),
                None,
            ),
        ];
        if let (Some(h), Some(h2)) = (m.half, m.half2) {
            stages.push(Self::assign(self.target(h2), self.full(h), None));
        }
        self.body
            .push(Self::clocked_when(self.named("ce")?, stages));
        self.accumulator(u, &m)
    }

    /// Multiplier `u`'s registers (declared by `declare_piece_multipliers`) and figures.
    fn multiplier_signals(&self, u: usize, a_bits: u32, b_bits: u32) -> Result<MultiplierSignals> {
        let sig = |n: &str| self.sig(&format!("mul{u}_{n}"));
        let halves = self.unit_halves(u);
        let (half, half2) = if halves.len() > 1 {
            (Some(sig("half")?), Some(sig("half2")?))
        } else {
            (None, None)
        };
        let sel = sig("sel")?;
        Ok(MultiplierSignals {
            pa: sig("pa")?,
            pb: sig("pb")?,
            stage1: sig("stage1")?,
            sel,
            first: sig("first")?,
            acc: sig("acc")?,
            aligned: sig("aligned")?,
            first2: sig("first2")?,
            half,
            half2,
            coef: match self.coefficient_width(u) {
                Some(w) => Some((sig("coef")?, w)),
                None => None,
            },
            sel_width: self.width_of(sel),
            shift_cap: self.unit_shift_cap(u, a_bits, b_bits),
            halves,
            acc_width: self.acc_width(u),
        })
    }

    /// Per step, the piece loads of A and B and the alignment select of each product's pieces
    /// (three step processes), and the coefficient column.
    fn piece_loads(
        &mut self,
        u: usize,
        m: &MultiplierSignals,
        a_bits: u32,
        b_bits: u32,
    ) -> Result<()> {
        let ir = self.ir;
        let steps = ir.schedule.length as usize + 1;
        let (mut coef_data, mut coef_labels) = (vec![0i128; steps], vec![None; steps]);
        let mut products = ir.schedule.multipliers[u].products.clone();
        products.sort_by_key(|&(v, _, _)| ir.schedule.start[v]);
        // The two piece loads are separate processes (so separate microcode fields): each
        // has one code per distinct operand window rather than one per piece pair, and its
        // mux decodes a few codes. They read the operands' own registers (no operand latch):
        // the schedule keeps an operand until its last piece is loaded.
        let (mut load_a, mut load_b, mut align_arms) = (Vec::new(), Vec::new(), Vec::new());
        // Terms of one node are consecutive (the scheduler pushed them in order).
        let mut offset_of: Vec<(ValueId, u32)> = Vec::new();
        for (v, a, b) in products {
            let s = ir.schedule.start[v]
                .ok_or_else(|| HdlError::Ir("an unscheduled product".into()))?;
            let offset = match offset_of.iter_mut().find(|(n, _)| *n == v) {
                Some((_, o)) => o,
                None => {
                    offset_of.push((v, 0));
                    &mut offset_of.last_mut().expect("pushed").1
                }
            };
            let (t0, first_term) = (s + *offset, *offset == 0);
            let name = ir.graph.nodes[v].name.clone();
            let (own_a, own_b) = self.own_widths(a, b);
            // A constant A operand comes from the coefficient column, which holds it in the
            // steps its pieces load (its bits above own_a are never read).
            let a_coef = match (m.coef, &ir.graph.nodes[a].op) {
                (Some((c, w)), crate::ir::Op::Const(raw)) => {
                    Some((c, raw & ((1i128 << w) - 1), &ir.graph.nodes[a].name))
                }
                _ => None,
            };
            let align = self.term_alignment(v, a, b);
            let plan = piece_plan(own_a, own_b, a_bits, b_bits);
            *offset += plan.len() as u32;
            let (na, nb) = (operand_pieces(own_a, a_bits), operand_pieces(own_b, b_bits));
            let cap = m.shift_cap;
            for (j, &(i, k, shift)) in plan.iter().enumerate() {
                let j = j as u32;
                // A shift above the shifter's cap is taken by the top A piece itself,
                // pre-shifted inside the A register (its room covers it: the cap's rule).
                let shift = shift + align;
                let pre = shift.saturating_sub(cap);
                if pre > Self::a_room(own_a, na, i, a_bits) {
                    return Err(HdlError::Ir(format!(
                        "{name} piece {j}: shift {shift} is above the shifter's {cap}"
                    )));
                }
                let shift = shift - pre;
                let at = t0 + j;
                let a_piece = match a_coef {
                    Some((c, word, coef_name)) => {
                        coef_data[at as usize] = word;
                        coef_labels[at as usize] = Some(format!("{coef_name} ({name} piece {j})"));
                        // The column holds every constant sign-extended to its width, so
                        // a piece reads it up to there: one window for all one-piece
                        // constants, whatever their own widths (a pre-shifted top piece
                        // keeps its own bits: its room is counted from them).
                        let own = if pre > 0 { own_a } else { self.width_of(c) };
                        self.piece(
                            |lo, len| Ok(self.slice(c, lo, len)),
                            na,
                            i,
                            a_bits,
                            own,
                            pre,
                        )?
                    }
                    None => self.piece(
                        |lo, len| self.operand_bits(a, lo, len),
                        na,
                        i,
                        a_bits,
                        own_a,
                        pre,
                    )?,
                };
                let b_piece = self.piece(
                    |lo, len| self.operand_bits(b, lo, len),
                    nb,
                    k,
                    b_bits,
                    own_b,
                    0,
                )?;
                load_a.push(Arm {
                    label: self.step_const(at),
                    body: vec![Self::assign(self.target(m.pa), a_piece, None)],
                    comment: Some(format!("{name} piece {j}")),
                });
                load_b.push(Arm {
                    label: self.step_const(at),
                    body: vec![Self::assign(self.target(m.pb), b_piece, None)],
                    comment: Some(format!("{name} piece {j}")),
                });
                let product_start = first_term && j == 0;
                align_arms.push(Arm {
                    label: self.step_const(t0 + 1 + j),
                    body: self.alignment_select(m, v, shift, product_start),
                    comment: Some(format!("{name} piece {j} << {shift}")),
                });
            }
        }
        if let Some((sig, _)) = m.coef {
            self.rom_data.push(super::RomData {
                sig,
                values: coef_data,
                labels: coef_labels,
            });
        }
        for arms in [load_a, load_b, align_arms] {
            let process = self.busy_step_case(arms)?;
            self.body.push(process);
        }
        Ok(())
    }

    /// A piece's alignment select: its shift, whether it starts a product and, with a
    /// product's first piece (read with `first` only), the code of its rounding half.
    fn alignment_select(
        &self,
        m: &MultiplierSignals,
        v: ValueId,
        shift: u32,
        product_start: bool,
    ) -> Vec<Stmt> {
        let mut body = vec![
            Self::assign(
                self.target(m.sel),
                Expr::decimal(m.sel_width, shift as i128),
                None,
            ),
            Self::assign(self.target(m.first), Expr::bit(product_start), None),
        ];
        if let (Some(h), true) = (m.half, product_start) {
            let hw = self.width_of(h);
            let code = m
                .halves
                .iter()
                .position(|&x| x == self.rounding_half(v))
                .unwrap_or(0);
            body.push(Self::assign(
                self.target(h),
                Expr::decimal(hw, code as i128),
                None,
            ));
        }
        body
    }

    /// aligned <= stage1 << sel, exact modulo 2^pw: a logarithmic shifter, one wire of 2:1
    /// multiplexers per bit of sel (a mux per distinct shift costs far more LUTs).
    fn alignment_shifter(&mut self, u: usize, m: &MultiplierSignals) -> Result<Expr> {
        let pw = m.acc_width;
        let mut prev: Option<SigId> = None;
        let low = |l: &Self, prev: Option<SigId>, len: u32| match prev {
            None => l.slice_ext(m.stage1, true, 0, len),
            Some(w) => l.slice(w, 0, len),
        };
        for k in 0..m.sel_width {
            let by = 1u32 << k;
            let moved = if by >= pw {
                Expr::konst(pw, 0)
            } else {
                Expr::Concat(vec![low(self, prev, pw - by), Expr::konst(by, 0)])
            };
            let stage = Expr::Mux {
                cond: boxed(self.slice(m.sel, k, 1)),
                then: boxed(moved),
                otherwise: boxed(low(self, prev, pw)),
            };
            prev = Some(self.wire(&format!("mul{u}_shift{k}"), pw, stage)?);
        }
        Ok(low(self, prev, pw))
    }

    /// A sum starts from its rounding half (0 when it is not narrowed). Each half is one
    /// bit, so the start word is built of one-bit compares and zero runs, not of wide
    /// constants: GHDL 2.0's Verilog writer drops the high bits of some 64-bit constants.
    fn sum_start(&self, m: &MultiplierSignals) -> Expr {
        let pw = m.acc_width;
        let Some(h2) = m.half2 else {
            return Expr::konst(pw, 0);
        };
        let hw = self.width_of(h2);
        let mut parts = Vec::new();
        let mut zeros = 0u32;
        for bit in (0..pw).rev() {
            let code = m.halves.iter().position(|&x| x == 1i128 << bit);
            match code {
                Some(c) if c > 0 => {
                    if zeros > 0 {
                        parts.push(Expr::konst(zeros, 0));
                        zeros = 0;
                    }
                    parts.push(Expr::Cmp {
                        op: crate::rtl::CmpOp::Eq,
                        signed: false,
                        a: boxed(self.full(h2)),
                        b: boxed(Expr::decimal(hw, c as i128)),
                    });
                }
                _ => zeros += 1,
            }
        }
        if zeros > 0 {
            parts.push(Expr::konst(zeros, 0));
        }
        Expr::Concat(parts)
    }

    /// acc_next = (first2 ? start : acc) + aligned.
    fn accumulator(&mut self, u: usize, m: &MultiplierSignals) -> Result<()> {
        let pw = m.acc_width;
        let start = self.sum_start(m);
        // first2 ? start : acc, spelled as masks and named as a wire of its own: Yosys then
        // folds the selection into the adder's LUTs, one per bit (written as a mux inside
        // the sum it took a second LUT per bit: 1259 -> 1205 LUTs on the default design).
        let more = self.wire(
            &format!("mul{u}_more"),
            1,
            Expr::Not(boxed(self.full(m.first2))),
        )?;
        let keep = Expr::And(
            boxed(self.full(m.acc)),
            boxed(Self::fill(pw, self.full(more))),
        );
        let base = match start {
            Expr::Const { raw: 0, .. } => keep,
            start => Expr::Or(
                boxed(keep),
                boxed(Expr::And(
                    boxed(start),
                    boxed(Self::fill(pw, self.full(m.first2))),
                )),
            ),
        };
        let base = self.wire(&format!("mul{u}_base"), pw, base)?;
        let shifted = self.full(m.aligned);
        let next = self.sig(&format!("mul{u}_acc_next"))?;
        self.signals[next].role = Role::Wire(Expr::Add(boxed(self.full(base)), boxed(shifted)));
        self.body.push(Item::Wire(next));
        Ok(())
    }
}

/// One piece multiplier's registers and figures.
struct MultiplierSignals {
    /// The slice's A and B registers.
    pa: SigId,
    pb: SigId,
    /// The slice's product register.
    stage1: SigId,
    /// The alignment select, the first-piece flag and the aligned piece.
    sel: SigId,
    first: SigId,
    acc: SigId,
    aligned: SigId,
    first2: SigId,
    /// The rounding half code and its copy, when the unit has more than one half.
    half: Option<SigId>,
    half2: Option<SigId>,
    /// The coefficient column and its width, when A operands are constants.
    coef: Option<(SigId, u32)>,
    sel_width: u32,
    shift_cap: u32,
    halves: Vec<i128>,
    acc_width: u32,
}
