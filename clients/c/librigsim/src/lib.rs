//! librigsim: a running rig-sim daemon's iceoryx2 services behind a C ABI, for C and C++
//! programs and for what calls C libraries (MATLAB's `loadlibrary`, LabVIEW's Call Library
//! Function Node, Python's ctypes). Declared in `clients/c/rigsim.h`; the payloads are those
//! of `clients/c/rig_sim.h` (checked against `rig-sim ipc layout`).
//!
//! Every function returns a status: [`RIGSIM_OK`] (0), [`RIGSIM_NONE`] (1: nothing waiting)
//! or a negative error whose text `rigsim_last_error()` gives (per thread; cleared by the
//! next call that succeeds). A handle is a token into a table, never a pointer: a closed
//! handle, a second close and a value rigsim_open never gave are answered RIGSIM_E_CLOSED.
//! Calls on one handle from several threads take turns on its lock; different handles run
//! at once.
//! Nothing here panics across the boundary: a panic becomes [`RIGSIM_E_INTERNAL`].

use iceoryx2::port::client::Client;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use rig_sim::ctl::control_service_of;
use rig_sim::ctl::payload::{ControlRequest, ControlResponse, REQUEST_BYTES};
use rig_sim::ffi::handles::{Table, lock};
use rig_sim::ipc::rx_stats::RxStatsMessage;
use rig_sim::ipc::stats::StatsMessage;
use rig_sim::ipc::{self as rig_ipc, CommandMessage, StateSample};
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

pub const RIGSIM_OK: c_int = 0;
pub const RIGSIM_NONE: c_int = 1;
pub const RIGSIM_E_ARGUMENT: c_int = -1;
pub const RIGSIM_E_NO_DAEMON: c_int = -2;
pub const RIGSIM_E_TIMEOUT: c_int = -3;
pub const RIGSIM_E_IPC: c_int = -4;
pub const RIGSIM_E_CLOSED: c_int = -5;
pub const RIGSIM_E_INTERNAL: c_int = -6;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn fail(code: c_int, text: impl Into<String>) -> c_int {
    let text = text.into().replace('\0', " ");
    LAST_ERROR.with(|e| *e.borrow_mut() = CString::new(text).unwrap_or_default());
    code
}

/// Runs `f`, turning a panic into [`RIGSIM_E_INTERNAL`].
fn guard(f: impl FnOnce() -> c_int) -> c_int {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| {
        fail(
            RIGSIM_E_INTERNAL,
            "librigsim: internal error (a panic, caught)",
        )
    })
}

fn seconds(name: &str, s: f64) -> Result<Duration, c_int> {
    if s.is_finite() && (0.0..=86_400.0).contains(&s) {
        Ok(Duration::from_secs_f64(s))
    } else {
        Err(fail(
            RIGSIM_E_ARGUMENT,
            format!("{name} = {s}: seconds in [0, 86400]"),
        ))
    }
}

/// The thread-safe variant of iceoryx2's ipc service: the same shared memory and names as the
/// daemon's `ipc::Service`, with ports that lock internally, so a handle's ports may be used
/// from whichever thread holds its lock.
type Service = ipc_threadsafe::Service;
type ControlClient = Client<Service, ControlRequest, (), ControlResponse, ()>;
type StatsSubscriber = Subscriber<Service, StatsMessage, ()>;
type RxSubscriber = Subscriber<Service, RxStatsMessage, ()>;
type StateSubscriber = Subscriber<Service, StateSample, ()>;
type CommandPublisher = Publisher<Service, CommandMessage, ()>;

/// An open instance: its node and the ports opened so far (state at once, the rest on first
/// use).
pub struct RigSimHandle {
    instance: String,
    state: Option<StateSubscriber>,
    stats: Option<StatsSubscriber>,
    rx: Option<RxSubscriber>,
    commands: Option<CommandPublisher>,
    client: Option<ControlClient>,
    last_command: Option<Instant>,
    last_sequence: Option<u64>,
    received: u64,
    gaps: u64,
    // Dropped last (after the ports).
    node: Node<Service>,
}

fn is_missing(e: &anyhow::Error) -> bool {
    e.to_string().contains("no rig-sim daemon")
}

