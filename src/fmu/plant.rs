//! The rig as an FMU steps it: the daemon's own [`Rig`] (plant, drive, sensors), its inputs
//! held over each communication step and applied at its start, as a command applies at the
//! start of a daemon tick. Pure: no FMI types, no I/O; the shared library (clients/fmu) wraps it.
//!
//! A communication step `h` is cut into `k` equal ticks no longer than the config's tick
//! (`1 / realtime.rate-hz`): `k = h / tick` when `h` is a whole number of ticks (so a 1 ms step
//! of a 1 kHz config ticks exactly as the daemon does), else `ceil(h / tick)` ticks of `h / k`.
//! Each tick length gets its RK4 substeps by the daemon's rule ([`substep_plan_at`]).

use super::variables::{Input, Output};
use crate::analysis::substeps::PlantSpectra;
use crate::config::RigConfig;
use crate::config::parameters::Parameter;
use crate::integrator::{FixedStep, SubstepBands};
use crate::model::rig::Setup;
use crate::model::{Gimbal, Rotor};
use crate::rig::build::{MAX_KICK, MAX_ROTOR_RAD_S, plant_spectra, substep_plan_at};
use crate::rig::{Command, Reading, Rig};

/// The largest lateral acceleration an importer may apply, m/s^2 (ten times gravity: beyond
/// it the wheelset would leave the rollers long before).
pub const MAX_LATERAL_M_S2: f64 = 98.1;

/// Two step lengths this close (relative) are the same: a whole number of ticks.
const SAME_STEP: f64 = 1e-9;

/// The inputs as last set.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Inputs {
    speed_setpoint_m_s: f64,
    gimbal_locked: bool,
    rotor_driven: bool,
    rotor_speed_rad_s: f64,
    lateral_m_s2: f64,
    kick: bool,
    kick_y_m: f64,
    kick_psi_rad: f64,
}

/// What the plant last acted on (an input acts when it changed).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Applied {
    speed_setpoint_m_s: f64,
    gimbal_locked: bool,
    rotor: Rotor,
    kick: bool,
}

/// Step lengths whose substeps an instance keeps (a host stepping at ever new lengths plans
/// each once from the cached spectra; the oldest is forgotten past this).
const MAX_PLANS: usize = 256;

/// An FMU's plant.
#[derive(Clone, Debug)]
pub struct FmuPlant {
    /// The config with the parameters as set.
    config: RigConfig,
    rig: Rig,
    inputs: Inputs,
    applied: Applied,
    /// The length of one tick now, s, and its substeps (at rest), and by speed band.
    tick: FixedStep,
    bands: SubstepBands,
    /// A parameter changed since the plant was built or retuned.
    retune: bool,
    /// Steps taken (before the first, a changed parameter or input rebuilds the rig).
    steps: u64,
    /// Before the start: the rig is built from the parameters and inputs as set.
    settled: bool,
    /// Started ([`FmuPlant::start`]): from here inputs act through steps only.
    started: bool,
    /// The substep bands planned per tick length (by its bits) for the parameters and setup
    /// as set, the newest last, at most [`MAX_PLANS`].
    plans: std::collections::VecDeque<(u64, SubstepBands)>,
    /// The spectra those plans come from, computed at the first step after a change (None
    /// until then), with the setup they are of.
    spectra: Option<(Setup, PlantSpectra)>,
    reading: Reading,
}

