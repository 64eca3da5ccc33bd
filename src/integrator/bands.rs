//! Substeps by speed band: the RK4 substep count of a tick chosen from the running speed.
//!
//! The stiffest mode of the plant is the creep damping `kappa / (M v)`, so the substeps a tick
//! needs fall with speed: five at rest at 1 kHz, one at running speed. A [`SubstepBands`] holds
//! up to [`MAX_BANDS`] speed bands, each with its count, planned once at start
//! (`crate::analysis::substeps`). The loop picks the band from the speed with hysteresis: it
//! moves up a band only `hysteresis_m_s` above the band's lower edge, and down as soon as the
//! speed falls below its own lower edge, so a speed dithering at an edge does not switch every
//! tick. A band's count is planned for its whole range plus the hysteresis above it. `Copy`,
//! fixed arrays, no allocation.

/// The most bands a plan holds.
pub const MAX_BANDS: usize = 8;

/// Speed bands and their substep counts. Band `b` runs from `lower_m_s[b]` (0 for the first)
/// up to `lower_m_s[b + 1] + hysteresis_m_s`; counts fall from band to band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepBands {
    lower_m_s: [f64; MAX_BANDS],
    counts: [u32; MAX_BANDS],
    len: usize,
    hysteresis_m_s: f64,
}

impl SubstepBands {
    /// One band: `substeps` at every speed (the plan before bands, and the FMU's).
    pub fn uniform(substeps: u32) -> Self {
        let mut counts = [0; MAX_BANDS];
        counts[0] = substeps.max(1);
        Self {
            lower_m_s: [0.0; MAX_BANDS],
            counts,
            len: 1,
            hysteresis_m_s: 0.0,
        }
    }

    /// Bands from `(lower edge m/s, substeps)` pairs in rising order of speed, the first at
    /// 0 m/s. `None` if there are none, more than [`MAX_BANDS`], the edges do not rise from 0,
    /// a count is 0 or the hysteresis is negative or not finite.
    pub fn new(bands: &[(f64, u32)], hysteresis_m_s: f64) -> Option<Self> {
        if bands.is_empty() || bands.len() > MAX_BANDS || bands[0].0 != 0.0 {
            return None;
        }
        if !(hysteresis_m_s.is_finite() && hysteresis_m_s >= 0.0) {
            return None;
        }
        let rising = bands
            .windows(2)
            .all(|w| w[1].0 > w[0].0 && w[1].0.is_finite());
        if !rising || bands.iter().any(|&(_, n)| n == 0) {
            return None;
        }
        let mut out = Self::uniform(bands[0].1);
        for (i, &(lower, n)) in bands.iter().enumerate() {
            out.lower_m_s[i] = lower;
            out.counts[i] = n;
        }
        out.len = bands.len();
        out.hysteresis_m_s = hysteresis_m_s;
        Some(out)
    }

    /// The band to run in at `speed_m_s` (its magnitude) coming from band `current`.
    #[inline]
    pub fn select(&self, current: usize, speed_m_s: f64) -> usize {
        // A NaN speed runs in the first band, the most substeps.
        let v = if speed_m_s.is_nan() {
            0.0
        } else {
            speed_m_s.abs()
        };
        let mut b = current.min(self.len - 1);
        while b + 1 < self.len && v >= self.lower_m_s[b + 1] + self.hysteresis_m_s {
            b += 1;
        }
        while b > 0 && v < self.lower_m_s[b] {
            b -= 1;
        }
        b
    }

    /// The substeps of band `b`.
    #[inline]
    pub fn count(&self, b: usize) -> u32 {
        self.counts[b.min(self.len - 1)]
    }

    /// The most substeps of any band (the first band's).
    pub fn max_count(&self) -> u32 {
        self.counts[..self.len].iter().copied().max().unwrap_or(1)
    }

    /// `(lower edge m/s, substeps)` of each band.
    pub fn bands(&self) -> impl Iterator<Item = (f64, u32)> + '_ {
        (0..self.len).map(|b| (self.lower_m_s[b], self.counts[b]))
    }

    pub fn hysteresis_m_s(&self) -> f64 {
        self.hysteresis_m_s
    }

    /// The speeds band `b` may run at: from its lower edge to the next band's plus the
    /// hysteresis (unbounded for the last band).
    pub fn range_m_s(&self, b: usize) -> (f64, f64) {
        let upper = if b + 1 < self.len {
            self.lower_m_s[b + 1] + self.hysteresis_m_s
        } else {
            f64::INFINITY
        };
        (self.lower_m_s[b], upper)
    }

    /// "5 substeps below 0.22 m/s, 2 below 0.61 m/s, 1 above" (for the start-up line).
    pub fn describe(&self) -> String {
        if self.len == 1 {
            return format!("{} RK4 substeps", self.counts[0]);
        }
        let mut parts = Vec::with_capacity(self.len);
        for b in 0..self.len {
            let n = self.counts[b];
            parts.push(if b + 1 < self.len {
                format!("{n} below {:.3} m/s", self.lower_m_s[b + 1])
            } else {
                format!("{n} above")
            });
        }
        format!("RK4 substeps by speed: {}", parts.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three() -> SubstepBands {
        SubstepBands::new(&[(0.0, 5), (0.2, 2), (0.6, 1)], 0.02).unwrap()
    }

    #[test]
    fn a_band_is_entered_above_its_edge_plus_the_hysteresis_and_left_below_its_edge() {
        let b = three();
        assert_eq!(b.select(0, 0.0), 0);
        assert_eq!(b.select(0, 0.21), 0, "inside the hysteresis: stays");
        assert_eq!(b.select(0, 0.22), 1);
        assert_eq!(b.select(1, 0.2), 1, "at its own edge: stays");
        assert_eq!(b.select(1, 0.199), 0);
        assert_eq!(b.select(0, 5.0), 2, "a jump crosses every band");
        assert_eq!(b.select(2, 0.0), 0);
        assert_eq!(b.select(2, -0.7), 2, "the speed's magnitude");
        assert_eq!(b.select(2, f64::NAN), 0, "NaN: the most substeps");
        assert_eq!(b.select(7, 0.3), 1, "a stale index is clamped");
        assert_eq!((b.count(0), b.count(1), b.count(2)), (5, 2, 1));
        assert_eq!(b.max_count(), 5);
        assert_eq!(b.range_m_s(1), (0.2, 0.62));
        assert_eq!(b.range_m_s(2), (0.6, f64::INFINITY));
    }

    #[test]
    fn a_selected_band_always_holds_the_speed_in_its_range() {
        let b = three();
        let mut band = 0;
        for i in 0..4000 {
            // Up and down through every edge, dithering.
            let v = 0.4 + 0.39 * (f64::from(i) * 0.01).sin() + 0.005 * f64::from(i % 3);
            band = b.select(band, v);
            let (lo, hi) = b.range_m_s(band);
            assert!(v >= lo && v <= hi, "{v} in band {band} ({lo}..{hi})");
        }
    }

    #[test]
    fn malformed_bands_are_refused() {
        assert!(SubstepBands::new(&[], 0.0).is_none());
        assert!(SubstepBands::new(&[(0.1, 2)], 0.0).is_none());
        assert!(SubstepBands::new(&[(0.0, 2), (0.0, 1)], 0.0).is_none());
        assert!(SubstepBands::new(&[(0.0, 2), (0.5, 0)], 0.0).is_none());
        assert!(SubstepBands::new(&[(0.0, 2)], -1.0).is_none());
        assert!(SubstepBands::new(&[(0.0, 1); 9], 0.0).is_none());
        assert_eq!(SubstepBands::uniform(0).count(0), 1);
    }
}
