//! The measurement tools run end to end against the real components (no timing asserted:
//! timings go in docs/performance.md), and the shipped systemd unit passes systemd's own check.

use std::path::Path;
use std::process::Command;

const PERCENTILES: [(&str, f64); 4] =
    [("p50", 50.0), ("p90", 90.0), ("p99", 99.0), ("p99.9", 99.9)];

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
    let (cyc, rig) = (&v["cyclictest"], &v["rig_sim"]);

    // cyclictest: two rounds of 1000 loops, every one in the pooled histogram or an overflow,
    // and its percentiles are the histogram's (the first bin whose running count reaches q %).
    assert_eq!(cyc["count"], 2000, "{v}");
    let bins: Vec<(u64, u64)> = v["cyclictest_histogram_us"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b[0].as_u64().unwrap(), b[1].as_u64().unwrap()))
        .collect();
    assert!(bins.windows(2).all(|w| w[0].0 < w[1].0), "sorted bins: {v}");
    let overflows = v["cyclictest_overflows"].as_u64().unwrap();
    let in_bins: u64 = bins.iter().map(|b| b.1).sum();
    assert_eq!(in_bins + overflows, 2000, "{v}");
    for (k, q) in PERCENTILES {
        let need = 2000.0 * q / 100.0;
        let mut seen = 0;
        let at = bins
            .iter()
            .find(|b| {
                seen += b.1;
                seen as f64 >= need
            })
            .map_or(20_000, |b| b.0);
        assert_eq!(cyc[k].as_f64(), Some(at as f64), "cyclictest {k}: {v}");
    }
    let cyc_max = cyc["max"].as_f64().unwrap();
    assert!(cyc_max >= cyc["p99.9"].as_f64().unwrap(), "{v}");
    if overflows == 0 {
        assert!(cyc_max >= bins.last().unwrap().0 as f64, "{v}");
    }

    // rig-sim: two runs of 1000 ticks; the pooled hlog holds exactly the wake-ups each run's
    // own report counted (catch-up steps after an overrun are ticks without a wake-up).
    let rounds = v["rig_sim_rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2, "{v}");
    let mut reported = 0;
    for r in rounds {
        let ticks = r["ticks"].as_u64().unwrap();
        let catch_up = r["catch_up_steps"].as_u64().unwrap();
        let wakes = r["wakeup_latency_count"].as_u64().unwrap();
        assert_eq!(ticks, 1000, "{r}");
        assert!(wakes <= ticks && wakes + catch_up >= ticks, "{r}");
        reported += wakes;
    }
    let wakes = rig["count"].as_u64().unwrap();
    assert_eq!(wakes, reported, "hlog against the reports: {v}");
    assert_eq!(v["rig_sim_compute"]["count"].as_u64(), Some(wakes));

    // Both summaries are ordered, and every ratio is rig-sim's figure over cyclictest's.
    let keys = ["p50", "p90", "p99", "p99.9", "max"];
    for summary in [cyc, rig] {
        let values: Vec<f64> = keys.iter().map(|k| summary[k].as_f64().unwrap()).collect();
        assert!(values[0] > 0.0, "{v}");
        assert!(values.windows(2).all(|w| w[0] <= w[1]), "{values:?}");
    }
    for k in keys {
        let expected = rig[k].as_f64().unwrap() / cyc[k].as_f64().unwrap();
        let ratio = v["ratio"][k].as_f64().unwrap();
        assert!(
            (ratio - expected).abs() <= 1e-12 * expected.abs(),
            "ratio {k}: {ratio} vs {expected}: {v}"
        );
    }
}

/// `systemd-analyze verify` on `unit`: its exit code and the stderr lines naming the file.
fn verify(unit: &Path) -> (bool, Vec<String>) {
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(unit)
        .output()
        .expect("systemd-analyze must be installed (systemd)");
    let name = unit.file_name().unwrap().to_str().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let named = stderr
        .lines()
        .filter(|l| l.contains(name))
        .map(str::to_owned)
        .collect();
    (out.status.success(), named)
}

/// rt/rig-sim.service with its ExecStart pointed at the built binary (the unit runs the
/// installed /usr/local/bin/rig-sim, which verify needs to exist), then `edit`, written as
/// rig-sim.service in its own directory.
fn unit_copy(tag: &str, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/rt/rig-sim.service"))
        .unwrap();
    let installed = "ExecStart=/usr/local/bin/rig-sim ";
    let exec: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("ExecStart="))
        .collect();
    assert_eq!(exec.len(), 1, "one ExecStart: {exec:?}");
    assert!(exec[0].starts_with(installed), "{}", exec[0]);
    let built = format!("ExecStart={} ", env!("CARGO_BIN_EXE_rig-sim"));
    let dir = std::env::temp_dir().join(format!("rig-sim-unit-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rig-sim.service");
    std::fs::write(&path, edit(&text.replace(installed, &built))).unwrap();
    path
}

#[test]
fn the_systemd_unit_passes_systemd_analyze_verify() {
    let (ok, named) = verify(&unit_copy("ok", str::to_owned));
    assert!(ok && named.is_empty(), "rt/rig-sim.service: {named:?}");
}

#[test]
fn systemd_analyze_verify_catches_a_broken_unit() {
    // The check above can fail: a misspelt key, a bad value and a line without '=' are
    // each reported against the file.
    for (tag, broken) in [
        ("key", "LimitRTPRIO=99\nLimitRTPRO=99"),
        ("value", "LimitRTPRIO=ninety-nine"),
        ("syntax", "LimitRTPRIO 99"),
    ] {
        let unit = unit_copy(tag, |t| t.replace("LimitRTPRIO=99", broken));
        let (ok, named) = verify(&unit);
        assert!(!ok || !named.is_empty(), "{tag}: verify passed {broken:?}");
    }
}
