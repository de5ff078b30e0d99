//! The design's constant storage (microcode and coefficient ROMs, the bank's shadow and active words) as the manifest says it must be, read back from the simulator word by word.
//!
//! A one-LSB change of a rarely used constant (a quadratic-form coefficient, say) changes an
//! output with a probability far too small for any run to see; comparing the stored words
//! themselves sees it at once. The expected ROM rows are the generated design's (its IR), each
//! coefficient column checked against the manifest's raw coefficient words; the bank's words
//! are checked at reset against the manifest's reset set and then, every clock, against the
//! reference's bank ([`crate::lockstep_clock::BankWatch`]).

use crate::error::{Result, TbError};
use crate::inspect::ModuleInfo;
use crate::lockstep_clock::{BankWatch, WatchedWord};
use crate::ports::InternalSignal;
use std::collections::HashMap;

/// One ROM as it must read: every row (padded with zeros to the array's depth) as 32-bit words,
/// least significant first.
#[derive(Debug, Clone)]
pub struct RomImage {
    pub name: String,
    pub width: u32,
    pub rows: Vec<Vec<u32>>,
    /// What each row is (the generator's comment), for messages.
    pub notes: Vec<String>,
}

impl RomImage {
    fn words_per_row(&self) -> u32 {
        if self.width <= 64 {
            1
        } else {
            self.width.div_ceil(32)
        }
    }
}

/// One coefficient word of the bank.
#[derive(Debug, Clone)]
pub struct BankRegister {
    pub word: String,
    pub width: u32,
    pub shadow: String,
    pub active: String,
    pub reset_raw: i64,
}

/// Everything constant a generated design stores.
#[derive(Debug, Clone, Default)]
pub struct ConstantStorage {
    pub roms: Vec<RomImage>,
    pub bank: Vec<BankRegister>,
}

/// The first stored word that differs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConstantMismatch {
    pub what: String,
    pub rtl: String,
    pub expected: String,
}

impl std::fmt::Display for ConstantMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} is {} in the RTL, {} in the manifest",
            self.what, self.rtl, self.expected
        )
    }
}

/// `v` in `width` bits, appended to `bits` least significant first.
fn push_bits(bits: &mut Vec<bool>, v: i128, width: u32) {
    bits.extend((0..width).map(|i| (v >> i.min(127)) & 1 == 1));
}

fn words_of(bits: &[bool]) -> Vec<u32> {
    bits.chunks(32)
        .map(|c| {
            c.iter()
                .rev()
                .fold(0u32, |acc, &b| (acc << 1) | u32::from(b))
        })
        .collect()
}

/// The manifest's named constants: `c_<coefficient>` and the `const` signals, raw.
fn manifest_constants(g: &hdl_gen::Generated) -> Result<HashMap<String, i128>> {
    let text = g
        .artifacts
        .iter()
        .find(|a| a.file.ends_with(".json"))
        .map(|a| a.text.as_str())
        .ok_or_else(|| TbError::Behaviour("the generation has no manifest".into()))?;
    let m: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| TbError::Behaviour(format!("the manifest is not JSON: {e}")))?;
    let mut out = HashMap::new();
    for c in m["coefficients"].as_array().into_iter().flatten() {
        if let (Some(n), Some(r)) = (c["name"].as_str(), c["raw"].as_i64()) {
            out.insert(format!("c_{n}"), r as i128);
        }
    }
    for s in m["signals"].as_array().into_iter().flatten() {
        if s["op"].as_str() == Some("const") {
            if let (Some(n), Some(r)) = (s["name"].as_str(), s["raw"].as_i64()) {
                out.insert(n.to_string(), r as i128);
            }
        }
    }
    Ok(out)
}

impl ConstantStorage {
    /// The constant storage of a generated design, its ROMs' coefficient columns checked
    /// against the manifest (a difference is a generator fault, reported as an error).
    pub fn of_generated(g: &hdl_gen::Generated) -> Result<ConstantStorage> {
        let module = g.design.module();
        let named = manifest_constants(g)?;
        let mut roms = Vec::new();
        for rom in &module.roms {
            let width: u32 = rom.columns.iter().sum();
            let depth = 1usize << rom.addr_width();
            let mut rows = Vec::with_capacity(depth);
            for (i, row) in rom.rows.iter().enumerate() {
                let note = rom.notes.get(i).map(String::as_str).unwrap_or("");
                for used in note.split("_coef = ").skip(1) {
                    let name = used.split_whitespace().next().unwrap_or("");
                    let Some(&raw) = named.get(name) else {
                        continue;
                    };
                    let fits = rom.columns.iter().zip(row).any(|(&w, &v)| {
                        let mask = (1i128 << w) - 1;
                        w < 128 && (v & mask) == (raw & mask)
                    });
                    if !fits {
                        return Err(TbError::Behaviour(format!(
                            "{}[{i}] ({note}): no column holds the manifest's {name} = {raw}",
                            rom.name
                        )));
                    }
                }
                let mut bits = Vec::with_capacity(width as usize);
                for (k, &w) in rom.columns.iter().enumerate().rev() {
                    push_bits(&mut bits, row.get(k).copied().unwrap_or(0), w);
                }
                rows.push(words_of(&bits));
            }
            let zero = words_of(&vec![false; width as usize]);
            rows.resize(depth, zero);
            let mut notes = rom.notes.clone();
            notes.resize(depth, "unused".into());
            roms.push(RomImage {
                name: rom.name.clone(),
                width,
                rows,
                notes,
            });
        }
        let regs: Vec<&str> = module.regs().map(|(_, s)| s.name.as_str()).collect();
        let mut bank = Vec::new();
        if let Some(b) = &g.ir().bank {
            for (k, w) in b.words.iter().enumerate() {
                let (shadow, active) = (format!("coef_shadow{k}"), format!("coef_active{k}"));
                if !regs.contains(&shadow.as_str()) || !regs.contains(&active.as_str()) {
                    return Err(TbError::Behaviour(format!(
                        "the bank word {} has no register {shadow} / {active}",
                        w.name
                    )));
                }
                bank.push(BankRegister {
                    word: w.name.clone(),
                    width: w.width,
                    shadow,
                    active,
                    reset_raw: w.reset_raw,
                });
            }
        }
        Ok(ConstantStorage { roms, bank })
    }

