//! The Verilog-2001 back end: the only place Verilog text is written.
//!
//! Conventions of the emitted module:
//! * Registers and wires are plain (unsigned) bit vectors; every value is read at exactly its
//!   width and extended deliberately: sign extension by replicating the sign bit in a
//!   concatenation, zero extension with a sized zero, alignment shifts with sized zeros.
//!   Arithmetic happens on operands extended to the result width, comparisons wrap both
//!   operands in `$signed(...)` when the compared type is signed, products are
//!   `$signed(a) * $signed(b)` into a register of the full product width.
//! * Constants are sized hexadecimal bit patterns of exactly the width they are used at.
//! * Every register changes only on `posedge clk` while `ce` is high; no `initial`, no latches
//!   (the one combinational block, a latency-1 multiplier's operand mux, assigns defaults first).
//! * Bits that are computed but never read (a rounding's discarded fraction, a multiplier's
//!   unused top bits) are collected in the wire `unused_bits`, which Verilator's default
//!   `--unused-regexp` exempts and synthesis removes.

use crate::error::{HdlError, Result};
use crate::ir::{common_ty, Dir, Ir, Op, Sink, Source, Ty, ValueId};
use crate::schedule;
use crate::Backend;
use std::collections::BTreeMap;

/// Emits the top-level module as Verilog-2001.
pub struct VerilogBackend;

impl Backend for VerilogBackend {
    fn validate(&self, ir: &Ir) -> Result<()> {
        ir.graph.check()?;
        schedule::check(&ir.graph, &ir.schedule)?;
        for p in ir.interface.ports() {
            if p.width == 0 || p.width > 64 {
                return Err(HdlError::Ir(format!(
                    "port `{}` is {} bits wide",
                    p.name, p.width
                )));
            }
        }
        for &(sink, v) in &ir.graph.sinks {
            let want = state_ty(ir, sink);
            if ir.graph.nodes[v].ty.width != want.width {
                return Err(HdlError::Ir(format!(
                    "`{}` is {} bits but its state register is {}",
                    ir.graph.nodes[v].name, ir.graph.nodes[v].ty.width, want.width
                )));
            }
        }
        Ok(())
    }

    fn emit(&self, ir: &Ir) -> Result<String> {
        self.validate(ir)?;
        Printer::new(ir).print()
    }
}

/// The type of the state register a sink commits to.
fn state_ty(ir: &Ir, sink: Sink) -> Ty {
    let i = &ir.interface;
    match sink {
        Sink::Xhat(k) => i.xhat[k],
        Sink::Phi1 | Sink::Phi2 => i.phi,
        Sink::DacPending(_) => Ty::signed(i.dac_width, 0),
        Sink::InSiPending | Sink::HSaturated(_) | Sink::FSaturated(_) => Ty::bit(),
    }
}

/// A sized hexadecimal literal holding the low `width` bits of `raw`.
fn lit(width: u32, raw: i128) -> String {
    let mask: u128 = if width >= 128 {
        u128::MAX
    } else {
        (1u128 << width) - 1
    };
    format!("{width}'h{:x}", (raw as u128) & mask)
}

/// `[hi:lo]` declaration range of a vector (empty for one bit).
fn range(width: u32) -> String {
    if width == 1 {
        String::new()
    } else {
        format!("[{}:0] ", width - 1)
    }
}

struct Printer<'a> {
    ir: &'a Ir,
    step_width: u32,
    /// Internal signals and which of their bits are read.
    signals: BTreeMap<String, Vec<bool>>,
    /// Expression of exactly the value's width for every computed value, as its register's
    /// write source.
    out_expr: Vec<String>,
    decls: Vec<String>,
    body: Vec<String>,
}

impl<'a> Printer<'a> {
    fn new(ir: &'a Ir) -> Self {
        let step_width = (32 - ir.schedule.length.leading_zeros()).max(1);
        Printer {
            ir,
            step_width,
            signals: BTreeMap::new(),
            out_expr: vec![String::new(); ir.graph.nodes.len()],
            decls: Vec::new(),
            body: Vec::new(),
        }
    }

    fn step_lit(&self, step: u32) -> String {
        format!("{}'d{step}", self.step_width)
    }

    /// Declares a register (`reg`) with a comment.
    fn declare_reg(&mut self, name: &str, width: u32, comment: &str) {
        self.signals
            .insert(name.to_string(), vec![false; width as usize]);
        self.decls
            .push(format!("    reg  {}{name}; // {comment}", range(width)));
    }

