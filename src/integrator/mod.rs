//! Fixed-step integration: classic RK4 on stack-allocated state, with a fixed number of equal
//! substeps chosen once from the plant's spectral radius so that low running speeds (stiff
//! creep damping) stay stable at the configured step.

mod rk4;
mod substeps;

pub use rk4::{FixedStep, rk4_step};
pub use substeps::{SubstepPlan, rk4_amplification, stable_substeps};