impl FmuPlant {
    /// The plant of `config` at rest, its inputs at their start values.
    pub fn new(config: RigConfig) -> Result<Self, String> {
        let setup = config.gimbal.setup();
        let inputs = Inputs {
            speed_setpoint_m_s: 0.0,
            gimbal_locked: setup.gimbal == Gimbal::Locked,
            rotor_driven: setup.rotor.is_driven(),
            rotor_speed_rad_s: match setup.rotor {
                Rotor::Driven { rotor_rad_s } => rotor_rad_s,
                Rotor::Passive => 0.0,
            },
            lateral_m_s2: 0.0,
            kick: false,
            kick_y_m: 0.0,
            kick_psi_rad: 0.0,
        };
        let (rig, tick, bands) = build(&config, setup)?;
        let mut plant = Self {
            applied: applied(setup),
            config,
            rig,
            inputs,
            tick,
            bands,
            retune: false,
            steps: 0,
            settled: true,
            started: false,
            plans: std::collections::VecDeque::new(),
            spectra: None,
            reading: Reading::default(),
        };
        plant.reading = plant.peek();
        Ok(plant)
    }

    /// The config as the parameters now make it.
    pub fn config(&self) -> &RigConfig {
        &self.config
    }

    /// The length of one tick and its substeps.
    pub fn tick(&self) -> FixedStep {
        self.tick
    }

    /// Sets a parameter, checked as the config file's value would be (its range and the rules
    /// between keys); refused, nothing changes. The same value again costs nothing (an FMI
    /// importer's input table sets every tunable column before every step); a changed one is
    /// planned once, at the next step, which refuses a plant its step cannot integrate.
    pub fn set_parameter(&mut self, p: &Parameter, value: f64) -> Result<(), String> {
        if (p.get)(&self.config).to_bits() == value.to_bits() {
            return Ok(());
        }
        let mut candidate = self.config.clone();
        *(p.slot)(&mut candidate) = value;
        crate::config::validate_values(&candidate)
            .map_err(|v| format!("{} = {}: {}", v.key, v.value, v.rule))?;
        self.config = candidate;
        self.plans.clear();
        self.spectra = None;
        self.retune = true;
        self.settled = false;
        Ok(())
    }

    pub fn parameter(&self, p: &Parameter) -> f64 {
        (p.get)(&self.config)
    }

