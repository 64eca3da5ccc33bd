//! The jitter histograms, allocated once before the loop starts. Values in ns; recording
//! saturates at the top of the range instead of growing the histogram (no allocation).

use crate::ipc::stats::HistogramStats;
use hdrhistogram::Histogram;

/// Up to a minute, three significant digits.
const HIGHEST_NS: u64 = 60_000_000_000;
const SIGNIFICANT_DIGITS: u8 = 3;

/// Names as they appear in the report, the JSON and `--budget`.
pub const NAMES: [&str; 4] = ["wakeup_latency", "period", "compute", "publish"];

#[derive(Clone, Debug)]
pub struct Histograms {
    /// Actual wake-up minus the deadline.
    pub wakeup_latency: Histogram<u64>,
    /// Wake-up to wake-up.
    pub period: Histogram<u64>,
    /// Commands, plant step, sensors and publishing: the whole tick.
    pub compute: Histogram<u64>,
    /// Publishing the sample on iceoryx2 and queueing the CAN frames.
    pub publish: Histogram<u64>,
}

/// One histogram of the loop's bounds and precision (the device timing's are the same).
pub fn new_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_DIGITS)
        .expect("constant bounds are valid")
}

impl Default for Histograms {
    fn default() -> Self {
        Self {
            wakeup_latency: new_histogram(),
            period: new_histogram(),
            compute: new_histogram(),
            publish: new_histogram(),
        }
    }
}

/// What one tick measured, ns.
#[derive(Clone, Copy, Debug, Default)]
pub struct TickTimes {
    pub wakeup_latency: u64,
    /// None for the first tick.
    pub period: Option<u64>,
    pub compute: u64,
    pub publish: u64,
}

impl Histograms {
    /// Records one tick (no allocation: saturating at the top of the range).
    #[inline]
    pub fn record(&mut self, t: &TickTimes) {
        self.wakeup_latency.saturating_record(t.wakeup_latency);
        if let Some(p) = t.period {
            self.period.saturating_record(p);
        }
        self.compute.saturating_record(t.compute);
        self.publish.saturating_record(t.publish);
    }

    pub fn reset(&mut self) {
        self.wakeup_latency.reset();
        self.period.reset();
        self.compute.reset();
        self.publish.reset();
    }

    /// Adds another run's counts (same bounds: no allocation).
    pub fn add(&mut self, other: &Self) {
        for (mine, theirs) in [
            (&mut self.wakeup_latency, &other.wakeup_latency),
            (&mut self.period, &other.period),
            (&mut self.compute, &other.compute),
            (&mut self.publish, &other.publish),
        ] {
            mine.add(theirs).expect("histograms of the same bounds add");
        }
    }

    pub fn get(&self, name: &str) -> Option<&Histogram<u64>> {
        match name {
            "wakeup_latency" => Some(&self.wakeup_latency),
            "period" => Some(&self.period),
            "compute" => Some(&self.compute),
            "publish" => Some(&self.publish),
            _ => None,
        }
    }

    pub fn all(&self) -> [(&'static str, &Histogram<u64>); 4] {
        [
            (NAMES[0], &self.wakeup_latency),
            (NAMES[1], &self.period),
            (NAMES[2], &self.compute),
            (NAMES[3], &self.publish),
        ]
    }
}

/// The summary the report prints for one histogram, in microseconds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

/// The percentiles of one histogram in ns (all 0 while empty): the report's and the live
/// statistics' one reading.
pub fn percentiles_ns(h: &Histogram<u64>) -> HistogramStats {
    let at = |q: f64| {
        if h.is_empty() {
            0
        } else {
            h.value_at_quantile(q)
        }
    };
    HistogramStats {
        count: h.len(),
        p50_ns: at(0.50),
        p90_ns: at(0.90),
        p99_ns: at(0.99),
        p999_ns: at(0.999),
        max_ns: if h.is_empty() { 0 } else { h.max() },
    }
}

impl Summary {
    pub fn of(h: &Histogram<u64>) -> Self {
        let p = percentiles_ns(h);
        let us = |ns: u64| ns as f64 / 1000.0;
        Self {
            count: p.count,
            p50_us: us(p.p50_ns),
            p90_us: us(p.p90_ns),
            p99_us: us(p.p99_ns),
            p999_us: us(p.p999_ns),
            max_us: us(p.max_ns),
        }
    }
}
