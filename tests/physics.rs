//! Physics invariants of the linear plant, each against something independent of the code
//! under test: a closed form, a second statement of the model, or a symmetry.

use nalgebra::{Complex, Matrix4, Matrix6};
use rig_sim::analysis::eigen::{SweepSpectrum, eigenvalues, max_real_part};
use rig_sim::analysis::{SpeedSearch, critical_speed};
use rig_sim::model::rig::Setup;
use rig_sim::model::{CoefficientSet, Gimbal, GyroParams, RigModel, WheelsetParams, dimensionless};

fn model(set: CoefficientSet) -> RigModel {
    RigModel::new(WheelsetParams::default(), GyroParams::default(), set, 0.1)
}

fn free(rotor_rad_s: f64) -> Setup {
    Setup::driven(rotor_rad_s)
}

fn sorted(mut values: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
    values.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    values
}

fn assert_same_spectrum(a: Vec<Complex<f64>>, b: Vec<Complex<f64>>, rel: f64) {
    let (a, b) = (sorted(a), sorted(b));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).norm() <= rel * x.norm().max(1.0), "{x} vs {y}");
    }
}

// The paper's parameter table (section 3.1), as printed: the oracles below read these
// numbers, never the crate's parameter helpers.
const M_KG: f64 = 17.00;
const GAMMA_E: f64 = 0.0466;
const CONTACT_SPACING_M: f64 = 0.0971; // 2 d0
const R0_M: f64 = 0.0364;
const SPRING_LENGTH_M: f64 = 0.0712; // l
const SPRING_NATURAL_LENGTH_M: f64 = 0.0700; // l0
const KAPPA_X_N: f64 = 5322.0;
const KAPPA_Y_N: f64 = 4257.0;
const OMEGA_Y_RAD_S: f64 = 7.8540;
const OMEGA_PSI_RAD_S: f64 = 18.850;
const J0_KG_M2: f64 = 0.06187;

/// The Routh-Hurwitz closed form of docs/model.md for the clamped gimbal (2 DOF), on the
/// table's numbers: `k_y = M omega_y^2 (1 - l0/l)`, `k_psi = J0 omega_psi^2`.
fn closed_form_critical_speed_from_the_table() -> f64 {
    let (m, c, f11, f22, r0) = (M_KG, J0_KG_M2, KAPPA_X_N, KAPPA_Y_N, R0_M);
    let b = CONTACT_SPACING_M / 2.0;
    let k_y = M_KG * OMEGA_Y_RAD_S.powi(2) * (1.0 - SPRING_NATURAL_LENGTH_M / SPRING_LENGTH_M);
    let k_psi = J0_KG_M2 * OMEGA_PSI_RAD_S.powi(2);
    let a = c * f22 + b * b * f11 * m;
    let v2 = 4.0 * b * r0 * a * (b * b * f11 * k_y + f22 * k_psi)
        / (4.0 * GAMMA_E * a * a - b * r0 * (m * k_psi - c * k_y).powi(2));
    v2.sqrt()
}

/// Routh-Hurwitz for any clamped 2-DOF wheelset written as
/// `y'' + (d1/v) y' + k1 y - c12 psi = 0`, `psi'' + (d2/v) psi' + c21 y + k2 psi = 0`:
/// the characteristic polynomial `l^4 + c1 l^3 + c2 l^2 + c3 l + c4` loses stability where
/// `c1 c2 c3 - c3^2 - c1^2 c4 = 0`, which is linear in `1/v^2`.
fn hurwitz_critical_speed(d1: f64, d2: f64, k1: f64, k2: f64, c12: f64, c21: f64) -> f64 {
    let v2 = (d1 + d2) * d1 * d2 * (d1 * k2 + d2 * k1)
        / ((d1 + d2).powi(2) * c12 * c21 - d1 * d2 * (k1 - k2).powi(2));
    v2.sqrt()
}

#[test]
fn clamped_critical_speed_matches_the_routh_hurwitz_closed_form() {
    let expected = closed_form_critical_speed_from_the_table();
    // docs/model.md prints the closed form's value.
    assert!(
        (expected - 2.73991731729).abs() < 1e-10,
        "closed form on the table's numbers: {expected}"
    );
    let m = model(CoefficientSet::Physical);
    let found = critical_speed(&m, &Setup::LOCKED, &SpeedSearch::default()).unwrap();
    assert!(
        (found.speed_m_s - expected).abs() < 1e-8,
        "{} vs closed form {expected}",
        found.speed_m_s
    );
    // And it is near the rig's measured 2.70 m/s.
    assert!((found.speed_m_s - 2.70).abs() < 0.1);
}

