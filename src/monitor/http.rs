//! The monitor's web side (axum): the page and its assets (served from the binary: no
//! network needed), the live updates over a WebSocket, the controls (through the daemon's
//! request-response control service, as `rig-sim ctl`), the CSV download and a status
//! endpoint. A page that does not keep up loses updates (counted, and told so); it never
//! slows the reader or the daemon.

use super::bins::{BIN_VALUES, CHANNELS};
use super::feed::{HEADER_VALUES, Shared, UPDATES_PER_S, Update, WIRE_VERSION};
use super::gate::{Gate, token_matches};
use crate::ctl;
use crate::ipc::csv;
use crate::os::clock::monotonic_ns;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::{SinkExt, StreamExt};
use hdrhistogram::Histogram;
use serde_json::{Value, json};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::broadcast::{self, error::RecvError};

const INDEX: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE: &str = include_str!("assets/style.css");

/// Who may use the controls.
#[derive(Clone, Debug, PartialEq)]
pub enum Access {
    /// Listening on a loopback address: whoever can reach it is on this machine.
    Local,
    /// Another address with `--control-token`: requests must carry it.
    Token(String),
    /// Another address without a token: the page is read-only.
    ReadOnly,
}

pub struct ClientStats {
    pub id: u64,
    pub sent: AtomicU64,
    /// Updates this client lost because it did not keep up.
    pub dropped: AtomicU64,
    pub open: AtomicBool,
}

pub struct App {
    pub instance: String,
    pub shared: Arc<Shared>,
    pub tx: broadcast::Sender<Update>,
    pub access: Access,
    pub history_s: f64,
    pub envelope: super::Envelope,
    pub clients: Mutex<Vec<Arc<ClientStats>>>,
    pub next_client: AtomicU64,
    /// Updates dropped for pages no longer listed.
    pub dropped_by_closed: AtomicU64,
    /// Sample -> page latencies the pages report, µs.
    pub latency_us: Mutex<Histogram<u64>>,
    /// The Host and Origin allow-list.
    pub gate: Gate,
    /// Requests refused, by reason.
    pub refused: Refused,
    /// CSV downloads being sent now (a slot is held until the body is sent or dropped).
    pub downloads: AtomicUsize,
    /// Pages connected or connecting (a slot is taken before the upgrade).
    pub pages: AtomicUsize,
}

/// One of `max` slots of `count`, given back when dropped.
struct Slot {
    app: Arc<App>,
    which: fn(&App) -> &AtomicUsize,
}

impl Slot {
    fn take(app: &Arc<App>, which: fn(&App) -> &AtomicUsize, max: usize) -> Option<Self> {
        let n = which(app).fetch_add(1, Relaxed);
        if n >= max {
            which(app).fetch_sub(1, Relaxed);
            return None;
        }
        Some(Self {
            app: app.clone(),
            which,
        })
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        (self.which)(&self.app).fetch_sub(1, Relaxed);
    }
}

/// Requests the monitor refused, by reason (in `/api/status`).
#[derive(Default)]
pub struct Refused {
    pub host: AtomicU64,
    pub origin: AtomicU64,
    pub token: AtomicU64,
    pub pages: AtomicU64,
    pub downloads: AtomicU64,
    /// Latency entries beyond [`MAX_LATENCIES_PER_MESSAGE`] in one message, ignored.
    pub latencies: AtomicU64,
}

/// Pages connected at once; one more is refused (503).
pub const MAX_PAGES: usize = 16;
/// The largest message a page may send (its clock syncs and latency lists are far smaller).
pub const MAX_PAGE_MESSAGE_BYTES: usize = 64 * 1024;
/// Latency entries taken from one message (a page sends about one per update, each second).
pub const MAX_LATENCIES_PER_MESSAGE: usize = 1000;
/// CSV downloads at once (each copies up to the whole history).
pub const MAX_DOWNLOADS: usize = 2;

pub fn router(app: Arc<App>) -> Router {
    let asset = |body: &'static str, kind: &'static str| {
        move || async move {
            (
                [
                    (header::CONTENT_TYPE, kind),
                    (header::CACHE_CONTROL, "no-cache"),
                ],
                body,
            )
        }
    };
    Router::new()
        .route("/", get(asset(INDEX, "text/html; charset=utf-8")))
        .route(
            "/app.js",
            get(asset(APP_JS, "text/javascript; charset=utf-8")),
        )
        .route("/style.css", get(asset(STYLE, "text/css; charset=utf-8")))
        .route("/ws", get(ws))
        .route("/api/ctl", post(control))
        .route("/api/samples.csv", get(samples_csv))
        .route("/api/status", get(status))
        .route("/api/rx", get(device_timing))
        .layer(axum::middleware::from_fn_with_state(
            app.clone(),
            host_check,
        ))
        .with_state(app)
}