    /// Declares and defines a combinational wire.
    fn define_wire(&mut self, name: &str, width: u32, expr: String) {
        self.signals
            .insert(name.to_string(), vec![false; width as usize]);
        self.body
            .push(format!("    wire {}{name} = {expr};", range(width)));
    }

    /// Bits `[lo, lo + len)` of signal `name` (declared `width` bits wide), marked as read.
    fn bits(&mut self, name: &str, width: u32, lo: u32, len: u32) -> String {
        if let Some(read) = self.signals.get_mut(name) {
            for b in lo..lo + len {
                read[b as usize] = true;
            }
        }
        if lo == 0 && len == width {
            name.to_string()
        } else if len == 1 {
            format!("{name}[{lo}]")
        } else {
            format!("{name}[{}:{lo}]", lo + len - 1)
        }
    }

    /// The signal holding a value and that signal's width (None for constants).
    fn home(&self, v: ValueId) -> Option<(String, u32)> {
        let node = &self.ir.graph.nodes[v];
        match node.op {
            Op::Const(_) => None,
            Op::Input(s) => Some((self.source_name(s)?, node.ty.width)),
            _ => {
                let r = self.ir.schedule.register_of[v]?;
                Some((format!("dp_r{r}"), self.ir.schedule.registers[r].width))
            }
        }
    }

    fn source_name(&self, s: Source) -> Option<String> {
        Some(match s {
            Source::Xhat(i) => format!("st_xhat{i}"),
            Source::Phi1 => "st_phi1".into(),
            Source::Phi2 => "st_phi2".into(),
            Source::InSiPending => "st_in_si".into(),
            Source::T0Reached => {
                if self.ir.interface.counter_width() == 0 {
                    return None;
                }
                "in_t0_reached".into()
            }
            Source::Enable => "in_enable".into(),
            Source::AdcCode(c) => format!("in_adc{c}"),
            Source::UApplied(c) => format!("in_u_applied{c}"),
        })
    }

    /// The value's raw word at exactly its width.
    fn value(&mut self, v: ValueId) -> String {
        let node = &self.ir.graph.nodes[v];
        let w = node.ty.width;
        match (&node.op, self.home(v)) {
            (Op::Const(raw), _) => lit(w, *raw),
            (Op::Input(Source::T0Reached), None) => "1'b1".into(),
            (_, Some((name, width))) => self.bits(&name, width, 0, w),
            (_, None) => unreachable!("computed values have registers"),
        }
    }

    /// The value shifted left by `shift` and extended (by its signedness) to `width` bits.
    fn ext(&mut self, v: ValueId, width: u32, shift: i32) -> Result<String> {
        let node = &self.ir.graph.nodes[v];
        let (ty, name) = (node.ty, node.name.clone());
        if shift < 0 || ty.width + shift as u32 > width {
            return Err(HdlError::Ir(format!(
                "`{name}` ({ty}) shifted by {shift} does not fit {width} bits"
            )));
        }
        let shift = shift as u32;
        if let Op::Const(raw) = node.op {
            return Ok(lit(width, raw << shift));
        }
        let pad = width - ty.width - shift;
        let mut parts = Vec::new();
        if pad > 0 {
            let fill = if ty.signed {
                let (home, hw) = self.home(v).expect("a signed value has a home");
                self.bits(&home, hw, ty.width - 1, 1)
            } else {
                "1'b0".to_string()
            };
            parts.push(if pad == 1 {
                fill
            } else {
                format!("{{{pad}{{{fill}}}}}")
            });
        }
        parts.push(self.value(v));
        if shift > 0 {
            parts.push(lit(shift, 0));
        }
        Ok(if parts.len() == 1 {
            parts.pop().unwrap_or_default()
        } else {
            format!("{{{}}}", parts.join(", "))
        })
    }

    /// `len` bits of `name` from bit `lo` on, extended past the top by its sign (or zeros).
    fn slice_ext(&mut self, name: &str, width: u32, signed: bool, lo: u32, len: u32) -> String {
        let fill = |p: &mut Self| {
            if signed {
                p.bits(name, width, width - 1, 1)
            } else {
                "1'b0".to_string()
            }
        };
        if lo >= width {
            let f = fill(self);
            return format!("{{{len}{{{f}}}}}");
        }
        let take = len.min(width - lo);
        let base = self.bits(name, width, lo, take);
        if take == len {
            return base;
        }
        let pad = len - take;
        let f = fill(self);
        if pad == 1 {
            format!("{{{f}, {base}}}")
        } else {
            format!("{{{{{pad}{{{f}}}}}, {base}}}")
        }
    }

