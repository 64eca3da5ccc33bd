//! Range checks with the key path, the range and its unit in every error. Every numeric key has
//! a physically plausible range: wide enough for a full-size wheelset as well as the paper's
//! scale rig, narrow enough that no finite value (1e308, 1e-320) can make a plan, a search or a
//! run explode. Relations between keys (l > l0, min < max) are checked after the ranges.

use super::schema::RigConfig;
use crate::model::Rotor;

pub struct Violation {
    pub key: String,
    /// The offending value as the file has it (a number, or a quoted string).
    pub value: String,
    pub rule: String,
}

/// A closed range `[lo, hi]` in `unit`.
struct Range {
    lo: f64,
    hi: f64,
    unit: &'static str,
}

const fn range(lo: f64, hi: f64, unit: &'static str) -> Range {
    Range { lo, hi, unit }
}

fn check_one(key: &str, value: f64, r: &Range) -> Result<(), Violation> {
    // NaN fails both comparisons.
    if value >= r.lo && value <= r.hi {
        return Ok(());
    }
    let unit = if r.unit.is_empty() {
        String::new()
    } else {
        format!(" {}", r.unit)
    };
    Err(Violation {
        key: key.to_string(),
        value: value.to_string(),
        rule: format!("must lie in [{}, {}]{unit}", r.lo, r.hi),
    })
}

/// Every numeric key with its range, and the uncertainty study's distributions; the first
/// violation is reported.
pub fn check(c: &RigConfig) -> Result<(), Violation> {
    check_values(c)?;
    uncertainty(c)?;
    identify(c)
}

/// The measuring chain's own parameters `[[identify.parameter]]` may fit besides the config's
/// variable keys, and the value a fit starts from.
pub const SENSOR_PARAMETERS: [(&str, f64); 2] =
    [("sensor.laser-bias-m", 0.0), ("sensor.laser-gain", 1.0)];

/// A fit's factor on both creep coefficients (`wheelset.creep-longitudinal-n` and
/// `-lateral-n` of the config times it): the creep law's scale, whose ratio the paper's
/// table fixes. Starts at 1.
pub const CREEP_SCALE: &str = "fit.creep-scale";
const CREEP_KEYS: [&str; 2] = ["wheelset.creep-longitudinal-n", "wheelset.creep-lateral-n"];

/// What `key` is to a fit: its value in `c` (a fit's own parameter's start), or why a fit
/// cannot vary it.
pub fn fitted_start(c: &RigConfig, key: &str) -> Result<f64, String> {
    use super::parameters;
    if let Some(p) = parameters::find(key) {
        return Ok((p.get)(c));
    }
    if let Some((_, v)) = SENSOR_PARAMETERS.iter().find(|(k, _)| *k == key) {
        return Ok(*v);
    }
    if key == CREEP_SCALE {
        return Ok(1.0);
    }
    super::keys::numeric(c, key).map_err(|e| {
        format!("{e}; a fit varies a real-valued config key, sensor.laser-bias-m, sensor.laser-gain or {CREEP_SCALE}")
    })
}

/// `c` with the fitted parameter `key` at `v` (the measuring chain's keys leave it as is).
pub fn with_fitted(c: &RigConfig, key: &str, v: f64) -> Result<RigConfig, String> {
    use super::parameters;
    let mut moved = c.clone();
    if let Some(p) = parameters::find(key) {
        *(p.slot)(&mut moved) = v;
    } else if key == CREEP_SCALE {
        moved.wheelset.creep_longitudinal_n *= v;
        moved.wheelset.creep_lateral_n *= v;
    } else if !SENSOR_PARAMETERS.iter().any(|(k, _)| *k == key) {
        moved = super::keys::with_numeric(c, key, v)?;
    }
    Ok(moved)
}

