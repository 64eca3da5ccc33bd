//! Reaction latency: the time from a stimulus the rig produces (a sent quantity crossing a
//! threshold, e.g. `abs(laser.y) > 0.001`, or an action of a scenario or `ctl`, e.g.
//! `action kick`) to the device's answer (the first valid received
//! frame whose command satisfies a condition, e.g. `command.speed < roller.speed`). Pure: the
//! loop passes the values and times (loop time, ns) in; allocation-free once built.

use super::plan::quantity::{Binding, Received, Sent};
use hdrhistogram::Histogram;

/// Latencies kept one by one for the report (the histogram has them all).
pub const KEPT: usize = 64;
/// The longest latency the histogram tells apart, ns (an hour).
const HIGHEST_NS: u64 = 3_600_000_000_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Above,
    AtLeast,
    Below,
    AtMost,
}

impl Op {
    fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Self::Above => a > b,
            Self::AtLeast => a >= b,
            Self::Below => a < b,
            Self::AtMost => a <= b,
        }
    }

    fn text(self) -> &'static str {
        match self {
            Self::Above => ">",
            Self::AtLeast => ">=",
            Self::Below => "<",
            Self::AtMost => "<=",
        }
    }
}

/// The stimulus: `[abs(]SENT[)] OP NUMBER`, or `action KIND`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stimulus {
    Crossing {
        quantity: Sent,
        abs: bool,
        op: Op,
        threshold: f64,
    },
    /// An action of this kind done (a scenario's or `rig-sim ctl`'s; a refused one is none).
    Action(&'static str),
}

/// What the answer's value is compared with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rhs {
    Number(f64),
    Sent(Sent),
}

/// The answer: `RECEIVED OP (NUMBER | SENT)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer {
    pub quantity: Received,
    pub op: Op,
    pub rhs: Rhs,
}

fn split_op(text: &str) -> Result<(&str, Op, &str), String> {
    for (token, op) in [
        (">=", Op::AtLeast),
        ("<=", Op::AtMost),
        (">", Op::Above),
        ("<", Op::Below),
    ] {
        if let Some((a, b)) = text.split_once(token) {
            return Ok((a.trim(), op, b.trim()));
        }
    }
    Err(format!(
        "{text:?}: expected QUANTITY OP VALUE with OP one of >, >=, <, <="
    ))
}

fn sent(name: &str) -> Result<Sent, String> {
    match Binding::parse(name) {
        Some(Binding::Sent(s)) => Ok(s),
        _ => Err(format!(
            "`{name}` is not a quantity the rig sends (laser.y, roller.speed, gimbal.clamp, ...)"
        )),
    }
}

fn number(text: &str) -> Option<f64> {
    text.parse::<f64>().ok().filter(|x| x.is_finite())
}

impl Stimulus {
    /// `kinds`: the action kinds there are (`action KIND`).
    pub fn parse(text: &str, kinds: &[&'static str]) -> Result<Self, String> {
        if let Some(kind) = text.trim().strip_prefix("action ") {
            let kind = kind.trim();
            return kinds
                .iter()
                .find(|k| **k == kind)
                .map(|k| Self::Action(k))
                .ok_or_else(|| {
                    format!(
                        "stimulus {text:?}: no action kind {kind:?} (one of {})",
                        kinds.join(", ")
                    )
                });
        }
        let (lhs, op, rhs) = split_op(text)?;
        let (abs, name) = match lhs.strip_prefix("abs(").and_then(|s| s.strip_suffix(')')) {
            Some(inner) => (true, inner.trim()),
            None => (false, lhs),
        };
        let threshold = number(rhs).ok_or_else(|| {
            format!("stimulus {text:?}: {rhs:?} must be a finite number (SI units)")
        })?;
        Ok(Self::Crossing {
            quantity: sent(name).map_err(|e| format!("stimulus {text:?}: {e}"))?,
            abs,
            op,
            threshold,
        })
    }

    /// The sent quantity a crossing watches (None: an action).
    pub fn quantity(&self) -> Option<Sent> {
        match self {
            Self::Crossing { quantity, .. } => Some(*quantity),
            Self::Action(_) => None,
        }
    }

    pub fn holds(&self, value: f64) -> bool {
        match *self {
            Self::Crossing {
                abs, op, threshold, ..
            } => op.holds(if abs { value.abs() } else { value }, threshold),
            Self::Action(_) => false,
        }
    }

    pub fn text(&self) -> String {
        match *self {
            Self::Crossing {
                quantity,
                abs,
                op,
                threshold,
            } => {
                let q = Binding::Sent(quantity).name();
                let q = if abs {
                    format!("abs({q})")
                } else {
                    q.to_owned()
                };
                format!("{q} {} {threshold}", op.text())
            }
            Self::Action(kind) => format!("action {kind}"),
        }
    }
}

impl Answer {
    pub fn parse(text: &str) -> Result<Self, String> {
        let (lhs, op, rhs) = split_op(text)?;
        let quantity = match Binding::parse(lhs) {
            Some(Binding::Received(r)) => r,
            _ => {
                return Err(format!(
                    "answer {text:?}: `{lhs}` is not a command the rig receives (command.speed, command.clamp, ...)"
                ));
            }
        };
        let rhs = match number(rhs) {
            Some(x) => Rhs::Number(x),
            None => match sent(rhs) {
                Ok(q) if !Binding::Sent(q).name().starts_with("status.") => Rhs::Sent(q),
                Ok(_) => {
                    return Err(format!(
                        "answer {text:?}: `{rhs}` is a per-frame status word, not a value to compare a command with"
                    ));
                }
                Err(_) => {
                    return Err(format!(
                        "answer {text:?}: `{rhs}` is neither a finite number nor a quantity the rig sends (roller.speed, laser.y, ...)"
                    ));
                }
            },
        };
        Ok(Self { quantity, op, rhs })
    }

