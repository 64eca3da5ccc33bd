//! The device's timing on the statistics service (`rig-sim/<instance>/rx`): the loop hands
//! each supervised message's interval and each reaction's latency to the statistics thread
//! through a lock-free queue (no allocation, no lock on the loop), which records them into
//! its own histograms, since the start and over the last interval; the counts come with the
//! interval's snapshot.

use super::histograms::{new_histogram, percentiles_ns};
use crate::can::plan::CanPlan;
use crate::ipc::fixed::fill;
use crate::ipc::rx_stats::{
    MAX_REACTIONS, MAX_RX_MESSAGES, ReactionStats, RxMessageStats, RxStatsMessage, flags,
};
use crate::telemetry::Snapshot;
use crossbeam::queue::ArrayQueue;
use hdrhistogram::Histogram;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Values in flight between the loop and the statistics thread, at most (the thread takes
/// them every 20 ms: room for 8 messages at a 1 ms cycle, ten times over).
const QUEUE: usize = 4096;

/// One measured value of the device's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DeviceValue {
    /// The interval between two valid frames of supervised message `slot`, ns.
    Interval { slot: u8, ns: u64 },
    /// A latency of reaction `slot`, ns.
    Latency { slot: u8, ns: u64 },
}

/// The queue from the loop.
pub struct DeviceQueue {
    values: ArrayQueue<DeviceValue>,
    /// Values the loop found no room for.
    pub dropped: AtomicU64,
}

impl Default for DeviceQueue {
    fn default() -> Self {
        Self {
            values: ArrayQueue::new(QUEUE),
            dropped: AtomicU64::new(0),
        }
    }
}

impl DeviceQueue {
    /// From the loop: never blocks, never allocates.
    #[inline]
    pub fn push(&self, v: DeviceValue) {
        if self.values.push(v).is_err() {
            self.dropped.fetch_add(1, Relaxed);
        }
    }
}

/// What the statistics thread knows of one supervised message from the start.
#[derive(Clone, Debug, PartialEq)]
pub struct RxInfo {
    pub name: String,
    pub cycle_ns: Option<u64>,
    pub tolerance_ns: u64,
    pub timeout_ns: u64,
    pub e2e: bool,
}

/// What it knows of one reaction.
#[derive(Clone, Debug, PartialEq)]
pub struct ReactionInfo {
    pub name: String,
    pub within_ns: u64,
}

/// The mapping's supervised messages and reactions, as the service lists them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeviceInfo {
    pub rx: Vec<RxInfo>,
    pub reactions: Vec<ReactionInfo>,
}

impl DeviceInfo {
    /// The first [`MAX_RX_MESSAGES`] supervised messages and [`MAX_REACTIONS`] reactions, in
    /// the order of the snapshot's briefs.
    pub fn of(plan: &CanPlan) -> Self {
        let rx = plan.rx.iter().filter_map(|m| {
            let s = m.supervisor.as_ref()?;
            Some(RxInfo {
                name: m.identity.name.clone(),
                cycle_ns: s.rule.cycle_ns,
                tolerance_ns: s.rule.tolerance_ns,
                timeout_ns: s.rule.timeout_ns,
                e2e: m.e2e.is_some(),
            })
        });
        let reactions = plan.reactions.iter().map(|r| ReactionInfo {
            name: r.name.clone(),
            within_ns: r.within_ns,
        });
        Self {
            rx: rx.take(MAX_RX_MESSAGES).collect(),
            reactions: reactions.take(MAX_REACTIONS).collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.rx.is_empty() && self.reactions.is_empty()
    }
}

/// Since the start and since the last message.
struct Pair {
    since_start: Histogram<u64>,
    last: Histogram<u64>,
}

impl Pair {
    fn new() -> Self {
        Self {
            since_start: new_histogram(),
            last: new_histogram(),
        }
    }

    fn record(&mut self, ns: u64) {
        let v = ns.clamp(1, crate::can::supervision::HIGHEST_NS);
        self.since_start.saturating_record(v);
        self.last.saturating_record(v);
    }
}

/// The statistics thread's histograms of the device's values.
pub struct DeviceTotals {
    info: DeviceInfo,
    rx: Vec<Pair>,
    reactions: Vec<Pair>,
}

impl DeviceTotals {
    pub fn new(info: DeviceInfo) -> Self {
        Self {
            rx: info.rx.iter().map(|_| Pair::new()).collect(),
            reactions: info.reactions.iter().map(|_| Pair::new()).collect(),
            info,
        }
    }

    /// Records every value queued so far.
    pub fn take(&mut self, q: &DeviceQueue) {
        while let Some(v) = q.values.pop() {
            let (pairs, slot, ns) = match v {
                DeviceValue::Interval { slot, ns } => (&mut self.rx, slot, ns),
                DeviceValue::Latency { slot, ns } => (&mut self.reactions, slot, ns),
            };
            if let Some(p) = pairs.get_mut(usize::from(slot)) {
                p.record(ns);
            }
        }
    }

