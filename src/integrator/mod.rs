//! Fixed-step integration: classic RK4 on stack-allocated state, in equal substeps whose count
//! is planned once from the plant's spectra: by speed band, since low running speeds (stiff
//! creep damping) need more substeps to stay stable at the configured step than running speed.

mod bands;
mod rk4;
mod substeps;

pub use bands::{MAX_BANDS, SubstepBands};
pub use rk4::{FixedStep, rk4_step};
pub use substeps::{SubstepPlan, rk4_amplification, rk4_tick_error, stable_substeps, stable_with};
