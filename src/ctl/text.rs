//! What the daemon answers: the change a request made, or the status, in words.

use crate::faults::{BusFault, Fault, SensorFault};
use crate::rig::Rotor;
use crate::scenario::Action;
use crate::scenario::words::{ClockRequest, Request};
use crate::telemetry::{Reply, Snapshot};
use std::fmt::Write;

pub fn fault(f: &Fault, rate_hz: f64) -> String {
    let what = match f {
        Fault::Sensor { fault, .. } => match *fault {
            SensorFault::Stuck { value: Some(v) } => format!(" at {v}"),
            SensorFault::Stuck { value: None } => " at its last reading".into(),
            SensorFault::Offset { value } => format!(" by {value}"),
            SensorFault::Gain { factor } => format!(" x{factor}"),
            SensorFault::Noise { sigma } => format!(", sigma {sigma}"),
            SensorFault::Dropout => String::new(),
            SensorFault::Saturation { limit } => format!(" at ±{limit}"),
        },
        Fault::Bus { fault, .. } => match *fault {
            BusFault::Drop { share } => format!(" {:.1} % of sends", share * 100.0),
            BusFault::Delay { ticks } => format!(" by {} ms", ticks as f64 * 1e3 / rate_hz),
            BusFault::Stop | BusFault::BusOff => String::new(),
        },
    };
    format!("{} {}{what}", f.target(), f.kind())
}

fn rotor(s: &Snapshot) -> String {
    if s.rotor_driven {
        format!("driven at {:.2} rad/s", s.rotor_rad_s)
    } else {
        format!("passive ({:.2} rad/s)", s.rotor_rad_s)
    }
}

fn gimbal(s: &Snapshot) -> &'static str {
    if s.gimbal_locked { "locked" } else { "free" }
}

fn active_faults(s: &Snapshot, rate_hz: f64) -> String {
    let list: Vec<String> = s
        .faults
        .iter()
        .flatten()
        .map(|a| {
            let until = match a.until_tick {
                Some(t) => format!("until t = {:.3} s", t as f64 / rate_hz),
                None => "until cleared".into(),
            };
            format!("{} (id {}, {until})", fault(&a.fault, rate_hz), a.id)
        })
        .collect();
    if list.is_empty() {
        "none".into()
    } else {
        list.join("; ")
    }
}

/// The answer to `request` given the loop's reply.
pub fn describe(request: &Request, reply: &Reply, rate_hz: f64) -> String {
    let (b, a) = (&reply.before, &reply.after);
    let at = format!("at t = {:.3} s (tick {})", a.sim_time_s, a.tick);
    let action = match (request, reply.outcome) {
        (Request::Clock(r), _) => return clock(r, reply),
        (_, Err(why)) => return format!("refused {at}: {why}"),
        (Request::Status, Ok(())) => return status(a, rate_hz),
        (Request::Counters, Ok(())) => return counters(a),
        (Request::Act(action), Ok(())) => action,
    };
    match *action {
        Action::SetSpeed { .. } => format!(
            "speed setpoint {:.3} -> {:.3} m/s {at} (roller at {:.3} m/s)",
            b.setpoint_m_s, a.setpoint_m_s, a.speed_m_s
        ),
        Action::Ramp { to_m_s, rate_m_s2 } => format!(
            "ramping the speed setpoint from {:.3} to {to_m_s:.3} m/s at {rate_m_s2} m/s^2 {at}",
            a.setpoint_m_s
        ),
        Action::Gimbal { .. } => format!("gimbal {} -> {} {at}", gimbal(b), gimbal(a)),
        Action::Rotor(r) => format!(
            "rotor {} -> {} {at}",
            rotor(b),
            match r {
                Rotor::Passive => "passive (geared to the axle)".to_string(),
                Rotor::Driven { rotor_rad_s } => format!("driven at {rotor_rad_s:.2} rad/s"),
            }
        ),
        Action::Kick { y_m, psi_rad } => format!(
            "kicked by y {y_m} m, psi {psi_rad} rad {at}: y {:.6} -> {:.6} m, psi {:.6} -> {:.6} rad",
            b.y_m, a.y_m, b.psi_rad, a.psi_rad
        ),
        Action::Reset => format!("reset {at}: wheelset at rest, roller stopped, encoder at 0"),
        Action::Conicity(_) => format!("conicity {} -> {} {at}", b.conicity, a.conicity),
        Action::Excite {
            rms_m_s2,
            bandwidth_hz,
            seed,
        } => {
            if rms_m_s2 > 0.0 {
                format!(
                    "lateral excitation on {at}: {rms_m_s2} m/s^2 RMS, band-limited to {bandwidth_hz} Hz, seed {seed}"
                )
            } else {
                format!("lateral excitation off {at}")
            }
        }
        Action::FaultOn { fault: f, .. } => format!(
            "fault on {at}: {}; active faults: {}",
            fault(&f, rate_hz),
            active_faults(a, rate_hz)
        ),
        Action::ClearFaults { target } => {
            let n = b.faults.iter().flatten().count() - a.faults.iter().flatten().count();
            format!(
                "cleared {n} fault(s) on {} {at}; active faults: {}",
                target.as_ref().map_or("every target", |t| t.as_str()),
                active_faults(a, rate_hz)
            )
        }
    }
}