    /// Number of words compared.
    pub fn words(&self) -> usize {
        self.roms.iter().map(|r| r.rows.len()).sum::<usize>() + 2 * self.bank.len()
    }

    /// Why `info` (a module's variables) does not hold this storage under the generated names,
    /// or None when it does.
    pub fn missing_in(&self, info: &ModuleInfo) -> Option<String> {
        for r in &self.roms {
            match info.var(&r.name) {
                Some(v) if v.width == r.width && v.depth == Some(r.rows.len() as u32) => {}
                Some(v) => {
                    return Some(format!(
                        "`{}` is {} bits x {:?}, the design's ROM is {} x {}",
                        r.name,
                        v.width,
                        v.depth,
                        r.width,
                        r.rows.len()
                    ))
                }
                None => return Some(format!("no ROM `{}` in the top module", r.name)),
            }
        }
        for b in &self.bank {
            for n in [&b.shadow, &b.active] {
                match info.var(n) {
                    Some(v) if v.width == b.width && v.depth.is_none() => {}
                    _ => {
                        return Some(format!(
                            "no {}-bit register `{n}` in the top module",
                            b.width
                        ))
                    }
                }
            }
        }
        None
    }

    /// The internal signals that read it, ROM words first, then each bank word's shadow and
    /// active register.
    pub fn signals(&self) -> Vec<InternalSignal> {
        let mut v = Vec::new();
        for r in &self.roms {
            for i in 0..r.rows.len() as u32 {
                if r.width <= 64 {
                    v.push(InternalSignal::element(&r.name, r.width, i));
                } else {
                    v.extend(
                        (0..r.words_per_row()).map(|w| InternalSignal::element_word(&r.name, i, w)),
                    );
                }
            }
        }
        for b in &self.bank {
            v.push(InternalSignal::new(&b.shadow, b.width, false));
            v.push(InternalSignal::new(&b.active, b.width, false));
        }
        v
    }

    /// Where the bank registers sit among [`ConstantStorage::signals`], for the per-clock check.
    pub fn bank_watch(&self) -> Option<BankWatch> {
        if self.bank.is_empty() {
            return None;
        }
        let first = self.signals().len() - 2 * self.bank.len();
        Some(BankWatch {
            words: self
                .bank
                .iter()
                .enumerate()
                .map(|(k, b)| WatchedWord {
                    name: b.word.clone(),
                    width: b.width,
                    shadow: (first + 2 * k, b.shadow.clone()),
                    active: (first + 2 * k + 1, b.active.clone()),
                })
                .collect(),
        })
    }

    /// Compares the ROM words and the bank's reset words with `values` (every signal of
    /// [`ConstantStorage::signals`], read right after a reset).
    pub fn compare(&self, values: &[i64]) -> Option<ConstantMismatch> {
        let mut at = 0;
        for r in &self.roms {
            for (i, want) in r.rows.iter().enumerate() {
                let got: Vec<u32> = if r.width <= 64 {
                    let v = values[at] as u64;
                    at += 1;
                    vec![v as u32, (v >> 32) as u32]
                } else {
                    let n = r.words_per_row() as usize;
                    at += n;
                    values[at - n..at].iter().map(|&v| v as u32).collect()
                };
                if got[..want.len()] != want[..] {
                    let hex = |w: &[u32]| {
                        w.iter()
                            .rev()
                            .map(|x| format!("{x:08x}"))
                            .collect::<Vec<_>>()
                            .join("_")
                    };
                    return Some(ConstantMismatch {
                        what: format!("ROM word {}[{i}] ({})", r.name, r.notes[i]),
                        rtl: format!("0x{}", hex(&got[..want.len()])),
                        expected: format!("0x{}", hex(want)),
                    });
                }
            }
        }
        for b in &self.bank {
            let mask = (1i64 << b.width.min(63)) - 1;
            for n in [&b.shadow, &b.active] {
                let got = values[at] & mask;
                at += 1;
                if got != b.reset_raw & mask {
                    return Some(ConstantMismatch {
                        what: format!("bank register {n} ({} word) after reset", b.word),
                        rtl: format!("{got:#x}"),
                        expected: format!("{:#x}", b.reset_raw & mask),
                    });
                }
            }
        }
        None
    }
}
