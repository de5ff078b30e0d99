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
    /// Per clock: the inputs as the stimulus made them (what an in-process simulator applies).
    pub applied: Vec<ClockInputs>,
}

fn values(out: &ClockOutputs) -> Vec<i64> {
    out.ports().into_iter().map(|(_, v)| v).collect()
}

impl Vectors {
    /// `clocks` clocks of the seeded stimulus through the reference, starting without a reset;
    /// `images` (host images of proven sets) drive the bank port when the design has a bank,
    /// and a design with a coefficient table gets its loads, selects and `auto_tune` as the
    /// Verilator lock-step does. The ports are the generated interface's, every one of them:
    /// inputs take their values from [`ClockInputs::port_value`], outputs from
    /// [`ClockOutputs::ports`], and a port either does not know is an error that names it.
    pub fn record(
        g: &hdl_gen::Generated,
        plan: &Plan,
        io: &IoSpec,
        seed: u64,
        clocks: u64,
        images: Vec<Vec<u32>>,
    ) -> Result<Vectors> {
        let timing = Timing::of_generated(g, plan);
        let interface = &g.ir().interface;
        let ports = interface.ports();
        let widths = |n: &str| ports.iter().find(|p| p.name == n).map(|p| p.width);
        let bank = timing.bank_design_id.is_some();
        let table = crate::rtl::table_of(g);
        let mut reference = ProtocolRef::with_table(
            fixed_model::FixedModel::new(plan, io),
            timing,
            table.as_ref(),
        )?;
        let images = if bank { images } else { Vec::new() };
        let mut stim = ClockStimulus::new(seed, plan.m, plan.adc_min, plan.adc_max, &timing)
            .with_bank(images, widths("coef_addr").unwrap_or(1))
            .with_table(
                table.as_ref().map_or(0, |t| t.members.len() as u32),
                widths("member_select").unwrap_or(0),
            )
            .without_first_reset();
        let missing = |what: &str, name: &str| {
            TbError::Behaviour(format!(
                "{what} port `{name}` of `{}` has no value in the clock-level {}",
                interface.module,
                if what == "input" {
                    "stimulus"
                } else {
                    "reference"
                }
            ))
        };
        let probe = stim.clone().next(&reference);
        let mut inputs = Vec::new();
        let mut outputs = Vec::new();
        let reference_ports: Vec<String> = reference
            .outputs()
            .ports()
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        // each output's position in the reference's list
        let mut at = Vec::new();
        for p in ports.iter().filter(|p| p.name != "clk") {
            let port = VectorPort {
                name: p.name.clone(),
                width: p.width,
            };
            match p.dir {
                hdl_gen::interface::Dir::Input => {
                    probe
                        .port_value(&p.name)
                        .ok_or_else(|| missing("input", &p.name))?;
                    inputs.push(port);
                }
                hdl_gen::interface::Dir::Output => {
                    let k = reference_ports
                        .iter()
                        .position(|n| *n == p.name)
                        .ok_or_else(|| missing("output", &p.name))?;
                    at.push(k);
                    outputs.push(port);
                }
            }
        }
        if let Some(n) = reference_ports
            .iter()
            .find(|n| !outputs.iter().any(|p| p.name == **n))
        {
            return Err(TbError::Behaviour(format!(
                "the clock-level reference shows `{n}`, which `{}` has no port for",
                interface.module
            )));
        }
        let pick = |out: &ClockOutputs| -> Vec<i64> {
            let all = values(out);
            at.iter().map(|&k| all[k]).collect()
        };
        let power_up = pick(reference.outputs());
        let mut rows = Vec::with_capacity(clocks as usize);
        let mut applied = Vec::with_capacity(clocks as usize);
        for _ in 0..clocks {
            let inp = stim.next(&reference);
            reference.clock(&inp)?;
            let row = inputs
                .iter()
                .map(|p| inp.port_value(&p.name).unwrap_or(0))
                .collect();
            rows.push((row, pick(reference.outputs())));
            applied.push(inp);
        }
        Ok(Vectors {
            inputs,
            outputs,
            power_up,
            clocks: rows,
            applied,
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
