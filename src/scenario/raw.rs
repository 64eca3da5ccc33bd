//! The shapes of a scenario file as TOML gives them (every value with its span), and the
//! error that points at a line and field. A leaf of the scenario module: the file's parser
//! ([`super::file`]) and the value checks ([`super::checks`]) both build on it.

use serde::Deserialize;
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
pub(super) struct FileToml {
    pub(super) scenario: Header,
    #[serde(default)]
    pub(super) event: Vec<Spanned<EventToml>>,
    #[serde(default)]
    pub(super) fault: Vec<Spanned<FaultToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(super) struct Header {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) duration_s: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) seed: u64,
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
    pub(super) excite: Option<Spanned<ExciteToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(super) struct ExciteToml {
    pub(super) rms_m_s2: Spanned<f64>,
    pub(super) bandwidth_hz: Option<Spanned<f64>>,
    pub(super) seed: Option<u64>,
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

/// Where errors point.
pub(super) struct Source<'a> {
    pub(super) text: &'a str,
    pub(super) path: &'a str,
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
    pub(super) fn toml_error(&self, e: &toml::de::Error) -> ScenarioError {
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
