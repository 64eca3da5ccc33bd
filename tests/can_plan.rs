//! The CAN plan (a DBC and a mapping compiled): the default one sends today's frames bit for
//! bit and decides every command frame as the hand-coded decoder does; the firmware-style
//! test DBC's frames decode in python cantools to the samples they were encoded from
//! (tools/dut_check.py, which reads none of rig-sim's code); `rig-sim can check` prints the
//! plan and names every error.

mod common;

use common::{Edit, RIG_SIM, check_with, output, stderr, temp};
use rand::{Rng, SeedableRng};
use rig_sim::can::RawFrame;
use rig_sim::can::frames::{self, CommandDecoder, StatusInfo};
use rig_sim::can::plan::load::load;
use rig_sim::can::plan::quantity::Inputs;
use rig_sim::can::plan::{CanPlan, Held};
use rig_sim::config::RigConfig;
use rig_sim::ipc::StateSample;
use rig_sim::rig::{CommandLimits, LaserReading, Reading, Rig};
use std::path::Path;

fn default_plan() -> CanPlan {
    let compiled = load(&RigConfig::default()).unwrap();
    assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
    // rig.dbc version 3's rotor_speed (0.05 rad/s in 16 bits) holds 1638 rad/s, the passive
    // rotor at the top roller speed (989 rad/s at 6 m/s, n = 6, r0 = 36.4 mm): no warning.
    assert!(compiled.warnings.is_empty(), "{:?}", compiled.warnings);
    compiled.plan
}

fn random_reading(rng: &mut impl Rng) -> Reading {
    // Values inside and well outside every signal's range (clipping must match too).
    let wide = |rng: &mut dyn rand::RngCore, span: f64| (rng.random::<f64>() * 2.0 - 1.0) * span;
    Reading {
        sim_time_s: rng.random::<f64>() * 5e6,
        roller_speed_m_s: wide(rng, 80.0),
        roller_angle_rad: rng.random::<f64>() * 6.3,
        encoder_count: rng.random(),
        laser: LaserReading {
            y_m: wide(rng, 0.3),
            counts: 0,
            out_of_range: rng.random(),
        },
        gimbal_xi_rad: wide(rng, 4.0),
        rotor_rad_s: wide(rng, 400.0),
        gimbal_locked: rng.random(),
        rotor_driven: rng.random(),
        plant_fault: rng.random(),
        ..Default::default()
    }
}

/// The default DBC and mapping against the hand-coded encoders of src/can/frames.rs (which
/// tests/dbc.rs holds to rig.dbc itself): 20 000 ticks of random readings, every due frame
/// byte for byte, counters and the 12-bit tick included.
#[test]
fn the_default_mapping_sends_todays_frames_bit_for_bit() {
    let mut plan = default_plan();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let dividers = [1, 1, 10, 100];
    let mut counters = [0_u8; 4];
    let mut compared = 0;
    // Frames lost on the bus so far, and when the last STATUS frame went out.
    let (mut dropped, mut dropped_at_status) = (0_u64, 0_u64);
    for tick in 1..=20_000_u64 {
        let r = random_reading(&mut rng);
        let overruns = rng.random_range(0..100_000);
        if rng.random::<f64>() < 0.005 {
            dropped += rng.random_range(1..5);
        }
        let info = StatusInfo {
            overruns,
            rejected: rng.random_range(0..400),
            dropped_since_last: dropped > dropped_at_status,
        };
        let sample = StateSample::new(&r, tick, 0, overruns, false);
        let x = Inputs {
            sample: &sample,
            tick,
            rejected: info.rejected,
            dropped_total: dropped,
            flange_y_over_q: 0.0,
            rx_timed_out: 0,
        };
        let mut expected = Vec::new();
        for (slot, d) in dividers.iter().enumerate() {
            if tick.is_multiple_of(*d) {
                let c = counters[slot];
                counters[slot] = (c + 1) & 0xF;
                expected.push(match slot {
                    0 => frames::encoder(&r, tick, c),
                    1 => frames::laser(&r, tick, c),
                    2 => frames::gimbal(&r, tick, c),
                    _ => {
                        dropped_at_status = dropped;
                        frames::status(&r, &info, c)
                    }
                });
            }
        }
        let got: Vec<RawFrame> = plan
            .tx
            .iter_mut()
            .filter(|m| m.due(tick))
            .filter_map(|m| m.encode(&x))
            .collect();
        assert_eq!(got, expected, "tick {tick}, {r:?}");
        compared += got.len();
    }
    assert_eq!(compared, 20_000 * 2 + 2_000 + 200);
}

