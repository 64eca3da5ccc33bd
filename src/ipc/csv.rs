//! State samples as CSV rows, in the one schema every tool writes: `--record`'s samples.csv,
//! `rig-probe ipc --csv`, the monitor's download and the client kit (`rigsim.SAMPLE_FIELDS`):
//! every StateSample field, the true state by name (docs/clients.md, "The sample schema").
//! Floats in the shortest text that reads back to the same bits ([`Shortest`]): the file holds
//! the exact values, and a subnormal is `5e-324`, not a 330-character decimal.

use super::StateSample;
use std::fmt::{self, Write};

/// A float as the shortest text that reads back to its bits: Rust's round-trip digits, as a
/// plain decimal (`0.25`, `1234.5`) or with an exponent (`1.5e-7`, `2e22`), whichever is
/// shorter; the plain one on a tie. Any reader of decimal floats (Python's `float`, C's
/// `strtod`, a spreadsheet) reads both.
#[derive(Clone, Copy, Debug)]
pub struct Shortest(pub f64);

/// The exponent form of a finite float, on the stack (at most 24 bytes: `-d.dddddddddddddddde-308`).
struct Scientific {
    bytes: [u8; 32],
    len: usize,
}

impl Write for Scientific {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        self.bytes
            .get_mut(self.len..end)
            .ok_or(fmt::Error)?
            .copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

impl fmt::Display for Shortest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if !x.is_finite() || x == 0.0 {
            return write!(f, "{x}");
        }
        let mut sci = Scientific {
            bytes: [0; 32],
            len: 0,
        };
        if write!(sci, "{x:e}").is_err() {
            return write!(f, "{x}");
        }
        let text = std::str::from_utf8(&sci.bytes[..sci.len]).map_err(|_| fmt::Error)?;
        let Some((mantissa, exponent)) = text.split_once('e') else {
            return write!(f, "{x}");
        };
        let digits = mantissa.bytes().filter(u8::is_ascii_digit).count() as i64;
        let e: i64 = exponent.parse().map_err(|_| fmt::Error)?;
        let sign = i64::from(x < 0.0);
        // Rust's plain form: the integer's digits (and a point before the rest), or "0." and
        // the zeros before the first digit.
        let plain = sign
            + match e {
                e if e >= 0 && e + 1 >= digits => e + 1,
                e if e >= 0 => digits + 1,
                e => 2 + (-e - 1) + digits,
            };
        if (text.len() as i64) < plain {
            f.write_str(text)
        } else {
            write!(f, "{x}")
        }
    }
}

/// The columns, in order: every StateSample field (the state's six by name). The two added
/// by the one-schema change (`overruns`, `encoder_index_count`) come last, so older readers
/// by position still find the columns they knew (samples.csv gained `wall_time_ns` third).
pub const COLUMNS: [&str; 20] = [
    "sequence",
    "sim_time_s",
    "wall_time_ns",
    "encoder_count",
    "laser_counts",
    "laser_y_m",
    "flags",
    "roller_speed_m_s",
    "roller_setpoint_m_s",
    "roller_angle_rad",
    "gimbal_xi_rad",
    "rotor_rad_s",
    "y_m",
    "psi_rad",
    "xi_rad",
    "y_dot_m_s",
    "psi_dot_rad_s",
    "xi_dot_rad_s",
    "overruns",
    "encoder_index_count",
];

/// Where the true state's six columns start in [`COLUMNS`] (in the order of its indices).
pub const FIRST_STATE_COLUMN: usize = 12;

/// The column of the state's component `i` (`y_m`, `psi_rad`, ...).
pub fn state_column(i: usize) -> &'static str {
    COLUMNS[FIRST_STATE_COLUMN + i]
}

/// What each column is, with its unit (the MCAP schema's and the MDF4 channels' descriptions).
pub const DESCRIPTIONS: [&str; 20] = [
    "1 for the first tick, then +1 per tick",
    "simulated time, s",
    "CLOCK_MONOTONIC when the sample was written, ns (0 in lockstep)",
    "roller encoder count",
    "laser reading in resolution steps",
    "laser reading of y, m",
    "flags: 1 gimbal locked, 2 rotor driven, 4 laser out of range, 8 overrun, 16 encoder index, 32 A, 64 B, 128 plant fault, 256 flange-climb risk",
    "roller speed, m/s",
    "roller setpoint, m/s",
    "roller angle, rad",
    "gimbal angle as its sensor reads it, rad",
    "rotor speed, rad/s",
    "lateral displacement y (true state), m",
    "yaw psi (true state), rad",
    "gimbal angle xi (true state), rad",
    "lateral velocity, m/s",
    "yaw rate, rad/s",
    "gimbal rate, rad/s",
    "overruns so far",
    "encoder count at the last index pulse",
];