    /// Compare `a` against `b` in their common type.
    fn compare(&mut self, a: ValueId, op: &str, b: ValueId) -> Result<String> {
        let g = &self.ir.graph;
        let ct = common_ty(&[g.nodes[a].ty, g.nodes[b].ty]);
        let (fa, fb) = (g.nodes[a].ty.frac, g.nodes[b].ty.frac);
        let ea = self.ext(a, ct.width, ct.frac - fa)?;
        let eb = self.ext(b, ct.width, ct.frac - fb)?;
        Ok(if ct.signed {
            format!("$signed({ea}) {op} $signed({eb})")
        } else {
            format!("{ea} {op} {eb}")
        })
    }

    /// Extends `x`, `lo`, `hi` to their common type; returns (type, x, lo, hi) expressions.
    fn aligned3(&mut self, x: ValueId, lo: ValueId, hi: ValueId) -> Result<(Ty, [String; 3])> {
        let g = &self.ir.graph;
        let ct = common_ty(&[g.nodes[x].ty, g.nodes[lo].ty, g.nodes[hi].ty]);
        let mut out = Vec::new();
        for v in [x, lo, hi] {
            let f = self.ir.graph.nodes[v].ty.frac;
            out.push(self.ext(v, ct.width, ct.frac - f)?);
        }
        let [ex, el, eh]: [String; 3] = out.try_into().expect("three operands");
        Ok((ct, [ex, el, eh]))
    }

    fn signed_cmp(signed: bool, a: &str, op: &str, b: &str) -> String {
        if signed {
            format!("($signed({a}) {op} $signed({b}))")
        } else {
            format!("({a} {op} {b})")
        }
    }

