//! An optional lateral excitation of the wheelset: seeded white noise through a first-order
//! low-pass (band-limited to `bandwidth_hz`), scaled to `rms_m_s2` at its output, held over
//! each step as an external lateral acceleration. Lets DAQ onset detection be tested under
//! noise; in the subcritical window it can push the wheelset onto the hunting cycle early.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

#[derive(Clone, Debug)]
pub struct Excitation {
    alpha: f64,
    input_sigma_m_s2: f64,
    state_m_s2: f64,
    rng: Pcg64Mcg,
}

impl Excitation {
    /// `step_s`: the period the excitation is drawn at (the tick).
    pub fn new(rms_m_s2: f64, bandwidth_hz: f64, step_s: f64, seed: u64) -> Self {
        let alpha = 1.0 - (-std::f64::consts::TAU * bandwidth_hz * step_s).exp();
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        // Start in the filter's stationary distribution, not at 0.
        let first: f64 = StandardNormal.sample(&mut rng);
        Self {
            alpha,
            input_sigma_m_s2: rms_m_s2 * ((2.0 - alpha) / alpha).sqrt(),
            state_m_s2: rms_m_s2 * first,
            rng,
        }
    }

    /// The acceleration for the next step, m/s^2.
    pub fn sample_m_s2(&mut self) -> f64 {
        let w: f64 = StandardNormal.sample(&mut self.rng);
        self.state_m_s2 += self.alpha * (self.input_sigma_m_s2 * w - self.state_m_s2);
        self.state_m_s2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The output has the asked RMS and the spectrum of a first-order low-pass: its lag-k
    /// autocorrelation is (1 - alpha)^k.
    #[test]
    fn rms_and_bandwidth_are_as_asked() {
        let mut e = Excitation::new(0.05, 5.0, 1e-3, 9);
        let xs: Vec<f64> = (0..400_000).map(|_| e.sample_m_s2()).collect();
        let var = xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        assert!((var.sqrt() - 0.05).abs() < 0.002, "rms {}", var.sqrt());
        let alpha = 1.0 - (-std::f64::consts::TAU * 5.0 * 1e-3).exp();
        for k in [1_usize, 10, 30] {
            let c = xs.windows(k + 1).map(|w| w[0] * w[k]).sum::<f64>() / xs.len() as f64 / var;
            let want = (1.0 - alpha).powi(k as i32);
            assert!((c - want).abs() < 0.03, "lag {k}: {c} vs {want}");
        }
    }
}
