//! The rig around the wheelset: the roller's motor, the gimbal clamp and rotor drive, the
//! kicks, and the virtual sensors the DAQ reads. Pure: no clocks, no I/O. The real-time loop
//! calls [`Rig::apply`] for each command and [`Rig::tick`] once per period.

pub mod build;
pub mod commands;
pub mod excitation;
pub mod guard;
pub mod motor;
pub mod sensors;

pub use crate::model::Rotor;
pub use commands::{Command, CommandLimits};
pub use excitation::Excitation;
pub use guard::{Breach, Guard, Trip};
pub use motor::Motor;
pub use sensors::{Encoder, EncoderReading, GimbalSensor, Laser, LaserOptions, LaserReading};

use crate::integrator::{FixedStep, SubstepBands};
use crate::model::climb::{ClimbWatch, ClimbWindow, FlangeClimb};
use crate::model::plant::idx;
use crate::model::rig::Setup;
use crate::model::{Gimbal, RigModel, State};
use crate::sim::Simulation;

/// What every tick produces: the sensors as the DAQ sees them, and the truth behind them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reading {
    pub sim_time_s: f64,
    pub roller_speed_m_s: f64,
    pub roller_setpoint_m_s: f64,
    pub roller_angle_rad: f64,
    pub encoder_count: u32,
    /// The encoder's index and channel levels (published when `roller.encoder-index` is on).
    pub encoder: EncoderReading,
    pub laser: LaserReading,
    pub gimbal_xi_rad: f64,
    pub rotor_rad_s: f64,
    pub gimbal_locked: bool,
    pub rotor_driven: bool,
    /// The plant guard has tripped (latched until a reset): the wheelset is held, the roller
    /// comes to rest ([`guard`]).
    pub plant_fault: bool,
    /// The flange contact's lateral force over the wheel load, Y/Q (0 with the flange off or
    /// within the clearance; [`crate::model::climb`]).
    pub flange_y_over_q: f64,
    /// Y/Q above Nadal's limit now: a flange-climb risk.
    pub flange_climb_risk: bool,
    pub state: State,
}

/// The simulated rig.
#[derive(Clone, Debug)]
pub struct Rig {
    model: RigModel,
    sim: Simulation,
    setup: Setup,
    motor: Motor,
    encoder: Encoder,
    laser: Laser,
    gimbal_sensor: GimbalSensor,
    excitation: Option<Excitation>,
    /// A lateral acceleration from outside (an FMU's input), m/s^2, added to the excitation.
    lateral_input_m_s2: f64,
    roller_angle_rad: f64,
    guard: Guard,
    climb: Option<FlangeClimb>,
    /// Y/Q over the climb window (allocated with the flange's watch, before any tick).
    climb_window: Option<ClimbWindow>,
    climb_watch: ClimbWatch,
}

impl Rig {
    pub fn new(
        model: RigModel,
        setup: Setup,
        stepper: FixedStep,
        motor: Motor,
        encoder: Encoder,
        laser: Laser,
    ) -> Self {
        let operating = model.operating(&setup, 0.0);
        let sim = Simulation::new(model.plant, stepper, operating, State::zeros());
        let guard = Guard::new(model.plant.contact().stops);
        Self {
            guard,
            climb: None,
            climb_window: None,
            climb_watch: ClimbWatch::default(),
            model,
            sim,
            setup,
            motor,
            encoder,
            laser,
            gimbal_sensor: GimbalSensor::Truth,
            excitation: None,
            lateral_input_m_s2: 0.0,
            roller_angle_rad: 0.0,
        }
    }

    /// Watches the flange contact's Y/Q against Nadal's limit (None: no flange).
    pub fn with_flange_climb(mut self, climb: Option<FlangeClimb>) -> Self {
        self.climb = climb;
        self.climb_window = climb.map(|c| ClimbWindow::new(c.window_m));
        self
    }

    /// The run's flange contacts so far: peak Y/Q and flange-climb risk events.
    pub fn climb_watch(&self) -> ClimbWatch {
        self.climb_watch
    }

    /// Measures the gimbal angle with `sensor` from now on (default: the true xi).
    pub fn with_gimbal_sensor(mut self, sensor: GimbalSensor) -> Self {
        self.gimbal_sensor = sensor;
        self
    }

