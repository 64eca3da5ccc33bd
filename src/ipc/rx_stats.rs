//! The payload of `rig-sim/<instance>/rx`: the device's timing as the rig measures it, its
//! supervised received messages and its reactions (docs/dbc.md, "Device timing and E2E").
//! Published by the statistics thread with each [`super::stats::StatsMessage`] (the same
//! `sequence`), only by a daemon whose mapping supervises a message or declares a reaction.
//! Plain `#[repr(C)]` data; `rig-sim ipc layout` prints its offsets. Names are
//! [`super::fixed`] text.

use super::stats::HistogramStats;
use iceoryx2::prelude::ZeroCopySend;

/// Supervised received messages listed, at most (the mapping's first, in DBC order).
pub const MAX_RX_MESSAGES: usize = crate::telemetry::MAX_RX_BRIEF;
/// Reactions listed, at most (the mapping's first, by name).
pub const MAX_REACTIONS: usize = crate::telemetry::MAX_REACTION_BRIEF;
/// Bytes of a name (a DBC message's or a reaction's), UTF-8, zero padded.
pub const NAME_BYTES: usize = 32;

/// Bits of [`RxMessageStats::flags`] and [`ReactionStats::flags`].
pub mod flags {
    /// The message is timed out now (no valid frame for its timeout, not yet recovered).
    pub const TIMED_OUT: u32 = 1 << 0;
    /// The message is E2E protected (its `e2e` counts mean something).
    pub const E2E: u32 = 1 << 1;
    /// A reaction's stimulus waits for its answer now.
    pub const WAITING: u32 = 1 << 2;
}

/// One supervised received message: the time between its valid frames, since the run
/// started and over the last interval, and its counts since the start.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimRxMessageStatsV1")]
pub struct RxMessageStats {
    pub name: [u8; NAME_BYTES],
    pub name_len: u32,
    /// [`flags`].
    pub flags: u32,
    /// The expected cycle, ns (0: an event message, supervised for its timeout only).
    pub cycle_ns: u64,
    /// A frame later than cycle + tolerance after the previous valid one is a miss.
    pub tolerance_ns: u64,
    pub timeout_ns: u64,
    pub misses: u64,
    pub timeouts: u64,
    /// Frames by E2E receive status: ok, repeated, wrong sequence, error.
    pub e2e: [u64; 4],
    pub since_start: HistogramStats,
    pub last_interval: HistogramStats,
}

/// One declared reaction: stimulus to answer latencies and counts.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimReactionStatsV1")]
pub struct ReactionStats {
    pub name: [u8; NAME_BYTES],
    pub name_len: u32,
    /// [`flags`].
    pub flags: u32,
    /// A stimulus unanswered this long counts as unanswered.
    pub within_ns: u64,
    pub triggers: u64,
    pub answered: u64,
    pub unanswered: u64,
    pub since_start: HistogramStats,
    pub last_interval: HistogramStats,
}

/// The device's timing at the end of one statistics interval.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimRxStatsV1")]
pub struct RxStatsMessage {
    /// The `sequence` of the statistics message published with it.
    pub sequence: u64,
    /// CLOCK_MONOTONIC when the message was written, ns.
    pub wall_time_ns: u64,
    pub ticks: u64,
    pub sim_time_s: f64,
    pub messages_active: u32,
    pub reactions_active: u32,
    /// Intervals and latencies the loop could not hand to the statistics thread (its queue
    /// was full): missing from the histograms here, never from the report.
    pub values_dropped: u64,
    pub messages: [RxMessageStats; MAX_RX_MESSAGES],
    pub reactions: [ReactionStats; MAX_REACTIONS],
}