#[test]
fn the_general_hurwitz_condition_reduces_to_the_closed_form() {
    // The form used for the printed coefficients below, on the table's SI equations.
    let d0 = CONTACT_SPACING_M / 2.0;
    let k_y = M_KG * OMEGA_Y_RAD_S.powi(2) * (1.0 - SPRING_NATURAL_LENGTH_M / SPRING_LENGTH_M);
    let general = hurwitz_critical_speed(
        2.0 * KAPPA_Y_N / M_KG,
        2.0 * d0 * d0 * KAPPA_X_N / J0_KG_M2,
        k_y / M_KG,
        OMEGA_PSI_RAD_S.powi(2),
        2.0 * KAPPA_Y_N / M_KG,
        2.0 * d0 * KAPPA_X_N * GAMMA_E / (R0_M * J0_KG_M2),
    );
    let closed = closed_form_critical_speed_from_the_table();
    assert!((general - closed).abs() < 1e-12, "{general} vs {closed}");
}

#[test]
fn klingel_wavelength_and_hunting_frequency_near_onset() {
    let m = model(CoefficientSet::Physical);
    let s1 = 2.0 * std::f64::consts::PI * (0.0971 / 2.0 * 0.0364 / 0.0466_f64).sqrt();
    assert!((m.kinematic_wavelength_m() - s1).abs() < 1e-12);
    assert!((s1 - 1.2236).abs() < 1e-4, "S1 uses the half spacing d0");
    let found = critical_speed(&m, &Setup::LOCKED, &SpeedSearch::default()).unwrap();
    let klingel_hz = found.speed_m_s / s1;
    assert!(
        (found.frequency_hz - klingel_hz).abs() / klingel_hz < 0.01,
        "{} vs {klingel_hz}",
        found.frequency_hz
    );
}

#[test]
fn gyroscopic_terms_do_no_work_so_stability_is_symmetric_in_omega() {
    let m = model(CoefficientSet::Physical);
    for v in [0.3, 1.0, 1.5, 2.9, 4.0] {
        for omega in [50.0, 300.0, 777.0, 2000.0] {
            let plus = max_real_part(&m, &free(omega), v);
            let minus = max_real_part(&m, &free(-omega), v);
            assert!(
                (plus - minus).abs() < 1e-9 * plus.abs().max(1.0),
                "v {v} Omega {omega}: {plus} vs {minus}"
            );
        }
    }
}

/// The gyroscopic pair is skew: in the mass-weighted second-order form `M q'' + G q' + ...`
/// the rotor's part of the damping, `G = M (D(Omega) - D(0))`, satisfies `G + G^T = 0` with
/// `G[psi][xi] = J''y Omega` (+H xi' in yaw, -H psi' in the gimbal, docs/model.md). The
/// Omega -> -Omega symmetry above holds for a symmetric pair too (the paper's eq. (3) sign), so
/// it cannot tell them apart; this can. The printed coefficient set's d_c23 and d_c32 do not
/// follow from one J''y: its pair is not skew (J0 d_c23 against J_xi d_c32).
#[test]
fn the_gyroscopic_coupling_is_skew_in_the_mass_weighted_form() {
    let skew_error = |set: CoefficientSet, omega: f64| {
        let m = model(set);
        let inertia = [
            m.wheelset.mass_kg,
            m.wheelset.yaw_inertia_kg_m2,
            m.gyro.gimbal_total_inertia_kg_m2(),
        ];
        let (d_spin, _) = m.plant.second_order(3.0, omega);
        let (d_rest, _) = m.plant.second_order(3.0, 0.0);
        let g = |i: usize, j: usize| inertia[i] * (d_spin[(i, j)] - d_rest[(i, j)]);
        let h = m.gyro.rotor_spin_inertia_kg_m2 * omega;
        let mut worst = 0.0_f64;
        for i in 0..3 {
            for j in 0..3 {
                worst = worst.max((g(i, j) + g(j, i)).abs() / h);
            }
        }
        (worst, g(1, 2) / h)
    };
    for omega in [100.0, 500.0, -300.0] {
        let (worst, yaw_entry) = skew_error(CoefficientSet::Physical, omega);
        assert!(worst < 1e-9, "Omega {omega}: G + G^T = {worst} H");
        assert!((yaw_entry - 1.0).abs() < 1e-9, "G[psi][xi] = {yaw_entry} H");
    }
    let (printed, _) = skew_error(CoefficientSet::Paper, 500.0);
    assert!(
        printed > 0.1,
        "the printed set's pair: G + G^T = {printed} H"
    );
}

