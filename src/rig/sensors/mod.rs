//! Virtual sensors: the roller's quadrature encoder, the laser on the lateral motion and the
//! gimbal's angle sensor. Each with its options off reads exactly as the first versions did
//! (the lockstep recordings stay as they were).

mod encoder;
mod gimbal;
mod laser;

pub use encoder::{Encoder, EncoderReading};
pub use gimbal::GimbalSensor;
pub use laser::{Laser, LaserOptions, LaserReading};
