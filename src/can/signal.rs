//! One DBC signal compiled for the real-time path: where its bits sit (Intel or Motorola
//! order, any width up to 64, in payloads up to CAN FD's 64 bytes), how a raw value maps to a
//! physical one (signed or unsigned integer, IEEE float or double, factor and offset), and its
//! range. Encoding clips to the range and says so, never wraps. No allocation, no lock.
//!
//! Groundwork of the DUT-DBC mapping: [`super::dbc`] reads layouts for the DAQ side, this
//! encodes and decodes them; tests/dbc_codec.rs holds it to python cantools on a firmware-style
//! DBC (Motorola, extended IDs, CAN FD, float signals).

use super::bits::low_mask;
use can_dbc::{ByteOrder, Signal, SignalExtendedValueType, ValueType};

/// The largest payload, bytes (CAN FD).
pub const MAX_PAYLOAD: usize = 64;

/// How the raw bits are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Raw {
    Unsigned,
    Signed,
    /// IEEE 754 single (32 bits).
    Float,
    /// IEEE 754 double (64 bits).
    Double,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalCodec {
    pub start_bit: u32,
    pub bits: u32,
    pub motorola: bool,
    pub raw: Raw,
    pub factor: f64,
    pub offset: f64,
    /// The physical range (the DBC's [min|max]); None where the DBC gives [0|0].
    pub range: Option<(f64, f64)>,
}

#[derive(Debug, PartialEq, thiserror::Error)]
pub enum SignalError {
    #[error("{bits} bits: a signal is 1 to 64 bits wide")]
    Width { bits: u64 },
    #[error("an IEEE float signal is 32 bits wide, this one {bits}")]
    FloatWidth { bits: u64 },
    #[error("an IEEE double signal is 64 bits wide, this one {bits}")]
    DoubleWidth { bits: u64 },
    #[error("bits {first}..{last} lie outside a {payload}-byte payload")]
    Outside {
        first: i64,
        last: i64,
        payload: usize,
    },
    #[error("factor {0} must be finite and not 0")]
    Factor(f64),
}

impl SignalCodec {
    /// Compiles `s` for a payload of `payload_bytes`; `extended` is its SIG_VALTYPE_ entry.
    pub fn compile(
        s: &Signal,
        extended: Option<SignalExtendedValueType>,
        payload_bytes: usize,
    ) -> Result<Self, SignalError> {
        if !(1..=64).contains(&s.size) {
            return Err(SignalError::Width { bits: s.size });
        }
        let raw = match extended {
            Some(SignalExtendedValueType::IEEEfloat32Bit) => Raw::Float,
            Some(SignalExtendedValueType::IEEEdouble64bit) => Raw::Double,
            _ if s.value_type == ValueType::Signed => Raw::Signed,
            _ => Raw::Unsigned,
        };
        match raw {
            Raw::Float if s.size != 32 => return Err(SignalError::FloatWidth { bits: s.size }),
            Raw::Double if s.size != 64 => return Err(SignalError::DoubleWidth { bits: s.size }),
            _ => {}
        }
        if !s.factor.is_finite() || s.factor == 0.0 || !s.offset.is_finite() {
            return Err(SignalError::Factor(s.factor));
        }
        let (min, max) = (number(&s.min), number(&s.max));
        let codec = Self {
            start_bit: s.start_bit as u32,
            bits: s.size as u32,
            motorola: s.byte_order == ByteOrder::BigEndian,
            raw,
            factor: s.factor,
            offset: s.offset,
            range: (min < max).then_some((min, max)),
        };
        let (mut first, mut last) = (i64::MAX, i64::MIN);
        codec.for_each_bit(|pos, _| {
            first = first.min(pos);
            last = last.max(pos);
        });
        if first < 0 || last >= 8 * payload_bytes as i64 {
            return Err(SignalError::Outside {
                first,
                last,
                payload: payload_bytes,
            });
        }
        Ok(codec)
    }

