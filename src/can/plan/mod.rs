//! The CAN plan: a DBC and a mapping compiled at start into fixed tables the tick encodes and
//! decodes with, without allocating, locking or blocking. [`compile`] builds it (and every
//! diagnostic `rig-sim can check` prints), [`tx`] and [`rx`] run it.

pub mod check;
pub mod compile;
pub mod firmware;
pub mod load;
pub mod mapping;
pub mod options;
pub mod quantity;
pub mod rx;
pub mod tx;
pub mod units;

use super::signal::SignalCodec;
use crate::can::name::Name;
pub use rx::{Decoded, Held, RxMessage};
pub use tx::TxMessage;

/// How often a sent message goes out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cycle {
    /// Every this many ticks.
    Every(u64),
    /// When its payload changes, at most once per this many ticks.
    OnChange { min_ticks: u64 },
}

/// A message's multiplexor: its switch signal and the pages mapped.
#[derive(Clone, Debug, PartialEq)]
pub struct Mux {
    pub codec: SignalCodec,
    pub signal: String,
    pub pages: Vec<u64>,
}

/// Where a message's checksum sits and how it is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChecksumSlot {
    pub kind: super::protect::Checksum,
    pub byte: usize,
    /// A Data ID (low byte, high byte) the checksum covers before the payload (`data-id`).
    pub data_id: Option<u16>,
}

impl ChecksumSlot {
    /// The checksum `payload` should carry in its slot.
    #[inline]
    pub fn of(&self, payload: &[u8]) -> u8 {
        let id = self.data_id.map(u16::to_le_bytes);
        self.kind
            .of_except_after(id.as_ref().map_or(&[][..], |b| &b[..]), payload, self.byte)
    }
}

/// A DBC message's identity on the bus.
#[derive(Clone, Debug, PartialEq)]
pub struct Identity {
    pub name: String,
    /// The name as faults match it (upper case).
    pub key: Name,
    pub id: u32,
    pub extended: bool,
    pub fd: bool,
    pub len: u8,
}

/// The compiled plan.
#[derive(Clone, Debug, Default)]
pub struct CanPlan {
    pub tx: Vec<TxMessage>,
    pub rx: Vec<RxMessage>,
    /// Receive filters (SocketCAN `can_id`, `can_mask`, with the EFF flag where extended).
    pub filters: Vec<(u32, u32)>,
    /// Whether the socket must take CAN FD frames.
    pub fd: bool,
    /// The DBC's path, for reports.
    pub dbc: String,
    /// Reaction latencies to measure (`[reaction.NAME]`).
    pub reactions: Vec<crate::can::reaction::Reaction>,
}

impl CanPlan {
    /// The received message a frame belongs to.
    #[inline]
    pub fn rx_index(&self, id: u32, extended: bool) -> Option<usize> {
        self.rx
            .iter()
            .position(|m| m.identity.id == id && m.identity.extended == extended)
    }

    /// The names of the sent messages (bus fault targets).
    pub fn sent_names(&self) -> Vec<&str> {
        self.tx.iter().map(|m| m.identity.name.as_str()).collect()
    }

    /// Whether a bus fault may target `name` (a sent message, any case).
    pub fn has_sent(&self, name: &Name) -> bool {
        self.tx.iter().any(|m| m.identity.key == *name)
    }
}
