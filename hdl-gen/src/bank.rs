//! The run-time coefficient bank's layout (host addresses of every coefficient word) and the CRC-32 network that makes coef_id.
//!
//! The semantics are the plan crate's ("Coefficient bank"); this is the generator's own
//! reading of them: the address map from the coefficient formats, the image words, and the
//! CRC as a linear map over GF(2) derived here bit by bit (the model uses a library CRC).

use avc_plan::Plan;
use serde::{Deserialize, Serialize};

/// One coefficient word in the bank (read back from a manifest by `avc-hdl coefficients`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BankWord {
    /// The plan's name (`ao[0][1]`).
    pub name: String,
    pub width: u32,
    /// First host address; the word takes `parts` consecutive 32-bit addresses, low part first.
    pub address: u32,
    pub parts: u32,
    /// The word reset loads (the reset member's).
    pub reset_raw: i64,
}

/// The bank of a generated design.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BankLayout {
    pub words: Vec<BankWord>,
    /// Number of host addresses.
    pub addresses: u32,
    /// coef_id of the reset set.
    pub reset_id: u32,
    /// design_id: CRC-32 of the generator version and the plan the hardware was built from.
    pub design_id: u32,
    /// The plan the hardware was built from (its formats are what a new coefficient set must
    /// fit: `avc-hdl coefficients` reads it back from the manifest).
    pub hardware_plan: serde_json::Value,
}

/// The reflected CRC-32 polynomial (IEEE 802.3).
const POLY: u32 = 0xEDB8_8320;

/// One 32-bit word into the CRC register, bit by bit (least significant first).
pub fn crc_word(mut crc: u32, word: u32) -> u32 {
    for i in 0..32 {
        let feedback = (crc ^ (word >> i)) & 1;
        crc = (crc >> 1) ^ if feedback == 1 { POLY } else { 0 };
    }
    crc
}

/// CRC-32 of the words (init all ones, final xor all ones).
pub fn crc_of(words: &[u32]) -> u32 {
    !words.iter().fold(u32::MAX, |c, &w| crc_word(c, w))
}

/// CRC-32 of bytes, four at a time little-endian with a zero-padded tail word folded in byte by byte.
fn crc_of_bytes(bytes: &[u8]) -> u32 {
    let mut crc = u32::MAX;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = (crc >> 1) ^ if crc & 1 == 1 { POLY } else { 0 };
        }
    }
    !crc
}

/// The next CRC register as masks over the inputs: bit j of the result is the XOR of the
/// inputs whose bits are set in `masks[j]` (bits 0-31: the register, 32-63: the data word).
pub fn crc_word_masks() -> [u64; 32] {
    let mut state: [u64; 32] = std::array::from_fn(|i| 1u64 << i);
    for i in 0..32 {
        let feedback = state[0] ^ (1u64 << (32 + i));
        let mut next = [0u64; 32];
        next[..31].copy_from_slice(&state[1..]);
        for (j, n) in next.iter_mut().enumerate() {
            if (POLY >> j) & 1 == 1 {
                *n ^= feedback;
            }
        }
        state = next;
    }
    state
}

impl BankLayout {
    /// The bank of hardware built from `plan` (every coefficient, in [`Plan::coefficients`] order).
    pub fn of(plan: &Plan) -> BankLayout {
        let mut address = 0;
        let words: Vec<BankWord> = plan
            .coefficients()
            .into_iter()
            .map(|(name, c)| {
                let width = c.format.word_length;
                let parts = width.div_ceil(32);
                let w = BankWord {
                    name,
                    width,
                    address,
                    parts,
                    reset_raw: c.raw,
                };
                address += parts;
                w
            })
            .collect();
        let reset: Vec<i64> = words.iter().map(|w| w.reset_raw).collect();
        let hardware_plan = serde_json::to_value(plan).unwrap_or_default();
        let identity = format!("hdl-gen {}\n{}", env!("CARGO_PKG_VERSION"), hardware_plan);
        let mut layout = BankLayout {
            words,
            addresses: address,
            reset_id: 0,
            design_id: crc_of_bytes(identity.as_bytes()),
            hardware_plan,
        };
        layout.reset_id = crc_of(&layout.image(&reset));
        layout
    }

    /// The host words of a set of raw words (each sign-extended over its parts).
    pub fn image(&self, raws: &[i64]) -> Vec<u32> {
        self.words
            .iter()
            .zip(raws)
            .flat_map(|(w, &raw)| (0..w.parts).map(move |p| ((raw as i128) >> (32 * p)) as u32))
            .collect()
    }

    /// Bits of the `coef_addr` port.
    pub fn address_width(&self) -> u32 {
        (32 - self.addresses.saturating_sub(1).leading_zeros()).max(1)
    }

    /// The (word, part) at every host address.
    pub fn parts(&self) -> Vec<(usize, u32)> {
        self.words
            .iter()
            .enumerate()
            .flat_map(|(k, w)| (0..w.parts).map(move |p| (k, p)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_masks_compute_the_bitwise_crc() {
        let masks = crc_word_masks();
        for (crc, word) in [(u32::MAX, 0u32), (0x1234_5678, 0x9abc_def0), (7, u32::MAX)] {
            let input = crc as u64 | (word as u64) << 32;
            let via_masks = (0..32).fold(0u32, |acc, j| {
                acc | (((masks[j] & input).count_ones() & 1) << j)
            });
            assert_eq!(via_masks, crc_word(crc, word));
        }
    }

    #[test]
    fn crc_of_words_is_the_byte_crc_of_their_little_endian_bytes() {
        let words = [0x0403_0201u32, 0xdead_beef, 0];
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        assert_eq!(crc_of(&words), crc_of_bytes(&bytes));
        // The check value of CRC-32/ISO-HDLC.
        assert_eq!(crc_of_bytes(b"123456789"), 0xCBF4_3926);
    }
}
