//! The signal codec (src/can/signal.rs) against python cantools on a firmware team's style of
//! DBC (tests/data/firmware.dbc: Motorola signals, extended IDs, a 64-byte CAN FD message,
//! float and double signals, a multiplexed message, units in mm, deg, km/h, rpm). For every
//! vector of tools/dbc_vectors.py: rig-sim decodes cantools' bytes to cantools' values (within
//! the float's precision) and encodes those values to exactly cantools' bytes.

use can_dbc::Dbc;
use rig_sim::can::signal::SignalCodec;
use std::collections::HashMap;
use std::process::Command;

const DBC: &str = "tests/data/firmware.dbc";

#[test]
fn decodes_and_encodes_what_cantools_does() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/firmware.dbc"
    ))
    .unwrap();
    let dbc = Dbc::try_from(text.as_str()).expect("can-dbc parses the firmware DBC");
    let out = Command::new("python3")
        .args(["tools/dbc_vectors.py", DBC, "--count", "300", "--seed", "5"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 with cantools (the README's test command installs it)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let messages: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(messages.len(), 7);
    let mut checked = 0;
    for m in &messages {
        let name = m["name"].as_str().unwrap();
        let message = dbc.messages.iter().find(|x| x.name == name).unwrap();
        assert_eq!(
            u64::from(message.id.raw()),
            m["frame_id"].as_u64().unwrap() | 0x8000_0000
        );
        let length = m["length"].as_u64().unwrap() as usize;
        assert_eq!(message.size as usize, length);
        let codecs: HashMap<&str, SignalCodec> = message
            .signals
            .iter()
            .map(|s| {
                let extended = dbc
                    .signal_extended_value_type_list
                    .iter()
                    .find(|e| e.message_id == message.id && e.signal_name == s.name)
                    .map(|e| e.signal_extended_value_type);
                (
                    s.name.as_str(),
                    SignalCodec::compile(s, extended, length).unwrap(),
                )
            })
            .collect();
        for v in m["vectors"].as_array().unwrap() {
            let data: Vec<u8> = (0..length)
                .map(|i| {
                    u8::from_str_radix(&v["data"].as_str().unwrap()[2 * i..2 * i + 2], 16).unwrap()
                })
                .collect();
            let mut encoded = vec![0u8; length];
            for (signal, want) in v["decoded"].as_object().unwrap() {
                let want = want.as_f64().unwrap();
                let c = &codecs[signal.as_str()];
                let got = c.decode(&data);
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                    "{name}.{signal}: rig-sim {got}, cantools {want}"
                );
                assert!(
                    !c.encode(&mut encoded, want),
                    "{name}.{signal} = {want} clipped"
                );
                checked += 1;
            }
            assert_eq!(
                encoded, data,
                "{name}: rig-sim's bytes differ from cantools'"
            );
        }
    }
    assert!(checked > 4000, "{checked} values");
}
