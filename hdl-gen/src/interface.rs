//! The module's interface: converter widths, state formats, the phi counter and the port table.

use crate::ir::Ty;
pub use crate::rtl::Dir;
use serde::Serialize;

/// Names of the ports (per-channel ports add `_<c>`): no module may take one.
pub const PORT_BASE_NAMES: &[&str] = &[
    "clk",
    "rst",
    "ce",
    "sample",
    "enable",
    "adc_code",
    "dac_code",
    "dac_valid",
    "busy",
    "phi1",
    "phi2",
    "in_si",
    "h_saturated",
    "f_saturated",
    "overrun",
    "coef_we",
    "coef_addr",
    "coef_data",
    "coef_commit",
    "coef_pending",
    "coef_id",
    "design_id",
    "member_select",
    "member_load",
    "member_active",
    "member_invalid",
    "auto_tune",
    "frequency_estimate",
    "state_clamped",
    "state_clamps",
];

/// The table's port widths (see [`crate::table::TableLayout`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TablePorts {
    pub select_width: u32,
    pub active_width: u32,
    /// The estimator and selector are built (`auto_tune`, `frequency_estimate`).
    pub tuning: bool,
}

/// Bits of the `frequency_estimate` port: the zero-crossing sum (at most 8 x 255 samples).
pub const ESTIMATE_WIDTH: u32 = 11;

/// A top-level port: the interface the testbench and LabVIEW see.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Port {
    pub name: String,
    pub dir: Dir,
    pub width: u32,
    pub signed: bool,
    /// Fraction bits of the word (phi's format; 0 for codes and flags).
    pub frac: i32,
    pub description: String,
}

/// Everything outside the dataflow: converter widths, state formats, the phi counter.
#[derive(Debug, Clone, Serialize)]
pub struct Interface {
    /// Top module name (the plan name with '-' made '_').
    pub module: String,
    pub m: usize,
    pub adc_width: u32,
    pub dac_width: u32,
    pub y: Ty,
    pub u_applied: Ty,
    pub xhat: Vec<Ty>,
    pub phi: Ty,
    pub phi_one: i128,
    pub dac_offset_code: i64,
    pub t0_samples: u64,
    /// Width of `coef_addr` when the coefficients live in a run-time bank (None: constants).
    pub bank_address_width: Option<u32>,
    /// The on-chip coefficient table's ports (None: no table).
    pub table: Option<TablePorts>,
    /// The observer state writes saturate (`state_clamped`, `state_clamps`: a run-time bank).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub state_guard: bool,
}

impl Interface {
    /// Name of the per-channel port `base` (no suffix when there is one channel).
    pub fn channel_port(&self, base: &str, c: usize) -> String {
        if self.m == 1 {
            base.to_string()
        } else {
            format!("{base}_{c}")
        }
    }

    /// Bits of the phi warm-up counter (0 when t0 is 0: no counter).
    pub fn counter_width(&self) -> u32 {
        if self.t0_samples == 0 {
            0
        } else {
            64 - self.t0_samples.leading_zeros()
        }
    }

