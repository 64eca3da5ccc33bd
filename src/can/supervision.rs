//! Supervision of a received message, as a drive's interaction layer does it: the time between
//! valid frames (a histogram), deadline misses (a frame later than its cycle and tolerance),
//! timeouts (no valid frame for the timeout), the rig's reaction to one, and the recovery.
//! Times are loop time in ns (simulated time; a frame's arrival is its kernel receive
//! timestamp brought onto the loop's clock). Pure: the loop passes the times in; allocation-free
//! once built (the histogram's counts exist from the start and saturate at its top).

use crate::rig::Rotor;
use hdrhistogram::Histogram;

/// The longest interval the histogram tells apart (longer ones count at this value): a minute.
pub const HIGHEST_NS: u64 = 60_000_000_000;
/// Timeouts whose times are kept (the rest are counted).
pub const TIMES_KEPT: usize = 16;

/// What the rig does when a message times out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OnTimeout {
    /// Keep acting on the last command (the default).
    Hold,
    /// Bring the roller to rest on a ramp at the drive's acceleration limit.
    Stop,
    /// Put the clamp and the rotor into the configured safe state.
    Safe { locked: bool, rotor: Rotor },
}

impl OnTimeout {
    pub fn name(&self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::Stop => "stop",
            Self::Safe { .. } => "safe",
        }
    }
}

/// A message's supervision, as the mapping configures it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rule {
    /// The expected cycle (None: an event message, timeouts only).
    pub cycle_ns: Option<u64>,
    /// A frame later than cycle + tolerance after the previous valid one is a deadline miss.
    pub tolerance_ns: u64,
    /// No valid frame for longer than this is a timeout.
    pub timeout_ns: u64,
    pub on_timeout: OnTimeout,
    /// Valid frames after a timeout before the message's commands act again (1: the first).
    pub recover_after: u32,
    /// How much later than the timeout the loop decides one: the CAN thread's read interval,
    /// so that a frame that came in time but was queued after the loop's wake-up is not
    /// taken for a timeout (0 in lockstep as fast as possible, where a frame's time is the
    /// tick that takes it).
    pub grace_ns: u64,
}

/// One received message's supervision state and counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Supervisor {
    pub rule: Rule,
    /// Loop time between consecutive valid frames, ns.
    pub period: Histogram<u64>,
    /// The interval the last valid frame ended, ns (None: it ended none).
    pub last_gap_ns: Option<u64>,
    last_valid_ns: Option<u64>,
    /// Timed out and not yet recovered.
    pub timed_out: bool,
    valid_since_timeout: u32,
    pub misses: u64,
    pub timeouts: u64,
    /// Of the timeouts, those found by the late frame that ended them (none by a poll).
    pub found_by_frame: u64,
    pub recoveries: u64,
    /// Valid frames whose commands were held back while recovering.
    pub held_back: u64,
    /// A timeout the last valid frame found (its gap was longer than the timeout, but it ended
    /// between two polls): the rig's reaction to it, for the caller to act on before the
    /// frame's commands (taken with [`Supervisor::take_found_timeout`]).
    found_timeout: Option<OnTimeout>,
    /// Simulated times of the first [`TIMES_KEPT`] timeouts (the tick after which the rig
    /// reacted) and of the recoveries that followed them (0: not recovered), ns: the
    /// recording's clock, which falls behind loop time when the loop skips periods.
    pub timeout_at_ns: [u64; TIMES_KEPT],
    pub recovered_at_ns: [u64; TIMES_KEPT],
}

impl Supervisor {
    pub fn new(rule: Rule) -> Self {
        Self {
            rule,
            period: Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("constant bounds"),
            last_gap_ns: None,
            last_valid_ns: None,
            timed_out: false,
            valid_since_timeout: 0,
            misses: 0,
            timeouts: 0,
            found_by_frame: 0,
            recoveries: 0,
            held_back: 0,
            found_timeout: None,
            timeout_at_ns: [0; TIMES_KEPT],
            recovered_at_ns: [0; TIMES_KEPT],
        }
    }