    /// The message at the snapshot `s` (its counts); the last interval's histograms start
    /// over.
    pub fn message(&mut self, sequence: u64, s: &Snapshot, q: &DeviceQueue) -> RxStatsMessage {
        let mut m = RxStatsMessage {
            sequence,
            wall_time_ns: crate::os::clock::monotonic_ns(),
            ticks: s.tick,
            sim_time_s: s.sim_time_s,
            values_dropped: q.dropped.load(Relaxed),
            ..Default::default()
        };
        for (i, (info, pair)) in self.info.rx.iter().zip(&mut self.rx).enumerate() {
            let brief = s.rx[i];
            let (name_len, name) = fill(&info.name);
            let timed_out = brief.is_some_and(|b| b.timed_out);
            m.messages[i] = RxMessageStats {
                name,
                name_len,
                flags: if timed_out { flags::TIMED_OUT } else { 0 }
                    | if info.e2e { flags::E2E } else { 0 },
                cycle_ns: info.cycle_ns.unwrap_or(0),
                tolerance_ns: info.tolerance_ns,
                timeout_ns: info.timeout_ns,
                misses: brief.map_or(0, |b| b.misses),
                timeouts: brief.map_or(0, |b| b.timeouts),
                e2e: brief.map_or([0; 4], |b| b.e2e),
                since_start: percentiles_ns(&pair.since_start),
                last_interval: percentiles_ns(&pair.last),
            };
            pair.last.reset();
            m.messages_active += 1;
        }
        for (i, (info, pair)) in self
            .info
            .reactions
            .iter()
            .zip(&mut self.reactions)
            .enumerate()
        {
            let brief = s.reactions[i];
            let (name_len, name) = fill(&info.name);
            m.reactions[i] = ReactionStats {
                name,
                name_len,
                flags: if brief.is_some_and(|b| b.waiting) {
                    flags::WAITING
                } else {
                    0
                },
                within_ns: info.within_ns,
                triggers: brief.map_or(0, |b| b.triggers),
                answered: brief.map_or(0, |b| b.answered),
                unanswered: brief.map_or(0, |b| b.unanswered),
                since_start: percentiles_ns(&pair.since_start),
                last_interval: percentiles_ns(&pair.last),
            };
            pair.last.reset();
            m.reactions_active += 1;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::{ReactionBrief, RxBrief};

    const MS: u64 = 1_000_000;

    fn info() -> DeviceInfo {
        DeviceInfo {
            rx: vec![RxInfo {
                name: "DRIVE_CMD".into(),
                cycle_ns: Some(20 * MS),
                tolerance_ns: 2 * MS,
                timeout_ns: 60 * MS,
                e2e: true,
            }],
            reactions: vec![ReactionInfo {
                name: "brake".into(),
                within_ns: 500 * MS,
            }],
        }
    }

    #[test]
    fn values_land_in_their_slots_and_the_last_interval_starts_over() {
        let q = DeviceQueue::default();
        let mut t = DeviceTotals::new(info());
        for ms in [19, 20, 21, 40] {
            q.push(DeviceValue::Interval {
                slot: 0,
                ns: ms * MS,
            });
        }
        q.push(DeviceValue::Latency {
            slot: 0,
            ns: 33 * MS,
        });
        // Slots the service does not list are ignored.
        q.push(DeviceValue::Interval { slot: 7, ns: MS });
        t.take(&q);
        let mut s = Snapshot::default();
        s.rx[0] = Some(RxBrief {
            name: crate::can::name::Name::new("DRIVE_CMD"),
            intervals: 4,
            max_interval_ns: 40 * MS,
            misses: 1,
            timeouts: 0,
            timed_out: true,
            e2e: [4, 0, 1, 0],
        });
        s.reactions[0] = Some(ReactionBrief {
            name: crate::can::name::Name::new("brake"),
            triggers: 2,
            answered: 1,
            unanswered: 0,
            max_latency_ns: 33 * MS,
            waiting: true,
        });
        let m = t.message(1, &s, &q);
        assert_eq!((m.messages_active, m.reactions_active), (1, 1));
        let r = &m.messages[0];
        assert_eq!(r.since_start.count, 4);
        assert!(r.since_start.max_ns.abs_diff(40 * MS) < 40 * MS / 1000);
        assert_eq!(
            (r.misses, r.e2e, r.flags),
            (1, [4, 0, 1, 0], flags::TIMED_OUT | flags::E2E)
        );
        assert_eq!((r.cycle_ns, r.timeout_ns), (20 * MS, 60 * MS));
        let a = &m.reactions[0];
        assert_eq!((a.triggers, a.answered, a.flags), (2, 1, flags::WAITING));
        assert_eq!(a.since_start.count, 1);
        q.push(DeviceValue::Interval {
            slot: 0,
            ns: 20 * MS,
        });
        t.take(&q);
        let m = t.message(2, &s, &q);
        assert_eq!(m.messages[0].since_start.count, 5);
        assert_eq!(m.messages[0].last_interval.count, 1);
        assert_eq!(m.reactions[0].last_interval.count, 0);
    }

    #[test]
    fn a_full_queue_counts_what_it_drops() {
        let q = DeviceQueue::default();
        for _ in 0..QUEUE + 3 {
            q.push(DeviceValue::Latency { slot: 0, ns: MS });
        }
        assert_eq!(q.dropped.load(Relaxed), 3);
    }
}
