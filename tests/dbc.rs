//! The frame encoders against `config/rig.dbc` itself: every frame the daemon sends or accepts
//! is in the DBC with DLC 8, and every signal, decoded with the layouts can-dbc parses from the
//! DBC (start bit, size, byte order, sign, factor, offset) and bit arithmetic written here
//! (nothing of `rig_sim::can`'s bit packing), gives back the value that was encoded.

use can_dbc::{ByteOrder, Dbc, ValueType};
use rig_sim::can::frames::{self, CommandDecoder, RawFrame, Reject, StatusInfo, command};
use rig_sim::rig::{Command, LaserReading, Reading, Rotor};
use std::collections::HashMap;

/// One signal as can-dbc reads it from rig.dbc.
struct Signal {
    name: String,
    start: u64,
    size: u64,
    byte_order: ByteOrder,
    signed: bool,
    factor: f64,
    offset: f64,
}

/// One frame as can-dbc reads it from rig.dbc.
struct Frame {
    name: String,
    dlc: u64,
    signals: Vec<Signal>,
}

/// Frame ID -> layout, straight from can-dbc's parse of config/rig.dbc.
fn dbc() -> HashMap<u32, Frame> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.dbc"))
        .expect("read config/rig.dbc");
    let dbc = Dbc::try_from(text.as_str()).expect("rig.dbc parses");
    dbc.messages
        .into_iter()
        .map(|m| {
            let signals = m
                .signals
                .into_iter()
                .map(|s| Signal {
                    name: s.name,
                    start: s.start_bit,
                    size: s.size,
                    byte_order: s.byte_order,
                    signed: s.value_type == ValueType::Signed,
                    factor: s.factor,
                    offset: s.offset,
                })
                .collect();
            let frame = Frame {
                name: m.name,
                dlc: m.size,
                signals,
            };
            (m.id.raw(), frame)
        })
        .collect()
}

/// One signal of an 8-byte payload: Intel (little-endian) bit numbering, bit 0 the least
/// significant bit of byte 0, so the signal is `size` bits of the little-endian word from
/// `start` on; a signed signal is two's complement in those bits.
fn extract(s: &Signal, data: &[u8; 8]) -> f64 {
    assert_eq!(
        s.byte_order,
        ByteOrder::LittleEndian,
        "{}: rig.dbc's signals are Intel",
        s.name
    );
    assert!(s.size >= 1 && s.start + s.size <= 64, "{} fits", s.name);
    let mask = if s.size == 64 {
        u64::MAX
    } else {
        (1u64 << s.size) - 1
    };
    let raw = (u64::from_le_bytes(*data) >> s.start) & mask;
    let value = if s.signed && raw >> (s.size - 1) == 1 {
        raw as i128 - (1i128 << s.size)
    } else {
        i128::from(raw)
    };
    value as f64 * s.factor + s.offset
}

