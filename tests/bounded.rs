//! The wheelset the rig really has: the daemon's default plant is bounded at every speed (flange
//! contact, creep saturation, end stops), kicks beyond a stop are refused, and the plant guard
//! trips on what gets through anyway. The stops' values are read from config/rig.toml as text
//! (not from rig-sim's types), so a changed default cannot pass unnoticed.

mod common;

use common::{column, lockstep, samples, shipped_config_with, stderr, temp};
use proptest::prelude::*;
use rig_sim::config::RigConfig;
use rig_sim::daemon::player::Player;
use rig_sim::model::rig::Setup;
use rig_sim::rig::build::substep_plan;
use rig_sim::rig::{Command, Rig};
use rig_sim::scenario::Timeline;
use rig_sim::scenario::words::{Request, parse};
use std::process::Stdio;

/// `[stops]` of the shipped config: lateral m, yaw rad, gimbal rad, buffer travel.
fn shipped_stops() -> (f64, f64, f64, f64) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.toml")).unwrap();
    let v: toml::Table = toml::from_str(&text).unwrap();
    let s = &v["stops"];
    let f = |k: &str| {
        s[k].as_float()
            .unwrap_or_else(|| s[k].as_integer().unwrap() as f64)
    };
    (
        f("lateral-m"),
        f("yaw-rad"),
        f("gimbal-roll-rad"),
        f("buffer-travel"),
    )
}

fn peak(rows: &[Vec<f64>], col: usize, from_s: f64, to_s: f64, time: usize) -> f64 {
    rows.iter()
        .filter(|r| r[time] > from_s && r[time] <= to_s)
        .map(|r| r[col].abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_default_daemon_plays_a_bounded_wheelset_above_the_critical_speed() {
    // The run of the issue, on the shipped default configuration.
    let dir = temp("bounded-3.3");
    let _ = std::fs::remove_dir_all(&dir);
    let out = lockstep(
        &common::instance("bounded"),
        "0",
        "40",
        &["--speed", "3.3", "--kick-y", "0.002", "--record"],
    )
    .arg(&dir)
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = samples(&dir);
    let (t, y, psi, xi) = (
        column(&header, "sim_time_s"),
        column(&header, "y_m"),
        column(&header, "psi_rad"),
        column(&header, "xi_rad"),
    );
    assert_eq!(rows.len(), 40_000);
    let (lateral, yaw, gimbal, _) = shipped_stops();
    for r in &rows {
        assert!(
            r.iter().all(|v| v.is_finite()),
            "a non-finite sample: {r:?}"
        );
        assert!(
            r[y].abs() <= lateral,
            "|y| {} beyond the stop at {} s",
            r[y],
            r[t]
        );
        assert!(
            r[psi].abs() <= yaw,
            "|psi| {} beyond the stop at {} s",
            r[psi],
            r[t]
        );
        assert!(
            r[xi].abs() <= gimbal,
            "|xi| {} beyond the stop at {} s",
            r[xi],
            r[t]
        );
    }
    let late = peak(&rows, y, 30.0, 40.0, t);
    assert!(late >= 5e-4, "still hunting at 30-40 s: peak |y| {late} m");
    assert!(
        stderr(&out).contains("plant faults 0"),
        "no plant fault: {}",
        stderr(&out)
    );
}

#[test]
fn a_kick_beyond_the_lateral_stop_is_refused() {
    let (lateral, ..) = shipped_stops();
    let kick = format!("{}", lateral * 1.1);
    let out = lockstep(
        &common::instance("kick-refused"),
        "0",
        "0.1",
        &["--kick-y", &kick],
    )
    .output()
    .unwrap();
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("--kick-y") && err.contains("stops.lateral-m"),
        "names the flag and the stop: {err}"
    );
}

#[test]
fn a_scenario_kick_beyond_the_yaw_stop_is_refused_at_start_naming_its_line() {
    let scenario = temp("kick-yaw.toml");
    std::fs::write(
        &scenario,
        "[scenario]\nname = \"too far\"\n[[event]]\nat-s = 0.1\nkick = { psi-rad = 0.05 }\n",
    )
    .unwrap();
    let out = lockstep(&common::instance("kick-yaw"), "0", "1", &["--scenario"])
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("kick.psi-rad") && err.contains(":5"),
        "names the field and line: {err}"
    );
}

