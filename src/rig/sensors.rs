//! Virtual sensors: the roller's incremental encoder and the laser on the lateral motion.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

/// Incremental encoder on the roller shaft: a wrapping 32-bit count of pulses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Encoder {
    pub pulses_per_rev: u32,
    pub roller_radius_m: f64,
}

impl Encoder {
    /// The count for the integrated roller angle (floor, as a counter shows whole pulses),
    /// wrapping at 2^32.
    pub fn count(&self, roller_angle_rad: f64) -> u32 {
        let pulses =
            (roller_angle_rad / std::f64::consts::TAU * f64::from(self.pulses_per_rev)).floor();
        (pulses.rem_euclid(4_294_967_296.0)) as u32
    }
}

/// One laser sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LaserReading {
    /// Quantised, noisy, clipped displacement.
    pub y_m: f64,
    /// The same as an integer count of resolution steps (what the frame carries).
    pub counts: i32,
    pub out_of_range: bool,
}

/// Laser displacement sensor: noise, quantisation to the resolution, clipping to the range.
#[derive(Clone, Debug)]
pub struct Laser {
    range_m: f64,
    resolution_m: f64,
    noise: Option<Normal<f64>>,
    rng: Pcg64Mcg,
}

impl Laser {
    pub fn new(range_m: f64, resolution_m: f64, noise_sigma_m: f64, seed: u64) -> Self {
        let noise = (noise_sigma_m > 0.0)
            .then(|| Normal::new(0.0, noise_sigma_m).expect("sigma > 0 is finite"));
        Self {
            range_m,
            resolution_m,
            noise,
            rng: Pcg64Mcg::seed_from_u64(seed),
        }
    }

    pub fn read(&mut self, true_y_m: f64) -> LaserReading {
        let noisy = true_y_m + self.noise.map_or(0.0, |n| n.sample(&mut self.rng));
        let out_of_range = noisy.abs() > self.range_m;
        let clipped = noisy.clamp(-self.range_m, self.range_m);
        let counts = (clipped / self.resolution_m).round() as i32;
        LaserReading {
            y_m: f64::from(counts) * self.resolution_m,
            counts,
            out_of_range,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_counts_whole_pulses_and_wraps() {
        let e = Encoder {
            pulses_per_rev: 10800,
            roller_radius_m: 0.15,
        };
        assert_eq!(e.count(0.0), 0);
        assert_eq!(e.count(std::f64::consts::TAU), 10800);
        assert_eq!(e.count(std::f64::consts::TAU * 0.5 - 1e-9), 5399);
        let one_wrap_rad = 4_294_967_296.0 / 10800.0 * std::f64::consts::TAU;
        assert_eq!(e.count(one_wrap_rad + std::f64::consts::TAU), 10800);
    }

    #[test]
    fn laser_quantises_clips_and_flags() {
        let mut l = Laser::new(0.01, 1e-6, 0.0, 1);
        let r = l.read(1.23456e-3);
        assert_eq!(r.counts, 1235);
        assert!(!r.out_of_range);
        let r = l.read(-0.02);
        assert_eq!(r.counts, -10_000);
        assert!(r.out_of_range);
    }

    #[test]
    fn laser_noise_is_repeatable_for_a_seed() {
        let (mut a, mut b) = (
            Laser::new(0.01, 1e-7, 2e-6, 42),
            Laser::new(0.01, 1e-7, 2e-6, 42),
        );
        let xs: Vec<_> = (0..100).map(|_| a.read(0.0).counts).collect();
        let ys: Vec<_> = (0..100).map(|_| b.read(0.0).counts).collect();
        assert_eq!(xs, ys);
        assert!(xs.iter().any(|&c| c != 0), "noise present");
    }
}
