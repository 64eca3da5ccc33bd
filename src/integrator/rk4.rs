//! The classic fourth-order Runge-Kutta step.

use nalgebra::SVector;

/// One RK4 step of size `h_s` for `x' = f(x)`. Everything stays on the stack.
#[inline]
pub fn rk4_step<const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    x: &SVector<f64, N>,
    h_s: f64,
) -> SVector<f64, N> {
    let k1 = f(x);
    let k2 = f(&(x + k1 * (0.5 * h_s)));
    let k3 = f(&(x + k2 * (0.5 * h_s)));
    let k4 = f(&(x + k3 * h_s));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (h_s / 6.0)
}

/// A step of `step_s` split into `substeps` equal RK4 steps. `Copy`, two numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedStep {
    pub step_s: f64,
    pub substeps: u32,
}

impl FixedStep {
    pub fn new(step_s: f64, substeps: u32) -> Self {
        Self {
            step_s,
            substeps: substeps.max(1),
        }
    }

    /// Advances `x` by one full step.
    #[inline]
    pub fn advance<const N: usize>(
        &self,
        f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
        x: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.advance_in(self.substeps, f, x)
    }

    /// Advances `x` by one full step in `substeps` equal RK4 steps (a speed band's count).
    #[inline(always)]
    pub fn advance_in<const N: usize>(
        &self,
        substeps: u32,
        f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
        x: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let substeps = substeps.max(1);
        let h_s = self.step_s / f64::from(substeps);
        let mut state = *x;
        for _ in 0..substeps {
            state = rk4_step(&f, &state, h_s);
        }
        state
    }
}
