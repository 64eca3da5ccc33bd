//! The real-time loop: wait for the deadline, take commands and ctl requests, play the
//! scenario's due actions, step the rig, pass the reading and frames through the active
//! faults, publish (and record).
//! Nothing in [`TickLoop::run`] calls the system allocator, locks or blocks
//! (tests/no_alloc.rs watches it): the histograms, queues, fault table and delay line exist
//! before it starts, commands come from an iceoryx2 subscriber (lock-free, no allocation on
//! receive), each sample is published here, once per step, by the loop's own iceoryx2
//! publisher (its per-loan allocation served by the real-time pool,
//! [`crate::os::rt_alloc`], and freed within the tick), and CAN frames, ctl replies and
//! records leave through lock-free queues to their own threads.
//!
//! Missed deadlines: when a wake-up comes a whole period or more late, the tick counts as an
//! overrun and the loop catches up with extra plant steps (each published, so sequence numbers
//! stay contiguous), at most `max_catch_up_steps`; periods beyond that are skipped and counted,
//! and the deadline moves to the next period still ahead, as cyclictest does.

use super::histograms::{Histograms, OnTime, TickTimes};
use super::player::Player;
use super::stats::{Interval, StatsLink};
use crate::can::io::CanLink;
use crate::can::plan::CanPlan;
use crate::ctl::link::{CtlLink, REQUESTS_PER_TICK};
use crate::ipc::StateSample;
use crate::ipc::commands::CommandInbox;
use crate::ipc::handoff::Handoff;
use crate::ipc::publisher::SamplePublisher;
use crate::os::clock::{Clock, monotonic_ns};
use crate::record::event::{Event, Source};
use crate::record::{Record, Recorder};
use crate::rig::{Command, CommandLimits, Reading, Rig};
use crate::scenario::words::{ClockRequest, Request};
use crate::telemetry::{Counters, Reply, Snapshot};
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::time::Duration;

mod can_in;
mod outputs;
#[cfg(test)]
mod tests;

/// A supervised message's timeout is decided this much after its `timeout-ms` in a paced run
/// (the CAN thread's read interval and a margin).
const TIMEOUT_GRACE_NS: u64 = 2_000_000;

/// How often a held loop looks at its stop flag (the control thread wakes it at once for a
/// request).
const HELD_POLL: Duration = Duration::from_millis(10);

/// At the loop's end, how long the last interval waits for the statistics thread to give a box
/// back (it looks every 20 ms; a starved one on a loaded machine may take longer).
const LAST_INTERVAL_WAIT: Duration = Duration::from_secs(1);

#[derive(Clone, Copy, Debug)]
pub struct LoopSettings {
    pub period_ns: u64,
    pub max_catch_up_steps: u64,
    /// Stop after this many ticks (`--duration`); None = until stopped.
    pub max_ticks: Option<u64>,
    pub limits: CommandLimits,
    /// `--hold`: start paused at t = 0; the control service's `step N` / `advance S` /
    /// `run` / `pause` drive the clock (lockstep only).
    pub hold: bool,
}

/// Where the loop's samples and frames go, and where its commands come from; any may be
/// absent.
pub struct Ports<'a> {
    pub commands: Option<CommandInbox>,
    /// Where every step's sample goes.
    pub samples: Option<SampleSink<'a>>,
    pub can: Option<&'a CanLink>,
    /// `rig-sim ctl` requests from the control thread.
    pub ctl: Option<&'a CtlLink>,
    /// `--record`: every frame sent and received, every sample.
    pub record: Option<&'a Recorder>,
    /// Wake the CAN and recorder threads every this many ticks (1 on the wall clock; more in
    /// an as-fast-as-possible lockstep run, where a wake-up per tick would cost more than the
    /// tick itself). The recorder wakes its thread itself when its queue is full.
    pub wake_every_ticks: u64,
    /// The live statistics: a second's histograms and a snapshot, handed over each second.
    pub stats: Option<&'a StatsLink>,
}

