//! Hunting limit cycles of the nonlinear plant, by simulation: the amplitude and frequency a
//! run settles into, a bifurcation diagram from two starts (near rest and on a large cycle),
//! and the slow speed ramp-down. Pure: the same integrator the daemon runs, no I/O.

use crate::integrator::FixedStep;
use crate::model::plant::idx;
use crate::model::rig::Setup;
use crate::model::{RigModel, State};
use crate::sim::Simulation;

/// How long each run lasts and how it is judged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunLength {
    pub stepper: FixedStep,
    /// Simulated time before measuring, s.
    pub settle_s: f64,
    /// Simulated time measured, s (two halves are compared to judge decay or growth).
    pub measure_s: f64,
}

/// What a run settled into.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// No motion left to measure.
    Rest,
    /// Still shrinking over the measured window (more than 2 % between its halves).
    Decaying,
    /// A steady oscillation (within 2 %): a limit cycle.
    Cycle,
    /// Still growing.
    Growing,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Settled {
    /// Peak |y| over the second half of the measured window, m.
    pub amplitude_m: f64,
    /// From upward zero crossings of y over the measured window; None at rest.
    pub frequency_hz: Option<f64>,
    pub outcome: Outcome,
}

/// Peak |y| below this counts as rest.
const REST_M: f64 = 1e-7;
const STEADY: f64 = 0.02;

/// Runs the plant at `speed_m_s` from lateral displacement `y0_m` and measures what it
/// settles into.
pub fn settle(
    model: &RigModel,
    setup: &Setup,
    speed_m_s: f64,
    y0_m: f64,
    run: &RunLength,
) -> Settled {
    settle_from(model, setup, speed_m_s, State::ith(idx::Y, y0_m), run).0
}

/// Settles the cycle at `speed_m_s` from a lateral displacement `y0_m` and returns the state
/// it ends in: a state on the cycle, to start other runs from.
pub fn cycle_state(
    model: &RigModel,
    setup: &Setup,
    speed_m_s: f64,
    y0_m: f64,
    run: &RunLength,
) -> State {
    settle_from(model, setup, speed_m_s, State::ith(idx::Y, y0_m), run).1
}

/// Runs the plant at `speed_m_s` from the whole state `start` and measures what it settles
/// into; also returns the final state.
pub fn settle_from(
    model: &RigModel,
    setup: &Setup,
    speed_m_s: f64,
    start: State,
    run: &RunLength,
) -> (Settled, State) {
    let mut sim = Simulation::new(
        model.plant,
        run.stepper,
        model.operating(setup, speed_m_s),
        start,
    );
    let dt = run.stepper.step_s;
    let settle_steps = (run.settle_s / dt).round() as u64;
    let half_steps = ((run.measure_s / dt).round() as u64 / 2).max(1);
    for _ in 0..settle_steps {
        sim.step();
    }
    let mut crossings = Vec::new();
    let mut peaks = [0.0_f64; 2];
    let mut previous = sim.state[idx::Y];
    for peak in &mut peaks {
        for _ in 0..half_steps {
            sim.step();
            let y = sim.state[idx::Y];
            *peak = peak.max(y.abs());
            if previous < 0.0 && y >= 0.0 {
                // Linear interpolation of the crossing instant.
                crossings.push(sim.time_s() - dt * y / (y - previous));
            }
            previous = y;
        }
    }
    let amplitude_m = peaks[1];
    let outcome = if amplitude_m < REST_M {
        Outcome::Rest
    } else if peaks[1] < peaks[0] * (1.0 - STEADY) {
        Outcome::Decaying
    } else if peaks[1] > peaks[0] * (1.0 + STEADY) {
        Outcome::Growing
    } else {
        Outcome::Cycle
    };
    let frequency_hz = (outcome != Outcome::Rest && crossings.len() >= 2)
        .then(|| (crossings.len() - 1) as f64 / (crossings[crossings.len() - 1] - crossings[0]));
    (
        Settled {
            amplitude_m,
            frequency_hz,
            outcome,
        },
        sim.state,
    )
}

/// One point of a slow ramp-down: the running speed and the peak |y| of the last second.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RampPoint {
    pub speed_m_s: f64,
    pub amplitude_m: f64,
}

/// A slow speed ramp-down from a large cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    pub from_m_s: f64,
    pub to_m_s: f64,
    /// Deceleration, m/s^2 (positive).
    pub rate_m_s2: f64,
    /// Initial lateral displacement, m.
    pub y0_m: f64,
    /// The envelope is sampled this often, s.
    pub sample_s: f64,
}

/// Starts at `ramp.y0_m` at `ramp.from_m_s` and lowers the speed to `ramp.to_m_s`.
pub fn ramp_down(
    model: &RigModel,
    setup: &Setup,
    ramp: &Ramp,
    stepper: FixedStep,
) -> Vec<RampPoint> {
    let Ramp {
        from_m_s,
        to_m_s,
        rate_m_s2,
        y0_m,
        sample_s,
    } = *ramp;
    let mut sim = Simulation::new(
        model.plant,
        stepper,
        model.operating(setup, from_m_s),
        State::ith(idx::Y, y0_m),
    );
    let dt = stepper.step_s;
    let steps = ((from_m_s - to_m_s) / rate_m_s2 / dt).round() as u64;
    let per_sample = ((sample_s / dt).round() as u64).max(1);
    let mut points = Vec::with_capacity((steps / per_sample) as usize + 1);
    let mut peak = 0.0_f64;
    for n in 1..=steps {
        let v = from_m_s - rate_m_s2 * n as f64 * dt;
        sim.operating = model.operating(setup, v);
        sim.step();
        peak = peak.max(sim.state[idx::Y].abs());
        if n % per_sample == 0 {
            points.push(RampPoint {
                speed_m_s: v,
                amplitude_m: peak,
            });
            peak = 0.0;
        }
    }
    points
}
