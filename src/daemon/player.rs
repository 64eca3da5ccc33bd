//! What the loop does besides stepping: the scenario's timeline, the faults now active, and
//! the frames a delay fault holds back. Allocation-free once built.

use crate::faults::{DelayLine, FaultSet};
use crate::record::event::{Event, Source};
use crate::rig::{Command, Excitation, Rig};
use crate::scenario::{Action, Timeline};
use crate::telemetry::FaultCounts;

/// Frames a delay fault can hold at once: a 1 s delay of every frame at 2 kHz. Beyond this,
/// frames are lost and counted as `delay_overflow`.
const DELAY_LINE_FRAMES: usize = 8192;

pub struct Player {
    /// The scenario's seed (mixed into each excitation's).
    seed: u64,
    pub timeline: Timeline,
    pub faults: FaultSet,
    pub delay: DelayLine,
    pub counts: FaultCounts,
}

impl Player {
    pub fn new(timeline: Timeline, seed: u64, laser_resolution_m: f64) -> Self {
        Self {
            seed,
            timeline,
            faults: FaultSet::new(seed, laser_resolution_m),
            delay: DelayLine::with_capacity(DELAY_LINE_FRAMES),
            counts: FaultCounts::default(),
        }
    }

    /// Plays the scenario's actions due at `tick` and ends the faults whose time is up, each
    /// told to `log` (the recording's).
    #[inline]
    pub fn before_tick(&mut self, tick: u64, rig: &mut Rig, mut log: impl FnMut(Event)) {
        self.faults.expire(tick, |a| {
            log(Event::FaultEnded {
                id: a.id,
                fault: a.fault,
            })
        });
        while let Some(a) = self.timeline.due(tick) {
            self.counts.scenario_actions += 1;
            let refused = self.act(&a, tick, rig).err();
            if refused.is_some() {
                if matches!(a, Action::FaultOn { .. }) {
                    self.counts.faults_refused += 1;
                } else {
                    self.counts.actions_refused += 1;
                }
            }
            log(Event::Action {
                by: Source::Scenario,
                action: a,
                refused,
            });
        }
    }

    /// One action, now. Err: why it was refused (nothing changed).
    pub fn act(&mut self, a: &Action, tick: u64, rig: &mut Rig) -> Result<(), &'static str> {
        match *a {
            Action::SetSpeed { speed_m_s } => rig.apply(&Command::SetSpeed { speed_m_s })?,
            Action::Ramp { to_m_s, rate_m_s2 } => rig.ramp_speed(to_m_s, rate_m_s2)?,
            Action::Gimbal { locked } => rig.set_gimbal(locked),
            Action::Rotor(r) => rig.set_rotor(r),
            Action::Kick { y_m, psi_rad } => rig.apply(&Command::Kick { y_m, psi_rad })?,
            Action::Reset => rig.apply(&Command::Reset)?,
            Action::Conicity(c) => rig.set_conicity(c),
            Action::Excite {
                rms_m_s2,
                bandwidth_hz,
                seed,
            } => {
                let excitation = (rms_m_s2 > 0.0).then(|| {
                    let seed = seed ^ self.seed.rotate_left(32) ^ 0x5eed_e8c1_7a71_0000;
                    Excitation::new(rms_m_s2, bandwidth_hz, rig.step_s(), seed)
                });
                rig.set_excitation(excitation);
            }
            Action::FaultOn { id, fault, ticks } => {
                self.faults
                    .start(id, fault, ticks.map(|t| tick + t))
                    .map_err(|_| "every fault slot is in use: clear one first")?;
            }
            Action::ClearFaults { target } => {
                self.faults.clear(target);
            }
        }
        Ok(())
    }
}
