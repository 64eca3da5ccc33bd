//! Substeps by speed band against a reference run of 20 substeps per tick: at every running
//! speed from rest to the roller's top speed, kicked, gimbal free (passive and driven) and
//! clamped, the bands' state error stays within the worst error of the single count planned
//! for rest (the plan before bands). The linear law: where the nonlinear plant touches a
//! stop or its flange above the critical speed, two integrations of it part ways like any
//! two runs of a limit cycle, and a pointwise error says nothing about the step.

use rig_sim::config::RigConfig;
use rig_sim::integrator::{FixedStep, SubstepBands};
use rig_sim::model::rig::Setup;
use rig_sim::model::{Contact, Gimbal, Rotor, State};
use rig_sim::rig::build::substep_plan;
use rig_sim::sim::Simulation;

fn shipped() -> RigConfig {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.toml")).unwrap();
    toml::from_str(&text).unwrap()
}

/// 5 s at 1 kHz.
const TICKS: usize = 5_000;

/// Every tick's state of a run at `speed_m_s` from a kick of 1 mm, 2 mrad and 10 mrad.
fn run(
    config: &RigConfig,
    setup: Setup,
    speed_m_s: f64,
    stepper: FixedStep,
    bands: SubstepBands,
) -> Vec<State> {
    let model = config.model(None);
    let plant = model.plant.with_contact(Contact::LINEAR);
    let mut sim = Simulation::new(
        plant,
        stepper,
        model.operating(&setup, speed_m_s),
        State::new(1e-3, 2e-3, 1e-2, 0.0, 0.0, 0.0),
    )
    .with_bands(bands);
    (0..TICKS)
        .map(|_| {
            sim.step();
            sim.state
        })
        .collect()
}

/// The largest error of `run` against `reference`, each state component relative to the
/// reference's largest magnitude of it.
fn error(run: &[State], reference: &[State]) -> f64 {
    let mut worst = 0.0_f64;
    for i in 0..6 {
        let scale = reference.iter().map(|x| x[i].abs()).fold(0.0, f64::max);
        if scale > 0.0 {
            for (x, r) in run.iter().zip(reference) {
                worst = worst.max((x[i] - r[i]).abs() / scale);
            }
        }
    }
    worst
}

#[test]
fn bands_keep_the_state_error_of_the_count_planned_for_rest() {
    let config = shipped();
    let model = config.model(None);
    let top_m_s = config.roller.max_speed_m_s;
    let passive = Setup::passive(config.gimbal.gear_ratio);
    let setups = [
        passive,
        passive.with_gimbal(Gimbal::Locked),
        Setup {
            rotor: Rotor::Driven { rotor_rad_s: 300.0 },
            ..passive
        },
    ];
    for setup in setups {
        let plan = substep_plan(&config, &model, setup, top_m_s).unwrap();
        assert!(
            plan.bands.bands().count() > 1 && plan.bands.bands().last().unwrap().1 < plan.substeps,
            "the shipped plant runs fewer substeps at speed: {}",
            plan.bands.describe()
        );
        let single = FixedStep::new(plan.step_s, plan.substeps);
        let (mut single_worst, mut banded_worst) = (0.0_f64, 0.0_f64);
        let mut rows = Vec::new();
        // Every band's edges and its middle, and rest.
        let mut speeds = vec![0.0, top_m_s];
        for (b, _) in plan.bands.bands().enumerate() {
            let (lo, hi) = plan.bands.range_m_s(b);
            let hi = hi.min(top_m_s);
            speeds.extend([lo, 0.5 * (lo + hi), hi]);
        }
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        for v in speeds {
            let reference = run(
                &config,
                setup,
                v,
                FixedStep::new(plan.step_s, 20),
                SubstepBands::uniform(20),
            );
            let e_single = error(
                &run(
                    &config,
                    setup,
                    v,
                    single,
                    SubstepBands::uniform(plan.substeps),
                ),
                &reference,
            );
            let e_banded = error(&run(&config, setup, v, single, plan.bands), &reference);
            assert!(e_single.is_finite() && e_banded.is_finite(), "{v} m/s");
            single_worst = single_worst.max(e_single);
            banded_worst = banded_worst.max(e_banded);
            rows.push(format!("{v:.3} m/s {e_single:.1e} {e_banded:.1e}"));
        }
        eprintln!(
            "{}: {}; error against 20 substeps ({} substeps, bands): {}; worst {single_worst:.2e}, {banded_worst:.2e} (tick error of the plan {:.2e})",
            setup.describe(),
            plan.bands.describe(),
            plan.substeps,
            rows.join("; "),
            plan.tick_error
        );
        assert!(
            banded_worst <= single_worst,
            "{}: bands {banded_worst:e} against {single_worst:e}",
            setup.describe()
        );
    }
}

#[test]
fn a_plant_needing_more_substeps_than_the_bands_give_is_refused() {
    use rig_sim::rig::build::plant_spectra;
    let config = shipped();
    let model = config.model(None);
    let setup = Setup::passive(config.gimbal.gear_ratio);
    let plan = substep_plan(&config, &model, setup, config.roller.max_speed_m_s).unwrap();
    let spectra = plant_spectra(&config, &model, setup, config.roller.max_speed_m_s);
    assert_eq!(spectra.fits(plan.step_s, &plan.bands), Ok(()));
    // Every band one substep short of its plan: somewhere a speed needs more.
    let short: Vec<(f64, u32)> = plan
        .bands
        .bands()
        .map(|(from, n)| (from, n.saturating_sub(1).max(1)))
        .collect();
    let short = SubstepBands::new(&short, plan.bands.hysteresis_m_s()).unwrap();
    assert!(spectra.fits(plan.step_s, &short).is_err());
    // One band of a single substep: refused at rest.
    match spectra.fits(plan.step_s, &SubstepBands::uniform(1)) {
        Err(rig_sim::analysis::substeps::FitError::Band {
            speed_m_s, planned, ..
        }) => assert!(speed_m_s == 0.0 && planned == 1),
        other => panic!("{other:?}"),
    }
}
