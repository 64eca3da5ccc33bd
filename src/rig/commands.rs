//! What the rig's firmware can command, whichever transport it came by.

use crate::model::Rotor;

/// One command, already validated by its transport.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Roller speed setpoint; the motor model gets there at its own pace.
    SetSpeed { speed_m_s: f64 },
    /// Clamp (true) or release the gimbal and, where the transport carries one, a rotor mode
    /// (the CAN frame carries both; None leaves the rotor as it is). The two are independent:
    /// clamping never changes how the rotor turns.
    Gimbal { locked: bool, rotor: Option<Rotor> },
    /// Add a lateral and a yaw displacement at once, to excite hunting.
    Kick { y_m: f64, psi_rad: f64 },
    /// Wheelset to rest, roller stopped, encoder angle to zero.
    Reset,
}

/// The ranges a command must lie in (the same as the CAN frames can carry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandLimits {
    pub max_speed_m_s: f64,
    pub max_rotor_rad_s: f64,
    /// Largest kick in m (lateral) and rad (yaw).
    pub max_kick: f64,
}
