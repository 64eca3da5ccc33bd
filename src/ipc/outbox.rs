//! The state publisher's own thread. iceoryx2 0.10 allocates a small reference-counted block
//! for every sample it loans (`Publisher::loan_uninit`, and `send_copy` through it), so the
//! real-time thread does not publish itself: it pushes each sample into a lock-free queue and
//! unparks this thread, which runs on the same CPU one priority below and so publishes as soon
//! as the tick is done. A full queue drops the sample and counts it (wall clock); in lockstep
//! the loop waits for room instead, so no sample is ever lost there.

use super::{PUBLISHER_LINGER, StateSample, node, state_service, tick_event};
use crate::worker::Worker;
use crossbeam::queue::ArrayQueue;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};

#[derive(Debug, Default)]
pub struct OutboxStats {
    pub published: AtomicU64,
    /// The queue to the publisher thread was full.
    pub dropped: AtomicU64,
    /// iceoryx2 refused a loan or a send.
    pub errors: AtomicU64,
}

pub struct Outbox {
    queue: Arc<ArrayQueue<StateSample>>,
    pub stats: Arc<OutboxStats>,
    /// Dropped last: stops the publisher thread after it has published what is queued.
    thread: Worker,
}

/// Where and how the publisher thread runs.
pub struct OutboxOptions {
    pub instance: String,
    pub subscriber_buffer: usize,
    pub queue_samples: usize,
    pub tick_event: bool,
    /// Wall clock: (CPU, SCHED_FIFO priority) to run at; None = an ordinary thread.
    pub realtime: Option<(usize, i32)>,
}

impl Outbox {
    /// Starts the thread and waits until its publisher exists (an error names the problem).
    pub fn start(o: OutboxOptions) -> anyhow::Result<Self> {
        let queue = Arc::new(ArrayQueue::new(o.queue_samples));
        let stats = Arc::new(OutboxStats::default());
        let (q, st) = (queue.clone(), stats.clone());
        let thread = Worker::spawn_after(
            "rig-sim-publish",
            move || publisher_ports(&o),
            move |ports, stop| publish_loop(ports, &q, stop, &st),
        )?;
        Ok(Self {
            queue,
            stats,
            thread,
        })
    }

    /// Wall clock: never waits; a full queue drops the sample and counts it.
    #[inline]
    pub fn push(&self, sample: StateSample) {
        if self.queue.push(sample).is_err() {
            self.stats.dropped.fetch_add(1, Relaxed);
        }
    }

    /// Lockstep: waits for room (there is no deadline to keep).
    pub fn push_waiting(&self, sample: StateSample) {
        self.thread.push_waiting(&self.queue, sample);
    }

    #[inline]
    pub fn wake(&self) {
        self.thread.wake();
    }
}

type PublisherPorts = (
    iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    super::StatePublisher,
    Option<iceoryx2::port::notifier::Notifier<iceoryx2::prelude::ipc::Service>>,
);

/// On the publisher thread: its priority, then its node and ports.
fn publisher_ports(o: &OutboxOptions) -> anyhow::Result<PublisherPorts> {
    if let Some((cpu, priority)) = o.realtime {
        // Best effort: the loop thread already warned about anything refused.
        let mut status = crate::os::realtime::RtStatus::default();
        crate::os::realtime::enter_realtime(cpu, (priority - 1).max(1), &mut status);
    }
    let [_, name, _] = super::daemon_node_names(&o.instance);
    let node = node(&name)?;
    let publisher = state_service(&node, &o.instance, o.subscriber_buffer)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            anyhow::anyhow!(
                "cannot publish on {} ({e:?}): is another rig-sim with instance {:?} running? \
                 Give this one another name with --instance",
                super::service_name(&o.instance, "state"),
                o.instance
            )
        })?;
    let notifier = match o.tick_event {
        true => Some(
            tick_event(&node, &o.instance)?
                .notifier_builder()
                .create()
                .map_err(|e| anyhow::anyhow!("iceoryx2 tick notifier: {e:?}"))?,
        ),
        false => None,
    };
    Ok((node, publisher, notifier))
}

fn publish_loop(
    (_node, publisher, notifier): PublisherPorts,
    queue: &ArrayQueue<StateSample>,
    stop: &AtomicBool,
    stats: &OutboxStats,
) {
    loop {
        let stopping = stop.load(Relaxed);
        let mut any = false;
        while let Some(sample) = queue.pop() {
            any = true;
            if publisher.send_copy(sample).is_ok() {
                stats.published.fetch_add(1, Relaxed);
            } else {
                stats.errors.fetch_add(1, Relaxed);
            }
        }
        if any && let Some(n) = &notifier {
            let _ = n.notify();
        }
        if stopping {
            // iceoryx2 takes back what a publisher sent when the publisher goes away: stay a
            // moment so subscribers can read the last samples.
            std::thread::sleep(PUBLISHER_LINGER);
            return;
        }
        // No timeout: a timed wake-up would land next to the loop's deadline on the same CPU.
        // The loop unparks this thread every tick and once more when stopping.
        std::thread::park();
    }
}
