//! The microcode pass of the lowering: every step-decoded register write becomes a small case on a field of a control word that ROMs, read ahead, present on each step.
//!
//! Before the pass, each register written by the schedule has a clocked `case (step)` with one
//! arm per step it is written in; synthesis decodes the step counter for every arm (one compare
//! per step and register) and builds wide priority multiplexers from those compares. After it:
//! * per such process (the registers its arms write together, e.g. a multiplier's alignment
//!   select, first flag and rounding code), the distinct arm bodies get codes `1..=n` (0: no
//!   write), and the process is `case (field)` over those bodies;
//! * the fields are packed into words of at most [`WORD_BITS`] bits (a word never splits a
//!   field; GHDL 2.0's Verilog writer mangles some wider constants), in two classes, each one
//!   [`Rom`] (a block RAM after synthesis) loaded on every enabled clock;
//! * a field that only enables one write, or only writes one-bit registers, is decoded in one
//!   LUT: it is read straight from its ROM's output register `uc_direct`, which reads
//!   `busy ? step : L` (L = the last step) and holds at address `a < L` the control of step
//!   `a + 1`, at `L` step 0's;
//! * every other field is registered twice: the ROM's output register `uc_next` (inside the
//!   block RAM) holds the next step's control and `uc_word` (fabric flip-flops, so the decoding
//!   starts from a fast clock-to-output) the current step's. Its ROM holds at address
//!   `a <= L - 2` the control of step `a + 2`, at `L - 1` step 1's and at `L` step 0's, and it
//!   reads `rst ? L : busy ? step : strobe ? L - 1 : L` on every clock with `ce` or `rst`: so
//!   idle (and after a reset) `uc_next` holds step 0's control, an accepted strobe moves it into
//!   `uc_word` and loads step 1's, and each running clock moves both one step on;
//! * a data column (`rom_data`: a multiplier's constant operand) is a direct word of its own
//!   whose output register is the data register itself, so the constants sit in the block RAM
//!   and their mux input is one register;
//! * `ce` low freezes step and words alike. While idle nothing reads the words (every rewritten
//!   process is enabled by `ce && busy`).
//!
//! The registers see the same writes on the same clocks, so the module's behaviour is unchanged
//! bit for bit; only the decoding moves into the ROM.

use super::{bits_for, boxed, Lowering, RegGroup, RomData};
use crate::error::{HdlError, Result};
use crate::names;
use crate::rtl::{Arm, Decl, Expr, Item, ProcessKind, Rom, SigId, Stmt, Target};

/// Widest control word (a field never straddles two words).
pub const WORD_BITS: u32 = 32;

/// One step process's field: its distinct write bodies and the code of each step.
struct Field {
    /// The process (index in the body) the writes came from.
    item: usize,
    /// The registers it writes.
    sigs: Vec<SigId>,
    /// Write bodies (comments stripped) for codes 1..=n.
    bodies: Vec<Vec<Stmt>>,
    /// Steps and the arm comment of the first of them, per body.
    uses: Vec<(Vec<u32>, Option<String>)>,
    /// Code per step 0..=L.
    code: Vec<u32>,
    width: u32,
    /// (word, lowest bit) once packed.
    at: (usize, u32),
}

/// The steps a code is used in, the first few of them when there are many.
fn step_list(at: &[u32]) -> String {
    const SHOWN: usize = 6;
    let mut s: Vec<String> = at.iter().take(SHOWN).map(u32::to_string).collect();
    if at.len() > SHOWN {
        s.push(format!("... ({} in all)", at.len()));
    }
    s.join(", ")
}

fn strip(s: &Stmt) -> Stmt {
    match s {
        Stmt::Assign { target, value, .. } => Stmt::Assign {
            target: target.clone(),
            value: value.clone(),
            comment: None,
        },
        other => other.clone(),
    }
}

