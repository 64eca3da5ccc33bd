//! `rig-sim monitor`: a live instrument panel in the browser. An ordinary process (no real
//! time): one more iceoryx2 subscriber of the daemon's samples and statistics ([`feed`]),
//! and a web server ([`http`]) whose page draws strip charts with min/max decimation
//! ([`bins`]), the y-psi phase portrait, the wake-up latency histogram, counters and faults,
//! and drives the daemon through its control service.

pub mod bins;
pub mod feed;
pub mod gate;
pub mod http;
pub mod json;

use axum::serve::ListenerExt;
use feed::{FeedOptions, Shared};
use http::{Access, App};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::time::{Duration, Instant};

/// Kernel send buffer per page connection (about 3 s of updates at 500 bins/s).
const PAGE_SEND_BUFFER_BYTES: usize = 256 * 1024;

pub struct MonitorOptions {
    pub instance: String,
    pub listen: SocketAddr,
    pub control_token: Option<String>,
    /// Origins besides the monitor's own that may use the feed and the controls (a proxy).
    pub allowed_origins: Vec<String>,
    pub history_s: f64,
    /// The lines the charts draw.
    pub envelope: Envelope,
    /// Stop after this long (for tests and scripts); None = until SIGINT or SIGTERM.
    pub duration: Option<Duration>,
}

/// Where the charts draw the rig's limits, in the charts' units.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Envelope {
    pub lateral_stop_mm: f64,
    pub yaw_stop_mrad: f64,
    pub gimbal_stop_mrad: f64,
    /// None with the flange off.
    pub flange_clearance_mm: Option<f64>,
    pub laser_range_mm: f64,
}

impl Envelope {
    pub fn of(c: &crate::config::RigConfig) -> Self {
        Self {
            lateral_stop_mm: c.stops.lateral_m * 1e3,
            yaw_stop_mrad: c.stops.yaw_rad * 1e3,
            gimbal_stop_mrad: c.stops.gimbal_roll_rad * 1e3,
            flange_clearance_mm: c
                .contact
                .flange
                .then_some(c.contact.flange_clearance_m * 1e3),
            laser_range_mm: c.laser.range_m * 1e3,
        }
    }
}

/// Who may use the controls: anyone on a loopback address, else only with the token.
pub fn access(listen: &SocketAddr, token: Option<&str>) -> Access {
    match (listen.ip().is_loopback(), token) {
        (_, Some(t)) => Access::Token(t.to_string()),
        (true, None) => Access::Local,
        (false, None) => Access::ReadOnly,
    }
}

/// Serves until stopped; `stop` is set by the signal handler.
pub fn run(o: MonitorOptions, stop: Arc<AtomicBool>) -> anyhow::Result<()> {
    let shared = Arc::new(Shared::default());
    let (tx, _) = tokio::sync::broadcast::channel(128);
    let access = access(&o.listen, o.control_token.as_deref());
    let app = Arc::new(App {
        instance: o.instance.clone(),
        shared: shared.clone(),
        tx: tx.clone(),
        access: access.clone(),
        history_s: o.history_s,
        envelope: o.envelope,
        clients: Default::default(),
        next_client: Default::default(),
        dropped_by_closed: Default::default(),
        latency_us: std::sync::Mutex::new(
            hdrhistogram::Histogram::new_with_bounds(1, 60_000_000, 3).expect("constant bounds"),
        ),
        gate: gate::Gate {
            loopback: o.listen.ip().is_loopback(),
            hostname: gate::machine_hostname(),
            allowed_origins: o.allowed_origins.clone(),
        },
        refused: Default::default(),
        downloads: Default::default(),
        pages: Default::default(),
    });
    let feed = {
        let (stop, shared) = (stop.clone(), shared.clone());
        let fo = FeedOptions {
            instance: o.instance.clone(),
            history_s: o.history_s,
        };
        std::thread::Builder::new()
            .name("rig-sim-monitor-feed".into())
            .spawn(move || feed::run(fo, shared, tx, stop))?
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(o.listen)
            .await
            .map_err(|e| anyhow::anyhow!("--listen {}: {e}", o.listen))?;
        let addr = listener.local_addr()?;
        let controls = match &access {
            Access::Local => "controls open (loopback)",
            Access::Token(_) => "controls need the token",
            Access::ReadOnly => "read-only (no --control-token)",
        };
        eprintln!(
            "rig-sim monitor: serving http://{addr}/ for instance `{}`, {controls}",
            o.instance
        );
        let started = Instant::now();
        let until = {
            let stop = stop.clone();
            async move {
                while !stop.load(Relaxed) && o.duration.is_none_or(|d| started.elapsed() < d) {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            }
        };
        // A bounded send buffer per page: a page that stops reading loses updates (counted)
        // after a few seconds instead of the kernel queueing a minute of them.
        let listener = listener.tap_io(|tcp| {
            let _ = tcp.set_nodelay(true);
            let _ = socket2::SockRef::from(&*tcp).set_send_buffer_size(PAGE_SEND_BUFFER_BYTES);
        });
        axum::serve(listener, http::router(app.clone()))
            .with_graceful_shutdown(until)
            .await
            .map_err(anyhow::Error::from)
    });
    stop.store(true, Relaxed);
    runtime.shutdown_timeout(Duration::from_millis(500));
    let _ = feed.join();
    let dropped: u64 = app
        .clients
        .lock()
        .unwrap()
        .iter()
        .map(|c| c.dropped.load(Relaxed))
        .sum::<u64>()
        + app.dropped_by_closed.load(Relaxed);
    eprintln!(
        "rig-sim monitor: received {} samples (gaps {}), served {} page connection(s), {} update(s) dropped for pages that fell behind",
        shared.received.load(Relaxed),
        shared.gaps.load(Relaxed),
        app.next_client.load(Relaxed),
        dropped
    );
    served
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controls_beyond_loopback_need_a_token() {
        let at = |s: &str| s.parse::<SocketAddr>().unwrap();
        assert_eq!(access(&at("127.0.0.1:8080"), None), Access::Local);
        assert_eq!(access(&at("[::1]:8080"), None), Access::Local);
        assert_eq!(access(&at("0.0.0.0:8080"), None), Access::ReadOnly);
        assert_eq!(access(&at("192.168.1.5:8080"), None), Access::ReadOnly);
        assert_eq!(
            access(&at("0.0.0.0:8080"), Some("secret-token")),
            Access::Token("secret-token".into())
        );
    }
}
