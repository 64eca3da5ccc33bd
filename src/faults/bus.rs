//! Bus faults: which sensor frames go out, which are lost, which wait.

use super::{BusFault, Fault, FaultSet};
use crate::can::RawFrame;
use rand::Rng;
use std::collections::VecDeque;

/// What to do with one due sensor frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BusVerdict {
    Send,
    /// Lost to a `drop` fault.
    Drop,
    /// Not sent: a `stop` fault or bus-off.
    Suppress,
    /// Sent this many ticks later.
    Delay(u64),
}

impl FaultSet {
    /// The verdict for the sent message `key` ([`super::Name::frame`] of its name). Bus-off and
    /// stop win over drop, drop over delay; a drop draws from the fault set's seeded
    /// generator, so lockstep runs lose the same frames.
    pub fn bus_verdict(&mut self, key: &super::Name) -> BusVerdict {
        let (mut share, mut delay, mut suppress) = (0.0_f64, 0_u64, false);
        for a in self.slots.iter().flatten() {
            let Fault::Bus { frame, fault } = a.fault else {
                continue;
            };
            if !(fault == BusFault::BusOff || frame.covers(key)) {
                continue;
            }
            match fault {
                BusFault::BusOff | BusFault::Stop => suppress = true,
                BusFault::Drop { share: s } => share = share.max(s),
                BusFault::Delay { ticks } => delay = delay.max(ticks),
            }
        }
        if suppress {
            BusVerdict::Suppress
        } else if share > 0.0 && self.rng.random::<f64>() < share {
            BusVerdict::Drop
        } else if delay > 0 {
            BusVerdict::Delay(delay)
        } else {
            BusVerdict::Send
        }
    }

    /// Bus-off: the daemon hears no frames either.
    pub fn bus_off(&self) -> bool {
        self.slots.iter().flatten().any(|a| {
            matches!(
                a.fault,
                Fault::Bus {
                    fault: BusFault::BusOff,
                    ..
                }
            )
        })
    }
}

/// Frames held back by a delay fault, oldest first, in room allocated once. First in, first
/// out: a frame never overtakes one queued before it (as on a congested bus).
pub struct DelayLine {
    frames: VecDeque<(u64, RawFrame)>,
    capacity: usize,
}

impl DelayLine {
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            frames: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// Holds `frame` until tick `due`; false (and nothing held) when the line is full.
    pub fn hold(&mut self, due: u64, frame: RawFrame) -> bool {
        if self.frames.len() >= self.capacity {
            return false;
        }
        self.frames.push_back((due, frame));
        true
    }

    /// The next frame due by tick `now`.
    pub fn release(&mut self, now: u64) -> Option<RawFrame> {
        match self.frames.front() {
            Some(&(due, _)) if due <= now => self.frames.pop_front().map(|(_, f)| f),
            _ => None,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{FrameSel, Name};

    fn sel(name: &str) -> FrameSel {
        FrameSel::parse(name).unwrap()
    }

    fn key(name: &str) -> Name {
        Name::frame(name)
    }

    fn bus(frame: FrameSel, fault: BusFault) -> FaultSet {
        let mut f = FaultSet::new(3, 1e-7);
        f.start(1, Fault::Bus { frame, fault }, None).unwrap();
        f
    }

    #[test]
    fn stop_and_bus_off_suppress_their_frames_only() {
        let mut f = bus(sel("laser"), BusFault::Stop);
        assert_eq!(f.bus_verdict(&key("LASER")), BusVerdict::Suppress);
        assert_eq!(f.bus_verdict(&key("ENCODER")), BusVerdict::Send);
        assert!(!f.bus_off());
        let mut f = bus(sel("LASER"), BusFault::BusOff);
        assert!(
            ["ENCODER", "LASER", "GIMBAL", "STATUS"]
                .iter()
                .all(|s| f.bus_verdict(&key(s)) == BusVerdict::Suppress)
        );
        assert!(f.bus_off());
    }

    #[test]
    fn drop_loses_about_its_share_repeatably() {
        let count = || {
            let mut f = bus(FrameSel::All, BusFault::Drop { share: 0.3 });
            (0..10_000)
                .filter(|_| f.bus_verdict(&key("GIMBAL")) == BusVerdict::Drop)
                .count()
        };
        let n = count();
        assert_eq!(n, count());
        assert!((2700..3300).contains(&n), "{n} of 10000 dropped");
    }

    #[test]
    fn delay_line_releases_in_order_when_due() {
        let mut f = bus(sel("ENCODER"), BusFault::Delay { ticks: 5 });
        assert_eq!(f.bus_verdict(&key("ENCODER")), BusVerdict::Delay(5));
        let mut line = DelayLine::with_capacity(2);
        let frame = |id| RawFrame {
            id,
            ..RawFrame::default()
        };
        assert!(line.hold(5, frame(1)));
        assert!(line.hold(6, frame(2)));
        assert!(!line.hold(7, frame(3)), "full");
        assert_eq!(line.release(4), None);
        assert_eq!(line.release(6).map(|f| f.id), Some(1));
        assert_eq!(line.release(6).map(|f| f.id), Some(2));
        assert!(line.is_empty());
    }
}
