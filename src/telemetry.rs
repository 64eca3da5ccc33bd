//! What the real-time loop tells the rest of the daemon: its counters, what its scenario and
//! faults did, and the snapshot of the rig it answers a `ctl` request with. A leaf: plain
//! values, no behaviour, so the loop, the control thread and the report all depend on it
//! and it on none of them.

use crate::faults::{Active, MAX_ACTIVE};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    pub ticks: u64,
    /// Wake-ups a whole period or more late.
    pub overruns: u64,
    /// Extra plant steps run to catch up after an overrun.
    pub catch_up_steps: u64,
    /// Periods dropped when catching up would have taken more than the bound.
    pub skipped_periods: u64,
    pub commands_applied: u64,
    /// Valid commands the rig refused: a kick that would start beyond a stop, a speed or a
    /// kick while the plant guard is tripped.
    pub commands_refused: u64,
    /// iceoryx2 commands with an unknown kind or a value out of range.
    pub commands_rejected_ipc: u64,
    /// Of `commands_applied` and `commands_refused`, those that came over iceoryx2 (what
    /// `rig-probe send` and the kit learn their command's outcome from).
    pub commands_applied_ipc: u64,
    pub commands_refused_ipc: u64,
    /// CAN command frames rejected, by reason (indexed by [`crate::can::Reject`] `as usize`).
    pub commands_rejected_can: [u64; crate::can::Reject::COUNT],
    /// Wall time from the first wait to the end of the last tick, ns.
    pub loop_wall_ns: u64,
    /// Valid CAN frames whose commands a timed-out message held back while recovering
    /// (`recover-after`).
    pub commands_held_back: u64,
}

impl Counters {
    pub fn rejected_can(&self) -> u64 {
        self.commands_rejected_can.iter().sum()
    }
}

/// The loop's own counters of what scenarios, ctl and faults did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FaultCounts {
    pub scenario_actions: u64,
    pub ctl_actions: u64,
    /// Sensor frames lost to a `drop` fault.
    pub frames_dropped: u64,
    /// Sensor frames not sent: a `stop` fault or bus-off.
    pub frames_suppressed: u64,
    /// Sensor frames sent late by a `delay` fault.
    pub frames_delayed: u64,
    /// Frames a full delay line could not hold (lost).
    pub delay_overflow: u64,
    /// Command frames that arrived while bus-off (not heard).
    pub received_while_bus_off: u64,
    /// Faults refused because every slot was in use.
    pub faults_refused: u64,
    /// Scenario actions the rig refused (a kick beyond a stop, a speed while the plant guard
    /// is tripped).
    pub actions_refused: u64,
}

/// The rig as the loop saw it at one tick.
#[derive(Clone, Copy, Debug, Default)]
pub struct Snapshot {
    pub tick: u64,
    /// Samples published by this tick (the statistics' `samples_published`, read with the
    /// tick so the two agree; 0 where the snapshot is not a statistics interval's end).
    pub samples_published: u64,
    /// Publish errors by this tick (read with `samples_published`).
    pub samples_publish_errors: u64,
    pub sim_time_s: f64,
    pub speed_m_s: f64,
    pub setpoint_m_s: f64,
    pub ramping: bool,
    pub gimbal_locked: bool,
    pub rotor_driven: bool,
    pub rotor_rad_s: f64,
    pub conicity: f64,
    pub y_m: f64,
    pub psi_rad: f64,
    pub xi_rad: f64,
    /// The plant guard's latched trip, if any.
    pub plant_fault: Option<crate::rig::Trip>,
    /// Trips of the plant guard so far.
    pub plant_faults: u64,
    /// Y/Q above Nadal's limit now, and the run's flange contacts so far.
    pub flange_climb_risk: bool,
    pub climb: crate::model::climb::ClimbWatch,
    pub faults: [Option<Active>; MAX_ACTIVE],
    pub counters: Counters,
    pub fault_counts: FaultCounts,
    /// Scenario actions not yet played.
    pub scenario_remaining: usize,
    /// Held lockstep: the tick the loop may run to (None: running free).
    pub hold_until: Option<u64>,
    /// Frames the CAN thread has received and queued for the loop (0 without CAN).
    pub can_received: u64,
    /// The first supervised received messages (the device's timing; None: no more).
    pub rx: [Option<RxBrief>; MAX_RX_BRIEF],
    /// The first declared reactions (None: no more).
    pub reactions: [Option<ReactionBrief>; MAX_REACTION_BRIEF],
}

/// Supervised received messages a snapshot lists, at most.
pub const MAX_RX_BRIEF: usize = 8;
/// Reactions a snapshot lists, at most.
pub const MAX_REACTION_BRIEF: usize = 8;

/// One declared reaction now (`rig-sim ctl status`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReactionBrief {
    pub name: crate::can::name::Name,
    pub triggers: u64,
    pub answered: u64,
    pub unanswered: u64,
    /// The longest latency so far, ns (0: none answered).
    pub max_latency_ns: u64,
    /// A stimulus waits for its answer now.
    pub waiting: bool,
}

/// One supervised received message now (`rig-sim ctl status`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RxBrief {
    pub name: crate::can::name::Name,
    /// Valid frames' intervals so far, and their largest, ns.
    pub intervals: u64,
    pub max_interval_ns: u64,
    pub misses: u64,
    pub timeouts: u64,
    pub timed_out: bool,
    /// Frames by E2E status (ok, repeated, wrong sequence, error; all 0 without E2E).
    pub e2e: [u64; 4],
}

#[derive(Clone, Copy, Debug)]
pub struct Reply {
    pub seq: u64,
    /// Err: why the loop refused (the state did not change).
    pub outcome: Result<(), &'static str>,
    pub before: Snapshot,
    pub after: Snapshot,
}
