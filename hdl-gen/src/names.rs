//! The one name legaliser for every HDL identifier: legal in Verilog-2001, SystemVerilog and VHDL-93, never reserved, never a port.

use crate::error::{HdlError, Result};

/// LabVIEW's limit on a top-level entity name (and so on the module name).
pub const MAX_ENTITY_NAME: usize = 31;

/// Reserved words of Verilog-2001, SystemVerilog-2017 and VHDL-93 (lower case; VHDL is
/// case-insensitive and every legal name here is lower case).
const RESERVED: &[&str] = &[
    // the VHDL printer's helper functions
    "vh_u1",
    "vh_b2u",
    "vh_sel",
    "vh_is1",
    // VHDL-93
    "abs",
    "access",
    "after",
    "alias",
    "all",
    "and",
    "architecture",
    "array",
    "assert",
    "attribute",
    "begin",
    "block",
    "body",
    "buffer",
    "bus",
    "case",
    "component",
    "configuration",
    "constant",
    "disconnect",
    "downto",
    "else",
    "elsif",
    "end",
    "entity",
    "exit",
    "file",
    "for",
    "function",
    "generate",
    "generic",
    "group",
    "guarded",
    "if",
    "impure",
    "in",
    "inertial",
    "inout",
    "is",
    "label",
    "library",
    "linkage",
    "literal",
    "loop",
    "map",
    "mod",
    "nand",
    "new",
    "next",
    "nor",
    "not",
    "null",
    "of",
    "on",
    "open",
    "or",
    "others",
    "out",
    "package",
    "port",
    "postponed",
    "procedure",
    "process",
    "pure",
    "range",
    "record",
    "register",
    "reject",
    "rem",
    "report",
    "return",
    "rol",
    "ror",
    "select",
    "severity",
    "signal",
    "shared",
    "sla",
    "sll",
    "sra",
    "srl",
    "subtype",
    "then",
    "to",
    "transport",
    "type",
    "unaffected",
    "units",
    "until",
    "use",
    "variable",
    "wait",
    "when",
    "while",
    "with",
    "xnor",
    "xor",
    // VHDL names a top level must not take (standard packages, libraries, types)
    "std",
    "ieee",
    "work",
    "std_logic",
    "std_logic_vector",
    "signed",
    "unsigned",
    "boolean",
    "integer",
    "natural",
    "bit",
    "rising_edge",
    "to_integer",
    "numeric_std",
    // Verilog-2001
    "always",
    "assign",
    "automatic",
    "buf",
    "bufif0",
    "bufif1",
    "casex",
    "casez",
    "cell",
    "cmos",
    "config",
    "deassign",
    "default",
    "defparam",
    "design",
    "disable",
    "edge",
    "endcase",
    "endconfig",
    "endfunction",
    "endgenerate",
    "endmodule",
    "endprimitive",
    "endspecify",
    "endtable",
    "endtask",
    "event",
    "force",
    "forever",
    "fork",
    "genvar",
    "highz0",
    "highz1",
    "ifnone",
    "incdir",
    "include",
    "initial",
    "input",
    "instance",
    "join",
    "large",
    "liblist",
    "localparam",
    "macromodule",
    "medium",
    "module",
    "negedge",
    "nmos",
    "noshowcancelled",
    "notif0",
    "notif1",
    "output",
    "parameter",
    "pmos",
    "posedge",
    "primitive",
    "pull0",
    "pull1",
    "pulldown",
    "pullup",
    "pulsestyle_onevent",
    "pulsestyle_ondetect",
    "rcmos",
    "real",
    "realtime",
    "reg",
    "release",
    "repeat",
    "rnmos",
    "rpmos",
    "rtran",
    "rtranif0",
    "rtranif1",
    "scalared",
    "showcancelled",
    "small",
    "specify",
    "specparam",
    "strong0",
    "strong1",
    "supply0",
    "supply1",
    "table",
    "task",
    "time",
    "tran",
    "tranif0",
    "tranif1",
    "tri",
    "tri0",
    "tri1",
    "triand",
    "trior",
    "trireg",
    "vectored",
    "wand",
    "weak0",
    "weak1",
    "wire",
    "wor",
    // SystemVerilog-2017 additions
    "accept_on",
    "alias",
    "always_comb",
    "always_ff",
    "always_latch",
    "assert",
    "assume",
    "before",
    "bind",
    "bins",
    "binsof",
    "break",
    "byte",
    "chandle",
    "checker",
    "class",
    "clocking",
    "const",
    "constraint",
    "context",
    "continue",
    "cover",
    "covergroup",
    "coverpoint",
    "cross",
    "dist",
    "do",
    "endchecker",
    "endclass",
    "endclocking",
    "endgroup",
    "endinterface",
    "endpackage",
    "endprogram",
    "endproperty",
    "endsequence",
    "enum",
    "eventually",
    "expect",
    "export",
    "extends",
    "extern",
    "final",
    "first_match",
    "foreach",
    "forkjoin",
    "global",
    "iff",
    "ignore_bins",
    "illegal_bins",
    "implements",
    "implies",
    "import",
    "inside",
    "int",
    "interconnect",
    "interface",
    "intersect",
    "join_any",
    "join_none",
    "let",
    "local",
    "logic",
    "longint",
    "matches",
    "modport",
    "nettype",
    "nexttime",
    "null",
    "packed",
    "priority",
    "program",
    "property",
    "protected",
    "pure",
    "rand",
    "randc",
    "randcase",
    "randsequence",
    "ref",
    "reject_on",
    "restrict",
    "s_always",
    "s_eventually",
    "s_nexttime",
    "s_until",
    "s_until_with",
    "sequence",
    "shortint",
    "shortreal",
    "soft",
    "solve",
    "static",
    "string",
    "strong",
    "struct",
    "super",
    "sync_accept_on",
    "sync_reject_on",
    "tagged",
    "this",
    "throughout",
    "timeprecision",
    "timeunit",
    "type",
    "typedef",
    "union",
    "unique",
    "unique0",
    "until",
    "until_with",
    "untyped",
    "uwire",
    "var",
    "virtual",
    "void",
    "wait_order",
    "weak",
    "wildcard",
    "within",
];