    /// The combinational logic of every fabric operation, and each computed value's expression.
    fn operations(&mut self) -> Result<()> {
        let ir = self.ir;
        self.body.push(
            "    // ---- fabric operations: each reads its operands' registers in its start step"
                .into(),
        );
        for (v, node) in ir.graph.nodes.iter().enumerate() {
            let Some(start) = ir.schedule.start[v] else {
                continue;
            };
            let name = node.name.clone();
            let ty = node.ty;
            let t = |a: ValueId| ir.graph.nodes[a].ty;
            let note = format!(
                "    // {name}: {} {} in step {start}",
                node.op.kind(),
                ty.format()
            );
            if !node.op.is_mul() {
                self.body.push(note);
            }
            let expr = match node.op {
                Op::Input(_) | Op::Const(_) => continue,
                Op::Mul(..) => {
                    let u = ir.schedule.unit[v].expect("products are bound");
                    let pw = ir.schedule.multipliers[u].product_width();
                    let product = self.product_name(u);
                    self.bits(&product, pw, 0, ty.width)
                }
                Op::Add(a, b) | Op::Sub(a, b) => {
                    let sign = if matches!(node.op, Op::Add(..)) {
                        "+"
                    } else {
                        "-"
                    };
                    let ea = self.ext(a, ty.width, ty.frac - t(a).frac)?;
                    let eb = self.ext(b, ty.width, ty.frac - t(b).frac)?;
                    self.define_wire(&name, ty.width, format!("{ea} {sign} {eb}"));
                    self.bits(&name, ty.width, 0, ty.width)
                }
                Op::Narrow(a) => {
                    let from = t(a);
                    let d = from.frac - ty.frac;
                    if d > 0 {
                        let wn = from.signed_width() + 1;
                        let ex = self.ext(a, wn, 0)?;
                        let wire = format!("{name}_rounded");
                        self.define_wire(
                            &wire,
                            wn,
                            format!("{ex} + {}", lit(wn, 1i128 << (d - 1))),
                        );
                        self.slice_ext(&wire, wn, true, d as u32, ty.width)
                    } else {
                        let shift = (-d) as u32;
                        let full = from.width + shift;
                        if ty.width >= full {
                            let ex = self.ext(a, ty.width, shift as i32)?;
                            self.define_wire(&name, ty.width, ex);
                            self.bits(&name, ty.width, 0, ty.width)
                        } else {
                            let ex = self.ext(a, full, shift as i32)?;
                            let wire = format!("{name}_shifted");
                            self.define_wire(&wire, full, ex);
                            self.bits(&wire, full, 0, ty.width)
                        }
                    }
                }
                Op::Clamp { x, lo, hi } => {
                    let (ct, [ex, el, eh]) = self.aligned3(x, lo, hi)?;
                    let below = format!("{name}_below");
                    let above = format!("{name}_above");
                    self.define_wire(&below, 1, Self::signed_cmp(ct.signed, &ex, "<", &el));
                    self.define_wire(&above, 1, Self::signed_cmp(ct.signed, &ex, ">", &eh));
                    let (b1, a1) = (self.bits(&below, 1, 0, 1), self.bits(&above, 1, 0, 1));
                    let wire = format!("{name}_clamped");
                    self.define_wire(
                        &wire,
                        ct.width,
                        format!("{b1} ? {el} : ({a1} ? {eh} : {ex})"),
                    );
                    self.slice_ext(&wire, ct.width, ct.signed, 0, ty.width)
                }
                Op::OutOfRange { x, lo, hi } => {
                    let (ct, [ex, el, eh]) = self.aligned3(x, lo, hi)?;
                    let below = Self::signed_cmp(ct.signed, &ex, "<", &el);
                    let above = Self::signed_cmp(ct.signed, &ex, ">", &eh);
                    self.define_wire(&name, 1, format!("{below} | {above}"));
                    self.bits(&name, 1, 0, 1)
                }
                Op::Compare(c, a, b) => {
                    let op = match c {
                        crate::ir::Cmp::Lt => "<",
                        crate::ir::Cmp::Le => "<=",
                        crate::ir::Cmp::Gt => ">",
                        crate::ir::Cmp::Ge => ">=",
                    };
                    let e = self.compare(a, op, b)?;
                    self.define_wire(&name, 1, e);
                    self.bits(&name, 1, 0, 1)
                }
                Op::Select {
                    cond,
                    then,
                    otherwise,
                } => {
                    let c = self.value(cond);
                    let et = self.ext(then, ty.width, ty.frac - t(then).frac)?;
                    let eo = self.ext(otherwise, ty.width, ty.frac - t(otherwise).frac)?;
                    self.define_wire(&name, ty.width, format!("{c} ? {et} : {eo}"));
                    self.bits(&name, ty.width, 0, ty.width)
                }
                Op::And(a, b) | Op::Or(a, b) => {
                    let sign = if matches!(node.op, Op::And(..)) {
                        "&"
                    } else {
                        "|"
                    };
                    let (ea, eb) = (self.value(a), self.value(b));
                    self.define_wire(&name, 1, format!("{ea} {sign} {eb}"));
                    self.bits(&name, 1, 0, 1)
                }
                Op::Not(a) => {
                    let ea = self.value(a);
                    self.define_wire(&name, 1, format!("~{ea}"));
                    self.bits(&name, 1, 0, 1)
                }
            };
            self.out_expr[v] = expr;
        }
        Ok(())
    }

    fn product_name(&self, u: usize) -> String {
        if self.ir.schedule.latency >= 3 {
            format!("mul{u}_stage{}", self.ir.schedule.latency - 2)
        } else {
            format!("mul{u}_product")
        }
    }

    fn declare_multipliers(&mut self) {
        let ir = self.ir;
        let l = ir.schedule.latency;
        for (u, unit) in ir.schedule.multipliers.iter().enumerate() {
            let (wa, wb, pw) = (unit.a_width, unit.b_width, unit.product_width());
            let what = if l == 1 {
                "combinational operand mux"
            } else {
                "operand register (DSP A/B register)"
            };
            self.declare_reg(
                &format!("mul{u}_a"),
                wa,
                &format!("multiplier {u} operand A, {what}"),
            );
            self.declare_reg(
                &format!("mul{u}_b"),
                wb,
                &format!("multiplier {u} operand B, {what}"),
            );
            for k in 1..l.saturating_sub(1) {
                self.declare_reg(
                    &format!("mul{u}_stage{k}"),
                    pw,
                    &format!("multiplier {u} product pipeline stage {k}"),
                );
            }
        }
    }