    /// Sets a Float64 input; refused (nothing changes) when not finite or beyond its range.
    pub fn set_f64(&mut self, input: Input, value: f64) -> Result<(), String> {
        let within = |lo: f64, hi: f64, unit: &str| {
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(value)
            } else {
                Err(format!("{value} {unit}: must lie in [{lo}, {hi}] {unit}"))
            }
        };
        self.settled = false;
        let i = &mut self.inputs;
        match input {
            Input::RollerSpeedSetpoint => {
                i.speed_setpoint_m_s = within(0.0, self.config.roller.max_speed_m_s, "m/s")?
            }
            Input::RotorSpeedCommand => {
                i.rotor_speed_rad_s = within(-MAX_ROTOR_RAD_S, MAX_ROTOR_RAD_S, "rad/s")?
            }
            Input::LateralExcitation => {
                i.lateral_m_s2 = within(-MAX_LATERAL_M_S2, MAX_LATERAL_M_S2, "m/s2")?;
            }
            Input::KickY => i.kick_y_m = within(-MAX_KICK, MAX_KICK, "m")?,
            Input::KickPsi => i.kick_psi_rad = within(-MAX_KICK, MAX_KICK, "rad")?,
            Input::GimbalLocked | Input::RotorDriven | Input::Kick => {
                return Err("a Boolean input".into());
            }
        }
        Ok(())
    }

    pub fn set_bool(&mut self, input: Input, value: bool) -> Result<(), String> {
        self.settled = false;
        match input {
            Input::GimbalLocked => self.inputs.gimbal_locked = value,
            Input::RotorDriven => self.inputs.rotor_driven = value,
            Input::Kick => self.inputs.kick = value,
            _ => return Err("a Float64 input".into()),
        }
        Ok(())
    }

    pub fn input_f64(&self, input: Input) -> Option<f64> {
        let i = &self.inputs;
        Some(match input {
            Input::RollerSpeedSetpoint => i.speed_setpoint_m_s,
            Input::RotorSpeedCommand => i.rotor_speed_rad_s,
            Input::LateralExcitation => i.lateral_m_s2,
            Input::KickY => i.kick_y_m,
            Input::KickPsi => i.kick_psi_rad,
            Input::GimbalLocked | Input::RotorDriven | Input::Kick => return None,
        })
    }

    pub fn input_bool(&self, input: Input) -> Option<bool> {
        Some(match input {
            Input::GimbalLocked => self.inputs.gimbal_locked,
            Input::RotorDriven => self.inputs.rotor_driven,
            Input::Kick => self.inputs.kick,
            _ => return None,
        })
    }

    /// A Float64 output after the last step (before the first: the rig at rest).
    pub fn output_f64(&self, output: Output) -> Option<f64> {
        let r = &self.reading;
        let x = &r.state;
        Some(match output {
            Output::Y => x[0],
            Output::Psi => x[1],
            Output::Xi => x[2],
            Output::YDot => x[3],
            Output::PsiDot => x[4],
            Output::XiDot => x[5],
            Output::LaserY => r.laser.y_m,
            Output::RollerSpeed => r.roller_speed_m_s,
            Output::RollerSetpoint => r.roller_setpoint_m_s,
            Output::RollerAngle => r.roller_angle_rad,
            Output::GimbalXi => r.gimbal_xi_rad,
            Output::RotorSpeed => r.rotor_rad_s,
            Output::LaserOutOfRange | Output::EncoderCount | Output::PlantFault => return None,
        })
    }

    pub fn output_bool(&self, output: Output) -> Option<bool> {
        Some(match output {
            Output::LaserOutOfRange => self.reading.laser.out_of_range,
            Output::PlantFault => self.reading.plant_fault,
            _ => return None,
        })
    }

    pub fn output_u32(&self, output: Output) -> Option<u32> {
        (output == Output::EncoderCount).then_some(self.reading.encoder_count)
    }

    /// Before the start: the plant with the parameters and the inputs as set now (what the
    /// importer reads in initialization mode). Later a no-op.
    pub fn settle(&mut self) -> Result<(), String> {
        if !self.started && !self.settled {
            let setup = self.setup();
            (self.rig, self.tick, self.bands) = build(&self.config, setup)?;
            self.applied = applied(setup);
            self.retune = false;
            self.settled = true;
            self.reading = self.peek();
        }
        Ok(())
    }

    /// The end of initialization: the rig as set now starts; from here an input or parameter
    /// acts from the next step on (no output follows one at once).
    pub fn start(&mut self) -> Result<(), String> {
        self.settle()?;
        self.started = true;
        Ok(())
    }

    /// One communication step of `step_s`. Ok(Some(why)): a kick the rig refused (the step
    /// was taken without it).
    pub fn step(&mut self, step_s: f64) -> Result<Option<String>, String> {
        if !(step_s.is_finite() && step_s > 0.0) {
            return Err(format!("communication step {step_s} s: must be positive"));
        }
        self.start()?;
        let config_tick_s = 1.0 / self.config.realtime.rate_hz;
        let ticks_f = step_s / config_tick_s;
        let whole = ticks_f.round();
        let (ticks, tick_s) = if whole >= 1.0 && (ticks_f - whole).abs() <= SAME_STEP * whole {
            (whole, config_tick_s)
        } else {
            let k = ticks_f.ceil().max(1.0);
            (k, step_s / k)
        };
        // A bound, not a hang: 10^7 ticks take some seconds.
        if ticks > 1e7 {
            return Err(format!(
                "communication step {step_s} s: more than 10^7 ticks of {config_tick_s} s"
            ));
        }
        if self.retune || tick_s != self.tick.step_s {
            self.replan(tick_s)?;
        }
        let refused = self.apply_inputs();
        for _ in 0..ticks as u64 {
            self.reading = self.rig.tick();
        }
        self.steps += 1;
        Ok(refused)
    }

    fn setup(&self) -> Setup {
        Setup {
            gimbal: if self.inputs.gimbal_locked {
                Gimbal::Locked
            } else {
                Gimbal::Free
            },
            rotor: rotor(&self.inputs),
            gear_ratio: self.config.gimbal.gear_ratio,
        }
    }

    /// The model of the parameters as set, and the substeps of a tick of `tick_s` by the
    /// daemon's rule.
    fn replan(&mut self, tick_s: f64) -> Result<(), String> {
        let model = self.config.model(None);
        let setup = self.setup();
        if self.spectra.as_ref().is_some_and(|(s, _)| *s != setup) {
            self.spectra = None;
            self.plans.clear();
        }
        let bands = match self
            .plans
            .iter()
            .find(|(bits, _)| *bits == tick_s.to_bits())
        {
            Some(&(_, bands)) => bands,
            None => {
                let (_, spectra) = self.spectra.get_or_insert_with(|| {
                    (setup, plant_spectra(&self.config, &model, setup, 0.0))
                });
                let bands = spectra.plan(tick_s).map_err(|e| e.to_string())?.bands;
                if self.plans.len() == MAX_PLANS {
                    self.plans.pop_front();
                }
                self.plans.push_back((tick_s.to_bits(), bands));
                bands
            }
        };
        if self.retune {
            self.rig.retune(model, self.config.gimbal.gear_ratio);
            self.retune = false;
        }
        let tick = FixedStep::new(tick_s, bands.max_count());
        if tick != self.tick {
            self.tick = tick;
            self.rig.set_tick(tick);
        }
        // (Also after a tick change, which resets them; the same bands keep their band.)
        self.bands = bands;
        self.rig.set_substep_bands(bands);
        Ok(())
    }

    /// Acts on the inputs that changed, as commands at the start of a daemon tick do.
    fn apply_inputs(&mut self) -> Option<String> {
        let i = self.inputs;
        let mut refused = None;
        if i.speed_setpoint_m_s != self.applied.speed_setpoint_m_s {
            self.applied.speed_setpoint_m_s = i.speed_setpoint_m_s;
            let set = Command::SetSpeed {
                speed_m_s: i.speed_setpoint_m_s,
            };
            if let Err(why) = self.rig.apply(&set) {
                refused = Some(format!(
                    "speed setpoint {} m/s: {why}",
                    i.speed_setpoint_m_s
                ));
            }
        }
        if i.gimbal_locked != self.applied.gimbal_locked {
            self.applied.gimbal_locked = i.gimbal_locked;
            self.rig.set_gimbal(i.gimbal_locked);
        }
        let r = rotor(&i);
        if r != self.applied.rotor {
            self.applied.rotor = r;
            self.rig.set_rotor(r);
        }
        self.rig.set_lateral_input(i.lateral_m_s2);
        if i.kick && !self.applied.kick {
            let kick = Command::Kick {
                y_m: i.kick_y_m,
                psi_rad: i.kick_psi_rad,
            };
            if let Err(why) = self.rig.apply(&kick) {
                refused = Some(format!(
                    "kick of {} m, {} rad: {why}",
                    i.kick_y_m, i.kick_psi_rad
                ));
            }
        }
        self.applied.kick = i.kick;
        refused
    }

    /// The sensors now without drawing their noise (a copy reads), so that the first step's
    /// samples are the daemon's first.
    fn peek(&self) -> Reading {
        self.rig.clone().read()
    }
}

