//! The run's substep plan with a scenario's parameter changes in it, and the limits and
//! checks `rig-sim ctl` applies.

use crate::analysis::substeps::FitError;
use crate::config::RigConfig;
use crate::ctl::server::ConicityCheck;
use crate::integrator::{SubstepBands, SubstepPlan};
use crate::model::RigModel;
use crate::model::rig::Setup;
use crate::rig::build::{MAX_KICK, MAX_ROTOR_RAD_S, plant_spectra};
use crate::scenario::{Limits, Scenario};

/// The configuration's CAN plan, compiled (with its warnings and errors).
pub fn can_plan(c: &RigConfig) -> Result<crate::can::plan::compile::Compiled, String> {
    crate::can::plan::load::load(c)
}

/// What scenario files and ctl requests may ask for under this configuration.
pub fn limits(c: &RigConfig) -> Limits {
    Limits {
        rate_hz: c.realtime.rate_hz,
        max_speed_m_s: c.roller.max_speed_m_s,
        max_rotor_rad_s: MAX_ROTOR_RAD_S,
        max_kick: MAX_KICK,
        max_kick_y_m: c.stops.lateral_m.min(MAX_KICK),
        max_kick_psi_rad: c.stops.yaw_rad.min(MAX_KICK),
    }
}

/// Substeps enough for the configured rig and for every conicity the scenario sets: the
/// bands planned over all their spectra at once.
pub fn substeps(
    c: &RigConfig,
    model: &RigModel,
    setup: Setup,
    speed_m_s: f64,
    scenario: Option<&Scenario>,
) -> anyhow::Result<SubstepPlan> {
    let step_s = 1.0 / c.realtime.rate_hz;
    let mut spectra = plant_spectra(c, model, setup, speed_m_s);
    for (conicity, line) in scenario.into_iter().flat_map(Scenario::conicities) {
        let changed = plant_spectra(c, &model.with_conicity(conicity), setup, speed_m_s);
        changed
            .plan(step_s)
            .map_err(|e| anyhow::anyhow!("scenario line {line}: set.conicity = {conicity}: {e}"))?;
        spectra = spectra.merged(changed);
    }
    Ok(spectra.plan(step_s)?)
}

/// For `rig-sim ctl ... set conicity X`: the new plant must be stable, and as accurate as the
/// plan's rule asks, with the substep bands this run planned.
pub fn conicity_check(
    c: &RigConfig,
    model: &RigModel,
    setup: Setup,
    speed_m_s: f64,
    planned: SubstepBands,
) -> ConicityCheck {
    let (c, model) = (c.clone(), *model);
    Box::new(move |conicity| {
        let step_s = 1.0 / c.realtime.rate_hz;
        plant_spectra(&c, &model.with_conicity(conicity), setup, speed_m_s)
            .fits(step_s, &planned)
            .map_err(|e| match e {
                FitError::Step(e) => format!("conicity {conicity}: {e}"),
                FitError::Band { .. } => format!(
                    "conicity {conicity}: {e}: put the change in a scenario (its conicities are \
                     planned for) or restart"
                ),
            })
    })
}
