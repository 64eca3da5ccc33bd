//! How many equal RK4 substeps keep a step stable, from the eigenvalues the plant can have.
//!
//! RK4 multiplies an eigen-component by `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`, `z = lambda h`.
//! A decaying mode (Re lambda < 0) stays decaying only where `|R(z)| <= 1`. Rather than a bound
//! on the spectral radius alone (the stability region is not a disc), each eigenvalue is checked
//! against `R` itself, with a safety margin on `h`.

use nalgebra::Complex;

/// The substep count chosen for a plant and step, with what decided it (shown to the user).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepPlan {
    pub step_s: f64,
    pub substeps: u32,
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
    if eigenvalues
        .iter()
        .any(|l| !(l.re.is_finite() && l.im.is_finite()))
    {
        return None;
    }
    (1..=max_substeps).find(|&n| {
        let h_s = margin * step_s / f64::from(n);
        eigenvalues
            .iter()
            .filter(|lambda| lambda.re < 0.0)
            .all(|&lambda| rk4_amplification(lambda * h_s).norm() <= 1.0)
    })
}
