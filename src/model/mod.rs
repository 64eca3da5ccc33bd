//! The physics: parameters, coefficient sets and the plant. No I/O, no clocks, no threads.

pub mod climb;
pub mod coefficients;
pub mod contact;
pub mod dimensionless;
pub mod params;
pub mod plant;
pub mod rig;
pub mod stops;

pub use coefficients::{CoefficientSet, Coefficients};
pub use contact::Contact;
pub use params::{GyroParams, LateralStiffness, WheelsetParams};
pub use plant::{Frozen, Gimbal, LinearPlant, Operating, State};
pub use rig::{RigModel, Rotor};
