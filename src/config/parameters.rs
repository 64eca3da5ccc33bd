//! The model parameters a study may vary, by their config key: read and written in place, so
//! one sample of an uncertainty study is the config with some of these changed.

use super::RigConfig;

/// Writes one parameter of a config.
pub type Slot = fn(&mut RigConfig) -> &mut f64;

/// One variable parameter: its config key, and where it lives.
pub struct Parameter {
    pub key: &'static str,
    pub get: fn(&RigConfig) -> f64,
    pub slot: Slot,
}

macro_rules! slots {
    ($($key:literal => $($field:ident).+;)*) => {
        /// Every variable parameter.
        pub const PARAMETERS: &[Parameter] = &[$(Parameter {
            key: $key,
            get: {
                fn get(c: &RigConfig) -> f64 {
                    c.$($field).+
                }
                get
            },
            slot: {
                fn slot(c: &mut RigConfig) -> &mut f64 {
                    &mut c.$($field).+
                }
                slot
            },
        }),*];
    };
}

slots! {
    "wheelset.mass-kg" => wheelset.mass_kg;
    "wheelset.conicity" => wheelset.conicity;
    "wheelset.contact-spacing-m" => wheelset.contact_spacing_m;
    "wheelset.rolling-radius-m" => wheelset.rolling_radius_m;
    "wheelset.spring-length-m" => wheelset.spring_length_m;
    "wheelset.spring-natural-length-m" => wheelset.spring_natural_length_m;
    "wheelset.suspension-stiffness-n-m" => wheelset.suspension_stiffness_n_m;
    "wheelset.creep-longitudinal-n" => wheelset.creep_longitudinal_n;
    "wheelset.creep-lateral-n" => wheelset.creep_lateral_n;
    "wheelset.lateral-frequency-rad-s" => wheelset.lateral_frequency_rad_s;
    "wheelset.yaw-frequency-rad-s" => wheelset.yaw_frequency_rad_s;
    "wheelset.yaw-inertia-kg-m2" => wheelset.yaw_inertia_kg_m2;
    "gyro.rotor-transverse-inertia-kg-m2" => gyro.rotor_transverse_inertia_kg_m2;
    "gyro.rotor-spin-inertia-kg-m2" => gyro.rotor_spin_inertia_kg_m2;
    "gyro.gimbal-inertia-kg-m2" => gyro.gimbal_inertia_kg_m2;
    "gyro.gimbal-frequency-rad-s" => gyro.gimbal_frequency_rad_s;
    "gyro.gimbal-damping-coefficient" => gyro.gimbal_damping_coefficient;
    "gimbal.gear-ratio" => gimbal.gear_ratio;
}

/// The parameter of `key`, or None for a key no study may vary.
pub fn find(key: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.key == key)
}

/// The names of every variable parameter, for error messages.
pub fn names() -> String {
    PARAMETERS
        .iter()
        .map(|p| p.key)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_slot_reaches_its_own_field() {
        let base = RigConfig::default();
        for p in PARAMETERS {
            let mut c = base.clone();
            *(p.slot)(&mut c) += 1.0;
            assert_eq!((p.get)(&c), (p.get)(&base) + 1.0, "{}", p.key);
            let changed = PARAMETERS
                .iter()
                .filter(|q| (q.get)(&c) != (q.get)(&base))
                .count();
            assert_eq!(changed, 1, "{}", p.key);
        }
    }
}