impl Lowering<'_> {
    /// The arms of a `ce && busy` clocked `case (step)` process (None for any other item).
    fn step_arms<'i>(&self, item: &'i Item, cond: &Expr, step: &Expr) -> Option<&'i [Arm]> {
        let Item::Process(p) = item else { return None };
        if p.kind != ProcessKind::Clocked {
            return None;
        }
        let [Stmt::If {
            cond: c,
            then,
            otherwise,
        }] = p.body.as_slice()
        else {
            return None;
        };
        let [Stmt::Case { on, arms }] = then.as_slice() else {
            return None;
        };
        let plain = arms
            .iter()
            .all(|a| a.body.iter().all(|s| matches!(s, Stmt::Assign { .. })));
        (c == cond && otherwise.is_empty() && on == step && plain).then_some(arms.as_slice())
    }

    /// Whether the schedule is long enough for the microcode (it looks two steps ahead); when
    /// it is not, the step cases stay as they are and no ROM column can carry data.
    pub(super) fn microcode_runs(&self) -> bool {
        self.ir.schedule.length >= 2
    }

    /// The pass (module docs): the step processes' fields, packed into words, declared as
    /// registers, the processes rewritten as cases on their fields, and the two ROMs.
    pub(super) fn microcode(&mut self) -> Result<()> {
        let cond = self.ce_and("busy")?;
        let step = self.named("step")?;
        let last = self.ir.schedule.length;
        if !self.microcode_runs() {
            return Ok(());
        }
        let mut fields = self.step_fields(&cond, &step, last)?;
        if fields.is_empty() && self.rom_data.is_empty() {
            return Ok(());
        }
        let mut word_widths = self.pack_fields(&mut fields);
        let mut regs = self.word_registers(&fields, &word_widths)?;
        // Each data column is a direct word of its own, read into its register.
        let data_words: Vec<(usize, usize)> = (0..self.rom_data.len())
            .map(|d| {
                let sig = self.rom_data[d].sig;
                word_widths.push((true, self.width_of(sig)));
                regs.push((sig, sig));
                (word_widths.len() - 1, d)
            })
            .collect();
        self.rewrite_step_processes(&fields, &regs, &cond);
        let rom_data = std::mem::take(&mut self.rom_data);
        let words = ControlWords {
            fields: &fields,
            widths: &word_widths,
            regs: &regs,
            data_words: &data_words,
            rom_data: &rom_data,
        };
        for class in [false, true] {
            self.microcode_rom(&words, class, &step, last as usize)?;
        }
        Ok(())
    }

    /// One field per step process: its distinct write bodies and each step's code.
    fn step_fields(&self, cond: &Expr, step: &Expr, last: u32) -> Result<Vec<Field>> {
        let steps = last as usize + 1;
        let mut fields: Vec<Field> = Vec::new();
        for (item, it) in self.body.iter().enumerate() {
            let Some(arms) = self.step_arms(it, cond, step) else {
                continue;
            };
            let mut f = Field {
                item,
                sigs: Vec::new(),
                bodies: Vec::new(),
                uses: Vec::new(),
                code: vec![0; steps],
                width: 0,
                at: (0, 0),
            };
            for arm in arms {
                let Expr::Const { raw, .. } = arm.label else {
                    return Err(HdlError::Ir("a step label is not a constant".into()));
                };
                let s = u32::try_from(raw)
                    .ok()
                    .filter(|&s| s <= last)
                    .ok_or_else(|| HdlError::Ir(format!("step {raw} is outside the schedule")))?;
                if f.code[s as usize] != 0 {
                    return Err(HdlError::Ir(format!("two arms for step {s}")));
                }
                let body: Vec<Stmt> = arm.body.iter().map(strip).collect();
                for st in &body {
                    if let Stmt::Assign { target, .. } = st {
                        if !f.sigs.contains(&target.sig) {
                            f.sigs.push(target.sig);
                        }
                    }
                }
                let k = match f.bodies.iter().position(|b| *b == body) {
                    Some(k) => k,
                    None => {
                        f.bodies.push(body);
                        f.uses.push((Vec::new(), arm.comment.clone()));
                        f.bodies.len() - 1
                    }
                };
                f.uses[k].0.push(s);
                f.code[s as usize] = k as u32 + 1;
            }
            f.width = bits_for(f.bodies.len() + 1);
            fields.push(f);
        }
        Ok(fields)
    }

    /// Places every field in a word; returns (class is direct, width) per word.
    fn pack_fields(&self, fields: &mut [Field]) -> Vec<(bool, u32)> {
        // A field that only enables one write, or only drives one-bit registers, is decoded in
        // one LUT: it is read straight from its ROM's output register. Every other field is
        // registered once more in the fabric, so its decoding starts from a fast flip-flop.
        let direct: Vec<bool> = fields
            .iter()
            .map(|f| {
                let bits: u32 = f.sigs.iter().map(|&g| self.width_of(g)).sum();
                f.width == 1 || bits <= f.sigs.len() as u32
            })
            .collect();
        // Pack the fields into words per class, in order: (class is direct, width).
        let mut word_widths: Vec<(bool, u32)> = Vec::new();
        for class in [false, true] {
            let first_word = word_widths.len();
            for (f, _) in fields.iter_mut().zip(&direct).filter(|(_, &d)| d == class) {
                let n = word_widths.len();
                match word_widths.last_mut() {
                    Some((c, w)) if n > first_word && *c == class && *w + f.width <= WORD_BITS => {
                        f.at = (n - 1, *w);
                        *w += f.width;
                    }
                    _ => {
                        f.at = (n, 0);
                        word_widths.push((class, f.width));
                    }
                }
            }
        }
        word_widths
    }

    /// Declares each word's registers: (the register the fields read, the ROM's output
    /// register) per word.
    fn word_registers(
        &mut self,
        fields: &[Field],
        word_widths: &[(bool, u32)],
    ) -> Result<Vec<(SigId, SigId)>> {
        self.decls.push(Decl::Section(
            "---- microcode: each step's write codes (uc_word: the current step's, uc_next: the next step's, the ROM's output register; uc_direct: the current step's, a ROM's output register)"
                .into(),
        ));
        let mut regs: Vec<(SigId, SigId)> = Vec::new();
        for (k, &(class, w)) in word_widths.iter().enumerate() {
            let names: Vec<String> = fields
                .iter()
                .filter(|f| f.at.0 == k)
                .map(|f| {
                    let sigs: Vec<&str> = f
                        .sigs
                        .iter()
                        .map(|&g| self.signals[g].name.as_str())
                        .collect();
                    let bits = if f.width == 1 {
                        format!("{}", f.at.1)
                    } else {
                        format!("{}:{}", f.at.1 + f.width - 1, f.at.1)
                    };
                    format!("[{bits}] {}", sigs.join("/"))
                })
                .collect();
            let what = format!("write codes: {}", names.join(", "));
            if class {
                self.group = RegGroup::Microcode;
                let r = self.reg(&format!("uc_direct{k}"), w, &what)?;
                regs.push((r, r));
            } else {
                self.group = RegGroup::Sequencing;
                let r = self.reg(&format!("uc_word{k}"), w, &what)?;
                self.group = RegGroup::Microcode;
                let n = self.reg(
                    &format!("uc_next{k}"),
                    w,
                    &format!("uc_word{k} of the next step (the ROM's output register)"),
                )?;
                regs.push((r, n));
            }
        }
        Ok(regs)
    }

    /// Rewrites each step process as a case on its field.
    fn rewrite_step_processes(&mut self, fields: &[Field], regs: &[(SigId, SigId)], cond: &Expr) {
        for f in fields {
            let on = self.slice(regs[f.at.0].0, f.at.1, f.width);
            let arms = f
                .bodies
                .iter()
                .zip(&f.uses)
                .enumerate()
                .map(|(k, (body, (at, comment)))| Arm {
                    label: Expr::decimal(f.width, k as i128 + 1),
                    body: body.clone(),
                    comment: Some(format!(
                        "step{} {}{}",
                        if at.len() > 1 { "s" } else { "" },
                        step_list(at),
                        comment
                            .as_ref()
                            .map(|c| format!(": {c}"))
                            .unwrap_or_default()
                    )),
                })
                .collect();
            self.body[f.item] = Self::clocked_when(cond.clone(), vec![Stmt::Case { on, arms }]);
        }
    }

    /// The ROM of one class of words (direct or registered twice), its rows and notes, and the
    /// process that reads it.
    fn microcode_rom(
        &mut self,
        words: &ControlWords,
        class: bool,
        step: &Expr,
        last: usize,
    ) -> Result<()> {
        let ks: Vec<usize> = (0..words.widths.len())
            .filter(|&k| words.widths[k].0 == class)
            .collect();
        if ks.is_empty() {
            return Ok(());
        }
        let (mut rows, mut notes) = (Vec::new(), Vec::new());
        for a in 0..(1usize << self.step_width) {
            let s = rom_step_at(class, a, last);
            rows.push(
                ks.iter()
                    .map(|&k| s.map_or(0, |s| words.control(s, k)))
                    .collect(),
            );
            notes.push(match s {
                Some(s) => self.rom_row_note(words, &ks, s),
                None => "unused".into(),
            });
        }
        let rom = self.roms.len();
        self.roms.push(Rom {
            name: names::internal(if class { "uc_rom_direct" } else { "uc_rom" })?,
            columns: ks.iter().map(|&k| words.widths[k].1).collect(),
            rows,
            notes,
        });
        self.decls.push(Decl::Rom(rom));
        let targets = ks.iter().map(|&k| self.target(words.regs[k].1)).collect();
        self.body.push(Item::Blank);
        if class {
            self.read_direct_rom(rom, targets, step, last)
        } else {
            self.read_ahead_rom(rom, targets, &ks, words.regs, step, last)
        }
    }

    /// A row's note: the step, and what the data columns of this word set hold in it.
    fn rom_row_note(&self, words: &ControlWords, ks: &[usize], s: usize) -> String {
        let data: Vec<String> = words
            .data_words
            .iter()
            .filter(|(w, _)| ks.contains(w))
            .filter_map(|&(_, d)| {
                let r = &words.rom_data[d];
                r.labels[s]
                    .as_ref()
                    .map(|l| format!("{} = {l}", self.signals[r.sig].name))
            })
            .collect();
        if data.is_empty() {
            format!("step {s}")
        } else {
            format!("step {s}; {}", data.join("; "))
        }
    }

    /// The direct words' ROM is read at `busy ? step : L`.
    fn read_direct_rom(
        &mut self,
        rom: usize,
        targets: Vec<Target>,
        step: &Expr,
        last: usize,
    ) -> Result<()> {
        let busy = self.named("busy")?;
        self.comment(format!(
            "---- microcode ROM read at busy ? step : {last}: while busy its words are the current step's"
        ));
        let addr = Expr::Mux {
            cond: boxed(busy),
            then: boxed(step.clone()),
            otherwise: boxed(self.step_const(last as u32)),
        };
        self.body.push(Self::clocked_when(
            self.named("ce")?,
            vec![Stmt::Read { rom, addr, targets }],
        ));
        Ok(())
    }

    /// The other words' ROM is read a step ahead, at `rst ? L : busy ? step : strobe ? L - 1 :
    /// L`, and each running clock copies its output register into the word register.
    fn read_ahead_rom(
        &mut self,
        rom: usize,
        targets: Vec<Target>,
        ks: &[usize],
        regs: &[(SigId, SigId)],
        step: &Expr,
        last: usize,
    ) -> Result<()> {
        let busy = self.named("busy")?;
        self.comment(format!(
            "---- microcode ROM read at rst ? {last} : busy ? step : strobe ? {} : {last}: its words are the next step's",
            last - 1
        ));
        let accept = Expr::And(
            boxed(self.named("sample")?),
            boxed(Expr::Not(boxed(busy.clone()))),
        );
        let idle = Expr::Mux {
            cond: boxed(accept),
            then: boxed(self.step_const(last as u32 - 1)),
            otherwise: boxed(self.step_const(last as u32)),
        };
        let running = Expr::Mux {
            cond: boxed(busy),
            then: boxed(step.clone()),
            otherwise: boxed(idle),
        };
        let addr = Expr::Mux {
            cond: boxed(self.named("rst")?),
            then: boxed(self.step_const(last as u32)),
            otherwise: boxed(running),
        };
        let enable = Expr::Or(boxed(self.named("ce")?), boxed(self.named("rst")?));
        self.body.push(Self::clocked_when(
            enable,
            vec![Stmt::Read { rom, addr, targets }],
        ));
        let copies = ks
            .iter()
            .map(|&k| Self::assign(self.target(regs[k].0), self.full(regs[k].1), None))
            .collect();
        self.body
            .push(Self::clocked_when(self.named("ce")?, copies));
        Ok(())
    }
}

