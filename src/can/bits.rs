//! Little-endian (Intel, `@1`) signal packing in an 8-byte CAN payload, as DBC files number
//! the bits: bit 0 is the least significant bit of byte 0.

/// Writes the low `bits` of `raw` at `start`.
#[inline]
pub fn put(word: &mut u64, start: u32, bits: u32, raw: u64) {
    let mask = low_mask(bits) << start;
    *word = (*word & !mask) | ((raw << start) & mask);
}

/// Reads `bits` unsigned bits at `start`.
#[inline]
pub fn get(word: u64, start: u32, bits: u32) -> u64 {
    (word >> start) & low_mask(bits)
}

/// Reads `bits` bits at `start` as a two's-complement signed value.
#[inline]
pub fn get_signed(word: u64, start: u32, bits: u32) -> i64 {
    let shift = 64 - bits;
    ((get(word, start, bits) << shift) as i64) >> shift
}

/// A physical value as the nearest raw integer of a signed signal, saturated to its range.
#[inline]
pub fn to_signed_raw(value: f64, factor: f64, bits: u32) -> u64 {
    let max = (1_i64 << (bits - 1)) - 1;
    let raw = (value / factor)
        .round()
        .clamp(-(max as f64) - 1.0, max as f64) as i64;
    raw as u64
}

/// A physical value as the nearest raw integer of an unsigned signal, saturated to its range.
#[inline]
pub fn to_unsigned_raw(value: f64, factor: f64, bits: u32) -> u64 {
    (value / factor).round().clamp(0.0, low_mask(bits) as f64) as u64
}

/// The low `bits` bits set (1..=64).
#[inline]
pub fn low_mask(bits: u32) -> u64 {
    if bits == 64 {
        u64::MAX
    } else {
        (1 << bits) - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_keeps_neighbours() {
        let mut w = u64::MAX;
        put(&mut w, 4, 12, 0xABC);
        assert_eq!(get(w, 4, 12), 0xABC);
        assert_eq!(get(w, 0, 4), 0xF);
        assert_eq!(get(w, 16, 48), (1 << 48) - 1);
    }

    #[test]
    fn signed_values_sign_extend_and_saturate() {
        let mut w = 0;
        put(&mut w, 16, 16, to_signed_raw(-1.5, 0.01, 16));
        assert_eq!(get_signed(w, 16, 16), -150);
        put(&mut w, 0, 16, to_signed_raw(1e9, 0.01, 16));
        assert_eq!(get_signed(w, 0, 16), i64::from(i16::MAX));
        assert_eq!(to_unsigned_raw(-3.0, 0.001, 16), 0);
    }
}
