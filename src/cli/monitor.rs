//! `rig-sim monitor`: options to [`MonitorOptions`], then serve until stopped.

use super::args::MonitorArgs;
use crate::monitor::{self, MonitorOptions};
use anyhow::Context;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

pub fn run(a: &MonitorArgs) -> anyhow::Result<()> {
    let token = match (&a.control_token, &a.control_token_file) {
        (Some(t), _) => Some(t.clone()),
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("--control-token-file {}", path.display()))?;
            let t = text.lines().next().unwrap_or("").trim().to_string();
            anyhow::ensure!(
                !t.is_empty(),
                "--control-token-file {}: the first line is empty",
                path.display()
            );
            Some(t)
        }
        (None, None) => None,
    };
    if let Some(t) = &token {
        anyhow::ensure!(
            t.len() >= 8,
            "the control token must be at least 8 characters"
        );
    }
    let config = crate::config::RigConfig::load_or_default(a.config.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("cannot install the SIGINT/SIGTERM handler")?;
    monitor::run(
        MonitorOptions {
            instance: a.instance.clone(),
            listen: a.listen,
            control_token: token,
            allowed_origins: a.allow_origin.clone(),
            history_s: a.history,
            envelope: monitor::Envelope::of(&config),
            duration: a.duration.map(Duration::from_secs_f64),
        },
        stop,
    )
}
