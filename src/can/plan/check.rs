//! `rig-sim can check`: the resolved plan as text, and the bus load it implies.

use super::compile::{Compiled, MessageLine, short};
use std::fmt::Write;

/// The bus load of a set of messages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BusLoad {
    /// Share of the bus's time, 0..; above 1 the bus cannot carry it.
    pub share: f64,
    /// Bits per second at the nominal rate (the data phase's bits converted to nominal time).
    pub nominal_bits_per_s: f64,
}

/// Worst-case length of one frame with `n` payload bytes, with every stuff bit the bit
/// stuffing rule can insert: (bits at the nominal rate, bits at the data rate). Classic CAN:
/// Davis et al.'s bound, 8n + 47 + floor((34 + 8n - 1) / 4) for an 11-bit ID and
/// 8n + 67 + floor((54 + 8n - 1) / 4) for a 29-bit one, the 3-bit interframe space included.
/// CAN FD (ISO 11898-1:2015): the arbitration field, stuffed, and the ACK, EOF and
/// interframe space at the nominal rate; ESI, DLC and data (stuffed), the stuff count and the
/// CRC (17 bits to 16 bytes, 21 above, with its fixed stuff bits) at the data rate.
pub fn frame_bits(n: usize, extended: bool, fd: bool) -> (u64, u64) {
    let n = n as u64;
    if !fd {
        return match extended {
            false => (8 * n + 47 + (34 + 8 * n - 1) / 4, 0),
            true => (8 * n + 67 + (54 + 8 * n - 1) / 4, 0),
        };
    }
    let arbitration: u64 = if extended { 36 } else { 17 };
    let nominal = arbitration + (arbitration - 1) / 4 + 13;
    let crc = if n <= 16 { 17 } else { 21 };
    let data = 5 + 8 * n + (5 + 8 * n - 1) / 4 + 4 + crc + (4 + crc).div_ceil(4);
    (nominal, data)
}

pub fn bus_load(messages: &[MessageLine], bitrate: f64, data_bitrate: f64) -> BusLoad {
    let mut seconds_per_s = 0.0;
    for m in messages {
        let Some(rate) = m.rate_hz else { continue };
        let (nominal, data) = frame_bits(usize::from(m.dlc), m.extended, m.fd);
        seconds_per_s += rate * (nominal as f64 / bitrate + data as f64 / data_bitrate);
    }
    BusLoad {
        share: seconds_per_s,
        nominal_bits_per_s: seconds_per_s * bitrate,
    }
}

fn id_text(m: &MessageLine) -> String {
    if m.extended {
        format!("0x{:08X} (extended)", m.id)
    } else {
        format!("0x{:03X}", m.id)
    }
}

/// The report `rig-sim can check` prints.
pub fn text(c: &Compiled, bitrate: f64, data_bitrate: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "DBC: {}", c.plan.dbc);
    for m in &c.messages {
        let (nominal, data) = frame_bits(usize::from(m.dlc), m.extended, m.fd);
        let _ = writeln!(
            s,
            "\n{} {} {}  {}  DLC {}{}  cycle {}  ({} bits worst case{})",
            if m.send { "send" } else { "receive" },
            m.name,
            id_text(m),
            if m.fd { "CAN FD" } else { "classic" },
            m.dlc,
            if m.fd { " bytes" } else { "" },
            m.cycle,
            nominal + data,
            if m.fd {
                format!(", {data} at the data rate")
            } else {
                String::new()
            }
        );
        for l in &m.signals {
            let page = l.page.map(|p| format!(" [page {p}]")).unwrap_or_default();
            let _ = writeln!(
                s,
                "  {:<20} {:<14} <- {:<24} {}; {}{page}",
                l.signal, l.bits, l.binding, l.scale, l.conversion
            );
        }
        for n in &m.notes {
            let _ = writeln!(s, "  {n}");
        }
    }
    for r in &c.plan.reactions {
        let _ = writeln!(
            s,
            "\nreaction {}: from {} (a tick where it becomes true) to the first valid frame with {}; unanswered after {} ms",
            r.name,
            r.stimulus.text(),
            r.answer.text(),
            r.within_ns as f64 * 1e-6
        );
    }
    let load = bus_load(&c.messages, bitrate, data_bitrate);
    let _ = writeln!(
        s,
        "\nbus load: {:.1} % of {} bit/s{} (worst-case bit stuffing; messages without a cycle not counted)",
        load.share * 100.0,
        short(bitrate),
        if c.plan.fd {
            format!(", CAN FD data phase {} bit/s", short(data_bitrate))
        } else {
            String::new()
        }
    );
    for w in &c.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    for e in &c.errors {
        let _ = writeln!(s, "error: {e}");
    }
    let _ = writeln!(
        s,
        "{} error(s), {} warning(s)",
        c.errors.len(),
        c.warnings.len()
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-counted: a classic 8-byte standard frame is 111 bits before stuffing (with the
    /// interframe space) and at most 24 stuff bits; an extended one 131 + 29.
    #[test]
    fn worst_case_frame_lengths() {
        assert_eq!(frame_bits(8, false, false), (135, 0));
        assert_eq!(frame_bits(8, true, false), (160, 0));
        assert_eq!(frame_bits(0, false, false), (55, 0));
        // CAN FD, 64 bytes, extended: 36 + 8 + 13 nominal; 5 + 512 + 129 + 4 + 21 + 7 data.
        assert_eq!(frame_bits(64, true, true), (57, 678));
    }
}
