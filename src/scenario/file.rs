//! Scenario files: TOML with `[scenario]`, `[[event]]` and `[[fault]]` tables
//! (docs/scenarios.md). Every error names the file, the line and the field.

use super::{Action, Limits, Scenario, Timed, fault_from, parameter_name};
use crate::rig::RotorCommand;
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Debug)]
pub struct ScenarioError {
    pub path: String,
    pub line: usize,
    /// The key path, e.g. `event[3].speed-m-s`.
    pub field: String,
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FileToml {
    scenario: Header,
    #[serde(default)]
    event: Vec<Spanned<EventToml>>,
    #[serde(default)]
    fault: Vec<Spanned<FaultToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct Header {
    name: String,
    #[serde(default)]
    description: String,
    duration_s: Option<Spanned<f64>>,
    #[serde(default)]
    seed: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct EventToml {
    at_s: Spanned<f64>,
    /// Repeat the action every this many seconds ...
    every_s: Option<Spanned<f64>>,
    /// ... up to and including this time.
    until_s: Option<Spanned<f64>>,
    speed_m_s: Option<Spanned<f64>>,
    ramp_speed: Option<Spanned<RampToml>>,
    gimbal: Option<Spanned<String>>,
    rotor: Option<Spanned<String>>,
    rotor_rad_s: Option<Spanned<f64>>,
    kick: Option<Spanned<KickToml>>,
    set: Option<Spanned<SetToml>>,
    reset: Option<Spanned<bool>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct RampToml {
    to_m_s: Spanned<f64>,
    rate_m_s2: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct KickToml {
    y_m: Option<Spanned<f64>>,
    psi_rad: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct SetToml {
    conicity: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FaultToml {
    target: Spanned<String>,
    kind: Spanned<String>,
    start_s: Spanned<f64>,
    end_s: Option<Spanned<f64>>,
    value: Option<Spanned<f64>>,
    factor: Option<Spanned<f64>>,
    sigma: Option<Spanned<f64>>,
    limit: Option<Spanned<f64>>,
    share: Option<Spanned<f64>>,
    delay_ms: Option<Spanned<f64>>,
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            0 => write!(f, "{}: {}", self.path, self.message),
            line => write!(f, "{}:{line}: {}: {}", self.path, self.field, self.message),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Reads and parses a scenario file.
pub fn load(path: &Path, limits: &Limits) -> Result<Scenario, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        path: path.display().to_string(),
        line: 0,
        field: String::new(),
        message: format!("cannot read the scenario file: {e}"),
    })?;
    parse(&text, &path.display().to_string(), limits)
}

/// Where errors point.
struct Source<'a> {
    text: &'a str,
    path: &'a str,
}

impl Source<'_> {
    fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn error(&self, span: std::ops::Range<usize>, field: &str, message: String) -> ScenarioError {
        ScenarioError {
            path: self.path.to_string(),
            line: self.line_of(span.start),
            field: field.to_string(),
            message,
        }
    }

    /// A TOML or type error: toml gives the span; the field is the key on that line.
    fn toml_error(&self, e: &toml::de::Error) -> ScenarioError {
        let start = e.span().map_or(0, |s| s.start);
        let line = self.line_of(start);
        let text = self.text.lines().nth(line.saturating_sub(1)).unwrap_or("");
        let field = match text.split_once('=') {
            Some((key, _)) if !text.trim_start().starts_with('[') => key.trim().to_string(),
            _ => text.trim().to_string(),
        };
        ScenarioError {
            path: self.path.to_string(),
            line,
            field,
            message: e.message().trim().to_string(),
        }
    }
}

/// Parses scenario text; `path` only names the source in errors.
pub fn parse(text: &str, path: &str, limits: &Limits) -> Result<Scenario, ScenarioError> {
    let src = Source { text, path };
    let file: FileToml = toml::from_str(text).map_err(|e| src.toml_error(&e))?;
    let duration_s = match &file.scenario.duration_s {
        Some(d) => Some(positive(&src, d, "scenario.duration-s")?),
        None => None,
    };
    let tick_of = |s: f64| (s * limits.rate_hz).round() as u64;
    let check_time = |v: &Spanned<f64>, field: &str| -> Result<f64, ScenarioError> {
        let t = non_negative(&src, v, field)?;
        if let Some(d) = duration_s
            && t > d
        {
            return Err(src.error(
                v.span(),
                field,
                format!("{t} s is after scenario.duration-s = {d} s"),
            ));
        }
        Ok(t)
    };

    let mut actions = Vec::new();
    for (i, event) in file.event.iter().enumerate() {
        let line = src.line_of(event.span().start);
        let e = event.get_ref();
        let name = |key: &str| format!("event[{}].{key}", i + 1);
        let at = check_time(&e.at_s, &name("at-s"))?;
        let action = event_action(&src, e, limits, &name, event.span())?;
        let mut times = vec![at];
        match (&e.every_s, &e.until_s) {
            (Some(every), Some(until)) => {
                let every_s = positive(&src, every, &name("every-s"))?;
                let until_s = check_time(until, &name("until-s"))?;
                if until_s < at {
                    return Err(src.error(
                        until.span(),
                        &name("until-s"),
                        format!("{until_s} s is before at-s = {at} s"),
                    ));
                }
                let n = ((until_s - at) / every_s + 1e-9).floor() as usize;
                times = (0..=n).map(|k| at + k as f64 * every_s).collect();
            }
            (None, None) => {}
            (Some(s), None) | (None, Some(s)) => {
                return Err(src.error(
                    s.span(),
                    &name(if e.every_s.is_some() {
                        "every-s"
                    } else {
                        "until-s"
                    }),
                    "every-s and until-s go together (repeat every-s up to until-s)".into(),
                ));
            }
        }
        actions.extend(times.into_iter().map(|t| Timed {
            tick: tick_of(t),
            action,
            line,
        }));
    }

    for (i, fault) in file.fault.iter().enumerate() {
        let line = src.line_of(fault.span().start);
        let f = fault.get_ref();
        let name = |key: &str| format!("fault[{}].{key}", i + 1);
        let start = check_time(&f.start_s, &name("start-s"))?;
        let end = match &f.end_s {
            Some(e) => {
                let end = check_time(e, &name("end-s"))?;
                if end <= start {
                    return Err(src.error(
                        e.span(),
                        &name("end-s"),
                        format!("{end} s must come after start-s = {start} s"),
                    ));
                }
                Some(end)
            }
            None => None,
        };
        let parameter = fault_parameter(&src, f, &name)?;
        let built = fault_from(
            f.target.get_ref(),
            f.kind.get_ref(),
            parameter,
            limits.rate_hz,
        );
        let fault_kind = built.map_err(|m| {
            let field = if m.starts_with("unknown fault kind") {
                "kind"
            } else if m.starts_with("unknown") || m.starts_with("bus-off") {
                "target"
            } else {
                parameter_name(f.kind.get_ref()).unwrap_or("kind")
            };
            src.error(fault.span(), &name(field), m)
        })?;
        actions.push(Timed {
            tick: tick_of(start),
            action: Action::FaultOn {
                id: i as u32 + 1,
                fault: fault_kind,
                ticks: end.map(|e| tick_of(e) - tick_of(start)),
            },
            line,
        });
    }
    actions.sort_by_key(|t| t.tick);

    Ok(Scenario {
        name: file.scenario.name,
        description: file.scenario.description,
        duration_s,
        seed: file.scenario.seed,
        actions,
    })
}

fn positive(src: &Source, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(src.error(
            v.span(),
            field,
            format!("{x}: must be a finite number greater than 0"),
        ))
    }
}

fn non_negative(src: &Source, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
    let x = *v.get_ref();
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(src.error(
            v.span(),
            field,
            format!("{x}: must be a finite number of at least 0"),
        ))
    }
}

fn within(
    src: &Source,
    v: &Spanned<f64>,
    field: &str,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<f64, ScenarioError> {
    let x = *v.get_ref();
    if x.is_finite() && (lo..=hi).contains(&x) {
        Ok(x)
    } else {
        Err(src.error(
            v.span(),
            field,
            format!("{x} {unit}: must lie in [{lo}, {hi}] {unit}"),
        ))
    }
}

/// The one action of an event.
fn event_action(
    src: &Source,
    e: &EventToml,
    limits: &Limits,
    name: &dyn Fn(&str) -> String,
    span: std::ops::Range<usize>,
) -> Result<Action, ScenarioError> {
    let mut found: Vec<(&str, Action)> = Vec::new();
    if let Some(v) = &e.speed_m_s {
        let speed_m_s = within(src, v, &name("speed-m-s"), 0.0, limits.max_speed_m_s, "m/s")?;
        found.push(("speed-m-s", Action::SetSpeed { speed_m_s }));
    }
    if let Some(r) = &e.ramp_speed {
        let r = r.get_ref();
        let to_m_s = within(
            src,
            &r.to_m_s,
            &name("ramp-speed.to-m-s"),
            0.0,
            limits.max_speed_m_s,
            "m/s",
        )?;
        let rate_m_s2 = positive(src, &r.rate_m_s2, &name("ramp-speed.rate-m-s2"))?;
        found.push(("ramp-speed", Action::Ramp { to_m_s, rate_m_s2 }));
    }
    if let Some(g) = &e.gimbal {
        let locked = match g.get_ref().as_str() {
            "locked" => true,
            "free" => false,
            other => {
                return Err(src.error(
                    g.span(),
                    &name("gimbal"),
                    format!("`{other}`: expected `locked` or `free`"),
                ));
            }
        };
        found.push(("gimbal", Action::Gimbal { locked }));
    }
    match (&e.rotor, &e.rotor_rad_s) {
        (Some(r), speed) => {
            let rotor = match (r.get_ref().as_str(), speed) {
                ("passive", None) => RotorCommand::Passive,
                ("passive", Some(s)) => {
                    return Err(src.error(
                        s.span(),
                        &name("rotor-rad-s"),
                        "a passive rotor turns with the axle: rotor-rad-s is for `driven`".into(),
                    ));
                }
                ("driven", Some(s)) => RotorCommand::Driven {
                    rotor_rad_s: within(
                        src,
                        s,
                        &name("rotor-rad-s"),
                        -limits.max_rotor_rad_s,
                        limits.max_rotor_rad_s,
                        "rad/s",
                    )?,
                },
                ("driven", None) => {
                    return Err(src.error(
                        r.span(),
                        &name("rotor-rad-s"),
                        "a driven rotor needs its speed, rotor-rad-s".into(),
                    ));
                }
                (other, _) => {
                    return Err(src.error(
                        r.span(),
                        &name("rotor"),
                        format!("`{other}`: expected `passive` or `driven`"),
                    ));
                }
            };
            found.push(("rotor", Action::Rotor(rotor)));
        }
        (None, Some(s)) => {
            return Err(src.error(
                s.span(),
                &name("rotor-rad-s"),
                "goes with rotor = \"driven\"".into(),
            ));
        }
        (None, None) => {}
    }
    if let Some(k) = &e.kick {
        let k = k.get_ref();
        let m = limits.max_kick;
        let y_m = match &k.y_m {
            Some(v) => within(src, v, &name("kick.y-m"), -m, m, "m")?,
            None => 0.0,
        };
        let psi_rad = match &k.psi_rad {
            Some(v) => within(src, v, &name("kick.psi-rad"), -m, m, "rad")?,
            None => 0.0,
        };
        found.push(("kick", Action::Kick { y_m, psi_rad }));
    }
    if let Some(s) = &e.set {
        let c = positive(src, &s.get_ref().conicity, &name("set.conicity"))?;
        found.push(("set", Action::Conicity(c)));
    }
    if let Some(r) = &e.reset {
        if !*r.get_ref() {
            return Err(src.error(
                r.span(),
                &name("reset"),
                "only `reset = true` means anything".into(),
            ));
        }
        found.push(("reset", Action::Reset));
    }
    match found.as_slice() {
        [(_, a)] => Ok(*a),
        [] => Err(src.error(
            span,
            &name("action"),
            "no action: give one of speed-m-s, ramp-speed, gimbal, rotor, kick, set, reset".into(),
        )),
        many => Err(src.error(
            span,
            &name("action"),
            format!(
                "one action per event, found {}",
                many.iter().map(|(k, _)| *k).collect::<Vec<_>>().join(", ")
            ),
        )),
    }
}

/// The fault's parameter: only the one field its kind takes.
fn fault_parameter(
    src: &Source,
    f: &FaultToml,
    name: &dyn Fn(&str) -> String,
) -> Result<Option<f64>, ScenarioError> {
    let wanted = parameter_name(f.kind.get_ref());
    let fields = [
        ("value", &f.value),
        ("factor", &f.factor),
        ("sigma", &f.sigma),
        ("limit", &f.limit),
        ("share", &f.share),
        ("delay-ms", &f.delay_ms),
    ];
    let mut parameter = None;
    for (key, v) in fields {
        let Some(v) = v else { continue };
        if Some(key) != wanted {
            return Err(src.error(
                v.span(),
                &name(key),
                format!(
                    "a {} fault takes {}",
                    f.kind.get_ref(),
                    wanted.map_or("no parameter".to_string(), |w| format!(
                        "`{w}`, not `{key}`"
                    ))
                ),
            ));
        }
        parameter = Some(*v.get_ref());
    }
    Ok(parameter)
}