    /// Calls `f(position, k)` for each bit from the most significant (k = bits - 1) down to
    /// the least (k = 0); positions count bit 0 as the least significant bit of byte 0.
    #[inline]
    fn for_each_bit(&self, mut f: impl FnMut(i64, u32)) {
        let n = self.bits;
        if self.motorola {
            // The start bit is the most significant; then down each byte, on to the next.
            let mut pos = i64::from(self.start_bit);
            for k in (0..n).rev() {
                f(pos, k);
                pos = if pos % 8 == 0 { pos + 15 } else { pos - 1 };
            }
        } else {
            let start = i64::from(self.start_bit);
            for k in (0..n).rev() {
                f(start + i64::from(k), k);
            }
        }
    }

    /// The bytes the signal spans (first, last) and the shift of its least significant bit
    /// in the window of those bytes read as one integer: little-endian for Intel, big-endian
    /// for Motorola (whose DBC start bit is the most significant bit, counted 7..0 in each
    /// byte). At most 9 bytes, so the window fits a u128.
    #[inline]
    fn window(&self) -> (usize, usize, u32) {
        let (start, n) = (self.start_bit as usize, self.bits as usize);
        if self.motorola {
            let msb = (start / 8) * 8 + (7 - start % 8);
            let lsb = msb + n - 1;
            (msb / 8, lsb / 8, (7 - lsb % 8) as u32)
        } else {
            (start / 8, (start + n - 1) / 8, (start % 8) as u32)
        }
    }

    #[inline]
    fn read_window(&self, data: &[u8], first: usize, last: usize) -> u128 {
        let mut w = 0_u128;
        for i in first..=last {
            let b = u128::from(data.get(i).copied().unwrap_or(0));
            if self.motorola {
                w = (w << 8) | b;
            } else {
                w |= b << (8 * (i - first));
            }
        }
        w
    }

    /// The raw bits of this signal in `data`.
    #[inline]
    pub fn get_raw(&self, data: &[u8]) -> u64 {
        let (first, last, shift) = self.window();
        ((self.read_window(data, first, last) >> shift) as u64) & low_mask(self.bits)
    }

    #[inline]
    fn put_raw(&self, data: &mut [u8], raw: u64) {
        let (first, last, shift) = self.window();
        let mask = u128::from(low_mask(self.bits)) << shift;
        let w = (self.read_window(data, first, last) & !mask) | ((u128::from(raw) << shift) & mask);
        let n = last - first;
        for i in first..=last {
            if let Some(byte) = data.get_mut(i) {
                let k = if self.motorola {
                    n - (i - first)
                } else {
                    i - first
                };
                *byte = (w >> (8 * k)) as u8;
            }
        }
    }

    /// The physical value in `data`.
    #[inline]
    pub fn decode(&self, data: &[u8]) -> f64 {
        let raw = self.get_raw(data);
        let value = match self.raw {
            Raw::Unsigned => raw as f64,
            Raw::Signed => {
                let shift = 64 - self.bits;
                (((raw << shift) as i64) >> shift) as f64
            }
            Raw::Float => f64::from(f32::from_bits(raw as u32)),
            Raw::Double => f64::from_bits(raw),
        };
        value * self.factor + self.offset
    }

    /// Writes `value` into `data`, clipped to the signal's range and to what its raw integer
    /// can hold; returns true when it had to clip (NaN is written as the range's low end and
    /// counts as clipped).
    #[inline]
    pub fn encode(&self, data: &mut [u8], value: f64) -> bool {
        let mut clipped = !value.is_finite();
        let mut v = if value.is_nan() { f64::MIN } else { value };
        if let Some((lo, hi)) = self.range
            && !(lo..=hi).contains(&v)
        {
            v = v.clamp(lo, hi);
            clipped = true;
        }
        let scaled = (v - self.offset) / self.factor;
        let raw = match self.raw {
            Raw::Float => u64::from((scaled as f32).to_bits()),
            Raw::Double => scaled.to_bits(),
            Raw::Unsigned | Raw::Signed => {
                let (lo, hi) = self.raw_limits();
                let r = scaled.round();
                if r < lo || r > hi {
                    clipped = true;
                }
                let r = r.clamp(lo, hi);
                if self.raw == Raw::Signed {
                    (r as i64) as u64 & low_mask(self.bits)
                } else {
                    r as u64
                }
            }
        };
        self.put_raw(data, raw);
        clipped
    }

