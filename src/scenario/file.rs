//! Scenario files: TOML with `[scenario]`, `[[event]]` and `[[fault]]` tables
//! (docs/scenarios.md). Every error names the file, the line and the field.

use super::checks::{event_action, fault_parameter, non_negative, positive};
use super::raw::{FileToml, ScenarioError, Source};
use super::{Action, Limits, Scenario, Timed, fault_from, parameter_name, rules};
use std::path::Path;
use toml::Spanned;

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