/// The packed control words, for filling the ROMs.
struct ControlWords<'a> {
    fields: &'a [Field],
    /// (class is direct, width) per word.
    widths: &'a [(bool, u32)],
    /// (the register the fields read, the ROM's output register) per word.
    regs: &'a [(SigId, SigId)],
    /// (word, data column) of each data column's word.
    data_words: &'a [(usize, usize)],
    rom_data: &'a [RomData],
}

impl ControlWords<'_> {
    /// Word k's value in step s.
    fn control(&self, s: usize, k: usize) -> i128 {
        if let Some(&(_, d)) = self.data_words.iter().find(|&&(w, _)| w == k) {
            return self.rom_data[d].values[s];
        }
        self.fields
            .iter()
            .filter(|f| f.at.0 == k)
            .map(|f| i128::from(f.code[s]) << f.at.1)
            .sum()
    }
}

/// Which step's control ROM address `a` holds (module docs): the direct ROM one step ahead of
/// its address, the other two.
fn rom_step_at(direct: bool, a: usize, last: usize) -> Option<usize> {
    if direct {
        match a.cmp(&last) {
            std::cmp::Ordering::Less => Some(a + 1),
            std::cmp::Ordering::Equal => Some(0),
            std::cmp::Ordering::Greater => None,
        }
    } else if a + 2 <= last {
        Some(a + 2)
    } else if a + 1 == last {
        Some(1)
    } else if a == last {
        Some(0)
    } else {
        None
    }
}
