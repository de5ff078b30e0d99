//! The Verilog-2001 printer of the RTL netlist: spells the module, decides nothing about the hardware.
//!
//! Spelling: registers and wires are plain bit vectors; signed comparisons and products wrap
//! their operands in `$signed(...)`; constants are sized hexadecimal (decimal when the netlist
//! asks); an operator inside another operator is parenthesised; conditions of `if` use the
//! logical operators; a flip-flop is declared with its power-up value (`reg [7:0] r = 8'h0;`).
//! Bits nobody reads are collected in the wire `unused_bits`, which Verilator exempts.

use crate::error::Result;
use crate::rtl::{CmpOp, Decl, Dir, Expr, IfChain, Item, Module, ProcessKind, Role, Stmt, Target};

/// A sized literal holding the low `width` bits of `raw`.
fn lit(width: u32, raw: i128, decimal: bool) -> String {
    let mask = u128::MAX >> (128 - width.clamp(1, 128)); // width >= 1 (the netlist's check)
    let bits = (raw as u128) & mask;
    if width == 1 {
        format!("1'b{bits}")
    } else if decimal {
        format!("{width}'d{bits}")
    } else {
        format!("{width}'h{bits:x}")
    }
}

/// ` = <power-up value>` of a flip-flop (its reset state, the FPGA's INIT), empty otherwise.
fn init(s: &crate::rtl::Signal) -> String {
    s.init
        .map_or(String::new(), |v| format!(" = {}", lit(s.width, v, false)))
}

/// `[hi:lo] ` declaration range of a vector (empty for one bit).
fn range(width: u32) -> String {
    if width == 1 {
        String::new()
    } else {
        format!("[{}:0] ", width - 1)
    }
}

struct Printer<'a> {
    m: &'a Module,
    out: Vec<String>,
}

