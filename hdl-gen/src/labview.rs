//! The LabVIEW FPGA package: the CLIP declaration (format 4.3) and the IP Integration Node notes for the VHDL core.
//!
//! The VHDL core ([`crate::vhdl`]) is itself the top level LabVIEW imports: std_logic ports,
//! no generics, synchronous active-high `rst`, clock enable `ce`, an entity name of at most 31
//! characters. Rules followed (NI's "Defining the IP Interface", NI's published CLIP files in
//! ni/flexrio-clips): `FormatVersion` 4.3; `TopLevelEntityAndArchitecture` with
//! `SynthesisModel`/`SimulationModel` (`Entity`, `Architecture`); each `ImplementationList/Path`
//! has a `Name`, exactly one is `<TopLevel/>`, only VHDL files are listed; every signal has
//! `HDLName`, `HDLType`, `Direction`, `SignalType`, `Description`, `DataType` in that order; the
//! clock is a `ToCLIP` `clock` of `<Boolean/>` with `FreqInHertz` in SI notation; `rst` is a
//! Boolean data terminal (a `reset` signal would be the global asynchronous reset of a Fabric
//! interface); data terminals name the clock in `RequiredClockDomain` and require the
//! single-cycle timed loop; FXP is `WordLength`, `IntegerWordLength` and `<Unsigned/>` when
//! unsigned; whole 8/16/32/64-bit codes are `<I16/>`, `<U32/>` and so on.

use crate::design::{Backend, Design};
use crate::error::{HdlError, Result};
use crate::interface::{Dir, Port};
use crate::names::MAX_ENTITY_NAME;
use std::fmt::Write;

/// The LabVIEW data type of a terminal, as the body of a CLIP `DataType` element.
pub fn labview_type(p: &Port) -> Result<String> {
    if p.width == 0 || p.width > 64 {
        return Err(HdlError::LabView(format!(
            "port `{}` is {} bits wide; a LabVIEW terminal holds 1 to 64",
            p.name, p.width
        )));
    }
    if p.width == 1 && p.frac == 0 && !p.signed {
        return Ok("<Boolean/>".into());
    }
    if p.frac == 0 && matches!(p.width, 8 | 16 | 32 | 64) {
        return Ok(format!(
            "<{}{}/>",
            if p.signed { "I" } else { "U" },
            p.width
        ));
    }
    let iwl = p.width as i64 - p.frac as i64;
    if !(-2048..=2047).contains(&iwl) {
        return Err(HdlError::LabView(format!(
            "port `{}`: integer word length {iwl} is outside LabVIEW's -2048..2047",
            p.name
        )));
    }
    Ok(format!(
        "<FXP><WordLength>{}</WordLength><IntegerWordLength>{iwl}</IntegerWordLength>{}</FXP>",
        p.width,
        if p.signed { "" } else { "<Unsigned/>" }
    ))
}

/// The terminal type in LabVIEW's own notation (`I16`, `FXP <+27,1>`, `Boolean`).
pub fn labview_type_name(p: &Port) -> Result<String> {
    let t = labview_type(p)?;
    Ok(if t == "<Boolean/>" {
        "Boolean".into()
    } else if t.starts_with("<FXP>") {
        format!(
            "FXP <{}{},{}>",
            if p.signed { "±" } else { "+" },
            p.width,
            p.width as i64 - p.frac as i64
        )
    } else {
        t.trim_matches(|c| c == '<' || c == '/' || c == '>')
            .to_string()
    })
}

fn hdl_type(width: u32) -> String {
    if width == 1 {
        "std_logic".into()
    } else {
        format!("std_logic_vector({} downto 0)", width - 1)
    }
}