    fn multipliers(&mut self) -> Result<()> {
        let ir = self.ir;
        let l = ir.schedule.latency;
        for (u, unit) in ir.schedule.multipliers.iter().enumerate() {
            let (wa, wb, pw) = (unit.a_width, unit.b_width, unit.product_width());
            self.body.push(String::new());
            self.body.push(format!(
                "    // ---- multiplier {u}: {wa} x {wb} bit signed, {} product(s), latency {l}",
                unit.products.len()
            ));
            let mut items = Vec::new();
            let mut products: Vec<_> = unit.products.clone();
            products.sort_by_key(|&(v, _, _)| ir.schedule.start[v]);
            for (v, a, b) in products {
                let s = ir.schedule.start[v].expect("scheduled");
                let ea = self.ext(a, wa, 0)?;
                let eb = self.ext(b, wb, 0)?;
                let assign = if l == 1 { "=" } else { "<=" };
                items.push(format!(
                    "            {}: begin mul{u}_a {assign} {ea}; mul{u}_b {assign} {eb}; end // {}",
                    self.step_lit(s),
                    ir.graph.nodes[v].name
                ));
            }
            let (ma, mb) = (format!("mul{u}_a"), format!("mul{u}_b"));
            let ra = self.bits(&ma, wa, 0, wa);
            let rb = self.bits(&mb, wb, 0, wb);
            let product = format!("$signed({ra}) * $signed({rb})");
            if l == 1 {
                self.body.push("    always @* begin".into());
                self.body
                    .push(format!("        mul{u}_a = {};", lit(wa, 0)));
                self.body
                    .push(format!("        mul{u}_b = {};", lit(wb, 0)));
                self.body.push("        case (step)".into());
                self.body.extend(items);
                self.body.push("            default: ;".into());
                self.body.push("        endcase".into());
                self.body.push("    end".into());
            } else {
                self.body.push("    always @(posedge clk) begin".into());
                self.body.push("        if (ce && busy) begin".into());
                self.body.push("            case (step)".into());
                self.body
                    .extend(items.into_iter().map(|i| format!("    {i}")));
                self.body.push("                default: ;".into());
                self.body.push("            endcase".into());
                self.body.push("        end".into());
                self.body.push("    end".into());
            }
            if l <= 2 {
                self.define_wire(&format!("mul{u}_product"), pw, product);
            } else {
                self.body.push("    always @(posedge clk) begin".into());
                self.body.push("        if (ce) begin".into());
                self.body
                    .push(format!("            mul{u}_stage1 <= {product};"));
                for k in 2..l - 1 {
                    let prev = format!("mul{u}_stage{}", k - 1);
                    let p = self.bits(&prev, pw, 0, pw);
                    self.body
                        .push(format!("            mul{u}_stage{k} <= {p};"));
                }
                self.body.push("        end".into());
                self.body.push("    end".into());
            }
        }
        Ok(())
    }

    fn register_writes(&mut self) {
        let ir = self.ir;
        self.body.push(String::new());
        self.body.push("    // ---- datapath registers: each value is written once, in the step before it is ready".into());
        for (r, reg) in ir.schedule.registers.iter().enumerate() {
            self.body.push("    always @(posedge clk) begin".into());
            self.body.push("        if (ce && busy) begin".into());
            self.body.push("            case (step)".into());
            for &v in &reg.values {
                let w = ir.graph.nodes[v].ty.width;
                let target = if w == reg.width {
                    format!("dp_r{r}")
                } else if w == 1 {
                    format!("dp_r{r}[0]")
                } else {
                    format!("dp_r{r}[{}:0]", w - 1)
                };
                self.body.push(format!(
                    "                {}: {target} <= {}; // {}",
                    self.step_lit(ir.schedule.ready[v] - 1),
                    self.out_expr[v],
                    ir.graph.nodes[v].name
                ));
            }
            self.body.push("                default: ;".into());
            self.body.push("            endcase".into());
            self.body.push("        end".into());
            self.body.push("    end".into());
        }
    }

    fn sink_target(&self, sink: Sink) -> String {
        let m = self.ir.interface.m;
        let idx = |base: &str, c: usize| {
            if m == 1 {
                base.to_string()
            } else {
                format!("{base}[{c}]")
            }
        };
        match sink {
            Sink::Xhat(i) => format!("st_xhat{i}"),
            Sink::Phi1 => "st_phi1".into(),
            Sink::Phi2 => "st_phi2".into(),
            Sink::InSiPending => "st_in_si".into(),
            Sink::DacPending(c) => format!("st_dac{c}"),
            Sink::HSaturated(c) => idx("st_h_saturated", c),
            Sink::FSaturated(c) => idx("st_f_saturated", c),
        }
    }

