//! The laser displacement sensor on the lateral motion: the measuring point ahead of the axle
//! (it reads y + a psi), noise, a first-order response time that also band-limits the noise,
//! a linearity error, the alarm's out-of-range behaviour, an ADC and the resolution.

use crate::config::OutOfRange;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;

/// One laser sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LaserReading {
    /// Quantised, noisy, clipped displacement.
    pub y_m: f64,
    /// The same as an integer count of resolution steps (what the frame carries).
    pub counts: i32,
    pub out_of_range: bool,
}

/// What the laser does besides range, resolution and noise; all off by default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LaserOptions {
    /// First-order time constant, s (0: none).
    pub response_time_s: f64,
    /// The sensor's sample period, s (the tick), for the filter.
    pub sample_period_s: f64,
    /// ADC bits across -range..+range (0: none).
    pub adc_bits: u32,
    /// Linearity error as a fraction of full scale.
    pub linearity_error_fs: f64,
    /// Distance of the measuring point ahead of the axle centre, m.
    pub measuring_offset_m: f64,
    pub out_of_range: OutOfRange,
}

#[derive(Clone, Debug)]
pub struct Laser {
    range_m: f64,
    resolution_m: f64,
    /// The noise at the output, m (what the config names).
    noise_sigma_m: f64,
    noise: Option<Normal<f64>>,
    rng: Pcg64Mcg,
    options: LaserOptions,
    /// The filter's coefficient per sample, 1 - exp(-T / tau); None without a response time.
    alpha: Option<f64>,
    filtered_m: f64,
    /// The last in-range output (for the `hold` alarm).
    held_m: f64,
    adc_step_m: Option<f64>,
}

impl Laser {
    pub fn new(range_m: f64, resolution_m: f64, noise_sigma_m: f64, seed: u64) -> Self {
        Self::with_options(
            range_m,
            resolution_m,
            noise_sigma_m,
            seed,
            LaserOptions::default(),
        )
    }

    /// With a response time the noise is drawn before the filter, its sigma raised so that it
    /// leaves the filter at `noise_sigma_m` (a first-order filter passes alpha / (2 - alpha) of
    /// white noise's variance).
    pub fn with_options(
        range_m: f64,
        resolution_m: f64,
        noise_sigma_m: f64,
        seed: u64,
        options: LaserOptions,
    ) -> Self {
        let (alpha, noise) = filter(&options, noise_sigma_m);
        Self {
            range_m,
            resolution_m,
            noise_sigma_m,
            noise,
            rng: Pcg64Mcg::seed_from_u64(seed),
            options,
            alpha,
            filtered_m: 0.0,
            held_m: 0.0,
            adc_step_m: (options.adc_bits > 0)
                .then(|| 2.0 * range_m / f64::from(1_u32 << options.adc_bits.min(31))),
        }
    }

    /// Samples every `sample_period_s` from now on (the filter's coefficient and the noise
    /// before it follow); the filter's state and the noise's seed sequence go on.
    pub fn set_sample_period(&mut self, sample_period_s: f64) {
        self.options.sample_period_s = sample_period_s;
        (self.alpha, self.noise) = filter(&self.options, self.noise_sigma_m);
    }

    /// The laser aimed at lateral displacement `true_y_m` with yaw `psi_rad`.
    pub fn read(&mut self, true_y_m: f64, psi_rad: f64) -> LaserReading {
        let o = &self.options;
        let target = if o.measuring_offset_m != 0.0 {
            true_y_m + o.measuring_offset_m * psi_rad
        } else {
            true_y_m
        };
        let noisy = target + self.noise.map_or(0.0, |n| n.sample(&mut self.rng));
        let mut value = match self.alpha {
            Some(a) => {
                self.filtered_m += a * (noisy - self.filtered_m);
                self.filtered_m
            }
            None => noisy,
        };
        if o.linearity_error_fs > 0.0 {
            let x = value.clamp(-self.range_m, self.range_m);
            value += o.linearity_error_fs * self.range_m * (PI * x / self.range_m).sin();
        }
        let out_of_range = value.abs() > self.range_m;
        let output = if out_of_range {
            match o.out_of_range {
                OutOfRange::Clip => value.clamp(-self.range_m, self.range_m),
                OutOfRange::Hold => self.held_m,
                OutOfRange::FullScale => self.range_m,
            }
        } else {
            self.held_m = value;
            value
        };
        let output = match self.adc_step_m {
            Some(step) => {
                let top = f64::from(1_u32 << (o.adc_bits.min(31) - 1));
                (output / step).round().clamp(-top, top - 1.0) * step
            }
            None => output,
        };
        let counts = (output / self.resolution_m).round() as i32;
        LaserReading {
            y_m: f64::from(counts) * self.resolution_m,
            counts,
            out_of_range,
        }
    }
}

