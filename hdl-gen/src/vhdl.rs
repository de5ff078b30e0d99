//! The VHDL-93 printer of the RTL netlist (ieee.numeric_std): the same hardware as the Verilog, spelled for ISE XST and LabVIEW FPGA.
//!
//! Spelling: ports are `std_logic` / `std_logic_vector` (LabVIEW's rule), every internal signal
//! is `unsigned(w - 1 downto 0)`, even one bit wide, so every expression is an `unsigned` of an
//! exact width; an output port is driven from its `<name>_q` shadow (VHDL-93 cannot read an
//! output). Three small functions keep expressions uniform: `vh_u1` (a `std_logic` as a one-bit
//! `unsigned`), `vh_b2u` (a comparison's `boolean` as one bit) and `vh_sel` (a multiplexer inside an
//! expression); `vh_is1` reads a one-bit condition (the `vh_` names are reserved by [`crate::names`]). Constants are binary string literals of their
//! exact width. Nothing here goes beyond the VHDL-93 subset of `docs/vhdl-subset.md` (what ISE 14.7's
//! XST takes: no qualified aggregates, `rom_style` on every ROM signal, flip-flops declared with
//! their power-up value, lines wrapped by [`crate::wrap`]); `tests/vhdl_subset.rs` holds it to it.

use crate::error::{HdlError, Result};
use crate::rtl::{
    CmpOp, Decl, Dir, Expr, IfChain, Item, Module, Process, ProcessKind, Role, Rom, SigId, Signal,
    Stmt, Target,
};

struct Printer<'a> {
    m: &'a Module,
    out: Vec<String>,
    /// Inside a clocked process (part writes of a register are then printed as whole writes).
    clocked: bool,
}

fn bits(width: u32, raw: i128) -> String {
    (0..width)
        .rev()
        .map(|b| {
            let one = if b >= 127 {
                raw < 0
            } else {
                (raw >> b) & 1 == 1
            };
            if one {
                '1'
            } else {
                '0'
            }
        })
        .collect()
}

/// ` := "<bits>"`: a flip-flop's power-up value (its reset state, the FPGA's INIT).
fn init(s: &crate::rtl::Signal) -> String {
    s.init
        .map(|v| format!(" := \"{}\"", bits(s.width, v)))
        .unwrap_or_default()
}

fn port_type(width: u32) -> String {
    if width == 1 {
        "std_logic".into()
    } else {
        format!("std_logic_vector({} downto 0)", width - 1)
    }
}

