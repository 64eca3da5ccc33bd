//! The iceoryx2 payloads: plain `#[repr(C)]` data, readable from C, C++ or Python subscribers
//! that declare the same layout. The type names are part of the contract (bump the version
//! when a layout changes).

use crate::rig::{Command, CommandLimits, Reading, Rotor};
use iceoryx2::prelude::ZeroCopySend;

/// Flags in [`StateSample::flags`].
pub mod flags {
    pub const GIMBAL_LOCKED: u32 = 1 << 0;
    pub const ROTOR_DRIVEN: u32 = 1 << 1;
    pub const LASER_OUT_OF_RANGE: u32 = 1 << 2;
    /// The tick ran late (its wake-up passed the next deadline).
    pub const OVERRUN: u32 = 1 << 3;
    /// The encoder's index pulse (Z) passed during this tick (`roller.encoder-index`).
    pub const ENCODER_INDEX: u32 = 1 << 4;
    /// The encoder's channel A level now (`roller.encoder-index`).
    pub const ENCODER_A: u32 = 1 << 5;
    /// The encoder's channel B level now (`roller.encoder-index`).
    pub const ENCODER_B: u32 = 1 << 6;
    /// The plant guard has tripped: the wheelset is held, the roller comes to rest (latched
    /// until a reset).
    pub const PLANT_FAULT: u32 = 1 << 7;
    /// The flange contact's Y/Q, averaged over `contact.climb-window-m` of travel, is above
    /// Nadal's limit now: a flange-climb risk.
    pub const FLANGE_CLIMB_RISK: u32 = 1 << 8;
}

/// One sample per tick: the sensors as the DAQ sees them and the true state behind them.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimStateSampleV1")]
pub struct StateSample {
    /// 1 for the first tick, then +1 per tick: a gap means a lost sample.
    pub sequence: u64,
    /// Ticks times the step; exact, never summed.
    pub sim_time_s: f64,
    /// CLOCK_MONOTONIC when the sample was written, in ns (for end-to-end latency).
    pub wall_time_ns: u64,
    pub overruns: u64,
    pub encoder_count: u32,
    pub laser_counts: i32,
    pub flags: u32,
    /// The count latched at the encoder's last index pulse (`roller.encoder-index`; else 0).
    pub encoder_index_count: u32,
    pub roller_speed_m_s: f64,
    pub roller_setpoint_m_s: f64,
    pub roller_angle_rad: f64,
    pub laser_y_m: f64,
    pub gimbal_xi_rad: f64,
    pub rotor_rad_s: f64,
    /// True state [y, psi, xi, y_dot, psi_dot, xi_dot] in m, rad, m/s, rad/s.
    pub state: [f64; 6],
}

impl StateSample {
    pub fn new(r: &Reading, sequence: u64, wall_time_ns: u64, overruns: u64, late: bool) -> Self {
        let mut f = 0;
        for (on, bit) in [
            (r.gimbal_locked, flags::GIMBAL_LOCKED),
            (r.rotor_driven, flags::ROTOR_DRIVEN),
            (r.laser.out_of_range, flags::LASER_OUT_OF_RANGE),
            (late, flags::OVERRUN),
            (r.encoder.index, flags::ENCODER_INDEX),
            (r.encoder.a, flags::ENCODER_A),
            (r.encoder.b, flags::ENCODER_B),
            (r.plant_fault, flags::PLANT_FAULT),
            (r.flange_climb_risk, flags::FLANGE_CLIMB_RISK),
        ] {
            if on {
                f |= bit;
            }
        }
        Self {
            sequence,
            sim_time_s: r.sim_time_s,
            wall_time_ns,
            overruns,
            encoder_count: r.encoder_count,
            laser_counts: r.laser.counts,
            flags: f,
            encoder_index_count: r.encoder.index_count,
            roller_speed_m_s: r.roller_speed_m_s,
            roller_setpoint_m_s: r.roller_setpoint_m_s,
            roller_angle_rad: r.roller_angle_rad,
            laser_y_m: r.laser.y_m,
            gimbal_xi_rad: r.gimbal_xi_rad,
            rotor_rad_s: r.rotor_rad_s,
            state: r.state.into(),
        }
    }
}

/// A command over iceoryx2; [`CommandMessage::to_command`] validates it.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("RigSimCommandV1")]
pub struct CommandMessage {
    pub kind: u32,
    pub _reserved: u32,
    pub a: f64,
    pub b: f64,
}

pub mod kind {
    pub const SET_SPEED: u32 = 1;
    pub const GIMBAL_LOCK: u32 = 2;
    pub const GIMBAL_FREE_PASSIVE: u32 = 3;
    pub const GIMBAL_FREE_DRIVEN: u32 = 4;
    pub const KICK: u32 = 5;
    pub const RESET: u32 = 6;
    /// Release the clamp, the rotor's mode unchanged.
    pub const GIMBAL_FREE: u32 = 7;
}

impl CommandMessage {
    pub fn from_command(c: &Command) -> Self {
        let (kind, a, b) = match *c {
            Command::SetSpeed { speed_m_s } => (kind::SET_SPEED, speed_m_s, 0.0),
            // The message clamps alone: a rotor mode sent with a clamp is not carried.
            Command::Gimbal { locked: true, .. } => (kind::GIMBAL_LOCK, 0.0, 0.0),
            Command::Gimbal { rotor: None, .. } => (kind::GIMBAL_FREE, 0.0, 0.0),
            Command::Gimbal {
                rotor: Some(Rotor::Passive),
                ..
            } => (kind::GIMBAL_FREE_PASSIVE, 0.0, 0.0),
            Command::Gimbal {
                rotor: Some(Rotor::Driven { rotor_rad_s }),
                ..
            } => (kind::GIMBAL_FREE_DRIVEN, rotor_rad_s, 0.0),
            Command::Kick { y_m, psi_rad } => (kind::KICK, y_m, psi_rad),
            Command::Reset => (kind::RESET, 0.0, 0.0),
        };
        Self {
            kind,
            _reserved: 0,
            a,
            b,
        }
    }

    /// The command, or None when the kind is unknown or a value is not finite or out of range.
    pub fn to_command(&self, limits: &CommandLimits) -> Option<Command> {
        if !(self.a.is_finite() && self.b.is_finite()) {
            return None;
        }
        let c = match self.kind {
            kind::SET_SPEED if (0.0..=limits.max_speed_m_s).contains(&self.a) => {
                Command::SetSpeed { speed_m_s: self.a }
            }
            kind::GIMBAL_LOCK => Command::Gimbal {
                locked: true,
                rotor: None,
            },
            kind::GIMBAL_FREE => Command::Gimbal {
                locked: false,
                rotor: None,
            },
            kind::GIMBAL_FREE_PASSIVE => Command::Gimbal {
                locked: false,
                rotor: Some(Rotor::Passive),
            },
            kind::GIMBAL_FREE_DRIVEN if self.a.abs() <= limits.max_rotor_rad_s => Command::Gimbal {
                locked: false,
                rotor: Some(Rotor::Driven {
                    rotor_rad_s: self.a,
                }),
            },
            kind::KICK if self.a.abs() <= limits.max_kick && self.b.abs() <= limits.max_kick => {
                Command::Kick {
                    y_m: self.a,
                    psi_rad: self.b,
                }
            }
            kind::RESET => Command::Reset,
            _ => return None,
        };
        Some(c)
    }
}
