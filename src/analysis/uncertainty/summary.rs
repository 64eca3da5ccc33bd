//! What a study's samples say: quantiles and a histogram of the hunting boundary, the share
//! below a named speed, and a sensitivity ranking (Spearman's rank correlation of each
//! parameter with the boundary). A sample with no boundary in the searched range counts as
//! above every speed.

use super::SampleResult;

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
pub fn summarise(keys: &[String], results: &[SampleResult], below_m_s: f64) -> Summary {
    let n = results.len();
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
    Summary {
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
