//! The lowering of the on-chip coefficient table: the block RAM of every member's image, the load walk that copies one into the bank's shadow, and the member registers.
//!
//! A load (`member_load`, or the selector with `auto_tune`) walks the member's image from its
//! base: one synchronous ROM read per enabled clock, each word written into its shadow part one
//! clock later, and the last write sets `coef_pending`, so the set becomes active at the next
//! accepted strobe exactly as a host commit does. While a load runs (`tab_loading`), host
//! writes are ignored and no set is applied, so no sample sees a shadow half loaded. A new
//! load restarts the walk.

use super::{boxed, Lowering, RegGroup};
use crate::error::Result;
use crate::rtl::{Arm, CmpOp, Decl, Expr, Item, Process, ProcessKind, Rom, Stmt};
use crate::table::TableLayout;

impl Lowering<'_> {
    pub(super) fn table_layout(&self) -> Option<&TableLayout> {
        self.ir.table.as_ref()
    }

    /// The table's registers and its ROM (nothing without a table).
    pub(super) fn declare_table(&mut self) -> Result<()> {
        let (Some(t), Some(bank)) = (self.table_layout().cloned(), self.ir.bank.clone()) else {
            return Ok(());
        };
        self.section(
            RegGroup::Coefficients,
            "---- coefficient table: the load walk from the block RAM into the shadow",
        );
        let aw = bank.address_width();
        self.reg("tab_run", 1, "a load is reading the table")?;
        self.reg("tab_addr", aw, "host address the load reads next")?;
        self.reg(
            "tab_rom_addr",
            t.rom_address_width(),
            "ROM address the load reads next",
        )?;
        self.reg(
            "tab_member",
            t.select_width(),
            "member last loaded (or loading)",
        )?;
        self.reg("tab_word", 32, "ROM word read on the clock before")?;
        self.reg(
            "tab_feed",
            1,
            "tab_word is written into the shadow on this clock",
        )?;
        self.reg("tab_feed_addr", aw, "host address of tab_word")?;
        self.reg("tab_feed_last", 1, "tab_word is the member's last word")?;
        self.reg(
            "tab_shadow_member",
            t.active_width(),
            "member the shadow holds (the member count: host-written)",
        )?;
        let notes = (0..t.words.len())
            .map(
                |a| match t.members.iter().rposition(|m| m.base as usize <= a) {
                    Some(k) if a < t.members.len() * t.addresses as usize => {
                        let m = &t.members[k];
                        format!("member {k} ({}) word {}", m.label, a as u32 - m.base)
                    }
                    _ => "unused".into(),
                },
            )
            .collect();
        let rom = self.roms.len();
        self.roms.push(Rom {
            name: crate::names::internal("coef_table")?,
            columns: vec![32],
            rows: t.words.iter().map(|&w| vec![w as i128]).collect(),
            notes,
        });
        self.decls.push(Decl::Rom(rom));
        let loading = Expr::Or(
            boxed(self.named("tab_run")?),
            boxed(self.named("tab_feed")?),
        );
        self.wire("tab_loading", 1, loading)?;
        Ok(())
    }

    /// The statements of the clock that writes a load's last word: the set is committed.
    pub(super) fn table_load_end(&self) -> Result<Vec<Stmt>> {
        Ok(vec![Stmt::If {
            cond: self.named("tab_feed_last")?,
            then: vec![
                self.set("coef_pending", Expr::bit(true))?,
                self.set(
                    "tab_shadow_member",
                    self.member_code(self.named("tab_member")?),
                )?,
            ],
            otherwise: vec![],
        }])
    }

    /// A member index (select width) as a `member_active` code (active width).
    pub(super) fn member_code(&self, member: Expr) -> Expr {
        let pad = self
            .table_layout()
            .map_or(0, |t| t.active_width() - t.select_width());
        if pad == 0 {
            member
        } else {
            Expr::Concat(vec![Expr::konst(pad, 0), member])
        }
    }

    /// The statements that start a load of member `member` (an expression of select width).
    fn start_load(&self, member: Expr, t: &TableLayout) -> Result<Vec<Stmt>> {
        let sw = t.select_width();
        let rw = t.rom_address_width();
        let aw = self.ir.bank.as_ref().map_or(1, |b| b.address_width());
        let arms = t
            .members
            .iter()
            .enumerate()
            .map(|(k, m)| {
                Ok(Arm {
                    label: Expr::decimal(sw, k as i128),
                    body: vec![self.set("tab_rom_addr", Expr::decimal(rw, m.base as i128))?],
                    comment: None,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(vec![
            self.set("tab_run", Expr::bit(true))?,
            self.set("tab_addr", Expr::decimal(aw, 0))?,
            self.set("tab_member", member.clone())?,
            self.set("tab_feed", Expr::bit(false))?,
            Stmt::Case { on: member, arms },
        ])
    }

    /// The table's clocked processes: the ROM read and the load walk (nothing without a table).
    pub(super) fn table(&mut self) -> Result<()> {
        let (Some(t), Some(bank)) = (self.table_layout().cloned(), self.ir.bank.clone()) else {
            return Ok(());
        };
        let aw = bank.address_width();
        let rw = t.rom_address_width();
        let sw = t.select_width();
        self.body.push(Item::Blank);
        self.comment(
            "---- coefficient table: a load walks one member's image from the block RAM into",
        );
        self.comment(
            "     the shadow (one word per enabled clock) and sets coef_pending at its end",
        );
        let rom = self.roms.len() - 1;
        self.body.push(Self::clocked_when(
            self.named("ce")?,
            vec![Stmt::Read {
                rom,
                addr: self.named("tab_rom_addr")?,
                targets: vec![self.target(self.sig("tab_word")?)],
            }],
        ));
        let run = self.named("tab_run")?;
        let addr = self.named("tab_addr")?;
        let last = Self::cmp(
            CmpOp::Eq,
            false,
            addr.clone(),
            Expr::decimal(aw, (bank.addresses - 1) as i128),
        );
        let mut enabled = vec![
            self.set("tab_feed", run.clone())?,
            self.set("tab_feed_addr", addr.clone())?,
            self.set(
                "tab_feed_last",
                Expr::And(boxed(run.clone()), boxed(last.clone())),
            )?,
            Stmt::If {
                cond: run,
                then: vec![
                    Stmt::If {
                        cond: last,
                        then: vec![self.set("tab_run", Expr::bit(false))?],
                        otherwise: vec![self.set(
                            "tab_addr",
                            Expr::Add(boxed(addr), boxed(Expr::decimal(aw, 1))),
                        )?],
                    },
                    self.set(
                        "tab_rom_addr",
                        Expr::Add(
                            boxed(self.named("tab_rom_addr")?),
                            boxed(Expr::decimal(rw, 1)),
                        ),
                    )?,
                ],
                otherwise: vec![],
            },
        ];
        let select = self.named("member_select")?;
        let valid = if t.members.len() < 1usize << sw {
            Self::cmp(
                CmpOp::Lt,
                false,
                select.clone(),
                Expr::decimal(sw, t.members.len() as i128),
            )
        } else {
            Expr::bit(true)
        };
        let mut auto = vec![];
        if t.tuning.is_some() {
            let choice = self.named("sel_active")?;
            let wants = Expr::And(
                boxed(Expr::And(
                    boxed(self.named("auto_tune")?),
                    boxed(Expr::Not(boxed(self.named("tab_loading")?))),
                )),
                boxed(Self::cmp(
                    CmpOp::Ne,
                    false,
                    choice.clone(),
                    self.named("tab_member")?,
                )),
            );
            auto.push(Stmt::If {
                cond: wants,
                then: self.start_load(choice, &t)?,
                otherwise: vec![],
            });
        }
        enabled.push(Stmt::If {
            cond: self.named("member_load")?,
            then: vec![Stmt::If {
                cond: valid,
                then: self.start_load(select, &t)?,
                otherwise: vec![self.set("member_invalid", Expr::bit(true))?],
            }],
            otherwise: auto,
        });
        let reset = vec![
            self.set("tab_run", Expr::bit(false))?,
            self.set("tab_addr", Expr::decimal(aw, 0))?,
            self.set("tab_rom_addr", Expr::decimal(rw, 0))?,
            self.set("tab_member", Expr::decimal(sw, t.reset as i128))?,
            self.set("tab_feed", Expr::bit(false))?,
            self.set("tab_feed_addr", Expr::decimal(aw, 0))?,
            self.set("tab_feed_last", Expr::bit(false))?,
            self.set("member_invalid", Expr::bit(false))?,
        ];
        self.body.push(Item::Process(Process {
            kind: ProcessKind::Clocked,
            body: vec![Stmt::If {
                cond: self.named("rst")?,
                then: reset,
                otherwise: vec![Stmt::If {
                    cond: self.named("ce")?,
                    then: enabled,
                    otherwise: vec![],
                }],
            }],
        }));
        Ok(())
    }
}