    /// A valid frame arrived at loop time `at_ns`, taken at simulated time `sim_ns`: true when
    /// its commands act (false while a timed-out message has not yet had its `recover_after`
    /// valid frames).
    #[inline]
    pub fn valid_frame(&mut self, at_ns: u64, sim_ns: u64) -> bool {
        let mut gap_ns = 0;
        self.last_gap_ns = None;
        if let Some(last) = self.last_valid_ns
            && at_ns > last
        {
            // (A frame not later than the last, out of order or from before a hold, is no
            // interval.)
            gap_ns = at_ns - last;
            self.period.saturating_record(gap_ns.min(HIGHEST_NS));
            self.last_gap_ns = Some(gap_ns.min(HIGHEST_NS));
            if self
                .rule
                .cycle_ns
                .is_some_and(|c| gap_ns > c + self.rule.tolerance_ns)
            {
                self.misses += 1;
            }
        }
        self.last_valid_ns = Some(at_ns.max(self.last_valid_ns.unwrap_or(0)));
        if gap_ns > self.rule.timeout_ns && !self.timed_out {
            // A gap the loop's polls did not see (it ended between two of them): a timeout
            // all the same, and it acts as one found by a poll: the rig reacts now (the
            // caller takes the reaction), and this frame is the first valid one of the
            // recovery, held back unless `recover_after` is 1.
            self.timed_out = true;
            self.valid_since_timeout = 0;
            self.note_timeout(sim_ns);
            self.found_by_frame += 1;
            self.found_timeout = Some(self.rule.on_timeout);
        } else if !self.timed_out {
            return true;
        } else if gap_ns > self.rule.timeout_ns {
            // Silent again while recovering: the valid frames count from here.
            self.valid_since_timeout = 0;
        }
        self.valid_since_timeout += 1;
        if self.valid_since_timeout < self.rule.recover_after {
            self.held_back += 1;
            return false;
        }
        self.timed_out = false;
        self.note_recovery(sim_ns);
        true
    }

    /// The reaction to a timeout the last valid frame found (see [`Supervisor::valid_frame`]),
    /// once.
    #[inline]
    pub fn take_found_timeout(&mut self) -> Option<OnTimeout> {
        self.found_timeout.take()
    }

    fn note_timeout(&mut self, sim_ns: u64) {
        if let Some(slot) = self.timeout_at_ns.get_mut(self.timeouts as usize) {
            *slot = sim_ns;
        }
        self.timeouts += 1;
    }

    fn note_recovery(&mut self, sim_ns: u64) {
        if let Some(slot) = self.recovered_at_ns.get_mut(self.timeouts as usize - 1) {
            *slot = sim_ns;
        }
        self.recoveries += 1;
    }

    /// After a hold: supervision starts again with the next valid frame (the held time is no
    /// gap of the device's).
    pub fn restart(&mut self) {
        self.last_valid_ns = None;
    }

    /// At loop time `now_ns` (simulated time `sim_ns`): the reaction when the message times out
    /// now. Supervision starts with the first valid frame (a device that has not started
    /// sending has not timed out).
    #[inline]
    pub fn poll(&mut self, now_ns: u64, sim_ns: u64) -> Option<OnTimeout> {
        let last = self.last_valid_ns?;
        if self.timed_out
            || now_ns.saturating_sub(last) <= self.rule.timeout_ns + self.rule.grace_ns
        {
            return None;
        }
        self.timed_out = true;
        self.valid_since_timeout = 0;
        self.note_timeout(sim_ns);
        Some(self.rule.on_timeout)
    }

