//! Gear-ratio design: the passive hunting boundary along Omega = n v / r0 for a range of ratios.

use super::boundary::{Boundary, Definition, Judgement, hunting_boundary};
use super::critical::{SearchError, SpeedSearch};
use super::grid::Grid;
use crate::model::RigModel;
use crate::model::rig::Setup;
use rayon::prelude::*;

/// One ratio's result.
#[derive(Clone, Debug, PartialEq)]
pub struct GearPoint {
    pub gear_ratio: f64,
    pub boundary: Result<Boundary, SearchError>,
}

/// The sweep and its best ratio: the highest critical speed of the chosen definition.
#[derive(Clone, Debug, PartialEq)]
pub struct GearSweep {
    pub points: Vec<GearPoint>,
    /// The best ratio and its critical speed, m/s.
    pub best: Option<(f64, f64)>,
}

pub fn gear_sweep(
    model: &RigModel,
    ratios: Grid,
    search: &SpeedSearch,
    judgement: &Judgement,
    definition: Definition,
) -> GearSweep {
    let points: Vec<GearPoint> = (0..ratios.points)
        .into_par_iter()
        .map(|i| {
            let gear_ratio = ratios.at(i);
            let setup = Setup::passive(gear_ratio);
            GearPoint {
                gear_ratio,
                boundary: hunting_boundary(model, &setup, search, judgement),
            }
        })
        .collect();
    let best = points
        .iter()
        .filter_map(|p| {
            let b = p.boundary.as_ref().ok()?;
            Some((p.gear_ratio, b.critical_m_s(definition)?))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1));
    GearSweep { points, best }
}
