//! The loop's command inbox on `rig-sim/<instance>/command`: one look per tick. An empty
//! iceoryx2 receive scans every publisher slot of the service (16) and took 9 % of a lockstep
//! tick as fast as possible (docs/performance.md); with no publisher connected there is nothing
//! to scan for, so the inbox reads the service's publisher count (one atomic load in shared
//! memory) and receives only when a publisher is there, or was there at its last look (what a
//! publisher sent before it went away is still delivered: iceoryx2 keeps a departed
//! publisher's connection until its data is read).

use super::{CommandMessage, CommandSubscriber};
use iceoryx2::prelude::ipc;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

pub type CommandService = PortFactory<ipc::Service, CommandMessage, ()>;

pub struct CommandInbox {
    service: CommandService,
    subscriber: CommandSubscriber,
    /// The last look found no publisher and read the subscriber empty: nothing can be waiting
    /// until a publisher connects.
    drained: bool,
}

impl CommandInbox {
    pub fn new(service: CommandService, subscriber: CommandSubscriber) -> Self {
        Self {
            service,
            subscriber,
            drained: false,
        }
    }

    /// Every command waiting, oldest first, each passed to `take`. Lock-free and
    /// allocation-free, as iceoryx2's receive is.
    #[inline]
    pub fn take_each(&mut self, mut take: impl FnMut(&CommandMessage)) {
        let publishers = self.service.dynamic_config().number_of_publishers();
        if publishers == 0 && self.drained {
            return;
        }
        let emptied = loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => take(sample.payload()),
                Ok(None) => break true,
                // (Tried again at the next look.)
                Err(_) => break false,
            }
        };
        // Read empty with no publisher counted before the reads began nor after them: whatever
        // a departed publisher left has been delivered, and one that registered while the
        // reads ran (and may send and leave before the next look) keeps the inbox looking.
        self.drained =
            emptied && publishers == 0 && self.service.dynamic_config().number_of_publishers() == 0;
    }
}
