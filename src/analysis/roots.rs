//! Roots of a real monic polynomial of degree up to 6, tracked along a sweep.
//!
//! Each call starts Aberth-Ehrlich iteration from the previous call's roots, which along a
//! stability-map row are already close, and accepts the result only if multiplying the roots
//! back out reproduces the polynomial (a backward-error check). Otherwise it starts cold from
//! the companion matrix's eigenvalues (what numpy's `roots` does) and polishes them. So the fast
//! path is never trusted unchecked.

use nalgebra::{Complex, DMatrix};

const MAX_DEGREE: usize = 6;
const WARM_ITERATIONS: usize = 12;
const COLD_ITERATIONS: usize = 60;
/// Aberth converges cubically: after a relative step of 1e-7 the error is far below 1e-15.
const STEP_TOLERANCE: f64 = 1e-7;
const BACKWARD_TOLERANCE: f64 = 1e-10;

/// Remembers the last roots so the next, nearby polynomial starts from them.
#[derive(Clone, Debug)]
pub struct RootTracker {
    /// Last roots in the scaled variable mu = lambda / scale.
    mu: [Complex<f64>; MAX_DEGREE],
    /// The roots one call before, for a linear predictor; valid when `history` is true.
    previous_mu: [Complex<f64>; MAX_DEGREE],
    history: bool,
    lambda: [Complex<f64>; MAX_DEGREE],
    degree: usize,
    warm: bool,
    /// How many calls had to start cold (for the benchmark and the tests).
    pub cold_starts: u64,
}

impl Default for RootTracker {
    fn default() -> Self {
        Self {
            mu: [Complex::new(0.0, 0.0); MAX_DEGREE],
            previous_mu: [Complex::new(0.0, 0.0); MAX_DEGREE],
            history: false,
            lambda: [Complex::new(0.0, 0.0); MAX_DEGREE],
            degree: 0,
            warm: false,
            cold_starts: 0,
        }
    }
}

impl RootTracker {
    /// Forgets the previous roots: the next call starts cold.
    pub fn reset(&mut self) {
        self.warm = false;
        self.history = false;
    }

    /// The roots of the monic polynomial `coeffs` (lowest power first, last entry 1), scaled
    /// internally by `scale` (a typical root magnitude) for conditioning.
    pub fn solve(&mut self, coeffs: &[f64], scale: f64) -> &[Complex<f64>] {
        let n = coeffs.len() - 1;
        assert!(
            (1..=MAX_DEGREE).contains(&n),
            "degree {n} outside 1..={MAX_DEGREE}"
        );
        // p(scale mu) / scale^n: monic in mu, roots mu = lambda / scale.
        let mut b = [0.0; MAX_DEGREE + 1];
        for (k, bk) in b.iter_mut().enumerate().take(n + 1) {
            *bk = coeffs[k] / scale.powi((n - k) as i32);
        }
        let b = &b[..=n];

        let last = self.mu;
        let accepted = self.warm && self.degree == n && {
            if self.history {
                // Along a sweep of evenly spaced points, extrapolate each root linearly.
                for (next, before) in self.mu[..n].iter_mut().zip(&self.previous_mu[..n]) {
                    *next = *next * 2.0 - before;
                }
            }
            perturb_real_roots(&mut self.mu[..n]);
            aberth(b, &mut self.mu[..n], WARM_ITERATIONS) && backward_ok(b, &self.mu[..n])
        };
        self.history = accepted;
        self.previous_mu = last;
        if !accepted {
            self.cold_starts += 1;
            companion_roots(b, &mut self.mu[..n]);
            aberth(b, &mut self.mu[..n], COLD_ITERATIONS);
        }
        self.degree = n;
        self.warm = true;
        for (lambda, mu) in self.lambda.iter_mut().zip(&self.mu[..n]) {
            *lambda = mu * scale;
        }
        &self.lambda[..n]
    }
}