/// The answer to `step`, `advance`, `run`, `pause`. Its first words, `tick=N sim_time_s=T`,
/// are for programs (the kit's `Rig.step`): the tick and time the loop stands at.
fn clock(r: &ClockRequest, reply: &Reply) -> String {
    let (b, a) = (&reply.before, &reply.after);
    let at = format!("tick={} sim_time_s={:.6}", a.tick, a.sim_time_s);
    match (r, reply.outcome) {
        (ClockRequest::Step(n), Ok(())) => {
            format!("{at} held: stepped {n} tick(s) from tick {}", b.tick)
        }
        (ClockRequest::Step(n), Err(why)) => format!(
            "{at} step of {n} tick(s) from tick {} not done ({} run): {why}",
            b.tick,
            a.tick - b.tick
        ),
        (_, Err(why)) => format!("{at} refused: {why}"),
        (ClockRequest::Run, Ok(())) => format!("{at} running free"),
        (ClockRequest::Pause, Ok(())) => format!("{at} held"),
    }
}

/// `rig-sim ctl INSTANCE counters`: one line of `name=value` words, for programs that must
/// learn whether a command they sent was taken (docs/clients.md): the tick, the commands the
/// loop applied and the rig refused (the plant guard, a kick beyond a stop), all and those
/// of iceoryx2 alone, and those rejected (CAN, iceoryx2: out of range or malformed); the
/// frames the CAN thread has received (each one queued for the loop's next tick); and the
/// valid frames a recovering supervised message held back.
pub fn counters(s: &Snapshot) -> String {
    let c = &s.counters;
    format!(
        "tick={} applied={} refused={} applied-ipc={} refused-ipc={} rejected-can={} rejected-ipc={} received-can={} held-back-can={}",
        s.tick,
        c.commands_applied,
        c.commands_refused,
        c.commands_applied_ipc,
        c.commands_refused_ipc,
        c.rejected_can(),
        c.commands_rejected_ipc,
        s.can_received,
        c.commands_held_back
    )
}

/// `rig-sim ctl INSTANCE status`.
pub fn status(s: &Snapshot, rate_hz: f64) -> String {
    let c = &s.counters;
    let f = &s.fault_counts;
    let mut out = String::new();
    let _ = writeln!(out, "t = {:.3} s, tick {}", s.sim_time_s, s.tick);
    match s.hold_until {
        Some(t) if t <= s.tick => {
            let _ = writeln!(out, "clock held (`step N`, `advance S` or `run` go on)");
        }
        Some(t) => {
            let _ = writeln!(out, "clock stepping to tick {t}, held there");
        }
        None => {}
    }
    let _ = writeln!(
        out,
        "roller {:.3} m/s, setpoint {:.3} m/s{}",
        s.speed_m_s,
        s.setpoint_m_s,
        if s.ramping { " (ramping)" } else { "" }
    );
    let _ = writeln!(
        out,
        "gimbal {}, rotor {}, conicity {}",
        gimbal(s),
        rotor(s),
        s.conicity
    );
    let _ = writeln!(
        out,
        "wheelset y {:.6} m, psi {:.6} rad, gimbal xi {:.6} rad",
        s.y_m, s.psi_rad, s.xi_rad
    );
    if s.plant_faults > 0 {
        let _ = writeln!(
            out,
            "plant faults {} (trips of the plant guard)",
            s.plant_faults
        );
    }
    if let Some(t) = &s.plant_fault {
        let _ = writeln!(
            out,
            "PLANT FAULT since {:.3} s: {}; the roller comes to rest, speed and kick commands are refused until a reset",
            t.sim_time_s,
            t.breach.describe()
        );
    }
    if s.climb.peak_y_over_q > 0.0 {
        let _ = writeln!(
            out,
            "flange contact: windowed peak Y/Q {:.3}, flange-climb risk events {}, instantaneous peak Y/Q {:.3}{}",
            s.climb.peak_windowed_y_over_q,
            s.climb.events,
            s.climb.peak_y_over_q,
            if s.flange_climb_risk {
                " (over Nadal's limit now)"
            } else {
                ""
            }
        );
    }
    for r in s.rx.iter().flatten() {
        let mut line = format!(
            "rx {}: {} intervals (longest {:.3} ms), {} deadline misses, {} timeouts{}",
            r.name,
            r.intervals,
            r.max_interval_ns as f64 * 1e-6,
            r.misses,
            r.timeouts,
            if r.timed_out { ", TIMED OUT now" } else { "" }
        );
        if r.e2e != [0; 4] {
            let [ok, repeated, wrong, error] = r.e2e;
            let _ = write!(
                line,
                "; E2E ok {ok}, repeated {repeated}, wrong sequence {wrong}, error {error}"
            );
        }
        let _ = writeln!(out, "{line}");
    }
    for r in s.reactions.iter().flatten() {
        let _ = writeln!(
            out,
            "reaction {}: {} triggers, {} answered (longest {:.3} ms), {} unanswered{}",
            r.name,
            r.triggers,
            r.answered,
            r.max_latency_ns as f64 * 1e-6,
            r.unanswered,
            if r.waiting { ", waiting now" } else { "" }
        );
    }
    let _ = writeln!(out, "faults: {}", active_faults(s, rate_hz));
    let _ = writeln!(
        out,
        "commands applied {}, rejected {} (CAN) {} (iceoryx2); overruns {}; refused by the rig {}",
        c.commands_applied,
        c.rejected_can(),
        c.commands_rejected_ipc,
        c.overruns,
        c.commands_refused
    );
    let _ = writeln!(
        out,
        "scenario actions played {} ({} to come), ctl actions {}",
        f.scenario_actions, s.scenario_remaining, f.ctl_actions
    );
    let _ = write!(
        out,
        "fault effects: {} frames dropped, {} suppressed, {} delayed, {} heard nothing while bus-off",
        f.frames_dropped, f.frames_suppressed, f.frames_delayed, f.received_while_bus_off
    );
    out
}