    pub fn text(&self) -> String {
        let rhs = match self.rhs {
            Rhs::Number(x) => x.to_string(),
            Rhs::Sent(s) => Binding::Sent(s).name().to_owned(),
        };
        format!(
            "{} {} {rhs}",
            Binding::Received(self.quantity).name(),
            self.op.text()
        )
    }
}

/// One declared reaction and its measurements.
#[derive(Clone, Debug, PartialEq)]
pub struct Reaction {
    pub name: String,
    pub stimulus: Stimulus,
    pub answer: Answer,
    /// A stimulus unanswered for this long is counted as such and the reaction re-arms.
    pub within_ns: u64,
    pub latency: Histogram<u64>,
    pub triggers: u64,
    pub answered: u64,
    pub unanswered: u64,
    /// The first latencies, ns, in order.
    pub kept: [u64; KEPT],
    /// The stimulus has been false since the last trigger (a stimulus that stays true is one
    /// trigger).
    armed: bool,
    waiting_since: Option<u64>,
}

impl Reaction {
    pub fn new(name: &str, stimulus: Stimulus, answer: Answer, within_ns: u64) -> Self {
        Self {
            name: name.to_owned(),
            stimulus,
            answer,
            within_ns,
            latency: Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("constant bounds"),
            triggers: 0,
            answered: 0,
            unanswered: 0,
            kept: [0; KEPT],
            armed: false,
            waiting_since: None,
        }
    }

    /// The stimulus quantity's value this tick, at loop time `now_ns`.
    #[inline]
    pub fn observe(&mut self, value: f64, now_ns: u64) {
        let on = self.stimulus.holds(value);
        if on && self.armed && self.waiting_since.is_none() {
            self.waiting_since = Some(now_ns);
            self.triggers += 1;
        }
        self.armed = !on;
    }

    /// An action of `kind` played at loop time `now_ns`: a trigger when this reaction waits
    /// for one and no earlier stimulus waits for its answer.
    #[inline]
    pub fn action(&mut self, kind: &str, now_ns: u64) {
        if matches!(self.stimulus, Stimulus::Action(k) if k == kind) && self.waiting_since.is_none()
        {
            self.waiting_since = Some(now_ns);
            self.triggers += 1;
        }
    }

    /// Unanswered stimuli at loop time `now_ns`.
    #[inline]
    pub fn poll(&mut self, now_ns: u64) {
        if let Some(t0) = self.waiting_since
            && now_ns.saturating_sub(t0) > self.within_ns
        {
            self.unanswered += 1;
            self.waiting_since = None;
        }
    }

    /// Whether a stimulus waits for its answer now.
    pub fn waiting(&self) -> bool {
        self.waiting_since.is_some()
    }

