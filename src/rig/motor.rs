//! The roller's drive: a first-order lag towards the setpoint with an acceleration limit.

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motor {
    time_constant_s: f64,
    max_acceleration_m_s2: f64,
    max_speed_m_s: f64,
    setpoint_m_s: f64,
    speed_m_s: f64,
    /// A setpoint ramp under way: (target, rate in m/s^2).
    ramp: Option<(f64, f64)>,
    /// A stop under way: the roller itself decelerates at the acceleration limit, the
    /// setpoint with it, until it rests (not the setpoint ramped and the speed lagging).
    stopping: bool,
    /// The lag's step fraction `1 - exp(-dt / tau)` for the last `dt_s` (the step is one
    /// length run after run: one `exp` per run instead of per tick).
    lag: Option<(f64, f64)>,
}

impl Motor {
    pub fn new(time_constant_s: f64, max_acceleration_m_s2: f64, max_speed_m_s: f64) -> Self {
        Self {
            time_constant_s,
            max_acceleration_m_s2,
            max_speed_m_s,
            setpoint_m_s: 0.0,
            speed_m_s: 0.0,
            ramp: None,
            stopping: false,
            lag: None,
        }
    }

    /// Clamped to `[0, max speed]`; transports reject out-of-range values before this. Ends
    /// a ramp under way.
    pub fn set_setpoint(&mut self, speed_m_s: f64) {
        self.setpoint_m_s = speed_m_s.clamp(0.0, self.max_speed_m_s);
        self.ramp = None;
        self.stopping = false;
    }

    /// Moves the setpoint towards `to_m_s` (clamped) at `rate_m_s2`, one step per
    /// [`Motor::advance`]; the speed follows it through the lag and the acceleration limit.
    pub fn ramp_to(&mut self, to_m_s: f64, rate_m_s2: f64) {
        self.ramp = Some((to_m_s.clamp(0.0, self.max_speed_m_s), rate_m_s2.abs()));
        self.stopping = false;
    }

    /// Brings the roller itself to rest on a ramp at the drive's acceleration limit (the
    /// plant guard's trip, a supervised command's `on-timeout = "stop"`): from the next step
    /// its speed falls by `max-acceleration * dt` a step until 0, the setpoint with it, so
    /// from a speed v it rests after v / max-acceleration.
    pub fn stop_on_ramp(&mut self) {
        self.ramp = None;
        self.stopping = true;
    }

    pub fn ramping(&self) -> bool {
        self.ramp.is_some() || self.stopping
    }

    pub fn setpoint_m_s(&self) -> f64 {
        self.setpoint_m_s
    }

    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// Already running at `speed_m_s` (clamped), with that as the setpoint: a run that starts
    /// at speed, as `rig-sim simulate` does.
    pub fn run_at(&mut self, speed_m_s: f64) {
        self.set_setpoint(speed_m_s);
        self.speed_m_s = self.setpoint_m_s;
    }

    pub fn reset(&mut self) {
        self.setpoint_m_s = 0.0;
        self.speed_m_s = 0.0;
        self.ramp = None;
        self.stopping = false;
    }

    /// Advances by `dt_s` (the ramp's setpoint step, the exact first-order response, then
    /// the acceleration limit).
    pub fn advance(&mut self, dt_s: f64) -> f64 {
        if self.stopping {
            self.speed_m_s = (self.speed_m_s - self.max_acceleration_m_s2 * dt_s).max(0.0);
            self.setpoint_m_s = self.speed_m_s;
            self.stopping = self.speed_m_s > 0.0;
            return self.speed_m_s;
        }
        if let Some((to, rate)) = self.ramp {
            let step = rate * dt_s;
            let gap = to - self.setpoint_m_s;
            if gap.abs() <= step {
                self.setpoint_m_s = to;
                self.ramp = None;
            } else {
                self.setpoint_m_s += step.copysign(gap);
            }
        }
        let error = self.setpoint_m_s - self.speed_m_s;
        let lag_step = if self.time_constant_s > 0.0 {
            let fraction = match self.lag {
                Some((dt, fraction)) if dt == dt_s => fraction,
                _ => {
                    let fraction = 1.0 - (-dt_s / self.time_constant_s).exp();
                    self.lag = Some((dt_s, fraction));
                    fraction
                }
            };
            error * fraction
        } else {
            error
        };
        let limit = self.max_acceleration_m_s2 * dt_s;
        self.speed_m_s += lag_step.clamp(-limit, limit);
        self.speed_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_at_the_acceleration_limit_then_settles_on_the_setpoint() {
        let mut m = Motor::new(0.2, 1.0, 6.0);
        m.set_setpoint(3.0);
        for _ in 0..1000 {
            m.advance(1e-3);
        }
        // 1 s at 1 m/s^2: limited, not the lag's 3 m/s * (1 - e^-5).
        assert!((m.speed_m_s() - 1.0).abs() < 1e-9, "{}", m.speed_m_s());
        for _ in 0..10_000 {
            m.advance(1e-3);
        }
        assert!((m.speed_m_s() - 3.0).abs() < 1e-6);
        m.set_setpoint(99.0);
        assert_eq!(m.setpoint_m_s(), 6.0);
    }

    /// The stop decelerates the roller itself at the limit: from 3 m/s at 1 m/s^2 it loses
    /// exactly 1 mm/s a 1 ms step and rests after 3 s (the setpoint ramp and the lag took
    /// longer, 0.19 m/s^2 over the first 50 ms).
    #[test]
    fn the_stop_brings_the_roller_to_rest_at_the_limit() {
        let mut m = Motor::new(0.2, 1.0, 6.0);
        m.run_at(3.0);
        m.stop_on_ramp();
        let mut last = m.speed_m_s();
        for k in 1..=3000 {
            let v = m.advance(1e-3);
            assert!((last - v - 1e-3).abs() < 1e-12, "step {k}: {last} -> {v}");
            assert_eq!(m.setpoint_m_s(), v);
            last = v;
        }
        assert!(last.abs() < 1e-9 && m.advance(1e-3) == 0.0 && !m.ramping());
    }
}
