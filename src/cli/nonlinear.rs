//! `rig-sim analyze bifurcation` and `campbell`: limit cycles of the nonlinear plant. Both
//! switch on flange contact and creep saturation with the config's `[contact]` parameters.

use super::analyze::{judgement_of, search_of};
use super::args::{BifurcationArgs, CampbellArgs, CycleArgs};
use super::{load_model, output, resolve_setup};
use crate::analysis::boundary::hunting_boundary;
use crate::analysis::continuation::{ContinuationPlan, continue_cycle};
use crate::analysis::limit_cycle::{
    Ramp, RunLength, Settled, cycle_state, ramp_down, settle, settle_from,
};
use crate::analysis::mode::{Mode, roots_by_mode};
use crate::config::RigConfig;
use crate::integrator::FixedStep;
use crate::model::RigModel;
use crate::model::rig::Setup;
use crate::plot::limit_cycle::{bifurcation_svg, campbell_svg};
use crate::rig::build::substep_plan;
use rayon::prelude::*;
use serde_json::json;
use std::io::Write;

/// The continuation's whole budget of simulated time, s (both branches): a fine step with a
/// long dwell stops here instead of running for hours.
const MAX_CONTINUATION_S: f64 = 20_000.0;

/// "Near rest": a lateral displacement far inside every amplitude of interest, m.
const NEAR_REST_M: f64 = 1e-5;

struct Prepared {
    config: RigConfig,
    model: RigModel,
    setup: Setup,
    run: RunLength,
    /// The large start: one and a half flange clearances, m.
    large_m: f64,
    linear_critical_m_s: Option<f64>,
}

fn prepare(a: &CycleArgs) -> anyhow::Result<Prepared> {
    anyhow::ensure!(
        a.v.min > 0.0,
        "--v must start above 0 m/s: a limit cycle needs a running speed"
    );
    anyhow::ensure!(
        a.settle.is_finite() && a.settle >= 0.0 && a.measure.is_finite() && a.measure > 0.0,
        "--settle must be at least 0 s and --measure greater than 0 s"
    );
    let (config, linear) = load_model(&a.model)?;
    let setup = resolve_setup(&config, &a.setup);
    let mut model = linear;
    model.plant = model.plant.with_contact(config.contact_with(true, true));
    let plan = substep_plan(&config, &model, setup, a.v.max)?;
    // The hunting boundary (not a weak island's first crossing) is where hunting starts.
    let linear_critical_m_s =
        hunting_boundary(&linear, &setup, &search_of(&config), &judgement_of(&config))
            .ok()
            .and_then(|b| b.hunting_boundary_m_s);
    eprintln!(
        "{}, {}, {} coefficients; step {} s in {} RK4 substeps; each run {} s + {} s measured",
        setup.describe(),
        model.plant.contact().describe(),
        model.set.name(),
        plan.step_s,
        plan.substeps,
        a.settle,
        a.measure
    );
    Ok(Prepared {
        large_m: 1.5 * config.contact.flange_clearance_m,
        run: RunLength {
            stepper: FixedStep::new(plan.step_s, plan.substeps),
            settle_s: a.settle,
            measure_s: a.measure,
        },
        config,
        model,
        setup,
        linear_critical_m_s,
    })
}

fn settled_json(s: &Settled) -> serde_json::Value {
    json!({
        "amplitude_m": s.amplitude_m,
        "frequency_hz": s.frequency_hz,
        "outcome": s.outcome,
    })
}

fn holds_a_cycle(s: &Settled, clearance_m: f64) -> bool {
    use crate::analysis::limit_cycle::Outcome;
    matches!(s.outcome, Outcome::Cycle | Outcome::Growing) && s.amplitude_m > 0.1 * clearance_m
}

