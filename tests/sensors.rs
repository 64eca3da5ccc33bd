//! The sensor models reach the samples: a daemon run (virtual clock) with x4 quadrature and
//! the index, the laser's measuring point ahead of the axle and the gimbal encoder; every
//! recorded sample is checked against docs/model.md's formulas applied to the recorded truth.

mod common;

use common::{column, lockstep, samples, shipped_config_with, stderr, temp};
use std::f64::consts::TAU;

#[test]
fn quadrature_index_laser_offset_and_gimbal_encoder_follow_their_formulas() {
    let config = shipped_config_with(&[
        ("encoder-decoding = \"x1\"", "encoder-decoding = \"x4\""),
        ("encoder-index = false", "encoder-index = true"),
        ("measuring-offset-m = 0.0 ", "measuring-offset-m = 0.05 "),
        ("noise-sigma-m = 2e-6 ", "noise-sigma-m = 0 "),
        ("model = \"truth\"", "model = \"encoder\""),
        ("resolution-rad = 1e-4 ", "resolution-rad = 1e-3 "),
    ]);
    let cfg = temp("sensors.toml");
    std::fs::write(&cfg, config).unwrap();
    let rec = temp("sensors-rec");
    let out = lockstep(
        &common::instance("sensors"),
        "0",
        "8",
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--speed",
            "2.0",
            "--kick-y",
            "1e-3",
        ],
    )
    .arg("--record")
    .arg(&rec)
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = samples(&rec);
    let col = |n: &str| column(&header, n);
    assert!(rows.len() > 7000, "{} samples", rows.len());
    let (count, flags, angle) = (col("encoder_count"), col("flags"), col("roller_angle_rad"));
    let (laser, y, psi) = (col("laser_y_m"), col("y_m"), col("psi_rad"));
    let (xi_read, xi) = (col("gimbal_xi_rad"), col("xi_rad"));
    let mut index_rows = 0;
    let mut previous_rev = 0.0;
    for r in &rows {
        let theta = r[angle];
        assert_eq!(
            r[count],
            (theta / TAU * 43_200.0).floor(),
            "x4 count at {theta} rad"
        );
        let rev = (theta / TAU).floor();
        let index = (r[flags] as u32) & 16 != 0;
        assert_eq!(index, rev != previous_rev, "index flag at {theta} rad");
        index_rows += usize::from(index);
        previous_rev = rev;
        let phase = (theta / TAU * 10_800.0).rem_euclid(1.0);
        assert_eq!((r[flags] as u32) & 32 != 0, phase < 0.5, "A at {theta}");
        assert_eq!(
            (r[flags] as u32) & 64 != 0,
            (phase - 0.25).rem_euclid(1.0) < 0.5,
            "B at {theta}"
        );
        let seen = ((r[y] + 0.05 * r[psi]) / 1e-6).round() * 1e-6;
        assert!(
            (r[laser] - seen).abs() < 1e-12,
            "laser {} vs {seen}",
            r[laser]
        );
        let gimbal = (r[xi] / 1e-3).round() * 1e-3;
        assert!(
            (r[xi_read] - gimbal).abs() < 1e-12,
            "gimbal {} vs {gimbal}",
            r[xi_read]
        );
    }
    // 8 s near 2 m/s on a 0.15 m roller: about 15 revolutions.
    assert!((10..=20).contains(&index_rows), "{index_rows} index pulses");
}