/// Command frames of random bytes, lengths and IDs in the command block (and repeated
/// counters): the plan accepts, rejects (for the same reason) and decodes exactly as the
/// hand-coded decoder.
#[test]
fn the_default_mapping_decides_every_command_frame_as_before() {
    let mut plan = default_plan();
    let limits = CommandLimits {
        max_speed_m_s: 6.0,
        max_rotor_rad_s: 327.67,
        max_kick: 0.32767,
    };
    let mut old = CommandDecoder::new(limits.max_speed_m_s);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let mut outcomes = std::collections::BTreeMap::<String, u32>::new();
    for _ in 0..200_000 {
        let id = 0x200 + rng.random_range(0..6);
        let mut bytes = [0_u8; 8];
        rng.fill(&mut bytes);
        // Mostly plausible frames: small speeds, modes 0-3, the reset key, few counters.
        bytes[1] &= 0x03;
        if rng.random::<f64>() < 0.5 {
            bytes[0] = 0xA5;
        }
        bytes[7] &= 0x1F;
        let len = if rng.random::<f64>() < 0.05 { 7 } else { 8 };
        let f = RawFrame::classic(id, &bytes[..len]);
        let before = old.decode(&f);
        let held = Held::default();
        let now = match plan.rx_index(f.id, f.extended) {
            Some(i) => plan.rx[i].decode(&f, &limits, &held),
            None => Err(rig_sim::can::Reject::UnknownId),
        };
        match (before, now) {
            (Ok(c), Ok(d)) => {
                let cs: Vec<_> = d.commands.iter().flatten().copied().collect();
                assert_eq!(cs, [c], "{f:?}");
                *outcomes.entry("applied".into()).or_default() += 1;
            }
            (Err(a), Err(b)) => {
                assert_eq!(a, b, "{f:?}");
                *outcomes.entry(a.name().into()).or_default() += 1;
            }
            (a, b) => panic!("{f:?}: before {a:?}, now {b:?}"),
        }
    }
    for kind in [
        "applied",
        "unknown_id",
        "wrong_dlc",
        "out_of_range",
        "stale_counter",
    ] {
        assert!(
            outcomes.get(kind).copied().unwrap_or(0) > 100,
            "{outcomes:?}"
        );
    }
}

fn firmware_config() -> RigConfig {
    RigConfig::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/firmware.toml"
    )))
    .unwrap()
}