    /// A valid frame arrived at `at_ns` carrying `value` of the answer's quantity, with the
    /// comparison's right-hand side `rhs` now: its latency, ns, when it answers a waiting
    /// stimulus.
    #[inline]
    pub fn offer(&mut self, value: f64, rhs: f64, at_ns: u64) -> Option<u64> {
        let t0 = self.waiting_since?;
        // A frame from before the stimulus (queued after it) or past `within-ms` (taken
        // before the loop polled the reaction) is no answer.
        if at_ns < t0 || at_ns - t0 > self.within_ns || !self.answer.op.holds(value, rhs) {
            return None;
        }
        let latency = at_ns - t0;
        self.latency.saturating_record(latency.clamp(1, HIGHEST_NS));
        if let Some(slot) = self.kept.get_mut(self.answered as usize) {
            *slot = latency;
        }
        self.answered += 1;
        self.waiting_since = None;
        Some(latency)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const KINDS: [&str; 2] = ["kick", "gimbal"];

    #[test]
    fn expressions_parse_and_name_what_is_wrong() {
        let s = Stimulus::parse("abs(laser.y) > 0.001", &KINDS).unwrap();
        assert_eq!(
            s,
            Stimulus::Crossing {
                quantity: Sent::LaserY,
                abs: true,
                op: Op::Above,
                threshold: 0.001
            }
        );
        assert!(s.holds(-0.002) && !s.holds(0.0005));
        assert_eq!(s.text(), "abs(laser.y) > 0.001");
        let a = Answer::parse("command.speed < roller.speed").unwrap();
        assert_eq!(a.rhs, Rhs::Sent(Sent::RollerSpeed));
        assert_eq!(
            Answer::parse("command.speed <= 2.5").unwrap().rhs,
            Rhs::Number(2.5)
        );
        assert!(
            Stimulus::parse("laser.y = 1", &KINDS)
                .unwrap_err()
                .contains("OP one of")
        );
        assert!(
            Stimulus::parse("command.speed > 1", &KINDS)
                .unwrap_err()
                .contains("not a quantity the rig sends")
        );
        assert!(
            Stimulus::parse("laser.y > inf", &KINDS)
                .unwrap_err()
                .contains("finite")
        );
        assert!(
            Answer::parse("laser.y > 1")
                .unwrap_err()
                .contains("not a command")
        );
    }

    #[test]
    fn one_trigger_per_crossing_answered_or_not() {
        let mut r = Reaction::new(
            "brake",
            Stimulus::parse("abs(laser.y) > 0.001", &KINDS).unwrap(),
            Answer::parse("command.speed < 2.5").unwrap(),
            100 * MS,
        );
        r.observe(0.002, 0);
        assert_eq!(r.triggers, 0, "true from the start: not a crossing");
        r.observe(0.0, MS);
        r.observe(0.002, 2 * MS);
        r.observe(0.003, 3 * MS);
        assert_eq!(r.triggers, 1);
        assert_eq!(r.offer(3.0, 2.5, 10 * MS), None, "3.0 is no answer");
        assert!(
            r.offer(2.0, 2.5, MS).is_none(),
            "a frame from before the stimulus is none"
        );
        assert_eq!(r.offer(2.0, 2.5, 22 * MS), Some(20 * MS));
        assert_eq!((r.answered, r.kept[0]), (1, 20 * MS));
        r.observe(0.0, 30 * MS);
        r.observe(0.002, 40 * MS);
        assert!(
            r.offer(2.0, 2.5, 141 * MS).is_none(),
            "later than within-ms is no answer"
        );
        r.poll(140 * MS);
        assert_eq!(r.unanswered, 0);
        r.poll(141 * MS);
        assert_eq!((r.triggers, r.unanswered), (2, 1));
        assert_eq!(r.offer(2.0, 2.5, 150 * MS), None, "nothing waits");
        let mut k = Reaction::new(
            "kicked",
            Stimulus::parse("action kick", &KINDS).unwrap(),
            Answer::parse("command.speed < 2.5").unwrap(),
            100 * MS,
        );
        k.observe(1.0, 0);
        k.action("gimbal", MS);
        assert_eq!(k.triggers, 0);
        k.action("kick", 2 * MS);
        k.action("kick", 3 * MS);
        assert!(k.offer(1.0, 2.5, 12 * MS).is_some());
        assert_eq!((k.triggers, k.kept[0]), (1, 10 * MS));
    }
}
