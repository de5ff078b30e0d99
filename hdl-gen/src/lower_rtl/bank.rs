//! The lowering of the run-time coefficient bank: shadow and active words, the host write port, the commit at an accepted strobe, and the coef_id CRC walk.

use super::{boxed, Lowering, RegGroup};
use crate::bank::{crc_word_masks, BankLayout};
use crate::error::Result;
use crate::rtl::{Arm, CmpOp, Expr, Item, Process, ProcessKind, SigId, Stmt, Target};

impl Lowering<'_> {
    fn bank_layout(&self) -> Option<&BankLayout> {
        self.ir.bank.as_ref()
    }

    /// The bank's registers (nothing without a bank).
    pub(super) fn declare_bank(&mut self) -> Result<()> {
        let Some(bank) = self.bank_layout().cloned() else {
            return Ok(());
        };
        self.section(
            RegGroup::Coefficients,
            "---- coefficient bank: shadow (host writes) and active (read by the datapath) words",
        );
        for (k, w) in bank.words.iter().enumerate() {
            self.reg(
                &format!("coef_shadow{k}"),
                w.width,
                &format!("{} shadow, host address {}", w.name, w.address),
            )?;
            self.reg(
                &format!("coef_active{k}"),
                w.width,
                &format!("{} active", w.name),
            )?;
        }
        let aw = bank.address_width();
        self.reg("coef_walk_addr", aw, "address the coef_id walk reads next")?;
        self.reg("coef_walk_run", 1, "the walk is reading the active set")?;
        self.reg("coef_walk_word", 32, "image word the CRC takes next")?;
        self.reg("coef_walk_feed", 1, "coef_walk_word holds a word")?;
        self.reg("coef_walk_last", 1, "coef_walk_word is the last word")?;
        self.reg("coef_crc", 32, "CRC-32 register of the walk")?;
        Ok(())
    }

    /// The 32-bit image word of (word k, part p) of the active set, sign-extended.
    fn image_part(&self, k: usize, p: u32, width: u32) -> Result<Expr> {
        let active = self.sig(&format!("coef_active{k}"))?;
        let lo = 32 * p;
        Ok(if width >= lo + 32 {
            self.slice(active, lo, 32)
        } else {
            Expr::Concat(vec![
                Self::fill(lo + 32 - width, self.slice(active, width - 1, 1)),
                self.slice(active, lo, width - lo),
            ])
        })
    }

    /// CRC-32 of `coef_crc` after `coef_walk_word`, as a wire (the masks of [`crc_word_masks`]).
    fn crc_next(&mut self) -> Result<Expr> {
        let (crc, word) = (self.sig("coef_crc")?, self.sig("coef_walk_word")?);
        let bits: Vec<Expr> = crc_word_masks()
            .iter()
            .rev()
            .map(|mask| {
                (0..64)
                    .filter(|i| (mask >> i) & 1 == 1)
                    .map(|i| {
                        if i < 32 {
                            self.slice(crc, i, 1)
                        } else {
                            self.slice(word, i - 32, 1)
                        }
                    })
                    .reduce(|a, b| Expr::Xor(boxed(a), boxed(b)))
                    .unwrap_or(Expr::bit(false))
            })
            .collect();
        let w = self.wire("coef_crc_next", 32, Expr::Concat(bits))?;
        Ok(self.full(w))
    }

    /// The bank's clocked process (nothing without a bank).
    pub(super) fn bank(&mut self) -> Result<()> {
        let Some(bank) = self.bank_layout().cloned() else {
            return Ok(());
        };
        self.body.push(Item::Blank);
        self.comment(
            "---- coefficient bank: a commit takes effect at the next accepted strobe, so",
        );
        self.comment(
            "     every sample is computed with one whole set; coef_id is the CRC-32 of the",
        );
        self.comment(
            "     active set's image, walked one address per enabled clock after it changes",
        );
        let crc_next = self.crc_next()?;
        let reset = self.bank_reset(&bank)?;
        let port = self.bank_write_port(&bank)?;
        let write = self.bank_host_write(&bank, port)?;
        let apply = self.bank_apply(&bank)?;
        let walk = self.bank_walk(&bank, crc_next)?;
        let accepted = Expr::And(
            boxed(self.named("sample")?),
            boxed(Expr::Not(boxed(self.named("busy")?))),
        );
        let mut applies = Expr::And(
            boxed(accepted),
            boxed(Expr::Or(
                boxed(self.named("coef_pending")?),
                boxed(self.named("coef_commit")?),
            )),
        );
        if self.table_layout().is_some() {
            // No set is applied while a load is half way through the shadow.
            applies = Expr::And(
                boxed(applies),
                boxed(Expr::Not(boxed(self.named("tab_loading")?))),
            );
        }
        let enabled = vec![
            write,
            Stmt::If {
                cond: applies,
                then: apply,
                otherwise: walk,
            },
        ];
        self.body.push(Item::Process(Process {
            kind: ProcessKind::Clocked,
            body: vec![
                // A constant, driven on every clock (it needs no reset to be right).
                self.set("design_id", Expr::konst(32, bank.design_id as i128))?,
                self.reset_else_enabled(reset, enabled)?,
            ],
        }));
        Ok(())
    }

    /// The bank at reset: both sets at the reset image, no walk pending.
    fn bank_reset(&self, bank: &BankLayout) -> Result<Vec<Stmt>> {
        let aw = bank.address_width();
        let addr = |a: u32| Expr::decimal(aw, a as i128);
        let ones32 = Expr::konst(32, u32::MAX as i128);
        let mut reset = Vec::new();
        for (k, w) in bank.words.iter().enumerate() {
            let raw = Expr::konst(w.width, w.reset_raw as i128);
            reset.push(self.set(&format!("coef_shadow{k}"), raw.clone())?);
            reset.push(self.set(&format!("coef_active{k}"), raw)?);
        }
        reset.extend([
            self.set("coef_pending", Expr::bit(false))?,
            self.set("coef_walk_addr", addr(0))?,
            self.set("coef_walk_run", Expr::bit(false))?,
            self.set("coef_walk_word", Expr::konst(32, 0))?,
            self.set("coef_walk_feed", Expr::bit(false))?,
            self.set("coef_walk_last", Expr::bit(false))?,
            self.set("coef_crc", ones32.clone())?,
            self.set("coef_id", Expr::konst(32, bank.reset_id as i128))?,
        ]);
        if let Some(t) = self.table_layout() {
            let reset_code = Expr::decimal(t.active_width(), t.reset as i128);
            reset.push(self.set("tab_shadow_member", reset_code.clone())?);
            reset.push(self.set("member_active", reset_code)?);
        }
        Ok(reset)
    }

    /// The shadow's write address and data: the host's, or with a table its load's (never on
    /// the same clock as a host write, which a load ignores), so each shadow bit has one write
    /// data mux.
    fn bank_write_port(&mut self, bank: &BankLayout) -> Result<(SigId, SigId)> {
        if self.table_layout().is_none() {
            return Ok((self.sig("coef_addr")?, self.sig("coef_data")?));
        }
        let feed = self.named("tab_feed")?;
        let a = Expr::Mux {
            cond: boxed(feed.clone()),
            then: boxed(self.named("tab_feed_addr")?),
            otherwise: boxed(self.named("coef_addr")?),
        };
        let d = Expr::Mux {
            cond: boxed(feed),
            then: boxed(self.named("tab_word")?),
            otherwise: boxed(self.named("coef_data")?),
        };
        Ok((
            self.wire("coef_wr_addr", bank.address_width(), a)?,
            self.wire("coef_wr_data", 32, d)?,
        ))
    }

    /// Host writes: one 32-bit part of one word per clock, into the shadow set.
    fn bank_host_write(
        &self,
        bank: &BankLayout,
        (wr_addr, wr_data): (SigId, SigId),
    ) -> Result<Stmt> {
        let aw = bank.address_width();
        let addr = |a: u32| Expr::decimal(aw, a as i128);
        let parts = bank.parts();
        let mut write_arms = Vec::new();
        for (a, &(k, p)) in parts.iter().enumerate() {
            let w = &bank.words[k];
            let bits = (w.width - 32 * p).min(32);
            write_arms.push(Arm {
                label: addr(a as u32),
                body: vec![Self::assign(
                    Target {
                        sig: self.sig(&format!("coef_shadow{k}"))?,
                        lo: 32 * p,
                        len: bits,
                    },
                    self.slice(wr_data, 0, bits),
                    None,
                )],
                comment: Some(format!("{} part {p}", w.name)),
            });
        }
        // Writes above the map are ignored explicitly, not only by the case's missing arm: GHDL
        // 2.0's Verilog writer turns `when others => null` on a register write into a one-hot
        // case without a default (a latch of the last written data), which would corrupt the
        // shadow in the netlist the VHDL is verified through.
        let mut we = self.named("coef_we")?;
        if bank.addresses < 1u32 << aw {
            we = Expr::And(
                boxed(we),
                boxed(Self::cmp(
                    CmpOp::Lt,
                    false,
                    self.named("coef_addr")?,
                    addr(bank.addresses),
                )),
            );
        }
        let mut then = vec![Stmt::Case {
            on: self.full(wr_addr),
            arms: write_arms,
        }];
        if let Some(t) = self.table_layout() {
            // A load owns the shadow until its last word: host writes meanwhile are ignored.
            we = Expr::Or(
                boxed(self.named("tab_feed")?),
                boxed(Expr::And(
                    boxed(we),
                    boxed(Expr::Not(boxed(self.named("tab_loading")?))),
                )),
            );
            then.push(Stmt::If {
                cond: self.named("tab_feed")?,
                then: self.table_load_end()?,
                otherwise: vec![self.set(
                    "tab_shadow_member",
                    Expr::decimal(t.active_width(), t.host_code() as i128),
                )?],
            });
        }
        let write = Stmt::If {
            cond: we,
            then,
            otherwise: vec![],
        };
        Ok(write)
    }

    /// Apply at an accepted strobe: the shadow as it was before this edge becomes active,
    /// and the CRC walk of the new active set starts.
    fn bank_apply(&self, bank: &BankLayout) -> Result<Vec<Stmt>> {
        let aw = bank.address_width();
        let addr = |a: u32| Expr::decimal(aw, a as i128);
        let ones32 = Expr::konst(32, u32::MAX as i128);
        let mut apply = Vec::new();
        for k in 0..bank.words.len() {
            apply.push(self.set(
                &format!("coef_active{k}"),
                self.named(&format!("coef_shadow{k}"))?,
            )?);
        }
        if self.table_layout().is_some() {
            apply.push(self.set("member_active", self.named("tab_shadow_member")?)?);
        }
        apply.extend([
            self.set("coef_pending", Expr::bit(false))?,
            self.set("coef_walk_addr", addr(0))?,
            self.set("coef_walk_run", Expr::bit(true))?,
            self.set("coef_walk_feed", Expr::bit(false))?,
            self.set("coef_walk_last", Expr::bit(false))?,
            self.set("coef_crc", ones32)?,
        ]);
        Ok(apply)
    }

    /// Between strobes: note a commit, and walk the active set one address per clock into
    /// the CRC, whose last value becomes coef_id.
    fn bank_walk(&self, bank: &BankLayout, crc_next: Expr) -> Result<Vec<Stmt>> {
        let aw = bank.address_width();
        let addr = |a: u32| Expr::decimal(aw, a as i128);
        let not32 = |e: Expr| Expr::Xor(boxed(e), boxed(Expr::konst(32, u32::MAX as i128)));
        let parts = bank.parts();
        let last = bank.addresses - 1;
        let walk_addr = self.named("coef_walk_addr")?;
        let at_last = Self::cmp(CmpOp::Eq, false, walk_addr.clone(), addr(last));
        let mut read_arms = Vec::new();
        for (a, &(k, p)) in parts.iter().enumerate() {
            read_arms.push(Arm {
                label: addr(a as u32),
                body: vec![self.set(
                    "coef_walk_word",
                    self.image_part(k, p, bank.words[k].width)?,
                )?],
                comment: None,
            });
        }
        let walk_run = self.named("coef_walk_run")?;
        let walk = vec![
            Stmt::If {
                cond: self.named("coef_commit")?,
                then: vec![self.set("coef_pending", Expr::bit(true))?],
                otherwise: vec![],
            },
            self.set("coef_walk_feed", walk_run.clone())?,
            self.set(
                "coef_walk_last",
                Expr::And(boxed(walk_run.clone()), boxed(at_last.clone())),
            )?,
            Stmt::If {
                cond: walk_run,
                then: vec![
                    Stmt::Case {
                        on: walk_addr.clone(),
                        arms: read_arms,
                    },
                    Stmt::If {
                        cond: at_last,
                        then: vec![self.set("coef_walk_run", Expr::bit(false))?],
                        otherwise: vec![self.set(
                            "coef_walk_addr",
                            Expr::Add(boxed(walk_addr), boxed(addr(1))),
                        )?],
                    },
                ],
                otherwise: vec![],
            },
            Stmt::If {
                cond: self.named("coef_walk_feed")?,
                then: vec![
                    self.set("coef_crc", crc_next.clone())?,
                    Stmt::If {
                        cond: self.named("coef_walk_last")?,
                        then: vec![self.set("coef_id", not32(crc_next))?],
                        otherwise: vec![],
                    },
                ],
                otherwise: vec![],
            },
        ];
        Ok(walk)
    }
}
