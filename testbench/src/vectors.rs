//! Clock-level vectors from the Rust reference: per clock the inputs and every expected output, for simulators that run outside this process (GHDL, Icarus) and for Verilator alike.
//!
//! The stimulus is [`ClockStimulus`] (every mode: minimum spacing, busy offsets, held strobe,
//! chaos with `ce` bursts, enable toggles and resets, bank loads), run **without a reset on
//! clock 0**: the generated core's registers power up in their reset state, so the reference's
//! initial state must be the RTL's from the first clock on. Line 0 of the file holds the
//! outputs expected at power-up, before any edge; then one line per clock: the inputs applied
//! before its rising edge, then the outputs expected after it. Every field is a binary string
//! of its port's width (VHDL-93 `std.textio` reads `bit_vector`, Verilog `$fscanf("%b")`), so
//! 32-bit words need no integer range.

use crate::error::{Result, TbError};
use crate::lockstep_clock::ClockStimulus;
use crate::protocol::{ClockInputs, ClockOutputs, ProtocolRef, Timing};
use avc_design::spec::IoSpec;
use avc_plan::Plan;
use std::fmt::Write;

/// A port of the vector file: its name and width.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VectorPort {
    pub name: String,
    pub width: u32,
}

/// The inputs and expected outputs of a clock-level run.
#[derive(Debug, Clone)]
pub struct Vectors {
    pub inputs: Vec<VectorPort>,
    pub outputs: Vec<VectorPort>,
    /// Outputs expected at power-up (before the first edge).
    pub power_up: Vec<i64>,
    /// Per clock: (input values, expected outputs after its edge).
    pub clocks: Vec<(Vec<i64>, Vec<i64>)>,
}

/// The input values of one clock, in the order of [`input_names`].
pub fn input_values(inp: &ClockInputs, bank: bool) -> Vec<i64> {
    let mut v = vec![
        i64::from(inp.rst),
        i64::from(inp.ce),
        i64::from(inp.sample),
        i64::from(inp.enable),
    ];
    v.extend(inp.adc.iter().copied());
    if bank {
        let c = inp.coef;
        v.extend([
            i64::from(c.we),
            i64::from(c.addr),
            i64::from(c.data),
            i64::from(c.commit),
        ]);
    }
    v
}

/// The input port names, in the order of [`input_values`].
pub fn input_names(m: usize, bank: bool) -> Vec<String> {
    let mut v: Vec<String> = ["rst", "ce", "sample", "enable"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for c in 0..m {
        v.push(if m == 1 {
            "adc_code".into()
        } else {
            format!("adc_code_{c}")
        });
    }
    if bank {
        v.extend(["coef_we", "coef_addr", "coef_data", "coef_commit"].map(String::from));
    }
    v
}

fn values(out: &ClockOutputs) -> Vec<i64> {
    out.ports().into_iter().map(|(_, v)| v).collect()
}

impl Vectors {
    /// `clocks` clocks of the seeded stimulus through the reference, starting without a reset;
    /// `images` (host images of proven sets) drive the bank port when the design has a bank.
    /// `widths` gives each port's width by name (the generated interface).
    pub fn record(
        plan: &Plan,
        io: &IoSpec,
        timing: Timing,
        seed: u64,
        clocks: u64,
        images: Vec<Vec<u32>>,
        widths: &dyn Fn(&str) -> Option<u32>,
    ) -> Result<Vectors> {
        let bank = timing.bank_design_id.is_some();
        let mut reference = ProtocolRef::new(plan, io, timing);
        let address_width = widths("coef_addr").unwrap_or(1);
        let images = if bank { images } else { Vec::new() };
        let mut stim = ClockStimulus::new(seed, plan.m, plan.adc_min, plan.adc_max, &timing)
            .with_bank(images, address_width)
            .without_first_reset();
        let port = |name: String| -> Result<VectorPort> {
            let width = widths(&name).ok_or_else(|| {
                TbError::Behaviour(format!("the design has no port `{name}` the vectors drive"))
            })?;
            Ok(VectorPort { name, width })
        };
        let inputs = input_names(plan.m, bank)
            .into_iter()
            .map(port)
            .collect::<Result<Vec<_>>>()?;
        let outputs = reference
            .outputs()
            .ports()
            .into_iter()
            .map(|(n, _)| port(n))
            .collect::<Result<Vec<_>>>()?;
        let power_up = values(reference.outputs());
        let mut rows = Vec::with_capacity(clocks as usize);
        for _ in 0..clocks {
            let inp = stim.next(&reference);
            reference.clock(&inp)?;
            rows.push((input_values(&inp, bank), values(reference.outputs())));
        }
        Ok(Vectors {
            inputs,
            outputs,
            power_up,
            clocks: rows,
        })
    }

    /// The vector file's text (module docs).
    pub fn text(&self) -> String {
        let mut o = String::with_capacity(self.clocks.len() * 200);
        let field = |o: &mut String, v: i64, w: u32| {
            for b in (0..w).rev() {
                o.push(if (v >> b.min(63)) & 1 == 1 { '1' } else { '0' });
            }
        };
        let line = |o: &mut String, vals: &[i64], ports: &[VectorPort]| {
            for (k, (v, p)) in vals.iter().zip(ports).enumerate() {
                if k > 0 {
                    o.push(' ');
                }
                field(o, *v, p.width);
            }
        };
        line(&mut o, &self.power_up, &self.outputs);
        o.push('\n');
        for (i, e) in &self.clocks {
            line(&mut o, i, &self.inputs);
            o.push(' ');
            line(&mut o, e, &self.outputs);
            o.push('\n');
        }
        o
    }

    /// A port's expected value as the simulator prints it (binary, its width).
    pub fn bits(v: i64, width: u32) -> String {
        let mut s = String::new();
        for b in (0..width).rev() {
            let _ = write!(s, "{}", (v >> b.min(63)) & 1);
        }
        s
    }
}
