//! Eqs. (4)-(6) in the paper's dimensionless form, written out directly.
//!
//! Not used by the plant: it is the second, independent statement of the model against which
//! the SI plant is checked (eigenvalues equal up to the factor omega_psi).

use super::coefficients::Coefficients;
use nalgebra::Matrix6;

/// State matrix of `[y*, psi, xi, y*', psi', xi']` at dimensionless speeds `v*`, `Omega*`.
pub fn state_matrix(c: &Coefficients, v_star: f64, omega_star: f64) -> Matrix6<f64> {
    let mut a = Matrix6::zeros();
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
    }
    // (4)  y'' + d_c11/v* y' + k_c11 y - k_c12 psi = 0
    a[(3, 3)] = -c.d_c11 / v_star;
    a[(3, 0)] = -c.k_c11;
    a[(3, 1)] = c.k_c12;
    // (5)  psi'' + k_c21 y + d_c22/v* psi' + psi + d_c23 Omega* xi' = 0
    a[(4, 0)] = -c.k_c21;
    a[(4, 4)] = -c.d_c22 / v_star;
    a[(4, 1)] = -1.0;
    a[(4, 5)] = -c.d_c23 * omega_star;
    // (6)  xi'' - d_c32 Omega* psi' + d_c33 xi' + k_c33 xi = 0
    a[(5, 4)] = c.d_c32 * omega_star;
    a[(5, 5)] = -c.d_c33;
    a[(5, 2)] = -c.k_c33;
    a
}