impl RigSimHandle {
    fn open(instance: &str, timeout: Duration) -> Result<Self, c_int> {
        let node = rig_ipc::node_of::<Service>(&format!(
            // rig-probe-*: the daemon removes what such a node leaves when its process dies.
            "rig-probe-c-{}-{}",
            std::process::id(),
            rig_sim::os::clock::monotonic_ns() % 1_000_000
        ))
        .map_err(|e| fail(RIGSIM_E_IPC, format!("{e:#}")))?;
        let started = Instant::now();
        let service = loop {
            match rig_ipc::open_service_of::<Service, StateSample>(&node, instance, "state") {
                Ok(s) => break s,
                Err(e) if is_missing(&e) && started.elapsed() < timeout => {
                    std::thread::sleep(Duration::from_millis(10));
                }
                Err(e) if is_missing(&e) => {
                    return Err(fail(
                        RIGSIM_E_NO_DAEMON,
                        format!("{e:#} (waited {:.1} s)", timeout.as_secs_f64()),
                    ));
                }
                Err(e) => return Err(fail(RIGSIM_E_IPC, format!("{e:#}"))),
            }
        };
        let buffer = service.static_config().subscriber_max_buffer_size();
        let state = service
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| fail(RIGSIM_E_IPC, format!("iceoryx2 state subscriber: {e:?}")))?;
        Ok(Self {
            instance: instance.to_owned(),
            state: Some(state),
            stats: None,
            rx: None,
            commands: None,
            client: None,
            last_command: None,
            last_sequence: None,
            received: 0,
            gaps: 0,
            node,
        })
    }

    /// Err(RIGSIM_E_CLOSED) once the state port is gone.
    fn open_yet(&self) -> Result<(), c_int> {
        match self.state {
            Some(_) => Ok(()),
            None => Err(fail(RIGSIM_E_CLOSED, "the handle is closed")),
        }
    }

    fn count(&mut self, sequence: u64) {
        if let Some(last) = self.last_sequence
            && sequence > last + 1
        {
            self.gaps += sequence - last - 1;
        }
        self.last_sequence = Some(sequence);
        self.received += 1;
    }

    fn receive(&mut self) -> Result<Option<StateSample>, c_int> {
        let state = self
            .state
            .as_ref()
            .ok_or_else(|| fail(RIGSIM_E_CLOSED, "the handle is closed"))?;
        match state.receive() {
            Ok(Some(s)) => {
                let copy = *s.payload();
                drop(s);
                self.count(copy.sequence);
                Ok(Some(copy))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(fail(RIGSIM_E_IPC, format!("iceoryx2 receive: {e:?}"))),
        }
    }

    fn open_port<T>(
        &self,
        what: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Service, T, ()>,
        c_int,
    >
    where
        T: ZeroCopySend + std::fmt::Debug + 'static,
    {
        rig_ipc::open_service_of::<Service, T>(&self.node, &self.instance, what).map_err(|e| {
            let code = if is_missing(&e) {
                RIGSIM_E_NO_DAEMON
            } else {
                RIGSIM_E_IPC
            };
            fail(code, format!("{e:#}"))
        })
    }
}

/// The open handles. What rigsim_open gives the caller is a token into this table, never a
/// pointer into memory ([`rig_sim::ffi::handles`]): a closed handle, a handle closed twice or a
/// pointer that never came from rigsim_open is answered RIGSIM_E_CLOSED. Each handle has its
/// own lock: calls on one handle from several threads take turns (a call that waits, such as
/// rigsim_latest with a timeout, holds it while it waits).
static HANDLES: Table<RigSimHandle> = Table::new();

fn not_open() -> c_int {
    fail(
        RIGSIM_E_CLOSED,
        "not an open handle: closed already, or never returned by rigsim_open",
    )
}

fn token_of(h: *mut RigSimHandle) -> Result<usize, c_int> {
    if h.is_null() {
        Err(fail(RIGSIM_E_ARGUMENT, "the handle is NULL"))
    } else {
        Ok(h as usize)
    }
}

/// Runs `f` on the handle behind `h` under its lock.
fn with_handle(
    h: *mut RigSimHandle,
    f: impl FnOnce(&mut RigSimHandle) -> Result<c_int, c_int>,
) -> c_int {
    run(|| {
        let handle = HANDLES.get(token_of(h)?).ok_or_else(not_open)?;
        let mut guard = lock(&handle);
        f(&mut guard)
    })
}

/// Runs `f`, turning a panic into RIGSIM_E_INTERNAL and an error into its code; a success
/// clears the thread's last error.
fn run(f: impl FnOnce() -> Result<c_int, c_int>) -> c_int {
    guard(|| match f() {
        Ok(code) => {
            LAST_ERROR.with(|e| *e.borrow_mut() = CString::default());
            code
        }
        Err(code) => code,
    })
}

/// Opens `instance`'s services, waiting up to `timeout_s` for its daemon to start.
///
/// # Safety
/// `instance` is a NUL-terminated string; `out` points to writable storage for a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_open(
    instance: *const c_char,
    timeout_s: f64,
    out: *mut *mut RigSimHandle,
) -> c_int {
    run(|| {
        if out.is_null() {
            return Err(fail(RIGSIM_E_ARGUMENT, "out must not be NULL"));
        }
        // SAFETY: checked non-null. NULL until a handle exists, so a failed open leaves
        // nothing for rigsim_close to free.
        unsafe { *out = std::ptr::null_mut() };
        if instance.is_null() {
            return Err(fail(RIGSIM_E_ARGUMENT, "instance must not be NULL"));
        }
        // SAFETY: non-null, NUL-terminated by the contract.
        let name = unsafe { CStr::from_ptr(instance) }
            .to_str()
            .map_err(|_| fail(RIGSIM_E_ARGUMENT, "the instance name is not UTF-8"))?;
        let ok = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            return Err(fail(
                RIGSIM_E_ARGUMENT,
                format!("invalid instance name {name:?}: 1 to 64 letters, digits, '-' or '_'"),
            ));
        }
        let timeout = seconds("timeout_s", timeout_s)?;
        let h = RigSimHandle::open(name, timeout)?;
        // SAFETY: checked non-null above. A token, not a pointer (see HANDLES).
        unsafe { *out = HANDLES.insert(h) as *mut RigSimHandle };
        Ok(RIGSIM_OK)
    })
}

