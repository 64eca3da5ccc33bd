//! What a mode is: the wheelset's hunting (lateral and yaw) or the gimbal's roll, from the
//! eigenvector's kinetic energy. An unstable interval is named by the mode that is unstable in
//! it, so the Klingel frequency (a property of the wheelset's kinematic oscillation) is given
//! only where that mode is the wheelset's.

use super::eigen::{SweepSpectrum, eigenvalues, leading_eigenvalue};
use crate::model::rig::Setup;
use crate::model::{Gimbal, LinearPlant, RigModel};
use nalgebra::{Complex, Matrix3};

/// Which body carries the mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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

    /// The key of JSON output: `wheelset` or `gimbal`.
    pub fn key(self) -> &'static str {
        match self {
            Self::Wheelset => "wheelset",
            Self::Gimbal => "gimbal",
        }
    }
}

/// Both bodies, in the order of [`Mode::index`].
pub const MODES: [Mode; 2] = [Mode::Wheelset, Mode::Gimbal];

/// The leading mode at `speed_m_s` and the gimbal's share of its kinetic energy (0..1):
/// `J_xi |xi'|^2 / (M |y'|^2 + J0 |psi'|^2 + J_xi |xi'|^2)` of the eigenvector
/// ([`gimbal_share`]). With the gimbal clamped every mode is the wheelset's.
pub fn leading_mode(model: &RigModel, setup: &Setup, speed_m_s: f64) -> (Mode, f64) {
    let op = model.operating(setup, speed_m_s);
    if op.gimbal == Gimbal::Locked {
        return (Mode::Wheelset, 0.0);
    }
    let lambda = leading_eigenvalue(model, setup, speed_m_s);
    let (damping, stiffness) = model.plant.second_order(speed_m_s, op.rotor_rad_s);
    let share = gimbal_share(&damping, &stiffness, lambda, &inertia(model));
    (Mode::of_share(share), share)
}

/// `[M, J0, J_xi]`: what weighs each coordinate's kinetic energy.
pub fn inertia(model: &RigModel) -> [f64; 3] {
    [
        model.wheelset.mass_kg,
        model.wheelset.yaw_inertia_kg_m2,
        model.gyro.gimbal_total_inertia_kg_m2(),
    ]
}

impl Mode {
    /// The gimbal's above one half of the kinetic energy.
    pub fn of_share(gimbal_share: f64) -> Self {
        if gimbal_share > 0.5 {
            Self::Gimbal
        } else {
            Self::Wheelset
        }
    }

    /// Index in `[wheelset, gimbal]` arrays ([`growth_by_mode`]).
    pub fn index(self) -> usize {
        match self {
            Self::Wheelset => 0,
            Self::Gimbal => 1,
        }
    }
}

/// The largest real part (1/s) of each body's roots, `[wheelset, gimbal]` (-inf where a body
/// has none), at `speed_m_s` and `rotor_rad_s`, from `spectrum`'s warm-started roots: each root
/// is the wheelset's or the gimbal's by [`gimbal_share`] of its mode shape (above one half:
/// the gimbal's). Clamped, every root is the wheelset's.
pub fn growth_by_mode(
    spectrum: &mut SweepSpectrum,
    plant: &LinearPlant,
    gimbal: Gimbal,
    speed_m_s: f64,
    rotor_rad_s: f64,
    inertia: &[f64; 3],
) -> [f64; 2] {
    let (roots, damping, stiffness) = spectrum.roots(plant, gimbal, speed_m_s, rotor_rad_s);
    let mut growth = [f64::NEG_INFINITY; 2];
    for &z in roots {
        let body = match gimbal {
            Gimbal::Locked => Mode::Wheelset,
            Gimbal::Free => Mode::of_share(gimbal_share(&damping, &stiffness, z, inertia)),
        };
        growth[body.index()] = growth[body.index()].max(z.re);
    }
    growth
}

/// One body's leading root at a speed: the largest real part among its roots (1/s, -inf where
/// the body has none) and that root's frequency `|Im lambda| / 2 pi` (Hz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeRoot {
    pub growth_per_s: f64,
    pub frequency_hz: f64,
}

impl ModeRoot {
    const NONE: Self = Self {
        growth_per_s: f64::NEG_INFINITY,
        frequency_hz: 0.0,
    };
}

/// Each body's leading root `[wheelset, gimbal]` at `speed_m_s`, from every eigenvalue of the
/// state matrix (the general solver), each the wheelset's or the gimbal's by
/// [`gimbal_share`] of its mode shape. NaN growth where the spectrum could not be computed.
pub fn roots_by_mode(model: &RigModel, setup: &Setup, speed_m_s: f64) -> [ModeRoot; 2] {
    let op = model.operating(setup, speed_m_s);
    let values = eigenvalues(model, setup, speed_m_s);
    if values.iter().any(|z| !z.re.is_finite()) {
        let nan = ModeRoot {
            growth_per_s: f64::NAN,
            frequency_hz: f64::NAN,
        };
        return [nan; 2];
    }
    let (damping, stiffness) = model.plant.second_order(speed_m_s, op.rotor_rad_s);
    let inertia = inertia(model);
    let mut found = [ModeRoot::NONE; 2];
    for z in values {
        let body = match op.gimbal {
            Gimbal::Locked => Mode::Wheelset,
            Gimbal::Free => Mode::of_share(gimbal_share(&damping, &stiffness, z, &inertia)),
        };
        let slot = &mut found[body.index()];
        if z.re > slot.growth_per_s {
            *slot = ModeRoot {
                growth_per_s: z.re,
                frequency_hz: z.im.abs() / std::f64::consts::TAU,
            };
        }
    }
    found
}

/// The gimbal's share of the kinetic energy of the mode `lambda` of `q'' = -D q' - S q`:
/// `J_xi |q_xi|^2 / (M |q_y|^2 + J0 |q_psi|^2 + J_xi |q_xi|^2)` for the mode shape `q`, the
/// null vector of `lambda^2 I + lambda D + S` (the rates are `lambda q`: the factor cancels).
/// `inertia` is `[M, J0, J_xi]`.
pub fn gimbal_share(
    damping: &Matrix3<f64>,
    stiffness: &Matrix3<f64>,
    lambda: Complex<f64>,
    inertia: &[f64; 3],
) -> f64 {
    let p = |i: usize, j: usize| {
        let delta = if i == j { 1.0 } else { 0.0 };
        lambda * lambda * delta + lambda * damping[(i, j)] + stiffness[(i, j)]
    };
    let row = |i: usize| [p(i, 0), p(i, 1), p(i, 2)];
    let cross = |a: [Complex<f64>; 3], b: [Complex<f64>; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    // The null vector of a singular 3x3 matrix: the largest cross product of two of its rows.
    let norm = |v: &[Complex<f64>; 3]| v.iter().map(|c| c.norm_sqr()).sum::<f64>();
    let q = [
        cross(row(0), row(1)),
        cross(row(0), row(2)),
        cross(row(1), row(2)),
    ]
    .into_iter()
    .max_by(|a, b| norm(a).total_cmp(&norm(b)))
    .expect("three candidates");
    let energy = [
        inertia[0] * q[0].norm_sqr(),
        inertia[1] * q[1].norm_sqr(),
        inertia[2] * q[2].norm_sqr(),
    ];
    let total = energy[0] + energy[1] + energy[2];
    if total > 0.0 { energy[2] / total } else { 0.0 }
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
