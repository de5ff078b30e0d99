//! Runs Yosys and nextpnr-ecp5 on generated HDL and parses resource and timing figures.
//!
//! * [`synth_xilinx`]: Yosys `synth_xilinx` for the Virtex-5 (`xc5v`, the PXI-7852R's LX50) or
//!   7-series; cell counts (LUT, FF, DSP48E/DSP48E1, carry, RAM).
//! * [`synth_generic`]: a generic gate-level Verilog netlist, for gate-level simulation.
//! * [`sta_xc7`]: Yosys' logic-only static timing estimate on a 7-series netlist.
//! * [`pnr_ecp5`]: real placement and routing with nextpnr-ecp5 (YoWASP build); Fmax, critical
//!   path and utilisation.
//!
//! No flow here uses `-abc9`: Yosys 0.23's abc9 flow drops DSP48E1 cascade links.

mod ecp5;
mod error;
mod netlist;
mod run;
mod sta;
mod xilinx;

pub use ecp5::{
    nextpnr_version, pnr_ecp5, pnr_ecp5_on, pnr_ecp5_seeded, CriticalPath, Ecp5Device, PathStep,
    PnrStats, Utilisation,
};
pub use error::{Result, SynthError};
pub use netlist::{sim_netlist, NetlistTarget};
pub use sta::{sta_xc7, StaPath, StaStep};
pub use xilinx::{synth_generic, synth_xilinx, XilinxFamily, XilinxStats};

use std::path::Path;
use std::process::Command;

/// Install hint for Yosys / Verilator (Debian packages).
pub(crate) const YOSYS_HINT: &str = "apt-get install yosys";

/// The first line of `yosys -V`, e.g. `Yosys 0.23 (git sha1 7ce5011c24b)`.
pub fn yosys_version() -> Result<String> {
    let mut cmd = Command::new("yosys");
    cmd.arg("-V");
    let out = run::run("yosys", YOSYS_HINT, cmd, Path::new("."), None)?;
    first_line("yosys", &out.stdout)
}

pub(crate) fn first_line(tool: &'static str, bytes: &[u8]) -> Result<String> {
    let text = String::from_utf8_lossy(bytes);
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .map(str::to_owned)
        .ok_or_else(|| SynthError::Parse {
            tool,
            what: "version",
            path: "<stdout>".into(),
            detail: "empty output".into(),
        })
}

/// The module names declared in a Verilog file, in order of appearance.
pub fn verilog_modules(verilog: &Path) -> Result<Vec<String>> {
    let text = std::fs::read_to_string(verilog)
        .map_err(|e| SynthError::io("reading Verilog", verilog, e))?;
    Ok(strip_comments(&text)
        .lines()
        .filter_map(|l| {
            let rest = l.trim_start().strip_prefix("module")?;
            if !rest.starts_with(|c: char| c.is_whitespace()) {
                return None;
            }
            let name: String = rest
                .trim_start()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '$')
                .collect();
            (!name.is_empty()).then_some(name)
        })
        .collect())
}

/// The top module of a Verilog file: the one declared module that no other module instantiates
/// (the last such when several are unreferenced).
pub fn top_module(verilog: &Path) -> Result<String> {
    let modules = verilog_modules(verilog)?;
    let text = std::fs::read_to_string(verilog)
        .map_err(|e| SynthError::io("reading Verilog", verilog, e))?;
    let code = strip_comments(&text);
    let words: Vec<&str> = code
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '$'))
        .filter(|w| !w.is_empty())
        .collect();
    let instantiated = |m: &str| {
        words
            .windows(2)
            .any(|w| w[1] == m && w[0] != "module" && w[0] != "endmodule")
    };
    modules
        .iter()
        .rev()
        .find(|m| !instantiated(m))
        .or(modules.last())
        .cloned()
        .ok_or_else(|| SynthError::Input {
            path: verilog.to_path_buf(),
            detail: "no `module` declaration found".into(),
        })
}

/// Verilog text with `//` and `/* */` comments blanked out (string literals are not special-cased).
fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, chars.peek()) {
            ('/', Some('/')) => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            ('/', Some('*')) => {
                chars.next();
                let mut prev = ' ';
                for c in chars.by_ref() {
                    if c == '\n' {
                        out.push('\n');
                    }
                    if prev == '*' && c == '/' {
                        break;
                    }
                    prev = c;
                }
                out.push(' ');
            }
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_top_module_ignoring_comments_and_instances() {
        let dir = std::env::temp_dir().join(format!("avc-synth-top-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.v");
        std::fs::write(
            &f,
            "// module fake\nmodule leaf(input a); endmodule\n/* module other */\nmodule top_x(input a);\n  leaf u0(.a(a));\nendmodule\n",
        )
        .unwrap();
        assert_eq!(verilog_modules(&f).unwrap(), vec!["leaf", "top_x"]);
        assert_eq!(top_module(&f).unwrap(), "top_x");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
