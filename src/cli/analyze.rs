//! `rig-sim analyze ...`: prints what [`crate::analysis`] computes, as a table or JSON.

use super::args::{CoefficientsArgs, CriticalArgs, GearArgs, MapArgs};
use super::{load_model, output, resolve_setup};
use crate::analysis::boundary::{Definition, Judgement, UnstableInterval, hunting_boundary};
use crate::analysis::gear::gear_sweep;
use crate::analysis::map::stability_map;
use crate::analysis::{self, Grid, SearchError, SpeedSearch};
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

pub(super) fn judgement_of(config: &RigConfig) -> Judgement {
    Judgement {
        acceleration_m_s2: config.roller.max_acceleration_m_s2,
        amplification: config.analysis.hunting_amplification,
        dwell_s: config.analysis.dwell_s,
    }
}

fn interval_json(i: &UnstableInterval) -> serde_json::Value {
    json!({
        "from_m_s": i.from_m_s,
        "to_m_s": i.to_m_s,
        "open_ended": i.open_ended,
        "peak_growth_per_s": i.peak_growth_per_s,
        "peak_at_m_s": i.peak_at_m_s,
        "frequency_hz": i.frequency_hz,
        "log_amplification": i.log_amplification,
        "amplification": i.amplification.is_finite().then_some(i.amplification),
        "hunting": i.hunting,
        "mode": i.mode,
        "e_folding_s": i.e_folding_s,
        "log_dwell_growth": i.log_dwell_growth,
        "dwell_growth": i.dwell_growth.is_finite().then_some(i.dwell_growth),
    })
}

/// A growth factor for people: 4 significant digits, or e^N beyond e^20.
fn factor(log: f64) -> String {
    if log > 20.0 {
        format!("e^{log:.0}")
    } else {
        format!("{:.4}", log.exp())
    }
}

/// What every eigenvalue command says of its model: the analysis linearises the plant, so the
/// contact terms and the end stops the daemon plays do not enter it.
pub const LINEAR_MODEL: &str = "linear (eigenvalues of the linearised plant: the flange contact, creep saturation and end stops the daemon plays do not enter)";

