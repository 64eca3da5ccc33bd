//! The payload of `rig-sim/<instance>/stats`: the daemon's live statistics, published once a
//! second of loop time by a normal-priority thread (never by the loop). Plain `#[repr(C)]`
//! data like the other payloads; `rig-sim ipc layout` prints its offsets.

use iceoryx2::prelude::ZeroCopySend;

/// Active faults listed, at most (the fault table's size).
pub const MAX_FAULTS: usize = 16;
/// Bytes of a fault's label (`laser stuck`, `LASER drop`), UTF-8, zero padded.
pub const FAULT_LABEL_BYTES: usize = 24;
/// `--budget` limits listed, at most.
pub const MAX_BUDGETS: usize = 8;
/// Buckets of [`StatsMessage::wakeup_buckets`]: four per octave of ns, from 1 ns.
pub const WAKEUP_BUCKETS: usize = 128;
pub const BUCKETS_PER_OCTAVE: f64 = 4.0;

/// The order of the histograms in [`StatsMessage::since_start`] and
/// [`StatsMessage::last_interval`] (the report's and `--budget`'s names).
pub const HISTOGRAMS: [&str; 4] = ["wakeup_latency", "period", "compute", "publish"];

/// Flags in [`StatsMessage::flags`].
pub mod flags {
    /// The loop runs on the wall clock (else in lockstep on simulated time).
    pub const WALL_CLOCK: u32 = 1 << 0;
    pub const MEMORY_LOCKED: u32 = 1 << 1;
    pub const SCHED_FIFO: u32 = 1 << 2;
    pub const PINNED: u32 = 1 << 3;
    pub const CPU_DMA_LATENCY_ZERO: u32 = 1 << 4;
    pub const CAN_ENABLED: u32 = 1 << 5;
    pub const GIMBAL_LOCKED: u32 = 1 << 6;
    pub const ROTOR_DRIVEN: u32 = 1 << 7;
    /// The plant guard has tripped (latched until a reset).
    pub const PLANT_FAULT: u32 = 1 << 8;
    /// The flange contact's Y/Q, averaged over `contact.climb-window-m` of travel, is above
    /// Nadal's limit now.
    pub const FLANGE_CLIMB_RISK: u32 = 1 << 9;
}

/// One histogram's percentiles, in ns (all 0 while it is empty).
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimHistogramStatsV1")]
pub struct HistogramStats {
    pub count: u64,
    pub p50_ns: u64,
    pub p90_ns: u64,
    pub p99_ns: u64,
    pub p999_ns: u64,
    pub max_ns: u64,
}

/// One active fault.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimFaultStatsV1")]
pub struct FaultStats {
    /// The fault's id (scenario faults from 1, ctl's from 1001); 0 = empty slot.
    pub id: u32,
    pub label_len: u32,
    /// Seconds until it ends; negative = until cleared.
    pub remaining_s: f64,
    pub label: [u8; FAULT_LABEL_BYTES],
}

/// One `--budget` limit of the run.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimBudgetStatsV1")]
pub struct BudgetStats {
    /// Index into [`HISTOGRAMS`].
    pub histogram: u32,
    pub _reserved: u32,
    /// The quantile (0.99 for p99); negative for the maximum.
    pub quantile: f64,
    pub limit_ns: u64,
}

/// The CAN counters (all 0 without CAN), as in the report.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimCanStatsV1")]
pub struct CanCounters {
    pub sent: u64,
    pub received: u64,
    pub dropped_queue_full: u64,
    pub dropped_no_buffer: u64,
    pub dropped_interface_down: u64,
    pub dropped_other: u64,
    pub dropped_unencodable: u64,
    pub received_dropped_queue_full: u64,
    pub reopened: u64,
}

