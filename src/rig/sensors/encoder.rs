//! The roller's incremental encoder: A/B quadrature counted x1, x2 or x4, a Z index pulse per
//! revolution with the count latched at it, and optionally a random angle of the disk at
//! power-on (the count starts at 0 wherever the disk stands; the index gives the reference).

use crate::config::Decoding;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::f64::consts::TAU;

/// One reading of the encoder.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EncoderReading {
    /// Counts since power-on, wrapping at 2^32.
    pub count: u32,
    /// The count latched at the last index pulse (0 before the first).
    pub index_count: u32,
    /// An index pulse passed since the last reading.
    pub index: bool,
    /// Channel levels now.
    pub a: bool,
    pub b: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Encoder {
    pub pulses_per_rev: u32,
    pub roller_radius_m: f64,
    decoding: Decoding,
    /// The disk's angle when the roller angle is 0, rad.
    start_rad: f64,
    /// Edges from the disk's zero to the start: subtracted so the count starts at 0.
    origin_edges: f64,
    /// Whole revolutions of the disk at the last reading (index pulses sit at each).
    last_revolution: f64,
    index_count: u32,
    /// Report the index and the channel levels (off: only the count, the rest 0).
    signals: bool,
}

const WRAP: f64 = 4_294_967_296.0;

impl Encoder {
    /// An x1 encoder with its disk at 0: the count is the whole pulses turned.
    pub fn new(pulses_per_rev: u32, roller_radius_m: f64) -> Self {
        Self::build(pulses_per_rev, roller_radius_m, Decoding::X1, None, false)
    }

    /// `random_start_seed`: draw the disk's angle at power-on from this seed.
    pub fn with_options(
        pulses_per_rev: u32,
        roller_radius_m: f64,
        decoding: Decoding,
        random_start_seed: Option<u64>,
    ) -> Self {
        Self::build(
            pulses_per_rev,
            roller_radius_m,
            decoding,
            random_start_seed,
            true,
        )
    }

    /// As [`Self::with_options`]; `signals` false reports the count alone (index and levels 0).
    pub fn build(
        pulses_per_rev: u32,
        roller_radius_m: f64,
        decoding: Decoding,
        random_start_seed: Option<u64>,
        signals: bool,
    ) -> Self {
        let start_rad = random_start_seed.map_or(0.0, |seed| {
            Pcg64Mcg::seed_from_u64(seed).random_range(0.0..TAU)
        });
        let mut e = Self {
            pulses_per_rev,
            roller_radius_m,
            decoding,
            start_rad,
            origin_edges: 0.0,
            last_revolution: 0.0,
            index_count: 0,
            signals,
        };
        e.origin_edges = e.edges(0.0);
        e.last_revolution = (start_rad / TAU).floor();
        e
    }

    fn edges_per_rev(&self) -> f64 {
        f64::from(self.pulses_per_rev * self.decoding.counts_per_pulse())
    }

    /// Edges counted from the disk's zero to the disk angle of `roller_angle_rad`.
    fn edges(&self, roller_angle_rad: f64) -> f64 {
        ((roller_angle_rad + self.start_rad) / TAU * self.edges_per_rev()).floor()
    }

    fn wrap(edges: f64) -> u32 {
        edges.rem_euclid(WRAP) as u32
    }

    /// The count for the integrated roller angle (floor, as a counter shows whole counts),
    /// wrapping at 2^32.
    pub fn count(&self, roller_angle_rad: f64) -> u32 {
        Self::wrap(self.edges(roller_angle_rad) - self.origin_edges)
    }

    /// After a reset (the roller angle back to 0): the disk where it was at power-on, no
    /// index latched.
    pub fn reset(&mut self) {
        self.last_revolution = (self.start_rad / TAU).floor();
        self.index_count = 0;
    }

