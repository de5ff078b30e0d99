//! What a Verilog file declares, read by Verilator's own parser (`--xml-only`): the top module's ports and variables, checked against the interface a harness needs before anything is built.
//!
//! A user's `--rtl` file may lack the module, have other ports, or not parse; Verilator's
//! full build would then fail with pages of compiler output. This reads the file once with
//! Verilator's front end (a fraction of a second, no C++), and turns each of those cases into
//! one sentence naming the port or the first error.

use crate::error::{io_err, Result, TbError};
use crate::ports::{Dir, TopInterface};
use std::path::Path;
use std::process::Command;

/// One variable of the top module as Verilator reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Var {
    pub name: String,
    /// Port direction (None: an internal variable).
    pub dir: Option<Dir>,
    /// Packed width in bits (1 for a scalar).
    pub width: u32,
    pub signed: bool,
    /// Unpacked array length (None: not an array).
    pub depth: Option<u32>,
}

/// The top module of a file.
#[derive(Debug, Clone, Default)]
pub struct ModuleInfo {
    pub vars: Vec<Var>,
}

impl ModuleInfo {
    pub fn var(&self, name: &str) -> Option<&Var> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// The first way the module's ports differ from `iface` (one sentence), or None.
    pub fn port_difference(&self, iface: &TopInterface) -> Option<String> {
        let dir_name = |d: Dir| match d {
            Dir::In => "input",
            Dir::Out => "output",
        };
        for p in &iface.ports {
            let Some(v) = self.var(&p.name).filter(|v| v.dir.is_some()) else {
                return Some(format!(
                    "port `{}` ({} of {} bits) is missing",
                    p.name,
                    dir_name(p.dir),
                    p.width
                ));
            };
            let dir = v.dir.unwrap_or(p.dir);
            if dir != p.dir {
                return Some(format!(
                    "port `{}` is an {}, the design's is an {}",
                    p.name,
                    dir_name(dir),
                    dir_name(p.dir)
                ));
            }
            if v.width != p.width || v.depth.is_some() {
                return Some(format!(
                    "port `{}` is {} bits wide, the design's is {}",
                    p.name, v.width, p.width
                ));
            }
        }
        self.vars
            .iter()
            .filter(|v| v.dir.is_some())
            .find(|v| iface.port(&v.name).is_none())
            .map(|v| {
                format!(
                    "port `{}` is not one of the design's ports ({})",
                    v.name,
                    iface
                        .ports
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
    }
}

/// Why a file cannot be checked against the design.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// Verilator's front end rejected the file: its first error line.
    DoesNotParse(String),
    /// No module of that name in the file.
    NoModule(String),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::DoesNotParse(e) => write!(f, "does not parse: {e}"),
            Refusal::NoModule(m) => write!(f, "has no module `{m}`"),
        }
    }
}

/// Reads the module `top` of `verilog` with Verilator's front end, working in `work` (which it
/// creates and leaves behind for the caller to remove). `Ok(Err(..))` is a file the design cannot
/// be checked against; `Err` is a tool that could not run.
pub fn inspect(
    verilog: &str,
    top: &str,
    work: &Path,
) -> Result<std::result::Result<ModuleInfo, Refusal>> {
    std::fs::create_dir_all(work).map_err(io_err(format!("creating {}", work.display())))?;
    let file = work.join("input.v");
    std::fs::write(&file, verilog).map_err(io_err(format!("writing {}", file.display())))?;
    let xml = work.join("input.xml");
    let out = Command::new("verilator")
        .args(["--xml-only", "-Wno-fatal", "-Wno-lint", "-Wno-style"])
        .arg("--top-module")
        .arg(top)
        .arg("--xml-output")
        .arg(&xml)
        .arg("--Mdir")
        .arg(work.join("obj"))
        .arg(&file)
        .current_dir(work)
        .output()
        .map_err(|source| TbError::VerilatorMissing {
            program: "verilator".into(),
            source,
        })?;
    if !out.status.success() {
        let text = String::from_utf8_lossy(&out.stderr);
        if text.contains("--top-module") && text.contains("was not found") {
            return Ok(Err(Refusal::NoModule(top.to_string())));
        }
        let first = text
            .lines()
            .find(|l| l.starts_with("%Error"))
            .unwrap_or("Verilator's front end failed")
            .trim_start_matches("%Error: ")
            .replace(&format!("{}:", file.display()), "line ")
            .replace("input.v:", "line ");
        return Ok(Err(Refusal::DoesNotParse(first)));
    }
    let text =
        std::fs::read_to_string(&xml).map_err(io_err(format!("reading {}", xml.display())))?;
    Ok(Ok(parse_xml(&text, top)))
}