/// `[identify]`: a sane number of starts; each parameter a variable key or a sensor one,
/// once, with finite, ordered bounds (positive ones for a log scale or a gain). Errors name
/// `identify.parameter[i].<field>`. Whether the bounds hold the config's values is
/// [`identify_bounds`]'s.
pub fn identify(c: &RigConfig) -> Result<(), Violation> {
    use super::schema::Scale;
    let starts = c.identify.starts;
    if !(1..=64).contains(&starts) {
        return Err(Violation {
            key: "identify.starts".into(),
            value: starts.to_string(),
            rule: "must lie in [1, 64]".into(),
        });
    }
    for (i, p) in c.identify.parameter.iter().enumerate() {
        let fail = |name: &str, value: String, rule: String| Violation {
            key: format!("identify.parameter[{i}].{name}"),
            value,
            rule,
        };
        if let Err(e) = fitted_start(c, &p.key) {
            return Err(fail("key", format!("{:?}", p.key), e));
        }
        if p.key == CREEP_SCALE
            && let Some(k) = CREEP_KEYS
                .iter()
                .find(|k| c.identify.parameter.iter().any(|q| q.key == **k))
        {
            return Err(fail(
                "key",
                format!("{:?}", p.key),
                format!("scales {k}, which is fitted too: fit one or the other"),
            ));
        }
        if c.identify.parameter[..i].iter().any(|q| q.key == p.key) {
            return Err(fail("key", format!("{:?}", p.key), "fitted twice".into()));
        }
        for (name, v) in [("from", p.from), ("to", p.to)] {
            if !v.is_finite() || v.abs() > 1e12 {
                return Err(fail(
                    name,
                    v.to_string(),
                    "must be finite (|x| <= 1e12)".into(),
                ));
            }
        }
        if p.from >= p.to {
            return Err(fail(
                "to",
                p.to.to_string(),
                format!("must exceed from = {}", p.from),
            ));
        }
        if p.scale == Scale::Log && p.from <= 0.0 {
            return Err(fail(
                "from",
                p.from.to_string(),
                "must be above 0 for scale = \"log\"".into(),
            ));
        }
        if p.key == "sensor.laser-gain" && p.from <= 0.0 {
            return Err(fail(
                "from",
                p.from.to_string(),
                "a gain must stay above 0".into(),
            ));
        }
    }
    Ok(())
}

