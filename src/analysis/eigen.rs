//! Eigenvalues of the linear plant at an operating point.

use super::charpoly;
use super::roots::RootTracker;
use crate::model::rig::Setup;
use crate::model::{Gimbal, LinearPlant, RigModel};
use nalgebra::{Complex, Matrix3};

pub use super::schur::{MAX_SCHUR_ITERATIONS, bounded_eigenvalues};

/// All eigenvalues (1/s) of the state matrix of `setup` at `speed_m_s`: 4 with the gimbal
/// locked, 6 with it free.
pub fn eigenvalues(model: &RigModel, setup: &Setup, speed_m_s: f64) -> Vec<Complex<f64>> {
    let op = model.operating(setup, speed_m_s);
    match op.gimbal {
        Gimbal::Locked => bounded_eigenvalues(&model.plant.locked_matrix(speed_m_s)),
        Gimbal::Free => bounded_eigenvalues(&model.plant.free_matrix(speed_m_s, op.rotor_rad_s)),
    }
}

/// The eigenvalues (1/s) of `setup` at `speed_m_s` with every contact spring and damper
/// engaged at once ([`LinearPlant::engaged_springs`]): the stiffest spectrum the plant meets in
/// contact, for the substep rule. None when the plant has no such springs.
pub fn engaged_eigenvalues(
    model: &RigModel,
    setup: &Setup,
    speed_m_s: f64,
) -> Option<Vec<Complex<f64>>> {
    let (stiffness, damping) = model.plant.engaged_springs()?;
    let op = model.operating(setup, speed_m_s);
    Some(match op.gimbal {
        Gimbal::Locked => {
            let mut a = model.plant.locked_matrix(speed_m_s);
            for i in 0..2 {
                a[(2 + i, i)] -= stiffness[i];
                a[(2 + i, 2 + i)] -= damping[i];
            }
            bounded_eigenvalues(&a)
        }
        Gimbal::Free => {
            let mut a = model.plant.free_matrix(speed_m_s, op.rotor_rad_s);
            for i in 0..3 {
                a[(3 + i, i)] -= stiffness[i];
                a[(3 + i, 3 + i)] -= damping[i];
            }
            bounded_eigenvalues(&a)
        }
    })
}

/// The eigenvalue with the largest real part: the mode that decides stability (NaN when the
/// spectrum could not be computed).
pub fn leading_eigenvalue(model: &RigModel, setup: &Setup, speed_m_s: f64) -> Complex<f64> {
    let values = eigenvalues(model, setup, speed_m_s);
    if values.iter().any(|z| z.re.is_nan()) {
        return Complex::new(f64::NAN, f64::NAN);
    }
    values
        .iter()
        .copied()
        .fold(Complex::new(f64::NEG_INFINITY, 0.0), |best, z| {
            if z.re > best.re { z } else { best }
        })
}

/// The largest real part (1/s) of the eigenvalues: negative is stable.
pub fn max_real_part(model: &RigModel, setup: &Setup, speed_m_s: f64) -> f64 {
    leading_eigenvalue(model, setup, speed_m_s).re
}

/// The largest real part along a sweep, from the characteristic polynomial with warm-started
/// roots ([`super::roots`]): the fast path of the stability map, checked against
/// [`max_real_part`] in the tests.
#[derive(Clone, Debug, Default)]
pub struct SweepSpectrum {
    roots: RootTracker,
}

impl SweepSpectrum {
    /// Starts a new sweep: the next point is solved cold.
    pub fn restart(&mut self) {
        self.roots.reset();
    }

    /// How many points so far needed a cold start.
    pub fn cold_starts(&self) -> u64 {
        self.roots.cold_starts
    }

    /// Largest real part (1/s) at running speed `speed_m_s` and rotor speed `rotor_rad_s`.
    pub fn max_real_part(
        &mut self,
        plant: &LinearPlant,
        gimbal: Gimbal,
        speed_m_s: f64,
        rotor_rad_s: f64,
    ) -> f64 {
        let (roots, ..) = self.roots(plant, gimbal, speed_m_s, rotor_rad_s);
        roots.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
    }

    /// Every root (1/s) at `speed_m_s` and `rotor_rad_s` (4 clamped, 6 free), with the
    /// second-order form `(D, S)` they are the roots of.
    pub fn roots(
        &mut self,
        plant: &LinearPlant,
        gimbal: Gimbal,
        speed_m_s: f64,
        rotor_rad_s: f64,
    ) -> (&[Complex<f64>], Matrix3<f64>, Matrix3<f64>) {
        let (damping, stiffness) = plant.second_order(speed_m_s, rotor_rad_s);
        let scale = plant.frequency_scale_rad_s();
        let roots = match gimbal {
            Gimbal::Locked => self
                .roots
                .solve(&charpoly::quartic(&damping, &stiffness), scale),
            Gimbal::Free => self
                .roots
                .solve(&charpoly::sextic(&damping, &stiffness), scale),
        };
        (roots, damping, stiffness)
    }
}
