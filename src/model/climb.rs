//! Flange climb: the lateral flange force Y against the wheel load Q, and Nadal's limit.
//!
//! On the flanging wheel the flange spring pushes back with `Y = k_f (|y| - delta)`; the model
//! carries no vertical dynamics, so `Q` is the static wheel load (`contact.wheel-load-n`): it
//! neglects the load transfer between the wheels and the vertical part of the flange's own
//! normal force (both would raise Q on the flanging wheel). Nadal's criterion says a wheel
//! may climb its flange when
//!
//! ```text
//! Y / Q > (tan delta_f - mu) / (1 + mu tan delta_f)
//! ```
//!
//! for a flange angle `delta_f` and a friction coefficient `mu` at the flange. Standards judge
//! Y/Q over a window of running distance, not per sample (Y/Q peaks for a few
//! milliseconds): a flange-climb risk is Y/Q averaged over the last `window_m` of roller travel
//! ([`ClimbWindow`]) above the limit; the instantaneous peak is kept, and named so. Optionally
//! the flanging wheel's load rises by the flange force's moment, `dQ = Y r0 / (2 d0)`
//! (`contact.wheel-load-transfer`). Pure arithmetic; the window's buffer is allocated once, at
//! construction.

/// Y/Q of one flange contact and its Nadal limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlangeClimb {
    pub clearance_m: f64,
    pub stiffness_n_m: f64,
    pub wheel_load_n: f64,
    /// Nadal's Y/Q limit.
    pub nadal_limit: f64,
    /// The flanging wheel's extra load per newton of flange force, `r0 / (2 d0)` with the
    /// wheel-load transfer on, 0 without.
    pub load_transfer_per_n: f64,
    /// The running distance Y/Q is averaged over for a risk event, m.
    pub window_m: f64,
}

/// Nadal's limit for a flange angle (rad) and friction coefficient.
pub fn nadal_limit(flange_angle_rad: f64, friction_coefficient: f64) -> f64 {
    let t = flange_angle_rad.tan();
    (t - friction_coefficient) / (1.0 + friction_coefficient * t)
}

impl FlangeClimb {
    /// The lateral flange force at displacement `y_m`, N (0 within the clearance).
    #[inline]
    pub fn lateral_force_n(&self, y_m: f64) -> f64 {
        (y_m.abs() - self.clearance_m).max(0.0) * self.stiffness_n_m
    }

    /// Y / Q at displacement `y_m` (Q with the load transfer where it is on).
    #[inline]
    pub fn y_over_q(&self, y_m: f64) -> f64 {
        let y_n = self.lateral_force_n(y_m);
        y_n / (self.wheel_load_n + self.load_transfer_per_n * y_n)
    }
}

/// Ticks the window holds at most: beyond them (a window longer than this many ticks of travel,
/// below 0.16 m / (8192 ticks) = 19 mm/s per kHz of rate with the default window) it is the
/// last this many ticks.
pub const WINDOW_TICKS: usize = 8192;

/// Y/Q averaged over the last `window_m` of roller travel: the smallest run of the latest
/// ticks whose travel reaches the window (all ticks so far before it does, at most
/// [`WINDOW_TICKS`]), each tick's Y/Q weighted by its travel. With no travel in the window
/// (the roller at rest), the latest tick's Y/Q.
#[derive(Clone, Debug)]
pub struct ClimbWindow {
    window_m: f64,
    /// (Y/Q, travel m) of each tick held, oldest at `head`.
    ticks: Box<[(f64, f64)]>,
    head: usize,
    len: usize,
    travel_m: f64,
    weighted: f64,
}

impl ClimbWindow {
    pub fn new(window_m: f64) -> Self {
        Self {
            window_m,
            ticks: vec![(0.0, 0.0); WINDOW_TICKS].into_boxed_slice(),
            head: 0,
            len: 0,
            travel_m: 0.0,
            weighted: 0.0,
        }
    }

    /// One tick's Y/Q over `travel_m` of roller travel; returns the window's mean.
    #[inline]
    pub fn push(&mut self, y_over_q: f64, travel_m: f64) -> f64 {
        let travel_m = travel_m.abs();
        if self.len == self.ticks.len() {
            self.pop();
        }
        let at = (self.head + self.len) % self.ticks.len();
        self.ticks[at] = (y_over_q, travel_m);
        self.len += 1;
        self.travel_m += travel_m;
        self.weighted += y_over_q * travel_m;
        // Drop the oldest ticks while the rest still cover the window.
        while self.len > 1 && self.travel_m - self.ticks[self.head].1 >= self.window_m {
            self.pop();
        }
        if self.len == 1 {
            // Re-anchor the running sums on the one tick left (no drift over a long run).
            let (q, d) = self.ticks[self.head];
            self.travel_m = d;
            self.weighted = q * d;
        }
        if self.travel_m > 0.0 {
            (self.weighted / self.travel_m).max(0.0)
        } else {
            y_over_q
        }
    }

