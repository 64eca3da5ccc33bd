//! Continuation of the hunting limit cycle in running speed, by simulation: from a settled
//! cycle the speed is stepped down (and from rest stepped up) in small steps, the whole state
//! carried from one speed to the next, so a cycle that coexists with stable rest (a subcritical
//! Hopf bifurcation) is followed down to its fold. Pure: the daemon's integrator, no I/O.

use crate::integrator::FixedStep;
use crate::model::plant::idx;
use crate::model::rig::Setup;
use crate::model::{RigModel, State};
use crate::sim::Simulation;

/// How the branches are followed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuationPlan {
    pub stepper: FixedStep,
    /// The speed step, m/s: the fold and the onset are bracketed to within one step.
    pub step_m_s: f64,
    /// The down branch starts here, on a cycle settled from one and a half clearances.
    pub top_m_s: f64,
    /// Neither branch goes below this speed; the up branch starts from rest three steps below
    /// the down branch's last speed.
    pub bottom_m_s: f64,
    /// The amplitude judged in windows of this length, s (a few hunting periods).
    pub window_s: f64,
    /// At most this long at each speed before it is judged, s.
    pub max_dwell_s: f64,
    /// Both branches together stop after this much simulated time, s.
    pub max_total_s: f64,
    /// A cycle is held while its amplitude stays above this, m (a tenth of the clearance).
    pub hold_m: f64,
    /// The up branch's disturbance at each speed, m.
    pub disturbance_m: f64,
}

/// One speed of a branch.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BranchPoint {
    pub speed_m_s: f64,
    /// Peak |y| over the last window at this speed, m.
    pub amplitude_m: f64,
    /// From upward zero crossings of y in the last window; None near rest.
    pub frequency_hz: Option<f64>,
    /// The cycle is held (amplitude above `hold_m` and steady) at this speed.
    pub cycle: bool,
    /// Simulated seconds spent at this speed.
    pub dwell_s: f64,
}

/// Both branches and what they show.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Continuation {
    /// From the settled cycle at `top_m_s` downwards, until the cycle is lost.
    pub down: Vec<BranchPoint>,
    /// From rest at `bottom_m_s` upwards, until a cycle forms.
    pub up: Vec<BranchPoint>,
    /// The lowest speed of the down branch that still holds the cycle: the fold, to one step.
    pub fold_m_s: Option<f64>,
    /// The first speed of the down branch where the cycle is lost.
    pub lost_m_s: Option<f64>,
    /// The first speed of the up branch where a small disturbance grows into the cycle.
    pub onset_m_s: Option<f64>,
    /// `onset - fold`: where stable rest and the cycle coexist, m/s (0 when supercritical
    /// at this resolution).
    pub window_m_s: Option<f64>,
    pub step_m_s: f64,
    /// The branches stopped at `max_total_s` before they ended.
    pub budget_exhausted: bool,
}

/// Windows between the two peaks compared to call a cycle steady.
const STEADY_SPAN: usize = 4;

struct Window {
    peak_m: f64,
    frequency_hz: Option<f64>,
}

/// Runs `sim` for `seconds` and returns the peak |y| and the frequency of y's upward zero
/// crossings in that time.
fn window(sim: &mut Simulation, seconds: f64) -> Window {
    let dt = sim.stepper().step_s;
    let steps = ((seconds / dt).round() as u64).max(1);
    let mut peak_m = 0.0_f64;
    let mut crossings = (0_usize, 0.0, 0.0);
    let mut previous = sim.state[idx::Y];
    for _ in 0..steps {
        sim.step();
        let y = sim.state[idx::Y];
        peak_m = peak_m.max(y.abs());
        if previous < 0.0 && y >= 0.0 {
            let t = sim.time_s() - dt * y / (y - previous);
            if crossings.0 == 0 {
                crossings.1 = t;
            }
            crossings.2 = t;
            crossings.0 += 1;
        }
        previous = y;
    }
    let (count, first, last) = crossings;
    Window {
        peak_m,
        frequency_hz: (count >= 2).then(|| (count - 1) as f64 / (last - first)),
    }
}

/// What a dwell at one speed of the down branch showed: the cycle held (steady above
/// `hold_m`) or lost (fallen below half of it, or not steady within `max_dwell_s`).
fn dwell(sim: &mut Simulation, plan: &ContinuationPlan, speed_m_s: f64) -> BranchPoint {
    // Peaks of the last windows, newest last; steady when the newest is within 0.5 % of the
    // one STEADY_SPAN windows before (so a slow drift near the fold is not taken for a cycle).
    let mut peaks = [f64::NAN; STEADY_SPAN + 1];
    let mut spent_s = 0.0;
    loop {
        let w = window(sim, plan.window_s);
        spent_s += plan.window_s;
        peaks.rotate_left(1);
        peaks[STEADY_SPAN] = w.peak_m;
        let steady = (w.peak_m - peaks[0]).abs() <= 0.005 * w.peak_m.max(peaks[0]);
        let decided = w.peak_m < 0.5 * plan.hold_m || steady || spent_s >= plan.max_dwell_s;
        if decided {
            return BranchPoint {
                speed_m_s,
                amplitude_m: w.peak_m,
                frequency_hz: (w.peak_m > 0.01 * plan.hold_m)
                    .then_some(w.frequency_hz)
                    .flatten(),
                cycle: w.peak_m >= plan.hold_m && steady,
                dwell_s: spent_s,
            };
        }
    }
}

