//! Gear-ratio design: the passive hunting boundary along Omega = n v / r0 for a range of ratios,
//! judged by mode: per ratio the wheelset's boundary and the gimbal's growth below it, and the
//! best ratio by a stated criterion.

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

impl GearPoint {
    /// Whether the ratio passes the design criterion of `hunting-boundary`: no gimbal-mode
    /// instability below the wheelset's boundary that a rig held at its peak for the dwell
    /// would see grow more than the hunting amplification.
    pub fn gimbal_acceptable(&self, judgement: &Judgement) -> bool {
        self.boundary.as_ref().is_ok_and(|b| {
            b.strongest_gimbal_below()
                .is_none_or(|i| i.log_dwell_growth < judgement.amplification.ln())
        })
    }
}

/// The sweep and its best ratio.
#[derive(Clone, Debug, PartialEq)]
pub struct GearSweep {
    pub points: Vec<GearPoint>,
    /// The best ratio and its critical speed, m/s, by [`GearSweep::criterion`].
    pub best: Option<(f64, f64)>,
    /// The highest critical speed of the definition with no other condition (equal to `best`
    /// for `first-crossing` and `constant-speed`).
    pub highest: Option<(f64, f64)>,
    /// The best ratio is the first or last of the range: the optimum may lie beyond it.
    pub best_at_range_end: bool,
    /// What `best` maximises, for the output.
    pub criterion: String,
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
    let speed = |p: &GearPoint| {
        let b = p.boundary.as_ref().ok()?;
        Some((p.gear_ratio, b.critical_m_s(definition)?))
    };
    let highest_of = |keep: &dyn Fn(&GearPoint) -> bool| {
        points
            .iter()
            .filter(|p| keep(p))
            .filter_map(speed)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    };
    let highest = highest_of(&|_| true);
    let (best, criterion) = match definition {
        Definition::HuntingBoundary => (
            highest_of(&|p| p.gimbal_acceptable(judgement)),
            format!(
                "the highest wheelset-mode boundary among ratios whose gimbal mode, held at its peak below that boundary, grows less than x{} in {} s",
                judgement.amplification, judgement.dwell_s
            ),
        ),
        other => (
            highest,
            format!("the highest {} critical speed", other.name()),
        ),
    };
    let ends = [ratios.at(0), ratios.at(ratios.points.saturating_sub(1))];
    let best_at_range_end = ratios.points > 1 && best.is_some_and(|(n, _)| ends.contains(&n));
    GearSweep {
        points,
        best,
        highest,
        best_at_range_end,
        criterion,
    }
}