/// The sample sink: published from this thread, or (as fast as possible in lockstep) handed
/// to a publisher thread.
#[derive(Clone, Copy)]
pub enum SampleSink<'a> {
    Publish(&'a SamplePublisher),
    Handoff(&'a Handoff),
}

impl SampleSink<'_> {
    #[inline]
    fn send(self, sample: StateSample) {
        match self {
            Self::Publish(p) => p.publish(sample),
            Self::Handoff(h) => h.push_waiting(sample),
        }
    }

    /// Once per tick: the tick event (the publisher thread notifies per batch itself).
    #[inline]
    fn end_of_tick(self) {
        if let Self::Publish(p) = self {
            p.notify();
        }
    }

    /// With the other helper threads, every `wake_every_ticks`.
    #[inline]
    fn wake(self) {
        if let Self::Handoff(h) = self {
            h.wake();
        }
    }

    /// Held lockstep: every sample of the ticks run is published before the step is
    /// answered (the loop's own publisher has sent each already).
    fn flush(self) {
        if let Self::Handoff(h) = self {
            h.flush();
        }
    }
}

/// Called after every tick (a no-op in the daemon; tests use it to watch the loop).
pub trait Observer {
    fn after_tick(&mut self, _ticks: u64) {}
}

pub struct NoObserver;
impl Observer for NoObserver {}

pub struct TickLoop<'a> {
    pub rig: Rig,
    pub clock: Clock,
    pub settings: LoopSettings,
    pub ports: Ports<'a>,
    pub stop: &'a AtomicBool,
    pub counters: Counters,
    pub histograms: Histograms,
    /// The scenario, the faults, the delayed frames.
    pub player: Player,
    /// The CAN plan: the DBC's messages the loop sends and accepts, compiled (its message
    /// counters are the report's per-message figures).
    pub plan: CanPlan,
    /// The last tick's reading (what `ctl status` reports).
    last: Reading,
    /// The last tick's sample (a reaction's answer may be compared with a sent quantity).
    last_sample: crate::ipc::StateSample,
    /// Each received message's place among the supervised ones (the statistics' slot; None:
    /// not supervised, or beyond those the service lists).
    rx_slot: Vec<Option<u8>>,
    /// The statistics interval now filling, and the tick that ends it.
    interval: Option<Box<Interval>>,
    interval_ends: u64,
    interval_started: u64,
    /// Frames queued since the CAN thread was last woken (at 10 kHz with 1 kHz frames, nine
    /// ticks in ten queue none and need no wake-up system call).
    can_pending: bool,
    /// Held lockstep: the tick the loop may run to (None: free running).
    hold_until: Option<u64>,
    /// The `step` being run: its request's number and the state when it began.
    stepping: Option<(u64, Snapshot)>,
    /// As fast as possible in lockstep: the wake-ups and periods not yet in [`Self::histograms`]
    /// and in the interval's (all on time).
    on_time: OnTime,
    interval_on_time: OnTime,
}

impl<'a> TickLoop<'a> {
    pub fn new(
        rig: Rig,
        clock: Clock,
        settings: LoopSettings,
        ports: Ports<'a>,
        stop: &'a AtomicBool,
        player: Player,
        plan: CanPlan,
    ) -> Self {
        let mut plan = plan;
        // Paced runs take a frame's time from its kernel timestamp, and the CAN thread reads
        // every millisecond: a timeout is decided that much later.
        let grace_ns = if clock.loop_ns_of(0).is_some() {
            TIMEOUT_GRACE_NS
        } else {
            0
        };
        for s in plan.rx.iter_mut().filter_map(|m| m.supervisor.as_mut()) {
            s.rule.grace_ns = grace_ns;
        }
        let mut supervised = 0;
        let rx_slot = plan
            .rx
            .iter()
            .map(|m| {
                m.supervisor.as_ref()?;
                supervised += 1;
                u8::try_from(supervised - 1)
                    .ok()
                    .filter(|s| usize::from(*s) < crate::ipc::rx_stats::MAX_RX_MESSAGES)
            })
            .collect();
        let interval = ports.stats.and_then(|l| l.empty.pop());
        let interval_ends = ports.stats.map_or(u64::MAX, |l| l.ticks_per_interval);
        Self {
            player,
            last: Reading::default(),
            last_sample: Default::default(),
            plan,
            rig,
            clock,
            settings,
            ports,
            stop,
            counters: Counters::default(),
            histograms: Histograms::default(),
            can_pending: false,
            rx_slot,
            interval,
            interval_ends,
            interval_started: 0,
            hold_until: settings.hold.then_some(0),
            stepping: None,
            on_time: OnTime::default(),
            interval_on_time: OnTime::default(),
        }
    }

