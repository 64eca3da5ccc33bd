//! A message's protection and supervision options, checked and compiled:
//!
//! ```toml
//! [receive.DRIVE_CMD]
//! e2e-profile = 1                # AUTOSAR E2E Profile 1, 2 or 5
//! e2e-data-id = 0x123            # Profiles 1 and 5 (16 bits)
//! e2e-data-id-mode = "both"      # Profile 1: both, alternating, low or nibble
//! e2e-max-delta = 1              # receive: the largest counter step still OK
//! timeout-ms = 30                # supervision (default 3 cycles)
//! tolerance-ms = 1               # a frame later than cycle + this is a deadline miss
//! on-timeout = "stop"            # hold, stop or safe
//! recover-after = 1              # valid frames after a timeout before commands act again
//! ```
//!
//! Profile 2 takes `e2e-data-ids` (16 bytes, one per counter value), Profile 5 `e2e-offset`
//! (the header's first byte). `safe-clamp` (true: clamped) and `safe-rotor` ("passive" or a
//! driven speed in rad/s) are the safe state of `on-timeout = "safe"`. `data-id` puts a
//! 16-bit Data ID (low byte, high byte) in front of the bytes a plain `checksum.*` covers.

use crate::can::e2e::{DataIdMode, Profile};
use crate::can::supervision::{OnTimeout, Rule};
use crate::echo::number;
use crate::rig::Rotor;
use std::collections::BTreeMap;

/// The options this module reads (the mapping keeps them apart from the signals).
pub const NAMES: [&str; 13] = [
    "e2e-profile",
    "e2e-data-id",
    "e2e-data-id-mode",
    "e2e-data-ids",
    "e2e-offset",
    "e2e-max-delta",
    "data-id",
    "tolerance-ms",
    "timeout-ms",
    "on-timeout",
    "recover-after",
    "safe-clamp",
    "safe-rotor",
];

const E2E_ONLY: [&str; 5] = [
    "e2e-data-id",
    "e2e-data-id-mode",
    "e2e-data-ids",
    "e2e-offset",
    "e2e-max-delta",
];
const RECEIVE_ONLY: [&str; 7] = [
    "e2e-max-delta",
    "tolerance-ms",
    "timeout-ms",
    "on-timeout",
    "recover-after",
    "safe-clamp",
    "safe-rotor",
];
/// The longest timeout or tolerance a mapping may give (an hour).
const MAX_MS: f64 = 3.6e6;

type Options = BTreeMap<String, toml::Value>;

fn integer(o: &Options, key: &str, max: u64) -> Result<Option<u64>, String> {
    integer_in(o, key, 0, max)
}

fn integer_in(o: &Options, key: &str, min: u64, max: u64) -> Result<Option<u64>, String> {
    let Some(v) = o.get(key) else { return Ok(None) };
    v.as_integer()
        .and_then(|i| u64::try_from(i).ok())
        .filter(|i| (min..=max).contains(i))
        .map(Some)
        .ok_or_else(|| format!("{key} = {v}: expected a whole number from {min} to {max}"))
}

fn ms(o: &Options, key: &str) -> Result<Option<f64>, String> {
    let Some(v) = o.get(key) else { return Ok(None) };
    let x = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    match x {
        Some(x) if x.is_finite() && (0.0..=MAX_MS).contains(&x) => Ok(Some(x)),
        _ => Err(format!(
            "{key} = {}: expected a time in ms from 0 to {}",
            x.map_or_else(|| v.to_string(), number),
            MAX_MS as u64
        )),
    }
}

/// The one range of every time a mapping gives in ms (a cycle, a timeout, a tolerance, a gap),
/// explicit or derived: (0, 3 600 000] (an hour).
pub fn check_time_ms(key: &str, ms: f64) -> Result<f64, String> {
    if ms.is_finite() && ms > 0.0 && ms <= MAX_MS {
        Ok(ms)
    } else {
        Err(format!(
            "{key} = {}: expected a time in ms greater than 0 and at most {} (an hour)",
            number(ms),
            MAX_MS as u64
        ))
    }
}

fn ns(ms: f64) -> u64 {
    (ms * 1e6).round() as u64
}

/// Options that do not belong to this side of the mapping, or to no E2E profile.
pub fn misplaced(o: &Options, send: bool) -> Vec<String> {
    let mut errors = Vec::new();
    for key in o.keys() {
        if send && RECEIVE_ONLY.contains(&key.as_str()) {
            errors.push(format!("{key}: only for received messages"));
        }
        if E2E_ONLY.contains(&key.as_str()) && !o.contains_key("e2e-profile") {
            errors.push(format!("{key}: only with e2e-profile"));
        }
    }
    errors
}

