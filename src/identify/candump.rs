//! candump logs as recordings: the rig's sent frames (a `candump -l` log of the bus, or a
//! `--record` directory's can.log) decoded through the config's DBC and mapping, the compiled
//! plan's sent messages. One sample per frame of the message that carries `laser.y`; its
//! time from that message's `sim.tick` (unwrapped at the signal's width, over the tick rate),
//! else its `sim.time`, else the frame's timestamp; the roller speed and the gimbal's clamp
//! the latest their messages carried; the gimbal's angle a second channel at the samples whose
//! tick its message carried (the default mapping sends it every tenth). Frames the rig received (direction `R`) and
//! messages the mapping does not send are skipped; each refusal names the file and line.

use super::recording::{Recording, RecordingError, uniform_step};
use crate::can::plan::quantity::Sent;
use crate::can::plan::{CanPlan, TxMessage};
use crate::model::Gimbal;
use crate::model::rig::Rotor;
use crate::record::candump::{Direction, parse_line};
use std::collections::HashMap;

/// A log is taken as candump's when its first line is `(SECONDS.MICROS) ...`.
pub fn looks_like_candump(text: &str) -> bool {
    text.lines()
        .find(|l| !l.trim().is_empty())
        .is_some_and(|l| l.trim_start().starts_with('('))
}

/// The value of `quantity` in `m`'s frame `data` in SI (None: the message does not carry it,
/// or not on this page).
fn value(m: &TxMessage, data: &[u8], quantity: Sent) -> Option<f64> {
    let page = m.mux.as_ref().map(|x| x.codec.get_raw(data));
    m.signals
        .iter()
        .find(|s| s.quantity == quantity && (s.page.is_none() || s.page == page))
        .map(|s| {
            let v = s.codec.decode(data);
            match s.modes {
                // A rotor-mode table: 1 for driven.
                Some((_, driven)) => f64::from(u8::from(v == driven)),
                None => v / s.scale,
            }
        })
}

/// The wrap of a wrapping signal in SI (its raw range times its factor, over the scale).
fn modulus(m: &TxMessage, quantity: Sent) -> Option<f64> {
    m.signals
        .iter()
        .find(|s| s.quantity == quantity && s.wraps)
        .map(|s| 2f64.powi(s.codec.bits as i32) * s.codec.factor / s.scale)
}

/// Unwraps a wrapping counter: each value not above the last gains a turn.
struct Unwrap {
    modulus: Option<f64>,
    turns: f64,
    last: Option<f64>,
}

impl Unwrap {
    fn next(&mut self, v: f64) -> f64 {
        if let (Some(m), Some(last)) = (self.modulus, self.last)
            && v < last
        {
            self.turns += m;
        }
        self.last = Some(v);
        v + self.turns
    }
}

