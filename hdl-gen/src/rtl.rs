//! The RTL netlist: ports, registers, wires and clocked processes with explicit widths, printed by every HDL back end.
//!
//! The lowering pass ([`crate::lower_rtl`]) makes every hardware decision (datapath per
//! operation, multiplier operand muxes and pipelines, register writes, the strobe/busy/commit
//! machine, extensions and alignments); a printer only spells the netlist in its language.
//!
//! Semantics shared by every printer:
//! * every signal is a plain bit vector of its width; ports carry a signedness only for the
//!   outside world (LabVIEW types, testbench), internal signals have none;
//! * [`Expr::Add`] and [`Expr::Sub`] take operands of the result's width and wrap (two's
//!   complement); [`Expr::Mul`] is the signed product of its operands, `wa + wb` bits wide;
//!   [`Expr::Cmp`] compares operands of one width, as signed or unsigned numbers;
//! * a clocked process runs on the rising edge of the one clock port; assignments in it take
//!   effect after the edge (the last one wins); a combinational process assigns in order.

use crate::error::{HdlError, Result};
use serde::Serialize;

/// Index of a signal in [`Module::signals`].
pub type SigId = usize;

/// Port direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Dir {
    Input,
    Output,
}

/// What a signal is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Role {
    /// A top-level port; an output is driven by a process. `shadow` is the legal name of an
    /// internal copy for languages that cannot read an output port (VHDL-93).
    Port {
        dir: Dir,
        signed: bool,
        shadow: String,
    },
    /// Written only by processes.
    Reg,
    /// Defined once by an expression (a continuous assignment).
    Wire(Expr),
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Signal {
    pub name: String,
    pub width: u32,
    pub role: Role,
    /// What the signal holds (a comment in every HDL).
    pub comment: String,
    /// The power-up value of a flip-flop (its reset state, the HDL's initial value); None for
    /// inputs, wires and combinational registers.
    pub init: Option<i128>,
}

/// Comparison operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

/// An expression of a known width over the module's signals.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Expr {
    /// Bits `[lo, lo + len)` of a signal.
    Ref {
        sig: SigId,
        lo: u32,
        len: u32,
    },
    /// The low `width` bits of `raw`; `decimal` asks for a decimal spelling (counts, steps).
    Const {
        width: u32,
        raw: i128,
        decimal: bool,
    },
    /// Most significant part first.
    Concat(Vec<Expr>),
    /// A one-bit expression repeated `count` times.
    Repeat {
        count: u32,
        bit: Box<Expr>,
    },
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    /// Signed product, as wide as both operands together.
    Mul(Box<Expr>, Box<Expr>),
    /// Bitwise.
    And(Box<Expr>, Box<Expr>),
    Or(Box<Expr>, Box<Expr>),
    Xor(Box<Expr>, Box<Expr>),
    Not(Box<Expr>),
    Cmp {
        op: CmpOp,
        signed: bool,
        a: Box<Expr>,
        b: Box<Expr>,
    },
    /// `cond ? then : otherwise`, cond one bit.
    Mux {
        cond: Box<Expr>,
        then: Box<Expr>,
        otherwise: Box<Expr>,
    },
}

impl Expr {
    pub fn konst(width: u32, raw: i128) -> Expr {
        Expr::Const {
            width,
            raw,
            decimal: false,
        }
    }

    pub fn decimal(width: u32, raw: i128) -> Expr {
        Expr::Const {
            width,
            raw,
            decimal: true,
        }
    }

    pub fn bit(value: bool) -> Expr {
        Expr::konst(1, i128::from(value))
    }

