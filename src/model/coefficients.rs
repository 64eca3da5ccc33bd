//! The dimensionless coefficients of the paper's eqs. (4)-(7), in two sets.
//!
//! `physical` derives them from the SI table (docs/model.md); `paper` is eq. (7) exactly as printed.
//! Both feed the same plant: the coefficient set is the only thing that differs.

use super::params::{GyroParams, WheelsetParams};
use serde::{Deserialize, Serialize};

/// Which coefficients drive the model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum CoefficientSet {
    /// Derived from the SI table, with the corrections of docs/model.md.
    #[default]
    Physical,
    /// Eq. (7) as printed.
    Paper,
}

impl CoefficientSet {
    pub fn name(self) -> &'static str {
        match self {
            Self::Physical => "physical",
            Self::Paper => "paper",
        }
    }
}

/// Coefficients of eqs. (4)-(6): lengths scaled by d0, time by 1/omega_psi.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    pub d_c11: f64,
    pub k_c11: f64,
    pub k_c12: f64,
    pub k_c21: f64,
    pub d_c22: f64,
    pub d_c23: f64,
    pub d_c32: f64,
    pub d_c33: f64,
    pub k_c33: f64,
}

impl Coefficients {
    /// Eq. (7) as printed in the paper.
    pub const PRINTED: Self = Self {
        d_c11: 29.034,
        k_c11: 0.00292,
        k_c12: 29.034,
        k_c21: 1.4094,
        d_c22: 23.505,
        d_c23: 0.00056,
        d_c32: 0.00032,
        d_c33: 0.00813,
        k_c33: 0.11111,
    };

    /// The printed names, in the order the paper lists them.
    pub const NAMES: [&'static str; 9] = [
        "d_c11", "k_c11", "k_c12", "k_c21", "d_c22", "d_c23", "d_c32", "d_c33", "k_c33",
    ];

    /// Derives every coefficient from the SI table (docs/model.md, "Equations (SI)").
    pub fn derive(w: &WheelsetParams, g: &GyroParams) -> Self {
        let d0 = w.half_spacing_m();
        let omega2 = w.yaw_frequency_rad_s.powi(2);
        let lateral_creep = 2.0 * w.creep_lateral_n / (w.mass_kg * d0 * omega2);
        Self {
            d_c11: lateral_creep,
            k_c11: w.lateral_stiffness_n_m() / (w.mass_kg * omega2),
            k_c12: lateral_creep,
            k_c21: 2.0 * w.creep_longitudinal_n * d0 * d0 * w.conicity
                / (w.rolling_radius_m * omega2 * w.yaw_inertia_kg_m2),
            d_c22: 2.0 * w.creep_longitudinal_n * d0 / (omega2 * w.yaw_inertia_kg_m2),
            d_c23: g.rotor_spin_inertia_kg_m2 / w.yaw_inertia_kg_m2,
            d_c32: g.rotor_spin_inertia_kg_m2 / g.gimbal_total_inertia_kg_m2(),
            d_c33: g.gimbal_damping_coefficient,
            k_c33: (g.gimbal_frequency_rad_s / w.yaw_frequency_rad_s).powi(2),
        }
    }

    /// The coefficients of a set.
    pub fn of(set: CoefficientSet, w: &WheelsetParams, g: &GyroParams) -> Self {
        match set {
            CoefficientSet::Physical => Self::derive(w, g),
            CoefficientSet::Paper => Self::PRINTED,
        }
    }

    /// The values in the order of [`Self::NAMES`].
    pub fn values(&self) -> [f64; 9] {
        [
            self.d_c11, self.k_c11, self.k_c12, self.k_c21, self.d_c22, self.d_c23, self.d_c32,
            self.d_c33, self.k_c33,
        ]
    }
}
