//! The characteristic polynomial of the plant's second-order form, `det(lambda^2 I + lambda D + S)`.
//!
//! Built directly from `D` and `S` (a 3x3 or 2x2 determinant of quadratics), it costs a few
//! hundred flops against the thousands of a general eigenvalue solver; [`super::roots`] then
//! tracks its roots along a sweep.

use nalgebra::Matrix3;

/// A quadratic `c0 + c1 x + c2 x^2`, lowest power first.
type Quadratic = [f64; 3];

fn entry(d: &Matrix3<f64>, s: &Matrix3<f64>, i: usize, j: usize) -> Quadratic {
    [s[(i, j)], d[(i, j)], if i == j { 1.0 } else { 0.0 }]
}

fn mul<const A: usize, const B: usize, const C: usize>(a: &[f64; A], b: &[f64; B]) -> [f64; C] {
    debug_assert_eq!(A + B - 1, C);
    let mut out = [0.0; C];
    for (i, ai) in a.iter().enumerate() {
        for (j, bj) in b.iter().enumerate() {
            out[i + j] += ai * bj;
        }
    }
    out
}

fn sub<const N: usize>(a: &[f64; N], b: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|k| a[k] - b[k])
}

/// 2x2 minor `q(r0,c0) q(r1,c1) - q(r0,c1) q(r1,c0)` of the quadratic matrix, degree 4.
fn minor(d: &Matrix3<f64>, s: &Matrix3<f64>, rows: [usize; 2], cols: [usize; 2]) -> [f64; 5] {
    let q = |i, j| entry(d, s, i, j);
    sub(
        &mul(&q(rows[0], cols[0]), &q(rows[1], cols[1])),
        &mul(&q(rows[0], cols[1]), &q(rows[1], cols[0])),
    )
}

/// Monic degree-6 polynomial of the 3-DOF system, lowest power first.
pub fn sextic(d: &Matrix3<f64>, s: &Matrix3<f64>) -> [f64; 7] {
    let q = |i, j| entry(d, s, i, j);
    let t0: [f64; 7] = mul(&q(0, 0), &minor(d, s, [1, 2], [1, 2]));
    let t1: [f64; 7] = mul(&q(0, 1), &minor(d, s, [1, 2], [0, 2]));
    let t2: [f64; 7] = mul(&q(0, 2), &minor(d, s, [1, 2], [0, 1]));
    std::array::from_fn(|k| t0[k] - t1[k] + t2[k])
}

/// Monic degree-4 polynomial of the upper-left 2-DOF block (gimbal locked), lowest power first.
pub fn quartic(d: &Matrix3<f64>, s: &Matrix3<f64>) -> [f64; 5] {
    minor(d, s, [0, 1], [0, 1])
}