    /// Held and at the tick it may run to.
    fn held(&self) -> bool {
        self.hold_until.is_some_and(|t| self.counters.ticks >= t)
    }

    /// While held: publishes what is waiting, answers the step that got here, then takes
    /// control requests (a step, run or pause, or any other, acted on at once: nothing
    /// happens between now and the next tick) until one lets the clock go on, or a stop.
    /// The one place the loop waits for something other than its clock (lockstep only).
    /// True when it was held.
    fn wait_while_held(&mut self) -> bool {
        if !self.held() {
            return false;
        }
        self.flush();
        self.end_step(Ok(()));
        while self.held() && !self.done() {
            self.take_ctl();
            if self.held() {
                std::thread::park_timeout(HELD_POLL);
            }
        }
        // A paced run goes on at its pace from here.
        self.clock
            .resume_at(self.counters.ticks * self.settings.period_ns);
        true
    }

    /// Publishes what is waiting and hands the CAN thread every queued frame.
    fn flush(&mut self) {
        if let Some(s) = self.ports.samples {
            s.flush();
        }
        if let Some(can) = self.ports.can {
            can.flush();
            self.can_pending = false;
        }
        if let Some(r) = self.ports.record {
            r.wake();
        }
    }

    /// Answers the step being run (its ticks done, or cut short).
    fn end_step(&mut self, outcome: Result<(), &'static str>) {
        let Some((seq, before)) = self.stepping.take() else {
            return;
        };
        if let Some(ctl) = self.ports.ctl {
            ctl.reply(Reply {
                seq,
                outcome,
                before,
                after: self.snapshot(),
            });
        }
    }

