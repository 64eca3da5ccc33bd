//! The rig quantities a mapping binds to DBC signals, by the names mappings use.

use super::units::Dimension;
use crate::ipc::StateSample;

/// A quantity the daemon sends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sent {
    EncoderCount,
    EncoderIndexCount,
    RollerSpeed,
    RollerSetpoint,
    RollerAngle,
    LaserY,
    LaserOutOfRange,
    GimbalXi,
    RotorSpeed,
    GimbalClamp,
    RotorDriven,
    SimTime,
    /// The tick's sequence number.
    Tick,
    Overruns,
    Rejected,
    CanDropped,
    /// The StateSample's flags word.
    Flags,
    /// The plant guard has tripped (1; latched until a reset).
    PlantFault,
    RxTimeout,
    /// The flange contact's lateral force over the wheel load.
    FlangeYOverQ,
    TrueY,
    TruePsi,
    TrueXi,
    TrueYRate,
    TruePsiRate,
    TrueXiRate,
}

/// A command quantity the daemon receives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Received {
    Speed,
    Clamp,
    RotorMode,
    RotorSpeed,
    KickY,
    KickPsi,
    Reset,
}

/// What a signal of a mapped message carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    Sent(Sent),
    Received(Received),
    /// The message's rolling counter (wraps at the signal's width).
    Counter,
    /// A checksum over the message's other bytes.
    Checksum(crate::can::protect::Checksum),
}

pub const SENT: [(&str, Sent); 26] = [
    ("encoder.count", Sent::EncoderCount),
    ("encoder.index-count", Sent::EncoderIndexCount),
    ("roller.speed", Sent::RollerSpeed),
    ("roller.setpoint", Sent::RollerSetpoint),
    ("roller.angle", Sent::RollerAngle),
    ("laser.y", Sent::LaserY),
    ("laser.out-of-range", Sent::LaserOutOfRange),
    ("gimbal.xi", Sent::GimbalXi),
    ("rotor.speed", Sent::RotorSpeed),
    ("gimbal.clamp", Sent::GimbalClamp),
    ("rotor.driven", Sent::RotorDriven),
    ("sim.time", Sent::SimTime),
    ("sim.tick", Sent::Tick),
    ("status.overruns", Sent::Overruns),
    ("status.rejected", Sent::Rejected),
    ("status.can-dropped", Sent::CanDropped),
    ("status.flags", Sent::Flags),
    ("status.plant-fault", Sent::PlantFault),
    ("status.rx-timeout", Sent::RxTimeout),
    ("contact.flange-y-over-q", Sent::FlangeYOverQ),
    ("true.y", Sent::TrueY),
    ("true.psi", Sent::TruePsi),
    ("true.xi", Sent::TrueXi),
    ("true.y-rate", Sent::TrueYRate),
    ("true.psi-rate", Sent::TruePsiRate),
    ("true.xi-rate", Sent::TrueXiRate),
];

pub const RECEIVED: [(&str, Received); 7] = [
    ("command.speed", Received::Speed),
    ("command.clamp", Received::Clamp),
    ("command.rotor-mode", Received::RotorMode),
    ("command.rotor-speed", Received::RotorSpeed),
    ("command.kick-y", Received::KickY),
    ("command.kick-psi", Received::KickPsi),
    ("command.reset", Received::Reset),
];

const PROTECTION: [(&str, Binding); 3] = [
    ("counter", Binding::Counter),
    (
        "checksum.crc8-sae-j1850",
        Binding::Checksum(crate::can::protect::Checksum::Crc8SaeJ1850),
    ),
    (
        "checksum.xor",
        Binding::Checksum(crate::can::protect::Checksum::Xor),
    ),
];

impl Binding {
    pub fn parse(name: &str) -> Option<Self> {
        SENT.iter()
            .find(|q| q.0 == name)
            .map(|q| Self::Sent(q.1))
            .or_else(|| {
                RECEIVED
                    .iter()
                    .find(|q| q.0 == name)
                    .map(|q| Self::Received(q.1))
            })
            .or_else(|| PROTECTION.iter().find(|q| q.0 == name).map(|q| q.1))
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Sent(s) => SENT.iter().find(|q| q.1 == s).map_or("?", |q| q.0),
            Self::Received(r) => RECEIVED.iter().find(|q| q.1 == r).map_or("?", |q| q.0),
            p => PROTECTION.iter().find(|q| q.1 == p).map_or("?", |q| q.0),
        }
    }

    /// Every name a mapping may use.
    pub fn all_names() -> String {
        SENT.iter()
            .map(|q| q.0)
            .chain(RECEIVED.iter().map(|q| q.0))
            .chain(PROTECTION.iter().map(|q| q.0))
            .collect::<Vec<_>>()
            .join(", ")
    }

    pub fn dimension(self) -> Dimension {
        use Dimension as D;
        match self {
            Self::Sent(s) => match s {
                Sent::RollerSpeed | Sent::RollerSetpoint | Sent::TrueYRate => D::Speed,
                Sent::RollerAngle | Sent::GimbalXi | Sent::TruePsi | Sent::TrueXi => D::Angle,
                Sent::LaserY | Sent::TrueY => D::Length,
                Sent::RotorSpeed | Sent::TruePsiRate | Sent::TrueXiRate => D::AngularSpeed,
                Sent::SimTime => D::Time,
                _ => D::None,
            },
            Self::Received(r) => match r {
                Received::Speed => D::Speed,
                Received::RotorSpeed => D::AngularSpeed,
                Received::KickY => D::Length,
                Received::KickPsi => D::Angle,
                _ => D::None,
            },
            _ => D::None,
        }
    }

    /// Counters of the rig (encoder counts, the tick) wrap at the signal's width like the
    /// hardware's registers; every other value is clipped to the signal's range.
    pub fn wraps(self) -> bool {
        matches!(
            self,
            Self::Sent(Sent::EncoderCount | Sent::EncoderIndexCount | Sent::Tick) | Self::Counter
        )
    }
}