    #[allow(clippy::needless_range_loop)] // one index runs over several parallel per-signal arrays
    fn control(&mut self) {
        let ir = self.ir;
        let i = &ir.interface;
        let m = i.m;
        let (dw, aw) = (i.dac_width, i.adc_width);
        let (yw, uw) = (i.y.width, i.u_applied.width);
        let cw = i.counter_width();
        let phi_w = i.phi.width;
        let offset = lit(dw, i.dac_offset_code as i128);
        let one = lit(phi_w, i.phi_one);
        let mw = m as u32;

        self.body.push(String::new());
        self.body.push(
            "    // ---- u_applied = dac - offset for the DAC code presented at the strobe".into(),
        );
        let wc = uw.max(dw + 1);
        let mut u_next = Vec::new();
        for c in 0..m {
            let st = format!("st_dac{c}");
            let sign = self.bits(&st, dw, dw - 1, 1);
            let val = self.bits(&st, dw, 0, dw);
            let pad = wc - dw;
            let ext = if pad == 1 {
                format!("{{{sign}, {val}}}")
            } else {
                format!("{{{{{pad}{{{sign}}}}}, {val}}}")
            };
            let wire = format!("u_applied_next{c}");
            self.define_wire(
                &wire,
                wc,
                format!("{ext} - {}", lit(wc, i.dac_offset_code as i128)),
            );
            u_next.push(self.bits(&wire, wc, 0, uw));
        }

        let mut commit = Vec::new();
        for &(sink, v) in &ir.graph.sinks {
            let target = self.sink_target(sink);
            let value = self.value(v);
            commit.push(format!(
                "                {target} <= {value}; // {}",
                ir.graph.nodes[v].name
            ));
        }
        let mut strobe = Vec::new();
        for c in 0..m {
            let port = i.channel_port("dac_code", c);
            let st = self.bits(&format!("st_dac{c}"), dw, 0, dw);
            strobe.push(format!("            {port} <= enable ? {st} : {offset};"));
        }
        strobe.push("            dac_valid <= 1'b1;".into());
        let p1 = self.bits("st_phi1", phi_w, 0, phi_w);
        let p2 = self.bits("st_phi2", phi_w, 0, phi_w);
        let si = self.bits("st_in_si", 1, 0, 1);
        let hs = self.bits("st_h_saturated", mw, 0, mw);
        let fs = self.bits("st_f_saturated", mw, 0, mw);
        strobe.push(format!("            phi1 <= {p1};"));
        strobe.push(format!("            phi2 <= {p2};"));
        strobe.push(format!("            in_si <= {si};"));
        strobe.push(format!("            h_saturated <= {hs};"));
        strobe.push(format!("            f_saturated <= {fs};"));
        for c in 0..m {
            let port = i.channel_port("adc_code", c);
            let pad = yw - aw;
            let ext = match pad {
                0 => port.clone(),
                1 => format!("{{{port}[{}], {port}}}", aw - 1),
                _ => format!("{{{{{pad}{{{port}[{}]}}}}, {port}}}", aw - 1),
            };
            strobe.push(format!("            in_adc{c} <= {ext};"));
            strobe.push(format!(
                "            in_u_applied{c} <= enable ? {} : {};",
                u_next[c],
                lit(uw, 0)
            ));
        }
        strobe.push("            in_enable <= enable;".into());
        if cw > 0 {
            let t0 = format!("{cw}'d{}", i.t0_samples);
            let cnt = self.bits("st_counter", cw, 0, cw);
            strobe.push(format!("            in_t0_reached <= ({cnt} == {t0});"));
            strobe.push("            if (!enable) begin".into());
            strobe.push(format!("                st_counter <= {cw}'d0;"));
            strobe.push(format!("            end else if ({cnt} != {t0}) begin"));
            strobe.push(format!("                st_counter <= {cnt} + {cw}'d1;"));
            strobe.push("            end".into());
        }
        strobe.push("            busy <= 1'b1;".into());
        strobe.push(format!("            step <= {};", self.step_lit(0)));

        let mut reset = vec![
            "            busy <= 1'b0;".to_string(),
            format!("            step <= {};", self.step_lit(0)),
            "            dac_valid <= 1'b0;".into(),
            "            overrun <= 1'b0;".into(),
        ];
        for c in 0..m {
            reset.push(format!(
                "            {} <= {offset};",
                i.channel_port("dac_code", c)
            ));
        }
        reset.extend([
            format!("            phi1 <= {one};"),
            format!("            phi2 <= {one};"),
            "            in_si <= 1'b1;".into(),
            format!("            h_saturated <= {};", lit(mw, 0)),
            format!("            f_saturated <= {};", lit(mw, 0)),
        ]);
        for (k, ty) in i.xhat.iter().enumerate() {
            reset.push(format!("            st_xhat{k} <= {};", lit(ty.width, 0)));
        }
        reset.extend([
            format!("            st_phi1 <= {one};"),
            format!("            st_phi2 <= {one};"),
            "            st_in_si <= 1'b1;".into(),
            format!("            st_h_saturated <= {};", lit(mw, 0)),
            format!("            st_f_saturated <= {};", lit(mw, 0)),
        ]);
        for c in 0..m {
            reset.push(format!("            st_dac{c} <= {offset};"));
            reset.push(format!("            in_adc{c} <= {};", lit(yw, 0)));
            reset.push(format!("            in_u_applied{c} <= {};", lit(uw, 0)));
        }
        reset.push("            in_enable <= 1'b0;".into());
        if cw > 0 {
            reset.push(format!("            st_counter <= {cw}'d0;"));
            reset.push("            in_t0_reached <= 1'b0;".into());
        }

        let last = self.step_lit(ir.schedule.length);
        let step = self.bits("step", self.step_width, 0, self.step_width);
        self.body.push(String::new());
        self.body
            .push("    // ---- control: strobe, step counter, commit of the new state".into());
        self.body.push("    always @(posedge clk) begin".into());
        self.body.push("        if (rst) begin".into());
        self.body.extend(reset);
        self.body.push("        end else if (ce) begin".into());
        self.body.push("            dac_valid <= 1'b0;".into());
        self.body
            .push("            if (sample && !busy) begin".into());
        self.body
            .extend(strobe.into_iter().map(|l| format!("    {l}")));
        self.body
            .push("            end else if (sample) begin".into());
        self.body
            .push("                overrun <= 1'b1; // strobe while busy: ignored".into());
        self.body.push("            end".into());
        self.body.push("            if (busy) begin".into());
        self.body
            .push(format!("                if ({step} == {last}) begin"));
        self.body.push("                    busy <= 1'b0;".into());
        self.body
            .extend(commit.into_iter().map(|l| format!("    {l}")));
        self.body.push("                end else begin".into());
        self.body.push(format!(
            "                    step <= {step} + {};",
            self.step_lit(1)
        ));
        self.body.push("                end".into());
        self.body.push("            end".into());
        self.body.push("        end".into());
        self.body.push("    end".into());
    }

