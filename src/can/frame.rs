//! A CAN frame as it crosses the lock-free queues: classic (up to 8 bytes) or CAN FD (up to
//! 64), standard (11-bit) or extended (29-bit) ID. Plain data, `Copy`, no allocation.

/// The largest payload, bytes (CAN FD).
pub const MAX_DATA: usize = 64;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawFrame {
    /// The 11- or 29-bit identifier (without flags).
    pub id: u32,
    pub extended: bool,
    /// A CAN FD frame (then `len` is one of 0-8, 12, 16, 20, 24, 32, 48, 64).
    pub fd: bool,
    /// Payload bytes.
    pub len: u8,
    pub data: [u8; MAX_DATA],
}

impl Default for RawFrame {
    fn default() -> Self {
        Self {
            id: 0,
            extended: false,
            fd: false,
            len: 0,
            data: [0; MAX_DATA],
        }
    }
}

impl RawFrame {
    /// A classic standard-ID frame with these bytes (at most 8).
    pub fn classic(id: u16, bytes: &[u8]) -> Self {
        let mut f = Self {
            id: u32::from(id),
            len: bytes.len().min(8) as u8,
            ..Self::default()
        };
        f.data[..usize::from(f.len)].copy_from_slice(&bytes[..usize::from(f.len)]);
        f
    }

    /// A data frame, checked: the ID within 11 or 29 bits, the length one a classic or CAN FD
    /// frame can have.
    pub fn checked(id: u32, extended: bool, fd: bool, bytes: &[u8]) -> Result<Self, String> {
        let max_id = if extended { 0x1FFF_FFFF } else { 0x7FF };
        if id > max_id {
            return Err(format!(
                "ID {id:#X} is more than {} bits",
                if extended { 29 } else { 11 }
            ));
        }
        if !valid_length(bytes.len(), fd) {
            let kind = if fd { "CAN FD" } else { "classic CAN" };
            return Err(format!(
                "{} data bytes: not a {kind} frame's length",
                bytes.len()
            ));
        }
        let mut f = Self {
            id,
            extended,
            fd,
            len: bytes.len() as u8,
            ..Self::default()
        };
        f.data[..bytes.len()].copy_from_slice(bytes);
        Ok(f)
    }

    /// The payload.
    #[inline]
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len).min(MAX_DATA)]
    }

    /// The first eight bytes as a little-endian word (rig.dbc's Intel layouts).
    #[inline]
    pub fn word(&self) -> u64 {
        let mut b = [0; 8];
        b.copy_from_slice(&self.data[..8]);
        u64::from_le_bytes(b)
    }

    /// The ID as candump writes it: three hex digits standard, eight extended.
    pub fn id_text(&self) -> String {
        if self.extended {
            format!("{:08X}", self.id)
        } else {
            format!("{:03X}", self.id)
        }
    }
}

/// The CAN FD payload lengths (a DLC code's length).
pub const FD_LENGTHS: [u8; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// Whether `len` is a payload length some frame can have (classic: 0-8; FD: a DLC code's).
pub fn valid_length(len: usize, fd: bool) -> bool {
    if fd {
        FD_LENGTHS.contains(&(len as u8)) && len <= MAX_DATA
    } else {
        len <= 8
    }
}
