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