pub fn critical_speed(args: &CriticalArgs) -> anyhow::Result<()> {
    let (config, model) = load_model(&args.model)?;
    let setup = resolve_setup(&config, &args.setup);
    let search = search_of(&config);
    let judgement = judgement_of(&config);
    let wavelength_m = model.kinematic_wavelength_m();
    let context = || {
        format!(
            "no critical speed for {} ({} coefficients)",
            setup.describe(),
            model.set.name()
        )
    };
    let boundary = hunting_boundary(&model, &setup, &search, &judgement).with_context(context)?;
    let found = match args.definition {
        Definition::FirstCrossing => {
            Some(analysis::critical_speed(&model, &setup, &search).with_context(context)?)
        }
        Definition::HuntingBoundary => {
            boundary
                .hunting_boundary_m_s
                .map(|speed_m_s| analysis::CriticalSpeed {
                    speed_m_s,
                    frequency_hz: boundary.hunting_frequency_hz.unwrap_or(f64::NAN),
                })
        }
        Definition::ConstantSpeed => {
            boundary
                .constant_speed_m_s
                .map(|speed_m_s| analysis::CriticalSpeed {
                    speed_m_s,
                    frequency_hz: boundary.constant_speed_frequency_hz.unwrap_or(f64::NAN),
                })
        }
    };
    let found = found
        .ok_or(SearchError::NoHuntingInterval {
            min_m_s: search.min_m_s,
            max_m_s: search.max_m_s,
            amplification: judgement.amplification,
            acceleration_m_s2: judgement.acceleration_m_s2,
            islands: boundary.intervals.len(),
        })
        .with_context(context)?;
    // Klingel's v / S1 describes the wheelset's kinematic oscillation: only for that mode.
    let (mode, _) = crate::analysis::mode::leading_mode(&model, &setup, found.speed_m_s);
    let klingel_hz =
        (mode == crate::analysis::mode::Mode::Wheelset).then(|| found.speed_m_s / wavelength_m);
    let omega_rad_s = model.operating(&setup, found.speed_m_s).rotor_rad_s;
    let gear_ratio = setup.passive_gear_ratio();
    if args.json {
        let value = json!({
            "critical_speed_m_s": found.speed_m_s,
            "hunting_frequency_hz": found.frequency_hz,
            "klingel_frequency_hz": klingel_hz,
            "mode": mode,
            "klingel_wavelength_m": wavelength_m,
            "coefficients": model.set.name(),
            "model": "linear",
            "gimbal": setup.gimbal.name(),
            "gear_ratio": gear_ratio,
            "omega_at_critical_rad_s": omega_rad_s,
            "search_min_m_s": search.min_m_s,
            "search_max_m_s": search.max_m_s,
            "definition": args.definition.name(),
            "hunting_boundary_m_s": boundary.hunting_boundary_m_s,
            "first_crossing_m_s": boundary.first_crossing_m_s,
            "constant_speed_m_s": boundary.constant_speed_m_s,
            "dwell_s": judgement.dwell_s,
            "hunting_amplification": judgement.amplification,
            "acceleration_m_s2": judgement.acceleration_m_s2,
            "intervals": boundary.intervals.iter().map(interval_json).collect::<Vec<_>>(),
            "islands": boundary.islands().map(interval_json).collect::<Vec<_>>(),
        });
        println!("{value}");
    } else {
        println!(
            "critical speed     {:.6} m/s   ({})",
            found.speed_m_s,
            args.definition.name()
        );
        println!(
            "hunting frequency  {:.4} Hz   (critical mode, |Im lambda| / 2 pi)",
            found.frequency_hz
        );
        match klingel_hz {
            Some(k) => {
                println!("Klingel frequency  {k:.4} Hz   (v_c / S1, S1 = {wavelength_m:.5} m)")
            }
            None => println!(
                "mode               {} at v_c ({:.4} Hz): no Klingel frequency, which belongs to the wheelset's hunting mode",
                mode.name(),
                found.frequency_hz
            ),
        }
        println!("rotor speed        {omega_rad_s:.2} rad/s at v_c");
        println!(
            "setup              {}, {} coefficients",
            setup.describe(),
            model.set.name()
        );
        println!("model              {LINEAR_MODEL}");
        println!(
            "unstable intervals between {} and {} m/s (amplification crossing at {} m/s^2; hunting from {}x):",
            search.min_m_s, search.max_m_s, judgement.acceleration_m_s2, judgement.amplification
        );
        for i in &boundary.intervals {
            println!(
                "  {:>9.6} .. {:<9} peak {:>9.5} 1/s at {:.3} m/s, {:.4} Hz, amplification {}  {}",
                i.from_m_s,
                if i.open_ended {
                    format!("{:.3}+", i.to_m_s)
                } else {
                    format!("{:.6}", i.to_m_s)
                },
                i.peak_growth_per_s,
                i.peak_at_m_s,
                i.frequency_hz,
                factor(i.log_amplification),
                if i.hunting { "hunting" } else { "island" }
            );
            println!(
                "  {:>9} {} mode; held at {:.3} m/s: e-folding {:.1} s, x{} in {} s",
                "",
                i.mode.name(),
                i.peak_at_m_s,
                i.e_folding_s,
                factor(i.log_dwell_growth),
                judgement.dwell_s
            );
        }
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
        let line = match (
            args.gimbal,
            hunting_boundary(
                &model,
                &crate::model::rig::Setup::passive(gear_ratio),
                &SpeedSearch {
                    min_m_s: args.v.min.max(config.analysis.search_min_speed_m_s),
                    max_m_s: args.v.max,
                    ..search_of(&config)
                },
                &judgement_of(&config),
            ),
        ) {
            (crate::model::Gimbal::Free, Ok(b)) => plot::GearLine {
                islands: b
                    .islands()
                    .map(|i| (i.from_m_s, i.to_m_s, i.amplification, i.e_folding_s))
                    .collect(),
                hunting_boundary_m_s: b.hunting_boundary_m_s,
                constant_speed_m_s: b.constant_speed_m_s,
            },
            _ => plot::GearLine::default(),
        };
        let svg = plot::stability_map_svg(
            &map,
            gear_ratio,
            model.wheelset.rolling_radius_m,
            model.set.name(),
            &line,
        );
        std::fs::write(path, svg).with_context(|| format!("cannot write {}", path.display()))?;
    }
    eprintln!(
        "map: {total} points ({} v x {} Omega), {unstable} unstable ({:.1} %), {:.3} s, {:.0} points/s, gimbal {}, {} coefficients, linear model",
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
    let sweep = gear_sweep(
        &model,
        ratios,
        &search_of(&config),
        &judgement_of(&config),
        args.definition,
    );
    if args.json {
        let rows: Vec<_> = sweep
            .points
            .iter()
            .map(|p| match &p.boundary {
                Ok(b) => json!({
                    "gear_ratio": p.gear_ratio,
                    "critical_speed_m_s": b.critical_m_s(args.definition),
                    "hunting_boundary_m_s": b.hunting_boundary_m_s,
                    "first_crossing_m_s": b.first_crossing_m_s,
                    "constant_speed_m_s": b.constant_speed_m_s,
                    "hunting_frequency_hz": b.hunting_frequency_hz,
                    "islands": b.islands().map(interval_json).collect::<Vec<_>>(),
                }),
                Err(e) => json!({"gear_ratio": p.gear_ratio, "critical_speed_m_s": null, "hunting_boundary_m_s": null, "first_crossing_m_s": null, "constant_speed_m_s": null, "hunting_frequency_hz": null, "islands": [], "note": e.to_string()}),
            })
            .collect();
        let value = json!({
            "coefficients": model.set.name(),
            "model": "linear",
            "definition": args.definition.name(),
            "ratios": rows,
            "best_gear_ratio": sweep.best.map(|b| b.0),
            "best_critical_speed_m_s": sweep.best.map(|b| b.1),
        });
        println!("{value}");
    } else {
        println!(
            "{:>10}  {:>16}  {:>14}  {:>14}  {:>12}  islands below the boundary",
            "gear ratio", "hunting boundary", "first crossing", "constant speed", "frequency Hz"
        );
        let show = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.6}"));
        for p in &sweep.points {
            match &p.boundary {
                Ok(b) => {
                    let islands: Vec<String> = b
                        .islands()
                        .map(|i| {
                            format!(
                                "{:.3}-{:.3} m/s (x{:.4})",
                                i.from_m_s, i.to_m_s, i.amplification
                            )
                        })
                        .collect();
                    println!(
                        "{:>10.4}  {:>16}  {:>14}  {:>14}  {:>12}  {}",
                        p.gear_ratio,
                        show(b.hunting_boundary_m_s),
                        show(b.first_crossing_m_s),
                        show(b.constant_speed_m_s),
                        b.hunting_frequency_hz
                            .map_or("-".to_string(), |f| format!("{f:.4}")),
                        islands.join(", ")
                    )
                }
                Err(e) => println!("{:>10.4}  {:>16}  {}", p.gear_ratio, "-", e),
            }
        }
        match sweep.best {
            Some((n, v)) => println!(
                "best gear ratio {n:.4}: critical speed {v:.6} m/s ({}, {} coefficients, linear model)",
                args.definition.name(),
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
