//! Range checks with the key path and the rule in every error.

use super::schema::RigConfig;

pub struct Violation {
    pub key: String,
    pub value: f64,
    pub rule: String,
}

enum Rule {
    Positive,
    NonNegative,
    Finite,
}

fn check_one(key: &str, value: f64, rule: &Rule) -> Result<(), Violation> {
    let (ok, text) = match rule {
        Rule::Positive => (
            value.is_finite() && value > 0.0,
            "must be a finite number greater than 0",
        ),
        Rule::NonNegative => (
            value.is_finite() && value >= 0.0,
            "must be a finite number of at least 0",
        ),
        Rule::Finite => (value.is_finite(), "must be a finite number"),
    };
    if ok {
        Ok(())
    } else {
        Err(Violation {
            key: key.to_string(),
            value,
            rule: text.to_string(),
        })
    }
}

/// Every numeric key with its rule; the first violation is reported.
pub fn check(c: &RigConfig) -> Result<(), Violation> {
    use Rule::*;
    let w = &c.wheelset;
    let g = &c.gyro;
    let r = &c.realtime;
    let n = &c.can;
    let checks: &[(&str, f64, Rule)] = &[
        (
            "model.creep-regularisation-speed-m-s",
            c.model.creep_regularisation_speed_m_s,
            Positive,
        ),
        ("wheelset.mass-kg", w.mass_kg, Positive),
        ("wheelset.conicity", w.conicity, Positive),
        ("wheelset.contact-spacing-m", w.contact_spacing_m, Positive),
        ("wheelset.rolling-radius-m", w.rolling_radius_m, Positive),
        ("wheelset.spring-length-m", w.spring_length_m, Positive),
        (
            "wheelset.spring-natural-length-m",
            w.spring_natural_length_m,
            Positive,
        ),
        (
            "wheelset.suspension-stiffness-n-m",
            w.suspension_stiffness_n_m,
            NonNegative,
        ),
        (
            "wheelset.creep-longitudinal-n",
            w.creep_longitudinal_n,
            Positive,
        ),
        ("wheelset.creep-lateral-n", w.creep_lateral_n, Positive),
        (
            "wheelset.lateral-frequency-rad-s",
            w.lateral_frequency_rad_s,
            Positive,
        ),
        (
            "wheelset.yaw-frequency-rad-s",
            w.yaw_frequency_rad_s,
            Positive,
        ),
        ("wheelset.yaw-inertia-kg-m2", w.yaw_inertia_kg_m2, Positive),
        (
            "gyro.rotor-transverse-inertia-kg-m2",
            g.rotor_transverse_inertia_kg_m2,
            NonNegative,
        ),
        (
            "gyro.rotor-spin-inertia-kg-m2",
            g.rotor_spin_inertia_kg_m2,
            NonNegative,
        ),
        (
            "gyro.gimbal-inertia-kg-m2",
            g.gimbal_inertia_kg_m2,
            Positive,
        ),
        (
            "gyro.gimbal-frequency-rad-s",
            g.gimbal_frequency_rad_s,
            Positive,
        ),
        (
            "gyro.gimbal-damping-coefficient",
            g.gimbal_damping_coefficient,
            NonNegative,
        ),
        ("gimbal.gear-ratio", c.gimbal.gear_ratio, Finite),
        (
            "gimbal.rotor-speed-rad-s",
            c.gimbal.rotor_speed_rad_s,
            Finite,
        ),
        ("roller.radius-m", c.roller.radius_m, Positive),
        (
            "roller.encoder-pulses-per-rev",
            f64::from(c.roller.encoder_pulses_per_rev),
            Positive,
        ),
        ("roller.max-speed-m-s", c.roller.max_speed_m_s, Positive),
        ("laser.range-m", c.laser.range_m, Positive),
        ("laser.resolution-m", c.laser.resolution_m, Positive),
        ("laser.noise-sigma-m", c.laser.noise_sigma_m, NonNegative),
        ("realtime.rate-hz", r.rate_hz, Positive),
        (
            "realtime.priority (1 to 99)",
            if (1..=99).contains(&r.priority) {
                1.0
            } else {
                -1.0
            },
            Positive,
        ),
        (
            "realtime.max-catch-up-steps",
            f64::from(r.max_catch_up_steps),
            Positive,
        ),
        (
            "roller.motor-time-constant-s",
            c.roller.motor_time_constant_s,
            NonNegative,
        ),
        (
            "roller.max-acceleration-m-s2",
            c.roller.max_acceleration_m_s2,
            Positive,
        ),
        ("can.encoder-rate-hz", n.encoder_rate_hz, Positive),
        ("can.laser-rate-hz", n.laser_rate_hz, Positive),
        ("can.gimbal-rate-hz", n.gimbal_rate_hz, Positive),
        ("can.status-rate-hz", n.status_rate_hz, Positive),
        ("can.tx-queue-frames", n.tx_queue_frames as f64, Positive),
        (
            "iceoryx2.subscriber-buffer",
            c.iceoryx2.subscriber_buffer as f64,
            Positive,
        ),
        (
            "analysis.search-min-speed-m-s",
            c.analysis.search_min_speed_m_s,
            Positive,
        ),
        (
            "analysis.search-max-speed-m-s",
            c.analysis.search_max_speed_m_s,
            Positive,
        ),
        (
            "analysis.search-points",
            c.analysis.search_points as f64,
            Positive,
        ),
        (
            "contact.flange-clearance-m",
            c.contact.flange_clearance_m,
            Positive,
        ),
        (
            "contact.flange-stiffness-n-m",
            c.contact.flange_stiffness_n_m,
            Positive,
        ),
        (
            "contact.friction-coefficient",
            c.contact.friction_coefficient,
            Positive,
        ),
        ("contact.wheel-load-n", c.contact.wheel_load_n, Positive),
        // l > l0: the springs are in tension in equilibrium, so the lateral stiffness is positive.
        (
            "wheelset.spring-length-m (minus spring-natural-length-m)",
            w.spring_length_m - w.spring_natural_length_m,
            Positive,
        ),
        (
            "analysis.search-max-speed-m-s (minus search-min-speed-m-s)",
            c.analysis.search_max_speed_m_s - c.analysis.search_min_speed_m_s,
            Positive,
        ),
    ];
    checks
        .iter()
        .try_for_each(|(key, value, rule)| check_one(key, *value, rule))
}
