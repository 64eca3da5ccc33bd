//! The measurement tools run end to end against the real components (no timing asserted:
//! timings go in docs/performance.md).

use std::process::Command;

#[test]
fn jitter_vs_cyclictest_runs_both_and_pools_their_histograms() {
    let dir = std::env::temp_dir().join(format!("rig-sim-tools-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("jitter.json");
    let out = Command::new("tools/jitter-vs-cyclictest")
        .args([
            "--duration",
            "1",
            "--rounds",
            "2",
            "--rig-sim",
            env!("CARGO_BIN_EXE_rig-sim"),
        ])
        .arg("--json")
        .arg(&json)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run tools/jitter-vs-cyclictest");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("ratio rig-sim/cyclic"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // Two rounds of 1000 loops each: cyclictest's own count, and rig-sim's wake-ups (catch-up
    // steps after an overrun are ticks without a wake-up of their own).
    assert_eq!(v["cyclictest"]["count"], 2000, "{v}");
    let wakes = v["rig_sim"]["count"].as_u64().unwrap();
    assert!(wakes > 1000 && wakes <= 2000, "{v}");
    assert_eq!(v["rig_sim_compute"]["count"].as_u64(), Some(wakes));
    for k in ["p50", "p90", "p99", "p99.9", "max"] {
        assert!(v["cyclictest"][k].as_f64().unwrap() > 0.0, "{k}: {v}");
        assert!(v["rig_sim"][k].as_f64().unwrap() > 0.0, "{k}: {v}");
        assert!(v["ratio"][k].is_number(), "{k}: {v}");
    }
}
