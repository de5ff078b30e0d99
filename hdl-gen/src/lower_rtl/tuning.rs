//! The lowering of the self-tuning estimator and selector: the tap of the exosystem estimate, the two-section prefilter, the zero-crossing counter and its ring, and the member selector with hysteresis and settling time.
//!
//! Everything steps once per accepted strobe (`ce && sample && !busy`), reading the state
//! registers before the edge: `st_xhat<n>` then holds the observer's exosystem estimate
//! after the previous sample. The arithmetic is the `fixed_model::tuning` state machines'
//! (adds, compares, shifts, constant tables; no divider, no multiplier): the estimate is the
//! sample count of the last `half_periods` half periods, and member selection compares that
//! count against constants, `sum <= -key(g)` standing for "at least g Hz".
//!
//! The step is pipelined over the clocks after the strobe, one registered stage per enabled
//! edge (`tun_stage<k>` marks the k-th edge after it), because the whole chain in one clock
//! misses 40 MHz: the strobe's edge runs the first prefilter section, then the second, the
//! zero-crossing counter (`frequency_estimate`), the nearest member with the hysteresis
//! compares, and the settling count (`sel_active`). The sample is busy for far more clocks
//! than that, so the stages of two strobes never overlap (checked here); the timing is
//! `fixed_model::table`'s `ESTIMATE_EDGES` and `SELECT_EDGES`.

use super::{boxed, Lowering, RegGroup};
use crate::error::Result;
use crate::rtl::{CmpOp, Expr, Item, Process, ProcessKind, SigId, Stmt};
use avc_plan::table::{TuningPlan, TAP_BITS};

/// Bits of a prefilter section's register (|s| <= (2^17 + 1) 2^3 needs 22; one to spare).
const SECTION_BITS: u32 = 23;
/// The prefilter's shift (a time constant of 8 samples) and sections.
const PREFILTER_SHIFT: u32 = 3;
const SECTIONS: usize = 2;
/// The stage after the strobe's edge whose edge writes `frequency_estimate`: the counter, on
/// the edge after the last prefilter section (the strobe's edge runs the first).
pub(crate) const ESTIMATE_EDGES: usize = SECTIONS;
/// Registered stages after the strobe's edge: the later sections, the counter, the nearest
/// member, the settling count.
const STAGES: usize = ESTIMATE_EDGES + 2;
/// The stage whose edge writes `sel_active` (the load logic reads it on the next edge).
pub(crate) const SELECT_EDGES: usize = STAGES;
/// Bits of a half-period count (saturates at 255) and of `sum`.
const COUNT_BITS: u32 = 8;
const SUM_BITS: u32 = 12;

