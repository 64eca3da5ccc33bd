//! Eigenvalues of the linear plant at an operating point.

use super::charpoly;
use super::roots::RootTracker;
use crate::model::rig::Setup;
use crate::model::{Gimbal, LinearPlant, RigModel};
use nalgebra::Complex;

/// All eigenvalues (1/s) of the state matrix of `setup` at `speed_m_s`: 4 with the gimbal
/// locked, 6 with it free.
pub fn eigenvalues(model: &RigModel, setup: &Setup, speed_m_s: f64) -> Vec<Complex<f64>> {
    let op = model.operating(setup, speed_m_s);
    match op.gimbal {
        Gimbal::Locked => model
            .plant
            .locked_matrix(speed_m_s)
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect(),
        Gimbal::Free => model
            .plant
            .free_matrix(speed_m_s, op.rotor_rad_s)
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect(),
    }
}

/// The eigenvalue with the largest real part: the mode that decides stability.
pub fn leading_eigenvalue(model: &RigModel, setup: &Setup, speed_m_s: f64) -> Complex<f64> {
    let op = model.operating(setup, speed_m_s);
    let pick = |values: &[Complex<f64>]| {
        values
            .iter()
            .copied()
            .fold(Complex::new(f64::NEG_INFINITY, 0.0), |best, z| {
                if z.re > best.re { z } else { best }
            })
    };
    match op.gimbal {
        Gimbal::Locked => pick(
            model
                .plant
                .locked_matrix(speed_m_s)
                .complex_eigenvalues()
                .as_slice(),
        ),
        Gimbal::Free => pick(
            model
                .plant
                .free_matrix(speed_m_s, op.rotor_rad_s)
                .complex_eigenvalues()
                .as_slice(),
        ),
    }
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
        roots.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
    }
}
