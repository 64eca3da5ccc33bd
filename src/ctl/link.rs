//! The queues between the control thread and the real-time loop: requests in, replies out,
//! both lock-free and fixed in size. The loop takes a request at the start of a tick, acts,
//! and answers with the rig's state before and after.

use crate::scenario::words::Request;
use crate::telemetry::Reply;
use crossbeam::queue::ArrayQueue;
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;
use std::thread::Thread;

/// Requests waiting for the loop, and replies waiting for the control thread.
pub struct CtlLink {
    pub requests: ArrayQueue<(u64, Request)>,
    pub replies: ArrayQueue<Reply>,
    /// The loop's thread, woken for each request while it is held (lockstep `--hold`).
    pub loop_thread: OnceLock<Thread>,
    /// The control thread, woken for each reply.
    pub server_thread: OnceLock<Thread>,
    /// Set when the loop has run its last tick: nothing more will be answered.
    pub ended: AtomicBool,
}

impl CtlLink {
    /// The loop's reply (a full queue loses it: the control thread then answers the request
    /// with its timeout).
    pub fn reply(&self, reply: Reply) {
        let _ = self.replies.push(reply);
        if let Some(t) = self.server_thread.get() {
            t.unpark();
        }
    }

    /// Queues a request for the loop and wakes it if it is held; false when the queue is
    /// full.
    pub fn push(&self, seq: u64, request: Request) -> bool {
        if self.requests.push((seq, request)).is_err() {
            return false;
        }
        if let Some(t) = self.loop_thread.get() {
            t.unpark();
        }
        true
    }
}

/// ctl requests handled per tick, at most (the rest wait for the next tick).
pub const REQUESTS_PER_TICK: usize = 4;

impl Default for CtlLink {
    fn default() -> Self {
        Self {
            requests: ArrayQueue::new(16),
            replies: ArrayQueue::new(64),
            loop_thread: OnceLock::new(),
            server_thread: OnceLock::new(),
            ended: AtomicBool::new(false),
        }
    }
}