impl Lowering<'_> {
    fn tuning_plan(&self) -> Option<&TuningPlan> {
        self.ir.table.as_ref().and_then(|t| t.tuning.as_ref())
    }

    /// Bits of the settling counter: enough to hold `settle_samples`. The register never holds
    /// more than `settle_samples - 1` (it restarts when `sel_held1` reaches it), so `held + 1`
    /// cannot wrap, and the model's 16-bit saturation is never reached: the same values.
    fn held_bits(&self) -> u32 {
        self.tuning_plan()
            .map_or(16, |t| 32 - t.settle_samples.max(1).leading_zeros())
    }

    /// `e` (signed, `from` bits) sign-extended to `to` bits.
    fn sext(&self, e: Expr, from: u32, to: u32) -> Expr {
        if to == from {
            return e;
        }
        let top = match &e {
            Expr::Ref { sig, lo, .. } => self.slice(*sig, lo + from - 1, 1),
            _ => unreachable!("sext reads signal slices only"),
        };
        Expr::Concat(vec![Self::fill(to - from, top), e])
    }

    /// A wire of `width` bits holding the signed `e` saturated to +-(2^(to-1) - 1) in `to` bits.
    fn saturate(&mut self, name: &str, s: SigId, to: u32) -> Result<SigId> {
        let w = self.width_of(s);
        let lim = (1i128 << (to - 1)) - 1;
        let v = self.full(s);
        if w <= to {
            let e = self.sext(v, w, to);
            return self.wire(name, to, e);
        }
        let hi = Self::cmp(CmpOp::Gt, true, v.clone(), Expr::konst(w, lim));
        let lo = Self::cmp(CmpOp::Lt, true, v.clone(), Expr::konst(w, -lim));
        let e = Expr::Mux {
            cond: boxed(hi),
            then: boxed(Expr::konst(to, lim)),
            otherwise: boxed(Expr::Mux {
                cond: boxed(lo),
                then: boxed(Expr::konst(to, -lim)),
                otherwise: boxed(self.slice(s, 0, to)),
            }),
        };
        self.wire(name, to, e)
    }

    /// The estimator's and selector's registers (nothing without self-tuning).
    pub(super) fn declare_tuning(&mut self) -> Result<()> {
        let Some(t) = self.tuning_plan().cloned() else {
            return Ok(());
        };
        let sw = self.ir.table.as_ref().map_or(1, |t| t.select_width());
        self.section(
            RegGroup::Tuning,
            "---- self-tuning: prefilter, zero-crossing counter, member selector",
        );
        for k in 0..SECTIONS {
            self.reg(&format!("est_s{k}"), SECTION_BITS, "prefilter section")?;
        }
        self.reg("zc_high", 1, "Schmitt comparator: above +schmitt last")?;
        self.reg(
            "zc_since",
            COUNT_BITS,
            "samples since the last crossing (saturating)",
        )?;
        for k in 0..t.half_periods {
            self.reg(&format!("zc_ring{k}"), COUNT_BITS, "half-period length")?;
        }
        self.reg("zc_at", 3, "ring slot the next half period goes to")?;
        self.reg(
            "zc_seen",
            4,
            "half periods since the estimate restarted (saturating)",
        )?;
        self.reg("zc_sum", SUM_BITS, "samples of the ring's half periods")?;
        self.reg("sel_nearest", sw, "member nearest the estimate (stage 3)")?;
        self.reg(
            "sel_up_ok",
            1,
            "estimate past the hysteresis above sel_active (stage 3)",
        )?;
        self.reg(
            "sel_down_ok",
            1,
            "estimate past the hysteresis below sel_active (stage 3)",
        )?;
        self.reg("sel_active", sw, "member the selector picks")?;
        self.reg("sel_pending", sw, "member the estimate has been nearer to")?;
        let held_bits = self.held_bits();
        self.reg(
            "sel_held",
            held_bits,
            "samples sel_pending has been the target",
        )?;
        for k in 1..=STAGES {
            self.reg(
                &format!("tun_stage{k}"),
                1,
                "the estimator's stage: this many enabled edges after the strobe",
            )?;
        }
        Ok(())
    }

    /// A constant table indexed by `index` (`width` bits): `values[k]` at k, 0 elsewhere.
    fn const_table(&self, index: &Expr, iw: u32, values: &[i128], width: u32) -> Expr {
        values
            .iter()
            .enumerate()
            .rev()
            .fold(Expr::konst(width, 0), |acc, (k, &v)| Expr::Mux {
                cond: boxed(Self::cmp(
                    CmpOp::Eq,
                    false,
                    index.clone(),
                    Expr::decimal(iw, k as i128),
                )),
                then: boxed(Expr::decimal(width, v)),
                otherwise: boxed(acc),
            })
    }

    /// `reg[SECTION_BITS-1:PREFILTER_SHIFT]` of a prefilter section, saturated to 18 bits.
    fn section_output(&mut self, k: usize) -> Result<SigId> {
        let s = self.sig(&format!("est_s{k}"))?;
        let out = self.wire(
            &format!("est_s{k}_out"),
            SECTION_BITS - PREFILTER_SHIFT,
            self.slice(s, PREFILTER_SHIFT, SECTION_BITS - PREFILTER_SHIFT),
        )?;
        self.saturate(&format!("est_f{k}"), out, TAP_BITS)
    }

    /// The next value of prefilter section `k` on input `x`: `s + x - (s >> 3)`.
    fn section_next(&mut self, k: usize, x: SigId) -> Result<SigId> {
        let s = self.sig(&format!("est_s{k}"))?;
        let next = Expr::Sub(
            boxed(Expr::Add(
                boxed(self.full(s)),
                boxed(self.sext(self.full(x), TAP_BITS, SECTION_BITS)),
            )),
            boxed(self.sext(
                self.slice(s, PREFILTER_SHIFT, SECTION_BITS - PREFILTER_SHIFT),
                SECTION_BITS - PREFILTER_SHIFT,
                SECTION_BITS,
            )),
        );
        self.wire(&format!("est_s{k}_next"), SECTION_BITS, next)
    }

    /// The estimator and selector process (nothing without self-tuning).
    pub(super) fn tuning(&mut self) -> Result<()> {
        let Some(t) = self.tuning_plan().cloned() else {
            return Ok(());
        };
        let busy = self.ir.schedule.clocks_per_sample();
        if (busy as usize) <= STAGES {
            return Err(crate::error::HdlError::Ir(format!(
                "the self-tuning stages take {} clocks after the strobe, the sample only {busy}",
                STAGES
            )));
        }
        let n = self.ir.interface.xhat.len() - 2;
        let sw = self.ir.table.as_ref().map_or(1, |t| t.select_width());
        self.body.push(Item::Blank);
        self.comment(
            "---- self-tuning: one step per accepted strobe, from st_xhat before the edge, in stages",
        );
        // The tap: xhat[n] >> shift, saturated to 18 bits.
        let xs = self.sig(&format!("st_xhat{n}"))?;
        let xw = self.width_of(xs);
        let shifted = self.wire(
            "est_shifted",
            xw - t.shift.min(xw - 1),
            self.slice(xs, t.shift.min(xw - 1), xw - t.shift.min(xw - 1)),
        )?;
        let tap = self.saturate("est_tap", shifted, TAP_BITS)?;
        // Prefilter: s <- s + x - (s >> 3), one section per stage; a section's output is its
        // register's s >> 3, saturated to 18 bits.
        let s0_next = self.section_next(0, tap)?;
        let f0 = self.section_output(0)?;
        let s1_next = self.section_next(1, f0)?;
        let f1 = self.section_output(1)?;
        let counter = self.zero_crossing(&t, f1)?;
        let (nearest, settle) = self.selector(&t, sw)?;
        let stage = |l: &Self, k: usize| l.named(&format!("tun_stage{k}"));
        let accepted = Expr::And(
            boxed(self.named("sample")?),
            boxed(Expr::Not(boxed(self.named("busy")?))),
        );
        let mut writes = vec![self.set("tun_stage1", accepted.clone())?];
        for k in 2..=STAGES {
            writes.push(self.set(&format!("tun_stage{k}"), stage(self, k - 1)?)?);
        }
        let steps = [
            (accepted, vec![self.set("est_s0", self.full(s0_next))?]),
            (
                stage(self, 1)?,
                vec![self.set("est_s1", self.full(s1_next))?],
            ),
            (stage(self, ESTIMATE_EDGES)?, counter),
            (stage(self, SELECT_EDGES - 1)?, nearest),
            (stage(self, SELECT_EDGES)?, settle),
        ];
        for (cond, then) in steps {
            writes.push(Stmt::If {
                cond,
                then,
                otherwise: vec![],
            });
        }
        let mut reset = Vec::new();
        for k in 0..SECTIONS {
            reset.push(self.set(&format!("est_s{k}"), Expr::konst(SECTION_BITS, 0))?);
        }
        reset.push(self.set("zc_high", Expr::bit(false))?);
        reset.push(self.set("zc_since", Expr::decimal(COUNT_BITS, 0))?);
        for k in 0..t.half_periods {
            reset.push(self.set(&format!("zc_ring{k}"), Expr::decimal(COUNT_BITS, 0))?);
        }
        let reset_member = self.ir.table.as_ref().map_or(0, |t| t.reset) as i128;
        reset.extend([
            self.set("zc_at", Expr::decimal(3, 0))?,
            self.set("zc_seen", Expr::decimal(4, 0))?,
            self.set("zc_sum", Expr::decimal(SUM_BITS, 0))?,
            self.set("sel_nearest", Expr::decimal(sw, reset_member))?,
            self.set("sel_up_ok", Expr::bit(false))?,
            self.set("sel_down_ok", Expr::bit(false))?,
            self.set("sel_active", Expr::decimal(sw, reset_member))?,
            self.set("sel_pending", Expr::decimal(sw, reset_member))?,
            self.set("sel_held", Expr::decimal(self.held_bits(), 0))?,
            self.set(
                "frequency_estimate",
                Expr::decimal(crate::interface::ESTIMATE_WIDTH, 0),
            )?,
        ]);
        for k in 1..=STAGES {
            reset.push(self.set(&format!("tun_stage{k}"), Expr::bit(false))?);
        }
        self.body.push(Item::Process(Process {
            kind: ProcessKind::Clocked,
            body: vec![Stmt::If {
                cond: self.named("rst")?,
                then: reset,
                otherwise: vec![Stmt::If {
                    cond: self.named("ce")?,
                    then: writes,
                    otherwise: vec![],
                }],
            }],
        }));
        Ok(())
    }

    /// The zero-crossing counter's writes (stage 2), on the prefilter's output `x`.
    fn zero_crossing(&mut self, t: &TuningPlan, x: SigId) -> Result<Vec<Stmt>> {
        let h = t.half_periods;
        let since = self.named("zc_since")?;
        let full = Expr::decimal(COUNT_BITS, 255);
        let at_full = Self::cmp(CmpOp::Eq, false, since.clone(), full.clone());
        let since1 = self.wire(
            "zc_since1",
            COUNT_BITS,
            Expr::Mux {
                cond: boxed(at_full),
                then: boxed(full.clone()),
                otherwise: boxed(Expr::Add(boxed(since), boxed(Expr::decimal(COUNT_BITS, 1)))),
            },
        )?;
        let schmitt = t.schmitt as i128;
        let xv = self.full(x);
        let crossed = Expr::Mux {
            cond: boxed(self.named("zc_high")?),
            then: boxed(Self::cmp(
                CmpOp::Lt,
                true,
                xv.clone(),
                Expr::konst(TAP_BITS, -schmitt),
            )),
            otherwise: boxed(Self::cmp(
                CmpOp::Gt,
                true,
                xv,
                Expr::konst(TAP_BITS, schmitt),
            )),
        };
        let crossed = self.wire("zc_crossed", 1, crossed)?;
        let at = self.named("zc_at")?;
        let ring: Vec<Expr> = (0..h)
            .map(|k| self.named(&format!("zc_ring{k}")))
            .collect::<Result<_>>()?;
        let ring_at = (0..h as usize)
            .rev()
            .fold(Expr::decimal(COUNT_BITS, 0), |acc, k| Expr::Mux {
                cond: boxed(Self::cmp(
                    CmpOp::Eq,
                    false,
                    at.clone(),
                    Expr::decimal(3, k as i128),
                )),
                then: boxed(ring[k].clone()),
                otherwise: boxed(acc),
            });
        let ring_at = self.wire("zc_ring_at", COUNT_BITS, ring_at)?;
        let z = |e: Expr| Expr::Concat(vec![Expr::konst(SUM_BITS - COUNT_BITS, 0), e]);
        let seen = self.named("zc_seen")?;
        let seen_any = Self::cmp(CmpOp::Ne, false, seen.clone(), Expr::decimal(4, 0));
        let ends = self.wire(
            "zc_ends",
            1,
            Expr::And(boxed(self.full(crossed)), boxed(seen_any)),
        )?;
        let sum_c = Expr::Add(
            boxed(Expr::Sub(
                boxed(self.named("zc_sum")?),
                boxed(z(self.full(ring_at))),
            )),
            boxed(z(self.full(since1))),
        );
        let sum_next = self.wire(
            "zc_sum_next",
            SUM_BITS,
            Expr::Mux {
                cond: boxed(self.full(ends)),
                then: boxed(sum_c),
                otherwise: boxed(self.named("zc_sum")?),
            },
        )?;
        let seen_max = Expr::decimal(4, (h + 1) as i128);
        let seen_inc = Expr::Mux {
            cond: boxed(Self::cmp(CmpOp::Eq, false, seen.clone(), seen_max.clone())),
            then: boxed(seen_max),
            otherwise: boxed(Expr::Add(boxed(seen.clone()), boxed(Expr::decimal(4, 1)))),
        };
        let since1_full = Self::cmp(CmpOp::Eq, false, self.full(since1), full);
        let seen_next = Expr::Mux {
            cond: boxed(self.full(crossed)),
            then: boxed(seen_inc),
            otherwise: boxed(Expr::Mux {
                cond: boxed(since1_full),
                then: boxed(Expr::decimal(4, 0)),
                otherwise: boxed(seen),
            }),
        };
        let seen_next = self.wire("zc_seen_next", 4, seen_next)?;
        self.wire(
            "zc_valid",
            1,
            Self::cmp(
                CmpOp::Gt,
                false,
                self.full(seen_next),
                Expr::decimal(4, h as i128),
            ),
        )?;
        let at_next = Expr::Mux {
            cond: boxed(Self::cmp(
                CmpOp::Eq,
                false,
                at.clone(),
                Expr::decimal(3, (h - 1) as i128),
            )),
            then: boxed(Expr::decimal(3, 0)),
            otherwise: boxed(Expr::Add(boxed(at.clone()), boxed(Expr::decimal(3, 1)))),
        };
        let ring_writes = (0..h)
            .map(|k| {
                Ok(Stmt::If {
                    cond: Self::cmp(CmpOp::Eq, false, at.clone(), Expr::decimal(3, k as i128)),
                    then: vec![self.set(&format!("zc_ring{k}"), self.full(since1))?],
                    otherwise: vec![],
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut on_end = ring_writes;
        on_end.push(self.set("zc_at", at_next)?);
        let estimate = Expr::Mux {
            cond: boxed(self.named("zc_valid")?),
            then: boxed(self.slice(sum_next, 0, crate::interface::ESTIMATE_WIDTH)),
            otherwise: boxed(Expr::decimal(crate::interface::ESTIMATE_WIDTH, 0)),
        };
        Ok(vec![
            self.set("zc_sum", self.full(sum_next))?,
            self.set("zc_seen", self.full(seen_next))?,
            self.set("frequency_estimate", estimate)?,
            Stmt::If {
                cond: self.full(ends),
                then: on_end,
                otherwise: vec![],
            },
            Stmt::If {
                cond: self.full(crossed),
                then: vec![
                    self.set("zc_high", Expr::Not(boxed(self.named("zc_high")?)))?,
                    self.set("zc_since", Expr::decimal(COUNT_BITS, 0))?,
                ],
                otherwise: vec![self.set("zc_since", self.full(since1))?],
            },
        ])
    }

    /// `terms` (each `width` bits) summed as a balanced tree: its depth, not its count, sets
    /// the path.
    fn sum_tree(mut terms: Vec<Expr>, width: u32) -> Expr {
        while terms.len() > 1 {
            let mut next = Vec::with_capacity(terms.len().div_ceil(2));
            let mut it = terms.into_iter();
            while let Some(a) = it.next() {
                next.push(match it.next() {
                    Some(b) => Expr::Add(boxed(a), boxed(b)),
                    None => a,
                });
            }
            terms = next;
        }
        terms.pop().unwrap_or_else(|| Expr::decimal(width, 0))
    }

    /// The selector's writes: stage 3's (the nearest member and the hysteresis compares, from
    /// `zc_sum` as the counter left it) and stage 4's (the settling count and `sel_active`).
    fn selector(&mut self, t: &TuningPlan, sw: u32) -> Result<(Vec<Stmt>, Vec<Stmt>)> {
        let sum = self.named("zc_sum")?;
        let le = |lim: Expr| Self::cmp(CmpOp::Le, false, sum.clone(), lim);
        let cw = sw.max(1) + u32::from(sw == 1);
        let count = |e: Expr| Expr::Concat(vec![Expr::konst(cw - 1, 0), e]);
        let terms = t
            .boundary
            .iter()
            .map(|&b| count(le(Expr::decimal(SUM_BITS, -(b as i128)))))
            .collect();
        let nearest_w = self.wire("sel_nearest_wide", cw, Self::sum_tree(terms, cw))?;
        let active = self.named("sel_active")?;
        let ups: Vec<i128> = t.up.iter().map(|&u| -(u as i128)).collect();
        let downs: Vec<i128> = std::iter::once(0)
            .chain(t.down.iter().map(|&d| -(d as i128)))
            .collect();
        let up_lim = self.const_table(&active, sw, &ups, SUM_BITS);
        let down_lim = self.const_table(&active, sw, &downs, SUM_BITS);
        let up_lim = self.wire("sel_up_limit", SUM_BITS, up_lim)?;
        let down_lim = self.wire("sel_down_limit", SUM_BITS, down_lim)?;
        let nearest_writes = vec![
            self.set("sel_nearest", self.slice(nearest_w, 0, sw))?,
            self.set("sel_up_ok", le(self.full(up_lim)))?,
            self.set(
                "sel_down_ok",
                Self::cmp(CmpOp::Gt, false, sum.clone(), self.full(down_lim)),
            )?,
        ];
        // zc_seen as the counter left it: the estimate is valid
        let valid = Self::cmp(
            CmpOp::Gt,
            false,
            self.named("zc_seen")?,
            Expr::decimal(4, t.half_periods as i128),
        );
        let nv = self.named("sel_nearest")?;
        let past = Expr::Or(
            boxed(Expr::And(
                boxed(Self::cmp(CmpOp::Gt, false, nv.clone(), active.clone())),
                boxed(self.named("sel_up_ok")?),
            )),
            boxed(Expr::And(
                boxed(Self::cmp(CmpOp::Lt, false, nv.clone(), active.clone())),
                boxed(self.named("sel_down_ok")?),
            )),
        );
        let target = Expr::Mux {
            cond: boxed(Expr::And(boxed(valid), boxed(past))),
            then: boxed(nv),
            otherwise: boxed(active.clone()),
        };
        let target = self.wire("sel_target", sw, target)?;
        let tv = self.full(target);
        let stays = Self::cmp(CmpOp::Eq, false, tv.clone(), active.clone());
        let same = Self::cmp(CmpOp::Eq, false, tv.clone(), self.named("sel_pending")?);
        let hb = self.held_bits();
        let held = self.named("sel_held")?;
        // no saturation: `held` < settle_samples <= 2^hb - 1 (see `held_bits`)
        let held_inc = Expr::Add(boxed(held), boxed(Expr::decimal(hb, 1)));
        let held1 = Expr::Mux {
            cond: boxed(stays.clone()),
            then: boxed(Expr::decimal(hb, 0)),
            otherwise: boxed(Expr::Mux {
                cond: boxed(same),
                then: boxed(held_inc),
                otherwise: boxed(Expr::decimal(hb, 1)),
            }),
        };
        let held1 = self.wire("sel_held1", hb, held1)?;
        let pending1 = Expr::Mux {
            cond: boxed(stays),
            then: boxed(active),
            otherwise: boxed(tv),
        };
        let pending1 = self.wire("sel_pending1", sw, pending1)?;
        let switch = Self::cmp(
            CmpOp::Ge,
            false,
            self.full(held1),
            Expr::decimal(hb, t.settle_samples as i128),
        );
        let settle_writes = vec![
            self.set("sel_pending", self.full(pending1))?,
            Stmt::If {
                cond: switch,
                then: vec![
                    self.set("sel_active", self.full(pending1))?,
                    self.set("sel_held", Expr::decimal(hb, 0))?,
                ],
                otherwise: vec![self.set("sel_held", self.full(held1))?],
            },
        ];
        Ok((nearest_writes, settle_writes))
    }
}