fn forbidden(text: &str) -> Response {
    (
        StatusCode::FORBIDDEN,
        Json(json!({"status": ctl::payload::status::REFUSED, "text": text})),
    )
        .into_response()
}

/// Every route: on a loopback address, only this machine's names (DNS rebinding).
async fn host_check(
    State(app): State<Arc<App>>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    match app.gate.host(request.headers()) {
        Ok(()) => next.run(request).await,
        Err(e) => {
            app.refused.host.fetch_add(1, Relaxed);
            forbidden(&e)
        }
    }
}

fn hello(app: &App) -> String {
    json!({
        "type": "hello",
        "instance": app.instance,
        "controls": match app.access { Access::Local => "open", Access::Token(_) => "token", Access::ReadOnly => "read-only" },
        "history_s": app.history_s,
        "envelope": app.envelope,
        "wire_version": WIRE_VERSION,
        "header_values": HEADER_VALUES,
        "bin_values": BIN_VALUES,
        "channels": CHANNELS,
        "updates_per_s": UPDATES_PER_S,
        "rate_hz": *app.shared.rate_hz.lock().unwrap(),
    })
    .to_string()
}

async fn ws(
    upgrade: WebSocketUpgrade,
    State(app): State<Arc<App>>,
    headers: axum::http::HeaderMap,
) -> Response {
    if let Err(e) = app.gate.origin(&headers) {
        app.refused.origin.fetch_add(1, Relaxed);
        return forbidden(&e);
    }
    // Taken before the upgrade, so a burst of connections cannot pass the cap together.
    let Some(slot) = Slot::take(&app, |a| &a.pages, MAX_PAGES) else {
        app.refused.pages.fetch_add(1, Relaxed);
        let text = format!("{MAX_PAGES} pages are connected, the most the monitor serves at once");
        return (StatusCode::SERVICE_UNAVAILABLE, text).into_response();
    };
    upgrade
        .max_message_size(MAX_PAGE_MESSAGE_BYTES)
        .max_frame_size(MAX_PAGE_MESSAGE_BYTES)
        .on_upgrade(move |socket| async move {
            client(socket, app).await;
            drop(slot);
        })
}

/// Pages listed in `/api/status` before closed ones are forgotten.
const MAX_CLIENTS_LISTED: usize = 64;
/// Updates queued for one page before the newest are dropped (about a second's worth).
const PAGE_QUEUE: usize = 32;

