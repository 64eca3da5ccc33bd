//! How many equal RK4 substeps keep a step stable, from the eigenvalues the plant can have.
//!
//! RK4 multiplies an eigen-component by `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`, `z = lambda h`.
//! A decaying mode (Re lambda < 0) stays decaying only where `|R(z)| <= 1`. Rather than a bound
//! on the spectral radius alone (the stability region is not a disc), each eigenvalue is checked
//! against `R` itself, with a safety margin on `h`.

use super::SubstepBands;
use nalgebra::Complex;

/// The substep count chosen for a plant and step, with what decided it (shown to the user).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepPlan {
    pub step_s: f64,
    /// The most substeps any speed needs (the count at rest, the stiffest point).
    pub substeps: u32,
    /// The substeps by speed band: `substeps` in the first band, fewer at speed, each as few as
    /// keep every mode stable and its error within `tick_error`.
    pub bands: SubstepBands,
    /// The largest error of one tick of `substeps` substeps on any mode of unit amplitude, at
    /// any speed checked: `max |R(lambda h / n)^n - exp(lambda h)|`. The bands keep to it.
    pub tick_error: f64,
    /// The running speed whose spectrum needed the most substeps.
    pub worst_speed_m_s: f64,
    /// The largest |lambda| over the speeds checked.
    pub spectral_radius_per_s: f64,
}

/// `R(z)` of the classic RK4 method.
pub fn rk4_amplification(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    one + z * (one + z * (one / 2.0 + z * (one / 6.0 + z / 24.0)))
}

/// The smallest `n` for which every decaying eigenvalue keeps `|R(margin lambda step / n)| <= 1`.
/// Growing modes are physical (hunting) and do not constrain the step. Returns `None` past
/// `max_substeps`.
pub fn stable_substeps(
    eigenvalues: &[Complex<f64>],
    step_s: f64,
    margin: f64,
    max_substeps: u32,
) -> Option<u32> {
    (1..=max_substeps).find(|&n| stable_with(eigenvalues, step_s, margin, n))
}

/// Whether `substeps` equal RK4 steps of a step of `step_s` keep every decaying eigenvalue
/// decaying with a `margin` on the substep (false if any eigenvalue is not finite).
pub fn stable_with(eigenvalues: &[Complex<f64>], step_s: f64, margin: f64, substeps: u32) -> bool {
    if eigenvalues
        .iter()
        .any(|l| !(l.re.is_finite() && l.im.is_finite()))
    {
        return false;
    }
    let h_s = margin * step_s / f64::from(substeps.max(1));
    eigenvalues
        .iter()
        .filter(|lambda| lambda.re < 0.0)
        .all(|&lambda| rk4_amplification(lambda * h_s).norm() <= 1.0)
}

/// The error of one tick of `step_s` in `substeps` equal RK4 steps on each mode: the largest
/// `|R(lambda h / n)^n - exp(lambda h)|` over `eigenvalues` (a mode of unit amplitude after one
/// tick, against the exact flow). NaN if an eigenvalue is not finite.
pub fn rk4_tick_error(eigenvalues: &[Complex<f64>], step_s: f64, substeps: u32) -> f64 {
    let n = substeps.max(1);
    let h_s = step_s / f64::from(n);
    let mut worst = 0.0_f64;
    for &lambda in eigenvalues {
        let e = (rk4_amplification(lambda * h_s).powu(n) - (lambda * step_s).exp()).norm();
        if !e.is_finite() {
            return f64::NAN;
        }
        worst = worst.max(e);
    }
    worst
}
