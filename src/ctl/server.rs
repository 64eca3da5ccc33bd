//! The daemon's control thread: serves `rig-sim/<instance>/control`, parses each request,
//! passes the action to the real-time loop and answers with what the loop did. It runs at
//! normal priority; only the queues in [`super::link`] reach the loop.

use super::link::CtlLink;
use super::payload::{ControlResponse, status};
use super::{control_service, text};
use crate::ipc;
use crate::scenario::words::{self, ClockRequest, Request};
use crate::scenario::{Action, Limits};
use crate::telemetry::Reply;
use crate::worker::{Starting, Worker};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering::{Acquire, Relaxed};
use std::time::{Duration, Instant};

/// Checks a conicity against the run's substep plan (Err: why it cannot be used).
pub type ConicityCheck = Box<dyn Fn(f64) -> Result<(), String> + Send>;

/// How long a request waits for the loop to take it.
const REPLY_TIMEOUT: Duration = Duration::from_secs(2);
const POLL: Duration = Duration::from_millis(2);
/// For this long after a request, the thread looks for the next one this often.
const QUICK_AFTER_REQUEST: Duration = Duration::from_millis(50);
const QUICK_POLL: Duration = Duration::from_micros(50);
/// Ids of faults switched on by ctl (scenario faults count from 1).
const FIRST_CTL_FAULT_ID: u32 = 1001;
/// The answer to what the loop can no longer act on.
const RUN_OVER: &str = "the real-time loop has stopped (the run is over)";

pub struct ServerOptions {
    pub instance: String,
    pub limits: Limits,
    pub check_conicity: ConicityCheck,
    /// The names of the messages the daemon sends (bus fault targets), upper case.
    pub sent_frames: Vec<crate::faults::Name>,
    /// Why there is no bus (CAN off: `--no-can`, or no interface): bus faults are refused.
    pub can_off: Option<String>,
}

/// Starts the control thread and waits until its server exists.
pub fn start(o: ServerOptions, link: Arc<CtlLink>) -> anyhow::Result<Worker> {
    begin(o, link)?.ready()
}

/// As [`start`], without waiting for the server's ports ([`Starting::ready`] does).
pub fn begin(o: ServerOptions, link: Arc<CtlLink>) -> anyhow::Result<Starting> {
    let instance = o.instance.clone();
    Worker::begin_after(
        "rig-sim-ctl",
        move || {
            let [_, name, ..] = ipc::daemon_node_names(&instance);
            let node = ipc::node(&name)?;
            let server = control_service(&node, &instance, true)?
                .server_builder()
                .create()
                .map_err(|e| anyhow::anyhow!("iceoryx2 control server: {e:?}"))?;
            Ok((node, server))
        },
        move |(_node, server), stop| serve(&o, &link, &server, stop),
    )
}

type ControlServer = iceoryx2::port::server::Server<
    iceoryx2::prelude::ipc::Service,
    super::payload::ControlRequest,
    (),
    ControlResponse,
    (),
>;

type ActiveRequest = iceoryx2::active_request::ActiveRequest<
    iceoryx2::prelude::ipc::Service,
    super::payload::ControlRequest,
    (),
    ControlResponse,
    (),
>;

/// A request handed to the loop, waiting for its reply.
struct Pending {
    seq: u64,
    request: Request,
    active: ActiveRequest,
    since: Instant,
}

