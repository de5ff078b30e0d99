//! The datapath part of the lowering: fabric operations, shared multipliers and datapath register writes.

use super::{boxed, Lowering};
use crate::error::{HdlError, Result};
use crate::ir::{Cmp, Op, Ty, ValueId};
use crate::rtl::{Arm, CmpOp, Expr, Item, Process, ProcessKind, Role, Stmt, Target};

impl Lowering<'_> {
    /// The combinational logic of every fabric operation, and each computed value's expression.
    pub(super) fn operations(&mut self) -> Result<()> {
        let ir = self.ir;
        self.comment(
            "---- fabric operations: each reads its operands' registers in its start step",
        );
        for (v, node) in ir.graph.nodes.iter().enumerate() {
            let Some(start) = ir.schedule.start[v] else {
                continue;
            };
            let name = node.name.clone();
            let ty = node.ty;
            let t = |a: ValueId| ir.graph.nodes[a].ty;
            if !node.op.is_mul() {
                self.comment(format!(
                    "{name}: {} {} in step {start}",
                    node.op.kind(),
                    ty.format()
                ));
            }
            let expr = match node.op {
                Op::Input(_) | Op::Const(_) => continue,
                Op::Mul(..) | Op::MulSum(_) => {
                    let u = ir.schedule.unit[v]
                        .ok_or_else(|| HdlError::Ir(format!("`{name}` has no multiplier")))?;
                    let product = self.sig(&self.product_name(u))?;
                    // A narrowed sum: the accumulator started from the rounding half, so the
                    // rounded word is its bits above the dropped fraction.
                    let dropped = (ir.graph.sum_frac(v) - ty.frac) as u32;
                    // Above the exact sum's bits the word is its sign, replicated.
                    self.slice_ext(product, true, dropped, ty.width)
                }
                Op::Add(a, b) | Op::Sub(a, b) => {
                    let ea = self.ext(a, ty.width, ty.frac - t(a).frac)?;
                    let eb = self.ext(b, ty.width, ty.frac - t(b).frac)?;
                    let e = if matches!(node.op, Op::Add(..)) {
                        Expr::Add(boxed(ea), boxed(eb))
                    } else {
                        Expr::Sub(boxed(ea), boxed(eb))
                    };
                    let w = self.wire(&name, ty.width, e)?;
                    self.full(w)
                }
                Op::Narrow(a) => self.narrow(&name, ty, a)?,
                Op::Clamp { x, lo, hi } => self.clamp(&name, x, lo, hi, ty.width)?,
                Op::OutOfRange { x, lo, hi } => {
                    let (ct, e) = self.aligned(&[x, lo, hi])?;
                    let [ex, el, eh]: [Expr; 3] = e
                        .try_into()
                        .map_err(|_| HdlError::Ir("range operands".into()))?;
                    let below = Self::cmp(CmpOp::Lt, ct.signed, ex.clone(), el);
                    let above = Self::cmp(CmpOp::Gt, ct.signed, ex, eh);
                    let w = self.wire(&name, 1, Expr::Or(boxed(below), boxed(above)))?;
                    self.full(w)
                }
                Op::Compare(c, a, b) => {
                    let (ct, e) = self.aligned(&[a, b])?;
                    let [ea, eb]: [Expr; 2] = e
                        .try_into()
                        .map_err(|_| HdlError::Ir("compare operands".into()))?;
                    let op = match c {
                        Cmp::Lt => CmpOp::Lt,
                        Cmp::Le => CmpOp::Le,
                        Cmp::Gt => CmpOp::Gt,
                        Cmp::Ge => CmpOp::Ge,
                    };
                    let w = self.wire(&name, 1, Self::cmp(op, ct.signed, ea, eb))?;
                    self.full(w)
                }
                Op::Select {
                    cond,
                    then,
                    otherwise,
                } => {
                    let c = self.value(cond)?;
                    let et = self.ext(then, ty.width, ty.frac - t(then).frac)?;
                    let eo = self.ext(otherwise, ty.width, ty.frac - t(otherwise).frac)?;
                    let e = Expr::Mux {
                        cond: boxed(c),
                        then: boxed(et),
                        otherwise: boxed(eo),
                    };
                    let w = self.wire(&name, ty.width, e)?;
                    self.full(w)
                }
                Op::And(a, b) | Op::Or(a, b) => {
                    let (ea, eb) = (boxed(self.value(a)?), boxed(self.value(b)?));
                    let e = if matches!(node.op, Op::And(..)) {
                        Expr::And(ea, eb)
                    } else {
                        Expr::Or(ea, eb)
                    };
                    let w = self.wire(&name, 1, e)?;
                    self.full(w)
                }
                Op::Not(a) => {
                    let e = Expr::Not(boxed(self.value(a)?));
                    let w = self.wire(&name, 1, e)?;
                    self.full(w)
                }
            };
            self.out_expr[v] = Some(expr);
        }
        Ok(())
    }

    /// A narrowing: rounded half up when it drops fraction bits, shifted when it adds them.
    fn narrow(&mut self, name: &str, ty: Ty, a: ValueId) -> Result<Expr> {
        let from = self.ir.graph.nodes[a].ty;
        let d = from.frac - ty.frac;
        Ok(if d > 0 {
            let wn = from.signed_width() + 1;
            let ex = self.ext(a, wn, 0)?;
            let half = Expr::konst(wn, 1i128 << (d - 1));
            let w = self.wire(
                &format!("{name}_rounded"),
                wn,
                Expr::Add(boxed(ex), boxed(half)),
            )?;
            self.slice_ext(w, true, d as u32, ty.width)
        } else {
            let shift = (-d) as u32;
            let full = from.width + shift;
            if ty.width >= full {
                let ex = self.ext(a, ty.width, shift as i32)?;
                let w = self.wire(name, ty.width, ex)?;
                self.full(w)
            } else {
                let ex = self.ext(a, full, shift as i32)?;
                let w = self.wire(&format!("{name}_shifted"), full, ex)?;
                self.slice(w, 0, ty.width)
            }
        })
    }

    /// A clamp of x into [lo, hi], compared at a common type.
    fn clamp(
        &mut self,
        name: &str,
        x: ValueId,
        lo: ValueId,
        hi: ValueId,
        width: u32,
    ) -> Result<Expr> {
        let (ct, e) = self.aligned(&[x, lo, hi])?;
        let [ex, el, eh]: [Expr; 3] = e
            .try_into()
            .map_err(|_| HdlError::Ir("clamp operands".into()))?;
        let below = self.wire(
            &format!("{name}_below"),
            1,
            Self::cmp(CmpOp::Lt, ct.signed, ex.clone(), el.clone()),
        )?;
        let above = self.wire(
            &format!("{name}_above"),
            1,
            Self::cmp(CmpOp::Gt, ct.signed, ex.clone(), eh.clone()),
        )?;
        let inner = Expr::Mux {
            cond: boxed(self.full(above)),
            then: boxed(eh),
            otherwise: boxed(ex),
        };
        let clamped = Expr::Mux {
            cond: boxed(self.full(below)),
            then: boxed(el),
            otherwise: boxed(inner),
        };
        let w = self.wire(&format!("{name}_clamped"), ct.width, clamped)?;
        Ok(self.slice_ext(w, ct.signed, 0, width))
    }

    pub(super) fn product_name(&self, u: usize) -> String {
        if let crate::schedule::MulTiming::Pieces { .. } = self.ir.schedule.timing {
            format!("mul{u}_acc")
        } else if self.ir.schedule.latency >= 3 {
            format!("mul{u}_stage{}", self.ir.schedule.latency - 2)
        } else {
            format!("mul{u}_product")
        }
    }

    pub(super) fn declare_multipliers(&mut self) -> Result<()> {
        let ir = self.ir;
        if let crate::schedule::MulTiming::Pieces { a_bits, b_bits } = ir.schedule.timing {
            return self.declare_piece_multipliers(a_bits, b_bits);
        }
        let l = ir.schedule.latency;
        for (u, unit) in ir.schedule.multipliers.iter().enumerate() {
            let (wa, wb, pw) = (unit.a_width, unit.b_width, unit.product_width());
            let what = if l == 1 {
                "combinational operand mux"
            } else {
                "operand register (DSP A/B register)"
            };
            self.reg(
                &format!("mul{u}_a"),
                wa,
                &format!("multiplier {u} operand A, {what}"),
            )?;
            self.reg(
                &format!("mul{u}_b"),
                wb,
                &format!("multiplier {u} operand B, {what}"),
            )?;
            for k in 1..l.saturating_sub(1) {
                self.reg(
                    &format!("mul{u}_stage{k}"),
                    pw,
                    &format!("multiplier {u} product pipeline stage {k}"),
                )?;
            }
            if l <= 2 {
                // The product wire is read by the datapath before its definition is printed.
                let placeholder = Role::Wire(Expr::konst(pw, 0));
                self.add(&format!("mul{u}_product"), pw, placeholder, "")?;
            }
        }
        Ok(())
    }

    pub(super) fn ce_and(&self, other: &str) -> Result<Expr> {
        Ok(Expr::And(
            boxed(self.named("ce")?),
            boxed(self.named(other)?),
        ))
    }

    pub(super) fn assign(target: Target, value: Expr, comment: Option<String>) -> Stmt {
        Stmt::Assign {
            target,
            value,
            comment,
        }
    }

    pub(super) fn multipliers(&mut self) -> Result<()> {
        let ir = self.ir;
        if let crate::schedule::MulTiming::Pieces { a_bits, b_bits } = ir.schedule.timing {
            return self.piece_multipliers(a_bits, b_bits);
        }
        let l = ir.schedule.latency;
        for (u, unit) in ir.schedule.multipliers.iter().enumerate() {
            let (wa, wb) = (unit.a_width, unit.b_width);
            self.body.push(Item::Blank);
            self.comment(format!(
                "---- multiplier {u}: {wa} x {wb} bit signed, {} product(s), latency {l}",
                unit.products.len()
            ));
            let (ma, mb) = (
                self.sig(&format!("mul{u}_a"))?,
                self.sig(&format!("mul{u}_b"))?,
            );
            let mut arms = Vec::new();
            let mut products = unit.products.clone();
            products.sort_by_key(|&(v, _, _)| ir.schedule.start[v]);
            for (v, a, b) in products {
                let s = ir.schedule.start[v]
                    .ok_or_else(|| HdlError::Ir("an unscheduled product".into()))?;
                arms.push(Arm {
                    label: self.step_const(s),
                    body: vec![
                        Self::assign(self.target(ma), self.ext(a, wa, 0)?, None),
                        Self::assign(self.target(mb), self.ext(b, wb, 0)?, None),
                    ],
                    comment: Some(ir.graph.nodes[v].name.clone()),
                });
            }
            let product = Expr::Mul(boxed(self.full(ma)), boxed(self.full(mb)));
            if l == 1 {
                self.body.push(Item::Process(Process {
                    kind: ProcessKind::Combinational,
                    body: vec![
                        Self::assign(self.target(ma), Expr::konst(wa, 0), None),
                        Self::assign(self.target(mb), Expr::konst(wb, 0), None),
                        self.step_case(arms)?,
                    ],
                }));
            } else {
                let latch = self.busy_step_case(arms)?;
                self.body.push(latch);
            }
            if l <= 2 {
                let w = self.sig(&format!("mul{u}_product"))?;
                self.signals[w].role = Role::Wire(product);
                self.body.push(Item::Wire(w));
            } else {
                let mut stages = vec![Self::assign(
                    self.target(self.sig(&format!("mul{u}_stage1"))?),
                    product,
                    None,
                )];
                for k in 2..l - 1 {
                    let prev = self.named(&format!("mul{u}_stage{}", k - 1))?;
                    let t = self.target(self.sig(&format!("mul{u}_stage{k}"))?);
                    stages.push(Self::assign(t, prev, None));
                }
                self.body
                    .push(Self::clocked_when(self.named("ce")?, stages));
            }
        }
        Ok(())
    }

    pub(super) fn register_writes(&mut self) -> Result<()> {
        let ir = self.ir;
        self.body.push(Item::Blank);
        self.comment(
            "---- datapath registers: each value is written once, in the step before it is ready",
        );
        for (r, reg) in ir.schedule.registers.iter().enumerate() {
            let sig = self.sig(&format!("dp_r{r}"))?;
            let mut arms = Vec::new();
            for &v in &reg.values {
                let w = ir.graph.nodes[v].ty.width;
                let value = self.out_expr[v]
                    .clone()
                    .ok_or_else(|| HdlError::Ir("a register value without logic".into()))?;
                arms.push(Arm {
                    label: self.step_const(ir.schedule.ready[v] - 1),
                    body: vec![Self::assign(Target { sig, lo: 0, len: w }, value, None)],
                    comment: Some(ir.graph.nodes[v].name.clone()),
                });
            }
            let writes = self.busy_step_case(arms)?;
            self.body.push(writes);
        }
        Ok(())
    }
}
