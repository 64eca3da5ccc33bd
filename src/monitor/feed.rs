//! The monitor's reader: one more iceoryx2 subscriber of the daemon's samples and statistics
//! (and of its device timing, when the daemon publishes it).
//! It never makes the daemon wait (the services drop a slow subscriber's oldest samples, and
//! it counts the gaps); it bins the samples for the page, keeps the last seconds of samples
//! for the CSV download, and broadcasts at most [`UPDATES_PER_S`] updates a second.

use super::bins::{BIN_VALUES, Binner};
use crate::ipc::rx_stats::RxStatsMessage;
use crate::ipc::stats::StatsMessage;
use crate::ipc::{self, StateSample};
use crate::os::clock::monotonic_ns;
use iceoryx2::service::port_factory::PortFactory as _;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::broadcast;

pub const UPDATES_PER_S: u64 = 30;
/// Samples kept for the CSV download at most (144 MB): `--history` is bounded by it at high rates.
pub const MAX_HISTORY_SAMPLES: usize = 1_000_000;
/// Wire format version of the binary updates (docs/monitor.md).
pub const WIRE_VERSION: f64 = 1.0;
/// Values in an update's header.
pub const HEADER_VALUES: usize = 9;

/// What goes to every page: binary sample updates and statistics as JSON text.
#[derive(Clone, Debug)]
pub enum Update {
    Samples(Arc<Vec<u8>>),
    Stats(Arc<String>),
}

/// The reader's counters and the last seconds of samples, shared with the web side.
#[derive(Default)]
pub struct Shared {
    pub received: AtomicU64,
    pub gaps: AtomicU64,
    pub last_sequence: AtomicU64,
    pub connected: AtomicBool,
    pub history: Mutex<VecDeque<StateSample>>,
    /// The newest statistics as JSON (for a page that connects between two messages).
    pub stats: Mutex<Option<Arc<String>>>,
    /// The newest device timing as JSON (None: the daemon publishes none).
    pub rx: Mutex<Option<Arc<String>>>,
    pub rate_hz: Mutex<f64>,
}

pub struct FeedOptions {
    pub instance: String,
    pub history_s: f64,
}