#[test]
fn dimensionless_form_gives_the_same_eigenvalues_scaled_by_omega_psi() {
    for set in [CoefficientSet::Physical, CoefficientSet::Paper] {
        let m = model(set);
        let (d0, w) = (m.wheelset.half_spacing_m(), m.wheelset.yaw_frequency_rad_s);
        for (v, omega) in [(0.5, 0.0), (2.7, 100.0), (3.3, 450.0), (6.0, 1200.0)] {
            let si = m
                .plant
                .free_matrix(v, omega)
                .complex_eigenvalues()
                .iter()
                .copied()
                .collect();
            let star = dimensionless::state_matrix(&m.coefficients, v / (d0 * w), omega / w);
            let scaled = star.complex_eigenvalues().iter().map(|z| z * w).collect();
            assert_same_spectrum(si, scaled, 1e-9);
        }
    }
}

/// The SI equations of docs/model.md written from the table, with no coefficient in between.
fn table_matrix(w: &WheelsetParams, g: &GyroParams, v: f64, omega: f64) -> Matrix6<f64> {
    let d0 = w.half_spacing_m();
    let (m, j0, jxi) = (
        w.mass_kg,
        w.yaw_inertia_kg_m2,
        g.gimbal_total_inertia_kg_m2(),
    );
    let h = g.rotor_spin_inertia_kg_m2 * omega;
    let c_xi = g.gimbal_damping_n_m_s_rad(w.yaw_frequency_rad_s);
    let mut a = Matrix6::zeros();
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
    }
    a[(3, 3)] = -2.0 * w.creep_lateral_n / (v * m);
    a[(3, 0)] = -w.lateral_stiffness_n_m() / m;
    a[(3, 1)] = 2.0 * w.creep_lateral_n / m;
    a[(4, 4)] = -2.0 * d0 * d0 * w.creep_longitudinal_n / (v * j0);
    a[(4, 0)] = -2.0 * d0 * w.creep_longitudinal_n * w.conicity / (w.rolling_radius_m * j0);
    a[(4, 1)] = -w.yaw_stiffness_n_m_rad() / j0;
    a[(4, 5)] = -h / j0;
    a[(5, 4)] = h / jxi;
    a[(5, 5)] = -c_xi / jxi;
    a[(5, 2)] = -g.gimbal_stiffness_n_m_rad() / jxi;
    a
}

#[test]
fn physical_set_reproduces_the_si_equations_of_the_table() {
    let m = model(CoefficientSet::Physical);
    for (v, omega) in [(0.2, 10.0), (2.7, 300.0), (5.0, -800.0)] {
        let ours = m.plant.free_matrix(v, omega);
        let table = table_matrix(&m.wheelset, &m.gyro, v, omega);
        assert!(
            (ours - table).norm() <= 1e-12 * table.norm(),
            "v {v}: {ours} vs {table}"
        );
    }
    let locked: Matrix4<f64> = m.plant.locked_matrix(2.7);
    let table = table_matrix(&m.wheelset, &m.gyro, 2.7, 0.0);
    let keep = [0, 1, 3, 4];
    for (i, &r) in keep.iter().enumerate() {
        for (j, &c) in keep.iter().enumerate() {
            assert!((locked[(i, j)] - table[(r, c)]).abs() <= 1e-12 * table.norm());
        }
    }
}