/// The daemon's statistics at the end of one interval (a second of loop time).
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, PartialEq)]
#[type_name("RigSimStatsV1")]
pub struct StatsMessage {
    /// 1 for the first message, then +1.
    pub sequence: u64,
    /// CLOCK_MONOTONIC when the message was written, ns.
    pub wall_time_ns: u64,
    pub ticks: u64,
    pub sim_time_s: f64,
    pub rate_hz: f64,
    /// Ticks the last interval covered (the rate, unless the statistics thread fell behind).
    pub interval_ticks: u64,
    /// In the order of [`HISTOGRAMS`].
    pub since_start: [HistogramStats; 4],
    pub last_interval: [HistogramStats; 4],
    pub overruns: u64,
    pub catch_up_steps: u64,
    pub skipped_periods: u64,
    pub commands_applied: u64,
    pub commands_rejected_ipc: u64,
    /// CAN command frames rejected: unknown ID, wrong DLC, value out of range, stale counter
    /// (bad checksums and multiplexor values are in the run's report).
    pub commands_rejected_can: [u64; 4],
    pub samples_published: u64,
    pub samples_publish_errors: u64,
    pub can: CanCounters,
    pub speed_m_s: f64,
    pub setpoint_m_s: f64,
    pub rotor_rad_s: f64,
    /// [`flags`].
    pub flags: u32,
    /// The loop's CPU (when pinned), else -1.
    pub cpu: i32,
    pub faults_active: u32,
    pub budgets_active: u32,
    pub faults: [FaultStats; MAX_FAULTS],
    /// The wake-up latency since start: bucket k counts wake-ups in
    /// [2^(k/4), 2^((k+1)/4)) ns (bucket 0 also holds 0 ns; the last holds everything above).
    pub wakeup_buckets: [u64; WAKEUP_BUCKETS],
    /// The run's `--budget` limits, `budgets_active` of them.
    pub budgets: [BudgetStats; MAX_BUDGETS],
}

impl Default for StatsMessage {
    fn default() -> Self {
        Self {
            sequence: 0,
            wall_time_ns: 0,
            ticks: 0,
            sim_time_s: 0.0,
            rate_hz: 0.0,
            interval_ticks: 0,
            since_start: Default::default(),
            last_interval: Default::default(),
            overruns: 0,
            catch_up_steps: 0,
            skipped_periods: 0,
            commands_applied: 0,
            commands_rejected_ipc: 0,
            commands_rejected_can: [0; 4],
            samples_published: 0,
            samples_publish_errors: 0,
            can: CanCounters::default(),
            speed_m_s: 0.0,
            setpoint_m_s: 0.0,
            rotor_rad_s: 0.0,
            flags: 0,
            cpu: -1,
            faults_active: 0,
            budgets_active: 0,
            faults: [FaultStats::default(); MAX_FAULTS],
            wakeup_buckets: [0; WAKEUP_BUCKETS],
            budgets: [BudgetStats::default(); MAX_BUDGETS],
        }
    }
}

/// The bucket of [`StatsMessage::wakeup_buckets`] a latency of `ns` falls in.
pub fn wakeup_bucket(ns: u64) -> usize {
    if ns <= 1 {
        return 0;
    }
    let k = ((ns as f64).log2() * BUCKETS_PER_OCTAVE).floor() as usize;
    k.min(WAKEUP_BUCKETS - 1)
}

impl FaultStats {
    pub fn new(id: u32, label: &str, remaining_s: f64) -> Self {
        let (label_len, label) = super::fixed::fill(label);
        Self {
            id,
            label_len,
            remaining_s,
            label,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_quarter_octaves() {
        assert_eq!(wakeup_bucket(0), 0);
        assert_eq!(wakeup_bucket(1), 0);
        assert_eq!(wakeup_bucket(2), 4);
        assert_eq!(wakeup_bucket(1024), 40);
        assert_eq!(wakeup_bucket(1023), 39);
        assert_eq!(wakeup_bucket(u64::MAX), WAKEUP_BUCKETS - 1);
    }
}
