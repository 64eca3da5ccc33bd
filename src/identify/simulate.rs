//! The fit's model of one recording: the daemon's plant and integrator stepped over the
//! recording's speed schedule (zero-order hold: the speed of sample k acts over the step to
//! k + 1) from a given initial state, read by the laser's deterministic chain.

use super::recording::Recording;
use crate::config::RigConfig;
use crate::integrator::{FixedStep, SubstepBands};
use crate::model::plant::idx;
use crate::model::rig::Setup;
use crate::model::{Gimbal, RigModel, State};
use crate::sim::Simulation;

/// The laser's deterministic part: what the reading is of a noiseless target (the config's
/// measuring point, response time and linearity bow; the fitted gain and bias).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain {
    pub gain: f64,
    pub bias_m: f64,
    pub measuring_offset_m: f64,
    pub response_time_s: f64,
    pub linearity_error_fs: f64,
    pub range_m: f64,
}

impl Chain {
    pub fn of(c: &RigConfig) -> Self {
        Self {
            gain: 1.0,
            bias_m: 0.0,
            measuring_offset_m: c.laser.measuring_offset_m,
            response_time_s: c.laser.response_time_s,
            linearity_error_fs: c.laser.linearity_error_fs,
            range_m: c.laser.range_m,
        }
    }
}

/// The initial state's components a recording's fit takes: y, psi and their rates, and the
/// gimbal's xi and its rate when it is free.
pub fn state_indices(gimbal: Gimbal) -> &'static [usize] {
    match gimbal {
        Gimbal::Locked => &[idx::Y, idx::PSI, idx::Y_DOT, idx::PSI_DOT],
        Gimbal::Free => &[
            idx::Y,
            idx::PSI,
            idx::XI,
            idx::Y_DOT,
            idx::PSI_DOT,
            idx::XI_DOT,
        ],
    }
}

/// The laser readings the model predicts for `rec` from `x0`, into `out` (one per sample), and
/// the gimbal's xi into `xi_out` when given (the gimbal sensor's deterministic part: the
/// plant's angle).
/// `bands`: the RK4 substeps per sample step by speed band (the daemon's plan for the same
/// config);
/// `filter_m`: the response filter's output before the first sample (None: settled on the
/// first target).
#[allow(clippy::too_many_arguments)]
pub fn predict(
    model: &RigModel,
    setup: &Setup,
    rec: &Recording,
    x0: &State,
    filter_m: Option<f64>,
    bands: SubstepBands,
    chain: &Chain,
    out: &mut [f64],
    mut xi_out: Option<&mut [f64]>,
) {
    let mut sim = Simulation::new(
        model.plant,
        FixedStep::new(rec.step_s, bands.max_count()),
        model.operating(setup, rec.speed_m_s[0]),
        *x0,
    )
    .with_bands(bands);
    let alpha =
        (chain.response_time_s > 0.0).then(|| 1.0 - (-rec.step_s / chain.response_time_s).exp());
    let target = |x: &State| x[idx::Y] + chain.measuring_offset_m * x[idx::PSI];
    let mut filtered = filter_m.unwrap_or_else(|| target(x0));
    let mut speed = rec.speed_m_s[0];
    for (k, slot) in out.iter_mut().enumerate().take(rec.len()) {
        let t = target(&sim.state);
        let mut v = match alpha {
            Some(a) => {
                filtered += a * (t - filtered);
                filtered
            }
            None => t,
        };
        if chain.linearity_error_fs > 0.0 {
            let x = v.clamp(-chain.range_m, chain.range_m);
            v += chain.linearity_error_fs
                * chain.range_m
                * (std::f64::consts::PI * x / chain.range_m).sin();
        }
        *slot = chain.gain * v + chain.bias_m;
        if let Some(xi) = xi_out.as_deref_mut() {
            xi[k] = sim.state[idx::XI];
        }
        if k + 1 < rec.len() {
            if rec.speed_m_s[k] != speed {
                speed = rec.speed_m_s[k];
                sim.operating = model.operating(setup, speed);
            }
            sim.step();
        }
    }
}
