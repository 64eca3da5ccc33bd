//! What the rig's firmware can command, whichever transport it came by.

/// How the rotor should be driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RotorCommand {
    /// By the axle through the gear (the configured ratio).
    Passive,
    /// By its own motor at a fixed speed.
    Driven { rotor_rad_s: f64 },
}

/// One command, already validated by its transport.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Roller speed setpoint; the motor model gets there at its own pace.
    SetSpeed { speed_m_s: f64 },
    /// Clamp (true) or release the gimbal, and how its rotor turns (one frame carries both).
    Gimbal { locked: bool, rotor: RotorCommand },
    /// Add a lateral and a yaw displacement at once, to excite hunting.
    Kick { y_m: f64, psi_rad: f64 },
    /// Wheelset to rest, roller stopped, encoder angle to zero.
    Reset,
}
