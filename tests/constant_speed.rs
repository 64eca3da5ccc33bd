//! What a rig held at constant speed sees: every unstable interval's e-folding time and its
//! growth over `analysis.dwell-s`, and the `constant-speed` critical speed, against numpy
//! (tools/crosscheck_constant_speed.py: docs/model.md's state matrices, no rig-sim code) at
//! three setups: passive n = 7 and n = 7.25, and the rotor driven at 300 rad/s.

mod common;

use common::{RIG_SIM, output, stderr};

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn islands_held_at_constant_speed_grow_as_numpy_says() {
    let oracle = std::process::Command::new("python3")
        .args([
            "tools/crosscheck_constant_speed.py",
            "passive:7",
            "passive:7.25",
            "driven:300",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 with numpy (the README's test command installs it)");
    let oracle = json(&oracle);
    let setups: [&[&str]; 3] = [
        &["--gear-ratio", "7"],
        &["--gear-ratio", "7.25"],
        &["--omega", "300"],
    ];
    for (args, want) in setups.iter().zip(oracle.as_array().unwrap()) {
        let ours = json(&output(
            RIG_SIM,
            &[
                &[
                    "analyze",
                    "critical-speed",
                    "--json",
                    "--definition",
                    "constant-speed",
                ],
                *args,
            ]
            .concat(),
        ));
        // numpy's intervals are the largest real part's: a gimbal-mode instability that starts
        // above the wheelset's boundary lies under the faster hunting mode, not in its list.
        let boundary = ours["hunting_boundary_m_s"].as_f64().unwrap();
        let got: Vec<_> = ours["intervals"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|i| i["mode"] == "wheelset" || i["from_m_s"].as_f64().unwrap() < boundary)
            .collect();
        let expected = want["intervals"].as_array().unwrap();
        assert_eq!(got.len(), expected.len(), "{args:?}: {ours}");
        for (g, w) in got.iter().zip(expected) {
            let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
            // rig-sim finds each peak on 200 points of the interval, numpy refines it: the
            // growth rate is flat at its peak, so they agree to far better than 0.1 %.
            for key in ["e_folding_s", "log_dwell_growth"] {
                let (a, b) = (f(g, key), f(w, key));
                assert!(
                    (a - b).abs() <= 1e-3 * b.abs(),
                    "{args:?} {key}: rig-sim {a}, numpy {b}"
                );
            }
            assert!(
                (f(g, "from_m_s") - f(w, "from_m_s")).abs() < 1e-6,
                "{args:?}"
            );
        }
        let (a, b) = (
            ours["critical_speed_m_s"].as_f64().unwrap(),
            want["constant_speed_m_s"].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() < 1e-6,
            "{args:?}: constant-speed critical speed {a} vs numpy {b}"
        );
        assert_eq!(ours["definition"], "constant-speed");
        assert_eq!(ours["constant_speed_m_s"], ours["critical_speed_m_s"]);
    }
}

/// The Klingel frequency belongs to the wheelset's hunting mode: for the gimbal-mode island of
/// n = 7 (first crossing at 1.25 m/s) it is not given, and the mode is named instead.
#[test]
fn the_klingel_frequency_is_given_only_for_the_hunting_mode() {
    let island = json(&output(
        RIG_SIM,
        &[
            "analyze",
            "critical-speed",
            "--gear-ratio",
            "7",
            "--definition",
            "first-crossing",
            "--json",
        ],
    ));
    assert_eq!(island["mode"], "gimbal", "{island}");
    assert!(island["klingel_frequency_hz"].is_null(), "{island}");
    let hunting = json(&output(
        RIG_SIM,
        &["analyze", "critical-speed", "--gear-ratio", "7", "--json"],
    ));
    assert_eq!(hunting["mode"], "wheelset", "{hunting}");
    assert!(hunting["klingel_frequency_hz"].as_f64().is_some());
    let text = output(
        RIG_SIM,
        &[
            "analyze",
            "critical-speed",
            "--gear-ratio",
            "7",
            "--definition",
            "first-crossing",
        ],
    );
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        !text.lines().any(|l| l.starts_with("Klingel frequency")),
        "{text}"
    );
    assert!(text.contains("gimbal at v_c"), "{text}");
}
