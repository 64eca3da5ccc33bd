//! The frames of `config/rig.dbc`, hand-coded: the reference the compiled plan
//! ([`super::plan`], which the daemon runs) is held to. tests/dbc.rs checks every layout here
//! against the DBC file itself, and tests/can_plan.rs the default plan's frames and command
//! decisions against these, bit for bit. Also the rejection reasons ([`Reject`]) both share.

use super::bits::{get, get_signed, put, to_signed_raw, to_unsigned_raw};
pub use super::frame::RawFrame;
use crate::rig::{Command, Reading, Rotor};

pub const ENCODER_ID: u16 = 0x100;
pub const LASER_ID: u16 = 0x101;
pub const GIMBAL_ID: u16 = 0x102;
pub const STATUS_ID: u16 = 0x103;
pub const SPEED_CMD_ID: u16 = 0x200;
pub const GIMBAL_CMD_ID: u16 = 0x201;
pub const KICK_CMD_ID: u16 = 0x202;
pub const RESET_CMD_ID: u16 = 0x203;
/// The daemon listens to the whole command block 0x200-0x20F; IDs in it that the DBC does
/// not define are rejected as unknown.
pub const COMMAND_BLOCK_ID: u16 = 0x200;
pub const COMMAND_BLOCK_MASK: u16 = 0x7F0;
/// RESET_CMD's `confirm` must carry this byte.
pub const RESET_CONFIRM: u8 = 0xA5;
/// Every frame of rig.dbc has eight data bytes.
pub const DLC: u8 = 8;

// Scale factors, as in rig.dbc.
const SPEED_M_S_PER_BIT: f64 = 0.001;
const LASER_M_PER_BIT: f64 = 1e-7;
const XI_RAD_PER_BIT: f64 = 1e-4;
/// GIMBAL_CMD's rotor speed step.
const ROTOR_RAD_S_PER_BIT: f64 = 0.01;
/// GIMBAL's rotor speed step (rig.dbc version "rig-sim 3"; 0.01 in version 2).
const GIMBAL_ROTOR_RAD_S_PER_BIT: f64 = 0.05;
const KICK_PER_BIT: f64 = 1e-5;
const SIM_TIME_S_PER_BIT: f64 = 0.001;
const COUNTER_START: u32 = 60;
const TICK_START: u32 = 48;

fn from_word(id: u16, word: u64) -> RawFrame {
    RawFrame::classic(id, &word.to_le_bytes())
}

/// The 4-bit rolling counter (bits 60-63) of a rig.dbc frame.
pub fn counter(f: &RawFrame) -> u8 {
    get(f.word(), COUNTER_START, 4) as u8
}

/// What the STATUS frame reports besides the reading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StatusInfo {
    pub overruns: u64,
    pub rejected: u64,
    pub dropped_since_last: bool,
}

fn finish(word: &mut u64, tick: u64, counter: u8) {
    put(word, TICK_START, 12, tick);
    put(word, COUNTER_START, 4, u64::from(counter));
}

pub fn encoder(r: &Reading, tick: u64, counter: u8) -> RawFrame {
    let mut w = 0;
    put(&mut w, 0, 32, u64::from(r.encoder_count));
    put(
        &mut w,
        32,
        16,
        to_unsigned_raw(r.roller_speed_m_s, SPEED_M_S_PER_BIT, 16),
    );
    finish(&mut w, tick, counter);
    from_word(ENCODER_ID, w)
}

pub fn laser(r: &Reading, tick: u64, counter: u8) -> RawFrame {
    let mut w = 0;
    put(
        &mut w,
        0,
        32,
        to_signed_raw(r.laser.y_m, LASER_M_PER_BIT, 32),
    );
    put(&mut w, 32, 1, u64::from(r.laser.out_of_range));
    put(&mut w, 33, 1, u64::from(r.plant_fault));
    finish(&mut w, tick, counter);
    from_word(LASER_ID, w)
}

pub fn gimbal(r: &Reading, tick: u64, counter: u8) -> RawFrame {
    let mut w = 0;
    put(
        &mut w,
        0,
        16,
        to_signed_raw(r.gimbal_xi_rad, XI_RAD_PER_BIT, 16),
    );
    put(
        &mut w,
        16,
        16,
        to_signed_raw(r.rotor_rad_s, GIMBAL_ROTOR_RAD_S_PER_BIT, 16),
    );
    put(&mut w, 32, 1, u64::from(r.gimbal_locked));
    put(&mut w, 33, 1, u64::from(r.rotor_driven));
    finish(&mut w, tick, counter);
    from_word(GIMBAL_ID, w)
}

pub fn status(r: &Reading, info: &StatusInfo, counter: u8) -> RawFrame {
    let mut w = 0;
    put(
        &mut w,
        0,
        32,
        to_unsigned_raw(r.sim_time_s, SIM_TIME_S_PER_BIT, 32),
    );
    put(&mut w, 32, 16, info.overruns.min(0xFFFF));
    put(&mut w, 48, 8, info.rejected.min(0xFF));
    put(&mut w, 56, 1, u64::from(r.gimbal_locked));
    put(&mut w, 57, 1, u64::from(r.rotor_driven));
    put(&mut w, 58, 1, u64::from(r.laser.out_of_range));
    put(&mut w, 59, 1, u64::from(info.dropped_since_last));
    put(&mut w, COUNTER_START, 4, u64::from(counter));
    from_word(STATUS_ID, w)
}

