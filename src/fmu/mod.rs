//! The rig's plant and sensors as an FMI 3.0 co-simulation FMU: the variables
//! ([`variables`]), the model description written from them ([`description`]), and the plant
//! the shared library steps ([`plant`]), which is the daemon's own [`crate::rig::Rig`].
//! `rig-sim fmu build` bundles them (docs/fmu.md).

pub mod description;
pub mod plant;
pub mod variables;

pub use plant::FmuPlant;

/// The FMU's model identifier: the shared library's name inside the FMU
/// (`binaries/x86_64-linux/rig_sim.so`).
pub const MODEL_IDENTIFIER: &str = "rig_sim";
