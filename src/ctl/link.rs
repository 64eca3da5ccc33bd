//! The queues between the control thread and the real-time loop: requests in, replies out,
//! both lock-free and fixed in size. The loop takes a request at the start of a tick, acts,
//! and answers with the rig's state before and after.

use crate::daemon::player::FaultCounts;
use crate::daemon::tick::Counters;
use crate::faults::{Active, MAX_ACTIVE};
use crate::scenario::words::Request;
use crossbeam::queue::ArrayQueue;

/// The rig as the loop saw it at one tick.
#[derive(Clone, Copy, Debug, Default)]
pub struct Snapshot {
    pub tick: u64,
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
    pub faults: [Option<Active>; MAX_ACTIVE],
    pub counters: Counters,
    pub fault_counts: FaultCounts,
    /// Scenario actions not yet played.
    pub scenario_remaining: usize,
}

#[derive(Clone, Copy, Debug)]
pub struct Reply {
    pub seq: u64,
    /// Err: why the loop refused (the state did not change).
    pub outcome: Result<(), &'static str>,
    pub before: Snapshot,
    pub after: Snapshot,
}

/// Requests waiting for the loop, and replies waiting for the control thread.
pub struct CtlLink {
    pub requests: ArrayQueue<(u64, Request)>,
    pub replies: ArrayQueue<Reply>,
}

/// ctl requests handled per tick, at most (the rest wait for the next tick).
pub const REQUESTS_PER_TICK: usize = 4;

impl Default for CtlLink {
    fn default() -> Self {
        Self {
            requests: ArrayQueue::new(16),
            replies: ArrayQueue::new(16),
        }
    }
}
