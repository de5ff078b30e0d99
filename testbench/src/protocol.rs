//! Clock-level reference of the generated core's port protocol, written from its documentation.
//!
//! [`ProtocolRef`] predicts every output port after every rising edge from the inputs of that
//! clock. The arithmetic is [`FixedModel::step_codes`], called once per accepted strobe; this
//! module is only the timing: when a strobe is accepted, how long `busy` stays high, when
//! `dac_valid` pulses, what `rst` and `ce` do, when `overrun` sets.
//!
//! The protocol as documented (the generated module's header and `labview/IPIN.md`):
//!
//! * `rst` is synchronous and active high: busy 0, dac_valid 0, overrun 0, dac_code = offset,
//!   phi = ONE, in_si 1, saturation flags 0, controller state zero.
//! * `ce` low: nothing changes (`dac_valid` holds its value too).
//! * On an edge with `ce && sample && !busy` (accepted strobe): dac_code shows
//!   `enable ? pending : offset`, phi/in_si/flags show the pending status, dac_valid is 1 for
//!   that one enabled clock, the ADC codes are latched and busy rises for `clocks_per_sample`
//!   enabled clocks; the new pending values commit as busy falls.
//! * `ce && sample && busy`: ignored, sets the sticky `overrun`.
//! * With a coefficient bank, the host port acts on enabled edges as the plan crate documents
//!   ("Coefficient bank"); [`fixed_model::bank::Bank`] is that semantics, and the set it makes
//!   active at an accepted strobe is loaded into the model before the strobe's sample.
//! * With a bank, the state guard's `state_clamped` (sticky) and `state_clamps` (count) show the
//!   model's after the edge where busy falls: the RTL updates them as the new state commits.

use crate::error::{Result, TbError};
use avc_design::spec::IoSpec;
use avc_plan::Plan;
use fixed_model::bank::Bank;
use fixed_model::table::{Table, TableInputs};
use fixed_model::{CodeOutput, FixedModel};

/// The input ports of one clock (sampled at its rising edge).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClockInputs {
    pub rst: bool,
    pub ce: bool,
    pub sample: bool,
    pub enable: bool,
    /// One ADC code per channel.
    pub adc: Vec<i64>,
    /// The coefficient bank's host port (ignored by a design without a bank).
    pub coef: CoefPort,
}

impl ClockInputs {
    /// The value this clock drives on input port `name` (None: no input of that name). This is
    /// the one map from the stimulus to port names: the replay testbenches list the design's
    /// inputs from its interface and take each one's value here, so a port the stimulus does
    /// not know is refused by name rather than left undriven.
    pub fn port_value(&self, name: &str) -> Option<i64> {
        let c = &self.coef;
        Some(match name {
            "rst" => i64::from(self.rst),
            "ce" => i64::from(self.ce),
            "sample" => i64::from(self.sample),
            "enable" => i64::from(self.enable),
            "adc_code" if self.adc.len() == 1 => self.adc[0],
            "coef_we" => i64::from(c.we),
            "coef_addr" => i64::from(c.addr),
            "coef_data" => i64::from(c.data),
            "coef_commit" => i64::from(c.commit),
            "member_select" => i64::from(c.member_select),
            "member_load" => i64::from(c.member_load),
            "auto_tune" => i64::from(c.auto_tune),
            _ => {
                let ch: usize = name.strip_prefix("adc_code_")?.parse().ok()?;
                if self.adc.len() < 2 {
                    return None;
                }
                *self.adc.get(ch)?
            }
        })
    }
}

/// The host port of the coefficient bank on one clock.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CoefPort {
    pub we: bool,
    pub addr: u32,
    pub data: u32,
    pub commit: bool,
    /// The table's ports (ignored by a design without a table).
    pub member_select: u32,
    pub member_load: bool,
    pub auto_tune: bool,
}

