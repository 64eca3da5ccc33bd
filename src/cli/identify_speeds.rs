//! `rig-sim analyze identify --critical-speed ... [--hunting-frequency ...]`: the chosen
//! parameters fitted to measured onsets instead of recordings (src/identify/speeds.rs), with
//! every distinct answer and, for two parameters, the curve each datum alone leaves.

use super::analyze::judgement_of;
use super::args::IdentifyArgs;
use crate::analysis::boundary::fast_hunting_boundary;
use crate::analysis::eigen::eigenvalues;
use crate::analysis::mode::{Mode, gimbal_share, inertia};
use crate::config::RigConfig;
use crate::identify::fit::Unknown;
use crate::identify::speeds::{
    Arrangement, Datum, LevelCurve, Onset, OnsetValue, Onsets, Quantity, SpeedFit, fit_speeds,
    level_curve,
};
use crate::model::CoefficientSet;
use crate::model::Gimbal;
use nalgebra::Complex;
use serde_json::json;
use std::fmt::Write;

/// The onset search's bisection: the fit differentiates the critical speed, so far below the
/// finite-difference steps.
const SCAN_TOLERANCE_M_S: f64 = 1e-11;

/// The linear plant's hunting boundary judged by mode (as the uncertainty study and the fit to
/// recordings find it: a weakly unstable gimbal run below the wheelset's hunting does not
/// inherit the hunting's amplification), and the frequency of the mode that sets it.
struct LinearOnsets {
    coefficients: Option<CoefficientSet>,
}

impl Onsets for LinearOnsets {
    fn onset(&self, c: &RigConfig, arrangement: Arrangement) -> Onset {
        let setup = arrangement.setup(c.gimbal.gear_ratio);
        let scan = super::identify::fast_scan(c, SCAN_TOLERANCE_M_S);
        let model = c.model(self.coefficients);
        let found = fast_hunting_boundary(&model, &setup, &scan, &judgement_of(c));
        let v = found.hunting_boundary_m_s?;
        let mode = found.mode.unwrap_or(Mode::Wheelset);
        let op = model.operating(&setup, v);
        let (damping, stiffness) = model.plant.second_order(v, op.rotor_rad_s);
        let weights = inertia(&model);
        let of_mode = |z: &Complex<f64>| {
            op.gimbal == Gimbal::Locked
                || Mode::of_share(gimbal_share(&damping, &stiffness, *z, &weights)) == mode
        };
        let lambda = eigenvalues(&model, &setup, v)
            .into_iter()
            .filter(of_mode)
            .max_by(|a, b| a.re.total_cmp(&b.re))?;
        Some(OnsetValue {
            speed_m_s: v,
            frequency_hz: lambda.im.abs() / (2.0 * std::f64::consts::PI),
            mode,
        })
    }
}

