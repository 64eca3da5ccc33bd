//! Nonlinear wheel-rail (here wheel-roller) contact: flange contact and creep saturation.
//! Each term is optional; with both off the plant is exactly the linear one (a test).
//!
//! - Flange contact, piecewise linear: no force within the clearance `delta`, beyond it a
//!   restoring force `k_f (|y| - delta)` towards the centre. `y` is the lateral displacement
//!   of the wheelset relative to the roller.
//! - Creep saturation, Shen-Hedrick-Elkins: the linear creep forces of one wheel,
//!   `F = (F_x, F_y)`, are scaled by `eps(beta) = (beta - beta^2/3 + beta^3/27) / beta` for
//!   `beta = |F| / (mu N) < 3`, and by `1 / beta` beyond, so `|F|` never exceeds `mu N` and
//!   `eps -> 1` as `|F| -> 0`. The lateral and longitudinal forces of the linear model are
//!   the same on both wheels up to sign, so one factor scales them all.
//!
//! The rig's end stops ([`super::stops`]) ride along in [`Contact`]: the plant adds them
//! to whichever contact law is on.
//!
//! Pure arithmetic on accelerations: the plant stores the limits already divided by the
//! mass and the yaw inertia.

pub use super::stops::{Stop, Stops};

/// The flange law in acceleration form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flange {
    pub clearance_m: f64,
    /// Contact stiffness over the wheelset mass, k_f / M.
    pub stiffness_per_s2: f64,
}

impl Flange {
    /// Lateral acceleration from the flanges at displacement `y_m`.
    #[inline]
    pub fn acceleration_m_s2(&self, y_m: f64) -> f64 {
        let penetration_m = y_m.abs() - self.clearance_m;
        if penetration_m > 0.0 {
            -self.stiffness_per_s2 * penetration_m * y_m.signum()
        } else {
            0.0
        }
    }
}

/// Creep saturation in acceleration form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CreepSaturation {
    /// The lateral acceleration the two wheels' creep forces give at the friction limit:
    /// 2 mu N / M.
    pub lateral_limit_m_s2: f64,
    /// The yaw acceleration the two wheels' longitudinal creep forces give at the limit:
    /// 2 d0 mu N / J0.
    pub yaw_limit_rad_s2: f64,
}

impl CreepSaturation {
    /// The Shen-Hedrick-Elkins factor for the linear creep accelerations.
    #[inline]
    pub fn factor(&self, lateral_m_s2: f64, yaw_rad_s2: f64) -> f64 {
        let beta =
            (lateral_m_s2 / self.lateral_limit_m_s2).hypot(yaw_rad_s2 / self.yaw_limit_rad_s2);
        if beta < 1e-12 {
            1.0
        } else if beta < 3.0 {
            1.0 - beta / 3.0 + beta * beta / 27.0
        } else {
            1.0 / beta
        }
    }
}

/// The nonlinear terms of the plant: the wheel-roller contact's (flange, creep saturation)
/// and the rig's end stops ([`Stops`]). Every plant a configuration builds has the stops; the
/// contact terms are optional.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    pub flange: Option<Flange>,
    pub saturation: Option<CreepSaturation>,
    pub stops: Option<Stops>,
}

impl Contact {
    /// The paper's linear law alone: no contact terms and no stops (the eigenvalue analysis).
    pub const LINEAR: Self = Self {
        flange: None,
        saturation: None,
        stops: None,
    };

    /// No term at all: the derivative is the linear law everywhere.
    pub fn is_linear(&self) -> bool {
        self.flange.is_none() && self.saturation.is_none() && self.stops.is_none()
    }

    /// Whether the wheel-roller contact is the linear one (stops aside).
    pub fn linear_contact(&self) -> bool {
        self.flange.is_none() && self.saturation.is_none()
    }

    pub fn describe(&self) -> String {
        let contact = match (self.flange, self.saturation) {
            (None, None) => "linear contact",
            (Some(_), None) => "flange contact",
            (None, Some(_)) => "creep saturation",
            (Some(_), Some(_)) => "flange contact and creep saturation",
        };
        match self.stops {
            Some(_) => format!("{contact}, end stops"),
            None => contact.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flange_is_a_dead_zone_then_a_spring() {
        let f = Flange {
            clearance_m: 0.002,
            stiffness_per_s2: 1e4,
        };
        assert_eq!(f.acceleration_m_s2(0.0019), 0.0);
        assert!((f.acceleration_m_s2(0.003) + 10.0).abs() < 1e-12);
        assert!((f.acceleration_m_s2(-0.003) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn saturation_is_one_at_zero_continuous_at_three_and_bounded() {
        let s = CreepSaturation {
            lateral_limit_m_s2: 10.0,
            yaw_limit_rad_s2: 100.0,
        };
        assert_eq!(s.factor(0.0, 0.0), 1.0);
        assert!((s.factor(1e-3, 0.0) - 1.0).abs() < 1e-4);
        let below = s.factor(29.999_999, 0.0) * 29.999_999;
        let above = s.factor(30.000_001, 0.0) * 30.000_001;
        assert!((below - 10.0).abs() < 1e-5 && (above - 10.0).abs() < 1e-5);
        for a in [1.0, 5.0, 20.0, 1e3, 1e6] {
            assert!(s.factor(a, 0.0) * a <= 10.0 + 1e-9, "{a}");
        }
    }
}