/// The response filter's coefficient per sample, 1 - exp(-T / tau), and the noise drawn before
/// it, its sigma raised so that it leaves the filter at `noise_sigma_m` (a first-order filter
/// passes alpha / (2 - alpha) of white noise's variance).
fn filter(options: &LaserOptions, noise_sigma_m: f64) -> (Option<f64>, Option<Normal<f64>>) {
    let alpha = (options.response_time_s > 0.0 && options.sample_period_s > 0.0)
        .then(|| 1.0 - (-options.sample_period_s / options.response_time_s).exp());
    let sigma = match alpha {
        Some(a) => noise_sigma_m * ((2.0 - a) / a).sqrt(),
        None => noise_sigma_m,
    };
    let noise = (sigma > 0.0 && sigma.is_finite())
        .then(|| Normal::new(0.0, sigma).expect("sigma > 0 is finite"));
    (alpha, noise)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(options: LaserOptions) -> Laser {
        Laser::with_options(0.01, 1e-7, 0.0, 1, options)
    }

    #[test]
    fn laser_quantises_clips_and_flags() {
        let mut l = Laser::new(0.01, 1e-6, 0.0, 1);
        let r = l.read(1.23456e-3, 0.0);
        assert_eq!(r.counts, 1235);
        assert!(!r.out_of_range);
        let r = l.read(-0.02, 0.0);
        assert_eq!(r.counts, -10_000);
        assert!(r.out_of_range);
    }

    #[test]
    fn laser_noise_is_repeatable_for_a_seed() {
        let (mut a, mut b) = (
            Laser::new(0.01, 1e-7, 2e-6, 42),
            Laser::new(0.01, 1e-7, 2e-6, 42),
        );
        let xs: Vec<_> = (0..100).map(|_| a.read(0.0, 0.0).counts).collect();
        let ys: Vec<_> = (0..100).map(|_| b.read(0.0, 0.0).counts).collect();
        assert_eq!(xs, ys);
        assert!(xs.iter().any(|&c| c != 0), "noise present");
    }

    #[test]
    fn the_measuring_point_ahead_of_the_axle_sees_the_yaw() {
        let mut l = with(LaserOptions {
            measuring_offset_m: 0.05,
            ..LaserOptions::default()
        });
        let r = l.read(1e-3, 0.01);
        assert!((r.y_m - 1.5e-3).abs() < 1e-9, "{}", r.y_m);
    }

    /// A step through a 2 ms response time at a 1 kHz sample rate reaches 1 - e^-1 of the step
    /// after 2 ms (to the discretisation), and the output noise keeps its sigma.
    #[test]
    fn the_response_time_is_a_first_order_lag_and_band_limits_the_noise() {
        let options = LaserOptions {
            response_time_s: 2e-3,
            sample_period_s: 1e-3,
            ..LaserOptions::default()
        };
        let mut l = with(options);
        let y: Vec<f64> = (0..2).map(|_| l.read(1e-3, 0.0).y_m).collect();
        let alpha = 1.0 - (-0.5_f64).exp();
        let want = 1e-3 * (1.0 - (1.0 - alpha).powi(2));
        assert!((y[1] - want).abs() < 1e-7, "{} vs {want}", y[1]);
        assert!((want - 1e-3 * (1.0 - (-1.0_f64).exp())).abs() < 1e-12);

        let mut noisy = Laser::with_options(0.01, 1e-9, 2e-6, 3, options);
        let xs: Vec<f64> = (0..200_000).map(|_| noisy.read(0.0, 0.0).y_m).collect();
        let sd = (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt();
        assert!((sd - 2e-6).abs() < 0.05 * 2e-6, "output sigma {sd}");
        // Band-limited: neighbouring samples correlate as (1 - alpha).
        let lag1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / xs.len() as f64 / (sd * sd);
        assert!(
            (lag1 - (1.0 - alpha)).abs() < 0.02,
            "lag-1 correlation {lag1}"
        );
    }

    #[test]
    fn alarm_behaviours_and_the_adc() {
        let mut hold = with(LaserOptions {
            out_of_range: OutOfRange::Hold,
            ..LaserOptions::default()
        });
        hold.read(4e-3, 0.0);
        let r = hold.read(-0.02, 0.0);
        assert!(r.out_of_range && (r.y_m - 4e-3).abs() < 1e-12);
        let mut full = with(LaserOptions {
            out_of_range: OutOfRange::FullScale,
            ..LaserOptions::default()
        });
        let r = full.read(-0.02, 0.0);
        assert!(r.out_of_range && (r.y_m - 0.01).abs() < 1e-12);
        // 12 bits over +-10 mm: steps of 20 mm / 4096 = 4.8828 um.
        let mut adc = with(LaserOptions {
            adc_bits: 12,
            ..LaserOptions::default()
        });
        let step: f64 = 0.02 / 4096.0;
        let r = adc.read(1e-3, 0.0);
        assert!(
            (r.y_m - (1e-3 / step).round() * step).abs() < 1e-7,
            "{}",
            r.y_m
        );
    }

    #[test]
    fn the_linearity_error_is_a_bow_of_its_full_scale_share() {
        let mut l = with(LaserOptions {
            linearity_error_fs: 0.001,
            ..LaserOptions::default()
        });
        assert!(l.read(0.0, 0.0).y_m.abs() < 1e-12);
        let r = l.read(0.005, 0.0);
        assert!((r.y_m - (0.005 + 1e-5)).abs() < 1e-7, "{}", r.y_m);
    }
}
