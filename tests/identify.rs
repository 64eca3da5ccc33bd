//! `rig-sim analyze identify` held to things outside it: recordings the daemon itself made
//! from a config with three parameters moved (the realistic laser chain on: noise, a 2 ms
//! response time, a 16-bit ADC; each run its own noise seed), fitted from the unmoved config;
//! the standard errors against the spread of 20 repetitions with other noise; an independent
//! fit in scipy (tools/identify_oracle.py, written from docs/model.md's equations); a pair the
//! clamped model sees only as a ratio; bad recordings named by file, line and column.

mod common;

use common::{RIG_SIM, output, shipped_config_with, stderr, temp};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Stdio;

/// The moved parameters: +15 %, -20 %, +20 % of the shipped config's.
const TRUTH: [(&str, &str, &str, f64); 3] = [
    (
        "wheelset.conicity",
        "conicity = 0.0466",
        "conicity = 0.05359",
        0.05359,
    ),
    (
        "wheelset.creep-lateral-n",
        "creep-lateral-n = 4257",
        "creep-lateral-n = 3405.6",
        3405.6,
    ),
    (
        "wheelset.creep-longitudinal-n",
        "creep-longitudinal-n = 5322",
        "creep-longitudinal-n = 6386.4",
        6386.4,
    ),
];
/// The laser chain of a real sensor (docs/model.md, "Sensors").
const CHAIN: [(&str, &str); 2] = [
    ("response-time-s = 0.0 ", "response-time-s = 0.002 "),
    ("adc-bits = 0 ", "adc-bits = 16 "),
];
const SPEEDS: [&str; 3] = ["2.0", "2.3", "2.5"];
const LINEAR: [(&str, &str); 2] = [
    ("flange = true ", "flange = false "),
    ("creep-saturation = true ", "creep-saturation = false "),
];

fn config(name: &str, moved: bool, extra: &[(&str, &str)], seed: Option<u64>) -> PathBuf {
    let mut changes: Vec<(String, String)> = CHAIN
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    if moved {
        changes.extend(
            TRUTH
                .iter()
                .map(|(_, a, b, _)| (a.to_string(), b.to_string())),
        );
    }
    changes.extend(extra.iter().map(|(a, b)| (a.to_string(), b.to_string())));
    if let Some(s) = seed {
        changes.push(("noise-seed = 1 ".into(), format!("noise-seed = {s} ")));
    }
    let pairs: Vec<(&str, &str)> = changes
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let path = temp(name);
    std::fs::write(&path, shipped_config_with(&pairs)).unwrap();
    path
}

/// Kick decays (1 mm, gimbal clamped) at SPEEDS, each with its own noise seed.
fn recordings(tag: &str, seed: u64, seconds: &str, extra: &[(&str, &str)]) -> Vec<PathBuf> {
    SPEEDS
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let cfg = config(
                &format!("{tag}-truth-{seed}-{i}.toml"),
                true,
                extra,
                Some(100 * seed + i as u64),
            );
            let dir = temp(&format!("{tag}-run-{seed}-{i}"));
            let inst = common::instance(&format!("{tag}{seed}x{i}"));
            common::record_kick(&inst, &cfg, v, "locked", seconds, &dir);
            dir
        })
        .collect()
}

fn identify(config: &Path, runs: &[PathBuf], extra: &[&str]) -> Value {
    let mut args = vec![
        "analyze",
        "identify",
        "--config",
        config.to_str().unwrap(),
        "--json",
    ];
    args.extend(runs.iter().map(|r| r.to_str().unwrap()));
    args.extend(extra);
    let out = output(RIG_SIM, &args);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn fitted(v: &Value, key: &str) -> (f64, Option<f64>) {
    let p = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["key"] == key)
        .unwrap();
    (p["fitted"].as_f64().unwrap(), p["standard_error"].as_f64())
}

/// Each parameter of `decoded` within `within_se` of `direct`'s standard error, and each
/// recording with as many samples.
fn assert_same_fit(direct: &Value, decoded: &Value, within_se: f64, what: &str) {
    for (key, ..) in TRUTH {
        let (a, se) = fitted(direct, key);
        let (b, _) = fitted(decoded, key);
        assert!(
            (a - b).abs() <= within_se * se.unwrap(),
            "{what}, {key}: {b} from the log against {a} from samples.csv (se {se:?})"
        );
    }
    for (r, d) in direct["recordings"]
        .as_array()
        .unwrap()
        .iter()
        .zip(decoded["recordings"].as_array().unwrap())
    {
        assert_eq!(r["samples"], d["samples"], "{what}");
    }
}

/// `analyze identify` of one recording that must be refused: its error, which names the file.
fn refusal(config: &Path, log: &Path) -> String {
    let out = output(
        RIG_SIM,
        &[
            "analyze",
            "identify",
            "--config",
            config.to_str().unwrap(),
            log.to_str().unwrap(),
        ],
    );
    assert!(!out.status.success(), "{} was not refused", log.display());
    stderr(&out)
}

/// The suite's short form of the noise study: 6 seeds. The spread of 6 fits estimates the true
/// one only to about 30 % (a standard deviation from 5 degrees of freedom), so the reported
/// standard errors must lie within a factor 2 of it; the 20-seed study below holds them to 1.5.
#[test]
fn the_truth_is_recovered_within_its_standard_errors_and_they_hold_over_6_noise_seeds() {
    noise_study(6, 2.0);
}