#[test]
fn printed_coefficients_give_a_visibly_different_model() {
    // Eqs. (4)-(5) of the paper, clamped, lengths scaled by d0 and time by 1/omega_psi:
    //   y'' + d_c11/v* y' + k_c11 y - k_c12 psi = 0,  psi'' + k_c21 y + d_c22/v* psi' + psi = 0,
    // with eq. (7)'s coefficients as printed and v = v* d0 omega_psi.
    let (d_c11, k_c11, k_c12, k_c21, d_c22) = (29.034, 0.00292, 29.034, 1.4094, 23.505);
    let v_star = hurwitz_critical_speed(d_c11, d_c22, k_c11, 1.0, k_c12, k_c21);
    let paper_expected = v_star * CONTACT_SPACING_M / 2.0 * OMEGA_PSI_RAD_S;
    let physical_expected = closed_form_critical_speed_from_the_table();

    let physical = critical_speed(
        &model(CoefficientSet::Physical),
        &Setup::LOCKED,
        &SpeedSearch::default(),
    )
    .unwrap();
    let paper = critical_speed(
        &model(CoefficientSet::Paper),
        &Setup::LOCKED,
        &SpeedSearch::default(),
    )
    .unwrap();
    assert!(
        (paper.speed_m_s - paper_expected).abs() < 1e-8,
        "paper set {} vs closed form on the printed coefficients {paper_expected}",
        paper.speed_m_s
    );
    let shift = (paper.speed_m_s - physical.speed_m_s) / physical.speed_m_s;
    let expected_shift = (paper_expected - physical_expected) / physical_expected;
    assert!(
        (shift - expected_shift).abs() < 1e-8,
        "relative shift {shift} vs {expected_shift} from the closed forms"
    );
    // k_c21 printed 1.4094 instead of 1.461 moves the clamped critical speed by about 2 %.
    assert!(shift > 0.01 && shift < 0.03, "relative shift {shift}");
}

#[test]
fn below_the_regularisation_speed_the_plant_is_finite_and_stable_at_rest() {
    let m = model(CoefficientSet::Physical);
    for v in [0.0, 1e-9, 0.01, 0.05, 0.099] {
        let values = eigenvalues(&m, &free(300.0), v);
        assert!(values.iter().all(|z| z.re.is_finite() && z.im.is_finite()));
        assert!(values.iter().all(|z| z.re <= 1e-9), "v {v}: {values:?}");
    }
    // Continuous through v_reg.
    let below = max_real_part(&m, &Setup::LOCKED, 0.1 - 1e-9);
    let above = max_real_part(&m, &Setup::LOCKED, 0.1 + 1e-9);
    assert!((below - above).abs() < 1e-6);
}

#[test]
fn passive_gyroscopic_damper_raises_the_critical_speed() {
    let m = model(CoefficientSet::Physical);
    let clamped = critical_speed(&m, &Setup::LOCKED, &SpeedSearch::default())
        .unwrap()
        .speed_m_s;
    let passive = Setup::passive(6.0);
    let with_damper = critical_speed(&m, &passive, &SpeedSearch::default())
        .unwrap()
        .speed_m_s;
    // The rig measured +18.5 %; the model with the assumed ratio gives about +11 %.
    assert!(with_damper > clamped * 1.05, "{with_damper} vs {clamped}");
}

#[test]
fn sweep_fast_path_agrees_with_the_general_eigenvalue_solver() {
    let m = model(CoefficientSet::Physical);
    let mut sweep = SweepSpectrum::default();
    for omega in [0.0, 150.0, 400.0, 999.0, -640.0] {
        sweep.restart();
        for i in 0..600 {
            let v = 0.01 + i as f64 * 0.01;
            let fast = sweep.max_real_part(&m.plant, Gimbal::Free, v, omega);
            let reference = max_real_part(&m, &free(omega), v);
            assert!(
                (fast - reference).abs() < 1e-8 * reference.abs().max(1.0),
                "v {v} Omega {omega}: {fast} vs {reference}"
            );
        }
    }
    let mut locked = SweepSpectrum::default();
    for i in 0..600 {
        let v = 0.01 + i as f64 * 0.01;
        let fast = locked.max_real_part(&m.plant, Gimbal::Locked, v, 0.0);
        let reference = max_real_part(&m, &Setup::LOCKED, v);
        assert!(
            (fast - reference).abs() < 1e-8 * reference.abs().max(1.0),
            "locked v {v}: {fast} vs {reference}"
        );
    }
    assert!(
        sweep.cold_starts() < 50,
        "warm starts should carry the sweep: {} cold",
        sweep.cold_starts()
    );
}

mod random {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any single point, solved cold, agrees with the general solver.
        #[test]
        fn fast_path_matches_at_random_points(v in 0.0..12.0_f64, omega in -3000.0..3000.0_f64) {
            let m = model(CoefficientSet::Physical);
            let mut sweep = SweepSpectrum::default();
            let fast = sweep.max_real_part(&m.plant, Gimbal::Free, v, omega);
            let reference = max_real_part(&m, &free(omega), v);
            prop_assert!((fast - reference).abs() < 1e-8 * reference.abs().max(1.0));
        }
    }
}
