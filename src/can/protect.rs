//! Protection signals: a rolling counter of any width and the checksums a firmware team puts
//! in its frames: CRC-8 SAE J1850 (polynomial 0x1D, initial value and final XOR 0xFF, via the
//! `crc` crate's catalogue) and the XOR of the payload's bytes. Groundwork of the DUT-DBC
//! mapping; allocation-free.

use crc::{CRC_8_SAE_J1850, Crc};

const J1850: Crc<u8> = Crc::<u8>::new(&CRC_8_SAE_J1850);

/// Which checksum a frame carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Checksum {
    Crc8SaeJ1850,
    Xor,
}

impl Checksum {
    /// The checksum of `bytes`.
    pub fn of(self, bytes: &[u8]) -> u8 {
        match self {
            Self::Crc8SaeJ1850 => J1850.checksum(bytes),
            Self::Xor => bytes.iter().fold(0, |a, b| a ^ b),
        }
    }

    /// The checksum of `payload` without its byte `skip` (where the checksum itself sits):
    /// the bytes before it, then the bytes after it.
    pub fn of_except(self, payload: &[u8], skip: usize) -> u8 {
        self.of_except_after(&[], payload, skip)
    }

    /// The checksum of `prefix` (a Data ID) and then `payload` without its byte `skip`.
    pub fn of_except_after(self, prefix: &[u8], payload: &[u8], skip: usize) -> u8 {
        let (before, after) = payload.split_at(skip.min(payload.len()));
        let after = after.get(1..).unwrap_or(&[]);
        match self {
            Self::Crc8SaeJ1850 => {
                let mut d = J1850.digest();
                d.update(prefix);
                d.update(before);
                d.update(after);
                d.finalize()
            }
            Self::Xor => Self::Xor.of(prefix) ^ Self::Xor.of(before) ^ Self::Xor.of(after),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Crc8SaeJ1850 => "CRC-8 SAE J1850",
            Self::Xor => "XOR",
        }
    }
}

/// The next value of a rolling counter `bits` wide (1..=32), wrapping at 2^bits.
pub fn next_counter(counter: u64, bits: u32) -> u64 {
    let modulus = 1_u64 << bits.clamp(1, 32);
    (counter + 1) % modulus
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The catalogue's check values: CRC-8 SAE J1850 of "123456789" is 0x4B (and its residue
    /// 0xC4); the XOR of 0x12 0x34 0x56 is 0x70.
    #[test]
    fn checksums_match_their_published_check_values() {
        assert_eq!(Checksum::Crc8SaeJ1850.of(b"123456789"), 0x4B);
        assert_eq!(Checksum::Xor.of(&[0x12, 0x34, 0x56]), 0x70);
        let with_slot = *b"1234X56789";
        assert_eq!(Checksum::Crc8SaeJ1850.of_except(&with_slot, 4), 0x4B);
        assert_eq!(Checksum::Xor.of_except(&[0x12, 0xFF, 0x34, 0x56], 1), 0x70);
    }

    #[test]
    fn counters_wrap_at_their_width() {
        assert_eq!(next_counter(14, 4), 15);
        assert_eq!(next_counter(15, 4), 0);
        assert_eq!(next_counter(1, 1), 0);
        assert_eq!(next_counter(255, 8), 0);
    }
}