/// The E2E profile (and the largest counter step a receiver accepts), if one is set.
pub fn e2e(o: &Options) -> Result<Option<(Profile, u16)>, String> {
    let Some(profile) = integer(o, "e2e-profile", 255)? else {
        return Ok(None);
    };
    let data_id = integer(o, "e2e-data-id", 0xFFFF)?.map(|i| i as u16);
    let only = |key: &str, yes: bool| match o.get(key) {
        Some(_) if !yes => Err(format!("{key}: not an option of E2E Profile {profile}")),
        _ => Ok(()),
    };
    only("e2e-data-id", profile != 2)?;
    only("e2e-data-id-mode", profile == 1)?;
    only("e2e-data-ids", profile == 2)?;
    only("e2e-offset", profile == 5)?;
    let need_id = || data_id.ok_or_else(|| format!("E2E Profile {profile} needs e2e-data-id"));
    let p = match profile {
        1 => {
            let mode = match o.get("e2e-data-id-mode").map(|v| v.as_str()) {
                None | Some(Some("both")) => DataIdMode::Both,
                Some(Some("alternating")) => DataIdMode::Alternating,
                Some(Some("low")) => DataIdMode::Low,
                Some(Some("nibble")) => DataIdMode::Nibble,
                Some(_) => {
                    return Err(format!(
                        "e2e-data-id-mode = {}: one of \"both\", \"alternating\", \"low\", \"nibble\"",
                        o["e2e-data-id-mode"]
                    ));
                }
            };
            let data_id = need_id()?;
            if mode == DataIdMode::Low && data_id > 0xFF {
                return Err(format!(
                    "e2e-data-id = 0x{data_id:X}: the \"low\" mode sends the low byte alone; its high byte must be 0"
                ));
            }
            if mode == DataIdMode::Nibble && data_id > 0xFFF {
                return Err(format!(
                    "e2e-data-id = 0x{data_id:X}: the \"nibble\" mode carries 12 bits"
                ));
            }
            Profile::P01 { data_id, mode }
        }
        2 => {
            let bad = || {
                "e2e-data-ids: E2E Profile 2 needs a list of 16 Data IDs (0..255), one per counter value"
                    .to_owned()
            };
            let list = o.get("e2e-data-ids").ok_or_else(bad)?;
            let ids = list
                .as_array()
                .and_then(|a| {
                    a.iter()
                        .map(|v| v.as_integer().and_then(|i| u8::try_from(i).ok()))
                        .collect::<Option<Vec<u8>>>()
                })
                .and_then(|v| <[u8; 16]>::try_from(v).ok())
                .ok_or_else(bad)?;
            Profile::P02 { data_ids: ids }
        }
        5 => Profile::P05 {
            data_id: need_id()?,
            offset: integer(o, "e2e-offset", 61)?.unwrap_or(0) as usize,
        },
        other => {
            return Err(format!(
                "e2e-profile = {other}: rig-sim has AUTOSAR E2E Profiles 1, 2 and 5"
            ));
        }
    };
    let modulus = u64::from(p.counter_modulus());
    let max_delta = integer(o, "e2e-max-delta", modulus - 1)?.unwrap_or(1);
    if max_delta == 0 {
        return Err("e2e-max-delta = 0: the counter moves on by at least 1".into());
    }
    Ok(Some((p, max_delta as u16)))
}

/// The payload bytes an E2E header takes (Profile 1's nibble mode the whole of byte 1), as bit
/// positions, and the bits of byte 1 Profiles 1 and 2 leave to signals.
pub fn header_bits(p: &Profile) -> Vec<i64> {
    let bytes: Vec<i64> = match *p {
        Profile::P01 {
            mode: DataIdMode::Nibble,
            ..
        } => (0..16).collect(),
        Profile::P01 { .. } | Profile::P02 { .. } => (0..12).collect(),
        Profile::P05 { offset, .. } => {
            let o = offset as i64 * 8;
            (o..o + 24).collect()
        }
    };
    bytes
}

/// The Data ID for a plain checksum (`data-id`).
pub fn data_id(o: &Options) -> Result<Option<u16>, String> {
    Ok(integer(o, "data-id", 0xFFFF)?.map(|i| i as u16))
}