/// Roots that are real to working precision cannot leave the real axis under a real start. A
/// real root with another real root near it may be about to join it as a complex pair, so
/// such roots get a tiny imaginary nudge; isolated real roots stay real and converge at once.
fn perturb_real_roots(roots: &mut [Complex<f64>]) {
    let is_real = |r: &Complex<f64>| r.im.abs() <= 1e-9 * (r.re.abs() + r.im.abs());
    for i in 0..roots.len() {
        if !is_real(&roots[i]) {
            continue;
        }
        let here = roots[i].re;
        let crowded = roots.iter().enumerate().any(|(j, other)| {
            j != i
                && is_real(other)
                && (other.re - here).abs() <= 0.2 * (here.abs() + other.re.abs())
        });
        if crowded {
            let nudge = 1e-6 * here.abs().max(1e-6);
            roots[i].im = if i % 2 == 0 { nudge } else { -nudge };
        }
    }
}

fn horner(b: &[f64], z: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
    let n = b.len() - 1;
    let mut p = Complex::new(b[n], 0.0);
    let mut dp = Complex::new(0.0, 0.0);
    for &c in b[..n].iter().rev() {
        dp = dp * z + p;
        p = p * z + c;
    }
    (p, dp)
}

/// Aberth-Ehrlich iteration in place; true when the last correction was below tolerance.
fn aberth(b: &[f64], z: &mut [Complex<f64>], iterations: usize) -> bool {
    let n = z.len();
    for _ in 0..iterations {
        let mut largest_step = 0.0_f64;
        for i in 0..n {
            let (p, dp) = horner(b, z[i]);
            if p.re == 0.0 && p.im == 0.0 {
                continue;
            }
            // Aberth's step p/p' / (1 - p/p' sum_j 1/(z_i - z_j)), with the sum kept as a fraction
            // N/D (D the product of the differences, N its running "derivative") so that the
            // whole step costs one complex division.
            let one = Complex::new(1.0, 0.0);
            let (mut product, mut numerator) = (one, Complex::new(0.0, 0.0));
            for j in (0..n).filter(|&j| j != i) {
                let difference = z[i] - z[j];
                numerator = numerator * difference + product;
                product *= difference;
            }
            let step = (p * product) / (dp * product - p * numerator);
            if !step.re.is_finite() || !step.im.is_finite() {
                return false;
            }
            z[i] -= step;
            // Squared magnitudes: only the comparison matters.
            largest_step = largest_step.max(step.norm_sqr() / z[i].norm_sqr().max(1e-300));
        }
        if largest_step < STEP_TOLERANCE * STEP_TOLERANCE {
            return true;
        }
    }
    false
}

/// True when `prod (x - z_i)` matches `b` coefficient by coefficient, each relative to the
/// size `prod (x + |z_i|_1)` gives it (the 1-norm bounds the modulus within a factor sqrt 2).
fn backward_ok(b: &[f64], z: &[Complex<f64>]) -> bool {
    let n = z.len();
    let mut c = [Complex::new(0.0, 0.0); MAX_DEGREE + 1];
    let mut size = [0.0_f64; MAX_DEGREE + 1];
    c[0] = Complex::new(1.0, 0.0);
    size[0] = 1.0;
    for (m, r) in z.iter().enumerate() {
        for k in (0..=m + 1).rev() {
            let lower = if k > 0 {
                c[k - 1]
            } else {
                Complex::new(0.0, 0.0)
            };
            let lower_size = if k > 0 { size[k - 1] } else { 0.0 };
            c[k] = lower - *r * c[k];
            size[k] = lower_size + (r.re.abs() + r.im.abs()) * size[k];
        }
    }
    // c[k] and size[k] are the coefficients of x^k, lowest power first like b.
    (0..=n).all(|k| {
        let tolerance = BACKWARD_TOLERANCE * size[k];
        (c[k].re - b[k]).abs() <= tolerance && c[k].im.abs() <= tolerance
    })
}

fn companion_roots(b: &[f64], z: &mut [Complex<f64>]) {
    let n = z.len();
    let companion = DMatrix::from_fn(n, n, |i, j| {
        if i == 0 {
            -b[n - 1 - j]
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    for (slot, value) in z
        .iter_mut()
        .zip(super::schur::bounded_eigenvalues(&companion))
    {
        *slot = value;
    }
}
