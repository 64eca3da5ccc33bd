//! What the loop did besides ticking, for the recording's log: each scenario or `ctl` action
//! (done or refused, and why) and each fault whose time ran out. The loop hands an [`Event`]
//! over as it is (Copy, no text); the recorder thread puts it in words.

use crate::can::name::Name;
use crate::ctl::text::fault;
use crate::faults::Fault;
use crate::rig::Rotor;
use crate::scenario::Action;
use std::fmt::Write;

/// Who asked for an action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    Scenario,
    Ctl,
}

impl Source {
    pub fn name(self) -> &'static str {
        match self {
            Self::Scenario => "scenario",
            Self::Ctl => "ctl",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// An action played; `refused` says why it was not done.
    Action {
        by: Source,
        action: Action,
        refused: Option<&'static str>,
    },
    /// A fault whose duration ran out.
    FaultEnded { id: u32, fault: Fault },
    /// A received message's timeout (no valid frame for its `timeout-ms`), and the rig's
    /// reaction (`hold`, `stop`, `safe`).
    RxTimeout {
        message: Name,
        reaction: &'static str,
    },
    /// A timed-out message's commands act again.
    RxRecovered { message: Name },
}

impl Event {
    /// Who logged it: `scenario`, `ctl`, or `faults` for a fault's end.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Action { by, .. } => by.name(),
            Self::FaultEnded { .. } => "faults",
            Self::RxTimeout { .. } | Self::RxRecovered { .. } => "supervision",
        }
    }

    /// A refused action and a timeout are warnings; the rest is information.
    pub fn refused(&self) -> bool {
        matches!(
            self,
            Self::Action {
                refused: Some(_),
                ..
            } | Self::RxTimeout { .. }
        )
    }

    /// The event in words (`rate_hz` turns a fault's ticks into time).
    pub fn text(&self, rate_hz: f64) -> String {
        match *self {
            Self::Action {
                action, refused, ..
            } => {
                let mut s = action_text(&action, rate_hz);
                if let Some(why) = refused {
                    let _ = write!(s, ": refused, {why}");
                }
                s
            }
            Self::FaultEnded { id, fault: f } => {
                format!("fault {id} ended (its time was up): {}", fault(&f, rate_hz))
            }
            Self::RxTimeout { message, reaction } => {
                format!("{message} timed out (no valid frame for its timeout-ms): {reaction}")
            }
            Self::RxRecovered { message } => {
                format!("{message} recovered: its commands act again")
            }
        }
    }
}

fn action_text(a: &Action, rate_hz: f64) -> String {
    match *a {
        Action::SetSpeed { speed_m_s } => format!("speed setpoint {speed_m_s} m/s"),
        Action::Ramp { to_m_s, rate_m_s2 } => {
            format!("speed setpoint ramped to {to_m_s} m/s at {rate_m_s2} m/s^2")
        }
        Action::Gimbal { locked } => {
            format!("gimbal {}", if locked { "locked" } else { "free" })
        }
        Action::Rotor(Rotor::Passive) => "rotor passive (geared to the axle)".into(),
        Action::Rotor(Rotor::Driven { rotor_rad_s }) => {
            format!("rotor driven at {rotor_rad_s} rad/s")
        }
        Action::Kick { y_m, psi_rad } => format!("kick: y {y_m} m, psi {psi_rad} rad"),
        Action::Reset => "reset: wheelset at rest, roller stopped, encoder at 0".into(),
        Action::Conicity(c) => format!("conicity {c}"),
        Action::Excite {
            rms_m_s2,
            bandwidth_hz,
            seed,
        } if rms_m_s2 > 0.0 => format!(
            "lateral excitation {rms_m_s2} m/s^2 RMS, band-limited to {bandwidth_hz} Hz, seed {seed}"
        ),
        Action::Excite { .. } => "lateral excitation off".into(),
        Action::FaultOn {
            id,
            fault: f,
            ticks,
        } => {
            let until = match ticks {
                Some(t) => format!("for {} s", t as f64 / rate_hz),
                None => "until cleared".into(),
            };
            format!("fault {id} on: {} {until}", fault(&f, rate_hz))
        }
        Action::ClearFaults { target } => format!(
            "faults cleared on {}",
            target.as_ref().map_or("every target", |t| t.as_str())
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{Sensor, SensorFault};

    #[test]
    fn events_in_words() {
        let kick = Event::Action {
            by: Source::Scenario,
            action: Action::Kick {
                y_m: 0.001,
                psi_rad: 0.0,
            },
            refused: None,
        };
        assert_eq!(kick.text(1000.0), "kick: y 0.001 m, psi 0 rad");
        assert_eq!((kick.name(), kick.refused()), ("scenario", false));
        let refused = Event::Action {
            by: Source::Ctl,
            action: Action::SetSpeed { speed_m_s: 9.0 },
            refused: Some("above the top speed"),
        };
        assert_eq!(
            refused.text(1000.0),
            "speed setpoint 9 m/s: refused, above the top speed"
        );
        assert!(refused.refused());
        let f = Fault::Sensor {
            sensor: Sensor::Laser,
            fault: SensorFault::Dropout,
        };
        let on = Event::Action {
            by: Source::Scenario,
            action: Action::FaultOn {
                id: 3,
                fault: f,
                ticks: Some(500),
            },
            refused: None,
        };
        assert_eq!(on.text(1000.0), "fault 3 on: laser dropout for 0.5 s");
        let ended = Event::FaultEnded { id: 3, fault: f };
        assert_eq!(
            ended.text(1000.0),
            "fault 3 ended (its time was up): laser dropout"
        );
    }
}