pub fn is_reserved(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    RESERVED.contains(&lower.as_str())
}

/// Why `name` is not a legal identifier in every HDL, or None when it is.
pub fn illegal_reason(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("it is empty".into());
    }
    if !name.starts_with(|c: char| c.is_ascii_lowercase()) {
        return Some("it must start with a lower-case letter".into());
    }
    if let Some(c) = name
        .chars()
        .find(|&c| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'))
    {
        return Some(format!("`{c}` is not a lower-case letter, digit or `_`"));
    }
    if name.contains("__") || name.ends_with('_') {
        return Some("VHDL forbids `__` and a trailing `_`".into());
    }
    if is_reserved(name) {
        return Some("it is a reserved word of Verilog, SystemVerilog or VHDL".into());
    }
    None
}

/// Checks a name the generator made (a register, a wire): a failure is a bug in the generator.
pub fn internal(name: &str) -> Result<String> {
    match illegal_reason(name) {
        None => Ok(name.to_string()),
        Some(why) => Err(HdlError::Ir(format!(
            "generated identifier `{name}` is illegal: {why}"
        ))),
    }
}

/// The module (and VHDL entity) name for a spec name: lower case, `-` and other characters
/// become `_`, runs of `_` collapse, a leading digit gets `avc_`, a reserved word or a port
/// name gets `_ctl`. Refused when the result exceeds LabVIEW's 31 characters.
pub fn module_name(spec_name: &str, ports: &[&str]) -> Result<String> {
    let mut s = String::new();
    for ch in spec_name.chars() {
        let ch = if ch.is_ascii_alphanumeric() {
            ch.to_ascii_lowercase()
        } else {
            '_'
        };
        if !(ch == '_' && (s.ends_with('_') || s.is_empty())) {
            s.push(ch);
        }
    }
    let mut s = s.trim_end_matches('_').to_string();
    if !s.starts_with(|c: char| c.is_ascii_lowercase()) {
        s = if s.is_empty() {
            "avc".into()
        } else {
            format!("avc_{s}")
        };
    }
    if is_reserved(&s) || ports.contains(&s.as_str()) {
        s.push_str("_ctl");
    }
    if s.len() > MAX_ENTITY_NAME {
        return Err(HdlError::Name {
            name: spec_name.to_string(),
            reason: format!(
                "the module name `{s}` has {} characters; LabVIEW FPGA allows at most {MAX_ENTITY_NAME} for a top-level entity: shorten `name` in the spec",
                s.len()
            ),
        });
    }
    debug_assert!(illegal_reason(&s).is_none(), "{s}");
    Ok(s)
}

