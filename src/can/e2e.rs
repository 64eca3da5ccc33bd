//! AUTOSAR E2E protection of a frame: Profile 1 (CRC-8 SAE J1850 over the Data ID and the
//! data, a 4-bit counter; the Data ID modes both bytes, alternating, low byte, low byte and a
//! nibble in the frame), Profile 2 (CRC-8H2F over the data and one Data ID of a list of 16,
//! chosen by the counter) and Profile 5 (CRC-16 CCITT-FALSE over the data and the Data ID, an
//! 8-bit counter). Protecting writes the counter and the CRC; checking gives the profile's
//! receive status against the counter last accepted. The CRCs are the `crc` crate's catalogue
//! algorithms (their check values are tested); the layouts are the profiles' standard ones:
//! Profiles 1 and 2 with the CRC in byte 0 and the counter in the low nibble of byte 1,
//! Profile 5 with the CRC (little-endian) and then the counter at a byte offset. Pure and
//! allocation-free.

use crc::{CRC_8_AUTOSAR, CRC_8_SAE_J1850, CRC_16_IBM_3740, Crc};

const J1850: Crc<u8> = Crc::<u8>::new(&CRC_8_SAE_J1850);
const H2F: Crc<u8> = Crc::<u8>::new(&CRC_8_AUTOSAR);
const CCITT_FALSE: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// How Profile 1 puts its 16-bit Data ID into the CRC.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataIdMode {
    /// Low byte, then high byte.
    Both,
    /// The low byte when the counter is even, the high byte when odd.
    Alternating,
    /// The low byte only (the high byte must be 0).
    Low,
    /// The low byte and a 0 in the CRC; the high byte's low nibble sent in the frame, in the
    /// high nibble of byte 1.
    Nibble,
}

/// An E2E profile and its configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    P01 { data_id: u16, mode: DataIdMode },
    P02 { data_ids: [u8; 16] },
    P05 { data_id: u16, offset: usize },
}

/// What a check of a received frame says (the profiles' status, as counted per message).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The CRC is right and the counter moved on by 1 to the profile's largest step (or this is
    /// the first frame).
    Ok,
    /// The CRC is right but the counter is the last one's: the same data again.
    Repeated,
    /// The CRC is right but the counter jumped further than the largest step allowed.
    WrongSequence,
    /// The CRC (or Profile 1's Data ID nibble) is wrong, or the frame is too short.
    Error,
}

impl Status {
    pub const ALL: [Status; 4] = [Self::Ok, Self::Repeated, Self::WrongSequence, Self::Error];

    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Repeated => "repeated",
            Self::WrongSequence => "wrong_sequence",
            Self::Error => "error",
        }
    }
}

impl Profile {
    /// The counter's modulus: 15 values of Profile 1's and 2's 4 bits (15 is not used by Profile
    /// 1's counter; Profile 2 counts 0..=15), 256 for Profile 5.
    pub fn counter_modulus(&self) -> u16 {
        match self {
            Self::P01 { .. } => 15,
            Self::P02 { .. } => 16,
            Self::P05 { .. } => 256,
        }
    }

    /// The shortest frame the profile's header fits in.
    pub fn min_len(&self) -> usize {
        match self {
            Self::P01 { .. } | Self::P02 { .. } => 2,
            Self::P05 { offset, .. } => offset + 3,
        }
    }

    /// The counter the frame carries.
    pub fn counter(&self, data: &[u8]) -> Option<u16> {
        if data.len() < self.min_len() {
            return None;
        }
        Some(match self {
            Self::P01 { .. } | Self::P02 { .. } => u16::from(data[1] & 0x0F),
            Self::P05 { offset, .. } => u16::from(data[offset + 2]),
        })
    }

    /// The CRC the frame should carry for its data and counter.
    pub fn crc(&self, data: &[u8]) -> Option<u16> {
        let counter = self.counter(data)?;
        Some(match *self {
            Self::P01 { data_id, mode } => {
                let [low, high] = data_id.to_le_bytes();
                // The catalogue's J1850 started from 0 and not inverted at the end (finalize
                // inverts: undone), as Profile 1 chains the AUTOSAR CRC routine.
                let mut d = J1850.digest_with_initial(0x00);
                match mode {
                    DataIdMode::Both => d.update(&[low, high]),
                    DataIdMode::Alternating if counter % 2 == 0 => d.update(&[low]),
                    DataIdMode::Alternating => d.update(&[high]),
                    DataIdMode::Low => d.update(&[low]),
                    DataIdMode::Nibble => d.update(&[low, 0]),
                }
                d.update(&data[1..]);
                u16::from(d.finalize() ^ 0xFF)
            }
            Self::P02 { data_ids } => {
                let mut d = H2F.digest();
                d.update(&data[1..]);
                d.update(&[data_ids[usize::from(counter)]]);
                u16::from(d.finalize())
            }
            Self::P05 { data_id, offset } => {
                let mut d = CCITT_FALSE.digest();
                d.update(&data[..offset]);
                d.update(&data[offset + 2..]);
                d.update(&data_id.to_le_bytes());
                d.finalize()
            }
        })
    }