/// One page: a task takes every update from the broadcast and queues it for this page
/// (dropping and counting when the page's queue is full), another writes the queue to the
/// socket, and the page's own messages are answered through the same queue. A page that
/// stops reading blocks only its own writer.
async fn client(socket: WebSocket, app: Arc<App>) {
    let stats = {
        let mut all = app.clients.lock().unwrap();
        // Closed pages are forgotten once many have come and gone (their drops stay counted).
        if all.len() >= MAX_CLIENTS_LISTED {
            let gone: u64 = all
                .iter()
                .filter(|c| !c.open.load(Relaxed))
                .map(|c| c.dropped.load(Relaxed))
                .sum();
            all.retain(|c| c.open.load(Relaxed));
            app.dropped_by_closed.fetch_add(gone, Relaxed);
        }
        let id = app.next_client.fetch_add(1, Relaxed) + 1;
        let s = Arc::new(ClientStats {
            id,
            sent: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            open: AtomicBool::new(true),
        });
        all.push(s.clone());
        s
    };
    let (mut sink, mut stream) = socket.split();
    let (out, mut queue) = tokio::sync::mpsc::channel::<Message>(PAGE_QUEUE);
    let _ = out.try_send(Message::Text(hello(&app).into()));
    if let Some(s) = app.shared.stats.lock().unwrap().clone() {
        let _ = out.try_send(Message::Text(s.as_str().into()));
    }
    if let Some(s) = app.shared.rx.lock().unwrap().clone() {
        let _ = out.try_send(Message::Text(s.as_str().into()));
    }
    let writer = {
        let stats = stats.clone();
        tokio::spawn(async move {
            while let Some(m) = queue.recv().await {
                if sink.send(m).await.is_err() {
                    break;
                }
                stats.sent.fetch_add(1, Relaxed);
            }
        })
    };
    let mut rx = app.tx.subscribe();
    let dropped = |stats: &ClientStats, n: u64, out: &tokio::sync::mpsc::Sender<Message>| {
        let total = stats.dropped.fetch_add(n, Relaxed) + n;
        // Told once there is room again.
        let _ = out.try_send(Message::Text(
            json!({"type": "dropped", "dropped": total})
                .to_string()
                .into(),
        ));
    };
    loop {
        tokio::select! {
            update = rx.recv() => {
                let message = match update {
                    Ok(Update::Samples(b)) => Message::Binary(b.as_ref().clone().into()),
                    Ok(Update::Stats(t)) => Message::Text(t.as_str().into()),
                    Err(RecvError::Lagged(n)) => { dropped(&stats, n, &out); continue; }
                    Err(RecvError::Closed) => break,
                };
                match out.try_send(message) {
                    Ok(()) => {}
                    Err(tokio::sync::mpsc::error::TrySendError::Full(_)) => dropped(&stats, 1, &out),
                    Err(tokio::sync::mpsc::error::TrySendError::Closed(_)) => break,
                }
            }
            incoming = stream.next() => match incoming {
                Some(Ok(Message::Text(t))) => {
                    if let Some(reply) = from_page(&app, t.as_str()) {
                        let _ = out.try_send(Message::Text(reply.into()));
                    }
                }
                Some(Ok(_)) => {}
                _ => break,
            },
        }
    }
    writer.abort();
    stats.open.store(false, Relaxed);
}

/// A page's own messages: clock syncs (for its latency figures) and the latencies it saw.
fn from_page(app: &App, text: &str) -> Option<String> {
    let v: Value = serde_json::from_str(text).ok()?;
    match v["type"].as_str()? {
        "sync" => {
            Some(json!({"type": "sync", "t0": v["t0"], "server_ns": monotonic_ns()}).to_string())
        }
        "latency" => {
            let entries = v["us"].as_array()?;
            let beyond = entries.len().saturating_sub(MAX_LATENCIES_PER_MESSAGE);
            app.refused.latencies.fetch_add(beyond as u64, Relaxed);
            let mut h = app.latency_us.lock().unwrap();
            for us in entries
                .iter()
                .take(MAX_LATENCIES_PER_MESSAGE)
                .filter_map(Value::as_f64)
            {
                if us.is_finite() && us >= 0.0 {
                    h.saturating_record(us.round() as u64);
                }
            }
            None
        }
        _ => None,
    }
}

#[derive(serde::Deserialize)]
struct ControlBody {
    words: String,
    #[serde(default)]
    token: String,
}

async fn control(
    State(app): State<Arc<App>>,
    headers: axum::http::HeaderMap,
    Json(body): Json<ControlBody>,
) -> Response {
    let refuse = |code: StatusCode, text: &str| {
        (
            code,
            Json(json!({"status": ctl::payload::status::REFUSED, "text": text})),
        )
            .into_response()
    };
    // The Host was checked for every route (DNS rebinding); a page of another site may not
    // drive the rig even where it can reach the monitor.
    if let Err(e) = app.gate.origin(&headers) {
        app.refused.origin.fetch_add(1, Relaxed);
        return refuse(StatusCode::FORBIDDEN, &e);
    }
    match &app.access {
        Access::Local => {}
        Access::Token(t) if token_matches(t, &body.token) => {}
        Access::Token(_) => {
            app.refused.token.fetch_add(1, Relaxed);
            return refuse(StatusCode::FORBIDDEN, "wrong or missing control token");
        }
        Access::ReadOnly => {
            return refuse(
                StatusCode::FORBIDDEN,
                "read-only: this monitor listens beyond localhost without --control-token",
            );
        }
    }
    let instance = app.instance.clone();
    let words = body.words.clone();
    let answer = tokio::task::spawn_blocking(move || {
        ctl::client::request(&instance, &words, Duration::from_secs(5))
    })
    .await;
    match answer {
        Ok(Ok(r)) => Json(json!({"status": r.status, "text": r.message()})).into_response(),
        Ok(Err(e)) => refuse(StatusCode::OK, &format!("{e:#}")),
        Err(e) => refuse(StatusCode::INTERNAL_SERVER_ERROR, &e.to_string()),
    }
}