impl Printer<'_> {
    /// The name an expression reads a signal by (an output port's shadow).
    fn internal_name(&self, sig: usize) -> &str {
        let s = &self.m.signals[sig];
        match &s.role {
            Role::Port {
                dir: Dir::Output,
                shadow,
                ..
            } => shadow,
            _ => &s.name,
        }
    }

    fn is_input(&self, sig: usize) -> bool {
        matches!(
            self.m.signals[sig].role,
            Role::Port {
                dir: Dir::Input,
                ..
            }
        )
    }

    fn range(lo: u32, len: u32) -> String {
        format!("({} downto {lo})", lo + len - 1)
    }

    fn slice(&self, sig: usize, lo: u32, len: u32) -> String {
        let s = &self.m.signals[sig];
        let full = lo == 0 && len == s.width;
        if self.is_input(sig) {
            if s.width == 1 {
                format!("vh_u1({})", s.name)
            } else if len == 1 {
                format!("vh_u1({}({lo}))", s.name)
            } else if full {
                format!("unsigned({})", s.name)
            } else {
                format!("unsigned({}{})", s.name, Self::range(lo, len))
            }
        } else {
            let n = self.internal_name(sig);
            if full {
                n.to_string()
            } else {
                format!("{n}{}", Self::range(lo, len))
            }
        }
    }

    /// A replicated bit as a one-bit `unsigned` (a signal bit, read as a slice).
    fn element(&self, e: &Expr) -> Result<String> {
        match e {
            Expr::Ref { sig, lo, len: 1 } => Ok(self.slice(*sig, *lo, 1)),
            _ => Err(HdlError::Ir(
                "VHDL: a replicated bit must be a constant or a signal bit".into(),
            )),
        }
    }

    fn expr(&self, e: &Expr) -> Result<String> {
        let bin = |a: &Expr, op: &str, b: &Expr| -> Result<String> {
            Ok(format!("({} {op} {})", self.expr(a)?, self.expr(b)?))
        };
        Ok(match e {
            Expr::Ref { sig, lo, len } => self.slice(*sig, *lo, *len),
            Expr::Const { width, raw, .. } => format!("unsigned'(\"{}\")", bits(*width, *raw)),
            Expr::Concat(parts) => {
                let p: Result<Vec<String>> = parts.iter().map(|p| self.expr(p)).collect();
                format!("({})", p?.join(" & "))
            }
            // No aggregate: `resize` of a one-bit signed copies its sign bit into every bit.
            Expr::Repeat { count, bit } => match bit.as_ref() {
                Expr::Const { raw, .. } => {
                    format!("unsigned'(\"{}\")", bits(*count, -(raw & 1)))
                }
                b => format!("unsigned(resize(signed({}), {count}))", self.element(b)?),
            },
            Expr::Add(a, b) => bin(a, "+", b)?,
            Expr::Sub(a, b) => bin(a, "-", b)?,
            Expr::And(a, b) => bin(a, "and", b)?,
            Expr::Or(a, b) => bin(a, "or", b)?,
            Expr::Xor(a, b) => bin(a, "xor", b)?,
            Expr::Not(a) => format!("(not {})", self.expr(a)?),
            Expr::Mul(a, b) => format!(
                "unsigned(signed({}) * signed({}))",
                self.expr(a)?,
                self.expr(b)?
            ),
            Expr::Cmp { op, signed, a, b } => {
                let op = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "=",
                    CmpOp::Ne => "/=",
                };
                let (ea, eb) = (self.expr(a)?, self.expr(b)?);
                if *signed {
                    format!("vh_b2u(signed({ea}) {op} signed({eb}))")
                } else {
                    format!("vh_b2u({ea} {op} {eb})")
                }
            }
            Expr::Mux {
                cond,
                then,
                otherwise,
            } => format!(
                "vh_sel({}, {}, {})",
                self.expr(cond)?,
                self.expr(then)?,
                self.expr(otherwise)?
            ),
        })
    }

    fn target(&self, t: &Target) -> String {
        let s = &self.m.signals[t.sig];
        let n = self.internal_name(t.sig);
        if t.lo == 0 && t.len == s.width {
            n.to_string()
        } else {
            format!("{n}{}", Self::range(t.lo, t.len))
        }
    }

    fn stmts(&mut self, body: &[Stmt], indent: usize) -> Result<()> {
        // In a clocked process a register written in part is written whole (see
        // `part_writes`); its part writes in one branch become one whole write.
        let mut merged: Vec<SigId> = Vec::new();
        for s in body {
            if let Stmt::Assign { target, .. } = s {
                if self.clocked && !self.is_whole(target) {
                    if merged.contains(&target.sig) {
                        continue;
                    }
                    merged.push(target.sig);
                    let parts: Vec<(&Target, &Expr, Option<&String>)> = body
                        .iter()
                        .filter_map(|x| match x {
                            Stmt::Assign {
                                target: t,
                                value,
                                comment,
                            } if t.sig == target.sig => Some((t, value, comment.as_ref())),
                            _ => None,
                        })
                        .collect();
                    self.part_writes(&parts, indent)?;
                    continue;
                }
            }
            self.stmt(s, indent)?;
        }
        Ok(())
    }

    fn is_whole(&self, t: &Target) -> bool {
        t.lo == 0 && t.len == self.m.signals[t.sig].width
    }

    /// The part writes of one register in one branch as one whole write: the written parts
    /// (a later one over an earlier) and the old value's bits in between. GHDL 2.0 splits a
    /// register with part writes into slices and then takes a constant's bits for a slice from
    /// the wrong end of the literal; a whole write is never split.
    fn part_writes(
        &mut self,
        parts: &[(&Target, &Expr, Option<&String>)],
        indent: usize,
    ) -> Result<()> {
        let pad = " ".repeat(indent);
        let sig = parts[0].0.sig;
        let width = self.m.signals[sig].width;
        let name = self.internal_name(sig).to_string();
        // Which part writes each bit (parts of one branch never overlap).
        let mut owner: Vec<Option<usize>> = vec![None; width as usize];
        for (k, (t, _, _)) in parts.iter().enumerate() {
            for b in t.lo..t.lo + t.len {
                owner[b as usize] = Some(k);
            }
        }
        let mut pieces = Vec::new();
        let mut hi = width;
        while hi > 0 {
            let who = owner[hi as usize - 1];
            let mut lo = hi - 1;
            while lo > 0 && owner[lo as usize - 1] == who {
                lo -= 1;
            }
            pieces.push(match who {
                None => format!("{name}{}", Self::range(lo, hi - lo)),
                Some(k) => {
                    let (t, value, _) = parts[k];
                    if lo != t.lo || hi != t.lo + t.len {
                        return Err(HdlError::Ir(format!(
                            "VHDL: overlapping part writes of {name} in one branch"
                        )));
                    }
                    self.expr(value)?
                }
            });
            hi = lo;
        }
        let comments: Vec<&str> = parts
            .iter()
            .filter_map(|p| p.2.map(String::as_str))
            .collect();
        let c = if comments.is_empty() {
            String::new()
        } else {
            format!(" -- {}", comments.join("; "))
        };
        self.out
            .push(format!("{pad}{name} <= ({});{c}", pieces.join(" & ")));
        Ok(())
    }

    fn stmt(&mut self, s: &Stmt, indent: usize) -> Result<()> {
        let pad = " ".repeat(indent);
        match s {
            Stmt::Assign {
                target,
                value,
                comment,
            } => {
                let c = comment
                    .as_ref()
                    .map(|c| format!(" -- {c}"))
                    .unwrap_or_default();
                let line = format!("{pad}{} <= {};{c}", self.target(target), self.expr(value)?);
                self.out.push(line);
            }
            Stmt::If { .. } => {
                let Some(chain) = IfChain::of(s) else {
                    return Ok(());
                };
                for (k, (cond, then)) in chain.branches.iter().enumerate() {
                    let kw = if k == 0 { "if" } else { "elsif" };
                    let line = format!("{pad}{kw} vh_is1({}) then", self.expr(cond)?);
                    self.out.push(line);
                    self.stmts(then, indent + 2)?;
                }
                if !chain.otherwise.is_empty() {
                    self.out.push(format!("{pad}else"));
                    self.stmts(chain.otherwise, indent + 2)?;
                }
                self.out.push(format!("{pad}end if;"));
            }
            Stmt::Read { rom, addr, targets } => {
                let a = self.expr(addr)?;
                for (k, t) in targets.iter().enumerate() {
                    let line = format!(
                        "{pad}{} <= unsigned({}(to_integer({a})));",
                        self.target(t),
                        self.m.roms[*rom].column_name(k)
                    );
                    self.out.push(line);
                }
            }
            Stmt::Case { on, arms } => {
                let line = format!("{pad}case to_integer({}) is", self.expr(on)?);
                self.out.push(line);
                for arm in arms {
                    let Expr::Const { raw, .. } = arm.label else {
                        return Err(HdlError::Ir("VHDL: a case label must be constant".into()));
                    };
                    let c = arm
                        .comment
                        .as_ref()
                        .map(|c| format!(" -- {c}"))
                        .unwrap_or_default();
                    self.out.push(format!("{pad}  when {raw} =>{c}"));
                    self.stmts(&arm.body, indent + 4)?;
                }
                self.out.push(format!("{pad}  when others =>"));
                self.out.push(format!("{pad}    null;"));
                self.out.push(format!("{pad}end case;"));
            }
        }
        Ok(())
    }

    fn process(&mut self, p: &Process) -> Result<()> {
        match p.kind {
            ProcessKind::Clocked => {
                self.clocked = true;
                self.out
                    .push(format!("  process ({})", self.m.signals[self.m.clock].name));
                self.out.push("  begin".into());
                let clk = &self.m.signals[self.m.clock].name;
                self.out.push(format!("    if rising_edge({clk}) then"));
                self.stmts(&p.body, 6)?;
                self.out.push("    end if;".into());
            }
            ProcessKind::Combinational => {
                self.clocked = false;
                let reads: Vec<String> = self
                    .m
                    .process_reads(p)
                    .into_iter()
                    .map(|s| {
                        if self.is_input(s) {
                            self.m.signals[s].name.clone()
                        } else {
                            self.internal_name(s).to_string()
                        }
                    })
                    .collect();
                self.out.push(format!("  process ({})", reads.join(", ")));
                self.out.push("  begin".into());
                self.stmts(&p.body, 4)?;
            }
        }
        self.out.push("  end process;".into());
        Ok(())
    }
}