/// `40.000000M`: a frequency in NI's SI notation.
pub fn si_hertz(hz: f64) -> String {
    for (scale, suffix) in [(1e9, "G"), (1e6, "M"), (1e3, "k")] {
        if hz >= scale {
            return format!("{:.6}{suffix}", hz / scale);
        }
    }
    format!("{hz:.6}")
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Checks what LabVIEW requires of the top level.
pub fn check(d: &Design) -> Result<()> {
    let name = &d.module().name;
    if name.len() > MAX_ENTITY_NAME {
        return Err(HdlError::LabView(format!(
            "entity name `{name}` is longer than LabVIEW's {MAX_ENTITY_NAME} characters"
        )));
    }
    let ports = d.ir.interface.ports();
    for needed in ["clk", "rst", "ce"] {
        if !ports
            .iter()
            .any(|p| p.name == needed && p.dir == Dir::Input)
        {
            return Err(HdlError::LabView(format!(
                "the top level needs an input `{needed}`"
            )));
        }
    }
    for p in &ports {
        labview_type(p)?;
    }
    Ok(())
}

/// The VHDL files of the package, top level first (relative to the `labview/` folder).
pub fn vhdl_files(d: &Design) -> Vec<String> {
    vec![format!("{}.vhd", d.module().name)]
}

/// Exactly how a terminal is wired in the FPGA VI, for the terminals where a reader could
/// guess wrong (reset, clock enable, the converters), with this design's numbers.
pub fn wiring(d: &Design, p: &Port) -> Option<String> {
    let i = &d.ir.interface;
    let base = p.name.split('_').take(2).collect::<Vec<_>>().join("_");
    Some(match base.as_str() {
        "rst" => "a Boolean data terminal, not the IP's reset signal: synchronous, active high, acts even while `ce` is low; power-up needs no reset (every register's initial value is its reset state, which the FPGA loads at configuration); wire False, or a Boolean that restarts the controller".to_string(),
        "ce" => "a Boolean data terminal, not the IP's enable signal: high, the core advances; low, nothing changes; wire True unless the loop must freeze the core".to_string(),
        "adc_code" => {
            let shift = 16i64 - i.adc_width as i64;
            if shift == 0 {
                format!("wire the AI I/O node's I16 raw code directly: `adc_code` is {} bits, the whole I16 (no shift)", i.adc_width)
            } else if shift > 0 {
                format!("the AI I/O node's I16 raw code shifted right arithmetically by {shift} (`Scale By Power Of 2` with -{shift}; the sign is kept, rounding toward minus infinity), then its low {} bits: `adc_code` is {} bits", i.adc_width, i.adc_width)
            } else {
                format!("`adc_code` is {} bits, wider than the AI node's I16: sign-extend the I16 code", i.adc_width)
            }
        }
        "dac_code" => {
            let shift = 16i64 - i.dac_width as i64;
            if shift == 0 {
                format!("wire directly to the AO I/O node's I16 raw code: `dac_code` is {} bits (no shift); write it when `dac_valid` is true", i.dac_width)
            } else if shift > 0 {
                format!("sign-extend the {}-bit `dac_code` to I16 and shift it left by {shift} (`Scale By Power Of 2` with {shift}) for the AO I/O node; write it when `dac_valid` is true", i.dac_width)
            } else {
                format!("`dac_code` is {} bits, wider than the AO node's I16: this design does not fit the AO node", i.dac_width)
            }
        }
        _ => return None,
    })
}

/// `labview/<module>_clip.xml`.
pub struct ClipDeclarationBackend;

impl Backend for ClipDeclarationBackend {
    fn name(&self) -> &'static str {
        "clip"
    }

    fn file_name(&self, d: &Design) -> String {
        format!("labview/{}_clip.xml", d.module().name)
    }

    fn emit(&self, d: &Design) -> Result<String> {
        check(d)?;
        let entity = &d.module().name;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\" ?>"
        );
        let _ = writeln!(
            o,
            "<!-- CLIP declaration of {entity}; generated by hdl-gen, do not edit. -->"
        );
        let _ = writeln!(o, "<CLIPDeclaration Name=\"{entity}\">");
        let _ = writeln!(o, "  <FormatVersion>4.3</FormatVersion>");
        let _ = writeln!(
            o,
            "  <Description>Saturated output-regulation vibration controller {entity}: one sample per strobe, busy {} clocks, strobes at least {} clocks apart.</Description>",
            d.ir.schedule.clocks_per_sample(),
            d.ir.schedule.min_sample_period()
        );
        let _ = writeln!(o, "  <TopLevelEntityAndArchitecture>");
        for model in ["SynthesisModel", "SimulationModel"] {
            let _ = writeln!(o, "    <{model}>\n      <Entity>{entity}</Entity>\n      <Architecture>rtl</Architecture>\n    </{model}>");
        }
        let _ = writeln!(o, "  </TopLevelEntityAndArchitecture>");
        let _ = writeln!(
            o,
            "  <SupportedDeviceFamilies>Virtex-5</SupportedDeviceFamilies>"
        );
        let _ = writeln!(o, "  <InterfaceList>\n    <Interface Name=\"LabVIEW\">\n      <InterfaceType>LabVIEW</InterfaceType>\n      <SignalList>");
        for p in d.ir.interface.ports() {
            let dir = match p.dir {
                Dir::Input => "ToCLIP",
                Dir::Output => "FromCLIP",
            };
            let _ = writeln!(o, "        <Signal Name=\"{}\">", p.name);
            let _ = writeln!(o, "          <HDLName>{}</HDLName>", p.name);
            let _ = writeln!(o, "          <HDLType>{}</HDLType>", hdl_type(p.width));
            let _ = writeln!(o, "          <Direction>{dir}</Direction>");
            let kind = if p.name == "clk" { "clock" } else { "data" };
            let _ = writeln!(o, "          <SignalType>{kind}</SignalType>");
            let description = match wiring(d, &p) {
                Some(w) => format!("{}: {w}", p.description),
                None => p.description.clone(),
            };
            let _ = writeln!(
                o,
                "          <Description>{}</Description>",
                xml_escape(&description)
            );
            let _ = writeln!(o, "          <DataType>{}</DataType>", labview_type(&p)?);
            if p.name == "clk" {
                let f = si_hertz(d.target.clock_hz);
                let _ = writeln!(o, "          <FreqInHertz>\n            <Max>{f}</Max>\n            <Min>{f}</Min>\n          </FreqInHertz>");
            } else {
                let _ = writeln!(
                    o,
                    "          <RequiredClockDomain>clk</RequiredClockDomain>"
                );
                let _ = writeln!(o, "          <UseInLabVIEWSingleCycleTimedLoop>Required</UseInLabVIEWSingleCycleTimedLoop>");
            }
            let _ = writeln!(o, "        </Signal>");
        }
        let _ = writeln!(
            o,
            "      </SignalList>\n    </Interface>\n  </InterfaceList>"
        );
        let _ = writeln!(o, "  <ImplementationList>");
        for (k, f) in vhdl_files(d).iter().enumerate() {
            let _ = writeln!(o, "    <Path Name=\"{f}\">");
            if k == 0 {
                let _ = writeln!(o, "      <TopLevel/>");
            }
            let _ = writeln!(o, "      <SimulationFileList>\n        <SimulationModelType>Same as synthesis</SimulationModelType>\n      </SimulationFileList>\n    </Path>");
        }
        let _ = writeln!(o, "  </ImplementationList>");
        let _ = writeln!(o, "  <NumberOfDCMsNeeded>0</NumberOfDCMsNeeded>\n  <NumberOfMMCMsNeeded>0</NumberOfMMCMsNeeded>\n  <NumberOfBufGsNeeded>0</NumberOfBufGsNeeded>");
        let _ = writeln!(o, "</CLIPDeclaration>");
        Ok(o)
    }
}

