//! The gimbal clamp and the rotor mode are independent (issue: "clamping the gimbal makes the
//! rotor driven at 0 rad/s"). The real daemon, clamped at start and released by its scenario,
//! records every sample; the rotor must stay geared to the axle throughout, and after the
//! release the passive damper must hold hunting down below the clamped critical speed's
//! neighbour: at 2.9 m/s the clamped wheelset hunts (v_c 2.740 m/s, the Routh-Hurwitz closed
//! form of the paper's clamped model) while the passive one at n = 6 is stable (v_c 3.05 m/s).

use std::path::PathBuf;
use std::process::Command;

const RIG_SIM: &str = env!("CARGO_BIN_EXE_rig-sim");
/// The paper's table: rolling radius r0 (m). The config's gear ratio n = 6.
const R0_M: f64 = 0.0364;
const GEAR_RATIO: f64 = 6.0;
const GIMBAL_LOCKED: u32 = 1;
const ROTOR_DRIVEN: u32 = 2;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rig-sim-clamp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

struct Row {
    t_s: f64,
    flags: u32,
    speed_m_s: f64,
    rotor_rad_s: f64,
    y_m: f64,
}

fn samples(dir: &std::path::Path) -> Vec<Row> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).expect("samples.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, f, v, w, y) = (
        col("sim_time_s"),
        col("flags"),
        col("roller_speed_m_s"),
        col("rotor_rad_s"),
        col("y_m"),
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            Row {
                t_s: c[t].parse().unwrap(),
                flags: c[f].parse().unwrap(),
                speed_m_s: c[v].parse().unwrap(),
                rotor_rad_s: c[w].parse().unwrap(),
                y_m: c[y].parse().unwrap(),
            }
        })
        .collect()
}

fn peak(rows: &[Row], from_s: f64, to_s: f64) -> f64 {
    rows.iter()
        .filter(|r| r.t_s >= from_s && r.t_s < to_s)
        .map(|r| r.y_m.abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_clamped_then_released_gimbal_keeps_its_passive_rotor() {
    let scenario = temp("release.toml");
    std::fs::write(
        &scenario,
        "[scenario]\nname = \"clamp then release\"\n\n[[event]]\nat-s = 1.0\ngimbal = \"free\"\n",
    )
    .unwrap();
    let record = temp("rec");
    let out = Command::new(RIG_SIM)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "--clock", "virtual", "--time-scale", "0", "--no-can"])
        .args(["--duration", "30", "--speed", "2.9", "--kick-y", "0.001"])
        .args(["--gimbal", "locked", "--instance"])
        .arg(format!("t{}-clamp", std::process::id()))
        .arg("--scenario")
        .arg(&scenario)
        .arg("--record")
        .arg(&record)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = samples(&record);
    assert_eq!(rows.len(), 30_000);
    for r in &rows {
        // The event acts before the step after t = 1 s.
        let locked = r.t_s < 1.0 + 1e-9;
        assert_eq!(
            r.flags & GIMBAL_LOCKED != 0,
            locked,
            "clamp at t = {}",
            r.t_s
        );
        assert_eq!(r.flags & ROTOR_DRIVEN, 0, "rotor driven at t = {}", r.t_s);
        let geared = GEAR_RATIO * r.speed_m_s / R0_M;
        assert!(
            (r.rotor_rad_s - geared).abs() <= 1e-9 * geared,
            "t = {}: rotor {} rad/s, geared to the axle {geared}",
            r.t_s,
            r.rotor_rad_s
        );
    }
    // Released, the passive damper makes 2.9 m/s stable: the lateral motion decays.
    let early = peak(&rows, 2.0, 6.0);
    let late = peak(&rows, 26.0, 30.0);
    assert!(
        late < 0.5 * early,
        "y peak {early:.3e} m at 2-6 s, {late:.3e} m at 26-30 s: the released gimbal does not damp"
    );
}