/// A received message's supervision: on when it has a cycle or a `timeout-ms`.
pub fn supervision(o: &Options, cycle_ms: Option<f64>) -> Result<Option<Rule>, String> {
    let timeout_ms = ms(o, "timeout-ms")?;
    let tolerance_ms = ms(o, "tolerance-ms")?;
    // At least the first valid frame after a timeout recovers.
    let recover_after = integer_in(o, "recover-after", 1, 1000)?.unwrap_or(1);
    let on_timeout = match o.get("on-timeout").map(|v| v.as_str()) {
        None | Some(Some("hold")) => OnTimeout::Hold,
        Some(Some("stop")) => OnTimeout::Stop,
        Some(Some("safe")) => {
            let locked = match o.get("safe-clamp") {
                None => true,
                Some(v) => v
                    .as_bool()
                    .ok_or_else(|| format!("safe-clamp = {v}: true (clamped) or false"))?,
            };
            let rotor = match o.get("safe-rotor") {
                None => Rotor::Passive,
                Some(v) if v.as_str() == Some("passive") => Rotor::Passive,
                Some(v) => {
                    let rad_s = v
                        .as_float()
                        .or_else(|| v.as_integer().map(|i| i as f64))
                        .filter(|x| x.is_finite() && x.abs() <= 1e4)
                        .ok_or_else(|| {
                            format!(
                                "safe-rotor = {v}: \"passive\" or a driven speed in rad/s (|x| <= 10000)"
                            )
                        })?;
                    Rotor::Driven { rotor_rad_s: rad_s }
                }
            };
            OnTimeout::Safe { locked, rotor }
        }
        Some(_) => {
            return Err(format!(
                "on-timeout = {}: one of \"hold\", \"stop\", \"safe\"",
                o["on-timeout"]
            ));
        }
    };
    for key in ["safe-clamp", "safe-rotor"] {
        if o.contains_key(key) && !matches!(on_timeout, OnTimeout::Safe { .. }) {
            return Err(format!("{key}: only with on-timeout = \"safe\""));
        }
    }
    let cycle_ms = cycle_ms.filter(|c| c.is_finite() && *c > 0.0);
    if cycle_ms.is_none() && tolerance_ms.is_some() {
        return Err(
            "tolerance-ms: the message has no cycle (no GenMsgCycleTime, no cycle-ms): no deadline to be late for"
                .into(),
        );
    }
    if let Some(c) = cycle_ms {
        check_time_ms("the cycle (cycle-ms, or the DBC's GenMsgCycleTime)", c)?;
    }
    let default_timeout_ms = cycle_ms.map(|c| 3.0 * c);
    if timeout_ms.is_none()
        && let Some(t) = default_timeout_ms
        && t > MAX_MS
    {
        return Err(format!(
            "timeout-ms: the default of 3 cycles, {} ms, is beyond {} ms (an hour), the range of \
             an explicit timeout-ms too; set timeout-ms",
            number(t),
            MAX_MS as u64
        ));
    }
    let Some(timeout_ms) = timeout_ms.or(default_timeout_ms) else {
        for key in ["tolerance-ms", "on-timeout", "recover-after"] {
            if o.contains_key(key) {
                return Err(format!(
                    "{key}: the message has no cycle (no GenMsgCycleTime, no cycle-ms) and no timeout-ms to supervise"
                ));
            }
        }
        return Ok(None);
    };
    if let Some(c) = cycle_ms
        && timeout_ms <= c
    {
        return Err(format!(
            "timeout-ms = {timeout_ms}: it must be longer than the cycle ({c} ms)"
        ));
    }
    if timeout_ms <= 0.0 {
        return Err("timeout-ms = 0: it must be longer than 0".into());
    }
    let tolerance = tolerance_ms.unwrap_or(cycle_ms.unwrap_or(0.0) * 0.1);
    if let Some(c) = cycle_ms
        && c + tolerance >= timeout_ms
    {
        return Err(format!(
            "tolerance-ms = {}: a frame is a deadline miss once later than cycle + tolerance = {} \
             ms, which is not before timeout-ms = {} ms (it would time out first); it must be \
             less than {} ms",
            number(tolerance),
            number(c + tolerance),
            number(timeout_ms),
            number(timeout_ms - c)
        ));
    }
    Ok(Some(Rule {
        cycle_ns: cycle_ms.map(ns),
        tolerance_ns: ns(tolerance),
        timeout_ns: ns(timeout_ms),
        on_timeout,
        recover_after: recover_after as u32,
        grace_ns: 0,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(text: &str) -> Options {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn supervision_defaults_follow_the_cycle() {
        let r = supervision(&opts(""), Some(10.0)).unwrap().unwrap();
        assert_eq!((r.tolerance_ns, r.timeout_ns), (1_000_000, 30_000_000));
        assert_eq!(r.on_timeout, OnTimeout::Hold);
        assert_eq!(supervision(&opts(""), None).unwrap(), None);
        let e = supervision(&opts("on-timeout = \"stop\""), None).unwrap_err();
        assert!(e.contains("no cycle"), "{e}");
        let e = supervision(&opts("timeout-ms = 5"), Some(10.0)).unwrap_err();
        assert!(e.contains("longer than the cycle"), "{e}");
        let e = supervision(&opts("safe-clamp = true"), Some(10.0)).unwrap_err();
        assert!(e.contains("only with on-timeout"), "{e}");
        let r = supervision(
            &opts("on-timeout = \"safe\"\nsafe-clamp = false\nsafe-rotor = 30.5"),
            Some(10.0),
        )
        .unwrap()
        .unwrap();
        assert_eq!(
            r.on_timeout,
            OnTimeout::Safe {
                locked: false,
                rotor: Rotor::Driven { rotor_rad_s: 30.5 }
            }
        );
    }

    /// One range for every time: an explicit and a default timeout share the cap, a cycle
    /// beyond it is refused by its range, a deadline past the timeout is refused, and the
    /// messages state the range they checked, numbers in compact form.
    #[test]
    fn every_timing_option_has_one_range() {
        let e = supervision(&opts(""), Some(2e6)).unwrap_err();
        assert!(
            e.contains("the default of 3 cycles, 6e6 ms") && e.contains("3600000"),
            "{e}"
        );
        let e = supervision(&opts("timeout-ms = 3e9"), Some(10.0)).unwrap_err();
        assert!(e.contains("from 0 to 3600000"), "{e}");
        let e = supervision(&opts(""), Some(1e30)).unwrap_err();
        assert!(e.contains("= 1e30") && e.contains("at most 3600000"), "{e}");
        assert!(supervision(&opts(""), Some(1.2e6)).unwrap().is_some());
        let e = supervision(&opts("timeout-ms = 30\ntolerance-ms = 100"), Some(10.0)).unwrap_err();
        assert!(
            e.contains("cycle + tolerance = 110 ms") && e.contains("less than 20 ms"),
            "{e}"
        );
        let e = supervision(&opts("timeout-ms = 30\ntolerance-ms = 20"), Some(10.0)).unwrap_err();
        assert!(e.contains("less than 20 ms"), "{e}");
        assert!(supervision(&opts("timeout-ms = 30\ntolerance-ms = 19.5"), Some(10.0)).is_ok());
        let e = supervision(&opts("recover-after = 0"), Some(10.0)).unwrap_err();
        assert!(e.contains("from 1 to 1000"), "{e}");
        assert!(check_time_ms("cycle-ms", 0.0).is_err());
        assert!(check_time_ms("cycle-ms", f64::NAN).is_err());
        assert_eq!(check_time_ms("cycle-ms", 3.6e6), Ok(3.6e6));
    }

    #[test]
    fn e2e_options_name_what_is_wrong() {
        assert_eq!(e2e(&opts("")).unwrap(), None);
        let e = e2e(&opts("e2e-profile = 4")).unwrap_err();
        assert!(e.contains("1, 2 and 5"), "{e}");
        let e = e2e(&opts("e2e-profile = 1")).unwrap_err();
        assert!(e.contains("needs e2e-data-id"), "{e}");
        let e = e2e(&opts("e2e-profile = 2\ne2e-data-ids = [1, 2]")).unwrap_err();
        assert!(e.contains("16 Data IDs"), "{e}");
        let e = e2e(&opts(
            "e2e-profile = 5\ne2e-data-id = 1\ne2e-data-id-mode = \"low\"",
        ))
        .unwrap_err();
        assert!(e.contains("not an option of E2E Profile 5"), "{e}");
        let e = e2e(&opts(
            "e2e-profile = 1\ne2e-data-id = 256\ne2e-data-id-mode = \"low\"",
        ))
        .unwrap_err();
        assert!(e.contains("high byte must be 0"), "{e}");
        let (p, delta) = e2e(&opts(
            "e2e-profile = 5\ne2e-data-id = 0x1234\ne2e-offset = 2\ne2e-max-delta = 3",
        ))
        .unwrap()
        .unwrap();
        assert_eq!(
            p,
            Profile::P05 {
                data_id: 0x1234,
                offset: 2
            }
        );
        assert_eq!(delta, 3);
        assert_eq!(header_bits(&p), (16..40).collect::<Vec<_>>());
        let e = misplaced(&opts("e2e-max-delta = 2"), true);
        assert_eq!(e.len(), 2, "{e:?}");
    }
}
