//! `rig-sim analyze uncertainty`: shards merge into exactly the single run, and the draws, the
//! boundaries and the summary agree with numpy and scipy (tools/crosscheck_uncertainty.py).

use std::path::PathBuf;
use std::process::{Command, Output};

fn rig_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rig-sim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rig-sim-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn four_shards_merge_into_exactly_the_single_run() {
    let dir = temp_dir("shards");
    let single = ok(&rig_sim(&[
        "analyze",
        "uncertainty",
        "--samples",
        "2001",
        "--seed",
        "7",
        "--json",
    ]));
    // Each shard as a scheduler's array task runs it: tools/uncertainty-array-job.
    let files: Vec<String> = (1..=4)
        .map(|k| {
            let status = Command::new("tools/uncertainty-array-job")
                .env("RIG_SIM", env!("CARGO_BIN_EXE_rig-sim"))
                .env("SAMPLES", "2001")
                .env("SEED", "7")
                .env("OUT_DIR", &dir)
                .env("SLURM_ARRAY_TASK_ID", k.to_string())
                .env("SLURM_ARRAY_TASK_COUNT", "4")
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .status()
                .unwrap();
            assert!(status.success(), "array task {k}");
            dir.join(format!("shard-{k}.json"))
                .to_str()
                .unwrap()
                .to_string()
        })
        .collect();
    // Merged in another order than written.
    let order = [&files[2], &files[0], &files[3], &files[1]];
    let mut args = vec!["analyze", "uncertainty", "--json", "--merge"];
    args.extend(order.iter().map(|s| s.as_str()));
    let merged = ok(&rig_sim(&args));
    assert_eq!(merged, single, "the merge differs from the single run");
    let v: serde_json::Value = serde_json::from_str(&single).unwrap();
    assert_eq!(v["summary"]["samples"], 2001);

    // A shard missing, or one from another study, is refused by name.
    let out = rig_sim(&[
        "analyze",
        "uncertainty",
        "--merge",
        &files[0],
        &files[1],
        &files[2],
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("shard"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let other = dir.join("other.json");
    ok(&rig_sim(&[
        "analyze",
        "uncertainty",
        "--samples",
        "2001",
        "--seed",
        "8",
        "--shard",
        "4/4",
        "--out",
        other.to_str().unwrap(),
    ]));
    let out = rig_sim(&[
        "analyze",
        "uncertainty",
        "--merge",
        &files[0],
        &files[1],
        &files[2],
        other.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("different studies"),
        "{err}"
    );
}

#[test]
fn draws_boundaries_and_summary_agree_with_scipy() {
    let dir = temp_dir("mc-oracle");
    let samples = dir.join("samples.json");
    let summary = dir.join("summary.json");
    let text = ok(&rig_sim(&[
        "analyze",
        "uncertainty",
        "--samples",
        "4000",
        "--out",
        samples.to_str().unwrap(),
        "--json",
    ]));
    std::fs::write(&summary, text).unwrap();
    let out = Command::new("python3")
        .args(["tools/crosscheck_uncertainty.py", "--boundaries", "40"])
        .arg(&samples)
        .arg(&summary)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 with numpy and scipy (the README's test command installs them)");
    assert!(
        out.status.success(),
        "scipy disagrees: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_bad_distribution_is_refused_by_name() {
    let dir = temp_dir("mc-bad");
    for (body, needle) in [
        (
            "[[uncertainty.parameter]]\nkey = \"wheelset.colour\"\ndistribution = \"normal\"\nsd = 1\n",
            "uncertainty.parameter[0].key",
        ),
        (
            "[[uncertainty.parameter]]\nkey = \"wheelset.conicity\"\ndistribution = \"normal\"\n",
            "uncertainty.parameter[0].sd",
        ),
        (
            "[[uncertainty.parameter]]\nkey = \"wheelset.conicity\"\ndistribution = \"uniform\"\nmin = 0.05\nmax = 0.04\n",
            "uncertainty.parameter[0].max",
        ),
        (
            "[[uncertainty.parameter]]\nkey = \"wheelset.conicity\"\ndistribution = \"uniform\"\nmin = 0.04\nmax = 0.05\nsd = 0.001\n",
            "uncertainty.parameter[0].sd",
        ),
        ("[uncertainty]\nparameter = []\n", "varies no parameter"),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, body).unwrap();
        let out = rig_sim(&[
            "analyze",
            "uncertainty",
            "--samples",
            "10",
            "--config",
            path.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(needle),
            "{body}: {err}"
        );
    }
}

/// At gear ratio 8 the gimbal's own tongue reaches down to 1.2 m/s in every sample; judged by
/// mode it never sets the boundary (the old study put some samples' boundary there): each of
/// the first 60 samples' boundary is the wheelset's at numpy's speed (tools/
/// crosscheck_uncertainty.py, numpy's eigenvectors), and the gimbal's largest growth below it
/// is numpy's at the study's own scan points; the summary counts the samples whose gimbal grows
/// past the hunting amplification within the dwell, apart, and is not multimodal.
#[test]
fn samples_are_judged_by_the_mode_numpy_finds() {
    let dir = temp_dir("mc-modes");
    let config = dir.join("n8.toml");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.toml")).unwrap();
    assert!(text.contains("gear-ratio = 6.0 "));
    std::fs::write(
        &config,
        text.replacen("gear-ratio = 6.0 ", "gear-ratio = 8.0 ", 1),
    )
    .unwrap();
    let (samples, summary) = (dir.join("samples.json"), dir.join("summary.json"));
    let text = ok(&rig_sim(&[
        "analyze",
        "uncertainty",
        "--config",
        config.to_str().unwrap(),
        "--samples",
        "300",
        "--out",
        samples.to_str().unwrap(),
        "--json",
    ]));
    std::fs::write(&summary, &text).unwrap();
    let out = Command::new("python3")
        .args([
            "tools/crosscheck_uncertainty.py",
            "--boundaries",
            "60",
            "--config",
        ])
        .arg(&config)
        .arg(&samples)
        .arg(&summary)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("python3 with numpy and scipy (the README's test command installs them)");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(out.status.success(), "numpy disagrees: {report}");
    let boundaries = report["boundaries"].as_array().unwrap();
    assert_eq!(boundaries.len(), 60);
    assert!(
        boundaries
            .iter()
            .all(|b| b["numpy_mode"] == "wheelset" && b["numpy"].as_f64().unwrap() > 2.8),
        "{report}"
    );
    let gimbal = boundaries
        .iter()
        .filter(|b| b["numpy_gimbal_peak"].as_f64().is_some())
        .count();
    assert!(gimbal >= 30, "{report}");
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    let s = &s["summary"];
    assert_eq!(s["multimodal"], false, "{s}");
    assert_eq!(s["by_mode"][1]["samples"].as_u64(), Some(0), "{s}");
    let g = &s["gimbal_growth_below"];
    let over = g["over_dwell_threshold"].as_u64().unwrap();
    assert!(
        over >= 3 && over < g["unstable"].as_u64().unwrap(),
        "both sides of the dwell threshold among 300 samples: {g}"
    );
}

/// The bootstrap intervals of a 2000-sample study contain the quantiles of a 40 000-sample
/// study of the same model (another seed): 5 %, 50 % and 95 %.
#[test]
fn bootstrap_intervals_contain_the_quantiles_of_a_large_run() {
    let summary = |samples: &str, seed: &str| -> serde_json::Value {
        let text = ok(&rig_sim(&[
            "analyze",
            "uncertainty",
            "--samples",
            samples,
            "--seed",
            seed,
            "--json",
        ]));
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["summary"].clone()
    };
    let (small, large) = (summary("2000", "3"), summary("40000", "4"));
    for (i, p) in [(1, 0.05), (3, 0.5), (5, 0.95)] {
        let ci = &small["quantile_intervals"][i];
        assert!((ci["fraction"].as_f64().unwrap() - p).abs() < 1e-12);
        let (lo, hi) = (
            ci["low_m_s"].as_f64().unwrap(),
            ci["high_m_s"].as_f64().unwrap(),
        );
        let truth = large["quantiles"][i][1].as_f64().unwrap();
        assert!(
            lo <= truth && truth <= hi,
            "{p}: [{lo}, {hi}] misses the large run's {truth}"
        );
        assert!(hi - lo < 0.2, "{p}: an interval of {} m/s", hi - lo);
    }
}