#[test]
fn the_plant_guard_trips_brings_the_roller_to_rest_and_keeps_publishing() {
    // Accepted but absurd: the paper's linear law (hunting grows without bound above v_c)
    // against buffers that ring at 0.5 Hz: the wheelset pushes through them into the frame.
    let config = temp("soft-buffers.toml");
    std::fs::write(
        &config,
        shipped_config_with(&[
            ("flange = true ", "flange = false "),
            ("creep-saturation = true ", "creep-saturation = false "),
            ("buffer-frequency-hz = 100 ", "buffer-frequency-hz = 0.5 "),
        ]),
    )
    .unwrap();
    let dir = temp("guard-run");
    let _ = std::fs::remove_dir_all(&dir);
    let json = temp("guard.json");
    let out = lockstep(
        &common::instance("guard"),
        "0",
        "12",
        &["--speed", "6", "--kick-y", "0.002", "--config"],
    )
    .arg(&config)
    .arg("--record")
    .arg(&dir)
    .arg("--report-json")
    .arg(&json)
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("PLANT FAULT"),
        "the report says so: {}",
        stderr(&out)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["ticks"], 12_000, "the loop kept its period");
    assert_eq!(report["plant"]["faults"], 1);
    assert_eq!(report["plant"]["first_fault"]["breach"], "lateral");
    let tripped_at = report["plant"]["first_fault"]["sim_time_s"]
        .as_f64()
        .unwrap();

    let (header, rows) = samples(&dir);
    assert_eq!(rows.len(), 12_000, "every tick published");
    let (t, flags, speed, y) = (
        column(&header, "sim_time_s"),
        column(&header, "flags"),
        column(&header, "roller_speed_m_s"),
        column(&header, "y_m"),
    );
    const PLANT_FAULT: u32 = 1 << 7; // docs/clients.md, StateSample.flags
    let (lateral, _, _, travel) = shipped_stops();
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(b.iter().all(|v| v.is_finite()));
        assert!(
            b[y].abs() <= lateral * (1.0 + travel) + 1e-12,
            "held in the envelope"
        );
        let faulted = (b[flags] as u32) & PLANT_FAULT != 0;
        assert_eq!(
            faulted,
            b[t] >= tripped_at - 1e-9,
            "flag from the trip on, at {}",
            b[t]
        );
        if faulted && a[t] >= tripped_at {
            // The roller itself comes to rest at roller.max-acceleration-m-s2 (1 m/s^2) from
            // the tick after the trip, until it rests (docs/dbc.md: not the setpoint ramped
            // with the speed lagging behind it).
            let decel = (a[speed] - b[speed]) / (b[t] - a[t]);
            let resting = b[speed] == 0.0;
            assert!(
                (resting && (-1e-9..=1.0 + 1e-6).contains(&decel))
                    || (!resting && (decel - 1.0).abs() < 1e-6),
                "{decel} m/s^2 at {}",
                b[t]
            );
        }
    }
    assert!(
        rows.last().unwrap()[speed] < 1e-3,
        "the roller at rest by the end"
    );
}

fn shipped() -> RigConfig {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.toml")).unwrap();
    toml::from_str(&text).unwrap()
}

/// A ctl request as the loop's player plays it.
fn word(w: &str, limits: &rig_sim::scenario::Limits) -> Option<rig_sim::scenario::Action> {
    match parse(&w.split_whitespace().collect::<Vec<_>>(), limits, 1) {
        Ok(Request::Act(a)) => Some(a),
        _ => None,
    }
}