/// Why a command frame was rejected (each kind is counted separately, at index `r as usize`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reject {
    UnknownId = 0,
    WrongDlc = 1,
    OutOfRange = 2,
    StaleCounter = 3,
    /// The checksum signal does not match the frame's other bytes.
    BadChecksum = 4,
    /// The multiplexor selects a page the mapping does not accept.
    BadMux = 5,
    /// AUTOSAR E2E: the counter is the last accepted frame's (the same data again).
    E2eRepeated = 6,
    /// AUTOSAR E2E: the counter jumped by more than `e2e-max-delta`.
    E2eWrongSequence = 7,
    /// AUTOSAR E2E: the CRC (or Profile 1's Data ID nibble) is wrong.
    E2eError = 8,
}

impl Reject {
    pub const COUNT: usize = 9;
    pub const ALL: [Reject; Self::COUNT] = [
        Reject::UnknownId,
        Reject::WrongDlc,
        Reject::OutOfRange,
        Reject::StaleCounter,
        Reject::BadChecksum,
        Reject::BadMux,
        Reject::E2eRepeated,
        Reject::E2eWrongSequence,
        Reject::E2eError,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Reject::UnknownId => "unknown_id",
            Reject::WrongDlc => "wrong_dlc",
            Reject::OutOfRange => "out_of_range",
            Reject::StaleCounter => "stale_counter",
            Reject::BadChecksum => "bad_checksum",
            Reject::BadMux => "bad_mux",
            Reject::E2eRepeated => "e2e_repeated",
            Reject::E2eWrongSequence => "e2e_wrong_sequence",
            Reject::E2eError => "e2e_error",
        }
    }
}

/// Decodes and validates command frames: ID, DLC, value ranges and the rolling counter.
/// A frame whose counter equals the previous frame's of the same ID is a stale repeat; any
/// other change is accepted (a restarted sender may start anywhere).
#[derive(Clone, Debug)]
pub struct CommandDecoder {
    max_speed_m_s: f64,
    last_counter: [Option<u8>; 4],
}

impl CommandDecoder {
    pub fn new(max_speed_m_s: f64) -> Self {
        Self {
            max_speed_m_s,
            last_counter: [None; 4],
        }
    }

    pub fn decode(&mut self, f: &RawFrame) -> Result<Command, Reject> {
        let id = u16::try_from(f.id).unwrap_or(u16::MAX);
        let slot = match id {
            SPEED_CMD_ID => 0,
            GIMBAL_CMD_ID => 1,
            KICK_CMD_ID => 2,
            RESET_CMD_ID => 3,
            _ => return Err(Reject::UnknownId),
        };
        if f.extended || f.fd {
            return Err(Reject::UnknownId);
        }
        if f.len != DLC {
            return Err(Reject::WrongDlc);
        }
        let counter = counter(f);
        let previous = self.last_counter[slot].replace(counter);
        if previous == Some(counter) {
            return Err(Reject::StaleCounter);
        }
        let w = f.word();
        match id {
            SPEED_CMD_ID => {
                let speed_m_s = get(w, 0, 16) as f64 * SPEED_M_S_PER_BIT;
                if speed_m_s > self.max_speed_m_s {
                    return Err(Reject::OutOfRange);
                }
                Ok(Command::SetSpeed { speed_m_s })
            }
            GIMBAL_CMD_ID => {
                let locked = get(w, 0, 1) == 1;
                let rotor = match get(w, 8, 2) {
                    0 => Rotor::Passive,
                    1 => Rotor::Driven {
                        rotor_rad_s: get_signed(w, 16, 16) as f64 * ROTOR_RAD_S_PER_BIT,
                    },
                    _ => return Err(Reject::OutOfRange),
                };
                Ok(Command::Gimbal {
                    locked,
                    rotor: Some(rotor),
                })
            }
            KICK_CMD_ID => Ok(Command::Kick {
                y_m: get_signed(w, 0, 16) as f64 * KICK_PER_BIT,
                psi_rad: get_signed(w, 16, 16) as f64 * KICK_PER_BIT,
            }),
            _ => {
                if get(w, 0, 8) as u8 != RESET_CONFIRM {
                    return Err(Reject::OutOfRange);
                }
                Ok(Command::Reset)
            }
        }
    }
}

/// Builds command frames (for rig-probe and the tests: the firmware's side of the bus).
pub mod command {
    use super::*;

    fn frame(id: u16, mut w: u64, counter: u8) -> RawFrame {
        put(&mut w, COUNTER_START, 4, u64::from(counter));
        from_word(id, w)
    }

    pub fn encode(c: &Command, counter: u8) -> RawFrame {
        let mut w = 0;
        match *c {
            Command::SetSpeed { speed_m_s } => {
                put(
                    &mut w,
                    0,
                    16,
                    to_unsigned_raw(speed_m_s, SPEED_M_S_PER_BIT, 16),
                );
                frame(SPEED_CMD_ID, w, counter)
            }
            Command::Gimbal { locked, rotor } => {
                put(&mut w, 0, 1, u64::from(locked));
                if let Some(Rotor::Driven { rotor_rad_s }) = rotor {
                    put(&mut w, 8, 2, 1);
                    put(
                        &mut w,
                        16,
                        16,
                        to_signed_raw(rotor_rad_s, ROTOR_RAD_S_PER_BIT, 16),
                    );
                }
                frame(GIMBAL_CMD_ID, w, counter)
            }
            Command::Kick { y_m, psi_rad } => {
                put(&mut w, 0, 16, to_signed_raw(y_m, KICK_PER_BIT, 16));
                put(&mut w, 16, 16, to_signed_raw(psi_rad, KICK_PER_BIT, 16));
                frame(KICK_CMD_ID, w, counter)
            }
            Command::Reset => {
                put(&mut w, 0, 8, u64::from(RESET_CONFIRM));
                frame(RESET_CMD_ID, w, counter)
            }
        }
    }
}
