//! Gear-ratio design: the passive critical speed along Omega = n v / r0 for a range of ratios.

use super::critical::{CriticalSpeed, SearchError, SpeedSearch, critical_speed};
use super::grid::Grid;
use crate::model::RigModel;
use crate::model::rig::Setup;
use rayon::prelude::*;

/// One ratio's result.
#[derive(Clone, Debug, PartialEq)]
pub struct GearPoint {
    pub gear_ratio: f64,
    pub critical: Result<CriticalSpeed, SearchError>,
}

/// The sweep and its best ratio (the highest critical speed found).
#[derive(Clone, Debug, PartialEq)]
pub struct GearSweep {
    pub points: Vec<GearPoint>,
    pub best: Option<(f64, CriticalSpeed)>,
}

pub fn gear_sweep(model: &RigModel, ratios: Grid, search: &SpeedSearch) -> GearSweep {
    let points: Vec<GearPoint> = (0..ratios.points)
        .into_par_iter()
        .map(|i| {
            let gear_ratio = ratios.at(i);
            let setup = Setup::passive(gear_ratio);
            GearPoint {
                gear_ratio,
                critical: critical_speed(model, &setup, search),
            }
        })
        .collect();
    let best = points
        .iter()
        .filter_map(|p| p.critical.as_ref().ok().map(|c| (p.gear_ratio, *c)))
        .max_by(|a, b| a.1.speed_m_s.total_cmp(&b.1.speed_m_s));
    GearSweep { points, best }
}
