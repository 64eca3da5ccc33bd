//! Lockstep as fast as possible (`--clock virtual --time-scale 0`): the loop hands its samples
//! to a publisher thread instead of sending them itself. There no deadline is kept, and a send
//! to a subscriber reading on the other CPU costs the loop about 1 us, more than the rest of
//! the tick; on its own thread the sends run beside the loop (docs/performance.md: about 650x
//! real time with a subscriber attached against 450x sending from the loop). The hand-off is
//! lossless: the loop waits for room in the queue. On the wall clock the loop publishes itself
//! ([`super::publisher`]).

use super::publisher::{PublishStats, SamplePublisher};
use super::{StateSample, node};
use crate::worker::{Starting, Worker};
use crossbeam::queue::ArrayQueue;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

/// Samples between the loop and the publisher thread.
const QUEUE_SAMPLES: usize = 4096;

pub struct Handoff {
    queue: Arc<ArrayQueue<StateSample>>,
    pub stats: Arc<PublishStats>,
    /// Samples handed over (the loop's count; [`Self::flush`] waits for the thread's).
    pushed: std::sync::atomic::AtomicU64,
    /// Dropped last: the thread publishes what is queued, lingers, then stops.
    thread: Worker,
}

impl Handoff {
    /// Starts the publisher thread and waits until its ports exist (an error names the
    /// problem, as [`SamplePublisher::create`]'s do).
    pub fn start(instance: &str, subscriber_buffer: usize, tick: bool) -> anyhow::Result<Self> {
        Self::begin(instance, subscriber_buffer, tick)?.ready()
    }

    /// As [`Self::start`], without waiting for the thread's ports ([`StartingHandoff::ready`]
    /// does).
    pub fn begin(
        instance: &str,
        subscriber_buffer: usize,
        tick: bool,
    ) -> anyhow::Result<StartingHandoff> {
        let queue = Arc::new(ArrayQueue::new(QUEUE_SAMPLES));
        let stats = Arc::new(PublishStats::default());
        let (q, st, inst) = (queue.clone(), stats.clone(), instance.to_owned());
        let thread = Worker::begin_after(
            "rig-sim-publish",
            move || {
                let [_, _, name, _] = super::daemon_node_names(&inst);
                let node = node(&name)?;
                let mut publisher = SamplePublisher::create(&node, &inst, subscriber_buffer, tick)?;
                // Its counters are the ones the daemon reads.
                publisher.stats = st;
                Ok((node, publisher))
            },
            move |(_node, publisher), stop| publish_loop(&publisher, &q, stop),
        )?;
        Ok(StartingHandoff {
            queue,
            stats,
            thread,
        })
    }

    /// Waits for room (lockstep keeps no deadline); allocation-free.
    pub fn push_waiting(&self, sample: StateSample) {
        self.thread.push_waiting(&self.queue, sample);
        // (Only the loop pushes.)
        super::publisher::bump(&self.pushed);
    }

    #[inline]
    pub fn wake(&self) {
        self.thread.wake();
    }

    /// Tells the publisher thread to publish what is queued, linger and stop; dropping the
    /// hand-off waits for it.
    pub fn ask_to_stop(&self) {
        self.thread.ask_to_stop();
    }

    /// Held lockstep: wakes the publisher thread and waits until it has sent every sample
    /// handed over.
    pub fn flush(&self) {
        self.thread.wake();
        let pushed = self.pushed.load(Relaxed);
        // One wake-up is enough: the thread drains the queue before it parks again.
        while self.stats.published.load(Relaxed) + self.stats.errors.load(Relaxed) < pushed
            && self.thread.running()
        {
            std::thread::yield_now();
        }
    }
}

/// A hand-off whose publisher thread may still be making its ports.
pub struct StartingHandoff {
    queue: Arc<ArrayQueue<StateSample>>,
    /// The counters the thread will keep (known before it is ready).
    pub stats: Arc<PublishStats>,
    thread: Starting,
}

impl StartingHandoff {
    /// Waits for the thread's ports: the hand-off, or the error that named the problem.
    pub fn ready(self) -> anyhow::Result<Handoff> {
        Ok(Handoff {
            queue: self.queue,
            stats: self.stats,
            pushed: Default::default(),
            thread: self.thread.ready()?,
        })
    }
}

fn publish_loop(publisher: &SamplePublisher, queue: &ArrayQueue<StateSample>, stop: &AtomicBool) {
    loop {
        let stopping = stop.load(Relaxed);
        let mut any = false;
        while let Some(sample) = queue.pop() {
            any = true;
            publisher.publish(sample);
        }
        if any {
            publisher.notify();
        }
        if stopping {
            publisher.linger();
            return;
        }
        std::thread::park();
    }
}
