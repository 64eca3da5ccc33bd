//! The frame encoders against `config/rig.dbc` itself: every frame the daemon sends or accepts
//! is in the DBC with DLC 8, and every signal, decoded with the DBC's own start bit, size,
//! sign and factor, gives back the value that was encoded.

use rig_sim::can::dbc::{self, FrameLayout};
use rig_sim::can::frames::{self, CommandDecoder, RawFrame, Reject, StatusInfo, command};
use rig_sim::rig::{Command, LaserReading, Reading, Rotor};
use std::collections::HashMap;

fn dbc() -> HashMap<u32, FrameLayout> {
    dbc::load(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.dbc").as_ref())
        .expect("rig.dbc parses, every signal little-endian")
}

/// Every signal of `frame`, decoded with the DBC's own start bit, size, sign and factor.
fn decode(dbc: &HashMap<u32, FrameLayout>, frame: &RawFrame) -> (String, HashMap<String, f64>) {
    let m = dbc
        .get(&u32::from(frame.id))
        .unwrap_or_else(|| panic!("0x{:03X} is not in rig.dbc", frame.id));
    assert_eq!(m.dlc, u64::from(frame.len), "{} DLC", m.name);
    (m.name.clone(), m.decode(&frame.data))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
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
        rotor_rad_s: 98.76,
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
    assert!(close(v["rotor_speed"], 98.76, 1e-9));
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
    let unknown = RawFrame {
        id: 0x20F,
        len: 8,
        data: [0; 8],
    };
    assert_eq!(d.decode(&unknown), Err(Reject::UnknownId));
}