/// The next sample into `*out`: RIGSIM_OK, or RIGSIM_NONE when none is waiting.
///
/// # Safety
/// `h` is any value (a closed or foreign handle is refused); `out` points to a writable `RigSimStateSample`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_receive(h: *mut RigSimHandle, out: *mut StateSample) -> c_int {
    with_handle(h, |h| {
        if out.is_null() {
            return Err(fail(RIGSIM_E_ARGUMENT, "out must not be NULL"));
        }
        match h.receive()? {
            Some(s) => {
                // SAFETY: non-null and writable by the contract.
                unsafe { out.write(s) };
                Ok(RIGSIM_OK)
            }
            None => Ok(RIGSIM_NONE),
        }
    })
}

/// Every sample waiting, at most `capacity`, into the caller's array `out`; `*n` is how many.
///
/// # Safety
/// `h` is any value (a closed or foreign handle is refused); `out` points to `capacity` writable samples; `n` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_receive_batch(
    h: *mut RigSimHandle,
    out: *mut StateSample,
    capacity: usize,
    n: *mut usize,
) -> c_int {
    with_handle(h, |h| {
        if n.is_null() || (out.is_null() && capacity > 0) {
            return Err(fail(RIGSIM_E_ARGUMENT, "out and n must not be NULL"));
        }
        let mut taken = 0;
        let mut failed = None;
        while taken < capacity {
            match h.receive() {
                // SAFETY: taken < capacity, within the caller's array.
                Ok(Some(s)) => unsafe { out.add(taken).write(s) },
                Ok(None) => break,
                Err(code) => {
                    failed = Some(code);
                    break;
                }
            }
            taken += 1;
        }
        // SAFETY: non-null by the check above. Written on an error too: the samples copied
        // before it are the caller's (and counted).
        unsafe { n.write(taken) };
        match failed {
            Some(code) => Err(code),
            None => Ok(if taken == 0 { RIGSIM_NONE } else { RIGSIM_OK }),
        }
    })
}

