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

/// The paper's two onsets, conicity and gear ratio fitted (the command docs/model.md runs),
/// once for the tests below: its JSON, its text, and the config it writes.
struct PaperFit {
    json: Value,
    text: String,
    config: std::path::PathBuf,
}

const PAPER_FIT: [&str; 6] = [
    "--parameter",
    "wheelset.conicity=0.03..0.06",
    "--parameter",
    "gimbal.gear-ratio=5..9",
    "--curve-points",
    "0",
];

fn paper_fit() -> &'static PaperFit {
    static FIT: std::sync::OnceLock<PaperFit> = std::sync::OnceLock::new();
    FIT.get_or_init(|| {
        let config = common::temp("paper-fit.toml");
        let path = config.to_str().unwrap().to_string();
        let mut args = [&PAPER[..], &PAPER_FIT[..]].concat();
        args.extend(["--write-config", &path]);
        let json = fit(&args);
        let mut all = vec!["analyze", "identify"];
        all.extend_from_slice(&PAPER);
        all.extend_from_slice(&PAPER_FIT);
        let out = output(RIG_SIM, &all);
        assert!(out.status.success(), "{}", stderr(&out));
        PaperFit {
            json,
            text: String::from_utf8(out.stdout).unwrap(),
            config,
        }
    })
}

/// The text's line that contains `needle` (panics naming the text if none).
fn line_with<'a>(text: &'a str, needle: &str) -> &'a str {
    text.lines()
        .find(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("no line with {needle:?} in:\n{text}"))
}