/// Each column's unit, as MDF4 channels carry it ("" for counts, flags and sequence numbers).
pub const UNITS: [&str; 20] = [
    "", "s", "ns", "", "", "m", "", "m/s", "m/s", "rad", "rad", "rad/s", "m", "rad", "rad", "m/s",
    "rad/s", "rad/s", "", "",
];

pub fn header() -> String {
    COLUMNS.join(",")
}

/// Appends one row and its newline to `out`. Without `wall_time` the wall_time_ns column holds
/// 0 (a lockstep recording repeats byte for byte).
pub fn row(out: &mut String, s: &StateSample, wall_time: bool) {
    let wall = if wall_time { s.wall_time_ns } else { 0 };
    let _ = write!(
        out,
        "{},{},{wall},{},{},{},{},{},{},{},{},{}",
        s.sequence,
        Shortest(s.sim_time_s),
        s.encoder_count,
        s.laser_counts,
        Shortest(s.laser_y_m),
        s.flags,
        Shortest(s.roller_speed_m_s),
        Shortest(s.roller_setpoint_m_s),
        Shortest(s.roller_angle_rad),
        Shortest(s.gimbal_xi_rad),
        Shortest(s.rotor_rad_s)
    );
    for x in s.state {
        let _ = write!(out, ",{}", Shortest(x));
    }
    let _ = writeln!(out, ",{},{}", s.overruns, s.encoder_index_count);
}

/// How a column's value is held: StateSample's own type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    U64,
    U32,
    I32,
    F64,
}

impl Kind {
    /// Bytes of the value.
    pub fn bytes(self) -> usize {
        match self {
            Self::U64 | Self::F64 => 8,
            Self::U32 | Self::I32 => 4,
        }
    }
}

/// Each column's type, in [`COLUMNS`] order (the MDF4 channels' data types). An integer's
/// [`Field`] is its value as i64, whose low bytes are the value in its type (tested).
pub const KINDS: [Kind; 20] = {
    use Kind::*;
    [
        U64, F64, U64, U32, I32, F64, U32, F64, F64, F64, F64, F64, F64, F64, F64, F64, F64, F64,
        U64, U32,
    ]
};

/// One column's value: an integer or a float.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field {
    Integer(i64),
    Float(f64),
}