/// Serves requests without waiting on any one of them: a `step` is answered when its ticks
/// are done, while `status` and `pause` from other clients go on being answered.
fn serve(o: &ServerOptions, link: &CtlLink, server: &ControlServer, stop: &AtomicBool) {
    let _ = link.server_thread.set(std::thread::current());
    let mut next_fault_id = FIRST_CTL_FAULT_ID;
    let mut seq = 0;
    let mut pending: Vec<Pending> = Vec::new();
    let mut last_request = Instant::now() - QUICK_AFTER_REQUEST;
    while !stop.load(Relaxed) {
        while let Ok(Some(active)) = server.receive() {
            seq += 1;
            last_request = Instant::now();
            let words_text = active.payload().words();
            match hand_over(o, link, &words_text, seq, &mut next_fault_id) {
                Ok(request) => pending.push(Pending {
                    seq,
                    request,
                    active,
                    since: Instant::now(),
                }),
                Err(response) => send(active, *response),
            }
            // Between requests too: a burst must not fill the reply queue.
            answer_replies(link, &mut pending, o.limits.rate_hz);
        }
        // Read first: every reply the loop gave before it ended is in the queue by now.
        let ended = link.ended.load(Acquire);
        answer_replies(link, &mut pending, o.limits.rate_hz);
        let mut i = 0;
        while i < pending.len() {
            let p = &pending[i];
            // A step waits as long as its ticks take; the rest, a moment.
            let expired = match p.request {
                Request::Clock(ClockRequest::Step(_)) => ended,
                _ => ended || p.since.elapsed() > REPLY_TIMEOUT,
            };
            if !expired {
                i += 1;
                continue;
            }
            let p = pending.swap_remove(i);
            let why = if ended {
                RUN_OVER
            } else {
                "no answer from the real-time loop within 2 s (it has stopped, or is starting)"
            };
            send(p.active, ControlResponse::new(status::REFUSED, why));
        }
        // Quick polls while a client is asking (a test stepping the rig), slow ones otherwise;
        // the loop wakes this thread with each reply.
        let quick = last_request.elapsed() < QUICK_AFTER_REQUEST;
        std::thread::park_timeout(if quick { QUICK_POLL } else { POLL });
    }
    // Stopping (the loop has ended): what it answered goes out, the rest is refused.
    answer_replies(link, &mut pending, o.limits.rate_hz);
    for p in pending {
        send(p.active, ControlResponse::new(status::REFUSED, RUN_OVER));
    }
}

/// Sends the loop's replies to the requests waiting for them.
fn answer_replies(link: &CtlLink, pending: &mut Vec<Pending>, rate_hz: f64) {
    while let Some(reply) = link.replies.pop() {
        if let Some(i) = pending.iter().position(|p| p.seq == reply.seq) {
            let p = pending.swap_remove(i);
            send(p.active, response(&p.request, &reply, rate_hz));
        }
    }
}

fn send(active: ActiveRequest, response: ControlResponse) {
    if let Err(e) = active.send_copy(response) {
        eprintln!("rig-sim: warning: cannot answer a ctl request: {e:?}");
    }
}

fn response(request: &Request, reply: &Reply, rate_hz: f64) -> ControlResponse {
    let code = if reply.outcome.is_ok() {
        status::DONE
    } else {
        status::REFUSED
    };
    ControlResponse::new(code, &text::describe(request, reply, rate_hz))
}

fn answer(code: u32, text: &str) -> Box<ControlResponse> {
    Box::new(ControlResponse::new(code, text))
}

/// Parses and checks a request and hands it to the loop; Err: the answer now.
fn hand_over(
    o: &ServerOptions,
    link: &CtlLink,
    line: &str,
    seq: u64,
    next_id: &mut u32,
) -> Result<Request, Box<ControlResponse>> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let request = match words::parse(&words, &o.limits, *next_id) {
        Ok(r) => r,
        Err(e) => {
            return Err(answer(status::BAD_REQUEST, &format!("`{line}`: {e}")));
        }
    };
    if let Request::Act(Action::FaultOn {
        fault:
            crate::faults::Fault::Bus {
                frame: crate::faults::FrameSel::Named(n),
                ..
            },
        ..
    }) = request
        && !o.sent_frames.contains(&n)
    {
        let names: Vec<&str> = o.sent_frames.iter().map(|n| n.as_str()).collect();
        return Err(answer(
            status::BAD_REQUEST,
            &format!(
                "`{line}`: no sent message {n} in the DBC: one of {} or all",
                names.join(", ")
            ),
        ));
    }
    if let (
        Request::Act(Action::FaultOn {
            fault: crate::faults::Fault::Bus { .. },
            ..
        }),
        Some(why),
    ) = (&request, &o.can_off)
    {
        return Err(answer(
            status::REFUSED,
            &format!("`{line}`: CAN is off ({why}): there are no frames to fault"),
        ));
    }
    if let Request::Act(Action::Conicity(c)) = request
        && let Err(e) = (o.check_conicity)(c)
    {
        return Err(answer(status::REFUSED, &e));
    }
    if let Request::Act(Action::FaultOn { .. }) = request {
        *next_id += 1;
    }
    if link.ended.load(Relaxed) {
        return Err(answer(status::REFUSED, RUN_OVER));
    }
    if !link.push(seq, request) {
        return Err(answer(
            status::REFUSED,
            "the loop has requests waiting: try again",
        ));
    }
    Ok(request)
}
