//! The FMU's variables: one table that both the model description (`rig-sim fmu build`) and the
//! shared library's `fmi3Get*`/`fmi3Set*` read, so the two cannot disagree on a value
//! reference, a type or a unit.

use crate::config::RigConfig;
use crate::config::parameters::{PARAMETERS, Parameter};
use crate::model::Rotor;

/// The FMI type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Float64,
    Boolean,
    UInt32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Independent,
    Parameter,
    Input,
    Output,
}

/// An input of the plant: what the importer sets, applied at the start of the next step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    RollerSpeedSetpoint,
    GimbalLocked,
    RotorDriven,
    RotorSpeedCommand,
    LateralExcitation,
    Kick,
    KickY,
    KickPsi,
}

/// An output: the state and the sensors after the last step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    Y,
    Psi,
    Xi,
    YDot,
    PsiDot,
    XiDot,
    LaserY,
    LaserOutOfRange,
    EncoderCount,
    RollerSpeed,
    RollerSetpoint,
    RollerAngle,
    GimbalXi,
    RotorSpeed,
    PlantFault,
}

/// What a value reference stands for.
#[derive(Clone, Copy)]
pub enum Role {
    Time,
    Input(Input),
    Output(Output),
    Parameter(&'static Parameter),
}

/// A start value, as the model description writes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    None,
    Float64(f64),
    Boolean(bool),
}

/// One variable of the model description.
#[derive(Clone, Copy)]
pub struct Variable {
    pub name: &'static str,
    pub value_reference: u32,
    pub kind: Kind,
    pub causality: Causality,
    /// FMI's variability: "continuous", "discrete" or "tunable".
    pub variability: &'static str,
    pub unit: Option<&'static str>,
    pub description: &'static str,
    pub role: Role,
}

/// The independent variable.
pub const TIME_VR: u32 = 0;
/// Value references of the inputs start here, of the outputs at [`OUTPUT_VR`], of the
/// parameters at [`PARAMETER_VR`] (in the order of [`PARAMETERS`]).
pub const INPUT_VR: u32 = 1;
pub const OUTPUT_VR: u32 = 100;
pub const PARAMETER_VR: u32 = 1000;

type Row<T> = (
    T,
    &'static str,
    Kind,
    &'static str,
    Option<&'static str>,
    &'static str,
);

/// The inputs: all held over a step (discrete), sampled at its start.
pub const INPUTS: [Row<Input>; 8] = [
    (
        Input::RollerSpeedSetpoint,
        "roller_speed_setpoint",
        Kind::Float64,
        "discrete",
        Some("m/s"),
        "the roller drive's speed setpoint; the roller follows through the drive's lag and acceleration limit (roller.motor-time-constant-s, roller.max-acceleration-m-s2); in [0, roller.max-speed-m-s]",
    ),
    (
        Input::GimbalLocked,
        "gimbal_locked",
        Kind::Boolean,
        "discrete",
        None,
        "the clamp holds the gimbal at its centre (the paper's run without control)",
    ),
    (
        Input::RotorDriven,
        "rotor_driven",
        Kind::Boolean,
        "discrete",
        None,
        "the rotor is driven at rotor_speed_command; false: passive, geared to the axle at gimbal.gear-ratio",
    ),
    (
        Input::RotorSpeedCommand,
        "rotor_speed_command",
        Kind::Float64,
        "discrete",
        Some("rad/s"),
        "the driven rotor's speed, in [-327.67, 327.67] rad/s",
    ),
    (
        Input::LateralExcitation,
        "lateral_excitation",
        Kind::Float64,
        "discrete",
        Some("m/s2"),
        "an external lateral acceleration of the wheelset, held over each step",
    ),
    (
        Input::Kick,
        "kick",
        Kind::Boolean,
        "discrete",
        None,
        "on a change from false to true, kick_y and kick_psi are added to the wheelset's displacement at the start of the next step",
    ),
    (
        Input::KickY,
        "kick_y",
        Kind::Float64,
        "discrete",
        Some("m"),
        "the kick's lateral displacement, within the lateral end stop",
    ),
    (
        Input::KickPsi,
        "kick_psi",
        Kind::Float64,
        "discrete",
        Some("rad"),
        "the kick's yaw, within the yaw end stop",
    ),
];

