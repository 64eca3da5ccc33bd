//! CAN work without a bus (docs/dbc.md, "Without a bus"): `rig-probe can --log` decodes a
//! candump log, `rig-probe send --dry-run` prints the frames it would send in cansend's form,
//! `rig-sim replay --to` writes its schedule; each held to python cantools or to arithmetic
//! done here, none needing a CAN interface.

mod common;

use common::{RIG_PROBE, RIG_SIM, output, stderr, temp};
use std::collections::HashMap;
use std::process::Command;

fn python(script: &str, args: &[&str]) -> String {
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 with cantools");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A candump log of random frames of every message of config/rig.dbc, by cantools, 1 ms
/// apart, and cantools' decoding of each as `index,message,signal,value` lines.
const LOG_SCRIPT: &str = r#"
import cantools, random, sys
db = cantools.database.load_file("config/rig.dbc")
rng = random.Random(4)
log, dec = [], []
for i in range(300):
    m = rng.choice(db.messages)
    values = {}
    for s in m.signals:
        lo = s.minimum if s.minimum is not None else 0
        hi = s.maximum if s.maximum is not None else 0
        raw_lo = round((lo - s.offset) / s.scale); raw_hi = round((hi - s.offset) / s.scale)
        values[s.name] = rng.randint(min(raw_lo, raw_hi), max(raw_lo, raw_hi))
    data = m.encode(values, scaling=False, strict=False)
    t = 1700000000.0 + i * 0.001
    log.append(f"({t:.6f}) vcan0 {m.frame_id:03X}#{data.hex().upper()}")
    for k, v in m.decode(data, decode_choices=False).items():
        dec.append(f"{i},{m.name},{k},{float(v)!r}")
open(sys.argv[1], "w").write("\n".join(log) + "\n")
print("\n".join(dec))
"#;

#[test]
fn rig_probe_decodes_a_candump_log_as_cantools_does() {
    let log = temp("offline.log");
    let want = python(LOG_SCRIPT, &[log.to_str().unwrap()]);
    let out = output(
        RIG_PROBE,
        &["can", "--log", log.to_str().unwrap(), "--csv", "-"],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("300 frames on"), "{}", stderr(&out));
    // rig-probe's rows: time_s,id,frame,signal,value; the time says which frame (1 ms apart).
    let mut got: HashMap<(usize, String, String), f64> = HashMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let i = (f[0].parse::<f64>().unwrap() * 1e3).round() as usize;
        got.insert((i, f[2].into(), f[3].into()), f[4].parse().unwrap());
    }
    let mut checked = 0;
    for line in want.lines() {
        let f: Vec<&str> = line.split(',').collect();
        let key = (f[0].parse().unwrap(), f[1].to_string(), f[2].to_string());
        let w: f64 = f[3].parse().unwrap();
        let g = got
            .get(&key)
            .unwrap_or_else(|| panic!("{key:?} not decoded"));
        assert!(
            (g - w).abs() <= 1e-9 * w.abs().max(1.0),
            "{key:?}: {g} vs {w}"
        );
        checked += 1;
    }
    assert_eq!(checked, got.len());
    assert!(checked > 600, "{checked}");
}

#[test]
fn send_dry_run_prints_the_frames_it_would_send() {
    // No interface exists here: nothing is opened.
    let out = output(
        RIG_PROBE,
        &[
            "send",
            "--can",
            "vcan-none",
            "--dry-run",
            "--counter",
            "5",
            "speed",
            "1.5",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let (id, data) = line.split_once('#').unwrap();
    let decoded = python(
        "import cantools,sys; db=cantools.database.load_file('config/rig.dbc'); \
         m=db.get_message_by_frame_id(int(sys.argv[1],16)); \
         print(m.name, m.decode(bytes.fromhex(sys.argv[2]), decode_choices=False))",
        &[id, data],
    );
    assert!(decoded.starts_with("SPEED_CMD "), "{decoded}");
    assert!(decoded.contains("'speed_setpoint': 1.5"), "{decoded}");
    assert!(decoded.contains("'counter': 5"), "{decoded}");
    // The firmware DBC: an extended ID, its CRC-8 over the other bytes and its 4-bit counter.
    let out = output(
        RIG_PROBE,
        &[
            "send",
            "--can",
            "vcan-none",
            "--dry-run",
            "--config",
            "tests/data/firmware.toml",
            "--counter",
            "9",
            "--with",
            "command.clamp=1",
            "speed",
            "0.5",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let (id, data) = line.split_once('#').unwrap();
    assert_eq!(id, "18FF0104");
    let decoded = python(
        "import cantools,sys\n\
         def crc(d):\n c=0xFF\n for b in d:\n  c^=b\n  for _ in range(8): c=((c<<1)^0x1D)&0xFF if c&0x80 else (c<<1)&0xFF\n return c^0xFF\n\
         db=cantools.database.load_file('tests/data/firmware.dbc'); m=db.get_message_by_name('DRIVE_CMD'); d=bytes.fromhex(sys.argv[1])\n\
         v=m.decode(d, decode_choices=False); print(round(v['speed_set'],6), v['clamp'], v['alive'], crc(d[:7])==d[7])",
        &[data],
    );
    assert_eq!(decoded.trim(), "1.8 1 9 True", "{line}");
    // Over iceoryx2: the message's fields, no daemon needed.
    let out = output(
        RIG_PROBE,
        &[
            "send",
            "--instance",
            "nobody-dry",
            "--dry-run",
            "kick",
            "0.001",
            "0.002",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "rig-sim/nobody-dry/command kind=5 a=0.001 b=0.002"
    );
}

#[test]
fn replay_writes_its_schedule_without_a_bus() {
    let log = temp("replay-in.log");
    std::fs::write(
        &log,
        "(1700000000.000000) vcan0 200#0102 T\n\
         (1700000000.000400) vcan0 201#03 R\n\
         (1700000000.001000) vcan0 18FF0104#0A0B T\n\
         (1700000000.003000) vcan0 202##0AABB T\n",
    )
    .unwrap();
    let out = output(
        RIG_SIM,
        &[
            "replay",
            log.to_str().unwrap(),
            "--to",
            "-",
            "--time-scale",
            "2",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("nothing sent"), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    // The sent frames (not the received one), spacing halved: 0, 0.5 ms, 1.5 ms.
    assert_eq!(
        text.lines().collect::<Vec<_>>(),
        [
            "(0000000000.000000) replay 200#0102 T",
            "(0000000000.000500) replay 18FF0104#0A0B T",
            "(0000000000.001500) replay 202##0AABB T",
        ]
    );
    // Neither --can nor --to: a bad command line.
    let out = output(RIG_SIM, &["replay", log.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}