/// The firmware DBC's frames from 30 s of the real rig (hunting at 3.2 m/s after a kick, the
/// rotor driven, the roller ramping) through the plan, written as a recording; python
/// cantools decodes every frame to its sample's values within each signal's resolution, and
/// the CRC-8 and XOR, counters and multiplexor pages are checked by tools/dut_check.py.
#[test]
fn firmware_frames_decode_in_cantools_to_their_samples() {
    let config = firmware_config();
    let compiled = load(&config).unwrap();
    assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
    let mut plan = compiled.plan;
    let model = config.model(None);
    let setup = config.gimbal.setup();
    let substeps = rig_sim::rig::build::substep_plan(&config, &model, setup, 3.2).unwrap();
    let mut rig = Rig::from_config(&config, model, setup, &substeps);
    rig.run_at(3.2);
    rig.apply(&rig_sim::rig::Command::Kick {
        y_m: 2e-3,
        psi_rad: 0.0,
    })
    .unwrap();
    let (mut log, mut csv) = (String::new(), rig_sim::ipc::csv::header() + "\n");
    for tick in 1..=30_000_u64 {
        if tick == 10_000 {
            rig.apply(&rig_sim::rig::Command::Gimbal {
                locked: false,
                rotor: Some(rig_sim::rig::Rotor::Driven {
                    rotor_rad_s: -120.0,
                }),
            })
            .unwrap();
            rig.apply(&rig_sim::rig::Command::SetSpeed { speed_m_s: 1.0 })
                .unwrap();
        }
        let r = rig.tick();
        let sample = StateSample::new(&r, tick, 0, 0, false);
        rig_sim::ipc::csv::row(&mut csv, &sample, false);
        let x = Inputs::of(&sample, tick);
        for m in plan.tx.iter_mut() {
            if m.due(tick)
                && let Some(f) = m.encode(&x)
            {
                let us = (r.sim_time_s * 1e6).round() as u64;
                rig_sim::record::candump::write_line(
                    &mut log,
                    us,
                    "vcan0",
                    rig_sim::record::candump::Direction::Sent,
                    &f,
                );
            }
        }
    }
    let (log_path, csv_path) = (temp("firmware-can.log"), temp("firmware-samples.csv"));
    std::fs::write(&log_path, log).unwrap();
    std::fs::write(&csv_path, csv).unwrap();
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
    let out = std::process::Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tools/dut_check.py"))
        .args(["--dbc", &format!("{data}firmware.dbc")])
        .args(["--map", &format!("{data}firmware-map.toml")])
        .arg("--samples")
        .arg(&csv_path)
        .arg("--log")
        .arg(&log_path)
        .output()
        .expect("python3 with cantools (the README's test command installs them)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // Every message, both multiplexor pages (MUX_STATUS alternates), checked.
    assert_eq!(v["frames"]["WHEELSET_STATE"], 30_000);
    assert_eq!(v["frames"]["TRUTH_FD"], 3_000);
    assert_eq!(v["frames"]["MUX_STATUS"], 300);
}

/// `rig-sim can check` on both DBCs: the plan (IDs, direction, cycle, DLC, scale and
/// conversion), the bus load, which equals this test's own count of worst-case frame bits.
#[test]
fn can_check_prints_the_plan_and_the_bus_load() {
    let out = output(RIG_SIM, &["can", "check"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    assert!(
        text.contains("send ENCODER 0x100  classic  DLC 8  cycle 1 ms"),
        "{text}"
    );
    assert!(text.contains("receive RESET_CMD 0x203"), "{text}");
    // 2110 frames/s of 8-byte standard frames, 135 bits each at worst (111 + 24 stuff bits).
    let load = 2110.0 * 135.0 / 500_000.0 * 100.0;
    assert!(text.contains(&format!("bus load: {load:.1} %")), "{text}");
    // The default configuration has no warning (rig.dbc version 3 holds the passive rotor
    // at the top speed).
    assert!(text.contains("0 error(s), 0 warning(s)"), "{text}");

    let out = output(
        RIG_SIM,
        &["can", "check", "--config", "tests/data/firmware.toml"],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    for line in [
        "send WHEELSET_STATE 0x18FF0100 (extended)  classic  DLC 8  cycle 1 ms",
        "send TRUTH_FD 0x18FF0102 (extended)  CAN FD  DLC 64 bytes  cycle 10 ms",
        "mm = 1000 x m",
        "km/h = 3.6 x m/s",
        "mrad = 1000 x rad",
        "CRC-8 SAE J1850 over the other bytes",
        "[page 1]",
        "warning: ROLLER.speed_kmh: too coarse",
    ] {
        assert!(text.contains(line), "missing `{line}` in\n{text}");
    }
    // Extended 8-byte frames: 160 bits; the 64-byte CAN FD frame: 57 nominal + 678 data bits.
    let classic = (1000.0 + 1000.0 + 10.0 + 10.0 + 10.0) * 160.0 / 500_000.0;
    let fd = 100.0 * (57.0 / 500_000.0 + 678.0 / 2_000_000.0);
    // KICK_FD, 12 bytes at 10 Hz: 57 nominal, 5 + 96 + 25 + 4 + 17 + 6 data bits.
    let kick = 10.0 * (57.0 / 500_000.0 + 153.0 / 2_000_000.0);
    let load = (classic + fd + kick) * 100.0;
    assert!(
        text.contains(&format!("bus load: {load:.1} %")),
        "{load}\n{text}"
    );
}

/// Each kind of bad input is refused with the file, line, message or signal named.
#[test]
fn bad_dbcs_and_mappings_are_named() {
    use Edit::{Dbc, Map};
    let cases = [
        (
            "parse",
            "",
            Dbc(" SG_ alive : 51|4@0+", " SG_ alive 51|4@0+"),
            "fw.dbc:18:12: not a valid DBC line",
        ),
        (
            "missing-signal",
            "",
            Map("laser_alarm =", "laser_alarum ="),
            "no signal laser_alarum in message WHEELSET_STATE",
        ),
        (
            "missing-message",
            "",
            Map("[send.ROLLER]", "[send.ROLLERS]"),
            "no message ROLLERS",
        ),
        (
            "unit",
            "",
            Map(
                "kick_psi = { quantity = \"command.kick-psi\", factor = 1000 }",
                "kick_psi = \"command.kick-psi\"",
            ),
            "KICK_FD.kick_psi: unit \"mrad\" is not one rig-sim knows",
        ),
        (
            "wrong-unit",
            "",
            Dbc("\"km/h\" FW", "\"rpm\" FW"),
            "ROLLER.speed_kmh: unit \"rpm\" measures another thing",
        ),
        (
            "cycle-0",
            "",
            Map("[send.ROLLER]", "[send.ROLLER]\ncycle-ms = 0"),
            "cycle-ms = 0: expected a time in ms greater than 0 and at most 3600000 (an hour)",
        ),
        (
            "cycle-huge-sent",
            "",
            Map("[send.ROLLER]", "[send.ROLLER]\ncycle-ms = 1e30"),
            "[send.ROLLER] cycle-ms = 1e30: expected a time in ms greater than 0 and at most 3600000",
        ),
        (
            "cycle-huge-received",
            "",
            Map(
                "[receive.DRIVE_CMD]",
                "[receive.DRIVE_CMD]\ncycle-ms = 1e30",
            ),
            "[receive.DRIVE_CMD] cycle-ms = 1e30: expected a time in ms greater than 0 and at most 3600000",
        ),
        (
            "default-timeout-beyond-cap",
            "",
            Map("[receive.DRIVE_CMD]", "[receive.DRIVE_CMD]\ncycle-ms = 2e6"),
            "the default of 3 cycles, 6e6 ms, is beyond 3600000 ms",
        ),
        (
            "tolerance-past-timeout",
            "",
            Map(
                "[receive.DRIVE_CMD]",
                "[receive.DRIVE_CMD]\ncycle-ms = 10\ntimeout-ms = 30\ntolerance-ms = 100",
            ),
            "tolerance-ms = 100: a frame is a deadline miss once later than cycle + tolerance = 110 ms",
        ),
        (
            "overlap",
            "",
            Dbc("SG_ laser_alarm : 39|1@0+", "SG_ laser_alarm : 30|1@0+"),
            "signals yaw_angle and laser_alarm of WHEELSET_STATE overlap",
        ),
        (
            "twice",
            "",
            Map(
                "rotor_mode = \"command.rotor-mode\"",
                "rotor_mode = \"command.clamp\"",
            ),
            "`command.clamp` is bound twice (also DRIVE_CMD.clamp)",
        ),
        (
            "load",
            "bitrate = 125000",
            Edit::None,
            "bus load 268.3 % at 125000 bit/s: more than the bus carries",
        ),
        (
            "direction",
            "",
            Map(
                "speed_set = \"command.speed\"",
                "speed_set = \"roller.speed\"",
            ),
            "`roller.speed` is sent, not received",
        ),
    ];
    for (name, can, edit, expected) in cases {
        let (code, text) = check_with(name, can, edit);
        assert_ne!(code, 0, "{name}: {text}");
        assert!(
            text.contains(expected),
            "{name}: expected `{expected}` in\n{text}"
        );
    }
    // The daemon refuses the same mapping at start, naming the error.
    let dir = temp("twice");
    let out = output(
        RIG_SIM,
        &[
            "run",
            "--config",
            dir.join("rig.toml").to_str().unwrap(),
            "--clock",
            "virtual",
            "--time-scale",
            "0",
            "--duration",
            "0.1",
            "--no-can",
            "--instance",
            &common::instance("refused"),
            "--report-json",
            dir.join("refused.json").to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(1));
    let text = stderr(&out);
    assert!(text.contains("`command.clamp` is bound twice"), "{text}");
    // The cause on its own: no all-zero report table before or after it (no tick ran); the
    // JSON report is still written, its exit one line without a trailing colon.
    assert!(
        text.contains("rig-sim: error: the CAN mapping has 1 error(s)"),
        "{text}"
    );
    assert!(!text.contains("rig-sim report:"), "{text}");
    let r = common::report(&dir.join("refused.json"));
    let exit = r["exit"].as_str().unwrap();
    assert!(
        exit.starts_with("error: the CAN mapping has 1 error(s)")
            && !exit.ends_with(':')
            && !exit.contains('\n'),
        "{exit}"
    );
}

/// A small DBC of its own: an on-change message (sent when its payload changes, counter aside,
/// at most every 2 ms), a mode signal with a value table, and a start value for an unbound
/// signal.
#[test]
fn on_change_messages_value_tables_and_start_values() {
    use rig_sim::can::plan::compile::compile;
    use rig_sim::can::plan::load::parse_dbc;
    use rig_sim::can::plan::mapping::Mapping;
    let dbc = parse_dbc(
        r#"VERSION ""
NS_ :
BS_:
BU_: A B
BO_ 16 CHG: 2 A
 SG_ mode : 0|2@1+ (1,0) [0|3] "" B
 SG_ spare : 2|6@1+ (1,0) [0|63] "" B
 SG_ cnt : 8|4@1+ (1,0) [0|15] "" B
BA_DEF_ SG_ "GenSigStartValue" INT 0 100;
BA_ "GenSigStartValue" SG_ 16 spare 42;
VAL_ 16 mode 1 "Passive" 2 "Driven" ;
"#,
        "small.dbc",
    )
    .unwrap();
    let mapping = Mapping::parse(
        "[send.CHG]\ncycle-ms = \"on-change\"\nmin-gap-ms = 2\nmode = \"rotor.driven\"\ncnt = \"counter\"\n",
        "small.toml",
    )
    .unwrap();
    let ctx = common::small_context();
    let c = compile(&dbc, "small.dbc", &mapping, &ctx);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    assert!(
        c.warnings
            .iter()
            .any(|w| w.contains("CHG.spare: not bound")),
        "{:?}",
        c.warnings
    );
    let mut plan = c.plan;
    let mut sent = Vec::new();
    for tick in 1..=12_u64 {
        let r = Reading {
            // Driven at tick 5 only: passive again at 6 is too soon (2 ms gap), sent at 7.
            rotor_driven: tick == 5,
            ..Default::default()
        };
        let sample = StateSample::new(&r, tick, 0, 0, false);
        let x = Inputs::of(&sample, tick);
        let m = &mut plan.tx[0];
        if m.due(tick)
            && let Some(f) = m.encode(&x)
        {
            sent.push((tick, f.data[0] & 3, f.data[0] >> 2, f.data[1]));
        }
    }
    // (tick, mode raw from the value table, the start value 42, the counter)
    assert_eq!(sent, [(1, 1, 42, 0), (5, 2, 42, 1), (7, 1, 42, 2)]);
}

/// rig.dbc version 2, kept for DAQ software written against it, still compiles with the
/// default mapping; its GIMBAL rotor speed is the one warning (it saturates at 327.67 rad/s).
#[test]
fn the_version_2_dbc_is_kept() {
    let dir = temp("rig-v2");
    std::fs::create_dir_all(&dir).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    std::fs::write(
        dir.join("rig.toml"),
        format!(
            "[can]\ndbc = \"{}\"\nmap = \"{}\"\n",
            root.join("rig-v2.dbc").display(),
            root.join("rig-map.toml").display()
        ),
    )
    .unwrap();
    let out = output(
        RIG_SIM,
        &[
            "can",
            "check",
            "--config",
            dir.join("rig.toml").to_str().unwrap(),
        ],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", stderr(&out));
    assert!(text.contains("DBC: "), "{text}");
    assert!(
        text.contains("warning: GIMBAL.rotor_speed: too narrow: it holds -327.68..327.67"),
        "{text}"
    );
    assert!(text.contains("0 error(s), 1 warning(s)"), "{text}");
}
