//! iceoryx2 services of one rig-sim instance: `rig-sim/<instance>/state` (a sample per tick),
//! `rig-sim/<instance>/command` (commands the daemon reads each tick) and
//! `rig-sim/<instance>/tick` (an optional event per tick), `rig-sim/<instance>/stats` (the
//! live statistics, once a second) and `rig-sim/<instance>/rx` (the device's timing, with them). The daemon and every peer build the
//! services through these functions, so their settings always agree.

pub mod commands;
pub mod csv;
pub mod fixed;
pub mod handoff;
pub mod payload;
pub mod publisher;
pub mod rx_stats;
pub mod stats;

pub use payload::{CommandMessage, StateSample};

use anyhow::Context;
use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

pub type StatePublisher = Publisher<ipc::Service, StateSample, ()>;
pub type StateSubscriber = Subscriber<ipc::Service, StateSample, ()>;
pub type StateService = PortFactory<ipc::Service, StateSample, ()>;
pub type CommandPublisher = Publisher<ipc::Service, CommandMessage, ()>;
pub type CommandSubscriber = Subscriber<ipc::Service, CommandMessage, ()>;

/// iceoryx2 takes back what a publisher sent when the publisher goes away, so every
/// publisher here (the daemon's, `rig-probe send`'s) stays this long after its last sample
/// for subscribers to read it.
pub const PUBLISHER_LINGER: std::time::Duration = std::time::Duration::from_millis(200);

/// Before a publisher of `service` goes away: waits up to [`PUBLISHER_LINGER`] so its
/// subscribers read the last messages, while there are any (a subscriber that has read what
/// it wanted and left needs no more time; nobody to wait for without one).
pub fn linger_for<T>(service: &PortFactory<ipc::Service, T, ()>)
where
    T: ZeroCopySend + std::fmt::Debug + 'static,
{
    use iceoryx2::service::port_factory::PortFactory as _;
    const LOOK_EVERY: std::time::Duration = std::time::Duration::from_millis(1);
    let until = std::time::Instant::now() + PUBLISHER_LINGER;
    while service.dynamic_config().number_of_subscribers() > 0 && std::time::Instant::now() < until
    {
        std::thread::sleep(LOOK_EVERY);
    }
}

/// Room for peers (DAQ tools, probes, recorders) in the services this process creates:
/// `iceoryx2.max-subscribers`, set by the daemon before it creates them
/// ([`set_max_subscribers`]); 16 otherwise.
static MAX_SUBSCRIBERS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(16);

/// How many subscribers each publish-subscribe service created from now on allows.
pub fn set_max_subscribers(n: usize) {
    MAX_SUBSCRIBERS.store(n.max(1), std::sync::atomic::Ordering::Relaxed);
}
const MAX_COMMAND_PUBLISHERS: usize = 16;
/// Statistics messages a subscriber may fall behind.
const STATS_BUFFER: usize = 8;
/// Commands queued between two ticks before the oldest is lost.
const COMMAND_BUFFER: usize = 64;

pub fn service_name(instance: &str, what: &str) -> String {
    format!("rig-sim/{instance}/{what}")
}

/// iceoryx2's own log shows warnings (such as running without a config file) that are not
/// the user's concern; errors still show.
fn quiet_logs() {
    set_log_level(LogLevel::Error);
}

/// A node with iceoryx2's own signal handling off: ctrlc owns SIGINT and SIGTERM.
pub fn node(name: &str) -> anyhow::Result<Node<ipc::Service>> {
    node_of::<ipc::Service>(name)
}

/// [`node`] of another iceoryx2 service variant: `ipc_threadsafe::Service` shares the same
/// shared memory and names (its ports lock internally, so they may move between threads;
/// librigsim's handles need that).
pub fn node_of<S: iceoryx2::service::Service>(name: &str) -> anyhow::Result<Node<S>> {
    quiet_logs();
    let name =
        NodeName::new(name).map_err(|e| anyhow::anyhow!("iceoryx2 node name {name:?}: {e:?}"))?;
    NodeBuilder::new()
        .name(&name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| anyhow::anyhow!("cannot create the iceoryx2 node: {e:?}"))
}

pub(crate) fn name(instance: &str, what: &str) -> anyhow::Result<ServiceName> {
    let full = service_name(instance, what);
    ServiceName::new(&full).map_err(|e| anyhow::anyhow!("iceoryx2 service name {full:?}: {e:?}"))
}

/// A publish-subscribe service of this instance, with the settings every participant
/// shares (safe overflow: a slow subscriber loses its oldest samples, never blocks anyone).
fn pubsub_service<T>(
    node: &Node<ipc::Service>,
    instance: &str,
    what: &str,
    max_publishers: usize,
    buffer: usize,
) -> anyhow::Result<PortFactory<ipc::Service, T, ()>>
where
    T: ZeroCopySend + std::fmt::Debug + 'static,
{
    node.service_builder(&name(instance, what)?)
        .publish_subscribe::<T>()
        .max_publishers(max_publishers)
        .max_subscribers(MAX_SUBSCRIBERS.load(std::sync::atomic::Ordering::Relaxed))
        .subscriber_max_buffer_size(buffer)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 service {}: {e:?}", service_name(instance, what)))
}

