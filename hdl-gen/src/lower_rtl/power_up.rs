//! Power-up values of the lowered module: every flip-flop starts in the state a reset edge leaves it in.
//!
//! The FPGA loads each flip-flop's INIT from the HDL's initial value (without one the tool may
//! pick either state), and simulators start from it too; so the configured part, GHDL, Icarus,
//! Verilator and the clock-level reference agree from the first clock with or without `rst`.
//! The value is derived from the netlist itself, by evaluating one reset edge (`rst` high, every
//! other input unknown) over the clocked processes, so it cannot drift from the reset logic:
//! * an assignment of a constant the reset edge certainly executes gives its bits;
//! * a ROM read the reset edge executes at a constant address gives that row's words;
//! * a register without reset that is only ever a copy of one other register (the microcode's
//!   `uc_word <= uc_next`) starts at its source's value: the word it holds once idle;
//! * any other bit without reset (datapath, multiplier and piece registers, which every sample
//!   writes before it reads them) starts at 0, the value the fixed-point model never depends on.

use crate::error::{HdlError, Result};
use crate::rtl::{Dir, Expr, Item, Module, ProcessKind, Role, SigId, Stmt, Target};

/// Bits a reset edge certainly sets: (value, mask) per signal.
struct ResetEdge<'a> {
    m: &'a Module,
    rst: SigId,
    value: Vec<u128>,
    known: Vec<u128>,
}

fn mask(len: u32) -> u128 {
    if len >= 128 {
        u128::MAX
    } else {
        (1u128 << len) - 1
    }
}

impl ResetEdge<'_> {
    fn is_rst(&self, e: &Expr) -> bool {
        matches!(e, Expr::Ref { sig, lo: 0, len: 1 } if *sig == self.rst)
    }

    /// Whether `cond` is certainly true on a reset edge.
    fn holds(&self, cond: &Expr) -> bool {
        match cond {
            Expr::Or(a, b) => self.holds(a) || self.holds(b),
            Expr::And(a, b) => self.holds(a) && self.holds(b),
            e => self.is_rst(e),
        }
    }

    /// Whether `cond` is certainly false on a reset edge (`!rst`).
    fn fails(&self, cond: &Expr) -> bool {
        match cond {
            Expr::Not(a) => self.holds(a),
            Expr::And(a, b) => self.fails(a) || self.fails(b),
            _ => false,
        }
    }

    /// A constant value of `e` on a reset edge, if it has one.
    fn constant(&self, e: &Expr) -> Option<i128> {
        match e {
            Expr::Const { raw, .. } => Some(*raw),
            Expr::Mux {
                cond,
                then,
                otherwise,
            } => {
                if self.holds(cond) {
                    self.constant(then)
                } else if self.fails(cond) {
                    self.constant(otherwise)
                } else {
                    None
                }
            }
            _ => None,
        }
    }

    fn put(&mut self, t: &Target, raw: Option<i128>) {
        let mk = mask(t.len) << t.lo;
        match raw {
            Some(v) => {
                self.value[t.sig] =
                    (self.value[t.sig] & !mk) | (((v as u128) & mask(t.len)) << t.lo);
                self.known[t.sig] |= mk;
            }
            // written with a value only the inputs decide: those bits are not the reset's
            None => self.known[t.sig] &= !mk,
        }
    }

    fn stmts(&mut self, body: &[Stmt]) {
        for s in body {
            match s {
                Stmt::Assign { target, value, .. } => {
                    let v = self.constant(value);
                    self.put(target, v);
                }
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                } => {
                    if self.holds(cond) {
                        self.stmts(then);
                    } else if self.fails(cond) {
                        self.stmts(otherwise);
                    } else {
                        // either branch may run: what they write is not certain
                        for t in then.iter().chain(otherwise) {
                            self.forget(t);
                        }
                    }
                }
                Stmt::Case { arms, .. } => {
                    for a in arms {
                        for t in &a.body {
                            self.forget(t);
                        }
                    }
                }
                Stmt::Read { rom, addr, targets } => {
                    let row = self
                        .constant(addr)
                        .and_then(|a| self.m.roms[*rom].rows.get(a as usize).cloned());
                    for (k, t) in targets.iter().enumerate() {
                        self.put(t, row.as_ref().map(|r| r[k]));
                    }
                }
            }
        }
    }

    fn forget(&mut self, s: &Stmt) {
        match s {
            Stmt::Assign { target, .. } => self.put(target, None),
            Stmt::If {
                then, otherwise, ..
            } => then.iter().chain(otherwise).for_each(|x| self.forget(x)),
            Stmt::Case { arms, .. } => arms
                .iter()
                .flat_map(|a| &a.body)
                .for_each(|x| self.forget(x)),
            Stmt::Read { targets, .. } => targets.iter().for_each(|t| self.put(t, None)),
        }
    }
}