    /// Whether a valid frame has been seen.
    pub fn started(&self) -> bool {
        self.last_valid_ns.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn rule(recover_after: u32) -> Rule {
        Rule {
            cycle_ns: Some(10 * MS),
            tolerance_ns: MS,
            timeout_ns: 30 * MS,
            on_timeout: OnTimeout::Stop,
            recover_after,
            grace_ns: 0,
        }
    }

    #[test]
    fn counts_misses_a_timeout_and_the_recovery() {
        let mut s = Supervisor::new(rule(1));
        assert_eq!(s.poll(100 * MS, 100 * MS), None, "not started: no timeout");
        for (i, at) in [0, 10, 20, 31, 41].iter().enumerate() {
            assert!(s.valid_frame(at * MS, at * MS), "frame {i}");
            assert_eq!(s.poll(at * MS + 5 * MS, 0), None);
        }
        assert_eq!(s.misses, 0, "11 ms is within 10 + 1 ms");
        assert!(s.valid_frame(53 * MS, 0));
        assert_eq!(s.misses, 1, "12 ms is late");
        assert_eq!(s.poll(83 * MS, 0), None, "30 ms exactly is not over");
        assert_eq!(s.poll(84 * MS, 80 * MS), Some(OnTimeout::Stop));
        assert_eq!(s.poll(90 * MS, 0), None, "one timeout until it recovers");
        assert!(s.valid_frame(100 * MS, 97 * MS));
        assert_eq!((s.timeouts, s.recoveries, s.misses), (1, 1, 2));
        assert_eq!(
            (s.timeout_at_ns[0], s.recovered_at_ns[0]),
            (80 * MS, 97 * MS)
        );
        assert_eq!(s.period.len(), 6);
        assert_eq!(s.period.max(), s.period.highest_equivalent(47 * MS));
    }

    #[test]
    fn recovery_after_n_frames_holds_the_first_back() {
        let mut s = Supervisor::new(rule(3));
        s.valid_frame(0, 0);
        assert!(s.poll(31 * MS, 31 * MS).is_some());
        assert!(!s.valid_frame(40 * MS, 40 * MS));
        assert!(!s.valid_frame(50 * MS, 50 * MS));
        assert!(s.valid_frame(60 * MS, 60 * MS));
        assert_eq!((s.held_back, s.recoveries, s.timed_out), (2, 1, false));
    }

    #[test]
    fn a_gap_between_polls_and_a_silence_while_recovering_count() {
        let mut s = Supervisor::new(rule(2));
        s.valid_frame(0, 0);
        assert_eq!(s.take_found_timeout(), None);
        assert!(
            !s.valid_frame(45 * MS, 45 * MS),
            "a gap no poll saw: a timeout, and this frame 1 of the 2 that recover"
        );
        assert_eq!(
            s.take_found_timeout(),
            Some(OnTimeout::Stop),
            "the rig reacts"
        );
        assert_eq!(s.take_found_timeout(), None, "once");
        assert_eq!(
            (s.timeouts, s.recoveries, s.timed_out, s.held_back),
            (1, 0, true, 1)
        );
        assert_eq!(s.timeout_at_ns[0], 45 * MS);
        assert!(s.valid_frame(55 * MS, 55 * MS), "2 of 2");
        assert_eq!((s.timeouts, s.recoveries, s.timed_out), (1, 1, false));
        assert!(s.poll(90 * MS, 90 * MS).is_some());
        assert!(!s.valid_frame(85 * MS, 85 * MS), "1 of 2");
        assert!(
            !s.valid_frame(130 * MS, 130 * MS),
            "silent again: 1 of 2 once more"
        );
        assert!(s.valid_frame(140 * MS, 140 * MS));
        assert_eq!(s.period.len(), 5);
        s.valid_frame(139 * MS, 141 * MS);
        assert_eq!(s.period.len(), 5, "an earlier frame is no interval");
        // With recover-after 1 a found timeout is over with its frame, after the reaction.
        let mut one = Supervisor::new(rule(1));
        one.valid_frame(0, 0);
        assert!(one.valid_frame(45 * MS, 45 * MS));
        assert_eq!(one.take_found_timeout(), Some(OnTimeout::Stop));
        assert_eq!((one.timeouts, one.recoveries, one.timed_out), (1, 1, false));
        let mut g = Supervisor::new(Rule {
            grace_ns: 2 * MS,
            ..rule(1)
        });
        g.valid_frame(0, 0);
        assert_eq!(g.poll(31 * MS, 0), None, "within the grace");
        assert!(g.poll(33 * MS, 0).is_some());
    }
}