/// The long form (opt-in: `cargo test --release --test identify -- --ignored`): 20 seeds, the
/// spread within a factor 1.5 of the reported standard errors.
#[test]
#[ignore = "the long statistical study: cargo test --release --test identify -- --ignored"]
fn the_truth_is_recovered_within_its_standard_errors_and_they_hold_over_20_noise_seeds() {
    noise_study(20, 1.5);
}

/// Fits `seeds` recordings that differ only in their noise: the first recovers the truth within
/// 3 standard errors and 2 %, every residual is the laser's noise, and the spread of the fitted
/// values lies within a factor `factor` of the mean reported standard error.
fn noise_study(seeds: u64, factor: f64) {
    let base = config(&format!("id{seeds}s-base.toml"), false, &[], None);
    let mut values = vec![Vec::new(); 3];
    let mut errors = vec![Vec::new(); 3];
    for seed in 1..=seeds {
        let runs = recordings(&format!("id{seeds}s"), seed, "6", &[]);
        let fit = identify(&base, &runs, &["--starts", "1"]);
        for (i, (key, _, _, truth)) in TRUTH.iter().enumerate() {
            let (v, se) = fitted(&fit, key);
            let se = se.unwrap_or_else(|| panic!("{key}: no standard error"));
            if seed == 1 {
                assert!(
                    (v - truth).abs() <= 3.0 * se,
                    "{key}: {v} is {} standard errors ({se}) from {truth}",
                    (v - truth).abs() / se
                );
                assert!(
                    (v - truth).abs() <= 0.02 * truth.abs(),
                    "{key}: {v} beyond 2 % of {truth}"
                );
            }
            values[i].push(v);
            errors[i].push(se);
        }
        for r in fit["recordings"].as_array().unwrap() {
            // The laser's noise is 2 um: the residual is the noise, nothing left of the model.
            let rms = r["residual_rms_m"].as_f64().unwrap();
            assert!(
                (1.8e-6..2.3e-6).contains(&rms),
                "{}: residual RMS {rms}",
                r["name"]
            );
        }
    }
    for (i, (key, ..)) in TRUTH.iter().enumerate() {
        let n = values[i].len() as f64;
        let mean = values[i].iter().sum::<f64>() / n;
        let spread = (values[i].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let reported = errors[i].iter().sum::<f64>() / n;
        let ratio = spread / reported;
        println!(
            "{key}: spread over {seeds} seeds {spread:.4e}, mean reported standard error {reported:.4e}, ratio {ratio:.3}"
        );
        assert!(
            (1.0 / factor..=factor).contains(&ratio),
            "{key}: spread {spread} against reported {reported} (ratio {ratio}, allowed 1/{factor}..{factor})"
        );
    }
}

#[test]
fn an_independent_scipy_fit_finds_the_same_optimum() {
    let base = config("id-oracle-base.toml", false, &LINEAR, None);
    let runs = recordings("ido", 1, "6", &LINEAR);
    let fit = identify(&base, &runs, &["--starts", "1"]);
    let mut args = vec![
        "tools/identify_oracle.py".to_string(),
        base.display().to_string(),
    ];
    args.extend(runs.iter().map(|r| r.display().to_string()));
    let out = std::process::Command::new("python3")
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let oracle: Value = serde_json::from_slice(&out.stdout).unwrap();
    for (key, ..) in TRUTH {
        let (v, se) = fitted(&fit, key);
        let o = oracle[key].as_f64().unwrap();
        let se = se.unwrap();
        println!(
            "{key}: rig-sim {v:.8e}, scipy {o:.8e}, difference {:.3} standard errors",
            (v - o) / se
        );
        assert!(
            (v - o).abs() <= 0.1 * se,
            "{key}: rig-sim {v}, scipy {o} (se {se})"
        );
    }
}

#[test]
fn a_ratio_the_clamped_model_sees_alone_is_not_told_apart() {
    // Clamped, gamma_e and r0 enter only as gamma_e / r0 (docs/model.md, "Equations").
    let pair =
        "[[identify.parameter]]\nkey = \"wheelset.rolling-radius-m\"\nfrom = 0.03\nto = 0.045\n";
    let text = std::fs::read_to_string(config("id-pair-0.toml", false, &LINEAR, None)).unwrap()
        + "\n"
        + pair;
    let base = temp("id-pair.toml");
    std::fs::write(&base, text).unwrap();
    let runs = recordings("idp", 1, "4", &LINEAR);
    let mut args = vec![
        "analyze",
        "identify",
        "--config",
        base.to_str().unwrap(),
        "--starts",
        "1",
    ];
    args.extend(runs.iter().map(|r| r.to_str().unwrap()));
    let out = output(RIG_SIM, &args);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", stderr(&out));
    let line = text
        .lines()
        .find(|l| l.starts_with("cannot be told apart:"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        line.contains("wheelset.conicity") && line.contains("wheelset.rolling-radius-m"),
        "{line}"
    );
    assert!(!line.contains("creep"), "{line}");
    let fit = identify(&base, &runs, &["--starts", "1"]);
    assert_eq!(fitted(&fit, "wheelset.conicity").1, None);
    assert_eq!(fitted(&fit, "wheelset.rolling-radius-m").1, None);
    assert!(fitted(&fit, "wheelset.creep-lateral-n").1.is_some());
}

#[test]
fn bad_recordings_are_named_by_file_line_and_column() {
    let good: String = (0..20)
        .map(|k| format!("{},{:.3},0.001,2.0\n", k, k as f64 * 0.001))
        .collect();
    let map = temp("id-map.toml");
    std::fs::write(
        &map,
        "time = { column = \"t\", unit = \"s\" }\nlaser-y = { column = \"lat\", unit = \"mm\" }\nroller-speed = { column = \"v\", unit = \"m/s\" }\ngimbal = \"clamped\"\n",
    )
    .unwrap();
    let cases: [(&str, String, &str); 5] = [
        (
            "missing.csv",
            format!("n,t,x,v\n{good}"),
            "missing.csv:1: no column \"lat\"",
        ),
        (
            "nan.csv",
            format!(
                "n,t,lat,v\n{}",
                good.replacen("5,0.005,0.001", "5,0.005,NaN", 1)
            ),
            "nan.csv:7: column \"lat\": NaN is not finite",
        ),
        (
            "back.csv",
            format!("n,t,lat,v\n{}", good.replacen("9,0.009", "9,0.007", 1)),
            "back.csv:11: column \"t\": time 0.007 s does not advance",
        ),
        (
            "text.csv",
            format!(
                "n,t,lat,v\n{}",
                good.replacen("3,0.003,0.001,2.0", "3,0.003,0.001,fast", 1)
            ),
            "text.csv:5: column \"v\": \"fast\" is not a number",
        ),
        (
            "gap.csv",
            format!("n,t,lat,v\n{}", good.replacen("12,0.012", "12,0.0125", 1)),
            "gap.csv:14: column \"t\": a step of",
        ),
    ];
    for (name, text, want) in cases {
        let path = temp(name);
        std::fs::write(&path, text).unwrap();
        let out = output(
            RIG_SIM,
            &[
                "analyze",
                "identify",
                "--map",
                map.to_str().unwrap(),
                path.to_str().unwrap(),
            ],
        );
        let err = stderr(&out);
        assert!(!out.status.success() && err.contains(want), "{name}: {err}");
    }
    let bad_unit = temp("id-map-inch.toml");
    std::fs::write(
        &bad_unit,
        std::fs::read_to_string(&map)
            .unwrap()
            .replace("\"mm\"", "\"inch\""),
    )
    .unwrap();
    let path = temp("ok.csv");
    std::fs::write(&path, format!("n,t,lat,v\n{good}")).unwrap();
    let out = output(
        RIG_SIM,
        &[
            "analyze",
            "identify",
            "--map",
            bad_unit.to_str().unwrap(),
            path.to_str().unwrap(),
        ],
    );
    assert!(stderr(&out).contains("ok.csv:1: column \"lat\": unit \"inch\" does not convert to a length (one of m, mm, um)"), "{}", stderr(&out));
    // The config's list: a key no fit can vary, and bounds that leave out the start.
    for (edit, want) in [
        (
            (
                "key = \"wheelset.conicity\"\nfrom = 0.02",
                "key = \"wheelset.colour\"\nfrom = 0.02",
            ),
            "identify.parameter[0].key",
        ),
        (
            ("from = 0.02\nto = 0.1", "from = 0.06\nto = 0.1"),
            "the bounds must hold the start, the config's 0.0466",
        ),
    ] {
        let cfg = temp("id-badcfg.toml");
        std::fs::write(&cfg, shipped_config_with(&[edit])).unwrap();
        let out = output(
            RIG_SIM,
            &[
                "analyze",
                "identify",
                "--config",
                cfg.to_str().unwrap(),
                path.to_str().unwrap(),
            ],
        );
        assert!(
            !out.status.success() && stderr(&out).contains(want),
            "{}",
            stderr(&out)
        );
    }
    // The modal route: a reading that does not oscillate, and a speed that is not constant.
    let ramp: String = (0..20)
        .map(|k| {
            format!(
                "{k},{:.3},0.001,{:.2}\n",
                k as f64 * 0.001,
                2.0 + 0.01 * k as f64
            )
        })
        .collect();
    let ramp_path = temp("ramp.csv");
    std::fs::write(&ramp_path, format!("n,t,lat,v\n{ramp}")).unwrap();
    for (run, want) in [
        (&path, "0 crossings of its mean: not an oscillating decay"),
        (
            &ramp_path,
            "the roller speed varies from 2.0000 to 2.1900 m/s",
        ),
    ] {
        let out = output(
            RIG_SIM,
            &[
                "analyze",
                "identify",
                "--modal",
                "--starts",
                "1",
                "--map",
                map.to_str().unwrap(),
                run.to_str().unwrap(),
            ],
        );
        assert!(
            !out.status.success() && stderr(&out).contains(want),
            "{}",
            stderr(&out)
        );
    }
}

#[test]
fn the_written_config_keeps_the_file_and_holds_the_fitted_values() {
    let base = config("id-write-base.toml", false, &[], None);
    let runs = recordings("idw", 1, "3", &[]);
    let written = temp("id-written.toml");
    let plots = temp("id-plots");
    let fit = identify(
        &base,
        &runs,
        &[
            "--starts",
            "1",
            "--write-config",
            written.to_str().unwrap(),
            "--plots",
            plots.to_str().unwrap(),
        ],
    );
    let text = std::fs::read_to_string(&written).unwrap();
    let before = std::fs::read_to_string(&base).unwrap();
    // Only the three fitted lines differ; their comments stay.
    let changed: Vec<(&str, &str)> = before
        .lines()
        .zip(text.lines())
        .filter(|(a, b)| a != b)
        .collect();
    assert_eq!(changed.len(), 3, "{changed:?}");
    assert_eq!(before.lines().count(), text.lines().count());
    let table: toml::Table = toml::from_str(&text).unwrap();
    for (key, ..) in TRUTH {
        let (section, name) = key.split_once('.').unwrap();
        let (v, _) = fitted(&fit, key);
        assert_eq!(table[section][name].as_float().unwrap(), v, "{key}");
    }
    assert!(
        text.contains("conicity = ") && text.contains("# gamma_e, paper table"),
        "{text}"
    );
    // The written config identifies the same recordings at its own values.
    let again = identify(&written, &runs, &["--starts", "1"]);
    for (key, ..) in TRUTH {
        let (a, se) = fitted(&again, key);
        assert!(
            (a - fitted(&fit, key).0).abs() < 0.01 * se.unwrap(),
            "{key}"
        );
    }
    for i in 1..=3 {
        let svg = std::fs::read_to_string(plots.join(format!("identify-{i}.svg"))).unwrap();
        assert!(
            svg.contains("class=\"measured\"") && svg.contains("class=\"fitted\""),
            "plot {i}"
        );
    }
}

/// Any real-valued config key (here the laser's measuring point ahead of the axle) and the
/// creep law's scale (`fit.creep-scale`, both coefficients at once) are fitted like the
/// variable keys, from `--parameter` instead of the config's list, and `--write-config`
/// writes each where the file keeps it; the creep scale's bounds linear instead of log give
/// the same values and standard errors.
#[test]
fn a_plain_config_key_and_the_creep_scale_are_fitted_and_written() {
    const OFFSET: [(&str, &str); 1] = [("measuring-offset-m = 0.0 ", "measuring-offset-m = 0.02 ")];
    let runs = recordings("idk", 1, "6", &OFFSET);
    // From the truth with the conicity back at the table's, the creep scaled by 1 / 1.25 and
    // the measuring point on the axle.
    let base = config(
        "idk-base.toml",
        true,
        &[
            ("conicity = 0.05359", "conicity = 0.0466"),
            ("creep-lateral-n = 3405.6", "creep-lateral-n = 2724.48"),
            (
                "creep-longitudinal-n = 6386.4",
                "creep-longitudinal-n = 5109.12",
            ),
        ],
        None,
    );
    let written = temp("idk-written.toml");
    let fit = identify(
        &base,
        &runs,
        &[
            "--starts",
            "1",
            "--parameter",
            "wheelset.conicity=0.02..0.1",
            "--parameter",
            "fit.creep-scale=0.25..4:log",
            "--parameter",
            "laser.measuring-offset-m=-0.05..0.05",
            "--write-config",
            written.to_str().unwrap(),
        ],
    );
    for (key, truth) in [
        ("wheelset.conicity", 0.05359),
        ("fit.creep-scale", 1.25),
        ("laser.measuring-offset-m", 0.02),
    ] {
        let (v, se) = fitted(&fit, key);
        let se = se.unwrap_or_else(|| panic!("{key}: no standard error: {fit:#}"));
        assert!(
            (v - truth).abs() <= 3.0 * se && (v - truth).abs() <= 0.02 * truth,
            "{key}: {v} +/- {se} against {truth}"
        );
    }
    // The same fit with the creep scale's bounds linear and wider: the same optimum and the
    // same standard errors in the parameters' own units (within 5 %), whatever coordinates
    // the bounds give the fit.
    let linear = identify(
        &base,
        &runs,
        &[
            "--starts",
            "1",
            "--parameter",
            "wheelset.conicity=0.02..0.1",
            "--parameter",
            "fit.creep-scale=0.1..10",
            "--parameter",
            "laser.measuring-offset-m=-0.05..0.05",
        ],
    );
    for key in [
        "wheelset.conicity",
        "fit.creep-scale",
        "laser.measuring-offset-m",
    ] {
        let ((a, se_a), (b, se_b)) = (fitted(&fit, key), fitted(&linear, key));
        let (se_a, se_b) = (se_a.unwrap(), se_b.unwrap());
        assert!(
            (se_b / se_a - 1.0).abs() <= 0.05 && (a - b).abs() <= 0.1 * se_a,
            "{key}: log bounds {a} +/- {se_a}, linear {b} +/- {se_b}"
        );
    }
    let text = std::fs::read_to_string(&written).unwrap();
    let toml: toml::Table = text.parse().unwrap();
    let (scale, _) = fitted(&fit, "fit.creep-scale");
    let (offset, _) = fitted(&fit, "laser.measuring-offset-m");
    assert_eq!(toml["laser"]["measuring-offset-m"].as_float(), Some(offset));
    let lateral = toml["wheelset"]["creep-lateral-n"].as_float().unwrap();
    assert!(
        (lateral - 2724.48 * scale).abs() < 1e-6 * lateral,
        "{lateral}"
    );
}

/// The modal route (`--modal`) on the linear plant's decays: each recording's damped sinusoid
/// equal to scipy's curve_fit of the same model (tools/modal_oracle.py), and within 4 of its
/// standard errors of the truth's eigenvalue by numpy; the parameters fitted to those modes
/// within 3 standard errors and 1 % of the truth, and of the output-error fit.
#[test]
fn the_modal_route_matches_scipy_and_the_truths_eigenvalues() {
    let base = config("idm-base.toml", false, &LINEAR, None);
    let runs = recordings("idm", 1, "6", &LINEAR);
    let fit = identify(&base, &runs, &["--starts", "1", "--modal", "--from", "0.5"]);
    let modal = &fit["modal"];
    let truth = temp("idm-truth-1-0.toml");
    let mut args = vec![
        "tools/modal_oracle.py".to_string(),
        "--from".into(),
        "0.5".into(),
        "--truth".into(),
        truth.display().to_string(),
    ];
    args.extend(runs.iter().map(|r| r.display().to_string()));
    let out = std::process::Command::new("python3")
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 (the README's test command installs it)");
    assert!(out.status.success(), "modal oracle: {}", stderr(&out));
    let oracle: Value = serde_json::from_slice(&out.stdout).unwrap();
    for (r, o) in modal["runs"]
        .as_array()
        .unwrap()
        .iter()
        .zip(oracle.as_array().unwrap())
    {
        let m = &r["measured"];
        for (ours, se, theirs, truth) in [
            (
                "sigma_per_s",
                "sigma_se_per_s",
                "sigma_per_s",
                "truth_sigma_per_s",
            ),
            (
                "omega_rad_s",
                "omega_se_rad_s",
                "omega_rad_s",
                "truth_omega_rad_s",
            ),
        ] {
            let (v, se) = (m[ours].as_f64().unwrap(), m[se].as_f64().unwrap());
            let scipy = o[theirs].as_f64().unwrap();
            let truth = o[truth].as_f64().unwrap();
            assert!(
                (v - scipy).abs() <= 1e-7 * v.abs().max(1.0),
                "{}: {ours} {v} against scipy's {scipy}",
                r["name"]
            );
            assert!(
                (v - truth).abs() <= 4.0 * se,
                "{}: {ours} {v} +/- {se} against the truth's eigenvalue {truth}",
                r["name"]
            );
        }
    }
    for (i, (key, _, _, truth)) in TRUTH.iter().enumerate() {
        assert_eq!(modal["keys"][i], *key);
        let v = modal["values"][i].as_f64().unwrap();
        let se = modal["standard_errors"][i]
            .as_f64()
            .unwrap_or_else(|| panic!("{key}: no modal standard error"));
        assert!(
            (v - truth).abs() <= 3.0 * se && (v - truth).abs() <= 0.01 * truth,
            "{key}: modal {v} +/- {se} against {truth}"
        );
        let (oe, oe_se) = fitted(&fit, key);
        let combined = se.hypot(oe_se.unwrap());
        assert!(
            (v - oe).abs() <= 3.0 * combined,
            "{key}: modal {v} against output error {oe} ({combined})"
        );
    }
}

/// A free gimbal's angle in samples.csv (the gimbal sensor an encoder: 1e-5 rad steps, 2e-5 rad
/// noise) is a second measured channel: the gimbal's damping and frequency, moved +28 % and
/// -6 %, come back within 3 standard errors and 2 % of the truth, and much better determined
/// than from the laser alone (the same files through a `--map` without `gimbal-xi`).
#[test]
fn the_gimbal_channel_determines_the_gimbal() {
    let sensor = [
        ("model = \"truth\"", "model = \"encoder\""),
        ("noise-sigma-rad = 0.0 ", "noise-sigma-rad = 2e-5 "),
        ("resolution-rad = 1e-4 ", "resolution-rad = 1e-5 "),
    ];
    let mut moved = sensor.to_vec();
    moved.extend([
        (
            "gimbal-damping-coefficient = 0.00813 ",
            "gimbal-damping-coefficient = 0.0104 ",
        ),
        (
            "gimbal-frequency-rad-s = 6.2832 ",
            "gimbal-frequency-rad-s = 5.9 ",
        ),
    ]);
    let truth = temp("idx-truth.toml");
    std::fs::write(&truth, shipped_config_with(&moved)).unwrap();
    let base = temp("idx-base.toml");
    std::fs::write(&base, shipped_config_with(&sensor)).unwrap();
    let runs: Vec<PathBuf> = free_runs(&truth, "idx", "6", &["2.0", "2.6"])
        .iter()
        .map(|d| d.join("samples.csv"))
        .collect();
    let params = [
        "--starts",
        "1",
        "--parameter",
        "gyro.gimbal-damping-coefficient=0.001..0.1:log",
        "--parameter",
        "gyro.gimbal-frequency-rad-s=5..7.5",
    ];
    let with = identify(&base, &runs, &params);
    assert!(with["xi_weight_m_rad"].as_f64().is_some(), "{with:#}");
    let map = temp("idx-map.toml");
    std::fs::write(
        &map,
        "time = { column = \"sim_time_s\", unit = \"s\" }\nlaser-y = { column = \"laser_y_m\", unit = \"m\" }\nroller-speed = { column = \"roller_speed_m_s\", unit = \"m/s\" }\ngimbal = \"free\"\n",
    )
    .unwrap();
    let mut laser_only = params.to_vec();
    laser_only.extend(["--map", map.to_str().unwrap()]);
    let without = identify(&base, &runs, &laser_only);
    assert!(without["xi_weight_m_rad"].is_null());
    for (key, truth) in [
        ("gyro.gimbal-damping-coefficient", 0.0104),
        ("gyro.gimbal-frequency-rad-s", 5.9),
    ] {
        let (v, se) = fitted(&with, key);
        let se = se.unwrap();
        assert!(
            (v - truth).abs() <= 3.0 * se && (v - truth).abs() <= 0.02 * truth,
            "{key}: {v} +/- {se} against {truth}"
        );
        let (_, alone) = fitted(&without, key);
        let alone = alone.unwrap();
        println!("{key}: standard error {se:.3e} with the gimbal's channel, {alone:.3e} without");
        assert!(
            se < alone / 5.0,
            "{key}: {se} with xi against {alone} without"
        );
    }
    // The same runs as candump logs (python cantools, config/rig.dbc: GIMBAL every tenth tick
    // as the rig sends it, its angle at 1e-4 rad steps): the angle is fitted where it was sent.
    let logs: Vec<PathBuf> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let log = temp(&format!("idx-{i}.log"));
            let out = std::process::Command::new("python3")
                .arg("tests/pyhelpers/candump_from_samples.py")
                .arg(r)
                .arg(&log)
                .arg("10")
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .expect("python3 with cantools");
            assert!(out.status.success(), "{}", stderr(&out));
            log
        })
        .collect();
    let decoded = identify(&base, &logs, &params);
    assert!(decoded["xi_weight_m_rad"].as_f64().is_some(), "{decoded:#}");
    for (key, truth) in [
        ("gyro.gimbal-damping-coefficient", 0.0104),
        ("gyro.gimbal-frequency-rad-s", 5.9),
    ] {
        let (v, se) = fitted(&decoded, key);
        let se = se.unwrap();
        let (_, alone) = fitted(&without, key);
        assert!(
            (v - truth).abs() <= 3.0 * se && (v - truth).abs() <= 0.02 * truth,
            "{key}: {v} +/- {se} from the logs against {truth}"
        );
        assert!(
            se < alone.unwrap(),
            "{key}: {se} from the logs against {alone:?} without xi"
        );
    }
}

/// candump logs as recordings: the daemon's runs turned into the rig's frames by python
/// cantools (tests/pyhelpers/candump_from_samples.py: config/rig.dbc's messages with their
/// 12-bit ticks, jittered timestamps, command frames mixed in), decoded through the config's
/// DBC and mapping, fit as the samples.csv they came from (within a twentieth of a standard
/// error: the DBC's 0.1 um laser resolution rounds the readings); a clamp that changes, a
/// lost frame and a bad line refused by file and line.
#[test]
fn candump_logs_fit_as_their_samples() {
    let base = config("idc-base.toml", false, &[], None);
    let runs = recordings("idc", 1, "6", &[]);
    let logs: Vec<PathBuf> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let log = temp(&format!("idc-{i}.log"));
            let out = std::process::Command::new("python3")
                .arg("tests/pyhelpers/candump_from_samples.py")
                .arg(r.join("samples.csv"))
                .arg(&log)
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .expect("python3 with cantools (the README's test command installs them)");
            assert!(out.status.success(), "{}", stderr(&out));
            log
        })
        .collect();
    let direct = identify(&base, &runs, &["--starts", "1"]);
    let decoded = identify(&base, &logs, &["--starts", "1"]);
    assert_same_fit(&direct, &decoded, 0.05, "rig.dbc");
    // Refusals: the clamp released half way, a laser frame lost, a line that is no frame.
    let text = std::fs::read_to_string(&logs[0]).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let gimbal_at = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contains(" 102#"))
        .map(|(i, _)| i)
        .nth(100)
        .unwrap();
    let mut released: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    // GIMBAL's byte 4 bit 0 is gimbal_locked.
    let l = &released[gimbal_at];
    let hash = l.find('#').unwrap();
    let byte4 = u8::from_str_radix(&l[hash + 9..hash + 11], 16).unwrap() & !1;
    released[gimbal_at] = format!("{}{byte4:02X}{}", &l[..hash + 9], &l[hash + 11..]);
    let laser_at = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contains(" 101#"))
        .map(|(i, _)| i)
        .nth(500)
        .unwrap();
    let mut lost: Vec<&str> = lines.clone();
    lost.remove(laser_at);
    let next_laser = (laser_at..lost.len())
        .find(|&i| lost[i].contains(" 101#"))
        .unwrap();
    let mut garbled: Vec<&str> = lines.clone();
    garbled[7] = "(1000.007) vcan0 101#ZZ T";
    for (name, body, want) in [
        (
            "idc-released.log",
            released.join("\n"),
            format!(":{}: GIMBAL `gimbal.clamp` changes here", gimbal_at + 1),
        ),
        (
            "idc-lost.log",
            lost.join("\n"),
            format!(":{}: LASER: a step of", next_laser + 1),
        ),
        ("idc-garbled.log", garbled.join("\n"), ":8: ".to_string()),
    ] {
        let path = temp(name);
        std::fs::write(&path, body).unwrap();
        let err = refusal(&base, &path);
        assert!(
            err.contains(&format!("{}{want}", path.display())),
            "{name}: {err}"
        );
    }
}

