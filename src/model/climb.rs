//! Flange climb: the lateral flange force Y against the wheel load Q, and Nadal's limit.
//!
//! On the flanging wheel the flange spring pushes back with `Y = k_f (|y| - delta)`; the model
//! carries no vertical dynamics, so `Q` is the static wheel load (`contact.wheel-load-n`): it
//! neglects the load transfer between the wheels and the vertical part of the flange's own
//! normal force (both would raise Q on the flanging wheel). Nadal's criterion says a wheel
//! may climb its flange when
//!
//! ```text
//! Y / Q > (tan delta_f - mu) / (1 + mu tan delta_f)
//! ```
//!
//! for a flange angle `delta_f` and a friction coefficient `mu` at the flange. Pure
//! arithmetic.

/// Y/Q of one flange contact and its Nadal limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlangeClimb {
    pub clearance_m: f64,
    pub stiffness_n_m: f64,
    pub wheel_load_n: f64,
    /// Nadal's Y/Q limit.
    pub nadal_limit: f64,
}

/// Nadal's limit for a flange angle (rad) and friction coefficient.
pub fn nadal_limit(flange_angle_rad: f64, friction_coefficient: f64) -> f64 {
    let t = flange_angle_rad.tan();
    (t - friction_coefficient) / (1.0 + friction_coefficient * t)
}

impl FlangeClimb {
    /// The lateral flange force at displacement `y_m`, N (0 within the clearance).
    #[inline]
    pub fn lateral_force_n(&self, y_m: f64) -> f64 {
        (y_m.abs() - self.clearance_m).max(0.0) * self.stiffness_n_m
    }

    /// Y / Q at displacement `y_m`.
    #[inline]
    pub fn y_over_q(&self, y_m: f64) -> f64 {
        self.lateral_force_n(y_m) / self.wheel_load_n
    }
}

/// What a run's flange contacts did: the peak Y/Q and the times it rose over the limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ClimbWatch {
    pub peak_y_over_q: f64,
    /// Rises of Y/Q over Nadal's limit ("flange-climb risk" events).
    pub events: u64,
    /// Over the limit now.
    pub over: bool,
}

impl ClimbWatch {
    /// One tick's Y/Q against `limit`.
    #[inline]
    pub fn observe(&mut self, y_over_q: f64, limit: f64) {
        self.peak_y_over_q = self.peak_y_over_q.max(y_over_q);
        // Only a flange in contact can climb (a limit at or below 0 is refused by the config).
        let over = y_over_q > 0.0 && y_over_q > limit;
        if over && !self.over {
            self.events += 1;
        }
        self.over = over;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_penetration_gives_its_spring_force_over_the_wheel_load() {
        let c = FlangeClimb {
            clearance_m: 0.002,
            stiffness_n_m: 2.0e5,
            wheel_load_n: 83.385,
            nadal_limit: nadal_limit(70f64.to_radians(), 0.3),
        };
        // 0.5 mm into the flange: 100 N against 83.385 N.
        assert!((c.lateral_force_n(-0.0025) - 100.0).abs() < 1e-9);
        assert!((c.y_over_q(0.0025) - 100.0 / 83.385).abs() < 1e-12);
        assert_eq!(c.y_over_q(0.0019), 0.0);
        // Nadal, textbook form: (tan d - mu) / (1 + mu tan d) at 70 deg and 0.3.
        let t = (70.0 * std::f64::consts::PI / 180.0).tan();
        assert!((c.nadal_limit - (t - 0.3) / (1.0 + 0.3 * t)).abs() < 1e-15);
        assert!((c.nadal_limit - 1.3417).abs() < 1e-4);
        let mut w = ClimbWatch::default();
        for y in [0.0, 0.0026, 0.0027, 0.0, 0.0028, 0.0] {
            w.observe(c.y_over_q(y), c.nadal_limit);
        }
        assert_eq!(w.events, 2);
        assert!((w.peak_y_over_q - c.y_over_q(0.0028)).abs() < 1e-15);
    }
}