/// The number that starts right after `after` in `line`.
fn number_after(line: &str, after: &str) -> f64 {
    let rest = &line[line
        .find(after)
        .unwrap_or_else(|| panic!("{after:?} not in {line:?}"))
        + after.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+'))
        .unwrap_or(rest.len());
    // A range "1.22-1.56": its first number.
    let token = &rest[..end];
    let first = token
        .char_indices()
        .skip(1)
        .find(|&(_, c)| c == '-')
        .map_or(token, |(i, _)| &token[..i]);
    first
        .parse()
        .unwrap_or_else(|_| panic!("no number after {after:?} in {line:?}"))
}

/// The fit to the paper's onsets is not unique: the yaw frequency about 1.4 % lower (with its
/// own gear ratio), or kx/ky about 6.6 % higher, in place of the conicity, reproduces both
/// onsets as well, by the closed form and numpy too. The old text said "one optimum
/// reproduces the data" and nothing else.
#[test]
fn the_papers_onsets_are_reproduced_as_well_by_the_yaw_frequency_or_kx_ky() {
    let p = paper_fit();
    let v = &p.json;
    assert_eq!(v["reproduced"], true, "{v:#}");
    let alternatives = v["alternatives"].as_array().unwrap();
    let of = |key: &str| {
        alternatives
            .iter()
            .find(|a| a["parameter"] == key)
            .unwrap_or_else(|| panic!("no alternative {key}: {v:#}"))
    };
    let cases = [
        ("wheelset.yaw-frequency-rad-s", -0.03, -0.005),
        ("wheelset.creep-longitudinal-n", 0.03, 0.12),
    ];
    for (key, lo, hi) in cases {
        let a = of(key);
        assert_eq!(a["replaces"], "wheelset.conicity", "{a:#}");
        assert_eq!(a["reproduced"], true, "{a:#}");
        let solutions = a["solutions"].as_array().unwrap();
        assert_eq!(solutions.len(), 1, "{a:#}");
        let s = &solutions[0];
        let values = numbers(&s["values"]);
        let change = s["relative_change"].as_f64().unwrap();
        assert!((lo..=hi).contains(&change), "{key}: {change}");
        let config = a["config"].as_f64().unwrap();
        assert!(
            (values[0] / config - 1.0 - change).abs() < 1e-12,
            "{key}: {values:?} against {config}"
        );
        // The conicity stays the config's: the closed form and numpy at the alternative's
        // values reproduce both onsets.
        let o = oracle(&[
            format!("{key}={}", values[0]),
            format!("gimbal.gear-ratio={}", values[1]),
        ]);
        let clamped = o["clamped"].as_f64().unwrap();
        let free = o["free_wheelset"].as_f64().unwrap();
        assert!(
            (clamped - 2.70).abs() < 1e-6,
            "{key}: closed form {clamped}"
        );
        assert!((free - 3.20).abs() < 1e-6, "{key}: numpy {free}");
        // The text says it, with the same change.
        let header = line_with(&p.text, key);
        assert!(
            header.contains("in place of wheelset.conicity")
                && header.contains("reproduces the data within the combined sigma"),
            "{header}"
        );
        let answer = line_with(&p.text, &format!("answer 1: {key} "));
        let said = number_after(answer, &format!("answer 1: {key} "));
        assert!(
            (said - 100.0 * change).abs() < 0.006,
            "{answer}: {said} % vs {change}"
        );
    }
    // The yaw frequency: about -1.4 %, as the review found (gear ratio about 7.39).
    let yaw = of("wheelset.yaw-frequency-rad-s")["solutions"][0]["relative_change"]
        .as_f64()
        .unwrap();
    assert!((-0.016..=-0.013).contains(&yaw), "{yaw}");
    // kx alone moves kx/ky by as much.
    let kx = &of("wheelset.creep-longitudinal-n")["solutions"][0];
    let ratio = kx["creep_ratio_relative_change"].as_f64().unwrap();
    assert!(
        (ratio - kx["relative_change"].as_f64().unwrap()).abs() < 1e-12,
        "{kx:#}"
    );
    assert!(
        line_with(&p.text, "kx/ky +").contains("kx/ky +6."),
        "{}",
        p.text
    );
    assert!(
        p.text
            .contains("alternative explanations (other parameters that reproduce the same onsets):")
            && p.text.contains(
                "the onsets alone do not tell wheelset.conicity from wheelset.yaw-frequency-rad-s or wheelset.creep-longitudinal-n"
            ),
        "{}",
        p.text
    );
}

/// An alternative that cannot reach the data within its +-30 % says so: a clamped onset of
/// 2.2 m/s from the conicity; kx alone stops at its bound, where the closed form agrees with
/// the model's best and misses by many sigma, while the yaw frequency reaches it.
#[test]
fn an_alternative_that_cannot_reach_the_onset_says_it_does_not_reproduce() {
    let args = [
        "--critical-speed",
        "clamped=2.2",
        "--parameter",
        "wheelset.conicity=0.02..0.09",
        "--curve-points",
        "0",
    ];
    let v = fit(&args);
    assert_eq!(v["reproduced"], true, "{v:#}");
    let alternatives = v["alternatives"].as_array().unwrap();
    let kx = alternatives
        .iter()
        .find(|a| a["parameter"] == "wheelset.creep-longitudinal-n")
        .unwrap();
    assert_eq!(kx["reproduced"], false, "{kx:#}");
    let best = &kx["solutions"][0];
    assert_eq!(best["at_bound"][0], true, "{best:#}");
    let value = best["values"][0].as_f64().unwrap();
    let model = best["predicted"][0].as_f64().unwrap();
    let o = oracle(&[format!("wheelset.creep-longitudinal-n={value}")]);
    let closed = o["clamped"].as_f64().unwrap();
    assert!(
        (model - closed).abs() < 1e-6,
        "{model} vs closed form {closed}"
    );
    assert!(closed > 2.2 + 0.1, "{closed}");
    let yaw = alternatives
        .iter()
        .find(|a| a["parameter"] == "wheelset.yaw-frequency-rad-s")
        .unwrap();
    assert_eq!(yaw["reproduced"], true, "{yaw:#}");
    let mut all = vec!["analyze", "identify"];
    all.extend_from_slice(&args);
    let out = output(RIG_SIM, &all);
    let text = String::from_utf8(out.stdout).unwrap();
    let line = line_with(
        &text,
        "wheelset.creep-longitudinal-n (kx, so kx/ky) in place of",
    );
    assert!(line.contains("does not reproduce"), "{line}");
    assert!(
        line_with(&text, "the onsets alone do not tell")
            .ends_with("from wheelset.yaw-frequency-rad-s: it reproduces them as well"),
        "{text}"
    );
}

/// The standard errors weigh each critical speed with the measurement's sigma and the assumed
/// onset-definition sigma (0.03 m/s) together: sqrt(0.01^2 + 0.03^2) / 0.01 = 3.16 times the
/// measurement's alone, which the text prints beside them, labelled. The old text printed
/// the measurement's alone (+/- 0.118 for the gear ratio) as the answer's error.
#[test]
fn standard_errors_include_the_onset_definition_sigma() {
    let p = paper_fit();
    let v = &p.json;
    assert_eq!(v["onset_definition_sigma_m_s"].as_f64(), Some(0.03));
    let want = (0.01f64.powi(2) + 0.03f64.powi(2)).sqrt() / 0.01;
    let s = &v["solutions"][0];
    let combined = numbers(&s["standard_errors"]);
    let measurement = numbers(&s["measurement_only_standard_errors"]);
    for (c, m) in combined.iter().zip(&measurement) {
        assert!((c / m / want - 1.0).abs() < 0.05, "{c} / {m} vs {want}");
    }
    // The measurement's alone are the old answer's: +/- 0.118 on the gear ratio.
    assert!((measurement[1] - 0.118).abs() < 0.002, "{measurement:?}");
    let line = line_with(&p.text, "gimbal.gear-ratio  ");
    assert!(
        line.contains(&format!(
            "+/- {:.4} (measurement 0.01 m/s alone: +/- {:.4})",
            combined[1], measurement[1]
        )),
        "{line}"
    );
    assert!(
        p.text.contains("onset definition: +/- 0.03 m/s ASSUMED"),
        "{}",
        p.text
    );
    // With no onset-definition sigma the two are one (the old errors).
    let mut args = [&PAPER[..], &PAPER_FIT[..]].concat();
    args.extend(["--onset-definition-sigma", "0"]);
    let zero = fit(&args);
    let s0 = &zero["solutions"][0];
    let (a, b) = (
        numbers(&s0["standard_errors"]),
        numbers(&s0["measurement_only_standard_errors"]),
    );
    for ((a, b), m) in a.iter().zip(&b).zip(&measurement) {
        assert!(
            (a - b).abs() <= 1e-9 * b && (b - m).abs() <= 1e-6 * m,
            "{a} {b} {m}"
        );
    }
}

/// The calibrated model's gimbal-mode growth below its free boundary is said: the fitted
/// conicity and gear ratio predict a gimbal island from about 1.22 m/s, which the paper's rig
/// did not show; numpy (tools/crosscheck_by_mode.py on the written config) finds the same
/// intervals. The old text said nothing of it.
#[test]
fn the_fitted_models_gimbal_island_is_said_as_numpy_finds_it() {
    let p = paper_fit();
    let s = &p.json["solutions"][0];
    let below = s["predicted_gimbal_below"].as_array().unwrap();
    assert!(!below.is_empty(), "{s:#}");
    let first = below[0]["from_m_s"].as_f64().unwrap();
    assert!((1.15..=1.35).contains(&first), "{below:?}");
    let line = line_with(&p.text, "the fitted model predicts gimbal-mode growth at ");
    let said = number_after(line, "gimbal-mode growth at ");
    assert!((said - first).abs() < 0.006, "{line}: {said} vs {first}");
    assert!(line.ends_with("the paper's rig did not show it"), "{line}");
    assert!(line.contains("removed by"), "{line}");
    let gear = s["values"][1].as_f64().unwrap();
    let out = Command::new("python3")
        .arg("tools/crosscheck_by_mode.py")
        .args(["--config", p.config.to_str().unwrap()])
        .args(["--gear-ratio", &gear.to_string(), "--damping-factor"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 must be installed (the README's test command installs it)");
    assert!(out.status.success(), "numpy oracle: {}", stderr(&out));
    let numpy: Value = serde_json::from_slice(&out.stdout).expect("oracle JSON");
    let boundary = numpy[0]["wheelset_boundary_m_s"].as_f64().unwrap();
    assert!(
        (boundary - 3.20).abs() < 1e-6,
        "numpy's boundary {boundary}"
    );
    let want: Vec<&Value> = numpy[0]["intervals"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|i| i.get("below_boundary"))
        .collect();
    assert_eq!(below.len(), want.len(), "{below:?} vs numpy {want:?}");
    for (g, w) in below.iter().zip(want) {
        for key in ["from_m_s", "to_m_s"] {
            let (a, b) = (g[key].as_f64().unwrap(), w[key].as_f64().unwrap());
            assert!((a - b).abs() < 1e-6, "{key}: {a} vs numpy {b}");
        }
        let (a, b) = (
            g["e_folding_s"].as_f64().unwrap(),
            w["e_folding_s"].as_f64().unwrap(),
        );
        assert!((a / b - 1.0).abs() < 1e-5, "e-folding {a} vs numpy {b}");
        let (a, b) = (
            g["removing_damping_factor"].as_f64().unwrap(),
            w["removing_damping_factor"].as_f64().unwrap(),
        );
        assert!(
            (a / b - 1.0).abs() < 1e-4,
            "damping factor {a} vs numpy {b}"
        );
    }
}

/// A fitted model with no gimbal-mode growth below its boundary says so (the config's gear
/// ratio 6, the conicity fitted to a free onset of 3.10 m/s), and numpy finds none there.
#[test]
fn a_fitted_model_without_gimbal_growth_below_its_boundary_says_so() {
    let args = [
        "--critical-speed",
        "free=3.10",
        "--parameter",
        "wheelset.conicity=0.03..0.06",
        "--curve-points",
        "0",
    ];
    let v = fit(&args);
    assert_eq!(v["reproduced"], true, "{v:#}");
    assert_eq!(
        v["solutions"][0]["predicted_gimbal_below"],
        serde_json::json!([]),
        "{v:#}"
    );
    let conicity = v["solutions"][0]["values"][0].as_f64().unwrap();
    let config = common::temp("free-3.10.toml");
    std::fs::write(
        &config,
        common::shipped_config_with(&[(
            "conicity = 0.0466 ",
            &format!("conicity = {conicity:?} "),
        )]),
    )
    .unwrap();
    let out = Command::new("python3")
        .arg("tools/crosscheck_by_mode.py")
        .args(["--config", config.to_str().unwrap(), "--gear-ratio", "6"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3");
    assert!(out.status.success(), "numpy oracle: {}", stderr(&out));
    let numpy: Value = serde_json::from_slice(&out.stdout).expect("oracle JSON");
    let boundary = numpy[0]["wheelset_boundary_m_s"].as_f64().unwrap();
    assert!(
        (boundary - 3.10).abs() < 1e-6,
        "numpy's boundary {boundary}"
    );
    assert!(
        numpy[0]["intervals"]
            .as_array()
            .unwrap()
            .iter()
            .all(|i| i.get("below_boundary").is_none()),
        "{numpy}"
    );
    let mut all = vec!["analyze", "identify"];
    all.extend_from_slice(&args);
    let out = output(RIG_SIM, &all);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("  the fitted model predicts no gimbal-mode growth below its boundary\n"),
        "{text}"
    );
}
