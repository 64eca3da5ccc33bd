//! Picks the RK4 substep count for a plant and step from the spectra it can meet in operation.

use super::eigen::{eigenvalues, engaged_eigenvalues};
use super::grid::Grid;
use crate::integrator::{
    MAX_BANDS, SubstepBands, SubstepPlan, rk4_tick_error, stable_substeps, stable_with,
};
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
    /// The running speeds checked, from rest up.
    grid: Grid,
    /// (speed m/s, eigenvalues, their largest |lambda|), setup by setup, each over `grid`.
    speeds: Vec<(f64, Vec<Complex<f64>>, f64)>,
}

/// One running speed's eigenvalues for `setup` (free of contact, then with every contact
/// spring engaged) and their largest |lambda|.
fn spectrum(model: &RigModel, setup: &Setup, v: f64) -> (f64, Vec<Complex<f64>>, f64) {
    let mut values = eigenvalues(model, setup, v);
    if let Some(engaged) = engaged_eigenvalues(model, setup, v) {
        values.extend(engaged);
    }
    // NaN (no spectrum) fails the max and the stability check alike.
    let nan_or_max = |a: f64, b: f64| if b.is_nan() { f64::NAN } else { a.max(b) };
    let radius = values.iter().map(|z| z.norm()).fold(0.0, nan_or_max);
    (v, values, radius)
}

/// What each speed of the grid needs: `(speed m/s, substeps)`, and the plan's figures.
struct Needs {
    at_speed: Vec<(f64, u32)>,
    top: u32,
    worst_speed_m_s: f64,
    spectral_radius_per_s: f64,
    tick_error: f64,
}

impl PlantSpectra {
    /// The spectra of each `setup` at 256 running speeds from rest to `max_speed_m_s` (the
    /// stiffest point is at rest). A setup listed twice (the configured one is usually among
    /// the reachable ones) is solved once, and the setups are split over two threads: these
    /// 2000 or so eigenproblems were half of a daemon's start-up on one core.
    pub fn of(model: &RigModel, setups: &[Setup], max_speed_m_s: f64) -> Self {
        let grid = Grid::new(
            0.0,
            max_speed_m_s.max(model.plant.regularisation_speed_m_s()),
            256,
        );
        let mut distinct: Vec<Setup> = Vec::with_capacity(setups.len());
        for s in setups {
            if !distinct.contains(s) {
                distinct.push(*s);
            }
        }
        let block = |setups: &[Setup]| -> Vec<(f64, Vec<Complex<f64>>, f64)> {
            let points = setups
                .iter()
                .flat_map(|s| grid.values().map(move |v| (s, v)));
            points.map(|(s, v)| spectrum(model, s, v)).collect()
        };
        let (first, second) = distinct.split_at(distinct.len() / 2);
        let speeds = std::thread::scope(|scope| {
            let other = std::thread::Builder::new().spawn_scoped(scope, || block(second));
            let mut out = block(first);
            match other.map(|h| h.join()) {
                Ok(Ok(rest)) => out.extend(rest),
                Ok(Err(panic)) => std::panic::resume_unwind(panic),
                // No second thread to be had: the rest on this one.
                Err(_) => out.extend(block(second)),
            }
            out
        });
        Self { grid, speeds }
    }

    /// These spectra and `other`'s together (a scenario's changed plants with the configured
    /// one), planned as one. Both come from the same speed grid (one configuration's top
    /// speed and regularisation speed): a programming error otherwise.
    pub fn merged(mut self, other: Self) -> Self {
        assert_eq!(self.grid, other.grid, "spectra over different speed grids");
        self.speeds.extend(other.speeds);
        self
    }

    /// The spectra of every setup at grid speed `k`.
    fn at(&self, k: usize) -> impl Iterator<Item = &(f64, Vec<Complex<f64>>, f64)> {
        self.speeds.iter().skip(k).step_by(self.grid.points)
    }

    /// Whether `n` substeps keep every mode at grid speed `k` stable and within `tick_error`.
    fn suffices(&self, k: usize, step_s: f64, n: u32, tick_error: f64) -> bool {
        self.at(k).all(|(_, values, _)| {
            stable_with(values, step_s, MARGIN, n)
                && rk4_tick_error(values, step_s, n) <= tick_error
        })
    }

