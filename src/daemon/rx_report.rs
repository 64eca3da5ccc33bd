//! The device under test's side of the report: each supervised received message's cycle,
//! deadline misses, timeouts and recoveries, and each E2E-protected one's receive statuses.

use super::histograms::Summary;
use crate::can::e2e::{Profile, Status};
use crate::can::plan::CanPlan;
use crate::can::supervision::Rule;
use hdrhistogram::Histogram;
use serde_json::{Value, json};
use std::fmt::Write;

/// One supervised received message at the end of the run.
#[derive(Clone, Debug)]
pub struct RxSupervision {
    pub name: String,
    pub rule: Rule,
    /// Simulated time between valid frames, ns.
    pub period: Histogram<u64>,
    pub misses: u64,
    pub timeouts: u64,
    pub recoveries: u64,
    pub held_back: u64,
    /// Timed out at the end of the run.
    pub timed_out: bool,
    /// Whether a valid frame came at all.
    pub started: bool,
    /// Simulated times of the first timeouts and of the recoveries after them (None: none).
    pub timeouts_at_s: Vec<f64>,
    pub recovered_at_s: Vec<Option<f64>>,
}

impl RxSupervision {
    pub fn of(plan: &CanPlan) -> Vec<Self> {
        plan.rx
            .iter()
            .filter_map(|m| {
                let s = m.supervisor.as_ref()?;
                let kept = (s.timeouts as usize).min(s.timeout_at_ns.len());
                Some(Self {
                    name: m.identity.name.clone(),
                    rule: s.rule,
                    period: s.period.clone(),
                    misses: s.misses,
                    timeouts: s.timeouts,
                    recoveries: s.recoveries,
                    held_back: s.held_back,
                    timed_out: s.timed_out,
                    started: s.started(),
                    timeouts_at_s: s.timeout_at_ns[..kept].iter().map(|t| s_of(*t)).collect(),
                    recovered_at_s: s.recovered_at_ns[..kept]
                        .iter()
                        .map(|t| (*t != 0).then(|| s_of(*t)))
                        .collect(),
                })
            })
            .collect()
    }

    pub fn json(&self) -> Value {
        let ms = |ns: u64| ns as f64 * 1e-6;
        json!({
            "message": self.name,
            "cycle_ms": self.rule.cycle_ns.map(ms),
            "tolerance_ms": ms(self.rule.tolerance_ns),
            "timeout_ms": ms(self.rule.timeout_ns),
            "on_timeout": self.rule.on_timeout.name(),
            "recover_after": self.rule.recover_after,
            "period": Summary::of(&self.period),
            "misses": self.misses,
            "timeouts": self.timeouts,
            "timeouts_at_s": self.timeouts_at_s,
            "recovered_at_s": self.recovered_at_s,
            "recoveries": self.recoveries,
            "held_back": self.held_back,
            "timed_out": self.timed_out,
            "received_valid": self.started,
        })
    }

    /// The report's line for this message.
    pub fn line(&self) -> String {
        let mut out = format!("  supervised {}: ", self.name);
        if !self.started {
            out.push_str("no valid frame received (not supervised until the first)");
            return out;
        }
        let p = Summary::of(&self.period);
        let ms = |us: f64| us * 1e-3;
        let _ = write!(
            out,
            "period [ms] p50 {:.3}, p99 {:.3}, max {:.3} over {} intervals",
            ms(p.p50_us),
            ms(p.p99_us),
            ms(p.max_us),
            p.count
        );
        if let Some(c) = self.rule.cycle_ns {
            let _ = write!(
                out,
                " (cycle {} ms); {} deadline misses (later than {} ms)",
                c as f64 * 1e-6,
                self.misses,
                (c + self.rule.tolerance_ns) as f64 * 1e-6
            );
        }
        let _ = write!(
            out,
            "; {} timeouts ({} ms, {})",
            self.timeouts,
            self.rule.timeout_ns as f64 * 1e-6,
            self.rule.on_timeout.name()
        );
        for (at, back) in self.timeouts_at_s.iter().zip(&self.recovered_at_s) {
            let _ = write!(out, ", at {at:.3} s");
            if let Some(b) = back {
                let _ = write!(out, " recovered {b:.3} s");
            }
        }
        if self.timed_out {
            out.push_str(", timed out at the end");
        }
        out
    }
}

fn s_of(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// The E2E receive statuses of a protected received message, for its report entry.
pub fn e2e_json(profile: &Profile, counts: &[u64; 4]) -> Value {
    let mut v = json!({ "profile": profile_name(profile) });
    for s in Status::ALL {
        v[s.name()] = json!(counts[s as usize]);
    }
    v
}

pub fn profile_name(p: &Profile) -> &'static str {
    match p {
        Profile::P01 { .. } => "P01",
        Profile::P02 { .. } => "P02",
        Profile::P05 { .. } => "P05",
    }
}

/// One reaction latency at the end of the run.
#[derive(Clone, Debug)]
pub struct ReactionReport {
    pub name: String,
    pub stimulus: String,
    pub answer: String,
    pub within_ms: f64,
    /// Stimulus to answer, ns.
    pub latency: Histogram<u64>,
    pub triggers: u64,
    pub answered: u64,
    pub unanswered: u64,
    /// The first latencies, ms, in order.
    pub latencies_ms: Vec<f64>,
}

impl ReactionReport {
    pub fn of(plan: &CanPlan) -> Vec<Self> {
        plan.reactions
            .iter()
            .map(|r| Self {
                name: r.name.clone(),
                stimulus: r.stimulus.text(),
                answer: r.answer.text(),
                within_ms: r.within_ns as f64 * 1e-6,
                latency: r.latency.clone(),
                triggers: r.triggers,
                answered: r.answered,
                unanswered: r.unanswered,
                latencies_ms: r.kept[..(r.answered as usize).min(r.kept.len())]
                    .iter()
                    .map(|ns| *ns as f64 * 1e-6)
                    .collect(),
            })
            .collect()
    }

    pub fn json(&self) -> Value {
        json!({
            "name": self.name,
            "stimulus": self.stimulus,
            "answer": self.answer,
            "within_ms": self.within_ms,
            "triggers": self.triggers,
            "answered": self.answered,
            "unanswered": self.unanswered,
            "latency": Summary::of(&self.latency),
            "latencies_ms": self.latencies_ms,
        })
    }

    pub fn line(&self) -> String {
        let p = Summary::of(&self.latency);
        format!(
            "reaction {}: {} -> {}: {} stimuli, {} answered, {} unanswered within {} ms; latency [ms] p50 {:.3}, p99 {:.3}, max {:.3}",
            self.name,
            self.stimulus,
            self.answer,
            self.triggers,
            self.answered,
            self.unanswered,
            self.within_ms,
            p.p50_us * 1e-3,
            p.p99_us * 1e-3,
            p.max_us * 1e-3
        )
    }
}
