//! `rig-sim analyze ...`: prints what [`crate::analysis`] computes, as a table or JSON.

use super::args::{CoefficientsArgs, MapArgs};
use super::{load_model, output};
use crate::analysis::SpeedSearch;
use crate::analysis::boundary::{Judgement, UnstableInterval, hunting_boundary};
use crate::analysis::map::stability_map;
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

pub(super) fn interval_json(i: &UnstableInterval) -> serde_json::Value {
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
        "removing_damping_factor": i.removing_damping_factor,
    })
}

/// A growth factor for people: 4 significant digits, or e^N beyond e^20.
pub(super) fn factor(log: f64) -> String {
    if log > 20.0 {
        format!("e^{log:.0}")
    } else if log > 9.0 {
        format!("{:.4e}", log.exp())
    } else {
        format!("{:.4}", log.exp())
    }
}

/// What every eigenvalue command says of its model: the analysis linearises the plant, so the
/// contact terms and the end stops the daemon plays do not enter it.
pub const LINEAR_MODEL: &str = "linear (eigenvalues of the linearised plant: the flange contact, creep saturation and end stops the daemon plays do not enter)";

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
                // The wheelset's weak islands and the gimbal's growth, cut at the boundary.
                islands: b
                    .islands()
                    .filter(|i| i.mode == crate::analysis::mode::Mode::Wheelset)
                    .chain(&b.gimbal_below)
                    .map(|i| {
                        (
                            i.from_m_s,
                            i.to_m_s,
                            i.amplification,
                            i.e_folding_s,
                            i.mode.key(),
                        )
                    })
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
