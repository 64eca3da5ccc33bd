//! One FMU instance: the plant, the FMI state it is in, and its logger. Every `fmi3*` entry
//! point of the library reaches the plant through here; nothing here knows C types but the
//! logger's.

use rig_sim::config::RigConfig;
use rig_sim::fmu::FmuPlant;
use rig_sim::fmu::variables::{Causality, Kind, Role, Variable, lookup};
use std::ffi::{CString, c_char, c_void};

/// FMI's status codes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(dead_code)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// `fmi3LogMessageCallback`.
pub type LogMessage = extern "C" fn(
    environment: *mut c_void,
    status: Status,
    category: *const c_char,
    message: *const c_char,
);

/// The FMI states an instance passes through (FMI 3.0, co-simulation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Initialization,
    Step,
    Terminated,
}

pub struct Instance {
    name: String,
    environment: *mut c_void,
    logger: Option<LogMessage>,
    logging_on: bool,
    /// The config the FMU carries (what fmi3Reset goes back to).
    config: RigConfig,
    pub plant: FmuPlant,
    pub phase: Phase,
    pub time_s: f64,
}

// SAFETY: the only members that are not Send are the importer's environment pointer and its
// logger callback, which this library never dereferences: it passes the pointer back to the
// callback, as FMI 3.0 prescribes, from whichever thread the importer calls on (the importer
// owns both and the threading rules of its callback). Calls on one instance are serialised by
// the instance table's lock.
unsafe impl Send for Instance {}

impl Instance {
    pub fn new(
        name: String,
        config: RigConfig,
        environment: *mut c_void,
        logger: Option<LogMessage>,
        logging_on: bool,
    ) -> Result<Self, String> {
        Ok(Self {
            plant: FmuPlant::new(config.clone())?,
            name,
            environment,
            logger,
            logging_on,
            config,
            phase: Phase::Instantiated,
            time_s: 0.0,
        })
    }

    pub fn set_logging(&mut self, on: bool) {
        self.logging_on = on;
    }

    /// Logs through the importer's callback: errors and warnings always, events when logging
    /// is on.
    pub fn log(&self, status: Status, message: &str) {
        let category = match status {
            Status::Ok | Status::Discard => "logEvents",
            Status::Warning => "logStatusWarning",
            Status::Error | Status::Fatal => "logStatusError",
        };
        if status == Status::Ok && !self.logging_on {
            return;
        }
        log_to(
            self.logger,
            self.environment,
            status,
            category,
            &format!("{}: {message}", self.name),
        );
    }

    /// `Status::Error`, logged.
    pub fn refuse(&self, message: &str) -> Status {
        self.log(Status::Error, message);
        Status::Error
    }

    pub fn reset(&mut self) -> Result<(), String> {
        self.plant = FmuPlant::new(self.config.clone())?;
        self.phase = Phase::Instantiated;
        self.time_s = 0.0;
        Ok(())
    }

    /// The variable of `vr` if it is of `kind`.
    pub fn variable(&self, vr: u32, kind: Kind) -> Result<Variable, String> {
        let v = lookup(vr).ok_or_else(|| format!("no variable has value reference {vr}"))?;
        if v.kind != kind {
            return Err(format!(
                "{} (value reference {vr}) is a {:?}, not a {kind:?}",
                v.name, v.kind
            ));
        }
        Ok(v)
    }

    /// May `v` be set now? Inputs and parameters, in any state but terminated.
    pub fn settable(&self, v: &Variable) -> Result<(), String> {
        match v.causality {
            Causality::Input | Causality::Parameter if self.phase != Phase::Terminated => Ok(()),
            Causality::Input | Causality::Parameter => {
                Err(format!("{}: the instance is terminated", v.name))
            }
            _ => Err(format!(
                "{} is an {:?}: it cannot be set",
                v.name, v.causality
            )),
        }
    }

    /// Before the first step the outputs follow what was set (initialization mode).
    pub fn before_get(&mut self, v: &Variable) -> Result<(), String> {
        if let Role::Output(_) = v.role {
            if self.phase == Phase::Instantiated {
                return Err(format!(
                    "{}: outputs are read from initialization mode on",
                    v.name
                ));
            }
            self.plant.settle()?;
        }
        Ok(())
    }

    pub fn get_f64(&mut self, vr: u32) -> Result<f64, String> {
        let v = self.variable(vr, Kind::Float64)?;
        self.before_get(&v)?;
        Ok(match v.role {
            Role::Time => self.time_s,
            Role::Input(i) => self.plant.input_f64(i).expect("a Float64 input"),
            Role::Output(o) => self.plant.output_f64(o).expect("a Float64 output"),
            Role::Parameter(p) => self.plant.parameter(p),
        })
    }

    pub fn set_f64(&mut self, vr: u32, value: f64) -> Result<(), String> {
        let v = self.variable(vr, Kind::Float64)?;
        self.settable(&v)?;
        let named = |e: String| format!("{} = {value}: {e}", v.name);
        match v.role {
            Role::Input(i) => self.plant.set_f64(i, value).map_err(named),
            Role::Parameter(p) => self.plant.set_parameter(p, value).map_err(named),
            _ => unreachable!("settable: inputs and parameters"),
        }
    }

    pub fn get_bool(&mut self, vr: u32) -> Result<bool, String> {
        let v = self.variable(vr, Kind::Boolean)?;
        self.before_get(&v)?;
        Ok(match v.role {
            Role::Input(i) => self.plant.input_bool(i).expect("a Boolean input"),
            Role::Output(o) => self.plant.output_bool(o).expect("a Boolean output"),
            _ => unreachable!("Boolean variables are inputs and outputs"),
        })
    }

    pub fn set_bool(&mut self, vr: u32, value: bool) -> Result<(), String> {
        let v = self.variable(vr, Kind::Boolean)?;
        self.settable(&v)?;
        match v.role {
            Role::Input(i) => self.plant.set_bool(i, value),
            _ => unreachable!("settable Boolean variables are inputs"),
        }
    }

    pub fn set_bool_byte(&mut self, vr: u32, value: u8) -> Result<(), String> {
        self.set_bool(vr, value != 0)
    }

    pub fn get_u32(&mut self, vr: u32) -> Result<u32, String> {
        let v = self.variable(vr, Kind::UInt32)?;
        self.before_get(&v)?;
        match v.role {
            Role::Output(o) => Ok(self.plant.output_u32(o).expect("a UInt32 output")),
            _ => unreachable!("UInt32 variables are outputs"),
        }
    }
}

/// Logs through `logger` (no instance yet: instantiation's own errors).
pub fn log_to(
    logger: Option<LogMessage>,
    environment: *mut c_void,
    status: Status,
    category: &str,
    message: &str,
) {
    if let Some(log) = logger {
        let text = |s: &str| CString::new(s.replace('\0', " ")).expect("no NUL left");
        let (c, m) = (text(category), text(message));
        log(environment, status, c.as_ptr(), m.as_ptr());
    }
}
