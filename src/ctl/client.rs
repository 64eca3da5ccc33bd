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
