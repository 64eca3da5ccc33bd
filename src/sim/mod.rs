//! A running plant: state, simulated time and the fixed-step integrator, stepped one tick at a
//! time. The offline simulator and (later) the real-time daemon drive this same type, so a
//! lockstep daemon run and `rig-sim simulate` produce the same samples.

use crate::integrator::{FixedStep, SubstepBands};
use crate::model::{LinearPlant, Operating, State};

#[derive(Clone, Copy, Debug)]
pub struct Simulation {
    plant: LinearPlant,
    stepper: FixedStep,
    /// The substeps by running speed (one band of `stepper.substeps` unless
    /// [`Simulation::with_bands`]), and the band of the last step.
    bands: SubstepBands,
    band: usize,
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
            bands: SubstepBands::uniform(stepper.substeps),
            band: 0,
            state,
            operating,
            ticks: 0,
            base_time_s: 0.0,
            base_ticks: 0,
        }
    }

    /// The same simulation with its substeps chosen by speed band (the planned bands of the
    /// daemon and `rig-sim simulate`).
    pub fn with_bands(mut self, bands: SubstepBands) -> Self {
        self.bands = bands;
        self.band = 0;
        self
    }

    /// [`Simulation::with_bands`] in place; the same bands keep the band they are in.
    pub fn set_bands(&mut self, bands: SubstepBands) {
        if bands != self.bands {
            self.bands = bands;
            self.band = 0;
        }
    }

    /// Advances one step with the current operating point held (zero-order hold), in the
    /// substeps of the running speed's band.
    #[inline]
    pub fn step(&mut self) {
        self.band = self.bands.select(self.band, self.operating.speed_m_s);
        let substeps = self.bands.count(self.band);
        let law = self.plant.at(&self.operating);
        // Chosen once per step, so the linear plant runs a straight line of arithmetic with no
        // contact branches inside the RK4 stages (twice as fast as deciding in each stage).
        self.state = if law.is_linear() {
            let law = law.linear();
            self.stepper
                .advance_in(substeps, |x| law.derivative(x), &self.state)
        } else {
            self.stepper
                .advance_in(substeps, |x| law.derivative(x), &self.state)
        };
        self.ticks += 1;
    }

    /// The substeps the last step took.
    pub fn substeps(&self) -> u32 {
        self.bands.count(self.band)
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
    /// The bands give way to the new step's count at every speed.
    pub fn set_stepper(&mut self, stepper: FixedStep) {
        self.base_time_s = self.time_s();
        self.base_ticks = self.ticks;
        self.stepper = stepper;
        self.bands = SubstepBands::uniform(stepper.substeps);
        self.band = 0;
    }

    /// A changed plant from the next step on (a parameter changed at run time).
    pub fn set_plant(&mut self, plant: LinearPlant) {
        self.plant = plant;
    }

    pub fn stepper(&self) -> FixedStep {
        self.stepper
    }
}
