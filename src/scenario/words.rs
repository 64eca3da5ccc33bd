//! The words of `rig-sim ctl INSTANCE ...`, parsed into the same actions scenarios use.
//!
//! ```text
//! set speed V            set ramp V RATE        set gimbal locked|free
//! set rotor passive      set rotor driven RAD_S set conicity X
//! kick Y_M [PSI_RAD]     reset
//! excite RMS_M_S2 [BANDWIDTH_HZ] [seed N]       excite off
//! fault TARGET KIND [PARAMETER] [for S]         clear [TARGET]
//! status               counters
//! step N                 advance S              run                    pause
//! ```
//!
//! The last four drive a lockstep run's clock (`rig-sim run --clock virtual --hold`).

use super::{Action, Limits, fault_from, rules, target_name};
use crate::rig::Rotor;

/// What a ctl request asks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    Act(Action),
    Status,
    /// The command counters on one line, for programs (`rig-probe send`, the kit).
    Counters,
    /// Drives a lockstep run's clock (held lockstep).
    Clock(ClockRequest),
}

/// `step N`, `advance S`, `run`, `pause`: what a test asks of a lockstep run's clock.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockRequest {
    /// Run this many ticks more, then hold; answered when they are done (`advance S` is
    /// the ticks of S seconds).
    Step(u64),
    /// Run free from here (as a lockstep run without `--hold`).
    Run,
    /// Hold at the current tick.
    Pause,
}

/// The most ticks one step asks for (11.6 days of simulated time at 1 kHz); `pause`
/// ends a step early.
pub const MAX_STEP_TICKS: u64 = 1_000_000_000;

pub const USAGE: &str = "set speed V | set ramp V RATE | set gimbal locked|free | \
set rotor passive | set rotor driven RAD_S | set conicity X | kick Y_M [PSI_RAD] | reset | \
excite RMS_M_S2 [BANDWIDTH_HZ] [seed N] | excite off | \
fault TARGET KIND [PARAMETER] [for S] | clear [TARGET] | status | counters | \
step N | advance S | run | pause";

