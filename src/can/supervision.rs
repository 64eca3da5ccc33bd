//! Supervision of a received message, as a drive's interaction layer does it: the time between
//! valid frames (a histogram), deadline misses (a frame later than its cycle and tolerance),
//! timeouts (no valid frame for the timeout), the rig's reaction to one, and the recovery.
//! Times are loop time in ns (simulated time; a frame's arrival is its kernel receive
//! timestamp brought onto the loop's clock). Pure: the loop passes the times in; allocation-free
//! once built (the histogram's counts exist from the start and saturate at its top).

use crate::rig::Rotor;
use hdrhistogram::Histogram;

/// The longest interval the histogram tells apart (longer ones count at this value).
pub const HIGHEST_NS: u64 = 3_600_000_000_000;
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
}

/// One received message's supervision state and counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Supervisor {
    pub rule: Rule,
    /// Loop time between consecutive valid frames, ns.
    pub period: Histogram<u64>,
    last_valid_ns: Option<u64>,
    /// Timed out and not yet recovered.
    pub timed_out: bool,
    valid_since_timeout: u32,
    pub misses: u64,
    pub timeouts: u64,
    pub recoveries: u64,
    /// Valid frames whose commands were held back while recovering.
    pub held_back: u64,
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
            last_valid_ns: None,
            timed_out: false,
            valid_since_timeout: 0,
            misses: 0,
            timeouts: 0,
            recoveries: 0,
            held_back: 0,
            timeout_at_ns: [0; TIMES_KEPT],
            recovered_at_ns: [0; TIMES_KEPT],
        }
    }

    /// A valid frame arrived at loop time `at_ns`, taken at simulated time `sim_ns`: true when
    /// its commands act (false while a timed-out message has not yet had its `recover_after`
    /// valid frames).
    #[inline]
    pub fn valid_frame(&mut self, at_ns: u64, sim_ns: u64) -> bool {
        if let Some(last) = self.last_valid_ns {
            let dt = at_ns.saturating_sub(last);
            self.period.saturating_record(dt.clamp(1, HIGHEST_NS));
            if self
                .rule
                .cycle_ns
                .is_some_and(|c| dt > c + self.rule.tolerance_ns)
            {
                self.misses += 1;
            }
        }
        self.last_valid_ns = Some(at_ns.max(self.last_valid_ns.unwrap_or(0)));
        if !self.timed_out {
            return true;
        }
        self.valid_since_timeout += 1;
        if self.valid_since_timeout < self.rule.recover_after {
            self.held_back += 1;
            return false;
        }
        self.timed_out = false;
        if let Some(slot) = self.recovered_at_ns.get_mut(self.timeouts as usize - 1) {
            *slot = sim_ns;
        }
        self.recoveries += 1;
        true
    }

    /// At loop time `now_ns` (simulated time `sim_ns`): the reaction when the message times out
    /// now. Supervision starts with the first valid frame (a device that has not started
    /// sending has not timed out).
    #[inline]
    pub fn poll(&mut self, now_ns: u64, sim_ns: u64) -> Option<OnTimeout> {
        let last = self.last_valid_ns?;
        if self.timed_out || now_ns.saturating_sub(last) <= self.rule.timeout_ns {
            return None;
        }
        self.timed_out = true;
        self.valid_since_timeout = 0;
        if let Some(slot) = self.timeout_at_ns.get_mut(self.timeouts as usize) {
            *slot = sim_ns;
        }
        self.timeouts += 1;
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
}
