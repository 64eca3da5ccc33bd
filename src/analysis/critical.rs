//! The critical speed: the lowest running speed where the leading eigenvalue's real part
//! crosses zero from below, found by a scan and refined by bisection.

use super::eigen::{leading_eigenvalue, max_real_part};
use crate::model::RigModel;
use crate::model::rig::Setup;

/// Where and how finely to look for the crossing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedSearch {
    pub min_m_s: f64,
    pub max_m_s: f64,
    /// Scan points between min and max; an unstable island narrower than the spacing can be missed.
    pub points: usize,
    /// Bisection stops when the bracket is narrower than this.
    pub tolerance_m_s: f64,
}

impl Default for SpeedSearch {
    fn default() -> Self {
        Self {
            min_m_s: 0.05,
            max_m_s: 20.0,
            points: 2000,
            tolerance_m_s: 1e-9,
        }
    }
}

/// The onset of hunting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticalSpeed {
    pub speed_m_s: f64,
    /// Frequency of the critical mode, |Im lambda| / 2 pi.
    pub frequency_hz: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    #[error(
        "already unstable at the lowest searched speed {min_m_s} m/s (largest real part {real_part_per_s:.4} 1/s): the critical speed lies below the searched range"
    )]
    UnstableAtMinimum { min_m_s: f64, real_part_per_s: f64 },
    #[error(
        "no stability crossing between {min_m_s} and {max_m_s} m/s: stable over the whole searched range"
    )]
    NoCrossing { min_m_s: f64, max_m_s: f64 },
    #[error(
        "no unstable interval between {min_m_s} and {max_m_s} m/s amplifies a disturbance {amplification} times crossing it at {acceleration_m_s2} m/s^2: {islands} weaker island(s) only (`--definition first-crossing` reports the lowest)"
    )]
    NoHuntingInterval {
        min_m_s: f64,
        max_m_s: f64,
        amplification: f64,
        acceleration_m_s2: f64,
        islands: usize,
    },
    #[error(
        "the plant's eigenvalues could not be computed at {speed_m_s} m/s (extreme or non-finite matrix entries): check the wheelset and gyro values"
    )]
    NoSpectrum { speed_m_s: f64 },
}

/// Finds the critical speed of `setup`.
pub fn critical_speed(
    model: &RigModel,
    setup: &Setup,
    search: &SpeedSearch,
) -> Result<CriticalSpeed, SearchError> {
    let mut failed_at = None;
    let mut growth = |v: f64| {
        let g = max_real_part(model, setup, v);
        if g.is_nan() && failed_at.is_none() {
            failed_at = Some(v);
        }
        // NaN counts as unstable: the scan stops there and the error below names the speed.
        if g.is_nan() { f64::INFINITY } else { g }
    };
    let n = search.points.max(2);
    let at =
        |i: usize| search.min_m_s + (search.max_m_s - search.min_m_s) * i as f64 / (n - 1) as f64;

    let first = growth(search.min_m_s);
    if first == f64::INFINITY {
        return Err(SearchError::NoSpectrum {
            speed_m_s: search.min_m_s,
        });
    }
    if first >= 0.0 {
        return Err(SearchError::UnstableAtMinimum {
            min_m_s: search.min_m_s,
            real_part_per_s: first,
        });
    }
    let mut stable_v = search.min_m_s;
    let unstable_v = (1..n).map(at).find(|&v| {
        let is_unstable = growth(v) >= 0.0;
        if !is_unstable {
            stable_v = v;
        }
        is_unstable
    });
    let Some(mut unstable_v) = unstable_v else {
        return Err(SearchError::NoCrossing {
            min_m_s: search.min_m_s,
            max_m_s: search.max_m_s,
        });
    };
    while unstable_v - stable_v > search.tolerance_m_s {
        let mid = 0.5 * (stable_v + unstable_v);
        if growth(mid) >= 0.0 {
            unstable_v = mid;
        } else {
            stable_v = mid;
        }
    }
    if let Some(speed_m_s) = failed_at {
        return Err(SearchError::NoSpectrum { speed_m_s });
    }
    let speed_m_s = 0.5 * (stable_v + unstable_v);
    let mode = leading_eigenvalue(model, setup, speed_m_s);
    Ok(CriticalSpeed {
        speed_m_s,
        frequency_hz: mode.im.abs() / (2.0 * std::f64::consts::PI),
    })
}