/// `labview/IPIN.md`: what the IP Integration Node wizard asks for, answered for this design.
pub struct IpinNotesBackend;

impl Backend for IpinNotesBackend {
    fn name(&self) -> &'static str {
        "ipin"
    }

    fn file_name(&self, _d: &Design) -> String {
        "labview/IPIN.md".into()
    }

    fn emit(&self, d: &Design) -> Result<String> {
        check(d)?;
        let entity = &d.module().name;
        let s = &d.ir.schedule;
        let clock_mhz = d.target.clock_hz / 1e6;
        let period = d.target.sample_period_clocks;
        let mut o = String::new();
        let _ = writeln!(o, "# {entity}: the IP Integration Node, answered\n");
        let _ = writeln!(o, "Generated by hdl-gen; do not edit. The VHDL core `{entity}.vhd` is the top level (VHDL-93, `ieee.numeric_std`, std_logic ports, no generics). Place the node inside a single-cycle timed loop (SCTL) on the {clock_mhz} MHz clock.\n");
        let _ = writeln!(o, "| wizard page | answer |\n| --- | --- |");
        let _ = writeln!(o, "| Name and Source | add `{entity}.vhd` first (LabVIEW takes the first file as the top level); no other file is needed |");
        let _ = writeln!(o, "| Entity, Architecture, and Targets | entity `{entity}`, architecture `rtl`; Virtex-5 (PXI-7852R) |");
        let _ = writeln!(o, "| Generics and Support File Generation | no generics |");
        let _ = writeln!(o, "| Clock and Enable Signals | clock `clk` = the SCTL clock ({clock_mhz} MHz); no enable signal: `ce` is a Boolean terminal (below), wired True |");
        let _ = writeln!(o, "| Reset Signals and Behavior | no reset signal: `rst`, synchronous, active high, is a Boolean terminal (below), wired False or to a restart Boolean; power-up needs no reset |");
        let _ = writeln!(o, "| IP Terminals | the table below |\n");
        let _ = writeln!(
            o,
            "| terminal | direction | LabVIEW type | meaning |\n| --- | --- | --- | --- |"
        );
        for p in d.ir.interface.ports() {
            if p.name == "clk" {
                continue;
            }
            let dir = match p.dir {
                Dir::Input => "input",
                Dir::Output => "output",
            };
            let _ = writeln!(
                o,
                "| `{}` | {dir} | {} | {} |",
                p.name,
                labview_type_name(&p)?,
                p.description
            );
        }
        let _ = writeln!(o, "\n## Wiring reset, clock enable and the converters\n");
        for p in d.ir.interface.ports() {
            if let Some(w) = wiring(d, &p) {
                let _ = writeln!(o, "- `{}`: {w}.", p.name);
            }
        }
        let _ = writeln!(o, "\n## The sample protocol\n");
        let _ = writeln!(o, "- Drive `sample` high for exactly one SCTL iteration per control period: a counter in the SCTL that wraps every {period} clocks ({} s at {clock_mhz} MHz) and pulses `sample` on its wrap.", period as f64 / d.target.clock_hz);
        let _ = writeln!(o, "- On that clock the core latches `adc_code` (wire the AI0 I/O node's I16 code of the same iteration), shows the previous sample's result on `dac_code` from the next clock on, with `dac_valid` high for one enabled clock (wire `dac_code` to the AO0 I/O node when `dac_valid` is true), and computes for {} clocks with `busy` high.", s.clocks_per_sample());
        let _ = writeln!(o, "- Strobes at least {} clocks apart are all accepted; a strobe while `busy` is ignored and sets the sticky `overrun` (cleared by `rst`).", s.min_sample_period());
        let _ = writeln!(o, "- `enable` low: `dac_code` shows the offset code, the observer keeps running with u_applied = 0, the T0 counter restarts and phi returns to 1 (shown one sample later); `phi1`, `phi2` are the saturation scalings as fixed-point words; `in_si`, `h_saturated`, `f_saturated` are status flags for the front panel.");
        if let Some(b) = &d.ir.bank {
            let _ = writeln!(o, "\n## Retuning at run time (the coefficient bank)\n");
            let _ = writeln!(o, "The coefficients are {} words in a bank at host addresses 0..{} (`{entity}.json`, `bank.words`); reset loads the set the core was built with (`coef_id` = {:#010x}). `design_id` = {:#010x} identifies this build: check it before writing a set.\n", b.words.len(), b.addresses - 1, b.reset_id, b.design_id);
            let _ = writeln!(o, "1. On the host: `avc-hdl coefficients NEW.toml --for {entity}.json --out image.csv` proves the new design in this hardware's formats (or refuses it, naming the coefficient or signal) and prints the `coef_id` the core will show.");
            let _ = writeln!(o, "2. The host VI reads `image.csv` with Read Delimited Spreadsheet (skip the first row; column 0 is the address, column 1 the 32-bit word) and sends the pairs to the FPGA, e.g. through a host-to-target DMA FIFO.");
            let _ = writeln!(o, "3. In the SCTL, one pair per iteration: `coef_we` true, `coef_addr` = address, `coef_data` = word. Writes go to a shadow set and may come at any time, also while `busy`.");
            let _ = writeln!(o, "4. After the last word, pulse `coef_commit` for one iteration. The whole set becomes active at the next accepted `sample` strobe (`coef_pending` is true until then), so no sample mixes two sets; `coef_id` shows the new set's CRC-32 {} clocks later. Commit only a complete image: a partial set has no proof.", b.addresses + 1);
            let _ = writeln!(o, "5. Retune at most every few hundred samples (a frequency change, not every sample): the family's one bit of switch headroom is measured with switches at least 200 samples apart.");
        }
        if d.ir.interface.state_guard {
            let _ = writeln!(o, "\nThe guard on the switching transient: every observer state write saturates to its format instead of wrapping. For one coefficient set running from reset the plan proves it never acts; if it ever does (a set that makes the observer grow, or a switch whose transient passes the formats), the sample's state is clamped, the sticky `state_clamped` goes true as the new state commits (the clock `busy` falls) and `state_clamps` counts such samples (it stops at {}); `rst` clears both. Read them on the front panel: a true `state_clamped` means the controller's output since then is not the proven one.", avc_plan::guard::MAX_STATE_CLAMPS);
        }
        if let Some(t) = &d.ir.table {
            ipin_table(&mut o, t, entity);
        }
        let _ = writeln!(o, "\nNot checked here: the ISE 14.7 compile itself. The VHDL is analysed with GHDL (`--std=93`) and run bit for bit against the fixed-point model by the tool's tests.");
        Ok(o)
    }
}