impl Printer<'_> {
    fn slice(&self, sig: usize, lo: u32, len: u32) -> String {
        let s = &self.m.signals[sig];
        if lo == 0 && len == s.width {
            s.name.clone()
        } else if len == 1 {
            format!("{}[{lo}]", s.name)
        } else {
            format!("{}[{}:{lo}]", s.name, lo + len - 1)
        }
    }

    fn is_operator(e: &Expr) -> bool {
        !matches!(
            e,
            Expr::Ref { .. }
                | Expr::Const { .. }
                | Expr::Concat(_)
                | Expr::Repeat { .. }
                | Expr::Not(_)
        )
    }

    /// An operand: parenthesised when it is itself an operator.
    fn operand(&self, e: &Expr, logical: bool) -> String {
        let s = self.expr(e, logical);
        if Self::is_operator(e) {
            format!("({s})")
        } else {
            s
        }
    }

    fn expr(&self, e: &Expr, logical: bool) -> String {
        let bin = |a: &Expr, op: &str, b: &Expr| {
            format!(
                "{} {op} {}",
                self.operand(a, logical),
                self.operand(b, logical)
            )
        };
        match e {
            Expr::Ref { sig, lo, len } => self.slice(*sig, *lo, *len),
            Expr::Const {
                width,
                raw,
                decimal,
            } => lit(*width, *raw, *decimal),
            Expr::Concat(parts) => {
                let p: Vec<String> = parts.iter().map(|p| self.expr(p, false)).collect();
                format!("{{{}}}", p.join(", "))
            }
            Expr::Repeat { count, bit } => format!("{{{count}{{{}}}}}", self.expr(bit, false)),
            Expr::Add(a, b) => bin(a, "+", b),
            Expr::Sub(a, b) => bin(a, "-", b),
            Expr::And(a, b) => bin(a, if logical { "&&" } else { "&" }, b),
            Expr::Or(a, b) => bin(a, if logical { "||" } else { "|" }, b),
            Expr::Xor(a, b) => bin(a, "^", b),
            Expr::Not(a) => format!(
                "{}{}",
                if logical { "!" } else { "~" },
                self.operand(a, logical)
            ),
            Expr::Mul(a, b) => format!(
                "$signed({}) * $signed({})",
                self.expr(a, false),
                self.expr(b, false)
            ),
            Expr::Cmp { op, signed, a, b } => {
                let op = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "==",
                    CmpOp::Ne => "!=",
                };
                if *signed {
                    format!(
                        "$signed({}) {op} $signed({})",
                        self.expr(a, false),
                        self.expr(b, false)
                    )
                } else {
                    bin(a, op, b)
                }
            }
            Expr::Mux {
                cond,
                then,
                otherwise,
            } => format!(
                "{} ? {} : {}",
                self.operand(cond, false),
                self.operand(then, false),
                self.operand(otherwise, false)
            ),
        }
    }

    fn target(&self, t: &Target) -> String {
        self.slice(t.sig, t.lo, t.len)
    }

    /// One statement on one line (case arms); None when it needs several.
    fn inline(&self, s: &Stmt, assign: &str) -> Option<String> {
        match s {
            Stmt::Assign { target, value, .. } => Some(format!(
                "{} {assign} {};",
                self.target(target),
                self.expr(value, false)
            )),
            _ => None,
        }
    }

    fn stmts(&mut self, body: &[Stmt], indent: usize, assign: &str) {
        for s in body {
            self.stmt(s, indent, assign);
        }
    }

    fn stmt(&mut self, s: &Stmt, indent: usize, assign: &str) {
        let pad = " ".repeat(indent);
        match s {
            Stmt::Assign {
                target,
                value,
                comment,
            } => {
                let c = comment
                    .as_ref()
                    .map(|c| format!(" // {c}"))
                    .unwrap_or_default();
                self.out.push(format!(
                    "{pad}{} {assign} {};{c}",
                    self.target(target),
                    self.expr(value, false)
                ));
            }
            Stmt::If { .. } => {
                let Some(chain) = IfChain::of(s) else {
                    return;
                };
                for (k, (cond, then)) in chain.branches.iter().enumerate() {
                    let kw = if k == 0 { "" } else { "end else " };
                    self.out
                        .push(format!("{pad}{kw}if ({}) begin", self.expr(cond, true)));
                    self.stmts(then, indent + 4, assign);
                }
                if !chain.otherwise.is_empty() {
                    self.out.push(format!("{pad}end else begin"));
                    self.stmts(chain.otherwise, indent + 4, assign);
                }
                self.out.push(format!("{pad}end"));
            }
            Stmt::Read { rom, addr, targets } => {
                let t: Vec<String> = targets.iter().map(|t| self.target(t)).collect();
                let lhs = braces(&t);
                self.out.push(format!(
                    "{pad}{lhs} {assign} {}[{}];",
                    self.m.roms[*rom].name,
                    self.expr(addr, false)
                ));
            }
            Stmt::Case { on, arms } => {
                self.out
                    .push(format!("{pad}case ({})", self.expr(on, false)));
                for arm in arms {
                    let c = arm
                        .comment
                        .as_ref()
                        .map(|c| format!(" // {c}"))
                        .unwrap_or_default();
                    let label = self.expr(&arm.label, false);
                    let lines: Option<Vec<String>> =
                        arm.body.iter().map(|s| self.inline(s, assign)).collect();
                    match lines {
                        Some(l) if l.len() == 1 => {
                            self.out.push(format!("{pad}    {label}: {}{c}", l[0]))
                        }
                        Some(l) => self
                            .out
                            .push(format!("{pad}    {label}: begin {} end{c}", l.join(" "))),
                        None => {
                            self.out.push(format!("{pad}    {label}: begin{c}"));
                            self.stmts(&arm.body, indent + 8, assign);
                            self.out.push(format!("{pad}    end"));
                        }
                    }
                }
                self.out.push(format!("{pad}    default: ;"));
                self.out.push(format!("{pad}endcase"));
            }
        }
    }
}

/// One part as it is, several as a concatenation (most significant first).
fn braces(parts: &[String]) -> String {
    if let [one] = parts {
        one.clone()
    } else {
        format!("{{{}}}", parts.join(", "))
    }
}

