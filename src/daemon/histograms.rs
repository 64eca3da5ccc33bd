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
        self.record_work(t);
    }

    /// Records a tick's compute and publish times only (its wake-up and period on time,
    /// counted by an [`OnTime`]).
    #[inline]
    fn record_work(&mut self, t: &TickTimes) {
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

/// As fast as possible in lockstep every wake-up is its deadline (latency 0) and every period
/// the tick's: those two histograms get the same value every tick, so they are counted here and
/// recorded in one go, not value by value (the loop's and the statistics interval's
/// histograms took eight records a tick, 5 % of such a tick: docs/performance.md).
#[derive(Clone, Copy, Debug, Default)]
pub struct OnTime {
    wakeups: u64,
    periods: u64,
}

impl OnTime {
    /// Records one tick into `h`: the whole of it, or when it is `on_time` its compute and
    /// publish times, its wake-up and period counted here.
    #[inline]
    pub fn record(&mut self, h: &mut Histograms, t: &TickTimes, on_time: bool) {
        if on_time {
            debug_assert_eq!(t.wakeup_latency, 0);
            h.record_work(t);
            self.wakeups += 1;
            self.periods += u64::from(t.period.is_some());
        } else {
            h.record(t);
        }
    }

    /// Records the ticks counted into `h` (wake-up latency 0, period `period_ns`), and starts
    /// counting again.
    pub fn record_into(&mut self, h: &mut Histograms, period_ns: u64) {
        if self.wakeups > 0 {
            h.wakeup_latency.saturating_record_n(0, self.wakeups);
        }
        if self.periods > 0 {
            h.period.saturating_record_n(period_ns, self.periods);
        }
        *self = Self::default();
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