/// Opens a service of a running daemon without creating it (a reader started first must not
/// create it with settings the daemon would then refuse); Err names the instance when no
/// daemon runs.
pub fn open_service<T>(
    node: &Node<ipc::Service>,
    instance: &str,
    what: &str,
) -> anyhow::Result<PortFactory<ipc::Service, T, ()>>
where
    T: ZeroCopySend + std::fmt::Debug + 'static,
{
    open_service_of::<ipc::Service, T>(node, instance, what)
}

/// [`open_service`] on a node of another service variant ([`node_of`]).
pub fn open_service_of<S, T>(
    node: &Node<S>,
    instance: &str,
    what: &str,
) -> anyhow::Result<PortFactory<S, T, ()>>
where
    S: iceoryx2::service::Service,
    T: ZeroCopySend + std::fmt::Debug + 'static,
{
    let full = service_name(instance, what);
    node.service_builder(&name(instance, what)?)
        .publish_subscribe::<T>()
        .open()
        .map_err(|e| match e {
            iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::DoesNotExist => {
                anyhow::anyhow!("no rig-sim daemon with instance `{instance}` is running (no iceoryx2 service {full})")
            }
            e => anyhow::anyhow!("iceoryx2 service {full}: {e:?}"),
        })
}

/// The state service. `buffer` is how many samples a slow subscriber may fall behind.
pub fn state_service(
    node: &Node<ipc::Service>,
    instance: &str,
    buffer: usize,
) -> anyhow::Result<StateService> {
    pubsub_service(node, instance, "state", 1, buffer)
}

pub fn command_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> anyhow::Result<PortFactory<ipc::Service, CommandMessage, ()>> {
    pubsub_service(
        node,
        instance,
        "command",
        MAX_COMMAND_PUBLISHERS,
        COMMAND_BUFFER,
    )
}

/// The statistics service: one publisher (the daemon's statistics thread); a subscriber
/// that falls more than a few messages behind loses the oldest.
pub fn stats_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> anyhow::Result<PortFactory<ipc::Service, stats::StatsMessage, ()>> {
    pubsub_service(node, instance, "stats", 1, STATS_BUFFER)
}

/// The device's timing (`rig-sim/<instance>/rx`): one publisher (the statistics thread, when
/// the mapping supervises a message or declares a reaction), buffered like the statistics.
pub fn rx_stats_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> anyhow::Result<PortFactory<ipc::Service, rx_stats::RxStatsMessage, ()>> {
    pubsub_service(node, instance, "rx", 1, STATS_BUFFER)
}

pub fn tick_event(
    node: &Node<ipc::Service>,
    instance: &str,
) -> anyhow::Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>> {
    node.service_builder(&name(instance, "tick")?)
        .event()
        .open_or_create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 service {}: {e:?}", service_name(instance, "tick")))
}

pub fn state_subscriber(
    node: &Node<ipc::Service>,
    instance: &str,
    buffer: usize,
) -> anyhow::Result<StateSubscriber> {
    subscriber_of(&state_service(node, instance, buffer)?, buffer)
}

/// A subscriber of the state service, `buffer` samples deep.
pub fn subscriber_of(service: &StateService, buffer: usize) -> anyhow::Result<StateSubscriber> {
    service
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 state subscriber: {e:?}"))
}

pub fn command_publisher(
    node: &Node<ipc::Service>,
    instance: &str,
) -> anyhow::Result<CommandPublisher> {
    command_service(node, instance)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 command publisher: {e:?}"))
}

/// The node names of one daemon instance: its loop (which publishes the samples and reads
/// the commands), its control thread and, in an as-fast-as-possible lockstep run, its
/// publisher thread, and its statistics thread.
pub fn daemon_node_names(instance: &str) -> [String; 4] {
    [
        format!("rig-sim-{instance}"),
        format!("rig-sim-{instance}-ctl"),
        // As fast as possible in lockstep only (docs/realtime.md).
        format!("rig-sim-{instance}-publish"),
        format!("rig-sim-{instance}-stats"),
    ]
}

/// Whether a dead node is this instance's to clean: its own daemon's nodes, and the peers
/// (`rig-probe`, `rig-sim ctl`), which belong to no instance. Another instance's daemon nodes
/// are left to that instance's next start, so two daemons starting at once never clean (or
/// claim) each other's.
fn is_ours(name: &str, instance: &str) -> bool {
    daemon_node_names(instance).iter().any(|n| n == name)
        || name.starts_with("rig-probe-")
        || name.starts_with("rig-sim-ctl-")
}

/// Removes what this instance's daemon and any peer left in shared memory when they died
/// without cleaning up. Returns the names of the dead nodes cleaned.
pub fn remove_stale_resources(instance: &str) -> anyhow::Result<Vec<String>> {
    quiet_logs();
    let mut cleaned = Vec::new();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::<ipc::Service>::Dead(view) = state {
            let name = view
                .details()
                .as_ref()
                .map(|d| d.name().as_str().to_string())
                .unwrap_or_default();
            if is_ours(&name, instance) && view.try_remove_stale_resources().is_ok() {
                cleaned.push(name);
            }
        }
        CallbackProgression::Continue
    })
    .context("listing iceoryx2 nodes")
    .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    cleaned.sort();
    Ok(cleaned)
}