#[derive(serde::Deserialize)]
struct CsvQuery {
    seconds: Option<f64>,
}

async fn samples_csv(State(app): State<Arc<App>>, Query(q): Query<CsvQuery>) -> Response {
    let seconds = q.seconds.unwrap_or(10.0);
    if !(seconds > 0.0 && seconds <= app.history_s) {
        let text = format!("seconds = {seconds}: must lie in (0, {}]", app.history_s);
        return (StatusCode::BAD_REQUEST, text).into_response();
    }
    // At most MAX_DOWNLOADS copies of the history at once: the slot goes with the body, so
    // it is held until the download is sent (or the client goes away), not only built.
    let Some(slot) = Slot::take(&app, |a| &a.downloads, MAX_DOWNLOADS) else {
        app.refused.downloads.fetch_add(1, Relaxed);
        let text = format!("{MAX_DOWNLOADS} downloads are running; try again when one ends");
        return (StatusCode::SERVICE_UNAVAILABLE, text).into_response();
    };
    // Copied under the lock, written outside it: the reader never waits for a download.
    let range: Vec<_> = {
        let h = app.shared.history.lock().unwrap();
        let newest = h.back().map_or(0.0, |s| s.sim_time_s);
        let first = h.partition_point(|s| s.sim_time_s <= newest - seconds - 1e-9);
        h.range(first..).copied().collect()
    };
    let mut out = csv::header() + "\n";
    for s in &range {
        csv::row(&mut out, s, true);
    }
    let name = format!(
        "attachment; filename=\"rig-sim-{}-last-{seconds}s.csv\"",
        app.instance
    );
    let chunks: Vec<axum::body::Bytes> = out
        .into_bytes()
        .chunks(64 * 1024)
        .map(axum::body::Bytes::copy_from_slice)
        .collect();
    let body = futures_util::stream::iter(chunks).map(move |c| {
        let _held = &slot;
        Ok::<_, std::convert::Infallible>(c)
    });
    (
        [
            (header::CONTENT_TYPE, "text/csv".to_string()),
            (header::CONTENT_DISPOSITION, name),
        ],
        axum::body::Body::from_stream(body),
    )
        .into_response()
}

/// The newest device timing, as the page gets it (`{"type": "rx", ...}`).
async fn device_timing(State(app): State<Arc<App>>) -> Response {
    match app.shared.rx.lock().unwrap().clone() {
        Some(text) => (
            [(header::CONTENT_TYPE, "application/json")],
            text.as_str().to_owned(),
        )
            .into_response(),
        None => (
            StatusCode::NOT_FOUND,
            "no device timing: the daemon publishes none (its mapping supervises no received \
             message and declares no reaction, or it runs without CAN), or none came yet\n",
        )
            .into_response(),
    }
}

async fn status(State(app): State<Arc<App>>) -> Json<Value> {
    let s = &app.shared;
    let clients: Vec<Value> = app
        .clients
        .lock()
        .unwrap()
        .iter()
        .map(|c| {
            json!({"id": c.id, "open": c.open.load(Relaxed), "sent": c.sent.load(Relaxed),
                   "dropped": c.dropped.load(Relaxed)})
        })
        .collect();
    let h = app.latency_us.lock().unwrap();
    let at = |q: f64| {
        if h.is_empty() {
            0
        } else {
            h.value_at_quantile(q)
        }
    };
    Json(json!({
        "instance": app.instance,
        "connected": s.connected.load(Relaxed),
        "received": s.received.load(Relaxed),
        "gaps": s.gaps.load(Relaxed),
        "last_sequence": s.last_sequence.load(Relaxed),
        "rate_hz": *s.rate_hz.lock().unwrap(),
        "clients": clients,
        "refused": {
            "host": app.refused.host.load(Relaxed),
            "origin": app.refused.origin.load(Relaxed),
            "token": app.refused.token.load(Relaxed),
            "pages": app.refused.pages.load(Relaxed),
            "downloads": app.refused.downloads.load(Relaxed),
            "latencies": app.refused.latencies.load(Relaxed),
        },
        "latency_us": {"count": h.len(), "p50": at(0.5), "p90": at(0.9), "p99": at(0.99), "max": if h.is_empty() { 0 } else { h.max() }},
    }))
}