/// The module name of one hardware variant of a spec: [`module_name`] of the spec's name, then
/// `_k<N>` for N shared multipliers or `_kall` for one per product. One spec generated two ways
/// (`--multipliers 1` and `all`) thus gets two entity names, which NI requires of two IP in one
/// project (error -61241); the suffix is the multiplier count because that is what `generate`
/// and `report` vary. Refused over LabVIEW's 31 characters, naming both parts.
pub fn variant_module_name(
    spec_name: &str,
    multipliers: Option<usize>,
    ports: &[&str],
) -> Result<String> {
    let base = module_name(spec_name, ports)?;
    let variant = match multipliers {
        Some(n) => format!("k{n}"),
        None => "kall".to_string(),
    };
    let s = format!("{base}_{variant}");
    if s.len() > MAX_ENTITY_NAME {
        return Err(HdlError::Name {
            name: spec_name.to_string(),
            reason: format!(
                "the module name `{s}` (the spec's name and the multiplier variant `_{variant}`) has {} characters; LabVIEW FPGA allows at most {MAX_ENTITY_NAME} for a top-level entity: shorten `name` in the spec to at most {} characters",
                s.len(),
                MAX_ENTITY_NAME - variant.len() - 1
            ),
        });
    }
    debug_assert!(illegal_reason(&s).is_none(), "{s}");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_names_become_legal_module_names() {
        let ports = ["clk", "rst", "sample"];
        for (spec, module) in [
            ("paper-10hz", "paper_10hz"),
            ("Paper 10 Hz", "paper_10_hz"),
            ("10hz", "avc_10hz"),
            ("a__b-", "a_b"),
            ("module", "module_ctl"),
            ("entity", "entity_ctl"),
            ("logic", "logic_ctl"),
            ("clk", "clk_ctl"),
            ("_", "avc"),
            ("signal", "signal_ctl"),
        ] {
            let got = module_name(spec, &ports).unwrap();
            assert_eq!(got, module, "{spec}");
            assert_eq!(illegal_reason(&got), None);
        }
    }

    #[test]
    fn variants_of_one_spec_get_distinct_names_within_31_characters() {
        assert_eq!(
            variant_module_name("paper-10hz", Some(1), &[]).unwrap(),
            "paper_10hz_k1"
        );
        assert_eq!(
            variant_module_name("paper-10hz", None, &[]).unwrap(),
            "paper_10hz_kall"
        );
        let name = "a".repeat(26);
        assert_eq!(variant_module_name(&name, None, &[]).unwrap().len(), 31);
        let e = variant_module_name(&format!("{name}b"), None, &[]).unwrap_err();
        assert!(e.to_string().contains("at most 26 characters"), "{e}");
    }

    #[test]
    fn too_long_is_refused_with_the_reason() {
        let e = module_name("a-very-long-controller-name-for-the-rig-x", &[]).unwrap_err();
        assert!(e.to_string().contains("at most 31"), "{e}");
    }

    #[test]
    fn reserved_and_malformed_internal_names_are_bugs() {
        assert!(internal("dp_r0").is_ok());
        assert!(internal("begin").is_err());
        assert!(internal("a__b").is_err());
        assert!(internal("Busy").is_err());
    }
}
