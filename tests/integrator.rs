//! The integrator against exact solutions: RK4's fourth order on the linear model, the
//! eigenvalue growth rate, and stability through a spin-up from rest.

use nalgebra::{Matrix6, Vector6};
use rig_sim::analysis::eigen::leading_eigenvalue;
use rig_sim::analysis::substeps::plan_substeps;
use rig_sim::integrator::FixedStep;
use rig_sim::model::plant::idx;
use rig_sim::model::rig::Setup;
use rig_sim::model::{Gimbal, Operating, RigModel, State};
use rig_sim::sim::Simulation;

/// The RK4 state after `duration_s` at step `h_s`, and the exact `exp(A t) x0`.
fn error_at_step(h_s: f64) -> f64 {
    let m = RigModel::default();
    let op = m.operating(&Setup::passive(6.0), 2.9);
    let a: Matrix6<f64> = m.plant.free_matrix(op.speed_m_s, op.rotor_rad_s);
    let x0 = State::new(1e-3, 2e-3, 0.01, 0.0, 0.0, 0.0);
    let duration_s = 0.5;
    let exact: Vector6<f64> = (a * duration_s).exp() * x0;
    let steps = (duration_s / h_s).round() as u64;
    let mut sim = Simulation::new(m.plant, FixedStep::new(h_s, 1), op, x0);
    for _ in 0..steps {
        sim.step();
    }
    (sim.state - exact).norm() / exact.norm()
}

#[test]
fn rk4_converges_at_fourth_order_against_the_matrix_exponential() {
    let coarse = error_at_step(1e-3);
    let fine = error_at_step(5e-4);
    let ratio = coarse / fine;
    // Halving the step divides a fourth-order error by 2^4 = 16.
    assert!(
        (14.0..18.0).contains(&ratio),
        "error ratio {ratio} ({coarse:e} / {fine:e})"
    );
    assert!(coarse < 1e-6, "{coarse}");
}

/// Growth rate (1/s) of the lateral envelope over the last half of a run.
fn simulated_growth_rate(speed_m_s: f64, duration_s: f64) -> f64 {
    let m = RigModel::default();
    let step_s = 1e-3;
    let plan = plan_substeps(&m, &[Setup::LOCKED], step_s, 6.0).unwrap();
    let op = m.operating(&Setup::LOCKED, speed_m_s);
    let mut sim = Simulation::new(
        m.plant,
        FixedStep::new(step_s, plan.substeps),
        op,
        State::ith(idx::Y, 1e-3),
    );
    // A quadratic form that does not oscillate along the leading mode would need its
    // eigenvector; the envelope of |y| over whole periods serves instead.
    let window = (0.5 / step_s) as usize; // longer than one hunting period (about 0.45 s)
    let steps = (duration_s / step_s) as usize;
    let mut peaks = Vec::new();
    let mut peak = 0.0_f64;
    for n in 1..=steps {
        sim.step();
        peak = peak.max(sim.state[idx::Y].abs());
        if n % window == 0 {
            peaks.push((sim.time_s(), peak.ln()));
            peak = 0.0;
        }
    }
    let late = &peaks[peaks.len() / 2..];
    let (t0, l0) = late[0];
    let (t1, l1) = late[late.len() - 1];
    (l1 - l0) / (t1 - t0)
}

#[test]
fn decays_below_and_grows_above_the_critical_speed_at_the_eigenvalue_rate() {
    let m = RigModel::default();
    for speed in [2.5, 3.0, 3.5] {
        let expected = leading_eigenvalue(&m, &Setup::LOCKED, speed).re;
        let measured = simulated_growth_rate(speed, 40.0);
        assert_eq!(measured.signum(), expected.signum(), "speed {speed}");
        assert!(
            (measured - expected).abs() < 0.05 * expected.abs(),
            "speed {speed}: simulated {measured}, eigenvalue {expected}"
        );
    }
}

#[test]
fn one_rk4_step_at_rest_is_unstable_so_the_planned_substeps_are_needed() {
    let m = RigModel::default();
    let step_s = 1e-3;
    let plan = plan_substeps(&m, &[Setup::LOCKED, Setup::passive(6.0)], step_s, 6.0).unwrap();
    assert!(plan.substeps > 1, "{plan:?}");
    assert_eq!(
        plan.worst_speed_m_s, 0.0,
        "the stiffest point is the roller at rest"
    );
    let at_rest = Operating {
        speed_m_s: 0.0,
        rotor_rad_s: 0.0,
        gimbal: Gimbal::Free,
        lateral_excitation_m_s2: 0.0,
    };
    let run = |substeps| {
        let mut sim = Simulation::new(
            m.plant,
            FixedStep::new(step_s, substeps),
            at_rest,
            State::new(1e-3, 0.0, 0.0, 0.01, 0.0, 0.0),
        );
        for _ in 0..2000 {
            sim.step();
        }
        sim.state.norm()
    };
    assert!(
        run(1) > 1e3 || !run(1).is_finite(),
        "a single step should blow up at rest"
    );
    assert!(run(plan.substeps) < 0.02);
}

#[test]
fn spin_up_from_rest_through_the_regularised_range_stays_bounded() {
    let m = RigModel::default();
    let step_s = 1e-3;
    let plan = plan_substeps(&m, &[Setup::passive(6.0)], step_s, 6.0).unwrap();
    let setup = Setup::passive(6.0);
    let mut sim = Simulation::new(
        m.plant,
        FixedStep::new(step_s, plan.substeps),
        m.operating(&setup, 0.0),
        State::ith(idx::Y, 1e-3),
    );
    // Roller from rest to 2 m/s (below v_c) at 1 m/s^2, then held there for 40 s.
    let mut peak = 0.0_f64;
    for n in 0..42_000 {
        let v = (n as f64 * step_s).min(2.0);
        sim.operating = m.operating(&setup, v);
        sim.step();
        assert!(
            sim.state.iter().all(|x| x.is_finite()),
            "t {}: {:?}",
            sim.time_s(),
            sim.state
        );
        peak = peak.max(sim.state.norm());
    }
    // The lightly damped gimbal mode (-0.077 1/s) decays by e^-3 over the hold.
    assert!(
        sim.state.norm() < 0.2 * peak,
        "final {} vs peak {peak}",
        sim.state.norm()
    );
}