fn number(word: Option<&&str>, what: &str) -> Result<f64, String> {
    let w = word.ok_or_else(|| format!("missing {what}"))?;
    let x: f64 = w
        .parse()
        .map_err(|_| format!("{what} `{w}` is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("{what} `{w}` must be finite"))
    }
}

/// The number in `word`, checked by one of the shared [`rules`].
fn value(
    word: Option<&&str>,
    what: &str,
    rule: impl Fn(f64) -> Result<f64, String>,
) -> Result<f64, String> {
    rule(number(word, what)?).map_err(|m| format!("{what}: {m}"))
}

/// Parses one request; `fault_id` is the id a new fault gets.
pub fn parse(words: &[&str], limits: &Limits, fault_id: u32) -> Result<Request, String> {
    let act = |a| Ok(Request::Act(a));
    let extra = |n: usize| -> Result<(), String> {
        match words.get(n) {
            Some(w) => Err(format!("unexpected `{w}` (usage: {USAGE})")),
            None => Ok(()),
        }
    };
    match words {
        ["status", ..] => extra(1).map(|()| Request::Status),
        ["counters", ..] => extra(1).map(|()| Request::Counters),
        ["run", ..] => extra(1).map(|()| Request::Clock(ClockRequest::Run)),
        ["pause", ..] => extra(1).map(|()| Request::Clock(ClockRequest::Pause)),
        ["step", rest @ ..] => {
            let w = rest.first().ok_or("missing the number of ticks (step N)")?;
            let n = w
                .parse::<u64>()
                .ok()
                .filter(|n| (1..=MAX_STEP_TICKS).contains(n))
                .ok_or_else(|| {
                    format!(
                        "step `{w}`: the ticks to run, a whole number from 1 to {MAX_STEP_TICKS}"
                    )
                })?;
            extra(2)?;
            Ok(Request::Clock(ClockRequest::Step(n)))
        }
        ["advance", rest @ ..] => {
            let s = value(rest.first(), "advance (s)", rules::positive)?;
            let n = rules::ticks(s, limits.rate_hz);
            if n == 0 || n > MAX_STEP_TICKS {
                return Err(format!(
                    "advance {s} s: {n} ticks at {} Hz; from one tick to {MAX_STEP_TICKS}",
                    limits.rate_hz
                ));
            }
            extra(2)?;
            Ok(Request::Clock(ClockRequest::Step(n)))
        }
        ["reset", ..] => extra(1).and_then(|()| act(Action::Reset)),
        ["set", "speed", rest @ ..] => {
            let v = value(rest.first(), "speed", |x| {
                rules::in_range(x, 0.0, limits.max_speed_m_s, "m/s")
            })?;
            extra(3)?;
            act(Action::SetSpeed { speed_m_s: v })
        }
        ["set", "ramp", rest @ ..] => {
            let to_m_s = value(rest.first(), "target speed", |x| {
                rules::in_range(x, 0.0, limits.max_speed_m_s, "m/s")
            })?;
            let rate_m_s2 = value(rest.get(1), "ramp rate (m/s^2)", rules::positive)?;
            extra(4)?;
            act(Action::Ramp { to_m_s, rate_m_s2 })
        }
        ["set", "gimbal", state, ..] => {
            extra(3)?;
            match *state {
                "locked" => act(Action::Gimbal { locked: true }),
                "free" => act(Action::Gimbal { locked: false }),
                other => Err(format!("gimbal `{other}`: expected locked or free")),
            }
        }
        ["set", "rotor", "passive", ..] => {
            extra(3).and_then(|()| act(Action::Rotor(Rotor::Passive)))
        }
        ["set", "rotor", "driven", rest @ ..] => {
            let m = limits.max_rotor_rad_s;
            let rotor_rad_s = value(rest.first(), "rotor speed", |x| {
                rules::in_range(x, -m, m, "rad/s")
            })?;
            extra(4)?;
            act(Action::Rotor(Rotor::Driven { rotor_rad_s }))
        }
        ["set", "conicity", rest @ ..] => {
            let c = value(rest.first(), "conicity", rules::positive)?;
            extra(3)?;
            act(Action::Conicity(c))
        }
        ["set", what, ..] => Err(format!(
            "cannot set `{what}`: speed, ramp, gimbal, rotor or conicity"
        )),
        ["excite", "off", ..] => {
            extra(2)?;
            act(Action::Excite {
                rms_m_s2: 0.0,
                bandwidth_hz: rules::DEFAULT_EXCITATION_BANDWIDTH_HZ,
                seed: 0,
            })
        }
        ["excite", rest @ ..] => {
            let rms = number(rest.first(), "excitation RMS (m/s^2)")?;
            let (band, after) = match rest.get(1) {
                Some(&w) if w != "seed" => (number(rest.get(1), "bandwidth (Hz)")?, 2),
                _ => (rules::DEFAULT_EXCITATION_BANDWIDTH_HZ, 1),
            };
            let (seed, used) = match rest.get(after) {
                Some(&"seed") => {
                    let w = rest.get(after + 1).ok_or("missing the seed after `seed`")?;
                    let seed = w
                        .parse::<u64>()
                        .map_err(|_| format!("seed `{w}` is not a whole number"))?;
                    (seed, after + 2)
                }
                _ => (0, after),
            };
            extra(1 + used)?;
            let (rms_m_s2, bandwidth_hz) =
                rules::excitation(rms, band, limits.rate_hz).map_err(|m| format!("excite: {m}"))?;
            act(Action::Excite {
                rms_m_s2,
                bandwidth_hz,
                seed,
            })
        }
        ["kick", rest @ ..] => {
            let (my, mp) = (limits.max_kick_y_m, limits.max_kick_psi_rad);
            let y_m = value(rest.first(), "kick y", |x| rules::in_range(x, -my, my, "m"))?;
            let psi_rad = match rest.get(1) {
                Some(_) => value(rest.get(1), "kick psi", |x| {
                    rules::in_range(x, -mp, mp, "rad")
                })?,
                None => 0.0,
            };
            extra(3)?;
            act(Action::Kick { y_m, psi_rad })
        }
        ["fault", target, kind, rest @ ..] => {
            let (parameter, rest) = match rest.first() {
                Some(w) if *w != "for" => (Some(number(Some(w), "fault parameter")?), &rest[1..]),
                _ => (None, rest),
            };
            let ticks = match rest {
                [] => None,
                ["for", s] => {
                    let s = value(Some(s), "fault duration (s)", rules::positive)?;
                    Some(rules::ticks(s, limits.rate_hz).max(1))
                }
                other => {
                    return Err(format!(
                        "unexpected `{}` (usage: fault TARGET KIND [PARAMETER] [for S])",
                        other.join(" ")
                    ));
                }
            };
            let fault = fault_from(target, kind, parameter, limits.rate_hz)?;
            act(Action::FaultOn {
                id: fault_id,
                fault,
                ticks,
            })
        }
        ["fault", ..] => Err("usage: fault TARGET KIND [PARAMETER] [for S]".into()),
        ["clear"] | ["clear", "all"] => act(Action::ClearFaults { target: None }),
        ["clear", target] => match target_name(target) {
            Some(t) => act(Action::ClearFaults { target: Some(t) }),
            None => Err(format!("unknown fault target `{target}`")),
        },
        [] => Err(format!("nothing to do (usage: {USAGE})")),
        [other, ..] => Err(format!("unknown request `{other}` (usage: {USAGE})")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{BusFault, Fault, FrameSel, Sensor, SensorFault};

    const LIMITS: Limits = Limits {
        rate_hz: 1000.0,
        max_speed_m_s: 6.0,
        max_rotor_rad_s: 327.67,
        max_kick: 0.32767,
        max_kick_y_m: 0.004,
        max_kick_psi_rad: 0.03,
    };

    fn p(s: &str) -> Result<Request, String> {
        parse(&s.split_whitespace().collect::<Vec<_>>(), &LIMITS, 9)
    }

    #[test]
    fn clock_words_parse_and_bad_ones_are_named() {
        let clock = |c| Ok(Request::Clock(c));
        assert_eq!(p("step 250"), clock(ClockRequest::Step(250)));
        assert_eq!(p("advance 0.25"), clock(ClockRequest::Step(250)));
        assert_eq!(p("run"), clock(ClockRequest::Run));
        assert_eq!(p("pause"), clock(ClockRequest::Pause));
        for (bad, needle) in [
            ("step", "missing"),
            ("step 0", "from 1"),
            ("step -3", "whole number"),
            ("step 2.5", "whole number"),
            ("step 1e99", "whole number"),
            ("step 5 more", "unexpected"),
            ("advance", "missing"),
            ("advance nan", "finite"),
            ("advance 0", "advance"),
            ("advance 0.0004", "one tick"),
            ("advance 1e12", "one tick"),
            ("pause now", "unexpected"),
        ] {
            let e = p(bad).unwrap_err();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn excite_words_parse_and_bad_ones_are_named() {
        let on = |rms_m_s2, bandwidth_hz, seed| {
            Ok(Request::Act(Action::Excite {
                rms_m_s2,
                bandwidth_hz,
                seed,
            }))
        };
        assert_eq!(p("excite 0.3"), on(0.3, 5.0, 0));
        assert_eq!(p("excite 0.3 8"), on(0.3, 8.0, 0));
        assert_eq!(p("excite 0.3 8 seed 4"), on(0.3, 8.0, 4));
        assert_eq!(p("excite 0.3 seed 4"), on(0.3, 5.0, 4));
        assert_eq!(p("excite off"), on(0.0, 5.0, 0));
        for (bad, needle) in [
            ("excite 99", "m/s^2"),
            ("excite 0.3 600", "Hz"),
            ("excite 0.3 5 seed x", "seed"),
            ("excite 0.3 5 seed", "seed"),
            ("excite 0.3 5 seed 1 more", "unexpected"),
            ("excite", "missing"),
        ] {
            let e = p(bad).unwrap_err();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn the_issue_examples_parse() {
        assert_eq!(
            p("set speed 2.5"),
            Ok(Request::Act(Action::SetSpeed { speed_m_s: 2.5 }))
        );
        assert_eq!(
            p("fault laser stuck"),
            Ok(Request::Act(Action::FaultOn {
                id: 9,
                fault: Fault::Sensor {
                    sensor: Sensor::Laser,
                    fault: SensorFault::Stuck { value: None }
                },
                ticks: None
            }))
        );
        assert_eq!(p("status"), Ok(Request::Status));
    }

    #[test]
    fn bus_faults_take_frames_and_durations() {
        assert_eq!(
            p("fault LASER delay 5 for 2"),
            Ok(Request::Act(Action::FaultOn {
                id: 9,
                fault: Fault::Bus {
                    frame: FrameSel::parse("LASER").unwrap(),
                    fault: BusFault::Delay { ticks: 5 }
                },
                ticks: Some(2000)
            }))
        );
        assert!(p("fault bus bus-off for 0.5").is_ok());
        assert_eq!(
            p("clear LASER"),
            Ok(Request::Act(Action::ClearFaults {
                target: Some(crate::faults::Name::new("LASER"))
            }))
        );
    }

    #[test]
    fn bad_requests_say_what_is_wrong() {
        assert!(p("set speed 99").unwrap_err().contains("[0, 6]"));
        assert!(p("set speed fast").unwrap_err().contains("not a number"));
        assert!(
            p("fault laser melt")
                .unwrap_err()
                .contains("unknown fault kind `melt`")
        );
        assert!(
            p("fault laser drop 0.5").is_ok(),
            "the kind tells the frame from the sensor"
        );
        assert!(
            p("fault wheel stuck")
                .unwrap_err()
                .contains("unknown sensor `wheel`")
        );
        assert!(p("fault LASER drop 1.5").unwrap_err().contains("[0, 1]"));
        assert!(p("launch").unwrap_err().contains("unknown request"));
        assert!(p("status now").unwrap_err().contains("unexpected `now`"));
    }
}
