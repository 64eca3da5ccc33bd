//! The daemon's control thread: serves `rig-sim/<instance>/control`, parses each request,
//! passes the action to the real-time loop and answers with what the loop did. It runs at
//! normal priority; only the queues in [`super::link`] reach the loop.

use super::link::CtlLink;
use super::payload::{ControlResponse, status};
use super::{control_service, text};
use crate::ipc;
use crate::scenario::words::{self, Request};
use crate::scenario::{Action, Limits};
use crate::telemetry::Reply;
use crate::worker::Worker;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering::Relaxed;
use std::time::{Duration, Instant};

/// Checks a conicity against the run's substep plan (Err: why it cannot be used).
pub type ConicityCheck = Box<dyn Fn(f64) -> Result<(), String> + Send>;

/// How long a request waits for the loop to take it.
const REPLY_TIMEOUT: Duration = Duration::from_secs(2);
const POLL: Duration = Duration::from_millis(2);
/// Ids of faults switched on by ctl (scenario faults count from 1).
const FIRST_CTL_FAULT_ID: u32 = 1001;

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
    let instance = o.instance.clone();
    Worker::spawn_after(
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

fn serve(o: &ServerOptions, link: &CtlLink, server: &ControlServer, stop: &AtomicBool) {
    let mut next_fault_id = FIRST_CTL_FAULT_ID;
    let mut seq = 0;
    while !stop.load(Relaxed) {
        while let Ok(Some(request)) = server.receive() {
            seq += 1;
            let words_text = request.payload().words();
            let response = answer(o, link, &words_text, seq, &mut next_fault_id);
            if let Err(e) = request.send_copy(response) {
                eprintln!("rig-sim: warning: cannot answer a ctl request: {e:?}");
            }
        }
        std::thread::park_timeout(POLL);
    }
}

fn answer(
    o: &ServerOptions,
    link: &CtlLink,
    line: &str,
    seq: u64,
    next_id: &mut u32,
) -> ControlResponse {
    let words: Vec<&str> = line.split_whitespace().collect();
    let request = match words::parse(&words, &o.limits, *next_id) {
        Ok(r) => r,
        Err(e) => return ControlResponse::new(status::BAD_REQUEST, &format!("`{line}`: {e}")),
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
        return ControlResponse::new(
            status::BAD_REQUEST,
            &format!(
                "`{line}`: no sent message {n} in the DBC: one of {} or all",
                names.join(", ")
            ),
        );
    }
    if let (
        Request::Act(Action::FaultOn {
            fault: crate::faults::Fault::Bus { .. },
            ..
        }),
        Some(why),
    ) = (&request, &o.can_off)
    {
        return ControlResponse::new(
            status::REFUSED,
            &format!("`{line}`: CAN is off ({why}): there are no frames to fault"),
        );
    }
    if let Request::Act(Action::Conicity(c)) = request
        && let Err(e) = (o.check_conicity)(c)
    {
        return ControlResponse::new(status::REFUSED, &e);
    }
    if let Request::Act(Action::FaultOn { .. }) = request {
        *next_id += 1;
    }
    if link.requests.push((seq, request)).is_err() {
        return ControlResponse::new(status::REFUSED, "the loop has requests waiting: try again");
    }
    match wait_for(link, seq) {
        Some(reply) => {
            let code = if reply.outcome.is_ok() {
                status::DONE
            } else {
                status::REFUSED
            };
            ControlResponse::new(code, &text::describe(&request, &reply, o.limits.rate_hz))
        }
        None => ControlResponse::new(
            status::REFUSED,
            "no answer from the real-time loop within 2 s (it has stopped, or is starting)",
        ),
    }
}

fn wait_for(link: &CtlLink, seq: u64) -> Option<Reply> {
    let started = Instant::now();
    while started.elapsed() < REPLY_TIMEOUT {
        while let Some(r) = link.replies.pop() {
            if r.seq == seq {
                return Some(r);
            }
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    None
}
