//! The plan of a configuration: its DBC and mapping read, parsed and compiled.

use super::compile::{Compiled, Context, compile};
use super::mapping::Mapping;
use crate::config::{MapSource, RigConfig};
use std::collections::BTreeMap;

/// rig-sim's own DBC and its mapping, built in (used when the config names no DBC).
pub const RIG_DBC: &str = include_str!("../../../config/rig.dbc");
pub const RIG_MAP: &str = include_str!("../../../config/rig-map.toml");

/// The standard IDs the default plan listens to: the command block 0x200-0x20F (IDs in it
/// the DBC does not define are rejected as unknown).
pub const COMMAND_BLOCK: (u32, u32) = (0x200, 0x7F0 | 0x8000_0000);

/// A DBC's text parsed; a parse error names the file, line and column.
pub fn parse_dbc(text: &str, origin: &str) -> Result<can_dbc::Dbc, String> {
    can_dbc::Dbc::try_from(text).map_err(|e| match e {
        can_dbc::DbcError::Pest(p) => {
            let (line, col) = match p.line_col {
                pest::error::LineColLocation::Pos(lc) => lc,
                pest::error::LineColLocation::Span(lc, _) => lc,
            };
            let text_line = text.lines().nth(line.saturating_sub(1)).unwrap_or("");
            format!(
                "{origin}:{line}:{col}: not a valid DBC line: `{}`",
                text_line.trim()
            )
        }
        other => format!("{origin}: invalid DBC: {other}"),
    })
}

/// Compiles the configuration's CAN plan (errors are in the result, not raised: `can check`
/// prints them all; the daemon refuses to start with any).
pub fn load(c: &RigConfig) -> Result<Compiled, String> {
    let n = &c.can;
    let (dbc_text, origin, default) = match &n.dbc {
        None => (
            RIG_DBC.to_owned(),
            "config/rig.dbc (built in)".to_owned(),
            true,
        ),
        Some(p) => (
            std::fs::read_to_string(p)
                .map_err(|e| format!("cannot read the DBC {}: {e}", p.display()))?,
            p.display().to_string(),
            false,
        ),
    };
    let dbc = parse_dbc(&dbc_text, &origin)?;
    let mapping = match (&n.map, default) {
        (Some(MapSource::File(p)), _) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| format!("cannot read the mapping {}: {e}", p.display()))?;
            Mapping::parse(&text, &p.display().to_string())?
        }
        (Some(MapSource::Inline(t)), _) => {
            Mapping::from_value(toml::Value::Table(t.clone()), "[can.map]")?
        }
        (None, true) => Mapping::parse(RIG_MAP, "config/rig-map.toml (built in)")?,
        (None, false) => {
            return Err(format!(
                "can.dbc = {origin} needs a mapping: `map = \"FILE.toml\"` or a [can.map] table (docs/dbc.md)"
            ));
        }
    };
    let mut fallback = BTreeMap::new();
    if default {
        for (name, key, hz) in [
            ("ENCODER", "can.encoder-rate-hz", n.encoder_rate_hz),
            ("LASER", "can.laser-rate-hz", n.laser_rate_hz),
            ("GIMBAL", "can.gimbal-rate-hz", n.gimbal_rate_hz),
            ("STATUS", "can.status-rate-hz", n.status_rate_hz),
        ] {
            fallback.insert(name.to_owned(), (key, hz));
        }
    }
    let ctx = Context {
        rate_hz: c.realtime.rate_hz,
        max_speed_m_s: c.roller.max_speed_m_s,
        laser_range_m: c.laser.range_m,
        laser_resolution_m: c.laser.resolution_m,
        fallback_rates: fallback,
        angle_resolution_rad: c.gimbal_sensor.resolution_rad,
        max_rotor_rad_s: c.gimbal.gear_ratio * c.roller.max_speed_m_s / c.wheelset.rolling_radius_m,
        listen_block: default.then_some(COMMAND_BLOCK),
    };
    let mut compiled = compile(&dbc, &origin, &mapping, &ctx);
    for (name, err) in raw_id_errors(&dbc_text, &origin) {
        if mapping.send.contains_key(&name) || mapping.receive.contains_key(&name) {
            compiled.errors.push(err);
        } else {
            compiled.warnings.push(format!("{err} (not mapped)"));
        }
    }
    let load = super::check::bus_load(&compiled.messages, n.bitrate, n.data_bitrate);
    if load.share > 1.0 {
        compiled.errors.push(format!(
            "bus load {:.1} % at {} bit/s: more than the bus carries",
            load.share * 100.0,
            n.bitrate
        ));
    } else if load.share > 0.7 {
        compiled.warnings.push(format!(
            "bus load {:.1} % at {} bit/s: above 70 %",
            load.share * 100.0,
            n.bitrate
        ));
    }
    Ok(compiled)
}

/// IDs the DBC parser would truncate (to 16 or 29 bits), read from the text before it does:
/// a `BO_` ID without the extended flag (bit 31) above 0xFFFF, or with it above 29 bits. (message name, error
/// naming the file and line)
pub fn raw_id_errors(text: &str, origin: &str) -> Vec<(String, String)> {
    const EXTENDED: u64 = 0x8000_0000;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        // `BO_ 123 NAME: 8 TX`, also written `BO_123 NAME:8 TX` (the parser takes both).
        let Some(rest) = line.trim_start().strip_prefix("BO_") else {
            continue;
        };
        if rest.starts_with('T') {
            continue; // BO_TX_BU_
        }
        let rest = rest.trim_start();
        let digits = rest.len() - rest.trim_start_matches(|c: char| c.is_ascii_digit()).len();
        let Ok(raw) = rest[..digits].parse::<u64>() else {
            continue;
        };
        let name = rest[digits..]
            .split(':')
            .next()
            .unwrap_or("")
            .trim()
            .to_owned();
        // CANdb++'s holder of unplaced signals carries a placeholder ID on purpose.
        if name == "VECTOR__INDEPENDENT_SIG_MSG" {
            continue;
        }
        let at = format!("{origin}:{}: BO_ {raw} {name}", i + 1);
        // 0x800..=0xFFFF survive the parser as Standard IDs; compile refuses those itself.
        let problem = if raw & EXTENDED == 0 && raw > 0xFFFF {
            Some(if raw <= 0x1FFF_FFFF {
                format!(
                    "ID 0x{raw:X} is above 0x7FF, the largest standard ID; a 29-bit ID carries the extended flag, bit 31 ({})",
                    raw | EXTENDED
                )
            } else {
                format!("ID 0x{raw:X} is not a CAN ID (above 29 bits)")
            })
        } else if raw & EXTENDED != 0 && (raw & !EXTENDED) > 0x1FFF_FFFF {
            Some(format!(
                "extended ID 0x{:X} is wider than 29 bits",
                raw & !EXTENDED
            ))
        } else {
            None
        };
        if let Some(p) = problem {
            out.push((name, format!("{at}: {p}")));
        }
    }
    out
}
