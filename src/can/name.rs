//! A name in a fixed buffer (no allocation, `Copy`): a DBC message's, and so a fault
//! target's ([`crate::faults`] uses it for sensors and `bus` too).

/// A fault target's name in a fixed buffer (no allocation, `Copy`): a sensor, `bus`, or a
/// sent DBC message (upper case, so `laser` the sensor and `LASER` the frame stay apart only
/// by kind, as before).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Name {
    bytes: [u8; Name::MAX],
    len: u8,
}

impl Name {
    /// The longest name kept (DBC names are at most 32 characters by Vector's rules).
    pub const MAX: usize = 32;

    /// `s` as it is (cut at [`Name::MAX`] bytes, at a character boundary).
    pub fn new(s: &str) -> Self {
        let mut end = s.len().min(Self::MAX);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0; Self::MAX];
        bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        Self {
            bytes,
            len: end as u8,
        }
    }

    /// A DBC message's name as faults match it (ASCII upper case).
    pub fn frame(s: &str) -> Self {
        let mut n = Self::new(s);
        n.bytes[..usize::from(n.len)].make_ascii_uppercase();
        n
    }

    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes[..usize::from(self.len)]).unwrap_or("?")
    }
}

impl std::fmt::Debug for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl std::fmt::Display for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