    /// Reads the encoder at `roller_angle_rad`, latching the count of an index pulse passed
    /// since the last reading (in either direction).
    pub fn read(&mut self, roller_angle_rad: f64) -> EncoderReading {
        if !self.signals {
            return EncoderReading {
                count: self.count(roller_angle_rad),
                ..EncoderReading::default()
            };
        }
        let disk_rad = roller_angle_rad + self.start_rad;
        let revolution = (disk_rad / TAU).floor();
        let index = revolution != self.last_revolution;
        if index {
            // The pulse sits at the revolution boundary crossed (the higher of the two): a
            // whole number of revolutions of edges from the disk's zero.
            let boundary = revolution.max(self.last_revolution);
            self.index_count = Self::wrap(boundary * self.edges_per_rev() - self.origin_edges);
            self.last_revolution = revolution;
        }
        // Electrical phase within one pulse: A high in its first half, B a quarter later.
        let phase = (disk_rad / TAU * f64::from(self.pulses_per_rev)).rem_euclid(1.0);
        EncoderReading {
            count: self.count(roller_angle_rad),
            index_count: self.index_count,
            index,
            a: phase < 0.5,
            b: (phase - 0.25).rem_euclid(1.0) < 0.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_counts_whole_pulses_and_wraps() {
        let e = Encoder::new(10800, 0.15);
        assert_eq!(e.count(0.0), 0);
        assert_eq!(e.count(TAU), 10800);
        assert_eq!(e.count(TAU * 0.5 - 1e-9), 5399);
        let one_wrap_rad = WRAP / 10800.0 * TAU;
        assert_eq!(e.count(one_wrap_rad + TAU), 10800);
    }

    #[test]
    fn x4_counts_43200_per_revolution_and_x2_half_of_that() {
        let x4 = Encoder::with_options(10800, 0.15, Decoding::X4, None);
        let x2 = Encoder::with_options(10800, 0.15, Decoding::X2, None);
        assert_eq!(x4.count(TAU), 43_200);
        assert_eq!(x2.count(TAU), 21_600);
        // One pulse is four x4 counts: one per edge of A and B.
        let pulse = TAU / 10800.0;
        let counts: Vec<u32> = (0..8)
            .map(|k| x4.count(pulse * (k as f64 + 0.5) / 4.0))
            .collect();
        assert_eq!(counts, [0, 1, 2, 3, 4, 5, 6, 7]);
    }

    #[test]
    fn quadrature_levels_step_through_the_gray_sequence() {
        let mut e = Encoder::with_options(100, 0.15, Decoding::X1, None);
        let pulse = TAU / 100.0;
        let levels: Vec<(bool, bool)> = (0..4)
            .map(|k| {
                let r = e.read(pulse * (k as f64 + 0.5) / 4.0);
                (r.a, r.b)
            })
            .collect();
        // A leads B by a quarter pulse: (1,0) (1,1) (0,1) (0,0).
        assert_eq!(
            levels,
            [(true, false), (true, true), (false, true), (false, false)]
        );
    }

    #[test]
    fn random_start_count_starts_at_zero_and_the_index_latches_once_per_revolution() {
        let mut e = Encoder::with_options(10800, 0.15, Decoding::X4, Some(7));
        let start = e.start_rad;
        assert!(start > 0.0 && start < TAU);
        assert_eq!(e.read(0.0).count, 0);
        // Turn slowly through two revolutions: two index pulses, each 43 200 counts apart.
        let mut latched = Vec::new();
        for k in 1..=20_000 {
            let r = e.read(2.0 * TAU * f64::from(k) / 20_000.0);
            if r.index {
                latched.push(r.index_count);
            }
        }
        assert_eq!(latched.len(), 2, "{latched:?}");
        assert_eq!(latched[1] - latched[0], 43_200);
        // The first pulse is where the disk passes its zero: 2 pi - start from power-on.
        let expected = 43_200 - (start / TAU * 43_200.0).floor() as u32;
        assert_eq!(latched[0], expected);
        // A reset (roller angle back to 0) latches nothing and raises no index.
        e.reset();
        let r = e.read(0.0);
        assert!(!r.index && r.index_count == 0 && r.count == 0);
    }
}
