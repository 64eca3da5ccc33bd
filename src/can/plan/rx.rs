//! Received messages: a frame is checked (length, checksum, counter, multiplexor, ranges) and
//! turned into the rig's commands.

use super::quantity::Received;
use super::{ChecksumSlot, Identity, Mux};
use crate::can::frame::RawFrame;
use crate::can::frames::Reject;
use crate::rig::{Command, CommandLimits, Rotor};

/// One bound signal of a received message.
#[derive(Clone, Debug, PartialEq)]
pub struct RxSignal {
    pub name: String,
    pub codec: crate::can::signal::SignalCodec,
    pub quantity: Received,
    /// Signal units per SI unit.
    pub scale: f64,
    pub page: Option<u64>,
    /// The value that triggers the command; any other (but `idle`) is out of range.
    pub equals: Option<f64>,
    /// The value that means "no action": this signal is left out, the frame's other
    /// commands act.
    pub idle: Option<f64>,
    /// A rotor mode's (passive, driven) values from the signal's value table (else 0, 1).
    pub modes: Option<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RxMessage {
    pub identity: Identity,
    /// The DBC's cycle, for the bus load (ms; None: not cyclic).
    pub cycle_ms: Option<f64>,
    pub signals: Vec<RxSignal>,
    pub counter: Option<crate::can::signal::SignalCodec>,
    pub checksum: Option<ChecksumSlot>,
    pub mux: Option<Mux>,
    /// AUTOSAR E2E check (before anything else is decoded).
    pub e2e: Option<crate::can::e2e::Checker>,
    /// Frames by E2E receive status (index `Status as usize`: ok, repeated, wrong sequence,
    /// error).
    pub e2e_status: [u64; 4],
    /// Cycle, deadline and timeout supervision.
    pub supervisor: Option<crate::can::supervision::Supervisor>,
    last_counter: Option<u64>,
    pub received: u64,
    /// Valid frames whose commands acted.
    pub applied: u64,
    /// Valid frames whose commands were held back (a timed-out message recovering).
    pub held_back: u64,
    /// Rejected frames of this message, by reason (index `Reject as usize`).
    pub rejected: [u64; Reject::COUNT],
}

/// The rig's state a command without all its signals keeps: the clamp (a rotor-mode frame
/// without a clamp signal), and the rotor's mode and speed (a rotor speed without a mode
/// signal changes a driven rotor's speed; a "driven" mode without a speed keeps the speed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Held {
    pub locked: bool,
    pub driven: bool,
    pub rotor_rad_s: f64,
}

/// The commands one frame carries (at most one of each kind).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Decoded {
    pub commands: [Option<Command>; 4],
    /// The command quantities the frame itself carried (bit `Received as u8`): a gimbal
    /// command's clamp may be the rig's held one, not the frame's.
    pub carried: u16,
}

impl Decoded {
    /// The value of a command quantity this frame carries, SI (0/1 for the clamp, the rotor
    /// mode and a reset), for a reaction's answer.
    pub fn value_of(&self, q: Received) -> Option<f64> {
        if self.carried & (1 << q as u16) == 0 {
            return None;
        }
        let flag = |b: bool| f64::from(u8::from(b));
        self.commands.iter().flatten().find_map(|c| match (q, *c) {
            (Received::Speed, Command::SetSpeed { speed_m_s }) => Some(speed_m_s),
            (Received::Clamp, Command::Gimbal { locked, .. }) => Some(flag(locked)),
            (Received::RotorMode, Command::Gimbal { rotor: Some(r), .. }) => {
                Some(flag(matches!(r, Rotor::Driven { .. })))
            }
            (
                Received::RotorSpeed,
                Command::Gimbal {
                    rotor: Some(Rotor::Driven { rotor_rad_s }),
                    ..
                },
            ) => Some(rotor_rad_s),
            (Received::KickY, Command::Kick { y_m, .. }) => Some(y_m),
            (Received::KickPsi, Command::Kick { psi_rad, .. }) => Some(psi_rad),
            (Received::Reset, Command::Reset) => Some(1.0),
            _ => None,
        })
    }
}

/// Values one frame carries, by quantity (None: not in this frame's page or not bound).
#[derive(Default)]
struct Values {
    speed: Option<f64>,
    clamp: Option<f64>,
    mode: Option<f64>,
    rotor: Option<f64>,
    kick_y: Option<f64>,
    kick_psi: Option<f64>,
    reset: Option<bool>,
}

impl RxMessage {
    pub fn new(
        identity: Identity,
        cycle_ms: Option<f64>,
        signals: Vec<RxSignal>,
        counter: Option<crate::can::signal::SignalCodec>,
        checksum: Option<ChecksumSlot>,
        mux: Option<Mux>,
    ) -> Self {
        Self {
            identity,
            cycle_ms,
            signals,
            counter,
            checksum,
            mux,
            e2e: None,
            e2e_status: [0; 4],
            supervisor: None,
            last_counter: None,
            received: 0,
            applied: 0,
            held_back: 0,
            rejected: [0; Reject::COUNT],
        }
    }

    /// Checks `f` (of this message's ID) and decodes its commands; `held` is what a command
    /// without all its signals keeps.
    #[inline]
    pub fn decode(
        &mut self,
        f: &RawFrame,
        limits: &CommandLimits,
        held: &Held,
    ) -> Result<Decoded, Reject> {
        self.received += 1;
        let result = self.check_and_decode(f, limits, held);
        match result {
            Ok(_) => self.applied += 1,
            Err(r) => self.rejected[r as usize] += 1,
        }
        result
    }

