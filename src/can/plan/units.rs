//! The units a DBC signal may carry and how a rig quantity's SI value converts to them.

/// What a quantity measures; its SI unit is the one the rig computes in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    /// m
    Length,
    /// rad
    Angle,
    /// m/s
    Speed,
    /// rad/s
    AngularSpeed,
    /// s
    Time,
    /// A count, a flag, a mode: no unit, any unit string is a label.
    None,
}

impl Dimension {
    pub fn si(self) -> &'static str {
        match self {
            Self::Length => "m",
            Self::Angle => "rad",
            Self::Speed => "m/s",
            Self::AngularSpeed => "rad/s",
            Self::Time => "s",
            Self::None => "",
        }
    }
}

/// The known unit strings: (unit, dimension, value in this unit of 1 SI unit).
const UNITS: [(&str, Dimension, f64); 11] = [
    ("m", Dimension::Length, 1.0),
    ("mm", Dimension::Length, 1e3),
    ("um", Dimension::Length, 1e6),
    ("rad", Dimension::Angle, 1.0),
    ("deg", Dimension::Angle, 180.0 / std::f64::consts::PI),
    ("rad/s", Dimension::AngularSpeed, 1.0),
    (
        "rpm",
        Dimension::AngularSpeed,
        60.0 / (2.0 * std::f64::consts::PI),
    ),
    ("m/s", Dimension::Speed, 1.0),
    ("km/h", Dimension::Speed, 3.6),
    ("s", Dimension::Time, 1.0),
    ("ms", Dimension::Time, 1e3),
];

/// The names of the known units, for messages.
pub fn known() -> String {
    UNITS.map(|u| u.0).join(", ")
}

/// Why a unit does not convert.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitError {
    #[error("unit \"{unit}\" is not one rig-sim knows ({known}); give the mapping a `factor` (signal units per {si})", known = known())]
    Unknown { unit: String, si: &'static str },
    #[error("unit \"{unit}\" measures another thing than the quantity's {si}")]
    Mismatch { unit: String, si: &'static str },
}

/// Signal units per SI unit for a quantity of `dim` carried in a signal of `unit`.
pub fn scale(dim: Dimension, unit: &str) -> Result<f64, UnitError> {
    if dim == Dimension::None {
        return Ok(1.0);
    }
    let unit = unit.trim();
    match UNITS.iter().find(|u| u.0 == unit) {
        Some(&(_, d, k)) if d == dim => Ok(k),
        Some(_) => Err(UnitError::Mismatch {
            unit: unit.into(),
            si: dim.si(),
        }),
        None => Err(UnitError::Unknown {
            unit: unit.into(),
            si: dim.si(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_are_the_definitions() {
        assert_eq!(scale(Dimension::Length, "mm"), Ok(1000.0));
        assert_eq!(scale(Dimension::Speed, "km/h"), Ok(3.6));
        // 1 rad/s is 60 / (2 pi) rpm; 1 rad is 57.29... deg.
        assert!(
            (scale(Dimension::AngularSpeed, "rpm").unwrap() - 9.549_296_585_513_72).abs() < 1e-12
        );
        assert!((scale(Dimension::Angle, "deg").unwrap() - 57.295_779_513_082_32).abs() < 1e-12);
        assert_eq!(scale(Dimension::None, "pulses"), Ok(1.0));
        assert!(matches!(
            scale(Dimension::Length, "deg"),
            Err(UnitError::Mismatch { .. })
        ));
        assert!(matches!(
            scale(Dimension::Length, "inch"),
            Err(UnitError::Unknown { .. })
        ));
        assert!(matches!(
            scale(Dimension::Length, ""),
            Err(UnitError::Unknown { .. })
        ));
    }
}