    /// Calls `f` on every signal slice the expression reads.
    pub fn visit_refs(&self, f: &mut dyn FnMut(SigId, u32, u32)) {
        match self {
            Expr::Ref { sig, lo, len } => f(*sig, *lo, *len),
            Expr::Const { .. } => {}
            Expr::Concat(parts) => parts.iter().for_each(|p| p.visit_refs(f)),
            Expr::Repeat { bit, .. } | Expr::Not(bit) => bit.visit_refs(f),
            Expr::Add(a, b)
            | Expr::Sub(a, b)
            | Expr::Mul(a, b)
            | Expr::And(a, b)
            | Expr::Or(a, b)
            | Expr::Xor(a, b)
            | Expr::Cmp { a, b, .. } => {
                a.visit_refs(f);
                b.visit_refs(f);
            }
            Expr::Mux {
                cond,
                then,
                otherwise,
            } => {
                cond.visit_refs(f);
                then.visit_refs(f);
                otherwise.visit_refs(f);
            }
        }
    }
}

/// The bits of a signal an assignment writes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Target {
    pub sig: SigId,
    pub lo: u32,
    pub len: u32,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Arm {
    /// A constant of the selector's width.
    pub label: Expr,
    pub body: Vec<Stmt>,
    pub comment: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Stmt {
    Assign {
        target: Target,
        value: Expr,
        comment: Option<String>,
    },
    If {
        cond: Expr,
        then: Vec<Stmt>,
        otherwise: Vec<Stmt>,
    },
    /// No match: nothing happens.
    Case { on: Expr, arms: Vec<Arm> },
    /// `targets[k] <= roms[rom].rows[addr][k]` for every column `k` (a clocked process only).
    Read {
        rom: usize,
        addr: Expr,
        targets: Vec<Target>,
    },
}

/// A read-only table of constants (a block RAM after synthesis), read by [`Stmt::Read`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Rom {
    pub name: String,
    /// The width of each column.
    pub columns: Vec<u32>,
    /// One constant per column at each address; as many rows as the address selects.
    pub rows: Vec<Vec<i128>>,
    /// What each row is (a comment in every HDL).
    pub notes: Vec<String>,
}

impl Rom {
    /// The memory every ROM asks synthesis for (`rom_style` in both languages): a block RAM.
    pub const STYLE: &'static str = "block";

    /// The name of column `k`'s own table (languages that keep one array per column).
    pub fn column_name(&self, k: usize) -> String {
        format!("{}_c{k}", self.name)
    }

    /// Bits of the address.
    pub fn addr_width(&self) -> u32 {
        self.rows.len().max(2).next_power_of_two().trailing_zeros()
    }
}

/// An `if` with its `else if`s flattened, as both printers write it: `if`, `else if`/`elsif`
/// per nested lone `if` in an else branch, then the last `else`.
pub struct IfChain<'a> {
    /// (condition, body) of the `if` and of each `else if`, in order.
    pub branches: Vec<(&'a Expr, &'a [Stmt])>,
    /// The last `else` body (empty: none).
    pub otherwise: &'a [Stmt],
}