/// The table's read-only ports after an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableOutputs {
    pub member_active: u32,
    pub member_invalid: bool,
    /// None: a table without self-tuning.
    pub frequency_estimate: Option<u16>,
}

/// The bank's read-only ports after an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BankOutputs {
    pub pending: bool,
    pub coef_id: u32,
    pub design_id: u32,
    /// The state guard: sticky `state_clamped` and the `state_clamps` count.
    pub state_clamped: bool,
    pub state_clamps: u32,
    /// Present when the design has a coefficient table.
    pub table: Option<TableOutputs>,
}

/// Every output port after a rising edge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClockOutputs {
    pub busy: bool,
    pub dac_valid: bool,
    pub dac: Vec<i64>,
    pub phi1: i64,
    pub phi2: i64,
    pub in_si: bool,
    pub h_saturated: Vec<bool>,
    pub f_saturated: Vec<bool>,
    pub overrun: bool,
    /// Present when the design has a coefficient bank.
    pub bank: Option<BankOutputs>,
}

/// Packs per-channel flags as the port's bit vector (bit c = channel c).
pub fn pack_flags(flags: &[bool]) -> i64 {
    flags
        .iter()
        .enumerate()
        .fold(0, |acc, (c, &f)| acc | (i64::from(f) << c))
}

impl ClockOutputs {
    /// Every port as (name, integer value), in a fixed order; per-channel DAC ports are named as
    /// in the Verilog (`dac_code` for one channel, `dac_code_<c>` otherwise).
    pub fn ports(&self) -> Vec<(String, i64)> {
        let m = self.dac.len();
        let mut v = vec![
            ("busy".to_string(), i64::from(self.busy)),
            ("dac_valid".to_string(), i64::from(self.dac_valid)),
        ];
        for (c, d) in self.dac.iter().enumerate() {
            let name = if m == 1 {
                "dac_code".to_string()
            } else {
                format!("dac_code_{c}")
            };
            v.push((name, *d));
        }
        v.extend([
            ("phi1".to_string(), self.phi1),
            ("phi2".to_string(), self.phi2),
            ("in_si".to_string(), i64::from(self.in_si)),
            ("h_saturated".to_string(), pack_flags(&self.h_saturated)),
            ("f_saturated".to_string(), pack_flags(&self.f_saturated)),
            ("overrun".to_string(), i64::from(self.overrun)),
        ]);
        if let Some(b) = self.bank {
            v.extend([
                ("coef_pending".to_string(), i64::from(b.pending)),
                ("coef_id".to_string(), b.coef_id as i64),
                ("design_id".to_string(), b.design_id as i64),
                ("state_clamped".to_string(), i64::from(b.state_clamped)),
                ("state_clamps".to_string(), i64::from(b.state_clamps)),
            ]);
            if let Some(t) = b.table {
                v.extend([
                    ("member_active".to_string(), t.member_active as i64),
                    ("member_invalid".to_string(), i64::from(t.member_invalid)),
                ]);
                if let Some(e) = t.frequency_estimate {
                    v.push(("frequency_estimate".to_string(), e as i64));
                }
            }
        }
        v
    }
}

/// What one edge did with the strobe input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Edge {
    /// `rst` was high.
    Reset,
    /// `ce` low: the edge changed nothing (a strobe on it is lost, without overrun).
    Frozen,
    /// An enabled edge without a strobe.
    Idle,
    /// A strobe while busy: ignored, overrun set.
    StrobeIgnored,
    /// An accepted strobe and what it shows.
    Accepted(CodeOutput),
}

/// The timing facts the reference needs about one generated design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// Enabled clocks `busy` stays high after an accepted strobe.
    pub clocks_per_sample: u64,
    /// The DAC code shown when disabled or after reset.
    pub dac_offset_code: i64,
    /// Whether `rst` acts on an edge where `ce` is low. The docs say both "rst is synchronous"
    /// and "ce low freezes all"; the Xilinx FDRE convention (and the generated Verilog) lets
    /// reset win. `false` reads "freezes all" literally.
    pub reset_overrides_ce: bool,
    /// The design_id a design with a coefficient bank shows (None: no bank). It is a constant of
    /// the build, so the reference takes it from the generator and checks it is shown.
    pub bank_design_id: Option<u32>,
}

