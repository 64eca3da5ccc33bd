//! What a mode is: the wheelset's hunting (lateral and yaw) or the gimbal's roll, from the
//! eigenvector's kinetic energy. An unstable interval is named by the mode that is unstable in
//! it, so the Klingel frequency (a property of the wheelset's kinematic oscillation) is given
//! only where that mode is the wheelset's.

use super::eigen::leading_eigenvalue;
use crate::model::rig::Setup;
use crate::model::{Gimbal, RigModel};
use nalgebra::{Complex, Matrix6, Vector6};

/// Which body carries the mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The wheelset's lateral and yaw motion: hunting (Klingel's kinematic oscillation).
    Wheelset,
    /// The gimbal's roll against its pendulum.
    Gimbal,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Self::Wheelset => "wheelset (hunting)",
            Self::Gimbal => "gimbal",
        }
    }
}

/// The leading mode at `speed_m_s` and the gimbal's share of its kinetic energy (0..1):
/// `J_xi |xi'|^2 / (M |y'|^2 + J0 |psi'|^2 + J_xi |xi'|^2)` of the eigenvector, found by
/// inverse iteration on the 6x6 state matrix. With the gimbal clamped every mode is the
/// wheelset's.
pub fn leading_mode(model: &RigModel, setup: &Setup, speed_m_s: f64) -> (Mode, f64) {
    let op = model.operating(setup, speed_m_s);
    if op.gimbal == Gimbal::Locked {
        return (Mode::Wheelset, 0.0);
    }
    let lambda = leading_eigenvalue(model, setup, speed_m_s);
    let a = model.plant.free_matrix(speed_m_s, op.rotor_rad_s);
    let share = gimbal_share(&a, lambda, model);
    let mode = if share > 0.5 {
        Mode::Gimbal
    } else {
        Mode::Wheelset
    };
    (mode, share)
}

fn gimbal_share(a: &Matrix6<f64>, lambda: Complex<f64>, model: &RigModel) -> f64 {
    if !(lambda.re.is_finite() && lambda.im.is_finite()) {
        return f64::NAN;
    }
    // Shifted just off the eigenvalue so the solve is regular; two steps converge (the
    // shift's distance to the next eigenvalue is many orders larger).
    let shift = lambda + Complex::new(1e-9 * lambda.norm().max(1.0), 0.0);
    let m: Matrix6<Complex<f64>> = a.map(|x| Complex::new(x, 0.0)) - Matrix6::identity() * shift;
    let lu = m.lu();
    let mut x = Vector6::from_element(Complex::new(1.0, 0.0));
    for _ in 0..3 {
        let Some(next) = lu.solve(&x) else {
            return f64::NAN;
        };
        let norm = next.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return f64::NAN;
        }
        x = next / Complex::new(norm, 0.0);
    }
    let inertia = [
        model.wheelset.mass_kg,
        model.wheelset.yaw_inertia_kg_m2,
        model.gyro.gimbal_total_inertia_kg_m2(),
    ];
    // The rates are the last three components of the state eigenvector.
    let energy: Vec<f64> = (0..3).map(|i| inertia[i] * x[3 + i].norm_sqr()).collect();
    energy[2] / energy.iter().sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hunting_mode_is_the_wheelsets_and_the_low_island_the_gimbals() {
        let m = RigModel::default();
        // n = 7: the island near 1.3 m/s is the gimbal's (about 1 Hz), the boundary's mode
        // near 3.2 m/s the wheelset's (about 2.6 Hz).
        let (low, share_low) = leading_mode(&m, &Setup::passive(7.0), 1.323);
        let (high, share_high) = leading_mode(&m, &Setup::passive(7.0), 3.3);
        assert_eq!(low, Mode::Gimbal, "{share_low}");
        assert_eq!(high, Mode::Wheelset, "{share_high}");
        assert_eq!(leading_mode(&m, &Setup::LOCKED, 3.0).0, Mode::Wheelset);
    }
}
