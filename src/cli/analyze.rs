//! `rig-sim analyze ...`: prints what [`crate::analysis`] computes, as a table or JSON.

use super::args::{CoefficientsArgs, CriticalArgs, GearArgs, MapArgs};
use super::{load_model, output, resolve_setup};
use crate::analysis::gear::gear_sweep;
use crate::analysis::map::stability_map;
use crate::analysis::{self, Grid, SpeedSearch};
use crate::config::RigConfig;
use crate::model::{CoefficientSet, Coefficients, RigModel};
use crate::plot;
use anyhow::Context;
use serde_json::json;
use std::io::Write;

pub(super) fn search_of(config: &RigConfig) -> SpeedSearch {
    SpeedSearch {
        min_m_s: config.analysis.search_min_speed_m_s,
        max_m_s: config.analysis.search_max_speed_m_s,
        points: config.analysis.search_points,
        ..SpeedSearch::default()
    }
}

pub fn critical_speed(args: &CriticalArgs) -> anyhow::Result<()> {
    let (config, model) = load_model(&args.model)?;
    let setup = resolve_setup(&config, &args.setup);
    let search = search_of(&config);
    let wavelength_m = model.kinematic_wavelength_m();
    let found = analysis::critical_speed(&model, &setup, &search).with_context(|| {
        format!(
            "no critical speed for {} ({} coefficients)",
            setup.describe(),
            model.set.name()
        )
    })?;
    let klingel_hz = found.speed_m_s / wavelength_m;
    let omega_rad_s = model.operating(&setup, found.speed_m_s).rotor_rad_s;
    let gear_ratio = setup.passive_gear_ratio();
    if args.json {
        let value = json!({
            "critical_speed_m_s": found.speed_m_s,
            "hunting_frequency_hz": found.frequency_hz,
            "klingel_frequency_hz": klingel_hz,
            "klingel_wavelength_m": wavelength_m,
            "coefficients": model.set.name(),
            "gimbal": setup.gimbal.name(),
            "gear_ratio": gear_ratio,
            "omega_at_critical_rad_s": omega_rad_s,
            "search_min_m_s": search.min_m_s,
            "search_max_m_s": search.max_m_s,
        });
        println!("{value}");
    } else {
        println!("critical speed     {:.6} m/s", found.speed_m_s);
        println!(
            "hunting frequency  {:.4} Hz   (critical mode, |Im lambda| / 2 pi)",
            found.frequency_hz
        );
        println!("Klingel frequency  {klingel_hz:.4} Hz   (v_c / S1, S1 = {wavelength_m:.5} m)");
        println!("rotor speed        {omega_rad_s:.2} rad/s at v_c");
        println!(
            "setup              {}, {} coefficients",
            setup.describe(),
            model.set.name()
        );
    }
    Ok(())
}

pub fn map(args: &MapArgs) -> anyhow::Result<()> {
    let (config, model) = load_model(&args.model)?;
    let bar = progress_bar(args.omega.points as u64);
    let started = std::time::Instant::now();
    let map = stability_map(&model.plant, args.gimbal, args.v, args.omega, || bar.inc(1));
    bar.finish_and_clear();
    let elapsed_s = started.elapsed().as_secs_f64();
    let unstable = map
        .max_real_part_per_s
        .iter()
        .filter(|&&x| x >= 0.0)
        .count();
    let total = map.max_real_part_per_s.len();
    if let Some(path) = &args.csv {
        let mut out = output::create(path)?;
        writeln!(out, "v_m_s,omega_rad_s,max_real_part_per_s")?;
        for (r, omega) in args.omega.values().enumerate() {
            for (c, v) in args.v.values().enumerate() {
                writeln!(out, "{v},{omega},{}", map.at(r, c))?;
            }
        }
        out.flush()?;
    }
    if let Some(path) = &args.svg {
        let gear_ratio = args.gear_ratio.unwrap_or(config.gimbal.gear_ratio);
        let svg = plot::stability_map_svg(
            &map,
            gear_ratio,
            model.wheelset.rolling_radius_m,
            model.set.name(),
        );
        std::fs::write(path, svg).with_context(|| format!("cannot write {}", path.display()))?;
    }
    eprintln!(
        "map: {total} points ({} v x {} Omega), {unstable} unstable ({:.1} %), {:.3} s, {:.0} points/s, gimbal {}, {} coefficients",
        args.v.points,
        args.omega.points,
        100.0 * unstable as f64 / total as f64,
        elapsed_s,
        total as f64 / elapsed_s,
        args.gimbal.name(),
        model.set.name()
    );
    Ok(())
}

