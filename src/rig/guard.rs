//! The plant guard: what the rig's safety chain does when the wheelset leaves its envelope.
//!
//! The end stops keep every state a configuration can reach inside the frame
//! ([`crate::model::stops`]); an absurd but accepted configuration (a buffer too soft for the
//! forces, a plant that diverges) could still push through it, or make the state non-finite.
//! After every step the guard checks the state; on a breach it trips: the wheelset is held
//! where it was last inside the envelope (at rest), the roller is brought to rest on its
//! ramp, and speed and kick commands are refused until a reset, as a latched safety chain
//! does. The loop keeps its period and its publishing; the trip is flagged in every sample
//! and counted. Pure: no I/O.

use crate::model::State;
use crate::model::plant::idx;
use crate::model::stops::Stops;

/// Why the guard tripped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Breach {
    /// A state variable became NaN or infinite.
    NonFinite,
    /// |y| beyond the lateral frame.
    Lateral,
    /// |psi| beyond the yaw frame.
    Yaw,
    /// |xi| beyond the gimbal's frame.
    Gimbal,
}

impl Breach {
    pub fn describe(self) -> &'static str {
        match self {
            Self::NonFinite => "the state became non-finite",
            Self::Lateral => "y left the lateral envelope (stops.lateral-m and its buffer)",
            Self::Yaw => "psi left the yaw envelope (stops.yaw-rad and its buffer)",
            Self::Gimbal => "xi left the gimbal envelope (stops.gimbal-roll-rad and its buffer)",
        }
    }
}

/// A trip: when, and why.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Trip {
    pub sim_time_s: f64,
    pub breach: Breach,
}

/// The guard's state: the envelope, the latched trip, and the count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guard {
    envelope: Option<Stops>,
    /// The latched trip (cleared by a reset).
    pub active: Option<Trip>,
    /// The first trip of the run (kept after a reset).
    pub first: Option<Trip>,
    /// Trips so far.
    pub trips: u64,
}

impl Guard {
    /// A guard on `envelope` (None: only non-finite states trip it).
    pub fn new(envelope: Option<Stops>) -> Self {
        Self {
            envelope,
            active: None,
            first: None,
            trips: 0,
        }
    }

    /// The breach of `x`, if any.
    #[inline]
    pub fn breach(&self, x: &State) -> Option<Breach> {
        if !x.iter().all(|v| v.is_finite()) {
            return Some(Breach::NonFinite);
        }
        let e = self.envelope.as_ref()?;
        if !e.lateral.contains(x[idx::Y]) {
            Some(Breach::Lateral)
        } else if !e.yaw.contains(x[idx::PSI]) {
            Some(Breach::Yaw)
        } else if !e.gimbal.contains(x[idx::XI]) {
            Some(Breach::Gimbal)
        } else {
            None
        }
    }

    /// Latches a trip and returns the state to hold: `last_good`'s displacements (inside the
    /// envelope; non-finite ones at the centre), at rest.
    pub fn trip(&mut self, breach: Breach, sim_time_s: f64, last_good: &State) -> State {
        let trip = Trip { sim_time_s, breach };
        self.active = Some(trip);
        self.first.get_or_insert(trip);
        self.trips += 1;
        let limits = self
            .envelope
            .map(|e| [e.lateral.limit, e.yaw.limit, e.gimbal.limit]);
        let mut held = State::zeros();
        for i in 0..3 {
            let q = last_good[i];
            held[i] = match limits {
                _ if !q.is_finite() => 0.0,
                Some(l) => q.clamp(-l[i], l[i]),
                None => q,
            };
        }
        held
    }

    pub fn tripped(&self) -> bool {
        self.active.is_some()
    }

    /// A reset acknowledges the trip.
    pub fn reset(&mut self) {
        self.active = None;
    }

    /// Whether a kick of (`y_m`, `psi_rad`) from `x` starts within the stops.
    pub fn kick_allowed(&self, x: &State, y_m: f64, psi_rad: f64) -> Result<(), &'static str> {
        let Some(e) = &self.envelope else {
            return Ok(());
        };
        if (x[idx::Y] + y_m).abs() > e.lateral.position {
            return Err(
                "the kick would start the wheelset beyond its lateral stop (stops.lateral-m)",
            );
        }
        if (x[idx::PSI] + psi_rad).abs() > e.yaw.position {
            return Err("the kick would start the wheelset beyond its yaw stop (stops.yaw-rad)");
        }
        Ok(())
    }
}