/// Every numeric key with its range and the rules between keys (what a drawn sample of a
/// study must pass; its distributions are the validated file's).
pub fn check_values(c: &RigConfig) -> Result<(), Violation> {
    let w = &c.wheelset;
    let g = &c.gyro;
    let r = &c.realtime;
    let n = &c.can;
    let a = &c.analysis;
    let k = &c.contact;
    let driven_rad_s = match c.gimbal.rotor {
        Rotor::Driven { rotor_rad_s } => rotor_rad_s,
        Rotor::Passive => 0.0,
    };
    let checks: &[(&str, f64, Range)] = &[
        (
            "model.creep-regularisation-speed-m-s",
            c.model.creep_regularisation_speed_m_s,
            range(1e-3, 1.0, "m/s"),
        ),
        ("wheelset.mass-kg", w.mass_kg, range(0.1, 1e4, "kg")),
        ("wheelset.conicity", w.conicity, range(1e-3, 1.0, "")),
        (
            "wheelset.contact-spacing-m",
            w.contact_spacing_m,
            range(0.01, 3.0, "m"),
        ),
        (
            "wheelset.rolling-radius-m",
            w.rolling_radius_m,
            range(5e-3, 1.5, "m"),
        ),
        (
            "wheelset.spring-length-m",
            w.spring_length_m,
            range(1e-3, 10.0, "m"),
        ),
        (
            "wheelset.spring-natural-length-m",
            w.spring_natural_length_m,
            range(1e-4, 10.0, "m"),
        ),
        (
            "wheelset.suspension-stiffness-n-m",
            w.suspension_stiffness_n_m,
            range(0.0, 1e8, "N/m"),
        ),
        (
            "wheelset.creep-longitudinal-n",
            w.creep_longitudinal_n,
            range(1.0, 1e9, "N"),
        ),
        (
            "wheelset.creep-lateral-n",
            w.creep_lateral_n,
            range(1.0, 1e9, "N"),
        ),
        (
            "wheelset.lateral-frequency-rad-s",
            w.lateral_frequency_rad_s,
            range(0.01, 1e3, "rad/s"),
        ),
        (
            "wheelset.yaw-frequency-rad-s",
            w.yaw_frequency_rad_s,
            range(0.01, 1e3, "rad/s"),
        ),
        (
            "wheelset.yaw-inertia-kg-m2",
            w.yaw_inertia_kg_m2,
            range(1e-5, 1e4, "kg m^2"),
        ),
        (
            "gyro.rotor-transverse-inertia-kg-m2",
            g.rotor_transverse_inertia_kg_m2,
            range(0.0, 1.0, "kg m^2"),
        ),
        (
            "gyro.rotor-spin-inertia-kg-m2",
            g.rotor_spin_inertia_kg_m2,
            range(0.0, 1.0, "kg m^2"),
        ),
        (
            "gyro.gimbal-inertia-kg-m2",
            g.gimbal_inertia_kg_m2,
            range(1e-7, 1.0, "kg m^2"),
        ),
        (
            "gyro.gimbal-frequency-rad-s",
            g.gimbal_frequency_rad_s,
            range(0.01, 1e3, "rad/s"),
        ),
        (
            "gyro.gimbal-damping-coefficient",
            g.gimbal_damping_coefficient,
            range(0.0, 100.0, ""),
        ),
        (
            "gimbal.gear-ratio",
            c.gimbal.gear_ratio,
            range(-100.0, 100.0, ""),
        ),
        (
            "gimbal.rotor-speed-rad-s",
            driven_rad_s,
            range(-1e4, 1e4, "rad/s"),
        ),
        ("roller.radius-m", c.roller.radius_m, range(0.01, 5.0, "m")),
        (
            "roller.encoder-pulses-per-rev",
            f64::from(c.roller.encoder_pulses_per_rev),
            range(1.0, 1e7, ""),
        ),
        (
            "roller.max-speed-m-s",
            c.roller.max_speed_m_s,
            range(0.01, 100.0, "m/s"),
        ),
        (
            "roller.motor-time-constant-s",
            c.roller.motor_time_constant_s,
            range(0.0, 100.0, "s"),
        ),
        (
            "roller.max-acceleration-m-s2",
            c.roller.max_acceleration_m_s2,
            range(1e-3, 100.0, "m/s^2"),
        ),
        ("laser.range-m", c.laser.range_m, range(1e-5, 1.0, "m")),
        (
            "laser.response-time-s",
            c.laser.response_time_s,
            range(0.0, 10.0, "s"),
        ),
        (
            "laser.adc-bits",
            f64::from(c.laser.adc_bits),
            range(0.0, 31.0, "bits"),
        ),
        (
            "laser.linearity-error-fs",
            c.laser.linearity_error_fs,
            range(0.0, 0.1, "of full scale"),
        ),
        (
            "laser.measuring-offset-m",
            c.laser.measuring_offset_m,
            range(-1.0, 1.0, "m"),
        ),
        (
            "gimbal-sensor.resolution-rad",
            c.gimbal_sensor.resolution_rad,
            range(1e-9, 1.0, "rad"),
        ),
        (
            "gimbal-sensor.noise-sigma-rad",
            c.gimbal_sensor.noise_sigma_rad,
            range(0.0, 1.0, "rad"),
        ),
        (
            "laser.resolution-m",
            c.laser.resolution_m,
            range(1e-9, 1e-2, "m"),
        ),
        (
            "laser.noise-sigma-m",
            c.laser.noise_sigma_m,
            range(0.0, 1e-2, "m"),
        ),
        ("realtime.rate-hz", r.rate_hz, range(1.0, 1e5, "Hz")),
        (
            "realtime.priority",
            f64::from(r.priority),
            range(1.0, 99.0, ""),
        ),
        ("realtime.cpu", r.cpu as f64, range(0.0, 4095.0, "")),
        (
            "realtime.max-catch-up-steps",
            f64::from(r.max_catch_up_steps),
            range(1.0, 1e4, ""),
        ),
        (
            "can.encoder-rate-hz",
            n.encoder_rate_hz,
            range(0.01, 1e5, "Hz"),
        ),
        ("can.laser-rate-hz", n.laser_rate_hz, range(0.01, 1e5, "Hz")),
        (
            "can.gimbal-rate-hz",
            n.gimbal_rate_hz,
            range(0.01, 1e5, "Hz"),
        ),
        (
            "can.status-rate-hz",
            n.status_rate_hz,
            range(0.01, 1e5, "Hz"),
        ),
        ("can.bitrate", n.bitrate, range(1e4, 1e6, "bit/s")),
        (
            "can.data-bitrate",
            n.data_bitrate,
            range(1e4, 1.6e7, "bit/s"),
        ),
        (
            "can.tx-queue-frames",
            n.tx_queue_frames as f64,
            range(1.0, 65536.0, ""),
        ),
        (
            "iceoryx2.subscriber-buffer",
            c.iceoryx2.subscriber_buffer as f64,
            range(1.0, 65536.0, ""),
        ),
        (
            "iceoryx2.max-subscribers",
            c.iceoryx2.max_subscribers as f64,
            range(1.0, 1024.0, ""),
        ),
        (
            "analysis.search-min-speed-m-s",
            a.search_min_speed_m_s,
            range(1e-3, 100.0, "m/s"),
        ),
        (
            "analysis.search-max-speed-m-s",
            a.search_max_speed_m_s,
            range(1e-3, 1e3, "m/s"),
        ),
        (
            "analysis.search-points",
            a.search_points as f64,
            range(2.0, 1e5, ""),
        ),
        (
            "analysis.hunting-amplification",
            a.hunting_amplification,
            range(1.000_001, 1e100, ""),
        ),
        ("analysis.dwell-s", a.dwell_s, range(0.1, 1e6, "s")),
        (
            "contact.flange-clearance-m",
            k.flange_clearance_m,
            range(1e-5, 0.1, "m"),
        ),
        (
            "contact.flange-stiffness-n-m",
            k.flange_stiffness_n_m,
            range(1.0, 1e10, "N/m"),
        ),
        (
            "contact.friction-coefficient",
            k.friction_coefficient,
            range(0.01, 2.0, ""),
        ),
        ("contact.wheel-load-n", k.wheel_load_n, range(0.1, 1e6, "N")),
        (
            "contact.flange-angle-deg",
            k.flange_angle_deg,
            range(10.0, 89.0, "deg"),
        ),
        (
            "contact.climb-window-m",
            k.climb_window_m,
            range(1e-4, 100.0, "m"),
        ),
        ("stops.lateral-m", c.stops.lateral_m, range(1e-4, 0.5, "m")),
        ("stops.yaw-rad", c.stops.yaw_rad, range(1e-4, 0.5, "rad")),
        (
            "stops.gimbal-roll-rad",
            c.stops.gimbal_roll_rad,
            range(1e-3, std::f64::consts::FRAC_PI_2, "rad"),
        ),
        (
            "stops.buffer-frequency-hz",
            c.stops.buffer_frequency_hz,
            range(0.1, 1e4, "Hz"),
        ),
        (
            "stops.buffer-damping-ratio",
            c.stops.buffer_damping_ratio,
            range(0.0, 2.0, ""),
        ),
        (
            "stops.buffer-travel",
            c.stops.buffer_travel,
            range(0.01, 1.0, ""),
        ),
    ];
    checks
        .iter()
        .try_for_each(|(key, value, r)| check_one(key, *value, r))?;
    check_one(
        "uncertainty.below-m-s",
        c.uncertainty.below_m_s,
        &range(1e-3, 1e3, "m/s"),
    )?;
    relations(c)?;
    if c.laser.adc_bits == 1 {
        return Err(Violation {
            key: "laser.adc-bits".into(),
            value: "1".into(),
            rule: "an ADC needs at least 2 bits (0 = none)".into(),
        });
    }
    Ok(())
}

