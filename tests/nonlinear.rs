//! The nonlinear contact terms: off is exactly the linear plant, small motions are linear,
//! limit cycles are bounded by the flange and start at the eigenvalue's frequency, and the
//! commands use them.

mod common;

use proptest::prelude::*;
use rig_sim::analysis::eigen::leading_eigenvalue;
use rig_sim::analysis::limit_cycle::{Outcome, RunLength, settle};
use rig_sim::analysis::{SpeedSearch, critical_speed};
use rig_sim::config::RigConfig;
use rig_sim::integrator::FixedStep;
use rig_sim::model::rig::Setup;
use rig_sim::model::{Gimbal, Operating, RigModel, State};
use std::process::Command;

fn config() -> RigConfig {
    RigConfig::default()
}

fn nonlinear(flange: bool, saturation: bool) -> RigModel {
    let c = config();
    let mut m = c.model(None);
    m.plant = m
        .plant
        .with_contact(c.contact.contact(&c.wheelset, flange, saturation));
    m
}

fn run() -> RunLength {
    RunLength {
        stepper: FixedStep::new(1e-3, 5),
        settle_s: 60.0,
        measure_s: 10.0,
    }
}

proptest! {
    #[test]
    fn both_terms_off_is_exactly_the_linear_plant(
        x in prop::array::uniform6(-0.05f64..0.05),
        v in 0.0f64..8.0,
        omega in -400.0f64..400.0,
        free in any::<bool>(),
    ) {
        // With both laws off the plant is linear: dx/dt = A x, A the state matrix the
        // eigenvalue analysis uses (6x6 free; 4x4 on [y, psi, y', psi'] clamped, xi at rest).
        let linear = RigModel::default().plant;
        let op = Operating {
            speed_m_s: v,
            rotor_rad_s: omega,
            gimbal: if free { Gimbal::Free } else { Gimbal::Locked },
            lateral_excitation_m_s2: 0.0,
        };
        let s = State::from(x);
        let expected = if free {
            linear.free_matrix(v, omega) * s
        } else {
            let keep = [0, 1, 3, 4];
            let q = nalgebra::Vector4::from_fn(|i, _| s[keep[i]]);
            let r = linear.locked_matrix(v) * q;
            State::new(r[0], r[1], 0.0, r[2], r[3], 0.0)
        };
        let off = nonlinear(false, false).plant;
        // The config with both switched off: the paper's law, and the end stops, which add
        // nothing while every displacement is inside them.
        let mut c = config();
        c.contact.flange = false;
        c.contact.creep_saturation = false;
        let within = s[0].abs() <= c.stops.lateral_m
            && s[1].abs() <= c.stops.yaw_rad
            && s[2].abs() <= c.stops.gimbal_roll_rad;
        let configured = c.model(None).plant;
        for plant in [off, configured] {
            if plant == configured && !within {
                continue;
            }
            let got = plant.derivative(&s, &op);
            for i in 0..6 {
                let scale = expected[i].abs().max(1e-9);
                prop_assert!(
                    (got[i] - expected[i]).abs() <= 1e-11 * scale + 1e-15,
                    "component {}: {} against A x = {}", i, got[i], expected[i]
                );
            }
        }
    }

    #[test]
    fn inside_the_clearance_the_flange_changes_nothing(
        y in -0.0019f64..0.0019,
        rest in prop::array::uniform5(-0.01f64..0.01),
        v in 0.5f64..8.0,
    ) {
        let op = Operating {
            speed_m_s: v,
            rotor_rad_s: 100.0,
            gimbal: Gimbal::Free,
            lateral_excitation_m_s2: 0.0,
        };
        let s = State::from([y, rest[0], rest[1], rest[2], rest[3], rest[4]]);
        prop_assert_eq!(
            nonlinear(true, false).plant.derivative(&s, &op),
            RigModel::default().plant.derivative(&s, &op)
        );
    }
}

