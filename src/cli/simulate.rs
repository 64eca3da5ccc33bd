//! `rig-sim simulate`: the daemon's plant and integrator, run offline as fast as it goes.

use super::args::SimulateArgs;
use super::{load_model, output, resolve_setup};
use crate::analysis::eigen::leading_eigenvalue;
use crate::integrator::FixedStep;
use crate::model::State;
use crate::model::plant::idx;
use crate::rig::build::substep_plan;
use crate::sim::Simulation;
use std::io::Write;

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.speed.is_finite() && args.speed >= 0.0,
        "--speed must be a finite speed of at least 0 m/s, got {}",
        args.speed
    );
    anyhow::ensure!(
        args.duration.is_finite() && args.duration > 0.0,
        "--duration must be a finite time greater than 0 s, got {}",
        args.duration
    );
    anyhow::ensure!(
        args.kick_y.is_finite(),
        "--kick-y must be a finite displacement in m"
    );
    let (config, model) = load_model(&args.model)?;
    let setup = resolve_setup(&config, &args.setup);
    let step_s = 1.0 / config.realtime.rate_hz;
    let plan = substep_plan(&config, &model, setup, args.speed)?;
    eprintln!(
        "step {:.6} s in {} (stiffest at {:.3} m/s, spectral radius {:.0} 1/s); {}, {} coefficients",
        step_s,
        plan.bands.describe(),
        plan.worst_speed_m_s,
        plan.spectral_radius_per_s,
        setup.describe(),
        model.set.name()
    );

    let operating = model.operating(&setup, args.speed);
    let start = State::ith(idx::Y, args.kick_y);
    let mut sim = Simulation::new(
        model.plant,
        FixedStep::new(step_s, plan.substeps),
        operating,
        start,
    )
    .with_bands(plan.bands);
    let steps = (args.duration / step_s).round() as u64;
    let mut csv = args.csv.as_deref().map(output::create).transpose()?;
    if let Some(out) = csv.as_mut() {
        writeln!(
            out,
            "t_s,y_m,psi_rad,xi_rad,y_dot_m_s,psi_dot_rad_s,xi_dot_rad_s"
        )?;
        write_row(out, &sim)?;
    }
    // Peak |y| in the first and last tenth of the run: the envelope's trend.
    let tenth = (steps / 10).max(1);
    let (mut early_peak_m, mut late_peak_m) = (0.0_f64, 0.0_f64);
    let started = std::time::Instant::now();
    for n in 1..=steps {
        sim.step();
        let y = sim.state[idx::Y].abs();
        if n <= tenth {
            early_peak_m = early_peak_m.max(y);
        }
        if n > steps - tenth {
            late_peak_m = late_peak_m.max(y);
        }
        if let Some(out) = csv.as_mut() {
            write_row(out, &sim)?;
        }
    }
    if let Some(out) = csv.as_mut() {
        out.flush()?;
    }
    let wall_s = started.elapsed().as_secs_f64();
    let mode = leading_eigenvalue(&model, &setup, args.speed);
    eprintln!(
        "{steps} steps, {:.3} s simulated in {wall_s:.3} s wall ({:.0}x real time)",
        sim.time_s(),
        sim.time_s() / wall_s.max(1e-9)
    );
    eprintln!(
        "peak |y|: first tenth {early_peak_m:.3e} m, last tenth {late_peak_m:.3e} m; leading eigenvalue {:.4} {:+.4}i 1/s ({})",
        mode.re,
        mode.im,
        if mode.re < 0.0 {
            "stable: decays"
        } else {
            "unstable: grows"
        }
    );
    Ok(())
}

/// A row, floats in the shortest text that reads back (as samples.csv writes them).
fn write_row(out: &mut dyn Write, sim: &Simulation) -> std::io::Result<()> {
    use crate::ipc::csv::Shortest as S;
    let x = &sim.state;
    writeln!(
        out,
        "{},{},{},{},{},{},{}",
        S(sim.time_s()),
        S(x[0]),
        S(x[1]),
        S(x[2]),
        S(x[3]),
        S(x[4]),
        S(x[5])
    )
}
