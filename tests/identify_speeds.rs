//! `rig-sim analyze identify --critical-speed ...` (the fit to measured onsets, the paper's own
//! data) held to an independent route, tools/identify_speeds_oracle.py: the clamped onset by the
//! Routh-Hurwitz closed form of docs/model.md, the free one by numpy's eigenvalues and
//! eigenvectors of the SI equations (the wheelset's hunting mode). What the fit says reproduces
//! the data must reproduce it there; what it says cannot be reached must be out of the closed
//! form's reach; bad arguments are refused, each named.

mod common;

use common::{RIG_SIM, output, stderr};
use serde_json::Value;
use std::process::Command;

fn fit(args: &[&str]) -> Value {
    let mut all = vec!["analyze", "identify", "--json"];
    all.extend_from_slice(args);
    let out = output(RIG_SIM, &all);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// A JSON array of numbers.
fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The oracle's onsets with the shipped config and `set` (KEY=VALUE) changed.
fn oracle(set: &[String]) -> Value {
    let mut cmd = Command::new("python3");
    cmd.arg("tools/identify_speeds_oracle.py")
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    for s in set {
        cmd.args(["--set", s]);
    }
    let out = cmd
        .output()
        .expect("python3 must be installed (the README's test command installs it)");
    assert!(out.status.success(), "oracle: {}", stderr(&out));
    serde_json::from_slice(&out.stdout).expect("oracle JSON")
}

const PAPER: [&str; 4] = [
    "--critical-speed",
    "clamped=2.70",
    "--critical-speed",
    "free=3.20",
];

#[test]
fn conicity_and_gear_ratio_reproduce_the_papers_onsets_by_the_closed_form_and_numpy() {
    let mut args = PAPER.to_vec();
    args.extend([
        "--parameter",
        "wheelset.conicity=0.03..0.07",
        "--parameter",
        "gimbal.gear-ratio=2..12",
        "--starts",
        "8",
        "--curve-points",
        "5",
    ]);
    let v = fit(&args);
    assert_eq!(v["reproduced"], true, "{v:#}");
    let solutions = v["solutions"].as_array().unwrap();
    assert_eq!(solutions.len(), 1, "one answer: {v:#}");
    let values = numbers(&solutions[0]["values"]);
    let o = oracle(&[
        format!("wheelset.conicity={}", values[0]),
        format!("gimbal.gear-ratio={}", values[1]),
    ]);
    let clamped = o["clamped"].as_f64().unwrap();
    let free = o["free_wheelset"].as_f64().unwrap();
    assert!((clamped - 2.70).abs() < 1e-6, "closed form {clamped}");
    assert!((free - 3.20).abs() < 1e-6, "numpy {free}");
    // The frequency of the mode at the onset, against numpy's eigenvalue there.
    let onset = &solutions[0]["onsets"][1];
    assert_eq!(onset["mode"], "wheelset");
    let hz = onset["frequency_hz"].as_f64().unwrap();
    assert!(
        (hz - o["free_hz"].as_f64().unwrap()).abs() < 1e-4,
        "{hz} vs {}",
        o["free_hz"]
    );
    // Each point of the free onset's level curve reproduces it in numpy too.
    let curve = v["level_curves"][1]["points"].as_array().unwrap();
    assert!(curve.len() >= 5, "{curve:?}");
    for p in curve.iter().step_by(3) {
        let (c, n) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        let o = oracle(&[
            format!("wheelset.conicity={c}"),
            format!("gimbal.gear-ratio={n}"),
        ]);
        let free = o["free_wheelset"].as_f64().unwrap();
        assert!((free - 3.20).abs() < 1e-6, "({c}, {n}): numpy {free}");
    }
}

#[test]
fn creep_scale_and_gear_ratio_cannot_reach_the_clamped_onset_and_say_so() {
    let mut args = PAPER.to_vec();
    args.extend([
        "--parameter",
        "fit.creep-scale=0.25..4:log",
        "--parameter",
        "gimbal.gear-ratio=2..12",
        "--starts",
        "4",
        "--curve-points",
        "3",
    ]);
    let v = fit(&args);
    // The closed form's limit as the creep grows without bound lies above 2.70: no creep scale
    // reaches it, whatever the gear ratio (which does not enter with the gimbal clamped).
    let o = oracle(&[]);
    let limit = o["clamped_infinite_creep"].as_f64().unwrap();
    assert!(limit > 2.70 + 0.02, "closed-form limit {limit}");
    assert_eq!(v["reproduced"], false, "{v:#}");
    assert!(
        v["level_curves"][0]["points"]
            .as_array()
            .unwrap()
            .is_empty()
    );
    let best = &v["solutions"][0];
    let scale = best["values"][0].as_f64().unwrap();
    let o = oracle(&[format!("fit.creep-scale={scale}")]);
    let model = best["predicted"][0].as_f64().unwrap();
    assert!(
        (model - o["clamped"].as_f64().unwrap()).abs() < 1e-6,
        "rig-sim {model} vs closed form {} at scale {scale}",
        o["clamped"]
    );
}

#[test]
fn bad_onset_arguments_are_refused_by_name() {
    for (args, says) in [
        (vec!["--critical-speed", "middle=2.7"], "\"middle\""),
        (vec!["--critical-speed", "free=-1"], "greater than 0"),
        (
            vec![
                "--critical-speed",
                "free=3.2",
                "--critical-speed",
                "free=3.1",
            ],
            "critical speed (free) is given twice",
        ),
        (
            vec![
                "--critical-speed",
                "free=3.2",
                "--parameter",
                "wheelset.conicity=0.07..0.03",
            ],
            "must exceed",
        ),
        (
            vec![
                "--critical-speed",
                "free=3.2",
                "--parameter",
                "laser.nope=1..2",
            ],
            "\"laser.nope\" is not a config key",
        ),
        (
            vec![
                "--critical-speed",
                "free=3.2",
                "--parameter",
                "roller.encoder-pulses-per-rev=100..20000",
            ],
            "is an integer",
        ),
        (
            vec![
                "--critical-speed",
                "free=3.2",
                "--parameter",
                "wheelset.conicity=0.03..0.07:cubic",
            ],
            "\"cubic\"",
        ),
        (
            vec!["--critical-speed", "free=3.2", "samples.csv"],
            "cannot be used with",
        ),
        (
            vec![
                "--critical-speed",
                "clamped=2.70",
                "--parameter",
                "fit.creep-scale=0.25..4:log",
                "--starts",
                "1",
                "--curve-points",
                "0",
                "--write-config",
                "/nonexistent/never-written.toml",
            ],
            "no start reproduces the data within the bounds; nothing written",
        ),
        (
            vec!["--critical-speed", "free=3.2", "--modal"],
            "are for recordings",
        ),
    ] {
        let mut all = vec!["analyze", "identify"];
        all.extend_from_slice(&args);
        let out = output(RIG_SIM, &all);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr(&out).contains(says), "{args:?}: {}", stderr(&out));
    }
}

