//! candump's log format (`candump -l`, read by `canplayer` and python-can):
//! `(SECONDS.MICROS) IFACE ID#DATA DIR`, with `T` for a frame the daemon sent and `R` for one
//! it received (the direction flag `candump -x` adds; canplayer ignores it).

use crate::can::RawFrame;
use std::fmt::Write;

/// Which way a frame went, seen from the daemon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    Sent,
    Received,
}

impl Direction {
    fn flag(self) -> char {
        match self {
            Self::Sent => 'T',
            Self::Received => 'R',
        }
    }
}

/// One line of a log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogFrame {
    /// The timestamp in whole microseconds.
    pub time_us: u64,
    pub frame: RawFrame,
    /// None when the line carries no direction flag (a plain `candump -l` log).
    pub direction: Option<Direction>,
}

/// Appends one line (with its newline) to `out`.
pub fn write_line(out: &mut String, time_us: u64, interface: &str, dir: Direction, f: &RawFrame) {
    let _ = write!(
        out,
        "({:010}.{:06}) {interface} ",
        time_us / 1_000_000,
        time_us % 1_000_000,
    );
    if f.extended {
        let _ = write!(out, "{:08X}#", f.id);
    } else {
        let _ = write!(out, "{:03X}#", f.id);
    }
    if f.fd {
        // candump's CAN FD form: ID##<flags nibble><data>.
        out.push_str("#0");
    }
    for b in f.payload() {
        let _ = write!(out, "{b:02X}");
    }
    let _ = writeln!(out, " {}", dir.flag());
}

/// Parses one line; `Ok(None)` for a blank line or a frame this daemon never handles
/// (remote and error frames).
pub fn parse_line(line: &str) -> Result<Option<LogFrame>, String> {
    let line = line.trim();
    if line.is_empty() {
        return Ok(None);
    }
    let mut parts = line.split_whitespace();
    let stamp = parts.next().unwrap_or("");
    let _iface = parts.next().ok_or("missing the interface")?;
    let frame = parts.next().ok_or("missing the frame (ID#DATA)")?;
    let direction = match parts.next() {
        None => None,
        Some("T" | "t") => Some(Direction::Sent),
        Some("R" | "r") => Some(Direction::Received),
        Some(other) => return Err(format!("unexpected `{other}` after the frame")),
    };
    let stamp = stamp
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| format!("timestamp `{stamp}` is not (SECONDS.MICROS)"))?;
    let (secs, micros) = stamp.split_once('.').unwrap_or((stamp, "0"));
    let secs: u64 = secs
        .parse()
        .map_err(|_| format!("bad timestamp `{stamp}`"))?;
    let micros = format!("{micros:0<6}");
    let micros: u64 = micros[..6]
        .parse()
        .map_err(|_| format!("bad timestamp `{stamp}`"))?;
    let (id, data) = frame
        .split_once('#')
        .ok_or_else(|| format!("frame `{frame}` is not ID#DATA"))?;
    if data.starts_with(['R', 'r']) || id.len() == 8 && id.starts_with(['2', '3']) {
        return Ok(None);
    }
    let extended = match id.len() {
        3 => false,
        8 => true,
        _ => {
            return Err(format!(
                "bad CAN ID `{id}`: 3 hex digits (standard) or 8 (extended)"
            ));
        }
    };
    let id = u32::from_str_radix(id, 16).map_err(|_| format!("bad CAN ID `{id}`"))?;
    let (fd, data) = match data.strip_prefix('#') {
        // ID##<flags><data>: one hex digit of flags.
        Some(rest) if !rest.is_empty() => (true, &rest[1..]),
        Some(_) => {
            return Err(format!(
                "frame `{frame}`: a CAN FD frame needs its flags digit"
            ));
        }
        None => (false, data),
    };
    let kind = if fd { "CAN FD" } else { "classic CAN" };
    if data.len() % 2 != 0 {
        return Err(format!(
            "frame `{frame}` is not a {kind} data frame (an odd number of hex digits)"
        ));
    }
    let bytes = (0..data.len() / 2)
        .map(|i| u8::from_str_radix(&data[2 * i..2 * i + 2], 16))
        .collect::<Result<Vec<u8>, _>>()
        .map_err(|_| format!("bad data `{data}`"))?;
    let f = RawFrame::checked(id, extended, fd, &bytes)
        .map_err(|e| format!("frame `{frame}` is not a {kind} data frame ({e})"))?;
    Ok(Some(LogFrame {
        time_us: secs * 1_000_000 + micros,
        frame: f,
        direction,
    }))
}

/// Every frame of a log, or the first bad line's number and what is wrong with it.
pub fn parse_log(text: &str) -> Result<Vec<LogFrame>, String> {
    let mut frames = Vec::new();
    for (i, line) in text.lines().enumerate() {
        match parse_line(line) {
            Ok(Some(f)) => frames.push(f),
            Ok(None) => {}
            Err(e) => return Err(format!("line {}: {e}", i + 1)),
        }
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_round_trips() {
        let f = RawFrame::classic(0x101, &[1, 2, 3, 4, 5, 6, 7, 0xAB]);
        let mut s = String::new();
        write_line(&mut s, 1_700_000_000_123_456, "vcan0", Direction::Sent, &f);
        assert_eq!(s, "(1700000000.123456) vcan0 101#01020304050607AB T\n");
        let back = parse_line(&s).unwrap().unwrap();
        assert_eq!(back.frame, f);
        assert_eq!(back.time_us, 1_700_000_000_123_456);
        assert_eq!(back.direction, Some(Direction::Sent));
    }

    #[test]
    fn plain_candump_lines_and_bad_lines() {
        let f = parse_line("(0.5) vcan0 200#00").unwrap().unwrap();
        assert_eq!((f.time_us, f.frame.len, f.direction), (500_000, 1, None));
        let ext = parse_line("(1.0) can0 12345678#00").unwrap().unwrap();
        assert!(ext.frame.extended && ext.frame.id == 0x1234_5678 && !ext.frame.fd);
        let fd = parse_line("(1.0) can0 18FF0102##1000102030405060708090A0B")
            .unwrap()
            .unwrap();
        assert!(fd.frame.fd && fd.frame.len == 12 && fd.frame.data[11] == 0x0B);
        let mut s = String::new();
        write_line(&mut s, 1_000_000, "can0", Direction::Sent, &fd.frame);
        assert_eq!(
            s,
            "(0000000001.000000) can0 18FF0102##0000102030405060708090A0B T\n"
        );
        assert!(
            parse_line("(1.0) can0 123##1001122334455667788").is_err(),
            "9 bytes is no CAN FD length"
        );
        assert!(
            parse_line("1.0 can0 100#00")
                .unwrap_err()
                .contains("timestamp")
        );
        assert!(
            parse_line("(1.0) can0 100#0")
                .unwrap_err()
                .contains("not a classic CAN data frame")
        );
        assert!(
            parse_log("(1.0) can0 100#00\nnonsense\n")
                .unwrap_err()
                .starts_with("line 2")
        );
    }
}
