//! A [`Rig`] from the configuration, and the substep plan it runs with. The daemon and
//! `rig-sim simulate` both plan here, so a lockstep run and an offline run integrate with the
//! same substeps and give the same samples.

use super::{Encoder, GimbalSensor, Laser, LaserOptions, Motor, Rig};
use crate::analysis::substeps::{PlantSpectra, StepTooLong, plan_substeps};
use crate::config::{GimbalSensorModel, RigConfig};
use crate::integrator::{FixedStep, SubstepPlan};
use crate::model::rig::Setup;
use crate::model::{Gimbal, RigModel, Rotor};

/// The largest rotor speed a command may ask for (the GIMBAL_CMD frame's range).
pub const MAX_ROTOR_RAD_S: f64 = 327.67;
/// The largest kick a command may ask for, in m and rad (the KICK_CMD frame's range).
pub const MAX_KICK: f64 = 0.327_67;

/// Every setup the rig can be switched to at run time, plus `setup` itself: clamped, passive
/// at the configured ratio, and driven up to the largest commandable rotor speed.
pub fn reachable_setups(config: &RigConfig, setup: Setup) -> [Setup; 5] {
    let passive = Setup::passive(config.gimbal.gear_ratio);
    let driven = |rotor_rad_s| Setup {
        rotor: Rotor::Driven { rotor_rad_s },
        ..passive
    };
    [
        setup,
        // Clamped, the rotor's mode does not enter the dynamics.
        passive.with_gimbal(Gimbal::Locked),
        passive,
        driven(MAX_ROTOR_RAD_S),
        driven(-MAX_ROTOR_RAD_S),
    ]
}

/// The substeps of the configured tick (`realtime.rate-hz`).
pub fn substep_plan(
    config: &RigConfig,
    model: &RigModel,
    setup: Setup,
    top_speed_m_s: f64,
) -> Result<SubstepPlan, StepTooLong> {
    substep_plan_at(
        config,
        model,
        setup,
        top_speed_m_s,
        1.0 / config.realtime.rate_hz,
    )
}

/// The substeps of a tick of `step_s`, by the same rule (every reachable setup, every speed
/// up to the top).
pub fn substep_plan_at(
    config: &RigConfig,
    model: &RigModel,
    setup: Setup,
    top_speed_m_s: f64,
    step_s: f64,
) -> Result<SubstepPlan, StepTooLong> {
    plan_substeps(
        model,
        &reachable_setups(config, setup),
        step_s,
        config.roller.max_speed_m_s.max(top_speed_m_s),
    )
}

/// The spectra [`substep_plan_at`] checks, for planning many step lengths of one plant
/// ([`PlantSpectra::plan`] of these equals `substep_plan_at` of the same step).
pub fn plant_spectra(
    config: &RigConfig,
    model: &RigModel,
    setup: Setup,
    top_speed_m_s: f64,
) -> PlantSpectra {
    PlantSpectra::of(
        model,
        &reachable_setups(config, setup),
        config.roller.max_speed_m_s.max(top_speed_m_s),
    )
}

impl Rig {
    pub fn from_config(
        config: &RigConfig,
        model: RigModel,
        setup: Setup,
        plan: &SubstepPlan,
    ) -> Self {
        let r = &config.roller;
        let l = &config.laser;
        Rig::new(
            model,
            setup,
            FixedStep::new(plan.step_s, plan.substeps),
            Motor::new(
                r.motor_time_constant_s,
                r.max_acceleration_m_s2,
                r.max_speed_m_s,
            ),
            Encoder::build(
                r.encoder_pulses_per_rev,
                r.radius_m,
                r.encoder_decoding,
                r.encoder_random_start.then_some(r.encoder_seed),
                r.encoder_index,
            ),
            Laser::with_options(
                l.range_m,
                l.resolution_m,
                l.noise_sigma_m,
                l.noise_seed,
                LaserOptions {
                    response_time_s: l.response_time_s,
                    sample_period_s: plan.step_s,
                    adc_bits: l.adc_bits,
                    linearity_error_fs: l.linearity_error_fs,
                    measuring_offset_m: l.measuring_offset_m,
                    out_of_range: l.out_of_range,
                },
            ),
        )
        .with_gimbal_sensor(gimbal_sensor(config))
        .with_flange_climb(config.flange_climb())
        .with_substep_bands(plan.bands)
    }
}

fn gimbal_sensor(config: &RigConfig) -> GimbalSensor {
    let g = &config.gimbal_sensor;
    match g.model {
        GimbalSensorModel::Truth => GimbalSensor::Truth,
        GimbalSensorModel::Encoder => {
            GimbalSensor::encoder(g.resolution_rad, g.noise_sigma_rad, g.noise_seed)
        }
    }
}