    fn declare_state(&mut self) {
        let ir = self.ir;
        let i = &ir.interface;
        let mw = i.m as u32;
        self.decls
            .push("    // ---- controller state (stable while busy; written at the commit)".into());
        for (k, ty) in i.xhat.iter().enumerate() {
            self.declare_reg(
                &format!("st_xhat{k}"),
                ty.width,
                &format!("xhat[{k}] {}", ty.format()),
            );
        }
        self.declare_reg("st_phi1", i.phi.width, &format!("phi1 {}", i.phi.format()));
        self.declare_reg("st_phi2", i.phi.width, &format!("phi2 {}", i.phi.format()));
        self.declare_reg("st_in_si", 1, "in_si pending");
        for c in 0..i.m {
            self.declare_reg(
                &format!("st_dac{c}"),
                i.dac_width,
                "DAC code pending for the next strobe",
            );
        }
        self.declare_reg("st_h_saturated", mw, "h clamp active, pending");
        self.declare_reg("st_f_saturated", mw, "f clamp active, pending");
        if i.counter_width() > 0 {
            self.declare_reg(
                "st_counter",
                i.counter_width(),
                &format!("enabled samples, saturating at t0 = {}", i.t0_samples),
            );
        }
        self.decls
            .push("    // ---- sample inputs latched at the strobe".into());
        for c in 0..i.m {
            self.declare_reg(
                &format!("in_adc{c}"),
                i.y.width,
                &format!("y[{c}] ADC code {}", i.y.format()),
            );
            self.declare_reg(
                &format!("in_u_applied{c}"),
                i.u_applied.width,
                &format!("u_applied[{c}] {}", i.u_applied.format()),
            );
        }
        self.declare_reg("in_enable", 1, "enable at the strobe");
        if i.counter_width() > 0 {
            self.declare_reg("in_t0_reached", 1, "counter >= t0 at the strobe");
        }
        self.decls.push("    // ---- sequencing".into());
        let sw = self.step_width;
        self.declare_reg(
            "step",
            sw,
            &format!("step of the schedule, 0..={}", ir.schedule.length),
        );
        self.decls
            .push("    // ---- datapath registers (left-edge allocated)".into());
        for (r, reg) in ir.schedule.registers.iter().enumerate() {
            let names: Vec<&str> = reg
                .values
                .iter()
                .map(|&v| ir.graph.nodes[v].name.as_str())
                .collect();
            self.declare_reg(&format!("dp_r{r}"), reg.width, &names.join(", "));
        }
        self.decls.push("    // ---- shared multipliers".into());
        self.declare_multipliers();
    }

