//! `modelDescription.xml` of the FMU built from a config: every variable of [`variables`]
//! with its type, causality, variability, unit and start value (the config's), the units'
//! SI definitions, and a model structure that says what each output depends on.

use super::MODEL_IDENTIFIER;
use super::variables::{self, Causality, Input, Kind, Output, Role, Start, UNITS, Variable};
use crate::config::RigConfig;
use std::fmt::Write;

/// The instantiation token of an FMU built from `config_text`: the build's version and a
/// CRC-64 of the variable table and of the config the FMU carries, so a library and a
/// description of different builds (or variables) refuse each other.
pub fn instantiation_token(config_text: &str) -> String {
    const CRC: crc::Crc<u64> = crc::Crc::<u64>::new(&crc::CRC_64_ECMA_182);
    let mut digest = CRC.digest();
    for v in variables::variables() {
        let row = format!(
            "{}:{}:{:?}:{:?};",
            v.value_reference, v.name, v.kind, v.causality
        );
        digest.update(row.as_bytes());
    }
    digest.update(config_text.as_bytes());
    format!(
        "{{rig-sim-{}-{:016x}}}",
        env!("CARGO_PKG_VERSION"),
        digest.finalize()
    )
}

const DESCRIPTION: &str = "The 3-DOF wheelset (lateral y, yaw psi, gyroscopic-damper gimbal xi) on a roller rig with its drive and sensors, after the paper 'Theoretical and experimental analyse on stabilization of hunting motion by utilizing the running gear as a gyroscopic damper'";

/// The outputs' values before the first step depend on these inputs (the rotor's speed of a
/// driven rotor); every other output starts from the rig at rest.
fn initial_dependencies(output: Output) -> &'static [Input] {
    match output {
        Output::RotorSpeed => &[Input::RotorDriven, Input::RotorSpeedCommand],
        _ => &[],
    }
}

/// The model description of the FMU carrying `config_text` (parsed as `config`).
pub fn model_description(config: &RigConfig, config_text: &str, default_step_s: f64) -> String {
    let all = variables::variables();
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="rig-sim wheelset on a roller rig" instantiationToken="{}" description="{DESCRIPTION}" generationTool="rig-sim {}" variableNamingConvention="flat" license="MIT OR Apache-2.0">"#,
        instantiation_token(config_text),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="false" canSerializeFMUState="false" hasEventMode="false" providesIntermediateUpdate="false"/>"#
    );
    x.push_str("  <UnitDefinitions>\n");
    for (name, [kg, m, s, rad]) in UNITS {
        let mut base = String::new();
        for (symbol, exponent) in [("kg", kg), ("m", m), ("s", s), ("rad", rad)] {
            if exponent != 0 {
                let _ = write!(base, r#" {symbol}="{exponent}""#);
            }
        }
        let _ = writeln!(x, r#"    <Unit name="{name}"><BaseUnit{base}/></Unit>"#);
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str("  <LogCategories>\n");
    for (name, about) in LOG_CATEGORIES {
        let _ = writeln!(x, r#"    <Category name="{name}" description="{about}"/>"#);
    }
    x.push_str("  </LogCategories>\n");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stopTime="10" stepSize="{default_step_s}"/>"#
    );
    x.push_str("  <ModelVariables>\n");
    for v in &all {
        variable(&mut x, v, config);
    }
    x.push_str("  </ModelVariables>\n");
    x.push_str("  <ModelStructure>\n");
    // No output follows an input within a step's communication point: inputs act from the
    // next step on, so every output's dependencies are empty (no direct feedthrough).
    for v in all.iter().filter(|v| v.causality == Causality::Output) {
        let _ = writeln!(
            x,
            r#"    <Output valueReference="{}" dependencies=""/>"#,
            v.value_reference
        );
    }
    for v in &all {
        if let Role::Output(o) = v.role {
            let deps: Vec<String> = initial_dependencies(o)
                .iter()
                .map(|i| input_vr(&all, *i).to_string())
                .collect();
            let _ = writeln!(
                x,
                r#"    <InitialUnknown valueReference="{}" dependencies="{}"/>"#,
                v.value_reference,
                deps.join(" ")
            );
        }
    }
    x.push_str("  </ModelStructure>\n");
    x.push_str("</fmiModelDescription>\n");
    x
}

/// The log categories the library logs under.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    (
        "logStatusError",
        "calls refused with fmi3Error: bad values, wrong states",
    ),
    (
        "logStatusWarning",
        "calls answered with fmi3Warning: a kick the rig refused",
    ),
    (
        "logEvents",
        "the FMU's own events: instantiation, the substeps planned",
    ),
];

fn input_vr(all: &[Variable], input: Input) -> u32 {
    all.iter()
        .find(|v| matches!(v.role, Role::Input(i) if i == input))
        .map(|v| v.value_reference)
        .expect("every input is a variable")
}

fn variable(x: &mut String, v: &Variable, config: &RigConfig) {
    let element = match v.kind {
        Kind::Float64 => "Float64",
        Kind::Boolean => "Boolean",
        Kind::UInt32 => "UInt32",
    };
    let causality = match v.causality {
        Causality::Independent => "independent",
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    };
    let _ = write!(
        x,
        r#"    <{element} name="{}" valueReference="{}" causality="{causality}" variability="{}" description="{}""#,
        escape(v.name),
        v.value_reference,
        v.variability,
        escape(v.description),
    );
    if let Some(unit) = v.unit {
        let _ = write!(x, r#" unit="{unit}""#);
    }
    match variables::start(v, config) {
        Start::None => {}
        Start::Float64(f) => {
            let _ = write!(x, r#" start="{f}""#);
        }
        Start::Boolean(b) => {
            let _ = write!(x, r#" start="{b}""#);
        }
    }
    x.push_str("/>\n");
}

/// XML attribute text.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