/// Each `[[uncertainty.parameter]]`: a variable key, the numbers its distribution needs, and
/// bounds that hold its centre. Errors name `uncertainty.parameter[i].<field>`.
fn uncertainty(c: &RigConfig) -> Result<(), Violation> {
    use super::parameters;
    use super::schema::DistributionKind as Kind;
    for (i, p) in c.uncertainty.parameter.iter().enumerate() {
        let field = |name: &str| format!("uncertainty.parameter[{i}].{name}");
        let fail = |name: &str, value: String, rule: String| Violation {
            key: field(name),
            value,
            rule,
        };
        let Some(parameter) = parameters::find(&p.key) else {
            return Err(fail(
                "key",
                format!("{:?}", p.key),
                format!(
                    "not a parameter a study can vary; one of {}",
                    parameters::names()
                ),
            ));
        };
        if c.uncertainty.parameter[..i].iter().any(|q| q.key == p.key) {
            return Err(fail("key", format!("{:?}", p.key), "varied twice".into()));
        }
        let centre = p.mean.unwrap_or_else(|| (parameter.get)(c));
        let finite = |name: &str, v: Option<f64>| match v {
            Some(x) if !x.is_finite() => Err(fail(name, x.to_string(), "must be finite".into())),
            _ => Ok(()),
        };
        for (name, v) in [("mean", p.mean), ("sd", p.sd), ("sigma-ln", p.sigma_ln)] {
            finite(name, v)?;
        }
        for (name, v) in [("min", p.min), ("max", p.max)] {
            finite(name, v)?;
        }
        let needs = |name: &str, v: Option<f64>, lo: f64, hi: f64| match v {
            None => Err(fail(
                name,
                "missing".into(),
                format!("{:?} needs `{name}`", p.distribution),
            )),
            Some(x) if !(x > lo && x <= hi) => Err(fail(
                name,
                x.to_string(),
                format!("must lie in ({lo}, {hi}]"),
            )),
            Some(_) => Ok(()),
        };
        let unused = |name: &str, v: Option<f64>, kinds: &str| match v {
            Some(x) => Err(fail(
                name,
                x.to_string(),
                format!("`{name}` belongs to {kinds}, not {:?}", p.distribution),
            )),
            None => Ok(()),
        };
        match p.distribution {
            Kind::Normal => unused("sigma-ln", p.sigma_ln, "log-normal")?,
            Kind::LogNormal => unused("sd", p.sd, "normal")?,
            Kind::Uniform => {
                unused("sd", p.sd, "normal")?;
                unused("sigma-ln", p.sigma_ln, "log-normal")?;
                unused(
                    "mean",
                    p.mean,
                    "normal and log-normal (a uniform takes min and max)",
                )?;
            }
        }
        match p.distribution {
            Kind::Normal => needs("sd", p.sd, 0.0, 1e12)?,
            Kind::LogNormal => {
                needs("sigma-ln", p.sigma_ln, 0.0, 3.0)?;
                if centre <= 0.0 {
                    return Err(fail(
                        "mean",
                        centre.to_string(),
                        format!(
                            "a log-normal median ({} = {centre}) must be greater than 0",
                            p.key
                        ),
                    ));
                }
            }
            Kind::Uniform => {
                needs("min", p.min, f64::MIN, f64::MAX)?;
                needs("max", p.max, f64::MIN, f64::MAX)?;
            }
        }
        if let (Some(lo), Some(hi)) = (p.min, p.max)
            && lo >= hi
        {
            return Err(fail(
                "max",
                hi.to_string(),
                format!("must be greater than min = {lo}"),
            ));
        }
        if p.distribution != Kind::Uniform
            && (p.min.is_some_and(|lo| centre < lo) || p.max.is_some_and(|hi| centre > hi))
        {
            return Err(fail(
                "mean",
                centre.to_string(),
                format!(
                    "the centre ({} = {centre}) must lie within min and max",
                    p.key
                ),
            ));
        }
    }
    Ok(())
}

