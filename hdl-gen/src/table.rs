//! The on-chip coefficient table's layout: every member's host image packed densely in one block RAM, each member's base address, and the budget check.
//!
//! Member k's image (the bank's 32-bit host words, [`BankLayout::image`]) starts at ROM address
//! `k * addresses`; a load walks it from that base. The ROM is padded with zero words to a
//! power of two (the array's depth).

use crate::bank::{crc_of, BankLayout};
use crate::error::{HdlError, Result};
use avc_plan::table::{TablePlan, TuningPlan};
use serde::Serialize;

/// 32-bit words per 36 kbit block RAM (RAMB36 as 1K x 36).
pub const WORDS_PER_BLOCK_RAM: u64 = 1024;
/// Block RAMs the rest of the design may take (the microcode's two ROMs at most).
pub const OTHER_BLOCK_RAMS: u32 = 2;

/// One member as the table stores it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TableEntry {
    pub label: String,
    /// First ROM address of its image.
    pub base: u32,
    /// coef_id of its set.
    pub coef_id: u32,
}

/// The table of a generated design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableLayout {
    pub members: Vec<TableEntry>,
    /// ROM words, members' images back to back, padded to a power of two.
    pub words: Vec<u32>,
    /// The member reset loads.
    pub reset: usize,
    /// Host addresses (32-bit words) per image.
    pub addresses: u32,
    /// Block RAMs the table takes (36 kbit each).
    pub block_rams: u32,
    /// The estimator and selector (None: the host picks every member).
    pub tuning: Option<TuningPlan>,
    /// The plan the table was built from (members' raw words; the model reads it back).
    pub plan: TablePlan,
}

impl TableLayout {
    /// The table of `table` in the bank `bank`, refused if it takes more than `block_rams`
    /// minus [`OTHER_BLOCK_RAMS`] block RAMs or a member's words do not fit the bank's.
    pub fn of(table: &TablePlan, bank: &BankLayout, block_rams: u32) -> Result<TableLayout> {
        let n = table.members.len() as u64;
        let a = bank.addresses as u64;
        let needed = (n * a).div_ceil(WORDS_PER_BLOCK_RAM).max(1);
        let budget = block_rams.saturating_sub(OTHER_BLOCK_RAMS) as u64;
        if needed > budget {
            let fits = budget * WORDS_PER_BLOCK_RAM / a.max(1);
            return Err(HdlError::Hardware {
                field: "coefficient_bank".into(),
                reason: format!(
                    "\"table\": {n} members of {a} 32-bit words need {needed} block RAMs of 36 kbit; hardware.block_rams = {block_rams} leaves {budget} beside the microcode's {OTHER_BLOCK_RAMS}, room for at most {fits} members"
                ),
            });
        }
        let mut words = Vec::with_capacity((n * a) as usize);
        let mut members = Vec::new();
        for m in &table.members {
            if m.raws.len() != bank.words.len() {
                return Err(HdlError::Ir(format!(
                    "table member {} has {} words, the bank {}",
                    m.label,
                    m.raws.len(),
                    bank.words.len()
                )));
            }
            for (w, &raw) in bank.words.iter().zip(&m.raws) {
                let half = 1i128 << (w.width - 1);
                if !(-half..half).contains(&(raw as i128)) {
                    return Err(HdlError::Ir(format!(
                        "table member {}: {} = {raw} does not fit {} bits",
                        m.label, w.name, w.width
                    )));
                }
            }
            let image = bank.image(&m.raws);
            members.push(TableEntry {
                label: m.label.clone(),
                base: words.len() as u32,
                coef_id: crc_of(&image),
            });
            words.extend(image);
        }
        words.resize(words.len().max(2).next_power_of_two(), 0);
        Ok(TableLayout {
            members,
            words,
            reset: table.reset,
            addresses: bank.addresses,
            block_rams: needed as u32,
            tuning: table.tuning.clone(),
            plan: table.clone(),
        })
    }

    /// Bits of `member_select` (member indices).
    pub fn select_width(&self) -> u32 {
        bits_for(self.members.len())
    }

    /// Bits of `member_active`: member indices and the host-set code [`Self::host_code`].
    pub fn active_width(&self) -> u32 {
        bits_for(self.members.len() + 1)
    }

    /// What `member_active` shows for a set the host wrote through the bank port.
    pub fn host_code(&self) -> u32 {
        self.members.len() as u32
    }

    /// Bits of the ROM address.
    pub fn rom_address_width(&self) -> u32 {
        self.words.len().trailing_zeros().max(1)
    }
}

fn bits_for(values: usize) -> u32 {
    (usize::BITS - values.saturating_sub(1).leading_zeros()).max(1)
}