const HELPERS: &str = "  -- one std_logic as a one-bit unsigned
  function vh_u1(b : std_logic) return unsigned is
    variable r : unsigned(0 downto 0);
  begin
    r(0) := b;
    return r;
  end function vh_u1;
  -- a comparison's result as one bit
  function vh_b2u(b : boolean) return unsigned is
    variable r : unsigned(0 downto 0);
  begin
    if b then
      r := \"1\";
    else
      r := \"0\";
    end if;
    return r;
  end function vh_b2u;
  -- c ? a : b for equally wide a and b
  function vh_sel(c : unsigned; a : unsigned; b : unsigned) return unsigned is
  begin
    if c(c'low) = '1' then
      return a;
    else
      return b;
    end if;
  end function vh_sel;
  -- a one-bit condition
  function vh_is1(c : unsigned) return boolean is
  begin
    return c(c'low) = '1';
  end function vh_is1;";

impl Printer<'_> {
    /// The entity: the ports, in order, with their comments.
    fn entity(&mut self, ports: &[(SigId, &Signal)]) {
        self.out.push(format!("entity {} is", self.m.name));
        self.out.push("  port (".into());
        for (k, (_, s)) in ports.iter().enumerate() {
            let Role::Port { dir, .. } = &s.role else {
                continue;
            };
            let dir = match dir {
                Dir::Input => "in ",
                Dir::Output => "out",
            };
            let sep = if k + 1 < ports.len() { ";" } else { "" };
            self.out.push(format!(
                "    {} : {dir} {}{sep} -- {}",
                s.name,
                port_type(s.width),
                s.comment
            ));
        }
        self.out.push("  );".into());
        self.out.push(format!("end entity {};", self.m.name));
    }

    /// One ROM's column arrays, each with its initial rows and its `rom_style`.
    fn rom_arrays(&mut self, rom: &Rom) {
        for (k, &w) in rom.columns.iter().enumerate() {
            let name = rom.column_name(k);
            self.out.push(format!(
                "  type {name}_t is array (0 to {}) of std_logic_vector({} downto 0);",
                rom.rows.len() - 1,
                w - 1
            ));
            self.out.push(format!("  signal {name} : {name}_t := ("));
            for (a, (row, note)) in rom.rows.iter().zip(&rom.notes).enumerate() {
                let sep = if a + 1 < rom.rows.len() { "," } else { "" };
                self.out
                    .push(format!("    \"{}\"{sep} -- {a}: {note}", bits(w, row[k])));
            }
            self.out.push("  );".into());
            self.out.push(format!(
                "  attribute rom_style of {name} : signal is \"{}\";",
                Rom::STYLE
            ));
        }
    }
}

/// Prints the module as a VHDL-93 entity and architecture.
pub fn print(m: &Module) -> Result<String> {
    m.check()?;
    let mut p = Printer {
        m,
        out: Vec::new(),
        clocked: false,
    };
    for h in &m.header {
        p.out.push(format!("-- {h}"));
    }
    p.out.push("library ieee;".into());
    p.out.push("use ieee.std_logic_1164.all;".into());
    p.out.push("use ieee.numeric_std.all;".into());
    p.out.push(String::new());
    let ports: Vec<_> = m.ports().collect();
    p.entity(&ports);
    p.out.push(String::new());
    p.out.push(format!("architecture rtl of {} is", m.name));
    p.out.push(HELPERS.into());
    p.out
        .push("  -- ---- outputs as internal signals (VHDL-93 cannot read an output port)".into());
    for (_, s) in &ports {
        if let Role::Port {
            dir: Dir::Output,
            shadow,
            ..
        } = &s.role
        {
            p.out.push(format!(
                "  signal {shadow} : unsigned({} downto 0){};",
                s.width - 1,
                init(s)
            ));
        }
    }
    let mut rom_attribute_declared = false;
    for d in &m.decls {
        match d {
            Decl::Rom(r) => {
                // One array per column: each stays as narrow as its column. Its rows are
                // std_logic_vector, so `unsigned & unsigned` cannot mean a two-row table. A
                // signal with an initial value that nothing assigns (XST's ROM template), so it
                // can carry `rom_style` as the Verilog's memory does.
                let rom = &m.roms[*r];
                if !rom_attribute_declared {
                    p.out.push("  attribute rom_style : string;".into());
                    rom_attribute_declared = true;
                }
                p.rom_arrays(rom);
            }
            Decl::Section(c) => p.out.push(format!("  -- {c}")),
            Decl::Reg(r) => {
                let s = &m.signals[*r];
                p.out.push(format!(
                    "  signal {} : unsigned({} downto 0){}; -- {}",
                    s.name,
                    s.width - 1,
                    init(s),
                    s.comment
                ));
            }
        }
    }
    p.out.push("  -- ---- combinational values".into());
    for item in &m.body {
        if let Item::Wire(w) = item {
            let s = &m.signals[*w];
            p.out.push(format!(
                "  signal {} : unsigned({} downto 0);",
                s.name,
                s.width - 1
            ));
        }
    }
    p.out.push("begin".into());
    for (_, s) in &ports {
        if let Role::Port {
            dir: Dir::Output,
            shadow,
            ..
        } = &s.role
        {
            p.out.push(if s.width == 1 {
                format!("  {} <= {shadow}(0);", s.name)
            } else {
                format!("  {} <= std_logic_vector({shadow});", s.name)
            });
        }
    }
    for item in &m.body {
        match item {
            Item::Blank => p.out.push(String::new()),
            Item::Comment(c) => p.out.push(format!("  -- {c}")),
            Item::Wire(w) => {
                let s = &m.signals[*w];
                if let Role::Wire(e) = &s.role {
                    let e = p.expr(e)?;
                    p.out.push(format!("  {} <= {e};", s.name));
                }
            }
            Item::Process(proc) => p.process(proc)?,
        }
    }
    p.out.push("end architecture rtl;".into());
    // blank lines kept (the printer's `Item::Blank`s; `lines()` used to drop them)
    Ok(crate::wrap::text_of(&p.out, "--"))
}

/// The VHDL back end: `labview/<module>.vhd`, the core LabVIEW imports as its top level.
pub struct VhdlBackend;

impl crate::design::Backend for VhdlBackend {
    fn name(&self) -> &'static str {
        "vhdl"
    }

    fn file_name(&self, d: &crate::design::Design) -> String {
        format!("labview/{}.vhd", d.module().name)
    }

    fn emit(&self, d: &crate::design::Design) -> Result<String> {
        print(d.module())
    }
}