impl Timing {
    /// The timing of a generated design: busy length from its schedule, offset from the plan.
    pub fn of_generated(g: &hdl_gen::Generated, plan: &Plan) -> Timing {
        Timing {
            clocks_per_sample: g.summary.clocks_per_sample,
            dac_offset_code: plan.dac_offset_code,
            reset_overrides_ce: true,
            bank_design_id: g.ir().bank.as_ref().map(|b| b.design_id),
        }
    }

    /// Shortest strobe spacing (in enabled clocks) at which every strobe is accepted.
    pub fn min_sample_period(&self) -> u64 {
        self.clocks_per_sample + 1
    }
}

/// The clock-level reference: the fixed-point model plus the documented port timing.
#[derive(Debug, Clone)]
pub struct ProtocolRef {
    model: FixedModel,
    timing: Timing,
    bank: Option<Bank>,
    one: i64,
    out: ClockOutputs,
    /// Enabled edges still to come before busy falls (0 when idle).
    busy_left: u64,
    /// Enabled edges since the last accepted strobe (saturating), for stimulus that aims at offsets.
    since_accept: u64,
    edges: u64,
    /// The state guard's ports as shown: the model's, taken at the commit.
    guard_shown: (bool, u32),
}

impl ProtocolRef {
    /// A reference in the reset state, which is also the generated core's power-up state (its
    /// registers' initial values): a run may start with or without `rst` on the first clock.
    pub fn new(plan: &Plan, io: &IoSpec, timing: Timing) -> ProtocolRef {
        ProtocolRef::from_model(FixedModel::new(plan, io), timing)
    }

    /// As [`ProtocolRef::from_model`], with the on-chip table of `table` (None: as from_model).
    pub fn with_table(
        model: FixedModel,
        timing: Timing,
        table: Option<&avc_plan::table::TablePlan>,
    ) -> Result<ProtocolRef> {
        let mut r = ProtocolRef::from_model(model, timing);
        if let (Some(t), Some(_)) = (table, &r.bank) {
            let t = Table::new(t).map_err(|e| TbError::Model(e.to_string()))?;
            r.bank = Some(Bank::with_table(r.model.plan(), t));
            r.reset();
        }
        Ok(r)
    }

    /// As [`ProtocolRef::new`], around an existing model (it is reset).
    pub fn from_model(model: FixedModel, timing: Timing) -> ProtocolRef {
        let m = model.plan().m;
        let one = model.plan().phi_one();
        let bank = timing.bank_design_id.map(|_| Bank::new(model.plan()));
        let mut r = ProtocolRef {
            model,
            timing,
            bank,
            one,
            out: ClockOutputs {
                busy: false,
                dac_valid: false,
                dac: vec![timing.dac_offset_code; m],
                phi1: one,
                phi2: one,
                in_si: true,
                h_saturated: vec![false; m],
                f_saturated: vec![false; m],
                overrun: false,
                bank: None,
            },
            busy_left: 0,
            since_accept: u64::MAX,
            edges: 0,
            guard_shown: (false, 0),
        };
        r.reset();
        r
    }

    fn reset(&mut self) {
        let m = self.out.dac.len();
        self.model.reset();
        if let Some(b) = &mut self.bank {
            b.reset();
        }
        self.out = ClockOutputs {
            busy: false,
            dac_valid: false,
            dac: vec![self.timing.dac_offset_code; m],
            phi1: self.one,
            phi2: self.one,
            in_si: true,
            h_saturated: vec![false; m],
            f_saturated: vec![false; m],
            overrun: false,
            bank: None,
        };
        self.guard_shown = (false, 0);
        self.show_bank();
        self.busy_left = 0;
        self.since_accept = u64::MAX;
    }

