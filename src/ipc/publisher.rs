//! The state publisher of the real-time loop: the loop publishes each sample itself, at a
//! fixed point of the tick, and notifies the optional tick event once per tick. iceoryx2 0.10
//! allocates a small reference-counted block per loan; on the loop thread that comes from the
//! real-time pool ([`crate::os::rt_alloc`]), so publishing makes no call into the system
//! allocator. A subscriber that falls behind loses its oldest samples (safe overflow); the
//! publisher never waits for it.

use super::{StatePublisher, StateSample, state_service, tick_event};
use iceoryx2::node::Node;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::ipc;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Adds one to a counter only this thread writes (others read it): a plain load and store,
/// not a locked read-modify-write. A locked one is a full barrier on x86: after a sample's
/// copy into shared memory or into the hand-off queue it waited for those cache lines to
/// leave for the reader's CPU, 8 % of a lockstep tick as fast as possible (docs/performance.md).
#[inline]
pub(crate) fn bump(counter: &AtomicU64) {
    counter.store(counter.load(Relaxed) + 1, Relaxed);
}

/// Counted by the one thread that publishes (the loop, or the lockstep publisher thread).
#[derive(Debug, Default)]
pub struct PublishStats {
    pub published: AtomicU64,
    /// iceoryx2 refused a loan or a send.
    pub errors: AtomicU64,
    pub notified: AtomicU64,
}

/// The loop's sample sink: a publisher on `rig-sim/<instance>/state` and, with
/// `iceoryx2.tick-event`, a notifier on `rig-sim/<instance>/tick`.
pub struct SamplePublisher {
    publisher: StatePublisher,
    /// The state service, to see whether anyone subscribes (the linger at the end).
    service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        ipc::Service,
        StateSample,
        (),
    >,
    notifier: Option<Notifier<ipc::Service>>,
    pub stats: Arc<PublishStats>,
}

impl SamplePublisher {
    /// The ports, on `node` (the loop thread's own). An error names the problem, and a
    /// second daemon of the same instance is told to pick another name.
    pub fn create(
        node: &Node<ipc::Service>,
        instance: &str,
        subscriber_buffer: usize,
        tick: bool,
    ) -> anyhow::Result<Self> {
        let service = state_service(node, instance, subscriber_buffer)?;
        let publisher = service.publisher_builder().create().map_err(|e| {
            anyhow::anyhow!(
                "cannot publish on {} ({e:?}): is another rig-sim with instance {instance:?} \
                     running? Give this one another name with --instance",
                super::service_name(instance, "state"),
            )
        })?;
        let notifier = match tick {
            true => Some(
                tick_event(node, instance)?
                    .notifier_builder()
                    .create()
                    .map_err(|e| anyhow::anyhow!("iceoryx2 tick notifier: {e:?}"))?,
            ),
            false => None,
        };
        Ok(Self {
            publisher,
            service,
            notifier,
            stats: Arc::new(PublishStats::default()),
        })
    }

    /// Before going away: lets the subscribers, if any, read the last samples (iceoryx2
    /// takes back what a publisher sent when it goes away).
    pub fn linger(&self) {
        super::linger_for(&self.service);
    }

    /// Sends one sample (a copy into a loaned shared-memory chunk). Never waits.
    #[inline]
    pub fn publish(&self, sample: StateSample) {
        if self.publisher.send_copy(sample).is_ok() {
            bump(&self.stats.published);
        } else {
            bump(&self.stats.errors);
        }
    }

    /// The tick event, once per tick that published.
    #[inline]
    pub fn notify(&self) {
        if let Some(n) = &self.notifier
            && n.notify().is_ok()
        {
            bump(&self.stats.notified);
        }
    }
}