/// candump logs in layouts other than config/rig.dbc's (tests/data/identify-layouts.dbc, made
/// by python cantools, tests/pyhelpers/candump_layouts.py): the laser and `sim.time` (in ms) on
/// one page of a multiplexed message, the speed and set-up on the other; and a laser in um with
/// no time at all, timed by the log's timestamps (jittered by up to 200 us at 1 kHz), the speed
/// in km/h in another message. Each fits as the samples.csv it came from (within a twentieth
/// of a standard error; a quarter for the timestamps' line); a lost frame, and a log at a
/// quarter of the pace, refused by name.
#[test]
fn candump_logs_in_other_layouts_are_timed_by_their_sim_time_or_their_timestamps() {
    let root = env!("CARGO_MANIFEST_DIR");
    let base = config("idl-base.toml", false, &[], None);
    let runs = recordings("idl", 2, "6", &[]);
    let direct = identify(&base, &runs, &["--starts", "1"]);
    let encode = |r: &Path, layout: &str, stretch: &str, tag: &str| {
        let log = temp(&format!("idl-{layout}-{tag}.log"));
        let out = std::process::Command::new("python3")
            .args(["tests/pyhelpers/candump_layouts.py"])
            .arg(r.join("samples.csv"))
            .arg(&log)
            .args([layout, stretch])
            .current_dir(root)
            .output()
            .expect("python3 with cantools (the README's test command installs them)");
        assert!(out.status.success(), "{}", stderr(&out));
        log
    };
    let layout_config = |layout: &str| {
        let dbc = format!("dbc = \"{root}/tests/data/identify-layouts.dbc\"");
        let map = format!("map = \"{root}/tests/data/identify-{layout}-map.toml\"");
        config(
            &format!("idl-{layout}.toml"),
            false,
            &[
                ("# dbc = \"../tests/data/firmware.dbc\"", &dbc),
                ("# map = \"../tests/data/firmware-map.toml\"", &map),
            ],
            None,
        )
    };
    // The timestamps' line has its step uncertain by the jitter (58 us RMS) over
    // sqrt(N^3 / 12) frames: 4e-7 relative for 6000, which moves the frequency-bound conicity
    // by up to about a fifth of its standard error (a run measured 0.06).
    for (layout, within_se) in [("mux", 0.05), ("stamps", 0.25)] {
        let cfg = layout_config(layout);
        let logs: Vec<PathBuf> = runs
            .iter()
            .enumerate()
            .map(|(i, r)| encode(r, layout, "1", &i.to_string()))
            .collect();
        let decoded = identify(&cfg, &logs, &["--starts", "1"]);
        assert_same_fit(&direct, &decoded, within_se, layout);
    }
    // Refusals, timed by the timestamps: a laser frame lost; a run at a quarter of real time.
    let cfg = layout_config("stamps");
    let text = std::fs::read_to_string(encode(&runs[0], "stamps", "1", "0")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let laser_at = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contains(" 501#"))
        .map(|(i, _)| i)
        .nth(700)
        .unwrap();
    lines.remove(laser_at);
    let next_laser = (laser_at..lines.len())
        .find(|&i| lines[i].contains(" 501#"))
        .unwrap();
    let lost = temp("idl-lost.log");
    std::fs::write(&lost, lines.join("\n")).unwrap();
    let slow = encode(&runs[0], "stamps", "4", "slow");
    for (log, want) in [
        (&lost, format!(":{}: LASER_PLAIN: ", next_laser + 1)),
        (
            &slow,
            ":0: LASER_PLAIN: its frames come every 4.0".to_string(),
        ),
    ] {
        let err = refusal(&cfg, log);
        assert!(
            err.contains(&format!("{}{want}", log.display())),
            "{}: {err}",
            log.display()
        );
        if log == &lost {
            assert!(err.contains("a frame lost"), "{err}");
        }
    }
}

