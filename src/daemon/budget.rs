//! `--budget wakeup_latency.p99=200us,compute.max=50us`: limits on any histogram at any
//! percentile (`p50`, `p99`, `p99.9`, `p99.99`, ..., `p100` = `max`; `p999` and `p9999`, the
//! report's names for 99.9 and 99.99) or its `max`. The device under
//! test's own timing too: `rx.MSG.period.p99=12ms` (the time between valid frames of the
//! received message MSG), `rx.MSG.timeouts.max=0`, `rx.MSG.misses.max=3` (counts).

use super::histograms::{Histograms, NAMES};
use super::rx_report::{ReactionReport, RxSupervision};
use std::fmt;

/// What a received message's budget limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RxMeasure {
    /// The time between valid frames (a histogram, in ns).
    Period,
    /// Timeouts (a count).
    Timeouts,
    /// Deadline misses (a count).
    Misses,
    /// A reaction's latency, stimulus to answer (a histogram, in ns).
    Latency,
    /// A reaction's unanswered stimuli (a count).
    Unanswered,
}

impl RxMeasure {
    fn name(self) -> &'static str {
        match self {
            Self::Period => "period",
            Self::Timeouts => "timeouts",
            Self::Misses => "misses",
            Self::Latency => "latency",
            Self::Unanswered => "unanswered",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    /// The histogram's name as written (`compute`, `rx.DRIVE_CMD.period`, ...).
    pub histogram: String,
    /// A received message's measure (None: one of the loop's histograms).
    pub rx: Option<(String, RxMeasure)>,
    /// None = the maximum.
    pub quantile: Option<f64>,
    pub label: String,
    /// ns, or a count for `timeouts` and `misses`.
    pub limit_ns: u64,
}

impl Budget {
    fn is_count(&self) -> bool {
        matches!(
            self.rx,
            Some((
                _,
                RxMeasure::Timeouts | RxMeasure::Misses | RxMeasure::Unanswered
            ))
        )
    }

    fn value(&self, v: u64) -> String {
        if self.is_count() {
            v.to_string()
        } else {
            us(v)
        }
    }
}

impl fmt::Display for Budget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{} <= {}",
            self.histogram,
            self.label,
            self.value(self.limit_ns)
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
    if let Some(rest) = key.strip_prefix("rx.") {
        return parse_rx(rest, value);
    }
    if let Some(rest) = key.strip_prefix("reaction.") {
        return parse_reaction(rest, value);
    }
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
        rx: None,
        quantile,
        label: label.to_owned(),
        limit_ns: parse_time_ns(value)?,
    })
}

/// `MSG.period.pNN=TIME`, `MSG.timeouts.max=N`, `MSG.misses.max=N` (a DBC name has no dot).
fn parse_rx(rest: &str, value: &str) -> Result<Budget, String> {
    let bad = || {
        "expected rx.MESSAGE.period.PERCENTILE=TIME, rx.MESSAGE.timeouts.max=N or rx.MESSAGE.misses.max=N"
            .to_owned()
    };
    // A DBC name has no dot: the message's name ends at the first, the measure at the next,
    // and the rest is the percentile (p99.9 has a dot of its own).
    let (message, rest) = rest.split_once('.').ok_or_else(bad)?;
    let (measure, label) = rest.split_once('.').ok_or_else(bad)?;
    if message.is_empty() {
        return Err(bad());
    }
    let measure = match measure {
        "period" => RxMeasure::Period,
        "timeouts" => RxMeasure::Timeouts,
        "misses" => RxMeasure::Misses,
        other => {
            return Err(format!(
                "unknown measure {other:?} of a received message (period, timeouts or misses)"
            ));
        }
    };
    let (quantile, limit_ns) = match measure {
        RxMeasure::Period => (parse_percentile(label)?, parse_time_ns(value)?),
        _ if label != "max" => {
            return Err(format!(
                "{} is a count: only {}.max=N",
                measure.name(),
                measure.name()
            ));
        }
        _ => (
            None,
            value
                .parse::<u64>()
                .map_err(|_| format!("{value:?}: a count, a whole number"))?,
        ),
    };
    Ok(Budget {
        histogram: format!("rx.{message}.{}", measure.name()),
        rx: Some((message.to_owned(), measure)),
        quantile,
        label: label.to_owned(),
        limit_ns,
    })
}

