//! Scenarios: a timeline of actions at simulated times (`config/scenarios/*.toml`), and the
//! same actions typed at a running daemon with `rig-sim ctl`. Parsing is here, pure; the
//! real-time loop plays a compiled [`Timeline`] with no allocation.

mod checks;
pub mod file;
mod raw;
pub mod rules;
pub mod words;

pub use file::{load, parse};
pub use raw::ScenarioError;

use crate::faults::{BusFault, Fault, FrameSel, Name, Sensor, SensorFault};
use crate::rig::{CommandLimits, Rotor};

/// One thing done to the running rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// A step of the roller's speed setpoint (the motor follows at its own pace).
    SetSpeed {
        speed_m_s: f64,
    },
    /// The setpoint moves to `to_m_s` at `rate_m_s2`.
    Ramp {
        to_m_s: f64,
        rate_m_s2: f64,
    },
    /// Clamp or release the gimbal.
    Gimbal {
        locked: bool,
    },
    Rotor(Rotor),
    Kick {
        y_m: f64,
        psi_rad: f64,
    },
    Reset,
    /// The wheels' effective conicity from now on.
    Conicity(f64),
    /// A band-limited random lateral acceleration on the wheelset from now on (0: off), drawn
    /// from `seed` mixed with the scenario's.
    Excite {
        rms_m_s2: f64,
        bandwidth_hz: f64,
        seed: u64,
    },
    /// Switch a fault on under `id`, for `ticks` (None: until ended or cleared).
    FaultOn {
        id: u32,
        fault: Fault,
        ticks: Option<u64>,
    },
    /// End every fault on a target (a sensor, a frame, `bus`), or all of them.
    ClearFaults {
        target: Option<Name>,
    },
}

impl Action {
    /// The action's kind as a reaction's `stimulus = "action KIND"` names it.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::SetSpeed { .. } => "speed",
            Self::Ramp { .. } => "ramp",
            Self::Gimbal { .. } => "gimbal",
            Self::Rotor(_) => "rotor",
            Self::Kick { .. } => "kick",
            Self::Reset => "reset",
            Self::Conicity(_) => "conicity",
            Self::Excite { .. } => "excite",
            Self::FaultOn { .. } => "fault",
            Self::ClearFaults { .. } => "clear",
        }
    }

    /// Every kind [`Self::kind`] gives.
    pub const KINDS: [&'static str; 10] = [
        "speed", "ramp", "gimbal", "rotor", "kick", "reset", "conicity", "excite", "fault", "clear",
    ];
}

/// An action at a tick: applied before the step that leaves tick `tick`, so at simulated
/// time `tick * step` (the event's `at-s` rounded to the nearest tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timed {
    pub tick: u64,
    pub action: Action,
    /// The line of the scenario file it came from.
    pub line: usize,
}

/// A parsed scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    /// Simulated seconds; `--duration` overrides it.
    pub duration_s: Option<f64>,
    /// Seeds the noise and drop faults.
    pub seed: u64,
    /// Sorted by tick; equal ticks keep the file's order.
    pub actions: Vec<Timed>,
}

impl Scenario {
    /// Every conicity the scenario sets, with its line (the substep plan must hold for each).
    pub fn conicities(&self) -> impl Iterator<Item = (f64, usize)> + '_ {
        self.actions.iter().filter_map(|t| match t.action {
            Action::Conicity(c) => Some((c, t.line)),
            _ => None,
        })
    }
}

/// What limits a scenario's or a ctl command's values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub rate_hz: f64,
    pub max_speed_m_s: f64,
    pub max_rotor_rad_s: f64,
    /// The transports' kick range (CAN frames, iceoryx2 commands), m and rad.
    pub max_kick: f64,
    /// A scenario's or ctl's kick from rest must stay within the stops, m ...
    pub max_kick_y_m: f64,
    /// ... and rad.
    pub max_kick_psi_rad: f64,
}

impl Limits {
    /// The same ranges as the loop checks commands from CAN and iceoryx2 against.
    pub fn commands(&self) -> CommandLimits {
        CommandLimits {
            max_speed_m_s: self.max_speed_m_s,
            max_rotor_rad_s: self.max_rotor_rad_s,
            max_kick: self.max_kick,
        }
    }
}

/// A scenario's actions, played tick by tick: allocation-free once built.
#[derive(Clone, Debug, Default)]
pub struct Timeline {
    actions: Vec<Timed>,
    next: usize,
}

impl Timeline {
    pub fn new(actions: Vec<Timed>) -> Self {
        Self { actions, next: 0 }
    }

