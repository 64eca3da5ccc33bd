//! The loop's two clocks. `Wall` sleeps to absolute CLOCK_MONOTONIC deadlines
//! (clock_nanosleep, TIMER_ABSTIME: no drift however long a tick takes). `Virtual` is the
//! lockstep clock: simulated time drives it, and it waits on the wall clock only to hold a
//! time scale (0 = no waiting at all).

/// CLOCK_MONOTONIC in ns.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: ts is a valid timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns`, resuming after signals.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: ts is valid; the remaining-time pointer may be null with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClockKind {
    Wall,
    /// Lockstep: `time_scale` simulated seconds per wall second; 0 = as fast as possible.
    Virtual {
        time_scale: f64,
    },
}

/// Where the loop stands in time, in ns since its start.
#[derive(Clone, Copy, Debug)]
pub struct Clock {
    kind: ClockKind,
    start_ns: u64,
}

impl Clock {
    pub fn start(kind: ClockKind) -> Self {
        Self {
            kind,
            start_ns: monotonic_ns(),
        }
    }

    /// Waits for the deadline `at_ns` (loop time) and returns the wake-up time in loop time.
    /// Lockstep without a time scale returns the deadline itself: no latency to speak of.
    #[inline]
    pub fn wait_until(&self, at_ns: u64) -> u64 {
        match self.kind {
            ClockKind::Wall => {
                sleep_until_ns(self.start_ns + at_ns);
                monotonic_ns() - self.start_ns
            }
            ClockKind::Virtual { time_scale } if time_scale > 0.0 => {
                let wall_at_ns = (at_ns as f64 / time_scale) as u64;
                sleep_until_ns(self.start_ns + wall_at_ns);
                // Report in simulated time, so the histograms read the same at any scale.
                ((monotonic_ns() - self.start_ns) as f64 * time_scale) as u64
            }
            ClockKind::Virtual { .. } => at_ns,
        }
    }

    /// After a hold: loop time `at_ns` is now (a paced lockstep run goes on at its pace from
    /// here instead of catching up the time it was held).
    pub fn resume_at(&mut self, at_ns: u64) {
        if let ClockKind::Virtual { time_scale } = self.kind
            && time_scale > 0.0
        {
            let wall_at_ns = (at_ns as f64 / time_scale) as u64;
            self.start_ns = monotonic_ns().saturating_sub(wall_at_ns);
        }
    }

    /// Loop time of the CLOCK_MONOTONIC instant `mono_ns` (a received frame's arrival), where
    /// the loop keeps pace with the wall clock; None in lockstep as fast as possible (there a
    /// frame arrives at the tick that takes it).
    #[inline]
    pub fn loop_ns_of(&self, mono_ns: u64) -> Option<u64> {
        let wall = mono_ns.saturating_sub(self.start_ns);
        match self.kind {
            ClockKind::Wall => Some(wall),
            ClockKind::Virtual { time_scale } if time_scale > 0.0 => {
                Some((wall as f64 * time_scale) as u64)
            }
            ClockKind::Virtual { .. } => None,
        }
    }

    pub fn is_wall(&self) -> bool {
        self.kind == ClockKind::Wall
    }

    /// True when missed deadlines are real (wall clock or a scaled lockstep run).
    pub fn can_overrun(&self) -> bool {
        !matches!(self.kind, ClockKind::Virtual { time_scale } if time_scale <= 0.0)
    }
}
