//! The rig's mechanical end stops: the ball slide's lateral travel, the yaw stop and the
//! gimbal's roll stop (docs/model.md, "End stops and the envelope").
//!
//! Each stop is a stiff, damped buffer (a penalty contact): no force within `position`, beyond
//! it a one-sided push back towards the centre, `k (|q| - q_s) + c q' sign(q)`, never a pull.
//! A compliant contact rather than an impact law (a velocity reset at the instant of contact)
//! because the plant runs on a fixed step in a real-time loop: an impact law needs the contact
//! instant (event location, a step of variable length), a buffer needs only more substeps,
//! which the substep rule counts from the buffer's stiffness ([`crate::analysis::substeps`]).
//! The buffer's travel ends at `limit`, the rig's frame: the edge of the envelope the plant
//! guard watches ([`crate::rig::guard`]).
//!
//! Pure arithmetic in acceleration form: stiffness and damping are per unit of the axis'
//! inertia.

/// One axis' stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    /// Where the buffer touches, from the centre (m or rad).
    pub position: f64,
    /// Where the buffer's travel ends, the frame: the envelope's edge (m or rad).
    pub limit: f64,
    /// Buffer stiffness over the axis' inertia, 1/s^2.
    pub stiffness_per_s2: f64,
    /// Buffer damping over the axis' inertia, 1/s.
    pub damping_per_s: f64,
}

impl Stop {
    /// A buffer at `position` that rings at `frequency_hz` with `damping_ratio` on whatever
    /// inertia it stops, its travel ending `travel` (a fraction of `position`) beyond it.
    pub fn buffer(position: f64, travel: f64, frequency_hz: f64, damping_ratio: f64) -> Self {
        let omega_rad_s = std::f64::consts::TAU * frequency_hz;
        Self {
            position,
            limit: position * (1.0 + travel),
            stiffness_per_s2: omega_rad_s * omega_rad_s,
            damping_per_s: 2.0 * damping_ratio * omega_rad_s,
        }
    }

    /// The stop's acceleration at displacement `q` and rate `q_dot`.
    #[inline(always)]
    pub fn acceleration(&self, q: f64, q_dot: f64) -> f64 {
        let penetration = q.abs() - self.position;
        if penetration <= 0.0 {
            return 0.0;
        }
        let outward = q.signum();
        let push = self.stiffness_per_s2 * penetration + self.damping_per_s * q_dot * outward;
        if push > 0.0 { -outward * push } else { 0.0 }
    }

    /// Whether `q` lies within the envelope (finite and inside the frame).
    #[inline]
    pub fn contains(&self, q: f64) -> bool {
        q.abs() <= self.limit
    }
}

/// The three stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stops {
    /// Lateral y, m.
    pub lateral: Stop,
    /// Yaw psi, rad.
    pub yaw: Stop,
    /// Gimbal roll xi, rad (acts only while the gimbal is free).
    pub gimbal: Stop,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_buffer_pushes_back_never_pulls() {
        let s = Stop::buffer(0.004, 0.25, 100.0, 0.2);
        assert_eq!(s.acceleration(0.0039, 10.0), 0.0);
        let k = s.stiffness_per_s2;
        assert!((s.acceleration(0.0041, 0.0) + k * 1e-4).abs() < 1e-6 * k);
        assert!((s.acceleration(-0.0041, 0.0) - k * 1e-4).abs() < 1e-6 * k);
        // Leaving fast, the damper would pull: the buffer lets go instead.
        assert_eq!(s.acceleration(0.0041, -10.0), 0.0);
        assert!((s.limit - 0.005).abs() < 1e-15);
        assert!(s.contains(-0.005) && !s.contains(0.0051) && !s.contains(f64::NAN));
    }
}
