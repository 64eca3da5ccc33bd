//! The gimbal angle sensor: the plant's xi as it is ("truth", the default), or an encoder on
//! the gimbal axis that quantises to its resolution and adds noise.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

#[derive(Clone, Debug)]
pub enum GimbalSensor {
    Truth,
    Encoder {
        resolution_rad: f64,
        noise: Option<Normal<f64>>,
        rng: Pcg64Mcg,
    },
}

impl GimbalSensor {
    pub fn encoder(resolution_rad: f64, noise_sigma_rad: f64, seed: u64) -> Self {
        Self::Encoder {
            resolution_rad,
            noise: (noise_sigma_rad > 0.0)
                .then(|| Normal::new(0.0, noise_sigma_rad).expect("sigma > 0 is finite")),
            rng: Pcg64Mcg::seed_from_u64(seed),
        }
    }

    pub fn read(&mut self, xi_rad: f64) -> f64 {
        match self {
            Self::Truth => xi_rad,
            Self::Encoder {
                resolution_rad,
                noise,
                rng,
            } => {
                let noisy = xi_rad + noise.map_or(0.0, |n| n.sample(rng));
                (noisy / *resolution_rad).round() * *resolution_rad
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_passes_and_the_encoder_quantises() {
        assert_eq!(GimbalSensor::Truth.read(0.123_456_7), 0.123_456_7);
        let mut e = GimbalSensor::encoder(1e-3, 0.0, 1);
        assert!((e.read(0.123_456_7) - 0.123).abs() < 1e-12);
    }
}