/// The value of attribute `name` in one XML tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    let end = tag[at..].find('"')?;
    Some(&tag[at..at + end])
}

/// The top module's `<var>`s with their types from the type table.
fn parse_xml(text: &str, top: &str) -> ModuleInfo {
    // Type table: id -> (width, signed) for basic types, id -> (element id, depth) for arrays.
    let mut basic = std::collections::HashMap::new();
    let mut arrays = std::collections::HashMap::new();
    let mut rest = text;
    while let Some(at) = rest.find('<') {
        rest = &rest[at + 1..];
        let end = rest.find('>').unwrap_or(rest.len());
        let tag = &rest[..end];
        if tag.starts_with("basicdtype ") {
            if let Some(id) = attr(tag, "id") {
                let w = match (attr(tag, "left"), attr(tag, "right")) {
                    (Some(l), Some(r)) => {
                        let (l, r) = (l.parse::<i64>().unwrap_or(0), r.parse::<i64>().unwrap_or(0));
                        (l - r).unsigned_abs() as u32 + 1
                    }
                    _ => 1,
                };
                basic.insert(id.to_string(), (w, attr(tag, "signed") == Some("true")));
            }
        } else if tag.starts_with("unpackarraydtype ") {
            if let (Some(id), Some(sub)) = (attr(tag, "id"), attr(tag, "sub_dtype_id")) {
                // the two range bounds follow as <const name="32'shN">
                let body = &rest[end..rest.find("</unpackarraydtype>").unwrap_or(end)];
                let bounds: Vec<i64> = body
                    .split("<const ")
                    .skip(1)
                    .filter_map(|c| attr(&format!(" {c}"), "name").map(str::to_string))
                    .filter_map(|n| {
                        let hex = n.rsplit("sh").next()?.to_string();
                        i64::from_str_radix(&hex, 16).ok()
                    })
                    .collect();
                let depth = match bounds.as_slice() {
                    [a, b, ..] => (a - b).unsigned_abs() as u32 + 1,
                    _ => 0,
                };
                arrays.insert(id.to_string(), (sub.to_string(), depth));
            }
        }
    }
    let mut info = ModuleInfo::default();
    let open = format!(" name=\"{top}\"");
    let Some(start) = text.match_indices("<module ").map(|(i, _)| i).find(|&i| {
        text[i..]
            .split('>')
            .next()
            .is_some_and(|t| t.contains(&open))
    }) else {
        return info;
    };
    let body = &text[start
        ..start
            + text[start..]
                .find("</module>")
                .unwrap_or(text.len() - start)];
    for chunk in body.split("<var ").skip(1) {
        let tag = format!(" {}", chunk.split('>').next().unwrap_or(""));
        let (Some(name), Some(dtype)) = (attr(&tag, "name"), attr(&tag, "dtype_id")) else {
            continue;
        };
        let dir = match attr(&tag, "dir") {
            Some("input") => Some(Dir::In),
            Some("output") => Some(Dir::Out),
            Some(_) => Some(Dir::In),
            None => None,
        };
        let (elem, depth) = match arrays.get(dtype) {
            Some((sub, d)) => (sub.as_str(), Some(*d)),
            None => (dtype, None),
        };
        let (width, signed) = basic.get(elem).copied().unwrap_or((0, false));
        if info.var(name).is_none() {
            info.vars.push(Var {
                name: name.to_string(),
                dir,
                width,
                signed,
                depth,
            });
        }
    }
    info
}
