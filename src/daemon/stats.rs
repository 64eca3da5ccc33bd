//! The live statistics: every second of loop time the real-time loop hands its interval's
//! histograms and a snapshot to the statistics thread (a swap of preallocated boxes through
//! lock-free queues: no allocation, no lock on the loop), which adds them to its totals and
//! publishes one [`StatsMessage`] on `rig-sim/<instance>/stats`, and the device's timing on
//! `rig-sim/<instance>/rx` ([`super::device_stats`]).

use super::budget::Budget;
use super::device_stats::{DeviceInfo, DeviceQueue, DeviceTotals};
use super::histograms::{Histograms, NAMES, percentiles_ns};
use super::report::CanSummary;
use crate::can::io::CanStats;
use crate::ipc::publisher::PublishStats;
use crate::ipc::rx_stats::RxStatsMessage;
use crate::ipc::stats::{
    BudgetStats, CanCounters, FaultStats, HistogramStats, MAX_BUDGETS, MAX_FAULTS, StatsMessage,
    flags, wakeup_bucket,
};
use crate::ipc::{self, rx_stats_service, stats_service};
use crate::os::clock::monotonic_ns;
use crate::os::realtime::RtStatus;
use crate::record::StatisticsInbox;
use crate::telemetry::Snapshot;
use crate::worker::{Starting, Worker};
use crossbeam::queue::ArrayQueue;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// Interval boxes in circulation: one filling on the loop, the rest full or empty. The
/// queues hold them all, so the loop's pushes never fail (and never drop a box there).
const BOXES: usize = 4;
/// How often the thread looks for full intervals.
const POLL: Duration = Duration::from_millis(20);

/// One interval's measurements, filled by the loop.
pub struct Interval {
    pub histograms: Histograms,
    pub snapshot: Snapshot,
    /// Ticks it covers.
    pub ticks: u64,
}

/// The queues between the loop and the statistics thread, and what the loop thread learns
/// before its first tick.
pub struct StatsLink {
    pub full: ArrayQueue<Box<Interval>>,
    pub empty: ArrayQueue<Box<Interval>>,
    /// Ticks per interval: the rate, one second of loop time.
    pub ticks_per_interval: u64,
    /// The real-time set-up the loop thread got.
    pub realtime: OnceLock<RtStatus>,
    /// The counters of whichever publishes the samples, the loop or the lockstep publisher
    /// thread (set before the first tick); the loop reads them with each snapshot.
    pub published: OnceLock<Arc<PublishStats>>,
    /// The device's intervals and latencies, from the loop.
    pub device: DeviceQueue,
}

impl StatsLink {
    pub fn new(rate_hz: f64) -> Self {
        let empty = ArrayQueue::new(BOXES);
        for _ in 0..BOXES {
            let _ = empty.push(Box::new(Interval {
                histograms: Histograms::default(),
                snapshot: Snapshot::default(),
                ticks: 0,
            }));
        }
        Self {
            full: ArrayQueue::new(BOXES),
            empty,
            ticks_per_interval: rate_hz.round().max(1.0) as u64,
            realtime: OnceLock::new(),
            published: OnceLock::new(),
            device: DeviceQueue::default(),
        }
    }
}

