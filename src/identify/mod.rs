//! Calibration from recordings (`rig-sim analyze identify`): chosen parameters of the model
//! fitted to recorded runs by output-error least squares. The daemon's own plant, integrator
//! and substeps are simulated over each recording's speed schedule from an initial state that
//! is fitted too; the residual is the laser channel against the sensor model's deterministic
//! part (gain, bias, measuring point, response time), and a free run's gimbal angle where the
//! recording has it. Also the modal route ([`modal`]) and the fit to measured onsets
//! ([`speeds`]). Levenberg-Marquardt from several starts,
//! the Jacobian by finite differences on all cores; standard errors from the Jacobian at the
//! optimum, scaled by the residual variance and by the residual's own correlation in time.
//! Pure: recordings come in as text, results go out as values.

pub mod candump;
pub mod fit;
pub mod lm;
pub mod modal;
pub mod recording;
pub mod simulate;
pub mod speeds;
pub mod statistics;
pub mod unknown;
pub mod verdict;

pub use fit::{Fit, FitOptions, identify};
pub use recording::{ChannelMap, Recording, RecordingError};