/// A speed schedule that is not constant: a clamped kick decay while the roller ramps slowly
/// from 2.0 towards 2.28 m/s (a scenario: the kick at 3 s, the ramp at 0.05 m/s^2 from
/// 3.5 s), fitted from just after the kick over the recorded speeds: the truth within 3
/// standard errors and 2 %.
#[test]
fn a_slow_ramp_towards_the_onset_is_fitted_over_its_speed_schedule() {
    let truth = config("idr-truth.toml", true, &[], Some(5));
    let base = config("idr-base.toml", false, &[], None);
    let scenario = temp("idr-ramp.toml");
    std::fs::write(
        &scenario,
        "[scenario]\nname = \"ramp\"\ndescription = \"a kick decay on a slow ramp\"\nduration-s = 10\nseed = 1\n\n\
         [[event]]\nat-s = 0\nspeed-m-s = 2.0\n\n[[event]]\nat-s = 0\ngimbal = \"locked\"\n\n\
         [[event]]\nat-s = 3.0\nkick = { y-m = 0.001 }\n\n\
         [[event]]\nat-s = 3.5\nramp-speed = { to-m-s = 2.28, rate-m-s2 = 0.05 }\n",
    )
    .unwrap();
    let dir = temp("idr-run");
    let _ = std::fs::remove_dir_all(&dir);
    let out = common::lockstep(
        &common::instance("idr"),
        "0",
        "10",
        &[
            "--config",
            truth.to_str().unwrap(),
            "--scenario",
            scenario.to_str().unwrap(),
            "--record",
            dir.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let fit = identify(&base, &[dir], &["--starts", "1", "--from", "3.05"]);
    for (key, _, _, truth) in TRUTH {
        let (v, se) = fitted(&fit, key);
        let se = se.unwrap();
        assert!(
            (v - truth).abs() <= 3.0 * se && (v - truth).abs() <= 0.02 * truth,
            "{key}: {v} +/- {se} against {truth}"
        );
    }
}

/// Free runs recorded at gear ratio 8 (the laser chain with a 2 ms response), fitted with the
/// shipped ratio of 6 held fixed: no conicity or creep makes up for the wrong gyroscopic
/// coupling, and the verdict says so (exit 3) where a fit of the right model converges
/// (exit 0). The noise the verdict compares with is the data's own (2 um shipped).
#[test]
fn a_wrong_fixed_gear_is_a_model_mismatch_and_exits_3() {
    let response = ("response-time-s = 0.0 ", "response-time-s = 0.002 ");
    let truth = temp("mismatch-truth.toml");
    std::fs::write(
        &truth,
        shipped_config_with(&[response, ("gear-ratio = 6.0 ", "gear-ratio = 8.0 ")]),
    )
    .unwrap();
    let fit_config = temp("mismatch-fit.toml");
    std::fs::write(&fit_config, shipped_config_with(&[response])).unwrap();
    // 4 s runs: the wrong model's fit tries every first horizon (its cost stays far above the
    // noise), about 28 s each here; 8 s runs took 60 s.
    let record =
        |config: &Path, tag: &str| free_runs(config, &format!("mm{tag}"), "4", &["2.0", "2.5"]);
    let fit = |runs: &[PathBuf], extra: &[&str]| {
        let mut args = vec![
            "analyze",
            "identify",
            "--config",
            fit_config.to_str().unwrap(),
            "--from",
            "0.01",
            "--json",
        ];
        args.extend(runs.iter().map(|r| r.to_str().unwrap()));
        args.extend(extra);
        let mut c = common::cmd(RIG_SIM, &args);
        c.stdout(Stdio::piped()).stderr(Stdio::piped());
        c.spawn().expect("run")
    };
    let wrong = record(&truth, "w");
    // (One start: the residuals, not the starts' agreement, are what is judged here.) The fit
    // with --accept runs beside it.
    let judged = fit(&wrong, &["--starts", "1"]);
    let accepted = fit(&wrong, &["--starts", "1", "--accept"]);
    let out = judged.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("model mismatch"), "{}", stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"]["status"], "model-mismatch", "{}", v["verdict"]);
    let noise = v["verdict"]["channels"][0]["noise_m"]["sigma"]
        .as_f64()
        .unwrap();
    assert!(
        (noise / 2e-6 - 1.0).abs() < 0.15,
        "the data's noise: {noise}"
    );
    // --accept takes the same fit.
    let accepted = accepted.wait_with_output().unwrap();
    assert!(accepted.status.success(), "{}", stderr(&accepted));
    let taken: Value = serde_json::from_slice(&accepted.stdout).unwrap();
    assert_eq!(
        taken["verdict"]["status"], "model-mismatch",
        "{}",
        taken["verdict"]
    );
    // The right model converges.
    let right = record(&fit_config, "r");
    let out = fit(&right, &[]).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"]["status"], "converged", "{}", v["verdict"]);
}

/// Lockstep runs of `config` with the gimbal free, kicked by 1 mm, `seconds` long, one per
/// speed, each recorded into its own directory (returned).
fn free_runs(config: &Path, tag: &str, seconds: &str, speeds: &[&str]) -> Vec<PathBuf> {
    speeds
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let dir = temp(&format!("{tag}-run-{i}"));
            common::record_kick(
                &common::instance(&format!("{tag}{i}")),
                config,
                v,
                "free",
                seconds,
                &dir,
            );
            dir
        })
        .collect()
}

