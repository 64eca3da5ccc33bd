//! The loop's sending side: the snapshot for statistics, the sample published, the frames
//! encoded and queued for the bus (and the recorder), the briefs the monitor shows.

use crate::can::RawFrame;
use crate::can::io::CanLink;
use crate::can::plan::quantity::Inputs;
use crate::faults::BusVerdict;
use crate::ipc::StateSample;
use crate::model::plant::idx;
use crate::os::clock::monotonic_ns;
use crate::record::Record;
use crate::record::candump::Direction;
use crate::rig::Reading;
use crate::telemetry::Snapshot;

impl super::TickLoop<'_> {
    pub(super) fn snapshot(&self) -> Snapshot {
        let (r, x) = (&self.last, self.rig.state());
        Snapshot {
            tick: self.counters.ticks,
            samples_published: 0,
            samples_publish_errors: 0,
            sim_time_s: r.sim_time_s,
            speed_m_s: r.roller_speed_m_s,
            setpoint_m_s: self.rig.setpoint_m_s(),
            ramping: self.rig.ramping(),
            gimbal_locked: self.rig.gimbal_locked(),
            rotor_driven: r.rotor_driven,
            rotor_rad_s: r.rotor_rad_s,
            conicity: self.rig.conicity(),
            y_m: x[idx::Y],
            psi_rad: x[idx::PSI],
            xi_rad: x[idx::XI],
            plant_fault: self.rig.guard().active,
            plant_faults: self.rig.guard().trips,
            flange_climb_risk: self.last.flange_climb_risk,
            climb: self.rig.climb_watch(),
            faults: self.player.faults.slots(),
            counters: self.counters,
            fault_counts: self.player.counts,
            scenario_remaining: self.player.timeline.remaining(),
            hold_until: self.hold_until,
            can_received: self.ports.can.map_or(0, |c| {
                c.stats.received.load(std::sync::atomic::Ordering::Acquire)
            }),
            rx: self.rx_briefs(),
            reactions: self.reaction_briefs(),
        }
    }

    /// Publishes one step's sample and hands its due CAN frames to the CAN thread; returns
    /// when it began and ended (CLOCK_MONOTONIC, ns; the sample carries the first).
    pub(super) fn publish(&mut self, r: &Reading, late: bool) -> (u64, u64) {
        let started = monotonic_ns();
        let tick = self.counters.ticks;
        let sample = StateSample::new(r, tick, started, self.seen_overruns(), late);
        if let Some(s) = self.ports.samples {
            s.send(sample);
        }
        if let Some(rec) = self.ports.record {
            rec.push(Record::Sample(sample));
        }
        self.last_sample = sample;
        if let Some(can) = self.ports.can {
            self.queue_frames(can, &sample, tick, started);
        }
        (started, monotonic_ns())
    }

    /// `now_mono_ns`: when the tick's sample was made (a reaction's stimulus time).
    pub(super) fn queue_frames(
        &mut self,
        can: &CanLink,
        sample: &StateSample,
        tick: u64,
        now_mono_ns: u64,
    ) {
        let time_s = sample.sim_time_s;
        while let Some(f) = self.player.delay.release(tick) {
            self.send(can, f, time_s);
        }
        let inputs = Inputs {
            sample,
            tick,
            rejected: self.counters.rejected_can() + self.counters.commands_rejected_ipc,
            dropped_total: can.stats.dropped(),
            flange_y_over_q: self.last.flange_y_over_q,
            rx_timed_out: self.rx_timed_out(),
        };
        if !self.plan.reactions.is_empty() {
            let now_ns = self
                .clock
                .loop_ns_of(now_mono_ns)
                .unwrap_or(tick * self.settings.period_ns);
            for r in &mut self.plan.reactions {
                if let Some(q) = r.stimulus.quantity() {
                    r.observe(q.value(&inputs), now_ns);
                }
            }
        }
        for i in 0..self.plan.tx.len() {
            if !self.plan.tx[i].due(tick) {
                continue;
            }
            let Some(f) = self.plan.tx[i].encode(&inputs) else {
                continue;
            };
            let key = self.plan.tx[i].identity.key;
            self.emit(can, &key, f, time_s, tick);
        }
    }

    pub(super) fn rx_briefs(
        &self,
    ) -> [Option<crate::telemetry::RxBrief>; crate::telemetry::MAX_RX_BRIEF] {
        let mut out = [None; crate::telemetry::MAX_RX_BRIEF];
        let supervised = self
            .plan
            .rx
            .iter()
            .filter_map(|m| Some((m, m.supervisor.as_ref()?)));
        for (slot, (m, s)) in out.iter_mut().zip(supervised) {
            *slot = Some(crate::telemetry::RxBrief {
                name: crate::can::name::Name::new(&m.identity.name),
                intervals: s.period.len(),
                max_interval_ns: if s.period.is_empty() {
                    0
                } else {
                    s.period.max()
                },
                misses: s.misses,
                timeouts: s.timeouts,
                timed_out: s.timed_out,
                e2e: m.e2e_status,
            });
        }
        out
    }

    pub(super) fn reaction_briefs(
        &self,
    ) -> [Option<crate::telemetry::ReactionBrief>; crate::telemetry::MAX_REACTION_BRIEF] {
        let mut out = [None; crate::telemetry::MAX_REACTION_BRIEF];
        for (slot, r) in out.iter_mut().zip(&self.plan.reactions) {
            *slot = Some(crate::telemetry::ReactionBrief {
                name: crate::can::name::Name::new(&r.name),
                triggers: r.triggers,
                answered: r.answered,
                unanswered: r.unanswered,
                max_latency_ns: if r.latency.is_empty() {
                    0
                } else {
                    r.latency.max()
                },
                waiting: r.waiting(),
            });
        }
        out
    }

    /// `status.rx-timeout`: a bit per supervised received message, set while it is timed out.
    pub(super) fn rx_timed_out(&self) -> u64 {
        let supervised = self.plan.rx.iter().filter_map(|m| m.supervisor.as_ref());
        supervised
            .take(64)
            .enumerate()
            .fold(0, |w, (i, s)| w | (u64::from(s.timed_out) << i))
    }

    /// The overruns the rig's software sees (and, in `run`, whether it sees a tick as late).
    /// On the wall clock they are missed real-time deadlines. In lockstep the software runs on
    /// simulated time too, so a slow wake-up of a paced run is the pace's business, not the
    /// rig's: the frames and samples carry none (the report still counts them), and two
    /// lockstep runs send the same bytes at any pace.
    pub(super) fn seen_overruns(&self) -> u64 {
        if self.clock.is_wall() {
            self.counters.overruns
        } else {
            0
        }
    }

    /// A due sensor frame (the sent message `key`) through the bus faults.
    pub(super) fn emit(
        &mut self,
        can: &CanLink,
        key: &crate::faults::Name,
        f: RawFrame,
        time_s: f64,
        tick: u64,
    ) {
        let counts = &mut self.player.counts;
        match self.player.faults.bus_verdict(key) {
            BusVerdict::Send => self.send(can, f, time_s),
            BusVerdict::Drop => counts.frames_dropped += 1,
            BusVerdict::Suppress => counts.frames_suppressed += 1,
            BusVerdict::Delay(ticks) => {
                if self.player.delay.hold(tick + ticks, f) {
                    counts.frames_delayed += 1;
                } else {
                    counts.delay_overflow += 1;
                }
            }
        }
    }

    pub(super) fn send(&mut self, can: &CanLink, f: RawFrame, time_s: f64) {
        self.can_pending = true;
        can.send(f);
        if let Some(r) = self.ports.record {
            r.push(Record::Frame {
                time_s,
                direction: Direction::Sent,
                frame: f,
            });
        }
    }
}