/// The outputs, after each step (the sensors as the DAQ sees them, the state behind them).
pub const OUTPUTS: [Row<Output>; 15] = [
    (
        Output::Y,
        "y",
        Kind::Float64,
        "continuous",
        Some("m"),
        "lateral displacement of the wheelset (true state)",
    ),
    (
        Output::Psi,
        "psi",
        Kind::Float64,
        "continuous",
        Some("rad"),
        "yaw angle of the wheelset (true state)",
    ),
    (
        Output::Xi,
        "xi",
        Kind::Float64,
        "continuous",
        Some("rad"),
        "gimbal angle (true state)",
    ),
    (
        Output::YDot,
        "y_dot",
        Kind::Float64,
        "continuous",
        Some("m/s"),
        "lateral velocity",
    ),
    (
        Output::PsiDot,
        "psi_dot",
        Kind::Float64,
        "continuous",
        Some("rad/s"),
        "yaw rate",
    ),
    (
        Output::XiDot,
        "xi_dot",
        Kind::Float64,
        "continuous",
        Some("rad/s"),
        "gimbal rate",
    ),
    (
        Output::LaserY,
        "laser_y",
        Kind::Float64,
        "discrete",
        Some("m"),
        "the laser's reading of y as the DAQ sees it (the config's sensor chain: measuring offset, noise, response time, linearity, ADC, resolution, range)",
    ),
    (
        Output::LaserOutOfRange,
        "laser_out_of_range",
        Kind::Boolean,
        "discrete",
        None,
        "the laser's out-of-range alarm",
    ),
    (
        Output::EncoderCount,
        "encoder_count",
        Kind::UInt32,
        "discrete",
        None,
        "the roller encoder's count (wraps at 2^32)",
    ),
    (
        Output::RollerSpeed,
        "roller_speed",
        Kind::Float64,
        "continuous",
        Some("m/s"),
        "the roller's surface speed, the wheelset's running speed",
    ),
    (
        Output::RollerSetpoint,
        "roller_setpoint",
        Kind::Float64,
        "discrete",
        Some("m/s"),
        "the drive's setpoint in force",
    ),
    (
        Output::RollerAngle,
        "roller_angle",
        Kind::Float64,
        "continuous",
        Some("rad"),
        "the roller's angle since the start",
    ),
    (
        Output::GimbalXi,
        "gimbal_xi",
        Kind::Float64,
        "discrete",
        Some("rad"),
        "the gimbal angle as its sensor reads it (gimbal-sensor.model)",
    ),
    (
        Output::RotorSpeed,
        "rotor_speed",
        Kind::Float64,
        "continuous",
        Some("rad/s"),
        "the gyro rotor's spin speed",
    ),
    (
        Output::PlantFault,
        "plant_fault",
        Kind::Boolean,
        "discrete",
        None,
        "the plant guard has tripped (a state beyond an end stop or not finite): the wheelset is held and the roller brought to rest until fmi3Reset",
    ),
];

/// The unit of a parameter, from its key's unit suffix (every key carries its unit).
pub fn parameter_unit(key: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 6] = [
        ("-kg-m2", "kg.m2"),
        ("-rad-s", "rad/s"),
        ("-n-m", "N/m"),
        ("-kg", "kg"),
        ("-n", "N"),
        ("-m", "m"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| key.ends_with(suffix))
        .map(|&(_, unit)| unit)
}