impl<'a> IfChain<'a> {
    /// The chain an `if` statement starts (None for any other statement).
    pub fn of(s: &'a Stmt) -> Option<IfChain<'a>> {
        let mut branches = Vec::new();
        let mut rest = std::slice::from_ref(s);
        while let [Stmt::If {
            cond,
            then,
            otherwise,
        }] = rest
        {
            branches.push((cond, then.as_slice()));
            rest = otherwise;
        }
        (!branches.is_empty()).then_some(IfChain {
            branches,
            otherwise: rest,
        })
    }
}

impl Stmt {
    fn visit(&self, reads: &mut dyn FnMut(&Expr), writes: &mut dyn FnMut(&Target)) {
        match self {
            Stmt::Assign { target, value, .. } => {
                writes(target);
                reads(value);
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                reads(cond);
                then.iter()
                    .chain(otherwise)
                    .for_each(|s| s.visit(reads, writes));
            }
            Stmt::Case { on, arms } => {
                reads(on);
                for a in arms {
                    reads(&a.label);
                    a.body.iter().for_each(|s| s.visit(reads, writes));
                }
            }
            Stmt::Read { addr, targets, .. } => {
                reads(addr);
                targets.iter().for_each(writes);
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ProcessKind {
    /// Registers updated on the rising clock edge.
    Clocked,
    /// Combinational: every target is assigned a default first, so no latch is inferred.
    Combinational,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Process {
    pub kind: ProcessKind,
    pub body: Vec<Stmt>,
}

/// A line of the declaration part.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Decl {
    Section(String),
    Reg(SigId),
    /// An index into [`Module::roms`].
    Rom(usize),
}

/// A line of the module body, in order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Item {
    Blank,
    Comment(String),
    Wire(SigId),
    Process(Process),
}

/// One top-level module.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Module {
    pub name: String,
    /// Comment lines printed above the module.
    pub header: Vec<String>,
    /// Ports in port order, then registers, then wires.
    pub signals: Vec<Signal>,
    /// The clock every clocked process runs on.
    pub clock: SigId,
    pub decls: Vec<Decl>,
    pub body: Vec<Item>,
    pub roms: Vec<Rom>,
}

impl Module {
    pub fn ports(&self) -> impl Iterator<Item = (SigId, &Signal)> {
        self.signals
            .iter()
            .enumerate()
            .filter(|(_, s)| matches!(s.role, Role::Port { .. }))
    }

    pub fn regs(&self) -> impl Iterator<Item = (SigId, &Signal)> {
        self.signals
            .iter()
            .enumerate()
            .filter(|(_, s)| s.role == Role::Reg)
    }

    pub fn processes(&self) -> impl Iterator<Item = &Process> {
        self.body.iter().filter_map(|i| match i {
            Item::Process(p) => Some(p),
            _ => None,
        })
    }

    /// Width of an expression; fails on operands whose widths do not agree.
    pub fn width(&self, e: &Expr) -> Result<u32> {
        let bad = |why: String| Err(HdlError::Ir(format!("netlist `{}`: {why}", self.name)));
        Ok(match e {
            Expr::Ref { sig, lo, len } => {
                let Some(s) = self.signals.get(*sig) else {
                    return bad(format!("signal {sig} does not exist"));
                };
                if *len == 0 || lo + len > s.width {
                    return bad(format!(
                        "`{}`[{lo} +: {len}] is outside its {} bits",
                        s.name, s.width
                    ));
                }
                *len
            }
            Expr::Const { width, .. } => {
                if *width == 0 || *width > 128 {
                    return bad(format!("constant of width {width}"));
                }
                *width
            }
            Expr::Concat(parts) => {
                let mut w = 0;
                for p in parts {
                    w += self.width(p)?;
                }
                if parts.is_empty() {
                    return bad("empty concatenation".into());
                }
                w
            }
            Expr::Repeat { count, bit } => {
                if self.width(bit)? != 1 || *count == 0 {
                    return bad("replication of a non-bit".into());
                }
                *count
            }
            Expr::Add(a, b)
            | Expr::Sub(a, b)
            | Expr::And(a, b)
            | Expr::Or(a, b)
            | Expr::Xor(a, b) => {
                let (wa, wb) = (self.width(a)?, self.width(b)?);
                if wa != wb {
                    return bad(format!("operands of {wa} and {wb} bits"));
                }
                wa
            }
            Expr::Mul(a, b) => self.width(a)? + self.width(b)?,
            Expr::Not(a) => self.width(a)?,
            Expr::Cmp { a, b, .. } => {
                let (wa, wb) = (self.width(a)?, self.width(b)?);
                if wa != wb {
                    return bad(format!("compared operands of {wa} and {wb} bits"));
                }
                1
            }
            Expr::Mux {
                cond,
                then,
                otherwise,
            } => {
                let (wt, wo) = (self.width(then)?, self.width(otherwise)?);
                if self.width(cond)? != 1 || wt != wo {
                    return bad("mux with a wide condition or unequal arms".into());
                }
                wt
            }
        })
    }

    /// Checks widths everywhere, that wires are defined in order and that only registers and
    /// output ports are assigned, by clocked processes or (fully defaulted) combinational ones.
    pub fn check(&self) -> Result<()> {
        let bad = |why: String| Err(HdlError::Ir(format!("netlist `{}`: {why}", self.name)));
        for item in &self.body {
            match item {
                Item::Wire(w) => {
                    let s = &self.signals[*w];
                    let Role::Wire(e) = &s.role else {
                        return bad(format!("`{}` is listed as a wire", s.name));
                    };
                    if self.width(e)? != s.width {
                        return bad(format!("wire `{}` has the wrong width", s.name));
                    }
                }
                Item::Process(p) => {
                    let mut stmts = Vec::new();
                    for s in &p.body {
                        walk(s, &mut |s| stmts.push(s.clone()));
                    }
                    for s in &stmts {
                        match s {
                            Stmt::Assign { target, value, .. } => {
                                let sig = &self.signals[target.sig];
                                let assignable = matches!(
                                    sig.role,
                                    Role::Reg
                                        | Role::Port {
                                            dir: Dir::Output,
                                            ..
                                        }
                                );
                                if !assignable
                                    || target.len == 0
                                    || target.lo + target.len > sig.width
                                {
                                    return bad(format!("`{}` cannot be assigned here", sig.name));
                                }
                                if self.width(value)? != target.len {
                                    return bad(format!(
                                        "assignment to `{}` has the wrong width",
                                        sig.name
                                    ));
                                }
                            }
                            Stmt::If { cond, .. } => {
                                if self.width(cond)? != 1 {
                                    return bad("a condition wider than one bit".into());
                                }
                            }
                            Stmt::Read { rom, addr, targets } => {
                                let Some(r) = self.roms.get(*rom) else {
                                    return bad(format!("ROM {rom} does not exist"));
                                };
                                if p.kind != ProcessKind::Clocked
                                    || self.width(addr)? != r.addr_width()
                                    || r.rows.len() != 1 << r.addr_width()
                                    || targets.len() != r.columns.len()
                                {
                                    return bad(format!(
                                        "a read of ROM `{}` does not fit it",
                                        r.name
                                    ));
                                }
                                for (t, &w) in targets.iter().zip(&r.columns) {
                                    let sig = &self.signals[t.sig];
                                    if sig.role != Role::Reg
                                        || t.len != w
                                        || t.lo + t.len > sig.width
                                    {
                                        return bad(format!(
                                            "ROM `{}` cannot be read into `{}`",
                                            r.name, sig.name
                                        ));
                                    }
                                }
                                for row in &r.rows {
                                    let fits = row.len() == r.columns.len()
                                        && row
                                            .iter()
                                            .zip(&r.columns)
                                            .all(|(&v, &w)| w <= 64 && v >= 0 && v < 1i128 << w);
                                    if !fits {
                                        return bad(format!("ROM `{}` has a bad row", r.name));
                                    }
                                }
                            }
                            Stmt::Case { on, arms } => {
                                let w = self.width(on)?;
                                for a in arms {
                                    if !matches!(a.label, Expr::Const { .. })
                                        || self.width(&a.label)? != w
                                    {
                                        return bad("a case label is not a constant of the selector's width".into());
                                    }
                                }
                            }
                        }
                    }
                }
                Item::Blank | Item::Comment(_) => {}
            }
        }
        for s in &self.signals {
            let fits = |v: i128| v >= 0 && (s.width >= 127 || v < 1i128 << s.width);
            if s.init
                .is_some_and(|v| !fits(v) || matches!(s.role, Role::Wire(_)))
            {
                return bad(format!(
                    "`{}` has a power-up value outside its bits",
                    s.name
                ));
            }
        }
        let mut names: Vec<&str> = self.signals.iter().map(|s| s.name.as_str()).collect();
        let columns: Vec<String> = self
            .roms
            .iter()
            .flat_map(|r| {
                (0..r.columns.len()).flat_map(move |k| {
                    let c = r.column_name(k);
                    [format!("{c}_t"), c]
                })
            })
            .collect();
        names.extend(self.roms.iter().map(|r| r.name.as_str()));
        names.extend(columns.iter().map(String::as_str));
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return bad(format!("two signals are named `{}`", w[0]));
        }
        Ok(())
    }

    /// For every register and wire, the bit ranges `[lo, hi]` nothing reads, in name order.
    pub fn unread_bits(&self) -> Vec<(SigId, u32, u32)> {
        let mut read: Vec<Vec<bool>> = self
            .signals
            .iter()
            .map(|s| vec![false; s.width as usize])
            .collect();
        let mut mark = |e: &Expr| {
            e.visit_refs(&mut |sig, lo, len| {
                for b in lo..lo + len {
                    read[sig][b as usize] = true;
                }
            })
        };
        for item in &self.body {
            match item {
                Item::Wire(w) => {
                    if let Role::Wire(e) = &self.signals[*w].role {
                        mark(e);
                    }
                }
                Item::Process(p) => {
                    for s in &p.body {
                        s.visit(&mut mark, &mut |_| {});
                    }
                }
                _ => {}
            }
        }
        let mut order: Vec<SigId> = (0..self.signals.len())
            .filter(|&s| {
                s != self.clock
                    && !matches!(
                        self.signals[s].role,
                        Role::Port {
                            dir: Dir::Output,
                            ..
                        }
                    )
            })
            .collect();
        order.sort_by(|&a, &b| self.signals[a].name.cmp(&self.signals[b].name));
        let mut out = Vec::new();
        for s in order {
            let r = &read[s];
            let mut b = 0;
            while b < r.len() {
                if r[b] {
                    b += 1;
                    continue;
                }
                let lo = b;
                while b < r.len() && !r[b] {
                    b += 1;
                }
                out.push((s, lo as u32, b as u32 - 1));
            }
        }
        out
    }

    /// Flip-flop bits: every register and every output port.
    pub fn register_bits(&self) -> u64 {
        self.signals
            .iter()
            .filter(|s| {
                matches!(
                    s.role,
                    Role::Reg
                        | Role::Port {
                            dir: Dir::Output,
                            ..
                        }
                )
            })
            .map(|s| s.width as u64)
            .sum()
    }

    /// Registers written by a combinational process (multiplexers, not flip-flops).
    pub fn combinational_regs(&self) -> Vec<SigId> {
        let mut out = Vec::new();
        for p in self.processes() {
            if p.kind == ProcessKind::Combinational {
                for s in &p.body {
                    s.visit(&mut |_| {}, &mut |t| {
                        if !out.contains(&t.sig) {
                            out.push(t.sig)
                        }
                    });
                }
            }
        }
        out
    }

    /// Signals a process reads (a VHDL-93 sensitivity list), in signal order.
    pub fn process_reads(&self, p: &Process) -> Vec<SigId> {
        let mut seen = vec![false; self.signals.len()];
        for s in &p.body {
            s.visit(
                &mut |e| e.visit_refs(&mut |sig, _, _| seen[sig] = true),
                &mut |_| {},
            );
        }
        (0..seen.len()).filter(|&s| seen[s]).collect()
    }
}

/// Visits a statement and every statement nested in it.
fn walk(s: &Stmt, f: &mut dyn FnMut(&Stmt)) {
    f(s);
    match s {
        Stmt::Assign { .. } => {}
        Stmt::If {
            then, otherwise, ..
        } => then.iter().chain(otherwise).for_each(|x| walk(x, f)),
        Stmt::Case { arms, .. } => arms.iter().flat_map(|a| &a.body).for_each(|x| walk(x, f)),
        Stmt::Read { .. } => {}
    }
}
