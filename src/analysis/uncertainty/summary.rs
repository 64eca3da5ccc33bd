//! What a study's samples say: quantiles and a histogram of the hunting boundary, the share
//! below a named speed, and a sensitivity ranking (Spearman's rank correlation of each
//! parameter with the boundary). A sample with no boundary in the searched range counts as
//! above every speed.

use super::SampleResult;
use crate::analysis::mode::Mode;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Bootstrap resamples behind each quantile's confidence interval.
pub const BOOTSTRAP_RESAMPLES: usize = 200;
/// The intervals' confidence.
pub const CONFIDENCE: f64 = 0.95;
/// The resamples' stream (fixed: a summary is a function of its samples).
const BOOTSTRAP_SEED: u64 = 0x0b00_7577_a9e5_0001;
/// A mode holding at least this share of the samples with a boundary makes the distribution
/// multimodal.
pub const MODE_SHARE_REPORTED: f64 = 0.01;

/// A quantile with its percentile-bootstrap confidence interval (None: above the searched
/// range).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct QuantileInterval {
    pub fraction: f64,
    pub speed_m_s: Option<f64>,
    pub low_m_s: Option<f64>,
    pub high_m_s: Option<f64>,
}

/// The samples whose boundary one mode sets.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ModeSummary {
    pub mode: Mode,
    pub samples: u64,
    /// Of all samples.
    pub share: f64,
    /// Quantiles within this mode's samples, with their intervals.
    pub quantiles: Vec<QuantileInterval>,
}

/// Quantiles reported, as fractions.
pub const QUANTILES: [f64; 7] = [0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99];
/// Histogram bins between the lowest and the highest boundary found.
pub const HISTOGRAM_BINS: usize = 40;

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Histogram {
    pub from_m_s: f64,
    pub bin_width_m_s: f64,
    pub counts: Vec<u64>,
    /// Samples with no boundary in the searched range.
    pub none: u64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sensitivity {
    pub key: String,
    /// Spearman's rank correlation of the parameter with the hunting boundary, -1..1.
    pub spearman: f64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub samples: u64,
    pub with_boundary: u64,
    /// (fraction, speed m/s); None where the quantile lies above the searched range.
    pub quantiles: Vec<(f64, Option<f64>)>,
    pub mean_m_s: Option<f64>,
    pub sd_m_s: Option<f64>,
    pub below_m_s: f64,
    /// Share of samples whose boundary lies below `below_m_s`.
    pub share_below: f64,
    pub histogram: Histogram,
    /// Largest |rank correlation| first.
    pub sensitivity: Vec<Sensitivity>,
    /// Each quantile of `quantiles` with its bootstrap interval.
    pub quantile_intervals: Vec<QuantileInterval>,
    /// The samples by the mode that sets their boundary.
    pub by_mode: Vec<ModeSummary>,
    /// Both modes set the boundary of at least [`MODE_SHARE_REPORTED`] of the samples (the
    /// boundary is the wheelset's by mode, so never since v3 of the shard file).
    pub multimodal: bool,
    /// The gimbal's growth below each sample's boundary, judged apart.
    pub gimbal_growth_below: GimbalGrowth,
}

/// How many samples' gimbal mode is unstable below their hunting boundary, and how many grow
/// past the hunting amplification within the dwell when held at the gimbal's peak.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GimbalGrowth {
    pub unstable: u64,
    pub over_dwell_threshold: u64,
    /// `ln(hunting amplification) / dwell`, 1/s.
    pub threshold_per_s: f64,
    /// The largest gimbal growth rate below a boundary over all samples, 1/s.
    pub max_per_s: Option<f64>,
}

/// Every quantile of `values` (infinite: no boundary) with a percentile-bootstrap interval of
/// [`CONFIDENCE`] from [`BOOTSTRAP_RESAMPLES`] resamples, deterministic.
pub fn quantiles_with_intervals(values: &[f64], salt: u64) -> Vec<QuantileInterval> {
    if values.is_empty() {
        return Vec::new();
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let resampled: Vec<Vec<f64>> = (0..BOOTSTRAP_RESAMPLES)
        .into_par_iter()
        .map(|b| {
            let mut rng =
                rand_pcg::Pcg64::seed_from_u64(BOOTSTRAP_SEED ^ salt ^ ((b as u64) << 20));
            let mut r: Vec<f64> = (0..values.len())
                .map(|_| values[rng.random_range(0..values.len())])
                .collect();
            r.sort_by(f64::total_cmp);
            QUANTILES
                .iter()
                .map(|&p| quantile(&r, p).unwrap_or(f64::INFINITY))
                .collect()
        })
        .collect();
    let tail = (1.0 - CONFIDENCE) / 2.0;
    QUANTILES
        .iter()
        .enumerate()
        .map(|(k, &p)| {
            let mut q: Vec<f64> = resampled.iter().map(|r| r[k]).collect();
            q.sort_by(f64::total_cmp);
            let at = |f: f64| {
                let v = q[((q.len() - 1) as f64 * f).round() as usize];
                v.is_finite().then_some(v)
            };
            QuantileInterval {
                fraction: p,
                speed_m_s: quantile(&sorted, p),
                low_m_s: at(tail),
                high_m_s: at(1.0 - tail),
            }
        })
        .collect()
}

/// Linear interpolation between order statistics (numpy's default "linear" method).
fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let (a, b) = (sorted[lo], sorted[hi]);
    let t = h - lo as f64;
    if !a.is_finite() || (t > 0.0 && !b.is_finite()) {
        return None;
    }
    Some(if t > 0.0 { a + t * (b - a) } else { a })
}

