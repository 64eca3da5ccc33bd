//! The value rules scenario files and ctl words share; an Err says the rule broken, and the
//! caller adds where the value came from (a file's line and field, or a request's word).

pub fn in_range(x: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    if x.is_finite() && (lo..=hi).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{x} {unit}: must lie in [{lo}, {hi}] {unit}"))
    }
}

pub fn positive(x: f64) -> Result<f64, String> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("{x}: must be a finite number greater than 0"))
    }
}

pub fn non_negative(x: f64) -> Result<f64, String> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("{x}: must be a finite number of at least 0"))
    }
}

/// Simulated seconds as whole ticks at `rate_hz` (the nearest tick).
pub fn ticks(seconds: f64, rate_hz: f64) -> u64 {
    (seconds * rate_hz).round() as u64
}

/// The largest excitation RMS, m/s^2 (about 0.3 g: far beyond anything a rig sees).
pub const MAX_EXCITATION_M_S2: f64 = 3.0;
/// The excitation's bandwidth when none is given, Hz.
pub const DEFAULT_EXCITATION_BANDWIDTH_HZ: f64 = 5.0;

/// An excitation's RMS (0 switches it off) and bandwidth (above 0, at most half the tick
/// rate: the excitation is drawn once per tick).
pub fn excitation(rms_m_s2: f64, bandwidth_hz: f64, rate_hz: f64) -> Result<(f64, f64), String> {
    let rms = in_range(rms_m_s2, 0.0, MAX_EXCITATION_M_S2, "m/s^2")?;
    let band = in_range(bandwidth_hz, 1e-3, rate_hz / 2.0, "Hz")?;
    Ok((rms, band))
}