fn request() -> impl Strategy<Value = String> {
    prop_oneof![
        (0.0f64..=6.0).prop_map(|v| format!("set speed {v}")),
        (0.0f64..=6.0, 0.05f64..5.0).prop_map(|(v, r)| format!("set ramp {v} {r}")),
        any::<bool>().prop_map(|l| format!("set gimbal {}", if l { "locked" } else { "free" })),
        Just("set rotor passive".to_string()),
        (-327.0f64..327.0).prop_map(|w| format!("set rotor driven {w}")),
        (-0.004f64..0.004, -0.03f64..0.03).prop_map(|(y, p)| format!("kick {y} {p}")),
        Just("reset".to_string()),
        (0.0f64..20.0, 1.0f64..50.0).prop_map(|(a, b)| format!("excite {a} {b}")),
        Just("excite off".to_string()),
        Just("fault laser stuck 0.001".to_string()),
        Just("fault laser dropout for 0.5".to_string()),
        Just("fault LASER drop 0.5".to_string()),
        Just("fault bus bus-off for 0.2".to_string()),
        Just("clear".to_string()),
        // A kick over CAN or iceoryx2: the frames' whole range, which the rig itself refuses
        // beyond the stops.
        (-0.3f64..0.3, -0.3f64..0.3).prop_map(|(y, p)| format!("transport kick {y} {p}")),
        (0.0f64..=6.0).prop_map(|v| format!("transport speed {v}")),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn no_sequence_of_commands_leaves_the_envelope(
        requests in prop::collection::vec((0u64..4000, request()), 1..40),
        start_speed in 0.0f64..=6.0,
        free in any::<bool>(),
        driven in any::<bool>(),
        linear in any::<bool>(),
    ) {
        // Both plants: the default nonlinear one and the paper's linear law (held by the
        // stops alone), clamped and free, passive and driven; the requests through the same
        // player the loop plays ctl and scenario actions with.
        let mut config = shipped();
        if linear {
            config.contact.flange = false;
            config.contact.creep_saturation = false;
        }
        let model = config.model(None);
        let setup = match (free, driven) {
            (false, _) => Setup::passive(config.gimbal.gear_ratio).with_gimbal(rig_sim::model::Gimbal::Locked),
            (true, false) => Setup::passive(config.gimbal.gear_ratio),
            (true, true) => Setup { rotor: rig_sim::model::Rotor::Driven { rotor_rad_s: 300.0 }, ..Setup::passive(config.gimbal.gear_ratio) },
        };
        let plan = substep_plan(&config, &model, setup, config.roller.max_speed_m_s).unwrap();
        let mut rig = Rig::from_config(&config, model, setup, &plan);
        rig.run_at(start_speed);
        let limits = rig_sim::daemon::plan::limits(&config);
        let mut player = Player::new(Timeline::default(), 7, config.laser.resolution_m);
        let mut requests = requests;
        requests.sort_by_key(|r| r.0);
        let (lateral, yaw, gimbal, travel) = shipped_stops();
        let mut next = 0;
        for tick in 0..5000u64 {
            while next < requests.len() && requests[next].0 == tick {
                let w = &requests[next].1;
                let n: Vec<f64> = w.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                if w.starts_with("transport kick") {
                    let _ = rig.apply(&Command::Kick { y_m: n[0], psi_rad: n[1] });
                } else if w.starts_with("transport speed") {
                    let _ = rig.apply(&Command::SetSpeed { speed_m_s: n[0] });
                } else if let Some(a) = word(w, &limits) {
                    let _ = player.act(&a, tick, &mut rig);
                }
                next += 1;
            }
            player.before_tick(tick, &mut rig, |_| {});
            let mut reading = rig.tick();
            player.faults.apply_sensors(&mut reading);
            let x = reading.state;
            prop_assert!(x.iter().all(|v| v.is_finite()), "non-finite at tick {}: {:?}", tick, x);
            prop_assert!(!reading.plant_fault, "the guard tripped at tick {}: {:?}", tick, rig.guard().first);
            prop_assert!(x[0].abs() <= lateral * (1.0 + travel), "y {} at tick {}", x[0], tick);
            prop_assert!(x[1].abs() <= yaw * (1.0 + travel), "psi {} at tick {}", x[1], tick);
            prop_assert!(x[2].abs() <= gimbal * (1.0 + travel), "xi {} at tick {}", x[2], tick);
        }
    }
}

/// Hunting as the rig shows it: daemon runs at three speeds (tools/hunting-campbell: a 2 mm
/// kick, 60 s to settle, 10 s measured), clamped and free, settle on the cycle
/// `analyze bifurcation` finds (amplitude within 2 %, frequency within 1 %), and on the one
/// an independent scipy integration of docs/model.md's equations finds
/// (tools/continuation_oracle.py --settle-at, DOP853 at rtol 1e-9).
#[test]
fn daemon_runs_settle_on_the_bifurcation_cycle_and_the_scipy_one() {
    let speeds = "3.2,4.6,6.0";
    // The three run side by side (each alone 5-13 s here); each answer is awaited in turn.
    let start = |args: &[&str]| {
        let child = std::process::Command::new("python3")
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("python3 with numpy and scipy (the README's test command installs them)");
        (format!("{args:?}"), child)
    };
    let answer = |(what, child): (String, std::process::Child)| -> serde_json::Value {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{what}: {}", stderr(&out));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let daemon = start(&[
        "tools/hunting-campbell",
        "--rig-sim",
        common::RIG_SIM,
        "--speeds",
        speeds,
        "--compare",
        "--json",
    ]);
    let oracles = ["locked", "free"].map(|gimbal| {
        start(&[
            "tools/continuation_oracle.py",
            "--settle-at",
            speeds,
            "--gimbal",
            gimbal,
            "--json",
        ])
    });
    let daemon = answer(daemon);
    let rows = daemon.as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for (gimbal, oracle) in ["locked", "free"].into_iter().zip(oracles) {
        let scipy = answer(oracle);
        for (row, oracle) in rows
            .iter()
            .filter(|r| r["gimbal"] == gimbal)
            .zip(scipy.as_array().unwrap())
        {
            let v = row["v_m_s"].as_f64().unwrap();
            assert_eq!(row["outcome"], "cycle", "{gimbal} {v}: {row}");
            let (y, f) = (
                row["y_m"].as_f64().unwrap(),
                row["frequency_hz"].as_f64().unwrap(),
            );
            let b = &row["bifurcation"];
            let (by, bf) = (
                b["amplitude_m"].as_f64().unwrap(),
                b["frequency_hz"].as_f64().unwrap(),
            );
            assert!(
                (y - by).abs() <= 0.02 * by,
                "{gimbal} {v}: y {y} vs bifurcation {by}"
            );
            assert!(
                (f - bf).abs() <= 0.01 * bf,
                "{gimbal} {v}: f {f} vs bifurcation {bf}"
            );
            let (sy, sf) = (
                oracle["y_m"].as_f64().unwrap(),
                oracle["frequency_hz"].as_f64().unwrap(),
            );
            assert!(
                (y - sy).abs() <= 0.02 * sy,
                "{gimbal} {v}: y {y} vs scipy {sy}"
            );
            assert!(
                (f - sf).abs() <= 0.01 * sf,
                "{gimbal} {v}: f {f} vs scipy {sf}"
            );
        }
    }
}

