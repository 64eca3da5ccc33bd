//! Fault injection: what a sensor or the bus does wrong, for how long. Pure and
//! allocation-free: the real-time loop holds a [`FaultSet`] of fixed size, switches faults on
//! and off as the scenario or `rig-sim ctl` says, and passes each tick's reading and frames
//! through it.
//!
//! Sensor faults change what the DAQ sees (the frames and the iceoryx2 sensor fields), never
//! the true state beside them in the sample. Bus faults change which sensor frames reach the
//! bus and when; bus-off also deafens the daemon to command frames.

pub mod bus;
pub mod sensor;

pub use bus::{BusVerdict, DelayLine};

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// A virtual sensor a fault can act on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// The laser's lateral displacement (LASER.y, iceoryx2 laser_y_m / laser_counts).
    Laser,
    /// The roller encoder's count (ENCODER.count).
    Encoder,
    /// The roller speed the encoder frame reports (ENCODER.speed).
    RollerSpeed,
    /// The gimbal angle (GIMBAL.xi).
    Gimbal,
    /// The rotor speed (GIMBAL.rotor_speed).
    Rotor,
}

impl Sensor {
    pub const ALL: [Self; 5] = [
        Self::Laser,
        Self::Encoder,
        Self::RollerSpeed,
        Self::Gimbal,
        Self::Rotor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Laser => "laser",
            Self::Encoder => "encoder",
            Self::RollerSpeed => "roller-speed",
            Self::Gimbal => "gimbal",
            Self::Rotor => "rotor",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|x| x.name() == s)
    }
}

/// A fault target's name (a sensor, `bus`, or a sent DBC message): kept beside the CAN
/// messages it names ([`crate::can::name`]), so the CAN plan need not look up here.
pub use crate::can::name::Name;

/// The sent frames a bus fault acts on: one DBC message, by name, or all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameSel {
    Named(Name),
    /// Every sensor frame.
    All,
}

impl FrameSel {
    pub fn name(&self) -> &str {
        match self {
            Self::Named(n) => n.as_str(),
            Self::All => "all",
        }
    }

    /// `all`, or a DBC message name (case-insensitive; whether the DBC has it is the
    /// daemon's check, which knows the mapping).
    pub fn parse(s: &str) -> Option<Self> {
        if s.eq_ignore_ascii_case("all") {
            return Some(Self::All);
        }
        let identifier = s.len() <= Name::MAX
            && s.chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        identifier.then(|| Self::Named(Name::frame(s)))
    }

    /// Whether this selection covers the message `key` ([`Name::frame`] of its name).
    #[inline]
    pub fn covers(&self, key: &Name) -> bool {
        match self {
            Self::All => true,
            Self::Named(n) => n == key,
        }
    }
}

/// What a faulty sensor does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// Holds `value`, or the reading at the fault's start when `None`.
    Stuck { value: Option<f64> },
    /// Adds `value` (the sensor's unit: m, counts, m/s, rad, rad/s).
    Offset { value: f64 },
    /// Multiplies by `factor` (the encoder: its counting since the fault's start).
    Gain { factor: f64 },
    /// Adds white noise of `sigma` (the sensor's unit).
    Noise { sigma: f64 },
    /// No valid reading: the value reads 0 (the laser also flags out of range).
    Dropout,
    /// Clips to ±`limit`.
    Saturation { limit: f64 },
}

impl SensorFault {
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Stuck { .. } => "stuck",
            Self::Offset { .. } => "offset",
            Self::Gain { .. } => "gain",
            Self::Noise { .. } => "noise",
            Self::Dropout => "dropout",
            Self::Saturation { .. } => "saturation",
        }
    }
}

/// What a faulty bus does to the sensor frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BusFault {
    /// Loses this share (0 to 1) of the frame's sends.
    Drop { share: f64 },
    /// Sends each frame this many ticks late (the delay in ms, rounded to ticks).
    Delay { ticks: u64 },
    /// Sends none of the frame: a timeout for the firmware.
    Stop,
    /// The daemon's controller is bus-off: it sends nothing and hears nothing.
    BusOff,
}

impl BusFault {
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Drop { .. } => "drop",
            Self::Delay { .. } => "delay",
            Self::Stop => "stop",
            Self::BusOff => "bus-off",
        }
    }
}

/// One fault and where it acts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    Sensor { sensor: Sensor, fault: SensorFault },
    Bus { frame: FrameSel, fault: BusFault },
}

impl Fault {
    /// `laser stuck`, `LASER drop`, `bus bus-off`.
    pub fn target(&self) -> &str {
        match self {
            Self::Sensor { sensor, .. } => sensor.name(),
            Self::Bus {
                fault: BusFault::BusOff,
                ..
            } => "bus",
            Self::Bus { frame, .. } => frame.name(),
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Self::Sensor { fault, .. } => fault.kind(),
            Self::Bus { fault, .. } => fault.kind(),
        }
    }
}

/// An active fault: its id (the scenario's, or one `rig-sim ctl` gave it), when it ends, and
/// for a sensor fault the reading it first saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Active {
    pub id: u32,
    pub fault: Fault,
    /// The tick it ends at (None: until ended or cleared).
    pub until_tick: Option<u64>,
    held: Option<f64>,
}

/// Faults active at once, at most.
pub const MAX_ACTIVE: usize = 16;

/// The faults now active, in a fixed array (no allocation when switching).
#[derive(Clone, Debug)]
pub struct FaultSet {
    slots: [Option<Active>; MAX_ACTIVE],
    rng: Pcg64Mcg,
    laser_resolution_m: f64,
}

/// Why a fault could not be switched on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Full;

impl FaultSet {
    pub fn new(seed: u64, laser_resolution_m: f64) -> Self {
        Self {
            slots: [None; MAX_ACTIVE],
            rng: Pcg64Mcg::seed_from_u64(seed),
            laser_resolution_m,
        }
    }

    /// Switches `fault` on under `id` until `until_tick`; a fault of the same target and kind
    /// is replaced.
    pub fn start(&mut self, id: u32, fault: Fault, until_tick: Option<u64>) -> Result<(), Full> {
        let same =
            |a: &Active| a.fault.target() == fault.target() && a.fault.kind() == fault.kind();
        let slot = match self.slots.iter().position(|s| s.as_ref().is_some_and(same)) {
            Some(i) => i,
            None => self.slots.iter().position(Option::is_none).ok_or(Full)?,
        };
        self.slots[slot] = Some(Active {
            id,
            fault,
            until_tick,
            held: None,
        });
        Ok(())
    }

    /// Ends the faults whose time is up at `tick`; returns how many ended.
    pub fn expire(&mut self, tick: u64, mut ended: impl FnMut(&Active)) -> usize {
        let mut n = 0;
        for s in &mut self.slots {
            if let Some(a) = s.as_ref()
                && a.until_tick.is_some_and(|t| t <= tick)
            {
                ended(a);
                *s = None;
                n += 1;
            }
        }
        n
    }

    /// Ends every fault on `target` (a sensor, a frame, `bus`) or, for `None`, every fault;
    /// returns how many ended.
    pub fn clear(&mut self, target: Option<Name>) -> usize {
        let mut n = 0;
        for s in &mut self.slots {
            if s.is_some_and(|a| target.is_none_or(|t| a.fault.target() == t.as_str())) {
                *s = None;
                n += 1;
            }
        }
        n
    }

    /// A copy of the slots (for status reports).
    pub fn slots(&self) -> [Option<Active>; MAX_ACTIVE] {
        self.slots
    }

    pub fn is_empty(&self) -> bool {
        self.slots.iter().all(Option::is_none)
    }
}
