//! The rig as the analysis and the daemon see it: SI parameters, the chosen coefficient set,
//! the plant built from them, and how the rotor is driven.

use super::coefficients::{CoefficientSet, Coefficients};
use super::params::{GyroParams, WheelsetParams};
use super::plant::{Gimbal, LinearPlant, Operating};

/// How the gyroscope's rotor turns: the one rotor type of the code base (the config's
/// `gimbal.rotor`, the commands of every transport, the analysis). The clamp is independent
/// of it: a clamped gimbal's rotor still turns as its mode says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rotor {
    /// Driven by the axle through the ball-shaped gear: Omega = n v / r0, n the rig's gear
    /// ratio ([`Setup::gear_ratio`]; the paper's design).
    Passive,
    /// Driven by its own motor at a fixed speed (the group's earlier, active design).
    Driven { rotor_rad_s: f64 },
}

impl Rotor {
    pub fn is_driven(&self) -> bool {
        matches!(self, Self::Driven { .. })
    }
}

/// The gear ratio of `config/rig.toml` (an assumption: the paper does not print it), for
/// setups built without a config.
pub const DEFAULT_GEAR_RATIO: f64 = 6.0;

/// A gimbal state, a rotor mode and the gear ratio: what fixes the operating point at each
/// speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    pub gimbal: Gimbal,
    pub rotor: Rotor,
    /// Rotor speed over axle speed when the rotor is passive.
    pub gear_ratio: f64,
}

impl Setup {
    /// Gimbal clamped, rotor passive at the default ratio (a clamped gimbal's dynamics do not
    /// depend on the rotor).
    pub const LOCKED: Self = Self {
        gimbal: Gimbal::Locked,
        rotor: Rotor::Passive,
        gear_ratio: DEFAULT_GEAR_RATIO,
    };

    /// Gimbal free, rotor driven by the axle at `gear_ratio`.
    pub fn passive(gear_ratio: f64) -> Self {
        Self {
            gimbal: Gimbal::Free,
            rotor: Rotor::Passive,
            gear_ratio,
        }
    }

    /// Gimbal free, rotor driven by its own motor at `rotor_rad_s` (the default gear ratio if
    /// it is switched to passive later).
    pub fn driven(rotor_rad_s: f64) -> Self {
        Self {
            gimbal: Gimbal::Free,
            rotor: Rotor::Driven { rotor_rad_s },
            gear_ratio: DEFAULT_GEAR_RATIO,
        }
    }

    /// The same setup with the gimbal clamped or free; the rotor is untouched.
    pub fn with_gimbal(self, gimbal: Gimbal) -> Self {
        Self { gimbal, ..self }
    }

    /// The rotor's speed at running speed `speed_m_s`.
    pub fn rotor_rad_s(&self, speed_m_s: f64, rolling_radius_m: f64) -> f64 {
        match self.rotor {
            Rotor::Passive => self.gear_ratio * speed_m_s / rolling_radius_m,
            Rotor::Driven { rotor_rad_s } => rotor_rad_s,
        }
    }

    /// The gear ratio when it decides the rotor's speed (passive rotor, gimbal free).
    pub fn passive_gear_ratio(&self) -> Option<f64> {
        (self.gimbal == Gimbal::Free && self.rotor == Rotor::Passive).then_some(self.gear_ratio)
    }

    pub fn describe(&self) -> String {
        match (self.gimbal, self.rotor) {
            (Gimbal::Locked, _) => "gimbal locked".to_string(),
            (Gimbal::Free, Rotor::Passive) => {
                format!("gimbal free, passive rotor, gear ratio {}", self.gear_ratio)
            }
            (Gimbal::Free, Rotor::Driven { rotor_rad_s }) => {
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
            rotor_rad_s: setup.rotor_rad_s(speed_m_s, self.wheelset.rolling_radius_m),
            gimbal: setup.gimbal,
            lateral_excitation_m_s2: 0.0,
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