/// The row's values in [`COLUMNS`] order, for writers of other formats (the MCAP recording's
/// JSON): a row written from them is the CSV row (tested).
pub fn fields(s: &StateSample, wall_time: bool) -> [Field; 20] {
    use Field::{Float as F, Integer as I};
    let wall = if wall_time { s.wall_time_ns } else { 0 };
    let x = s.state;
    [
        I(s.sequence as i64),
        F(s.sim_time_s),
        I(wall as i64),
        I(i64::from(s.encoder_count)),
        I(i64::from(s.laser_counts)),
        F(s.laser_y_m),
        I(i64::from(s.flags)),
        F(s.roller_speed_m_s),
        F(s.roller_setpoint_m_s),
        F(s.roller_angle_rad),
        F(s.gimbal_xi_rad),
        F(s.rotor_rad_s),
        F(x[0]),
        F(x[1]),
        F(x[2]),
        F(x[3]),
        F(x[4]),
        F(x[5]),
        I(s.overruns as i64),
        I(i64::from(s.encoder_index_count)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_state_columns_follow_the_state_indices() {
        use crate::model::plant::idx;
        let names = [
            (idx::Y, "y_m"),
            (idx::PSI, "psi_rad"),
            (idx::XI, "xi_rad"),
            (idx::Y_DOT, "y_dot_m_s"),
            (idx::PSI_DOT, "psi_dot_rad_s"),
            (idx::XI_DOT, "xi_dot_rad_s"),
        ];
        for (i, name) in names {
            assert_eq!(state_column(i), name);
        }
    }

    /// Each integer column's field, cut to its type's bytes, is the sample's value (the largest
    /// and smallest each type holds), and the floats are the F64 columns.
    #[test]
    fn the_kinds_are_the_fields_types() {
        for (big, small) in [(true, false), (false, true)] {
            let s = StateSample {
                sequence: if big { u64::MAX } else { 0 },
                wall_time_ns: if big { u64::MAX - 1 } else { 1 },
                overruns: if big { u64::MAX - 2 } else { 2 },
                encoder_count: if big { u32::MAX } else { 0 },
                laser_counts: if small { i32::MIN } else { i32::MAX },
                flags: if big { u32::MAX } else { 0 },
                encoder_index_count: if big { u32::MAX - 1 } else { 3 },
                ..StateSample::default()
            };
            let want: [Option<Vec<u8>>; 20] = [
                Some(s.sequence.to_le_bytes().to_vec()),
                None,
                Some(s.wall_time_ns.to_le_bytes().to_vec()),
                Some(s.encoder_count.to_le_bytes().to_vec()),
                Some(s.laser_counts.to_le_bytes().to_vec()),
                None,
                Some(s.flags.to_le_bytes().to_vec()),
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                Some(s.overruns.to_le_bytes().to_vec()),
                Some(s.encoder_index_count.to_le_bytes().to_vec()),
            ];
            for ((field, kind), want) in fields(&s, true).into_iter().zip(KINDS).zip(want) {
                match (field, want) {
                    (Field::Integer(v), Some(w)) => {
                        assert_eq!(v.to_le_bytes()[..kind.bytes()].to_vec(), w, "{kind:?}");
                        assert_eq!(kind.bytes(), w.len());
                    }
                    (Field::Float(_), None) => assert_eq!(kind, Kind::F64),
                    (f, w) => panic!("{f:?} against {w:?}"),
                }
            }
        }
    }

    #[test]
    fn the_fields_are_the_row() {
        let s = StateSample {
            sequence: 7,
            sim_time_s: 0.007,
            wall_time_ns: 123,
            overruns: 2,
            encoder_count: 9,
            laser_counts: -4,
            flags: 5,
            encoder_index_count: 3,
            roller_speed_m_s: 1.5,
            roller_setpoint_m_s: 2.0,
            roller_angle_rad: 0.1,
            laser_y_m: -4e-6,
            gimbal_xi_rad: 1e-3,
            rotor_rad_s: 33.3,
            state: [1e-3, 2e-4, 3e-5, 0.1, 0.2, 0.3],
        };
        for wall in [false, true] {
            let mut line = String::new();
            row(&mut line, &s, wall);
            let joined: Vec<String> = fields(&s, wall)
                .iter()
                .map(|f| match f {
                    Field::Integer(i) => i.to_string(),
                    Field::Float(x) => Shortest(*x).to_string(),
                })
                .collect();
            assert_eq!(line.trim_end(), joined.join(","));
        }
    }

    /// Every float reads back to its bits, in text no longer than either of Rust's forms; a
    /// subnormal is short; everyday values keep their plain form.
    #[test]
    fn floats_are_the_shortest_text_that_reads_back() {
        let mut bits = 0x9E37_79B9_7F4A_7C15_u64;
        let mut values = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            -f64::MAX,
            5e-324,
            -2.2250738585072e-310,
            1e21,
            1e22,
            123456.0,
            0.001,
            0.0001,
            1.5e-7,
            0.25,
            -4e-6,
        ];
        for _ in 0..100_000 {
            bits ^= bits << 13;
            bits ^= bits >> 7;
            bits ^= bits << 17;
            values.push(f64::from_bits(bits));
        }
        for x in values.into_iter().filter(|x| x.is_finite()) {
            let text = Shortest(x).to_string();
            let back: f64 = text.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:e} written as {text}");
            let (plain, sci) = (format!("{x}"), format!("{x:e}"));
            assert!(text == plain || text == sci, "{text} for {plain} / {sci}");
            assert_eq!(
                text.len(),
                plain.len().min(sci.len()),
                "{text} for {plain} / {sci}"
            );
        }
        assert_eq!(Shortest(5e-324).to_string(), "5e-324");
        assert_eq!(Shortest(0.25).to_string(), "0.25");
        assert_eq!(Shortest(1234.5).to_string(), "1234.5");
        assert_eq!(Shortest(0.01).to_string(), "0.01");
        assert_eq!(Shortest(0.001).to_string(), "1e-3");
        assert_eq!(Shortest(0.0001).to_string(), "1e-4");
        assert_eq!(Shortest(-1.5e-7).to_string(), "-1.5e-7");
        assert_eq!(Shortest(f64::NAN).to_string(), "NaN");
    }

    #[test]
    fn rows_have_the_header_s_columns() {
        for wall in [false, true] {
            let mut line = String::new();
            row(&mut line, &StateSample::default(), wall);
            assert_eq!(line.trim_end().split(',').count(), COLUMNS.len());
        }
    }
}
