//! Picks the RK4 substep count for a plant and step from the spectra it can meet in operation.

use super::eigen::{eigenvalues, engaged_eigenvalues};
use super::grid::Grid;
use crate::integrator::{SubstepPlan, stable_substeps};
use crate::model::RigModel;
use crate::model::rig::Setup;
use nalgebra::Complex;

/// Safety factor on the step: the count is chosen so that a 25 % longer substep is still stable.
const MARGIN: f64 = 1.25;
/// More substeps than this means the step itself is unreasonable.
pub const MAX_SUBSTEPS: u32 = 4096;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "a step of {step_s} s needs more than {MAX_SUBSTEPS} RK4 substeps at {speed_m_s} m/s (spectral radius {radius_per_s:.3e} 1/s): the stiffest mode is the creep damping kappa / (M v) near rest, so raise realtime.rate-hz or model.creep-regularisation-speed-m-s, or check wheelset.creep-longitudinal-n, wheelset.creep-lateral-n, wheelset.mass-kg and wheelset.yaw-inertia-kg-m2; in contact, contact.flange-stiffness-n-m and stops.buffer-frequency-hz"
)]
pub struct StepTooLong {
    pub step_s: f64,
    pub speed_m_s: f64,
    pub radius_per_s: f64,
}

/// The spectra the substep rule checks, computed once for a plant: each running speed's
/// eigenvalues (every setup, free of contact and with every contact spring engaged), and the
/// largest |lambda| among them. A plan for any step length then needs no eigenvalue solve
/// ([`PlantSpectra::plan`]): the FMU plans each new step length from these.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSpectra {
    /// (speed m/s, eigenvalues, their largest |lambda|), in the order the rule checks them.
    speeds: Vec<(f64, Vec<Complex<f64>>, f64)>,
}

impl PlantSpectra {
    /// The spectra of each `setup` at 256 running speeds from rest to `max_speed_m_s` (the
    /// stiffest point is at rest).
    pub fn of(model: &RigModel, setups: &[Setup], max_speed_m_s: f64) -> Self {
        let speeds = Grid::new(
            0.0,
            max_speed_m_s.max(model.plant.regularisation_speed_m_s()),
            256,
        );
        let mut out = Vec::with_capacity(setups.len() * speeds.points);
        for setup in setups {
            for v in speeds.values() {
                let mut values = eigenvalues(model, setup, v);
                if let Some(engaged) = engaged_eigenvalues(model, setup, v) {
                    values.extend(engaged);
                }
                // NaN (no spectrum) fails the max and the stability check alike.
                let radius = values.iter().map(|z| z.norm()).fold(0.0, |a: f64, b| {
                    if b.is_nan() { f64::NAN } else { a.max(b) }
                });
                out.push((v, values, radius));
            }
        }
        Self { speeds: out }
    }

    /// The fewest equal substeps of a step of `step_s` that keep every decaying mode of these
    /// spectra decaying.
    pub fn plan(&self, step_s: f64) -> Result<SubstepPlan, StepTooLong> {
        let mut plan = SubstepPlan {
            step_s,
            substeps: 1,
            worst_speed_m_s: 0.0,
            spectral_radius_per_s: 0.0,
        };
        for (v, values, radius) in &self.speeds {
            plan.spectral_radius_per_s = plan.spectral_radius_per_s.max(*radius);
            let needed =
                stable_substeps(values, step_s, MARGIN, MAX_SUBSTEPS).ok_or(StepTooLong {
                    step_s,
                    speed_m_s: *v,
                    radius_per_s: *radius,
                })?;
            if needed > plan.substeps {
                plan.substeps = needed;
                plan.worst_speed_m_s = *v;
            }
        }
        Ok(plan)
    }
}

/// The fewest equal substeps that keep every decaying mode decaying for each `setup` at every
/// running speed from rest to `max_speed_m_s` (the stiffest point is at rest), free of contact
/// and with every flange and end-stop spring engaged (their stiffness can dominate).
pub fn plan_substeps(
    model: &RigModel,
    setups: &[Setup],
    step_s: f64,
    max_speed_m_s: f64,
) -> Result<SubstepPlan, StepTooLong> {
    PlantSpectra::of(model, setups, max_speed_m_s).plan(step_s)
}