fn progress_bar(rows: u64) -> indicatif::ProgressBar {
    // indicatif draws only when standard error is a terminal.
    let bar = indicatif::ProgressBar::new(rows);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} rows {elapsed}")
    {
        bar.set_style(style);
    }
    bar
}

pub fn gear_ratio(args: &GearArgs) -> anyhow::Result<()> {
    let (config, model) = load_model(&args.model)?;
    anyhow::ensure!(args.steps >= 1, "--steps must be at least 1");
    anyhow::ensure!(
        args.from.is_finite() && args.to.is_finite(),
        "--from and --to must be finite numbers"
    );
    anyhow::ensure!(
        args.steps == 1 || args.to > args.from,
        "--to must be greater than --from"
    );
    let ratios = Grid::new(args.from, args.to, args.steps);
    let sweep = gear_sweep(&model, ratios, &search_of(&config));
    if args.json {
        let rows: Vec<_> = sweep
            .points
            .iter()
            .map(|p| match &p.critical {
                Ok(c) => json!({"gear_ratio": p.gear_ratio, "critical_speed_m_s": c.speed_m_s, "hunting_frequency_hz": c.frequency_hz}),
                Err(e) => json!({"gear_ratio": p.gear_ratio, "critical_speed_m_s": null, "hunting_frequency_hz": null, "note": e.to_string()}),
            })
            .collect();
        let value = json!({
            "coefficients": model.set.name(),
            "ratios": rows,
            "best_gear_ratio": sweep.best.map(|b| b.0),
            "best_critical_speed_m_s": sweep.best.map(|b| b.1.speed_m_s),
        });
        println!("{value}");
    } else {
        println!(
            "{:>10}  {:>18}  {:>12}",
            "gear ratio", "critical speed m/s", "frequency Hz"
        );
        for p in &sweep.points {
            match &p.critical {
                Ok(c) => println!(
                    "{:>10.4}  {:>18.6}  {:>12.4}",
                    p.gear_ratio, c.speed_m_s, c.frequency_hz
                ),
                Err(e) => println!("{:>10.4}  {:>18}  {}", p.gear_ratio, "-", e),
            }
        }
        match sweep.best {
            Some((n, c)) => println!(
                "best gear ratio {n:.4}: critical speed {:.6} m/s ({} coefficients)",
                c.speed_m_s,
                model.set.name()
            ),
            None => println!("no ratio in the range has a critical speed in the searched range"),
        }
    }
    anyhow::ensure!(
        sweep.best.is_some(),
        crate::analysis::SearchError::NoCrossing {
            min_m_s: config.analysis.search_min_speed_m_s,
            max_m_s: config.analysis.search_max_speed_m_s,
        }
    );
    Ok(())
}

pub fn coefficients(args: &CoefficientsArgs) -> anyhow::Result<()> {
    let config = RigConfig::load_or_default(args.config.as_deref())?;
    let derived: RigModel = config.model(Some(CoefficientSet::Physical));
    let derived = derived.coefficients.values();
    let printed = Coefficients::PRINTED.values();
    let relative = |d: f64, p: f64| (p - d) / d;
    if args.json {
        let mut map = serde_json::Map::new();
        for (i, name) in Coefficients::NAMES.iter().enumerate() {
            map.insert(
                (*name).to_string(),
                json!({"derived": derived[i], "printed": printed[i], "relative_difference": relative(derived[i], printed[i])}),
            );
        }
        println!("{}", serde_json::Value::Object(map));
    } else {
        println!(
            "{:<6}  {:>12}  {:>12}  {:>14}",
            "name", "derived", "printed", "(printed-derived)/derived"
        );
        for (i, name) in Coefficients::NAMES.iter().enumerate() {
            let rel = relative(derived[i], printed[i]);
            let flag = if rel.abs() > 1e-3 { "  <- differs" } else { "" };
            println!(
                "{name:<6}  {:>12.6}  {:>12.6}  {:>+13.3e}{flag}",
                derived[i], printed[i], rel
            );
        }
    }
    Ok(())
}