#[test]
fn small_motions_are_linear() {
    let m = nonlinear(true, true);
    let op = m.operating(&Setup::passive(6.0), 3.0);
    for scale in [1e-6, 1e-5] {
        let s = State::from([1.0, 0.5, -0.3, 2.0, -1.0, 0.7]) * scale;
        let (a, b) = (
            m.plant.derivative(&s, &op),
            m.plant.linear_derivative(&s, &op),
        );
        let rel = (a - b).norm() / b.norm();
        assert!(rel < 1e-3, "scale {scale}: relative difference {rel}");
    }
    let s = State::from([1.0, 0.5, -0.3, 2.0, -1.0, 0.7]) * 1e-2;
    let (a, b) = (
        m.plant.derivative(&s, &op),
        m.plant.linear_derivative(&s, &op),
    );
    assert!((a - b).norm() / b.norm() > 0.05, "large motions saturate");
}

#[test]
fn hunting_is_bounded_by_the_flange_clearance_plus_contact_compliance() {
    // Energy at the flange: the wheelset reaches the clearance with at most its peak lateral
    // speed (about w A for a cycle at w), and the flange spring absorbs that kinetic energy
    // plus the work of the saturated creep forces (at most 2 mu N over the penetration p):
    // k p^2 / 2 <= M (w A)^2 / 2 + F p, so p <= (F + sqrt(F^2 + k M (w A)^2)) / k.
    let cfg = config();
    let c = cfg.contact;
    let mass_kg = cfg.wheelset.mass_kg;
    let m = nonlinear(true, true);
    let setup = Setup::passive(6.0);
    for v in [3.5, 5.0, 6.0] {
        let s = settle(&m, &setup, v, 1.5 * c.flange_clearance_m, &run());
        assert_eq!(s.outcome, Outcome::Cycle, "v {v}: {s:?}");
        assert!(
            s.amplitude_m > c.flange_clearance_m,
            "v {v}: touches the flange: {s:?}"
        );
        let w = std::f64::consts::TAU * s.frequency_hz.unwrap();
        let (f, k) = (
            2.0 * c.friction_coefficient * c.wheel_load_n,
            c.flange_stiffness_n_m,
        );
        let speed_m_s = w * s.amplitude_m;
        let bound_m =
            c.flange_clearance_m + (f + (f * f + k * mass_kg * speed_m_s.powi(2)).sqrt()) / k;
        assert!(
            s.amplitude_m < bound_m,
            "v {v}: {} m > {bound_m} m",
            s.amplitude_m
        );
    }
    // The linear plant at the same speed grows without bound.
    let linear = settle(
        &RigModel::default(),
        &setup,
        5.0,
        1e-3,
        &RunLength {
            settle_s: 5.0,
            ..run()
        },
    );
    assert!(linear.amplitude_m > 0.05, "{linear:?}");
}

#[test]
fn near_onset_the_cycle_runs_at_the_eigenvalue_frequency() {
    let m = nonlinear(true, true);
    let setup = Setup::passive(6.0);
    let vc = critical_speed(&RigModel::default(), &setup, &SpeedSearch::default())
        .unwrap()
        .speed_m_s;
    let v = vc + 0.15;
    let s = settle(
        &m,
        &setup,
        v,
        1e-5,
        &RunLength {
            settle_s: 150.0,
            ..run()
        },
    );
    assert_eq!(s.outcome, Outcome::Cycle, "{s:?}");
    let f = s.frequency_hz.unwrap();
    let f_eig = leading_eigenvalue(&m, &setup, v).im.abs() / std::f64::consts::TAU;
    assert!(
        (f - f_eig).abs() / f_eig < 0.01,
        "{f} Hz vs eigenvalue {f_eig} Hz"
    );
    // Below v_c, from rest, the wheelset comes to rest.
    let below = settle(&m, &setup, vc - 0.5, 1e-5, &run());
    assert!(
        matches!(below.outcome, Outcome::Rest | Outcome::Decaying),
        "{below:?}"
    );
}