/// Rules between two keys, each error naming both.
fn relations(c: &RigConfig) -> Result<(), Violation> {
    let w = &c.wheelset;
    let a = &c.analysis;
    let l = &c.laser;
    let pairs = [
        // l > l0: the springs are in tension in equilibrium, so the lateral stiffness is positive.
        (
            "wheelset.spring-length-m",
            w.spring_length_m,
            "wheelset.spring-natural-length-m",
            w.spring_natural_length_m,
        ),
        (
            "analysis.search-max-speed-m-s",
            a.search_max_speed_m_s,
            "analysis.search-min-speed-m-s",
            a.search_min_speed_m_s,
        ),
        (
            "laser.range-m",
            l.range_m,
            "laser.resolution-m",
            l.resolution_m,
        ),
    ];
    for (key, value, other, other_value) in pairs {
        if value <= other_value {
            return Err(Violation {
                key: key.to_string(),
                value: value.to_string(),
                rule: format!("must be greater than {other} = {other_value}"),
            });
        }
    }
    // Nadal's limit (tan d - mu) / (1 + mu tan d) must be positive: tan d > mu.
    let k = &c.contact;
    if k.flange_angle_deg.to_radians().tan() <= k.friction_coefficient {
        return Err(Violation {
            key: "contact.flange-angle-deg".into(),
            value: k.flange_angle_deg.to_string(),
            rule: format!(
                "its tangent must exceed contact.friction-coefficient = {} (else Nadal's flange-climb limit is not positive)",
                k.friction_coefficient
            ),
        });
    }
    Ok(())
}

/// What `analyze identify` checks before it fits (not on every load: a config whose value
/// moved outside its fit's bounds still runs the daemon): each bound holds the config's value
/// between them, and makes a config the plant takes.
pub fn identify_bounds(c: &RigConfig) -> Result<(), Violation> {
    for (i, p) in c.identify.parameter.iter().enumerate() {
        let fail = |name: &str, value: String, rule: String| Violation {
            key: format!("identify.parameter[{i}].{name}"),
            value,
            rule,
        };
        let start = fitted_start(c, &p.key).map_err(|e| fail("key", format!("{:?}", p.key), e))?;
        if !(p.from..=p.to).contains(&start) {
            return Err(fail(
                "from",
                p.from.to_string(),
                format!("the bounds must hold the start, the config's {start}"),
            ));
        }
        // Each bound must make a config the plant takes (the key's range, the rules between
        // keys), or the fit would simulate one it refuses.
        for (name, v) in [("from", p.from), ("to", p.to)] {
            let moved = with_fitted(c, &p.key, v).map_err(|e| fail(name, v.to_string(), e))?;
            if let Err(e) = check_values(&moved) {
                return Err(fail(
                    name,
                    v.to_string(),
                    format!(
                        "a fit there would make `{}` = {}: {}",
                        e.key, e.value, e.rule
                    ),
                ));
            }
        }
    }
    Ok(())
}