/// `NAME.pNN=TIME`, `NAME.max=TIME` (the latency), `NAME.unanswered.max=N`.
fn parse_reaction(rest: &str, value: &str) -> Result<Budget, String> {
    let bad = || {
        "expected reaction.NAME.PERCENTILE=TIME (or .max) or reaction.NAME.unanswered.max=N"
            .to_owned()
    };
    let (name, rest) = rest.split_once('.').ok_or_else(bad)?;
    let (measure, label) = match rest.strip_prefix("unanswered.") {
        Some(label) => (RxMeasure::Unanswered, label),
        None => (RxMeasure::Latency, rest),
    };
    if name.is_empty() {
        return Err(bad());
    }
    let (quantile, limit_ns) = match measure {
        RxMeasure::Unanswered if label != "max" => {
            return Err("unanswered is a count: only unanswered.max=N".into());
        }
        RxMeasure::Unanswered => (
            None,
            value
                .parse::<u64>()
                .map_err(|_| format!("{value:?}: a count, a whole number"))?,
        ),
        _ => (parse_percentile(label)?, parse_time_ns(value)?),
    };
    Ok(Budget {
        histogram: match measure {
            RxMeasure::Unanswered => format!("reaction.{name}.unanswered"),
            _ => format!("reaction.{name}"),
        },
        rx: Some((name.to_owned(), measure)),
        quantile,
        label: label.to_owned(),
        limit_ns,
    })
}

/// Every received message a budget names must be supervised in this run's mapping, and every
/// reaction declared.
pub fn check_names(
    budgets: &[Budget],
    supervised: &[&str],
    reactions: &[&str],
) -> Result<(), String> {
    for b in budgets {
        if let Some((name, RxMeasure::Latency | RxMeasure::Unanswered)) = &b.rx {
            if !reactions.contains(&name.as_str()) {
                return Err(format!(
                    "--budget {}.{}: no reaction {name} in the mapping (declared: {})",
                    b.histogram,
                    b.label,
                    if reactions.is_empty() {
                        "none".to_owned()
                    } else {
                        reactions.join(", ")
                    }
                ));
            }
            continue;
        }
        if let Some((name, _)) = &b.rx
            && !supervised.contains(&name.as_str())
        {
            return Err(format!(
                "--budget {}.{}: no supervised received message {name} in the mapping ({})",
                b.histogram,
                b.label,
                if supervised.is_empty() {
                    "it supervises none: a received message needs a cycle or timeout-ms".to_owned()
                } else {
                    format!("supervised: {}", supervised.join(", "))
                }
            ));
        }
    }
    Ok(())
}

/// `max`, or `pN` for N percent with 0 < N <= 100 as written (`p50`, `p99.9`, `p99.99`;
/// `p100` is the maximum), or the report's names `p999` (99.9 %) and `p9999` (99.99 %).
/// Anything else is refused by name: `p101`, `p200` and `p1000` are not read as 10.1, 20 and
/// 10.00 %.
fn parse_percentile(label: &str) -> Result<Option<f64>, String> {
    if label == "max" {
        return Ok(None);
    }
    let digits = label.strip_prefix('p').ok_or_else(|| {
        format!("percentile {label:?} must be max or p<N>, e.g. p99, p99.9, p100 (the maximum)")
    })?;
    // The report's field names p999 and p9999, exactly 0.999 and 0.9999.
    let (whole, fraction) = match digits {
        "999" => ("99", "9"),
        "9999" => ("99", "99"),
        _ => digits.split_once('.').unwrap_or((digits, "")),
    };
    let bad = || {
        format!(
            "percentile {} is not a number (p<N>, N a percentage: p99, p99.9)",
            crate::echo::Quoted(label)
        )
    };
    if whole.is_empty()
        || fraction.len() > 6
        || !(whole.chars().chain(fraction.chars())).all(|c| c.is_ascii_digit())
        || (digits.contains('.') && fraction.is_empty())
    {
        return Err(bad());
    }
    // Formed as digits / 10^k in one division, so p99.9 is exactly 0.999.
    let numerator: f64 = format!("{whole}{fraction}").parse().map_err(|_| bad())?;
    let quantile = numerator / 10f64.powi(fraction.len() as i32 + 2);
    if !(quantile > 0.0 && quantile <= 1.0) {
        return Err(format!(
            "percentile {label:?}: N must lie in (0, 100] percent (p100 is the maximum; p999 and p9999 name 99.9 and 99.99)"
        ));
    }
    // p100: the maximum itself.
    Ok((quantile < 1.0).then_some(quantile))
}

fn parse_time_ns(value: &str) -> Result<u64, String> {
    let split = value
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .ok_or_else(|| format!("time {value:?} needs a unit: ns, us, ms or s"))?;
    let (number, unit) = value.split_at(split);
    let number: f64 = number
        .parse()
        .map_err(|_| format!("time {} is not a number", crate::echo::Quoted(value)))?;
    let scale = match unit {
        "ns" => 1.0,
        "us" => 1e3,
        "ms" => 1e6,
        "s" => 1e9,
        _ => return Err(format!("unit {unit:?} in {value:?}: use ns, us, ms or s")),
    };
    Ok((number * scale).round() as u64)
}