/// The newest sample (everything waiting is read), waiting up to `timeout_s` for one.
///
/// # Safety
/// As [`rigsim_receive`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_latest(
    h: *mut RigSimHandle,
    out: *mut StateSample,
    timeout_s: f64,
) -> c_int {
    with_handle(h, |h| {
        if out.is_null() {
            return Err(fail(RIGSIM_E_ARGUMENT, "out must not be NULL"));
        }
        let timeout = seconds("timeout_s", timeout_s)?;
        let started = Instant::now();
        let mut newest = None;
        loop {
            match h.receive()? {
                Some(s) => newest = Some(s),
                None if newest.is_some() => break,
                None if started.elapsed() >= timeout => {
                    return Err(fail(
                        RIGSIM_E_TIMEOUT,
                        format!("no sample within {timeout_s} s"),
                    ));
                }
                None => std::thread::sleep(Duration::from_micros(200)),
            }
        }
        // SAFETY: non-null and writable by the contract.
        unsafe { out.write(newest.expect("set above")) };
        Ok(RIGSIM_OK)
    })
}

/// The newest message waiting on `sub`, waiting up to `timeout` for one.
fn newest<T: Copy + std::fmt::Debug + ZeroCopySend>(
    sub: &Subscriber<Service, T, ()>,
    timeout: Duration,
    what: &str,
) -> Result<T, c_int> {
    let started = Instant::now();
    let mut newest = None;
    loop {
        match sub.receive() {
            Ok(Some(m)) => newest = Some(*m.payload()),
            Ok(None) if newest.is_some() => break,
            Ok(None) if started.elapsed() >= timeout => {
                return Err(fail(
                    RIGSIM_E_TIMEOUT,
                    format!("no {what} within {} s", timeout.as_secs_f64()),
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(fail(RIGSIM_E_IPC, format!("iceoryx2 receive: {e:?}"))),
        }
    }
    Ok(newest.expect("set above"))
}

/// A subscriber to the daemon's service `what`, opened on first use into `slot`.
fn subscribed<'a, T: std::fmt::Debug + ZeroCopySend + 'static>(
    h: &RigSimHandle,
    slot: &'a mut Option<Subscriber<Service, T, ()>>,
    what: &str,
) -> Result<&'a Subscriber<Service, T, ()>, c_int> {
    if slot.is_none() {
        let s = h
            .open_port::<T>(what)?
            .subscriber_builder()
            .create()
            .map_err(|e| fail(RIGSIM_E_IPC, format!("iceoryx2 {what} subscriber: {e:?}")))?;
        *slot = Some(s);
    }
    Ok(slot.as_ref().expect("set above"))
}

/// The newest message of the daemon's service `service` (its subscriber kept in the handle's
/// `slot`, opened on first use) into `*out`, waiting up to `timeout_s`.
fn newest_into<T: Copy + std::fmt::Debug + ZeroCopySend + 'static>(
    h: *mut RigSimHandle,
    out: *mut T,
    timeout_s: f64,
    service: &str,
    what: &str,
    slot: fn(&mut RigSimHandle) -> &mut Option<Subscriber<Service, T, ()>>,
) -> c_int {
    with_handle(h, |h| {
        if out.is_null() {
            return Err(fail(RIGSIM_E_ARGUMENT, "out must not be NULL"));
        }
        let timeout = seconds("timeout_s", timeout_s)?;
        h.open_yet()?;
        let mut sub = slot(h).take();
        let got = subscribed(h, &mut sub, service).and_then(|s| newest(s, timeout, what));
        *slot(h) = sub;
        // SAFETY: non-null and writable by the caller's contract.
        unsafe { out.write(got?) };
        Ok(RIGSIM_OK)
    })
}

/// The daemon's newest statistics message (one a second), waiting up to `timeout_s`.
///
/// # Safety
/// `out` points to a writable `RigSimStatsMessage` (NULL is refused).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_stats(
    h: *mut RigSimHandle,
    out: *mut StatsMessage,
    timeout_s: f64,
) -> c_int {
    newest_into(h, out, timeout_s, "stats", "statistics", |h| &mut h.stats)
}

/// The daemon's newest device-timing message (`rig-sim/<instance>/rx`, with each statistics
/// message, only when the mapping supervises a received message or declares a reaction),
/// waiting up to `timeout_s`; RIGSIM_E_NO_DAEMON names the service when the daemon has none.
///
/// # Safety
/// `out` points to a writable `RigSimRxStatsMessage` (NULL is refused).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_rx_stats(
    h: *mut RigSimHandle,
    out: *mut RxStatsMessage,
    timeout_s: f64,
) -> c_int {
    newest_into(h, out, timeout_s, "rx", "device timing", |h| &mut h.rx)
}