    /// The stable count at every speed, the most of them (`top`), the error of a tick of `top`
    /// substeps at its worst, then at each speed the fewest substeps within that error.
    fn needs(&self, step_s: f64) -> Result<Needs, StepTooLong> {
        let mut top = 1;
        let mut worst_speed_m_s = 0.0;
        let mut spectral_radius_per_s: f64 = 0.0;
        let mut stable = vec![1; self.grid.points];
        for (i, (v, values, radius)) in self.speeds.iter().enumerate() {
            spectral_radius_per_s = spectral_radius_per_s.max(*radius);
            let needed =
                stable_substeps(values, step_s, MARGIN, MAX_SUBSTEPS).ok_or(StepTooLong {
                    step_s,
                    speed_m_s: *v,
                    radius_per_s: *radius,
                })?;
            let k = i % self.grid.points;
            stable[k] = stable[k].max(needed);
            if needed > top {
                top = needed;
                worst_speed_m_s = *v;
            }
        }
        let tick_error = self
            .speeds
            .iter()
            .map(|(_, values, _)| rk4_tick_error(values, step_s, top))
            .fold(0.0, f64::max);
        let at_speed = (0..self.grid.points)
            .map(|k| {
                let n = (stable[k]..top)
                    .find(|&n| self.suffices(k, step_s, n, tick_error))
                    .unwrap_or(top);
                (self.grid.at(k), n)
            })
            .collect();
        Ok(Needs {
            at_speed,
            top,
            worst_speed_m_s,
            spectral_radius_per_s,
            tick_error,
        })
    }

    /// The substep plan of a step of `step_s`: at rest the fewest equal substeps that keep
    /// every decaying mode of these spectra decaying (the stiffest point), and by speed band
    /// the fewest that keep them decaying with no mode's error in one tick above what that
    /// count gives at its worst speed ([`SubstepPlan::tick_error`]).
    pub fn plan(&self, step_s: f64) -> Result<SubstepPlan, StepTooLong> {
        let needs = self.needs(step_s)?;
        let bands = self.bands(step_s, &needs);
        Ok(SubstepPlan {
            step_s,
            substeps: needs.top,
            bands,
            tick_error: needs.tick_error,
            worst_speed_m_s: needs.worst_speed_m_s,
            spectral_radius_per_s: needs.spectral_radius_per_s,
        })
    }

    /// Bands from each speed's need: the need made non-increasing with speed (a band holds
    /// the most any faster speed needs), runs of one count a band (the slowest merged past
    /// [`MAX_BANDS`]), and each band's count checked up to the next band's edge plus the
    /// hysteresis of one grid spacing (raised where that needs more).
    fn bands(&self, step_s: f64, needs: &Needs) -> SubstepBands {
        let at = &needs.at_speed;
        let mut falling: Vec<u32> = at.iter().map(|&(_, n)| n).collect();
        for k in (0..falling.len().saturating_sub(1)).rev() {
            falling[k] = falling[k].max(falling[k + 1]);
        }
        // (first grid index, count) of each run.
        let mut runs: Vec<(usize, u32)> = Vec::new();
        for (k, &n) in falling.iter().enumerate() {
            if runs.last().is_none_or(|&(_, last)| last != n) {
                runs.push((k, n));
            }
        }
        if runs.len() > MAX_BANDS {
            let merged = runs.len() - MAX_BANDS;
            runs.drain(1..=merged);
            runs[0].1 = falling[0];
        }
        let spacing_m_s = self.grid.at(1.min(self.grid.points - 1)) - self.grid.at(0);
        let mut bands = Vec::with_capacity(runs.len());
        for (b, &(first, count)) in runs.iter().enumerate() {
            // The grid points the band may run at: to the next band's first point and one past.
            let last = runs
                .get(b + 1)
                .map_or(at.len() - 1, |&(next, _)| (next + 1).min(at.len() - 1));
            let n = (count..needs.top)
                .find(|&n| (first..=last).all(|k| self.suffices(k, step_s, n, needs.tick_error)))
                .unwrap_or(needs.top);
            bands.push((at[first].0, n));
        }
        SubstepBands::new(&bands, spacing_m_s).unwrap_or(SubstepBands::uniform(needs.top))
    }

    /// Whether the run's `bands` give every speed of these spectra (a changed plant's) the
    /// substeps it needs by the same rule: `Err((speed m/s, substeps needed, substeps planned))`
    /// at the first speed they do not.
    pub fn fits(&self, step_s: f64, bands: &SubstepBands) -> Result<(), FitError> {
        let needs = self.needs(step_s).map_err(FitError::Step)?;
        for &(v, needed) in &needs.at_speed {
            for (b, (_, planned)) in bands.bands().enumerate() {
                let (lo, hi) = bands.range_m_s(b);
                if v >= lo && v <= hi && planned < needed {
                    return Err(FitError::Band {
                        speed_m_s: v,
                        needed,
                        planned,
                    });
                }
            }
        }
        Ok(())
    }
}

/// Why a changed plant does not fit a run's substep bands.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Step(StepTooLong),
    #[error(
        "at {speed_m_s:.3} m/s it needs {needed} RK4 substeps per tick and this run planned {planned}"
    )]
    Band {
        speed_m_s: f64,
        needed: u32,
        planned: u32,
    },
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