/// Parses a candump log of the rig's frames through `plan`; `rate_hz` is the tick rate
/// (`realtime.rate-hz`).
pub fn parse(
    name: &str,
    text: &str,
    plan: &CanPlan,
    rate_hz: f64,
) -> Result<Recording, RecordingError> {
    let fail = |line: usize, what: String| RecordingError {
        file: name.to_string(),
        line,
        what,
    };
    let carrying = |q: Sent| {
        plan.tx
            .iter()
            .position(|m| m.signals.iter().any(|s| s.quantity == q))
    };
    let laser = carrying(Sent::LaserY).ok_or_else(|| {
        fail(
            0,
            "the config's mapping sends no `laser.y`: the log cannot give the laser's reading"
                .into(),
        )
    })?;
    let speed = carrying(Sent::RollerSpeed).ok_or_else(|| {
        fail(
            0,
            "the config's mapping sends no `roller.speed`: the log cannot give the speed schedule"
                .into(),
        )
    })?;
    let laser_msg = &plan.tx[laser];
    let has = |m: &TxMessage, q: Sent| m.signals.iter().any(|s| s.quantity == q);
    let by_tick = has(laser_msg, Sent::Tick);
    let by_time = has(laser_msg, Sent::SimTime);
    let mut ticks = Unwrap {
        modulus: modulus(laser_msg, Sent::Tick),
        turns: 0.0,
        last: None,
    };
    let xi_msg = carrying(Sent::GimbalXi).filter(|&i| has(&plan.tx[i], Sent::Tick));
    let xi_modulus = xi_msg.and_then(|i| modulus(&plan.tx[i], Sent::Tick));
    // The laser's latest unwrapped tick: a gimbal frame's tick is unwrapped to the turn
    // nearest it (frames of one tick go out together).
    let mut laser_tick: Option<f64> = None;
    let mut xi_at: HashMap<i64, f64> = HashMap::new();
    let (mut time_s, mut speed_m_s, mut laser_y_m, mut tick_of, mut line_of) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut latest_speed: Option<f64> = None;
    let mut clamp: Option<(bool, usize)> = None;
    let mut driven: Option<(bool, usize)> = None;
    let mut rotor_speed = (0.0, 0usize);
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let Some(f) = parse_line(line).map_err(|e| fail(n, e))? else {
            continue;
        };
        if f.direction == Some(Direction::Received) {
            continue;
        }
        let Some(k) = plan
            .tx
            .iter()
            .position(|m| m.identity.id == f.frame.id && m.identity.extended == f.frame.extended)
        else {
            continue;
        };
        let m = &plan.tx[k];
        let data = &f.frame.data[..usize::from(f.frame.len)];
        for (q, slot) in [
            (Sent::GimbalClamp, &mut clamp),
            (Sent::RotorDriven, &mut driven),
        ] {
            if let Some(v) = value(m, data, q) {
                let on = v >= 0.5;
                match *slot {
                    None => *slot = Some((on, n)),
                    Some((was, at)) if was != on => {
                        return Err(fail(
                            n,
                            format!(
                                "{} `{}` changes here (from line {at}); split the log where it changes",
                                m.identity.name,
                                if q == Sent::GimbalClamp {
                                    "gimbal.clamp"
                                } else {
                                    "rotor.driven"
                                }
                            ),
                        ));
                    }
                    Some(_) => {}
                }
            }
        }
        if let Some(v) = value(m, data, Sent::RotorSpeed) {
            rotor_speed = (rotor_speed.0 + v, rotor_speed.1 + 1);
        }
        if k == speed
            && let Some(v) = value(m, data, Sent::RollerSpeed)
        {
            latest_speed = Some(v);
        }
        if Some(k) == xi_msg
            && let (Some(t), Some(x)) = (value(m, data, Sent::Tick), value(m, data, Sent::GimbalXi))
        {
            let unwrapped = match (xi_modulus, laser_tick) {
                (Some(w), Some(near)) => t + w * ((near - t) / w).round(),
                _ => t,
            };
            xi_at.insert(unwrapped.round() as i64, x);
        }
        if k != laser {
            continue;
        }
        let Some(y) = value(m, data, Sent::LaserY) else {
            continue;
        };
        // (The laser's frames before the first speed are not a sample yet.)
        let Some(v) = latest_speed else {
            continue;
        };
        let missing = |q: &str| {
            fail(
                n,
                format!(
                    "{} carries `laser.y` but not `{q}` on this page: the mapping must put the time on the laser's page",
                    laser_msg.identity.name
                ),
            )
        };
        let (t, tick) = if by_tick {
            let raw = value(m, data, Sent::Tick).ok_or_else(|| missing("sim.tick"))?;
            let tick = ticks.next(raw);
            laser_tick = Some(tick);
            (tick / rate_hz, Some(tick.round() as i64))
        } else if by_time {
            (
                value(m, data, Sent::SimTime).ok_or_else(|| missing("sim.time"))?,
                None,
            )
        } else {
            (f.time_us as f64 * 1e-6, None)
        };
        if let Some(&last) = time_s.last()
            && t <= last
        {
            return Err(fail(
                n,
                format!(
                    "{}: time {t} s does not advance past {last} s",
                    laser_msg.identity.name
                ),
            ));
        }
        time_s.push(t);
        laser_y_m.push(y);
        speed_m_s.push(v);
        tick_of.push(tick);
        line_of.push(n);
    }
    if time_s.len() < 10 {
        return Err(fail(
            0,
            format!(
                "{} samples of {} (after the first roller speed); the fit needs at least 10",
                time_s.len(),
                laser_msg.identity.name
            ),
        ));
    }
    let step_s = uniform_step(name, &time_s, &line_of, &laser_msg.identity.name)?;
    let gimbal = match clamp {
        Some((true, _)) => Gimbal::Locked,
        Some((false, _)) => Gimbal::Free,
        None => {
            return Err(fail(
                0,
                "the config's mapping sends no `gimbal.clamp`: the log does not say whether the gimbal was clamped".into(),
            ));
        }
    };
    let rotor = match driven {
        Some((true, _)) if rotor_speed.1 > 0 => Rotor::Driven {
            rotor_rad_s: rotor_speed.0 / rotor_speed.1 as f64,
        },
        Some((true, _)) => {
            return Err(fail(
                0,
                "the rotor is driven, and the mapping sends no `rotor.speed` to say how fast"
                    .into(),
            ));
        }
        _ => Rotor::Passive,
    };
    // The gimbal's angle at the laser's samples whose tick its message carried (NaN at the
    // others: the fit leaves them out); none when fewer than 10 match.
    let xi_rad = (gimbal == Gimbal::Free)
        .then(|| {
            tick_of
                .iter()
                .map(|t| t.and_then(|t| xi_at.get(&t).copied()).unwrap_or(f64::NAN))
                .collect::<Vec<f64>>()
        })
        .filter(|xi| xi.iter().filter(|x| x.is_finite()).count() >= 10);
    Ok(Recording {
        name: name.to_string(),
        time_s,
        speed_m_s,
        laser_y_m,
        xi_rad,
        step_s,
        gimbal,
        rotor,
    })
}
