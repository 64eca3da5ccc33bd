//! Any numeric config key by its dotted name (`section.key`, as the file spells it), read from
//! and written into a config through its TOML form. What `rig-sim analyze identify` fits beyond
//! the variable parameters of [`super::parameters`] (whose typed slots are faster).

use super::RigConfig;

/// The TOML form of a config.
fn table_of(c: &RigConfig) -> Result<toml::Table, String> {
    toml::Table::try_from(c).map_err(|e| format!("the config has no TOML form: {e}"))
}

/// The value of `key` in `c`: a real-valued key (an integer, a word or a table is refused,
/// naming what it is).
pub fn numeric(c: &RigConfig, key: &str) -> Result<f64, String> {
    let table = table_of(c)?;
    let mut at: &toml::Value = &toml::Value::Table(table);
    for part in key.split('.') {
        at = at
            .as_table()
            .and_then(|t| t.get(part))
            .ok_or_else(|| format!("{} is not a config key", crate::echo::Quoted(key)))?;
    }
    match at {
        toml::Value::Float(v) => Ok(*v),
        toml::Value::Integer(_) => Err(format!(
            "{key:?} is an integer (a count or a rate); a fit varies real-valued keys"
        )),
        toml::Value::Table(_) => Err(format!("{key:?} is a section, not a key")),
        other => Err(format!(
            "{} is a {}, not a number",
            crate::echo::Quoted(key),
            other.type_str()
        )),
    }
}

/// `c` with `key` set to `v` (a key [`numeric`] reads). The result is not validated: see
/// [`super::validate_values`].
pub fn with_numeric(c: &RigConfig, key: &str, v: f64) -> Result<RigConfig, String> {
    numeric(c, key)?;
    let mut table = table_of(c)?;
    let (path, last) = key.rsplit_once('.').unwrap_or(("", key));
    let mut at = &mut table;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        at = at
            .get_mut(part)
            .and_then(toml::Value::as_table_mut)
            .ok_or_else(|| format!("{} is not a config key", crate::echo::Quoted(key)))?;
    }
    at.insert(last.to_string(), toml::Value::Float(v));
    toml::Value::Table(table)
        .try_into()
        .map_err(|e| format!("{key:?} = {v}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_writes_nested_real_keys() {
        let c = RigConfig::default();
        assert_eq!(
            numeric(&c, "laser.measuring-offset-m").unwrap(),
            c.laser.measuring_offset_m
        );
        let moved = with_numeric(&c, "contact.flange-clearance-m", 0.0031).unwrap();
        assert_eq!(moved.contact.flange_clearance_m, 0.0031);
        let mut back = moved.clone();
        back.contact.flange_clearance_m = c.contact.flange_clearance_m;
        assert_eq!(back, c, "only the named key moved");
    }

    #[test]
    fn refuses_what_is_not_a_real_key() {
        let c = RigConfig::default();
        for (key, says) in [
            ("laser.no-such-key", "is not a config key"),
            ("roller.encoder-pulses-per-rev", "is an integer"),
            ("laser", "is a section"),
            ("gimbal.state", "a string, not a number"),
        ] {
            let e = numeric(&c, key).unwrap_err();
            assert!(e.contains(says), "{key}: {e}");
            assert!(with_numeric(&c, key, 1.0).is_err());
        }
    }
}