    fn pop(&mut self) {
        let (q, d) = self.ticks[self.head];
        self.travel_m -= d;
        self.weighted -= q * d;
        self.head = (self.head + 1) % self.ticks.len();
        self.len -= 1;
    }
}

/// What a run's flange contacts did: the peak Y/Q, instantaneous and over the window, and the
/// times the windowed Y/Q rose over the limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ClimbWatch {
    /// The largest Y/Q of any one tick (an instantaneous index: it peaks for a few ms of each flange contact).
    pub peak_y_over_q: f64,
    /// The largest Y/Q averaged over the window.
    pub peak_windowed_y_over_q: f64,
    /// Rises of the windowed Y/Q over Nadal's limit ("flange-climb risk" events).
    pub events: u64,
    /// Rises of one tick's Y/Q over the limit (the instantaneous index's count).
    pub instantaneous_rises: u64,
    /// The windowed Y/Q over the limit now.
    pub over: bool,
    /// One tick's Y/Q over the limit now.
    pub over_instantaneous: bool,
}

impl ClimbWatch {
    /// One tick's Y/Q and the window's mean against `limit`.
    #[inline]
    pub fn observe(&mut self, y_over_q: f64, windowed: f64, limit: f64) {
        self.peak_y_over_q = self.peak_y_over_q.max(y_over_q);
        self.peak_windowed_y_over_q = self.peak_windowed_y_over_q.max(windowed);
        // Only a flange in contact can climb (a limit at or below 0 is refused by the config).
        let now = y_over_q > 0.0 && y_over_q > limit;
        if now && !self.over_instantaneous {
            self.instantaneous_rises += 1;
        }
        self.over_instantaneous = now;
        let over = windowed > 0.0 && windowed > limit;
        if over && !self.over {
            self.events += 1;
        }
        self.over = over;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_penetration_gives_its_spring_force_over_the_wheel_load() {
        let c = FlangeClimb {
            clearance_m: 0.002,
            stiffness_n_m: 2.0e5,
            wheel_load_n: 83.385,
            nadal_limit: nadal_limit(70f64.to_radians(), 0.3),
            load_transfer_per_n: 0.0,
            window_m: 0.158,
        };
        // 0.5 mm into the flange: 100 N against 83.385 N.
        assert!((c.lateral_force_n(-0.0025) - 100.0).abs() < 1e-9);
        assert!((c.y_over_q(0.0025) - 100.0 / 83.385).abs() < 1e-12);
        assert_eq!(c.y_over_q(0.0019), 0.0);
        // Nadal, textbook form: (tan d - mu) / (1 + mu tan d) at 70 deg and 0.3.
        let t = (70.0 * std::f64::consts::PI / 180.0).tan();
        assert!((c.nadal_limit - (t - 0.3) / (1.0 + 0.3 * t)).abs() < 1e-15);
        assert!((c.nadal_limit - 1.3417).abs() < 1e-4);
        let mut w = ClimbWatch::default();
        for y in [0.0, 0.0026, 0.0027, 0.0, 0.0028, 0.0] {
            w.observe(c.y_over_q(y), c.y_over_q(y), c.nadal_limit);
        }
        assert_eq!(w.events, 2);
        assert_eq!(w.instantaneous_rises, 2);
        assert!((w.peak_y_over_q - c.y_over_q(0.0028)).abs() < 1e-15);
        // With the load transfer: Y / (Q + Y r0 / (2 d0)).
        let t = FlangeClimb {
            load_transfer_per_n: 0.0364 / 0.0971,
            ..c
        };
        let y_n = 100.0;
        assert!((t.y_over_q(0.0025) - y_n / (83.385 + y_n * 0.0364 / 0.0971)).abs() < 1e-12);
    }

    /// The window's mean is the travel-weighted mean of the latest ticks that cover it.
    #[test]
    fn the_window_averages_over_its_travel() {
        let mut w = ClimbWindow::new(0.0095);
        // 1 mm a tick: the window holds the last 10 ticks (9 would not cover 9.5 mm).
        let mut means = Vec::new();
        for k in 0..30 {
            let q = if (10..13).contains(&k) { 2.0 } else { 0.0 };
            means.push(w.push(q, 0.001));
        }
        // Three ticks of 2.0 in ten: 0.6 while they are all inside.
        assert!((means[12] - 0.6).abs() < 1e-12, "{means:?}");
        assert!((means[19] - 0.6).abs() < 1e-12, "{means:?}");
        assert!((means[20] - 0.4).abs() < 1e-12, "{means:?}");
        assert!(means[23].abs() < 1e-12, "{means:?}");
        // At rest: the latest tick.
        let mut still = ClimbWindow::new(0.0095);
        assert_eq!(still.push(1.5, 0.0), 1.5);
    }
}
