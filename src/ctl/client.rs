//! `rig-sim ctl`'s side: send the words, wait for the answer.

use super::control_service;
use super::payload::{ControlRequest, ControlResponse};
use crate::ipc;
use std::time::{Duration, Instant};

/// A control client of one instance, for several requests (one iceoryx2 node and port).
pub struct Session {
    instance: String,
    client: iceoryx2::port::client::Client<
        iceoryx2::prelude::ipc::Service,
        ControlRequest,
        (),
        ControlResponse,
        (),
    >,
    _node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
}

impl Session {
    pub fn open(instance: &str) -> anyhow::Result<Self> {
        let node = ipc::node(&format!("rig-sim-ctl-{}", std::process::id()))?;
        let service = control_service(&node, instance, false)?;
        let client = service
            .client_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("iceoryx2 control client: {e:?}"))?;
        Ok(Self {
            instance: instance.to_owned(),
            client,
            _node: node,
        })
    }

    /// Sends `words` and returns the daemon's answer (or an error naming why none came).
    pub fn request(&self, words: &str, timeout: Duration) -> anyhow::Result<ControlResponse> {
        let request = control_request(words)?;
        let pending = self
            .client
            .send_copy(request)
            .map_err(|e| anyhow::anyhow!("cannot send the request: {e:?}"))?;
        let started = Instant::now();
        loop {
            match pending.receive() {
                Ok(Some(response)) => return Ok(*response.payload()),
                Ok(None) => {}
                Err(e) => anyhow::bail!("cannot receive the answer: {e:?}"),
            }
            anyhow::ensure!(
                started.elapsed() < timeout,
                "no answer from instance `{}` within {:.1} s",
                self.instance,
                timeout.as_secs_f64()
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Sends `words` to `instance`'s daemon and returns its answer (or an error naming why none
/// came).
pub fn request(instance: &str, words: &str, timeout: Duration) -> anyhow::Result<ControlResponse> {
    // Checked before a node is made: too long is too long, daemon or not.
    control_request(words)?;
    Session::open(instance)?.request(words, timeout)
}

fn control_request(words: &str) -> anyhow::Result<ControlRequest> {
    ControlRequest::new(words).ok_or_else(|| {
        anyhow::anyhow!(
            "the request is {} bytes; at most {} fit",
            words.len(),
            super::payload::REQUEST_BYTES
        )
    })
}

/// The daemon's command counters (`rig-sim ctl INSTANCE counters`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub tick: u64,
    pub applied: u64,
    pub refused: u64,
    pub applied_ipc: u64,
    pub refused_ipc: u64,
    pub rejected_can: u64,
    pub rejected_ipc: u64,
}

impl Counters {
    /// Reads the `counters` answer's `name=value` words.
    pub fn parse(text: &str) -> Option<Self> {
        let mut c = Self::default();
        for word in text.split_whitespace() {
            let (name, value) = word.split_once('=')?;
            let v: u64 = value.parse().ok()?;
            match name {
                "tick" => c.tick = v,
                "applied" => c.applied = v,
                "rejected-can" => c.rejected_can = v,
                "rejected-ipc" => c.rejected_ipc = v,
                "refused" => c.refused = v,
                "applied-ipc" => c.applied_ipc = v,
                "refused-ipc" => c.refused_ipc = v,
                _ => {}
            }
        }
        Some(c)
    }

    pub fn of(instance: &str, timeout: Duration) -> anyhow::Result<Self> {
        Self::ask(&Session::open(instance)?, timeout)
    }

    pub fn ask(session: &Session, timeout: Duration) -> anyhow::Result<Self> {
        let r = session.request("counters", timeout)?;
        Self::parse(&r.message()).ok_or_else(|| {
            anyhow::anyhow!(
                "the daemon's counters answer is not understood: {}",
                r.message()
            )
        })
    }
}

/// What became of one command sent over iceoryx2, learned from the counters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Taken {
    Applied { tick: u64 },
    Rejected { tick: u64 },
    Refused { tick: u64 },
}

/// Waits (up to `timeout` in all) until the iceoryx2 counters move past `before` and says
/// how: one command sent since `before` was applied, rejected or refused. CAN commands are
/// not counted here; another iceoryx2 sender's commands in the same ticks would be (the
/// control service's own words, `set speed 2.5`, answer for one request exactly).
pub fn taken(session: &Session, before: Counters, timeout: Duration) -> anyhow::Result<Taken> {
    let started = Instant::now();
    loop {
        let left = timeout
            .saturating_sub(started.elapsed())
            .max(Duration::from_millis(1));
        let now = Counters::ask(session, left)?;
        if now.rejected_ipc > before.rejected_ipc {
            return Ok(Taken::Rejected { tick: now.tick });
        }
        if now.refused_ipc > before.refused_ipc {
            return Ok(Taken::Refused { tick: now.tick });
        }
        if now.applied_ipc > before.applied_ipc {
            return Ok(Taken::Applied { tick: now.tick });
        }
        anyhow::ensure!(
            started.elapsed() < timeout,
            "the daemon of instance `{}` did not take the command within {:.1} s (tick {} -> {})",
            session.instance,
            timeout.as_secs_f64(),
            before.tick,
            now.tick
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}
