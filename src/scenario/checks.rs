//! The checks of one event's action and one fault's parameter, each error pointing at the
//! value's line.

use super::Action;
use super::Limits;
use super::raw::{EventToml, FaultToml, ScenarioError, Source};
use super::{parameter_name, rules};
use crate::rig::Rotor;
use toml::Spanned;

/// A file value through one of the shared [`rules`], the error at its line and field.
fn checked(
    src: &Source,
    v: &Spanned<f64>,
    field: &str,
    rule: impl Fn(f64) -> Result<f64, String>,
) -> Result<f64, ScenarioError> {
    rule(*v.get_ref()).map_err(|m| src.error(v.span(), field, m))
}

pub(super) fn positive(src: &Source, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
    checked(src, v, field, rules::positive)
}

pub(super) fn non_negative(
    src: &Source,
    v: &Spanned<f64>,
    field: &str,
) -> Result<f64, ScenarioError> {
    checked(src, v, field, rules::non_negative)
}

fn within(
    src: &Source,
    v: &Spanned<f64>,
    field: &str,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<f64, ScenarioError> {
    checked(src, v, field, |x| rules::in_range(x, lo, hi, unit))
}

/// The one action of an event.
pub(super) fn event_action(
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
                ("passive", None) => Rotor::Passive,
                ("passive", Some(s)) => {
                    return Err(src.error(
                        s.span(),
                        &name("rotor-rad-s"),
                        "a passive rotor turns with the axle: rotor-rad-s is for `driven`".into(),
                    ));
                }
                ("driven", Some(s)) => Rotor::Driven {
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
        let (my, mp) = (limits.max_kick_y_m, limits.max_kick_psi_rad);
        let y_m = match &k.y_m {
            Some(v) => within(src, v, &name("kick.y-m"), -my, my, "m")?,
            None => 0.0,
        };
        let psi_rad = match &k.psi_rad {
            Some(v) => within(src, v, &name("kick.psi-rad"), -mp, mp, "rad")?,
            None => 0.0,
        };
        found.push(("kick", Action::Kick { y_m, psi_rad }));
    }
    if let Some(s) = &e.set {
        let c = positive(src, &s.get_ref().conicity, &name("set.conicity"))?;
        found.push(("set", Action::Conicity(c)));
    }
    if let Some(x) = &e.excite {
        let x = x.get_ref();
        let band = x.bandwidth_hz.as_ref();
        let (rms_m_s2, bandwidth_hz) = rules::excitation(
            *x.rms_m_s2.get_ref(),
            band.map_or(rules::DEFAULT_EXCITATION_BANDWIDTH_HZ, |b| *b.get_ref()),
            limits.rate_hz,
        )
        .map_err(|m| {
            let (span, field) = match band {
                Some(b) if m.contains("Hz") => (b.span(), "excite.bandwidth-hz"),
                _ => (x.rms_m_s2.span(), "excite.rms-m-s2"),
            };
            src.error(span, &name(field), m)
        })?;
        found.push((
            "excite",
            Action::Excite {
                rms_m_s2,
                bandwidth_hz,
                seed: x.seed.unwrap_or(0),
            },
        ));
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
pub(super) fn fault_parameter(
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