pub fn run(a: &IdentifyArgs, config: &RigConfig, unknowns: &[Unknown]) -> anyhow::Result<()> {
    let data: Vec<Datum> = a
        .critical_speed
        .iter()
        .map(|&(arrangement, measured)| Datum {
            arrangement,
            quantity: Quantity::CriticalSpeed,
            measured,
            sigma: a.speed_sigma,
        })
        .chain(
            a.hunting_frequency
                .iter()
                .map(|&(arrangement, measured)| Datum {
                    arrangement,
                    quantity: Quantity::HuntingFrequency,
                    measured,
                    sigma: a.frequency_sigma,
                }),
        )
        .collect();
    if let Some((i, d)) = data.iter().enumerate().find(|(i, d)| {
        data[..*i]
            .iter()
            .any(|e| e.arrangement == d.arrangement && e.quantity == d.quantity)
    }) {
        let _ = i;
        anyhow::bail!("{} is given twice", d.label());
    }
    if a.plots.is_some()
        || a.map.is_some()
        || a.from.is_some()
        || a.to.is_some()
        || a.modal
        || a.no_gimbal_channel
    {
        anyhow::bail!(
            "--plots, --map, --from, --to, --modal and --no-gimbal-channel are for recordings, not --critical-speed or --hunting-frequency"
        );
    }
    let onsets = LinearOnsets {
        coefficients: a.model.coefficients,
    };
    let started = std::time::Instant::now();
    let fit = fit_speeds(
        config,
        unknowns,
        &data,
        &onsets,
        a.starts.unwrap_or(config.identify.starts),
        config.identify.seed,
    )
    .map_err(anyhow::Error::msg)?;
    let curves: Vec<LevelCurve> = if unknowns.len() == 2 && a.curve_points > 0 {
        data.iter()
            .map(|d| level_curve(config, unknowns, d, &onsets, a.curve_points as usize))
            .collect::<Result<_, _>>()
            .map_err(anyhow::Error::msg)?
    } else {
        Vec::new()
    };
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(out) = &a.write_config {
        // One answer or none: a config is one point, and the fit says which only when the
        // data name one.
        match (fit.reproduced, fit.solutions.len()) {
            (true, 1) => super::identify::write_config(
                config,
                a.model.config.as_deref(),
                out,
                unknowns,
                &fit.solutions[0].values,
            )?,
            (false, _) => anyhow::bail!(
                "--write-config {}: no start reproduces the data within the bounds; nothing written",
                out.display()
            ),
            (true, n) => anyhow::bail!(
                "--write-config {}: {n} distinct answers reproduce the data; nothing written (fit fewer parameters, or narrow their bounds to one answer)",
                out.display()
            ),
        }
    }
    if a.json {
        let value = json!({
            "parameters": unknowns.iter().map(|u| json!({
                "key": u.key, "config": u.start, "from": u.from, "to": u.to,
            })).collect::<Vec<_>>(),
            "data": data,
            "reproduced": fit.reproduced,
            "solutions": fit.solutions,
            "level_curves": curves,
            "starts": fit.starts,
            "evaluations": fit.evaluations,
            "wall_s": wall_s,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print!("{}", text(unknowns, &data, &fit, &curves, wall_s));
    }
    Ok(())
}

fn unit(q: Quantity) -> &'static str {
    match q {
        Quantity::CriticalSpeed => "m/s",
        Quantity::HuntingFrequency => "Hz",
    }
}

fn text(
    unknowns: &[Unknown],
    data: &[Datum],
    fit: &SpeedFit,
    curves: &[LevelCurve],
    wall_s: f64,
) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "identify (measured onsets): {} parameters from {} measured values, {} starts, {} model evaluations in {:.1} s",
        unknowns.len(),
        data.len(),
        fit.starts,
        fit.evaluations,
        wall_s
    );
    for d in data {
        let _ = writeln!(
            out,
            "  measured {}: {} +/- {} {}",
            d.label(),
            d.measured,
            d.sigma,
            unit(d.quantity)
        );
    }
    let _ = match (fit.reproduced, fit.solutions.len()) {
        (false, _) => writeln!(
            out,
            "no start reproduces the data within the bounds; the best optimum:"
        ),
        (true, 1) => writeln!(out, "one optimum reproduces the data:"),
        (true, n) => writeln!(
            out,
            "{n} distinct optima reproduce the data: the data do not decide between them"
        ),
    };
    for (k, s) in fit.solutions.iter().enumerate() {
        let _ = writeln!(out, "solution {} (chi-square {:.2e}):", k + 1, s.chi_square);
        for (i, u) in unknowns.iter().enumerate() {
            let _ = writeln!(
                out,
                "  {:<36} {:>12.6} {:>16}{}",
                u.key,
                s.values[i],
                s.standard_errors[i].map_or("undetermined".into(), |e| format!("+/- {e:.4}")),
                if s.at_bound[i] {
                    "  (at its bound)"
                } else {
                    ""
                }
            );
        }
        for (d, p) in data.iter().zip(&s.predicted) {
            let _ = writeln!(
                out,
                "  {}: model {} against measured {} {}",
                d.label(),
                p.map_or("none in the search range".into(), |p| format!("{p:.5}")),
                d.measured,
                unit(d.quantity)
            );
        }
        for o in &s.onsets {
            if let (Some(v), Some(f), Some(m)) = (o.speed_m_s, o.frequency_hz, o.mode) {
                let _ = writeln!(
                    out,
                    "  onset ({}): {v:.5} m/s, {} mode at {f:.4} Hz{}",
                    o.arrangement.name(),
                    m.name(),
                    o.klingel_hz.map_or(
                        " (no Klingel frequency: not the wheelset's hunting)".into(),
                        |k| { format!(" (Klingel v/S1 {k:.4} Hz)") }
                    )
                );
            }
        }
    }
    if fit
        .solutions
        .iter()
        .any(|s| s.standard_errors.iter().any(Option::is_none))
    {
        let _ = writeln!(
            out,
            "undetermined: fewer independent data than parameters near that optimum ({})",
            if curves.is_empty() {
                "the solutions above are points along what the data leave open"
            } else {
                "the level curves below are the answer"
            }
        );
    }
    for c in curves {
        let _ = writeln!(
            out,
            "level curve of {} = {} {} alone (the pairs that reproduce it):",
            c.datum.label(),
            c.datum.measured,
            unit(c.datum.quantity)
        );
        if c.points.is_empty() {
            let _ = writeln!(out, "  none within the bounds");
            continue;
        }
        let _ = writeln!(out, "  {:<36} {}", unknowns[0].key, unknowns[1].key);
        for (p, q) in &c.points {
            let _ = writeln!(out, "  {p:<36.6} {q:.6}");
        }
    }
    out
}