    fn check_and_decode(
        &mut self,
        f: &RawFrame,
        limits: &CommandLimits,
        held: &Held,
    ) -> Result<Decoded, Reject> {
        if f.len != self.identity.len || f.fd != self.identity.fd {
            return Err(Reject::WrongDlc);
        }
        let data = f.payload();
        if let Some(checker) = &mut self.e2e {
            use crate::can::e2e::Status;
            let status = checker.check(data);
            self.e2e_status[status as usize] += 1;
            match status {
                Status::Ok => {}
                Status::Repeated => return Err(Reject::E2eRepeated),
                Status::WrongSequence => return Err(Reject::E2eWrongSequence),
                Status::Error => return Err(Reject::E2eError),
            }
        }
        if let Some(c) = self.checksum
            && c.of(data) != data[c.byte]
        {
            return Err(Reject::BadChecksum);
        }
        if let Some(c) = &self.counter {
            let counter = c.get_raw(data);
            if self.last_counter.replace(counter) == Some(counter) {
                return Err(Reject::StaleCounter);
            }
        }
        let page = match &self.mux {
            Some(m) => {
                let p = m.codec.get_raw(data);
                if !m.pages.contains(&p) {
                    return Err(Reject::BadMux);
                }
                Some(p)
            }
            None => None,
        };
        let mut v = Values::default();
        for s in &self.signals {
            if s.page.is_some() && s.page != page {
                continue;
            }
            let value = s.codec.decode(data);
            if s.idle == Some(value) {
                continue;
            }
            if !s.codec.in_range(value) {
                return Err(Reject::OutOfRange);
            }
            let si = value / s.scale;
            if !si.is_finite() {
                return Err(Reject::OutOfRange);
            }
            match s.quantity {
                Received::Speed => v.speed = Some(si),
                Received::Clamp => v.clamp = Some(si),
                Received::RotorMode => {
                    v.mode = Some(match s.modes {
                        Some((passive, _)) if value == passive => 0.0,
                        Some((_, driven)) if value == driven => 1.0,
                        Some(_) => return Err(Reject::OutOfRange),
                        None => si,
                    })
                }
                Received::RotorSpeed => v.rotor = Some(si),
                Received::KickY => v.kick_y = Some(si),
                Received::KickPsi => v.kick_psi = Some(si),
                Received::Reset => {
                    let on = match s.equals {
                        Some(e) if value == e => true,
                        Some(_) => return Err(Reject::OutOfRange),
                        None => value != 0.0,
                    };
                    v.reset = Some(on);
                }
            }
        }
        commands(&v, limits, held)
    }
}

/// Kicks and rotor speeds may pass the iceoryx2 limits by this share (rig.dbc's signed
/// 16-bit signals reach one step beyond them on the negative side).
const LIMIT_SLACK: f64 = 1.001;

fn commands(v: &Values, limits: &CommandLimits, held: &Held) -> Result<Decoded, Reject> {
    let mut d = Decoded::default();
    for (q, present) in [
        (Received::Speed, v.speed.is_some()),
        (Received::Clamp, v.clamp.is_some()),
        (Received::RotorMode, v.mode.is_some()),
        (Received::RotorSpeed, v.rotor.is_some()),
        (Received::KickY, v.kick_y.is_some()),
        (Received::KickPsi, v.kick_psi.is_some()),
        (Received::Reset, v.reset == Some(true)),
    ] {
        d.carried |= u16::from(present) << q as u16;
    }
    if let Some(speed_m_s) = v.speed {
        if !(0.0..=limits.max_speed_m_s).contains(&speed_m_s) {
            return Err(Reject::OutOfRange);
        }
        d.commands[0] = Some(Command::SetSpeed { speed_m_s });
    }
    if v.clamp.is_some() || v.mode.is_some() || (v.rotor.is_some() && held.driven) {
        let rotor = match v.mode {
            None if held.driven => v.rotor.map(|rotor_rad_s| Rotor::Driven { rotor_rad_s }),
            None => None,
            Some(0.0) => Some(Rotor::Passive),
            Some(1.0) => {
                let rotor_rad_s = v.rotor.unwrap_or(held.rotor_rad_s);
                Some(Rotor::Driven { rotor_rad_s })
            }
            Some(_) => return Err(Reject::OutOfRange),
        };
        if let Some(Rotor::Driven { rotor_rad_s }) = rotor
            && rotor_rad_s.abs() > limits.max_rotor_rad_s * LIMIT_SLACK
        {
            return Err(Reject::OutOfRange);
        }
        let locked = v.clamp.map_or(held.locked, |c| c != 0.0);
        d.commands[1] = Some(Command::Gimbal { locked, rotor });
    }
    if v.kick_y.is_some() || v.kick_psi.is_some() {
        let (y_m, psi_rad) = (v.kick_y.unwrap_or(0.0), v.kick_psi.unwrap_or(0.0));
        if y_m.abs() > limits.max_kick * LIMIT_SLACK
            || psi_rad.abs() > limits.max_kick * LIMIT_SLACK
        {
            return Err(Reject::OutOfRange);
        }
        d.commands[2] = Some(Command::Kick { y_m, psi_rad });
    }
    if v.reset == Some(true) {
        d.commands[3] = Some(Command::Reset);
    }
    Ok(d)
}
