//! `rig-sim ctl`'s side: send the words, wait for the answer.

use super::control_service;
use super::payload::{ControlRequest, ControlResponse};
use crate::ipc;
use std::time::{Duration, Instant};

/// Sends `words` to `instance`'s daemon and returns its answer (or an error naming why none
/// came).
pub fn request(instance: &str, words: &str, timeout: Duration) -> anyhow::Result<ControlResponse> {
    let request = ControlRequest::new(words).ok_or_else(|| {
        anyhow::anyhow!(
            "the request is {} bytes; at most {} fit",
            words.len(),
            super::payload::REQUEST_BYTES
        )
    })?;
    let node = ipc::node(&format!("rig-sim-ctl-{}", std::process::id()))?;
    let service = control_service(&node, instance, false)?;
    let client = service
        .client_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 control client: {e:?}"))?;
    let pending = client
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
            "no answer from instance `{instance}` within {:.1} s",
            timeout.as_secs_f64()
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The daemon's command counters (`rig-sim ctl INSTANCE counters`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub tick: u64,
    pub applied: u64,
    pub rejected_can: u64,
    pub rejected_ipc: u64,
    pub refused: u64,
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
                _ => {}
            }
        }
        Some(c)
    }

    pub fn of(instance: &str, timeout: Duration) -> anyhow::Result<Self> {
        let r = request(instance, "counters", timeout)?;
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

/// Waits (up to `timeout`) until the counters move past `before` and says how: one command
/// sent since `before` was applied, rejected or refused. Another sender's commands in the
/// same ticks would be counted too; the control service's own words (`set speed 2.5`)
/// answer for one request exactly.
pub fn taken(instance: &str, before: Counters, timeout: Duration) -> anyhow::Result<Taken> {
    let started = Instant::now();
    loop {
        let now = Counters::of(instance, timeout)?;
        if now.rejected_ipc > before.rejected_ipc {
            return Ok(Taken::Rejected { tick: now.tick });
        }
        if now.refused > before.refused {
            return Ok(Taken::Refused { tick: now.tick });
        }
        if now.applied > before.applied {
            return Ok(Taken::Applied { tick: now.tick });
        }
        anyhow::ensure!(
            started.elapsed() < timeout,
            "the daemon of instance `{instance}` did not take the command within {:.1} s (tick {} -> {})",
            timeout.as_secs_f64(),
            before.tick,
            now.tick
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}