    /// A band-limited lateral excitation from the next step on, or none.
    pub fn set_excitation(&mut self, excitation: Option<Excitation>) {
        self.excitation = excitation;
    }

    /// A lateral acceleration applied from outside from the next step on, m/s^2, held over
    /// each step (added to the excitation).
    pub fn set_lateral_input(&mut self, acceleration_m_s2: f64) {
        self.lateral_input_m_s2 = acceleration_m_s2;
    }

    /// The plant's substeps by speed band from the next tick on (a plan's bands for the
    /// configured tick).
    pub fn with_substep_bands(mut self, bands: SubstepBands) -> Self {
        self.sim = self.sim.with_bands(bands);
        self
    }

    /// [`Rig::with_substep_bands`] in place (the band kept when the bands are the same).
    pub fn set_substep_bands(&mut self, bands: SubstepBands) {
        self.sim.set_bands(bands);
    }

    /// Ticks of another length from the next tick on (the plant's stepper and the laser's
    /// sample period); the time so far is kept. The caller plans the substeps
    /// ([`build::substep_plan_at`]).
    pub fn set_tick(&mut self, stepper: FixedStep) {
        self.sim.set_stepper(stepper);
        self.laser.set_sample_period(stepper.step_s);
    }

    /// The physics changed from the next step on: another model (its parameters) and gear
    /// ratio; the state, the roller and the sensors go on. The caller checks the substeps.
    pub fn retune(&mut self, model: RigModel, gear_ratio: f64) {
        self.model = model;
        self.setup.gear_ratio = gear_ratio;
        self.sim.set_plant(model.plant);
    }

    /// The tick's length, s.
    pub fn step_s(&self) -> f64 {
        self.sim.stepper().step_s
    }

