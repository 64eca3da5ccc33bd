//! The DBC corner cases the plan refuses or honours (docs/dbc.md, "What is refused"), each
//! through `rig-sim can check` or the compiled plan, with python cantools as the oracle of
//! what the DBC means: enum attributes resolved through their definition, IDs the parser
//! would truncate, two messages on one ID, the range check at its boundary, extended
//! multiplexing, a bound multiplexor switch, IEEE start values, 64-bit integers, and received
//! frames encoded by cantools rather than by the plan that decodes them.

mod common;

use common::{Edit, check_edits, firmware_copy};
use rig_sim::can::RawFrame;
use rig_sim::can::frame::MAX_DATA;
use rig_sim::can::plan::load::load;
use rig_sim::can::plan::quantity::Inputs;
use rig_sim::can::plan::{CanPlan, Held};
use rig_sim::can::signal::SignalCodec;
use rig_sim::config::RigConfig;
use rig_sim::ipc::StateSample;
use rig_sim::rig::{Command, CommandLimits, Reading, Rotor};
use std::process::Command as Process;

fn python(args: &[&str]) -> serde_json::Value {
    let out = Process::new("python3")
        .arg("tests/pyhelpers/cantools_frames.py")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 with cantools (the README's test command installs it)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn plan_of(config: &std::path::Path) -> CanPlan {
    let c = load(&RigConfig::load(config).unwrap()).unwrap();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    c.plan
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02x}")).collect()
}

fn frame(id: u32, fd: bool, hex: &str) -> RawFrame {
    let bytes: Vec<u8> = (0..hex.len() / 2)
        .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    let mut data = [0u8; MAX_DATA];
    data[..bytes.len()].copy_from_slice(&bytes);
    RawFrame {
        id,
        extended: true,
        fd,
        len: bytes.len() as u8,
        data,
    }
}

const FOUR_FORMATS: &str = r#"BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","StandardCAN_FD","ExtendedCAN_FD";"#;
const CANDB_FORMATS: &str = r#"BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";"#;