/// Runs until `stop`: waits for the daemon's services, then reads them.
pub fn run(
    o: FeedOptions,
    shared: Arc<Shared>,
    tx: broadcast::Sender<Update>,
    stop: Arc<AtomicBool>,
) {
    let node = match ipc::node(&format!("rig-probe-monitor-{}", std::process::id())) {
        Ok(n) => n,
        Err(e) => {
            eprintln!("rig-sim monitor: {e:#}");
            return;
        }
    };
    let mut announced = false;
    let (state, stats) = loop {
        if stop.load(Relaxed) {
            return;
        }
        match open(&node, &o.instance) {
            Ok(ports) => break ports,
            Err(e) if !announced => {
                eprintln!("rig-sim monitor: waiting for the daemon ({e:#})");
                announced = true;
            }
            Err(_) => {}
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    shared.connected.store(true, Relaxed);
    eprintln!(
        "rig-sim monitor: subscribed to {}",
        ipc::service_name(&o.instance, "state")
    );
    let mut reader = Reader {
        binner: None,
        pending: Vec::new(),
        last_flush_ns: monotonic_ns(),
        newest: StateSample::default(),
        capacity: 0,
        history_s: o.history_s,
    };
    // The device timing exists only with a mapping that supervises or reacts: looked for
    // with each statistics message until found.
    let mut rx: Option<RxSubscriber> = None;
    let mut rx_error = String::new();
    while !stop.load(Relaxed) {
        let mut got = 0;
        while let Ok(Some(s)) = state.receive() {
            reader.take(&shared, &tx, s.payload());
            got += 1;
        }
        while let Ok(Some(m)) = stats.receive() {
            let text = Arc::new(super::json::stats(m.payload()));
            *shared.stats.lock().unwrap() = Some(text.clone());
            let _ = tx.send(Update::Stats(text));
            if rx.is_none() {
                rx = open_rx(&node, &o.instance, &mut rx_error);
            }
        }
        while let Some(Ok(Some(m))) = rx.as_ref().map(|r| r.receive()) {
            let text = Arc::new(super::json::rx(m.payload()));
            *shared.rx.lock().unwrap() = Some(text.clone());
            let _ = tx.send(Update::Stats(text));
        }
        let now = monotonic_ns();
        if now - reader.last_flush_ns >= 1_000_000_000 / UPDATES_PER_S {
            reader.last_flush_ns = now;
            if let Some(u) = reader.update(&shared) {
                // No page connected is not an error.
                let _ = tx.send(Update::Samples(Arc::new(u)));
            }
        }
        if got == 0 {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

type RxSubscriber =
    iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, RxStatsMessage, ()>;

/// The device timing's subscriber, once the daemon publishes it; a failure other than its
/// absence is told once (`told`: the last one told).
fn open_rx(
    node: &iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    instance: &str,
    told: &mut String,
) -> Option<RxSubscriber> {
    let opened = ipc::open_service::<RxStatsMessage>(node, instance, "rx").and_then(|s| {
        s.subscriber_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("iceoryx2 rx subscriber: {e:?}"))
    });
    match opened {
        Ok(s) => {
            eprintln!(
                "rig-sim monitor: subscribed to {} (the device's timing)",
                ipc::service_name(instance, "rx")
            );
            Some(s)
        }
        Err(e) => {
            let text = format!("{e:#}");
            if !text.contains("no rig-sim daemon") && text != *told {
                eprintln!("rig-sim monitor: no device timing: {text}");
                *told = text;
            }
            None
        }
    }
}

type Ports = (
    ipc::StateSubscriber,
    iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, StatsMessage, ()>,
);

fn open(
    node: &iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    instance: &str,
) -> anyhow::Result<Ports> {
    let service = ipc::open_service::<StateSample>(node, instance, "state")?;
    let buffer = service.static_config().subscriber_max_buffer_size();
    let state = service
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 state subscriber: {e:?}"))?;
    let stats = ipc::open_service::<StatsMessage>(node, instance, "stats")?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 stats subscriber: {e:?}"))?;
    Ok((state, stats))
}

struct Reader {
    binner: Option<Binner>,
    pending: Vec<f64>,
    last_flush_ns: u64,
    newest: StateSample,
    capacity: usize,
    history_s: f64,
}

impl Reader {
    fn take(&mut self, shared: &Shared, tx: &broadcast::Sender<Update>, s: &StateSample) {
        let last = shared.last_sequence.load(Relaxed);
        if s.sequence <= last {
            // A new daemon of this instance: its run starts over (so do the pages' charts).
            eprintln!(
                "rig-sim monitor: the daemon restarted (sequence {last} -> {})",
                s.sequence
            );
            self.binner = None;
            self.pending.clear();
            shared.history.lock().unwrap().clear();
            shared.last_sequence.store(0, Relaxed);
            let _ = tx.send(Update::Stats(Arc::new(r#"{"type":"restart"}"#.to_string())));
            return self.take(shared, tx, s);
        }
        if last != 0 && s.sequence > last + 1 {
            shared.gaps.fetch_add(s.sequence - last - 1, Relaxed);
        }
        shared.last_sequence.store(s.sequence, Relaxed);
        shared.received.fetch_add(1, Relaxed);
        if self.binner.is_none() && s.sequence > 0 && s.sim_time_s > 0.0 {
            // The rate from the sample itself: sim time = sequence x step.
            let rate = (s.sequence as f64 / s.sim_time_s).round();
            *shared.rate_hz.lock().unwrap() = rate;
            self.binner = Some(Binner::new(rate));
            self.capacity = ((rate * self.history_s).ceil() as usize).min(MAX_HISTORY_SAMPLES);
        }
        if let Some(b) = &mut self.binner {
            b.push(s);
            for bin in b.take() {
                self.pending.extend_from_slice(&bin.values());
            }
        }
        let mut h = shared.history.lock().unwrap();
        if h.len() >= self.capacity.max(1) {
            h.pop_front();
        }
        h.push_back(*s);
        self.newest = *s;
    }

    /// The binary update of the bins since the last one: a header of [`HEADER_VALUES`] f64
    /// then the bins, little-endian.
    fn update(&mut self, shared: &Shared) -> Option<Vec<u8>> {
        if self.pending.is_empty() {
            return None;
        }
        let header = [
            WIRE_VERSION,
            self.newest.sequence as f64,
            self.newest.wall_time_ns as f64,
            monotonic_ns() as f64,
            shared.received.load(Relaxed) as f64,
            shared.gaps.load(Relaxed) as f64,
            (self.pending.len() / BIN_VALUES) as f64,
            BIN_VALUES as f64,
            self.newest.flags as f64,
        ];
        let mut out = Vec::with_capacity(8 * (header.len() + self.pending.len()));
        for v in header.iter().chain(self.pending.iter()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        self.pending.clear();
        Some(out)
    }
}
