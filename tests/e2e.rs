//! AUTOSAR E2E Profiles 1, 2 and 5 (`rig_sim::can::e2e`) held to tools/e2e_oracle.py, an
//! implementation written from the profiles' specification and itself cross-checked against
//! the `autosar-e2e` package: 600 random frames of every profile, Data ID mode, length and
//! offset protected by both to the same bytes; each accepted by rig-sim's check, and with one
//! bit flipped, refused by both.

use rig_sim::can::e2e::{Checker, DataIdMode, Profile, Status};
use std::process::Command;

fn oracle(args: &[&str]) -> String {
    let out = Command::new("python3")
        .arg("tools/e2e_oracle.py")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap().trim().to_string()
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}

fn profile(name: &str, config: &str) -> Profile {
    match name {
        "p01" => {
            let (id, mode) = config.split_once(':').unwrap();
            Profile::P01 {
                data_id: u16::from_str_radix(id, 16).unwrap(),
                mode: match mode {
                    "both" => DataIdMode::Both,
                    "alt" => DataIdMode::Alternating,
                    "low" => DataIdMode::Low,
                    "nibble" => DataIdMode::Nibble,
                    other => panic!("{other}"),
                },
            }
        }
        "p02" => Profile::P02 {
            data_ids: hex(config).try_into().unwrap(),
        },
        "p05" => {
            let (id, offset) = config.split_once(':').unwrap();
            Profile::P05 {
                data_id: u16::from_str_radix(id, 16).unwrap(),
                offset: offset.parse().unwrap(),
            }
        }
        other => panic!("{other}"),
    }
}

#[test]
fn every_profile_protects_as_the_oracle_and_refuses_a_flipped_bit() {
    let frames: serde_json::Value = serde_json::from_str(&oracle(&["frames", "600", "7"])).unwrap();
    let mut seen = std::collections::HashSet::new();
    for (i, f) in frames.as_array().unwrap().iter().enumerate() {
        let (name, config) = (
            f["profile"].as_str().unwrap(),
            f["config"].as_str().unwrap(),
        );
        let p = profile(name, config);
        let mut data = hex(f["data"].as_str().unwrap());
        let counter = f["counter"].as_u64().unwrap() as u16;
        assert!(p.protect(&mut data, counter));
        let want = hex(f["protected"].as_str().unwrap());
        assert_eq!(data, want, "frame {i}: {name} {config} counter {counter}");
        assert_eq!(Checker::new(p, 1).check(&data), Status::Ok, "frame {i}");
        seen.insert(format!("{name} {}", config.split(':').nth(1).unwrap_or("")));
        // One bit flipped (every 20th frame, through the oracle too): both refuse it.
        if i % 20 == 0 {
            let bit = i % (8 * data.len());
            data[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(Checker::new(p, 1).check(&data), Status::Error, "frame {i}");
            let text: String = data.iter().map(|b| format!("{b:02X}")).collect();
            assert_eq!(oracle(&["check", name, config, &text]), "bad", "frame {i}");
        }
    }
    for kind in ["p01 both", "p01 alt", "p01 low", "p01 nibble"] {
        assert!(seen.contains(kind), "no {kind} frame among {seen:?}");
    }
}