    /// Writes `value` as a counter register would: the nearest raw integer modulo 2^bits
    /// (a float signal takes the value as it is).
    #[inline]
    pub fn encode_wrapping(&self, data: &mut [u8], value: f64) {
        match self.raw {
            Raw::Float | Raw::Double => {
                self.encode(data, value);
            }
            Raw::Unsigned | Raw::Signed => {
                let scaled = ((value - self.offset) / self.factor).round();
                let raw = if scaled.is_finite() {
                    (scaled.rem_euclid(2f64.powi(self.bits as i32))) as u64
                } else {
                    0
                };
                self.put_raw(data, raw & low_mask(self.bits));
            }
        }
    }

    /// Writes the raw integer `raw` (its low `bits`).
    #[inline]
    pub fn put_raw_bits(&self, data: &mut [u8], raw: u64) {
        self.put_raw(data, raw & low_mask(self.bits));
    }

    /// Whether a decoded `value` lies in the signal's range, compared as the sender's raw
    /// integer would be: half a step of slack at each end (a 10-bit raw 1023 at factor 0.1
    /// decodes to 102.30000000000001 and is in [0|102.3]); an IEEE signal has the rounding of
    /// its own precision. No range: always.
    #[inline]
    pub fn in_range(&self, value: f64) -> bool {
        let Some((lo, hi)) = self.range else {
            return true;
        };
        let slack = match self.raw {
            Raw::Unsigned | Raw::Signed => 0.5 * self.factor.abs(),
            Raw::Float => f64::from(f32::EPSILON) * lo.abs().max(hi.abs()),
            Raw::Double => f64::EPSILON * lo.abs().max(hi.abs()),
        };
        value >= lo - slack && value <= hi + slack
    }

    /// Whether an integer quantity reaches the raw bits unchanged (an integer signal with
    /// factor 1 and offset 0): then [`Self::encode_integer`] carries all 64 bits.
    pub fn is_exact_integer(&self) -> bool {
        matches!(self.raw, Raw::Unsigned | Raw::Signed) && self.factor == 1.0 && self.offset == 0.0
    }

    /// Writes the integer `v` without passing through f64: wrapped at the signal's width like
    /// a hardware counter (`wraps`), else clipped to the range and the raw integer's limits
    /// (returns true when clipped). For a signal that is not [`Self::is_exact_integer`], the
    /// physical path.
    #[inline]
    pub fn encode_integer(&self, data: &mut [u8], v: u64, wraps: bool) -> bool {
        if !self.is_exact_integer() {
            return if wraps {
                self.encode_wrapping(data, v as f64);
                false
            } else {
                self.encode(data, v as f64)
            };
        }
        if wraps {
            self.put_raw(data, v & low_mask(self.bits));
            return false;
        }
        let (raw_lo, raw_hi) = self.raw_integer_limits();
        let (mut lo, mut hi) = (raw_lo, raw_hi);
        if let Some((a, b)) = self.range {
            // f64 -> i128 saturates; the range's ends are whole for a factor of 1.
            lo = lo.max(a.ceil() as i128);
            hi = hi.min(b.floor() as i128);
        }
        if lo > hi {
            // A range the raw integer cannot hold at all: its limits alone (never wrapped).
            (lo, hi) = (raw_lo, raw_hi);
        }
        let r = i128::from(v);
        let c = r.clamp(lo, hi);
        self.put_raw(data, (c as u64) & low_mask(self.bits));
        c != r
    }

