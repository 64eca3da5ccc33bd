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
    /// 1 / the lateral acceleration the two wheels' creep forces give at the friction limit,
    /// 2 mu N / M (stored inverted: the factor multiplies, once per RK4 stage).
    per_lateral_limit_s2_m: f64,
    /// 1 / the yaw acceleration the two wheels' longitudinal creep forces give at the limit,
    /// 2 d0 mu N / J0.
    per_yaw_limit_s2_rad: f64,
}

impl CreepSaturation {
    /// The limits `2 mu N / M` (m/s^2) and `2 d0 mu N / J0` (rad/s^2).
    pub fn new(lateral_limit_m_s2: f64, yaw_limit_rad_s2: f64) -> Self {
        Self {
            per_lateral_limit_s2_m: 1.0 / lateral_limit_m_s2,
            per_yaw_limit_s2_rad: 1.0 / yaw_limit_rad_s2,
        }
    }

    /// The Shen-Hedrick-Elkins factor for the linear creep accelerations (1 at zero creep:
    /// the polynomial's own value there).
    #[inline(always)]
    pub fn factor(&self, lateral_m_s2: f64, yaw_rad_s2: f64) -> f64 {
        let a = lateral_m_s2 * self.per_lateral_limit_s2_m;
        let b = yaw_rad_s2 * self.per_yaw_limit_s2_rad;
        let beta2 = a * a + b * b;
        if beta2 < 9.0 {
            1.0 - beta2.sqrt() * (1.0 / 3.0) + beta2 * (1.0 / 27.0)
        } else {
            1.0 / beta2.sqrt()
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
        let s = CreepSaturation::new(10.0, 100.0);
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
