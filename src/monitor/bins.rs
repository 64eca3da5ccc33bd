//! Min/max decimation of the sample stream for the page: consecutive samples fall into bins
//! of a fixed number of ticks, and each bin keeps every channel's minimum and maximum, so a
//! page drawing one pixel column from the bins it covers shows the true envelope of a
//! 2-5 Hz hunting oscillation at any sample rate (no aliasing). Pure: no I/O.

use crate::ipc::StateSample;
use crate::model::plant::idx;

/// The channels drawn, in the order of the wire format (docs/monitor.md).
pub const CHANNELS: [&str; 7] = [
    "laser_y_m",
    "y_m",
    "psi_rad",
    "xi_rad",
    "roller_speed_m_s",
    "roller_setpoint_m_s",
    "rotor_rad_s",
];
/// Values per bin on the wire: sim time, last sequence, last y and psi (the phase
/// portrait), then min and max of each channel.
pub const BIN_VALUES: usize = 4 + 2 * CHANNELS.len();
/// Bins per second at most: fine enough for a 2 s window, coarse enough to stream cheaply.
pub const MAX_BINS_PER_S: f64 = 500.0;

fn channels(s: &StateSample) -> [f64; 7] {
    [
        s.laser_y_m,
        s.state[idx::Y],
        s.state[idx::PSI],
        s.state[idx::XI],
        s.roller_speed_m_s,
        s.roller_setpoint_m_s,
        s.rotor_rad_s,
    ]
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bin {
    pub sim_time_s: f64,
    pub last_sequence: u64,
    pub y_m: f64,
    pub psi_rad: f64,
    pub min: [f64; 7],
    pub max: [f64; 7],
}

impl Bin {
    fn start(s: &StateSample) -> Self {
        let c = channels(s);
        Self {
            sim_time_s: s.sim_time_s,
            last_sequence: s.sequence,
            y_m: s.state[idx::Y],
            psi_rad: s.state[idx::PSI],
            min: c,
            max: c,
        }
    }

    fn add(&mut self, s: &StateSample) {
        for (i, v) in channels(s).into_iter().enumerate() {
            self.min[i] = self.min[i].min(v);
            self.max[i] = self.max[i].max(v);
        }
        self.last_sequence = s.sequence;
        self.y_m = s.state[idx::Y];
        self.psi_rad = s.state[idx::PSI];
    }

    /// The bin's values in wire order.
    pub fn values(&self) -> [f64; BIN_VALUES] {
        let mut v = [0.0; BIN_VALUES];
        v[0] = self.sim_time_s;
        v[1] = self.last_sequence as f64;
        v[2] = self.y_m;
        v[3] = self.psi_rad;
        for i in 0..CHANNELS.len() {
            v[4 + 2 * i] = self.min[i];
            v[5 + 2 * i] = self.max[i];
        }
        v
    }
}

/// Gathers samples into bins of `ticks_per_bin` consecutive sequence numbers.
#[derive(Debug, Default)]
pub struct Binner {
    ticks_per_bin: u64,
    open: Option<Bin>,
    done: Vec<Bin>,
}

impl Binner {
    pub fn new(rate_hz: f64) -> Self {
        Self {
            ticks_per_bin: (rate_hz / MAX_BINS_PER_S).ceil().max(1.0) as u64,
            open: None,
            done: Vec::new(),
        }
    }

    pub fn ticks_per_bin(&self) -> u64 {
        self.ticks_per_bin
    }

    pub fn push(&mut self, s: &StateSample) {
        let key = |seq: u64| seq.saturating_sub(1) / self.ticks_per_bin;
        match &mut self.open {
            Some(b)
                if key(b.last_sequence) == key(s.sequence) && s.sequence == b.last_sequence + 1 =>
            {
                b.add(s)
            }
            open => {
                if let Some(b) = open.take() {
                    self.done.push(b);
                }
                *open = Some(Bin::start(s));
            }
        }
    }

    /// The bins closed since the last call (the open one follows once its last tick came).
    pub fn take(&mut self) -> Vec<Bin> {
        std::mem::take(&mut self.done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seq: u64, y: f64) -> StateSample {
        let mut s = StateSample {
            sequence: seq,
            sim_time_s: seq as f64 * 1e-4,
            laser_y_m: y,
            ..Default::default()
        };
        s.state[idx::Y] = y;
        s
    }

    #[test]
    fn a_bin_keeps_the_envelope_of_a_fast_oscillation() {
        // 10 kHz: 20 ticks per bin; a 3 Hz sine's extremes survive whatever the bin phase.
        let mut b = Binner::new(10_000.0);
        assert_eq!(b.ticks_per_bin(), 20);
        let y = |k: u64| 1e-3 * (2.0 * std::f64::consts::PI * 3.0 * k as f64 * 1e-4).sin();
        for k in 1..=10_000 {
            b.push(&sample(k, y(k)));
        }
        b.push(&sample(10_001, 0.0));
        let bins = b.take();
        assert_eq!(bins.len(), 500);
        let top = bins.iter().map(|b| b.max[1]).fold(f64::MIN, f64::max);
        let bottom = bins.iter().map(|b| b.min[1]).fold(f64::MAX, f64::min);
        let (true_max, true_min) = (1..=10_000)
            .map(y)
            .fold((f64::MIN, f64::MAX), |(a, b), v| (a.max(v), b.min(v)));
        assert_eq!((top, bottom), (true_max, true_min));
        // Each bin's extremes are those of its own 20 samples.
        let b7 = bins[7];
        let own = (141..=160).map(y);
        assert_eq!(b7.max[1], own.clone().fold(f64::MIN, f64::max));
        assert_eq!(b7.min[1], own.fold(f64::MAX, f64::min));
        assert_eq!(b7.last_sequence, 160);
    }

    #[test]
    fn a_gap_starts_a_new_bin() {
        // 20 ticks per bin: 1..=3, then a gap to 5 inside the same 20 ticks.
        let mut b = Binner::new(10_000.0);
        for k in [1, 2, 3, 5, 6, 21] {
            b.push(&sample(k, k as f64));
        }
        let bins = b.take();
        assert_eq!(bins.len(), 2);
        assert_eq!((bins[0].last_sequence, bins[0].max[1]), (3, 3.0));
        assert_eq!((bins[1].last_sequence, bins[1].min[1]), (6, 5.0));
    }
}
