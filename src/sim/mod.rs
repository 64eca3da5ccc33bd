//! A running plant: state, simulated time and the fixed-step integrator, stepped one tick at a
//! time. The offline simulator and (later) the real-time daemon drive this same type, so a
//! lockstep daemon run and `rig-sim simulate` produce the same samples.

use crate::integrator::FixedStep;
use crate::model::{LinearPlant, Operating, State};

#[derive(Clone, Copy, Debug)]
pub struct Simulation {
    plant: LinearPlant,
    stepper: FixedStep,
    pub state: State,
    pub operating: Operating,
    ticks: u64,
    /// Where the current step length began: its time and tick (0 and 0 unless the step was
    /// changed, [`Simulation::set_stepper`]).
    base_time_s: f64,
    base_ticks: u64,
}

impl Simulation {
    pub fn new(plant: LinearPlant, stepper: FixedStep, operating: Operating, state: State) -> Self {
        Self {
            plant,
            stepper,
            state,
            operating,
            ticks: 0,
            base_time_s: 0.0,
            base_ticks: 0,
        }
    }

    /// Advances one step with the current operating point held (zero-order hold).
    #[inline]
    pub fn step(&mut self) {
        let (plant, op) = (self.plant, self.operating);
        // Chosen once per step, so the linear plant runs a straight line of arithmetic with no
        // contact branches inside the RK4 stages (twice as fast as deciding in each stage).
        self.state = if plant.contact().is_linear() {
            self.stepper
                .advance(|x| plant.linear_derivative(x, &op), &self.state)
        } else {
            self.stepper
                .advance(|x| plant.derivative(x, &op), &self.state)
        };
        self.ticks += 1;
    }

    /// Advances the time one step with the state held (the plant guard has tripped).
    pub fn hold(&mut self) {
        self.ticks += 1;
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Simulated time in seconds: ticks times the step, so it never drifts by summation (from
    /// the last change of the step on: with one step length all run, exactly ticks x step).
    pub fn time_s(&self) -> f64 {
        self.base_time_s + (self.ticks - self.base_ticks) as f64 * self.stepper.step_s
    }

    /// Steps of another length from the next step on (an FMU's importer chose another
    /// communication step); the time so far is kept.
    pub fn set_stepper(&mut self, stepper: FixedStep) {
        self.base_time_s = self.time_s();
        self.base_ticks = self.ticks;
        self.stepper = stepper;
    }

    /// A changed plant from the next step on (a parameter changed at run time).
    pub fn set_plant(&mut self, plant: LinearPlant) {
        self.plant = plant;
    }

    pub fn stepper(&self) -> FixedStep {
        self.stepper
    }
}
