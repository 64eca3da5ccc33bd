//! The mapping file: which DBC signal carries which rig quantity, message by message.
//!
//! ```toml
//! [send.WHEELSET_STATE]          # a message of the DBC the daemon sends
//! cycle-ms = 1                   # options have a dash (no DBC name has one)
//! lat_disp = "laser.y"           # signal = quantity
//! alive = "counter"
//! crc = "checksum.crc8-sae-j1850"
//!
//! [receive.DRIVE_CMD]            # a message the daemon accepts
//! speed_set = "command.speed"
//! mode = { quantity = "command.rotor-mode" }
//! reset = { quantity = "command.reset", equals = 165 }
//! ```

use serde::Deserialize;
use std::collections::BTreeMap;

/// How a message's cycle is given in a mapping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CycleOption {
    Ms(f64),
    OnChange,
}

/// One signal's binding as written.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalEntry {
    pub quantity: String,
    /// Signal units per SI unit of the quantity (overrides the unit string).
    pub factor: Option<f64>,
    /// Received: the value that triggers the command (e.g. a reset's confirm byte); any
    /// other but `idle` is rejected as out of range.
    pub equals: Option<Equals>,
    /// Received: the value that means "no action": the frame's other commands act, this one
    /// is left alone (default 0 for `command.reset` in a message that carries other commands
    /// too; none otherwise, a 0 being a value).
    pub idle: Option<Equals>,
}

/// A signal value as a mapping gives it: a number, or a name of the signal's value table.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Equals {
    Number(f64),
    Name(String),
}

/// One message's entry as written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MessageEntry {
    pub cycle: Option<CycleOption>,
    /// On change: at most once per this many ms (default: once per tick).
    pub min_gap_ms: Option<f64>,
    /// Multiplexed: the pages to send, in turn (default: every page with a bound signal).
    pub pages: Option<Vec<u64>>,
    pub signals: BTreeMap<String, SignalEntry>,
    /// The protection and supervision options (`e2e-*`, `data-id`, `tolerance-ms`,
    /// `timeout-ms`, `on-timeout`, `recover-after`, `safe-clamp`, `safe-rotor`) as written;
    /// [`super::options`] checks and compiles them.
    pub options: BTreeMap<String, toml::Value>,
}

/// A reaction to measure, as written (`[reaction.NAME]`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReactionEntry {
    /// `[abs(]SENT-QUANTITY[)] OP NUMBER`, e.g. `abs(laser.y) > 0.001`.
    pub stimulus: String,
    /// `RECEIVED-QUANTITY OP (NUMBER | SENT-QUANTITY)`, e.g. `command.speed < roller.speed`.
    pub answer: String,
    /// Unanswered after this long (default 1000 ms).
    #[serde(rename = "within-ms")]
    pub within_ms: Option<f64>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mapping {
    pub send: BTreeMap<String, MessageEntry>,
    pub receive: BTreeMap<String, MessageEntry>,
    pub reactions: BTreeMap<String, ReactionEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMapping {
    #[serde(default)]
    send: BTreeMap<String, BTreeMap<String, toml::Value>>,
    #[serde(default)]
    receive: BTreeMap<String, BTreeMap<String, toml::Value>>,
    #[serde(default)]
    reaction: BTreeMap<String, ReactionEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSignal {
    quantity: String,
    factor: Option<f64>,
    equals: Option<Equals>,
    idle: Option<Equals>,
}

impl Mapping {
    /// Parses a mapping file's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, String> {
        let raw: RawMapping = toml::from_str(text).map_err(|e| format!("{origin}: {e}"))?;
        Self::from_raw(raw, origin)
    }

    /// From a TOML table (the config's inline `[can.map]`).
    pub fn from_value(v: toml::Value, origin: &str) -> Result<Self, String> {
        let raw: RawMapping = v.try_into().map_err(|e| format!("{origin}: {e}"))?;
        Self::from_raw(raw, origin)
    }

    fn from_raw(raw: RawMapping, origin: &str) -> Result<Self, String> {
        let side = |m: BTreeMap<String, BTreeMap<String, toml::Value>>, dir: &str| {
            m.into_iter()
                .map(|(name, t)| {
                    message(t)
                        .map(|e| (name.clone(), e))
                        .map_err(|e| format!("{origin}: [{dir}.{name}]: {e}"))
                })
                .collect::<Result<BTreeMap<_, _>, _>>()
        };
        Ok(Self {
            send: side(raw.send, "send")?,
            receive: side(raw.receive, "receive")?,
            reactions: raw.reaction,
        })
    }
}

fn message(table: BTreeMap<String, toml::Value>) -> Result<MessageEntry, String> {
    let mut e = MessageEntry::default();
    for (key, value) in table {
        let number = |v: &toml::Value| {
            v.as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| format!("{key} = {v}: expected a number"))
        };
        match key.as_str() {
            "cycle-ms" => {
                e.cycle = Some(match value.as_str() {
                    Some("on-change") => CycleOption::OnChange,
                    Some(s) => {
                        return Err(format!(
                            "cycle-ms = \"{s}\": a number of ms or \"on-change\""
                        ));
                    }
                    None => CycleOption::Ms(number(&value)?),
                })
            }
            "min-gap-ms" => e.min_gap_ms = Some(number(&value)?),
            "mux-pages" => {
                let pages = value
                    .as_array()
                    .and_then(|a| {
                        a.iter()
                            .map(|v| v.as_integer().and_then(|i| u64::try_from(i).ok()))
                            .collect::<Option<Vec<_>>>()
                    })
                    .ok_or_else(|| {
                        format!("mux-pages = {value}: expected a list of multiplexor values")
                    })?;
                e.pages = Some(pages);
            }
            k if super::options::NAMES.contains(&k) => {
                e.options.insert(key, value);
            }
            k if k.contains('-') => {
                return Err(format!(
                    "unknown option `{k}` (options: cycle-ms, min-gap-ms, mux-pages, {}; signal names have no dash)",
                    super::options::NAMES.join(", ")
                ));
            }
            _ => {
                let entry = match value {
                    toml::Value::String(quantity) => SignalEntry {
                        quantity,
                        factor: None,
                        equals: None,
                        idle: None,
                    },
                    toml::Value::Table(t) => {
                        let s: RawSignal = toml::Value::Table(t)
                            .try_into()
                            .map_err(|err| format!("signal {key}: {err}"))?;
                        SignalEntry {
                            quantity: s.quantity,
                            factor: s.factor,
                            equals: s.equals,
                            idle: s.idle,
                        }
                    }
                    other => {
                        return Err(format!(
                            "signal {key} = {other}: expected a quantity name or {{ quantity = ..., factor = ... }}"
                        ));
                    }
                };
                e.signals.insert(key, entry);
            }
        }
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_and_signals_are_told_apart() {
        let m = Mapping::parse(
            "[send.A]\ncycle-ms = 10\nx = \"laser.y\"\ny = { quantity = \"true.y\", factor = 2.0 }\n\
             [receive.B]\ncycle-ms = \"on-change\"\nr = { quantity = \"command.reset\", equals = 165 }\n",
            "t.toml",
        )
        .unwrap();
        assert_eq!(m.send["A"].cycle, Some(CycleOption::Ms(10.0)));
        assert_eq!(m.send["A"].signals["y"].factor, Some(2.0));
        assert_eq!(
            m.receive["B"].signals["r"].equals,
            Some(Equals::Number(165.0))
        );
        let e = Mapping::parse("[send.A]\ncycle-time = 1\n", "t.toml").unwrap_err();
        assert!(e.contains("[send.A]") && e.contains("cycle-time"), "{e}");
    }
}