/// The IPIN.md section of the on-chip table and the self-tuning selector.
fn ipin_table(o: &mut String, t: &crate::table::TableLayout, entity: &str) {
    let n = t.members.len();
    let _ = writeln!(o, "\n## The coefficient table and self-tuning\n");
    let _ = writeln!(o, "Every family member's image is stored on chip ({n} members by ascending frequency, `{entity}.json`, `table.members`; {} block RAM(s)). Member {} ({}) is active after reset.\n", t.block_rams, t.reset, t.members[t.reset].label);
    let _ = writeln!(o, "- Pulse `member_load` for one iteration with `member_select` = k: the core copies member k into the shadow ({} clocks, one word per enabled clock) and commits it; it becomes active at the next accepted `sample` strobe as a host commit does, so no sample mixes two members. `member_active` shows the active set's member ({n}: a set the host wrote through `coef_we`), `coef_id` its CRC-32. Loads may come at any clock, also while `busy`; a new `member_load` restarts a load in progress.", t.addresses + 1);
    let _ = writeln!(
        o,
        "- While a load runs, host writes (`coef_we`) are ignored and no set is applied."
    );
    let _ = writeln!(o, "- `member_select` of {n} or more with `member_load`: ignored (nothing is loaded) and the sticky `member_invalid` is set (cleared by `rst`).");
    if let Some(u) = &t.tuning {
        let _ = writeln!(o, "- `auto_tune` true: the core picks the member itself. Once per accepted strobe it reads the observer's disturbance estimate (the exosystem state, shifted right by {} and saturated to 18 bits), low-passes it (two shift-and-add sections), and counts samples between its zero crossings (Schmitt thresholds +-{}) over the last {} half periods: `frequency_estimate` is that count (0 while there is none), so the disturbance frequency is {} x fs / (2 x `frequency_estimate`) = {:.0} / `frequency_estimate` Hz at fs = {} Hz. It switches to the nearest member once the estimate has been past the midpoint to it by {} Hz for {} samples, and loads it as `member_load` does. The step is pipelined over the enabled clocks after the strobe: `frequency_estimate` changes {} clocks after the strobe's clock, and a member the selector picks starts its load {} clocks after it. `member_load` from the host takes precedence on its clock.", u.shift, u.schmitt, u.half_periods, u.half_periods, u.half_periods as f64 * u.sample_rate_hz / 2.0, u.sample_rate_hz, u.hysteresis_hz, u.settle_samples, crate::lower_rtl::TUNING_ESTIMATE_EDGES, crate::lower_rtl::TUNING_SELECT_EDGES + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn port(width: u32, signed: bool, frac: i32) -> Port {
        Port {
            name: "x".into(),
            dir: Dir::Output,
            width,
            signed,
            frac,
            description: String::new(),
        }
    }

    #[test]
    fn terminal_types_follow_ni() {
        assert_eq!(labview_type(&port(1, false, 0)).unwrap(), "<Boolean/>");
        assert_eq!(labview_type(&port(16, true, 0)).unwrap(), "<I16/>");
        assert_eq!(labview_type(&port(32, false, 0)).unwrap(), "<U32/>");
        assert_eq!(
            labview_type(&port(27, false, 26)).unwrap(),
            "<FXP><WordLength>27</WordLength><IntegerWordLength>1</IntegerWordLength><Unsigned/></FXP>"
        );
        assert_eq!(
            labview_type(&port(12, true, 0)).unwrap(),
            "<FXP><WordLength>12</WordLength><IntegerWordLength>12</IntegerWordLength></FXP>"
        );
        assert!(labview_type(&port(65, true, 0)).is_err());
        assert_eq!(
            labview_type_name(&port(27, false, 26)).unwrap(),
            "FXP <+27,1>"
        );
        assert_eq!(si_hertz(40e6), "40.000000M");
    }
}