/// Everything a sent signal may carry, for one tick.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    pub sample: &'a StateSample,
    pub tick: u64,
    pub rejected: u64,
    /// Frames lost on the bus so far (each message carrying `status.can-dropped` compares it
    /// with what it saw when it last went out).
    pub dropped_total: u64,
    /// The flange contact's Y/Q this tick (`contact.flange-y-over-q`; not in the sample).
    pub flange_y_over_q: f64,
    /// `status.rx-timeout`: bit i set while the i-th supervised received message (in the
    /// DBC's order) is timed out.
    pub rx_timed_out: u64,
}

impl<'a> Inputs<'a> {
    /// `sample` at `tick` with no counts (nothing rejected, dropped or timed out) and no
    /// flange contact: what tests, benches and a reaction's answer start from.
    pub fn of(sample: &'a StateSample, tick: u64) -> Self {
        Self {
            sample,
            tick,
            rejected: 0,
            dropped_total: 0,
            flange_y_over_q: 0.0,
            rx_timed_out: 0,
        }
    }
}

impl Sent {
    /// The quantity as an integer, for those that are counts, ticks or flags (None: a
    /// physical value). Carried to an integer signal without passing through f64, so all 64
    /// bits arrive.
    #[inline]
    pub fn integer(self, x: &Inputs) -> Option<u64> {
        let s = x.sample;
        match self {
            Self::EncoderCount => Some(u64::from(s.encoder_count)),
            Self::EncoderIndexCount => Some(u64::from(s.encoder_index_count)),
            Self::Tick => Some(x.tick),
            Self::Overruns => Some(s.overruns),
            Self::Rejected => Some(x.rejected),
            Self::Flags => Some(u64::from(s.flags)),
            Self::RxTimeout => Some(x.rx_timed_out),
            _ => None,
        }
    }

    /// Whether [`Self::integer`] gives a value (a count, a tick, a flags word).
    pub fn is_integer(self) -> bool {
        matches!(
            self,
            Self::EncoderCount
                | Self::EncoderIndexCount
                | Self::Tick
                | Self::Overruns
                | Self::Rejected
                | Self::Flags
                | Self::RxTimeout
        )
    }

    /// This quantity's SI value in `x`.
    #[inline]
    pub fn value(self, x: &Inputs) -> f64 {
        use crate::ipc::payload::flags;
        let s = x.sample;
        let flag = |bit: u32| f64::from(u8::from(s.flags & bit != 0));
        match self {
            Self::EncoderCount => f64::from(s.encoder_count),
            Self::EncoderIndexCount => f64::from(s.encoder_index_count),
            Self::RollerSpeed => s.roller_speed_m_s,
            Self::RollerSetpoint => s.roller_setpoint_m_s,
            // Within one revolution, as an angle sensor reports it (the sample's angle counts on).
            Self::RollerAngle => s.roller_angle_rad.rem_euclid(std::f64::consts::TAU),
            Self::LaserY => s.laser_y_m,
            Self::LaserOutOfRange => flag(flags::LASER_OUT_OF_RANGE),
            Self::GimbalXi => s.gimbal_xi_rad,
            Self::RotorSpeed => s.rotor_rad_s,
            Self::GimbalClamp => flag(flags::GIMBAL_LOCKED),
            Self::RotorDriven => flag(flags::ROTOR_DRIVEN),
            Self::SimTime => s.sim_time_s,
            Self::Tick => x.tick as f64,
            Self::Overruns => s.overruns as f64,
            Self::Rejected => x.rejected as f64,
            // Per message: see TxMessage::encode.
            Self::CanDropped => 0.0,
            Self::Flags => f64::from(s.flags),
            Self::PlantFault => flag(flags::PLANT_FAULT),
            Self::RxTimeout => x.rx_timed_out as f64,
            Self::FlangeYOverQ => x.flange_y_over_q,
            Self::TrueY => s.state[0],
            Self::TruePsi => s.state[1],
            Self::TrueXi => s.state[2],
            Self::TrueYRate => s.state[3],
            Self::TruePsiRate => s.state[4],
            Self::TrueXiRate => s.state[5],
        }
    }
}