fn rig_sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rig-sim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// The linear passive critical speed by numpy (tools/crosscheck_critical.py: the table's SI
/// equations, no code shared with rig-sim).
fn numpy_passive_critical_speed(gear_ratio: f64) -> f64 {
    let out = Command::new("python3")
        .arg("tools/crosscheck_critical.py")
        .arg(gear_ratio.to_string())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 must be installed (the README's test command installs it)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "numpy oracle failed: {err}");
    let speeds: Vec<Option<f64>> = serde_json::from_slice(&out.stdout).expect("a JSON list");
    speeds[0].expect("numpy finds a crossing")
}

/// Klingel's kinematic hunting frequency `v / S1`, `S1 = 2 pi sqrt(d0 r0 / gamma_e)`, on the
/// paper's table (2 d0 = 0.0971 m, r0 = 0.0364 m, gamma_e = 0.0466).
fn klingel_frequency_hz(v_m_s: f64) -> f64 {
    let s1 = std::f64::consts::TAU * (0.0971 / 2.0 * 0.0364 / 0.0466_f64).sqrt();
    v_m_s / s1
}

/// Regression value, recorded from `rig-sim analyze bifurcation --v 2.5:4.5:5 --settle 40`
/// on 2026-12-14: the lowest grid speed where a start on the cycle holds it. The grid is too
/// coarse to see the subcritical window (the fold is 0.4 % below v_c): that is the
/// continuation's job, checked against scipy below.
const LOWEST_CYCLE_FROM_LARGE_M_S: f64 = 3.5;

/// The continuation's fold against an independent integration (tools/continuation_oracle.py:
/// scipy's DOP853 on docs/model.md's laws, the same stepping rule), at the assumed contact
/// values and at half the friction coefficient, where the window is wider. Both step down the
/// same speed grid, so the folds must fall on the same grid speed (within one step allowed).
#[test]
fn continuation_fold_agrees_with_scipy_at_two_parameter_sets() {
    let dir = std::env::temp_dir().join(format!("rig-sim-fold-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let low_mu = common::shipped_config_with(&[(
        "friction-coefficient = 0.3 ",
        "friction-coefficient = 0.15",
    )]);
    let low_mu_path = dir.join("mu015.toml");
    std::fs::write(&low_mu_path, low_mu).unwrap();
    let configs = [
        concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.toml").to_string(),
        low_mu_path.to_str().unwrap().to_string(),
    ];
    let results: Vec<(f64, f64, f64, f64)> = std::thread::scope(|scope| {
        let runs: Vec<_> = configs
            .iter()
            .map(|cfg| {
                scope.spawn(move || {
                    let out = rig_sim(&[
                        "analyze",
                        "bifurcation",
                        "--config",
                        cfg,
                        "--v",
                        "3:3.5:2",
                        "--settle",
                        "10",
                        "--measure",
                        "4",
                        "--json",
                    ]);
                    let err = String::from_utf8_lossy(&out.stderr);
                    assert!(out.status.success(), "{err}");
                    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
                    let c = &v["continuation"];
                    let top = c["down"][0]["speed_m_s"].as_f64().unwrap();
                    let step = c["step_m_s"].as_f64().unwrap();
                    let fold = c["fold_m_s"].as_f64().expect("a fold");
                    let oracle = Command::new("python3")
                        .args(["tools/continuation_oracle.py", "--config", cfg, "--json"])
                        .args(["--top", &top.to_string(), "--step", &step.to_string()])
                        .current_dir(env!("CARGO_MANIFEST_DIR"))
                        .output()
                        .expect("python3 with scipy (the README's test command installs it)");
                    let err = String::from_utf8_lossy(&oracle.stderr);
                    assert!(oracle.status.success(), "scipy oracle failed: {err}");
                    let o: serde_json::Value = serde_json::from_slice(&oracle.stdout).unwrap();
                    let vc = v["linear_critical_speed_m_s"].as_f64().unwrap();
                    (
                        fold,
                        o["fold_m_s"].as_f64().expect("scipy finds a fold"),
                        step,
                        vc,
                    )
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (i, (fold, scipy_fold, step, vc)) in results.iter().enumerate() {
        assert!(
            (fold - scipy_fold).abs() <= step * 1.001,
            "parameter set {i}: rig-sim fold {fold} m/s, scipy {scipy_fold} m/s, step {step}"
        );
        assert!(
            (step - 0.002 * vc).abs() < 1e-12,
            "default step is 0.2 % of v_c"
        );
        // Subcritical: the cycle survives below the linear critical speed.
        assert!(
            *fold < vc - 0.5 * step,
            "parameter set {i}: fold {fold} vs v_c {vc}"
        );
    }
    // A lower friction coefficient widens the window.
    assert!(results[1].0 < results[0].0, "{results:?}");
}

#[test]
fn simulate_uses_the_nonlinear_plant_unless_the_config_switches_it_off() {
    // The default plant is the bounded one; `[contact]` off is the paper's linear law, which
    // grows until the lateral end stop holds it.
    let dir = std::env::temp_dir().join(format!("rig-sim-nonlinear-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("linear.toml");
    std::fs::write(
        &cfg,
        common::shipped_config_with(&[
            ("flange = true ", "flange = false "),
            ("creep-saturation = true ", "creep-saturation = false "),
        ]),
    )
    .unwrap();
    let args = [
        "simulate",
        "--speed",
        "4.5",
        "--duration",
        "40",
        "--kick-y",
        "1e-3",
    ];
    let off = rig_sim(&[&args[..], &["--config", cfg.to_str().unwrap()]].concat());
    let on = rig_sim(&args);
    let late_peak = |o: &std::process::Output| -> f64 {
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        let tail = err.split("last tenth ").nth(1).expect("peak line");
        tail.split(' ').next().unwrap().parse().unwrap()
    };
    let (bounded, unbounded) = (late_peak(&on), late_peak(&off));
    assert!(
        bounded > 0.002 && bounded < 0.003,
        "hunting on the flanges: {bounded} m"
    );
    let stop = config().stops.lateral_m;
    assert!(
        unbounded > 0.95 * stop && unbounded < 1.25 * stop,
        "the linear plant grows onto the lateral stop ({stop} m): {unbounded} m"
    );
}

#[test]
fn bifurcation_and_campbell_commands_report_the_cycles() {
    let out = rig_sim(&[
        "analyze",
        "bifurcation",
        "--v",
        "2.5:4.5:5",
        "--settle",
        "40",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let vc = v["linear_critical_speed_m_s"].as_f64().unwrap();
    let vc_numpy = numpy_passive_critical_speed(config().gimbal.gear_ratio);
    assert!((vc - vc_numpy).abs() < 1e-7, "{vc} vs numpy {vc_numpy}");
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 5);
    let last = &points[4]["from_large"];
    assert_eq!(last["outcome"], "cycle");
    assert!(last["amplitude_m"].as_f64().unwrap() > 0.002);
    assert_eq!(points[0]["from_rest"]["outcome"], "rest");
    assert!(!v["ramp_down"].as_array().unwrap().is_empty());
    // From rest (1e-5 m) the linear law decides: below v_c the wheelset stays near rest,
    // above it the motion grows onto the flanges. So the lowest from-rest cycle is the first
    // grid speed above numpy's v_c, and a large start holds a cycle there too.
    let first_above_vc = points
        .iter()
        .map(|p| p["v_m_s"].as_f64().unwrap())
        .find(|&s| s > vc_numpy)
        .unwrap();
    for p in points {
        let speed = p["v_m_s"].as_f64().unwrap();
        let outcome = p["from_rest"]["outcome"].as_str().unwrap();
        assert_eq!(
            outcome == "cycle",
            speed > vc_numpy,
            "v {speed} (v_c {vc_numpy}): {p}"
        );
    }
    assert_eq!(
        v["lowest_cycle_from_rest_m_s"].as_f64(),
        Some(first_above_vc),
        "{v}"
    );
    let lowest = v["lowest_cycle_speed_m_s"].as_f64().unwrap();
    assert!(lowest <= first_above_vc, "{lowest}");
    assert_eq!(lowest, LOWEST_CYCLE_FROM_LARGE_M_S, "regression value");

    let out = rig_sim(&["analyze", "campbell", "--v", "3.5:5:4", "--csv", "-"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "v_m_s,frequency_hz,amplitude_m,outcome,klingel_frequency_hz,eigen_frequency_hz"
    );
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let (freq, klingel): (f64, f64) = (f[1].parse().unwrap(), f[4].parse().unwrap());
        assert!((freq - klingel).abs() / klingel < 0.1, "{line}");
    }
}

#[test]
fn the_daemon_shows_bounded_hunting_on_the_laser_when_contact_is_on() {
    let dir = std::env::temp_dir().join(format!("rig-sim-nonlinear-d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("contact.toml");
    std::fs::write(&cfg, "[contact]\nflange = true\ncreep-saturation = true\n").unwrap();
    let csv = dir.join("probe.csv");
    let instance = format!("nonlinear-{}", std::process::id());
    let mut probe = Command::new(env!("CARGO_BIN_EXE_rig-probe"))
        .args([
            "ipc",
            "--instance",
            &instance,
            "--count",
            "20000",
            "--timeout",
            "30",
            "--csv",
        ])
        .arg(&csv)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Subscribed before the daemon publishes its first sample, so none is missed.
    let mut probe_err = std::io::BufReader::new(probe.stderr.take().unwrap());
    loop {
        let mut line = String::new();
        let n = std::io::BufRead::read_line(&mut probe_err, &mut line).unwrap();
        assert!(n > 0, "rig-probe ended before subscribing");
        if line.contains("subscribed") {
            break;
        }
    }
    let out = rig_sim(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        "virtual",
        "--time-scale",
        "4",
        "--duration",
        "20",
        "--speed",
        "4.5",
        "--kick-y",
        "1e-3",
        "--no-can",
        "--instance",
        &instance,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(probe.wait().unwrap().success());
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "laser_y_m").unwrap();
    let laser: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(laser.len(), 20000);
    let last_5_s = &laser[15000..];
    let peak = last_5_s.iter().fold(0.0_f64, |a, &y| a.max(y.abs()));
    let crossings = last_5_s
        .windows(2)
        .filter(|w| w[0] < 0.0 && w[1] >= 0.0)
        .count();
    assert!(
        peak > 0.002 && peak < 0.003,
        "hunting on the flanges: peak {peak} m"
    );
    // Near Klingel's frequency (the Campbell test's 10 %), give or take the window's edge.
    let expected = 5.0 * klingel_frequency_hz(4.5);
    assert!(
        (crossings as f64 - expected).abs() <= 0.1 * expected + 1.0,
        "Klingel's {:.3} Hz for 5 s is {expected:.1} cycles: {crossings}",
        klingel_frequency_hz(4.5)
    );
}

/// docs/model.md's table of what widens the subcritical window: each contact parameter alone,
/// the fold (the lowest speed holding the cycle) as stated there, and the direction it claims
/// (a lower friction limit mu N or a wider clearance lowers the fold; the flange stiffness
/// does not move it at this resolution).
#[test]
fn the_window_widens_as_docs_model_md_says() {
    let dir = std::env::temp_dir().join(format!("rig-sim-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fold = |from: &str, to: &str| -> f64 {
        let path = dir.join("window.toml");
        std::fs::write(&path, common::shipped_config_with(&[(from, to)])).unwrap();
        let out = rig_sim(&[
            "analyze",
            "bifurcation",
            "--config",
            path.to_str().unwrap(),
            "--v",
            "3:3.5:2",
            "--settle",
            "10",
            "--measure",
            "4",
            "--json",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["continuation"]["fold_m_s"].as_f64().expect("a fold")
    };
    let near = |got: f64, stated: f64| (got - stated).abs() < 5e-5;
    let assumed = fold("friction-coefficient = 0.3 ", "friction-coefficient = 0.3 ");
    assert!(near(assumed, 3.0374), "{assumed}");
    for (from, to, stated) in [
        (
            "friction-coefficient = 0.3 ",
            "friction-coefficient = 0.2 ",
            3.0313,
        ),
        (
            "friction-coefficient = 0.3 ",
            "friction-coefficient = 0.1 ",
            3.0008,
        ),
        ("wheel-load-n = 83.385", "wheel-load-n = 41.69", 3.0252),
        ("wheel-load-n = 83.385", "wheel-load-n = 166.77", 3.0435),
        (
            "flange-clearance-m = 0.002",
            "flange-clearance-m = 0.001",
            3.0435,
        ),
        (
            "flange-clearance-m = 0.002",
            "flange-clearance-m = 0.003",
            3.0313,
        ),
        (
            "flange-stiffness-n-m = 2.0e5",
            "flange-stiffness-n-m = 1.0e5",
            3.0374,
        ),
        (
            "flange-stiffness-n-m = 2.0e5",
            "flange-stiffness-n-m = 4.0e5",
            3.0374,
        ),
    ] {
        let got = fold(from, to);
        assert!(near(got, stated), "{to}: fold {got} m/s, docs say {stated}");
    }
}

/// config/scenarios/subcritical-excitation.toml: in the subcritical window (3.043 m/s) 40 s of
/// band-limited excitation leave a self-sustained hunting cycle behind; the same excitation
/// below the fold (2.95 m/s) dies away once it stops; without it the wheelset stays at rest.
#[test]
fn excitation_in_the_subcritical_window_triggers_hunting_early() {
    // The shipped config's plant: flange contact and creep saturation are on by default.
    let contact = common::shipped_config_with(&[]);
    let cfg = common::temp("excite-contact.toml");
    std::fs::write(&cfg, contact).unwrap();
    let scenario = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/scenarios/subcritical-excitation.toml"
    ))
    .unwrap();
    let clearance = config().contact.flange_clearance_m;
    let late_peak = |name: &str, text: String| -> f64 {
        let path = common::temp(&format!("excite-{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let rec = common::temp(&format!("excite-rec-{name}"));
        let out = common::lockstep(
            &common::instance(&format!("excite-{name}")),
            "0",
            "120",
            &[
                "--config",
                cfg.to_str().unwrap(),
                "--scenario",
                path.to_str().unwrap(),
            ],
        )
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
        assert!(out.status.success(), "{}", common::stderr(&out));
        let (header, rows) = common::samples(&rec);
        let (t, y) = (
            common::column(&header, "sim_time_s"),
            common::column(&header, "y_m"),
        );
        rows.iter()
            .filter(|r| r[t] >= 100.0)
            .map(|r| r[y].abs())
            .fold(0.0, f64::max)
    };
    let window = late_peak("window", scenario.clone());
    let below = late_peak(
        "below",
        scenario.replace("speed-m-s = 3.043", "speed-m-s = 2.95"),
    );
    let quiet = late_peak("quiet", scenario.replace("rms-m-s2 = 0.3", "rms-m-s2 = 0"));
    assert!(
        window > 0.9 * clearance,
        "hunting left behind in the window: {window} m"
    );
    assert!(
        below < 0.1 * clearance,
        "below the fold it dies away: {below} m"
    );
    assert!(
        quiet < 1e-6,
        "without excitation rest stays rest: {quiet} m"
    );
}