fn rotor(i: &Inputs) -> Rotor {
    if i.rotor_driven {
        Rotor::Driven {
            rotor_rad_s: i.rotor_speed_rad_s,
        }
    } else {
        Rotor::Passive
    }
}

/// What a rig just built from `setup` acts on: the drive at rest, no kick yet (a kick set
/// before the first step is a change from false, the start value).
fn applied(setup: Setup) -> Applied {
    Applied {
        speed_setpoint_m_s: 0.0,
        gimbal_locked: setup.gimbal == Gimbal::Locked,
        rotor: setup.rotor,
        kick: false,
    }
}

/// The rig the daemon would build for `config` and `setup`, at rest, at the config's tick.
fn build(config: &RigConfig, setup: Setup) -> Result<(Rig, FixedStep, SubstepBands), String> {
    let model = config.model(None);
    let plan = substep_plan_at(config, &model, setup, 0.0, 1.0 / config.realtime.rate_hz)
        .map_err(|e| e.to_string())?;
    let mut rig = Rig::from_config(config, model, setup, &plan);
    rig.run_at(0.0);
    Ok((rig, FixedStep::new(plan.step_s, plan.substeps), plan.bands))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stepped(step_s: f64) -> FmuPlant {
        let mut p = FmuPlant::new(RigConfig::default()).expect("the default rig builds");
        p.step(step_s).expect("a positive step");
        p
    }

    #[test]
    fn a_step_is_cut_into_ticks_no_longer_than_the_config_s() {
        // 1 kHz default: whole numbers of ticks keep the tick exactly.
        for step_s in [1e-3, 1e-2, 0.001 * 3.0] {
            let p = stepped(step_s);
            assert_eq!(p.tick().step_s, 1e-3, "{step_s}");
        }
        // Off the grid: ceil(h / tick) equal ticks.
        assert_eq!(stepped(0.37e-3).tick().step_s, 0.37e-3);
        assert_eq!(stepped(2.5e-3).tick().step_s, 2.5e-3 / 3.0);
        // Simulated time follows the importer's steps exactly.
        let mut p = stepped(0.37e-3);
        p.step(2.5e-3).unwrap();
        assert!((p.rig.tick().sim_time_s - (0.37e-3 + 2.5e-3 + 2.5e-3 / 3.0)).abs() < 1e-15);
    }

    #[test]
    fn after_the_start_an_input_shows_only_after_the_next_step() {
        let mut p = FmuPlant::new(RigConfig::default()).unwrap();
        p.set_bool(Input::RotorDriven, true).unwrap();
        p.set_f64(Input::RotorSpeedCommand, 150.0).unwrap();
        // In initialization the outputs follow what was set (the InitialUnknowns' dependencies).
        p.settle().unwrap();
        assert_eq!(p.output_f64(Output::RotorSpeed), Some(150.0));
        p.start().unwrap();
        // From the start on, no direct feedthrough (the outputs' empty dependencies).
        p.set_f64(Input::RotorSpeedCommand, 100.0).unwrap();
        assert_eq!(p.output_f64(Output::RotorSpeed), Some(150.0));
        p.step(1e-3).unwrap();
        assert_eq!(p.output_f64(Output::RotorSpeed), Some(100.0));
    }

    #[test]
    fn bad_steps_values_and_parameters_are_refused_and_change_nothing() {
        let mut p = FmuPlant::new(RigConfig::default()).unwrap();
        for step_s in [0.0, -1e-3, f64::NAN, f64::INFINITY, 1e5] {
            assert!(p.step(step_s).is_err(), "{step_s}");
        }
        let mass = crate::config::parameters::find("wheelset.mass-kg").unwrap();
        for bad in [f64::NAN, -17.0, 1e300] {
            let e = p.set_parameter(mass, bad).unwrap_err();
            assert!(
                e.contains("wheelset.mass-kg") && e.contains("must lie in"),
                "{e}"
            );
        }
        assert_eq!(p.parameter(mass), 17.0);
        assert!(p.set_f64(Input::RollerSpeedSetpoint, 7.0).is_err());
        assert!(p.set_f64(Input::KickY, f64::NAN).is_err());
        assert!(p.set_f64(Input::LateralExcitation, 1e300).is_err());
        assert_eq!(p.input_f64(Input::KickY), Some(0.0));
    }
}