/// The continuation's plan around the linear critical speed `v_c`: the down branch from
/// 1.05 v_c, steps of `step_m_s`, judged as `analyze bifurcation` judges.
fn continuation_plan(
    config: &RigConfig,
    stepper: FixedStep,
    v_c: f64,
    step_m_s: f64,
    max_dwell_s: f64,
) -> ContinuationPlan {
    ContinuationPlan {
        stepper,
        step_m_s,
        top_m_s: 1.05 * v_c,
        bottom_m_s: 0.3 * v_c,
        window_s: 2.0,
        max_dwell_s,
        max_total_s: MAX_CONTINUATION_S,
        hold_m: 0.1 * config.contact.flange_clearance_m,
        disturbance_m: NEAR_REST_M,
    }
}

/// The nonlinear plant's hunting cycle followed down from above the linear boundary `v_c` to
/// its fold, with `analyze bifurcation`'s defaults (from one and a half clearances at 1.05 v_c,
/// steps of 0.2 % of v_c, at most 120 s at each): the subcritical fold `analyze
/// critical-speed` prints beside the linear answers.
pub(super) fn subcritical_fold(
    config: &RigConfig,
    linear: &RigModel,
    setup: &Setup,
    v_c: f64,
) -> anyhow::Result<crate::analysis::continuation::Continuation> {
    let mut model = *linear;
    model.plant = model.plant.with_contact(config.contact_with(true, true));
    let steps = substep_plan(config, &model, *setup, 1.05 * v_c)?;
    let stepper = FixedStep::new(steps.step_s, steps.substeps);
    let plan = continuation_plan(config, stepper, v_c, 0.002 * v_c, 120.0);
    Ok(continue_cycle(
        &model,
        setup,
        &plan,
        1.5 * config.contact.flange_clearance_m,
    ))
}