/// Every unit the variables use, with its SI base-unit exponents (kg, m, s, rad).
pub const UNITS: [(&str, [i32; 4]); 10] = [
    ("m", [0, 1, 0, 0]),
    ("rad", [0, 0, 0, 1]),
    ("s", [0, 0, 1, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("rad/s", [0, 0, -1, 1]),
    ("m/s2", [0, 1, -2, 0]),
    ("kg", [1, 0, 0, 0]),
    ("N", [1, 1, -2, 0]),
    ("N/m", [1, 0, -2, 0]),
    ("kg.m2", [1, 2, 0, 0]),
];

/// Every variable, in value-reference order.
pub fn variables() -> Vec<Variable> {
    let parameters = PARAMETER_VR..PARAMETER_VR + PARAMETERS.len() as u32;
    std::iter::once(TIME_VR)
        .chain(INPUT_VR..INPUT_VR + INPUTS.len() as u32)
        .chain(OUTPUT_VR..OUTPUT_VR + OUTPUTS.len() as u32)
        .chain(parameters)
        .filter_map(lookup)
        .collect()
}

/// The variable of a value reference, without allocating (the library's `fmi3Get*` and
/// `fmi3Set*` look up every reference they are given).
pub fn lookup(value_reference: u32) -> Option<Variable> {
    let row = |causality, (role, name, kind, variability, unit, description): Row<Role>| Variable {
        name,
        value_reference,
        kind,
        causality,
        variability,
        unit,
        description,
        role,
    };
    let index = |base: u32| value_reference.checked_sub(base).map(|i| i as usize);
    if value_reference == TIME_VR {
        return Some(row(
            Causality::Independent,
            (
                Role::Time,
                "time",
                Kind::Float64,
                "continuous",
                Some("s"),
                "simulated time",
            ),
        ));
    }
    if let Some(&(i, n, k, v, u, d)) = index(INPUT_VR).and_then(|i| INPUTS.get(i)) {
        return Some(row(Causality::Input, (Role::Input(i), n, k, v, u, d)));
    }
    if let Some(&(o, n, k, v, u, d)) = index(OUTPUT_VR).and_then(|i| OUTPUTS.get(i)) {
        return Some(row(Causality::Output, (Role::Output(o), n, k, v, u, d)));
    }
    let p = index(PARAMETER_VR).and_then(|i| PARAMETERS.get(i))?;
    Some(row(
        Causality::Parameter,
        (
            Role::Parameter(p),
            p.key,
            Kind::Float64,
            "tunable",
            parameter_unit(p.key),
            "the config key of the same name (docs/model.md); a change acts from the next step, its RK4 substeps planned again",
        ),
    ))
}

/// The start value of a variable for the FMU built from `config`.
pub fn start(v: &Variable, config: &RigConfig) -> Start {
    let setup = config.gimbal.setup();
    match v.role {
        Role::Time | Role::Output(_) => Start::None,
        Role::Parameter(p) => Start::Float64((p.get)(config)),
        Role::Input(i) => match i {
            Input::RollerSpeedSetpoint
            | Input::LateralExcitation
            | Input::KickY
            | Input::KickPsi => Start::Float64(0.0),
            Input::Kick => Start::Boolean(false),
            Input::GimbalLocked => Start::Boolean(setup.gimbal == crate::model::Gimbal::Locked),
            Input::RotorDriven => Start::Boolean(setup.rotor.is_driven()),
            Input::RotorSpeedCommand => Start::Float64(match setup.rotor {
                Rotor::Driven { rotor_rad_s } => rotor_rad_s,
                Rotor::Passive => 0.0,
            }),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_and_names_are_unique_and_units_defined() {
        let all = variables();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a.value_reference, b.value_reference, "{}", a.name);
                assert_ne!(a.name, b.name);
            }
            if let Some(u) = a.unit {
                assert!(UNITS.iter().any(|(n, _)| *n == u), "{}: {u}", a.name);
            }
        }
        assert_eq!(parameter_unit("wheelset.creep-lateral-n"), Some("N"));
        assert_eq!(
            parameter_unit("wheelset.suspension-stiffness-n-m"),
            Some("N/m")
        );
        assert_eq!(parameter_unit("gimbal.gear-ratio"), None);
    }
}