    /// The next action due at or before `tick`.
    #[inline]
    pub fn due(&mut self, tick: u64) -> Option<Action> {
        let t = self.actions.get(self.next).filter(|t| t.tick <= tick)?;
        self.next += 1;
        Some(t.action)
    }

    pub fn remaining(&self) -> usize {
        self.actions.len() - self.next
    }
}

/// The one parameter each fault kind takes, by the name scenario files give it.
pub fn parameter_name(kind: &str) -> Option<&'static str> {
    match kind {
        "stuck" | "offset" => Some("value"),
        "gain" => Some("factor"),
        "noise" => Some("sigma"),
        "saturation" => Some("limit"),
        "drop" => Some("share"),
        "delay" => Some("delay-ms"),
        _ => None,
    }
}

pub const SENSOR_KINDS: &str = "stuck, offset, gain, noise, dropout, saturation";
pub const BUS_KINDS: &str = "drop, delay, stop, bus-off";

/// A fault from its target (a sensor, a DBC frame, or `bus`), kind and parameter. The kind
/// tells a sensor fault from a bus fault, so `laser` (the sensor) and `LASER` (its frame)
/// need no case to tell them apart.
pub fn fault_from(
    target: &str,
    kind: &str,
    parameter: Option<f64>,
    rate_hz: f64,
) -> Result<Fault, String> {
    let need = |what: &str| -> Result<f64, String> {
        let v = parameter.ok_or_else(|| format!("a {kind} fault needs its {what}"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{what} = {v}: must be a finite number"))
        }
    };
    let sensor = || {
        Sensor::parse(&target.to_ascii_lowercase()).ok_or_else(|| {
            format!(
                "unknown sensor `{target}` for a {kind} fault: expected one of {}",
                Sensor::ALL.map(Sensor::name).join(", ")
            )
        })
    };
    let frame = || {
        FrameSel::parse(target).ok_or_else(|| {
            format!(
                "unknown frame `{target}` for a {kind} fault: expected a sent DBC message's name \
                 (ENCODER, LASER, GIMBAL, STATUS with the default DBC) or all"
            )
        })
    };
    let sensor_fault = |fault| {
        Ok(Fault::Sensor {
            sensor: sensor()?,
            fault,
        })
    };
    let bus_fault = |fault| {
        Ok(Fault::Bus {
            frame: frame()?,
            fault,
        })
    };
    match kind {
        "stuck" => sensor_fault(SensorFault::Stuck { value: parameter }),
        "offset" => sensor_fault(SensorFault::Offset {
            value: need("value")?,
        }),
        "gain" => sensor_fault(SensorFault::Gain {
            factor: need("factor")?,
        }),
        "noise" => {
            let sigma = need("sigma")?;
            if sigma <= 0.0 {
                return Err(format!("sigma = {sigma}: must be greater than 0"));
            }
            sensor_fault(SensorFault::Noise { sigma })
        }
        "dropout" => sensor_fault(SensorFault::Dropout),
        "saturation" => {
            let limit = need("limit")?;
            if limit < 0.0 {
                return Err(format!("limit = {limit}: must be at least 0"));
            }
            sensor_fault(SensorFault::Saturation { limit })
        }
        "drop" => {
            let share = need("share")?;
            if !(0.0..=1.0).contains(&share) {
                return Err(format!("share = {share}: must lie in [0, 1]"));
            }
            bus_fault(BusFault::Drop { share })
        }
        "delay" => {
            let ms = need("delay-ms")?;
            if ms <= 0.0 {
                return Err(format!("delay-ms = {ms}: must be greater than 0"));
            }
            let ticks = rules::ticks(ms * 1e-3, rate_hz).max(1);
            bus_fault(BusFault::Delay { ticks })
        }
        "stop" => bus_fault(BusFault::Stop),
        "bus-off" => {
            if !target.eq_ignore_ascii_case("bus") {
                return Err(format!(
                    "bus-off acts on the whole bus: target `bus`, not `{target}`"
                ));
            }
            Ok(Fault::Bus {
                frame: FrameSel::All,
                fault: BusFault::BusOff,
            })
        }
        other => Err(format!(
            "unknown fault kind `{other}`: sensor faults are {SENSOR_KINDS}; bus faults are {BUS_KINDS}"
        )),
    }
}

/// A target name as the fault set stores it (`laser`, `LASER`, `bus`), for clearing.
pub fn target_name(target: &str) -> Option<Name> {
    if target.eq_ignore_ascii_case("bus") {
        return Some(Name::new("bus"));
    }
    Sensor::parse(target)
        .map(|s| Name::new(s.name()))
        .or_else(|| FrameSel::parse(target).map(|f| Name::new(f.name())))
}