pub fn bifurcation(a: &BifurcationArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.ramp_rate.is_finite() && a.ramp_rate > 0.0,
        "--ramp-rate must be a deceleration greater than 0 m/s^2"
    );
    let p = prepare(&a.cycle)?;
    let v_c = p.linear_critical_m_s.ok_or_else(|| {
        anyhow::anyhow!(
            "the linear plant has no critical speed in the searched range: no hunting to follow"
        )
    })?;
    let step_m_s = a.step.unwrap_or(0.002 * v_c);
    anyhow::ensure!(
        step_m_s.is_finite() && step_m_s >= 1e-4 * v_c && step_m_s <= 0.2 * v_c,
        "--step must lie between 0.01 % and 20 % of the linear critical speed ({v_c:.4} m/s)"
    );
    anyhow::ensure!(
        a.max_dwell.is_finite() && (1.0..=3600.0).contains(&a.max_dwell),
        "--max-dwell must lie between 1 and 3600 s"
    );
    // The large start: a state on the cycle, settled above the critical speed.
    let cycle_top_m_s = a.cycle.v.max.max(1.1 * v_c);
    let on_cycle = cycle_state(&p.model, &p.setup, cycle_top_m_s, p.large_m, &p.run);
    let speeds: Vec<f64> = a.cycle.v.values().collect();
    let points: Vec<(f64, Settled, Settled)> = speeds
        .par_iter()
        .map(|&v| {
            let from_rest = settle(&p.model, &p.setup, v, NEAR_REST_M, &p.run);
            let from_large = settle_from(&p.model, &p.setup, v, on_cycle, &p.run).0;
            (v, from_rest, from_large)
        })
        .collect();
    let plan = continuation_plan(&p.config, p.run.stepper, v_c, step_m_s, a.max_dwell);
    let continuation = continue_cycle(&p.model, &p.setup, &plan, p.large_m);
    let ramp = Ramp {
        from_m_s: a.cycle.v.max,
        to_m_s: a.cycle.v.min,
        rate_m_s2: a.ramp_rate,
        y0_m: p.large_m,
        sample_s: 1.0,
    };
    let ramp_points = ramp_down(&p.model, &p.setup, &ramp, p.run.stepper);
    let clearance = p.config.contact.flange_clearance_m;
    // Y/Q on the cycle's peak |y| (the flange on; bifurcation always switches it on).
    let climb = p.config.contact.flange_climb(&p.config.wheelset);
    let y_over_q = |s: &Settled| climb.y_over_q(s.amplitude_m);
    let lowest = |start: fn(&(f64, Settled, Settled)) -> &Settled| {
        points
            .iter()
            .filter(|p| holds_a_cycle(start(p), clearance))
            .map(|p| p.0)
            .reduce(f64::min)
    };
    let lowest_cycle = lowest(|p| &p.2);
    let lowest_from_rest = lowest(|p| &p.1);
    let ramp_loss = ramp_points
        .iter()
        .find(|r| r.amplitude_m < 0.1 * clearance)
        .map(|r| r.speed_m_s);
    // Hysteresis: the continued cycle survives below the linear critical speed, and is lost
    // within the continuation (a fold was found, not just the bottom of the range).
    let hysteresis = matches!((lowest_cycle, lowest_from_rest), (Some(l), Some(r)) if l < r)
        || (continuation.lost_m_s.is_some()
            && continuation
                .fold_m_s
                .is_some_and(|f| f < v_c - 0.5 * step_m_s));

    if a.json {
        let value = json!({
            "linear_critical_speed_m_s": p.linear_critical_m_s,
            "contact": p.model.plant.contact().describe(),
            "setup": p.setup.describe(),
            "flange_clearance_m": clearance,
            "points": points.iter().map(|(v, r, l)| json!({
                "v_m_s": v,
                "from_rest": settled_json(r),
                "from_large": settled_json(l),
                "y_over_q": y_over_q(l),
            })).collect::<Vec<_>>(),
            "nadal_limit": climb.nadal_limit,
            "ramp_down": ramp_points,
            "lowest_cycle_speed_m_s": lowest_cycle,
            "lowest_cycle_from_rest_m_s": lowest_from_rest,
            "ramp_down_loss_speed_m_s": ramp_loss,
            "hysteresis": hysteresis,
            "continuation": continuation,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        let mut out = std::io::stdout().lock();
        writeln!(
            out,
            "linear critical speed: {}",
            p.linear_critical_m_s
                .map_or("none in the searched range".into(), |v| format!(
                    "{v:.4} m/s"
                ))
        )?;
        writeln!(
            out,
            "{:>8}  {:>16} {:<9}  {:>17} {:<9}  {:>6}",
            "v [m/s]", "from rest [mm]", "", "from large [mm]", "", "Y/Q"
        )?;
        for (v, r, l) in &points {
            writeln!(
                out,
                "{v:>8.3}  {:>16.4} {:<9}  {:>17.4} {:<9}  {:>6.3}{}",
                r.amplitude_m * 1e3,
                format!("{:?}", r.outcome).to_lowercase(),
                l.amplitude_m * 1e3,
                format!("{:?}", l.outcome).to_lowercase(),
                y_over_q(l),
                if y_over_q(l) > climb.nadal_limit {
                    "  over Nadal's limit at its peak (instantaneous)"
                } else {
                    ""
                }
            )?;
        }
        writeln!(
            out,
            "Y/Q: the flange force at the cycle's peak |y| over the wheel load, an instantaneous peak (over the limit for a few ms of each flange contact; the daemon's flange-climb risk averages Y/Q over {} m of travel, docs/model.md); Nadal's limit {:.3} (flange angle {} deg, mu {})",
            p.config.contact.climb_window_m,
            climb.nadal_limit,
            p.config.contact.flange_angle_deg,
            p.config.contact.friction_coefficient
        )?;
        let show = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.3} m/s"));
        let fine = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.4} m/s"));
        writeln!(
            out,
            "continuation (step {:.4} m/s, {:.2} % of v_c): cycle held down to {}, lost at {}; rest loses to the cycle at {}; window {}",
            continuation.step_m_s,
            100.0 * continuation.step_m_s / v_c,
            fine(continuation.fold_m_s),
            fine(continuation.lost_m_s),
            fine(continuation.onset_m_s),
            fine(continuation.window_m_s)
        )?;
        if continuation.budget_exhausted {
            writeln!(
                out,
                "continuation stopped: its budget of {MAX_CONTINUATION_S} simulated seconds ran out (a larger --step or a shorter --max-dwell)"
            )?;
        }
        let ramp_text = match ramp_loss {
            Some(v) => format!("loses it at {v:.3} m/s"),
            None => format!("still holds it at the ramp's end, {:.3} m/s", a.cycle.v.min),
        };
        writeln!(
            out,
            "lowest speed holding a cycle: from a large start {}, from rest {}; ramp-down at {} m/s^2 {ramp_text}",
            show(lowest_cycle),
            show(lowest_from_rest),
            a.ramp_rate,
        )?;
        writeln!(
            out,
            "{}",
            if hysteresis {
                "hysteresis: a large cycle survives below the speed where rest becomes unstable (subcritical Hopf)"
            } else {
                "no hysteresis found: the continued cycle is lost at or above v_c (supercritical at this step; --step refines)"
            }
        )?;
    }
    if let Some(path) = &a.svg {
        let svg = bifurcation_svg(
            &points,
            &ramp_points,
            p.linear_critical_m_s,
            clearance,
            &continuation,
        );
        std::fs::write(path, svg)?;
    }
    Ok(())
}