/// `VFrameFormat` through the DBC's own ENUM: with a four-value list, index 3 is
/// ExtendedCAN_FD, so the 64-byte message is FD (not refused as a classic length) and an
/// 8-byte message set to it is FD too, as cantools reads the same file.
#[test]
fn frame_formats_resolve_through_the_dbcs_enum() {
    use Edit::Dbc;
    let edits = [
        Dbc(CANDB_FORMATS, FOUR_FORMATS),
        Dbc(
            r#"BA_ "VFrameFormat" BO_ 2566848770 15;"#,
            r#"BA_ "VFrameFormat" BO_ 2566848770 3;"#,
        ),
        Dbc(
            r#"BA_ "VFrameFormat" BO_ 2566848774 15;"#,
            "BA_ \"VFrameFormat\" BO_ 2566848774 3;\nBA_ \"VFrameFormat\" BO_ 2566848772 3;",
        ),
    ];
    let (code, text) = check_edits("enum4", "", &edits);
    assert_eq!(code, 0, "{text}");
    // IEEE signals are marked as such in the plan.
    assert!(text.contains("0|32@1- float32"), "{text}");
    assert!(text.contains("32|64@1- float64"), "{text}");
    let dbc = common::temp("enum4").join("fw.dbc");
    let out = Process::new("python3")
        .args([
            "-c",
            "import cantools,sys,json; db=cantools.database.load_file(sys.argv[1]); \
             print(json.dumps({m.name: m.is_fd for m in db.messages}))",
            dbc.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fd: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(fd["TRUTH_FD"], true);
    assert_eq!(fd["DRIVE_CMD"], true);
    assert_eq!(fd["ROLLER"], false);
    for (name, is_fd) in fd.as_object().unwrap() {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().nth(1) == Some(name.as_str()))
            .unwrap_or_else(|| panic!("{name} not in\n{text}"));
        let kind = if is_fd.as_bool().unwrap() {
            "CAN FD"
        } else {
            "classic"
        };
        assert!(line.contains(kind), "{name}: cantools says {kind}: {line}");
    }
    // An index the ENUM does not have, and an index with no ENUM to resolve it.
    let (code, text) = check_edits(
        "enum-range",
        "",
        &[
            Dbc(CANDB_FORMATS, FOUR_FORMATS),
            Dbc(
                r#"BA_ "VFrameFormat" BO_ 2566848770 15;"#,
                r#"BA_ "VFrameFormat" BO_ 2566848770 7;"#,
            ),
        ],
    );
    assert_ne!(code, 0, "{text}");
    assert!(
        text.contains("[send.TRUTH_FD]: VFrameFormat = 7: its ENUM has 4 values"),
        "{text}"
    );
    let (code, text) = check_edits(
        "enum-none",
        "",
        &[
            Dbc(CANDB_FORMATS, ""),
            Dbc(r#"BA_DEF_DEF_ "VFrameFormat" "ExtendedCAN";"#, ""),
        ],
    );
    assert_ne!(code, 0, "{text}");
    assert!(
        text.contains("VFrameFormat = 15, but the DBC defines no ENUM for it"),
        "{text}"
    );
}

/// IDs the parser would truncate or that no CAN frame carries, refused with the message and
/// the line named; two mapped messages on one ID refused.
#[test]
fn bad_and_duplicate_ids_are_refused() {
    use Edit::Dbc;
    let cases: [(&str, &[Edit], &str); 5] = [
        (
            "std-above-7ff",
            &[Dbc("BO_ 2566848772 DRIVE_CMD", "BO_ 2048 DRIVE_CMD")],
            "[receive.DRIVE_CMD]: ID 2048 (0x800) is above 0x7FF",
        ),
        (
            "29-bit-no-flag",
            &[Dbc("BO_ 2566848772 DRIVE_CMD", "BO_ 419365124 DRIVE_CMD")],
            "fw.dbc:39: BO_ 419365124 DRIVE_CMD: ID 0x18FF0104 is above 0x7FF, the largest standard ID; a 29-bit ID carries the extended flag, bit 31 (2566848772)",
        ),
        (
            // The parser also takes a name run into its colon and size.
            "29-bit-no-space",
            &[Dbc(
                "BO_ 2566848772 DRIVE_CMD: 8 FW",
                "BO_ 419365124 DRIVE_CMD:8 FW",
            )],
            "fw.dbc:39: BO_ 419365124 DRIVE_CMD: ID 0x18FF0104 is above 0x7FF",
        ),
        (
            "extended-30-bit",
            &[Dbc("BO_ 2566848772 DRIVE_CMD", "BO_ 3221225471 DRIVE_CMD")],
            "BO_ 3221225471 DRIVE_CMD: extended ID 0x3FFFFFFF is wider than 29 bits",
        ),
        (
            "duplicate",
            &[
                Dbc("BO_ 2566848774 KICK_FD", "BO_ 2566848772 KICK_FD"),
                Dbc(
                    r#"BA_ "VFrameFormat" BO_ 2566848774 15;"#,
                    r#"BA_ "VFrameFormat" BO_ 2566848772 15;"#,
                ),
            ],
            "[receive.KICK_FD]: ID 0x18FF0104 (extended) is also [receive.DRIVE_CMD]'s",
        ),
    ];
    for (name, edits, expected) in cases {
        let (code, text) = check_edits(name, "", edits);
        assert_ne!(code, 0, "{name}: {text}");
        assert!(
            text.contains(expected),
            "{name}: expected `{expected}` in\n{text}"
        );
    }
    // CANdb++'s placeholder message for unplaced signals has an out-of-range ID on purpose:
    // no warning.
    let (code, text) = check_edits(
        "independent",
        "",
        &[Dbc(
            "CM_ BO_ 2566848770",
            "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n\nCM_ BO_ 2566848770",
        )],
    );
    assert_eq!(code, 0, "{text}");
    assert!(!text.contains("VECTOR__INDEPENDENT_SIG_MSG"), "{text}");
}

/// Multiplexing rig-sim cannot map is refused by name; an SG_MUL_VAL_ that only restates the
/// plain pages is accepted. A bound multiplexor switch is refused.
#[test]
fn extended_multiplexing_and_a_bound_switch_are_refused() {
    use Edit::{Dbc, Map};
    let tail = "SIG_VALTYPE_ 2566848770 psi_true : 2;";
    let cases: [(&str, &[Edit], &str); 3] = [
        (
            "mul-val-range",
            &[Dbc(
                tail,
                "SIG_VALTYPE_ 2566848770 psi_true : 2;\nSG_MUL_VAL_ 2566848773 reset_key page 1-3;",
            )],
            "[receive.MODE_CMD]: SG_MUL_VAL_ reset_key page 1-3: extended multiplexing",
        ),
        (
            "nested",
            &[Dbc(" SG_ reset_key m1 :", " SG_ reset_key m1M :")],
            "[receive.MODE_CMD]: reset_key is a nested multiplexor switch",
        ),
        (
            "bound-switch",
            &[Map(
                "seq = \"counter\"",
                "seq = \"counter\"\npage = \"counter\"",
            )],
            "MODE_CMD.page: page is the message's multiplexor switch",
        ),
    ];
    for (name, edits, expected) in cases {
        let (code, text) = check_edits(name, "", edits);
        assert_ne!(code, 0, "{name}: {text}");
        assert!(
            text.contains(expected),
            "{name}: expected `{expected}` in\n{text}"
        );
    }
    let (code, text) = check_edits(
        "mul-val-plain",
        "",
        &[Dbc(
            tail,
            "SIG_VALTYPE_ 2566848770 psi_true : 2;\nSG_MUL_VAL_ 2566848773 reset_key page 1-1;\nSG_MUL_VAL_ 2566848773 rotor_mode page 0-0;",
        )],
    );
    assert_eq!(code, 0, "{text}");
}

/// A received signal at the top of its range is in range: raw 3 at factor 0.1 decodes to
/// 0.30000000000000004 mrad, and [-0.3|0.3] holds it (the sender's raw integer is 3); raw 4
/// is out. Frames encoded by cantools.
#[test]
fn the_range_check_holds_at_the_boundary() {
    use Edit::Dbc;
    let config = firmware_copy(
        "boundary",
        "",
        &[Dbc(
            r#"SG_ kick_psi : 32|32@1- (0.001,0) [-300|300] "mrad" RIG"#,
            r#"SG_ kick_psi : 32|32@1- (0.1,0) [-0.3|0.3] "mrad" RIG"#,
        )],
    );
    let mut plan = plan_of(&config);
    let dbc = config.parent().unwrap().join("fw.dbc");
    let limits = CommandLimits {
        max_speed_m_s: 6.0,
        max_rotor_rad_s: 1000.0,
        max_kick: 0.01,
    };
    for (raw, alive, accepted) in [(3, 1, true), (-3, 2, true), (4, 3, false)] {
        let script = format!(
            "import cantools,sys; from rigsim.can import crc8_sae_j1850 as c; \
             m=cantools.database.load_file(sys.argv[1]).get_message_by_name('KICK_FD'); \
             d=bytearray(m.encode({{'kick_y_um':0,'kick_psi':{raw},'alive':{alive},'crc':0}}, scaling=False, strict=False)); \
             d[11]=c(bytes(d[:11])); print(d.hex())"
        );
        let out = Process::new("python3")
            .args(["-c", &script, dbc.to_str().unwrap()])
            .env(
                "PYTHONPATH",
                concat!(env!("CARGO_MANIFEST_DIR"), "/clients/python"),
            )
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let f = frame(
            0x18FF_0106,
            true,
            String::from_utf8_lossy(&out.stdout).trim(),
        );
        let i = plan.rx_index(f.id, true).unwrap();
        let got = plan.rx[i].decode(&f, &limits, &Held::default());
        assert_eq!(got.is_ok(), accepted, "raw {raw}: {got:?}");
        if let Ok(d) = got {
            let Some(Command::Kick { psi_rad, .. }) = d.commands[2] else {
                panic!("{d:?}")
            };
            assert!((psi_rad - raw as f64 * 1e-4).abs() < 1e-15, "{psi_rad}");
        }
    }
}

/// Start values go out as the DBC means them: an IEEE signal's GenSigStartValue is the float
/// itself (1.5 in the bytes, as IEEE 754 single), an integer one that its raw type cannot hold
/// is refused.
#[test]
fn start_values_are_encoded_through_the_codec() {
    use Edit::{Dbc, Map};
    let attrs = "BA_DEF_DEF_ \"GenMsgCycleTime\" 100;";
    let config = firmware_copy(
        "start-float",
        "",
        &[
            Dbc(
                attrs,
                "BA_DEF_DEF_ \"GenMsgCycleTime\" 100;\nBA_DEF_ SG_ \"GenSigStartValue\" FLOAT -1e9 1e9;\nBA_ \"GenSigStartValue\" SG_ 2566848770 y_true 1.5;",
            ),
            Map("y_true = \"true.y\"                # IEEE float\n", ""),
        ],
    );
    let plan = plan_of(&config);
    let truth = plan
        .tx
        .iter()
        .find(|m| m.identity.name == "TRUTH_FD")
        .unwrap();
    let bytes: [u8; 4] = truth.template[..4].try_into().unwrap();
    assert_eq!(f32::from_le_bytes(bytes), 1.5);
    let (code, text) = check_edits(
        "start-range",
        "",
        &[Dbc(
            attrs,
            "BA_DEF_DEF_ \"GenMsgCycleTime\" 100;\nBA_DEF_ SG_ \"GenSigStartValue\" INT -100000 100000;\nBA_ \"GenSigStartValue\" SG_ 2566848769 speed_kmh -5;",
        )],
    );
    assert_ne!(code, 0, "{text}");
    assert!(
        text.contains("ROLLER.speed_kmh: GenSigStartValue -5 does not fit the signal's unsigned raw integer (0 to 65535)"),
        "{text}"
    );
}

/// 64-bit integers never pass through f64: cantools' random 64-bit vectors decode and
/// re-encode exactly, and a tick beyond 2^53 bound to a 64-bit signal reaches cantools whole.
#[test]
fn sixty_four_bit_integers_arrive_whole() {
    let wide = can_dbc::Dbc::try_from(
        "VERSION \"\"\nNS_ :\nBS_:\nBU_: A\nBO_ 2147483905 WIDE: 16 A\n SG_ u : 0|64@1+ (1,0) [0|0] \"\" A\n SG_ s : 71|64@0- (1,0) [0|0] \"\" A\n",
    )
    .unwrap();
    let codec = |name: &str| {
        let s = wide.messages[0]
            .signals
            .iter()
            .find(|s| s.name == name)
            .unwrap();
        SignalCodec::compile(s, None, 16).unwrap()
    };
    let (u, s) = (codec("u"), codec("s"));
    let vectors = python(&["int64", "200", "7"]);
    for v in vectors.as_array().unwrap() {
        let want_u: u64 = v["u"].as_str().unwrap().parse().unwrap();
        let want_s: i64 = v["s"].as_str().unwrap().parse().unwrap();
        let data = frame(0x101, false, v["data"].as_str().unwrap()).data;
        assert_eq!(u.decode_integer(&data[..16]), Some(i128::from(want_u)));
        assert_eq!(s.decode_integer(&data[..16]), Some(i128::from(want_s)));
        let mut back = [0u8; 16];
        assert!(!u.encode_integer(&mut back, want_u, false));
        assert!(!s.encode_integer(&mut back, want_s as u64, true));
        assert_eq!(hex(&back), v["data"].as_str().unwrap());
    }
    // Through the plan: sim.tick and status.overruns in 64-bit signals of TRUTH_FD.
    let config = firmware_copy(
        "tick64",
        "",
        &[
            Edit::Dbc(
                " SG_ omega_rpm : 400|16@1- (0.5,0) [-16384|16383.5] \"rpm\" FW",
                " SG_ omega_rpm : 400|16@1- (0.5,0) [-16384|16383.5] \"rpm\" FW\n SG_ tick64 : 416|64@1+ (1,0) [0|0] \"\" FW\n SG_ over64 : 480|32@1+ (1,0) [0|4294967295] \"\" FW",
            ),
            Edit::Map(
                "omega_rpm = \"rotor.speed\"",
                "omega_rpm = \"rotor.speed\"\ntick64 = \"sim.tick\"\nover64 = \"status.overruns\"",
            ),
        ],
    );
    let mut plan = plan_of(&config);
    let dbc = config.parent().unwrap().join("fw.dbc");
    let tick: u64 = (1 << 60) + 12_345 * 10;
    let sample = StateSample::new(&Reading::default(), tick, 0, (1 << 40) + 1, false);
    let x = Inputs::of(&sample, tick);
    let truth = plan
        .tx
        .iter_mut()
        .find(|m| m.identity.name == "TRUTH_FD")
        .unwrap();
    let f = truth.encode(&x).unwrap();
    let decoded = python(&[
        "decode",
        dbc.to_str().unwrap(),
        "TRUTH_FD",
        &hex(f.payload()),
    ]);
    assert_eq!(decoded["raw"]["tick64"], tick.to_string());
    // 2^40 + 1 is beyond the 32-bit signal: clipped to its top, not wrapped.
    assert_eq!(decoded["raw"]["over64"], u32::MAX.to_string());
    assert_eq!(truth.clipped, 1);
}

/// Received frames encoded by cantools (values, rolling counters, CRC-8 and XOR from the
/// published algorithms), decoded by the plan: every command equals cantools' values in SI.
#[test]
fn cantools_encoded_commands_decode_to_their_values() {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/firmware.toml");
    let mut plan = plan_of(std::path::Path::new(config));
    let limits = CommandLimits {
        max_speed_m_s: 6.0,
        max_rotor_rad_s: 1000.0,
        max_kick: 0.05,
    };
    let held = Held {
        locked: false,
        driven: true,
        rotor_rad_s: 0.0,
    };
    let frames = python(&["commands", "tests/data/firmware.dbc", "600", "3"]);
    let rpm = std::f64::consts::TAU / 60.0;
    let mut seen = [0_u32; 4];
    for v in frames.as_array().unwrap() {
        let name = v["name"].as_str().unwrap();
        let f = frame(
            v["id"].as_u64().unwrap() as u32,
            v["fd"].as_bool().unwrap(),
            v["data"].as_str().unwrap(),
        );
        let i = plan.rx_index(f.id, true).expect(name);
        let d = plan.rx[i]
            .decode(&f, &limits, &held)
            .unwrap_or_else(|e| panic!("{name} {}: {e:?}", v["data"]));
        let val = |k: &str| v["values"][k].as_f64().unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        match name {
            "DRIVE_CMD" => {
                let Some(Command::SetSpeed { speed_m_s }) = d.commands[0] else {
                    panic!("{d:?}")
                };
                assert!(close(speed_m_s, val("speed_set") / 3.6), "{speed_m_s} {v}");
                let Some(Command::Gimbal { locked, rotor }) = d.commands[1] else {
                    panic!("{d:?}")
                };
                assert_eq!(locked, val("clamp") == 1.0);
                let Some(Rotor::Driven { rotor_rad_s }) = rotor else {
                    panic!("{d:?}")
                };
                assert!(
                    close(rotor_rad_s, val("rotor_rpm") * rpm),
                    "{rotor_rad_s} {v}"
                );
                seen[0] += 1;
            }
            "MODE_CMD" if val("page") == 0.0 => {
                let Some(Command::Gimbal { rotor, .. }) = d.commands[1] else {
                    panic!("{d:?}")
                };
                let driven = matches!(rotor, Some(Rotor::Driven { .. }));
                assert_eq!(driven, val("rotor_mode") == 2.0, "{v}");
                seen[1] += 1;
            }
            "MODE_CMD" => {
                assert_eq!(d.commands[3], Some(Command::Reset), "{v}");
                seen[2] += 1;
            }
            _ => {
                let Some(Command::Kick { y_m, psi_rad }) = d.commands[2] else {
                    panic!("{d:?}")
                };
                assert!(close(y_m, val("kick_y_um") * 1e-6), "{y_m} {v}");
                assert!(close(psi_rad, val("kick_psi") * 1e-3), "{psi_rad} {v}");
                seen[3] += 1;
            }
        }
    }
    assert!(seen.iter().all(|n| *n > 50), "{seen:?}");
    for m in &plan.rx {
        assert_eq!(m.applied, m.received, "{}", m.identity.name);
    }
}

/// A frame that carries a kick and a reset key: a reset key of 0 ("no action") leaves the reset
/// alone instead of rejecting the frame (a kick with reset 0 kicks and does not reset; the key
/// resets, with a kick of 0; any other key value is rejected). Frames encoded by cantools.
#[test]
fn a_combined_frame_acts_on_what_it_carries() {
    use rig_sim::can::plan::compile::compile;
    use rig_sim::can::plan::load::parse_dbc;
    use rig_sim::can::plan::mapping::Mapping;
    let text = r#"VERSION ""
NS_ :
BS_:
BU_: FW RIG
BO_ 784 KICK_RESET: 4 FW
 SG_ kick_y_um : 0|16@1- (1,0) [-20000|20000] "um" RIG
 SG_ reset_key : 16|8@1+ (1,0) [0|255] "" RIG
 SG_ seq : 24|4@1+ (1,0) [0|15] "" RIG
"#;
    let dbc = parse_dbc(text, "kick-reset.dbc").unwrap();
    let mapping = Mapping::parse(
        "[receive.KICK_RESET]\ncycle-ms = \"on-change\"\nkick_y_um = \"command.kick-y\"\nreset_key = { quantity = \"command.reset\", equals = 165 }\nseq = \"counter\"\n",
        "kick-reset.toml",
    )
    .unwrap();
    let ctx = common::small_context();
    let c = compile(&dbc, "kick-reset.dbc", &mapping, &ctx);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let mut plan = c.plan;
    let dir = common::temp("kick-reset");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("kr.dbc"), text).unwrap();
    let limits = CommandLimits {
        max_speed_m_s: 6.0,
        max_rotor_rad_s: 1000.0,
        max_kick: 0.05,
    };
    for (seq, kick_um, key, kick, reset) in [
        (1, 500, 0, Some(500e-6), false),
        (2, 0, 165, Some(0.0), true),
        (3, -300, 165, Some(-300e-6), true),
        (4, 0, 0, Some(0.0), false),
    ] {
        let script = format!(
            "import cantools,sys; m=cantools.database.load_file(sys.argv[1]).get_message_by_name('KICK_RESET'); \
             print(m.encode({{'kick_y_um':{kick_um},'reset_key':{key},'seq':{seq}}}).hex())"
        );
        let out = Process::new("python3")
            .args(["-c", &script, dir.join("kr.dbc").to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut f = frame(784, false, String::from_utf8_lossy(&out.stdout).trim());
        f.extended = false;
        let d = plan.rx[0]
            .decode(&f, &limits, &Held::default())
            .unwrap_or_else(|e| panic!("kick {kick_um}, key {key}: {e:?}"));
        let got_kick = match d.commands[2] {
            Some(Command::Kick { y_m, .. }) => Some(y_m),
            _ => None,
        };
        assert_eq!(
            got_kick.is_some(),
            kick.is_some(),
            "kick {kick_um}, key {key}: {d:?}"
        );
        if let (Some(g), Some(w)) = (got_kick, kick) {
            assert!((g - w).abs() < 1e-12, "{g} {w}");
        }
        assert_eq!(
            d.commands[3] == Some(Command::Reset),
            reset,
            "key {key}: {d:?}"
        );
    }
    let script = "import cantools,sys; m=cantools.database.load_file(sys.argv[1]).get_message_by_name('KICK_RESET'); \
         print(m.encode({'kick_y_um':100,'reset_key':7,'seq':9}).hex())";
    let out = Process::new("python3")
        .args(["-c", script, dir.join("kr.dbc").to_str().unwrap()])
        .output()
        .unwrap();
    let mut f = frame(784, false, String::from_utf8_lossy(&out.stdout).trim());
    f.extended = false;
    assert_eq!(
        plan.rx[0].decode(&f, &limits, &Held::default()),
        Err(rig_sim::can::Reject::OutOfRange)
    );
    // A key the signal cannot hold: `can check` would warn that the reset never acts.
    let never = Mapping::parse(
        "[receive.KICK_RESET]\ncycle-ms = \"on-change\"\nreset_key = { quantity = \"command.reset\", equals = 300 }\n",
        "never.toml",
    )
    .unwrap();
    let c = compile(&dbc, "kick-reset.dbc", &never, &ctx);
    assert!(
        c.warnings
            .iter()
            .any(|w| w.contains("KICK_RESET.reset_key: equals = 300 can never be received")),
        "{:?}",
        c.warnings
    );
}
