//! `--budget wakeup_latency.p99=200us,compute.max=50us`: limits on any histogram at any
//! percentile (`p50`, `p99`, `p999` = 99.9, `p99.99`, ...) or its `max`.

use super::histograms::{Histograms, NAMES};
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    pub histogram: String,
    /// None = the maximum.
    pub quantile: Option<f64>,
    pub label: String,
    pub limit_ns: u64,
}

impl fmt::Display for Budget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{} <= {}",
            self.histogram,
            self.label,
            us(self.limit_ns)
        )
    }
}

fn us(ns: u64) -> String {
    format!("{:.1}us", ns as f64 / 1000.0)
}

/// Parses the whole list; each error names the item and what is wrong with it.
pub fn parse(text: &str) -> Result<Vec<Budget>, String> {
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|item| parse_one(item.trim()).map_err(|e| format!("budget {item:?}: {e}")))
        .collect()
}

fn parse_one(item: &str) -> Result<Budget, String> {
    let (key, value) = item
        .split_once('=')
        .ok_or("expected HISTOGRAM.PERCENTILE=TIME, e.g. wakeup_latency.p99=200us")?;
    let (histogram, label) = key
        .split_once('.')
        .ok_or("expected HISTOGRAM.PERCENTILE before '=', e.g. compute.max")?;
    if !NAMES.contains(&histogram) {
        return Err(format!(
            "unknown histogram {histogram:?} (one of {})",
            NAMES.join(", ")
        ));
    }
    let quantile = parse_percentile(label)?;
    Ok(Budget {
        histogram: histogram.to_owned(),
        quantile,
        label: label.to_owned(),
        limit_ns: parse_time_ns(value)?,
    })
}

fn parse_percentile(label: &str) -> Result<Option<f64>, String> {
    if label == "max" {
        return Ok(None);
    }
    let digits = label.strip_prefix('p').ok_or_else(|| {
        format!("percentile {label:?} must be max or p<N>, e.g. p99, p999, p99.9")
    })?;
    // p999 means 99.9 and p9999 99.99, as in the report; p99.9 is read as written. The
    // quantile is formed as digits / 10^k in one division, so p999 is exactly 0.999.
    let bad = || format!("percentile {label:?} is not a number");
    let (whole, fraction) = digits.split_once('.').unwrap_or((digits, ""));
    let (whole, fraction) = if fraction.is_empty() && whole.len() > 2 {
        whole.split_at(2)
    } else {
        (whole, fraction)
    };
    if whole.is_empty() || !(whole.chars().chain(fraction.chars())).all(|c| c.is_ascii_digit()) {
        return Err(bad());
    }
    let numerator: f64 = format!("{whole}{fraction}").parse().map_err(|_| bad())?;
    let quantile = numerator / 10f64.powi(fraction.len() as i32 + 2);
    let percent = quantile * 100.0;
    if !(percent > 0.0 && percent < 100.0) {
        return Err(format!("percentile {label:?} must lie between 0 and 100"));
    }
    Ok(Some(quantile))
}

fn parse_time_ns(value: &str) -> Result<u64, String> {
    let split = value
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .ok_or_else(|| format!("time {value:?} needs a unit: ns, us, ms or s"))?;
    let (number, unit) = value.split_at(split);
    let number: f64 = number
        .parse()
        .map_err(|_| format!("time {value:?} is not a number"))?;
    let scale = match unit {
        "ns" => 1.0,
        "us" => 1e3,
        "ms" => 1e6,
        "s" => 1e9,
        _ => return Err(format!("unit {unit:?} in {value:?}: use ns, us, ms or s")),
    };
    Ok((number * scale).round() as u64)
}

/// A budget that was exceeded, with the measured value.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    pub budget: Budget,
    pub measured_ns: u64,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "budget failed: {}.{} = {} > {}",
            self.budget.histogram,
            self.budget.label,
            us(self.measured_ns),
            us(self.budget.limit_ns)
        )
    }
}

pub fn check(budgets: &[Budget], h: &Histograms) -> Vec<Failure> {
    budgets
        .iter()
        .filter_map(|b| {
            let hist = h.get(&b.histogram)?;
            let measured_ns = match b.quantile {
                _ if hist.is_empty() => 0,
                Some(q) => hist.value_at_quantile(q),
                None => hist.max(),
            };
            (measured_ns > b.limit_ns).then(|| Failure {
                budget: b.clone(),
                measured_ns,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_example() {
        let b = parse("wakeup_latency.p99=200us,compute.max=50us").unwrap();
        assert_eq!(b[0].quantile, Some(0.99));
        assert_eq!(b[0].limit_ns, 200_000);
        assert_eq!(b[1].quantile, None);
        assert_eq!(parse("period.p999=1ms").unwrap()[0].quantile, Some(0.999));
        assert_eq!(
            parse("period.p99.99=1s").unwrap()[0].limit_ns,
            1_000_000_000
        );
    }

    #[test]
    fn names_what_is_wrong() {
        assert!(
            parse("latency.p99=1us")
                .unwrap_err()
                .contains("unknown histogram")
        );
        assert!(parse("compute.p99=5").unwrap_err().contains("needs a unit"));
        assert!(parse("compute.q5=5us").unwrap_err().contains("max or p<N>"));
        assert!(parse("compute.p99=5 min").unwrap_err().contains("unit"));
    }

    #[test]
    fn fails_only_what_is_over() {
        let mut h = Histograms::default();
        for v in [1_000, 2_000, 100_000] {
            h.compute.record(v).unwrap();
        }
        let b = parse("compute.max=50us,compute.p50=5us").unwrap();
        let f = check(&b, &h);
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].budget.label, "max");
    }
}