/// Sends one command message (`RIG_SIM_CMD_*`, with its `a` and `b`); the loop applies it at
/// its next tick or rejects and counts it (`commands_rejected_ipc` in the statistics; the
/// control service's `set ...` words answer whether it was applied).
///
/// # Safety
/// `h` is any value (a closed or foreign handle is refused).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_command(h: *mut RigSimHandle, kind: u32, a: f64, b: f64) -> c_int {
    with_handle(h, |h| {
        if !(1..=7).contains(&kind) {
            return Err(fail(
                RIGSIM_E_ARGUMENT,
                format!("kind {kind}: one of RIG_SIM_CMD_* (1 to 7)"),
            ));
        }
        if !a.is_finite() || !b.is_finite() {
            return Err(fail(
                RIGSIM_E_ARGUMENT,
                format!("a = {a}, b = {b}: must be finite"),
            ));
        }
        h.open_yet()?;
        if h.commands.is_none() {
            let p = h
                .open_port::<CommandMessage>("command")?
                .publisher_builder()
                .create()
                .map_err(|e| fail(RIGSIM_E_IPC, format!("iceoryx2 command publisher: {e:?}")))?;
            h.commands = Some(p);
        }
        let p = h.commands.as_ref().expect("set above");
        // Connect to the daemon's subscriber first, so the message reaches it.
        p.update_connections()
            .map_err(|e| fail(RIGSIM_E_IPC, format!("iceoryx2 connections: {e:?}")))?;
        p.send_copy(CommandMessage {
            kind,
            _reserved: 0,
            a,
            b,
        })
        .map_err(|e| fail(RIGSIM_E_IPC, format!("iceoryx2 send: {e:?}")))?;
        h.last_command = Some(Instant::now());
        Ok(RIGSIM_OK)
    })
}

/// Sends the words `rig-sim ctl` takes and waits up to `timeout_s` for the daemon's answer:
/// `*status` is RIG_SIM_CONTROL_DONE, _REFUSED or _BAD_REQUEST, `text` gets the answer
/// (NUL-terminated, cut to `text_capacity`).
///
/// # Safety
/// `h` is any value (a closed or foreign handle is refused); `words` NUL-terminated; `status` writable; `text` has
/// `text_capacity` writable bytes (or is NULL with 0).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_ctl(
    h: *mut RigSimHandle,
    words: *const c_char,
    timeout_s: f64,
    status: *mut u32,
    text: *mut c_char,
    text_capacity: usize,
) -> c_int {
    with_handle(h, |h| {
        if words.is_null() || status.is_null() || (text.is_null() && text_capacity > 0) {
            return Err(fail(
                RIGSIM_E_ARGUMENT,
                "words and status must not be NULL, nor text with a capacity",
            ));
        }
        // SAFETY: non-null, NUL-terminated by the contract.
        let words = unsafe { CStr::from_ptr(words) }
            .to_str()
            .map_err(|_| fail(RIGSIM_E_ARGUMENT, "the words are not UTF-8"))?;
        let request = ControlRequest::new(words).ok_or_else(|| {
            fail(
                RIGSIM_E_ARGUMENT,
                format!(
                    "the request is {} bytes; at most {REQUEST_BYTES}",
                    words.len()
                ),
            )
        })?;
        let timeout = seconds("timeout_s", timeout_s)?;
        h.open_yet()?;
        if h.client.is_none() {
            let c = control_service_of(&h.node, &h.instance, false)
                .map_err(|e| {
                    let code = if is_missing(&e) {
                        RIGSIM_E_NO_DAEMON
                    } else {
                        RIGSIM_E_IPC
                    };
                    fail(code, format!("{e:#}"))
                })?
                .client_builder()
                .create()
                .map_err(|e| fail(RIGSIM_E_IPC, format!("iceoryx2 control client: {e:?}")))?;
            h.client = Some(c);
        }
        let pending = h
            .client
            .as_ref()
            .expect("set above")
            .send_copy(request)
            .map_err(|e| fail(RIGSIM_E_IPC, format!("cannot send the request: {e:?}")))?;
        let started = Instant::now();
        let answer = loop {
            match pending.receive() {
                Ok(Some(r)) => break *r.payload(),
                Ok(None) if started.elapsed() >= timeout => {
                    return Err(fail(
                        RIGSIM_E_TIMEOUT,
                        format!(
                            "no answer from instance `{}` within {timeout_s} s",
                            h.instance
                        ),
                    ));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(1)),
                Err(e) => {
                    return Err(fail(
                        RIGSIM_E_IPC,
                        format!("cannot receive the answer: {e:?}"),
                    ));
                }
            }
        };
        // SAFETY: writable by the contract.
        unsafe { status.write(answer.status) };
        if text_capacity > 0 {
            let message = answer.message();
            // Cut at a character boundary: the caller gets valid UTF-8.
            let mut n = message.len().min(text_capacity - 1);
            while !message.is_char_boundary(n) {
                n -= 1;
            }
            // SAFETY: n + 1 <= text_capacity bytes of the caller's buffer.
            unsafe {
                std::ptr::copy_nonoverlapping(message.as_ptr().cast::<c_char>(), text, n);
                text.add(n).write(0);
            }
        }
        Ok(RIGSIM_OK)
    })
}