    /// One rising edge with these inputs; afterwards [`outputs`](Self::outputs) is what the
    /// ports must show until the next edge.
    pub fn clock(&mut self, inp: &ClockInputs) -> Result<Edge> {
        self.edges += 1;
        if inp.rst && (inp.ce || self.timing.reset_overrides_ce) {
            self.reset();
            return Ok(Edge::Reset);
        }
        if !inp.ce {
            return Ok(Edge::Frozen);
        }
        // Everything below reads the state before the edge (registers, not wires).
        let was_busy = self.out.busy;
        if let Some(b) = &mut self.bank {
            let c = inp.coef;
            let accepted = inp.sample && !was_busy;
            let table_in = TableInputs {
                select: c.member_select,
                load: c.member_load,
                auto_tune: c.auto_tune,
            };
            let set = b.clock_with(
                c.we.then_some((c.addr, c.data)),
                c.commit,
                accepted,
                &table_in,
            );
            if accepted {
                // the estimator reads the state before this strobe's sample
                let n = self.model.plan().n;
                b.tune_step(self.model.xhat_raw()[n]);
            }
            if let Some(set) = set {
                self.model
                    .load_coefficients(&set)
                    .map_err(|e| TbError::Model(e.to_string()))?;
            }
            self.show_bank();
        }
        self.out.dac_valid = false;
        self.since_accept = self.since_accept.saturating_add(1);
        if was_busy {
            self.busy_left -= 1;
            if self.busy_left == 0 {
                // the pending values commit here; the model already holds them
                self.out.busy = false;
                self.guard_shown = (self.model.state_clamped(), self.model.state_clamps());
                self.show_bank();
            }
        }
        if !inp.sample {
            return Ok(Edge::Idle);
        }
        if was_busy {
            self.out.overrun = true;
            return Ok(Edge::StrobeIgnored);
        }
        let shown = self
            .model
            .step_codes(&inp.adc, inp.enable)
            .map_err(|e| TbError::Model(e.to_string()))?;
        self.out.dac.clone_from(&shown.dac);
        self.out.phi1 = shown.phi1;
        self.out.phi2 = shown.phi2;
        self.out.in_si = shown.in_si;
        self.out.h_saturated.clone_from(&shown.h_saturated);
        self.out.f_saturated.clone_from(&shown.f_saturated);
        self.out.dac_valid = true;
        self.out.busy = true;
        self.busy_left = self.timing.clocks_per_sample;
        self.since_accept = 0;
        Ok(Edge::Accepted(shown))
    }

    fn show_bank(&mut self) {
        if let (Some(b), Some(id)) = (&self.bank, self.timing.bank_design_id) {
            self.out.bank = Some(BankOutputs {
                pending: b.pending(),
                coef_id: b.coef_id(),
                design_id: id,
                state_clamped: self.guard_shown.0,
                state_clamps: self.guard_shown.1,
                table: b.table().map(|t| TableOutputs {
                    member_active: t.active_member(),
                    member_invalid: t.invalid(),
                    frequency_estimate: t.tuner().map(|_| t.estimate()),
                }),
            });
        }
    }

    /// The bank as the reference holds it (None without a bank).
    pub fn bank(&self) -> Option<&Bank> {
        self.bank.as_ref()
    }

    /// The outputs after the last edge.
    pub fn outputs(&self) -> &ClockOutputs {
        &self.out
    }

    /// The arithmetic behind it (e.g. for `last_decay` after an accepted strobe).
    pub fn model(&self) -> &FixedModel {
        &self.model
    }

    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// Enabled edges since the last accepted strobe (`u64::MAX` if none since reset).
    pub fn since_accept(&self) -> u64 {
        self.since_accept
    }

    /// Edges clocked so far.
    pub fn edges(&self) -> u64 {
        self.edges
    }
}