#[test]
fn the_initial_state_held_at_the_data_is_the_first_readings_and_the_fit_still_holds() {
    // A laser without a response time: its first reading is y itself, plus noise.
    let no_lag = [("response-time-s = 0.002 ", "response-time-s = 0.0 ")];
    let base = config("idfd-base.toml", false, &no_lag, None);
    let runs = recordings("idfd", 1, "6", &no_lag);
    let fit = identify(
        &base,
        &runs,
        // (--accept: the rates held as 2 um of noise gives them leave residuals above the
        // noise, which the verdict names; the values are what is held to the truth here.)
        &["--starts", "1", "--initial-state", "from-data", "--accept"],
    );
    assert_eq!(fit["initial_state"], "from-data");
    for (r, dir) in fit["recordings"].as_array().unwrap().iter().zip(&runs) {
        let (header, rows) = common::samples(dir);
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let state: Vec<(String, f64)> = serde_json::from_value(r["initial_state"].clone()).unwrap();
        let of = |name: &str| state.iter().find(|(n, _)| n == name).unwrap().1;
        // The laser's gain and bias are the config's (1, 0): y is the file's first reading,
        // within the 2 um noise of the plant's true y there; the yaw is held at rest.
        assert_eq!(of("y_m"), rows[0][col("laser_y_m")], "{}", r["name"]);
        assert!(
            (of("y_m") - rows[0][col("y_m")]).abs() < 1e-5,
            "{}",
            r["name"]
        );
        assert_eq!(of("psi_rad"), 0.0);
        // The rate from the first 20 ms, against the plant's true rate.
        assert!(
            (of("y_dot_m_s") - rows[0][col("y_dot_m_s")]).abs() < 2e-3,
            "{}: {} against {}",
            r["name"],
            of("y_dot_m_s"),
            rows[0][col("y_dot_m_s")]
        );
    }
    // The kick was released from rest: held there, the fit still finds the truth.
    for (key, .., truth) in TRUTH {
        let (v, _) = fitted(&fit, key);
        assert!(
            (v / truth - 1.0).abs() <= 0.02,
            "{key}: {v} against {truth}"
        );
    }
}
