//! The rig as the analysis and the daemon see it: SI parameters, the chosen coefficient set,
//! the plant built from them, and how the rotor is driven.

use super::coefficients::{CoefficientSet, Coefficients};
use super::params::{GyroParams, WheelsetParams};
use super::plant::{Gimbal, LinearPlant, Operating};

/// How the gyroscope's rotor turns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RotorDrive {
    /// Driven by the axle through the ball-shaped gear: Omega = n v / r0 (the paper's design).
    Passive { gear_ratio: f64 },
    /// Driven by its own motor at a fixed speed (the group's earlier, active design).
    Driven { rotor_rad_s: f64 },
}

impl RotorDrive {
    pub fn rotor_rad_s(&self, speed_m_s: f64, rolling_radius_m: f64) -> f64 {
        match *self {
            Self::Passive { gear_ratio } => gear_ratio * speed_m_s / rolling_radius_m,
            Self::Driven { rotor_rad_s } => rotor_rad_s,
        }
    }
}

/// A gimbal state and a rotor drive: what fixes the operating point at each speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    pub gimbal: Gimbal,
    pub rotor: RotorDrive,
}

impl Setup {
    pub const LOCKED: Self = Self {
        gimbal: Gimbal::Locked,
        rotor: RotorDrive::Driven { rotor_rad_s: 0.0 },
    };

    /// Gimbal free, rotor driven by the axle at `gear_ratio`.
    pub fn passive(gear_ratio: f64) -> Self {
        Self {
            gimbal: Gimbal::Free,
            rotor: RotorDrive::Passive { gear_ratio },
        }
    }

    /// Gimbal free, rotor driven by its own motor at `rotor_rad_s`.
    pub fn driven(rotor_rad_s: f64) -> Self {
        Self {
            gimbal: Gimbal::Free,
            rotor: RotorDrive::Driven { rotor_rad_s },
        }
    }

    pub fn describe(&self) -> String {
        match (self.gimbal, self.rotor) {
            (Gimbal::Locked, _) => "gimbal locked".to_string(),
            (Gimbal::Free, RotorDrive::Passive { gear_ratio }) => {
                format!("gimbal free, passive rotor, gear ratio {gear_ratio}")
            }
            (Gimbal::Free, RotorDrive::Driven { rotor_rad_s }) => {
                format!("gimbal free, rotor driven at {rotor_rad_s} rad/s")
            }
        }
    }
}

/// The creep regularisation speed of the default configuration (docs/model.md, "Low speed").
pub const DEFAULT_REGULARISATION_SPEED_M_S: f64 = 0.1;

/// Everything the physics needs, built once from the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigModel {
    pub wheelset: WheelsetParams,
    pub gyro: GyroParams,
    pub set: CoefficientSet,
    pub coefficients: Coefficients,
    pub plant: LinearPlant,
}

impl RigModel {
    pub fn new(
        wheelset: WheelsetParams,
        gyro: GyroParams,
        set: CoefficientSet,
        regularisation_speed_m_s: f64,
    ) -> Self {
        let coefficients = Coefficients::of(set, &wheelset, &gyro);
        let plant = LinearPlant::new(
            &coefficients,
            wheelset.half_spacing_m(),
            wheelset.yaw_frequency_rad_s,
            regularisation_speed_m_s,
        );
        Self {
            wheelset,
            gyro,
            set,
            coefficients,
            plant,
        }
    }

    /// The same rig with another effective conicity: coefficients and plant rebuilt (plain
    /// arithmetic, no allocation), the contact terms kept.
    pub fn with_conicity(&self, conicity: f64) -> Self {
        let mut wheelset = self.wheelset;
        wheelset.conicity = conicity;
        let mut model = Self::new(
            wheelset,
            self.gyro,
            self.set,
            self.plant.regularisation_speed_m_s(),
        );
        model.plant = model.plant.with_contact(self.plant.contact());
        model
    }

    /// The operating point of `setup` at running speed `speed_m_s`.
    pub fn operating(&self, setup: &Setup, speed_m_s: f64) -> Operating {
        Operating {
            speed_m_s,
            rotor_rad_s: setup
                .rotor
                .rotor_rad_s(speed_m_s, self.wheelset.rolling_radius_m),
            gimbal: setup.gimbal,
        }
    }

    /// Klingel's kinematic wavelength S1 = 2 pi sqrt(d0 r0 / gamma_e), eq. (8), d0 the half spacing.
    pub fn kinematic_wavelength_m(&self) -> f64 {
        let w = &self.wheelset;
        2.0 * std::f64::consts::PI * (w.half_spacing_m() * w.rolling_radius_m / w.conicity).sqrt()
    }
}

impl Default for RigModel {
    /// The paper's rig with the physical coefficient set: what `config/rig.toml` describes.
    fn default() -> Self {
        Self::new(
            WheelsetParams::default(),
            GyroParams::default(),
            CoefficientSet::Physical,
            DEFAULT_REGULARISATION_SPEED_M_S,
        )
    }
}