/// Every signal of `frame`, decoded with can-dbc's layouts and [`extract`].
fn decode(dbc: &HashMap<u32, Frame>, frame: &RawFrame) -> (String, HashMap<String, f64>) {
    let m = dbc
        .get(&frame.id)
        .unwrap_or_else(|| panic!("0x{:03X} is not in rig.dbc", frame.id));
    assert_eq!(m.dlc, u64::from(frame.len), "{} DLC", m.name);
    let values = m
        .signals
        .iter()
        .map(|s| {
            (
                s.name.clone(),
                extract(s, frame.data[..8].try_into().unwrap()),
            )
        })
        .collect();
    (m.name.clone(), values)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn the_tests_decoder_reads_a_frame_built_by_hand() {
    // Payloads written byte by byte from rig.dbc's layouts, with no encoder involved.
    let dbc = dbc();
    // ENCODER: encoder_count 0x12345678 in bytes 0-3 (least significant first), roller_speed
    // 2345 (2.345 m/s) = 0x0929 in bytes 4-5, tick 0xABC in bits 48-59, counter 0x5 in 60-63.
    let encoder = RawFrame::classic(0x100, &[0x78, 0x56, 0x34, 0x12, 0x29, 0x09, 0xBC, 0x5A]);
    let (name, v) = decode(&dbc, &encoder);
    assert_eq!(name, "ENCODER");
    assert_eq!(v["encoder_count"], f64::from(0x1234_5678));
    assert!(close(v["roller_speed"], 2.345, 1e-12));
    assert_eq!(v["tick"], f64::from(0xABC));
    assert_eq!(v["counter"], 5.0);
    // LASER: laser_y -12345 (two's complement 0xFFFFCFC7) = -1.2345 mm, out_of_range set.
    let laser = RawFrame::classic(0x101, &[0xC7, 0xCF, 0xFF, 0xFF, 0x01, 0x00, 0x00, 0xF0]);
    let (name, v) = decode(&dbc, &laser);
    assert_eq!(name, "LASER");
    assert!(close(v["laser_y"], -1.2345e-3, 1e-12), "{}", v["laser_y"]);
    assert_eq!(v["out_of_range"], 1.0);
    assert_eq!(v["counter"], 15.0);
}

#[test]
fn a_frame_with_its_bytes_reversed_decodes_to_other_values() {
    // The decoder can fail: the same payload in the wrong byte order is not the same frame.
    let dbc = dbc();
    let r = Reading {
        roller_speed_m_s: 2.345,
        encoder_count: 3_000_000_123,
        laser: LaserReading {
            y_m: -1.2345e-3,
            counts: -1235,
            out_of_range: false,
        },
        ..Default::default()
    };
    // (Counters chosen unlike the nibble that lands on them when the bytes are reversed.)
    for f in [frames::encoder(&r, 4097, 9), frames::laser(&r, 5, 3)] {
        let (name, right) = decode(&dbc, &f);
        let mut reversed = f;
        reversed.data.reverse();
        let (_, wrong) = decode(&dbc, &reversed);
        let signal = if name == "ENCODER" {
            "encoder_count"
        } else {
            "laser_y"
        };
        assert_ne!(right[signal], wrong[signal], "{name}.{signal}");
        assert_ne!(right["counter"], wrong["counter"], "{name}.counter");
    }
}

#[test]
fn the_daq_side_dbc_decoder_agrees_with_the_tests_own() {
    // rig-probe's decoder (rig_sim::can::dbc) against can-dbc's layouts and `extract`.
    let ours = dbc();
    let theirs =
        rig_sim::can::dbc::load(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.dbc").as_ref())
            .expect("rig.dbc loads");
    assert_eq!(ours.len(), theirs.len());
    let r = Reading {
        sim_time_s: 12.345,
        roller_speed_m_s: 2.345,
        encoder_count: 3_000_000_123,
        laser: LaserReading {
            y_m: -1.2345e-3,
            counts: -1235,
            out_of_range: true,
        },
        gimbal_xi_rad: -0.0123,
        rotor_rad_s: 98.76,
        gimbal_locked: false,
        rotor_driven: true,
        ..Default::default()
    };
    let info = StatusInfo {
        overruns: 70_000,
        rejected: 3,
        dropped_since_last: true,
    };
    for f in [
        frames::encoder(&r, 4097, 7),
        frames::laser(&r, 5, 15),
        frames::gimbal(&r, 5, 0),
        frames::status(&r, &info, 2),
    ] {
        let (name, expected) = decode(&ours, &f);
        let layout = &theirs[&f.id];
        assert_eq!(layout.name, name);
        assert_eq!(layout.decode(&f.data), expected, "{name}");
    }
}

#[test]
fn sensor_frames_decode_with_the_dbc_to_what_was_encoded() {
    let dbc = dbc();
    let r = Reading {
        sim_time_s: 12.345,
        roller_speed_m_s: 2.345,
        encoder_count: 3_000_000_123,
        laser: LaserReading {
            y_m: -1.2345e-3,
            counts: -1235,
            out_of_range: true,
        },
        gimbal_xi_rad: -0.0123,
        // On the 0.05 rad/s grid of rig.dbc version 3, beyond version 2's 327.67.
        rotor_rad_s: 901.25,
        gimbal_locked: false,
        rotor_driven: true,
        ..Default::default()
    };
    let (name, v) = decode(&dbc, &frames::encoder(&r, 4097, 7));
    assert_eq!(name, "ENCODER");
    assert_eq!(v["encoder_count"], 3_000_000_123.0);
    assert!(close(v["roller_speed"], 2.345, 1e-9));
    assert_eq!(v["tick"], 1.0, "tick modulo 4096");
    assert_eq!(v["counter"], 7.0);

    let (name, v) = decode(&dbc, &frames::laser(&r, 5, 15));
    assert_eq!(name, "LASER");
    assert!(close(v["laser_y"], -1.2345e-3, 1e-10), "{}", v["laser_y"]);
    assert_eq!(v["out_of_range"], 1.0);
    assert_eq!(v["counter"], 15.0);

    let (name, v) = decode(&dbc, &frames::gimbal(&r, 5, 0));
    assert_eq!(name, "GIMBAL");
    assert!(close(v["gimbal_xi"], -0.0123, 1e-9));
    assert!(close(v["rotor_speed"], 901.25, 1e-9));
    assert_eq!((v["gimbal_locked"], v["rotor_driven"]), (0.0, 1.0));

    let info = StatusInfo {
        overruns: 70_000,
        rejected: 3,
        dropped_since_last: true,
    };
    let (name, v) = decode(&dbc, &frames::status(&r, &info, 2));
    assert_eq!(name, "STATUS");
    assert!(close(v["sim_time"], 12.345, 1e-9));
    assert_eq!(v["overruns"], 65535.0, "saturates");
    assert_eq!(v["rejected"], 3.0);
    assert_eq!((v["laser_out_of_range"], v["can_dropped"]), (1.0, 1.0));
}

#[test]
fn command_frames_round_trip_through_the_dbc_and_the_decoder() {
    let dbc = dbc();
    let cases = [
        (
            Command::SetSpeed { speed_m_s: 3.25 },
            "SPEED_CMD",
            "speed_setpoint",
            3.25,
        ),
        (
            Command::Gimbal {
                locked: false,
                rotor: Some(Rotor::Driven {
                    rotor_rad_s: -150.5,
                }),
            },
            "GIMBAL_CMD",
            "rotor_speed",
            -150.5,
        ),
        (
            Command::Kick {
                y_m: 2e-3,
                psi_rad: -1e-3,
            },
            "KICK_CMD",
            "kick_y",
            2e-3,
        ),
        (Command::Reset, "RESET_CMD", "confirm", 165.0),
    ];
    let mut decoder = CommandDecoder::new(6.0);
    for (c, frame_name, signal, value) in cases {
        let f = command::encode(&c, 3);
        let (name, v) = decode(&dbc, &f);
        assert_eq!(name, frame_name);
        assert!(
            close(v[signal], value, 1e-9),
            "{name}.{signal} = {}",
            v[signal]
        );
        assert_eq!(decoder.decode(&f), Ok(c), "{name}");
    }
}

#[test]
fn malformed_command_frames_are_rejected_by_reason() {
    let mut d = CommandDecoder::new(6.0);
    let ok = command::encode(&Command::SetSpeed { speed_m_s: 1.0 }, 1);
    assert!(d.decode(&ok).is_ok());
    assert_eq!(
        d.decode(&ok),
        Err(Reject::StaleCounter),
        "same counter again"
    );
    let mut short = command::encode(&Command::SetSpeed { speed_m_s: 1.0 }, 2);
    short.len = 4;
    assert_eq!(d.decode(&short), Err(Reject::WrongDlc));
    let fast = command::encode(&Command::SetSpeed { speed_m_s: 7.0 }, 3);
    assert_eq!(d.decode(&fast), Err(Reject::OutOfRange));
    let mut mode3 = command::encode(
        &Command::Gimbal {
            locked: true,
            rotor: Some(Rotor::Passive),
        },
        1,
    );
    mode3.data[1] = 3;
    assert_eq!(d.decode(&mode3), Err(Reject::OutOfRange));
    let mut reset = command::encode(&Command::Reset, 1);
    reset.data[0] = 0;
    assert_eq!(d.decode(&reset), Err(Reject::OutOfRange));
    let unknown = RawFrame::classic(0x20F, &[0; 8]);
    assert_eq!(d.decode(&unknown), Err(Reject::UnknownId));
}