    pub fn ports(&self) -> Vec<Port> {
        let p = |name: &str, dir, width, signed, d: &str| Port {
            name: name.to_string(),
            dir,
            width,
            signed,
            frac: 0,
            description: d.to_string(),
        };
        let mut ports = vec![
            p(
                "clk",
                Dir::Input,
                1,
                false,
                "clock; every register changes on its rising edge only",
            ),
            p("rst", Dir::Input, 1, false, "synchronous active-high reset"),
            p(
                "ce",
                Dir::Input,
                1,
                false,
                "clock enable: when low nothing changes",
            ),
            p(
                "sample",
                Dir::Input,
                1,
                false,
                "one-clock sample strobe; ignored (and overrun set) while busy",
            ),
            p(
                "enable",
                Dir::Input,
                1,
                false,
                "controller on; off: DAC shows the offset, u_applied = 0, phi = 1",
            ),
        ];
        for c in 0..self.m {
            ports.push(p(
                &self.channel_port("adc_code", c),
                Dir::Input,
                self.adc_width,
                true,
                "ADC code, latched at the strobe",
            ));
        }
        for c in 0..self.m {
            ports.push(p(
                &self.channel_port("dac_code", c),
                Dir::Output,
                self.dac_width,
                true,
                "DAC code, updated one clock after the strobe",
            ));
        }
        let phi_port = |name: &str, d: &str| Port {
            frac: self.phi.frac,
            ..p(name, Dir::Output, self.phi.width, self.phi.signed, d)
        };
        ports.extend([
            p(
                "dac_valid",
                Dir::Output,
                1,
                false,
                "one-clock pulse: a new dac_code is presented",
            ),
            p(
                "busy",
                Dir::Output,
                1,
                false,
                "computing the next sample's pending values",
            ),
            phi_port("phi1", "phi1 raw word shown with the DAC code"),
            phi_port("phi2", "phi2 raw word shown with the DAC code"),
            p(
                "in_si",
                Dir::Output,
                1,
                false,
                "w / phi2 was in the invariant set",
            ),
            p(
                "h_saturated",
                Dir::Output,
                self.m as u32,
                false,
                "per input: the h clamp was active",
            ),
            p(
                "f_saturated",
                Dir::Output,
                self.m as u32,
                false,
                "per input: the f clamp was active",
            ),
            p(
                "overrun",
                Dir::Output,
                1,
                false,
                "sticky: a strobe arrived while busy (cleared by rst)",
            ),
        ]);
        if let Some(aw) = self.bank_address_width {
            ports.extend([
                p("coef_we", Dir::Input, 1, false, "host write of coef_data to the shadow coefficient word at coef_addr"),
                p("coef_addr", Dir::Input, aw, false, "host address of a 32-bit part of a coefficient word (manifest: bank)"),
                p("coef_data", Dir::Input, 32, false, "host data: the part's bits, low bits first"),
                p("coef_commit", Dir::Input, 1, false, "make the shadow set active at the next accepted strobe (atomically)"),
                p("coef_pending", Dir::Output, 1, false, "a commit waits for the next accepted strobe"),
                p("coef_id", Dir::Output, 32, false, "CRC-32 of the active coefficient set (updates addresses + 1 clocks after it becomes active)"),
                p("design_id", Dir::Output, 32, false, "identifies the plan and generator version this hardware was built from"),
            ]);
        }
        if let Some(t) = self.table {
            ports.extend([
                p("member_select", Dir::Input, t.select_width, false, "table member the host picks (members by ascending frequency, manifest: table)"),
                p("member_load", Dir::Input, 1, false, "load member_select from the table into the shadow; it is committed when the load ends"),
                p("member_active", Dir::Output, t.active_width, false, "table member of the active set (the member count: a set the host wrote)"),
                p("member_invalid", Dir::Output, 1, false, "sticky: member_load with member_select beyond the table (ignored; cleared by rst)"),
            ]);
            if t.tuning {
                ports.extend([
                    p("auto_tune", Dir::Input, 1, false, "the on-chip selector picks the member nearest frequency_estimate"),
                    p("frequency_estimate", Dir::Output, ESTIMATE_WIDTH, false, "samples per half_periods half periods of the disturbance estimate (0: none yet; manifest: table.tuning)"),
                ]);
            }
        }
        if self.state_guard {
            ports.extend([
                p("state_clamped", Dir::Output, 1, false, "sticky: an observer state write saturated (only across a coefficient switch; cleared by rst)"),
                p("state_clamps", Dir::Output, avc_plan::guard::STATE_CLAMPS_BITS, false, "samples in which an observer state write saturated, saturating count (cleared by rst)"),
            ]);
        }
        ports
    }
}
