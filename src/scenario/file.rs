//! Scenario files: TOML with `[scenario]`, `[[event]]` and `[[fault]]` tables
//! (docs/scenarios.md). Every error names the file, the line and the field.

use super::checks::{event_action, fault_parameter, non_negative, positive};
use super::{Action, Limits, Scenario, Timed, fault_from, parameter_name, rules};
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
pub(super) struct EventToml {
    pub(super) at_s: Spanned<f64>,
    /// Repeat the action every this many seconds ...
    pub(super) every_s: Option<Spanned<f64>>,
    /// ... up to and including this time.
    pub(super) until_s: Option<Spanned<f64>>,
    pub(super) speed_m_s: Option<Spanned<f64>>,
    pub(super) ramp_speed: Option<Spanned<RampToml>>,
    pub(super) gimbal: Option<Spanned<String>>,
    pub(super) rotor: Option<Spanned<String>>,
    pub(super) rotor_rad_s: Option<Spanned<f64>>,
    pub(super) kick: Option<Spanned<KickToml>>,
    pub(super) set: Option<Spanned<SetToml>>,
    pub(super) reset: Option<Spanned<bool>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(super) struct RampToml {
    pub(super) to_m_s: Spanned<f64>,
    pub(super) rate_m_s2: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(super) struct KickToml {
    pub(super) y_m: Option<Spanned<f64>>,
    pub(super) psi_rad: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(super) struct SetToml {
    pub(super) conicity: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(super) struct FaultToml {
    pub(super) target: Spanned<String>,
    pub(super) kind: Spanned<String>,
    pub(super) start_s: Spanned<f64>,
    pub(super) end_s: Option<Spanned<f64>>,
    pub(super) value: Option<Spanned<f64>>,
    pub(super) factor: Option<Spanned<f64>>,
    pub(super) sigma: Option<Spanned<f64>>,
    pub(super) limit: Option<Spanned<f64>>,
    pub(super) share: Option<Spanned<f64>>,
    pub(super) delay_ms: Option<Spanned<f64>>,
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
pub(super) struct Source<'a> {
    text: &'a str,
    path: &'a str,
}

impl Source<'_> {
    pub(super) fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    pub(super) fn error(
        &self,
        span: std::ops::Range<usize>,
        field: &str,
        message: String,
    ) -> ScenarioError {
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
    let tick_of = |s: f64| rules::ticks(s, limits.rate_hz);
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
