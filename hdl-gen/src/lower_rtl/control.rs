//! The control part of the lowering: state and latch registers, the strobe/busy/commit machine and reset.

use super::{boxed, Lowering, RegGroup};
use crate::error::{HdlError, Result};
use crate::ir::Sink;
use crate::rtl::{CmpOp, Expr, Item, Process, ProcessKind, Stmt, Target};

impl Lowering<'_> {
    pub(super) fn sink_target(&self, sink: Sink) -> Result<Target> {
        let one = |name: &str, c: usize| -> Result<Target> {
            Ok(Target {
                sig: self.sig(name)?,
                lo: c as u32,
                len: 1,
            })
        };
        Ok(match sink {
            Sink::Xhat(i) => self.target(self.sig(&format!("st_xhat{i}"))?),
            Sink::Phi1 => self.target(self.sig("st_phi1")?),
            Sink::Phi2 => self.target(self.sig("st_phi2")?),
            Sink::InSiPending => self.target(self.sig("st_in_si")?),
            Sink::DacPending(c) => self.target(self.sig(&format!("st_dac{c}"))?),
            Sink::HSaturated(c) => one("st_h_saturated", c)?,
            Sink::FSaturated(c) => one("st_f_saturated", c)?,
            Sink::StateClamp => {
                return Err(HdlError::Ir(
                    "the state clamp bit has no state register".into(),
                ))
            }
        })
    }

    /// `name <= value` for a whole signal.
    pub(super) fn set(&self, name: &str, value: Expr) -> Result<Stmt> {
        Ok(Self::assign(self.target(self.sig(name)?), value, None))
    }

    /// The control process: reset, the strobe that takes a sample in, the steps, and the
    /// commit of the new state at the last step.
    pub(super) fn control(&mut self) -> Result<()> {
        let u_next = self.u_applied_next()?;
        let (commit, in_place) = self.commit_writes()?;
        let strobe = self.strobe_writes(&u_next)?;
        let reset = self.reset_writes()?;
        let ir = self.ir;
        let step = self.named("step")?;
        let busy = self.named("busy")?;
        let sample = self.named("sample")?;
        let overrun = Self::assign(
            self.target(self.sig("overrun")?),
            Expr::bit(true),
            Some("strobe while busy: ignored".into()),
        );
        let running = Stmt::If {
            cond: busy.clone(),
            then: in_place
                .into_iter()
                .chain([Stmt::If {
                    cond: Self::cmp(
                        CmpOp::Eq,
                        false,
                        step.clone(),
                        self.step_const(ir.schedule.length),
                    ),
                    then: commit,
                    otherwise: vec![
                        self.set("step", Expr::Add(boxed(step), boxed(self.step_const(1))))?
                    ],
                }])
                .collect(),
            otherwise: vec![],
        };
        let enabled = vec![
            self.set("dac_valid", Expr::bit(false))?,
            Stmt::If {
                cond: Expr::And(boxed(sample.clone()), boxed(Expr::Not(boxed(busy)))),
                then: strobe,
                otherwise: vec![Stmt::If {
                    cond: sample,
                    then: vec![overrun],
                    otherwise: vec![],
                }],
            },
            running,
        ];
        self.body.push(Item::Blank);
        self.comment("---- control: strobe, step counter, commit of the new state");
        self.body.push(Item::Process(Process {
            kind: ProcessKind::Clocked,
            body: vec![self.reset_else_enabled(reset, enabled)?],
        }));
        Ok(())
    }

    /// `if rst then reset elsif ce then enabled`: the body of a clocked process with reset.
    pub(super) fn reset_else_enabled(&self, reset: Vec<Stmt>, enabled: Vec<Stmt>) -> Result<Stmt> {
        Ok(Stmt::If {
            cond: self.named("rst")?,
            then: reset,
            otherwise: vec![Stmt::If {
                cond: self.named("ce")?,
                then: enabled,
                otherwise: vec![],
            }],
        })
    }

    /// u_applied = dac - offset for the DAC code presented at the strobe, per channel.
    fn u_applied_next(&mut self) -> Result<Vec<Expr>> {
        let i = &self.ir.interface;
        let (dw, uw) = (i.dac_width, i.u_applied.width);
        self.body.push(Item::Blank);
        self.comment("---- u_applied = dac - offset for the DAC code presented at the strobe");
        let wc = uw.max(dw + 1);
        let mut u_next = Vec::new();
        for c in 0..i.m {
            let st = self.sig(&format!("st_dac{c}"))?;
            let ext = Expr::Concat(vec![
                Self::fill(wc - dw, self.slice(st, dw - 1, 1)),
                self.full(st),
            ]);
            let e = Expr::Sub(
                boxed(ext),
                boxed(Expr::konst(wc, i.dac_offset_code as i128)),
            );
            let w = self.wire(&format!("u_applied_next{c}"), wc, e)?;
            u_next.push(self.slice(w, 0, uw));
        }
        Ok(u_next)
    }

    /// The commit at the last step (busy off, every new state value into its register), and
    /// the writes of the state values already in their state registers (written when ready).
    fn commit_writes(&self) -> Result<(Vec<Stmt>, Vec<Stmt>)> {
        let ir = self.ir;
        let mut commit = vec![self.set("busy", Expr::bit(false))?];
        let mut in_place = Vec::new();
        for &(sink, v) in &ir.graph.sinks {
            if ir.schedule.in_state[v] == Some(sink) {
                let value = self.out_expr[v]
                    .clone()
                    .ok_or_else(|| HdlError::Ir("a state value without logic".into()))?;
                in_place.push(Stmt::If {
                    cond: Self::cmp(
                        CmpOp::Eq,
                        false,
                        self.named("step")?,
                        self.step_const(ir.schedule.ready[v] - 1),
                    ),
                    then: vec![Self::assign(
                        self.sink_target(sink)?,
                        value,
                        Some(format!("{}, in place", ir.graph.nodes[v].name)),
                    )],
                    otherwise: vec![],
                });
                continue;
            }
            if sink == Sink::StateClamp {
                commit.push(self.guard_commit(self.value(v)?)?);
                continue;
            }
            commit.push(Self::assign(
                self.sink_target(sink)?,
                self.value(v)?,
                Some(ir.graph.nodes[v].name.clone()),
            ));
        }
        Ok((commit, in_place))
    }

    /// The state guard at the commit: a clamp in this sample sets the sticky `state_clamped`
    /// and counts in `state_clamps`, which stops at its largest value.
    fn guard_commit(&self, clamped: Expr) -> Result<Stmt> {
        let w = avc_plan::guard::STATE_CLAMPS_BITS;
        let count = self.named("state_clamps")?;
        let full = Expr::decimal(w, avc_plan::guard::MAX_STATE_CLAMPS as i128);
        Ok(Stmt::If {
            cond: clamped,
            then: vec![
                self.set("state_clamped", Expr::bit(true))?,
                Stmt::If {
                    cond: Self::cmp(CmpOp::Ne, false, count.clone(), full),
                    then: vec![self.set(
                        "state_clamps",
                        Expr::Add(boxed(count), boxed(Expr::decimal(w, 1))),
                    )?],
                    otherwise: vec![],
                },
            ],
            otherwise: vec![],
        })
    }

    /// The strobe: present the state's outputs, latch the inputs, count toward t0, go busy.
    #[allow(clippy::needless_range_loop)] // one index runs over several parallel per-signal arrays
    fn strobe_writes(&self, u_next: &[Expr]) -> Result<Vec<Stmt>> {
        let i = &self.ir.interface;
        let m = i.m;
        let (dw, aw) = (i.dac_width, i.adc_width);
        let (yw, uw) = (i.y.width, i.u_applied.width);
        let cw = i.counter_width();
        let offset = Expr::konst(dw, i.dac_offset_code as i128);
        let enable = self.named("enable")?;
        let mux = |c: &Expr, a: Expr, b: Expr| Expr::Mux {
            cond: boxed(c.clone()),
            then: boxed(a),
            otherwise: boxed(b),
        };
        let mut strobe = Vec::new();
        for c in 0..m {
            let port = i.channel_port("dac_code", c);
            let st = self.named(&format!("st_dac{c}"))?;
            strobe.push(self.set(&port, mux(&enable, st, offset.clone()))?);
        }
        strobe.push(self.set("dac_valid", Expr::bit(true))?);
        for (port, st) in [
            ("phi1", "st_phi1"),
            ("phi2", "st_phi2"),
            ("in_si", "st_in_si"),
            ("h_saturated", "st_h_saturated"),
            ("f_saturated", "st_f_saturated"),
        ] {
            strobe.push(self.set(port, self.named(st)?)?);
        }
        for c in 0..m {
            let port = self.sig(&i.channel_port("adc_code", c))?;
            let ext = if yw == aw {
                self.full(port)
            } else {
                Expr::Concat(vec![
                    Self::fill(yw - aw, self.slice(port, aw - 1, 1)),
                    self.full(port),
                ])
            };
            strobe.push(self.set(&format!("in_adc{c}"), ext)?);
            strobe.push(self.set(
                &format!("in_u_applied{c}"),
                mux(&enable, u_next[c].clone(), Expr::konst(uw, 0)),
            )?);
        }
        strobe.push(self.set("in_enable", enable.clone())?);
        if cw > 0 {
            let t0 = Expr::decimal(cw, i.t0_samples as i128);
            let cnt = self.named("st_counter")?;
            strobe.push(self.set(
                "in_t0_reached",
                Self::cmp(CmpOp::Eq, false, cnt.clone(), t0.clone()),
            )?);
            strobe.push(Stmt::If {
                cond: Expr::Not(boxed(enable.clone())),
                then: vec![self.set("st_counter", Expr::decimal(cw, 0))?],
                otherwise: vec![Stmt::If {
                    cond: Self::cmp(CmpOp::Ne, false, cnt.clone(), t0),
                    then: vec![self.set(
                        "st_counter",
                        Expr::Add(boxed(cnt), boxed(Expr::decimal(cw, 1))),
                    )?],
                    otherwise: vec![],
                }],
            });
        }
        strobe.push(self.set("busy", Expr::bit(true))?);
        strobe.push(self.set("step", self.step_const(0))?);
        Ok(strobe)
    }

    /// Reset: idle, outputs at the DAC offset and the power-up state, inputs cleared.
    fn reset_writes(&self) -> Result<Vec<Stmt>> {
        let i = &self.ir.interface;
        let m = i.m;
        let (dw, yw, uw) = (i.dac_width, i.y.width, i.u_applied.width);
        let cw = i.counter_width();
        let offset = Expr::konst(dw, i.dac_offset_code as i128);
        let one = Expr::konst(i.phi.width, i.phi_one);
        let mw = m as u32;
        let mut reset = vec![
            self.set("busy", Expr::bit(false))?,
            self.set("step", self.step_const(0))?,
            self.set("dac_valid", Expr::bit(false))?,
            self.set("overrun", Expr::bit(false))?,
        ];
        for c in 0..m {
            reset.push(self.set(&i.channel_port("dac_code", c), offset.clone())?);
        }
        reset.extend([
            self.set("phi1", one.clone())?,
            self.set("phi2", one.clone())?,
            self.set("in_si", Expr::bit(true))?,
            self.set("h_saturated", Expr::konst(mw, 0))?,
            self.set("f_saturated", Expr::konst(mw, 0))?,
        ]);
        for (k, ty) in i.xhat.iter().enumerate() {
            reset.push(self.set(&format!("st_xhat{k}"), Expr::konst(ty.width, 0))?);
        }
        reset.extend([
            self.set("st_phi1", one.clone())?,
            self.set("st_phi2", one)?,
            self.set("st_in_si", Expr::bit(true))?,
            self.set("st_h_saturated", Expr::konst(mw, 0))?,
            self.set("st_f_saturated", Expr::konst(mw, 0))?,
        ]);
        for c in 0..m {
            reset.push(self.set(&format!("st_dac{c}"), offset.clone())?);
            reset.push(self.set(&format!("in_adc{c}"), Expr::konst(yw, 0))?);
            reset.push(self.set(&format!("in_u_applied{c}"), Expr::konst(uw, 0))?);
        }
        reset.push(self.set("in_enable", Expr::bit(false))?);
        if i.state_guard {
            reset.push(self.set("state_clamped", Expr::bit(false))?);
            reset.push(self.set(
                "state_clamps",
                Expr::decimal(avc_plan::guard::STATE_CLAMPS_BITS, 0),
            )?);
        }
        if cw > 0 {
            reset.push(self.set("st_counter", Expr::decimal(cw, 0))?);
            reset.push(self.set("in_t0_reached", Expr::bit(false))?);
        }
        Ok(reset)
    }

    pub(super) fn declare_state(&mut self) -> Result<()> {
        let ir = self.ir;
        let i = &ir.interface;
        let mw = i.m as u32;
        self.section(
            RegGroup::State,
            "---- controller state (stable while busy; written at the commit)",
        );
        for (k, ty) in i.xhat.iter().enumerate() {
            self.reg(
                &format!("st_xhat{k}"),
                ty.width,
                &format!("xhat[{k}] {}", ty.format()),
            )?;
        }
        self.reg("st_phi1", i.phi.width, &format!("phi1 {}", i.phi.format()))?;
        self.reg("st_phi2", i.phi.width, &format!("phi2 {}", i.phi.format()))?;
        self.reg("st_in_si", 1, "in_si pending")?;
        for c in 0..i.m {
            self.reg(
                &format!("st_dac{c}"),
                i.dac_width,
                "DAC code pending for the next strobe",
            )?;
        }
        self.reg("st_h_saturated", mw, "h clamp active, pending")?;
        self.reg("st_f_saturated", mw, "f clamp active, pending")?;
        if i.counter_width() > 0 {
            self.reg(
                "st_counter",
                i.counter_width(),
                &format!("enabled samples, saturating at t0 = {}", i.t0_samples),
            )?;
        }
        self.section(
            RegGroup::InputLatch,
            "---- sample inputs latched at the strobe",
        );
        for c in 0..i.m {
            self.reg(
                &format!("in_adc{c}"),
                i.y.width,
                &format!("y[{c}] ADC code {}", i.y.format()),
            )?;
            self.reg(
                &format!("in_u_applied{c}"),
                i.u_applied.width,
                &format!("u_applied[{c}] {}", i.u_applied.format()),
            )?;
        }
        self.reg("in_enable", 1, "enable at the strobe")?;
        if i.counter_width() > 0 {
            self.reg("in_t0_reached", 1, "counter >= t0 at the strobe")?;
        }
        self.section(RegGroup::Sequencing, "---- sequencing");
        self.reg(
            "step",
            self.step_width,
            &format!("step of the schedule, 0..={}", ir.schedule.length),
        )?;
        self.section(
            RegGroup::Datapath,
            "---- datapath registers (left-edge allocated)",
        );
        for (r, reg) in ir.schedule.registers.iter().enumerate() {
            let names: Vec<&str> = reg
                .values
                .iter()
                .map(|&v| ir.graph.nodes[v].name.as_str())
                .collect();
            self.reg(&format!("dp_r{r}"), reg.width, &names.join(", "))?;
        }
        self.section(RegGroup::Multiplier, "---- shared multipliers");
        self.declare_multipliers()
    }
}