/// Samples received through this handle and sequence numbers skipped (samples lost because
/// the reader fell more than the buffer behind), as `rig-probe ipc` counts them.
///
/// # Safety
/// `h` is any value (a closed or foreign handle is refused); `received` and `gaps` are writable (either may be NULL).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_counts(
    h: *mut RigSimHandle,
    received: *mut u64,
    gaps: *mut u64,
) -> c_int {
    with_handle(h, |h| {
        // SAFETY: each is written only when non-null.
        unsafe {
            if let Some(r) = received.as_mut() {
                *r = h.received;
            }
            if let Some(g) = gaps.as_mut() {
                *g = h.gaps;
            }
        }
        Ok(RIGSIM_OK)
    })
}

/// Closes the handle: takes it out of the table (every later call on it, and a second close,
/// gets RIGSIM_E_CLOSED), waits for a call still running on it from another thread, waits
/// until the last command had time to be read (iceoryx2 takes back what a publisher sent when
/// it goes away), releases every port and the node. NULL is ignored (RIGSIM_OK).
///
/// # Safety
/// None beyond the value: any `h` is accepted (a token rigsim_open never gave is refused).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rigsim_close(h: *mut RigSimHandle) -> c_int {
    if h.is_null() {
        return RIGSIM_OK;
    }
    run(|| {
        let handle = HANDLES.remove(token_of(h)?).ok_or_else(not_open)?;
        let mut h = lock(&handle);
        if let Some(t) = h.last_command {
            let left = rig_ipc::PUBLISHER_LINGER.saturating_sub(t.elapsed());
            std::thread::sleep(left);
        }
        h.commands = None;
        h.client = None;
        h.stats = None;
        h.rx = None;
        h.state = None;
        Ok(RIGSIM_OK)
    })
}

/// The text of the last error on this thread ("" if none); valid until the next call on
/// this thread.
#[unsafe(no_mangle)]
pub extern "C" fn rigsim_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// A status code's name (static).
#[unsafe(no_mangle)]
pub extern "C" fn rigsim_status_name(code: c_int) -> *const c_char {
    let s: &'static CStr = match code {
        RIGSIM_OK => c"RIGSIM_OK",
        RIGSIM_NONE => c"RIGSIM_NONE",
        RIGSIM_E_ARGUMENT => c"RIGSIM_E_ARGUMENT",
        RIGSIM_E_NO_DAEMON => c"RIGSIM_E_NO_DAEMON",
        RIGSIM_E_TIMEOUT => c"RIGSIM_E_TIMEOUT",
        RIGSIM_E_IPC => c"RIGSIM_E_IPC",
        RIGSIM_E_CLOSED => c"RIGSIM_E_CLOSED",
        RIGSIM_E_INTERNAL => c"RIGSIM_E_INTERNAL",
        _ => c"unknown status",
    };
    s.as_ptr()
}

/// The payload layout version this library was built with (`RIG_SIM_LAYOUT_VERSION`).
#[unsafe(no_mangle)]
pub extern "C" fn rigsim_layout_version() -> u32 {
    rig_sim::layout::LAYOUT_VERSION
}