    /// Writes `counter` (and Profile 1's Data ID nibble) and then the CRC into `data`; false
    /// when the frame is too short for the header.
    pub fn protect(&self, data: &mut [u8], counter: u16) -> bool {
        if data.len() < self.min_len() {
            return false;
        }
        let counter = counter % self.counter_modulus();
        match *self {
            Self::P01 { data_id, mode } => {
                let nibble = match mode {
                    DataIdMode::Nibble => ((data_id >> 8) as u8 & 0x0F) << 4,
                    _ => data[1] & 0xF0,
                };
                data[1] = nibble | counter as u8;
            }
            Self::P02 { .. } => data[1] = (data[1] & 0xF0) | counter as u8,
            Self::P05 { offset, .. } => data[offset + 2] = counter as u8,
        }
        let crc = self.crc(data).unwrap_or(0);
        match *self {
            Self::P01 { .. } | Self::P02 { .. } => data[0] = crc as u8,
            Self::P05 { offset, .. } => {
                data[offset..offset + 2].copy_from_slice(&crc.to_le_bytes())
            }
        }
        true
    }

    /// Whether the CRC (and Profile 1's Data ID nibble) is right.
    pub fn crc_ok(&self, data: &[u8]) -> bool {
        let Some(want) = self.crc(data) else {
            return false;
        };
        match *self {
            Self::P01 { data_id, mode } => {
                let nibble_ok =
                    mode != DataIdMode::Nibble || u16::from(data[1] >> 4) == (data_id >> 8) & 0x0F;
                nibble_ok && u16::from(data[0]) == want
            }
            Self::P02 { .. } => u16::from(data[0]) == want,
            Self::P05 { offset, .. } => {
                u16::from_le_bytes([data[offset], data[offset + 1]]) == want
            }
        }
    }
}

/// The receive side of one protected message: the counter last accepted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    pub profile: Profile,
    /// The largest counter step still OK (1: no frame may be lost).
    pub max_delta: u16,
    last: Option<u16>,
}

impl Checker {
    pub fn new(profile: Profile, max_delta: u16) -> Self {
        Self {
            profile,
            max_delta: max_delta.max(1),
            last: None,
        }
    }

    /// The frame's status; an OK or WRONG_SEQUENCE frame's counter becomes the last one (the
    /// profile resynchronises on it), a REPEATED or ERROR frame leaves it.
    pub fn check(&mut self, data: &[u8]) -> Status {
        if !self.profile.crc_ok(data) {
            return Status::Error;
        }
        let Some(counter) = self.profile.counter(data) else {
            return Status::Error;
        };
        let modulus = self.profile.counter_modulus();
        if counter >= modulus {
            return Status::Error;
        }
        let status = match self.last {
            None => Status::Ok,
            Some(last) => match (counter + modulus - last) % modulus {
                0 => Status::Repeated,
                d if d <= self.max_delta => Status::Ok,
                _ => Status::WrongSequence,
            },
        };
        if status != Status::Repeated {
            self.last = Some(counter);
        }
        status
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The catalogue's check values ("123456789"): CRC-8 SAE J1850 0x4B, CRC-8 AUTOSAR (8H2F)
    /// 0xDF, CRC-16 IBM-3740 (CCITT-FALSE) 0x29B1.
    #[test]
    fn the_crcs_are_the_catalogues() {
        assert_eq!(J1850.checksum(b"123456789"), 0x4B);
        assert_eq!(H2F.checksum(b"123456789"), 0xDF);
        assert_eq!(CCITT_FALSE.checksum(b"123456789"), 0x29B1);
    }

    #[test]
    fn protected_frames_check_ok_and_each_fault_has_its_status() {
        let ids: [u8; 16] = std::array::from_fn(|i| 0x10 + i as u8);
        for profile in [
            Profile::P01 {
                data_id: 0x1234,
                mode: DataIdMode::Both,
            },
            Profile::P01 {
                data_id: 0x0A34,
                mode: DataIdMode::Nibble,
            },
            Profile::P02 { data_ids: ids },
            Profile::P05 {
                data_id: 0x1234,
                offset: 0,
            },
            Profile::P05 {
                data_id: 0xBEEF,
                offset: 3,
            },
        ] {
            let mut rx = Checker::new(profile, 2);
            let mut frame = [0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88];
            for counter in 0..40 {
                assert!(profile.protect(&mut frame, counter));
                assert_eq!(rx.check(&frame), Status::Ok, "{profile:?} {counter}");
            }
            assert_eq!(rx.check(&frame), Status::Repeated, "{profile:?}");
            let m = profile.counter_modulus();
            profile.protect(&mut frame, 40 % m + 3);
            assert_eq!(rx.check(&frame), Status::WrongSequence, "{profile:?}");
            let mut bad = frame;
            bad[7] ^= 1;
            assert_eq!(rx.check(&bad), Status::Error, "{profile:?}");
            // Another Data ID: the CRC does not match.
            let other = match profile {
                Profile::P01 { mode, .. } => Profile::P01 {
                    data_id: 0x0B35,
                    mode,
                },
                Profile::P02 { .. } => Profile::P02 {
                    data_ids: [0x55; 16],
                },
                Profile::P05 { offset, .. } => Profile::P05 {
                    data_id: 0x4321,
                    offset,
                },
            };
            assert_eq!(
                Checker::new(other, 2).check(&frame),
                Status::Error,
                "{profile:?}"
            );
            assert_eq!(rx.check(&frame[..1]), Status::Error);
        }
    }
}
