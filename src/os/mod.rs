//! The operating system's clock and real-time primitives: CLOCK_MONOTONIC, absolute sleeps,
//! the lockstep clock, CPU pinning, SCHED_FIFO, locked memory. A leaf: it knows nothing of
//! the rig, so the daemon and the DAQ tools all build on it.

pub mod clock;
pub mod realtime;
pub mod rt_alloc;
