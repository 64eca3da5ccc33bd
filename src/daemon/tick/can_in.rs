//! The loop's receiving side: supervision of received messages (timeouts and the rig's
//! reaction), the commands taken from iceoryx2 and CAN, the answers a reaction waits for.

use super::super::device_stats::DeviceValue;
use super::apply;
use crate::can::frames::Reject;
use crate::can::plan::quantity::Inputs;
use crate::can::supervision::OnTimeout;
use crate::record::Record;
use crate::record::candump::Direction;
use crate::record::event::Event;

impl super::TickLoop<'_> {
    /// The loop time up to which supervision may judge, read before the frames are taken:
    /// `now_ns`, or earlier while the CAN thread has not yet read everything the kernel
    /// received before now (a loaded machine delays it): a silence it has not looked at is
    /// no device's timeout. (Lockstep frames carry the loop's own time: no wait.)
    pub(super) fn supervision_horizon(&self, now_ns: u64) -> u64 {
        // (A link with no reader marks u64::MAX: the minimum is `now_ns`.)
        self.ports
            .can
            .and_then(|link| self.clock.loop_ns_of(link.drained_ns()))
            .map_or(now_ns, |drained| now_ns.min(drained))
    }

    /// Received messages' timeouts at loop time `now_ns`, and the rig's reaction to each.
    pub(super) fn supervise(&mut self, now_ns: u64) {
        for r in &mut self.plan.reactions {
            r.poll(now_ns);
        }
        let sim_ns = self.counters.ticks * self.settings.period_ns;
        for i in 0..self.plan.rx.len() {
            let polled = self.plan.rx[i].supervisor.as_mut();
            if let Some(reaction) = polled.and_then(|s| s.poll(now_ns, sim_ns)) {
                self.react_to_timeout(i, reaction);
            }
        }
    }

    /// The rig's reaction to received message `i`'s timeout (found by a poll, or by the late
    /// frame that ended it), and its event in the recording.
    pub(super) fn react_to_timeout(&mut self, i: usize, reaction: OnTimeout) {
        match reaction {
            OnTimeout::Hold => {}
            OnTimeout::Stop => self.rig.stop_on_ramp(),
            OnTimeout::Safe { locked, rotor } => {
                // The rig's own reaction, not a command of the device's: not counted.
                self.rig.set_gimbal(locked);
                self.rig.set_rotor(rotor);
            }
        }
        if let Some(r) = self.ports.record {
            r.push(Record::Event {
                time_s: self.last.sim_time_s,
                event: Event::RxTimeout {
                    message: crate::can::name::Name::new(&self.plan.rx[i].identity.name),
                    reaction: reaction.name(),
                },
            });
        }
    }

    pub(super) fn take_commands(&mut self, now_ns: u64) {
        if let Some(inbox) = &mut self.ports.commands {
            let (rig, counters, limits) =
                (&mut self.rig, &mut self.counters, &self.settings.limits);
            inbox.take_each(|message| match message.to_command(limits) {
                Some(c) => {
                    if apply(rig, counters, &c) {
                        counters.commands_applied_ipc += 1;
                    } else {
                        counters.commands_refused_ipc += 1;
                    }
                }
                None => counters.commands_rejected_ipc += 1,
            });
        }
        if let Some(can) = self.ports.can {
            while let Some(arrival) = can.receive() {
                let frame = arrival.frame;
                let at_ns = self.clock.loop_ns_of(arrival.at_ns).unwrap_or(now_ns);
                if self.player.faults.bus_off() {
                    self.player.counts.received_while_bus_off += 1;
                    continue;
                }
                if let Some(r) = self.ports.record {
                    r.push(Record::Frame {
                        time_s: self.last.sim_time_s,
                        direction: Direction::Received,
                        frame,
                    });
                }
                let decoded = match self.plan.rx_index(frame.id, frame.extended) {
                    Some(i) => {
                        let held = crate::can::plan::Held {
                            locked: self.rig.gimbal_locked(),
                            driven: self.last.rotor_driven,
                            rotor_rad_s: self.last.rotor_rad_s,
                        };
                        self.plan.rx[i]
                            .decode(&frame, &self.settings.limits, &held)
                            .map(|d| (i, d))
                    }
                    None => Err(Reject::UnknownId),
                };
                match decoded {
                    Ok((i, d)) => {
                        if !self.supervised_valid(i, at_ns) {
                            // Valid, but held back: counted apart from the applied ones.
                            let m = &mut self.plan.rx[i];
                            m.applied = m.applied.saturating_sub(1);
                            m.held_back += 1;
                            self.counters.commands_held_back += 1;
                            continue;
                        }
                        if !self.plan.reactions.is_empty() {
                            self.offer_answer(&d, at_ns);
                        }
                        for c in d.commands.iter().flatten() {
                            let _ = apply(&mut self.rig, &mut self.counters, c);
                        }
                    }
                    Err(r) => self.counters.commands_rejected_can[r as usize] += 1,
                }
            }
        }
    }

    /// A valid frame's commands, offered to the reactions waiting for an answer.
    pub(super) fn offer_answer(&mut self, d: &crate::can::plan::Decoded, at_ns: u64) {
        use crate::can::reaction::Rhs;
        let inputs = Inputs {
            flange_y_over_q: self.last.flange_y_over_q,
            ..Inputs::of(&self.last_sample, self.counters.ticks)
        };
        for (slot, r) in self.plan.reactions.iter_mut().enumerate() {
            let Some(value) = d.value_of(r.answer.quantity) else {
                continue;
            };
            let rhs = match r.answer.rhs {
                Rhs::Number(x) => x,
                Rhs::Sent(q) => q.value(&inputs),
            };
            if let Some(ns) = r.offer(value, rhs, at_ns)
                && let Some(link) = self.ports.stats
                && slot < crate::ipc::rx_stats::MAX_REACTIONS
            {
                link.device.push(DeviceValue::Latency {
                    slot: slot as u8,
                    ns,
                });
            }
        }
    }

    /// A valid frame of received message `i`: false while a timed-out supervised message has
    /// not yet recovered (its commands are held back).
    pub(super) fn supervised_valid(&mut self, i: usize, at_ns: u64) -> bool {
        let m = &mut self.plan.rx[i];
        let Some(s) = m.supervisor.as_mut() else {
            return true;
        };
        let recoveries = s.recoveries;
        let acts = s.valid_frame(at_ns, self.counters.ticks * self.settings.period_ns);
        let found = s.take_found_timeout();
        let recovered = s.recoveries > recoveries;
        if let Some(ns) = s.last_gap_ns
            && let Some(link) = self.ports.stats
            && let Some(slot) = self.rx_slot[i]
        {
            link.device.push(DeviceValue::Interval { slot, ns });
        }
        // A timeout this frame found acts before the frame's own commands (which act only
        // once the message has recovered).
        if let Some(reaction) = found {
            self.react_to_timeout(i, reaction);
        }
        if recovered && let Some(r) = self.ports.record {
            r.push(Record::Event {
                time_s: self.last.sim_time_s,
                event: Event::RxRecovered {
                    message: crate::can::name::Name::new(&self.plan.rx[i].identity.name),
                },
            });
        }
        acts
    }
}