/// A budget that was exceeded, with the measured value (or why nothing was measured).
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    pub budget: Budget,
    pub measured_ns: u64,
    /// Nothing to hold to the budget: the device sent no valid frame, no stimulus came.
    pub nothing: Option<&'static str>,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(why) = self.nothing {
            return write!(
                f,
                "budget failed: {}.{}: {why}",
                self.budget.histogram, self.budget.label
            );
        }
        write!(
            f,
            "budget failed: {}.{} = {} > {}",
            self.budget.histogram,
            self.budget.label,
            self.budget.value(self.measured_ns),
            self.budget.value(self.budget.limit_ns)
        )
    }
}

pub fn check(
    budgets: &[Budget],
    h: &Histograms,
    rx: &[RxSupervision],
    reactions: &[ReactionReport],
) -> Vec<Failure> {
    budgets
        .iter()
        .filter_map(|b| check_one(b, h, rx, reactions))
        .collect()
}

fn check_one(
    b: &Budget,
    h: &Histograms,
    rx: &[RxSupervision],
    reactions: &[ReactionReport],
) -> Option<Failure> {
    let over = |measured_ns: u64| {
        (measured_ns > b.limit_ns).then(|| Failure {
            budget: b.clone(),
            measured_ns,
            nothing: None,
        })
    };
    let nothing = |why: &'static str| {
        Some(Failure {
            budget: b.clone(),
            measured_ns: 0,
            nothing: Some(why),
        })
    };
    let hist = match &b.rx {
        None => h.get(&b.histogram)?,
        Some((name, measure @ (RxMeasure::Latency | RxMeasure::Unanswered))) => {
            // A reaction never stimulated has measured nothing: no pass.
            let Some(r) = reactions.iter().find(|r| &r.name == name) else {
                return nothing("the run measured no reactions (CAN off?)");
            };
            if r.triggers == 0 {
                return nothing("no stimulus came: nothing was measured");
            }
            if *measure == RxMeasure::Unanswered {
                return over(r.unanswered);
            }
            if r.latency.is_empty() {
                return nothing("no stimulus was answered");
            }
            &r.latency
        }
        Some((name, measure)) => {
            // A device that never sent a valid frame has not met its timing.
            let Some(s) = rx.iter().find(|s| &s.name == name) else {
                return nothing("the run supervised no received messages (CAN off?)");
            };
            if !s.started {
                return nothing("no valid frame received: the device was not supervised");
            }
            match measure {
                RxMeasure::Timeouts => return over(s.timeouts),
                RxMeasure::Misses => return over(s.misses),
                _ if s.period.is_empty() => return nothing("one valid frame: no interval"),
                _ => &s.period,
            }
        }
    };
    over(match b.quantile {
        _ if hist.is_empty() => 0,
        Some(q) => hist.value_at_quantile(q),
        None => hist.max(),
    })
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
    fn parses_the_device_budgets() {
        let b =
            parse("rx.DRIVE_CMD.period.p99=12ms,rx.DRIVE_CMD.timeouts.max=0,rx.A_B.misses.max=3")
                .unwrap();
        assert_eq!(b[0].rx, Some(("DRIVE_CMD".into(), RxMeasure::Period)));
        assert_eq!((b[0].quantile, b[0].limit_ns), (Some(0.99), 12_000_000));
        assert_eq!(b[1].rx, Some(("DRIVE_CMD".into(), RxMeasure::Timeouts)));
        assert_eq!((b[1].quantile, b[1].limit_ns), (None, 0));
        assert_eq!(b[2].histogram, "rx.A_B.misses");
        assert!(
            parse("rx.X.timeouts.p99=1")
                .unwrap_err()
                .contains("a count")
        );
        assert!(
            parse("rx.X.late.max=1")
                .unwrap_err()
                .contains("unknown measure")
        );
        assert!(
            parse("rx.period.p99=1ms")
                .unwrap_err()
                .contains("expected rx.MESSAGE")
        );
        assert!(
            parse("rx.X.timeouts.max=1ms")
                .unwrap_err()
                .contains("whole number")
        );
        let e = check_names(&b, &["OTHER"], &[]).unwrap_err();
        assert!(e.contains("DRIVE_CMD") && e.contains("OTHER"), "{e}");
        let r =
            parse("reaction.brake.p99=50ms,reaction.brake.unanswered.max=0,reaction.brake.max=1s")
                .unwrap();
        assert_eq!(r[0].rx, Some(("brake".into(), RxMeasure::Latency)));
        assert_eq!(
            (r[0].histogram.as_str(), r[0].quantile),
            ("reaction.brake", Some(0.99))
        );
        assert_eq!(r[1].rx, Some(("brake".into(), RxMeasure::Unanswered)));
        assert_eq!((r[2].quantile, r[2].limit_ns), (None, 1_000_000_000));
        assert!(
            parse("reaction.brake.unanswered.p50=1")
                .unwrap_err()
                .contains("a count")
        );
        assert!(
            parse("reaction.p99=1ms")
                .unwrap_err()
                .contains("expected reaction.NAME")
        );
        let e = check_names(&r, &[], &["lock"]).unwrap_err();
        assert!(e.contains("no reaction brake") && e.contains("lock"), "{e}");
    }

    /// The device's budgets against a message's measures, and a silent device failing them.
    #[test]
    fn device_budgets_fail_on_what_is_over_and_on_nothing_measured() {
        use crate::can::supervision::{OnTimeout, Rule, Supervisor};
        let rule = Rule {
            cycle_ns: Some(10_000_000),
            tolerance_ns: 1_000_000,
            timeout_ns: 30_000_000,
            on_timeout: OnTimeout::Hold,
            recover_after: 1,
            grace_ns: 0,
        };
        let mut s = Supervisor::new(rule);
        for at_ms in [0, 10, 20, 32, 42, 80] {
            s.valid_frame(at_ms * 1_000_000, 0);
        }
        let report = |s: &Supervisor, started| RxSupervision {
            name: "CMD".into(),
            rule,
            period: s.period.clone(),
            misses: s.misses,
            timeouts: s.timeouts,
            recoveries: s.recoveries,
            held_back: 0,
            timed_out: false,
            started,
            timeouts_at_s: vec![],
            recovered_at_s: vec![],
        };
        let b = parse(
            "rx.CMD.misses.max=1,rx.CMD.timeouts.max=0,rx.CMD.period.max=40ms,rx.CMD.period.p50=11ms",
        )
        .unwrap();
        let f = check(&b, &Histograms::default(), &[report(&s, true)], &[]);
        let failed: Vec<String> = f.iter().map(|x| x.to_string()).collect();
        assert_eq!(
            failed,
            [
                "budget failed: rx.CMD.misses.max = 2 > 1",
                "budget failed: rx.CMD.timeouts.max = 1 > 0",
            ],
            "the 38 ms gap is a miss and a timeout; max {} ms",
            s.period.max() as f64 * 1e-6
        );
        let silent = check(
            &b,
            &Histograms::default(),
            &[report(&Supervisor::new(rule), false)],
            &[],
        );
        assert_eq!(silent.len(), 4, "{silent:?}");
        assert!(silent[0].to_string().contains("no valid frame received"));
        let none = check(&b, &Histograms::default(), &[], &[]);
        assert!(none[0].to_string().contains("CAN off?"), "{}", none[0]);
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

    /// Percentiles are numbers: p100 is the maximum, p101 / p200 / p1000 are refused (they
    /// were read as 10.1, 20 and 10.00 %, so `compute.p100=3us` passed a 3.5 ms maximum).
    #[test]
    fn percentiles_are_numbers_up_to_100() {
        let q = |label: &str| parse(&format!("compute.{label}=1ms")).map(|b| b[0].quantile);
        assert_eq!(q("p100"), Ok(None), "p100 is the maximum");
        assert_eq!(q("p50"), Ok(Some(0.5)));
        assert_eq!(q("p99.9"), Ok(Some(0.999)));
        assert_eq!(q("p99.99"), Ok(Some(0.9999)));
        assert_eq!(q("p999"), Ok(Some(0.999)), "the report's name");
        assert_eq!(q("p9999"), Ok(Some(0.9999)), "the report's name");
        assert_eq!(q("p1"), Ok(Some(0.01)));
        for bad in [
            "p101", "p200", "p1000", "p0", "p100.5", "p99.", "p-5", "p", "p1e2",
        ] {
            let e = q(bad).unwrap_err();
            assert!(e.contains(bad), "{bad}: {e}");
        }
        for key in ["rx.DRIVE_CMD.period.p101=1ms", "reaction.brake.p200=1ms"] {
            assert!(parse(key).is_err(), "{key}");
        }
        // p100 on the device budgets is their maximum too.
        assert_eq!(
            parse("rx.DRIVE_CMD.period.p100=1ms").unwrap()[0].quantile,
            None
        );
    }

    #[test]
    fn fails_only_what_is_over() {
        let mut h = Histograms::default();
        for v in [1_000, 2_000, 100_000] {
            h.compute.record(v).unwrap();
        }
        let b = parse("compute.max=50us,compute.p50=5us").unwrap();
        let f = check(&b, &h, &[], &[]);
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].budget.label, "max");
    }
}
