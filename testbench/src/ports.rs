//! Plain description of a Verilated top module's ports, from which the C++ shim is generated.

use crate::error::{Result, TbError};

/// Direction of a top-level port.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dir {
    /// Driven by the testbench.
    In,
    /// Driven by the design.
    Out,
}

/// One top-level port. Widths are 1..=64 bits; values cross the FFI as `i64`
/// (masked to `width` on input, sign-extended on read when `signed`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Port {
    pub name: String,
    pub dir: Dir,
    pub width: u32,
    pub signed: bool,
}

impl Port {
    /// An input port.
    pub fn input(name: impl Into<String>, width: u32, signed: bool) -> Self {
        Port {
            name: name.into(),
            dir: Dir::In,
            width,
            signed,
        }
    }

    /// An output port.
    pub fn output(name: impl Into<String>, width: u32, signed: bool) -> Self {
        Port {
            name: name.into(),
            dir: Dir::Out,
            width,
            signed,
        }
    }

    /// Whether this input port is one of the ADC inputs that `run_sample` drives:
    /// named `adc_code` or `adc_code<suffix>` (e.g. `adc_code_1`).
    pub fn is_adc_input(&self) -> bool {
        self.dir == Dir::In && self.name.starts_with("adc_code")
    }
}

/// A register or wire inside the top module, read through Verilator's `--public-flat-rw`
/// as `rootp-><top>__DOT__<name>` (no change to the Verilog). Widths are 1..=64 bits; the
/// value crosses the FFI as `i64`, masked to `width`, sign-extended when `signed` (the
/// netlist's internal signals carry no signedness: the caller says how to read the bits).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct InternalSignal {
    pub name: String,
    pub width: u32,
    pub signed: bool,
    /// For an unpacked array (a ROM): the element read, and for an element wider than 64 bits
    /// the 32-bit word of it (0 = least significant). None: the whole signal.
    pub element: Option<(u32, Option<u32>)>,
}

impl InternalSignal {
    pub fn new(name: impl Into<String>, width: u32, signed: bool) -> Self {
        InternalSignal {
            name: name.into(),
            width,
            signed,
            element: None,
        }
    }

    /// Element `index` of the array `name` (its rows `width` <= 64 bits wide, unsigned).
    pub fn element(name: impl Into<String>, width: u32, index: u32) -> Self {
        InternalSignal {
            element: Some((index, None)),
            ..InternalSignal::new(name, width, false)
        }
    }

    /// 32-bit word `word` of element `index` of the array `name` (rows wider than 64 bits).
    pub fn element_word(name: impl Into<String>, index: u32, word: u32) -> Self {
        InternalSignal {
            element: Some((index, Some(word))),
            ..InternalSignal::new(name, 32, false)
        }
    }

    /// Checks the name is one the shim can spell and the width one it can read.
    pub fn validate(&self, top: &str) -> Result<()> {
        let err = |reason: String| TbError::Interface {
            top: top.to_string(),
            reason,
        };
        if !is_identifier(&self.name) {
            return Err(err(format!(
                "internal signal name `{}` is not a plain identifier without `__`",
                self.name
            )));
        }
        if !(1..=64).contains(&self.width) {
            return Err(err(format!(
                "internal signal `{}` is {} bits wide; supported widths are 1..=64",
                self.name, self.width
            )));
        }
        Ok(())
    }
}

/// Checks a list of internal signals: each valid, none listed twice.
pub fn validate_internals(top: &str, signals: &[InternalSignal]) -> Result<()> {
    for (i, s) in signals.iter().enumerate() {
        s.validate(top)?;
        if signals[..i]
            .iter()
            .any(|q| q.name == s.name && q.element == s.element)
        {
            return Err(TbError::Interface {
                top: top.to_string(),
                reason: format!("internal signal `{}` is listed twice", s.name),
            });
        }
    }
    Ok(())
}

/// The ports of a top module, in the order used for port indices and for the
/// output vector of `run_sample` (which lists output ports only, in this order).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TopInterface {
    pub top: String,
    pub ports: Vec<Port>,
}

impl TopInterface {
    /// Index of the port called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.ports.iter().position(|p| p.name == name)
    }

    /// The port called `name`.
    pub fn port(&self, name: &str) -> Option<&Port> {
        self.ports.iter().find(|p| p.name == name)
    }

    /// Output ports in order (the layout of `run_sample`'s output vector).
    pub fn outputs(&self) -> impl Iterator<Item = &Port> {
        self.ports.iter().filter(|p| p.dir == Dir::Out)
    }

    /// ADC input ports in order (the layout of `run_sample`'s input slice).
    pub fn adc_inputs(&self) -> impl Iterator<Item = &Port> {
        self.ports.iter().filter(|p| p.is_adc_input())
    }

    /// Whether the interface has what `run_sample` needs: an input `sample`
    /// and an output `busy`.
    pub fn supports_run_sample(&self) -> bool {
        let has = |n: &str, d: Dir| self.ports.iter().any(|p| p.name == n && p.dir == d);
        has("sample", Dir::In) && has("busy", Dir::Out)
    }

    /// Checks that the interface can be turned into a shim: identifier names,
    /// unique ports, widths 1..=64, and a 1-bit input `clk`.
    pub fn validate(&self) -> Result<()> {
        let err = |reason: String| TbError::Interface {
            top: self.top.clone(),
            reason,
        };
        if !is_identifier(&self.top) {
            return Err(err(format!(
                "top module name `{}` is not a plain identifier",
                self.top
            )));
        }
        for (i, p) in self.ports.iter().enumerate() {
            if !is_identifier(&p.name) {
                return Err(err(format!(
                    "port {i} name `{}` is not a plain identifier",
                    p.name
                )));
            }
            if !(1..=64).contains(&p.width) {
                return Err(err(format!(
                    "port `{}` is {} bits wide; supported widths are 1..=64",
                    p.name, p.width
                )));
            }
            if self.ports[..i].iter().any(|q| q.name == p.name) {
                return Err(err(format!("port `{}` is listed twice", p.name)));
            }
        }
        match self.port("clk") {
            Some(p) if p.dir == Dir::In && p.width == 1 => Ok(()),
            Some(_) => Err(err("port `clk` must be a 1-bit input".into())),
            None => Err(err("there is no `clk` input port".into())),
        }
    }
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        // Verilator escapes `__` in names, so such a port would not be found by the shim.
        && !s.contains("__")
}