impl StatsLink {
    /// An empty box once the statistics thread has given one back, waiting at most `wait` (it
    /// looks every [`POLL`]). For the loop's end only, where no period is kept: a lockstep run
    /// as fast as possible can end its intervals faster than the thread takes them, and its
    /// last one must still reach the thread.
    pub fn wait_for_empty(&self, wait: Duration) -> Option<Box<Interval>> {
        let until = std::time::Instant::now() + wait;
        loop {
            if let Some(b) = self.empty.pop() {
                return Some(b);
            }
            if std::time::Instant::now() >= until {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// What the statistics thread knows from the start.
pub struct StatsOptions {
    pub instance: String,
    pub rate_hz: f64,
    pub wall_clock: bool,
    pub can: Option<Arc<CanStats>>,
    /// `--budget`: the first [`MAX_BUDGETS`] are published.
    pub budgets: Vec<Budget>,
    /// `--record`: each message published is recorded too.
    pub record: Option<StatisticsInbox>,
    /// The mapping's supervised messages and reactions (none: no `rx` service).
    pub device: DeviceInfo,
}

/// Starts the statistics thread and waits until its publisher exists.
pub fn start(o: StatsOptions, link: Arc<StatsLink>) -> anyhow::Result<Worker> {
    begin(o, link)?.ready()
}

/// As [`start`], without waiting for the thread's ports ([`Starting::ready`] does).
pub fn begin(o: StatsOptions, link: Arc<StatsLink>) -> anyhow::Result<Starting> {
    let instance = o.instance.clone();
    let device = !o.device.is_empty();
    Worker::begin_after(
        "rig-sim-stats",
        move || {
            let [.., name] = ipc::daemon_node_names(&instance);
            let node = ipc::node(&name)?;
            let service = stats_service(&node, &instance)?;
            let taken = |what: &str, e: &dyn std::fmt::Debug| {
                anyhow::anyhow!(
                    "cannot publish on {} ({e:?}): is another rig-sim with instance \
                         {instance:?} running? Give this one another name with --instance",
                    ipc::service_name(&instance, what),
                )
            };
            let publisher = service
                .publisher_builder()
                .create()
                .map_err(|e| taken("stats", &e))?;
            let rx = match device {
                true => {
                    let service = rx_stats_service(&node, &instance)?;
                    let publisher = service
                        .publisher_builder()
                        .create()
                        .map_err(|e| taken("rx", &e))?;
                    Some((service, publisher))
                }
                false => None,
            };
            Ok((node, service, publisher, rx))
        },
        move |(_node, service, publisher, rx), stop| {
            let mut totals = Totals::new(o.device.clone());
            let send = |(m, d): (StatsMessage, Option<RxStatsMessage>)| {
                if let Some(r) = &o.record {
                    r.push(&m);
                }
                let _ = publisher.send_copy(m);
                if let (Some((_, p)), Some(d)) = (&rx, d) {
                    let _ = p.send_copy(d);
                }
            };
            while !stop.load(Relaxed) {
                if let Some(m) = totals.take(&link, &o) {
                    send(m);
                }
                std::thread::park_timeout(POLL);
            }
            // The last interval's totals, for a subscriber still reading.
            if let Some(m) = totals.take(&link, &o) {
                send(m);
            }
            ipc::linger_for(&service);
            if let Some((service, _)) = &rx {
                ipc::linger_for(service);
            }
        },
    )
}

struct Totals {
    since_start: Histograms,
    sequence: u64,
    buckets: [u64; crate::ipc::stats::WAKEUP_BUCKETS],
    /// None without supervised messages or reactions.
    device: Option<DeviceTotals>,
}

fn all_stats(h: &Histograms) -> [HistogramStats; 4] {
    h.all().map(|(_, h)| percentiles_ns(h))
}

impl Totals {
    fn new(device: DeviceInfo) -> Self {
        Self {
            since_start: Histograms::default(),
            sequence: 0,
            buckets: [0; crate::ipc::stats::WAKEUP_BUCKETS],
            device: (!device.is_empty()).then(|| DeviceTotals::new(device)),
        }
    }

    /// Takes every full interval back from the loop; the messages for the newest, if any.
    fn take(
        &mut self,
        link: &StatsLink,
        o: &StatsOptions,
    ) -> Option<(StatsMessage, Option<RxStatsMessage>)> {
        let mut newest = None;
        while let Some(mut interval) = link.full.pop() {
            self.since_start.add(&interval.histograms);
            for v in interval.histograms.wakeup_latency.iter_recorded() {
                self.buckets[wakeup_bucket(v.value_iterated_to())] += v.count_at_value();
            }
            newest = Some((
                all_stats(&interval.histograms),
                interval.snapshot,
                interval.ticks,
            ));
            interval.histograms.reset();
            let _ = link.empty.push(interval);
        }
        // The device's values are taken as they come (those of the interval after the
        // newest box that are already queued count in this message's last interval).
        if let Some(d) = &mut self.device {
            d.take(&link.device);
        }
        let (last, snapshot, interval_ticks) = newest?;
        self.sequence += 1;
        let device = self
            .device
            .as_mut()
            .map(|d| d.message(self.sequence, &snapshot, &link.device));
        Some((
            self.message(link, o, last, &snapshot, interval_ticks),
            device,
        ))
    }

    fn message(
        &self,
        link: &StatsLink,
        o: &StatsOptions,
        last: [HistogramStats; 4],
        s: &Snapshot,
        interval_ticks: u64,
    ) -> StatsMessage {
        let c = &s.counters;
        let mut m = StatsMessage {
            sequence: self.sequence,
            wall_time_ns: monotonic_ns(),
            ticks: s.tick,
            sim_time_s: s.sim_time_s,
            rate_hz: o.rate_hz,
            interval_ticks,
            since_start: all_stats(&self.since_start),
            last_interval: last,
            overruns: c.overruns,
            catch_up_steps: c.catch_up_steps,
            skipped_periods: c.skipped_periods,
            commands_applied: c.commands_applied,
            commands_rejected_ipc: c.commands_rejected_ipc,
            // The V1 layout carries the first four reasons; the report has all of them.
            commands_rejected_can: [0, 1, 2, 3].map(|i| c.commands_rejected_can[i]),
            samples_published: s.samples_published,
            samples_publish_errors: s.samples_publish_errors,
            can: o.can.as_deref().map_or_else(Default::default, can_counters),
            speed_m_s: s.speed_m_s,
            setpoint_m_s: s.setpoint_m_s,
            rotor_rad_s: s.rotor_rad_s,
            wakeup_buckets: self.buckets,
            ..StatsMessage::default()
        };
        m.flags = state_flags(o, link.realtime.get(), s);
        m.cpu = link
            .realtime
            .get()
            .and_then(|r| r.pinned_cpu)
            .map_or(-1, |c| c as i32);
        // The loop's histograms' budgets (the device's are the report's alone).
        let loop_budgets = o.budgets.iter().filter(|b| b.rx.is_none());
        for (slot, b) in m.budgets.iter_mut().zip(loop_budgets.take(MAX_BUDGETS)) {
            *slot = BudgetStats {
                histogram: NAMES.iter().position(|n| *n == b.histogram).unwrap_or(0) as u32,
                _reserved: 0,
                quantile: b.quantile.unwrap_or(-1.0),
                limit_ns: b.limit_ns,
            };
            m.budgets_active += 1;
        }
        let active = s.faults.iter().flatten().take(MAX_FAULTS);
        for (slot, a) in m.faults.iter_mut().zip(active) {
            let remaining_s = a
                .until_tick
                .map_or(-1.0, |t| t.saturating_sub(s.tick) as f64 / o.rate_hz);
            let label = format!("{} {}", a.fault.target(), a.fault.kind());
            *slot = FaultStats::new(a.id, &label, remaining_s);
            m.faults_active += 1;
        }
        m
    }
}

fn state_flags(o: &StatsOptions, rt: Option<&RtStatus>, s: &Snapshot) -> u32 {
    let rt = rt.cloned().unwrap_or_default();
    [
        (o.wall_clock, flags::WALL_CLOCK),
        (rt.memory_locked, flags::MEMORY_LOCKED),
        (rt.sched_fifo, flags::SCHED_FIFO),
        (rt.pinned_cpu.is_some(), flags::PINNED),
        (rt.cpu_dma_latency_zero, flags::CPU_DMA_LATENCY_ZERO),
        (o.can.is_some(), flags::CAN_ENABLED),
        (s.gimbal_locked, flags::GIMBAL_LOCKED),
        (s.rotor_driven, flags::ROTOR_DRIVEN),
        (s.plant_fault.is_some(), flags::PLANT_FAULT),
        (s.flange_climb_risk, flags::FLANGE_CLIMB_RISK),
    ]
    .into_iter()
    .filter(|(on, _)| *on)
    .fold(0, |f, (_, bit)| f | bit)
}

/// The report's reading of the CAN counters, in the message's layout.
fn can_counters(c: &CanStats) -> CanCounters {
    let s = CanSummary::of("", c);
    CanCounters {
        sent: s.sent,
        received: s.received,
        dropped_queue_full: s.dropped_queue_full,
        dropped_no_buffer: s.dropped_no_buffer,
        dropped_interface_down: s.dropped_interface_down,
        dropped_other: s.dropped_other,
        dropped_unencodable: s.dropped_unencodable,
        received_dropped_queue_full: s.received_dropped_queue_full,
        reopened: s.reopened,
    }
}
