//! Yosys netlists a simulator can run: the generic gate library, and the Virtex-5 and ECP5 mappings flattened through Yosys' own cell models.
//!
//! Yosys ships simulation models for the fabric cells of both families (LUTs, flip-flops, carry
//! chains, muxes) but none for Virtex-5's DSP48E and RAMB36SDP or ECP5's MULT18X18D: those are
//! black boxes. The mapped netlists therefore keep multipliers and ROMs in the fabric
//! (`-nodsp -nobram`, and the Verilog's `rom_style = "block"` hint dropped); what they check is
//! Yosys' reading of the design and its LUT, carry and flip-flop mapping for the family.

use crate::error::{Result, SynthError};
use crate::run::{prepare_dir, ys_path};
use std::path::{Path, PathBuf};

/// Which netlist.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetlistTarget {
    /// `synth -noabc; abc`: Yosys' generic gates.
    Generic,
    /// `synth_xilinx -family xc5v -nodsp -nobram`, flattened through `+/xilinx/cells_sim.v`.
    Xc5v,
    /// `synth_ecp5 -nodsp -nobram`, flattened through `+/ecp5/cells_sim.v`.
    Ecp5,
}

impl NetlistTarget {
    pub fn name(self) -> &'static str {
        match self {
            NetlistTarget::Generic => "generic",
            NetlistTarget::Xc5v => "xc5v",
            NetlistTarget::Ecp5 => "ecp5",
        }
    }

    /// The Yosys script (after reading the input) that leaves the flattened netlist.
    pub fn script(self, top: &str) -> String {
        let mapped = |synth: &str, lib: &str| {
            format!(
                "{synth} -nodsp -nobram -top {top}; read_verilog -overwrite +/{lib}/cells_sim.v; \
                 hierarchy -top {top}; proc; flatten; opt_clean"
            )
        };
        match self {
            NetlistTarget::Generic => format!("synth -top {top} -noabc; abc; opt_clean"),
            NetlistTarget::Xc5v => mapped("synth_xilinx -family xc5v", "xilinx"),
            NetlistTarget::Ecp5 => mapped("synth_ecp5", "ecp5"),
        }
    }
}

/// Writes the netlist of `verilog` (top module `top`) for `target` into `work_dir` and returns
/// its path; the input is written there first (without block-ROM hints for a mapped target).
pub fn sim_netlist(
    verilog: &str,
    top: &str,
    target: NetlistTarget,
    work_dir: &Path,
) -> Result<PathBuf> {
    let dir = prepare_dir(work_dir)?;
    let input = dir.join(format!("{top}_input.v"));
    let text = match target {
        NetlistTarget::Generic => verilog.to_string(),
        _ => verilog.replace("(* rom_style = \"block\" *)", ""),
    };
    std::fs::write(&input, text).map_err(|e| SynthError::io("writing", &input, e))?;
    let out = format!("{top}_{}.v", target.name());
    let script = format!(
        "read_verilog {}; {}; write_verilog -noattr {out}",
        ys_path(&input)?,
        target.script(top)
    );
    crate::xilinx::yosys(&dir, &script)?;
    Ok(dir.join(out))
}