    /// Acts on one command. Err: why the rig refused it (nothing changed): a kick that would
    /// start beyond a stop, or a speed or kick while the plant guard is tripped.
    pub fn apply(&mut self, command: &Command) -> Result<(), &'static str> {
        match *command {
            Command::SetSpeed { speed_m_s } => {
                self.refuse_when_tripped()?;
                self.motor.set_setpoint(speed_m_s)
            }
            Command::Gimbal { locked, rotor } => {
                self.set_gimbal(locked);
                if let Some(r) = rotor {
                    self.set_rotor(r);
                }
            }
            Command::Kick { y_m, psi_rad } => {
                self.refuse_when_tripped()?;
                self.guard.kick_allowed(&self.sim.state, y_m, psi_rad)?;
                self.sim.state[idx::Y] += y_m;
                self.sim.state[idx::PSI] += psi_rad;
            }
            Command::Reset => {
                self.sim.state = State::zeros();
                self.motor.reset();
                self.roller_angle_rad = 0.0;
                self.encoder.reset();
                self.guard.reset();
            }
        }
        Ok(())
    }

    fn refuse_when_tripped(&self) -> Result<(), &'static str> {
        if self.guard.tripped() {
            Err("plant fault: the rig is stopped until a reset")
        } else {
            Ok(())
        }
    }

    /// The plant guard: its latched trip, the first trip and the count.
    pub fn guard(&self) -> &Guard {
        &self.guard
    }

    /// Clamps (the clamp holds the gimbal at its centre) or releases the gimbal; the rotor
    /// keeps turning as its mode says.
    pub fn set_gimbal(&mut self, locked: bool) {
        self.setup.gimbal = if locked { Gimbal::Locked } else { Gimbal::Free };
        if locked {
            self.sim.state[idx::XI] = 0.0;
            self.sim.state[idx::XI_DOT] = 0.0;
        }
    }

    /// Passive (geared to the axle at the rig's ratio) or driven; the clamp is untouched.
    pub fn set_rotor(&mut self, rotor: Rotor) {
        self.setup.rotor = rotor;
    }

    /// Brings the roller to rest on a ramp at the drive's acceleration limit (a received
    /// message's `on-timeout = "stop"`).
    pub fn stop_on_ramp(&mut self) {
        self.motor.stop_on_ramp();
    }

    /// A setpoint ramp (scenarios and `rig-sim ctl`; the CAN and iceoryx2 commands set steps).
    /// Refused while the plant guard is tripped.
    pub fn ramp_speed(&mut self, to_m_s: f64, rate_m_s2: f64) -> Result<(), &'static str> {
        self.refuse_when_tripped()?;
        self.motor.ramp_to(to_m_s, rate_m_s2);
        Ok(())
    }

    /// Changes the wheels' conicity from the next step on ([`RigModel::with_conicity`]). The
    /// caller checks that the planned substeps still suffice
    /// ([`crate::rig::build::substep_plan`]).
    pub fn set_conicity(&mut self, conicity: f64) {
        self.model = self.model.with_conicity(conicity);
        self.sim.set_plant(self.model.plant);
    }

    pub fn conicity(&self) -> f64 {
        self.model.wheelset.conicity
    }

    pub fn setpoint_m_s(&self) -> f64 {
        self.motor.setpoint_m_s()
    }

    pub fn gimbal_locked(&self) -> bool {
        self.setup.gimbal == Gimbal::Locked
    }

    /// The true state now.
    pub fn state(&self) -> State {
        self.sim.state
    }

    pub fn ramping(&self) -> bool {
        self.motor.ramping()
    }

    /// One period: the motor moves the roller, the wheelset follows, the sensors sample.
    #[inline]
    pub fn tick(&mut self) -> Reading {
        let step_s = self.sim.stepper().step_s;
        let speed_before = self.motor.speed_m_s();
        let speed = self.motor.advance(step_s);
        // The roller angle integrates the mean speed over the step (exact for a linear ramp).
        self.roller_angle_rad +=
            0.5 * (speed_before + speed) * step_s / self.encoder.roller_radius_m;
        self.sim.operating = self.model.operating(&self.setup, speed);
        if let Some(e) = &mut self.excitation {
            self.sim.operating.lateral_excitation_m_s2 = self.lateral_input_m_s2 + e.sample_m_s2();
        } else if self.lateral_input_m_s2 != 0.0 {
            self.sim.operating.lateral_excitation_m_s2 = self.lateral_input_m_s2;
        }
        if self.guard.tripped() {
            self.sim.hold();
        } else {
            let before = self.sim.state;
            self.sim.step();
            if let Some(breach) = self.guard.breach(&self.sim.state) {
                self.sim.state = self.guard.trip(breach, self.sim.time_s(), &before);
                self.motor.stop_on_ramp();
            }
        }
        if let (Some(c), Some(window)) = (&self.climb, &mut self.climb_window) {
            let y_over_q = c.y_over_q(self.sim.state[idx::Y]);
            let windowed = window.push(y_over_q, speed * step_s);
            self.climb_watch.observe(y_over_q, windowed, c.nadal_limit);
        }
        self.read()
    }

    /// The sensors now, without stepping.
    pub fn read(&mut self) -> Reading {
        let state = self.sim.state;
        let op = self.sim.operating;
        let encoder = self.encoder.read(self.roller_angle_rad);
        Reading {
            sim_time_s: self.sim.time_s(),
            roller_speed_m_s: op.speed_m_s,
            roller_setpoint_m_s: self.motor.setpoint_m_s(),
            roller_angle_rad: self.roller_angle_rad,
            encoder_count: encoder.count,
            encoder,
            laser: self.laser.read(state[idx::Y], state[idx::PSI]),
            gimbal_xi_rad: self.gimbal_sensor.read(state[idx::XI]),
            rotor_rad_s: op.rotor_rad_s,
            gimbal_locked: op.gimbal == Gimbal::Locked,
            rotor_driven: self.setup.rotor.is_driven(),
            plant_fault: self.guard.tripped(),
            flange_y_over_q: self.climb.map_or(0.0, |c| c.y_over_q(state[idx::Y])),
            flange_climb_risk: self.climb_watch.over,
            state,
        }
    }

    /// Already running at `speed_m_s`, as `rig-sim simulate` starts.
    pub fn run_at(&mut self, speed_m_s: f64) {
        self.motor.run_at(speed_m_s);
        self.sim.operating = self.model.operating(&self.setup, self.motor.speed_m_s());
    }
}