/// Ranks 1..=n, ties sharing their average rank.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]] == x[order[i]] {
            j += 1;
        }
        let average = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = average;
        }
        i = j + 1;
    }
    r
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa == 0.0 || sbb == 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// The summary of `results` (in index order), whose drawn values are the parameters `keys`.
/// `held_threshold_per_s` is the growth rate above which a rig held for the dwell sees the
/// hunting amplification ([`crate::analysis::boundary::Judgement::constant_speed_growth_per_s`]).
pub fn summarise(
    keys: &[String],
    results: &[SampleResult],
    below_m_s: f64,
    held_threshold_per_s: f64,
) -> Summary {
    let n = results.len();
    let gimbal: Vec<f64> = results
        .iter()
        .filter_map(|r| r.gimbal_peak_growth_below_per_s)
        .collect();
    let gimbal_growth_below = GimbalGrowth {
        unstable: gimbal.len() as u64,
        over_dwell_threshold: gimbal
            .iter()
            .filter(|&&g| g >= held_threshold_per_s)
            .count() as u64,
        threshold_per_s: held_threshold_per_s,
        max_per_s: gimbal.iter().copied().reduce(f64::max),
    };
    let as_speed: Vec<f64> = results
        .iter()
        .map(|r| r.hunting_boundary_m_s.unwrap_or(f64::INFINITY))
        .collect();
    let finite: Vec<f64> = results
        .iter()
        .filter_map(|r| r.hunting_boundary_m_s)
        .collect();
    let mut sorted = as_speed.clone();
    sorted.sort_by(f64::total_cmp);
    let quantiles = if n == 0 {
        Vec::new()
    } else {
        QUANTILES
            .iter()
            .map(|&p| (p, quantile(&sorted, p)))
            .collect()
    };
    let mean_m_s = (!finite.is_empty()).then(|| finite.iter().sum::<f64>() / finite.len() as f64);
    let sd_m_s = mean_m_s.filter(|_| finite.len() > 1).map(|m| {
        (finite.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (finite.len() - 1) as f64).sqrt()
    });
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let width = if finite.is_empty() || hi <= lo {
        1e-3
    } else {
        (hi - lo) / HISTOGRAM_BINS as f64
    };
    let mut counts = vec![0_u64; HISTOGRAM_BINS];
    for x in &finite {
        let bin = (((x - lo) / width) as usize).min(HISTOGRAM_BINS - 1);
        counts[bin] += 1;
    }
    let boundary_ranks = ranks(&as_speed);
    let mut sensitivity: Vec<Sensitivity> = keys
        .iter()
        .enumerate()
        .map(|(k, key)| {
            let column: Vec<f64> = results.iter().map(|r| r.values[k]).collect();
            Sensitivity {
                key: key.clone(),
                spearman: pearson(&ranks(&column), &boundary_ranks),
            }
        })
        .collect();
    sensitivity.sort_by(|a, b| b.spearman.abs().total_cmp(&a.spearman.abs()));
    let by_mode: Vec<ModeSummary> = [Mode::Wheelset, Mode::Gimbal]
        .into_iter()
        .map(|mode| {
            let speeds: Vec<f64> = results
                .iter()
                .filter(|r| r.mode == Some(mode))
                .filter_map(|r| r.hunting_boundary_m_s)
                .collect();
            ModeSummary {
                mode,
                samples: speeds.len() as u64,
                share: if n == 0 {
                    0.0
                } else {
                    speeds.len() as f64 / n as f64
                },
                quantiles: quantiles_with_intervals(&speeds, 1 + mode.index() as u64),
            }
        })
        .collect();
    let multimodal = by_mode.iter().all(|m| {
        !finite.is_empty() && m.samples as f64 >= MODE_SHARE_REPORTED * finite.len() as f64
    });
    Summary {
        gimbal_growth_below,
        quantile_intervals: quantiles_with_intervals(&as_speed, 0),
        by_mode,
        multimodal,
        samples: n as u64,
        with_boundary: finite.len() as u64,
        quantiles,
        mean_m_s,
        sd_m_s,
        below_m_s,
        share_below: if n == 0 {
            0.0
        } else {
            finite.iter().filter(|&&x| x < below_m_s).count() as f64 / n as f64
        },
        histogram: Histogram {
            from_m_s: if finite.is_empty() { 0.0 } else { lo },
            bin_width_m_s: width,
            counts,
            none: (n - finite.len()) as u64,
        },
        sensitivity,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_follow_numpy_linear_and_ranks_average_ties() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&x, 0.5), Some(2.5));
        assert_eq!(quantile(&x, 1.0 / 3.0), Some(2.0));
        assert_eq!(quantile(&[1.0, f64::INFINITY], 0.75), None);
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        assert!((pearson(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]) - 1.0).abs() < 1e-15);
    }
}