/// Prints the module as Verilog-2001.
pub fn print(m: &Module) -> Result<String> {
    m.check()?;
    let mut p = Printer { m, out: Vec::new() };
    for h in &m.header {
        p.out.push(format!("// {h}"));
    }
    p.out.push("`default_nettype none".into());
    p.out.push(String::new());
    p.out.push(format!("module {} (", m.name));
    let ports: Vec<_> = m.ports().collect();
    for (k, (_, s)) in ports.iter().enumerate() {
        let Role::Port { dir, signed, .. } = &s.role else {
            continue;
        };
        let dir = match dir {
            Dir::Input => "input  wire",
            Dir::Output => "output reg ",
        };
        let sign = if *signed { "signed " } else { "" };
        let comma = if k + 1 < ports.len() { "," } else { "" };
        p.out.push(format!(
            "    {dir} {sign}{}{}{}{comma} // {}",
            range(s.width),
            s.name,
            init(s),
            s.comment
        ));
    }
    p.out.push(");".into());
    for d in &m.decls {
        match d {
            Decl::Rom(r) => {
                let rom = &m.roms[*r];
                let width: u32 = rom.columns.iter().sum();
                p.out.push(format!(
                    "    (* rom_style = \"{}\" *) reg  {}{} [0:{}]; // {} x {} bit ROM",
                    crate::rtl::Rom::STYLE,
                    range(width),
                    rom.name,
                    rom.rows.len() - 1,
                    rom.rows.len(),
                    width
                ));
                p.out.push("    initial begin".into());
                for (a, (row, note)) in rom.rows.iter().zip(&rom.notes).enumerate() {
                    let parts: Vec<String> = row
                        .iter()
                        .zip(&rom.columns)
                        .map(|(&v, &w)| p.expr(&Expr::konst(w, v), false))
                        .collect();
                    let value = braces(&parts);
                    p.out
                        .push(format!("        {}[{a}] = {value}; // {note}", rom.name));
                }
                p.out.push("    end".into());
            }
            Decl::Section(c) => p.out.push(format!("    // {c}")),
            Decl::Reg(r) => {
                let s = &m.signals[*r];
                p.out.push(format!(
                    "    reg  {}{}{}; // {}",
                    range(s.width),
                    s.name,
                    init(s),
                    s.comment
                ));
            }
        }
    }
    p.out.push(String::new());
    for item in &m.body {
        match item {
            Item::Blank => p.out.push(String::new()),
            Item::Comment(c) => p.out.push(format!("    // {c}")),
            Item::Wire(w) => {
                let s = &m.signals[*w];
                if let Role::Wire(e) = &s.role {
                    let e = p.expr(e, false);
                    p.out
                        .push(format!("    wire {}{} = {e};", range(s.width), s.name));
                }
            }
            Item::Process(proc) => {
                let (head, assign) = match proc.kind {
                    ProcessKind::Clocked => (
                        format!("    always @(posedge {}) begin", m.signals[m.clock].name),
                        "<=",
                    ),
                    ProcessKind::Combinational => ("    always @* begin".to_string(), "="),
                };
                p.out.push(head);
                p.stmts(&proc.body, 8, assign);
                p.out.push("    end".into());
            }
        }
    }
    let unused: Vec<String> = m
        .unread_bits()
        .into_iter()
        .map(|(s, lo, hi)| p.slice(s, lo, hi - lo + 1))
        .collect();
    if !unused.is_empty() {
        p.out.push(String::new());
        p.out.push(
            "    // Computed bits nobody reads (discarded rounding fractions, unused product bits)."
                .into(),
        );
        p.out.push(format!(
            "    wire unused_bits = &{{1'b0, {}}};",
            unused.join(", ")
        ));
    }
    p.out.push("endmodule".into());
    p.out.push(String::new());
    p.out.push("`default_nettype wire".into());
    Ok(crate::wrap::text_of(&p.out, "//"))
}

/// The Verilog back end: `<module>.v`.
pub struct VerilogBackend;

impl crate::design::Backend for VerilogBackend {
    fn name(&self) -> &'static str {
        "verilog"
    }

    fn file_name(&self, d: &crate::design::Design) -> String {
        format!("{}.v", d.module().name)
    }

    fn emit(&self, d: &crate::design::Design) -> Result<String> {
        print(d.module())
    }
}
