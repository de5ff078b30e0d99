//! Yosys `synth_xilinx` (Virtex-5 / 7-series) cell counts and the generic gate-level netlist.

use crate::error::{Result, SynthError};
use crate::run::{input_file, prepare_dir, run, ys_path};
use crate::YOSYS_HINT;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Xilinx device family handed to `synth_xilinx -family` (serialised by that name, `xc5v`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum XilinxFamily {
    /// Virtex-5 (`xc5v`): the PXI-7852R's LX50; DSP48E, LUT6.
    Xc5v,
    /// 7-series (`xc7`): DSP48E1, LUT6, CARRY4.
    Xc7,
}

impl XilinxFamily {
    /// The `-family` argument.
    pub fn yosys_name(self) -> &'static str {
        match self {
            XilinxFamily::Xc5v => "xc5v",
            XilinxFamily::Xc7 => "xc7",
        }
    }
}

/// Cell counts of a `synth_xilinx` netlist (whole flattened design).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct XilinxStats {
    pub family: XilinxFamily,
    /// The top module synthesised (not serialised: whoever stores the figures names the design).
    #[serde(skip_serializing, default)]
    pub top: String,
    /// LUT1..LUT6 summed.
    pub lut: u64,
    /// LUT6 alone.
    pub lut6: u64,
    /// Flip-flops: every `FD*` cell.
    pub ff: u64,
    /// DSP48E (xc5v) or DSP48E1 (xc7) slices.
    pub dsp: u64,
    /// Carry cells: CARRY4 plus MUXCY and XORCY (Yosys 0.23 maps xc5v carries to CARRY4 too).
    pub carry: u64,
    /// MUXF7 / MUXF8 wide-function muxes.
    pub muxf: u64,
    /// Block RAMs: every `RAMB*` cell.
    pub bram: u64,
    /// Distributed (LUT) RAM cells: `RAM16X*`, `RAM32X*`, `RAM64X*`, `RAM128X*`, `RAM256X*`, `RAM32M`, `RAM64M`.
    pub dist_ram: u64,
    /// Shift-register LUTs (`SRL16E`, `SRLC32E`, ...).
    pub srl: u64,
    /// Every cell type and its count, as `stat -json` gives them.
    pub cells: BTreeMap<String, u64>,
}

impl XilinxStats {
    /// Sums the classified counts out of a raw cell map.
    pub fn from_cells(family: XilinxFamily, top: &str, cells: BTreeMap<String, u64>) -> Self {
        let sum = |pred: &dyn Fn(&str) -> bool| -> u64 {
            cells.iter().filter(|(k, _)| pred(k)).map(|(_, v)| *v).sum()
        };
        let lut = sum(&|k| matches!(k, "LUT1" | "LUT2" | "LUT3" | "LUT4" | "LUT5" | "LUT6"));
        let lut6 = sum(&|k| k == "LUT6");
        let ff = sum(&|k| k.starts_with("FD"));
        let dsp = sum(&|k| k.starts_with("DSP48"));
        let carry = sum(&|k| matches!(k, "CARRY4" | "CARRY8" | "MUXCY" | "XORCY"));
        let muxf = sum(&|k| k.starts_with("MUXF"));
        let bram = sum(&|k| k.starts_with("RAMB"));
        let dist_ram = sum(&|k| {
            [
                "RAM16X", "RAM32X", "RAM64X", "RAM128X", "RAM256X", "RAM32M", "RAM64M",
            ]
            .iter()
            .any(|p| k.starts_with(p))
        });
        let srl = sum(&|k| k.starts_with("SRL"));
        XilinxStats {
            family,
            top: top.to_owned(),
            lut,
            lut6,
            ff,
            dsp,
            carry,
            muxf,
            bram,
            dist_ram,
            srl,
            cells,
        }
    }
}