    /// The raw integer in `data`, sign-extended for a signed signal (None for IEEE signals).
    #[inline]
    pub fn decode_integer(&self, data: &[u8]) -> Option<i128> {
        let raw = self.get_raw(data);
        match self.raw {
            Raw::Unsigned => Some(i128::from(raw)),
            Raw::Signed => {
                let shift = 64 - self.bits;
                Some(i128::from(((raw << shift) as i64) >> shift))
            }
            Raw::Float | Raw::Double => None,
        }
    }

    /// The raw integer's limits, exactly (IEEE signals: none, the whole i128).
    pub fn raw_integer_limits(&self) -> (i128, i128) {
        match self.raw {
            Raw::Signed => {
                let half = 1_i128 << (self.bits - 1);
                (-half, half - 1)
            }
            Raw::Unsigned => (0, i128::from(low_mask(self.bits))),
            Raw::Float | Raw::Double => (i128::MIN, i128::MAX),
        }
    }

    /// The bit positions this signal occupies (bit 0 = byte 0's least significant bit).
    pub fn positions(&self) -> Vec<i64> {
        let mut v = Vec::with_capacity(self.bits as usize);
        self.for_each_bit(|pos, _| v.push(pos));
        v
    }

    /// The physical range the signal's raw integer can hold (float: none).
    pub fn representable(&self) -> Option<(f64, f64)> {
        match self.raw {
            Raw::Float | Raw::Double => None,
            _ => {
                let (lo, hi) = self.raw_limits();
                let (a, b) = (
                    lo * self.factor + self.offset,
                    hi * self.factor + self.offset,
                );
                Some((a.min(b), a.max(b)))
            }
        }
    }

    /// The raw integer's limits.
    fn raw_limits(&self) -> (f64, f64) {
        match self.raw {
            Raw::Signed => {
                let half = 2f64.powi(self.bits as i32 - 1);
                (-half, half - 1.0)
            }
            _ => (0.0, low_mask(self.bits) as f64),
        }
    }

    /// The smallest physical step (|factor|; for floats, 0).
    pub fn resolution(&self) -> f64 {
        match self.raw {
            Raw::Float | Raw::Double => 0.0,
            _ => self.factor.abs(),
        }
    }
}

fn number(v: &can_dbc::NumericValue) -> f64 {
    match *v {
        can_dbc::NumericValue::Uint(u) => u as f64,
        can_dbc::NumericValue::Int(i) => i as f64,
        can_dbc::NumericValue::Double(d) => d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codec(start_bit: u32, bits: u32, motorola: bool, raw: Raw) -> SignalCodec {
        SignalCodec {
            start_bit,
            bits,
            motorola,
            raw,
            factor: 1.0,
            offset: 0.0,
            range: None,
        }
    }

    /// The DBC's Motorola numbering: a 12-bit signal with start bit 7 fills byte 0 and the
    /// high nibble of byte 1.
    #[test]
    fn motorola_bits_run_down_each_byte_then_on() {
        let c = codec(7, 12, true, Raw::Unsigned);
        let mut d = [0u8; 8];
        assert!(!c.encode(&mut d, 0xABC as f64));
        assert_eq!(&d[..2], &[0xAB, 0xC0]);
        assert_eq!(c.decode(&d), 0xABC as f64);
    }

    #[test]
    fn clipping_is_counted_never_wrapped() {
        let mut c = codec(0, 8, false, Raw::Signed);
        let mut d = [0u8; 8];
        assert!(c.encode(&mut d, 200.0));
        assert_eq!(c.decode(&d), 127.0);
        c.range = Some((-10.0, 10.0));
        assert!(c.encode(&mut d, -20.0));
        assert_eq!(c.decode(&d), -10.0);
        assert!(c.encode(&mut d, f64::NAN));
    }
}