/// A measured onset frequency as a third datum: the three parameters' curve collapses to one
/// optimum, whose free onset frequency numpy's eigenvalue there confirms.
#[test]
fn a_measured_onset_frequency_picks_one_point_of_the_curve() {
    let mut args = PAPER.to_vec();
    args.extend([
        "--hunting-frequency",
        "free=2.6381",
        "--frequency-sigma",
        "0.001",
        "--parameter",
        "fit.creep-scale=0.25..4:log",
        "--parameter",
        "wheelset.conicity=0.03..0.07",
        "--parameter",
        "gimbal.gear-ratio=2..12",
        "--starts",
        "8",
    ]);
    let v = fit(&args);
    assert_eq!(v["reproduced"], true, "{v:#}");
    let solutions = v["solutions"].as_array().unwrap();
    assert_eq!(solutions.len(), 1, "{v:#}");
    let s = numbers(&solutions[0]["values"]);
    assert!(
        solutions[0]["standard_errors"]
            .as_array()
            .unwrap()
            .iter()
            .all(|e| e.as_f64().is_some()),
        "three data, three parameters: each determined"
    );
    let o = oracle(&[
        format!("fit.creep-scale={}", s[0]),
        format!("wheelset.conicity={}", s[1]),
        format!("gimbal.gear-ratio={}", s[2]),
    ]);
    let hz = o["free_hz"].as_f64().unwrap();
    assert!((hz - 2.6381).abs() < 3e-4, "numpy's onset frequency {hz}");
    assert!((o["free_wheelset"].as_f64().unwrap() - 3.20).abs() < 1e-5);
    assert!((o["clamped"].as_f64().unwrap() - 2.70).abs() < 1e-5);
}