    /// `step N`, `run`, `pause`: the hold's new end. A step is answered when its ticks are
    /// done ([`Self::end_step`]); the others at once.
    fn clock_request(&mut self, seq: u64, r: ClockRequest) -> Option<Result<(), &'static str>> {
        if self.clock.is_wall() {
            return Some(Err(
                "the wall clock cannot be held or stepped (real time): run with --clock virtual",
            ));
        }
        let now = self.counters.ticks;
        match r {
            ClockRequest::Step(n) => {
                if self.stepping.is_some() {
                    return Some(Err("a step is being run: wait for its answer, or pause"));
                }
                let until = now.saturating_add(n);
                self.hold_until = Some(until);
                self.stepping = Some((seq, self.snapshot()));
                None
            }
            ClockRequest::Run => {
                self.end_step(Err("interrupted by `run`"));
                self.hold_until = None;
                Some(Ok(()))
            }
            ClockRequest::Pause => {
                self.end_step(Err("interrupted by `pause`"));
                self.hold_until = Some(now);
                Some(Ok(()))
            }
        }
    }

    fn done(&self) -> bool {
        self.stop.load(Relaxed)
            || self
                .settings
                .max_ticks
                .is_some_and(|n| self.counters.ticks >= n)
    }

    pub fn run(&mut self, observer: &mut impl Observer) {
        let loop_started = monotonic_ns();
        let period = self.settings.period_ns;
        let mut deadline = 0_u64;
        let mut last_wake: Option<u64> = None;
        // As fast as possible in lockstep there is no wake-up to time a tick from: each tick
        // runs from the end of the last one's publishing to the end of its own (the loop's
        // whole iteration, every nanosecond counted once), two clock reads a tick instead of
        // four (docs/performance.md).
        let as_fast = !self.clock.can_overrun();
        let mut last_end: Option<u64> = None;
        if let Some(ctl) = self.ports.ctl {
            // For the control thread's wake-ups while the loop is held.
            let _ = ctl.loop_thread.set(std::thread::current());
        }
        while !self.done() {
            if self.wait_while_held() {
                // Loop time stands where the ticks do (the clock resumed there); the held
                // time is no period, and no gap of the device's.
                deadline = self.counters.ticks * period;
                last_wake = None;
                last_end = None;
                for s in self
                    .plan
                    .rx
                    .iter_mut()
                    .filter_map(|m| m.supervisor.as_mut())
                {
                    s.restart();
                }
            }
            if self.done() {
                break;
            }
            deadline += period;
            let woke = self.clock.wait_until(deadline);
            let started = last_end.take().unwrap_or_else(monotonic_ns);
            let mut times = TickTimes {
                wakeup_latency: woke.saturating_sub(deadline),
                period: last_wake.map(|previous| woke - previous),
                ..TickTimes::default()
            };
            last_wake = Some(woke);

            let mut steps = 1;
            let late = self.clock.can_overrun() && woke >= deadline + period;
            if late {
                let behind = (woke - deadline) / period;
                let catch_up = behind.min(self.settings.max_catch_up_steps);
                self.counters.overruns += 1;
                self.counters.catch_up_steps += catch_up;
                self.counters.skipped_periods += behind - catch_up;
                steps += catch_up;
                deadline += behind * period;
            }
            if let Some(n) = self.settings.max_ticks {
                steps = steps.min(n - self.counters.ticks);
            }

            let horizon = self.supervision_horizon(woke);
            self.take_commands(woke);
            self.supervise(horizon);
            self.take_ctl();
            if self.held() {
                // `pause` (or a step's end) came with this wake-up: no tick; the commands
                // taken act at the next (the hold resets the deadline and the period).
                continue;
            }
            if let Some(n) = self.hold_until {
                steps = steps.min(n - self.counters.ticks);
            }
            let (mut publish_ns, mut published_at) = (0, started);
            for _ in 0..steps {
                let (record, time_s) = (self.ports.record, self.last.sim_time_s);
                let (reactions, clock) = (&mut self.plan.reactions, &self.clock);
                let tick_ns = self.counters.ticks * period;
                self.player
                    .before_tick(self.counters.ticks, &mut self.rig, |event| {
                        if let Some(r) = record {
                            r.push(Record::Event { time_s, event });
                        }
                        if let Event::Action {
                            action,
                            refused: None,
                            ..
                        } = event
                        {
                            act_stimulus(reactions, clock, action.kind(), tick_ns);
                        }
                    });
                let mut reading = self.rig.tick();
                self.counters.ticks += 1;
                if !self.player.faults.is_empty() {
                    self.player.faults.apply_sensors(&mut reading);
                }
                self.last = reading;
                // Lockstep: the rig's software runs on simulated time too (see seen_overruns).
                let (from, to) = self.publish(&reading, late && self.clock.is_wall());
                (publish_ns, published_at) = (publish_ns + (to - from), to);
            }
            if let Some(s) = self.ports.samples {
                s.end_of_tick();
            }
            if self
                .counters
                .ticks
                .is_multiple_of(self.ports.wake_every_ticks.max(1))
            {
                if let Some(s) = self.ports.samples {
                    s.wake();
                }
                if let Some(can) = self.ports.can
                    && std::mem::take(&mut self.can_pending)
                {
                    can.wake();
                }
                if let Some(r) = self.ports.record {
                    r.wake();
                }
            }
            times.publish = publish_ns;
            let ended = match as_fast {
                true => {
                    last_end = Some(published_at);
                    published_at
                }
                false => monotonic_ns(),
            };
            times.compute = ended - started;
            self.on_time.record(&mut self.histograms, &times, as_fast);
            if let Some(i) = &mut self.interval {
                self.interval_on_time
                    .record(&mut i.histograms, &times, as_fast);
            }
            if self.counters.ticks >= self.interval_ends {
                self.end_interval(Duration::ZERO);
            }
            observer.after_tick(self.counters.ticks);
        }
        self.counters.loop_wall_ns = monotonic_ns() - loop_started;
        self.on_time.record_into(&mut self.histograms, period);
        if self.stepping.is_some() {
            self.flush();
        }
        match self.hold_until {
            Some(t) if self.counters.ticks >= t => self.end_step(Ok(())),
            _ => self.end_step(Err("the run ended before the step's ticks were done")),
        }
        if let Some(ctl) = self.ports.ctl {
            ctl.ended.store(true, std::sync::atomic::Ordering::Release);
        }
        // The last, partial second's statistics too (the loop is done: no period to keep, so
        // it waits for a box if the statistics thread has not given one back yet).
        if self.counters.ticks > self.interval_started {
            self.end_interval(LAST_INTERVAL_WAIT);
        }
    }

    /// Hands the full statistics interval over and takes an empty one; when the statistics
    /// thread has none to give back yet (waiting at most `wait`: zero while the loop runs),
    /// this interval goes on filling until the next.
    fn end_interval(&mut self, wait: Duration) {
        let Some(link) = self.ports.stats else {
            return;
        };
        // On whole seconds of ticks (a catch-up step may pass one: the interval ends at the
        // first tick after it).
        let per = link.ticks_per_interval;
        self.interval_ends = (self.counters.ticks / per + 1) * per;
        let fresh = match wait.is_zero() {
            true => link.empty.pop(),
            false => link.wait_for_empty(wait),
        };
        let Some(fresh) = fresh else {
            return;
        };
        let mut snapshot = self.snapshot();
        // The publisher's counts as of this tick (two atomic loads), so the statistics
        // message's ticks and samples_published are of the same moment.
        if let Some(p) = link.published.get() {
            use std::sync::atomic::Ordering::Relaxed;
            snapshot.samples_published = p.published.load(Relaxed);
            snapshot.samples_publish_errors = p.errors.load(Relaxed);
        }
        if let Some(i) = &mut self.interval {
            let period = self.settings.period_ns;
            self.interval_on_time.record_into(&mut i.histograms, period);
        }
        if let Some(mut full) = self.interval.replace(fresh) {
            full.snapshot = snapshot;
            full.ticks = self.counters.ticks - self.interval_started;
            // Cannot fail: the queues hold every box there is.
            let _ = link.full.push(full);
        }
        self.interval_started = self.counters.ticks;
    }

    /// Answers `rig-sim ctl`: acts, then replies with the state before and after.
    fn take_ctl(&mut self) {
        let Some(ctl) = self.ports.ctl else { return };
        for _ in 0..REQUESTS_PER_TICK {
            let Some((seq, request)) = ctl.requests.pop() else {
                return;
            };
            let before = self.snapshot();
            let outcome = match request {
                Request::Clock(r) => match self.clock_request(seq, r) {
                    Some(outcome) => outcome,
                    // Answered when its ticks are done.
                    None => continue,
                },
                Request::Status | Request::Counters => Ok(()),
                Request::Act(a) => {
                    self.player.counts.ctl_actions += 1;
                    let outcome = self.player.act(&a, self.counters.ticks, &mut self.rig);
                    if outcome.is_ok() {
                        let tick_ns = self.counters.ticks * self.settings.period_ns;
                        act_stimulus(&mut self.plan.reactions, &self.clock, a.kind(), tick_ns);
                    }
                    if let Some(r) = self.ports.record {
                        r.push(Record::Event {
                            time_s: self.last.sim_time_s,
                            event: Event::Action {
                                by: Source::Ctl,
                                action: a,
                                refused: outcome.err(),
                            },
                        });
                    }
                    outcome
                }
            };
            let after = self.snapshot();
            ctl.reply(Reply {
                seq,
                outcome,
                before,
                after,
            });
        }
    }
}

/// An action of `kind` played now: the reactions it is the stimulus of start waiting (loop time
/// now; `tick_ns` in lockstep as fast as possible).
fn act_stimulus(
    reactions: &mut [crate::can::reaction::Reaction],
    clock: &Clock,
    kind: &str,
    tick_ns: u64,
) {
    if reactions.is_empty() {
        return;
    }
    let now_ns = clock.loop_ns_of(monotonic_ns()).unwrap_or(tick_ns);
    for r in reactions {
        r.action(kind, now_ns);
    }
}

/// A validated command, from either transport: applied, or refused by the rig (a kick
/// beyond a stop, a speed while the plant guard is tripped) and counted.
fn apply(rig: &mut Rig, counters: &mut Counters, c: &Command) -> bool {
    match rig.apply(c) {
        Ok(()) => {
            counters.commands_applied += 1;
            true
        }
        Err(_) => {
            counters.commands_refused += 1;
            false
        }
    }
}