/// Synthesises `verilog` with `synth_xilinx -family <family> -top <top>` (no `-abc9`) and returns its
/// cell counts. Writes `yosys.log`, `stat.json` and `<top>_<family>.v` into `work_dir`.
pub fn synth_xilinx(
    verilog: &Path,
    top: &str,
    family: XilinxFamily,
    work_dir: &Path,
) -> Result<XilinxStats> {
    let dir = prepare_dir(work_dir)?;
    let src = ys_path(&input_file(verilog)?)?;
    let f = family.yosys_name();
    let script = format!(
        "read_verilog {src}; synth_xilinx -family {f} -top {top}; \
         tee -q -o stat.json stat -json; write_verilog -noattr {top}_{f}.v"
    );
    yosys(&dir, &script)?;
    let cells = read_stat_cells(&dir.join("stat.json"))?;
    Ok(XilinxStats::from_cells(family, top, cells))
}

/// Synthesises `verilog` to Yosys' generic gate library (`synth -top <top> -noabc; abc`) and writes it as plain
/// Verilog (`write_verilog -noattr`) to `<work_dir>/<top>_gates.v`, whose path is returned. Gates come
/// out as `assign` expressions and flip-flops as `always` blocks, so Verilator can build it.
/// On the real controller Verilator 5.006 lints it cleanly apart from `UNOPTFLAT` warnings (bit-level
/// feedback through wide word wires; a simulation-speed note, not an error): pass `-Wno-UNOPTFLAT`.
pub fn synth_generic(verilog: &Path, top: &str, work_dir: &Path) -> Result<PathBuf> {
    let dir = prepare_dir(work_dir)?;
    let src = ys_path(&input_file(verilog)?)?;
    let out = format!("{top}_gates.v");
    // Not `synth`'s own `abc -fast`: on the controller made in pieces, Yosys 0.23's `abc -fast`
    // gives a netlist that departs from the RTL at the second sample (found by the gate-level
    // lock-step; `synth -noabc` and a full `abc` both keep the behaviour).
    let script = format!(
        "read_verilog {src}; synth -top {top} -noabc; abc; opt_clean; write_verilog -noattr {out}"
    );
    yosys(&dir, &script)?;
    Ok(dir.join(out))
}

/// Runs one Yosys script quietly in `dir`, logging to `yosys.log`.
pub(crate) fn yosys(dir: &Path, script: &str) -> Result<std::process::Output> {
    let mut cmd = Command::new("yosys");
    cmd.args(["-q", "-l", "yosys.log", "-p", script]);
    run("yosys", YOSYS_HINT, cmd, dir, Some("yosys.log"))
}

/// A Yosys JSON file (`what` names it in errors) and the error maker for what it lacks.
pub(crate) fn read_yosys_json<'a>(
    path: &'a Path,
    what: &'static str,
) -> Result<(serde_json::Value, impl Fn(String) -> SynthError + 'a)> {
    let text = std::fs::read_to_string(path).map_err(|e| SynthError::io("reading", path, e))?;
    let parse_err = move |detail: String| SynthError::Parse {
        tool: "yosys",
        what,
        path: path.to_path_buf(),
        detail,
    };
    let json = serde_json::from_str(&text).map_err(|e| parse_err(e.to_string()))?;
    Ok((json, parse_err))
}

/// The whole design's `num_cells_by_type` from a Yosys `stat -json` file.
pub(crate) fn read_stat_cells(path: &Path) -> Result<BTreeMap<String, u64>> {
    let (json, parse_err) = read_yosys_json(path, "cell counts (stat -json)")?;
    let mut cells = BTreeMap::new();
    let mut add = |by_type: &serde_json::Value| -> Result<()> {
        let map = by_type
            .as_object()
            .ok_or_else(|| parse_err("num_cells_by_type is not an object".into()))?;
        for (k, v) in map {
            let n = v
                .as_u64()
                .ok_or_else(|| parse_err(format!("count of {k} is not a number")))?;
            *cells
                .entry(k.trim_start_matches('\\').to_owned())
                .or_insert(0) += n;
        }
        Ok(())
    };
    if let Some(by_type) = json.pointer("/design/num_cells_by_type") {
        add(by_type)?;
    } else {
        // A single-module design has no "design" summary: add up the modules.
        let modules = json
            .get("modules")
            .and_then(|m| m.as_object())
            .ok_or_else(|| parse_err("no \"design\" nor \"modules\" section".into()))?;
        for m in modules.values() {
            if let Some(by_type) = m.get("num_cells_by_type") {
                add(by_type)?;
            }
        }
    }
    Ok(cells)
}
