//! The device's timing and E2E without a bus (the SocketCAN suite's supervision.sh and
//! reaction.sh run them on vcan0): tests/data/e2e.toml checks clean and says what it protects;
//! each option mistake is named; every frame the plan sends passes tools/e2e_oracle.py (written
//! from the profiles' specification) with its counter stepping by one; received frames made by
//! the oracle get the receive status their sequence calls for; a budget naming a message the
//! mapping does not supervise, or a reaction it does not declare, is refused at start.

mod common;

use common::{RIG_SIM, instance, lockstep, output, stderr, temp};
use rig_sim::can::RawFrame;
use rig_sim::can::e2e::Status;
use rig_sim::can::plan::Held;
use rig_sim::can::plan::load::load;
use rig_sim::can::plan::quantity::Inputs;
use rig_sim::config::RigConfig;
use rig_sim::ipc::StateSample;
use rig_sim::rig::CommandLimits;
use std::path::Path;
use std::process::Command;

const CONFIG: &str = "tests/data/e2e.toml";
/// The daemon's command limits at the shipped config's top speed.
const LIMITS: CommandLimits = CommandLimits {
    max_speed_m_s: 6.0,
    max_rotor_rad_s: 300.0,
    max_kick: 0.3,
};

/// Runs tools/e2e_oracle.py's functions on `script`'s stdin lines; returns its stdout.
fn oracle(script: &str, input: &str) -> String {
    use std::io::Write;
    let mut child = Command::new("python3")
        .args([
            "-c",
            &format!("import sys\nsys.path.insert(0, 'tools')\nimport e2e_oracle\n{script}"),
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python3");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

fn plan() -> rig_sim::can::plan::CanPlan {
    let config = RigConfig::load(Path::new(CONFIG)).unwrap();
    let compiled = load(&config).unwrap();
    assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
    compiled.plan
}

#[test]
fn the_example_checks_clean_and_says_what_it_protects() {
    let out = output(RIG_SIM, &["can", "check", "--config", CONFIG]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    for want in [
        "E2E Profile 1: CRC-8 SAE J1850 in byte 0, counter 0..14 in byte 1 (low nibble), Data ID 0x0123 (both bytes)",
        "E2E Profile 5: CRC-16 CCITT-FALSE in bytes 0-1, counter 0..255 in byte 2, Data ID 0x4321",
        "E2E Profile 2: CRC-8H2F in byte 0",
        "Data ID 0x0456 (alternating); a counter step up to 2 is OK",
        "supervised: deadline 22 ms (cycle + tolerance), timeout 60 ms -> stop",
        "reaction brake: from gimbal.clamp > 0.5",
        "0 error(s), 0 warning(s)",
    ] {
        assert!(text.contains(want), "missing {want:?} in\n{text}");
    }
}

#[test]
fn option_mistakes_are_named() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let map = std::fs::read_to_string(data.join("e2e-map.toml")).unwrap();
    let cases: [(&str, &str, &str); 10] = [
        (
            "lat_disp = \"laser.y\"",
            "lat_disp = \"laser.y\"\ncrc = \"roller.speed\"",
            "[send.E2E_STATE] e2e-profile: a bound signal overlaps the E2E header (bytes 0 and 1)",
        ),
        (
            "e2e-data-id-mode = \"both\"",
            "e2e-data-id-mode = \"both\"\ne2e-max-delta = 2",
            "[send.E2E_STATE] e2e-max-delta: only for received messages",
        ),
        (
            "on-timeout = \"stop\"",
            "on-timeout = \"brake\"",
            "[receive.DRIVE_CMD] on-timeout = \"brake\": one of \"hold\", \"stop\", \"safe\"",
        ),
        (
            "on-timeout = \"stop\"",
            "on-timeout = \"stop\"\ntimeout-ms = 15",
            "timeout-ms = 15: it must be longer than the cycle (20 ms)",
        ),
        (
            "e2e-data-id = 0x4321",
            "e2e-data-id = 0x4321\ne2e-offset = 6",
            "[send.E2E_ROLLER] e2e-profile: the E2E header needs 9 bytes; the message has 8",
        ),
        (
            "e2e-data-id = 0x0123",
            "e2e-data-id = 0x0123\ne2e-data-ids = [1]",
            "e2e-data-ids: not an option of E2E Profile 1",
        ),
        (
            "stimulus = \"gimbal.clamp > 0.5\"",
            "stimulus = \"command.speed > 0.5\"",
            "[reaction.brake] stimulus \"command.speed > 0.5\": `command.speed` is not a quantity the rig sends",
        ),
        (
            "answer = \"command.speed < 2.5\"",
            "answer = \"command.clamp > 0.5\"",
            "[reaction.brake] answer \"command.clamp > 0.5\": no received message carries `command.clamp`",
        ),
        (
            "[reaction.brake]",
            "[reaction.\"brake.hard\"]",
            "[reaction.\"brake.hard\"]: a reaction's name is 1 or more letters, digits, '_' or '-' (no '.'), so `--budget reaction.NAME...` can name it",
        ),
        (
            "clamp = \"gimbal.clamp\"",
            "clamp = \"gimbal.clamp\"\ndata-id = 7",
            "[send.RIG_EVENT] data-id: only with a signal bound to checksum.*",
        ),
    ];
    for (i, (from, to, want)) in cases.iter().enumerate() {
        assert!(map.contains(from), "{from}");
        let dir = temp(&format!("dut-timing-{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(data.join("e2e.dbc"), dir.join("e2e.dbc")).unwrap();
        std::fs::write(dir.join("e2e-map.toml"), map.replacen(from, to, 1)).unwrap();
        std::fs::copy(data.join("e2e.toml"), dir.join("e2e.toml")).unwrap();
        let config = dir.join("e2e.toml");
        let out = output(
            RIG_SIM,
            &["can", "check", "--config", config.to_str().unwrap()],
        );
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), stderr(&out));
        assert!(!out.status.success(), "case {i} passed:\n{text}");
        assert!(text.contains(want), "case {i}: no {want:?} in\n{text}");
    }
}

#[test]
fn every_sent_frame_passes_the_oracle() {
    let mut plan = plan();
    let mut lines = String::new();
    for tick in 1..=400_u64 {
        let sample = StateSample {
            laser_y_m: 1e-4 * (tick as f64 * 0.01).sin(),
            roller_speed_m_s: 2.0 + 1e-3 * tick as f64,
            gimbal_xi_rad: 0.01 * (tick as f64 * 0.02).cos(),
            ..StateSample::default()
        };
        let x = Inputs::of(&sample, tick);
        for m in plan.tx.iter_mut() {
            if m.due(tick)
                && let Some(f) = m.encode(&x)
                && m.e2e.is_some()
            {
                lines.push_str(&format!("{:x} {}\n", f.id, hex(f.payload())));
            }
        }
    }
    let verdict = oracle(
        r#"
cfg = {0x300: ("p01", {"data_id": 0x0123, "mode": "both"}, 15),
       0x301: ("p05", {"data_id": 0x4321, "offset": 0}, 256),
       0x302: ("p02", {"data_ids": bytes([0x10, 0x21, 0x32, 0x43, 0x54, 0x65, 0x76, 0x87, 0x98,
                                          0xA9, 0xBA, 0xCB, 0xDC, 0xED, 0xFE, 0x0F])}, 16)}
last, count, bad = {}, {}, []
for line in sys.stdin:
    ident, data = line.split()
    ident, data = int(ident, 16), bytes.fromhex(data)
    profile, c, modulus = cfg[ident]
    n = e2e_oracle.counter_of(profile, c, data)
    if not e2e_oracle.check(profile, c, data) or (ident in last and (n - last[ident]) % modulus != 1):
        bad.append(line.strip())
    last[ident] = n
    count[ident] = count.get(ident, 0) + 1
print(sorted(count.items()), bad[:3])
"#,
        &lines,
    );
    assert_eq!(
        verdict.trim(),
        "[(768, 40), (769, 40), (770, 20)] []",
        "frames by ID and the first bad ones"
    );
}

#[test]
fn received_frames_get_the_status_their_sequence_calls_for() {
    let mut plan = plan();
    // (counter, corrupt?) in order, and the status each must get (e2e-max-delta 2).
    let sequence: [(u64, bool, Status); 9] = [
        (0, false, Status::Ok),
        (1, false, Status::Ok),
        (1, false, Status::Repeated),
        (3, false, Status::Ok),
        (4, true, Status::Error),
        (5, false, Status::Ok),
        (9, false, Status::WrongSequence),
        (10, false, Status::Ok),
        // 10 -> 0 is 5 steps (mod 15): beyond e2e-max-delta.
        (0, false, Status::WrongSequence),
    ];
    let lines: String = sequence
        .iter()
        .map(|(n, corrupt, _)| format!("{n} {}\n", u8::from(*corrupt)))
        .collect();
    let frames = oracle(
        r#"
for line in sys.stdin:
    n, corrupt = map(int, line.split())
    data = bytearray(8)
    data[2:4] = (2500 + n).to_bytes(2, "little")
    data = bytearray(e2e_oracle.protect("p01", {"data_id": 0x0456, "mode": "alt"}, n, data))
    data[5] ^= corrupt
    print(data.hex())
"#,
        &lines,
    );
    let m = plan
        .rx
        .iter_mut()
        .find(|m| m.identity.name == "DRIVE_CMD")
        .unwrap();
    let want: Vec<Status> = sequence.iter().map(|s| s.2).collect();
    let mut got = Vec::new();
    for (hex_line, _) in frames.lines().zip(&sequence) {
        let bytes: Vec<u8> = (0..8)
            .map(|i| u8::from_str_radix(&hex_line[2 * i..2 * i + 2], 16).unwrap())
            .collect();
        let f = RawFrame::classic(0x310, &bytes);
        let before = m.e2e_status;
        let _ = m.decode(&f, &LIMITS, &Held::default());
        let status = Status::ALL
            .into_iter()
            .find(|s| m.e2e_status[*s as usize] > before[*s as usize])
            .unwrap();
        got.push(status);
    }
    assert_eq!(got, want);
    assert_eq!(m.applied, 5, "only OK frames act: {:?}", m.rejected);
}

#[test]
fn budgets_on_what_the_mapping_does_not_have_are_refused_at_start() {
    for (budget, want) in [
        (
            "rx.NOPE.period.p99=1ms",
            "no supervised received message NOPE in the mapping (supervised: DRIVE_CMD)",
        ),
        (
            "reaction.lock.p99=1ms",
            "no reaction lock in the mapping (declared: brake)",
        ),
    ] {
        let inst = instance("dut-timing-budget");
        let out = lockstep(&inst, "0", "0.1", &["--config", CONFIG, "--budget", budget])
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains(want), "no {want:?} in\n{err}");
    }
}

/// `data-id` on a plain CRC-8: the checksum covers the Data ID (low byte, high byte) and then
/// the payload's other bytes, as a CRC-8 SAE J1850 written in Python from its parameters
/// computes it; a frame checksummed without the Data ID is refused.
#[test]
fn a_data_id_goes_into_the_plain_checksum() {
    use rig_sim::can::Reject;
    use rig_sim::can::plan::firmware;
    use rig_sim::can::plan::quantity::Received;
    let plan_of = |edits: &[common::Edit]| {
        let config = common::firmware_copy("dut-timing-data-id", "", edits);
        let compiled = load(&RigConfig::load(&config).unwrap()).unwrap();
        assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
        compiled.plan
    };
    let with_id = plan_of(&[common::Edit::Map(
        "crc = \"checksum.crc8-sae-j1850\"\n\n[receive.MODE_CMD]",
        "crc = \"checksum.crc8-sae-j1850\"\ndata-id = 0x1234\n\n[receive.MODE_CMD]",
    )]);
    let without = plan_of(&[]);
    let values = [(Received::Speed, 1.5)];
    let with = [(Received::Clamp, 0.0), (Received::RotorSpeed, 0.0)];
    let f = firmware::frames(&with_id, &values, &with, 3).unwrap()[0];
    let plain = firmware::frames(&without, &values, &with, 3).unwrap()[0];
    let i = with_id
        .rx
        .iter()
        .position(|m| m.identity.name == "DRIVE_CMD")
        .unwrap();
    let byte = with_id.rx[i].checksum.unwrap().byte;
    let verdict = oracle(
        r#"
def crc8(data):
    r = 0xFF
    for b in data:
        r ^= b
        for _ in range(8):
            r = ((r << 1) ^ 0x1D) & 0xFF if r & 0x80 else (r << 1) & 0xFF
    return r ^ 0xFF
data, byte = sys.stdin.read().split()
data, byte = bytes.fromhex(data), int(byte)
print(crc8(bytes([0x34, 0x12]) + data[:byte] + data[byte + 1:]) == data[byte])
"#,
        &format!("{} {byte}\n", hex(f.payload())),
    );
    assert_eq!(verdict.trim(), "True", "{}", hex(f.payload()));
    let mut plan = with_id;
    assert!(plan.rx[i].decode(&f, &LIMITS, &Held::default()).is_ok());
    assert_eq!(
        plan.rx[i].decode(&plain, &LIMITS, &Held::default()),
        Err(Reject::BadChecksum)
    );
}