/// Flange climb, judged over a window (docs/model.md, "Flange climb"): on the clamped 6 m/s
/// cycle (peak |y| 2.65 mm) one tick's Y/Q reaches 1.56, over Nadal's 1.342, for a few ms per
/// flange hit: the old per-tick judgement counted a risk event at every hit. Averaged over the
/// window (0.158 m of travel, 26 ms at 6 m/s) it stays below the limit: no risk event, the
/// instantaneous peak kept and named. A window shorter than a tick's travel is the per-tick
/// index again; with the load transfer Q grows by Y r0 / (2 d0). Every figure, and the ticks
/// flagged FLANGE_CLIMB_RISK in samples.csv, against numpy (tools/climb_window_oracle.py, from
/// samples.csv and the config's text alone).
#[test]
fn flange_climb_is_judged_over_a_window_as_numpy_says() {
    // (speed, name, config changes)
    type Case = (
        &'static str,
        &'static str,
        &'static [(&'static str, &'static str)],
    );
    let cases: [Case; 4] = [
        ("6", "default", &[]),
        (
            "6",
            "one-tick",
            &[("climb-window-m = 0.158 ", "climb-window-m = 0.004 ")],
        ),
        (
            "6",
            "transfer",
            &[("wheel-load-transfer = false", "wheel-load-transfer = true")],
        ),
        ("3.3", "default", &[]),
    ];
    for (speed, name, changes) in cases {
        let dir = temp(&format!("climb-{speed}-{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        let json = temp(&format!("climb-{speed}-{name}.json"));
        let config = temp(&format!("climb-{speed}-{name}.toml"));
        std::fs::write(&config, shipped_config_with(changes)).unwrap();
        let out = lockstep(
            &common::instance(&format!("climb{}{name}", speed.replace('.', ""))),
            "0",
            "30",
            &["--speed", speed, "--gimbal", "locked", "--kick-y", "0.002"],
        )
        .arg("--config")
        .arg(&config)
        .arg("--record")
        .arg(&dir)
        .arg("--report-json")
        .arg(&json)
        .output()
        .unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let p = &report["plant"];
        let oracle = std::process::Command::new("python3")
            .arg("tools/climb_window_oracle.py")
            .arg(dir.join("samples.csv"))
            .arg(&config)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("python3 with numpy (the README's test command installs it)");
        assert!(oracle.status.success(), "{}", stderr(&oracle));
        let want: serde_json::Value = serde_json::from_slice(&oracle.stdout).unwrap();
        let what = format!("{speed} m/s {name}");
        let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
        for (ours, theirs) in [
            ("peak_flange_y_over_q", "peak_y_over_q"),
            ("peak_windowed_flange_y_over_q", "peak_windowed_y_over_q"),
            ("nadal_limit", "nadal_limit"),
        ] {
            let (a, b) = (f(p, ours), f(&want, theirs));
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{what} {ours}: {a} vs numpy {b}"
            );
        }
        assert_eq!(p["flange_climb_events"], want["events"], "{what}: {p}");
        assert_eq!(
            p["instantaneous_flange_climb_rises"], want["instantaneous_rises"],
            "{what}: {p}"
        );
        const FLANGE_CLIMB_RISK: u32 = 1 << 8; // docs/clients.md, StateSample.flags
        let (header, rows) = samples(&dir);
        let flags = column(&header, "flags");
        let flagged: Vec<usize> = (0..rows.len())
            .filter(|&i| (rows[i][flags] as u32) & FLANGE_CLIMB_RISK != 0)
            .collect();
        let near: Vec<u64> = want["rows_near"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        let over: Vec<usize> = want["rows_over"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let keep = |v: &[usize]| -> Vec<usize> {
            v.iter()
                .copied()
                .filter(|i| !near.contains(&(*i as u64)))
                .collect()
        };
        assert_eq!(keep(&flagged), keep(&over), "{what}: flagged rows");
        let events = p["flange_climb_events"].as_u64().unwrap();
        let rises = p["instantaneous_flange_climb_rises"].as_u64().unwrap();
        match (speed, name) {
            // The per-tick index crosses the limit at every hit; the window does not.
            ("6", "default") => assert!(events == 0 && rises > 10, "{what}: {p}"),
            ("6", "one-tick") => assert!(events > 10 && events == rises, "{what}: {p}"),
            ("6", "transfer") => {
                assert!(
                    f(p, "peak_flange_y_over_q") < f(p, "nadal_limit"),
                    "{what}: {p}"
                )
            }
            _ => assert!(rises == 0 && events == 0, "{what}: {p}"),
        }
        assert!(
            stderr(&out).contains("flange-climb risk events"),
            "{}",
            stderr(&out)
        );
    }
}
