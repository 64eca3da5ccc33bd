//! Sensor faults applied to a tick's reading: the sensor fields change, the true state does not.

use super::{Active, Fault, FaultSet, Sensor, SensorFault};
use crate::rig::Reading;
use rand_distr::{Distribution, StandardNormal};

const COUNTS_PER_WRAP: f64 = 4_294_967_296.0;

impl FaultSet {
    /// Applies every active sensor fault to `r`, in the order they were switched on. Each
    /// fault keeps the reading it first saw: what a stuck sensor holds, and where an encoder
    /// gain fault's counting starts.
    pub fn apply_sensors(&mut self, r: &mut Reading) {
        for slot in &mut self.slots {
            let Some(Active {
                fault: Fault::Sensor { sensor, fault },
                held,
                ..
            }) = slot
            else {
                continue;
            };
            let (sensor, fault) = (*sensor, *fault);
            let now = read(r, sensor);
            let first = *held.get_or_insert(now);
            let value = match fault {
                SensorFault::Stuck { value } => value.unwrap_or(first),
                SensorFault::Offset { value } => now + value,
                SensorFault::Gain { factor } if sensor == Sensor::Encoder => {
                    let origin = first as u32;
                    let counted = f64::from(r.encoder_count.wrapping_sub(origin));
                    f64::from(origin) + (counted * factor).round()
                }
                SensorFault::Gain { factor } => now * factor,
                SensorFault::Noise { sigma } => {
                    let z: f64 = StandardNormal.sample(&mut self.rng);
                    now + sigma * z
                }
                SensorFault::Dropout => 0.0,
                SensorFault::Saturation { limit } => now.clamp(-limit, limit),
            };
            write(r, sensor, value, self.laser_resolution_m);
            if sensor == Sensor::Laser && fault == SensorFault::Dropout {
                r.laser.out_of_range = true;
            }
        }
    }
}

fn read(r: &Reading, sensor: Sensor) -> f64 {
    match sensor {
        Sensor::Laser => r.laser.y_m,
        Sensor::Encoder => f64::from(r.encoder_count),
        Sensor::RollerSpeed => r.roller_speed_m_s,
        Sensor::Gimbal => r.gimbal_xi_rad,
        Sensor::Rotor => r.rotor_rad_s,
    }
}

fn write(r: &mut Reading, sensor: Sensor, value: f64, laser_resolution_m: f64) {
    match sensor {
        Sensor::Laser => {
            let counts = (value / laser_resolution_m).round();
            let counts = counts.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32;
            r.laser.counts = counts;
            r.laser.y_m = f64::from(counts) * laser_resolution_m;
        }
        Sensor::Encoder => {
            r.encoder_count = value.round().rem_euclid(COUNTS_PER_WRAP) as u32;
        }
        Sensor::RollerSpeed => r.roller_speed_m_s = value,
        Sensor::Gimbal => r.gimbal_xi_rad = value,
        Sensor::Rotor => r.rotor_rad_s = value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::Fault;

    const RES: f64 = 1e-7;

    fn reading(y_m: f64, count: u32) -> Reading {
        let mut r = Reading::default();
        r.laser.counts = (y_m / RES).round() as i32;
        r.laser.y_m = f64::from(r.laser.counts) * RES;
        r.encoder_count = count;
        r.gimbal_xi_rad = 0.01;
        r
    }

    fn with(sensor: Sensor, fault: SensorFault) -> FaultSet {
        let mut f = FaultSet::new(7, RES);
        f.start(1, Fault::Sensor { sensor, fault }, None).unwrap();
        f
    }

    #[test]
    fn stuck_holds_the_first_reading_or_the_given_value() {
        let mut f = with(Sensor::Laser, SensorFault::Stuck { value: None });
        let mut a = reading(1e-3, 0);
        f.apply_sensors(&mut a);
        let mut b = reading(2e-3, 0);
        f.apply_sensors(&mut b);
        assert_eq!(b.laser.counts, 10_000);
        let mut f = with(Sensor::Gimbal, SensorFault::Stuck { value: Some(0.5) });
        let mut c = reading(0.0, 0);
        f.apply_sensors(&mut c);
        assert_eq!(c.gimbal_xi_rad, 0.5);
    }

    #[test]
    fn offset_gain_saturation_and_dropout() {
        let mut r = reading(1e-3, 0);
        with(Sensor::Laser, SensorFault::Offset { value: 5e-4 }).apply_sensors(&mut r);
        assert_eq!(r.laser.counts, 15_000);
        let mut r = reading(1e-3, 0);
        with(Sensor::Laser, SensorFault::Gain { factor: 2.0 }).apply_sensors(&mut r);
        assert_eq!(r.laser.counts, 20_000);
        let mut r = reading(-3e-3, 0);
        with(Sensor::Laser, SensorFault::Saturation { limit: 2e-3 }).apply_sensors(&mut r);
        assert_eq!(r.laser.counts, -20_000);
        let mut r = reading(1e-3, 0);
        with(Sensor::Laser, SensorFault::Dropout).apply_sensors(&mut r);
        assert_eq!((r.laser.counts, r.laser.out_of_range), (0, true));
    }

    #[test]
    fn encoder_gain_scales_counting_from_the_fault_start_and_wraps() {
        let mut f = with(Sensor::Encoder, SensorFault::Gain { factor: 0.5 });
        let mut r = reading(0.0, u32::MAX - 9);
        f.apply_sensors(&mut r);
        assert_eq!(r.encoder_count, u32::MAX - 9);
        let mut r = reading(0.0, 10); // 20 counts later, across the wrap
        f.apply_sensors(&mut r);
        assert_eq!(r.encoder_count, 0);
        let mut r = reading(0.0, 7);
        with(Sensor::Encoder, SensorFault::Offset { value: -10.0 }).apply_sensors(&mut r);
        assert_eq!(r.encoder_count, u32::MAX - 2);
    }

    #[test]
    fn noise_is_seeded_and_leaves_the_truth() {
        let run = || {
            let mut f = with(Sensor::Gimbal, SensorFault::Noise { sigma: 0.1 });
            (0..50)
                .map(|_| {
                    let mut r = reading(0.0, 0);
                    r.state[2] = 0.01;
                    f.apply_sensors(&mut r);
                    assert_eq!(r.state[2], 0.01);
                    r.gimbal_xi_rad
                })
                .collect::<Vec<_>>()
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        assert!(a.iter().any(|&x| (x - 0.01).abs() > 0.01));
    }
}
