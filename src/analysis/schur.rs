//! Eigenvalues of a square matrix with a bounded Schur decomposition: the leaf both the
//! eigenvalue analysis ([`super::eigen`]) and the polynomial root finder ([`super::roots`],
//! for its cold starts from the companion matrix) use.

use nalgebra::{Complex, DMatrix, Dim, Matrix, RawStorage};

/// Francis QR sweeps before the Schur decomposition gives up. The rig's matrices converge in
/// a few dozen; nalgebra's own default never gives up, which hangs on a matrix with extreme or
/// non-finite entries.
pub const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// The eigenvalues of a square matrix, or all NaN when the decomposition does not converge
/// within [`MAX_SCHUR_ITERATIONS`] (callers turn NaN into an error that names the speed).
pub fn bounded_eigenvalues<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    m: &Matrix<f64, R, C, S>,
) -> Vec<Complex<f64>> {
    let n = m.nrows();
    let dynamic = DMatrix::from_fn(n, n, |i, j| m[(i, j)]);
    if dynamic.iter().all(|x| x.is_finite())
        && let Some(schur) = dynamic.try_schur(f64::EPSILON, MAX_SCHUR_ITERATIONS)
    {
        return schur.complex_eigenvalues().iter().copied().collect();
    }
    vec![Complex::new(f64::NAN, f64::NAN); n]
}