    fn header(&self) -> Vec<String> {
        let ir = self.ir;
        let s = &ir.schedule;
        let mut h = vec![
            format!("// {}: generated by hdl-gen from the fixed-point plan `{}`; do not edit.", ir.interface.module, ir.plan_name),
            format!(
                "// Schedule: {} multiplier(s) of latency {}, {} products; results ready in step {} (critical path {}, multiplier bound {}).",
                s.multipliers.len(),
                s.latency,
                ir.graph.products(),
                s.length,
                s.critical_path,
                s.multiplier_bound
            ),
            format!(
                "// Timing: busy for {} clocks after an accepted strobe; strobes at least {} clocks apart are all accepted.",
                s.clocks_per_sample(),
                s.min_sample_period()
            ),
            "// On a clock edge with ce && sample && !busy: dac_code <= enable ? pending : offset, the pending".into(),
            "// status is shown on phi1/phi2/in_si/h_saturated/f_saturated, dac_valid pulses for one clock, the".into(),
            "// ADC codes are latched and busy rises. The new pending values commit when busy falls. A strobe".into(),
            "// while busy is ignored and sets the sticky overrun flag. rst is synchronous; ce low freezes all.".into(),
            "// Coefficients (raw words):".into(),
        ];
        for c in ir.coefficients.iter() {
            h.push(format!(
                "//   {:<12} = {:>12} {} ({}{})",
                c.name,
                c.raw,
                c.format,
                c.quantised,
                if c.used { "" } else { ", zero: no product" }
            ));
        }
        h
    }

    fn print(mut self) -> Result<String> {
        let ir = self.ir;
        self.declare_state();
        self.operations()?;
        self.multipliers()?;
        self.register_writes();
        self.control();

        let mut unused = Vec::new();
        for (name, read) in &self.signals {
            let w = read.len() as u32;
            let mut b = 0u32;
            while b < w {
                if read[b as usize] {
                    b += 1;
                    continue;
                }
                let lo = b;
                while b < w && !read[b as usize] {
                    b += 1;
                }
                unused.push(if w == 1 {
                    name.clone()
                } else if b - lo == 1 {
                    format!("{name}[{lo}]")
                } else {
                    format!("{name}[{}:{lo}]", b - 1)
                });
            }
        }

        let mut out = self.header();
        out.push("`default_nettype none".into());
        out.push(String::new());
        out.push(format!("module {} (", ir.interface.module));
        let ports = ir.interface.ports();
        let count = ports.len();
        for (k, p) in ports.iter().enumerate() {
            let dir = match p.dir {
                Dir::Input => "input  wire",
                Dir::Output => "output reg ",
            };
            let sign = if p.signed { "signed " } else { "" };
            let comma = if k + 1 < count { "," } else { "" };
            out.push(format!(
                "    {dir} {sign}{}{}{comma} // {}",
                range(p.width),
                p.name,
                p.description
            ));
        }
        out.push(");".into());
        out.extend(self.decls);
        out.push(String::new());
        out.extend(self.body);
        if !unused.is_empty() {
            out.push(String::new());
            out.push("    // Computed bits nobody reads (discarded rounding fractions, unused product bits).".into());
            out.push(format!(
                "    wire unused_bits = &{{1'b0, {}}};",
                unused.join(", ")
            ));
        }
        out.push("endmodule".into());
        out.push(String::new());
        out.push("`default_nettype wire".into());
        let mut text = out.join("\n");
        text.push('\n');
        Ok(text)
    }
}