/// A dwell at one speed of the up branch: `cycle` is true when the disturbance grows (window
/// over window) or has reached the cycle; false when it decays.
fn dwell_up(sim: &mut Simulation, plan: &ContinuationPlan, speed_m_s: f64) -> BranchPoint {
    let mut previous = window(sim, plan.window_s).peak_m;
    let mut spent_s = plan.window_s;
    loop {
        let w = window(sim, plan.window_s);
        spent_s += plan.window_s;
        let grows = w.peak_m > previous * 1.001;
        let decided = w.peak_m >= plan.hold_m || !grows || spent_s >= plan.max_dwell_s;
        previous = w.peak_m;
        if decided {
            return BranchPoint {
                speed_m_s,
                amplitude_m: w.peak_m,
                frequency_hz: w.frequency_hz,
                cycle: grows || w.peak_m >= plan.hold_m,
                dwell_s: spent_s,
            };
        }
    }
}

/// Follows the cycle down from `plan.top_m_s` and rest up from `plan.bottom_m_s`.
pub fn continue_cycle(
    model: &RigModel,
    setup: &Setup,
    plan: &ContinuationPlan,
    large_start_m: f64,
) -> Continuation {
    let speed = |from: f64, k: usize, sign: f64| from + sign * plan.step_m_s * k as f64;
    let mut sim = Simulation::new(
        model.plant,
        plan.stepper,
        model.operating(setup, plan.top_m_s),
        State::ith(idx::Y, large_start_m),
    );
    let mut spent_s = 0.0;
    let mut budget_exhausted = false;
    let mut down = Vec::new();
    for k in 0.. {
        let v = speed(plan.top_m_s, k, -1.0);
        if v < plan.bottom_m_s - 1e-12 {
            break;
        }
        if spent_s >= plan.max_total_s {
            budget_exhausted = true;
            break;
        }
        sim.operating = model.operating(setup, v);
        let point = dwell(&mut sim, plan, v);
        spent_s += point.dwell_s;
        down.push(point);
        if !point.cycle {
            break;
        }
    }
    // The up branch starts three steps below where the down branch ended: lower, rest is
    // stable (the down branch's last point decayed).
    let up_from = down
        .last()
        .map_or(plan.bottom_m_s, |p| p.speed_m_s - 3.0 * plan.step_m_s)
        .max(plan.bottom_m_s);
    let mut up = Vec::new();
    let mut sim = Simulation::new(
        model.plant,
        plan.stepper,
        model.operating(setup, up_from),
        State::zeros(),
    );
    for k in 0.. {
        let v = speed(up_from, k, 1.0);
        if v > plan.top_m_s + 1e-12 {
            break;
        }
        if spent_s >= plan.max_total_s {
            budget_exhausted = true;
            break;
        }
        sim.operating = model.operating(setup, v);
        // A fresh small disturbance at every speed: rest that has decayed to nothing would
        // otherwise take arbitrarily long to grow once it is unstable.
        if sim.state[idx::Y].abs() < plan.disturbance_m {
            sim.state[idx::Y] = plan.disturbance_m;
        }
        let point = dwell_up(&mut sim, plan, v);
        spent_s += point.dwell_s;
        up.push(point);
        if point.cycle {
            break;
        }
    }
    // A fold only where the cycle was lost: held down to the bottom is no fold.
    let lost = down.iter().any(|p| !p.cycle);
    let fold_m_s = down
        .iter()
        .rev()
        .find(|p| p.cycle)
        .map(|p| p.speed_m_s)
        .filter(|_| lost);
    let lost_m_s = down.iter().find(|p| !p.cycle).map(|p| p.speed_m_s);
    let onset_m_s = up.iter().find(|p| p.cycle).map(|p| p.speed_m_s);
    let window_m_s = match (fold_m_s, onset_m_s) {
        (Some(f), Some(o)) => Some((o - f).max(0.0)),
        _ => None,
    };
    Continuation {
        down,
        up,
        fold_m_s,
        lost_m_s,
        onset_m_s,
        window_m_s,
        step_m_s: plan.step_m_s,
        budget_exhausted,
    }
}