pub fn campbell(a: &CampbellArgs) -> anyhow::Result<()> {
    let p = prepare(&a.cycle)?;
    let wavelength_m = p.model.kinematic_wavelength_m();
    let speeds: Vec<f64> = a.cycle.v.values().collect();
    let rows: Vec<CampbellRow> = speeds
        .par_iter()
        .map(|&v| {
            let s = settle(&p.model, &p.setup, v, p.large_m, &p.run);
            // The wheelset's (hunting) mode, judged by mode shape: the cycle is its.
            let mode = roots_by_mode(&p.model, &p.setup, v)[Mode::Wheelset.index()];
            CampbellRow {
                v_m_s: v,
                settled: s,
                klingel_hz: v / wavelength_m,
                eigen_hz: mode.frequency_hz,
            }
        })
        .collect();
    let mut out = match &a.csv {
        Some(path) => Some(output::create(path)?),
        None => None,
    };
    if let Some(o) = out.as_mut() {
        writeln!(
            o,
            "v_m_s,frequency_hz,amplitude_m,outcome,klingel_frequency_hz,eigen_frequency_hz"
        )?;
        for r in &rows {
            writeln!(
                o,
                "{},{},{},{},{},{}",
                r.v_m_s,
                r.settled
                    .frequency_hz
                    .map_or(String::new(), |f| f.to_string()),
                r.settled.amplitude_m,
                format!("{:?}", r.settled.outcome).to_lowercase(),
                r.klingel_hz,
                r.eigen_hz
            )?;
        }
        o.flush()?;
    } else {
        let mut o = std::io::stdout().lock();
        writeln!(
            o,
            "{:>8} {:>10} {:>14} {:>10} {:>10}",
            "v [m/s]", "f [Hz]", "amplitude [mm]", "Klingel", "eigen"
        )?;
        for r in &rows {
            writeln!(
                o,
                "{:>8.3} {:>10} {:>14.4} {:>10.4} {:>10.4}",
                r.v_m_s,
                r.settled
                    .frequency_hz
                    .map_or("-".to_string(), |f| format!("{f:.4}")),
                r.settled.amplitude_m * 1e3,
                r.klingel_hz,
                r.eigen_hz
            )?;
        }
    }
    if let Some(path) = &a.svg {
        let points: Vec<_> = rows
            .iter()
            .map(|r| {
                (
                    r.v_m_s,
                    r.settled.frequency_hz,
                    r.settled.amplitude_m,
                    r.klingel_hz,
                    r.eigen_hz,
                )
            })
            .collect();
        std::fs::write(path, campbell_svg(&points, p.linear_critical_m_s))?;
    }
    Ok(())
}

struct CampbellRow {
    v_m_s: f64,
    settled: Settled,
    klingel_hz: f64,
    eigen_hz: f64,
}