/// The one register every write of `sig` copies whole, if there is one.
fn copy_source(m: &Module, sig: SigId) -> Option<SigId> {
    let mut source: Option<SigId> = None;
    let mut only_copies = true;
    fn visit(s: &Stmt, sig: SigId, m: &Module, source: &mut Option<SigId>, ok: &mut bool) {
        match s {
            Stmt::Assign { target, value, .. } if target.sig == sig => match value {
                Expr::Ref {
                    sig: src,
                    lo: 0,
                    len,
                } if *len == m.signals[sig].width
                    && target.len == *len
                    && source.is_none_or(|s| s == *src) =>
                {
                    *source = Some(*src)
                }
                _ => *ok = false,
            },
            Stmt::Assign { .. } => {}
            Stmt::If {
                then, otherwise, ..
            } => then
                .iter()
                .chain(otherwise)
                .for_each(|x| visit(x, sig, m, source, ok)),
            Stmt::Case { arms, .. } => arms
                .iter()
                .flat_map(|a| &a.body)
                .for_each(|x| visit(x, sig, m, source, ok)),
            Stmt::Read { targets, .. } => {
                if targets.iter().any(|t| t.sig == sig) {
                    *ok = false;
                }
            }
        }
    }
    for p in m.processes() {
        for s in &p.body {
            visit(s, sig, m, &mut source, &mut only_copies);
        }
    }
    source.filter(|_| only_copies)
}

/// Sets [`crate::rtl::Signal::init`] of every flip-flop (a register a clocked process writes, an
/// output port) to its reset state; combinational registers and wires keep none.
pub(super) fn assign_power_up(m: &mut Module) -> Result<()> {
    let rst = m
        .signals
        .iter()
        .position(|s| {
            s.name == "rst"
                && matches!(
                    s.role,
                    Role::Port {
                        dir: Dir::Input,
                        ..
                    }
                )
        })
        .ok_or_else(|| HdlError::Ir(format!("netlist `{}` has no rst input", m.name)))?;
    let n = m.signals.len();
    let mut edge = ResetEdge {
        m,
        rst,
        value: vec![0; n],
        known: vec![0; n],
    };
    let mut flip_flop = vec![false; n];
    for item in &m.body {
        if let Item::Process(p) = item {
            if p.kind == ProcessKind::Clocked {
                edge.stmts(&p.body);
                for s in &p.body {
                    mark_writes(s, &mut flip_flop);
                }
            }
        }
    }
    let (value, known) = (edge.value, edge.known);
    let full = |s: SigId| known[s] == mask(m.signals[s].width);
    let mut init: Vec<Option<i128>> = vec![None; n];
    for s in 0..n {
        if flip_flop[s] {
            init[s] = Some((value[s] & known[s]) as i128);
        }
    }
    // a copy without reset starts as its (reset) source does
    for s in 0..n {
        if flip_flop[s] && known[s] == 0 {
            if let Some(src) = copy_source(m, s).filter(|&src| full(src)) {
                init[s] = Some(value[src] as i128);
            }
        }
    }
    for (s, v) in init.into_iter().enumerate() {
        m.signals[s].init = v;
    }
    Ok(())
}

/// Marks every signal `s` writes (a flip-flop, as `s` is in a clocked process).
fn mark_writes(s: &Stmt, marks: &mut [bool]) {
    match s {
        Stmt::Assign { target, .. } => marks[target.sig] = true,
        Stmt::If {
            then, otherwise, ..
        } => then
            .iter()
            .chain(otherwise)
            .for_each(|x| mark_writes(x, marks)),
        Stmt::Case { arms, .. } => arms
            .iter()
            .flat_map(|a| &a.body)
            .for_each(|x| mark_writes(x, marks)),
        Stmt::Read { targets, .. } => targets.iter().for_each(|t| marks[t.sig] = true),
    }
}
