//! The queues between the control thread and the real-time loop: requests in, replies out,
//! both lock-free and fixed in size. The loop takes a request at the start of a tick, acts,
//! and answers with the rig's state before and after.

use crate::scenario::words::Request;
use crate::telemetry::Reply;
use crossbeam::queue::ArrayQueue;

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
