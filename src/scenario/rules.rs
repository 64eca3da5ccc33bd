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
