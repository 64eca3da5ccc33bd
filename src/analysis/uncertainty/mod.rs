//! Monte Carlo over the model's uncertain parameters: the distribution of the hunting boundary
//! and which parameters move it. Each sample draws from its own random stream (the study's
//! seed and the sample's index), so a study split into shards (`K/N`, contiguous index
//! ranges) merges into exactly the single run's samples and summary.

pub mod draw;
pub mod summary;

use super::boundary::{FastScan, Judgement, fast_hunting_boundary};
use crate::config::RigConfig;
use crate::model::rig::Setup;
use draw::{DrawError, Varied};
use rayon::prelude::*;

/// One sample's draw and result.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleResult {
    pub values: Vec<f64>,
    pub hunting_boundary_m_s: Option<f64>,
    pub first_crossing_m_s: Option<f64>,
    pub islands: u32,
    /// The mode whose unstable run sets the boundary (the wheelset's: the gimbal's growth is
    /// judged apart).
    pub mode: Option<crate::analysis::mode::Mode>,
    /// The gimbal mode's largest growth rate below the boundary where it is unstable there, 1/s.
    pub gimbal_peak_growth_below_per_s: Option<f64>,
}

/// Shard `k` of `n` (1-based) of `samples`: its contiguous index range.
pub fn shard_range(samples: u64, k: u64, n: u64) -> std::ops::Range<u64> {
    let at = |j: u64| ((samples as u128 * j as u128) / n as u128) as u64;
    at(k - 1)..at(k)
}

/// Runs the samples `indices` on all cores, in index order.
pub fn run(
    base: &RigConfig,
    varied: &[Varied],
    setup_of: &(dyn Fn(&RigConfig) -> Setup + Sync),
    scan: &FastScan,
    judgement: &Judgement,
    seed: u64,
    indices: std::ops::Range<u64>,
) -> Result<Vec<SampleResult>, DrawError> {
    indices
        .into_par_iter()
        .map(|index| {
            let (config, values) = draw::sample(base, varied, seed, index)?;
            let model = config.model(None);
            let found = fast_hunting_boundary(&model, &setup_of(&config), scan, judgement);
            Ok(SampleResult {
                values,
                hunting_boundary_m_s: found.hunting_boundary_m_s,
                first_crossing_m_s: found.first_crossing_m_s,
                islands: found.islands,
                mode: found.mode,
                gimbal_peak_growth_below_per_s: found.gimbal_peak_growth_below_per_s,
            })
        })
        .collect()
}
